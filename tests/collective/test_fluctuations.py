"""Giant number fluctuations (dynsys.collective.fluctuations) against exact expectations.

Every reference is independent of the code under test: brute-force window sums, the
binomial and Poisson statistics of uncorrelated points, the exact counts of a square lattice
with a random box origin, compound-Poisson clusters, the exact variance of an inhomogeneous
(cosine-modulated) point density, and of a cosine field.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dynsys.collective import ModelI, Vicsek, simulate
from dynsys.collective.fluctuations import (
    box_sums,
    count_grid,
    field_fluctuations,
    particle_fluctuations,
    result_fluctuations,
)


def _binomial_zeta(res, n_total):
    """Slope of the exact binomial curve Delta N = sqrt(N p (1 - p)) over the fitted sizes."""
    p = res.fraction[res.fitted]
    mean = n_total * p
    return np.polyfit(np.log(mean), 0.5 * np.log(mean * (1 - p)), 1)[0]


def test_box_sums_equal_brute_force_periodic_windows():
    """Every periodic k_x x k_y window sum, by explicit rolls: equal to rounding."""
    rng = np.random.default_rng(0)
    mass = rng.random((3, 12, 10))
    for kx, ky in ((1, 1), (3, 4), (12, 10), (5, 1)):
        brute = sum(np.roll(mass, (-a, -b), axis=(1, 2)) for a in range(kx) for b in range(ky))
        np.testing.assert_allclose(box_sums(mass, kx, ky), brute, rtol=0, atol=1e-12)


def test_count_grid_counts_every_particle_once_and_wraps_unwrapped_positions():
    rng = np.random.default_rng(1)
    r = rng.random((2, 500, 2)) * [30.0, 20.0]
    grid = count_grid(r + [[[60.0, -40.0]]], (30.0, 20.0), (15, 10))
    np.testing.assert_array_equal(grid.sum(axis=(1, 2)), [500, 500])
    np.testing.assert_array_equal(grid, count_grid(r, (30.0, 20.0), (15, 10)))


def test_poisson_process_gives_one_half():
    r"""A Poisson process (total number Poisson too): every box count is Poisson, so
    Delta N^2 = <N>(1 - p/S) in expectation (module text); zeta = 1/2 up to p/(2S) < 2e-3,
    checked within 4 bootstrap standard deviations (0.005 measured)."""
    rng = np.random.default_rng(2)
    frames = [rng.random((rng.poisson(20000), 2)) * 100.0 for _ in range(20)]
    grids = np.concatenate([count_grid(f, (100.0, 100.0), (128, 128)) for f in frames])
    from dynsys.collective.fluctuations import fluctuation_scaling

    res = fluctuation_scaling(grids, (100.0, 100.0))
    assert res.error_method == "bootstrap over snapshots" and 0 < res.zeta_error < 0.02
    assert abs(res.zeta - 0.5) < 4 * res.zeta_error + 2e-3
    # the amplitude, size by size: Delta N^2 / <N> = 1 within the sampling error of a
    # variance (relative sqrt(2 / independent boxes) < 6 % for the fitted sizes; 4 sigma)
    ratio = res.std**2 / res.mean
    indep = 20 / res.fraction
    assert np.all(np.abs(ratio[res.fitted] - 1) < 4 * np.sqrt(2 / indep[res.fitted]))


def test_uniform_points_follow_the_binomial_law():
    """N fixed: Delta N^2 = N p (1 - p) exactly in expectation; zeta equals the slope of that
    curve over the fitted sizes (0.4954 here) within 4 bootstrap standard deviations."""
    rng = np.random.default_rng(3)
    res = particle_fluctuations(rng.random((16, 20000, 2)) * 100.0, (100.0, 100.0))
    np.testing.assert_allclose(res.mean, 20000 * res.fraction, rtol=1e-12)
    expected = _binomial_zeta(res, 20000)
    assert expected == pytest.approx(0.4954, abs=1e-4)
    assert abs(res.zeta - expected) < 4 * res.zeta_error
    var = 20000 * res.fraction * (1 - res.fraction)
    assert np.all(np.abs(res.std[res.fitted] ** 2 / var[res.fitted] - 1) < 0.1)


def test_square_lattice_counts_are_exact():
    r"""Points at the centres of every q-th cell (spacing a = q h): a box of k = m q + r cells
    holds m or m + 1 points per axis, m + 1 for r of the q origin residues, independently in
    x and y, so Var(n_x n_y) = E[n^2]^2 - E[n]^4 with E[n] = m + f, E[n^2] = m^2 + f(2m + 1),
    f = r/q -- exact, checked to rounding (k = m q, exactly m^2 q^2 points, is left out:
    log 0)."""
    q, cells, length = 4, 64, 32.0
    h = length / cells
    c = (np.arange(0, cells, q) + 0.5) * h
    x, y = np.meshgrid(c, c, indexing="ij")
    pts = np.column_stack([x.ravel(), y.ravel()])
    windows = np.array([k for k in range(1, 17) if k % q])  # k = m q: no fluctuation
    res = particle_fluctuations(pts, (length, length), cells=cells, windows=windows, fit=(0, 99))
    m, f = windows // q, (windows % q) / q
    e1, e2 = m + f, m**2 + f * (2 * m + 1)
    np.testing.assert_allclose(res.mean, e1**2, rtol=1e-12)
    np.testing.assert_allclose(res.std**2, e2**2 - e1**4, atol=1e-9)
    assert res.error_method == "fit standard error"  # a single snapshot


def test_stacked_clusters_multiply_the_variance_by_the_cluster_size():
    """c = 5 particles stacked at each of M uniform sites: a binomial count of sites times c,
    Delta N^2 = c <N> (1 - p); zeta is the binomial slope again."""
    rng = np.random.default_rng(4)
    sites = rng.random((16, 4000, 2)) * 100.0
    res = particle_fluctuations(np.repeat(sites, 5, axis=1), (100.0, 100.0))
    ratio = res.std**2 / (5 * res.mean * (1 - res.fraction))
    assert np.all(np.abs(ratio[res.fitted] - 1) < 0.12)
    assert abs(res.zeta - _binomial_zeta(res, 4000)) < 4 * res.zeta_error


def test_modulated_density_gives_the_exact_giant_variance():
    r"""Independent points of density proportional to 1 + A cos(2 pi x / L): a box of extent
    l_x holds a fraction p_o = p (1 + A s cos theta_o), s = sin(pi l_x / L) / (pi l_x / L), so
    Delta N^2 = N p (1 - p) + (N^2 - N) p^2 A^2 s^2 / 2 (averaging cos^2 over the origins):
    fluctuations proportional to <N> at large boxes, zeta well above 1/2."""
    rng = np.random.default_rng(5)
    n, amp, length = 20000, 0.5, 100.0
    x = rng.random((16, 3 * n)) * length
    keep = rng.random((16, 3 * n)) * (1 + amp) < 1 + amp * np.cos(2 * np.pi * x / length)
    frames = np.array([np.column_stack([xi[k][:n], rng.random(n) * length])
                       for xi, k in zip(x, keep)])
    res = particle_fluctuations(frames, (length, length))
    p = res.fraction
    s = np.sinc(res.side / length)  # np.sinc(u) = sin(pi u) / (pi u)
    var = n * p * (1 - p) + (n**2 - n) * p**2 * amp**2 * s**2 / 2
    assert np.all(np.abs(res.std[res.fitted] ** 2 / var[res.fitted] - 1) < 0.12)
    assert res.zeta > 0.8


def test_cosine_field_has_the_discrete_window_variance():
    r"""rho = 1 + A cos(2 pi i / n_x) on an n_x x n_y grid: a window of k_x x k_y cells holds
    k_x k_y h^2 + A h^2 k_y Re[e^{i theta_o} D], D = sum_{a < k_x} e^{2 pi i a / n_x}, so over
    the origins Delta N^2 = (A h^2 k_y |D|)^2 / 2 exactly."""
    nx, length, amp = 64, 32.0, 0.3
    h = length / nx
    i = np.arange(nx)
    rho = np.broadcast_to(1 + amp * np.cos(2 * np.pi * i / nx)[:, None], (nx, nx))
    windows = np.array([1, 2, 5, 8, 16])
    res = field_fluctuations(rho, (length, length), windows=windows, fit=(0, 99))
    d = np.abs([np.exp(2j * np.pi * np.arange(k) / nx).sum() for k in windows])
    np.testing.assert_allclose(res.std, amp * h**2 * windows * d / math.sqrt(2), rtol=1e-9)
    np.testing.assert_allclose(res.mean, (windows * h) ** 2, rtol=1e-12)


def test_white_noise_field_gives_one_half():
    """Independent Gaussian cell values of variance sigma^2: Delta N^2 = k^2 h^4 sigma^2 (one
    per cell, sample-mean bias p/S), zeta = 1/2 within 4 bootstrap standard deviations."""
    rng = np.random.default_rng(6)
    rho = 1.0 + 0.2 * rng.standard_normal((16, 128, 128))
    res = field_fluctuations(rho, (64.0, 64.0))
    assert abs(res.zeta - 0.5) < 4 * res.zeta_error + 2e-3


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="fewer than two box sizes"):
        particle_fluctuations(np.random.default_rng(0).random((2, 5, 2)), (1.0, 1.0))
    with pytest.raises(ValueError, match="MAX_FLUCTUATION_CELLS"):
        particle_fluctuations(np.zeros((1, 3, 2)), (1.0, 1e6), cells=4096)
    with pytest.raises(ValueError, match="finite"):
        particle_fluctuations(np.full((1, 3, 2), np.nan), (1.0, 1.0))
    with pytest.raises(ValueError, match="cells"):
        particle_fluctuations(np.zeros((1, 3, 2)), (1.0, 1.0), cells=2)


def test_vicsek_ordered_fluctuations_are_giant_and_disordered_ones_normal(vicsek_frames):
    r"""Vicsek, angular noise, rho = 2, v0 = 0.5, N = 2048 (L = 32), started aligned: at
    eta = 0.25 (polar order 0.8) zeta = 0.78 (measured), at eta = 1 (uniform headings: random
    walkers, independent of each other) zeta is the binomial slope (0.49 at these sizes).
    The small box limits the fit to 2 <= l <= 8; the converged ordered value is the slow
    test below.  Bounds: 0.7 (Chate et al. 2008 report 0.8; 0.5 + 30 error bars) and 4
    error bars around the binomial slope."""
    out = {}
    for eta in (0.25, 1.0):
        frames, box = vicsek_frames(Vicsek(eta=eta), 2048, 3, 300, 16, 25)
        out[eta] = particle_fluctuations(frames, box)
    assert out[0.25].zeta > 0.7 and out[0.25].zeta_error < 0.03
    disordered = out[1.0]
    assert abs(disordered.zeta - _binomial_zeta(disordered, 2048)) < 4 * disordered.zeta_error


def test_result_fluctuations_of_a_model_i_run_use_the_second_half_of_the_frames():
    """A model I run's frames through its result: the frames with t >= t_end / 2 and the box
    of the run, the same numbers as the positions passed directly; <N> = N p exactly."""
    model = ModelI()
    state = model.random_state(256, 0.0625, 1)
    ds = simulate(model, state, 2.0, seed=1, frame_every=0.5)
    res = result_fluctuations(ds, cells=32, min_mean=2.0, max_fraction=0.25)
    frames = ds["r"].values[ds["frame_time"].values >= 1.0]
    assert frames.shape[0] == 3
    direct = particle_fluctuations(frames, state.box, cells=32, min_mean=2.0, max_fraction=0.25)
    np.testing.assert_array_equal(res.std, direct.std)
    np.testing.assert_allclose(res.mean, 256 * res.fraction, rtol=1e-12)
    assert res.snapshots == 3


@pytest.mark.slow
def test_vicsek_ordered_phase_zeta_at_l_128(ordered_vicsek_frames):
    r"""N = 32768 (L = 128), eta = 0.25, angular noise, 2000 relaxation steps from the
    aligned state, 40 snapshots 100 steps apart (about 6 minutes).  Measured: default fit
    (3 <= l <= 28) zeta = 0.739 +- 0.003 (bootstrap), boxes l <= L/8: 0.777.  Chate et al.,
    PRE 77, 046113 (2008) give 0.8; the local slope falls with l (docs/collective.md), so
    the small-box fit is the one near it.  Accepted: 0.74 +- 0.02 and 0.78 +- 0.02, error
    bars below 0.01; far above the uncorrelated 0.5 in both."""
    frames, box = ordered_vicsek_frames("backward")
    res = particle_fluctuations(frames, box)
    small = particle_fluctuations(frames, box, max_fraction=1.0 / 64.0)
    assert res.zeta == pytest.approx(0.74, abs=0.02) and res.zeta_error < 0.01
    assert small.zeta == pytest.approx(0.78, abs=0.02)


def test_block_error_sees_correlated_snapshots_that_the_bootstrap_does_not():
    r"""``zeta_block_error`` (batch means over 4 contiguous blocks of snapshots) against the
    bootstrap on Poisson points, where the true error is known by construction.  Each of 8
    independent snapshots repeated 4 times (32 frames, consecutive ones identical): the
    bootstrap counts 32 independent frames and reports about half the error of the 8
    (0.0031 against 0.0062 on average over the 4 seeds), the blocks (2 independent snapshots
    each) report the error of the 8 (0.0071).  32 independent snapshots: both estimate the
    same error (block 0.0028, bootstrap 0.0037).  One block spread has 3 degrees of freedom
    (relative spread 0.42), the average over 4 seeds about 0.2: bounds at about 2.5 times
    that around the expected ratios 2, 1 and 1 (s_b's mean is biased low by c4 = 0.92)."""
    dup_boot, dup_block, uniq_boot, ind_boot, ind_block = [], [], [], [], []
    for seed in range(4):
        rng = np.random.default_rng(seed)
        uniq = rng.random((8, 20000, 2)) * 100.0
        ru = particle_fluctuations(uniq, (100.0, 100.0))
        rd = particle_fluctuations(np.repeat(uniq, 4, axis=0), (100.0, 100.0))
        ri = particle_fluctuations(rng.random((32, 20000, 2)) * 100.0, (100.0, 100.0))
        dup_boot.append(rd.zeta_error)
        dup_block.append(rd.zeta_block_error)
        uniq_boot.append(ru.zeta_error)
        ind_boot.append(ri.zeta_error)
        ind_block.append(ri.zeta_block_error)
    assert np.mean(dup_block) / np.mean(dup_boot) > 1.5
    assert 0.6 < np.mean(dup_block) / np.mean(uniq_boot) < 1.7
    assert 0.5 < np.mean(ind_block) / np.mean(ind_boot) < 1.5
    assert rd.to_dict()["zeta_block_error"] == rd.zeta_block_error
    seven = particle_fluctuations(uniq[:7], (100.0, 100.0))  # fewer than 2 per block
    assert math.isnan(seven.zeta_block_error) and seven.to_dict()["zeta_block_error"] is None
