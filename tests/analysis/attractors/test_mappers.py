"""The attractor mapper against basins known in closed form.

* x' = x - x^3: stable equilibria x = +-1, unstable x = 0; every x0 > 0 tends to +1 and every
  x0 < 0 to -1, so the basin boundary is x = 0 exactly and the basin fractions of a grid
  avoiding 0 are counts of its signs.
* x -> x^2: the fixed point 0 attracts |x0| < 1, |x0| > 1 diverges (x_n = x0^(2^n)), so the
  fractions are counts of |x0| < 1.

Nothing here is a statistical estimate: the labels must equal the sign (or size) of the
initial condition one by one.
"""

from __future__ import annotations

import numpy as np
import pytest

import dynsys
from dynsys.analysis.attractors import AttractorMapper
from dynsys.analysis.attractors.basins import basin_fractions
from dynsys.analysis.attractors.classification import classify

#: x' = x - x^3 leaves |x0| >= 0.005 at rate 1 and settles at rate 2: within 20 time units
#: every trajectory of the grid is at 1e-6 of its equilibrium, far inside the proximity radius
TRANSIENT = 20.0
#: 96 ICs uniform in [-1.9, 1.9] (midpoints of equal cells, so x = 0 is never one of them)
GRID = (np.arange(96) + 0.5) / 96 * 3.8 - 1.9


@pytest.fixture(scope="module")
def bistable() -> dynsys.Model:
    return dynsys.ODE("bistable", ["x"], ["x - x**3"], {})


def label_of(mapper: AttractorMapper, x: float) -> int:
    """The label of the equilibrium at ``x`` among the mapper's attractors."""
    (j,) = [j for j, a in enumerate(mapper.attractors)
            if a.kind == "equilibrium" and abs(a.equilibrium.point[0] - x) < 1e-8]
    return j


def test_each_attractor_is_detected_once_and_the_rest_recognised(bistable) -> None:
    mapper = AttractorMapper(bistable, transient=TRANSIENT, detect_batch=1)
    mapped = mapper.map(GRID[:, None])
    assert sorted(a.equilibrium.point[0] for a in mapper.attractors) == pytest.approx(
        [-1.0, 1.0], abs=1e-8)   # Newton-refined equilibria
    plus, minus = label_of(mapper, 1.0), label_of(mapper, -1.0)
    expected = np.where(GRID > 0, plus, minus)
    assert np.array_equal(mapped.labels, expected)
    # the first IC of each basin (in the order of the grid) is detected, every other one
    # recognised by proximity
    assert mapper.n_detected == mapped.n_detected == 2
    assert int(mapped.recognised.sum()) == GRID.size - 2
    assert [i for i, a in enumerate(mapped.detected) if a is not None] == [0, GRID.size // 2]
    assert np.mean(mapped.labels == plus) == np.mean(GRID > 0) == 0.5


def test_the_attractors_found_stay_with_the_mapper(bistable) -> None:
    """A second batch (random, asymmetric fractions) is recognised against the attractors of
    the first: nothing is detected again, and the labels are the signs."""
    mapper = AttractorMapper(bistable, transient=TRANSIENT)
    mapper.map(GRID[:, None])
    before = mapper.n_detected
    x = np.random.default_rng(1).uniform(-0.6, 1.9, size=60)
    x = x[np.abs(x) > 1e-3]
    mapped = mapper.map(x[:, None])
    assert mapped.n_detected == 0 and mapper.n_detected == before
    assert mapped.recognised.all() and len(mapper.attractors) == 2
    assert np.array_equal(mapped.labels, np.where(x > 0, label_of(mapper, 1.0),
                                                  label_of(mapper, -1.0)))
    # one state at a time (Attractors.jl's mapper(u0))
    assert mapper([0.3]) == label_of(mapper, 1.0)
    assert mapper([-1.7]) == label_of(mapper, -1.0)
    with pytest.raises(ValueError, match="shape"):
        mapper([0.3, 0.1])


def test_seeds_and_brute_force_agree_with_the_count(bistable) -> None:
    """Seeding +1 leaves only -1 to detect; ``proximity=False`` detects every IC and gives
    the same labels; classify and basin_fractions (both through the mapper) give the
    fractions of the count."""
    seeded = AttractorMapper(bistable, transient=TRANSIENT, detect_batch=1)
    assert seeded.seed(np.array([[1.5]])).tolist() == [0]
    mapped = seeded.map(GRID[:, None])
    assert seeded.n_detected == 2 and mapped.n_detected == 1   # the seed, then x = -1
    assert np.array_equal(mapped.labels, np.where(GRID > 0, 0, 1))

    brute = AttractorMapper(bistable, transient=TRANSIENT, proximity=False)
    every = brute.map(GRID[:, None])
    assert every.n_detected == GRID.size and not every.recognised.any()
    assert all(a is not None for a in every.detected)
    assert np.array_equal(every.labels, np.where(GRID > 0, label_of(brute, 1.0),
                                                 label_of(brute, -1.0)))

    x = GRID[GRID > -0.95]           # 71 of 96: fractions 23/71 and 48/71
    fr = basin_fractions(bistable, None, x[:, None], transient=TRANSIENT)
    j = int(np.argmax([a.equilibrium.point[0] for a in fr.attractors]))
    assert fr.fractions[j] == np.mean(x > 0) and fr.fractions[1 - j] == np.mean(x < 0)
    cl = classify(bistable, ics=x[:, None], transient=TRANSIENT)
    assert sorted(r.basin_fraction for r in cl.attractors) == sorted(fr.fractions)
    (up,) = [r for r in cl.attractors if r.attractor.equilibrium.point[0] > 0]
    assert list(up.ics) == np.flatnonzero(x > 0).tolist()


def test_a_map_with_a_divergent_basin() -> None:
    """x -> x^2: |x0| < 1 reaches the fixed point 0, |x0| > 1 diverges (labelled at once,
    never detected)."""
    m = dynsys.Map("square", ["x"], ["x**2"], {})
    x = (np.arange(40) + 0.5) / 40 * 3.0 - 1.5   # |x| = 1 is never on the grid
    mapper = AttractorMapper(m, transient=200)
    mapped = mapper.map(x[:, None])
    kinds = np.array([mapper.attractors[j].kind for j in mapped.labels])
    assert np.array_equal(kinds == "divergent", np.abs(x) > 1)
    assert np.array_equal(kinds == "equilibrium", np.abs(x) < 1)
    (zero,) = [a for a in mapper.attractors if a.kind == "equilibrium"]
    assert abs(zero.equilibrium.point[0]) < 1e-12


def test_bad_input_is_refused_before_any_work(bistable) -> None:
    with pytest.raises(TypeError, match="Model"):
        AttractorMapper("bistable")
    with pytest.raises(ValueError, match="hit_fraction"):
        AttractorMapper(bistable, hit_fraction=1.5)
    with pytest.raises(ValueError, match="transient"):
        AttractorMapper(bistable, transient=-1.0)
    with pytest.raises(ValueError, match="backend"):
        AttractorMapper(bistable, backend="fortran")
    mapper = AttractorMapper(bistable, transient=TRANSIENT)
    with pytest.raises(ValueError, match="finite"):
        mapper.map(np.array([[np.nan]]))
    with pytest.raises(ValueError, match="shape"):
        mapper.map(np.zeros((3, 2)))


def test_symmetric_copies_merge_under_the_canonical_form():
    """x' = x(1 - r²), y' = y(1 - r²): the unit circle is a circle of equilibria, each initial
    condition settles on its own point of it (the radial direction attracts, the angle is
    frozen). Rotations are a symmetry; with the canonical form (r, 0) every trajectory reaches
    one attractor, at r = 1 exactly (the fixed point of r' = r(1 - r²)); without it, as many
    attractors as distinct angles."""
    import dynsys

    m = dynsys.ODE("ring", ["x", "y"], ["x*(1 - x**2 - y**2)", "y*(1 - x**2 - y**2)"], {})
    angles = np.linspace(0.3, 5.9, 5)
    ics = np.stack([0.5 * np.cos(angles), 0.5 * np.sin(angles)], axis=1)

    def canonical(y):
        y = np.asarray(y, dtype=float)
        return np.stack([np.hypot(y[..., 0], y[..., 1]), np.zeros(y.shape[:-1])], axis=-1)

    plain = dynsys.classify(m, ics=ics, transient=60.0)
    merged = dynsys.classify(m, ics=ics, transient=60.0, symmetry=canonical)
    assert len(plain.attractors) == 5
    (only,) = merged.attractors
    assert only.basin_fraction == 1.0
    point = only.attractor.point
    assert np.hypot(point[0], point[1]) == pytest.approx(1.0, abs=1e-6)
    with pytest.raises(TypeError, match="symmetry must be callable"):
        dynsys.classify(m, ics=ics, transient=60.0, symmetry="rotations")
