r"""Periods and labels of orbits: repetition of a map orbit, loops of a flow cycle, flip parents.

* :func:`repetition_period` and :func:`least_period` — the smallest :math:`k` with
  :math:`x_{n+k} = x_n` along sampled points of a map's orbit;
* :func:`loop_count` and :func:`period_label` — the label of a flow's cycle: the fewest maxima
  per period of any coordinate (its loops), never fewer than its returns to a section;
* :func:`flip_parent` — whether a cycle is period-doubled: a cycle of half the label and half
  the period that lies between the points it split into.

These are the rules by which :func:`dynsys.analysis.attractors.detection.detect` names cycles
and :func:`dynsys.analysis.attractors.orbit_diagram.orbit_diagram` names the orbits either
side of a bifurcation.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from dynsys.analysis.orbits.periodic import PeriodicOrbit
from dynsys.core import limits
from dynsys.core.model import Model
from dynsys.integration.drivers import integrate
from dynsys.integration.inputs import positive
from dynsys.integration.steps import SUCCESS

if TYPE_CHECKING:
    pass

__all__ = ["LOOP_PROMINENCE", "LOOP_SAMPLES", "PARENT_PERIOD_RTOL", "flip_parent", "least_period",
           "loop_count", "period_label", "repetition_period"]

#: Largest relative difference between a flip parent's period and half the period of the
#: doubled orbit (:func:`flip_parent`).
PARENT_PERIOD_RTOL = 0.05

#: A local maximum of a coordinate over one period of a cycle is a turn when its prominence is
#: at least this fraction of the coordinate's range (:func:`loop_count`).
LOOP_PROMINENCE = 1e-3

#: Samples per period of the cycle whose loops :func:`period_label` counts.
LOOP_SAMPLES = 4096


def repetition_period(points: np.ndarray, tol: float, max_period: int) -> int | None:
    r"""Smallest period :math:`k \le` ``max_period`` of the sequence ``points``.

    The smallest :math:`k` with :math:`\max_i \lVert P_{i+k} - P_i\rVert_\infty \le` ``tol``.

    ``None`` if no such :math:`k` (or fewer than :math:`2k` points).
    """
    pts = np.asarray(points, dtype=float)
    for k in range(1, max_period + 1):
        if pts.shape[0] < 2 * k + 1:
            return None
        if np.max(np.abs(pts[k:] - pts[:-k])) <= tol:
            return k
    return None


def least_period(orbit: np.ndarray, k: int, rtol: float = 1e-6) -> int:
    r"""The least period of a period-:math:`k` point: the name of its orbit (maps; for a flow's
    cycle the least number of returns, which :func:`period_label` turns into its label).

    Parameters
    ----------
    orbit
        ``(q, dim)``: the point :math:`x_0` and its successive images :math:`x_1, x_2, \dots`
        (iterates of a map, or returns to a Poincaré section); ``q = k + 1`` for the full
        period (fewer rows only test the periods they reach).
    k
        A period of :math:`x_0`: :math:`x_k = x_0`.
    rtol
        :math:`x_m` equals :math:`x_0` when :math:`\lVert x_m - x_0\rVert_\infty \le`
        ``rtol`` :math:`(1 + \lVert x_0\rVert_\infty)` (refined orbits are exact to about
        ``1e-7``).

    Returns
    -------
    int
        The least :math:`m` dividing :math:`k` with :math:`x_m = x_0`; ``k`` if none is smaller.
        A fixed point found as a period-3 point has least period 1.
    """
    x = np.asarray(orbit, dtype=float)
    tol = rtol * (1.0 + float(np.max(np.abs(x[0]))))
    for m in range(1, k):
        if k % m == 0 and m < x.shape[0] and np.max(np.abs(x[m] - x[0])) <= tol:
            return m
    return k


def _turns(h: np.ndarray, prominence: float) -> int:
    """Local maxima of the periodic sequence ``h`` (one period) whose prominence is at least
    ``prominence * ptp(h)``; the sequence is repeated on both sides, so that a peak's bases are
    sought around the whole cycle."""
    from scipy.signal import find_peaks

    m = h.size
    peaks, _ = find_peaks(np.concatenate([h, h, h]), prominence=prominence * float(np.ptp(h)))
    return int(np.count_nonzero((peaks >= m) & (peaks < 2 * m)))


def loop_count(samples: np.ndarray, prominence: float = LOOP_PROMINENCE) -> int:
    r"""The loops of a closed curve: the fewest turns that any of its coordinates makes.

    Parameters
    ----------
    samples
        ``(m, dim)``: one period of a cycle, :math:`y(t_j)` at :math:`t_j = jT/m`,
        :math:`j = 0, \dots, m - 1` (the end point :math:`y(T) = y(0)` left out), ``m >= 3``.
    prominence
        A maximum counts when its prominence is at least this fraction of the coordinate's
        range (:data:`LOOP_PROMINENCE`).

    Returns
    -------
    int
        :math:`L = \min_i M_i` over the coordinates that vary (range above ``1e-6`` of the
        largest: a coordinate constant on an invariant subspace has no vote), where :math:`M_i`
        is the number of local maxima :math:`t_*` of :math:`y_i` per period, taken cyclically,
        with prominence

        .. math:: p(t_*) = y_i(t_*) - \max\bigl(\min_{[t_l, t_*]} y_i,\ \min_{[t_*, t_r]} y_i\bigr)
                  \ \ge\ \texttt{prominence}\,\bigl(\max y_i - \min y_i\bigr),

        :math:`t_l < t_* < t_r` the nearest times (around the cycle) where :math:`y_i` exceeds
        :math:`y_i(t_*)` (the global maximum has :math:`p` = the range).  Each :math:`M_i`
        counts the returns to the maxima section :math:`\dot y_i = 0,\ \ddot y_i < 0`.
        0 when no coordinate varies.

    Notes
    -----
    A maximum of a coordinate is a turn of the cycle; a turn that every coordinate makes is a
    loop.  The fewest over the coordinates, not the maxima of one projection: a coordinate can
    turn twice in a loop, and an oblique projection of a cycle with sharp corners has maxima of
    its own.  Measured on one period of 4096 samples of refined cycles: the spinning particle's
    quasi-periodic II cycle (:math:`\gamma = 1`, :math:`b_3 = 0.9`) has 2 maxima of
    :math:`X, Y, \omega` (its :math:`(X, Y)` loop winds around :math:`s = 0`) and 1 of
    :math:`v`; the Van der Pol cycle at :math:`\mu = 5` has 1 maximum of each coordinate but 3
    along its principal axis (two of prominence 0.005 of the range), while the particle's
    window cycle (:math:`b_3 = 0.856`) has its small loop at 0.019 of the range along its
    principal axis and 0.011 at :math:`b_3 = 0.86`: no tolerance on a principal-axis count
    separates the two.

    The tolerance: a spurious maximum raises :math:`L` only if every coordinate has one, a real
    maximum below the tolerance lowers it.  The smallest real maximum that decides a count, of
    the cycles below, is 0.021 of its range (:math:`Y` of the particle's 6-loop cycle at
    :math:`b_3 = 0.86`); the samples of a refined cycle carry errors of order ``1e-9`` of the
    range.  ``1e-3`` is 20 times below the one and far above the other.  A maximum narrower
    than a few sample spacings can be missed (then it does not count).

    :math:`L` is a property of the cycle in the model's coordinates (a linear change of
    coordinates can mix a coordinate with few turns into ones with more).  Equal to the
    returns to the section of :func:`detect` for the particle's quasi-periodic I and II, its
    period-doubled cycle (:math:`b_3 = 0.82`) and the window of period 6 at
    :math:`b_3 = 0.95`; Rössler's cycles of 1, 2, 4 and 3 returns; the Van der Pol cycle
    (:math:`\mu = 0.1` to 10); Lorenz's cycles at :math:`\rho = 350, 160, 148.5, 100.5, 99.65`
    (1, 3, 3, 2, 4).  More than the returns for the particle's window (3 loops, 2 returns at
    :math:`b_3 = 0.856`) and its doubling (6 loops, 4 returns at 0.86).
    """
    x = np.asarray(samples, dtype=float)
    if x.ndim != 2 or x.shape[0] < 3 or not np.all(np.isfinite(x)):
        raise ValueError(f"samples must be a finite (m, dim) array with m >= 3, got shape "
                         f"{x.shape}")
    positive("prominence", prominence)
    span = np.ptp(x, axis=0)
    if not span.max() > 0:
        return 0
    return min(_turns(x[:, i], prominence) for i in np.flatnonzero(span > 1e-6 * span.max()))


def period_label(model: Model, point: np.ndarray, period: float, params: np.ndarray,
                 returns: int = 1, *, samples: int = LOOP_SAMPLES, rtol: float = 1e-10,
                 atol: float = 1e-12, max_steps: int | None = None,
                 backend: str = "numba") -> int:
    r"""The period label :math:`k` of a periodic orbit: the ``k`` of its name ``periodic_k``.

    Parameters
    ----------
    model
        A flow (a map: ``returns`` is returned).
    point, period
        A point of the cycle and its period :math:`T` (e.g. a refined
        :class:`~dynsys.analysis.orbits.periodic.PeriodicOrbit`).
    params
        Parameter vector.
    returns
        The least number of returns of the cycle to a section (:func:`least_period`), or for a
        map the least period.
    samples
        Samples of the period for :func:`loop_count`.
    rtol, atol, max_steps, backend
        Of the integration of one period (:func:`~dynsys.integration.drivers.integrate`).

    Returns
    -------
    int
        For a flow :math:`\max(\text{returns}, L)`, :math:`L` the :func:`loop_count` of the
        cycle integrated over :math:`[0, T)`: a hyperplane section (e.g.
        :func:`~dynsys.analysis.orbits.poincare.principal_section`) misses a loop that stays on one
        side of the plane, so a cycle has at least as many loops as every coordinate has
        maxima; and never fewer than the section's returns.  ``returns`` if the integration
        fails.  The one rule by which :func:`detect` and
        :func:`~dynsys.analysis.attractors.orbit_diagram.orbit_diagram` label a flow's cycles.
    """
    if model.kind == "map":
        return int(returns)
    limits.check_count("samples", samples, limits.MAX_GRID_POINTS, minimum=3)
    t = np.arange(samples) * (float(period) / samples)
    tr = integrate(model, np.asarray(point, dtype=float), (0.0, float(period)), params,
                   t_eval=t, rtol=rtol, atol=atol, max_steps=max_steps, backend=backend)
    if tr.status[0] < SUCCESS or not np.all(np.isfinite(tr.y[0])):
        return int(returns)
    return max(int(returns), loop_count(tr.y[0]))


def flip_parent(orbit: PeriodicOrbit, points: np.ndarray, candidate: PeriodicOrbit,
                candidate_points: np.ndarray, *,
                period_rtol: float = PARENT_PERIOD_RTOL) -> bool:
    r"""Is ``candidate`` the orbit that ``orbit`` was born from in a period doubling?

    Parameters
    ----------
    orbit
        A periodic orbit of period :math:`T` with :math:`k = 2m` section points.
    points
        ``(k, dim)``: those points :math:`P_0, \dots, P_{k-1}` in the order visited (maps: the
        iterates).
    candidate
        An orbit found with :math:`m` returns (maps: a period-:math:`m` point), of period
        :math:`T_c`, on the same section.
    candidate_points
        ``(m + 1, dim)``: ``candidate.point`` :math:`Q_0` and its returns (iterates)
        :math:`Q_1, \dots, Q_m`.
    period_rtol
        Tolerance of condition 3.

    Returns
    -------
    bool
        ``True`` when all of

        1. the candidate converged and has a real multiplier below :math:`-1`
           (:attr:`~dynsys.analysis.orbits.periodic.PeriodicOrbit.flip`);
        2. its least period is :math:`m` (:func:`least_period`: not a fixed point of a map
           taken as a period-:math:`m` point, whose multipliers are powers of its own);
        3. its period is half the orbit's, :math:`|T_c - T/2| \le` ``period_rtol``
           :math:`T/2` (maps: :math:`T_c = m`, :math:`T = k` exactly);
        4. it lies between the points it split into: each :math:`Q_i` (:math:`i < m`) is, for
           some :math:`j < m`, no farther from the midpoint of :math:`P_j` and :math:`P_{j+m}`
           than half their distance,
           :math:`\lVert Q_i - (P_j + P_{j+m})/2\rVert_\infty \le
           \tfrac12\lVert P_j - P_{j+m}\rVert_\infty`.

        :func:`detect` asks besides that the candidate's :func:`period_label` is half the
        orbit's (for flows: its loops; maps: :math:`m` and :math:`k`).

    Notes
    -----
    At a flip the doubled orbit leaves its parent along the eigenvector of the multiplier
    :math:`-1`, so that :math:`P_j, P_{j+m} = Q_j \pm a e + O(a^2)` and :math:`T = 2T_c + O(a^2)`
    in its amplitude :math:`a`: condition 4 holds with the ratio of the two sides
    :math:`O(a)`, and condition 3 with a relative error :math:`O(a^2)`.  The periods are
    refined by shooting to about ``1e-7``, so the tolerances are set by how far the doubled
    orbit has grown from its parent, not by the numerics.  Measured over the whole stable range
    of each doubled orbit, the ratio of condition 4 is at most 0.32 for the logistic map's
    2-cycle (exactly :math:`\sqrt{(r - 3)/(r + 1)}`), 0.43 for the Hénon map's, 0.27 for
    Rössler's first two doublings and 0.51 for the spinning particle's cascade; :math:`T/2T_c`
    stays within 1 % of 1.  A coexisting cycle that is not the parent — of :math:`p` turns,
    offered as the parent of an orbit of :math:`2p \pm 1` turns in a periodic window — has
    :math:`T/2T_c \approx 1 \pm 1/2p`, at least 6 % off for :math:`p \le 8`; so
    ``period_rtol = 0.05`` separates the two.
    """
    k = np.shape(points)[0]
    if k % 2 or not (candidate.success and candidate.flip):
        return False
    m = k // 2
    q = np.asarray(candidate_points, dtype=float)
    if q.shape[0] < m + 1 or least_period(q, m) != m:
        return False
    half = 0.5 * orbit.period
    if abs(candidate.period - half) > period_rtol * half:
        return False
    p = np.asarray(points, dtype=float)
    mid = 0.5 * (p[:m] + p[m:])  # (m, dim)
    radius = 0.5 * np.max(np.abs(p[:m] - p[m:]), axis=1)  # (m,)
    dist = np.max(np.abs(q[:m, None, :] - mid[None, :, :]), axis=2)  # (m, m): Q_i to mid_j
    return bool(np.all(np.any(dist <= radius[None, :], axis=1)))
