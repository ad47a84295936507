r"""Batched compiled integrators for flows and maps.

Two one-step methods for :math:`\dot y = f(t, y; p)`, both compiled with numba
once for every model (the model's kernels are first-class arguments typed
:data:`~dynsys.core.compile.RHS_TYPE`, so nothing is recompiled per model or per
parameter value, and everything is loaded from numba's disk cache by later
processes):

``"rk4"``
    The classical fourth-order Runge–Kutta method with a fixed step ``dt`` (the
    method of Tarama *et al.*, who used :math:`\delta t = 10^{-4}`).  Between
    steps the solution is interpolated by the cubic Hermite polynomial through
    :math:`y_n, f_n, y_{n+1}, f_{n+1}` (local error :math:`O(h^4)`, matching the
    global order), used for events and off-grid output times.
``"dopri5"``
    The embedded Dormand–Prince 5(4) pair [DP80]_ with local extrapolation, the
    FSAL property, PI step-size control [HNW]_ (section II.4 and IV.2,
    :math:`\beta = 0.04`) and the free fourth-order dense output of Shampine
    [HNW]_ (section II.6).  The error norm is

    .. math::

        \mathrm{err} = \sqrt{\frac1n \sum_i
        \left(\frac{\hat e_i}{\mathrm{atol} + \mathrm{rtol}\max(|y_i|, |y_i^{new}|)}\right)^2},

    and a step is accepted when :math:`\mathrm{err}\le 1`.

Maps :math:`y_{n+1} = f(n, y_n; p)` are iterated by :func:`iterate`.

Every trajectory of a batch (initial conditions × parameter points) runs in a
``prange`` loop of a ``parallel=True`` cached function, i.e. on all cores.

Divergence is never silent: a trajectory whose state becomes non-finite, leaves
``max|y_i| <= bound``, or whose adaptive step size underflows (finite-time blow
up) stops; its ``status`` says why and all later samples are NaN.

Low-level API for numba code (stable)
-------------------------------------
:func:`rk4_step`, :func:`dopri5_step`, :func:`dopri5_dense`, :func:`hermite_dense`,
:func:`interpolate`, :func:`error_norm`, :func:`initial_step`, :func:`accept_step` (one
accepted step of either method, with step-size control) and :func:`advance` (integrate to a
time) are the building blocks of the integrators, for use inside other numba code, where each
compiles to the kernel itself.  Called from Python they first check the shapes of their
arguments (the kernels do no bounds checks, so a short work array would be written past its
end) and take the :class:`~dynsys.core.model.Model` (or its
:class:`~dynsys.core.compile.CompiledModel`) in place of the kernel ``f``, whose sizes the check
needs.  Work arrays are passed in so nothing is allocated per step.  :func:`check_state` is
compiled and safe for any shape.  The method codes are :data:`RK4` and :data:`DOPRI5`.  The
trajectory drivers (events, output times, batches) are private: :func:`integrate` and
:func:`iterate` are their checked entry points.

Requested work is bounded before it starts: a fixed-step run costs at most
:data:`dynsys.core.limits.MAX_STEPS` steps, an adaptive one spans at most
:data:`~dynsys.core.limits.MAX_SPAN` time units and takes at most ``max_steps`` steps (default
:data:`~dynsys.core.limits.DEFAULT_MAX_STEPS`), and a map run at most
:data:`~dynsys.core.limits.MAX_STEPS` iterations (:func:`check_span`).

References
----------
.. [DP80] J. R. Dormand and P. J. Prince, "A family of embedded Runge-Kutta
   formulae", *J. Comput. Appl. Math.* 6, 19-26 (1980).
.. [HNW] E. Hairer, S. P. Nørsett and G. Wanner, *Solving Ordinary Differential
   Equations I: Nonstiff Problems*, 2nd ed., Springer (1993).
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numba
import numpy as np
from numba import prange, types
from numba.extending import overload

from dynsys.core import limits
from dynsys.core.compile import RHS_TYPE, CompiledModel
from dynsys.core.model import Model, ModelError
from dynsys.integration.events import Event, EventArrays, event_arrays

if TYPE_CHECKING:
    import xarray

__all__ = [
    "DIVERGED",
    "DOPRI5",
    "LEFT_BOUND",
    "MAX_STEPS",
    "RK4",
    "STATUS_MESSAGES",
    "SUCCESS",
    "TERMINAL_EVENT",
    "Trajectory",
    "accept_step",
    "advance",
    "batch_inputs",
    "check_iterations",
    "check_span",
    "check_state",
    "dopri5_dense",
    "dopri5_step",
    "error_norm",
    "hermite_dense",
    "initial_step",
    "integrate",
    "interpolate",
    "iterate",
    "provenance",
    "rk4_step",
]

# ------------------------------------------------------------------ constants
#: method codes of the compiled API
RK4 = 0
DOPRI5 = 1
_METHODS = {"rk4": RK4, "dopri5": DOPRI5}

#: status codes (``>= 0`` is success)
SUCCESS = 0
TERMINAL_EVENT = 1
DIVERGED = -1
LEFT_BOUND = -2
MAX_STEPS = -3
STATUS_MESSAGES = {
    SUCCESS: "success: reached the end of the time span",
    TERMINAL_EVENT: "success: a terminal event occurred",
    DIVERGED: "diverged: non-finite state or step-size underflow (finite-time blow-up)",
    LEFT_BOUND: "diverged: the state left the bound max|y_i| <= bound",
    MAX_STEPS: "failed: maximum number of steps reached",
}


_EPS = np.finfo(np.float64).eps

# Dormand-Prince 5(4) tableau [DP80]; E = b - b_hat (error weights), D = dense output.
_C2, _C3, _C4, _C5 = 1.0 / 5.0, 3.0 / 10.0, 4.0 / 5.0, 8.0 / 9.0
_A21 = 1.0 / 5.0
_A31, _A32 = 3.0 / 40.0, 9.0 / 40.0
_A41, _A42, _A43 = 44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0
_A51, _A52, _A53, _A54 = 19372.0 / 6561.0, -25360.0 / 2187.0, 64448.0 / 6561.0, -212.0 / 729.0
_A61, _A62, _A63 = 9017.0 / 3168.0, -355.0 / 33.0, 46732.0 / 5247.0
_A64, _A65 = 49.0 / 176.0, -5103.0 / 18656.0
_B1, _B3, _B4, _B5, _B6 = 35.0 / 384.0, 500.0 / 1113.0, 125.0 / 192.0, -2187.0 / 6784.0, 11.0 / 84.0
_E1, _E3, _E4 = 71.0 / 57600.0, -71.0 / 16695.0, 71.0 / 1920.0
_E5, _E6, _E7 = -17253.0 / 339200.0, 22.0 / 525.0, -1.0 / 40.0
_D1, _D3 = -12715105075.0 / 11282082432.0, 87487479700.0 / 32700410799.0
_D4, _D5 = -10690763975.0 / 1880347072.0, 701980252875.0 / 199316789632.0
_D6, _D7 = -1453857185.0 / 822651844.0, 69997945.0 / 29380423.0

# PI controller [HNW, IV.2]: exponents, safety factor, step ratio limits.
_EXPO1 = 0.2 - 0.04 * 0.75
_BETA = 0.04
_SAFE = 0.9
_FAC_MIN = 0.2  # hnew >= 0.2 h
_FAC_MAX = 10.0  # hnew <= 10 h

# ------------------------------------------------------------- numba types
_f8 = types.float64
_i8 = types.int64
_b1 = types.boolean
_A1 = types.float64[::1]
_A2 = types.float64[:, ::1]
_A3 = types.float64[:, :, ::1]
_A4 = types.float64[:, :, :, ::1]
_I1 = types.int64[::1]
_I2 = types.int64[:, ::1]
_JIT = {"cache": True, "error_model": "numpy", "nogil": True}
# Functions that never allocate are compiled without NRT reference counting: otherwise every
# call increfs/decrefs each array argument atomically, which costs ~4x the work of an RK4
# step of a small system (measured: 107 -> 34 ns per Lorenz step).
_NOALLOC = {**_JIT, "_nrt": False}


# ------------------------------------------------------------ single steps
@numba.njit(types.void(RHS_TYPE, _f8, _A1, _f8, _A1, _A2, _A1), **_NOALLOC)
def _rk4_stages(f, t, y, h, p, k, y_out):  # pragma: no cover - compiled
    """Stages 2-4 of a classical RK4 step: rows 1-3 of ``k`` from row 0 = :math:`f(t, y)`.

    ``y_out`` is used as scratch.  Shared by :func:`rk4_step` and :func:`_advance_rk4`.
    """
    h2 = 0.5 * h
    for i in range(y.size):
        y_out[i] = y[i] + h2 * k[0, i]
    f(t + h2, y_out, p, k[1])
    for i in range(y.size):
        y_out[i] = y[i] + h2 * k[1, i]
    f(t + h2, y_out, p, k[2])
    for i in range(y.size):
        y_out[i] = y[i] + h * k[2, i]
    f(t + h, y_out, p, k[3])


@numba.njit(types.void(RHS_TYPE, _f8, _A1, _f8, _A1, _A2, _A1), **_NOALLOC)
def _rk4_step(f, t, y, h, p, k, y_out):  # pragma: no cover - compiled
    r"""One classical RK4 step from ``(t, y)`` with step ``h``.

    ``k`` is a ``(5, n)`` work array whose row 0 must hold :math:`f(t, y)` on
    entry; on exit rows 1-3 hold the stages and row 4 holds
    :math:`f(t+h, y_{out})` (the next step's row 0).  4 evaluations of ``f``.
    """
    _rk4_stages(f, t, y, h, p, k, y_out)
    h6 = h / 6.0
    for i in range(y.size):
        y_out[i] = y[i] + h6 * (k[0, i] + 2.0 * (k[1, i] + k[2, i]) + k[3, i])
    f(t + h, y_out, p, k[4])


@numba.njit(types.void(RHS_TYPE, _f8, _A1, _f8, _A1, _A2, _A1, _A1), **_NOALLOC)
def _dopri5_step(f, t, y, h, p, k, y_out, y_err):  # pragma: no cover - compiled
    r"""One Dormand–Prince 5(4) step (not yet accepted or rejected).

    ``k`` is a ``(7, n)`` work array whose row 0 must hold :math:`f(t, y)`;
    on exit row 6 holds :math:`f(t+h, y_{out})` (FSAL), ``y_out`` the
    fifth-order solution and ``y_err`` the difference to the embedded
    fourth-order solution.  6 evaluations of ``f``.
    """
    n = y.size
    for i in range(n):
        y_out[i] = y[i] + h * _A21 * k[0, i]
    f(t + _C2 * h, y_out, p, k[1])
    for i in range(n):
        y_out[i] = y[i] + h * (_A31 * k[0, i] + _A32 * k[1, i])
    f(t + _C3 * h, y_out, p, k[2])
    for i in range(n):
        y_out[i] = y[i] + h * (_A41 * k[0, i] + _A42 * k[1, i] + _A43 * k[2, i])
    f(t + _C4 * h, y_out, p, k[3])
    for i in range(n):
        y_out[i] = y[i] + h * (_A51 * k[0, i] + _A52 * k[1, i] + _A53 * k[2, i]
                               + _A54 * k[3, i])
    f(t + _C5 * h, y_out, p, k[4])
    for i in range(n):
        y_out[i] = y[i] + h * (_A61 * k[0, i] + _A62 * k[1, i] + _A63 * k[2, i]
                               + _A64 * k[3, i] + _A65 * k[4, i])
    f(t + h, y_out, p, k[5])
    for i in range(n):
        y_out[i] = y[i] + h * (_B1 * k[0, i] + _B3 * k[2, i] + _B4 * k[3, i]
                               + _B5 * k[4, i] + _B6 * k[5, i])
    f(t + h, y_out, p, k[6])
    for i in range(n):
        y_err[i] = h * (_E1 * k[0, i] + _E3 * k[2, i] + _E4 * k[3, i] + _E5 * k[4, i]
                        + _E6 * k[5, i] + _E7 * k[6, i])


@numba.njit(types.void(_f8, _f8, _A1, _A1, _A2, _A1), **_NOALLOC)
def _dopri5_dense(theta, h, y, y_out, k, out):  # pragma: no cover - compiled
    r"""Dense output of an accepted :func:`dopri5_step` at :math:`t + \theta h`.

    The free fourth-order interpolant [HNW, II.6] (``contd5`` of Hairer's
    DOPRI5), :math:`0 \le \theta \le 1`:

    .. math::

        u(\theta) = y + \theta\bigl(\Delta + (1-\theta)(b + \theta(\Delta - h k_7 - b
        + (1-\theta)\, h\textstyle\sum_i d_i k_i))\bigr),
        \quad \Delta = y_{out} - y,\ b = h k_1 - \Delta .
    """
    th1 = 1.0 - theta
    for i in range(y.size):
        dy = y_out[i] - y[i]
        bspl = h * k[0, i] - dy
        r5 = h * (_D1 * k[0, i] + _D3 * k[2, i] + _D4 * k[3, i] + _D5 * k[4, i]
                  + _D6 * k[5, i] + _D7 * k[6, i])
        out[i] = y[i] + theta * (dy + th1 * (bspl + theta * (dy - h * k[6, i] - bspl
                                                             + th1 * r5)))


@numba.njit(types.void(_f8, _f8, _A1, _A1, _A1, _A1, _A1), **_NOALLOC)
def _hermite_dense(theta, h, y, y_out, f0, f1, out):  # pragma: no cover - compiled
    r"""Cubic Hermite interpolant through :math:`(y, f_0)` at θ=0 and :math:`(y_{out}, f_1)` at θ=1.

    .. math:: u(\theta) = (1+2\theta)(1-\theta)^2 y + \theta(1-\theta)^2 h f_0
              + \theta^2(3-2\theta) y_{out} + \theta^2(\theta-1) h f_1 .
    """
    th1 = 1.0 - theta
    h00 = (1.0 + 2.0 * theta) * th1 * th1
    h10 = theta * th1 * th1 * h
    h01 = theta * theta * (3.0 - 2.0 * theta)
    h11 = theta * theta * (theta - 1.0) * h
    for i in range(y.size):
        out[i] = h00 * y[i] + h10 * f0[i] + h01 * y_out[i] + h11 * f1[i]


@numba.njit(types.void(_i8, _f8, _f8, _A1, _A1, _A2, _A1), **_NOALLOC)
def _interpolate(method, theta, h, y, y_out, k, out):  # pragma: no cover - compiled
    """The interpolant of the last accepted step of ``method`` (:data:`RK4` or :data:`DOPRI5`)."""
    if method == DOPRI5:
        _dopri5_dense(theta, h, y, y_out, k, out)
    else:
        _hermite_dense(theta, h, y, y_out, k[0], k[4], out)


@numba.njit(_f8(_A1, _A1, _A1, _f8, _f8), **_NOALLOC)
def _error_norm(y, y_out, y_err, rtol, atol):  # pragma: no cover - compiled
    """RMS norm of ``y_err`` scaled by ``atol + rtol * max(|y|, |y_out|)`` (NaN stays NaN)."""
    s = 0.0
    for i in range(y.size):
        sk = atol + rtol * max(abs(y[i]), abs(y_out[i]))
        s += (y_err[i] / sk) ** 2
    return math.sqrt(s / y.size)


@numba.njit(_f8(RHS_TYPE, _f8, _A1, _A1, _A1, _f8, _f8, _f8, _A1, _A1), **_NOALLOC)
def _initial_step(f, t, y, f0, p, rtol, atol, hmax, y1, f1):  # pragma: no cover - compiled
    """Starting step size for a 5th-order method (``hinit`` of [HNW, II.4]); one ``f`` call.

    ``y1``, ``f1`` are work vectors.
    """
    n = y.size
    dnf = 0.0
    dny = 0.0
    for i in range(n):
        sk = atol + rtol * abs(y[i])
        dnf += (f0[i] / sk) ** 2
        dny += (y[i] / sk) ** 2
    if dnf <= 1e-10 or dny <= 1e-10:
        h = 1e-6
    else:
        h = 0.01 * math.sqrt(dny / dnf)
    h = min(h, hmax)
    for i in range(n):
        y1[i] = y[i] + h * f0[i]
    f(t + h, y1, p, f1)
    der2 = 0.0
    for i in range(n):
        sk = atol + rtol * abs(y[i])
        der2 += ((f1[i] - f0[i]) / sk) ** 2
    der2 = math.sqrt(der2) / h
    der12 = max(der2, math.sqrt(dnf))
    if not der12 > 1e-15:  # also catches NaN
        h1 = max(1e-6, h * 1e-3)
    else:
        h1 = (0.01 / der12) ** 0.2
    return min(100.0 * h, h1, hmax)


# --------------------------------------------------------- accepted steps
@numba.njit(_i8(_A1, _f8), **_NOALLOC)
def check_state(y, bound):  # pragma: no cover - compiled
    """Status of a state: :data:`SUCCESS`, :data:`DIVERGED` (a non-finite entry) or
    :data:`LEFT_BOUND` (some ``|y_i| > bound``)."""
    status = SUCCESS
    for i in range(y.size):
        if not math.isfinite(y[i]):
            return DIVERGED
        if abs(y[i]) > bound:
            status = LEFT_BOUND
    return status


@numba.njit(_i8(RHS_TYPE, _i8, _f8, _f8, _A1, _A1, _A2, _A1, _A1, _f8, _f8, _f8, _f8, _A1),
            **_NOALLOC)
def _accept_step(f, method, t, t_end, y, p, k, y_out, y_err, dt, rtol, atol, hmax,
                 ctl):  # pragma: no cover - compiled
    r"""Take one accepted step from ``(t, y)`` towards ``t_end`` (never beyond it).

    Parameters
    ----------
    f
        The right-hand side kernel.
    method
        :data:`RK4` (step ``dt``, the last one shortened to land on ``t_end``;
        a step within :math:`10^{-9}dt` of ``t_end`` lands exactly on it) or
        :data:`DOPRI5` (step proposal ``ctl[0]``, PI control, at most ``hmax``).
    k
        Work array of shape ``(7, n)``; row 0 must hold :math:`f(t, y)`.  After
        the step it holds the stages needed by :func:`interpolate`; the caller
        copies ``k[4]`` (RK4) or ``k[6]`` (DOPRI5) to ``k[0]`` before the next step.
    y_out, y_err
        Output state and (DOPRI5) error estimate.
    ctl
        Controller state, float64 array of length 6:
        ``[h_next, facold, nfev, nreject, t_new, h_used]``; initialise
        ``h_next`` (e.g. by :func:`initial_step`), ``facold = 1e-4``, counters 0.

    Returns
    -------
    int
        :data:`SUCCESS`, or :data:`DIVERGED` if the step size underflowed
        (:math:`h < 10\,\epsilon\,|t|`) or the error estimate stayed non-finite.
        ``y_out`` is *not* checked for finiteness or bounds: use :func:`check_state`.
    """
    if method == RK4:
        h = dt
        t_new = t + dt
        if t_end - t <= dt * (1.0 + 1e-9):
            h = t_end - t
            t_new = t_end
        _rk4_step(f, t, y, h, p, k, y_out)
        ctl[2] += 4.0
        ctl[4] = t_new
        ctl[5] = h
        return SUCCESS
    h = min(ctl[0], hmax)
    rejected = False
    while True:
        last = t + 1.01 * h >= t_end
        if last:
            h = t_end - t
        if not h > 10.0 * _EPS * abs(t) or h <= 0.0:
            return DIVERGED
        _dopri5_step(f, t, y, h, p, k, y_out, y_err)
        ctl[2] += 6.0
        err = _error_norm(y, y_out, y_err, rtol, atol)
        if err <= 1.0:
            fac11 = err ** _EXPO1
            fac = fac11 / ctl[1] ** _BETA
            fac = min(1.0 / _FAC_MIN, max(1.0 / _FAC_MAX, fac / _SAFE))
            h_new = h / fac
            if rejected:
                h_new = min(h_new, h)
            ctl[0] = min(h_new, hmax)
            ctl[1] = max(err, 1e-4)
            ctl[4] = t_end if last else t + h
            ctl[5] = h
            return SUCCESS
        rejected = True
        ctl[3] += 1.0
        if math.isfinite(err):
            h = h / min(1.0 / _FAC_MIN, err ** _EXPO1 / _SAFE)
        else:
            h = 0.1 * h


@numba.njit(_i8(RHS_TYPE, _f8, _f8, _A1, _A1, _A2, _A1, _f8, _f8, _A1, _i8), **_NOALLOC)
def _advance_rk4(f, t, t_end, y, p, k, y_out, dt, bound, ctl,
                 max_steps):  # pragma: no cover - compiled
    r"""RK4 from ``t`` to ``t_end``, with the state checks fused into the final stage sum.

    The same steps and results as :func:`advance` with ``method=RK4`` (to the
    last bit), for the hot loops of Lyapunov spectra: the final stage sum,
    the finiteness test (:math:`\sum_i 0\cdot y_i` is NaN iff some
    :math:`y_i` is not finite) and the bound test share one pass, and
    :math:`f(t+h, y)` is evaluated straight into ``k[0]``.  Contract as for
    :func:`advance`; ``k[4]`` is not written.
    """
    n = y.size
    k0, k1, k2, k3 = k[0], k[1], k[2], k[3]
    bounded = bound < math.inf
    ctl[4] = t
    steps = 0
    while t < t_end:
        if steps >= max_steps:
            return MAX_STEPS
        h = dt
        t_new = t + dt
        if t_end - t <= dt * (1.0 + 1e-9):
            h = t_end - t
            t_new = t_end
        _rk4_stages(f, t, y, h, p, k, y_out)
        h6 = h / 6.0
        nan_probe = 0.0
        largest = 0.0
        for i in range(n):
            v = y[i] + h6 * (k0[i] + 2.0 * (k1[i] + k2[i]) + k3[i])
            y_out[i] = v
            nan_probe += 0.0 * v
            if bounded:
                largest = max(largest, abs(v))
        ctl[2] += 4.0
        if nan_probe != 0.0:
            return DIVERGED
        if largest > bound:
            return LEFT_BOUND
        for i in range(n):
            y[i] = y_out[i]
        f(t_new, y, p, k0)
        t = t_new
        ctl[4] = t
        ctl[5] = h
        steps += 1
    return SUCCESS


@numba.njit(_i8(RHS_TYPE, _i8, _f8, _f8, _A1, _A1, _A2, _A1, _A1, _f8, _f8, _f8, _f8, _f8, _A1,
                _i8), **_NOALLOC)
def _advance(f, method, t, t_end, y, p, k, y_out, y_err, dt, rtol, atol, hmax, bound, ctl,
             max_steps):  # pragma: no cover - compiled
    """Integrate ``y`` in place from ``t`` to ``t_end`` by :func:`accept_step`.

    ``k[0]`` must hold :math:`f(t, y)` on entry and holds :math:`f(t_{end}, y)`
    on exit.  Returns a status code; ``ctl[4]`` is the time reached (the last
    good time on failure, with ``y`` the last good state).
    """
    if method == RK4:
        return _advance_rk4(f, t, t_end, y, p, k, y_out, dt, bound, ctl, max_steps)
    last_row = 6
    ctl[4] = t
    steps = 0
    while t < t_end:
        if steps >= max_steps:
            return MAX_STEPS
        status = _accept_step(f, method, t, t_end, y, p, k, y_out, y_err, dt, rtol, atol, hmax,
                              ctl)
        if status == SUCCESS:
            status = check_state(y_out, bound)
        if status != SUCCESS:
            ctl[4] = t
            return status
        steps += 1
        t = ctl[4]
        for i in range(y.size):
            y[i] = y_out[i]
            k[0, i] = k[last_row, i]
    return SUCCESS


# ----------------------------------------------------------------- events
@numba.njit(_f8(RHS_TYPE, _i8, _f8, _A1, _A1, _A2, _I1, _A1, _A1), **_NOALLOC)
def _event_value(obs, e, t, y, p, ev_n, ev_obs, ev_c, obs_buf):  # pragma: no cover - compiled
    r"""Value :math:`g_e(t, y) = n_e\cdot y + [\mathrm{obs}_{k_e}(t, y)] - c_e` of event ``e``.

    The observable term is present when ``ev_obs[e] >= 0``; ``obs_buf`` is a
    work vector of the model's observable count.
    """
    g = -ev_c[e]
    for j in range(y.size):
        g += ev_n[e, j] * y[j]
    if ev_obs[e] >= 0:
        obs(t, y, p, obs_buf)
        g += obs_buf[ev_obs[e]]
    return g


@numba.njit(_f8(RHS_TYPE, _i8, _i8, _f8, _f8, _f8, _f8, _f8, _f8, _A1, _A1, _A2, _A1, _A2, _I1,
                _A1, _A1, _A1), **_NOALLOC)
def _event_root(obs, method, e, t, h, a, b, ga, gb, y, y_out, k, p, ev_n, ev_obs, ev_c, obs_buf,
                y_work):  # pragma: no cover - compiled
    r"""Root in θ ∈ [a, b] of event ``e`` on the step's interpolant (Illinois method).

    ``ga`` and ``gb`` bracket a sign change.  Returns the bracket end on the
    *after* side of the crossing once the bracket is narrower than
    :math:`4\epsilon\max(|t|, h)` in time (or after 200 iterations), so the
    returned point is on the far side of the section.
    """
    tol = 4.0 * _EPS * max(abs(t), abs(h)) / abs(h)
    side = 0
    for _ in range(200):
        if b - a <= tol:
            break
        c = (a * gb - b * ga) / (gb - ga)
        if not (a < c < b):
            c = 0.5 * (a + b)
        _interpolate(method, c, h, y, y_out, k, y_work)
        gc = _event_value(obs, e, t + c * h, y_work, p, ev_n, ev_obs, ev_c, obs_buf)
        if gc == 0.0:
            return c
        if (gc > 0.0) == (gb > 0.0):
            b, gb = c, gc
            if side == -1:
                ga *= 0.5
            side = -1
        else:
            a, ga = c, gc
            if side == 1:
                gb *= 0.5
            side = 1
    return b


@numba.njit(_f8(RHS_TYPE, _i8, _f8, _f8, _A1, _A1, _A2, _A1, _A2, _I1, _A1, _I1, _I1, _i8,
                _A1, _A2, _A3, _I1, _A2, _A1, _A1, _A1, _I1), **_NOALLOC)
def _locate_events(obs, method, t, h, y, y_out, k, p, ev_n, ev_obs, ev_c, ev_dir, ev_term,
                   n_sub, g_prev, ev_t, ev_y, ev_cnt, g_work, y_work, obs_buf, roots,
                   which):  # pragma: no cover - compiled
    r"""Find, record and count all event crossings in the accepted step ``(t, t+h]``.

    The interpolant is sampled at θ = j/``n_sub``, j = 1..``n_sub`` (θ = 1 is
    ``y_out`` itself), and each sub-interval with a sign change in the
    requested direction (+1: g increasing through 0, -1: decreasing, 0: both)
    is refined by :func:`_event_root`, so several crossings per step are found.
    Crossings are processed in time order: each is stored (while storage
    ``ev_t.shape[1]`` lasts) and counted in ``ev_cnt``; event ``e`` with
    ``ev_term[e] > 0`` terminates at its ``ev_term[e]``-th occurrence and later
    crossings of the step are discarded.

    ``g_prev`` holds g at θ = 0 on entry and g at θ = 1 on exit; ``g_work`` is
    ``(n_sub + 1, m)``, ``roots`` and ``which`` are work vectors of length
    ``m * n_sub``.  Returns the θ of the terminating crossing, or 2.0.
    """
    m = ev_c.size
    for e in range(m):
        g_work[0, e] = g_prev[e]
    for j in range(1, n_sub + 1):
        theta = j / n_sub
        if j == n_sub:
            for i in range(y.size):
                y_work[i] = y_out[i]
        else:
            _interpolate(method, theta, h, y, y_out, k, y_work)
        for e in range(m):
            g_work[j, e] = _event_value(obs, e, t + theta * h, y_work, p, ev_n, ev_obs, ev_c,
                                        obs_buf)
    for e in range(m):
        g_prev[e] = g_work[n_sub, e]
    # roots (theta, event) of the step, at most one per event and sub-interval
    nr = 0
    for e in range(m):
        for j in range(n_sub):
            ga = g_work[j, e]
            gb = g_work[j + 1, e]
            up = ga < 0.0 <= gb
            down = ga > 0.0 >= gb
            if (up and ev_dir[e] >= 0) or (down and ev_dir[e] <= 0):
                if gb == 0.0:
                    roots[nr] = (j + 1) / n_sub
                else:
                    roots[nr] = _event_root(obs, method, e, t, h, j / n_sub, (j + 1) / n_sub,
                                            ga, gb, y, y_out, k, p, ev_n, ev_obs, ev_c, obs_buf,
                                            y_work)
                which[nr] = e
                nr += 1
    cap = ev_t.shape[1]
    for _ in range(nr):  # in time order: select the earliest unprocessed root
        r = 0
        for q in range(1, nr):
            if roots[q] < roots[r]:
                r = q
        e = which[r]
        theta = roots[r]
        roots[r] = np.inf
        c = ev_cnt[e]
        if c < cap:
            ev_t[e, c] = t + theta * h
            _interpolate(method, theta, h, y, y_out, k, y_work)
            for i in range(y.size):
                ev_y[e, c, i] = y_work[i]
        ev_cnt[e] = c + 1
        if 0 < ev_term[e] <= c + 1:
            return theta
    return 2.0


# ------------------------------------------------------------ trajectories
_CORE_SIG = types.void(
    RHS_TYPE, RHS_TYPE, _i8, _i8, _f8, _f8, _A1, _A1, _A1, _f8, _f8, _f8, _f8, _f8, _i8, _f8,
    _A2, _I1, _A1, _I1, _I1, _i8, _A2, _A2, _A3, _I1, _A1, _I1, _A1,
)


@numba.njit(_CORE_SIG, **_JIT)
def _integrate_core(f, obs, n_obs, method, t0, t1, y0, p, t_eval, dt, rtol, atol, h0, hmax,
                    max_steps, bound, ev_n, ev_obs, ev_c, ev_dir, ev_term, n_sub, out_y, ev_t, ev_y,
                    ev_cnt, y_end, info_i, info_f):  # pragma: no cover - compiled
    """Integrate one trajectory from ``t0`` to ``t1`` (or to a terminal event).

    Parameters
    ----------
    f, obs, n_obs
        Right-hand side and observable kernels of the model, number of observables.
    method, dt, rtol, atol, hmax
        As for :func:`accept_step`.  For :data:`RK4` the steps land on the grid
        ``t0 + i*dt`` (no accumulation of round-off in ``t``).
    h0
        DOPRI5 first step (``<= 0``: :func:`initial_step`).
    max_steps, bound
        Maximum number of accepted steps, bound on ``max|y_i|`` (``inf``: none).
    ev_n, ev_obs, ev_c, ev_dir, ev_term, n_sub
        Event description (see :func:`dynsys.integration.events.event_arrays`) and the
        number of sub-intervals sampled per step (:func:`_locate_events`).
    out_y
        ``(len(t_eval), n)``, pre-filled with NaN by the caller; rows whose time
        is reached are written, the others (after a failure or a terminal
        event) stay NaN.  ``t_eval`` must be non-decreasing within ``[t0, t1]``.
    ev_t, ev_y, ev_cnt
        Event storage ``(m, cap)`` (pre-filled NaN), ``(m, cap, n)``, counts ``(m,)`` (zeros).
    y_end, info_i, info_f
        Final (last good) state; ``info_i = [status, nfev, n_accepted, n_rejected]``;
        ``info_f = [t_final, last step size]``.
    """
    n = y0.size
    m = ev_c.size
    nt = t_eval.size
    y = y0.copy()
    y_out = np.empty(n)
    y_err = np.empty(n)
    y_work = np.empty(n)
    k = np.empty((7, n))
    obs_buf = np.empty(max(1, n_obs))
    g_prev = np.empty(m)
    g_work = np.empty((n_sub + 1, m))
    roots = np.empty(m * n_sub)
    which = np.empty(m * n_sub, dtype=np.int64)
    ctl = np.zeros(6)
    ctl[1] = 1e-4
    f(t0, y, p, k[0])
    ctl[2] = 1.0
    last_row = 6 if method == DOPRI5 else 4
    if method == DOPRI5:
        if h0 > 0.0:
            ctl[0] = min(h0, hmax)
        else:
            ctl[0] = _initial_step(f, t0, y, k[0], p, rtol, atol, hmax, y_out, y_err)
            ctl[2] += 1.0
    for e in range(m):
        g_prev[e] = _event_value(obs, e, t0, y, p, ev_n, ev_obs, ev_c, obs_buf)
    ie = 0
    while ie < nt and t_eval[ie] <= t0:
        out_y[ie, :] = y
        ie += 1
    t = t0
    status = SUCCESS
    steps = 0
    while t < t1:
        if steps >= max_steps:
            status = MAX_STEPS
            break
        t_target = t1
        if method == RK4:
            t_target = min(t1, t0 + (steps + 1) * dt)
            if t1 - t_target <= 1e-9 * dt:
                t_target = t1
        status = _accept_step(f, method, t, t_target, y, p, k, y_out, y_err, dt, rtol, atol, hmax,
                              ctl)
        if status == SUCCESS:
            status = check_state(y_out, bound)
        if status != SUCCESS:
            break
        steps += 1
        t_new = ctl[4]
        h = ctl[5]
        theta_stop = 2.0
        if m > 0:
            theta_stop = _locate_events(obs, method, t, h, y, y_out, k, p, ev_n, ev_obs, ev_c,
                                        ev_dir, ev_term, n_sub, g_prev, ev_t, ev_y, ev_cnt,
                                        g_work, y_work, obs_buf, roots, which)
        t_stop = t_new if theta_stop > 1.0 else t + theta_stop * h
        while ie < nt and t_eval[ie] <= t_stop:
            if t_eval[ie] >= t_new:
                out_y[ie, :] = y_out
            else:
                _interpolate(method, (t_eval[ie] - t) / h, h, y, y_out, k, out_y[ie])
            ie += 1
        if theta_stop <= 1.0:
            _interpolate(method, theta_stop, h, y, y_out, k, y_work)
            y[:] = y_work
            t = t_stop
            status = TERMINAL_EVENT
            break
        t = t_new
        y[:] = y_out
        k[0, :] = k[last_row]
    y_end[:] = y
    info_i[0] = status
    info_i[1] = int(ctl[2])
    info_i[2] = steps
    info_i[3] = int(ctl[3])
    info_f[0] = t
    info_f[1] = ctl[5]


@numba.njit(types.void(
    RHS_TYPE, RHS_TYPE, _i8, _i8, _f8, _f8, _A2, _A2, _A1, _f8, _f8, _f8, _f8, _f8, _i8, _f8,
    _A2, _I1, _A1, _I1, _I1, _i8, _A3, _A3, _A4, _I2, _A2, _I2, _A2,
), cache=True, error_model="numpy", parallel=True)
def _integrate_batch(f, obs, n_obs, method, t0, t1, y0, p, t_eval, dt, rtol, atol, h0, hmax,
                     max_steps, bound, ev_n, ev_obs, ev_c, ev_dir, ev_term, n_sub, out_y, ev_t,
                     ev_y, ev_cnt, y_end, info_i, info_f):  # pragma: no cover - compiled
    """:func:`_integrate_core` for each row of ``y0`` and ``p`` (both ``(k, ·)``), in parallel.

    Output arrays gain a leading batch axis of length ``k``.
    """
    for i in prange(y0.shape[0]):
        _integrate_core(f, obs, n_obs, method, t0, t1, y0[i], p[i], t_eval, dt, rtol, atol, h0,
                        hmax, max_steps, bound, ev_n, ev_obs, ev_c, ev_dir, ev_term, n_sub,
                        out_y[i], ev_t[i], ev_y[i], ev_cnt[i], y_end[i], info_i[i], info_f[i])


@numba.njit(types.void(RHS_TYPE, _i8, _i8, _i8, _A1, _A1, _f8, _A2, _A1, _I1), **_JIT)
def _iterate_core(f, n_iter, transient, every, y0, p, bound, out, y_end,
                  info_i):  # pragma: no cover - compiled
    r"""Iterate a map :math:`y_{j+1} = f(j, y_j; p)` ``transient + n_iter`` times.

    ``out`` (pre-filled NaN, ``(n_iter // every + 1, n)``) receives
    :math:`y_{transient + i\cdot every}`.  Stops at the first non-finite or
    out-of-bound iterate; ``info_i = [status, n_evaluations, n_iterations_done]``.
    """
    y = y0.copy()
    y_new = np.empty(y0.size)
    status = check_state(y, bound)
    total = transient + n_iter
    j = 0
    while status == SUCCESS and j < total:
        if j >= transient and (j - transient) % every == 0:
            out[(j - transient) // every, :] = y
        f(float(j), y, p, y_new)
        status = check_state(y_new, bound)
        if status != SUCCESS:
            break
        y[:] = y_new
        j += 1
    if status == SUCCESS and n_iter % every == 0:
        out[n_iter // every, :] = y
    y_end[:] = y
    info_i[0] = status
    info_i[1] = j + (1 if status != SUCCESS else 0)
    info_i[2] = j


@numba.njit(types.void(RHS_TYPE, _i8, _i8, _i8, _A2, _A2, _f8, _A3, _A2, _I2),
            cache=True, error_model="numpy", parallel=True)
def _iterate_batch(f, n_iter, transient, every, y0, p, bound, out, y_end,
                   info_i):  # pragma: no cover - compiled
    """:func:`_iterate_core` for each row of ``y0`` and ``p``, in parallel."""
    for i in prange(y0.shape[0]):
        _iterate_core(f, n_iter, transient, every, y0[i], p[i], bound, out[i], y_end[i],
                      info_i[i])


# ------------------------------------------------ checked Python entry points
def _model_kernel(f: Any) -> tuple[Any, int, int]:
    """``(rhs kernel, dim, n_params)`` of the model given as ``f`` to a low-level function."""
    cm = f.compiled if isinstance(f, Model) else f
    if not isinstance(cm, CompiledModel):
        raise TypeError(
            f"from Python, pass the Model (or its CompiledModel) as f, not {type(f).__name__}: "
            "the sizes of the arrays its kernel writes must be checked first"
        )
    return cm.rhs, cm.dim, cm.n_params


def _array(name: str, a: Any, shape: tuple[int, ...], *, min_rows: bool = False) -> None:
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


def _vectors(n: int, **arrays: Any) -> None:
    for name, a in arrays.items():
        _array(name, a, (n,))


def _size(y: Any) -> int:
    """Length of the state ``y``, which sets the sizes of the other arrays."""
    if np.ndim(y) != 1:
        raise ValueError(f"y must be one state (1-D), got shape {np.shape(y)}")
    _array("y", y, np.shape(y))
    return len(y)


def _stage_rows(method: Any) -> int:
    """Rows of the work array ``k`` that ``method`` writes."""
    if method not in (RK4, DOPRI5) or isinstance(method, bool):
        raise ValueError(f"method must be RK4 ({RK4}) or DOPRI5 ({DOPRI5}), got {method!r}")
    return 5 if method == RK4 else 7


def _rk4_step_args(f, t, y, h, p, k, y_out) -> tuple:
    rhs, n, n_p = _model_kernel(f)
    _vectors(n, y=y, y_out=y_out)
    _vectors(n_p, p=p)
    _array("k", k, (5, n), min_rows=True)
    return rhs, t, y, h, p, k, y_out


def _dopri5_step_args(f, t, y, h, p, k, y_out, y_err) -> tuple:
    rhs, n, n_p = _model_kernel(f)
    _vectors(n, y=y, y_out=y_out, y_err=y_err)
    _vectors(n_p, p=p)
    _array("k", k, (7, n), min_rows=True)
    return rhs, t, y, h, p, k, y_out, y_err


def _dopri5_dense_args(theta, h, y, y_out, k, out) -> tuple:
    n = _size(y)
    _vectors(n, y_out=y_out, out=out)
    _array("k", k, (7, n), min_rows=True)
    return theta, h, y, y_out, k, out


def _hermite_dense_args(theta, h, y, y_out, f0, f1, out) -> tuple:
    _vectors(_size(y), y_out=y_out, f0=f0, f1=f1, out=out)
    return theta, h, y, y_out, f0, f1, out


def _interpolate_args(method, theta, h, y, y_out, k, out) -> tuple:
    n = _size(y)
    _vectors(n, y_out=y_out, out=out)
    _array("k", k, (_stage_rows(method), n), min_rows=True)
    return method, theta, h, y, y_out, k, out


def _error_norm_args(y, y_out, y_err, rtol, atol) -> tuple:
    _vectors(_size(y), y_out=y_out, y_err=y_err)
    return y, y_out, y_err, rtol, atol


def _initial_step_args(f, t, y, f0, p, rtol, atol, hmax, y1, f1) -> tuple:
    rhs, n, n_p = _model_kernel(f)
    _vectors(n, y=y, f0=f0, y1=y1, f1=f1)
    _vectors(n_p, p=p)
    return rhs, t, y, f0, p, rtol, atol, hmax, y1, f1


def _accept_step_args(f, method, t, t_end, y, p, k, y_out, y_err, dt, rtol, atol, hmax,
                      ctl) -> tuple:
    rhs, n, n_p = _model_kernel(f)
    _vectors(n, y=y, y_out=y_out, y_err=y_err)
    _vectors(n_p, p=p)
    _vectors(6, ctl=ctl)
    _array("k", k, (_stage_rows(method), n), min_rows=True)
    return rhs, method, t, t_end, y, p, k, y_out, y_err, dt, rtol, atol, hmax, ctl


def _advance_args(f, method, t, t_end, y, p, k, y_out, y_err, dt, rtol, atol, hmax, bound, ctl,
                  max_steps) -> tuple:
    args = _accept_step_args(f, method, t, t_end, y, p, k, y_out, y_err, dt, rtol, atol, hmax,
                             ctl)
    return (*args[:-1], bound, ctl, max_steps)


def _python_entry(kernel: Any, check: Callable[..., tuple]) -> Callable[..., Any]:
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


rk4_step = _python_entry(_rk4_step, _rk4_step_args)
dopri5_step = _python_entry(_dopri5_step, _dopri5_step_args)
dopri5_dense = _python_entry(_dopri5_dense, _dopri5_dense_args)
hermite_dense = _python_entry(_hermite_dense, _hermite_dense_args)
interpolate = _python_entry(_interpolate, _interpolate_args)
error_norm = _python_entry(_error_norm, _error_norm_args)
initial_step = _python_entry(_initial_step, _initial_step_args)
accept_step = _python_entry(_accept_step, _accept_step_args)
advance = _python_entry(_advance, _advance_args)


# -------------------------------------------------------------- Python API
def provenance() -> dict[str, str]:
    """Versions of dynsys, NumPy and numba, for result metadata."""
    import dynsys

    return {"dynsys": dynsys.__version__, "numpy": np.__version__, "numba": numba.__version__}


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


@dataclass(frozen=True, eq=False)
class Trajectory:
    r"""Result of :func:`integrate` or :func:`iterate` (always batched).

    Attributes
    ----------
    t
        Output times ``(n_t,)`` (iteration numbers for a map).
    y
        States ``(k, n_t, dim)``; NaN after a trajectory stopped.
    status, message
        Per-trajectory status code (see :data:`STATUS_MESSAGES`; ``>= 0`` is
        success) and message.
    nfev
        Right-hand side evaluations per trajectory.
    t_final, y_final
        Last time reached and state there (the last good state on failure).
    t_events, y_events, n_events
        Event times ``(k, m, cap)`` and states ``(k, m, cap, dim)`` (NaN padded),
        and the number of occurrences ``(k, m)`` (may exceed ``cap``).
    params
        Parameter vectors ``(k, n_params)``.
    state_names, param_names
        Labels.
    meta
        Method, tolerances, step, model name, versions.
    """

    t: np.ndarray
    y: np.ndarray
    status: np.ndarray
    message: tuple[str, ...]
    nfev: np.ndarray
    t_final: np.ndarray
    y_final: np.ndarray
    params: np.ndarray
    state_names: tuple[str, ...]
    param_names: tuple[str, ...]
    t_events: np.ndarray = field(default_factory=lambda: np.empty((0, 0, 0)))
    y_events: np.ndarray = field(default_factory=lambda: np.empty((0, 0, 0, 0)))
    n_events: np.ndarray = field(default_factory=lambda: np.empty((0, 0), dtype=np.int64))
    meta: dict[str, Any] = field(default_factory=dict)

    @property
    def success(self) -> np.ndarray:
        """Boolean ``(k,)``: trajectory reached ``t_span[1]`` or a terminal event."""
        return self.status >= 0

    @property
    def diverged(self) -> np.ndarray:
        """Boolean ``(k,)``: non-finite, step-size underflow or out of bound."""
        return (self.status == DIVERGED) | (self.status == LEFT_BOUND)

    def events(self, event: int = 0, ic: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Stored times ``(c,)`` and states ``(c, dim)`` of event ``event`` in trajectory ``ic``."""
        c = min(int(self.n_events[ic, event]), self.t_events.shape[2])
        return self.t_events[ic, event, :c], self.y_events[ic, event, :c]

    def to_xarray(self) -> xarray.Dataset:
        """An :class:`xarray.Dataset` with ``y(ic, time, state)``, status and parameters."""
        import xarray as xr

        attrs = {k: (str(v) if isinstance(v, dict | tuple | list) or v is None else v)
                 for k, v in self.meta.items()}
        return xr.Dataset(
            {
                "y": (("ic", "time", "state"), self.y),
                "status": ("ic", self.status),
                "nfev": ("ic", self.nfev),
                "t_final": ("ic", self.t_final),
                "params": (("ic", "param"), self.params),
            },
            coords={"time": self.t, "state": list(self.state_names),
                    "param": list(self.param_names), "ic": np.arange(self.y.shape[0])},
            attrs=attrs,
        )

    def plot(self, vars: Sequence[str | int] | None = None, ic: int | Sequence[int] | None = None,
             ax: Any = None) -> Any:
        """Plot time series of the states ``vars`` (default: all) of trajectories ``ic``.

        With exactly two states named, draw the phase portrait (second against
        first) instead.  Returns the matplotlib axes.
        """
        import matplotlib.pyplot as plt

        idx = [self.state_names.index(v) if isinstance(v, str) else int(v)
               for v in (vars if vars is not None else range(len(self.state_names)))]
        ics = range(self.y.shape[0]) if ic is None else np.atleast_1d(ic)
        if ax is None:
            _, ax = plt.subplots()
        for i in ics:
            if len(idx) == 2 and vars is not None:
                ax.plot(self.y[i, :, idx[0]], self.y[i, :, idx[1]], lw=0.8)
            else:
                for j in idx:
                    ax.plot(self.t, self.y[i, :, j], lw=0.8, label=f"{self.state_names[j]} [{i}]")
        if len(idx) == 2 and vars is not None:
            ax.set_xlabel(self.state_names[idx[0]])
            ax.set_ylabel(self.state_names[idx[1]])
        else:
            ax.set_xlabel("t")
            ax.legend(fontsize="small")
        return ax


def _run(batch: Any, core: Any, args: tuple, batched: tuple[int, ...]) -> None:
    """Call the parallel ``batch`` function, or ``core`` on row 0 for a batch of one.

    A parallel region costs a thread wake-up (milliseconds on a loaded machine), which is
    pointless for a single trajectory.  ``batched`` lists the positions of per-trajectory arrays.
    """
    if args[batched[0]].shape[0] == 1:
        core(*(a[0] if i in batched else a for i, a in enumerate(args)))
    else:
        batch(*args)


def _messages(status: np.ndarray, t_final: np.ndarray) -> tuple[str, ...]:
    return tuple(STATUS_MESSAGES[int(s)] + ("" if s >= 0 else f" (at t = {tf:.10g})")
                 for s, tf in zip(status, t_final))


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


def _positive(name: str, value: Any) -> float:
    return _finite(name, value, positive=True)


def _non_negative(name: str, value: Any) -> float:
    return _finite(name, value, positive=False)


def _bound(bound: float | None) -> float:
    return math.inf if bound is None else _positive("bound", bound)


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
    x = _non_negative(f"{what}: time span", span)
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


#: Output samples (or stored events) one call may allocate, in float64 values (2 GiB).
_MAX_OUTPUT = 2**28
#: Interior samples per step for event detection.
_MAX_SUBDIVISIONS = 1000


def _check_output(what: str, *shape: int) -> None:
    if math.prod(shape) > _MAX_OUTPUT:
        raise limits.LimitError(f"{what} of {'x'.join(map(str, shape))} values exceed the "
                                f"limit of {_MAX_OUTPUT} (2 GiB)")


def integrate(
    model: Model,
    y0: Any,
    t_span: tuple[float, float],
    params: Mapping[str, Any] | Sequence[float] | np.ndarray | None = None,
    *,
    method: str = "dopri5",
    dt: float | None = None,
    rtol: float = 1e-9,
    atol: float = 1e-12,
    t_eval: Sequence[float] | np.ndarray | None = None,
    events: Event | Sequence[Event] = (),
    max_events: int = 1000,
    event_subdivisions: int = 4,
    max_steps: int | None = None,
    bound: float | None = None,
    first_step: float | None = None,
    max_step: float = math.inf,
) -> Trajectory:
    r"""Integrate a flow, batched over initial conditions and parameter points.

    Parameters
    ----------
    model
        A flow (``model.kind == "ode"``).
    y0
        Initial state ``(dim,)`` or batch ``(k, dim)``.
    t_span
        ``(t0, t1)`` with ``t1 > t0``, checked by :func:`check_span`: at most
        :data:`~dynsys.core.limits.MAX_STEPS` RK4 steps, or :data:`~dynsys.core.limits.MAX_SPAN`
        for DOPRI5.
    params
        Defaults if ``None``; a mapping (values may be 1-D arrays: a sweep),
        a vector, or an array ``(k, n_params)``; broadcast against ``y0``
        (see :func:`batch_inputs`).
    method
        ``"dopri5"`` (adaptive, ``rtol``/``atol``) or ``"rk4"`` (fixed step ``dt``).
    dt
        RK4 step (required for ``"rk4"``, not accepted for ``"dopri5"``).
    rtol, atol
        DOPRI5 tolerances.
    t_eval
        Output times in ``[t0, t1]``, increasing.  Default: every RK4 step, or
        1001 equally spaced times for DOPRI5 (dense output).
    events
        :class:`~dynsys.integration.events.Hyperplane` /
        :class:`~dynsys.integration.events.ObservableCrossing`
        objects; up to ``max_events`` occurrences of each are stored.
    event_subdivisions
        Interior samples per step used to detect several crossings inside one step
        (at most 1000).
    max_steps
        Maximum accepted steps (default: unlimited for RK4, whose count the span fixes;
        :data:`~dynsys.core.limits.DEFAULT_MAX_STEPS` for DOPRI5); a trajectory that reaches it
        stops with
        status :data:`MAX_STEPS`, which is neither success nor divergence.
    bound
        Stop a trajectory with status :data:`LEFT_BOUND` when ``max|y_i| > bound``.
    first_step, max_step
        DOPRI5 initial step (default: automatic) and maximum step.

    Returns
    -------
    Trajectory
        Always batched: ``y`` has shape ``(k, n_t, dim)``.

    Raises
    ------
    ValueError, TypeError
        For invalid input (:class:`~dynsys.core.model.ModelError`) or a span, step count or
        output over the limits (:class:`~dynsys.core.limits.LimitError`), before any compiled
        code runs.
    """
    if not isinstance(model, Model):
        raise TypeError(f"expected a dynsys Model, got {type(model).__name__}")
    if model.kind != "ode":
        raise ValueError(f"model {model.name!r} is a map; use dynsys.iterate")
    if method not in _METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {sorted(_METHODS)}")
    try:
        t0, t1 = (float(v) for v in t_span)
    except (TypeError, ValueError):
        raise ValueError(f"t_span must be a pair (t0, t1) of numbers, got {t_span!r}") from None
    if not (math.isfinite(t0) and math.isfinite(t1)) or t1 <= t0:
        raise ValueError(f"t_span must be finite with t1 > t0, got {t_span!r}")
    code = _METHODS[method]
    if code == RK4:
        if dt is None:
            raise ValueError("method='rk4' needs a step size dt")
        dt = _positive("dt", dt)
    elif dt is not None:
        raise ValueError("dt applies to method='rk4'; DOPRI5 uses rtol/atol, first_step, max_step")
    check_span(t1 - t0, dt, "integrate")
    Y0, P, _ = batch_inputs(model, y0, params)
    dt = dt or 0.0
    rtol = _positive("rtol", rtol)
    atol = _non_negative("atol", atol)
    if rtol < 10 * _EPS:
        raise ValueError(f"rtol={rtol:g} is below 10 machine epsilons")
    h0 = 0.0 if first_step is None else _positive("first_step", first_step)
    hmax = math.inf if max_step == math.inf else _positive("max_step", max_step)
    bnd = _bound(bound)
    if t_eval is None:
        if code == RK4:
            n = max(1, math.ceil((t1 - t0) / dt * (1 - 1e-12)))
            _check_output("output of every RK4 step", Y0.shape[0], n + 1, model.dim)
            te = t0 + np.arange(n + 1) * dt
            te[-1] = t1
        else:
            te = np.linspace(t0, t1, 1001)
    else:
        te = np.ascontiguousarray(t_eval, dtype=np.float64).ravel()
        if not np.all(np.isfinite(te)) or np.any(np.diff(te) < 0):
            raise ValueError("t_eval must be finite and non-decreasing")
        if te.size and (te[0] < t0 or te[-1] > t1):
            raise ValueError(f"t_eval must lie within t_span = ({t0:g}, {t1:g})")
    if max_steps is None:
        max_steps = 2**62 if code == RK4 else limits.DEFAULT_MAX_STEPS
    max_steps = limits.check_count("max_steps", max_steps, 2**62, minimum=1)
    n_sub = limits.check_count("event_subdivisions", event_subdivisions, _MAX_SUBDIVISIONS,
                               minimum=1)
    max_events = limits.check_count("max_events", max_events, _MAX_OUTPUT, minimum=1)
    ev: EventArrays = event_arrays(model, events)
    k, n, m = Y0.shape[0], model.dim, ev.c.size
    _check_output("output samples (pass a coarser t_eval)", k, te.size, n)
    _check_output("stored events (lower max_events)", k, m, max_events, n + 1)
    cm = model.compiled
    out = np.full((k, te.size, n), np.nan)
    ev_t = np.full((k, m, max_events), np.nan)
    ev_y = np.full((k, m, max_events, n), np.nan)
    ev_cnt = np.zeros((k, m), dtype=np.int64)
    y_end = np.empty((k, n))
    info_i = np.zeros((k, 4), dtype=np.int64)
    info_f = np.zeros((k, 2))
    args = (cm.rhs, cm.obs, cm.n_obs, code, t0, t1, Y0, P, te, float(dt), rtol, float(atol), h0,
            hmax, max_steps, bnd, ev.normal, ev.obs, ev.c, ev.direction, ev.terminal, n_sub, out,
            ev_t, ev_y, ev_cnt, y_end, info_i, info_f)
    _run(_integrate_batch, _integrate_core, args, batched=(6, 7, 22, 23, 24, 25, 26, 27, 28))
    status = info_i[:, 0].copy()
    return Trajectory(
        t=te, y=out, status=status, message=_messages(status, info_f[:, 0]),
        nfev=info_i[:, 1].copy(), t_final=info_f[:, 0].copy(), y_final=y_end, params=P,
        state_names=model.state_names, param_names=model.param_names,
        t_events=ev_t, y_events=ev_y, n_events=ev_cnt,
        meta={
            "model": model.name, "kind": "ode", "method": method, "t_span": (t0, t1),
            "dt": dt if code == RK4 else None,
            "rtol": rtol if code == DOPRI5 else None, "atol": float(atol) if code == DOPRI5
            else None, "bound": bound, "events": tuple(repr(e) for e in ev.events),
            "n_accepted": info_i[:, 2].tolist(), "n_rejected": info_i[:, 3].tolist(),
            **provenance(),
        },
    )


def iterate(
    model: Model,
    y0: Any,
    n: int,
    params: Mapping[str, Any] | Sequence[float] | np.ndarray | None = None,
    *,
    transient: int = 0,
    every: int = 1,
    bound: float | None = None,
) -> Trajectory:
    r"""Iterate a map, batched over initial conditions and parameter points.

    Parameters
    ----------
    model
        A map (``model.kind == "map"``).
    y0, params
        As for :func:`integrate`.
    n
        Number of iterations recorded after the transient.
    transient
        Iterations discarded first; ``n + transient`` is at most
        :data:`~dynsys.core.limits.MAX_STEPS` (:func:`check_iterations`).
    every
        Record every ``every``-th iterate.
    bound
        Stop with :data:`LEFT_BOUND` when ``max|y_i| > bound``.

    Returns
    -------
    Trajectory
        ``t`` holds the iteration numbers (counted from the end of the
        transient), ``y`` the orbit ``(k, n // every + 1, dim)``.
    """
    if not isinstance(model, Model):
        raise TypeError(f"expected a dynsys Model, got {type(model).__name__}")
    if model.kind != "map":
        raise ValueError(f"model {model.name!r} is a flow; use dynsys.integrate")
    n, transient = check_iterations(n, transient)
    every = limits.check_count("every", every, limits.MAX_STEPS, minimum=1)
    Y0, P, _ = batch_inputs(model, y0, params)
    bnd = _bound(bound)
    k, dim = Y0.shape
    n_out = n // every + 1
    _check_output("output samples (use every=)", k, n_out, dim)
    out = np.full((k, n_out, dim), np.nan)
    y_end = np.empty((k, dim))
    info_i = np.zeros((k, 3), dtype=np.int64)
    args = (model.compiled.rhs, n, transient, every, Y0, P, bnd, out, y_end, info_i)
    _run(_iterate_batch, _iterate_core, args, batched=(4, 5, 7, 8, 9))
    status = info_i[:, 0].copy()
    t_final = (info_i[:, 2] - transient).astype(float)
    return Trajectory(
        t=np.arange(n_out, dtype=float) * every, y=out, status=status,
        message=_messages(status, t_final), nfev=info_i[:, 1].copy(), t_final=t_final,
        y_final=y_end, params=P, state_names=model.state_names, param_names=model.param_names,
        meta={"model": model.name, "kind": "map", "method": "iterate", "n": n,
              "transient": transient, "every": every, "bound": bound, **provenance()},
    )
