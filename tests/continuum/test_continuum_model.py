"""The Toner–Tu model and its pseudo-spectral integrator (dynsys.continuum)."""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from dynsys.continuum import PeriodicBox, SpectralSolver, TonerTu, simulate
from dynsys.continuum import spectral as spectral_module
from dynsys.continuum.toner_tu import X, Y

#: every term of the equations switched on, with a nonlinear alpha(rho) and P(rho)
FULL = TonerTu(lambda1=0.7, lambda2=0.3, lambda3=0.2, alpha="rho - 1 + 0.1*rho**2",
               P="rho + 0.3*rho**2", D_B=0.4, D_T=1.0, D_2=0.5)


def _full_rhs(solver: SpectralSolver, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The solver's complete right-hand side N(u) + L u on the grid."""
    box, m = solver.box, solver.model
    k2 = sum(k**2 for k in box.wavenumbers)
    full = solver.nonlinear(u)
    full[1] += -m.D * k2 * u[1]
    if box.dim == 2:
        full[2] += -m.D_T * k2 * u[2]
    return solver.to_fields(full)


@pytest.mark.parametrize("dim", [1, 2])
def test_spectral_rhs_equals_the_sympy_equations(dim: int) -> None:
    # the FFT right-hand side and SymPy's derivatives of the paper's equations, on an analytic
    # field of a few modes (dealias=1: no truncation), agree to rounding
    if dim == 1:
        box = PeriodicBox(64, 2 * np.pi)
        exact = (1.2 + 0.3 * sp.sin(X) + 0.1 * sp.cos(2 * X), 0.5 + 0.2 * sp.cos(X))
        coords = (X,)
    else:
        box = PeriodicBox((32, 48), (2 * np.pi, 4 * np.pi))
        exact = (1.2 + 0.3 * sp.sin(X) * sp.cos(Y / 2) + 0.1 * sp.cos(2 * X),
                 0.5 + 0.2 * sp.cos(X + Y / 2), 0.1 * sp.sin(Y) + 0.2 * sp.cos(X))
        coords = (X, Y)
    grid = box.mesh()
    values = [np.broadcast_to(sp.lambdify(coords, e, "numpy")(*grid), box.shape)
              for e in exact]
    solver = SpectralSolver(FULL, box, 0.01, dealias=1.0)
    u = solver.to_spectral(values[0], np.stack(values[1:]))
    rho_t, v_t = _full_rhs(solver, u)
    subs = dict(zip(FULL.field_functions(dim), exact))
    for expr, numeric in zip(FULL.pde(dim), [rho_t, *v_t]):
        reference = sp.lambdify(coords, expr.subs(subs).doit(), "numpy")(*grid)
        assert np.max(np.abs(reference - numeric)) < 1e-12


def test_noisy_2d_run_conserves_mass_and_is_seeded() -> None:
    # the k = 0 density mode has no right-hand side: the mass is conserved to rounding even
    # with noise and every nonlinear term; the same seed gives the same run
    box = PeriodicBox((32, 32), (20.0, 20.0))
    rng = np.random.default_rng(3)
    rho = 1.2 + 0.05 * rng.standard_normal(box.shape)
    v = 0.3 + 0.05 * rng.standard_normal((2, *box.shape))
    model = FULL.replace(noise=0.01)
    a = simulate(model, box, rho, v, 2.0, 0.02, snapshots=3, seed=7)
    b = simulate(model, box, rho, v, 2.0, 0.02, snapshots=3, seed=7)
    c = simulate(model, box, rho, v, 2.0, 0.02, snapshots=3, seed=8)
    mass = box.integral(a.rho)
    assert np.max(np.abs(mass / mass[0] - 1)) < 1e-13
    assert np.array_equal(a.rho, b.rho) and np.array_equal(a.v, b.v)
    assert not np.allclose(a.v[-1], c.v[-1])
    assert np.max(np.abs(a.v[-1] - c.v[-1])) > 1e-3  # the noise acts


def test_uniform_ordered_state_is_stationary() -> None:
    # alpha(rho0) v0 = beta v0^3: the homogeneous ordered state stays put (a closed form)
    model = TonerTu()
    box = PeriodicBox(32, 10.0)
    v0 = model.ordered_speed(1.5)
    assert v0 == pytest.approx(np.sqrt(0.5), rel=1e-15)
    run = simulate(model, box, np.full(32, 1.5), np.full(32, v0), 5.0, 0.1, snapshots=2)
    assert np.max(np.abs(run.v[-1] - v0)) < 1e-13
    ds = run.to_xarray()
    assert ds["rho"].shape == (2, 32) and ds["v"].shape == (2, 1, 32)


def test_limits_and_bad_input_fail_before_work() -> None:
    with pytest.raises(ValueError, match="MAX_FIELD_POINTS"):
        PeriodicBox((8192, 8192), 1.0)
    with pytest.raises(ValueError, match="even"):
        PeriodicBox(33, 1.0)
    box = PeriodicBox(16, 1.0)
    with pytest.raises(ValueError, match="MAX_STEPS"):
        simulate(TonerTu(), box, np.ones(16), np.ones(16), 1e9, 1e-3)
    with pytest.raises(ValueError, match="MAX_SNAPSHOT_BYTES"):
        simulate(TonerTu(), box, np.ones(16), np.ones(16), 1.0, 1e-3,
                 snapshots=spectral_module.MAX_SNAPSHOT_BYTES // 100)
    with pytest.raises(ValueError, match="no ordered state"):
        TonerTu().ordered_speed(0.5)
    with pytest.raises(ValueError, match="unknown symbol"):
        TonerTu(alpha="rho - x")
    with pytest.raises(ValueError, match="depend on rho only"):
        TonerTu(P=sp.Symbol("x") * sp.Symbol("rho"))
    with pytest.raises(ValueError, match="beta"):
        TonerTu(beta=0.0)
    with pytest.raises(ValueError, match="finite"):
        simulate(TonerTu(), box, np.full(16, np.nan), np.ones(16), 1.0, 0.1)


def test_etdrk4_is_fourth_order_in_time() -> None:
    # a nonlinear band-forming run from the same initial fields with dt, dt/2, dt/4: the
    # successive differences shrink by 2^4 = 16 (Richardson), the scheme's order
    model = TonerTu()
    box = PeriodicBox(64, 40.0)
    x, = box.mesh()
    rho = 1.1 + 0.2 * np.cos(2 * np.pi * x / 40.0)
    v = np.sqrt(0.1) + 0.1 * np.sin(2 * np.pi * x / 40.0)
    ends = [simulate(model, box, rho, v, 10.0, dt, snapshots=2).rho[-1]
            for dt in (0.2, 0.1, 0.05)]
    ratio = np.max(np.abs(ends[0] - ends[1])) / np.max(np.abs(ends[1] - ends[2]))
    assert 12 < ratio < 20
