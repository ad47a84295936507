"""Orbit diagrams with the largest exponent and their bifurcations, for a map (logistic) and a
flow (Rössler, through its Poincaré map), checked against published values, closed forms and a
second method (shooting, ``classify``)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from dynsys.analysis.attractors.classification import classify
from dynsys.analysis.attractors.detection import detect
from dynsys.analysis.attractors.orbit_diagram import orbit_diagram
from dynsys.analysis.orbits.periodic import find_periodic_orbit
from dynsys.integration.events import Hyperplane
from dynsys.models.classic import logistic_map, rossler

#: Period-doubling points of the logistic map: r1 = 3 and r2 = 1 + sqrt 6 exactly,
#: r3 = 3.544090, r4 = 3.564407 (S. H. Strogatz, Nonlinear Dynamics and Chaos, 1994,
#: Table 10.2.1; M. J. Feigenbaum, J. Stat. Phys. 19, 25 (1978)); the period-3 window opens at
#: r = 1 + sqrt 8 (Strogatz sec. 10.4, exact).
R_PD = (3.0, 1 + np.sqrt(6), 3.544090, 3.564407)
R_3 = 1 + np.sqrt(8)


@pytest.fixture(scope="module")
def logistic():
    return orbit_diagram(logistic_map(), "r", np.linspace(2.9, 3.9, 401), [0.3],
                         n_transient=2000, n_keep=200)


def test_period_doublings_of_the_logistic_map(logistic) -> None:
    pd = logistic.period_doublings()
    first = [b for b in pd if b.value < 3.57]
    assert [(b.period_before, b.period_after) for b in first] == [(1, 2), (2, 4), (4, 8),
                                                                  (8, 16)]
    assert all(b.method == "multiplier" for b in first)
    # r1, r2 exact: Newton converges to 1e-10; r3, r4 are published to 6 decimals
    assert first[0].value == pytest.approx(R_PD[0], abs=1e-9)
    assert first[1].value == pytest.approx(R_PD[1], abs=1e-9)
    assert first[2].value == pytest.approx(R_PD[2], abs=1e-6)
    assert first[3].value == pytest.approx(R_PD[3], abs=1e-6)


def test_period_three_window_is_named_by_its_period(logistic) -> None:
    w = [b for b in logistic.windows() if 3.8 < b.value < 3.85]
    assert len(w) == 1 and w[0].period_after == 3 and w[0].method == "multiplier"
    assert w[0].value == pytest.approx(R_3, abs=1e-9)  # saddle-node of F^3, exact
    # inside the window the 3-cycle doubles (3 -> 6): a period doubling, distinct from the window
    assert any(b.period_before == 3 and b.period_after == 6 for b in logistic.period_doublings())
    # classify agrees: period 3 is `periodic` with period 3, not a doubling; 6 is a doubling
    for r, k, doubled in ((3.835, 3, False), (3.845, 6, True), (3.5, 4, True)):
        c = classify(logistic_map(), {"r": r}, ics=np.array([[0.2], [0.7]]), transient=2000)
        a = c.attractors[0].attractor
        assert c.states == (f"periodic_{k}",) and a.period_k == k
        assert a.period_doubled is doubled
        i = int(np.argmin(np.abs(logistic.values - r)))
        assert logistic.period[i] == k  # the diagram's period at the nearest value


def test_lyapunov_panel_against_closed_forms() -> None:
    # r = 2.8: stable fixed point 1 - 1/r, lambda = ln|f'| = ln|2 - r| exactly;
    # r = 4: lambda = ln 2 (conjugacy to the tent map); 20000 iterates, error ~ 1/sqrt(N)
    od = orbit_diagram(logistic_map(), "r", [2.8, 4.0], [0.3], n_transient=1000,
                       n_keep=20000, bifurcations=False)
    assert od.lyapunov[0] == pytest.approx(np.log(0.8), abs=1e-9)
    assert od.lyapunov[1] == pytest.approx(np.log(2.0), abs=0.02)
    assert od.period.tolist() == [1, 0]


def test_to_xarray_plot_and_reexport(logistic) -> None:
    ds = logistic.to_xarray()
    assert ds["points"].dims == ("r", "iterate") and ds["lambda1"].dims == ("r",)
    np.testing.assert_array_equal(ds["period"].values, logistic.period)
    bif = json.loads(ds.attrs["bifurcations"])
    assert len(bif) == len(logistic.bifurcations) and bif[0]["kind"] == "period_doubling"
    axes = logistic.plot()
    assert len(axes) == 2
    np.testing.assert_array_equal(axes[1].lines[0].get_ydata(), logistic.lyapunov)
    with pytest.warns(DeprecationWarning, match="has moved"):
        from dynsys.analysis.orbits.poincare import orbit_diagram as reexported
    assert reexported is orbit_diagram
    json.dumps(logistic.to_dict(), allow_nan=False)


def test_rossler_period_doubling_through_the_poincare_map() -> None:
    """Rössler (a = b = 0.2): the first flip of the period-1 cycle as c grows.  Checked by
    shooting (second method): at the located c the cycle's non-trivial multiplier is -1;
    detection on the same section sees one point before and two (a period-doubled orbit)
    after."""
    m = rossler()
    od = orbit_diagram(m, "c", np.linspace(2.5, 3.3, 5), [1.0, 1.0, 0.0],
                       section=Hyperplane("x", 0.0, direction=1), n_transient=300, n_keep=70,
                       max_period=16)
    (b,) = od.period_doublings()
    assert (b.period_before, b.period_after, b.method) == (1, 2, "multiplier")
    p = m.param_vector({"c": b.value})
    orbit = find_periodic_orbit(m, np.array(b.state), p, period=6.0, tol=1e-10)
    mult = np.sort(np.real(orbit.multipliers))
    # shooting at rtol 1e-11: the multiplier is -1 to ~1e-6 (the FD Newton tolerance of
    # the location, 1e-6 relative steps)
    assert mult[0] == pytest.approx(-1.0, abs=1e-4)
    sec = Hyperplane("x", 0.0, direction=1)
    before, after = (detect(m, [[1.0, 1.0, 0.0]], m.param_vector({"c": b.value + dc}),
                            transient=500.0, section=sec)[0] for dc in (-0.05, 0.05))
    assert (before.kind, before.period_k, before.period_doubled) == ("periodic", 1, False)
    assert (after.kind, after.period_k, after.period_doubled) == ("periodic", 2, True)
    # the doubled cycle's period is close to twice the parent's (5.77 -> 11.54)
    assert after.orbit.period == pytest.approx(2 * before.orbit.period, rel=0.01)
    # lambda_1 of the Poincaré map per return is ln|mu| of the stable cycle: negative
    assert np.all(od.lyapunov < 0)


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="section"):
        orbit_diagram(rossler(), "c", [3.0], [1.0, 1.0, 0.0])
    with pytest.raises(ValueError, match="flows only"):
        orbit_diagram(logistic_map(), "r", [3.0], [0.3], section=Hyperplane("x", 0.0))
    with pytest.raises(ValueError, match="unknown parameter"):
        orbit_diagram(logistic_map(), "q", [3.0], [0.3])
    with pytest.raises(ValueError, match="period_tol"):
        orbit_diagram(logistic_map(), "r", [3.0], [0.3], period_tol=-1.0)
