r"""Two counter-propagating bands of the 1D continuum made to meet: do they pass or merge?

The paper's Vicsek bands, one of them reversed, meet and form one compound band instead of
passing through each other (its Fig. "collision", :func:`dynsys.collective.band_collision`).
The continuum analogue: a band :math:`(\rho(x), v(x))` of a box of length :math:`L` and its
mirror image :math:`(\rho(-x), -v(-x))` side by side in a box of length :math:`2L`
(:func:`counter_propagating`), integrated by :func:`dynsys.continuum.simulate`.

The mirror :math:`x \to -x`, :math:`v \to -v` is a symmetry of the 1D Toner–Tu equations:
an exactly mirror-symmetric pair would stay symmetric, with zero mean velocity, the bands
re-forming after each meeting.  That state is unstable, and rounding errors alone break it
after a few meetings; :func:`collide` breaks it on purpose by a small seeded perturbation
(relative amplitude ``perturbation``, the mass restored exactly), so that the outcome does not
depend on rounding, and reports the number of bands and the mean velocity along the run: a
single band whose mean velocity is of the order of the ordered state's speed
:math:`\sqrt{\alpha(\bar\rho)/\beta}` is a merger.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.signal import find_peaks

from dynsys.continuum.dispersion import DispersionRelation
from dynsys.continuum.spectral import ContinuumRun, PeriodicBox, simulate
from dynsys.continuum.toner_tu import TonerTu

__all__ = ["Collision", "collide", "count_bands", "counter_propagating"]


def counter_propagating(rho: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A band ``(rho, v)`` of a 1D box and its mirror image beside it, in a box twice as long.

    Returns the density ``(2n,)`` and velocity ``(1, 2n)`` of the doubled box: the band moving
    one way, its mirror image (reversed profile and velocity) moving the other.
    """
    rho = np.asarray(rho, dtype=float)
    v = np.asarray(v, dtype=float).reshape(-1)
    if rho.ndim != 1 or v.shape != rho.shape or not (np.all(np.isfinite(rho))
                                                      and np.all(np.isfinite(v))):
        raise ValueError("rho and v must be finite 1D profiles of the same length")
    return np.concatenate([rho, rho[::-1]]), np.concatenate([v, -v[::-1]])[None, :]


def count_bands(rho: np.ndarray, height: float, min_separation: int = 4) -> int:
    """The number of density maxima above ``height`` (periodic profile), at least
    ``min_separation`` grid points apart."""
    rho = np.asarray(rho, dtype=float)
    n = rho.size
    wrapped = np.concatenate([rho, rho[:n // 2]])
    peaks, _ = find_peaks(wrapped, height=height, distance=max(1, int(min_separation)))
    return int(np.unique(peaks % n).size)


@dataclass(frozen=True)
class Collision:
    """The run of two counter-propagating bands.

    Attributes
    ----------
    run
        The :class:`~dynsys.continuum.spectral.ContinuumRun` in the doubled box.
    bands
        Number of bands in each snapshot (maxima above ``height``).
    mean_velocity
        :math:`\\langle v\\rangle` of each snapshot (zero for a mirror-symmetric state).
    merged
        Whether the run ends with one band and :math:`|\\langle v\\rangle|` more than half
        the ordered state's speed at the mean density.
    """

    run: ContinuumRun
    bands: np.ndarray
    mean_velocity: np.ndarray
    merged: bool


def collide(model: TonerTu, rho: np.ndarray, v: np.ndarray, length: float, t_end: float,
            dt: float, *, perturbation: float = 1e-3, seed: int = 0, snapshots: int = 101,
            height: float | None = None) -> Collision:
    """Integrate a band and its mirror image (:func:`counter_propagating`) until ``t_end``.

    Parameters
    ----------
    model
        The Toner–Tu parameters.
    rho, v
        One band in a 1D box of length ``length`` (e.g. the last snapshot of a run, or
        :attr:`~dynsys.continuum.traveling_wave.Band.rho` and ``v``).
    length
        The length of that box; the collision runs in ``2 * length``.
    t_end, dt, snapshots
        As for :func:`~dynsys.continuum.spectral.simulate`.
    perturbation
        Relative amplitude of the seeded noise that breaks the mirror symmetry (0 keeps it).
    seed
        Seed of that noise.
    height
        Density above which a maximum counts as a band (default: midway between the
        band's mean and its peak).

    Returns
    -------
    Collision
    """
    if not (isinstance(perturbation, int | float) and 0.0 <= perturbation < 0.1):
        raise ValueError(f"perturbation must be in [0, 0.1), got {perturbation!r}")
    r2, v2 = counter_propagating(rho, v)
    if perturbation:
        rng = np.random.default_rng(seed)
        mass = r2.sum()
        r2 = r2 * (1.0 + perturbation * rng.standard_normal(r2.size))
        r2 *= mass / r2.sum()
        v2 = v2 + perturbation * float(np.max(np.abs(v2))) * rng.standard_normal(v2.shape)
    box = PeriodicBox(r2.size, 2.0 * float(length))
    run = simulate(model, box, r2, v2, t_end, dt, snapshots=snapshots)
    level = height if height is not None else 0.5 * (float(np.mean(rho)) + float(np.max(rho)))
    bands = np.array([count_bands(r, level) for r in run.rho])
    mean_v = run.v[:, 0].mean(axis=1)
    ordered = DispersionRelation(model, float(np.mean(rho))).v0
    merged = bool(bands[-1] == 1 and abs(mean_v[-1]) > 0.5 * ordered)
    return Collision(run, bands, mean_v, merged)


