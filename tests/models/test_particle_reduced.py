"""Reduced particle: rotational invariance, the regular chart, conversions, trajectories."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from dynsys.core.validate import ModelError
from dynsys.models.particle import (
    chart_equations,
    from_cartesian,
    from_polar,
    polar_equations,
    reduced_particle,
    spinning_particle,
    to_cartesian,
    to_polar,
)
from dynsys.models.particle.reduced import CHART_X, CHART_Y, DEFORM, PHI, PSI, SPEED, THETA

#: A point on the quasi-periodic II attractor at gamma = 1, b3 = 0.9 in the regular chart
#: (X, Y, v, omega), rounded to 8 digits: the end of a 400-time-unit transient (DOP853,
#: rtol = atol = 1e-12) from (-0.516, -0.114, -0.337, 0.599).  Over t in [0, 200] from
#: here s comes down to 0.0166.
QP2_CHART = np.array([0.22099995, -0.46180547, -1.05170184, 0.95534969])
#: Revolution I (gamma = 1, b3 = 0.5): an arbitrary start, attracted to the revolution.
REV1_CHART = np.array([0.3, -0.2, 0.5, 0.8])
TIGHT = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-12}


@pytest.mark.parametrize("omega", [True, False])
def test_polar_rates_depend_on_angles_only_through_psi(omega: bool) -> None:
    """Symbolic rotational invariance with genuine trig functions: d/dphi at fixed psi is 0."""
    general = polar_equations(omega, general=True)
    assert set(general) == {SPEED, PHI, DEFORM, THETA} | ({sp.Symbol("omega", real=True)}
                                                             if omega else set())
    for rate in general.values():
        at_psi = rate.subs(THETA, PHI + PSI)
        assert sp.simplify(sp.expand_trig(sp.diff(at_psi, PHI))) == 0
        assert not rate.has(sp.Symbol("psi", real=True))


def test_polar_form_is_pi_periodic_and_singular_at_s0() -> None:
    eqs = polar_equations()
    for rate in eqs.values():
        assert not rate.has(PHI)
        assert sp.simplify(rate.subs(PSI, PSI + sp.pi) - rate) == 0
    # the 1/s pole of dpsi/dt: residue -b1 v^2 sin(2 psi)/2
    b1 = sp.Symbol("b1", real=True)
    residue = sp.cancel(DEFORM * eqs[PSI]).subs(DEFORM, 0)
    assert sp.simplify(residue + b1 * SPEED**2 * sp.sin(2 * PSI) / 2) == 0


def test_chart_is_polynomial_and_matches_polar() -> None:
    """The chart, derived independently, equals the polar form under X + iY = s exp(2 i psi)."""
    chart, polar = chart_equations(), polar_equations()
    gens = (CHART_X, CHART_Y, SPEED, sp.Symbol("omega", real=True))
    for rate in chart.values():
        assert rate.is_polynomial(*gens) and not rate.has(PHI)
    on_polar = {CHART_X: DEFORM * sp.cos(2 * PSI), CHART_Y: DEFORM * sp.sin(2 * PSI)}
    x_dot = polar[DEFORM] * sp.cos(2 * PSI) - 2 * DEFORM * sp.sin(2 * PSI) * polar[PSI]
    y_dot = polar[DEFORM] * sp.sin(2 * PSI) + 2 * DEFORM * sp.cos(2 * PSI) * polar[PSI]
    assert sp.simplify(chart[CHART_X].subs(on_polar) - x_dot) == 0
    assert sp.simplify(chart[CHART_Y].subs(on_polar) - y_dot) == 0
    assert sp.simplify(chart[PHI].subs(on_polar) - polar[PHI]) == 0


def test_model_options_and_errors() -> None:
    assert reduced_particle().state_names == ("X", "Y", "v", "omega")
    assert reduced_particle(omega=False, with_phase=True).state_names == ("X", "Y", "v", "phi")
    polar = reduced_particle("polar", with_phase=True, position=True)
    assert polar.state_names == ("s", "psi", "omega", "v", "phi", "x", "y")
    assert polar.states[1].period == pytest.approx(np.pi)
    with pytest.raises(ModelError, match="with_phase"):
        reduced_particle(position=True)
    with pytest.raises(ModelError, match="chart"):
        reduced_particle("cartesian")


def test_conversions_round_trip() -> None:
    rng = np.random.default_rng(3)
    cart = rng.normal(size=(50, 7))
    chart = from_cartesian(cart)
    assert chart.shape == (50, 7)
    np.testing.assert_allclose(to_cartesian(chart), cart, atol=1e-14)
    np.testing.assert_allclose(from_polar(to_polar(chart)), chart, atol=1e-14)
    # negative (signed) chart speed: same physical state, phi shifted by pi
    flipped = chart.copy()
    flipped[:, 2] *= -1
    flipped[:, 4] += np.pi
    np.testing.assert_allclose(to_cartesian(flipped), cart, atol=1e-13)
    pol = to_polar(flipped)
    assert np.all(pol[:, 3] >= 0)
    np.testing.assert_allclose(np.cos(pol[:, 4] - to_polar(chart)[:, 4]), 1.0, atol=1e-13)
    # without phase: phi must be given; at v = 0 phi = 0 is chosen
    np.testing.assert_allclose(to_cartesian(chart[:, :4], phi=chart[:, 4]), cart[:, :5],
                               atol=1e-14)
    at_rest = from_cartesian(np.array([0.0, 0.0, 0.1, 0.2, 1.0]))
    np.testing.assert_allclose(at_rest, [0.2, 0.4, 0.0, 1.0, 0.0])
    np.testing.assert_allclose(from_cartesian(cart[:, :4]), chart[:, [0, 1, 2, 4]], atol=1e-14)
    with pytest.raises(ModelError, match="phi"):
        to_cartesian(chart[:, :4])
    with pytest.raises(ModelError, match="components"):
        to_polar(np.zeros(6))
    with pytest.raises(ModelError, match="4 to 7"):
        from_cartesian(np.zeros(8))


def _compare(b3: float, chart0: np.ndarray) -> tuple[float, float, float]:
    """Integrate chart (+phase, position) and Cartesian models from the same state, t in [0, 200].

    Returns the largest differences of the invariants (X, Y, |v|, omega), of the full state
    (including phi and the position) and the minimum of s along the orbit.
    """
    t = np.linspace(0.0, 200.0, 4001)
    chart_model = reduced_particle(with_phase=True, position=True)
    cart_model = spinning_particle(position=True)
    y0 = np.concatenate([chart0, [0.0, 0.0, 0.0]])  # phi = 0, r = 0
    a = solve_ivp(chart_model.numpy_rhs({"b3": b3}), (0, 200), y0, t_eval=t, **TIGHT)
    b = solve_ivp(cart_model.numpy_rhs({"b3": b3}), (0, 200), to_cartesian(y0), t_eval=t,
                  **TIGHT)
    assert a.success and b.success
    pa, pb = to_polar(a.y.T), to_polar(from_cartesian(b.y.T))
    # rotation-invariant coordinates (X, Y, |v|, omega); psi enters as s sin(d psi) because
    # psi itself is ill-conditioned at small s (d psi ~ dY / s)
    d_inv = np.abs(from_polar(pa)[:, :4] - from_polar(pb)[:, :4])
    d_inv[:, 1] = np.maximum(d_inv[:, 1], pa[:, 0] * np.abs(np.sin(pa[:, 1] - pb[:, 1])))
    d_cart = np.abs(to_cartesian(a.y.T) - b.y.T)
    return d_inv.max(), d_cart.max(), pa[:, 0].min()


@pytest.mark.parametrize(("b3", "chart0", "s_below"), [(0.5, REV1_CHART, 0.05),
                                                      (0.9, QP2_CHART, 0.02)],
                         ids=["revolution-I", "quasi-periodic-II"])
def test_chart_and_cartesian_trajectories_agree(b3: float, chart0: np.ndarray,
                                                s_below: float) -> None:
    r"""Same trajectory from the regular chart and the Cartesian model, to 1e-8 on [0, 200].

    Both are integrated with DOP853 at rtol = atol = 1e-12.  The comparison uses the chart
    variables (X, Y, |v|, omega) = (s cos 2psi, s sin 2psi, v, omega), which do not depend on the
    rotation angle (psi itself is not compared: near s = 0 it is ill-conditioned, an error dY
    moves it by dY/s), and, separately, the full Cartesian state including phi and the position
    r: on the revolution I attractor (a fixed point of the
    chart) errors are damped; on the QP II torus (a periodic orbit of the chart) the phase
    error grows only linearly, so with local errors ~1e-12 the global error after ~20
    revolutions stays ~1e-9 (measured: 1e-10 and 1e-9).  The QP II run passes s = 0.0166,
    where the polar form would be singular; the chart is not.
    """
    d_inv, d_cart, s_min = _compare(b3, chart0)
    assert d_inv < 1e-8
    assert d_cart < 1e-8
    assert s_min < s_below
    print(f"b3={b3}: max diff invariants {d_inv:.2e}, Cartesian {d_cart:.2e}, min s {s_min:.4f}")
