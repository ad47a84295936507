"""Boxes and cell lists: validation, minimum image, cell membership."""

from __future__ import annotations

import numpy as np
import pytest

from dynsys.collective import Box, CellList, neighbours
from dynsys.collective.neighbours import adjacent


def test_box_from_density_and_rescale():
    box = Box.from_density(512, 0.0625, aspect=4.0)
    assert box.lx / box.ly == pytest.approx(4.0, rel=1e-12)
    assert box.density(512) == pytest.approx(0.0625, rel=1e-12)
    new, factor = box.rescaled(512, 0.125)
    assert new.density(512) == pytest.approx(0.125, rel=1e-12)
    assert factor == pytest.approx(np.sqrt(0.5), rel=1e-12)


@pytest.mark.parametrize("kwargs, name", [({"n": 0, "rho": 1.0}, "'n'"),
                                          ({"n": 10, "rho": -1.0}, "'rho'"),
                                          ({"n": 10, "rho": float("nan")}, "'rho'"),
                                          ({"n": 10, "rho": 1.0, "aspect": 0.0}, "'aspect'")])
def test_box_rejects_bad_input(kwargs, name):
    with pytest.raises(ValueError, match=name):
        Box.from_density(**kwargs)


def test_minimum_image_is_nearest():
    box = Box(10.0, 4.0)
    d = np.array([[6.0, -3.0], [-5.5, 1.9], [26.0, 9.0]])
    np.testing.assert_allclose(box.minimum_image(d), [[-4.0, 1.0], [4.5, 1.9], [-4.0, 1.0]])


def test_cell_list_rejects_large_cutoff():
    with pytest.raises(ValueError, match="r_cut"):
        CellList(10, 8.0, 100.0, 5.0)


@pytest.mark.parametrize("lx, ly, r_cut", [(30.0, 30.0, 5.0), (10.0, 60.0, 5.0), (12.0, 12.0, 4.0),
                                           (300.0, 300.0, 5.0), (3000.0, 30.0, 5.0)])
def test_cells_cover_all_pairs_exactly_once(lx, ly, r_cut, monkeypatch):
    """Every pair within r_cut is visited exactly once per particle (ncx = 1, 2 and >= 3), also
    when the grid of a sparse box is coarsened to at most n cells (the last two boxes)."""
    monkeypatch.setattr(neighbours, "MAX_CELLS", 0)  # at most n cells
    rng = np.random.default_rng(0)
    n = 200
    r = rng.random((n, 2)) * [lx, ly] + rng.integers(-3, 3, (n, 2)) * [lx, ly]  # unwrapped
    cells = CellList(n, lx, ly, r_cut)
    assert cells.ncx * cells.ncy <= n
    cells.build(r, lx, ly)
    members = [set(cells.order[cells.cell_start[c]:cells.cell_start[c + 1]])
               for c in range(cells.ncx * cells.ncy)]
    assert sorted(i for m in members for i in m) == list(range(n))
    box = Box(lx, ly)
    d = box.minimum_image(r[:, None] - r[None])
    close = np.sum(d * d, axis=-1) < r_cut**2
    for i in range(n):
        cx, cy = divmod(int(cells.cell_of[i]), cells.ncy)
        visit = [adjacent(cx, kx, cells.ncx) * cells.ncy + adjacent(cy, ky, cells.ncy)
                 for kx in range(min(cells.ncx, 3)) for ky in range(min(cells.ncy, 3))]
        assert len(set(visit)) == len(visit)  # no cell visited twice
        visited = set().union(*(members[c] for c in visit))
        assert set(np.flatnonzero(close[i])) <= visited
