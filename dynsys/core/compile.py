r"""SymPy → numba: compiled kernels for a :class:`~dynsys.core.model.Model`, cached on disk.

Every model compiles to the same four C-callable kernels with fixed signatures,

.. code-block:: text

    rhs (t, y[::1], p[::1], out[::1])       out = f(t, y; p)
    jac (t, y[::1], p[::1], out[:, ::1])    out = ∂f/∂y
    dfdp(t, y[::1], p[::1], out[:, ::1])    out = ∂f/∂p
    obs (t, y[::1], p[::1], out[::1])       out = observables(t, y; p)

Because the signatures are the same for every model, the integrators and
analyses that receive them as first-class functions
(:data:`RHS_TYPE`, :data:`MAT_TYPE`) are compiled **once** for all models and
cached by numba; only the few-line kernels themselves are generated per model.
Parameters are an argument, so changing them never recompiles.

One exception, for speed: every module also holds ``rk4_step``, one classical RK4 step of
its ``rhs`` written out straight-line (:func:`_step_source`: the stages in registers, the
arithmetic of the shared RK4 step to the last bit), declares its dimension (``_DIM = n``),
and ends with a fixed template (``_TEMPLATE``, the same text for every model) holding an RK4
loop and a Benettin/QR Lyapunov loop by RK4 that inline that step; they are compiled lazily,
on the first RK4 spectrum of the model, and cached by numba beside the module.

The generated source (common-subexpression eliminated) is written to
``$DYNSYS_CACHE_DIR`` (default ``~/.cache/dynsys/kernels``) under a name keyed by
a hash of the expressions; numba's own cache beside it means that a second
process neither regenerates nor recompiles.

No user text reaches the generated code: it is printed from the expressions alone,
with states, parameters and common subexpressions renamed ``_y0, _p0, _c0, ...``
(model names and descriptions are not written, not even in comments).  Before a
module is written, and before a cached one is executed, its source is checked
against a whitelist of the fixed layout (:func:`verify_kernel_source`); anything
else — a poisoned cache file, say — raises :class:`UnsafeKernelError` and is not run.
A cached module is read only as a regular file of at most
:data:`~dynsys.core.limits.MAX_KERNEL_MODULE_BYTES`, opened without blocking
(:func:`~dynsys.core.safe_read.read_regular_file`), from a cache directory that is the
user's own and not writable by others (:func:`cache_dir`).  numba's cache files beside the
modules are not checked: the directory is trusted like the code (``docs/security.md``).
"""

from __future__ import annotations

import hashlib
import math
import os
import re
import sys
import threading
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Any

import numba
import numpy as np
import sympy as sp
from numba import types

from dynsys.core.codegen import _dense_source, _eliminate, _function_source, _Kernel, _step_source
from dynsys.core.kernel_source import (
    _IMPORTS,
    _TAPE_TEMPLATE,
    _TEMPLATE,
    _TEMPLATE_HASH,
    UnsafeKernelError,
    verify_kernel_source,
)
from dynsys.core.outputs import remove_dead, write_atomic
from dynsys.core.progress import compile_notice
from dynsys.core.safe_read import read_regular_file
from dynsys.core.tape import build_tape, check_tape

if TYPE_CHECKING:
    from dynsys.core.model import Model

__all__ = [
    "CODEGEN_VERSION",
    "CompiledModel",
    "MAT_SIG",
    "MAT_TYPE",
    "RHS_SIG",
    "RHS_TYPE",
    "RUNTIME_TANGENT_MIN_DIM",
    "UnsafeKernelError",
    "build_count",
    "cache_dir",
    "compile_model",
    "load_generated_module",
    "verify_kernel_source",
]

#: Bump when the generated code changes, to invalidate disk caches.
CODEGEN_VERSION = "7"

RHS_SIG = types.void(types.float64, types.float64[::1], types.float64[::1], types.float64[::1])
MAT_SIG = types.void(types.float64, types.float64[::1], types.float64[::1], types.float64[:, ::1])

#: numba types of the kernels, for signatures of functions that take them.
RHS_TYPE = types.FunctionType(RHS_SIG)
MAT_TYPE = types.FunctionType(MAT_SIG)

_lock = threading.Lock()
_loaded: dict[str, CompiledModel] = {}
_builds = 0


def build_count() -> int:
    """Number of kernel modules built or loaded in this process (for tests and diagnostics)."""
    return _builds


def cache_dir() -> Path:
    """Directory holding generated kernel sources and numba's cache of them.

    ``$DYNSYS_CACHE_DIR/kernels``, else ``$XDG_CACHE_HOME/dynsys/kernels`` (by default
    ``~/.cache/dynsys/kernels``); created private (mode 0700) if absent.

    Raises
    ------
    UnsafeKernelError
        If the directory (a symbolic link to one is followed) is not owned by the current
        user or is writable by group or others: the code loaded from it would be theirs.
    """
    root = os.environ.get("DYNSYS_CACHE_DIR")
    if root:
        path = Path(root)
    else:
        base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
        path = Path(base) / "dynsys"
    path = path / "kernels"
    path.mkdir(mode=0o700, parents=True, exist_ok=True)
    if hasattr(os, "geteuid"):  # POSIX owners and modes
        info = path.stat()
        if info.st_uid != os.geteuid() or info.st_mode & 0o022:
            who = (f"owned by uid {info.st_uid}, not by you (uid {os.geteuid()})"
                   if info.st_uid != os.geteuid()
                   else f"writable by group or others (mode {info.st_mode & 0o7777:o})")
            raise UnsafeKernelError(
                f"refusing to use the kernel cache {path}: it is {who}, and whoever can write "
                "there can run code as you; make it yours and private (chmod 700) or set "
                "DYNSYS_CACHE_DIR to a private directory")
    return path


#: smallest dimension whose tangent dynamics (Lyapunov spectra, Poincaré-map Jacobians) runs on
#: the run-time kernel :attr:`CompiledModel.tangent` (``k`` vectors, J applied from its
#: structural non-zeros) instead of a generated variational system of ``n + n^2 + 1``
#: equations, whose code and compile time grow as ``n^3``.  Measured on Lorenz-96, full
#: spectrum, T = 200, RK4, warm: the generated system with its fused straight-line loops is
#: faster up to n = 6 (Lorenz, T = 1000: 7.3 vs 49 ms; n = 4: 4.6 vs 26 ms; n = 6: 9.3 vs
#: 47 ms), the run-time kernel above, where the generated system ran in the generic loop
#: (n = 7: 38 vs 138 ms; n = 10: 64 vs 253 ms), and it compiles in a fraction of the time.
RUNTIME_TANGENT_MIN_DIM = 7

#: largest state dimension whose module carries a straight-line ``rk4_step`` (larger ones get
#: ``pass``: its text grows as 4 n lines and only the fused Lyapunov loops of flows of at most
#: :data:`dynsys.analysis.lyapunov.spectrum._FUSED_MAX_DIM` = 6 states and of their variational
#: systems
#: use it)
STRAIGHT_LINE_MAX_DIM = 6 + 6 * 6 + 1  # a flow of 6 states with its variational system

#: largest kernel (statements after common-subexpression elimination) written out
#: straight-line; a model of more than :data:`STRAIGHT_LINE_MAX_DIM` states with a larger one
#: runs every kernel on a tape (:mod:`dynsys.core.tape`), whose compile time does not depend on
#: the model's size.  Smaller models (and the variational systems of flows of up to 6 states,
#: which the fused Lyapunov loops need straight-line) are always written out.
#: Straight-line compile time grows faster than linearly (Lorenz-96 right-hand sides: 250
#: statements 44 s, 500 statements 138 s), see ``benchmarks/bench_scale.py``
STRAIGHT_LINE_MAX_STATEMENTS = 200


def _model_key(model: Model) -> str:
    parts = [
        CODEGEN_VERSION,
        _TEMPLATE_HASH,  # a changed template gets a new file, never a refusal of the old one
        f"{STRAIGHT_LINE_MAX_STATEMENTS} {STRAIGHT_LINE_MAX_DIM}",  # which of the two layouts
        model.kind,
        sp.srepr(model.time),
        sp.srepr(tuple(model.state_symbols)),
        sp.srepr(tuple(model.param_symbols)),
        sp.srepr(tuple(model.equations)),
        sp.srepr(tuple(e for _, e in model.observables)),
    ]
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:24]


def _model_source(model: Model, key: str) -> str:
    n, m = model.dim, len(model.parameters)
    subs: dict[sp.Symbol, sp.Symbol] = {model.time: sp.Symbol("t")}
    unpack = []
    for i, s in enumerate(model.state_symbols):
        subs[s] = sp.Symbol(f"_y{i}")
        unpack.append(f"_y{i} = y[{i}]")
    for k, s in enumerate(model.param_symbols):
        subs[s] = sp.Symbol(f"_p{k}")
        unpack.append(f"_p{k} = p[{k}]")
    obs = [e for _, e in model.observables]
    entries = model.jacobian_entries
    rows = [i for i, _, _ in entries]
    cols = [j for _, j, _ in entries]
    rhs = _eliminate("rhs", "RHS_SIG", list(enumerate(model.equations)), (n,), subs)
    jsp = _eliminate("jsp", "RHS_SIG", [(e, d) for e, (_, _, d) in enumerate(entries)],
                     (len(entries),), subs)
    dfdp = _eliminate("dfdp", "MAT_SIG", [(i * m + k, d) for i, k, d in
                                          model.param_jacobian_entries], (n, m), subs)
    ob = _eliminate("obs", "RHS_SIG", list(enumerate(obs)), (len(obs),), subs)
    header = f'"""Kernels generated by dynsys (codegen v{CODEGEN_VERSION}); key {key}."""\n'
    header += _IMPORTS + "\n"
    pattern = (f"_JAC_ROWS = ({''.join(f'{r}, ' for r in rows)})\n"
               f"_JAC_COLS = ({''.join(f'{c}, ' for c in cols)})\n")
    if (n > STRAIGHT_LINE_MAX_DIM
            and max(k.statements for k in (rhs, jsp, dfdp, ob)) > STRAIGHT_LINE_MAX_STATEMENTS):
        syms = {sp.Symbol(f"_y{i}"): i for i in range(n)}
        pars = {sp.Symbol(f"_p{k}"): k for k in range(m)}
        jac = _Kernel("jac", "MAT_SIG", (n, n), jsp.reps,
                      [(rows[e] * n + cols[e], d) for e, d in jsp.outputs])
        tapes = tuple(build_tape(k.reps, k.outputs, math.prod(k.shape), syms, pars,
                                 sp.Symbol("t")).as_tuple() for k in (rhs, jac, dfdp, ob, jsp))
        return (header + f"_DIM = {n}\n" + pattern + f"_TAPES = {tapes!r}\n\n"
                + _TAPE_TEMPLATE + "\n\n" + _TEMPLATE)
    sparse = _function_source(jsp, unpack)
    straight = _function_source(rhs, unpack)
    funcs = [
        straight,
        _dense_source(sparse, rows, cols, n),
        _function_source(dfdp, unpack),
        _function_source(ob, unpack),
        sparse,
        _step_source(straight, n) if n <= STRAIGHT_LINE_MAX_DIM
        else "def rk4_step(t, h, y, p, out):\n    pass\n",
    ]
    return header + "\n\n".join(funcs) + f"\n\n_DIM = {n}\n" + pattern + "\n" + _TEMPLATE


#: The temporaries of writes of kernel modules: ``.dynsys_kernels_<key>.py.<pid>.tmp.py``
#: (:func:`~dynsys.core.outputs.write_atomic`) and ``dynsys_kernels_<key>.<pid>.tmp`` (as
#: earlier versions of dynsys named them).
_TEMPORARY = re.compile(r"\.dynsys_kernels_[0-9a-f]+\.py\.([0-9]{1,9})\.tmp\.py"
                        r"|dynsys_kernels_[0-9a-f]+\.([0-9]{1,9})\.tmp")


def _write_module(path: Path, source: str) -> None:
    """Write ``source`` to ``path`` atomically (a temporary renamed over it, removed if the
    write fails), after removing the temporaries that dead processes left in its directory.

    Raises
    ------
    OSError
        If the module cannot be written (a full disk, say), naming it and the remedies.
    """
    remove_dead(path.parent, _TEMPORARY)  # of every key; write_atomic removes only its own
    try:
        write_atomic(path, lambda tmp: tmp.write_text(source, encoding="utf-8"))
    except OSError as exc:
        raise OSError(exc.errno, f"cannot write the kernel module {path}: {exc.strerror or exc} "
                      "(free space there, or set DYNSYS_CACHE_DIR to another directory)"
                      ) from None


def load_generated_module(key: str, make_source: Callable[[], str]) -> ModuleType:
    """Import the generated module ``key`` from the cache, writing it first if absent.

    ``make_source()`` is only called on a cache miss.  Files are written
    atomically, so concurrent processes may share the cache.  The source is checked
    with :func:`verify_kernel_source` before it is written and, read back from the
    cache, before it is executed; what runs is the checked text itself (no bytecode
    cache is used).  A cached module is read as a regular file of at most
    :data:`~dynsys.core.limits.MAX_KERNEL_MODULE_BYTES` bytes, opened without blocking
    (:func:`~dynsys.core.safe_read.read_regular_file`; a symbolic link is followed and
    what it points at is checked).

    Raises
    ------
    UnsafeKernelError
        If the cache directory is not private (:func:`cache_dir`), or the cached file is
        not a regular file, is too large, or is not of the generated form, or a new source
        is not; the message names the file (delete it to regenerate).
    OSError
        If a new module cannot be written; no temporary file is left.
    """
    global _builds
    if not re.fullmatch(r"[0-9a-f]{8,64}", key):
        raise ValueError(f"a kernel key is a hexadecimal hash, got {key!r:.80}")
    name = f"dynsys_kernels_{key}"
    if name in sys.modules:
        return sys.modules[name]
    path = cache_dir() / f"{name}.py"
    if path.exists():
        try:
            data = read_regular_file(path, "MAX_KERNEL_MODULE_BYTES", UnsafeKernelError)
        except ValueError as exc:  # UnsafeKernelError, or a LimitError for its size
            raise UnsafeKernelError(f"refusing to load the cached kernel module {exc} (delete "
                                    "it to regenerate)") from None
        try:
            source = data.decode("utf-8")
            verify_kernel_source(source)
        except (UnsafeKernelError, UnicodeDecodeError) as exc:
            raise UnsafeKernelError(
                f"refusing to load the cached kernel module {path}: {exc}; it was not written "
                "by this version of dynsys or has been modified (delete it to regenerate)"
            ) from None
    else:
        compile_notice()  # a new model: its kernels are generated and compiled now
        source = make_source()
        verify_kernel_source(source)
        _write_module(path, source)
    module = ModuleType(name)
    module.__file__ = str(path)
    code = compile(source, str(path), "exec", dont_inherit=True)
    sys.modules[name] = module
    try:
        exec(code, module.__dict__)  # the very source that passed verify_kernel_source
    except Exception:
        del sys.modules[name]
        raise
    _builds += 1
    return module


@numba.njit(types.void(RHS_TYPE, types.float64, types.float64[:, ::1], types.float64[::1],
                       types.float64[:, ::1]), cache=True)
def _eval_vec(f, t, ys, p, out):  # pragma: no cover - compiled
    for i in range(ys.shape[0]):
        f(t, ys[i], p, out[i])


@numba.njit(types.void(MAT_TYPE, types.float64, types.float64[:, ::1], types.float64[::1],
                       types.float64[:, :, ::1]), cache=True)
def _eval_mat(f, t, ys, p, out):  # pragma: no cover - compiled
    for i in range(ys.shape[0]):
        f(t, ys[i], p, out[i])


@dataclass(frozen=True, eq=False)
class CompiledModel:
    """The compiled kernels of a model.

    Attributes
    ----------
    rhs, jac, dfdp, obs
        numba ``cfunc`` objects with the signatures described in
        :mod:`dynsys.core.compile`; pass them to compiled code typed with
        :data:`RHS_TYPE` / :data:`MAT_TYPE`.
    dim, n_params, n_obs
        Sizes of the state, parameter and observable vectors.
    key
        Hash of the expressions that keys the disk cache.
    rk4_run, lyapunov_rk4
        The module's fixed-template loops inlining its straight-line ``rk4_step`` (compiled
        lazily on their first call, then cached on disk): RK4 integration of the system in
        place, and (meaningful for a variational system with accumulator) the
        Benettin/QR loop by RK4; used by :func:`dynsys.analysis.lyapunov.spectrum.lyapunov_spectrum`
        for the transient and the tangent phase of one trajectory.
    """

    rhs: object
    jac: object
    dfdp: object
    obs: object
    dim: int
    n_params: int
    n_obs: int
    key: str
    rk4_run: object = None
    lyapunov_rk4: object = None
    jsp: object = None
    jac_rows: np.ndarray | None = None
    jac_cols: np.ndarray | None = None
    _module: ModuleType | None = None

    @property
    def nnz(self) -> int:
        """Number of structural non-zeros of the Jacobian (the length of ``jsp``'s output)."""
        return 0 if self.jac_rows is None else int(self.jac_rows.size)

    @property
    def tangent(self) -> object:
        r"""The tangent-system kernel with ``k`` vectors at run time (a ``cfunc`` of
        :data:`RHS_SIG`, compiled on first use and cached on disk): for
        ``Y = [y, Q, s]`` with ``Q`` an ``n × k`` matrix stored row-major after ``y`` and an
        optional accumulator ``s``, ``out = [f(t, y), J(t, y) Q, tr J(t, y)]``.  ``J Q`` is
        formed from the ``nnz`` structural non-zeros, :math:`O(\mathrm{nnz}\,k)` a call;
        ``k`` is read from ``Y.size`` (``n k`` or ``n k + 1`` after ``y``).  It calls the
        kernels through their pointers, so numba compiles it in each process (about 0.3 s,
        whatever the model's size) and caches nothing."""
        return self._template_kernel("tangent")

    @property
    def sensitivity(self) -> object:
        r"""The tangent-system kernel with a parameter sensitivity (a ``cfunc`` of
        :data:`RHS_SIG`, compiled on first use in each process, like :attr:`tangent`): for
        ``Y = [y, Q]`` with ``Q`` an ``n × k`` matrix stored row-major and the parameter
        vector extended by a direction, ``p = [p (n_params), e (n_params)]``,

        .. math:: \dot y = f(y; p), \qquad \dot Q = J(y)\,Q + (f_p(y)\,e)\,u_k^{\mathsf T},

        (:math:`u_k` the last unit vector): the first ``k - 1`` columns are tangent vectors and
        the last one is :math:`w = \partial y/\partial p \cdot e`, which obeys
        :math:`\dot w = J w + f_p e` from :math:`w(0) = 0` [Hairer, Nørsett & Wanner,
        *Solving Ordinary Differential Equations I*, 2nd ed. (Springer, 1993), sec. I.14].
        ``f_p e`` is formed from the dense ``dfdp`` kernel, :math:`O(n\,n_{params})` a
        call.  The kernel trusts the sizes of ``Y`` and ``p``; its callers build them."""
        return self._template_kernel("sensitivity")

    def _template_kernel(self, name: str) -> object:
        """The module's template function ``name`` compiled to a ``cfunc`` (memoised on the
        module)."""
        mod = self._module
        if mod is None:
            raise ValueError("these kernels were built without their module")
        attr = f"_{name}_cfunc"
        with _lock:
            kernel = mod.__dict__.get(attr)
            if kernel is None:
                kernel = numba.cfunc(RHS_SIG, error_model="numpy")(getattr(mod, name))
                setattr(mod, attr, kernel)
        return kernel

    def eval_jsp(self, t: float, y: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Evaluate the structural non-zeros of ``∂f/∂y`` (order of ``jac_rows``,
        ``jac_cols``): shape ``(nnz,)`` or ``(k, nnz)``."""
        ys, pv, single = self._batch(y, p)
        out = np.empty((ys.shape[0], self.nnz))
        _eval_vec(self.jsp, float(t), ys, pv, out)
        return out[0] if single else out

    def eval_jac_sparse(self, t: float, y: np.ndarray, p: np.ndarray) -> Any:
        """``∂f/∂y`` at one state as a :class:`scipy.sparse.csr_array` of its structural
        non-zeros (``nnz`` entries, never an ``n × n`` array)."""
        from scipy import sparse

        vals = self.eval_jsp(t, np.asarray(y, dtype=np.float64).reshape(self.dim), p)
        return sparse.csr_array((vals, (self.jac_rows, self.jac_cols)),
                                shape=(self.dim, self.dim))

    def _batch(self, y: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
        """Validate shapes before they reach the kernels (which do no bounds checks)."""
        ys = np.ascontiguousarray(y, dtype=np.float64)
        pv = np.ascontiguousarray(p, dtype=np.float64)
        if ys.ndim not in (1, 2) or ys.shape[-1] != self.dim:
            raise ValueError(f"states must have shape ({self.dim},) or (k, {self.dim}), "
                             f"got {ys.shape}")
        if pv.shape != (self.n_params,):
            raise ValueError(f"parameters must have shape ({self.n_params},), got {pv.shape}")
        return np.atleast_2d(ys), pv, ys.ndim == 1

    def eval_rhs(self, t: float, y: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Evaluate ``f(t, y; p)`` for one state ``(dim,)`` or a batch ``(k, dim)``."""
        ys, pv, single = self._batch(y, p)
        out = np.empty((ys.shape[0], self.dim))
        _eval_vec(self.rhs, float(t), ys, pv, out)
        return out[0] if single else out

    def eval_jac(self, t: float, y: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Evaluate ``∂f/∂y``: shape ``(dim, dim)`` or ``(k, dim, dim)``."""
        ys, pv, single = self._batch(y, p)
        out = np.empty((ys.shape[0], self.dim, self.dim))
        _eval_mat(self.jac, float(t), ys, pv, out)
        return out[0] if single else out

    def eval_dfdp(self, t: float, y: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Evaluate ``∂f/∂p``: shape ``(dim, n_params)`` or ``(k, dim, n_params)``."""
        ys, pv, single = self._batch(y, p)
        out = np.empty((ys.shape[0], self.dim, self.n_params))
        _eval_mat(self.dfdp, float(t), ys, pv, out)
        return out[0] if single else out

    def eval_obs(self, t: float, y: np.ndarray, p: np.ndarray) -> np.ndarray:
        """Evaluate the observables: shape ``(n_obs,)`` or ``(k, n_obs)``."""
        ys, pv, single = self._batch(y, p)
        out = np.empty((ys.shape[0], self.n_obs))
        _eval_vec(self.obs, float(t), ys, pv, out)
        return out[0] if single else out


def _check_tapes(mod: ModuleType, model: Model, key: str) -> None:
    """Refuse a tape module whose tapes index outside the model's arrays (a modified cache
    file): rhs, jac, dfdp, obs, jsp write ``n``, ``n²``, ``n m``, ``n_obs`` and ``nnz``
    outputs from ``y`` (``n``) and ``p`` (``m``)."""
    n, m, nnz = model.dim, len(model.parameters), len(mod._JAC_ROWS)
    sizes = (n, n * n, n * m, len(model.observables), nnz)
    try:
        if len(mod._TAPES) != 5:
            raise ValueError("five tapes expected")
        for (op, a, b, dst, consts, (n_reg, n_out)), size in zip(mod._TAPES, sizes):
            if n_out != size:
                raise ValueError(f"a tape writes {n_out} outputs, not {size}")
            check_tape(op, a, b, dst, consts, n_reg, n_out, n, m)
    except (ValueError, TypeError) as exc:
        raise UnsafeKernelError(f"refusing the kernel module {mod.__file__}: {exc}; it was not "
                                "written by this version of dynsys or has been modified (delete "
                                "it to regenerate)") from None


def compile_model(model: Model) -> CompiledModel:
    """Compiled kernels for ``model`` (memoised in-process and cached on disk).

    Models with identical expressions share kernels, whatever their default
    parameter values or metadata.
    """
    key = _model_key(model)
    with _lock:
        if key not in _loaded:
            mod = load_generated_module(key, lambda: _model_source(model, key))
            if mod._DIM != model.dim:
                raise UnsafeKernelError(
                    f"the kernel module {mod.__file__} declares dimension {mod._DIM}, not the "
                    f"model's {model.dim}; it was not written by this version of dynsys or "
                    "has been modified (delete it to regenerate)")
            tape = hasattr(mod, "_TAPES")
            if tape:
                _check_tapes(mod, model, key)
            _loaded[key] = CompiledModel(
                rhs=mod.rhs, jac=mod.jac, dfdp=mod.dfdp, obs=mod.obs,
                dim=model.dim, n_params=len(model.parameters),
                n_obs=len(model.observables), key=key,
                # a tape module's rk4_step is a stub: its fused loops must never run
                rk4_run=None if tape else mod.rk4_run,
                lyapunov_rk4=None if tape else mod.lyapunov_rk4, jsp=mod.jsp, jac_rows=mod._ROWS,
                jac_cols=mod._COLS, _module=mod,
            )
        return _loaded[key]
