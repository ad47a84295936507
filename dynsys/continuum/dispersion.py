r"""The ordered homogeneous state of the Toner–Tu equations and its linear stability.

For :math:`\alpha(\rho_0) > 0` the equations of :mod:`dynsys.continuum.toner_tu` have the
ordered homogeneous solution :math:`\rho = \rho_0`, :math:`\mathbf v = v_0\hat{\mathbf x}`,
:math:`v_0 = \sqrt{\alpha(\rho_0)/\beta}`.  A perturbation
:math:`(\delta\rho, \delta\mathbf v)\,e^{i\mathbf k\cdot\mathbf r + \sigma t}` obeys
:math:`\sigma\,\delta u = M(\mathbf k)\,\delta u`; the matrix :math:`M` is derived here by
SymPy, by linearising the expressions of :meth:`TonerTu.pde` about the ordered state (no
hand-written linearisation), and the growth rates are its eigenvalues :math:`\sigma(\mathbf k)`.

In one dimension, with :math:`\lambda = \lambda_1 + \lambda_2 + 2\lambda_3`,
:math:`D = D_B + D_T`, :math:`\alpha_0 = \alpha(\rho_0)`, :math:`\alpha_0' = \alpha'(\rho_0)`,
:math:`P_0' = P'(\rho_0)`:

.. math::

    M(k) = \begin{pmatrix} -ikv_0 & -ik\rho_0\\
       \alpha_0' v_0 - ikP_0' & -2\alpha_0 - ik\lambda v_0 - (D + D_2v_0^2)k^2\end{pmatrix},

and the slow (hydrodynamic) branch expands as :math:`\sigma(k) = -ic_1k + \sigma_2k^2 +
O(k^3)` with the speed of density waves
:math:`c_1 = v_0\left(1 + \rho_0\alpha_0'/(2\alpha_0)\right)` and

.. math::

    \sigma_2 = \frac{\rho_0}{8\alpha_0^3}\Bigl[\rho_0\alpha_0'^2v_0^2
        + 2\alpha_0\alpha_0'(1 - \lambda)v_0^2 - 4\alpha_0^2P_0'\Bigr]

(:func:`long_wave_expansion` derives both).  With constant :math:`\alpha`
(:math:`\alpha_0' = 0`) :math:`\sigma_2 = -\rho_0P_0'/(2\alpha_0) < 0`: the ordered state is
stable [1]_.  With :math:`\alpha' > 0` the first term, of order :math:`\alpha_0^{-2}`, wins near
onset (:math:`\alpha_0 \to 0^+`): long waves grow, the *banding instability* [1]_ [2]_,
between the onset :math:`\alpha(\rho_0) = 0` and the density where :math:`\sigma_2 = 0`
(:func:`banding_threshold`).

References
----------
.. [1] E. Bertin, M. Droz and G. Grégoire, J. Phys. A 42, 445001 (2009).
.. [2] A. Gopinath, M. F. Hagan, M. C. Marchetti and A. Baskaran, Phys. Rev. E 85, 061903
   (2012); S. Mishra, A. Baskaran and M. C. Marchetti, Phys. Rev. E 81, 061916 (2010).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import sympy as sp

from dynsys.continuum.toner_tu import RHO, TonerTu, X, Y

__all__ = ["DispersionRelation", "banding_threshold", "dispersion_matrix",
           "eigenmode_fields", "long_wave_expansion"]

#: Wavevector and base-state symbols of the symbolic matrices.
KX, KY = sp.symbols("k_x k_y", real=True)
RHO0 = sp.Symbol("rho_0", positive=True)
_EPS = sp.Symbol("epsilon")


def dispersion_matrix(model: TonerTu, dim: int = 1) -> sp.Matrix:
    r"""The matrix :math:`M(\mathbf k)` of the linearised equations (module text), symbolic.

    Derived from :meth:`TonerTu.pde` by substituting :math:`\rho = \rho_0 + \epsilon\hat\rho
    e^{i\mathbf k\cdot\mathbf r}`, :math:`\mathbf v = v_0\hat{\mathbf x} + \epsilon\hat{\mathbf v}
    e^{i\mathbf k\cdot\mathbf r}` and taking :math:`\partial_\epsilon` at :math:`\epsilon = 0`.

    Returns
    -------
    sympy.Matrix
        ``(1 + dim) x (1 + dim)`` in the symbols ``k_x`` (:data:`KX`), ``k_y`` (2D) and
        ``rho_0`` (:data:`RHO0`), for the unknowns :math:`(\hat\rho, \hat v_x[, \hat v_y])`.
    """
    fields = model.field_functions(dim)
    rhs = model.pde(dim)
    xs = (X,) if dim == 1 else (X, Y)
    ks = (KX,) if dim == 1 else (KX, KY)
    phase = sp.exp(sp.I * sum(k * x for k, x in zip(ks, xs)))
    amps = sp.symbols(f"a0:{1 + dim}")
    v0 = sp.sqrt(model.alpha_expr.subs(RHO, RHO0) / model.beta)
    base = [RHO0, v0] + [0] * (dim - 1)
    subs = {f: b + _EPS * a * phase for f, b, a in zip(fields, base, amps)}
    rows = []
    for expr in rhs:
        lin = sp.diff(expr.subs(subs).doit(), _EPS).subs(_EPS, 0)
        lin = sp.expand(sp.simplify(lin / phase))
        rows.append([lin.coeff(a) for a in amps])
    return sp.Matrix(rows)


def long_wave_expansion(model: TonerTu) -> tuple[sp.Expr, sp.Expr]:
    r"""``(c1, sigma2)``: the slow 1D branch :math:`\sigma = -ic_1k + \sigma_2k^2 + O(k^3)`.

    SymPy expands the characteristic polynomial :math:`\det(\sigma - M(k)) = 0` of
    :func:`dispersion_matrix` in powers of :math:`k` with :math:`\sigma = s_1k + s_2k^2` and
    solves order by order; ``c1 = i s_1``, ``sigma2 = s_2``, both in ``rho_0``.
    """
    m = dispersion_matrix(model, 1)
    s1, s2 = sp.symbols("s1 s2")
    sig = s1 * KX + s2 * KX**2
    poly = sp.expand((sig * sp.eye(2) - m).det())
    coeffs = sp.Poly(poly, KX).all_coeffs()[::-1]
    sol1 = sp.solve(coeffs[1], s1)
    if len(sol1) != 1:
        raise ValueError("the long-wave expansion has no unique slow branch")
    first = sol1[0]
    second = sp.solve(coeffs[2].subs(s1, first), s2)[0]
    return sp.simplify(sp.I * first), sp.simplify(second)


def banding_threshold(model: TonerTu, bracket: tuple[float, float]) -> float:
    r"""The density in ``bracket`` where :math:`\sigma_2(\rho_0) = 0` (end of the banding region).

    Parameters
    ----------
    bracket
        ``(low, high)`` densities of the ordered phase with :math:`\sigma_2` of opposite signs.
    """
    from scipy.optimize import brentq

    s2 = sp.lambdify(RHO0, long_wave_expansion(model)[1], "math")
    lo, hi = (float(b) for b in bracket)
    if not s2(lo) * s2(hi) < 0:
        raise ValueError(f"sigma_2 has the same sign at {lo:g} and {hi:g}")
    return float(brentq(s2, lo, hi, xtol=1e-14))


@dataclass(frozen=True)
class DispersionRelation:
    r"""Growth rates :math:`\sigma(\mathbf k)` of the ordered state at density ``rho0``.

    Parameters
    ----------
    model
        The equations.
    rho0
        Density of the ordered state (needs :math:`\alpha(\rho_0) > 0`).
    dim
        1 or 2 (the state moves along :math:`x`).

    Examples
    --------
    >>> d = DispersionRelation(TonerTu(), 1.1)
    >>> bool(d.growth_rate(0.3) > 0)    # banding instability near onset
    True
    """

    model: TonerTu
    rho0: float
    dim: int = 1

    def __post_init__(self) -> None:
        object.__setattr__(self, "rho0", float(self.rho0))
        self.model.ordered_speed(self.rho0)  # raises if disordered

    @property
    def v0(self) -> float:
        return self.model.ordered_speed(self.rho0)

    @cached_property
    def matrix(self) -> sp.Matrix:
        """:func:`dispersion_matrix` at this density (symbolic in the wavevector)."""
        return dispersion_matrix(self.model, self.dim).subs(RHO0, self.rho0)

    @cached_property
    def _numeric(self) -> Callable[..., Any]:
        ks = (KX,) if self.dim == 1 else (KX, KY)
        return sp.lambdify(ks, self.matrix, "numpy")

    def M(self, k: Any) -> np.ndarray:
        """:math:`M(\\mathbf k)` as a complex array (``k`` a number in 1D, a pair in 2D)."""
        ks = np.atleast_1d(np.asarray(k, dtype=float))
        if ks.shape != (self.dim,):
            raise ValueError(f"k must have {self.dim} component(s), got {k!r}")
        return np.asarray(self._numeric(*ks), dtype=complex)

    def sigma(self, k: Any) -> np.ndarray:
        r"""Eigenvalues :math:`\sigma(\mathbf k)`, by decreasing real part."""
        ev = np.linalg.eigvals(self.M(k))
        return ev[np.argsort(-ev.real)]

    def growth_rate(self, k: Any) -> float:
        r""":math:`\max\Re\sigma(\mathbf k)`."""
        return float(self.sigma(k)[0].real)

    def eigenmode(self, k: Any) -> tuple[complex, np.ndarray]:
        r"""The leading eigenvalue and its eigenvector :math:`(\hat\rho, \hat v_x[, \hat v_y])`,
        normalised to :math:`|\hat\rho| = 1` (or unit norm if :math:`\hat\rho = 0`)."""
        ev, vec = np.linalg.eig(self.M(k))
        i = int(np.argmax(ev.real))
        w = vec[:, i]
        w = w / (w[0] if abs(w[0]) > 1e-12 * np.linalg.norm(w) else np.linalg.norm(w))
        return complex(ev[i]), w

    def most_unstable(self, k_max: float, n: int = 2001) -> tuple[float, float]:
        r"""``(k, growth)`` of the fastest-growing longitudinal wavenumber in ``(0, k_max]``."""
        ks = np.linspace(k_max / n, k_max, n)
        g = [self.growth_rate(k if self.dim == 1 else (k, 0.0)) for k in ks]
        i = int(np.argmax(g))
        return float(ks[i]), float(g[i])


def eigenmode_fields(relation: DispersionRelation, box: Any, mode: tuple[int, ...],
                     amplitude: float) -> tuple[np.ndarray, np.ndarray, complex]:
    r"""Initial fields: the ordered state plus its leading eigenmode on a box's mode.

    Parameters
    ----------
    relation
        The dispersion relation (its ``dim`` must be the box's).
    box
        A :class:`~dynsys.continuum.spectral.PeriodicBox`.
    mode
        Integer wavenumbers :math:`(m_x[, m_y])`: :math:`k_i = 2\pi m_i / L_i`.
    amplitude
        :math:`|\delta\rho|` of the perturbation.

    Returns
    -------
    rho, v, sigma
        The fields :math:`\rho_0 + \Re(a\,\hat\rho\,e^{i\mathbf k\cdot\mathbf r})`, ... and the
        predicted :math:`\sigma(\mathbf k)`.
    """
    if box.dim != relation.dim or len(mode) != box.dim:
        raise ValueError("the box, the relation and the mode must have the same dimension")
    k = tuple(2 * math.pi * m / ell for m, ell in zip(mode, box.length))
    sigma, w = relation.eigenmode(k if box.dim > 1 else k[0])
    phase = np.exp(1j * sum(ki * xi for ki, xi in zip(k, box.mesh())))
    rho = relation.rho0 + amplitude * np.real(w[0] * phase)
    v = np.stack([np.real(amplitude * w[1 + a] * phase) for a in range(box.dim)])
    v[0] += relation.v0
    return rho, v, sigma
