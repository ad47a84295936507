"""Continuation of periodic orbits (dynsys.analysis.continuation.cycles.continue_cycle), issue 9
item 2."""

from __future__ import annotations

import math

import numpy as np
import pytest

from dynsys.analysis.continuation.branch import Branch, SpecialPoint
from dynsys.analysis.continuation.curve import NEWTON_FAILED, ArclengthOptions
from dynsys.analysis.continuation.cycles import continue_cycle
from dynsys.analysis.continuation.equilibria import continue_equilibrium
from dynsys.analysis.orbits.periodic import PeriodicOrbit, find_periodic_orbit
from dynsys.analysis.orbits.shooting import MultipleShooting
from dynsys.core.model import ODE, Map
from dynsys.integration.drivers import integrate
from dynsys.models.classic import lorenz, rossler


# ------------------------------------------------------------------ fixtures
@pytest.fixture(scope="module")
def hopf_nf():
    return ODE("hopf_nf_cycles", ["x", "y"], ["p*x - y - x*(x**2+y**2)",
                                             "x + p*y - y*(x**2+y**2)"], {"p": -0.5})


@pytest.fixture(scope="module")
def nf_branch(hopf_nf):
    eq = continue_equilibrium(hopf_nf, "p", 0.5)
    return continue_cycle(hopf_nf, eq.points_of("hopf")[0], "p", 1.0)


@pytest.fixture(scope="module")
def lure():
    return ODE("lure", ["x", "y", "z"], ["y", "z", "-alpha*z - beta*y - x + x**2"],
               {"alpha": 1.5, "beta": 1.0})


@pytest.fixture(scope="module")
def lure_branch(lure):
    eq = continue_equilibrium(lure, "alpha", 0.5, x0=[0.0, 0.0, 0.0])
    return continue_cycle(lure, eq.points_of("hopf")[0], "alpha", -1.5)


@pytest.fixture(scope="module")
def lorenz_branch():
    m = lorenz()
    eq = continue_equilibrium(m, "rho", 30.0, params={"rho": 20.0}, x0=[7.0, 7.0, 19.0])
    return continue_cycle(m, eq.points_of("hopf")[0], "rho", 14.0)


# ------------------------------------------------------------- closed forms
def test_hopf_normal_form_radius_and_period(nf_branch):
    """r' = r(p - r^2), theta' = 1: the cycle has radius sqrt(p) and period 2 pi (closed form);
    the amplitude (max - min of x) is twice the radius.  Tolerances: integration rtol 1e-10 and
    Newton tolerance 1e-9."""
    b = nf_branch
    assert b.kind == "periodic" and b.success and len(b) > 5
    assert b.param_values[-1] == pytest.approx(1.0, abs=1e-12)  # stopped on the bound
    p = b.param_values
    assert np.max(np.abs(b.amplitude / 2 - np.sqrt(p))) < 1e-6
    assert np.max(np.abs(b.period - 2 * np.pi)) < 1e-7
    assert np.all(b.stable)
    # non-trivial multiplier exp(-2p T): radial linearisation (closed form)
    mu = b.eigenvalues
    nontriv = mu[np.arange(len(b)), np.argmax(np.abs(mu - 1.0), axis=1)]
    assert np.max(np.abs(nontriv - np.exp(-2 * p * 2 * np.pi)) / np.exp(-2 * p * 2 * np.pi)) \
        < 1e-6
    assert b.special_points == ()


def test_hopf_start_predicted_by_normal_form(nf_branch):
    """The start uses l1 = -2 (2 Re c / omega, MatCont's normalisation) and
    d Re(lambda)/dp = 1: p - p_H = -omega l1 r^2 / d = 2 r^2 with r = 0.01."""
    meta = nf_branch.meta
    assert meta["start"] == "hopf"
    assert meta["transversality"] == pytest.approx(1.0, rel=1e-6)
    assert meta["predicted_param"] == pytest.approx(2e-4, rel=1e-6)
    assert nf_branch.param_values[0] == pytest.approx(2e-4, rel=1e-4)


def test_hopf_point_built_by_hand_without_lyapunov_coefficient(hopf_nf):
    """A bare SpecialPoint (state and parameter only, no frequency or l1): the eigenvector and
    frequency come from the Jacobian, the amplitude-constrained Newton finds the side of the
    cycles by itself; same closed form r = sqrt(p)."""
    sp = SpecialPoint("hopf", 0, 0.0, np.zeros(2), {"p": 0.0})
    b = continue_cycle(hopf_nf, sp, "p", 0.3, amplitude=0.05)
    assert b.success and b.meta["predicted_param"] == 0.0
    assert b.param_values[0] == pytest.approx(2 * 0.05**2, rel=1e-4)
    assert np.max(np.abs(b.amplitude / 2 - np.sqrt(b.param_values))) < 1e-6


def test_lorenz_subcritical_cycle_is_unstable_and_exists_below_the_hopf_point(lorenz_branch):
    """Lorenz (sigma = 10, beta = 8/3): the cycle born at the subcritical Hopf point
    rho_H = 470/19 = 24.7368 (Sparrow, *The Lorenz Equations*, 1982, sec. 2) exists for
    rho < rho_H and is unstable (one multiplier > 1); its onset period is 2 pi / omega with
    omega^2 = beta (sigma + rho_H) (closed form from the characteristic polynomial), 0.65283
    (issue 9); the period grows toward the homoclinic explosion at rho = 13.926 (Kaplan &
    Yorke 1979).  Onset tolerance 5e-4: the first point is at r = 1e-2 from the Hopf point."""
    b = lorenz_branch
    rho_h = 470 / 19
    assert b.success
    assert np.all(b.param_values < rho_h + 1e-9)
    assert not np.any(b.stable)
    assert 2 * np.pi / math.sqrt(8 / 3 * (10 + rho_h)) == pytest.approx(0.65283, abs=1e-5)
    assert b.period[0] == pytest.approx(0.65283, abs=5e-4)
    assert np.all(np.diff(b.period) > 0)
    assert b.period[-1] > 2.0 and b.param_values[-1] == pytest.approx(14.0, abs=1e-9)


def test_lorenz_multiplier_product_closed_form(lorenz_branch):
    """Liouville: prod mu = exp(int div f dt) = exp(-(sigma + 1 + beta) T) for Lorenz, down to
    1e-17 at the end of the branch: the periodic QR keeps the tiny multiplier to 1e-6 relative
    (the formed monodromy product would not: its large multiplier is 454)."""
    b = lorenz_branch
    prod = np.prod(b.eigenvalues, axis=1)
    exact = np.exp(-(10 + 1 + 8 / 3) * b.period)
    assert exact.min() < 1e-15
    assert np.max(np.abs(prod - exact) / exact) < 1e-6


def test_lorenz_amplitude_equals_forty_segment_shooting(lorenz_branch):
    """The branch's amplitude (max - min of x over the 4 segments' dense output) at its most
    unstable cycle (largest multiplier 454) equals that of a separate 40-segment shooting
    Newton at the same rho with rtol 1e-12: two discretisations whose integration errors
    (rtol 1e-10, each segment's growth at most 454**(1/4) = 4.6) stay below 1e-9; tolerance
    1e-8 (measured 2.3e-11).  One integration over the period from x0 at rtol 1e-10, which
    this amplitude replaced, is off by 2.0e-6 here."""
    b = lorenz_branch
    m = lorenz()
    i = int(np.argmax(np.max(np.abs(b.eigenvalues), axis=1)))
    assert 400 < np.max(np.abs(b.eigenvalues[i])) < 500
    rho = float(b.param_values[i])
    sh = MultipleShooting(m, "rho", m.param_vector({**b.fixed, "rho": rho}), 40,
                          b.meta["phase_component"], rtol=1e-12, atol=1e-13)
    u = sh.initial_unknowns(b.states[i], float(b.period[i]), rho)
    row = np.zeros(sh.size)
    row[-1] = 1.0
    for _ in range(6):
        ev = sh.evaluate(u)
        u = u - np.linalg.solve(np.vstack([ev.jacobian, row]), np.append(ev.residual, 0.0))
    ev = sh.evaluate(u)
    assert np.max(np.abs(ev.residual)) < 1e-11
    assert b.amplitude[i] == pytest.approx(ev.amplitude, abs=1e-8)


def test_fold_of_cycles_in_the_bautin_normal_form():
    """r' = r(p + r^2 - r^4): subcritical Hopf at p = 0 (l1 > 0), cycles r^2 = (1 +- sqrt(1 +
    4p))/2 meeting in a fold at p = -1/4, r^2 = 1/2 (closed form, Kuznetsov sec. 8.3); the small
    cycles are unstable, the large ones stable."""
    m = ODE("bautin_nf_cycles", ["x", "y"],
            ["x*(p + (x**2+y**2) - (x**2+y**2)**2) - y",
             "x + y*(p + (x**2+y**2) - (x**2+y**2)**2)"], {"p": 0.5})
    eq = continue_equilibrium(m, "p", -0.5, x0=[0.0, 0.0])
    hp = eq.points_of("hopf")[0]
    assert hp.data["first_lyapunov"] > 0
    b = continue_cycle(m, hp, "p", 0.5)
    assert b.success
    (lpc,) = b.points_of("fold_of_cycles")
    assert lpc.success
    assert lpc.param == pytest.approx(-0.25, abs=1e-9)
    assert np.hypot(*lpc.state) == pytest.approx(math.sqrt(0.5), abs=1e-7)
    assert lpc.data["multiplier"] == pytest.approx(1.0, abs=1e-8)
    r2 = (b.amplitude / 2) ** 2
    small = r2 < 0.5
    p = b.param_values
    assert np.allclose(r2[small], (1 - np.sqrt(1 + 4 * p[small])) / 2, atol=1e-6)
    assert np.allclose(r2[~small], (1 + np.sqrt(1 + 4 * p[~small])) / 2, atol=1e-6)
    assert not np.any(b.stable[small & (r2 < 0.45)]) and np.all(b.stable[r2 > 0.55])


def test_neimark_sacker_of_a_cycle_with_known_multipliers():
    """The unit circle of the (x, y) plane, with a transverse focus w = (R - 1) + i z,
    w' = (mu + i nu) w - |w|^2 w, is a cycle of period 2 pi with multipliers
    exp((mu +- i nu) 2 pi) (closed form): a Neimark-Sacker point at mu = 0 with the angle
    2 pi nu."""
    a = "(sqrt(x**2+y**2)-1)"
    rad = f"(mu*{a} - nu*z - {a}*({a}**2+z**2))"
    m = ODE("torus_nf_cycles", ["x", "y", "z"],
            [f"{rad}*x/sqrt(x**2+y**2) - y", f"{rad}*y/sqrt(x**2+y**2) + x",
             f"nu*{a} + mu*z - z*({a}**2+z**2)"], {"mu": -0.2, "nu": 0.1})
    orb = find_periodic_orbit(m, [1.0, 0.0, 0.0], {"mu": -0.2, "nu": 0.1}, period=2 * np.pi)
    b = continue_cycle(m, orb, "mu", 0.2)
    (ns,) = b.points_of("neimark_sacker")
    assert ns.param == pytest.approx(0.0, abs=1e-9)
    assert ns.data["angle"] == pytest.approx(2 * np.pi * 0.1, abs=1e-8)
    assert complex(*ns.data["multiplier"]) == pytest.approx(np.exp(0.2j * np.pi), abs=1e-8)
    mu = b.param_values
    ref = np.exp((mu + 0.1j) * 2 * np.pi)
    # sorted by modulus: the trivial multiplier 1 comes first for mu < 0, the pair for mu > 0
    got = np.where(mu < 0, b.eigenvalues[:, 1], b.eigenvalues[:, 0])
    assert np.max(np.abs(np.abs(got) - np.abs(ref)) / np.abs(ref)) < 1e-7
    assert np.array_equal(b.stable, mu < 0)


# ------------------------------------------------------------ Lur'e (BifurcationKit)
def test_lure_period_doublings(lure_branch):
    """BifurcationKit's Lur'e test (test/periodic_orbits_function_sh4_and_collocation/
    testLure.jl): the cycles born at the Hopf point alpha = 1 have period doublings at
    alpha = +-0.63031334 (their rtol 1e-4); their shooting normal form reports
    alpha = 0.6303003, period 6.364071672903722 (period checked to 1e-6 relative)."""
    b = lure_branch
    pds = sorted(sp.param for sp in b.points_of("period_doubling"))
    assert len(pds) == 2
    assert pds[1] == pytest.approx(0.63031334, rel=1e-4)
    assert pds[0] == pytest.approx(-0.63031334, rel=1e-4)
    for sp in b.points_of("period_doubling"):
        assert sp.success
        assert sp.data["period"] == pytest.approx(6.364071672903722, rel=1e-6)
        assert sp.data["multiplier"] == pytest.approx(-1.0, abs=1e-8)
        assert sp.meta["parameter"] == "alpha"


def test_lure_branch_ends_at_the_hopf_point_of_the_other_equilibrium(lure_branch):
    """The cycles shrink onto the equilibrium x = 1, whose Jacobian has the characteristic
    polynomial l^3 + alpha l^2 + beta l - 1 with roots +-i at alpha = -1, beta = 1 (closed
    form): the branch ends there (period 2 pi) instead of retracing itself."""
    b = lure_branch
    end = b.points_of("hopf")
    assert len(end) == 1 and b.status == 0
    assert end[0].param == pytest.approx(-1.0, abs=1e-6)
    assert end[0].data["period"] == pytest.approx(2 * np.pi, rel=1e-6)
    assert np.allclose(end[0].state, [1.0, 0.0, 0.0], atol=1e-3)
    assert b.param_values[-1] == pytest.approx(-1.0, abs=1e-6)


def test_without_tests_no_special_points_but_the_same_end(lure):
    eq = continue_equilibrium(lure, "alpha", 0.5, x0=[0.0, 0.0, 0.0])
    b = continue_cycle(lure, eq.points_of("hopf")[0], "alpha", -1.5, tests=False)
    assert [sp.type for sp in b.special_points] == ["hopf"]
    assert b.param_values[-1] == pytest.approx(-1.0, abs=1e-6)


def test_lure_switching_onto_the_doubled_branch(lure, lure_branch):
    """From the PD at alpha = 0.6303 the doubled cycle (period ~ 2 x 6.364) is followed
    downward; checked independently by find_periodic_orbit (single shooting, product eig) at
    a point of the doubled branch: same period to 1e-7."""
    pd = max(lure_branch.points_of("period_doubling"), key=lambda s: s.param)
    b2 = continue_cycle(lure, pd, "alpha", 0.55)
    assert b2.success and b2.meta["start"] == "period_doubling"
    assert b2.period[0] == pytest.approx(2 * pd.data["period"], rel=1e-3)
    assert np.all(b2.param_values < pd.param + 1e-9)
    i = len(b2) // 2
    orb = find_periodic_orbit(lure, b2.states[i], {"alpha": b2.param_values[i], "beta": 1.0},
                              period=b2.period[i])
    assert orb.success and orb.period == pytest.approx(b2.period[i], rel=1e-7)
    # the primary cycle's period there is about half
    assert orb.period > 1.9 * pd.data["period"]


# ------------------------------------------------------------ Rössler cascade
def _check_pd_by_find_periodic_orbit(model, sp, param, fixed, delta):
    """Independent check of a PD point: single shooting (find_periodic_orbit, eig of the formed
    monodromy) at param -+ delta: the most negative multiplier crosses -1."""
    out = []
    for s in (-1.0, 1.0):
        params = {**fixed, param: sp.param + s * delta}
        orb = find_periodic_orbit(model, sp.state, params, period=sp.data["period"])
        assert orb.success
        out.append(float(np.min(orb.multipliers.real[np.abs(orb.multipliers.imag) < 1e-9])))
    return out


def test_rossler_cascade_1_2_4_8():
    """Rössler (a = b = 0.2) in c: period doublings near c = 2.83, 3.84 and 4.12 (the brief
    quotes 2.83, 3.84, 4.14 from orbit diagrams; no more precise published values found), each
    checked independently by find_periodic_orbit (single shooting, eig of the formed
    monodromy) on both sides (+-2e-3 in c: a real multiplier crosses -1), and switching
    follows the doubled branches 1 -> 2 -> 4 -> 8 (periods double to 2 %)."""
    m = rossler()
    fixed = {"a": 0.2, "b": 0.2}
    tr = integrate(m, [1.0, 1.0, 0.0], (0.0, 300.0), {**fixed, "c": 2.5}, t_eval=[300.0])
    orb = find_periodic_orbit(m, tr.y[0, -1], {**fixed, "c": 2.5})
    b = continue_cycle(m, orb, "c", 4.3)
    pds = []
    periods = []
    for _ in range(3):
        sp = b.points_of("period_doubling")[0]
        before, after = _check_pd_by_find_periodic_orbit(m, sp, "c", fixed, 2e-3)
        assert before > -1.0 > after
        pds.append(sp.param)
        periods.append(sp.data["period"])
        b = continue_cycle(m, sp, "c", 4.3)
        assert b.success
    assert pds == pytest.approx([2.8324, 3.8374, 4.1242], abs=2e-4)
    assert periods[1] == pytest.approx(2 * periods[0], rel=0.02)
    assert periods[2] == pytest.approx(2 * periods[1], rel=0.02)
    assert b.period[0] == pytest.approx(2 * periods[2], rel=0.02)  # period-8 branch


# ------------------------------------------------------------ the particle
@pytest.fixture(scope="module")
def particle_hopf():
    from dynsys.models.classic import particle

    m = particle()
    eq = continue_equilibrium(m, "b3", 0.9, x0=[0.0, -0.47, 1.0, 1.25])
    return m, eq.points_of("hopf")[0]


def test_particle_first_period_doubling(particle_hopf):
    """gamma = 1, b3: revolution I loses stability in a supercritical Hopf bifurcation near
    b3 = 0.61 (docs/analysis.md brackets it in 0.60-0.65), the quasi-periodic I cycle born
    there period-doubles at b3 = 0.8032 — before the chaos the paper reports near b3 = 0.84
    (Tarama et al. 2014) — checked independently with find_periodic_orbit on both sides."""
    m, hp = particle_hopf
    assert 0.60 < hp.param < 0.65 and hp.data["first_lyapunov"] < 0
    b = continue_cycle(m, hp, "b3", 0.85)
    assert b.success
    assert b.stable[0] and not b.stable[-1]
    sp = b.points_of("period_doubling")[0]
    assert sp.param == pytest.approx(0.80321, abs=1e-4)
    fixed = {k: v for k, v in sp.params.items() if k != "b3"}
    before, after = _check_pd_by_find_periodic_orbit(m, sp, "b3", fixed, 1e-3)
    assert before > -1.0 > after


def test_particle_cascade_to_period_8_and_feigenbaum_ratio(particle_hopf):
    """Switching at each PD follows the cascade 1 -> 2 -> 4 -> 8 -> (PD of the 8-cycle); the
    ratios of successive PD intervals approach Feigenbaum's delta = 4.669 (measured 5.41, 4.73;
    roughly, as expected this early in the cascade)."""
    m, hp = particle_hopf
    b = continue_cycle(m, hp, "b3", 0.9)
    pds = [b.points_of("period_doubling")[0]]
    for _ in range(3):
        b = continue_cycle(m, pds[-1], "b3", 0.9)
        assert b.success
        pds.append(b.points_of("period_doubling")[0])
    vals = [sp.param for sp in pds]
    assert vals == pytest.approx([0.803206, 0.830752, 0.835845, 0.836922], abs=2e-5)
    periods = [sp.data["period"] for sp in pds]
    assert np.allclose(np.array(periods[1:]) / periods[:-1], 2.0, rtol=0.02)
    d = np.diff(vals)
    ratios = d[:-1] / d[1:]
    assert ratios[-1] == pytest.approx(4.669, rel=0.1)


# ------------------------------------------------------------ results
def test_branch_round_trip_and_xarray(nf_branch, tmp_path):
    path = tmp_path / "cycles.json"
    nf_branch.save(path)
    back = Branch.load(path)
    assert np.array_equal(back.period, nf_branch.period)
    assert np.array_equal(back.eigenvalues, nf_branch.eigenvalues)
    ds = nf_branch.to_xarray()
    assert ds["period"].shape == (len(nf_branch),)


def test_start_from_a_periodic_orbit_of_the_normal_form(hopf_nf):
    """A PeriodicOrbit at p = 0.25 (radius 0.5), continued down to p = 0.04: radius sqrt(p)."""
    orb = find_periodic_orbit(hopf_nf, [0.5, 0.0], {"p": 0.25})
    b = continue_cycle(hopf_nf, orb, "p", 0.04)
    assert b.success and b.param_values[-1] == pytest.approx(0.04, abs=1e-12)
    assert np.max(np.abs(b.amplitude / 2 - np.sqrt(b.param_values))) < 1e-6


def test_relative_periodic_orbit_with_an_angle_state():
    """An angle state (period 2 pi) that advances by 2 pi per cycle: x(T) = x(0) + 2 pi e_theta
    counts as periodic.  (a, b) is the Hopf normal form (radius r = sqrt(p), period 2 pi,
    phase psi = t) and theta' = 1 + a sin(theta) - b cos(theta) = 1 + r sin(theta - psi):
    phi = theta - psi obeys phi' = r sin(phi), locked at phi = pi, so theta gains 2 pi per period
    and the multipliers are 1, exp(-2p 2pi), exp(-r 2pi) (closed form)."""
    import sympy as sp

    from dynsys.core.model import State

    th = State(sp.Symbol("theta", real=True), period=2 * np.pi)
    m = ODE("angle_nf_cycles", ["a", "b", th],
            ["p*a - b - a*(a**2+b**2)", "a + p*b - b*(a**2+b**2)",
             "1 + a*sin(theta) - b*cos(theta)"], {"p": 0.25})
    orb = find_periodic_orbit(m, [0.5, 0.0, np.pi], {"p": 0.25}, period=2 * np.pi)
    assert orb.success
    b = continue_cycle(m, orb, "p", 0.5)
    assert b.success and b.param_values[-1] == pytest.approx(0.5, abs=1e-12)
    assert np.max(np.abs(b.period - 2 * np.pi)) < 1e-7
    assert np.max(np.abs(b.amplitude / 2 - np.sqrt(b.param_values))) < 1e-6
    tr = integrate(m, b.states[-1], (0.0, b.period[-1]), {"p": 0.5}, t_eval=[b.period[-1]])
    assert tr.y[0, -1, 2] - b.states[-1, 2] == pytest.approx(2 * np.pi, abs=1e-6)
    p = b.param_values[-1]
    ref = np.sort(np.abs([1.0, np.exp(-2 * p * 2 * np.pi), np.exp(-np.sqrt(p) * 2 * np.pi)]))
    assert np.allclose(np.sort(np.abs(b.eigenvalues[-1])), ref, rtol=1e-6)


def test_a_cyclic_angle_is_refused():
    """An angle that appears in no equation is a continuous symmetry (every shift of it is
    another cycle): refused with a clear message instead of sliding along the symmetry."""
    import sympy as sp

    from dynsys.core.model import State

    th = State(sp.Symbol("theta", real=True), period=2 * np.pi)
    m = ODE("cyclic_angle_cycles", ["a", "b", th],
            ["p*a - b - a*(a**2+b**2)", "a + p*b - b*(a**2+b**2)", "1 + a"], {"p": 0.25})
    orb = find_periodic_orbit(m, [0.5, 0.0, 0.3], {"p": 0.25}, period=2 * np.pi)
    with pytest.raises(ValueError, match="symmetry"):
        continue_cycle(m, orb, "p", 0.5)


def test_single_shooting_gives_the_same_branch(lure, lure_branch):
    """segments=1 (single shooting) locates the same PD (to 1e-7)."""
    eq = continue_equilibrium(lure, "alpha", 0.5, x0=[0.0, 0.0, 0.0])
    b1 = continue_cycle(lure, eq.points_of("hopf")[0], "alpha", 0.5, segments=1)
    pd1 = b1.points_of("period_doubling")[0].param
    pd4 = max(sp.param for sp in lure_branch.points_of("period_doubling"))
    assert pd1 == pytest.approx(pd4, abs=1e-7)
    assert b1.meta["segments"] == 1


# ------------------------------------------------------------ robustness
def test_newton_failure_is_a_clear_status(hopf_nf):
    """One Newton iteration per step and a smallest step of 0.4: the corrector cannot
    converge, the run stops with NEWTON_FAILED after the start, no jump."""
    orb = find_periodic_orbit(hopf_nf, [0.5, 0.0], {"p": 0.25})
    opts = ArclengthOptions(ds=0.5, ds_min=0.4, ds_max=0.5, newton_max_iter=1,
                            newton_tol=1e-12)
    b = continue_cycle(hopf_nf, orb, "p", 1.0, options=opts)
    assert b.status == NEWTON_FAILED and not b.success
    assert "Newton" in b.message
    assert len(b) == 1


def test_max_period_stops_the_lorenz_branch():
    m = lorenz()
    eq = continue_equilibrium(m, "rho", 30.0, params={"rho": 20.0}, x0=[7.0, 7.0, 19.0])
    b = continue_cycle(m, eq.points_of("hopf")[0], "rho", 14.0, max_period=1.0)
    assert b.success and "max_period" in b.message
    assert b.period[-1] == pytest.approx(1.0, abs=1e-9)


def test_single_shooting_fails_cleanly_near_the_lorenz_homoclinic_orbit_multiple_does_not():
    """Near rho = 13.95 the Lorenz cycle has a multiplier ~3e3 over a period ~3: 4 segments
    reach the bound (measured for the choice of the default, notes/issue-9-cycles.md).
    Whether single shooting's Newton still converges there depends on rounding (with SciPy
    1.17 / NumPy 2.4 it does, before it did not): either it stops cleanly (status
    NEWTON_FAILED, the last point in the message, every point before it a converged cycle),
    or it reaches the bound on the same cycle as multiple shooting (period to 1e-6), or it
    steps past the bound and placing the last point on it fails (said in the message; the
    last point is the converged cycle one step past the bound)."""
    m = lorenz()
    eq = continue_equilibrium(m, "rho", 30.0, params={"rho": 20.0}, x0=[7.0, 7.0, 19.0])
    hp = eq.points_of("hopf")[0]
    b4 = continue_cycle(m, hp, "rho", 13.95, segments=4, max_period=20.0)
    assert b4.success and b4.param_values[-1] == pytest.approx(13.95, abs=1e-9)
    assert np.max(np.abs(b4.eigenvalues[-1])) > 1e3
    b1 = continue_cycle(m, hp, "rho", 13.95, segments=1, max_period=20.0)
    if b1.success and "placing it failed" in b1.message:
        # the step crossed the bound but Newton with rho held at 13.95 failed: the last
        # point is the converged cycle past the bound, within one step of it
        assert 13.95 - 0.2 < b1.param_values[-1] < 13.95
        assert np.max(np.abs(b1.eigenvalues[-1])) > 1e3
    elif b1.success:
        assert b1.param_values[-1] == pytest.approx(13.95, abs=1e-9)
        assert b1.period[-1] == pytest.approx(b4.period[-1], rel=1e-6)
        assert np.max(np.abs(b1.eigenvalues[-1])) > 1e3
    else:
        assert b1.status == NEWTON_FAILED and "did not converge" in b1.message
        assert b1.param_values[-1] > 13.95


def test_bad_input(hopf_nf, nf_branch):
    orb = find_periodic_orbit(hopf_nf, [0.5, 0.0], {"p": 0.25})
    with pytest.raises(TypeError, match="Model"):
        continue_cycle("hopf_nf", orb, "p", 1.0)
    with pytest.raises(TypeError, match="source"):
        continue_cycle(hopf_nf, np.array([0.5, 0.0]), "p", 1.0)
    with pytest.raises(ValueError, match="unknown parameter"):
        continue_cycle(hopf_nf, orb, "q", 1.0)
    with pytest.raises(ValueError, match="unknown parameter"):
        continue_cycle(hopf_nf, orb, "p", 1.0, params={"q": 1.0})
    with pytest.raises(ValueError, match="finite"):
        continue_cycle(hopf_nf, orb, "p", math.nan)
    with pytest.raises(TypeError, match="number"):
        continue_cycle(hopf_nf, orb, "p", "1.0")
    with pytest.raises(ValueError, match="> 0"):
        continue_cycle(hopf_nf, orb, "p", 1.0, amplitude=-0.1)
    with pytest.raises(ValueError):
        continue_cycle(hopf_nf, orb, "p", 1.0, segments=0)
    with pytest.raises(TypeError):
        continue_cycle(hopf_nf, orb, "p", 1.0, options={"ds": 0.1})
    with pytest.raises(ValueError, match="stop equals"):
        continue_cycle(hopf_nf, orb, "p", 0.25)
    fold = SpecialPoint("fold", 0, 0.1, np.zeros(2), {"p": 0.1})
    with pytest.raises(ValueError, match="'hopf' or 'period_doubling'"):
        continue_cycle(hopf_nf, fold, "p", 1.0)
    pd = SpecialPoint("period_doubling", 0, 0.1, np.zeros(2), {"p": 0.1}, {"period": 1.0})
    with pytest.raises(ValueError, match="eigenvector"):
        continue_cycle(hopf_nf, pd, "p", 1.0)
    bad = PeriodicOrbit(point=np.array([0.5, 0.0]), period=6.28, status=-1, message="no")
    with pytest.raises(ValueError, match="did not converge"):
        continue_cycle(hopf_nf, bad, "p", 1.0)
    logistic = Map("logistic_cycles", ["x"], ["r*x*(1-x)"], {"r": 3.2})
    with pytest.raises(ValueError, match="map"):
        continue_cycle(logistic, orb, "r", 3.5)
    nonhopf = SpecialPoint("hopf", 0, 0.1, np.zeros(2), {"p": 0.1})
    real_model = ODE("real_nf_cycles", ["x", "y"], ["p*x", "-y"], {"p": 0.1})
    with pytest.raises(ValueError, match="complex pair"):
        continue_cycle(real_model, nonhopf, "p", 1.0)
