"""Model I: forces, antisymmetry, cut-off bound, isolated particle, noise, determinism."""

from __future__ import annotations

import math

import numpy as np
import pytest
from reference import model_i_forces

from dynsys.collective import Box, ModelI, ParticleState, SimulationDiverged, simulate


def random_state(model, n, rho, seed, aspect=1.0):
    """Random positions; deformations of random size/orientation (s up to 2 s0)."""
    state = model.random_state(n, rho, seed, aspect)
    rng = np.random.default_rng(seed + 1)
    state.S *= rng.uniform(0.0, 2.0, (n, 1))
    return state


@pytest.mark.parametrize("n, rho, aspect", [(300, 0.0625, 1.0), (400, 0.3, 6.0), (40, 0.1, 1.0)])
def test_cell_list_forces_equal_brute_force(n, rho, aspect):
    """Agreement to 1e-12 (only summation order differs; forces are O(1-10))."""
    model = ModelI()
    state = random_state(model, n, rho, 1, aspect)
    expected = model_i_forces(state.r, state.S, state.box.lengths, model.K, model.Q,
                              model.sigma, model.r_cut)
    np.testing.assert_allclose(model.forces(state), expected, rtol=0, atol=1e-12)


def test_forces_pairwise_antisymmetric():
    """Two particles: f_1 = -f_2 exactly (symmetric minimum image, symmetric Q_ij), and f_1 is
    the hand-computed pair force K r_12 e^{-r_12^2/2} Q_12, Q_12 = 1 + 50 (0.1^2 + 0.25^2) =
    4.625, with r_12 the minimum image (to 1e-12 relative: a few flops on O(1) numbers); a pair
    beyond r_c (minimum image (-9, 6), distance 10.8) has exactly zero force.  Many particles:
    total force vanishes to round-off (1e-12 relative to sum |f|)."""
    model = ModelI()
    box = Box(20.0, 20.0)
    for r2, r12 in (([1.3, 0.4], [-0.3, 0.6]), ([18.9, 19.5], [2.1, 1.5]),
                    ([10.0, 15.0], None)):
        state = ParticleState([[1.0, 1.0], r2], np.zeros((2, 2)), [[0.1, -0.05], [0.0, 0.2]], box)
        f = model.forces(state)
        assert np.array_equal(f[0], -f[1])
        if r12 is None:
            assert np.array_equal(f, np.zeros((2, 2)))
        else:
            r12 = np.array(r12)
            expected = model.K * r12 * math.exp(-0.5 * r12 @ r12) * 4.625
            np.testing.assert_allclose(f[0], expected, rtol=1e-12, atol=0)
    state = random_state(model, 500, 0.2, 3)
    f = model.forces(state)
    assert np.all(np.abs(f.sum(axis=0)) < 1e-12 * np.abs(f).sum())


def test_cutoff_truncation_error_bound():
    r"""Truncating U_1 at r_c = 5 sigma changes each force by less than the stated bound.

    Stated bound: every neglected pair contributes at most K Q_max r_c e^{-r_c^2/2} = 1.86e-5 K
    Q_max (r e^{-r^2/2} decreases beyond sigma).  We check the measured error against the
    per-configuration bound K Q_max sum_{r_ij > r_c} r_ij e^{-r_ij^2/2}, with Q_max from the actual
    S, and against 1e-4 K Q_max (the effect of ~5 pairs just beyond r_c at this density).
    """
    model = ModelI()
    state = random_state(model, 600, 0.0625, 5)
    full = model_i_forces(state.r, state.S, state.box.lengths, model.K, model.Q, 1.0, 1e9)
    error = np.abs(model.forces(state) - full).max(axis=1)
    d = state.box.minimum_image(state.r[:, None] - state.r[None])
    dist = np.hypot(d[..., 0], d[..., 1])
    dS = state.S[:, None] - state.S[None]
    q_max = 1 + model.Q * np.sum(dS * dS, axis=-1).max()
    outside = np.where(dist >= model.r_cut, dist * np.exp(-0.5 * dist**2), 0.0).sum(axis=1)
    assert np.all(error <= model.K * q_max * outside * (1 + 1e-9) + 1e-15)
    assert error.max() < 1e-4 * model.K * q_max
    assert model.r_cut * math.exp(-0.5 * model.r_cut**2) == pytest.approx(1.86e-5, rel=1e-2)


@pytest.mark.parametrize("params, v0, s0", [
    ({}, math.sqrt(0.8), 0.4),  # paper: v0^2 = 1 / (1 + 0.5 / 2) = 0.8, s0 = 0.5 * 0.8
    ({"gamma": 0.5, "a": 2.0, "b": 1.0, "kappa": 2.0}, math.sqrt(1 / 3), 1 / 6),
], ids=["paper", "gamma0.5-a2-b1-kappa2"])
def test_isolated_particle_relaxes_to_straight_motion(params, v0, s0):
    r"""A single particle without noise relaxes to v0 = sqrt(gamma / (1 + a b / 2 kappa)),
    s0 = b v0^2 / kappa with S's long axis along v (derivation: ModelI.straight_motion).

    The expected (v0, s0) are worked out by hand for each parametrisation (second: v0^2 =
    0.5 / (1 + 2 / 4) = 1/3, s0 = (1/3) / 2), so both ModelI.straight_motion (to 1e-12, it is
    the same two-line formula) and the simulation are checked against an independent value.
    Starting from a perturbed state; after t = 60 (>= 20 relaxation times) the Euler fixed point,
    which equals the exact one (stationarity does not depend on dt), is reached to 1e-8.
    """
    model = ModelI(eta=0.0, **params)
    assert model.straight_motion() == pytest.approx((v0, s0), rel=1e-12)
    state = ParticleState([[5.0, 5.0]], [[0.3, 0.2]], [[0.0, 0.05]], Box(20.0, 20.0))
    model.advance(state, 6000, 0.01, seed=0)
    speed = np.hypot(*state.v[0])
    assert speed == pytest.approx(v0, abs=1e-8)
    assert 2 * np.hypot(*state.S[0]) == pytest.approx(s0, abs=1e-8)
    angle = math.atan2(state.v[0, 1], state.v[0, 0])
    expected_S = 0.5 * s0 * np.array([math.cos(2 * angle), math.sin(2 * angle)])
    np.testing.assert_allclose(state.S[0], expected_S, atol=1e-8)


@pytest.mark.parametrize("noise, expected", [("paper", lambda eta, dt: eta * dt),
                                             ("ito", lambda eta, dt: eta * math.sqrt(dt))])
def test_noise_increment_variance(noise, expected):
    """One step from rest, no forces: v = amp * N(0,1).  With 2 x 40000 samples the sample
    variance has relative standard error sqrt(2/80000) = 0.5%; tolerance 3% (6 sigma)."""
    model = ModelI(eta=0.7, K=0.0, noise=noise)
    n = 40000
    state = ParticleState(np.random.default_rng(0).random((n, 2)) * 1000.0, np.zeros((n, 2)),
                          np.zeros((n, 2)), Box(1000.0, 1000.0))
    model.advance(state, 1, 0.01, seed=11)
    amp = expected(0.7, 0.01)
    assert np.var(state.v) == pytest.approx(amp**2, rel=0.03)
    assert abs(np.mean(state.v)) < 5 * amp / math.sqrt(2 * n)
    assert abs(np.corrcoef(state.v[:, 0], state.v[:, 1])[0, 1]) < 5 / math.sqrt(n)


@pytest.mark.parametrize("seed", [1, 3, 2**63 - 1])
def test_noise_is_independent_over_steps(seed):
    """100 steps from rest, free motion, eta = 0.05 (cubic damping v^3 ~ 1e-4 v negligible):
    v is a random walk with variance 100 (eta sqrt(dt))^2 = 0.0025 (within 3%, 6 standard
    errors of 2 x 40000 samples) and zero mean: |mean| < 5 standard errors.  A noise shared
    between particles or correlated between steps fails this."""
    model = ModelI(eta=0.05, K=0.0, gamma=0.0, a=0.0, b=0.0, noise="ito")
    n = 40000
    state = ParticleState(np.random.default_rng(0).random((n, 2)) * 1000.0, np.zeros((n, 2)),
                          np.zeros((n, 2)), Box(1000.0, 1000.0))
    model.advance(state, 100, 0.01, seed=seed)
    variance = 100 * 0.05**2 * 0.01
    assert np.var(state.v) == pytest.approx(variance, rel=0.03)
    assert np.all(np.abs(np.mean(state.v, axis=0)) < 5 * math.sqrt(variance / n))


@pytest.mark.parametrize("dt", [0.01, 0.005])
def test_weak_order_one(dt):
    r"""Stationary variance of an Ornstein-Uhlenbeck velocity (gamma = -10, tiny noise so that
    v^3 ~ 1e-3 v is negligible): continuum eta^2 / (2|gamma|); Euler-Maruyama gives
    eta^2 / (2|gamma| (1 - |gamma| dt / 2)), an O(dt) bias (weak order 1): 5% at dt = 0.01,
    2.5% at 0.005.  We check the measured variance against the EM value within 1.5% (3 standard
    errors of 2 x 20000 samples) and that it differs from the continuum one by ~|gamma| dt / 2."""
    gamma, eta = -10.0, 0.2
    model = ModelI(gamma=gamma, a=0.0, b=0.0, K=0.0, eta=eta, noise="ito")
    n = 20000
    state = ParticleState(np.random.default_rng(1).random((n, 2)) * 1000.0, np.zeros((n, 2)),
                          np.zeros((n, 2)), Box(1000.0, 1000.0))
    model.advance(state, int(round(1.5 / dt)), dt, seed=5)
    continuum = eta**2 / (2 * abs(gamma))
    euler = continuum / (1 - abs(gamma) * dt / 2)
    var = np.var(state.v)
    assert var == pytest.approx(euler, rel=0.015)
    assert var / continuum - 1 == pytest.approx(abs(gamma) * dt / 2, abs=0.015)


def test_same_seed_identical_and_different_seed_differs():
    model = ModelI()
    runs = []
    for seed in (4, 4, 5):
        state = model.random_state(128, 0.1, seed=0)
        model.advance(state, 200, 0.01, seed=seed)
        runs.append(state)
    assert np.array_equal(runs[0].r, runs[1].r) and np.array_equal(runs[0].v, runs[1].v)
    assert not np.array_equal(runs[0].v, runs[2].v)


def test_resumed_run_equals_uninterrupted(tmp_path):
    model = ModelI()
    reference = simulate(model, model.random_state(100, 0.1, 2), 3.0, seed=9, record_every=0.5)

    class Interrupt(Exception):
        pass

    def stop_midway(done, total):
        if done >= total // 2:
            raise Interrupt

    ckpt = tmp_path / "run.npz"
    with pytest.raises(Interrupt):
        simulate(model, model.random_state(100, 0.1, 2), 3.0, seed=9, record_every=0.5,
                 checkpoint=ckpt, checkpoint_every=0.0, progress=stop_midway)
    assert ckpt.exists()
    resumed = simulate(model, model.random_state(100, 0.1, 2), 3.0, seed=9, record_every=0.5,
                       checkpoint=ckpt)
    assert ckpt.exists()  # finished, and kept until the caller has stored the result
    for name in ("phi", "phi_v", "kinetic_energy", "r", "v", "S"):
        assert np.array_equal(resumed[name].values, reference[name].values), name
    state = model.random_state(100, 0.1, 2)
    again = simulate(model, state, 3.0, seed=9, record_every=0.5, checkpoint=ckpt,
                     progress=stop_midway)  # finished checkpoint: no step, no progress call
    assert np.array_equal(state.r, reference["r"].values[-1]) and again.identical(resumed)
    with pytest.raises(ValueError, match="different run"):
        simulate(model, model.random_state(100, 0.1, 2), 3.0, seed=10, record_every=0.5,
                 checkpoint=ckpt)


def test_divergence_is_reported():
    model = ModelI(eta=0.0)
    state = model.random_state(64, 0.5, 0)
    state.v *= 50.0
    with pytest.raises(SimulationDiverged, match="non-finite"):
        model.advance(state, 200, 0.5, seed=0)


@pytest.mark.parametrize("kwargs, name", [({"Kx": 1.0}, "'Kx'"), ({"eta": float("nan")}, "'eta'"),
                                          ({"r_cut": -1.0}, "'r_cut'"), ({"eta": -0.1}, "'eta'"),
                                          ({"noise": "stratonovich"}, "'noise'")])
def test_bad_parameters(kwargs, name):
    with pytest.raises(ValueError, match=name):
        ModelI().replace(**kwargs)


def test_bad_run_arguments():
    model = ModelI()
    with pytest.raises(ValueError, match="'n'"):
        model.random_state(0, 0.1, 0)
    with pytest.raises(ValueError, match="'rho'"):
        model.random_state(10, float("inf"), 0)
    state = model.random_state(100, 0.1, 0)
    with pytest.raises(ValueError, match="'dt'"):
        simulate(model, state, 1.0, dt=0.0)
    with pytest.raises(ValueError, match="'t'"):
        simulate(model, state, float("nan"))
    with pytest.raises(ValueError, match="'seed'"):
        simulate(model, state, 1.0, seed=-1)
    with pytest.raises(ValueError, match="NaN"):
        ParticleState([[0.0, np.nan]], [[0.0, 0.0]], [[0.0, 0.0]], Box(20.0, 20.0))
