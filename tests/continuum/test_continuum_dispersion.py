"""Linear stability of the ordered state: SymPy's dispersion relation against closed forms and
against the growth of small perturbations in simulations (dynsys.continuum)."""

from __future__ import annotations

import numpy as np
import pytest

from dynsys.continuum import (
    DispersionRelation,
    PeriodicBox,
    TonerTu,
    banding_threshold,
    eigenmode_fields,
    long_wave_expansion,
    simulate,
)
from dynsys.continuum.dispersion import KX, RHO0

GENERAL = TonerTu(lambda1=0.7, lambda2=0.3, lambda3=0.2, alpha="2*(rho - 1)", beta=1.5,
                  P="rho + 0.3*rho**2", D_B=0.4, D_T=1.0, D_2=0.5)


def test_1d_matrix_equals_the_hand_linearisation() -> None:
    # the matrix of the module text, written out by hand, against SymPy's linearisation
    m = GENERAL
    rho0 = 1.3
    a0, da, dp = 2 * (rho0 - 1), 2.0, 1 + 0.6 * rho0
    v0 = np.sqrt(a0 / m.beta)
    relation = DispersionRelation(m, rho0)
    for k in (0.05, 0.7, 3.0):
        hand = np.array([[-1j * k * v0, -1j * k * rho0],
                         [da * v0 - 1j * k * dp,
                          -2 * a0 - 1j * k * m.lam * v0 - (m.D + m.D_2 * v0**2) * k**2]])
        assert np.max(np.abs(relation.M(k) - hand)) < 1e-13


def test_long_wave_expansion_closed_form_and_small_k() -> None:
    m = GENERAL
    c1, s2 = long_wave_expansion(m)
    rho0 = 1.3
    a0, da, dp = 2 * (rho0 - 1), 2.0, 1 + 0.6 * rho0
    v0 = np.sqrt(a0 / m.beta)
    c1_hand = v0 * (1 + rho0 * da / (2 * a0))
    s2_hand = rho0 / (8 * a0**3) * (rho0 * da**2 * v0**2 + 2 * a0 * da * (1 - m.lam) * v0**2
                                     - 4 * a0**2 * dp)
    assert float(c1.subs(RHO0, rho0)) == pytest.approx(c1_hand, rel=1e-12)
    assert float(s2.subs(RHO0, rho0)) == pytest.approx(s2_hand, rel=1e-12)
    # the slow eigenvalue at small k: -i c1 k + s2 k^2 + O(k^3)
    relation = DispersionRelation(m, rho0)
    for k in (1e-3, 2e-3):
        slow = min(relation.sigma(k), key=abs)
        assert abs(slow.imag + c1_hand * k) < 10 * k**3 / a0**2
        assert abs(slow.real - s2_hand * k**2) < 10 * k**3 / a0**3


def test_constant_alpha_is_stable_and_density_dependent_alpha_bands() -> None:
    # Bertin, Droz & Gregoire: with constant alpha no wavenumber grows
    constant = TonerTu(alpha=0.5)
    for rho0 in (0.5, 1.0, 3.0):
        relation = DispersionRelation(constant, rho0)
        assert max(relation.growth_rate(k) for k in np.linspace(1e-3, 5, 400)) < 1e-12
    # sigma_2 = -rho0 P' / (2 alpha) (closed form with alpha' = 0)
    s2 = long_wave_expansion(constant)[1]
    assert float(s2.subs(RHO0, 1.7)) == pytest.approx(-1.7 / (2 * 0.5), rel=1e-12)
    # alpha = rho - 1, P = rho, beta = 1, lambda = 1: sigma_2 = 0 where
    # rho0 - rho_c = rho0 / (4 beta P'), i.e. at rho0 = 4/3
    bands = TonerTu()
    assert banding_threshold(bands, (1.01, 2.0)) == pytest.approx(4 / 3, rel=1e-12)
    assert DispersionRelation(bands, 1.2).growth_rate(0.05) > 0
    assert DispersionRelation(bands, 1.5).growth_rate(0.05) < 0
    assert KX in DispersionRelation(bands, 1.2).matrix.free_symbols


def _measured_sigma(run, mode: tuple[int, ...], rho0: float) -> complex:
    amp = np.array([np.fft.rfftn(r - rho0)[mode] for r in run.rho])
    growth = np.polyfit(run.t, np.log(np.abs(amp)), 1)[0]
    frequency = np.polyfit(run.t, np.unwrap(np.angle(amp)), 1)[0]
    return complex(growth, frequency)


def test_growth_rate_of_a_simulated_perturbation_1d() -> None:
    # the leading eigenmode at k = 2 pi / 40, amplitude 1e-6 (nonlinear corrections ~1e-6
    # relative); ETDRK4 at dt = 0.05 is accurate to ~1e-8 (measured in docs/continuum.md),
    # so 1e-5 is far below the 2 % and still fails for any wrong term
    model = TonerTu()
    relation = DispersionRelation(model, 1.1)
    box = PeriodicBox(64, 40.0)
    rho, v, sigma = eigenmode_fields(relation, box, (1,), 1e-6)
    assert sigma.real > 0.03  # unstable: the banding instability
    run = simulate(model, box, rho, v, 60.0, 0.05, snapshots=61)
    measured = _measured_sigma(run, (1,), 1.1)
    assert measured.real == pytest.approx(sigma.real, rel=1e-5)
    assert measured.imag == pytest.approx(sigma.imag, rel=1e-5)


@pytest.mark.parametrize("mode", [(1, 1), (0, 1), (2, 1)])
def test_growth_rate_of_a_simulated_perturbation_2d(mode: tuple[int, int]) -> None:
    # oblique growing (1, 1), transverse decaying (0, 1) and oblique decaying (2, 1) modes
    # with D_B, lambda_2 != 0, so the longitudinal/transverse split of the viscous step and
    # the 3x3 matrix both matter
    model = TonerTu(D_B=0.5, lambda2=0.2)
    relation = DispersionRelation(model, 1.1, dim=2)
    box = PeriodicBox((32, 32), (40.0, 40.0))
    rho, v, sigma = eigenmode_fields(relation, box, mode, 1e-6)
    run = simulate(model, box, rho, v, 30.0, 0.1, snapshots=31)
    measured = _measured_sigma(run, mode, 1.1)
    assert measured.real == pytest.approx(sigma.real, rel=1e-4)
    assert measured.imag == pytest.approx(sigma.imag, rel=1e-4)
