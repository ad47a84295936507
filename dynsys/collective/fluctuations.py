r"""Giant number fluctuations: :math:`\Delta N \propto \langle N\rangle^\zeta` over growing boxes.

In a sub-box of area :math:`\ell^2` of a flock the number of particles :math:`N` fluctuates
with a standard deviation :math:`\Delta N = \langle (N - \langle N\rangle)^2\rangle^{1/2}`
that grows as a power :math:`\zeta` of the mean :math:`\langle N\rangle = \bar\rho\ell^2`.
Uncorrelated (Poisson) points have :math:`\zeta = 1/2`, and so has any system whose
correlations are short-ranged (for boxes larger than the correlation length); in the ordered
phase of polar active matter the fluctuations are *giant*, :math:`\zeta > 1/2`: the linear
Toner–Tu theory predicts :math:`\zeta = 1` in 2D (Toner & Tu 1998 [1]_; Ramaswamy, Simha &
Toner 2003 [2]_), and the Vicsek model's ordered phase gives :math:`\zeta \approx 0.8`
(Chaté, Ginelli, Grégoire & Raynaud 2008 [3]_), the paper's sec. 2.

Method
------
The positions (or, for a continuum field, the mass :math:`\rho\,\Delta V` of each grid cell)
are binned on a fine periodic grid of :math:`n_x \times n_y` cells of side
:math:`h_x = L_x/n_x`, :math:`h_y = L_y/n_y` (:math:`h_x \approx h_y`).  A box of
:math:`k_x \times k_y` cells (:math:`k_x h_x \approx k_y h_y = \ell`) is placed at *every* one
of the :math:`n_xn_y` cell corners (periodically), and its count is read off a periodic
summed-area table in :math:`O(n_xn_y)` per size:

.. math::

    N_{ij} = \sum_{a=0}^{k_x-1}\sum_{b=0}^{k_y-1} m_{i+a,\,j+b}.

Over all origins and all snapshots :math:`s = 1..S`,

.. math::

    \langle N\rangle = \frac1{S n_xn_y}\sum_{s,i,j} N^{(s)}_{ij},\qquad
    \Delta N^2 = \frac1{S n_xn_y}\sum_{s,i,j} \bigl(N^{(s)}_{ij}\bigr)^2 - \langle N\rangle^2 .

Using every origin is the spatial average of a periodic system (the boxes overlap, which
lowers the noise and biases nothing); :math:`\langle N\rangle` is exactly
:math:`N k_xk_y/(n_xn_y)` for particles.  :math:`\zeta` is the least-squares slope of
:math:`\log\Delta N` against :math:`\log\langle N\rangle` over the fitted sizes.

Error bar
---------
``zeta_error`` is the standard deviation of :math:`\zeta` over bootstrap resamples of the
*snapshots* (drawn with replacement, the whole fit repeated), which treats the snapshots as
independent: space them by more than the correlation time of the large-scale density.
``zeta_block_error`` does not assume that: the snapshots, in their order, are cut into
:data:`BLOCKS` contiguous blocks, :math:`\zeta_b` is fitted on each, and the error of the mean
is :math:`s_b/\sqrt{B}` (batch means; :math:`s_b` the blocks' standard deviation), valid once a
block is longer than the correlation time.  Where it exceeds ``zeta_error`` the snapshots
are correlated and it is the error bar to quote (in the ordered phase of model I, frames 20
apart: 0.016 against 0.003).  ``zeta_fit_error``, the standard error of the least-squares
slope, measures only how straight the curve is.  With a single snapshot only the latter
exists, and ``zeta_error`` is it (``error_method`` says which).

Finite box
----------
The total number is conserved, so boxes approaching the system size fluctuate less:
uncorrelated points give :math:`\Delta N^2 = \langle N\rangle(1 - p)`, :math:`p =
k_xk_y/(n_xn_y)` (binomial), a slope lowered by :math:`p/(2(1 - p))`.  The default fit
therefore stops at :math:`\ell \le L_{\min}/4` (:math:`p \le 1/16`) and starts at
:math:`\langle N\rangle \ge 10` (below the interaction range the points are nearly Poisson).
A Poisson process of fluctuating total number has :math:`\Delta N^2 = \langle N\rangle(1 -
p/S)` in expectation (the sample mean's variance): :math:`\zeta = 1/2` up to
:math:`p/(2S)` (tested).

References
----------
.. [1] J. Toner and Y. Tu, Phys. Rev. E 58, 4828 (1998).
.. [2] S. Ramaswamy, R. A. Simha and J. Toner, Europhys. Lett. 62, 196 (2003).
.. [3] H. Chaté, F. Ginelli, G. Grégoire and F. Raynaud, Phys. Rev. E 77, 046113 (2008).
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from .box import Box

__all__ = [
    "DEFAULT_CELLS",
    "MAX_FLUCTUATION_CELLS",
    "FluctuationScaling",
    "box_sums",
    "count_grid",
    "field_fluctuations",
    "fluctuation_scaling",
    "particle_fluctuations",
    "plan_sizes",
    "result_fluctuations",
]

#: Default number of fine cells along the shorter side of the domain.
DEFAULT_CELLS = 128
#: Largest fine grid (cells per snapshot); checked before any array is allocated.
MAX_FLUCTUATION_CELLS = 1 << 22
#: Bootstrap resamples of the snapshots.
BOOTSTRAP = 400
#: Contiguous blocks of snapshots behind ``zeta_block_error`` (at least two snapshots each).
BLOCKS = 4


@dataclasses.dataclass(frozen=True)
class FluctuationScaling:
    r"""Number fluctuations :math:`\Delta N(\langle N\rangle)` and their exponent (module text).

    Attributes
    ----------
    side
        Box side :math:`\ell = \sqrt{k_xh_x\,k_yh_y}` of each size ``(m,)``.
    mean, std
        :math:`\langle N\rangle` and :math:`\Delta N` of each size.
    fitted
        Boolean mask of the sizes in the fit.
    zeta, intercept
        Slope and intercept of :math:`\log\Delta N = \zeta\log\langle N\rangle + b`.
    zeta_error
        Error bar of :math:`\zeta` (``error_method``).
    zeta_fit_error
        Standard error of the least-squares slope.
    zeta_block_error
        Batch-means error over :data:`BLOCKS` contiguous blocks of snapshots (module text);
        NaN with fewer than ``2 * BLOCKS`` snapshots.
    error_method
        ``"bootstrap over snapshots"`` or ``"fit standard error"`` (one snapshot).
    snapshots
        Number of snapshots :math:`S`.
    fraction
        :math:`p = k_xk_y/(n_xn_y)` of each size (the finite-box correction).
    """

    side: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    fitted: np.ndarray
    zeta: float
    intercept: float
    zeta_error: float
    zeta_fit_error: float
    error_method: str
    snapshots: int
    fraction: np.ndarray
    zeta_block_error: float = math.nan

    def to_dict(self) -> dict[str, Any]:
        """Plain values (lists and floats) for JSON."""
        return {"zeta": self.zeta, "zeta_error": self.zeta_error,
                "zeta_fit_error": self.zeta_fit_error, "error_method": self.error_method,
                "zeta_block_error": (None if math.isnan(self.zeta_block_error)
                                     else self.zeta_block_error),
                "snapshots": self.snapshots, "side": self.side.tolist(),
                "mean": self.mean.tolist(), "std": self.std.tolist(),
                "fitted": self.fitted.tolist()}


def _grid_shape(lengths: tuple[float, float], cells: int) -> tuple[int, int]:
    """Cells ``(n_x, n_y)``: ``cells`` along the shorter side, nearly square cells."""
    if isinstance(cells, bool) or not isinstance(cells, int | np.integer) or cells < 4:
        raise ValueError(f"cells must be an integer >= 4, got {cells!r}")
    h = min(lengths) / int(cells)
    shape = tuple(max(1, int(round(ell / h))) for ell in lengths)
    if shape[0] * shape[1] > MAX_FLUCTUATION_CELLS:
        raise ValueError(f"a fine grid of {shape[0]} x {shape[1]} cells exceeds the limit of "
                         f"{MAX_FLUCTUATION_CELLS} (dynsys.collective.fluctuations."
                         "MAX_FLUCTUATION_CELLS): use fewer cells")
    return shape  # type: ignore[return-value]


def count_grid(frames: np.ndarray, lengths: tuple[float, float],
               shape: tuple[int, int]) -> np.ndarray:
    r"""Particle counts ``(S, n_x, n_y)`` of the fine grid, from positions ``(S, N, 2)``.

    Positions may be unwrapped (they are reduced modulo the box).  One ``bincount`` over
    (snapshot, cell) indices for all snapshots at once.
    """
    frames = np.asarray(frames, dtype=float)
    if frames.ndim == 2:
        frames = frames[None]
    if frames.ndim != 3 or frames.shape[2] != 2:
        raise ValueError(f"positions must be (S, N, 2) or (N, 2), got {frames.shape}")
    if not np.all(np.isfinite(frames)):
        raise ValueError("positions must be finite")
    nx, ny = shape
    lx, ly = lengths
    ix = np.floor(np.mod(frames[..., 0], lx) * (nx / lx)).astype(np.int64) % nx
    iy = np.floor(np.mod(frames[..., 1], ly) * (ny / ly)).astype(np.int64) % ny
    s = np.arange(frames.shape[0], dtype=np.int64)[:, None]
    flat = (s * nx + ix) * ny + iy
    return np.bincount(flat.ravel(), minlength=frames.shape[0] * nx * ny).reshape(
        frames.shape[0], nx, ny).astype(float)


def box_sums(mass: np.ndarray, kx: int, ky: int) -> np.ndarray:
    r"""Sums of ``mass`` ``(S, n_x, n_y)`` over the periodic ``kx`` x ``ky`` windows, every origin.

    A periodic summed-area table: the grid is extended by ``kx - 1`` rows and ``ky - 1``
    columns taken from its start, cumulated along both axes, and each window is the
    difference of four corners, :math:`O(n_xn_y)` per window size.
    """
    s, nx, ny = mass.shape
    if not (1 <= kx <= nx and 1 <= ky <= ny):
        raise ValueError(f"window {kx} x {ky} does not fit the {nx} x {ny} grid")
    ext = np.concatenate([mass, mass[:, : kx - 1]], axis=1)
    ext = np.concatenate([ext, ext[:, :, : ky - 1]], axis=2)
    table = np.zeros((s, nx + kx, ny + ky))
    table[:, 1:, 1:] = ext.cumsum(axis=1).cumsum(axis=2)
    return (table[:, kx:kx + nx, ky:ky + ny] - table[:, :nx, ky:ky + ny]
            - table[:, kx:kx + nx, :ny] + table[:, :nx, :ny])


def _default_windows(shape: tuple[int, int], count: int = 16) -> np.ndarray:
    """Window sizes in cells of the shorter axis: geometric from 1 to half of it."""
    short = min(shape)
    return np.unique(np.round(np.geomspace(1, max(short // 2, 1), count)).astype(int))


def _slope(x: np.ndarray, y: np.ndarray) -> tuple[float, float, float]:
    """``(slope, intercept, standard error of the slope)`` of least squares ``y ~ x``."""
    a = np.stack([x, np.ones_like(x)], axis=1)
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    if x.size > 2:
        resid = y - a @ coef
        var = float(resid @ resid) / (x.size - 2) / float(np.sum((x - x.mean()) ** 2))
        err = math.sqrt(var)
    else:
        err = math.nan
    return float(coef[0]), float(coef[1]), err


def fluctuation_scaling(mass: np.ndarray, lengths: tuple[float, float], *,
                        windows: Any = None, fit: tuple[float, float] | None = None,
                        min_mean: float = 10.0, max_fraction: float = 1.0 / 16.0,
                        bootstrap: int = BOOTSTRAP, seed: int = 0) -> FluctuationScaling:
    r""":math:`\Delta N` against :math:`\langle N\rangle` of a fine-grid mass (module text).

    Parameters
    ----------
    mass
        Mass per cell ``(S, n_x, n_y)``: particle counts (:func:`count_grid`) or
        :math:`\rho\,\Delta V` of a field.
    lengths
        Domain sides :math:`(L_x, L_y)`.
    windows
        Box sides in cells of the shorter axis (integers); default 16 sizes geometric from
        1 cell to half the shorter side.  Along the other axis a box has the nearest whole
        number of cells to the same length.
    fit
        ``(side_min, side_max)``: fit the sizes with :math:`\ell` in this range.  Default:
        :math:`\langle N\rangle \ge` ``min_mean`` and :math:`p \le` ``max_fraction``.
    min_mean, max_fraction
        The default fit range (see ``fit``).
    bootstrap
        Resamples of the snapshots for ``zeta_error`` (0: the fit standard error).
    seed
        Seed of the bootstrap (``numpy.random.default_rng``).

    Raises
    ------
    ValueError
        Fewer than two sizes in the fit, or a mean or fluctuation that is zero there.
    """
    mass = np.asarray(mass, dtype=float)
    if mass.ndim == 2:
        mass = mass[None]
    if mass.ndim != 3 or mass.shape[0] < 1:
        raise ValueError(f"mass must be (S, n_x, n_y), got {mass.shape}")
    if not np.all(np.isfinite(mass)):
        raise ValueError("the mass per cell must be finite")
    n_snap, nx, ny = mass.shape
    hx, hy = lengths[0] / nx, lengths[1] / ny
    short_is_x = nx <= ny
    if windows is None:
        windows = _default_windows((nx, ny))
    windows = np.unique(np.asarray(windows, dtype=int))
    k_short = windows
    k_long = np.maximum(1, np.round(windows * ((hx / hy) if short_is_x else (hy / hx))))
    k_long = k_long.astype(int)
    kx, ky = (k_short, k_long) if short_is_x else (k_long, k_short)
    if np.any(kx < 1) or np.any(kx > nx) or np.any(ky > ny):
        raise ValueError(f"box sizes {windows.tolist()} (cells) do not fit the {nx} x {ny} grid")
    # per snapshot and size: sum of N and of N^2 over the n_x n_y origins
    s1 = np.empty((n_snap, windows.size))
    s2 = np.empty((n_snap, windows.size))
    for j, (a, b) in enumerate(zip(kx, ky)):  # a loop over box sizes, not over points
        sums = box_sums(mass, int(a), int(b)).reshape(n_snap, -1)
        s1[:, j] = sums.sum(axis=1)
        s2[:, j] = np.einsum("ij,ij->i", sums, sums)
    origins = nx * ny

    def moments(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        m1 = s1[rows].sum(axis=0) / (rows.size * origins)
        m2 = s2[rows].sum(axis=0) / (rows.size * origins)
        return m1, np.sqrt(np.maximum(m2 - m1**2, 0.0))

    mean, std = moments(np.arange(n_snap))
    side = np.sqrt(kx * hx * ky * hy)
    fraction = kx * ky / origins
    if fit is None:
        fitted = (mean >= min_mean) & (fraction <= max_fraction + 1e-12)
    else:
        fitted = (side >= fit[0] * (1 - 1e-9)) & (side <= fit[1] * (1 + 1e-9))
    if fitted.sum() < 2:
        raise ValueError(f"fewer than two box sizes in the fit (sides {side.round(3).tolist()}, "
                         f"means {mean.round(2).tolist()}): use a larger system, more "
                         "particles, or another fit range")
    if np.any(mean[fitted] <= 0) or np.any(std[fitted] <= 0):
        raise ValueError("a fitted box size has zero mean or zero fluctuations")
    lx, ly = np.log(mean[fitted]), np.log(std[fitted])
    zeta, intercept, fit_err = _slope(lx, ly)

    def zeta_of(rows: np.ndarray) -> float:
        r""":math:`\zeta` of the snapshots ``rows`` over the fitted sizes."""
        m1, sd = moments(rows)
        with np.errstate(divide="ignore"):
            return _slope(np.log(m1[fitted]), np.log(sd[fitted]))[0]

    if n_snap >= 2 and bootstrap > 0:
        rng = np.random.default_rng(seed)
        draws = np.array([zeta_of(rng.integers(0, n_snap, n_snap)) for _ in range(bootstrap)])
        draws = draws[np.isfinite(draws)]
        error, method = float(np.std(draws, ddof=1)), "bootstrap over snapshots"
    else:
        error, method = fit_err, "fit standard error"
    block_error = math.nan
    if n_snap >= 2 * BLOCKS:
        edges = np.linspace(0, n_snap, BLOCKS + 1).round().astype(int)
        zetas = [zeta_of(np.arange(edges[b], edges[b + 1])) for b in range(BLOCKS)]
        if np.all(np.isfinite(zetas)):
            block_error = float(np.std(zetas, ddof=1) / math.sqrt(BLOCKS))
    return FluctuationScaling(side=side, mean=mean, std=std, fitted=fitted, zeta=zeta,
                              intercept=intercept, zeta_error=error, zeta_fit_error=fit_err,
                              error_method=method, snapshots=n_snap, fraction=fraction,
                              zeta_block_error=block_error)


def _lengths(box: Any) -> tuple[float, float]:
    if isinstance(box, Box):
        return box.lx, box.ly
    lengths = tuple(float(x) for x in box)
    if len(lengths) != 2 or not all(math.isfinite(x) and x > 0 for x in lengths):
        raise ValueError(f"the domain must be a Box or two positive lengths, got {box!r}")
    return lengths  # type: ignore[return-value]


def plan_sizes(box: Any, n: int, *, cells: int = DEFAULT_CELLS, min_mean: float = 10.0,
               max_fraction: float = 1.0 / 16.0) -> tuple[np.ndarray, np.ndarray]:
    r"""``(side, fitted)`` of the default analysis of ``n`` particles in ``box``, before any run.

    For particles :math:`\langle N\rangle = Np` is known in advance, so the sizes that the
    default fit of :func:`particle_fluctuations` will use are known too; a caller can refuse
    a run that would have fewer than two.
    """
    lengths = _lengths(box)
    nx, ny = _grid_shape(lengths, cells)
    hx, hy = lengths[0] / nx, lengths[1] / ny
    k = _default_windows((nx, ny))
    other = np.maximum(1, np.round(k * ((hx / hy) if nx <= ny else (hy / hx)))).astype(int)
    kx, ky = (k, other) if nx <= ny else (other, k)
    p = kx * ky / (nx * ny)
    return np.sqrt(kx * hx * ky * hy), (n * p >= min_mean) & (p <= max_fraction + 1e-12)


def particle_fluctuations(frames: np.ndarray, box: Any, *, cells: int = DEFAULT_CELLS,
                          **kwargs: Any) -> FluctuationScaling:
    r"""Number fluctuations of particle snapshots ``(S, N, 2)`` in a periodic ``box``.

    ``box`` is a :class:`~dynsys.collective.Box` or ``(L_x, L_y)``; ``cells`` fine cells
    along its shorter side; other arguments as :func:`fluctuation_scaling`.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> res = particle_fluctuations(rng.random((8, 20000, 2)) * 100.0, (100.0, 100.0))
    >>> abs(res.zeta - 0.5) < 0.03
    True
    """
    lengths = _lengths(box)
    shape = _grid_shape(lengths, cells)
    return fluctuation_scaling(count_grid(frames, lengths, shape), lengths, **kwargs)


def field_fluctuations(rho: np.ndarray, lengths: Any, *, min_mean: float | None = None,
                       **kwargs: Any) -> FluctuationScaling:
    r"""Fluctuations of the mass :math:`N = \int_{\rm box}\rho\,d\mathbf r` of density fields.

    Parameters
    ----------
    rho
        Density ``(S, n_x, n_y)`` (or one field ``(n_x, n_y)``) on a periodic grid, e.g.
        ``ContinuumRun.rho`` of :func:`dynsys.continuum.simulate`.
    lengths
        Domain sides :math:`(L_x, L_y)`.
    min_mean
        Default fit start: :math:`\langle N\rangle \ge` ``min_mean``; default the mean mass
        of a 4 x 4-cell box (a continuum field has no particle scale).
    **kwargs
        As :func:`fluctuation_scaling`; the boxes are multiples of the field's grid cell.
    """
    rho = np.asarray(rho, dtype=float)
    if rho.ndim == 2:
        rho = rho[None]
    lengths = _lengths(lengths)
    if rho.ndim != 3:
        raise ValueError(f"rho must be (S, n_x, n_y), got {rho.shape}")
    cell = lengths[0] * lengths[1] / (rho.shape[1] * rho.shape[2])
    mass = rho * cell
    if min_mean is None:
        min_mean = 16 * float(mass.mean()) * (1 - 1e-9)
    return fluctuation_scaling(mass, lengths, min_mean=min_mean, **kwargs)


def result_fluctuations(ds: Any, *, t_min: float | None = None, **kwargs: Any
                        ) -> FluctuationScaling:
    r"""Number fluctuations of the frames of a collective result with ``frame_time >= t_min``.

    ``ds`` is a :class:`~dynsys.collective.CollectiveResult` (or its Dataset) of
    :func:`~dynsys.collective.simulate` with snapshots ``r`` and a constant box; ``t_min``
    defaults to half the last frame time (the second half of the run: the initial
    transient is left out).  Other arguments as :func:`particle_fluctuations`.
    """
    times = np.asarray(ds["frame_time"].values, dtype=float)
    if t_min is None:
        t_min = 0.5 * float(times[-1])
    keep = times >= t_min - 1e-9 * max(abs(t_min), 1.0)
    if not np.any(keep):
        raise ValueError(f"no frames at t >= {t_min:g} (last frame at {times[-1]:g})")
    lx = np.asarray(ds["box_lx"].values)[keep]
    ly = np.asarray(ds["box_ly"].values)[keep]
    if np.ptp(lx) > 0 or np.ptp(ly) > 0:
        raise ValueError("the box changes between the frames: number fluctuations need one box")
    frames = np.asarray(ds["r"].values)[keep]
    return particle_fluctuations(frames, (float(lx[0]), float(ly[0])), **kwargs)
