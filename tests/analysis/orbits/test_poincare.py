"""Poincaré sections and maps: a map System in the orbit diagram, the one Lyapunov
implementation and Newton's method."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from dynsys.analysis.attractors.orbit_diagram import orbit_diagram
from dynsys.analysis.lyapunov.spectrum import lyapunov_spectrum
from dynsys.analysis.orbits.poincare import PoincareMap, map_orbit, principal_section
from dynsys.core.model import ODE
from dynsys.core.system import System
from dynsys.integration.events import Hyperplane
from dynsys.models.classic import henon_map, logistic_map, lorenz, van_der_pol
from dynsys.models.particle.equations import spinning_particle

VDP_PERIOD = 6.663286859323130  # see test_periodic.py


def test_van_der_pol_return_map_converges_to_the_cycle() -> None:
    pm = PoincareMap(van_der_pol(), Hyperplane("v", 0.0, direction=-1))
    assert isinstance(pm, System) and pm.kind == "map" and pm.dim == 2
    ret = pm.crossings(np.array([[0.5, 0.0], [3.0, 0.0]]), 12)
    # the cycle attracts with multiplier ~1e-3 per turn: after 10 returns the return time
    # equals the period to the integration tolerance (rtol 1e-10 -> 1e-8 is safe)
    np.testing.assert_allclose(ret.return_times[:, -1], VDP_PERIOD, atol=1e-8)
    orbit = pm.iterate(np.array([0.5, 0.0]), 5)
    assert orbit.shape == (1, 6, 2)
    assert np.all(np.abs(orbit[0, 1:, 1]) < 1e-9)  # on the section v = 0


def test_models_and_poincare_maps_are_systems() -> None:
    # one protocol: flows, maps, derived models (the tangent system) and Poincaré maps
    flow, henon = lorenz(), henon_map()
    pm = PoincareMap(flow, Hyperplane("z", 27.0, direction=-1), {"rho": 30.0})
    for system in (flow, henon, flow.tangent(), pm):
        assert isinstance(system, System)
    rho = pm.param_names.index("rho")
    assert pm.param_vector()[rho] == 30.0
    assert pm.param_vector({"sigma": 11.0})[rho] == 30.0  # a mapping overrides the map's own
    np.testing.assert_array_equal(henon.step([0.1, 0.2]), henon.iterate([0.1, 0.2], 1)[:, 1])
    for call in (flow.step, flow.step_with_jacobian):  # the map methods refuse a flow
        with pytest.raises(ValueError, match="flow"):
            call([1.0, 1.0, 1.0])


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


def test_lyapunov_spectrum_of_a_poincare_map_matches_the_flow() -> None:
    # Lorenz on z = 27 (downwards): lambda_map / <tau> = lambda_1 of the flow, 0.9056 (Sprott,
    # Chaos and Time-Series Analysis, 2003), through the one Lyapunov implementation.  300
    # returns (T ~ 225): the block error of lambda_1 / <tau> is ~0.02, and 0.05 is > 2 of them
    # (the measured error is checked to be below 0.025, so the bound stays meaningful).  The
    # map's last exponent is -inf: DP kills the normal direction.
    pm = PoincareMap(lorenz(), Hyperplane("z", 27.0, direction=-1), rtol=1e-9, atol=1e-11)
    r = lyapunov_spectrum(pm, np.array([1.0, 1.0, 20.0]), T=300, transient=20)
    tau = r.return_time[0]
    assert r.success[0] and 0.7 < tau < 0.8  # mean return time of the Lorenz section
    assert r.exponents[0, 0] > 0
    assert r.exponents[0, 0] / tau == pytest.approx(0.9056, abs=0.05)
    assert r.error[0, 0] / tau < 0.025
    assert r.exponents[0, -1] == -np.inf
    # second exponent of the section map <-> the flow's contracting exponent, -14.57
    assert r.exponents[0, 1] / tau == pytest.approx(-14.57, abs=0.3)
    # the same result type as for models: D_KY of the section = D_KY(flow) - 1 = 1.06
    assert r.kaplan_yorke[0] == pytest.approx(1 + r.exponents[0, 0] / -r.exponents[0, 1])
    assert np.isnan(r.trace_average[0]) and r.meta["kind"] == "map"
    assert r.running.shape == (1, 300, 3) and r.t_running[-1] == 300


def test_poincare_spectrum_is_batched_like_a_model() -> None:
    # two parameter points in one compiled call equal single calls (the same kernel per row)
    pm = PoincareMap(lorenz(), Hyperplane("z", 27.0, direction=-1), rtol=1e-9, atol=1e-11)
    y0 = np.array([1.0, 1.0, 20.0])
    both = lyapunov_spectrum(pm, y0, {"rho": np.array([28.0, 30.0])}, T=40, transient=5)
    for i, rho in enumerate((28.0, 30.0)):
        one = lyapunov_spectrum(pm, y0, {"rho": rho}, T=40, transient=5)
        np.testing.assert_array_equal(both.exponents[i], one.exponents[0])
        np.testing.assert_array_equal(both.return_time[i], one.return_time[0])


def test_poincare_exponent_on_a_stable_cycle_is_ln_multiplier() -> None:
    # On the Van der Pol cycle (mu = 1, section x = 0 upwards) every return multiplies the
    # in-section direction by the Floquet multiplier mu_F = 8.597e-4: lambda_1 = ln mu_F per
    # return exactly, for QR after every return or every other one (renorm = 2: no chaos
    # amplifies the other step sequence; between renormalisations Q shrinks to mu_F^2 ~ 1e-6,
    # where atol = 1e-12 is a relative 1e-6 per step: measured 2e-8, tolerance 1e-7), and the
    # return time is the period.
    from dynsys.analysis.orbits.periodic import find_periodic_orbit

    sec = Hyperplane("x", 0.0, direction=1)
    po = find_periodic_orbit(van_der_pol(), [0.0, 2.2], section=sec)
    mu = abs(np.delete(po.multipliers, po.trivial)[0])
    pm = PoincareMap(van_der_pol(), sec)
    one = lyapunov_spectrum(pm, po.point, T=20)
    two = lyapunov_spectrum(pm, po.point, T=20, renorm=2)
    assert one.exponents[0, 0] == pytest.approx(np.log(mu), abs=1e-6)
    assert two.exponents[0, 0] == pytest.approx(one.exponents[0, 0], abs=1e-7)
    assert one.return_time[0] == pytest.approx(VDP_PERIOD, abs=1e-8)
    assert one.exponents[0, 1] == two.exponents[0, 1] == -np.inf


def test_poincare_orbit_without_return_fails_with_a_status() -> None:
    # Van der Pol at mu = 1 from the origin (an equilibrium) never reaches x = 1: status
    # NO_RETURN, NaN exponents, no exception
    from dynsys.integration.steps import NO_RETURN

    pm = PoincareMap(van_der_pol(), Hyperplane("x", 1.0, direction=1), max_return_time=10.0)
    r = lyapunov_spectrum(pm, np.array([[0.0, 0.0], [0.0, 2.0]]), T=3)
    assert r.status[0] == NO_RETURN and np.all(np.isnan(r.exponents[0]))
    assert r.success[1] and "no return" in r.message[0]


def test_henon_through_the_same_implementation() -> None:
    # Henon (a, b) = (1.4, 0.3), the removed map_exponents test: lambda_1 + lambda_2 = ln|det J| =
    # ln b for every iterate (rounding only: 1e-12); lambda_1 = 0.41922 (Sprott 2003) within
    # three block errors and within the 0.01 of the old test
    r = lyapunov_spectrum(henon_map(), np.array([0.1, 0.1]), T=5000, transient=100)
    lam, err = r.exponents[0], r.error[0]
    assert lam.sum() == pytest.approx(np.log(0.3), abs=1e-12)
    assert abs(lam[0] - 0.41922) <= max(3 * err[0], 1e-3) and abs(lam[0] - 0.419) < 0.01
    assert r.return_time is None


def test_step_with_jacobian_is_the_derivative_of_the_return_map() -> None:
    # DP against central differences of P within the section x = 0 (v direction) and off it
    # (x direction: the first-hitting map), at rtol 1e-12: the differences are good to
    # ~h^2 + rtol/h ~ 1e-7; the x row of DP is exactly 0 (coordinate section)
    pm = PoincareMap(van_der_pol(), Hyperplane("x", 0.0, direction=1), rtol=1e-12, atol=1e-14)
    # (P jumps across the section, so the x difference is taken off it only)
    y = np.array([[0.0, 1.5], [-0.3, 1.0]])
    img, jac = pm.step_with_jacobian(y)
    np.testing.assert_allclose(img, pm.step(y), atol=1e-10)
    h = 1e-4
    for j, rows in ((0, [1]), (1, [0, 1])):
        e = np.zeros(2)
        e[j] = h
        fd = (pm.step(y[rows] + e) - pm.step(y[rows] - e)) / (2 * h)
        np.testing.assert_allclose(jac[rows, :, j], fd, atol=1e-6)
    assert np.all(jac[:, 0, :] == 0.0)
    # a map Model: (f(y), J(y)) from one step of the tangent map
    m = henon_map()
    img, jac = m.step_with_jacobian(np.array([[0.1, 0.2]]))
    np.testing.assert_allclose(jac[0], [[-2 * 1.4 * 0.1, 1.0], [0.3, 0.0]], atol=1e-15)
    np.testing.assert_allclose(img[0], [1 - 1.4 * 0.01 + 0.2, 0.03], atol=1e-15)


def test_crossings_with_one_section_per_orbit() -> None:
    """``crossings(..., sections=[...])``: each orbit of one batched call on its own section.

    The rotation x' = -y, y' = x carries (cos phi0, sin phi0) to angle phi0 + t.  The line
    through 0 at angle alpha (normal (-sin alpha, cos alpha)) is crossed upwards when the angle
    is alpha (mod 2 pi), at t_j = (alpha - phi0) mod 2 pi + 2 pi j, downwards at alpha + pi.
    Row 1 starts on its own section: that start is passed over for that row only (its first
    return is a full turn later), while the other rows keep their first crossing.  Tolerance:
    rtol 1e-10 over five turns gives crossing times to ~1e-9 -> 1e-7.  Each row must also be
    bit-identical to a call of its own (same compiled core, same span).
    """
    x, y = sp.symbols("x y", real=True)
    rot = ODE("rotation", [x, y], [-y, x])
    phi0 = np.array([0.3, 1.1, -2.0])
    alpha = np.array([2.0, 1.1, 0.4])
    direction = [1, 1, -1]
    y0 = np.c_[np.cos(phi0), np.sin(phi0)]
    secs = [Hyperplane((-np.sin(a), np.cos(a)), 0.0, direction=d)
            for a, d in zip(alpha, direction)]
    pm = PoincareMap(rot, secs[0], max_return_time=10.0)
    n = 5
    ret = pm.crossings(y0, n, sections=secs)
    assert ret.count.tolist() == [n] * 3 and ret.meta["section"][2] == repr(secs[2])
    up = alpha + np.where(np.array(direction) > 0, 0.0, np.pi)
    first = (up - phi0) % (2 * np.pi)
    first[1] = 2 * np.pi  # the start on the section is not a return
    np.testing.assert_allclose(ret.t, first[:, None] + 2 * np.pi * np.arange(n), atol=1e-7)
    np.testing.assert_allclose(ret.y, np.broadcast_to(np.c_[np.cos(up), np.sin(up)][:, None],
                                                      (3, n, 2)), atol=1e-7)
    for i, sec in enumerate(secs):
        one = PoincareMap(rot, sec, max_return_time=10.0).crossings(y0[i:i + 1], n)
        np.testing.assert_array_equal(one.t[0], ret.t[i])
        np.testing.assert_array_equal(one.y[0], ret.y[i])
    # transient crossings are skipped per row as well
    later = pm.crossings(y0, 2, sections=secs, transient=3)
    np.testing.assert_array_equal(later.t, ret.t[:, 3:5])
    with pytest.raises(ValueError, match="one Hyperplane per orbit, 3"):
        pm.crossings(y0, n, sections=secs[:2])
    with pytest.raises(TypeError, match="Hyperplanes"):
        pm.crossings(y0, n, sections=[secs[0], secs[1], "x"])
    with pytest.raises(ValueError):
        pm.crossings(y0, n, sections=[secs[0], secs[1], Hyperplane("nope", 0.0)])
