"""Equilibria and fixed points: closed forms, eigenvalues, types, reported failures."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from dynsys.analysis.orbits.equilibria import NONE_FOUND, find_equilibria, linear_type
from dynsys.core.model import ODE, Map
from dynsys.models.classic import henon_map, lorenz


def test_henon_fixed_points_closed_form() -> None:
    # x* solves a x^2 + (1 - b) x - 1 = 0, y* = b x*.  Newton stops at |F| <= 1e-10 with
    # |Df| = O(1), so the roots agree to ~1e-10; 1e-9 leaves a decade of margin.
    a, b = 1.4, 0.3
    res = find_equilibria(henon_map(), n_seeds=32)
    assert res.status == 0 and len(res) == 2
    disc = np.sqrt((1 - b) ** 2 + 4 * a)
    exact = sorted(((-(1 - b) + s * disc) / (2 * a)) for s in (1, -1))
    got = sorted(e.point[0] for e in res)
    np.testing.assert_allclose(got, exact, atol=1e-9)
    for e in res:
        assert e.point[1] == pytest.approx(b * e.point[0], abs=1e-9)
        # multipliers of J = [[-2 a x, 1], [b, 0]]: product -b (rounding only)
        assert np.prod(e.eigenvalues).real == pytest.approx(-b, abs=1e-12)
        assert e.type == "saddle"


def test_lorenz_equilibria_and_eigenvalues() -> None:
    # C+- = (+-sqrt(beta (rho-1)), ..., rho - 1); eigenvalues are the roots of
    # l^3 + (sigma+beta+1) l^2 + beta (sigma+rho) l + 2 sigma beta (rho-1) (Sparrow 1982);
    # np.roots is accurate to ~1e-12 here, 1e-8 is loose for both sides.
    s, r, b = 10.0, 28.0, 8.0 / 3.0
    res = find_equilibria(lorenz(), box=[(-20, 20), (-20, 20), (0, 40)], n_seeds=48)
    assert len(res) == 3
    c = np.sqrt(b * (r - 1))
    pts = sorted(tuple(np.round(e.point, 8)) for e in res)
    np.testing.assert_allclose(pts, sorted([(-c, -c, r - 1), (0, 0, 0), (c, c, r - 1)]),
                               atol=1e-8)
    ref = np.sort_complex(np.roots([1, s + b + 1, b * (s + r), 2 * s * b * (r - 1)]))
    for e in res:
        if e.point[2] > 1:
            np.testing.assert_allclose(np.sort_complex(e.eigenvalues), ref, atol=1e-8)
            # exponents of an equilibrium are the real parts of its eigenvalues
            np.testing.assert_allclose(e.lyapunov, np.sort(ref.real)[::-1], atol=1e-8)
            assert e.type == "saddle"


def test_linear_flow_eigenvalues_are_exact() -> None:
    # x' = A x with A = [[-1, -2], [2, -1]]: eigenvalues -1 +- 2i (stable focus).  The
    # Jacobian is symbolic, so the only error is LAPACK's (~1e-15); tolerance 1e-12.
    x, y = sp.symbols("x y", real=True)
    m = ODE("linear focus", [x, y], [-x - 2 * y, 2 * x - y])
    res = find_equilibria(m, n_seeds=8)
    (e,) = res.equilibria
    np.testing.assert_allclose(e.point, 0.0, atol=1e-12)
    np.testing.assert_allclose(np.sort_complex(e.eigenvalues), [-1 - 2j, -1 + 2j], atol=1e-12)
    assert e.type == "stable_focus" and e.stable
    np.testing.assert_allclose(e.lyapunov, [-1.0, -1.0], atol=1e-12)


@pytest.mark.parametrize(("ev", "kind", "expected"), [
    ([-1, -2], "ode", "stable_node"), ([1 + 1j, 1 - 1j], "ode", "unstable_focus"),
    ([1, -1], "ode", "saddle"), ([1j, -1j], "ode", "centre"), ([0, -1], "ode", "non_hyperbolic"),
    ([0.5, 0.2], "map", "stable_node"), ([2, 0.5], "map", "saddle"),
    ([1j, -1j], "map", "centre"), ([1.5, 3], "map", "unstable_node"),
])
def test_linear_type(ev: list, kind: str, expected: str) -> None:
    assert linear_type(np.array(ev, dtype=complex), kind) == expected


def test_no_root_is_reported_not_invented() -> None:
    # x' = x^2 + 1 has no real equilibrium: every seed must fail, none may be reported
    x = sp.Symbol("x", real=True)
    res = find_equilibria(ODE("no root", [x], [x**2 + 1]), n_seeds=16)
    assert res.status == NONE_FOUND and not res.success and len(res) == 0
    assert res.n_converged == 0
    assert sum(res.failures.values()) == 16
    assert "0 distinct" in res.message


def test_map_fixed_point_of_logistic_like_map() -> None:
    # x -> r x (1 - x), r = 2.5: fixed points 0 (unstable, mu = r) and 1 - 1/r (mu = 2 - r)
    x, r = sp.symbols("x r", real=True)
    m = Map("logistic", [x], [r * x * (1 - x)], {r: 2.5})
    res = find_equilibria(m, box=[(-0.5, 1.5)], n_seeds=16)
    pts = sorted(e.point[0] for e in res)
    np.testing.assert_allclose(pts, [0.0, 0.6], atol=1e-10)
    stable = res.stable
    assert len(stable) == 1 and stable[0].eigenvalues[0].real == pytest.approx(-0.5, abs=1e-10)
    assert res.to_dict()["equilibria"][0]["stable"] is True


@pytest.mark.parametrize("direction", [1, -1])
def test_van_der_pol_poincare_map_fixed_point_is_the_cycle(direction: int) -> None:
    # Van der Pol (mu = 1) on x = 0: P has one fixed point, on the limit cycle.  Its return
    # time is the period 6.663286859323130 (reference in models/data/van_der_pol.toml; return
    # time at rtol 1e-10: good to ~1e-9, tolerance 1e-8) and its non-zero multiplier is the
    # non-trivial Floquet multiplier of the shooting method's orbit (two independent
    # integrations at rtol 1e-10 and 1e-11 of a multiplier ~1e-3: to 1e-6); |mu| < 1, stable.
    # The unstable focus at the origin lies on the section: seeds that run into it are reported
    # as such (NEWTON_MESSAGES[6]), never as a fixed point.
    from dynsys.analysis.orbits.equilibria import NEWTON_MESSAGES
    from dynsys.analysis.orbits.periodic import find_periodic_orbit
    from dynsys.analysis.orbits.poincare import PoincareMap
    from dynsys.integration.events import Hyperplane
    from dynsys.models.classic import van_der_pol

    period = 6.663286859323130
    section = Hyperplane("x", 0.0, direction=direction)
    pm = PoincareMap(van_der_pol(), section)
    res = find_equilibria(pm)
    assert res.status == 0 and len(res) == 1
    (e,) = res.equilibria
    assert e.kind == "map" and e.stable and e.type == "stable_node"
    assert e.point[0] == pytest.approx(0.0, abs=1e-12) and direction * e.point[1] > 2.0
    assert pm.crossings(e.point[None, :], 1).t[0, 0] == pytest.approx(period, abs=1e-8)
    po = find_periodic_orbit(van_der_pol(), e.point, section=section)
    floquet = np.delete(po.multipliers, po.trivial)
    mu = e.eigenvalues[0]
    assert mu.real == pytest.approx(floquet[0].real, abs=1e-6) and 0 < abs(mu) < 1
    assert abs(e.eigenvalues[1]) < 1e-12  # the direction off the section
    assert set(res.failures) <= {NEWTON_MESSAGES[2], NEWTON_MESSAGES[6]}
