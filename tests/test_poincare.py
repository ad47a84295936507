"""Poincaré sections and maps; map-like systems in the orbit diagram."""

from __future__ import annotations

import numpy as np
import pytest

from dynsys.analysis.poincare import (
    MapLike,
    PoincareMap,
    map_orbit,
    orbit_diagram,
    principal_section,
)
from dynsys.integration.events import Hyperplane
from dynsys.models.classic import logistic_map, van_der_pol
from dynsys.models.particle.equations import spinning_particle

VDP_PERIOD = 6.663286859323130  # see test_periodic.py


def test_van_der_pol_return_map_converges_to_the_cycle() -> None:
    pm = PoincareMap(van_der_pol(), Hyperplane("v", 0.0, direction=-1))
    assert isinstance(pm, MapLike) and pm.kind == "map" and pm.dim == 2
    ret = pm.crossings(np.array([[0.5, 0.0], [3.0, 0.0]]), 12)
    # the cycle attracts with multiplier ~1e-3 per turn: after 10 returns the return time
    # equals the period to the integration tolerance (rtol 1e-10 -> 1e-8 is safe)
    np.testing.assert_allclose(ret.return_times[:, -1], VDP_PERIOD, atol=1e-8)
    orbit = pm.iterate(np.array([0.5, 0.0]), 5)
    assert orbit.shape == (1, 6, 2)
    assert np.all(np.abs(orbit[0, 1:, 1]) < 1e-9)  # on the section v = 0


def test_orbit_diagram_accepts_maps_and_poincare_maps() -> None:
    # logistic map: r = 3.2 has a 2-cycle (x = (r+1 +- sqrt((r-3)(r+1)))/(2r)), r = 2.8 a fixed
    # point 1 - 1/r; after 500 iterates the cycle is reached to ~1e-12
    od = orbit_diagram(logistic_map(), "r", [2.8, 3.2], [0.3], n_transient=500, n_keep=8)
    assert od.points.shape == (2, 8)
    np.testing.assert_allclose(od.points[0], 1 - 1 / 2.8, atol=1e-10)
    r = 3.2
    two = sorted(((r + 1) + s * np.sqrt((r - 3) * (r + 1))) / (2 * r) for s in (-1, 1))
    np.testing.assert_allclose(sorted(set(np.round(od.points[1], 8))), two, atol=1e-8)
    # the same function on a Poincaré map: one point per mu (the cycle's v = 0 crossing)
    pm = PoincareMap(van_der_pol(), Hyperplane("v", 0.0, direction=-1))
    od2 = orbit_diagram(pm, "mu", [0.5, 1.0], [1.0, 0.0], n_transient=10, n_keep=3)
    assert od2.points.shape == (2, 3) and np.all(np.ptp(od2.points, axis=1) < 1e-7)
    assert od2.points[1, 0] == pytest.approx(2.0086, abs=1e-3)  # amplitude of the mu=1 cycle
    assert map_orbit(logistic_map(), np.array([0.3]), 3, {"r": 2.8}).shape == (1, 4, 1)


def test_principal_section_cuts_a_circle_once_per_turn() -> None:
    t = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    sec = principal_section(np.c_[3 * np.cos(t), np.sin(t)])
    assert np.allclose(np.abs(sec.normal), [1.0, 0.0], atol=1e-9) and abs(sec.offset) < 1e-9


def test_paper_real_space_section_quasi_periodic_I() -> None:
    # Fig. qp1: the centre of mass crosses a horizontal line; for quasi-periodic motion the
    # return map x_n -> x_{n+1} fills a closed curve: many distinct points, none repeating
    m = spinning_particle(position=True)
    p = {"gamma": 1.0, "b3": 0.8}
    from dynsys.integration.drivers import integrate

    y0 = np.array([0.05, 0.0, 0.01, 0.0, 0.05, 0.0, 0.0])
    tr = integrate(m, y0, (0.0, 600.0), p, t_eval=np.linspace(400, 600, 2001))
    yc = float(np.mean(tr.y[0, :, 6]))
    pm = PoincareMap(m, Hyperplane("y", yc, direction=1), p, max_return_time=200.0)
    pts = pm.iterate(tr.y_final, 40)[0, 1:]
    x = pts[:, 5]
    assert np.all(np.isfinite(x))
    assert len(np.unique(np.round(x, 4))) > 30  # no short period: a torus, not a cycle


def test_map_exponents_of_a_poincare_map_match_the_flow() -> None:
    # Lorenz on z = 27 (downwards): lambda_map / <tau> = lambda_1 of the flow, 0.9056 (Sprott,
    # Chaos and Time-Series Analysis, 2003); 300 returns (T ~ 225) give a block error ~0.01,
    # so 0.05 is > 4 sigma.  The map's last exponent is -inf: DP kills the normal direction.
    from dynsys.analysis.poincare import map_exponents
    from dynsys.models.classic import lorenz

    pm = PoincareMap(lorenz(), Hyperplane("z", 27.0, direction=-1), rtol=1e-9, atol=1e-11)
    r = map_exponents(pm, np.array([1.0, 1.0, 20.0]), 300, transient=20)
    lam1 = r.exponents[0, 0] / r.mean_return_time[0]
    assert lam1 == pytest.approx(0.9056, abs=0.05)
    assert r.exponents[0, -1] == -np.inf
    # second exponent of the section map <-> the flow's contracting exponent, -14.57
    assert r.exponents[0, 1] / r.mean_return_time[0] == pytest.approx(-14.57, abs=0.3)


def test_map_exponents_of_a_map_model() -> None:
    # the same call for a map Model (delegates to dynsys.analysis.lyapunov): Henon, sum = ln b
    # exactly
    from dynsys.analysis.poincare import map_exponents
    from dynsys.models.classic import henon_map

    r = map_exponents(henon_map(), np.array([0.1, 0.1]), 5000, transient=100)
    assert r.exponents[0].sum() == pytest.approx(np.log(0.3), abs=1e-9)
    assert r.exponents[0, 0] == pytest.approx(0.419, abs=0.01)
    assert r.mean_return_time is None
