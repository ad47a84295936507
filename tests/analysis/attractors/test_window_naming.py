"""Periodic windows are named by their own period; a period doubling needs its flip parent.

The spinning particle (γ = 1) has a periodic window inside the chaos of its cascade: at
b₃ = 0.856 a stable cycle of period 14.0454 (three maxima of every coordinate per period), which
coexists with unstable cycles that have flipped long before (the one of period 10.03 has a
multiplier −3.89).  Such a cycle is no parent: its period is not half the window's.  The
cycle's small middle loop does not reach the principal section (2 section points), and the
cycle is named by its loops: ``periodic_3``.  Inside the window the cycle doubles (3 → 6
loops, 2 → 4 section points at b₃ = 0.86), and that orbit is ``period_doubled``.  Map
divergence messages name the iteration of the first bad iterate.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp

from dynsys.analysis.attractors.classification import Classification, classify
from dynsys.analysis.attractors.detection import detect
from dynsys.analysis.attractors.orbit_diagram import orbit_diagram
from dynsys.analysis.attractors.periods import (
    LOOP_PROMINENCE,
    flip_parent,
    least_period,
    loop_count,
    period_label,
)
from dynsys.analysis.orbits.periodic import PeriodicOrbit, find_periodic_orbit
from dynsys.analysis.orbits.poincare import PoincareMap, principal_section
from dynsys.core.model import ODE, Model
from dynsys.integration.drivers import integrate, iterate
from dynsys.integration.events import Hyperplane
from dynsys.models.classic import henon_map, logistic_map, rossler, van_der_pol
from dynsys.models.particle.reduced import reduced_particle
from dynsys.studies.particle.naming import IC_BOX, particle_state


def _particle(b3: float) -> Classification:
    return classify(reduced_particle(), {"gamma": 1.0, "b3": b3}, n_ics=8, seed=0,
                    ic_box=IC_BOX, namer=particle_state)


def _orbit(period: float, mu: float, point: np.ndarray | float) -> PeriodicOrbit:
    """A converged orbit with one non-trivial multiplier ``mu`` (and the trivial 1)."""
    return PeriodicOrbit(point=np.atleast_1d(np.asarray(point, dtype=float)), period=period,
                         multipliers=np.array([mu, 1.0], dtype=complex), trivial=1)


def test_flip_parent_on_constructed_data() -> None:
    # a 2-cycle P0 = 0.4, P1 = 0.85 of period 10 (two returns); its parent's returns are
    # Q0 = Q1 = 0.7: between P0 and P1 (midpoint 0.625, half-distance 0.225)
    child = _orbit(10.0, 0.5, 0.4)
    pts = np.array([[0.4], [0.85]])

    def parent(period: float = 5.0, mu: float = -1.3, q: float = 0.7) -> tuple:
        return _orbit(period, mu, q), np.array([[q], [q]])

    assert flip_parent(child, pts, *parent())
    assert flip_parent(child, pts, *parent(period=5.2))  # 4 % off half the period
    assert not flip_parent(child, pts, *parent(period=7.0))  # a cycle of another period
    assert not flip_parent(child, pts, *parent(q=0.9))  # 0.275 from the midpoint: far away
    assert not flip_parent(child, pts, *parent(mu=-0.9))  # no multiplier below -1
    assert not flip_parent(child, pts, *parent(mu=-1.3 + 0.1j))  # complex, not a flip
    failed = PeriodicOrbit(point=np.array([0.7]), period=5.0,
                           multipliers=np.array([-1.3, 1.0], dtype=complex), status=-1)
    assert not flip_parent(child, pts, failed, np.array([[0.7], [0.7]]))
    # an odd number of section points has no parent
    assert not flip_parent(child, pts[:1], *parent())
    # k = 6 (m = 3): a fixed point is a period-3 point, with the multiplier cubed, but its
    # least period is 1: rejected even though it lies between the points
    six = np.array([[0.3], [0.6], [0.8], [0.5], [0.7], [0.9]])
    fixed = _orbit(3.0, -4.3, 0.55)
    assert not flip_parent(_orbit(6.0, 0.2, 0.3), six, fixed, np.full((4, 1), 0.55))
    three = np.array([[0.4], [0.65], [0.85], [0.4]])  # a genuine 3-cycle between the pairs
    assert flip_parent(_orbit(6.0, 0.2, 0.3), six, _orbit(3.0, -1.2, 0.4), three)


def test_least_period() -> None:
    two = np.array([[0.2, 1.0], [0.7, -1.0]])
    assert least_period(np.vstack([two, two, two[:1]]), 4) == 2
    assert least_period(np.full((4, 2), 0.3), 3) == 1
    assert least_period(np.array([[0.1], [0.5], [0.9], [0.1]]), 3) == 3
    # a point within 1e-6 (1 + |x|) counts as the same; a shorter record tests fewer periods
    assert least_period(np.array([[1.0], [1.0 + 1e-6], [1.0]]), 2) == 1
    assert least_period(np.array([[1.0], [2.0]]), 4) == 4


def test_particle_window_is_periodic_3_not_period_doubled() -> None:
    """b₃ = 0.856: every IC that leaves revolution II reaches the window's cycle (both mirror
    copies).  Each copy is the same cycle: period 14.0454 (shooting to 1e-7, the copies agree
    to 1e-8; the quoted value is rounded to 5e-5), one multiplier -0.1688, three loops of which
    the principal section cuts two."""
    c = _particle(0.856)
    cycles = [a for a in c.attractors if a.kind == "periodic"]
    assert cycles and set(c.states) == {"revolution_II", "periodic_3"}
    m = reduced_particle()
    iv = m.state_names.index("v")
    for rep in cycles:
        a = rep.attractor
        assert rep.state == "periodic_3" and a.period_k == 3 and a.n_returns == 2
        assert "3 loops" in a.message
        assert not a.period_doubled and a.parent is None
        assert a.orbit.stability == "stable"
        assert a.orbit.period == pytest.approx(14.0454, abs=5e-5)
        assert a.orbit.period == pytest.approx(cycles[0].attractor.orbit.period, abs=1e-8)
        mu = np.delete(a.orbit.multipliers, a.orbit.trivial).real
        assert mu.min() == pytest.approx(-0.1688, abs=1e-4)
        # three loops per period (three maxima of v, counted on the detection's own samples),
        # of which the section catches two
        n = int(np.ceil(a.orbit.period / a.sample_dt))
        v = np.append(a.samples[:n, iv], a.samples[:2, iv])
        assert int(np.sum((v[1:-1] > v[:-2]) & (v[1:-1] >= v[2:]))) == 3
    # the two mirror copies are reported as one line: their multipliers agree to 1e-6, though
    # the exponent of the rounding-level multiplier (~1e-14) does not (-2.32 and -2.30)
    assert len(cycles) == 2
    line = next(ln for ln in c.summary().splitlines() if ln.strip().startswith("periodic_3"))
    assert "(2 symmetric copies)" in line
    # the flipped cycle that coexists with the window, shot as detect shoots a parent (from
    # the midpoint, half the period): a multiplier below -1, but a period 0.7 times half the
    # window's, and far from between the window's section points
    a = next(r.attractor for r in cycles if 2 in r.ics)
    p = m.param_vector({"gamma": 1.0, "b3": 0.856})
    pts, times = a.section_points, a.section_times
    sec = principal_section(a.samples, direction=1)
    other = find_periodic_orbit(m, 0.5 * (pts[0] + pts[1]), p, period=(times[2] - times[0]) / 2,
                                section=sec, tol=1e-7, rtol=1e-10, atol=1e-11)
    assert other.success and other.flip
    assert other.period == pytest.approx(10.0332, abs=1e-3)
    returns = np.vstack([other.point, other.point])  # conditions 3 and 4 decide
    assert not flip_parent(a.orbit, pts[:2], other, returns)
    assert not flip_parent(a.orbit, pts[:2], other, returns, period_rtol=0.5)  # far away


def test_particle_doubling_inside_the_window_stays_period_doubled() -> None:
    """b₃ = 0.86, past the window cycle's flip: 6 loops and 4 section points; the parent is the
    window's cycle (3 loops, 2 section points, period 13.86, multiplier -1.16) with half the
    period to 1 %."""
    c = _particle(0.86)
    doubled = [r.attractor for r in c.attractors if r.state == "period_doubled"]
    assert doubled and c.state == "period_doubled"
    m = reduced_particle()
    p = m.param_vector({"gamma": 1.0, "b3": 0.86})
    for a in doubled:
        assert (a.period_k, a.n_returns) == (6, 4)
        assert a.parent is not None and a.parent.flip
        assert a.parent.period == pytest.approx(a.orbit.period / 2, rel=1e-2)
        assert a.parent.period == pytest.approx(13.8617, abs=1e-3)
        assert period_label(m, a.parent.point, a.parent.period, p, 2) == 3


def _three_loops() -> Model:
    r"""A flow with a stable cycle known in closed form: the Hopf circle :math:`(P, Q) =
    (\cos t, \sin t)` (:math:`\dot r = r(1 - r^2)`, :math:`\dot\theta = 1`) drives
    :math:`z`, which relaxes onto :math:`g(P, Q) = P^2 - Q^2 + \tfrac{13}{20} Q (3 - 4Q^2)`, so
    that :math:`z = \cos 2t + 0.65 \sin 3t` on the cycle; the states are
    :math:`(z + P/10, z + Q/10, z - P/10)`."""
    e, c = sp.Rational(1, 10), sp.Rational(13, 20)
    x1, x2, x3 = sp.symbols("x1 x2 x3", real=True)
    P, Q = sp.symbols("P Q", real=True)
    z = (x1 + x3) / 2
    chart = {P: (x1 - x3) / (2 * e), Q: (x2 - z) / e}
    r2 = P**2 + Q**2
    dp, dq = P - Q - P * r2, P + Q - Q * r2
    g = P**2 - Q**2 + c * Q * (3 - 4 * Q**2)
    dz = sp.diff(g, P) * dp + sp.diff(g, Q) * dq - (z - g)
    rhs = [e * dp + dz, e * dq + dz, -e * dp + dz]
    return ODE("three loops", [x1, x2, x3], [sp.expand(f.subs(chart)) for f in rhs])


def test_a_loop_that_misses_the_mean_plane_is_counted() -> None:
    """The closed-form cycle of :func:`_three_loops`: every coordinate has three maxima per
    period 2π; two loops cross the plane through the mean normal to the principal axis, the
    third turns back below it (its maximum of the normal coordinate is negative).  The
    section gives 2 points, the label is 3."""
    t = np.arange(4096) * (2 * np.pi / 4096)
    z = np.cos(2 * t) + 0.65 * np.sin(3 * t)
    curve = np.column_stack([z + np.cos(t) / 10, z + np.sin(t) / 10, z - np.cos(t) / 10])
    sec = principal_section(curve)
    h = curve @ np.array(sec.normal) - sec.offset
    assert int(np.count_nonzero((h < 0) & (np.roll(h, -1) >= 0))) == 2  # upward crossings
    tops = np.sort(h[(h > np.roll(h, 1)) & (h >= np.roll(h, -1))])
    assert tops.size == 3 and tops[0] < 0 < tops[1]
    assert loop_count(curve) == 3
    # the small loop's maxima have prominences 0.035 (x1, x3) and 0.049 (x2) of the ranges
    assert loop_count(curve, prominence=0.03) == 3 and loop_count(curve, prominence=0.1) == 2
    # the fewest over the coordinates: the driving circle itself turns once per period
    assert loop_count(np.column_stack([np.cos(t), np.sin(t), z])) == 1
    assert loop_count(np.column_stack([z, np.zeros_like(z)])) == 3  # a constant has no vote
    m = _three_loops()
    a = detect(m, [[0.5, 0.3, 0.2]], m.param_vector(), transient=100.0)[0]
    assert (a.kind, a.period_k, a.n_returns, a.period_doubled) == ("periodic", 3, 2, False)
    assert a.orbit.period == pytest.approx(2 * np.pi, abs=1e-6)
    assert a.orbit.stability == "stable"
    c = classify(m, ics=np.array([[0.5, 0.3, 0.2], [-0.4, 0.1, 0.6]]), transient=100.0)
    assert c.states == ("periodic_3",)
    assert period_label(m, a.orbit.point, a.orbit.period, m.param_vector(), 2) == 3
    assert period_label(m, a.orbit.point, a.orbit.period, m.param_vector(), 4) == 4  # >= k
    assert LOOP_PROMINENCE < 0.035


def test_rossler_and_van_der_pol_keep_their_labels() -> None:
    """On detect's principal section Rössler (a = b = 0.2) has 1 loop at c = 2.5, its doubled
    cycle 2 at c = 3.5 (still ``period_doubled``), 3 at c = 5.3: as many as returns.  The Van
    der Pol cycle at μ = 5 has one loop, although along its principal axis the relaxation cycle
    has three maxima (two of prominence 0.005 of the range): the label is the fewest maxima of
    any coordinate, not a count along one direction."""
    r = rossler()
    for cc, k, doubled in ((2.5, 1, False), (3.5, 2, True), (5.3, 3, False)):
        a = detect(r, [[1.0, 1.0, 0.0]], r.param_vector({"c": cc}), transient=500.0)[0]
        assert (a.kind, a.period_k, a.n_returns, a.period_doubled) == ("periodic", k, k, doubled)
    v = van_der_pol()
    p = v.param_vector({"mu": 5.0})
    a = detect(v, [[2.0, 0.0]], p, transient=200.0)[0]
    assert (a.kind, a.period_k, a.n_returns) == ("periodic", 1, 1)
    T = a.orbit.period
    y = integrate(v, a.orbit.point, (0.0, T), p, t_eval=np.arange(4096) * (T / 4096),
                  rtol=1e-10, atol=1e-12).y[0]
    h = (y - y.mean(axis=0)) @ np.array(principal_section(y).normal)
    assert int(np.sum((h > np.roll(h, 1)) & (h >= np.roll(h, -1)))) == 3
    assert loop_count(y) == 1


def test_orbit_diagram_names_the_window_by_its_loops() -> None:
    """The particle's Poincaré map on Y = 0.5 (upward): the window's cycle returns twice, its
    doubling four times (the scan's periods); the orbit diagram opens the window at the fold
    of cycles b₃ = 0.85326 with period 3 and doubles it 3 → 6 at the flip b₃ = 0.85940, the
    labels detect gives those cycles."""
    pmap = PoincareMap(reduced_particle(), Hyperplane("Y", 0.5, direction=1), {"gamma": 1.0})
    od = orbit_diagram(pmap, "b3", np.linspace(0.85, 0.862, 7), [0.2, 0.5, 1.05, -1.1],
                       n_transient=200, n_keep=80)
    assert od.period.tolist() == [0, 0, 2, 2, 2, 4, 0]
    (w,) = od.windows()
    assert (w.period_before, w.period_after, w.method) == (0, 3, "multiplier")
    assert w.value == pytest.approx(0.85326, abs=1e-5)
    (pd,) = od.period_doublings()
    assert (pd.period_before, pd.period_after, pd.method) == (3, 6, "multiplier")
    assert pd.value == pytest.approx(0.85940, abs=1e-5)


def test_logistic_six_window_has_no_fixed_point_parent() -> None:
    """Logistic r = 3.629: the 6-cycle of a window (saddle-node of f^6).  Newton for a period-3
    point from the midpoint lands on the fixed point 1 - 1/r, a period-3 point with the
    multiplier (2 - r)^3 = -4.32: not a parent (least period 1).  At r = 3.845 the 3-cycle's
    doubling keeps its parent."""
    lm = logistic_map()
    a = detect(lm, [[0.2]], lm.param_vector({"r": 3.629}), transient=3000)[0]
    assert (a.kind, a.period_k, a.period_doubled) == ("periodic", 6, False)
    b = detect(lm, [[0.2]], lm.param_vector({"r": 3.845}), transient=3000)[0]
    assert (b.kind, b.period_k, b.period_doubled) == ("periodic", 6, True)
    assert b.parent.period == 3.0


def _hand_henon(x: np.ndarray, a: float, b: float, bound: float, n: int) -> int:
    """The number of the first iterate of the Hénon map beyond ``bound`` (or non-finite)."""
    with np.errstate(over="ignore", invalid="ignore"):
        for j in range(1, n + 1):
            x = np.array([1.0 - a * x[0] ** 2 + x[1], b * x[0]])
            if not np.all(np.isfinite(x)) or np.max(np.abs(x)) > bound:
                return j
    raise AssertionError("no divergence")


def test_map_divergence_names_the_iteration() -> None:
    hm = henon_map()
    x0 = np.array([0.1, 0.1])
    at_bound = _hand_henon(x0, 5.0, 0.3, 1e6, 50)  # iterate 5 is -1.2e10
    blow_up = _hand_henon(x0, 5.0, 0.3, np.inf, 50)  # iterate 10 is -inf
    assert (at_bound, blow_up) == (5, 10)
    for transient in (0, 1000):
        tr = iterate(hm, x0, 20, {"a": 5.0}, transient=transient, bound=1e6)
        assert tr.message[0].endswith(f"(at iteration {at_bound})")
        assert tr.t_final[0] == at_bound - 1 - transient  # last good iterate, from the end
        tr = iterate(hm, x0, 20, {"a": 5.0}, transient=transient)
        assert tr.message[0].endswith(f"(at iteration {blow_up})")
    tr = iterate(hm, [[2e6, 0.0]], 5, {"a": 5.0}, bound=1e6)  # y0 itself out of bound
    assert tr.message[0].endswith("(at iteration 0)")
    # classify (transient 1000): the divergent attractor's message, not "at t = -996"
    c = classify(hm, {"a": 5.0}, ics=x0[None, :])
    assert c.states == ("divergent",)
    assert c.attractors[0].attractor.message.endswith(f"(at iteration {at_bound})")


def test_torus_analysis_of_a_trajectory_with_one_return_has_no_frequency_and_no_warning():
    """At (γ, b₃) = (0, 0.2476) of the particle's 64 × 64 phase diagram a trajectory returned
    once to its section: the mean return time of one return was NumPy's "Mean of empty
    slice" warning, printed by every worker of bench_phase_diagram.py."""
    import warnings

    from dynsys.analysis.attractors.detection import torus_analysis

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        closed, rho, (f1, f2) = torus_analysis(np.array([[0.0, 1.0]]), np.array([3.0]))
        assert not closed and math.isnan(rho) and math.isnan(f1) and math.isnan(f2)
        closed, rho, (f1, f2) = torus_analysis(np.array([[0.0, 1.0]] * 2), np.array([3.0, 5.0]))
        assert f1 == 0.5
