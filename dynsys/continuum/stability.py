r"""Linear stability of travelling bands of the 1D Toner–Tu equations (comoving frame).

In the frame :math:`\xi = x - ct` of a band :math:`(R(\xi), V(\xi))` the 1D equations of
:mod:`dynsys.continuum.toner_tu` read

.. math::

    \partial_t\rho &= c\,\rho_\xi - (\rho v)_\xi,\\
    \partial_t v &= c\,v_\xi - \lambda v v_\xi + \alpha(\rho)v - \beta v^3 - P(\rho)_\xi
      + D v_{\xi\xi} + D_2 v^2 v_{\xi\xi},

and the band is a steady state.  Small perturbations :math:`(\delta\rho, \delta v)\,e^{st}`
obey :math:`s\,u = J u` with the Jacobian

.. math::

    J = \begin{pmatrix}
      c\partial - \partial V & -\partial R\\
      \alpha'(R)V - \partial P'(R) &
      c\partial - \lambda(V\partial + V_\xi) + \alpha(R) - 3\beta V^2 + D\partial^2
      + D_2(V^2\partial^2 + 2VV_{\xi\xi})
    \end{pmatrix},

(:math:`\partial` the differentiation matrix, a function the diagonal matrix of its values
on the grid), discretised on the periodic comoving grid by Fourier spectral differentiation
(dense, :func:`scipy.linalg.eig`) or fourth-order centred finite differences (sparse,
:func:`scipy.sparse.linalg.eigs` in shift-invert mode about a point to the right of the
spectrum's interesting part).  A grid of ``copies`` band spacings admits the perturbations
that break the train's periodicity (coarsening of a train of several bands).

Two eigenvalues are zero for every band: translation, :math:`J\,\partial_\xi(R, V) = 0`
(the eigenvector is the profile's derivative, an independent check of the Jacobian and of
the profile), and the conservation of mass (the row :math:`(1, \dots, 1, 0, \dots, 0)` is a
left null vector of :math:`J`: :math:`\int\delta\rho` is constant); the band is linearly
stable if all other eigenvalues have negative real parts.  The density equation has no
diffusion: its short waves are damped only through the pressure, at a rate
:math:`\approx R P'(R)/D`, and the grid's shortest waves, on which a centred derivative
vanishes, are nearly neutral modes of the discretisation; they are recognised by their
eigenvectors (:attr:`BandStability.resolved`) and left out of the growth rate.

References
----------
.. [1] A. P. Solon, J.-B. Caussin, D. Bartolo, H. Chaté and J. Tailleur, Phys. Rev. E 92,
   062111 (2015) (stability of band solutions of hydrodynamic flocking equations).
.. [2] L. N. Trefethen, *Spectral Methods in MATLAB*, SIAM (2000), ch. 3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sps
import sympy as sp

from dynsys.continuum.toner_tu import RHO, TonerTu

__all__ = ["MAX_DENSE_POINTS", "MAX_SPARSE_POINTS", "BandStability", "band_stability",
           "comoving_jacobian", "comoving_rhs"]

#: Largest grid of the dense (spectral) eigenproblem, 2n x 2n.
MAX_DENSE_POINTS = 2048
#: Largest grid of the sparse (finite-difference) eigenproblem.
MAX_SPARSE_POINTS = 1 << 20


def _spectral_matrices(n: int, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Fourier differentiation matrices :math:`\\partial`, :math:`\\partial^2` on n points."""
    k = 2 * np.pi / length * np.fft.fftfreq(n, 1.0 / n)
    k1 = k.copy()
    if n % 2 == 0:
        k1[n // 2] = 0.0  # the Nyquist mode has no odd derivative
    eye = np.eye(n)
    d1 = np.real(np.fft.ifft(1j * k1[:, None] * np.fft.fft(eye, axis=0), axis=0))
    d2 = np.real(np.fft.ifft(-(k**2)[:, None] * np.fft.fft(eye, axis=0), axis=0))
    return d1, d2


def _fd_matrices(n: int, length: float) -> tuple[Any, Any]:
    """Fourth-order centred periodic differences :math:`\\partial`, :math:`\\partial^2` (CSR)."""
    h = length / n
    offsets = np.array([-2, -1, 1, 2])
    c1 = np.array([1 / 12, -2 / 3, 2 / 3, -1 / 12]) / h
    c2 = np.array([-1 / 12, 4 / 3, 4 / 3, -1 / 12]) / h**2
    rows = np.repeat(np.arange(n), 4)
    cols = (rows + np.tile(offsets, n)) % n
    d1 = sps.csr_matrix((np.tile(c1, n), (rows, cols)), shape=(n, n))
    d2 = sps.csr_matrix((np.tile(c2, n), (rows, cols)), shape=(n, n)) \
        + sps.identity(n, format="csr") * (-5 / 2 / h**2)
    return d1, d2


def _coefficients(model: TonerTu) -> tuple[Any, Any]:
    """:math:`P'(\\rho)` and :math:`P(\\rho)` as numpy functions."""
    dp = sp.lambdify(RHO, sp.diff(model.P_expr, RHO) + 0 * RHO, "numpy")
    return dp, model.P_of


def comoving_rhs(model: TonerTu, rho: np.ndarray, v: np.ndarray, c: float, length: float,
                 method: str = "spectral") -> tuple[np.ndarray, np.ndarray]:
    r"""The comoving right-hand sides :math:`(\partial_t\rho, \partial_t v)` (module text) on
    the grid: zero, to the discretisation error, for a band of speed ``c``."""
    d1, d2 = _matrices(np.size(rho), length, method)
    rho, v = np.asarray(rho, float), np.asarray(v, float)
    f_rho = c * (d1 @ rho) - d1 @ (rho * v)
    f_v = (c * (d1 @ v) - model.lam * v * (d1 @ v) + model.alpha_of(rho) * v
           - model.beta * v**3 - d1 @ model.P_of(rho) + (model.D + model.D_2 * v**2) * (d2 @ v))
    return np.asarray(f_rho), np.asarray(f_v)


def _matrices(n: int, length: float, method: str) -> tuple[Any, Any]:
    if method == "spectral":
        if n > MAX_DENSE_POINTS:
            raise ValueError(f"{n} points exceed the dense limit {MAX_DENSE_POINTS} "
                             "(dynsys.continuum.stability.MAX_DENSE_POINTS): use method='fd'")
        return _spectral_matrices(n, length)
    if method == "fd":
        if n > MAX_SPARSE_POINTS:
            raise ValueError(f"{n} points exceed the limit {MAX_SPARSE_POINTS} "
                             "(dynsys.continuum.stability.MAX_SPARSE_POINTS)")
        return _fd_matrices(n, length)
    raise ValueError(f"method must be 'spectral' or 'fd', got {method!r}")


def comoving_jacobian(model: TonerTu, rho: np.ndarray, v: np.ndarray, c: float,
                      length: float, method: str = "spectral") -> Any:
    r"""The Jacobian :math:`J` (module text) about ``(rho, v)`` on ``n`` periodic points.

    Returns a dense ``(2n, 2n)`` array (``"spectral"``) or a CSR matrix (``"fd"``), the
    unknowns ordered :math:`(\delta\rho_0..\delta\rho_{n-1}, \delta v_0..\delta v_{n-1})`.
    """
    rho, v = np.asarray(rho, float), np.asarray(v, float)
    n = rho.size
    if rho.shape != (n,) or v.shape != (n,) or n < 8:
        raise ValueError("rho and v must be two 1D profiles of the same size >= 8")
    d1, d2 = _matrices(n, length, method)
    dp, _ = _coefficients(model)
    vx, vxx = d1 @ v, d2 @ v
    dense = method == "spectral"

    def diag(a: np.ndarray) -> Any:
        return np.diag(a) if dense else sps.diags(a)

    j_rr = c * d1 - d1 @ diag(v)
    j_rv = -(d1 @ diag(rho))
    j_vr = diag(model.dalpha_of(rho) * v) - d1 @ diag(dp(rho) + 0 * rho)
    j_vv = (c * d1 - model.lam * (diag(v) @ d1 + diag(vx))
            + diag(model.alpha_of(rho) - 3 * model.beta * v**2)
            + model.D * d2 + model.D_2 * (diag(v**2) @ d2 + diag(2 * v * vxx)))
    if dense:
        return np.block([[j_rr, j_rv], [j_vr, j_vv]])
    return sps.bmat([[j_rr, j_rv], [j_vr, j_vv]], format="csc")


def _resample(profile: np.ndarray, points: int) -> np.ndarray:
    r"""Fourier interpolation of a periodic profile onto ``points`` equally spaced points.

    Upsampling splits the old Nyquist mode between :math:`\pm k`; downsampling drops the
    modes the coarse grid cannot hold and keeps the real part of its Nyquist mode.
    """
    n = profile.size
    spec = np.fft.rfft(profile)
    out = np.zeros(points // 2 + 1, complex)
    keep = min(spec.size, out.size)
    out[:keep] = spec[:keep]
    if points > n and n % 2 == 0:
        out[n // 2] /= 2
    elif points < n and points % 2 == 0:
        out[-1] = out[-1].real
    return np.fft.irfft(out, points) * points / n


@dataclass
class BandStability:
    r"""The rightmost spectrum of a band's comoving Jacobian.

    Attributes
    ----------
    eigenvalues
        The eigenvalues computed, by decreasing real part.
    growth_rate
        The largest real part among the resolved eigenvalues other than the two neutral
        ones (translation and mass; those within ``neutral_tol`` of zero): negative for a
        linearly stable band.
    resolved
        For each eigenvalue, whether its eigenvector is resolved by the grid: at most half
        of its energy in the modes above 2/3 of the Nyquist wavenumber.  The others are
        modes of the discretisation: the density equation has no diffusion, and a
        centred derivative (spectral at the Nyquist mode, finite differences near it)
        vanishes on the grid's shortest waves, which leaves them nearly neutral.
    translation_residual
        :math:`\|J\,\partial_\xi u\|/\|\partial_\xi u\|` (zero up to the discretisation).
    steady_residual
        :math:`\max|F(R, V)|` of the comoving right-hand side on the grid.
    translation_overlap
        :math:`|\langle e, \partial_\xi u\rangle|/(\|e\|\|\partial_\xi u\|)` of the eigenvector
        :math:`e` of the eigenvalue nearest zero (1: it is the translation mode); for the
        double zero eigenvalue the overlap with the two-dimensional null space is used.
    points, copies, method
        Grid points, band spacings in the domain, discretisation.
    """

    eigenvalues: np.ndarray
    resolved: np.ndarray
    growth_rate: float
    translation_residual: float
    steady_residual: float
    translation_overlap: float
    points: int
    copies: int
    method: str


def band_stability(model: TonerTu, band: Any, *, copies: int = 1, method: str = "spectral",
                   points: int | None = None, k: int = 12, sigma: float = 0.05,
                   neutral_tol: float = 1e-6) -> BandStability:
    r"""Linear stability of a band train (a :class:`~dynsys.continuum.Band`) in the 1D PDE.

    Parameters
    ----------
    model
        The 1D equations.
    band
        The band: its profile ``band.rho``, ``band.v`` over one spacing ``band.period`` and
        speed ``band.c`` (computed by :func:`~dynsys.continuum.find_band` with ``samples``
        points, or a simulated band with the same attributes).
    copies
        Band spacings in the domain (``copies`` > 1 admits perturbations that differ from
        band to band).
    method
        ``"spectral"`` (dense, all eigenvalues) or ``"fd"`` (sparse, the ``k`` eigenvalues
        nearest ``sigma`` by shift-invert ARPACK).
    points
        Grid points per spacing; the profile is Fourier-interpolated to them (default the
        band's samples).
    k, sigma
        Eigenvalues and shift of the sparse solver.
    neutral_tol
        Eigenvalues with :math:`|s|` below this are the neutral ones.
    """
    from scipy.sparse.linalg import eigs

    if isinstance(copies, bool) or not isinstance(copies, int) or copies < 1:
        raise ValueError(f"copies must be an integer >= 1, got {copies!r}")
    rho, v = np.asarray(band.rho, float), np.asarray(band.v, float)
    if points is not None and points != rho.size:
        rho, v = _resample(rho, points), _resample(v, points)
    rho, v = np.tile(rho, copies), np.tile(v, copies)
    length = float(band.period) * copies
    n = rho.size
    jac = comoving_jacobian(model, rho, v, float(band.c), length, method)
    d1, _ = _spectral_matrices(n, length) if n <= MAX_DENSE_POINTS else _fd_matrices(n, length)
    du = np.concatenate([d1 @ rho, d1 @ v])
    f_rho, f_v = comoving_rhs(model, rho, v, float(band.c), length, method)
    if method == "spectral":
        ev, vecs = sla.eig(jac)
    else:
        ev, vecs = eigs(jac, k=min(k, 2 * n - 2), sigma=sigma, which="LM")
    order = np.argsort(-ev.real)
    ev, vecs = ev[order], vecs[:, order]
    spec = np.abs(np.fft.fft(vecs.reshape(2, n, -1), axis=1)) ** 2
    m = np.abs(np.fft.fftfreq(n, 1.0 / n))
    high = spec[:, m > n / 3].sum(axis=(0, 1)) / spec.sum(axis=(0, 1))
    resolved = high <= 0.5
    neutral = np.abs(ev) < neutral_tol
    rest = ev[~neutral & resolved]
    growth = float(rest.real.max()) if rest.size else -math.inf
    near = np.argsort(np.where(resolved, np.abs(ev), np.inf))[:2]
    basis, _ = np.linalg.qr(vecs[:, near])
    overlap = float(np.linalg.norm(basis.conj().T @ du) / np.linalg.norm(du))
    return BandStability(eigenvalues=ev, resolved=resolved, growth_rate=growth,
                         translation_residual=float(np.linalg.norm(jac @ du)
                                                    / np.linalg.norm(du)),
                         steady_residual=float(max(np.abs(f_rho).max(), np.abs(f_v).max())),
                         translation_overlap=overlap, points=n, copies=copies, method=method)
