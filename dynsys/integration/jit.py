"""Numba signature types and compile options shared by the compiled integration kernels.

The kernels of :mod:`dynsys.integration.steps`, :mod:`dynsys.integration.location` and
:mod:`dynsys.integration.drivers` are compiled eagerly with explicit signatures built from these
types, and cached on disk:

``f8``, ``i8``
    float64 and int64 scalars.
``A1`` … ``A4``, ``I1``, ``I2``
    C-contiguous float64 arrays of 1 to 4 dimensions, int64 arrays of 1 and 2 dimensions.
``JIT``
    Options of every kernel (disk cache, NumPy error model, no GIL).
``NOALLOC``
    ``JIT`` without NRT reference counting, for kernels that never allocate.
``INLINE``
    Options of the small generic helpers inlined into their callers at numba IR level
    (no signature, no cache of their own: each caller compiles them with its own argument
    types, e.g. a constant dimension or a plain ``njit`` right-hand side that then inlines).
``PARALLEL``
    Options of the ``prange`` batch functions (disk cache, NumPy error model, ``parallel``).
"""

from __future__ import annotations

from numba import types

__all__ = ["A1", "A2", "A3", "A4", "I1", "I2", "INLINE", "JIT", "NOALLOC", "PARALLEL", "f8", "i8"]

f8 = types.float64
i8 = types.int64
A1 = types.float64[::1]
A2 = types.float64[:, ::1]
A3 = types.float64[:, :, ::1]
A4 = types.float64[:, :, :, ::1]
I1 = types.int64[::1]
I2 = types.int64[:, ::1]
JIT = {"cache": True, "error_model": "numpy", "nogil": True}
# Functions that never allocate are compiled without NRT reference counting: otherwise every
# call increfs/decrefs each array argument atomically, which costs ~4x the work of an RK4
# step of a small system (measured: 107 -> 34 ns per Lorenz step).
NOALLOC = {**JIT, "_nrt": False}
INLINE = {"inline": "always", "error_model": "numpy", "nogil": True, "_nrt": False}
#: The batch functions run one core call per trajectory in a ``prange`` loop.
PARALLEL = {"cache": True, "error_model": "numpy", "parallel": True}

