"""Cartesian particle models: tensor derivation, entry-by-entry dG/dOmega, kernels, Jacobians."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from dynsys.core.validate import ModelError
from dynsys.models.particle import (
    PAPER_PARAMS,
    cartesian_equations,
    cartesian_tensors,
    closed_forms,
    deformable_particle,
    from_cartesian,
    omega_equation,
    phase_boundaries,
    reduced_particle,
    spinning_particle,
    to_polar,
)
from dynsys.models.particle.equations import C2, OMEGA, S_XX, S_XY, ZETA

ALL_MODELS = [
    spinning_particle(position=True),
    spinning_particle(position=False),
    deformable_particle(position=True),
    deformable_particle(position=False),
    reduced_particle(),
    reduced_particle(with_phase=True, position=True),
    reduced_particle("polar", with_phase=True),
    reduced_particle(omega=False, with_phase=True, position=True),
]


def test_layout_and_defaults() -> None:
    m = spinning_particle()
    assert m.state_names == ("v_x", "v_y", "S_xx", "S_xy", "omega", "x", "y")
    assert m.defaults == PAPER_PARAMS
    assert spinning_particle(False).equations == m.equations[:5]
    assert deformable_particle().state_names == ("v_x", "v_y", "S_xx", "S_xy", "x", "y")
    assert deformable_particle().param_names == ("gamma", "kappa", "a1", "b1")
    assert "Tarama" in m.citation and "464129" in m.citation
    assert "Ohkuma" in deformable_particle().citation


def test_bad_parameters_are_rejected() -> None:
    m = spinning_particle()
    with pytest.raises(ModelError, match="kappa"):
        m.param_vector(kappa=-1.0)
    with pytest.raises(ModelError, match="zeta"):
        m.param_vector(zeta=-0.1)
    with pytest.raises(ModelError, match="unknown"):
        deformable_particle().param_vector(b3=1.0)


def test_tensor_equations_are_consistent() -> None:
    """dS/dt from the tensor equation is symmetric traceless, and Omega S Omega = omega^2 S."""
    eq = cartesian_equations()
    # b3 Omega S Omega = b3 omega^2 S, b2 (S Omega - Omega S) rotates S at rate 2 b2 omega
    b2, b3 = sp.symbols("b2 b3", real=True)
    assert sp.expand(eq[S_XX].coeff(b3) - OMEGA**2 * S_XX) == 0
    assert sp.expand(eq[S_XX].coeff(b2) + 2 * OMEGA * S_XY) == 0
    assert sp.expand(eq[S_XY].coeff(b2) - 2 * OMEGA * S_XX) == 0
    no_spin = cartesian_equations(omega=False)
    assert all(not e.has(OMEGA) for e in no_spin.values())


def test_entrywise_derivative_of_G() -> None:
    """-dG/dOmega entry by entry gives (zeta - c2 s^2) omega - omega^3; d/domega doubles zeta."""
    s2 = 4 * (S_XX**2 + S_XY**2)
    entry = omega_equation("entrywise")
    scalar = omega_equation("scalar")
    assert sp.expand(entry - ((ZETA - C2 * s2) * OMEGA - OMEGA**3)) == 0
    assert sp.expand(scalar - ((2 * ZETA - C2 * s2) * OMEGA - 2 * OMEGA**3)) == 0
    with pytest.raises(ModelError, match="entrywise"):
        omega_equation("derivative")


def test_scalar_derivative_gives_wrong_thresholds() -> None:
    r"""The two readings of eq. (1.3) differ in every spin threshold except b3 = kappa/zeta.

    omega = 0 loses stability where s^2 < zeta/c2 (entry by entry) or s^2 < 2 zeta/c2 (d/domega):
    on the circular branch at the paper's parameters gamma = 2.25 versus 4.25.  The spinning state
    has s^2 = (zeta - kappa/b3)/c2 versus 2 (zeta - kappa/b3)/c2, moving the v = 0 boundary at
    b3 = 0.5 from gamma = -0.25 to -sqrt(0.1875) = -0.433.
    """
    cf = closed_forms()
    s2 = sp.Symbol("s2", positive=True)
    vals = {sp.Symbol(k, real=True): v for k, v in PAPER_PARAMS.items()}
    gammas = []
    for method in ("entrywise", "scalar"):
        lin = omega_equation(method).diff(OMEGA).subs(OMEGA, 0)
        lin = lin.subs({S_XY: 0, S_XX: sp.sqrt(s2) / 2})
        threshold = sp.solve(lin, s2)[0]
        circ_s2 = cf.circular["X"] ** 2 + cf.circular["Y2"]
        gammas.append(float(sp.solve(circ_s2 - threshold, sp.Symbol("gamma", real=True))[0]
                            .subs(vals)))
    assert gammas[0] == pytest.approx(2.25, abs=1e-14)
    assert gammas[1] == pytest.approx(4.25, abs=1e-14)
    assert phase_boundaries()["gamma_omega_circular"] == pytest.approx(gammas[0], abs=1e-14)
    # spinning state (omega^2 = kappa / b3 = 1 from the S equation) from each reading's omega
    # equation: s^2 = (zeta - omega^2) / c2 = 0.5 or twice that, and the v = 0 boundary
    # -sqrt(D), D = a1^2 s^2 / 4 - (b2 - a2)^2 omega^2 (the library's closed form), -0.25 or
    # -sqrt(0.1875) = -0.4330127 (to 1e-12: exact SymPy evaluated in double precision)
    om2 = cf.spinning["omega2"]
    s_sym, om_sym = sp.Symbol("s", real=True), sp.Symbol("omega", real=True)
    expected = {"entrywise": (0.5, -0.25), "scalar": (1.0, -np.sqrt(0.1875))}
    for method, (s2_expected, gamma_v) in expected.items():
        spin = sp.expand(omega_equation(method) / OMEGA)
        spin = spin.subs({S_XY: 0, S_XX: sp.sqrt(s2) / 2}).subs(OMEGA**2, om2)
        spin_s2 = _single(sp.solve(spin, s2))
        assert float(spin_s2.subs(vals)) == pytest.approx(s2_expected, abs=1e-12)
        d = cf.spinning_D.xreplace({s_sym: sp.sqrt(spin_s2), om_sym: sp.sqrt(om2)})
        assert -float(sp.sqrt(d.subs(vals))) == pytest.approx(gamma_v, abs=1e-12)
    assert phase_boundaries()["gamma_v"] == pytest.approx(-0.25, abs=1e-12)


def _single(solutions: list) -> sp.Expr:
    """The only element of a SymPy solution list."""
    assert len(solutions) == 1, solutions
    return solutions[0]


def _random_states(model, rng: np.random.Generator, n: int = 20) -> np.ndarray:
    y = rng.uniform(-1.5, 1.5, size=(n, model.dim))
    if "s" in model.state_names:  # polar chart: s > 0
        y[:, model.state_names.index("s")] = rng.uniform(0.1, 1.5, size=n)
    return y


@pytest.mark.parametrize("model", ALL_MODELS, ids=lambda m: m.name)
def test_compiled_kernels_equal_numpy(model) -> None:
    """Compiled rhs/Jacobian/observables equal the NumPy (lambdify) functions to rounding.

    Tolerance 1e-13 relative to the largest term: the two evaluate the same expressions in a
    different order (CSE, integer powers as products), so they differ by a few ulp of the
    terms, at most ~1e-15 times their magnitude (states and parameters are O(1)).
    """
    rng = np.random.default_rng(0)
    ys = _random_states(model, rng)
    for _ in range(3):
        p = model.param_vector({k: v + rng.uniform(-0.3, 0.3) for k, v in model.defaults.items()})
        f, jac = model.numpy_rhs(p), model.numpy_jac(p)
        obs = model._lambdified(sp.Matrix([e for _, e in model.observables]))
        for y in ys:
            np.testing.assert_allclose(model.compiled.eval_rhs(0.0, y, p), f(0.0, y),
                                       rtol=1e-13, atol=1e-13 * (1 + np.abs(f(0.0, y)).max()))
            np.testing.assert_allclose(model.compiled.eval_jac(0.0, y, p), jac(0.0, y),
                                       rtol=1e-13, atol=1e-13 * (1 + np.abs(jac(0.0, y)).max()))
            np.testing.assert_allclose(model.compiled.eval_obs(0.0, y, p),
                                       np.asarray(obs(0.0, y, p), float).ravel(),
                                       rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("model", ALL_MODELS, ids=lambda m: m.name)
def test_jacobian_equals_finite_differences(model) -> None:
    """Symbolic Jacobian vs central differences, h = 1e-5.

    Truncation error h^2 |f'''|/6 ~ 1e-10 for these O(1) cubic polynomials (1/s terms with
    s >= 0.1 are larger: |f'''| ~ 1/s^4 ~ 1e4 gives 1e-7); rounding eps |f|/h ~ 1e-11.
    Tolerance 1e-6 absolute + 1e-7 relative.
    """
    rng = np.random.default_rng(1)
    p = model.param_vector()
    f, jac = model.numpy_rhs(p), model.numpy_jac(p)
    h = 1e-5
    for y in _random_states(model, rng, 10):
        fd = np.empty((model.dim, model.dim))
        for j in range(model.dim):
            e = np.zeros(model.dim)
            e[j] = h
            fd[:, j] = (f(0.0, y + e) - f(0.0, y - e)) / (2 * h)
        np.testing.assert_allclose(jac(0.0, y), fd, rtol=1e-7, atol=1e-6)


def test_cartesian_observables_match_conversions() -> None:
    """The compiled polar observables agree with from_cartesian / to_polar (to rounding)."""
    model = spinning_particle(position=False)
    rng = np.random.default_rng(2)
    ys = _random_states(model, rng)
    obs = model.compiled.eval_obs(0.0, ys, model.param_vector())
    names = model.observable_names
    chart = from_cartesian(ys)  # X, Y, v, omega, phi
    polar = to_polar(chart)  # s, psi, omega, v, phi
    np.testing.assert_allclose(obs[:, names.index("X")], chart[:, 0], atol=1e-12)
    np.testing.assert_allclose(obs[:, names.index("Y")], chart[:, 1], atol=1e-12)
    np.testing.assert_allclose(obs[:, names.index("v")], polar[:, 3], atol=1e-12)
    np.testing.assert_allclose(obs[:, names.index("s")], polar[:, 0], atol=1e-12)
    np.testing.assert_allclose(obs[:, names.index("phi")], polar[:, 4], atol=1e-12)
    dpsi = obs[:, names.index("psi")] - polar[:, 1]
    np.testing.assert_allclose(np.sin(2 * dpsi), 0.0, atol=1e-12)  # equal modulo pi
    v, s, om = cartesian_tensors(ys)
    np.testing.assert_allclose(np.linalg.norm(v, axis=-1), polar[:, 3], atol=1e-14)
    np.testing.assert_allclose(np.sqrt(2 * np.einsum("...ij,...ij", s, s)), polar[:, 0],
                               atol=1e-14)
    np.testing.assert_array_equal(om, ys[:, 4])
    with pytest.raises(ModelError, match="4 to 7"):
        cartesian_tensors(np.zeros(3))
