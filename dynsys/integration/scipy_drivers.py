r"""The SciPy backend of :func:`~dynsys.integration.drivers.integrate`: trajectories on solve_ivp.

``integrate(..., backend="scipy")`` validates its input exactly as on the compiled engine and
then hands the batch to :func:`integrate_batch` (the backend
:data:`~dynsys.integration.backends.SCIPY`), which fills the same output arrays as the
compiled trajectory core (:class:`~dynsys.integration.backends.BatchArrays`), one trajectory
after the other, with
:func:`scipy.integrate.solve_ivp` on the model's NumPy callables
(:meth:`~dynsys.core.model.Model.numpy_rhs`, lambdified from the SymPy expressions, not the
numba kernels).  The result is the same :class:`~dynsys.integration.trajectory.Trajectory`,
so the two engines check each other on any model.

Layout of the SciPy backend, one concept per module, each beside the compiled module it
checks:

* :mod:`dynsys.integration.scipy_drivers` (this module) — trajectories, events and the
  guarded solver (:func:`solve`) the others integrate with;
* :mod:`dynsys.analysis.lyapunov.scipy_lyapunov` — Benettin/QR spectra on the variational equations;
* :mod:`dynsys.analysis.orbits.scipy_equilibria` — equilibria by :func:`scipy.optimize.root` from
  the seeds of :func:`~dynsys.analysis.orbits.equilibria.find_equilibria`;
* :mod:`dynsys.analysis.orbits.scipy_periodic` — periodic orbits by shooting with ``solve_ivp`` and
  :func:`scipy.optimize.root`.

:func:`~dynsys.analysis.attractors.detection.detect` and
:func:`~dynsys.analysis.attractors.classification.classify`
take ``backend`` too and pass it to every integration and refinement they run.

Notes
-----
Every run uses ``DOP853``, the explicit Dormand–Prince 8(5,3) pair of [HNW]_ (section II.10),
at the run's ``rtol``/``atol``, whatever the compiled ``method``: ``solve_ivp`` has no
fixed-step RK4, and its ``RK45`` is the very Dormand–Prince 5(4) pair of ``"dopri5"``; a
check wants a different, higher-order discretisation, so that agreement to the tolerance
tests the compiled engine's error and not one shared with it.  DOP853 is explicit, so no
Jacobian is needed (the implicit ``solve_ivp`` methods, which would take the symbolic
Jacobian as ``jac``, are not used).

Statuses
--------
The solver is ``DOP853`` extended through SciPy's documented ``OdeSolver`` interface
(``_step_impl``) so that a trajectory stops as on the compiled engine, with the codes of
:mod:`dynsys.integration.steps` and the last good state: after ``max_steps`` accepted steps
(:data:`~dynsys.integration.steps.MAX_STEPS`), at a step ending on a non-finite state or on
step-size underflow (:data:`~dynsys.integration.steps.DIVERGED`) or outside
``max|y_i| <= bound`` (:data:`~dynsys.integration.steps.LEFT_BOUND`).

Events
------
Each :class:`~dynsys.integration.events.Hyperplane` or
:class:`~dynsys.integration.events.ObservableCrossing` becomes a ``solve_ivp`` event function
with the same ``direction`` and ``terminal`` count (both libraries share the convention).
``solve_ivp`` compares the signs at the ends of each step only, so two crossings of one event
within one step are not seen (the compiled engine samples ``event_subdivisions`` interior
points); keep ``max_step`` below half the shortest return time when that matters.

References
----------
.. [HNW] E. Hairer, S. P. Nørsett and G. Wanner, *Solving Ordinary Differential Equations I:
   Nonstiff Problems*, 2nd ed., Springer (1993).
.. [SciPy] P. Virtanen *et al.*, "SciPy 1.0: fundamental algorithms for scientific computing
   in Python", *Nature Methods* 17, 261-272 (2020).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.integrate import DOP853, solve_ivp

from dynsys.core.model import Model
from dynsys.integration.events import EventArrays
from dynsys.integration.steps import (
    DIVERGED,
    LEFT_BOUND,
    MAX_STEPS,
    STATUS_MESSAGES,
    SUCCESS,
    TERMINAL_EVENT,
)

if TYPE_CHECKING:
    from dynsys.integration.backends import BatchArrays, BatchRun

__all__ = ["SOLVER", "Outcome", "event_functions", "integrate_batch", "solve"]

#: The ``solve_ivp`` method of every SciPy-backend run.
SOLVER = "DOP853"


@dataclass
class Outcome:
    """How one guarded ``solve_ivp`` run ended.

    Attributes
    ----------
    t, y
        Last good time and state: the end of the span, the terminal event, or the last
        accepted step before a failure.
    status
        A code of :mod:`dynsys.integration.steps`.
    steps, nfev
        Accepted steps and right-hand side evaluations.
    t_events, y_events
        Per event, the crossing times ``(c,)`` and states ``(c, dim)`` (``solve_ivp``'s).
    t_eval, y_eval
        The output times reached and the states there ``(len(t_eval), dim)``.
    """

    t: float
    y: np.ndarray
    status: int = SUCCESS
    steps: int = 0
    nfev: int = 0
    t_events: Sequence[np.ndarray] = ()
    y_events: Sequence[np.ndarray] = ()
    t_eval: np.ndarray | None = None
    y_eval: np.ndarray | None = None


class _Guarded(DOP853):
    """DOP853 that stops as the compiled integrator does, recording into an :class:`Outcome`."""

    def __init__(self, fun: Callable, t0: float, y0: np.ndarray, t_bound: float, *,
                 max_steps: int, bound: float, outcome: Outcome, **options: Any) -> None:
        super().__init__(fun, t0, y0, t_bound, **options)
        self._max_steps = max_steps
        self._bound = bound
        self._outcome = outcome

    def _step_impl(self) -> tuple[bool, str | None]:
        out = self._outcome
        if out.steps >= self._max_steps:
            out.status = MAX_STEPS
        else:
            ok, message = super()._step_impl()
            if not ok:  # the step size underflowed (also how a NaN state ends)
                out.status = DIVERGED
                return False, message
            if not np.all(np.isfinite(self.y)):
                out.status = DIVERGED
            elif np.max(np.abs(self.y)) > self._bound:
                out.status = LEFT_BOUND
            else:
                out.steps += 1
                out.t, out.y = self.t, self.y
                return True, None
        return False, STATUS_MESSAGES[out.status]


def solve(
    rhs: Callable[[float, np.ndarray], np.ndarray],
    t_span: tuple[float, float],
    y0: np.ndarray,
    *,
    rtol: float,
    atol: float,
    max_steps: int,
    bound: float = math.inf,
    first_step: float | None = None,
    max_step: float = math.inf,
    t_eval: np.ndarray | None = None,
    events: Sequence[Callable] = (),
) -> Outcome:
    """One trajectory with ``solve_ivp`` (:data:`SOLVER`), stopped as the compiled engine does.

    Parameters
    ----------
    rhs
        ``f(t, y) -> dy`` (e.g. :meth:`~dynsys.core.model.Model.numpy_rhs`).
    t_span, y0
        ``(t0, t1)`` and the initial state.
    rtol, atol, first_step, max_step
        Passed to ``solve_ivp`` (``first_step=None``: automatic).
    max_steps, bound
        Stop after ``max_steps`` accepted steps, or at a step ending outside
        ``max|y_i| <= bound`` (see :mod:`dynsys.integration.scipy_drivers`).
    t_eval
        Increasing output times (``None``: none).
    events
        ``solve_ivp`` event functions (:func:`event_functions`).

    Returns
    -------
    Outcome
    """
    y0 = np.array(y0, dtype=float)
    times = np.array([] if t_eval is None else t_eval, dtype=float)
    out = Outcome(t=float(t_span[0]), y=y0)
    with np.errstate(all="ignore"):  # a diverging state ends as DIVERGED, not as a warning
        sol = solve_ivp(rhs, t_span, y0, method=_Guarded, t_eval=times,
                        events=list(events) or None, rtol=rtol, atol=atol, first_step=first_step,
                        max_step=max_step, max_steps=max_steps, bound=bound, outcome=out)
    out.nfev = int(sol.nfev)
    out.t_eval = np.asarray(sol.t, dtype=float)
    out.y_eval = np.reshape(sol.y, (y0.size, out.t_eval.size)).T  # [] when nothing was output
    if events:
        out.t_events, out.y_events = sol.t_events, sol.y_events
    if sol.status == 1:  # the terminating crossing is the latest one recorded
        last = max((e for e in range(len(events)) if sol.t_events[e].size),
                   key=lambda e: sol.t_events[e][-1])
        out.t, out.y = float(sol.t_events[last][-1]), sol.y_events[last][-1]
        out.status = TERMINAL_EVENT
    return out


def event_functions(model: Model, ev: EventArrays, p: np.ndarray) -> list[Callable]:
    r"""The events ``ev`` of ``model`` at parameters ``p`` as ``solve_ivp`` event functions.

    :math:`g_e(t, y) = n_e\cdot y + [\mathrm{obs}_{k_e}(t, y)] - c_e`, as in
    :class:`~dynsys.integration.events.EventArrays`, with ``direction`` and ``terminal`` set.
    """
    obs = model.numpy_observables(p) if np.any(ev.obs >= 0) else None
    fns = []
    for normal, k, c, direction, terminal in zip(ev.normal, ev.obs, ev.c, ev.direction,
                                                 ev.terminal):
        def g(t: float, y: np.ndarray, normal: np.ndarray = normal, k: int = int(k),
              c: float = float(c)) -> float:
            return float(normal @ y) - c + (float(obs(t, y)[k]) if k >= 0 else 0.0)

        g.direction, g.terminal = int(direction), int(terminal)  # type: ignore[attr-defined]
        fns.append(g)
    return fns


def integrate_batch(run: BatchRun, out: BatchArrays) -> None:
    """Integrate every row of a checked batch with :func:`solve`, filling its arrays.

    The body of :data:`~dynsys.integration.backends.SCIPY`.

    Parameters
    ----------
    run
        The validated run of :func:`~dynsys.integration.drivers.integrate`: model, span,
        batch ``(k, dim)``, ``(k, n_params)``, non-decreasing output times, events (one
        :class:`~dynsys.integration.events.EventArrays`, or one per row: ``batch_events``)
        and its settings, of which ``rtol``, ``atol``, ``h0`` (``first_step``, 0: automatic),
        ``hmax``, ``max_steps`` and ``bound`` apply (:func:`solve`).
    out
        The arrays of :class:`~dynsys.integration.backends.BatchArrays`, pre-filled, written
        as its contract says; ``info_i[:, 3]`` (rejected steps) is not known and stays 0, and
        ``info_f[:, 1]`` (last step size) is not written.
    """
    s = run.stepping
    options = {"rtol": s.rtol, "atol": float(s.atol), "first_step": s.h0 or None,
               "max_step": s.hmax, "max_steps": s.max_steps, "bound": s.bound}
    model, t_span, t_eval, ev = run.model, run.t_span, run.t_eval, run.events
    times, rows = np.unique(t_eval, return_inverse=True)  # solve_ivp wants increasing times
    cap = out.t_events.shape[2]
    for i, (y0, p) in enumerate(zip(run.y0, run.params)):
        res = solve(model.numpy_rhs(p), t_span, y0, t_eval=times,
                    events=event_functions(model, ev if isinstance(ev, EventArrays) else ev[i],
                                           p), **options)
        reached = rows < res.t_eval.size
        out.y[i, reached] = res.y_eval[rows[reached]]
        out.y[i, t_eval <= t_span[0]] = y0
        for e, (te, ye) in enumerate(zip(res.t_events, res.y_events)):
            c = min(te.size, cap)
            out.n_events[i, e] = te.size
            if c:  # (solve_ivp's states of an event that never occurred have shape (0,))
                out.t_events[i, e, :c], out.y_events[i, e, :c] = te[:c], ye[:c]
        out.y_final[i] = res.y
        out.info_i[i, :3] = res.status, res.nfev, res.steps
        out.info_f[i, 0] = res.t
