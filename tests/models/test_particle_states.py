"""Closed-form states and thresholds vs independent numerical linear stability; Lyapunov F."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp

from dynsys.core.validate import ModelError
from dynsys.models.particle import (
    PAPER_PARAMS,
    cartesian_tensors,
    circular_state,
    closed_forms,
    deformable_particle,
    gamma_c,
    lyapunov_functional,
    motionless_state,
    phase_boundaries,
    reduced_particle,
    spinning_particle,
    spinning_state,
    straight_state,
    to_cartesian,
)

GAMMA, KAPPA, A1, B1 = sp.symbols("gamma kappa a1 b1", real=True)
TIGHT = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-12}


def _cartesian_eigs(model, state, **params) -> np.ndarray:
    """Eigenvalues of the Cartesian Jacobian (numerically) at a Cartesian state, sorted by Re."""
    eig = np.linalg.eigvals(model.numpy_jac(params)(0.0, state))
    return eig[np.argsort(-eig.real)]


def test_gamma_c_symbolic_and_numeric() -> None:
    cf = closed_forms()
    big_b = A1 * B1 / (2 * KAPPA)
    assert sp.simplify(cf.B - big_b) == 0
    assert sp.simplify(cf.gamma_c - (KAPPA**2 / (A1 * B1) + KAPPA / 2)) == 0
    assert sp.simplify(cf.gamma_c - KAPPA * (1 + big_b) / (2 * big_b)) == 0
    assert gamma_c() == pytest.approx(0.75, abs=1e-15)
    assert gamma_c(kappa=1.0, a1=2.0, b1=1.0) == pytest.approx(1.0)
    with pytest.raises(ModelError, match="a1\\*b1 = 0"):
        gamma_c(a1=0.0)


@pytest.mark.parametrize("b1", [-0.5, 0.5])
def test_straight_state_threshold_is_gamma_c(b1: float) -> None:
    """Without spin: one Cartesian eigenvalue (besides the neutral rotation) crosses 0 at gamma_c.

    The 4x4 Cartesian Jacobian (deformable particle) at the straight state has a zero eigenvalue
    (rotation); we count eigenvalues with Re > 1e-9 (the neutral one is zero to ~1e-16).
    """
    a1 = -1.0 if b1 < 0 else 1.0  # a1 b1 = 0.5 > 0: supercritical straight -> circular
    gc = gamma_c(a1=a1, b1=b1)
    model = deformable_particle(position=False)
    for gamma, n_unstable in ((gc - 0.02, 0), (gc + 0.02, 1)):
        st = straight_state(omega=False, gamma=gamma, a1=a1, b1=b1)
        assert st.exists and st.stable == (n_unstable == 0)
        assert st.psi == pytest.approx(0.0 if b1 > 0 else np.pi / 2)  # along / across v
        y = to_cartesian(st.chart, omega=False, phi=0.3)
        assert np.abs(model.numpy_rhs(dict(gamma=gamma, a1=a1, b1=b1))(0, y)).max() < 1e-14
        eig = _cartesian_eigs(model, y, gamma=gamma, a1=a1, b1=b1)
        assert np.sum(eig.real > 1e-9) == n_unstable
        assert np.min(np.abs(eig)) < 1e-12  # the rotation mode
    assert not straight_state(omega=False, gamma=-0.1).exists


def test_circular_state_exists_beyond_gamma_c() -> None:
    """Circular: exists only for gamma > gamma_c (a1 b1 > 0), is a fixed point of the chart,
    stable just above gamma_c without spin, and its velocity turns at phi_dot = theta_dot."""
    assert not circular_state(omega=False, gamma=0.74).exists
    st = circular_state(omega=False, gamma=0.8)
    assert st.exists and st.stable
    chart = reduced_particle(omega=False, with_phase=True)
    rates = chart.numpy_rhs({"gamma": 0.8})(0.0, np.append(st.chart, 0.0))
    np.testing.assert_allclose(rates[:3], 0.0, atol=1e-15)
    assert rates[3] == pytest.approx(st.phi_dot) and st.phi_dot > 0  # counter-clockwise
    assert st.theta_dot == st.phi_dot and 0 < st.psi < np.pi / 2


def test_omega_zero_instability_dotted_line() -> None:
    """omega = 0 states become unstable where s^2 < zeta/c2: gamma = 2.25 (circular) and 1.5
    (straight) at the paper's parameters — checked against the numerical spin eigenvalue of
    the chart Jacobian (circular) and of the Cartesian Jacobian (straight)."""
    bounds = phase_boundaries()
    assert bounds["gamma_omega_circular"] == pytest.approx(2.25, abs=1e-14)
    assert bounds["gamma_omega_straight"] == pytest.approx(1.5, abs=1e-14)
    chart = reduced_particle()
    for gamma, sign in ((2.2, 1), (2.3, -1)):
        st = circular_state(gamma=gamma)
        jac = chart.numpy_jac({"gamma": gamma})(0.0, st.chart)
        assert np.sign(jac[3, 3]) == sign  # omega row/column decouple at omega = 0
        np.testing.assert_allclose(jac[3, :3], 0.0, atol=1e-15)
    assert circular_state(gamma=3.0).stable  # the diamonds of the paper's diagram
    cart = spinning_particle(position=False)
    for gamma, sign in ((1.45, 1), (1.55, -1)):
        y = to_cartesian(straight_state(gamma=gamma).chart, phi=0.0)
        jac = cart.numpy_jac({"gamma": gamma})(0.0, y)
        np.testing.assert_allclose(jac[4, :4], 0.0, atol=1e-15)  # jac[4, 4] is an eigenvalue
        assert np.sign(jac[4, 4]) == sign
        assert straight_state(gamma=gamma).stable is False  # Y is unstable anyway (> gamma_c)


def test_motionless_state_thresholds() -> None:
    """Motionless (v = 0, s = 0, omega^2 = zeta): the largest real part of the numerical
    Cartesian Jacobian changes sign at gamma = 0 (for b3 < kappa/zeta) and at b3 = kappa/zeta
    = 0.25 (for gamma < 0, the broken line)."""
    cart = spinning_particle(position=False)
    assert phase_boundaries()["b3_spinning"] == pytest.approx(0.25)
    for gamma, b3, stable in ((-0.1, 0.2, True), (0.1, 0.2, False), (-0.1, 0.3, False)):
        st = motionless_state(gamma=gamma, b3=b3)
        assert st.omega == pytest.approx(np.sqrt(2.0)) and st.s == 0 and st.v == 0
        y = to_cartesian(st.chart, phi=0.0)
        eig = _cartesian_eigs(cart, y, gamma=gamma, b3=b3)
        assert (eig[0].real < 0) == stable == st.stable
        np.testing.assert_allclose(np.sort(eig.real), np.sort(st.eigenvalues.real), atol=1e-12)


def _floquet_v_exponent(gamma: float, b3: float) -> float:
    """Largest Floquet exponent of the velocity at the spinning state, from the Cartesian
    tangent system integrated over one period T = pi/(b2 omega) of S (independent of the
    co-rotating-frame analysis behind the closed form)."""
    st = spinning_state(gamma=gamma, b3=b3)
    y0 = to_cartesian(st.chart, phi=0.0)
    model = spinning_particle(position=False)
    tangent = model.tangent()
    period = np.pi / (PAPER_PARAMS["b2"] * st.omega)
    z0 = np.concatenate([y0, np.eye(5).ravel()])
    sol = solve_ivp(tangent.numpy_rhs({"gamma": gamma, "b3": b3}), (0, period), z0, **TIGHT)
    yT, mono = sol.y[:5, -1], sol.y[5:, -1].reshape(5, 5)
    np.testing.assert_allclose(yT, y0, atol=1e-9)  # it is a periodic orbit
    mu = np.linalg.eigvals(mono[:2, :2])  # the velocity block (v = 0 decouples)
    return float(np.log(np.abs(mu)).max() / period)


def test_spinning_state_and_v_threshold() -> None:
    """Spinning: exists for b3 > kappa/zeta; s, omega from the closed form; the velocity
    becomes unstable at gamma = -sqrt(D) = -0.25 for b3 = 0.5 (thin solid line).

    The Floquet exponent is compared with gamma + sqrt(D) to 1e-8 (integration at 1e-12 over
    one period ~2.2, log of multipliers ~O(1)).
    """
    assert not spinning_state(b3=0.24).exists
    st = spinning_state(gamma=-0.5, b3=0.5)
    assert st.s == pytest.approx(np.sqrt(0.5)) and st.omega == pytest.approx(1.0)
    assert st.theta_dot == pytest.approx(1.0)  # b2 omega
    gv = phase_boundaries(b3=0.5)["gamma_v"]
    assert gv == pytest.approx(-0.25, abs=1e-12)
    for gamma in (gv - 0.05, gv + 0.05):
        lam = _floquet_v_exponent(gamma, 0.5)
        assert lam == pytest.approx(gamma + 0.25, abs=1e-8)
        assert spinning_state(gamma=gamma, b3=0.5).stable == (lam < 0)
    # radicand D < 0 (b3 < 0.375): the boundary is gamma = 0
    assert phase_boundaries(b3=0.3)["gamma_v"] == 0.0
    assert _floquet_v_exponent(-0.01, 0.3) == pytest.approx(-0.01, abs=1e-8)


def test_lyapunov_coefficients() -> None:
    lya = closed_forms().lyapunov
    assert lya["alpha1"] == -GAMMA and lya["alpha2"] == 1 and lya["L1"] == 1
    assert sp.simplify(lya["alpha3"] + KAPPA * A1 / (2 * B1)) == 0
    assert lya["alpha4"] == A1 / 2 and sp.simplify(lya["L2"] + 2 * B1 / A1) == 0
    with pytest.raises(ModelError, match="a1\\*b1 < 0"):
        lyapunov_functional(np.zeros(2), np.zeros((2, 2)))  # paper's a1 b1 = 0.5 > 0
    with pytest.raises(ModelError, match="shape"):
        lyapunov_functional(np.zeros(2), np.zeros(2), b1=0.5)


@pytest.mark.parametrize("gamma", [1.0, -0.3])
def test_lyapunov_functional_decreases(gamma: float) -> None:
    """F never increases along trajectories of the variational case (a1 b1 < 0).

    Dense sampling (dt = 0.01) over [0, 40] from 5 random states; allowed increase per step
    1e-10 (|F| = O(1), integration at rtol = atol = 1e-12).  F must also decrease overall.
    """
    params = {"gamma": gamma, "kappa": 0.5, "a1": -1.0, "b1": 0.5}
    model = deformable_particle(position=False)
    rng = np.random.default_rng(7)
    t = np.arange(0.0, 40.0, 0.01)
    for _ in range(5):
        y0 = rng.uniform(-1.5, 1.5, size=4)
        sol = solve_ivp(model.numpy_rhs(params), (0, t[-1]), y0, t_eval=t, **TIGHT)
        v, s, _ = cartesian_tensors(sol.y.T)
        f = lyapunov_functional(v, s, params)
        assert np.diff(f).max() < 1e-10
        assert f[-1] < f[0] - 1e-3
