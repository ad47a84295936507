r"""Cell lists for short-ranged pair interactions in periodic rectangular boxes.

The box is divided into :math:`n_x \times n_y` cells of side at least the
interaction range :math:`r_c`, so all partners of a particle lie in its own
cell or the eight adjacent ones.  Particles are binned by a counting sort
(:func:`build_cells`, :math:`O(N + n_x n_y)`), after which the members of cell
``c`` are ``order[cell_start[c]:cell_start[c + 1]]``.  Building and traversal
cost :math:`O(N)` at fixed density (Allen & Tildesley, *Computer Simulation of
Liquids*, 2nd ed., sec. 5.3).

Boxes with fewer than three cells along an axis are handled by visiting every
cell along that axis once (no double counting); the minimum-image convention
then requires :math:`r_c \le \min(L_x, L_y)/2`, which :class:`CellList` checks.

A sparse box of huge area (``n = 16`` at :math:`\rho = 10^{-9}`) would need a huge
grid; the grid is therefore coarsened (cells larger than :math:`r_c`, still correct) to
at most ``max(n, MAX_CELLS)`` cells, so memory and the per-step cost stay :math:`O(N)`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

_LOST = 1e12
#: Cells of a grid beyond ``max(n, MAX_CELLS)`` are merged (16 bytes each; 16 MiB).
MAX_CELLS = 1 << 20


class CellList:
    """Grid geometry and scratch arrays of a cell list (reused between steps).

    Parameters
    ----------
    n : int
        Number of particles.
    lx, ly : float
        Box sides.
    r_cut : float
        Interaction range; cells have side :math:`\\ge` ``r_cut``.

    Raises
    ------
    ValueError
        If ``r_cut`` is not positive or exceeds half the shorter box side.
    """

    def __init__(self, n: int, lx: float, ly: float, r_cut: float) -> None:
        if not (math.isfinite(r_cut) and r_cut > 0):
            raise ValueError(f"cut-off 'r_cut' must be finite and > 0; got {r_cut!r}")
        if r_cut > 0.5 * min(lx, ly):
            raise ValueError(
                f"cut-off 'r_cut' = {r_cut:g} exceeds half the shorter box side "
                f"{min(lx, ly):g}; use more particles or a lower density"
            )
        self.ncx = max(1, int(lx // r_cut))
        self.ncy = max(1, int(ly // r_cut))
        while self.ncx * self.ncy > max(n, MAX_CELLS):  # coarsen the grid of a sparse box
            if self.ncx >= self.ncy:
                self.ncx //= 2
            else:
                self.ncy //= 2
        self.wrapped = np.empty((n, 2))
        self.cell_of = np.empty(n, dtype=np.int64)
        self.order = np.empty(n, dtype=np.int64)
        self.cell_start = np.empty(self.ncx * self.ncy + 1, dtype=np.int64)
        self.cursor = np.empty(self.ncx * self.ncy, dtype=np.int64)

    def build(self, r: np.ndarray, lx: float, ly: float) -> None:
        """Bin positions ``r`` (shape ``(n, 2)``, unwrapped allowed) into the cells."""
        if not build_cells(
            r, lx, ly, self.ncx, self.ncy, self.wrapped, self.cell_of, self.cell_start,
            self.order, self.cursor,
        ):
            raise FloatingPointError("non-finite particle position")


@njit(cache=True)
def build_cells(
    r: np.ndarray,
    lx: float,
    ly: float,
    ncx: int,
    ncy: int,
    wrapped: np.ndarray,
    cell_of: np.ndarray,
    cell_start: np.ndarray,
    order: np.ndarray,
    cursor: np.ndarray,
) -> bool:
    """Counting-sort the particles into cells; return ``False`` on a diverged position.

    A position is diverged if it is NaN/inf or so far from the box (``> 1e12`` box
    lengths) that folding it into the box loses all precision.

    ``wrapped`` receives the positions folded into :math:`[0, L)`, for which
    :func:`~dynsys.collective.box.minimum_image` needs at most one shift.
    """
    n = r.shape[0]
    cell_start[:] = 0
    for i in range(n):
        x = r[i, 0]
        y = r[i, 1]
        if not (abs(x) < _LOST * lx and abs(y) < _LOST * ly):  # also catches NaN
            return False
        x -= lx * np.floor(x / lx)
        y -= ly * np.floor(y / ly)
        wrapped[i, 0] = x
        wrapped[i, 1] = y
        cx = max(0, min(int(x / lx * ncx), ncx - 1))
        cy = max(0, min(int(y / ly * ncy), ncy - 1))
        c = cx * ncy + cy
        cell_of[i] = c
        cell_start[c + 1] += 1
    for c in range(ncx * ncy):
        cell_start[c + 1] += cell_start[c]
        cursor[c] = cell_start[c]
    for i in range(n):
        c = cell_of[i]
        order[cursor[c]] = i
        cursor[c] += 1
    return True


@njit(cache=True, inline="always")
def adjacent(c: int, k: int, nc: int) -> int:
    """The ``k``-th of the ``min(nc, 3)`` distinct cells adjacent to (and including) ``c``."""
    if nc >= 3:
        return (c + k - 1) % nc
    return k
