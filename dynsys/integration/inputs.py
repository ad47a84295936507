"""Checks of what Python callers pass to the integrators and the analyses built on them.

Everything here runs before any compiled code, so bad input fails with a clear ``ValueError``,
``TypeError``, :class:`~dynsys.core.validate.ModelError` or
:class:`~dynsys.core.limits.LimitError` instead of a crash or a silent overrun:

* :func:`batch_inputs` validates initial conditions and parameters and broadcasts them to a
  batch ``(k, dim)``, ``(k, n_params)``;
* :func:`positive` and :func:`non_negative` check scalar options (steps, tolerances, times);
* :func:`check_span` and :func:`check_iterations` bound the work a run may request
  (:mod:`dynsys.core.limits`);
* :func:`check_backend` checks the ``backend`` argument (:data:`BACKENDS`) of the integrators and
  analyses: the compiled engine, or SciPy as its independent check;
* :func:`check_array` checks a work array handed to a compiled kernel, and
  :func:`python_entry` builds the checked public face of a compiled kernel (the low-level API
  of :mod:`dynsys.integration.steps` and :func:`dynsys.analysis.lyapunov.kernels.gram_schmidt`).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
from numba.extending import overload

from dynsys.core import limits
from dynsys.core.model import Model
from dynsys.core.validate import ModelError, check_box

__all__ = [
    "BACKENDS",
    "batch_inputs",
    "check_array",
    "check_backend",
    "check_box",
    "check_iterations",
    "check_span",
    "non_negative",
    "positive",
    "python_entry",
]


def batch_inputs(
    model: Model,
    y0: Any,
    params: Mapping[str, Any] | Sequence[float] | np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, bool]:
    """Validate and broadcast initial conditions and parameters to a batch.

    Parameters
    ----------
    model
        The model.
    y0
        One state ``(dim,)`` (or a ``name -> value`` mapping) or a batch ``(k, dim)``.
    params
        ``None`` (defaults); a mapping ``name -> value`` where values may be
        scalars or 1-D arrays of a common length ``k`` (a parameter sweep);
        a vector in model order; or an array ``(k, n_params)``.

    Returns
    -------
    y0, p, single
        C-contiguous float64 arrays ``(k, dim)`` and ``(k, n_params)`` and
        whether a single trajectory was requested (both inputs unbatched).

    Raises
    ------
    ModelError
        Wrong shapes, non-finite states, unknown or invalid parameters, or
        batch sizes that do not broadcast.
    """
    if not isinstance(model, Model):
        raise TypeError(f"expected a dynsys Model, got {type(model).__name__}")
    y = model.state_vector(y0)
    if y.ndim > 2:
        raise ModelError(f"y0 must have shape (dim,) or (k, dim), got {y.shape}")
    y_single = y.ndim == 1
    y = np.atleast_2d(y)
    if params is None or (isinstance(params, Mapping)
                          and all(np.ndim(v) == 0 for v in params.values())):
        pm = model.param_vector(params)[None, :]
        p_single = True
    elif isinstance(params, Mapping):
        lengths = {np.size(v) for v in params.values() if np.ndim(v) > 0}
        if len(lengths) != 1 or any(np.ndim(v) > 1 for v in params.values()):
            raise ModelError(
                "parameter arrays in a mapping must be 1-D and of one common length, got "
                + ", ".join(f"{k}: shape {np.shape(v)}" for k, v in params.items())
            )
        kp = lengths.pop()
        cols = {k: np.broadcast_to(np.asarray(v, dtype=float), (kp,)) for k, v in params.items()}
        pm = np.array([model.param_vector({k: c[i] for k, c in cols.items()}) for i in range(kp)])
        p_single = False
    else:
        arr = np.asarray(params, dtype=float)
        if arr.ndim <= 1:
            pm = model.param_vector(arr)[None, :]
            p_single = True
        elif arr.ndim == 2:
            pm = np.array([model.param_vector(row) for row in arr]).reshape(
                arr.shape[0], len(model.parameters))
            p_single = False
        else:
            raise ModelError(f"params array must be (n_params,) or (k, n_params), got {arr.shape}")
    ky, kp = y.shape[0], pm.shape[0]
    if ky != kp and 1 not in (ky, kp):
        raise ModelError(f"cannot broadcast {ky} initial conditions against {kp} parameter points")
    k = max(ky, kp)
    y = np.array(np.broadcast_to(y, (k, model.dim)), dtype=np.float64, order="C")
    pm = np.array(np.broadcast_to(pm, (k, len(model.parameters))), dtype=np.float64, order="C")
    return y, pm, y_single and p_single


def _finite(name: str, value: Any, *, positive: bool) -> float:
    """``value`` as a finite float, ``> 0`` if ``positive`` else ``>= 0``, or ``ValueError``."""
    word = "positive" if positive else "non-negative"
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a {word} number, got {value!r}") from None
    if not (math.isfinite(x) and (x > 0 if positive else x >= 0)):
        raise ValueError(f"{name} must be {word} and finite, got {value!r}")
    return x


def positive(name: str, value: Any) -> float:
    """``value`` as a finite float ``> 0``, or ``ValueError`` naming ``name``."""
    return _finite(name, value, positive=True)


def non_negative(name: str, value: Any) -> float:
    """``value`` as a finite float ``>= 0``, or ``ValueError`` naming ``name``."""
    return _finite(name, value, positive=False)


#: Engines behind the one interface: ``"numba"`` (the compiled kernels, default) and ``"scipy"``
#: (:func:`scipy.integrate.solve_ivp` and :func:`scipy.optimize.root` on the model's NumPy
#: callables; see :mod:`dynsys.integration.scipy_drivers`).
BACKENDS = ("numba", "scipy")


def check_backend(backend: Any, model: Model | None = None) -> str:
    """The name of the backend ``backend``: one of :data:`BACKENDS`, given by name or as the
    backend object (:data:`~dynsys.integration.backends.NUMBA`,
    :data:`~dynsys.integration.backends.SCIPY`), else ``ValueError`` listing them.

    With ``model`` given, the run needs a flow on the SciPy backend (it integrates with
    :func:`scipy.integrate.solve_ivp`; maps iterate on the compiled engine only).
    """
    # NUMBA and SCIPY are known by their class's module: this layer sits below
    # dynsys.integration.backends (whose numba engine runs the steps checked here)
    if type(backend).__module__ == "dynsys.integration.backends":
        backend = getattr(backend, "name", backend)
    if not isinstance(backend, str) or backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)}")
    if backend == "scipy" and model is not None and model.kind != "ode":
        raise ValueError(f"backend='scipy' integrates flows with solve_ivp; {model.name!r} is a "
                         "map, use backend='numba'")
    return backend


def check_span(span: float, dt: float | None = None, what: str = "integration") -> float:
    """A requested time span, checked before any work starts.

    Parameters
    ----------
    span
        Length of the run (``t1 - t0``; ``T + transient`` for a Lyapunov spectrum).
    dt
        The fixed step of the run (positive), or ``None`` for an adaptive one.
    what
        Name of the run for the messages.

    Returns
    -------
    float
        ``span``.

    Raises
    ------
    ValueError
        A span that is not finite and ``>= 0``; a :class:`~dynsys.core.limits.LimitError`
        when a fixed step would cost more than :data:`~dynsys.core.limits.MAX_STEPS` steps
        (:func:`~dynsys.core.limits.check_steps`) or an adaptive span exceeds
        :data:`~dynsys.core.limits.MAX_SPAN`.
    """
    x = non_negative(f"{what}: time span", span)
    if dt is not None:
        limits.check_steps(x, dt, what)
    elif x > limits.MAX_SPAN:
        raise limits.LimitError(
            f"{what}: a time span of {x:.10g} exceeds the limit of {limits.MAX_SPAN:g} time units "
            "of an adaptive run (dynsys.core.limits.MAX_SPAN)"
        )
    return x


def check_iterations(n: Any, transient: Any = 0, *, minimum: int = 1) -> tuple[int, int]:
    """``(n, transient)`` iteration counts of a map run: integers (``n >= minimum``,
    ``transient >= 0``) costing at most :data:`~dynsys.core.limits.MAX_STEPS` iterations together.

    Raises ``TypeError`` for a non-integer, :class:`~dynsys.core.limits.LimitError` otherwise.
    """
    n = limits.check_count("iterations", n, limits.MAX_STEPS, minimum=minimum)
    transient = limits.check_count("transient iterations", transient, limits.MAX_STEPS)
    limits.check_count("iterations including the transient", n + transient, limits.MAX_STEPS)
    return n, transient


def check_array(name: str, a: Any, shape: tuple[int, ...], *, min_rows: bool = False) -> None:
    """``a`` must be a C-contiguous float64 array of ``shape`` (``min_rows``: at least
    ``shape[0]`` rows), as the compiled kernels index it without bounds checks."""
    if not (isinstance(a, np.ndarray) and a.dtype == np.float64 and a.flags.c_contiguous):
        raise TypeError(f"{name} must be a C-contiguous float64 array, got "
                        f"{getattr(a, 'dtype', type(a).__name__)}")
    if min_rows:
        ok = a.ndim == len(shape) and a.shape[0] >= shape[0] and a.shape[1:] == shape[1:]
        want = f"({', '.join([f'>= {shape[0]}', *map(str, shape[1:])])})"
    else:
        ok = a.shape == shape
        want = str(shape)
    if not ok:
        raise ValueError(f"{name} must have shape {want}, got {a.shape}")


def python_entry(kernel: Any, check: Callable[..., tuple]) -> Callable[..., Any]:
    """The public face of a compiled ``kernel``: from Python, ``check`` the arguments (and
    unwrap the model) before the call; in numba code, an overload that calls the kernel."""

    def entry(*args: Any, **kwargs: Any) -> Any:
        return kernel(*check(*args, **kwargs))

    functools.update_wrapper(entry, kernel.py_func)
    entry.__name__ = entry.__qualname__ = kernel.__name__.lstrip("_")

    def resolve(*args: Any) -> Callable[..., Any]:
        def impl(*args: Any) -> Any:  # pragma: no cover - compiled
            return kernel(*args)

        return impl

    overload(entry, jit_options={"_nrt": False})(resolve)
    return entry
