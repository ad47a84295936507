r"""Batched trajectories of flows and maps: :func:`integrate`, :func:`iterate` and their cores.

A flow :math:`\dot y = f(t, y; p)` is integrated by :func:`integrate` with one of the
one-step methods of :mod:`dynsys.integration.steps` (``"rk4"`` or ``"dopri5"``), with output
on any times by dense output and events located by :mod:`dynsys.integration.location`.
Maps :math:`y_{n+1} = f(n, y_n; p)` are iterated by :func:`iterate`.  Both return a
:class:`~dynsys.integration.trajectory.Trajectory`.

Every trajectory of a batch (initial conditions × parameter points) runs in a
``prange`` loop of a ``parallel=True`` cached function, i.e. on all cores.

Divergence is never silent: a trajectory whose state becomes non-finite, leaves
``max|y_i| <= bound``, or whose adaptive step size underflows (finite-time blow
up) stops; its ``status`` says why and all later samples are NaN.

Requested work is bounded before it starts: a fixed-step run costs at most
:data:`dynsys.core.limits.MAX_STEPS` steps, an adaptive one spans at most
:data:`~dynsys.core.limits.MAX_SPAN` time units and takes at most ``max_steps`` steps (default
:data:`~dynsys.core.limits.DEFAULT_MAX_STEPS`), and a map run at most
:data:`~dynsys.core.limits.MAX_STEPS` iterations
(:func:`~dynsys.integration.inputs.check_span`).  The compiled cores are private:
:func:`integrate` and :func:`iterate` are their checked entry points.

``integrate(..., backend="scipy")`` runs the same validated batch on
:func:`scipy.integrate.solve_ivp` instead (:mod:`dynsys.integration.scipy_drivers`), the
independent check of the compiled engine, and returns the same :class:`Trajectory`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any, NamedTuple

import numba
import numpy as np
from numba import prange, types

from dynsys.core import limits
from dynsys.core.compile import RHS_TYPE
from dynsys.core.jit import A1, A2, A3, A4, I1, I2, JIT, PARALLEL, f8, i8, lazy
from dynsys.core.model import Model
from dynsys.core.results import make_meta
from dynsys.integration.events import (
    Event,
    EventArrays,
    Hyperplane,
    ObservableCrossing,
    event_arrays,
)
from dynsys.integration.inputs import (
    batch_inputs,
    check_backend,
    check_iterations,
    check_span,
    non_negative,
    positive,
)
from dynsys.integration.location import _event_value, _locate_events
from dynsys.integration.steps import (
    _EPS,
    DOPRI5,
    MAX_STEPS,
    RK4,
    STATUS_MESSAGES,
    SUCCESS,
    TERMINAL_EVENT,
    _accept_step,
    _advance_map,
    _initial_step,
    _interpolate,
    check_state,
)
from dynsys.integration.trajectory import Trajectory

__all__ = ["Stepping", "integrate", "iterate", "stepping"]

_METHODS = {"rk4": RK4, "dopri5": DOPRI5}


# ------------------------------------------------------------ compiled cores
_CORE_SIG = types.void(
    RHS_TYPE, RHS_TYPE, i8, i8, f8, f8, A1, A1, A1, f8, f8, f8, f8, f8, i8, f8,
    A2, I1, A1, I1, I1, i8, A2, A2, A3, I1, A1, I1, A1,
)


@numba.njit(_CORE_SIG, **JIT)
def _integrate_core(f, obs, n_obs, method, t0, t1, y0, p, t_eval, dt, rtol, atol, h0, hmax,
                    max_steps, bound, ev_n, ev_obs, ev_c, ev_dir, ev_term, n_sub, out_y, ev_t, ev_y,
                    ev_cnt, y_end, info_i, info_f):  # pragma: no cover - compiled
    """Integrate one trajectory from ``t0`` to ``t1`` (or to a terminal event).

    Parameters
    ----------
    f, obs, n_obs
        Right-hand side and observable kernels of the model, number of observables.
    method, dt, rtol, atol, hmax
        As for :func:`~dynsys.integration.steps.accept_step`.  For
        :data:`~dynsys.integration.steps.RK4` the steps land on the grid
        ``t0 + i*dt`` (no accumulation of round-off in ``t``).
    h0
        DOPRI5 first step (``<= 0``: :func:`~dynsys.integration.steps.initial_step`).
    max_steps, bound
        Maximum number of accepted steps, bound on ``max|y_i|`` (``inf``: none).
    ev_n, ev_obs, ev_c, ev_dir, ev_term, n_sub
        Event description (see :func:`dynsys.integration.events.event_arrays`) and the
        number of sub-intervals sampled per step
        (:func:`~dynsys.integration.location._locate_events`).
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


@lazy(types.void(
    RHS_TYPE, RHS_TYPE, i8, i8, f8, f8, A2, A2, A1, f8, f8, f8, f8, f8, i8, f8,
    A2, I1, A1, I1, I1, i8, A3, A3, A4, I2, A2, I2, A2,
), **PARALLEL)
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


@numba.njit(**PARALLEL)  # compiled on first use (then cached): few callers need it
def _integrate_batch_events(f, obs, n_obs, method, t0, t1, y0, p, t_eval, dt, rtol, atol, h0,
                            hmax, max_steps, bound, ev_n, ev_obs, ev_c, ev_dir, ev_term, n_sub,
                            out_y, ev_t, ev_y, ev_cnt, y_end, info_i,
                            info_f):  # pragma: no cover - compiled
    """:func:`_integrate_batch` with one set of ``m`` events per trajectory: the event arrays
    gain a leading batch axis too (``ev_n (k, m, n)``, ``ev_obs``, ``ev_c``, ``ev_dir``,
    ``ev_term (k, m)``), e.g. a Poincaré section chosen per initial condition.  Unlike the
    other cores it has no eager signature: a ``prange`` function costs seconds to compile, and
    every fresh cache would pay them at import."""
    for i in prange(y0.shape[0]):
        _integrate_core(f, obs, n_obs, method, t0, t1, y0[i], p[i], t_eval, dt, rtol, atol, h0,
                        hmax, max_steps, bound, ev_n[i], ev_obs[i], ev_c[i], ev_dir[i],
                        ev_term[i], n_sub, out_y[i], ev_t[i], ev_y[i], ev_cnt[i], y_end[i],
                        info_i[i], info_f[i])


@numba.njit(types.void(RHS_TYPE, i8, i8, i8, A1, A1, f8, A2, A1, I1), **JIT)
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
    j = 0
    if status == SUCCESS:
        status, j = _advance_map(f, 0.0, transient, y, p, y_new, bound)
    r = 0
    while status == SUCCESS and r * every < n_iter:
        out[r, :] = y
        status, done = _advance_map(f, float(j), min(every, n_iter - r * every), y, p, y_new,
                                    bound)
        j += done
        r += 1
    if status == SUCCESS and n_iter % every == 0:
        out[n_iter // every, :] = y
    y_end[:] = y
    info_i[0] = status
    info_i[1] = j + (1 if status != SUCCESS else 0)
    info_i[2] = j


@lazy(types.void(RHS_TYPE, i8, i8, i8, A2, A2, f8, A3, A2, I2),
            **PARALLEL)
def _iterate_batch(f, n_iter, transient, every, y0, p, bound, out, y_end,
                   info_i):  # pragma: no cover - compiled
    """:func:`_iterate_core` for each row of ``y0`` and ``p``, in parallel."""
    for i in prange(y0.shape[0]):
        _iterate_core(f, n_iter, transient, every, y0[i], p[i], bound, out[i], y_end[i],
                      info_i[i])


# -------------------------------------------------------------- Python API
def _run(batch: Any, core: Any, args: tuple, batched: tuple[int, ...]) -> None:
    """Call the parallel ``batch`` function, or ``core`` on row 0 for a batch of one.

    A parallel region costs a thread wake-up (milliseconds on a loaded machine), which is
    pointless for a single trajectory.  ``batched`` lists the positions of per-trajectory arrays.
    """
    if args[batched[0]].shape[0] == 1:
        core(*(a[0] if i in batched else a for i, a in enumerate(args)))
    else:
        batch(*args)


def _messages(status: np.ndarray, where: np.ndarray, at: str = "at t = {:.10g}"
              ) -> tuple[str, ...]:
    """The status message of each trajectory; a failed one says where, by the format ``at``
    (flows: the last time reached; maps: the iteration)."""
    return tuple(STATUS_MESSAGES[int(s)] + ("" if s >= 0 else f" ({at.format(w)})")
                 for s, w in zip(status, where.tolist()))


def _bound(bound: float | None) -> float:
    return math.inf if bound is None else positive("bound", bound)


#: Output samples (or stored events) one call may allocate, in float64 values (2 GiB).
_MAX_OUTPUT = 2**28
#: Interior samples per step for event detection.
_MAX_SUBDIVISIONS = 1000


def _check_output(what: str, *shape: int) -> None:
    if math.prod(shape) > _MAX_OUTPUT:
        raise limits.LimitError(f"{what} of {'x'.join(map(str, shape))} values exceed the "
                                f"limit of {_MAX_OUTPUT} (2 GiB)")


class Stepping(NamedTuple):
    """Checked settings of the compiled trajectory core :func:`_integrate_core`."""

    code: int  #: :data:`~dynsys.integration.steps.RK4` or :data:`~dynsys.integration.steps.DOPRI5`
    dt: float  #: RK4 step (0 for DOPRI5)
    rtol: float
    atol: float
    h0: float  #: DOPRI5 first step (0: automatic)
    hmax: float
    max_steps: int
    n_sub: int  #: interior samples per step for event location
    bound: float  #: bound on ``max|y_i|`` (``inf``: none)


def stepping(
    method: str = "dopri5",
    dt: float | None = None,
    rtol: float = 1e-9,
    atol: float = 1e-12,
    *,
    first_step: float | None = None,
    max_step: float = math.inf,
    max_steps: int | None = None,
    event_subdivisions: int = 4,
    bound: float | None = None,
) -> Stepping:
    """The integrator options of :func:`integrate` (same names and defaults), checked.

    Also the check for compiled callers of the trajectory core, e.g. the Poincaré map's
    tangent returns (:class:`~dynsys.analysis.orbits.poincare.PoincareMap`).

    Raises
    ------
    ValueError, TypeError
        For an unknown method, a missing or superfluous ``dt``, a tolerance, step or count
        out of range.
    """
    if method not in _METHODS:
        raise ValueError(f"unknown method {method!r}; choose one of {sorted(_METHODS)}")
    code = _METHODS[method]
    if code == RK4:
        if dt is None:
            raise ValueError("method='rk4' needs a step size dt")
        dt = positive("dt", dt)
    elif dt is not None:
        raise ValueError("dt applies to method='rk4'; DOPRI5 uses rtol/atol, first_step, max_step")
    rtol = positive("rtol", rtol)
    if rtol < 10 * _EPS:
        raise ValueError(f"rtol={rtol:g} is below 10 machine epsilons")
    if max_steps is None:
        max_steps = 2**62 if code == RK4 else limits.DEFAULT_MAX_STEPS
    return Stepping(
        code=code, dt=dt or 0.0, rtol=rtol, atol=non_negative("atol", atol),
        h0=0.0 if first_step is None else positive("first_step", first_step),
        hmax=math.inf if max_step == math.inf else positive("max_step", max_step),
        max_steps=limits.check_count("max_steps", max_steps, 2**62, minimum=1),
        n_sub=limits.check_count("event_subdivisions", event_subdivisions, _MAX_SUBDIVISIONS,
                                 minimum=1),
        bound=_bound(bound),
    )


def _batch_event_arrays(model: Model, events: Event | Sequence[Event],
                        batch_events: Sequence[Event | Sequence[Event]],
                        k: int) -> list[EventArrays]:
    """The checked :class:`EventArrays` of each of the ``k`` trajectories (``batch_events``)."""
    if events is not None and (isinstance(events, Hyperplane | ObservableCrossing)
                               or len(events)):
        raise ValueError("give events (the same for every trajectory) or batch_events (one "
                         "set per trajectory), not both")
    if isinstance(batch_events, Hyperplane | ObservableCrossing) or len(batch_events) != k:
        raise ValueError(f"batch_events needs one set of events per trajectory: {k} for this "
                         f"batch")
    rows = [event_arrays(model, e) for e in batch_events]
    shape = [(tuple(r.obs >= 0), r.c.size) for r in rows]
    if any(sh != shape[0] for sh in shape):
        raise ValueError("every set of batch_events must have the same number of events, of "
                         "the same kinds (Hyperplane or ObservableCrossing) in the same order")
    return rows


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
    backend: str = "numba",
    batch_events: Sequence[Event | Sequence[Event]] | None = None,
) -> Trajectory:
    r"""Integrate a flow, batched over initial conditions and parameter points.

    Parameters
    ----------
    model
        A flow (``model.kind == "ode"``).
    y0
        Initial state ``(dim,)`` or batch ``(k, dim)``.
    t_span
        ``(t0, t1)`` with ``t1 > t0``, checked by
        :func:`~dynsys.integration.inputs.check_span`: at most
        :data:`~dynsys.core.limits.MAX_STEPS` RK4 steps, or :data:`~dynsys.core.limits.MAX_SPAN`
        for DOPRI5.
    params
        Defaults if ``None``; a mapping (values may be 1-D arrays: a sweep),
        a vector, or an array ``(k, n_params)``; broadcast against ``y0``
        (see :func:`~dynsys.integration.inputs.batch_inputs`).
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
        stops with status :data:`~dynsys.integration.steps.MAX_STEPS`, which is neither success
        nor divergence.
    bound
        Stop a trajectory with status :data:`~dynsys.integration.steps.LEFT_BOUND` when
        ``max|y_i| > bound``.
    first_step, max_step
        DOPRI5 initial step (default: automatic) and maximum step.
    backend
        ``"numba"`` (the compiled engine) or ``"scipy"``: :func:`scipy.integrate.solve_ivp` with
        ``DOP853`` at ``rtol``/``atol`` for either ``method``, one trajectory after the other
        (:mod:`dynsys.integration.scipy_drivers`; ``event_subdivisions`` does not apply).
    batch_events
        Instead of ``events``: one set of events per trajectory of the (broadcast) batch, all
        sets of the same length and kinds in the same order, e.g. a Poincaré section chosen
        per initial condition.  The whole batch is still one compiled call (in parallel);
        ``t_events[i]`` holds the events of set ``i``.

    Returns
    -------
    Trajectory
        Always batched: ``y`` has shape ``(k, n_t, dim)``.  ``meta["backend"]`` names the
        engine; on SciPy ``meta["solver"]`` is ``"DOP853"``, ``rtol``/``atol`` are recorded for
        either method and ``n_rejected`` is ``None`` (not reported by ``solve_ivp``).

    Raises
    ------
    ValueError, TypeError
        For invalid input (:class:`~dynsys.core.validate.ModelError`) or a span, step count or
        output over the limits (:class:`~dynsys.core.limits.LimitError`), before any compiled
        code runs.
    """
    if not isinstance(model, Model):
        raise TypeError(f"expected a dynsys Model, got {type(model).__name__}")
    if model.kind != "ode":
        raise ValueError(f"model {model.name!r} is a map; use dynsys.iterate")
    scipy = check_backend(backend) == "scipy"
    try:
        t0, t1 = (float(v) for v in t_span)
    except (TypeError, ValueError):
        raise ValueError(f"t_span must be a pair (t0, t1) of numbers, got {t_span!r}") from None
    if not (math.isfinite(t0) and math.isfinite(t1)) or t1 <= t0:
        raise ValueError(f"t_span must be finite with t1 > t0, got {t_span!r}")
    code, dt, rtol, atol, h0, hmax, max_steps, n_sub, bnd = stepping(
        method, dt, rtol, atol, first_step=first_step, max_step=max_step, max_steps=max_steps,
        event_subdivisions=event_subdivisions, bound=bound)
    check_span(t1 - t0, dt if code == RK4 else None, "integrate")
    Y0, P, _ = batch_inputs(model, y0, params)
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
    max_events = limits.check_count("max_events", max_events, _MAX_OUTPUT, minimum=1)
    per_row = None
    if batch_events is not None:
        per_row = _batch_event_arrays(model, events, batch_events, Y0.shape[0])
        ev = per_row[0]
    else:
        ev = event_arrays(model, events)
    k, n, m = Y0.shape[0], model.dim, ev.c.size
    _check_output("output samples (pass a coarser t_eval)", k, te.size, n)
    _check_output("stored events (lower max_events)", k, m, max_events, n + 1)
    out = np.full((k, te.size, n), np.nan)
    ev_t = np.full((k, m, max_events), np.nan)
    ev_y = np.full((k, m, max_events, n), np.nan)
    ev_cnt = np.zeros((k, m), dtype=np.int64)
    y_end = np.empty((k, n))
    info_i = np.zeros((k, 4), dtype=np.int64)
    info_f = np.zeros((k, 2))
    if scipy:
        from dynsys.integration.scipy_drivers import SOLVER, integrate_batch

        integrate_batch(model, (t0, t1), Y0, P, te, ev if per_row is None else per_row, out,
                        ev_t, ev_y, ev_cnt, y_end, info_i, info_f, rtol=rtol, atol=float(atol),
                        first_step=h0 or None, max_step=hmax, max_steps=max_steps, bound=bnd)
    else:
        cm = model.compiled
        ev_args: tuple = (ev.normal, ev.obs, ev.c, ev.direction, ev.terminal)
        batch, batched = _integrate_batch, (6, 7, 22, 23, 24, 25, 26, 27, 28)
        if per_row is not None:
            ev_args = tuple(np.stack([getattr(e, name) for e in per_row])
                            for name in ("normal", "obs", "c", "direction", "terminal"))
            batch, batched = _integrate_batch_events, (6, 7, 16, 17, 18, 19, 20, *batched[2:])
        args = (cm.rhs, cm.obs, cm.n_obs, code, t0, t1, Y0, P, te, float(dt), rtol, float(atol),
                h0, hmax, max_steps, bnd, *ev_args, n_sub, out, ev_t, ev_y, ev_cnt, y_end,
                info_i, info_f)
        _run(batch, _integrate_core, args, batched=batched)
    status = info_i[:, 0].copy()
    return Trajectory(
        t=te, y=out, status=status, message=_messages(status, info_f[:, 0]),
        nfev=info_i[:, 1].copy(), t_final=info_f[:, 0].copy(), y_final=y_end, params=P,
        state_names=model.state_names, param_names=model.param_names,
        t_events=ev_t, y_events=ev_y, n_events=ev_cnt,
        meta=make_meta(
            method, model=model.name, kind="ode", t_span=(t0, t1),
            dt=dt if code == RK4 and not scipy else None,
            rtol=rtol if code == DOPRI5 or scipy else None,
            atol=float(atol) if code == DOPRI5 or scipy else None, bound=bound,
            events=(tuple(repr(e) for e in ev.events) if per_row is None
                    else [[repr(e) for e in row.events] for row in per_row]),
            n_accepted=info_i[:, 2].tolist(),
            n_rejected=None if scipy else info_i[:, 3].tolist(), backend=backend,
            **({"solver": SOLVER} if scipy else {}),
        ),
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
        :data:`~dynsys.core.limits.MAX_STEPS` (:func:`~dynsys.integration.inputs.check_iterations`).
    every
        Record every ``every``-th iterate.
    bound
        Stop with :data:`~dynsys.integration.steps.LEFT_BOUND` when ``max|y_i| > bound``.

    Returns
    -------
    Trajectory
        ``t`` holds the iteration numbers (counted from the end of the
        transient), ``y`` the orbit ``(k, n // every + 1, dim)``.  The message of a
        trajectory that diverged names its first non-finite or out-of-bound iterate,
        counted from ``y0`` with the transient (``at iteration 5``: :math:`y_5`; 0 when ``y0``
        is out of bound); its ``t_final`` is the last good iterate's number counted, like
        ``t``, from the end of the transient.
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
    # the failed iterate's number from y0 (transient included): the one after the good ones,
    # or 0 for a y0 already out of bound; ``t_final`` counts from the end of the transient
    failed_at = info_i[:, 2] + (np.max(np.abs(Y0), axis=1) <= bnd)
    return Trajectory(
        t=np.arange(n_out, dtype=float) * every, y=out, status=status,
        message=_messages(status, failed_at, "at iteration {:d}"),
        nfev=info_i[:, 1].copy(), t_final=t_final,
        y_final=y_end, params=P, state_names=model.state_names, param_names=model.param_names,
        meta=make_meta("iterate", model=model.name, kind="map", n=n, transient=transient,
                       every=every, bound=bound),
    )
