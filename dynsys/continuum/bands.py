r"""Measurements of travelling bands: speed, flux, front and rear widths, profile distance.

The same functions measure a band of a simulation (:func:`dynsys.continuum.simulate`) and a
band of the travelling-wave ODE (:func:`dynsys.continuum.find_band`), so the two are compared
number by number.

* :func:`band_speed` — the speed from the phase of the density's Fourier mode :math:`n`
  (:math:`n` bands in the box): :math:`\hat\rho_n(t) \propto e^{-ik_nct}`, so
  :math:`c = -\dot\varphi_n / k_n`, with :math:`k_n = 2\pi n/L`.
* :func:`flux_fit` — :math:`(c, q)` of a single snapshot by least squares of
  :math:`\rho(c - v) = q`, the first integral of the continuity equation of a rigidly moving
  profile (:mod:`dynsys.continuum.traveling_wave`); the residual measures how far the profile
  is from a travelling wave.
* :func:`band_widths` — the 10 %–90 % widths of the density's rise at the front (the side the
  band moves towards) and its fall at the rear, on the profile refined by Fourier
  interpolation; a steep front and a long rear (the paper's description of the particle
  bands, after Bertin et al.) is ``front < rear``.
* :func:`profile_distance` — the maximum difference of two periodic profiles after the
  optimal continuous shift (Fourier shift theorem).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["band_speed", "band_widths", "flux_fit", "fourier_shift", "profile_distance"]

#: Refinement of :func:`band_widths`: the profile is interpolated to this many points.
WIDTH_POINTS = 1 << 16


def band_speed(t: np.ndarray, rho: np.ndarray, length: float, n_bands: int = 1) -> float:
    r"""Speed of a density pattern along :math:`x` (module text).

    Parameters
    ----------
    t
        Times ``(m,)``, spaced so that the pattern moves less than half a band spacing
        between two of them (the phase is unwrapped).
    rho
        Density ``(m, n)`` (1D) or ``(m, n_x, n_y)`` (averaged over :math:`y`).
    length
        Box length :math:`L` along :math:`x`.
    n_bands
        Number of bands (the Fourier mode followed).
    """
    rho = np.asarray(rho, dtype=float)
    if rho.ndim == 3:
        rho = rho.mean(axis=2)
    t = np.asarray(t, dtype=float)
    if rho.ndim != 2 or t.shape != (rho.shape[0],) or t.size < 2:
        raise ValueError("band_speed needs times (m,) and densities (m, n) with m >= 2")
    phase = np.unwrap(np.angle(np.fft.rfft(rho, axis=1)[:, n_bands]))
    slope = np.polyfit(t, phase, 1)[0]
    return float(-slope * length / (2 * math.pi * n_bands))


def flux_fit(rho: np.ndarray, v: np.ndarray) -> tuple[float, float, float]:
    r"""``(c, q, residual)``: least squares of :math:`\rho(c - v) = q` over a 1D snapshot.

    ``residual`` is the standard deviation of :math:`\rho(c - v) - q` relative to :math:`q`.
    """
    rho, v = np.ravel(rho).astype(float), np.ravel(v).astype(float)
    a = np.stack([rho, -np.ones_like(rho)], axis=1)
    (c, q), *_ = np.linalg.lstsq(a, rho * v, rcond=None)
    return float(c), float(q), float(np.std(rho * (c - v) - q) / abs(q))


def fourier_shift(profile: np.ndarray, shift: float, length: float) -> np.ndarray:
    r""":math:`f(x - s)` of a periodic profile sampled on :math:`x_j = jL/n` (exact for
    band-limited :math:`f`)."""
    n = np.size(profile)
    k = 2 * np.pi / length * np.fft.rfftfreq(n, 1.0 / n)
    spec = np.fft.rfft(profile) * np.exp(-1j * k * shift)
    if n % 2 == 0:
        spec[-1] = spec[-1].real * np.cos(k[-1] * shift)  # the Nyquist mode stays real
    return np.fft.irfft(spec, n)


def _refine(profile: np.ndarray, points: int) -> np.ndarray:
    n = np.size(profile)
    spec = np.fft.rfft(profile)
    if n % 2 == 0:
        spec[-1] /= 2  # split the Nyquist mode between +-k before padding
    out = np.zeros(points // 2 + 1, complex)
    out[: spec.size] = spec
    return np.fft.irfft(out, points) * points / n


def band_widths(rho: np.ndarray, length: float, direction: float = 1.0,
                levels: tuple[float, float] = (0.1, 0.9)) -> tuple[float, float]:
    r"""``(front, rear)``: 10 %–90 % widths of one band of a periodic 1D profile.

    Parameters
    ----------
    rho
        The density over one band spacing (one band in the profile), ``(n,)``.
    length
        Length of the profile.
    direction
        Sign of the band's velocity: the front is on that side of the maximum.
    levels
        The two fractions of :math:`\rho_{\max} - \rho_{\min}` between which a width is
        measured.

    Notes
    -----
    From the maximum the profile is followed forwards (the front) and backwards (the rear)
    to the first crossings of :math:`\rho_{\min} + \ell(\rho_{\max} - \rho_{\min})` for both
    levels :math:`\ell`; each width is the distance between the two crossings, located by
    linear interpolation on the profile refined to :data:`WIDTH_POINTS` points.
    """
    fine = _refine(np.asarray(rho, dtype=float), WIDTH_POINTS)
    dx = length / fine.size
    i = int(np.argmax(fine))
    fine = np.roll(fine, -i)  # maximum at index 0
    lo_v, hi_v = fine.min(), fine.max()
    out = []
    for side in (1, -1) if direction >= 0 else (-1, 1):
        walk = fine if side == 1 else np.concatenate([fine[:1], fine[:0:-1]])
        where = []
        for level in sorted(levels, reverse=True):
            target = lo_v + level * (hi_v - lo_v)
            j = int(np.argmax(walk < target))
            frac = (walk[j - 1] - target) / (walk[j - 1] - walk[j])
            where.append((j - 1 + frac) * dx)
        out.append(where[1] - where[0])
    return float(out[0]), float(out[1])


def profile_distance(a: np.ndarray, b: np.ndarray, length: float) -> tuple[float, float]:
    r"""``(distance, shift)``: :math:`\min_s\max_x|a(x) - b(x - s)|` of periodic profiles.

    Both are sampled on the same grid of ``n`` points over ``length``; the shift is first
    taken from the maxima of the cross-correlation, then refined by a bounded scalar
    minimisation of the :math:`L^2` distance (smooth in :math:`s`).
    """
    from scipy.optimize import minimize_scalar

    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape or a.ndim != 1:
        raise ValueError("profile_distance needs two 1D profiles of the same size")
    n = a.size
    dx = length / n
    corr = np.fft.irfft(np.fft.rfft(a) * np.conj(np.fft.rfft(b)), n)
    s0 = int(np.argmax(corr)) * dx
    res = minimize_scalar(lambda s: float(np.sum((a - fourier_shift(b, s, length)) ** 2)),
                          bounds=(s0 - dx, s0 + dx), method="bounded",
                          options={"xatol": 1e-12 * length})
    shift = float(res.x)
    return float(np.max(np.abs(a - fourier_shift(b, shift, length)))), shift

