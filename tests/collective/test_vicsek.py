"""Vicsek model: neighbour averages, species coupling, noise, bands."""

from __future__ import annotations

import math

import numpy as np
import pytest
from reference import pair_displacements

from dynsys.collective import Vicsek, VicsekState, band_speed, find_bands, reverse_band
from dynsys.collective.box import Box


def brute_headings(state, model):
    d = pair_displacements(state.r, state.box.lengths)
    close = np.sum(d * d, axis=-1) < model.radius**2
    weight = np.where(state.species[:, None] == state.species[None], model.same, model.cross)
    z = np.sum(close * weight * np.exp(1j * state.theta)[None], axis=1)
    return np.angle(z)


@pytest.mark.parametrize("species, cross, aspect", [(1, 0.0, 1.0), (2, 0.0, 8.0), (2, -0.7, 1.0)])
def test_neighbour_average_equals_brute_force(species, cross, aspect):
    """Noise-free heading = arg of the coupling-weighted sum over |r_ij| < r (incl. i), to 1e-12
    (angles of O(1) sums; no particle has an exactly cancelling sum here)."""
    model = Vicsek(cross=cross)
    state = model.random_state(600, 2.0, 4, aspect=aspect, species=species)
    got = model.headings(state)
    diff = np.angle(np.exp(1j * (got - brute_headings(state, model))))
    assert np.abs(diff).max() < 1e-12


def test_angular_noise_distribution():
    """Aligned particles (all headings 0): the heading change is eta * pi * U(-1, 1); variance
    (eta pi)^2 / 3 within 3% (standard error 0.45% for 20000 samples), and |change| <= eta pi.

    The positions follow the streaming rule with the old heading, r' = r + v0 (cos 0, sin 0) dt,
    folded into the periodic box; a few particles start within v0 dt of x = L so that the
    wrapping is exercised.  Compared modulo L to 1e-9: positions are O(4000), so round-off is
    ~1e-12, while a wrong step (dt, v0, cos/sin swapped, new heading used) is off by >= 1e-3.
    """
    model = Vicsek(eta=0.4)
    n, length, dt = 20000, 4000.0, 0.8
    r0 = np.random.default_rng(0).random((n, 2)) * length
    r0[:3] = [[length - 0.1, 7.0], [length - 0.3, length - 1e-3], [length - 0.39, 0.0]]
    state = VicsekState(r0.copy(), np.zeros(n), np.zeros(n, dtype=np.int64),
                        Box(length, length))
    model.advance(state, 1, dt, seed=3)
    change = np.angle(np.exp(1j * state.theta))
    assert np.abs(change).max() <= 0.4 * math.pi
    assert np.var(change) == pytest.approx((0.4 * math.pi) ** 2 / 3, rel=0.03)
    expected = np.mod(r0 + [model.v0 * dt, 0.0], length)  # by hand: cos 0 = 1, sin 0 = 0
    assert np.all(expected[:3, 0] < 0.4)  # these three crossed x = L and re-enter near 0
    d = np.mod(state.r, length) - expected
    d -= length * np.rint(d / length)  # 0 and L are the same point
    np.testing.assert_allclose(d, 0.0, rtol=0, atol=1e-9)


def test_uncoupled_species_are_independent_with_vectorial_noise():
    """cross = 0: species 0's update must not depend on where species 1 is.  Species-1
    particles placed on top of species 0 or far away give identical species-0 headings
    (regression: the vectorial noise used the unweighted neighbour count, so an uncoupled
    species raised the other's noise)."""
    model = Vicsek(eta=0.5, noise="vectorial", cross=0.0)
    rng = np.random.default_rng(5)
    n = 400
    species = np.arange(n) % 2
    r = rng.random((n, 2)) * 10.0
    theta = rng.uniform(-np.pi, np.pi, n)
    box = Box(100.0, 100.0)
    near = VicsekState(r.copy(), theta.copy(), species.copy(), box)
    far_r = r.copy()
    far_r[species == 1] += 50.0
    far = VicsekState(far_r, theta.copy(), species.copy(), box)
    for state in (near, far):
        model.advance(state, 1, 1.0, seed=2)
    mine = species == 0
    np.testing.assert_allclose(near.theta[mine], far.theta[mine], atol=1e-12)


def test_streaming_uses_old_heading_and_seed_determinism():
    """One step moves each particle by v0 dt (cos, sin) of its *old* heading (to 1e-14: the
    displacements are O(0.5)); the same seed gives bit-identical headings, another seed other
    headings (so the noise is really drawn from the seed)."""
    model = Vicsek(eta=0.3)
    runs = []
    for seed in (8, 8, 9):
        state = model.random_state(500, 1.0, 2)
        r0, theta0 = state.r.copy(), state.theta.copy()
        model.advance(state, 1, 1.0, seed=seed)
        np.testing.assert_allclose(state.r - r0, 0.5 * np.column_stack(
            [np.cos(theta0), np.sin(theta0)]), atol=1e-14)
        model.advance(state, 50, 1.0, seed=seed)
        runs.append(state)
    assert np.array_equal(runs[0].theta, runs[1].theta)
    assert not np.array_equal(runs[0].theta, runs[2].theta)


def test_find_and_reverse_band():
    """Two synthetic bands (x in [10, 20) and [50, 60)) in a dilute background are found
    (to one bin width) and reversing one flips exactly its particles."""
    rng = np.random.default_rng(0)
    box = Box(100.0, 10.0)
    background = rng.random((200, 2)) * [100.0, 10.0]
    band1 = rng.random((1000, 2)) * [10.0, 10.0] + [10.0, 0.0]
    band2 = rng.random((1000, 2)) * [10.0, 10.0] + [50.0, 0.0]
    r = np.vstack([background, band1, band2])
    state = VicsekState(r, np.zeros(len(r)), np.zeros(len(r), dtype=np.int64), box)
    bands = find_bands(state, bins=50)
    assert len(bands) == 2
    for (lo, hi), (elo, ehi) in zip(sorted(bands), [(10, 20), (50, 60)], strict=True):
        assert abs(lo - elo) <= 2.0 and abs(hi - ehi) <= 2.0
    count = reverse_band(state, (50.0, 60.0))
    inside = (r[:, 0] >= 50) & (r[:, 0] < 60)
    assert count == inside.sum()
    assert np.allclose(state.theta[inside], np.pi) and np.allclose(state.theta[~inside], 0.0)


def test_bad_species_and_parameters():
    with pytest.raises(ValueError, match="'species'"):
        Vicsek().random_state(10, 1.0, 0, species=0)
    with pytest.raises(ValueError, match="'noise'"):
        Vicsek(noise="gaussian")
    with pytest.raises(ValueError, match="'v0'"):
        Vicsek(v0=0.0)


def test_band_speed_of_a_travelling_profile():
    """A periodic Gaussian bump moving at -0.42 per unit time (128 bins on L = 256, records
    every 50): the cross-correlation estimate is exact to one bin per record, 2/50 = 0.04."""
    import xarray as xr

    x = (np.arange(128) + 0.5) * 2.0
    t = np.arange(0.0, 2000.0, 50.0)
    centre = np.mod(100.0 - 0.42 * t, 256.0)
    d = x[None] - centre[:, None]
    d = np.mod(d + 128.0, 256.0) - 128.0
    dens = 0.5 + 8.0 * np.exp(-0.5 * (d / 5.0) ** 2)
    ds = xr.Dataset({"density": (("time", "x"), dens)}, coords={"time": t, "x": x})
    assert band_speed(ds) == pytest.approx(-0.42, abs=0.04)
    assert band_speed(ds, t_min=1000.0) == pytest.approx(-0.42, abs=0.04)
    with pytest.raises(ValueError):
        band_speed(ds, t_min=5000.0)
