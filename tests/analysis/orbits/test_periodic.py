"""Periodic orbits: shooting with the variational equations (flows), Newton on f^k (maps)."""

from __future__ import annotations

import numpy as np
import pytest

from dynsys.analysis.orbits.periodic import find_periodic_orbit, floquet_stability
from dynsys.integration.events import Hyperplane
from dynsys.models.classic import henon_map, van_der_pol

#: Van der Pol limit-cycle period at mu = 1, T = 6.663286859323130 (high-precision shooting;
#: the value quoted in the numerical literature, e.g. Strogatz, *Nonlinear Dynamics and
#: Chaos*, sec. 7.5, and stored with its source in ``models/data/van_der_pol.toml``).
VDP_PERIOD = 6.663286859323130


def test_van_der_pol_period_and_multipliers() -> None:
    m = van_der_pol()
    assert m.metadata["reference"]["period"] == VDP_PERIOD
    po = find_periodic_orbit(m, [2.0, 0.0], section=Hyperplane("v", 0.0, direction=-1))
    assert po.success and po.stability == "stable"
    # shooting tol 1e-9 with rtol 1e-11: the period is good to ~1e-10; 1e-8 leaves margin
    assert po.period == pytest.approx(VDP_PERIOD, abs=1e-8)
    # Liouville: mu_1 mu_2 = exp(int_0^T tr J dt) and the trivial multiplier is 1
    assert po.multipliers[po.trivial] == pytest.approx(1.0, abs=1e-7)
    nontrivial = np.delete(po.multipliers, po.trivial)[0].real
    assert 0 < nontrivial < 1e-2
    assert po.lyapunov[0] == 0.0 and po.lyapunov[1] == pytest.approx(np.log(nontrivial) / po.period)


def test_period_guess_without_section() -> None:
    # default phase condition: the hyperplane through y0 normal to f(y0)
    po = find_periodic_orbit(van_der_pol(), [2.0, 0.0], period=6.5)
    assert po.success and po.period == pytest.approx(VDP_PERIOD, abs=1e-8)


def test_henon_period_two_closed_form() -> None:
    # period-2 points: a^2 x^2 - a(1-b) x + (1-b)^2 - a = 0; Df^2 has det b^2 (exact in
    # floating point up to rounding, 1e-12)
    a, b = 1.4, 0.3
    po = find_periodic_orbit(henon_map(), [1.0, -0.1], period=2)
    assert po.success and po.kind == "map" and po.period == 2
    roots = np.roots([a * a, -a * (1 - b), (1 - b) ** 2 - a])
    assert np.min(np.abs(roots - po.point[0])) < 1e-9
    assert np.prod(po.multipliers).real == pytest.approx(b * b, abs=1e-12)
    assert po.stability == "unstable"


def test_non_convergence_is_reported() -> None:
    # far outside the Hénon attractor the orbit escapes: a failure, reported, never an orbit
    po = find_periodic_orbit(henon_map(), [50.0, 50.0], period=3, max_iter=3)
    assert not po.success and po.status != 0 and po.message


def test_floquet_stability() -> None:
    assert floquet_stability(np.array([1.0, 0.5]), 0) == "stable"
    assert floquet_stability(np.array([1.0, -1.2]), 0) == "unstable"
    assert floquet_stability(np.array([1.0, 1.0 + 1e-9]), 0) == "non_hyperbolic"
