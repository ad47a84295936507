"""Generic classification and naming rules (no particle in the general code)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import sympy as sp

from dynsys.analysis.attractors.classification import classify
from dynsys.analysis.attractors.detection import Attractor, DetectOptions, detect, failed_trajectory
from dynsys.analysis.attractors.periods import repetition_period
from dynsys.analysis.orbits.equilibria import equilibrium_at
from dynsys.core.model import ODE, Map
from dynsys.core.validate import ModelError
from dynsys.integration.drivers import integrate
from dynsys.integration.steps import DIVERGED, MAX_STEPS, SUCCESS
from dynsys.models.classic import henon_map, logistic_map, van_der_pol
from dynsys.models.particle.reduced import reduced_particle
from dynsys.studies.particle.naming import loop_winding, particle_state


def test_van_der_pol_limit_cycle() -> None:
    c = classify(van_der_pol(), n_ics=4, transient=100.0)
    assert c.states == ("periodic_1",)
    a = c.attractors[0]
    assert a.basin_fraction == 1.0
    assert a.attractor.orbit.period == pytest.approx(6.663286859323130, abs=1e-6)
    d = json.loads(c.to_json())
    assert d["state"] == "periodic_1" and d["attractors"][0]["lyapunov"][0] == 0.0


def test_damped_flow_and_divergence() -> None:
    x, y = sp.symbols("x y", real=True)
    damped = ODE("damped", [x, y], [y, -x - 0.5 * y])
    c = classify(damped, n_ics=3, transient=100.0)
    assert c.states == ("equilibrium",)
    np.testing.assert_allclose(c.attractors[0].attractor.lyapunov, [-0.25, -0.25], atol=1e-9)
    blowup = ODE("blow-up", [x], [x**2])
    c = classify(blowup, ics=np.array([[1.0], [2.0]]), transient=10.0)
    assert c.states == ("divergent",)


def test_maps_period_and_chaos() -> None:
    c = classify(logistic_map(), {"r": 3.2}, ics=np.array([[0.2], [0.7]]), transient=500)
    assert c.states == ("periodic_2",)
    c = classify(henon_map(), ics=np.array([[0.1, 0.1]]), transient=500)
    assert c.state == "chaotic"
    lam = c.attractors[0].attractor.lyapunov
    # Henon: lambda_1 = 0.419 (Sprott 2003); 2000-iterate estimate, 0.02 covers its error
    assert lam[0] == pytest.approx(0.419, abs=0.02)


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="n_ics"):
        classify(van_der_pol(), n_ics=0)
    with pytest.raises(ModelError):
        classify(van_der_pol(), {"nope": 1.0})


def test_repetition_period() -> None:
    pts = np.array([[0.0], [1.0]] * 6)
    assert repetition_period(pts, 1e-9, 4) == 2
    assert repetition_period(np.arange(12.0)[:, None], 1e-9, 4) is None


def test_loop_winding() -> None:
    t = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    circle = np.c_[np.cos(t), np.sin(t)]
    assert loop_winding(circle + [0.9, 0]) == pytest.approx(1.0)  # encloses the origin
    assert loop_winding(circle + [1.1, 0]) == pytest.approx(0.0, abs=1e-12)


def test_revolution_rule_is_the_sign_of_omega_Y() -> None:
    # the two branches of fixed points at (gamma, b3) = (1, 0.5): revolution I has
    # omega Y < 0 (|omega| ~ 1.25, s ~ 0.47), revolution II omega Y > 0 (|omega| ~ 0.71)
    m = reduced_particle()
    p = m.param_vector({"gamma": 1.0, "b3": 0.5})
    from dynsys.analysis.orbits.equilibria import find_equilibria

    res = find_equilibria(m, p, box=[(-1, 1), (-1, 1), (0.1, 1.5), (-1.5, 1.5)], n_seeds=64)
    names = {}
    for e in res.stable:
        a = Attractor("equilibrium", e.point, equilibrium=e)
        names.setdefault(particle_state(a, m, p), []).append(e)
    assert set(names) == {"revolution_I", "revolution_II"}
    w1 = abs(names["revolution_I"][0].point[3])
    w2 = abs(names["revolution_II"][0].point[3])
    assert w1 == pytest.approx(1.2452, abs=1e-3) and w2 == pytest.approx(0.7071, abs=1e-3)


def test_straight_vs_circular_rule() -> None:
    # straight motion of the Ohta-Ohkuma particle (omega = 0, b3 = 0, gamma < gamma_c = 0.75):
    # psi = pi/2 (elongation across the velocity, b1 < 0), so X = -s, Y = 0 with s = v^2 and
    # gamma = 3 v^2 / 2, and phi' = a2 omega - a1 Y / 2 = 0.  The rule only reads the point.
    m = reduced_particle()
    p = m.param_vector({"gamma": 0.6, "b3": 0.0})
    v = np.sqrt(0.6 / 1.5)
    eq = equilibrium_at(m, np.array([-v * v, 0.0, v, 0.0]), p)
    assert particle_state(Attractor("equilibrium", eq.point, equilibrium=eq), m, p) == "straight"


def test_two_torus_of_a_flow() -> None:
    # two uncoupled Hopf oscillators (radii 2 and 1, frequencies 1 and sqrt 2): a 2-torus with
    # exponents (0, 0, -2, -8).  The principal section is crossed once per turn of oscillator 1,
    # so f1 = 1/(2 pi) and the rotation number is sqrt(2) mod 1 (or 1 minus it, depending on the
    # orientation of the projection).  Tolerances: the PCA section is tilted slightly towards
    # oscillator 2, so the rotation on the section curve is not rigid and the mean-increment
    # estimate of rho has an O(tilt/N) bias, measured 1.4e-6 for N = 400 -> 1e-4; f1 is the
    # mean return time, exact to the same order -> 1e-6; exponents over T = 2000 converge
    # like 1/T -> 5e-3.
    x1, y1, x2, y2, w2 = sp.symbols("x1 y1 x2 y2 w2", real=True)
    r1, r2 = x1**2 + y1**2, x2**2 + y2**2
    m = ODE("two Hopf oscillators", [x1, y1, x2, y2],
            [x1 * (4 - r1) - y1, y1 * (4 - r1) + x1, x2 * (1 - r2) - w2 * y2,
             y2 * (1 - r2) + w2 * x2], {w2: float(np.sqrt(2))})
    c = classify(m, n_ics=2, transient=100.0)
    assert c.states == ("quasi_periodic",)
    a = c.attractors[0].attractor
    f1, f2 = a.frequencies
    assert f1 == pytest.approx(1 / (2 * np.pi), abs=1e-6)
    rho = f2 / f1
    assert min(abs(rho - np.sqrt(2) % 1), abs(1 - rho - np.sqrt(2) % 1)) < 1e-4
    np.testing.assert_allclose(a.lyapunov, [0, 0, -2, -8], atol=5e-3)


def test_invariant_circle_of_a_map() -> None:
    # rotation by the golden angle on an attracting circle r = 1: one zero exponent, iterates
    # on a closed curve with rotation number (sqrt 5 - 1)/2 or its complement (to 1e-6)
    u, v, om = sp.symbols("u v om", real=True)
    g = 1 + (1 - sp.sqrt(u**2 + v**2)) / 2
    m = Map("rotation on a circle", [u, v],
            [(u * sp.cos(om) - v * sp.sin(om)) * g, (u * sp.sin(om) + v * sp.cos(om)) * g],
            {om: float(np.pi * (np.sqrt(5) - 1))})
    c = classify(m, n_ics=2, transient=200)
    assert c.states == ("quasi_periodic",)
    f1, f2 = c.attractors[0].attractor.frequencies
    golden = (np.sqrt(5) - 1) / 2
    assert f1 == 1.0 and min(abs(f2 - golden), abs(1 - f2 - golden)) < 1e-6


def test_results_plot() -> None:
    """The plot accessors draw the result's own data (Agg backend, set in conftest).

    Classification: one marker line per sampled attractor whose data are its samples, labelled
    with state and basin, axes named after the states.  Equilibria: one marker per equilibrium
    at its point, filled iff stable.  Periodic orbit: the unit circle, then the multipliers in
    the complex plane.  Comparisons are exact: the arrays are handed to matplotlib unchanged.
    """
    import matplotlib.pyplot as plt

    from dynsys.analysis.orbits.equilibria import find_equilibria
    from dynsys.analysis.orbits.periodic import find_periodic_orbit

    c = classify(van_der_pol(), n_ics=2, transient=50.0)
    ax = c.plot()
    lines = ax.get_lines()
    assert len(lines) == len(c.attractors) == 1
    samples = c.attractors[0].attractor.samples
    assert samples.shape[0] > 100
    np.testing.assert_array_equal(lines[0].get_xdata(), samples[:, 0])
    np.testing.assert_array_equal(lines[0].get_ydata(), samples[:, 1])
    assert [t.get_text() for t in ax.get_legend().get_texts()] == ["periodic_1 (100%)"]
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x", "v")

    eq = find_equilibria(henon_map(), n_seeds=4)
    ax = eq.plot()
    lines = ax.get_lines()
    assert len(lines) == len(eq) == 2
    for line, e in zip(lines, eq.equilibria, strict=True):
        np.testing.assert_array_equal(np.r_[line.get_xdata(), line.get_ydata()], e.point[:2])
        assert (line.get_markerfacecolor() == "none") == (not e.stable)
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("x", "y")

    orbit = find_periodic_orbit(van_der_pol(), [2.0, 0.0], period=6.6)
    ax = orbit.plot()
    circle, mu = ax.get_lines()
    np.testing.assert_allclose(np.hypot(circle.get_xdata(), circle.get_ydata()), 1.0,
                               rtol=1e-15, atol=1e-15)  # cos^2 + sin^2 = 1 to round-off
    np.testing.assert_array_equal(mu.get_xdata(), orbit.multipliers.real)
    np.testing.assert_array_equal(mu.get_ydata(), orbit.multipliers.imag)
    assert ax.get_xlabel() == r"Re $\mu$" and ax.get_ylabel() == r"Im $\mu$"
    plt.close("all")


def test_step_limit_is_unresolved_not_divergent() -> None:
    """Issue "Trust" item 1: a bounded limit cycle whose transient runs out of steps
    (``max_steps``) is ``unresolved`` with the integrator's message, never ``divergent``."""
    c = classify(van_der_pol(), n_ics=3, transient=100.0, options=DetectOptions(max_steps=20))
    assert c.state == "unresolved" and c.states == ("unresolved",)
    a = c.attractors[0]
    assert a.kind == "unresolved" and a.basin_fraction == 1.0
    assert "maximum number of steps" in a.attractor.message
    assert "maximum number of steps" in c.summary()
    assert "divergent" not in c.to_json()


def test_step_limit_in_the_detection_window_is_unresolved() -> None:
    """The same verdict when the limit is hit while sampling after the transient (detect)."""
    found = detect(van_der_pol(), np.array([[2.0, 0.0]]), van_der_pol().param_vector(),
                   options=DetectOptions(max_steps=50))
    assert [a.kind for a in found] == ["unresolved"]
    assert failed_trajectory(np.zeros(2), MAX_STEPS, "m").kind == "unresolved"
    assert failed_trajectory(np.zeros(2), DIVERGED, "m").kind == "divergent"
    assert failed_trajectory(np.zeros(2), SUCCESS, "m") is None


def test_one_dimensional_map_near_a_flip_is_reported_not_crashed() -> None:
    """Logistic map at r = 2.999: the fixed point's multiplier 2 - r = -0.999 gives an exponent
    ln 0.999 ~ -1e-3, within the zero tolerance, so detection asks for a torus; a 1-D map has
    no closed invariant curve, and the answer is ``unknown`` with the reason (it used to be an
    IndexError in the torus test)."""
    from dynsys.analysis.attractors.detection import torus_analysis

    a = detect(logistic_map(), [[0.2]], logistic_map().param_vector({"r": 2.999}),
               transient=200)[0]
    assert a.kind == "unknown" and "closed curve" in a.message
    closed, rho, _ = torus_analysis(np.linspace(0, 1, 10)[:, None])
    assert closed is False and np.isnan(rho)


def test_attractor_to_xarray_and_period_doubled() -> None:
    # logistic r = 3.5: the 4-cycle, born by doubling the 2-cycle (whose multiplier at 3.5 is
    # 4 + 2r - r^2 = -1.25 < -1: the flip parent)
    c = classify(logistic_map(), {"r": 3.5}, ics=np.array([[0.2]]), transient=1000)
    a = c.attractors[0].attractor
    assert a.period_k == 4 and a.period_doubled
    assert a.parent is not None and min(np.real(a.parent.multipliers)) == pytest.approx(-1.25,
                                                                                     abs=1e-6)
    ds = a.to_xarray()
    np.testing.assert_array_equal(ds["samples"].values, a.samples)
    assert ds.attrs["kind"] == "periodic" and ds.attrs["period_k"] == 4
    assert ds.attrs["period_doubled"] == 1 and list(ds["state"].values) == ["x"]
    assert c.to_dict()["attractors"][0]["period_doubled"] is True


def _hopf_pair() -> ODE:
    """Two uncoupled Hopf oscillators (radii 2 and 1, frequencies 1 and sqrt 2): a 2-torus."""
    x1, y1, x2, y2, w2 = sp.symbols("x1 y1 x2 y2 w2", real=True)
    r1, r2 = x1**2 + y1**2, x2**2 + y2**2
    return ODE("two Hopf oscillators", [x1, y1, x2, y2],
               [x1 * (4 - r1) - y1, y1 * (4 - r1) + x1, x2 * (1 - r2) - w2 * y2,
                y2 * (1 - r2) + w2 * x2], {w2: float(np.sqrt(2))})


@pytest.mark.parametrize("case", ["van_der_pol", "torus"])
def test_detect_batches_the_section_crossings(case: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """Issue 8: the section crossings of all initial conditions (each on its own principal
    section) are one integration, and so are the torus test's continued crossings.

    Independent check: detecting each initial condition alone (one trajectory per call, so no
    batching at all) gives bit-identical section points, times, exponents and periods; the
    count of integrate calls (samples + crossings [+ torus points]) against the per-IC loop
    it replaces, which made 1 + k [+ k].
    """
    import dynsys.analysis.orbits.poincare as poincare

    model = van_der_pol() if case == "van_der_pol" else _hopf_pair()
    p = model.param_vector()
    y = np.array([[2.0, 0.0], [0.5, -1.0], [-1.0, 2.5]]) if case == "van_der_pol" else \
        np.array([[1.0, 0.5, 0.3, -0.2], [-0.5, 1.5, 0.0, 0.8]])
    # a trajectory from the transient's end: the samples start on the attractor
    y = integrate(model, y, (0.0, 50.0), p).y_final
    calls: list[int] = []
    real = poincare.integrate

    def counted(*args, **kw):
        tr = real(*args, **kw)
        calls.append(tr.y.shape[0])
        return tr

    monkeypatch.setattr(poincare, "integrate", counted)
    batch = detect(model, y, p)
    rows = calls.copy()
    monkeypatch.setattr(poincare, "integrate", real)
    kind = "periodic" if case == "van_der_pol" else "quasi_periodic"
    assert [a.kind for a in batch] == [kind] * len(y)
    if case == "van_der_pol":
        # one crossings call for all k rows; the shooting integrates through periodic.py
        assert rows == [len(y)]
    else:
        assert rows == [len(y), len(y)]  # detection's crossings, then the torus points
        assert all(a.section_points.shape[0] == DetectOptions().n_torus for a in batch)
    for i, a in enumerate(batch):
        alone = detect(model, y[i:i + 1], p)[0]
        np.testing.assert_array_equal(a.section_points, alone.section_points)
        np.testing.assert_array_equal(a.section_times, alone.section_times)
        np.testing.assert_array_equal(a.lyapunov, alone.lyapunov)
        assert a.message == alone.message
        if a.orbit is not None:
            assert alone.orbit is not None and a.orbit.period == alone.orbit.period
