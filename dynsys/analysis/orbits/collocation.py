r"""Orthogonal collocation for periodic orbits of flows, with a sparse exact Jacobian.

A cycle of :math:`\dot y = f(y; p)` of period :math:`T` is written in the scaled time
:math:`\tau = t/T \in [0, 1]`, :math:`x'(\tau) = T f(x; p)`.  On a mesh
:math:`0 = \tau_0 < \dots < \tau_N = 1` (:math:`h_j = \tau_{j+1} - \tau_j`) the orbit is
approximated in each interval by a polynomial of degree :math:`m`, given by its values
:math:`X_{jm+i}` at the :math:`m + 1` equally spaced nodes
:math:`\tau_j + (i/m)\,h_j` (the node :math:`X_{(j+1)m}` is shared by two intervals, which makes
the approximation continuous).  With the Lagrange basis :math:`\ell_i(s)` of the nodes
:math:`s_i = i/m` and the Gauss–Legendre points :math:`z_c` of :math:`[0, 1]`
(:math:`c = 0, \dots, m-1`), the unknowns :math:`u = (X_0, \dots, X_{Nm}, T, p)`
(:math:`n(Nm + 1) + 2` numbers) satisfy the :math:`n(Nm + 1) + 1` equations

.. math::

    \sum_{i=0}^{m} \ell_i'(z_c)\,X_{jm+i} - h_j\,T\,f\Bigl(\sum_{i=0}^{m}\ell_i(z_c)\,
    X_{jm+i};\,p\Bigr) = 0 \quad (j < N,\ c < m),\qquad
    X_{Nm} - X_0 = 0,\qquad f_k(X_0; p) = 0,

collocation at the Gauss points (the derivative of the local polynomial equals the scaled
vector field), periodicity (angle states, ``State.period``, compared modulo their period)
and the phase condition of :mod:`dynsys.analysis.orbits.shooting`: :math:`X_0` is an extremum
of component :math:`k`.  Gauss points make the method superconvergent: the error at the mesh
points, and of :math:`T`, is :math:`O(h^{2m})` [1]_ [2]_.

The Jacobian is assembled exactly from the model's compiled kernels: its structural
non-zeros ``jsp`` (pattern ``jac_rows``, ``jac_cols``) and ``dfdp``.  The collocation block
of node :math:`i` at Gauss point :math:`c` is :math:`\ell_i'(z_c)\,I - h_j T \ell_i(z_c)\,
f_x(x(z_c))`, its :math:`T` column :math:`-h_j f(x(z_c))` and its :math:`p` column
:math:`-h_j T f_p(x(z_c))`.  The pattern (with its position in the CSC data array of every
computed value) is built once; each evaluation is one compiled call that writes the residual
and the CSC data, so the cost per evaluation is :math:`O(N m^2 (n + \mathrm{nnz}))` and no
:math:`n \times n` matrix is formed unless the model's Jacobian is dense.

Floquet multipliers come from the same linearisation by condensation of the interior
nodes: with :math:`T` and :math:`p` fixed, the :math:`mn` linearised collocation equations of
interval :math:`j`, :math:`A_0 \delta X_{jm} + [A_{\rm int} \mid A_m]
(\delta X_{jm+1}, \dots, \delta X_{(j+1)m}) = 0`, give
:math:`\delta X_{(j+1)m} = M_j\,\delta X_{jm}` with
:math:`M_j = -\bigl([A_{\rm int}\mid A_m]^{-1} A_0\bigr)_{\text{last } n \text{ rows}}`, the
discrete state-transition matrix of the interval; the multipliers are the eigenvalues of
:math:`M_{N-1}\cdots M_0`, computed without forming the product
(:func:`~dynsys.analysis.orbits.floquet.product_multipliers`), as AUTO does [2]_.

The mesh is adapted by equidistribution of de Boor's monitor [3]_: the local error of
interval :math:`j` is about :math:`h_j^{m+1} \lVert x^{(m+1)}\rVert`, with
:math:`x^{(m+1)}` estimated at the mesh points from the jumps of the (constant) :math:`m`-th
derivatives of neighbouring polynomials,
:math:`x^{(m+1)}(\tau_j) \approx 2\,(x_j^{(m)} - x_{j-1}^{(m)})/(h_{j-1} + h_j)`,
:math:`x_j^{(m)} = (m/h_j)^m \Delta^m X_{jm}` (periodically continued), and the new mesh
makes :math:`\int \lVert x^{(m+1)}\rVert^{1/(m+1)} d\tau` equal on every interval
(:meth:`Collocation.adapt`).

References
----------
.. [1] C. de Boor and B. Swartz, "Collocation at Gaussian points", *SIAM J. Numer. Anal.*
   10 (1973), 582-606.
.. [2] E. J. Doedel, H. B. Keller and J.-P. Kernévez, "Numerical analysis and control of
   bifurcation problems (II): bifurcation in infinite dimensions", *Int. J. Bifurcation and
   Chaos* 1 (1991), 745-772; E. J. Doedel et al., *AUTO-07P* (Concordia University, 2007),
   ch. 6 (orthogonal collocation, Floquet multipliers by condensation).
.. [3] C. de Boor, "Good approximation by splines with variable knots. II", in *Conference
   on the Numerical Solution of Differential Equations*, Lecture Notes in Mathematics 363
   (Springer, 1974), 12-20.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from functools import cached_property

import numba
import numpy as np
from numba import types
from scipy import sparse
from scipy.sparse.linalg import splu

from dynsys.analysis.orbits.shooting import last_few
from dynsys.core.compile import MAT_TYPE, RHS_TYPE
from dynsys.core.jit import A1, A2, A3, I1, JIT, Address, fast_entry, i8
from dynsys.core.model import Model
from dynsys.integration.steps import SUCCESS

__all__ = ["DEFAULT_DEGREE", "DEFAULT_INTERVALS", "MAX_DEGREE", "Collocation",
           "CollocationEvaluation", "collocation_matrices"]

#: Default number of mesh intervals :math:`N`.
DEFAULT_INTERVALS = 40
#: Default degree :math:`m` of the polynomial in each interval (AUTO's ``NCOL = 4``).
DEFAULT_DEGREE = 4
#: Largest degree (equally spaced nodes make the Lagrange basis ill-conditioned beyond).
MAX_DEGREE = 7
#: Largest number of dense numbers of the interval blocks formed at once by the condensation.
_BLOCK_CHUNK = 2_000_000


def collocation_matrices(degree: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""``(z, L, D)``: the Gauss–Legendre points :math:`z_c` of :math:`[0, 1]` and the values
    :math:`L_{ci} = \ell_i(z_c)`, :math:`D_{ci} = \ell_i'(z_c)` of the Lagrange basis of the
    nodes :math:`s_i = i/m` (module text)."""
    z, _ = np.polynomial.legendre.leggauss(degree)
    z = 0.5 * (z + 1.0)
    return z, _lagrange(degree, z), _lagrange_derivative(degree, z)


def _lagrange(m: int, s: np.ndarray) -> np.ndarray:
    r""":math:`\ell_i(s_k)`, ``(len(s), m + 1)``, for the nodes :math:`i/m`."""
    nodes = np.arange(m + 1) / m
    out = np.ones((s.size, m + 1))
    for i in range(m + 1):
        for k in range(m + 1):
            if k != i:
                out[:, i] *= (s - nodes[k]) / (nodes[i] - nodes[k])
    return out


def _lagrange_derivative(m: int, s: np.ndarray) -> np.ndarray:
    r""":math:`\ell_i'(s_k) = \sum_{l\ne i} \frac{1}{s_i - s_l}\prod_{k\ne i,l}
    \frac{s - s_k}{s_i - s_k}`, ``(len(s), m + 1)``."""
    nodes = np.arange(m + 1) / m
    out = np.zeros((s.size, m + 1))
    for i in range(m + 1):
        for l_ in range(m + 1):
            if l_ == i:
                continue
            term = np.full(s.size, 1.0 / (nodes[i] - nodes[l_]))
            for k in range(m + 1):
                if k != i and k != l_:
                    term *= (s - nodes[k]) / (nodes[i] - nodes[k])
            out[:, i] += term
    return out


# ----------------------------------------------------------------- compiled
_COLLOC_SIG = types.boolean(RHS_TYPE, RHS_TYPE, MAT_TYPE, A1, A1, i8, i8, A1, A1, A2, A2, I1,
                            I1, I1, A1, A1, A1, A1, A1, A1, A2)


@numba.njit(_COLLOC_SIG, **JIT)
def _collocate(rhs, jsp, dfdp, u, p, j, phase, periods, h, L, D, rows, cols, pos, res, vals,
               data, xb, fb, jb, db):  # pragma: no cover - compiled
    r""":math:`H(u)` into ``res`` and :math:`H_u` into ``vals`` (the order of the pattern of
    :meth:`Collocation._pattern`) and ``data`` (CSC, ``data[pos[k]] += vals[k]``).

    ``p`` receives the continued parameter ``u[-1]``; ``xb``, ``fb``, ``jb``, ``db`` are work
    arrays of the kernels' shapes (``jb`` the ``nnz`` structural non-zeros).  Returns whether
    the residual and the Jacobian are finite."""
    N = h.shape[0]
    m = L.shape[0]
    n = xb.shape[0]
    nnz = rows.shape[0]
    size = u.shape[0]
    T = u[size - 2]
    p[j] = u[size - 1]
    k = 0
    for iv in range(N):
        hj = h[iv]
        base = iv * m * n
        for c in range(m):
            for a in range(n):
                s = 0.0
                for i in range(m + 1):
                    s += L[c, i] * u[base + i * n + a]
                xb[a] = s
            rhs(0.0, xb, p, fb)
            jsp(0.0, xb, p, jb)
            dfdp(0.0, xb, p, db)
            r0 = base + c * n
            for a in range(n):
                s = 0.0
                for i in range(m + 1):
                    s += D[c, i] * u[base + i * n + a]
                res[r0 + a] = s - hj * T * fb[a]
            for i in range(m + 1):
                d = D[c, i]
                for _a in range(n):
                    vals[k] = d
                    k += 1
                w = -hj * T * L[c, i]
                for e in range(nnz):
                    vals[k] = w * jb[e]
                    k += 1
            for a in range(n):
                vals[k] = -hj * fb[a]
                k += 1
            for a in range(n):
                vals[k] = -hj * T * db[a, j]
                k += 1
    r = N * m * n
    for a in range(n):
        d = u[r + a] - u[a]
        per = periods[a]
        if per > 0.0:
            d = (d + per / 2) % per - per / 2
        res[r + a] = d
        vals[k] = 1.0
        vals[k + 1] = -1.0
        k += 2
    for a in range(n):
        xb[a] = u[a]
    rhs(0.0, xb, p, fb)
    jsp(0.0, xb, p, jb)
    dfdp(0.0, xb, p, db)
    res[r + n] = fb[phase]
    for e in range(nnz):
        if rows[e] == phase:
            vals[k] = jb[e]
            k += 1
    vals[k] = db[phase, j]
    k += 1
    data[:] = 0.0
    finite = True
    for q in range(k):
        v = vals[q]
        if not math.isfinite(v):
            finite = False
        data[pos[q]] += v
    for q in range(res.shape[0]):
        if not math.isfinite(res[q]):
            finite = False
    return finite


@numba.njit(types.void(A1, i8, i8, I1, I1, A3), **JIT)
def _interval_blocks(vals, first, per_interval, lrow, lcol, out):  # pragma: no cover
    """The dense node blocks ``(mn, (m+1)n)`` of the intervals ``first, first + 1, ...`` (one
    per ``out[b]``) from the values ``vals`` of the pattern (``lcol < 0``: a T or p entry)."""
    out[:, :, :] = 0.0
    for b in range(out.shape[0]):
        start = (first + b) * per_interval
        for q in range(per_interval):
            c = lcol[q]
            if c >= 0:
                out[b, lrow[q], c] += vals[start + q]


# ------------------------------------------------------------- evaluation
class CollocationEvaluation:
    """Residual, sparse Jacobian and interval transfer matrices of :class:`Collocation` at
    one ``u``; the transfer matrices (``blocks``) are computed on first access."""

    def __init__(self, owner: Collocation | None, residual: np.ndarray, jacobian: object,
                 vals: np.ndarray | None, status: int, message: str,
                 u: np.ndarray | None = None) -> None:
        self.residual = residual  #: ``(n(Nm + 1) + 1,)``; NaN when not finite
        self.jacobian = jacobian  #: :class:`scipy.sparse.csc_matrix`, ``(size - 1, size)``
        self.status = status  #: ``0`` success, ``< 0`` non-finite values
        self.message = message
        self._owner = owner
        self._vals = vals
        self._u = None if u is None else u.copy()

    @cached_property
    def amplitude(self) -> float:
        """Max - min of the first state over the cycle (:meth:`Collocation.amplitude`); NaN
        if the evaluation failed."""
        if self.status < 0 or self._owner is None or self._u is None:
            return math.nan
        return self._owner.amplitude(self._u)

    @cached_property
    def blocks(self) -> tuple[np.ndarray, ...]:
        """The interval transfer matrices :math:`M_0, \\dots, M_{N-1}` (module text); empty
        if the evaluation failed."""
        if self.status < 0 or self._owner is None or self._vals is None:
            return ()
        return tuple(self._owner._transfer(self._vals))


class Collocation:
    r"""The collocation residual :math:`H(u)`, its sparse exact Jacobian and the Floquet
    blocks of a cycle (module text).

    Parameters
    ----------
    model
        A flow.
    param
        The continued parameter (the last unknown).
    p
        The full parameter vector (the continued entry is replaced by ``u[-1]``).
    intervals
        Number of mesh intervals :math:`N` (ignored when ``mesh`` is given).
    degree
        Degree :math:`m` of the polynomial of each interval (1 to :data:`MAX_DEGREE`).
    phase
        Index :math:`k` of the state whose extremum is the phase condition.
    mesh
        The mesh :math:`0 = \tau_0 < \dots < \tau_N = 1`; default uniform.
    """

    def __init__(self, model: Model, param: str, p: np.ndarray,
                 intervals: int = DEFAULT_INTERVALS, degree: int = DEFAULT_DEGREE,
                 phase: int = 0, mesh: np.ndarray | None = None) -> None:
        if mesh is None:
            mesh = np.linspace(0.0, 1.0, int(intervals) + 1)
        mesh = np.array(mesh, dtype=float)
        if mesh.ndim != 1 or mesh.size < 2 or mesh[0] != 0.0 or mesh[-1] != 1.0 or \
                not np.all(np.diff(mesh) > 0):
            raise ValueError("the mesh must increase strictly from 0 to 1")
        if not 1 <= int(degree) <= MAX_DEGREE:
            raise ValueError(f"degree must be 1 ... {MAX_DEGREE}, got {degree!r}")
        self.model = model
        self.n = model.dim
        self.param = param
        self.j = model.param_names.index(param)
        self.p = np.array(p, dtype=float)
        self.phase = int(phase)
        self.mesh = mesh
        self.intervals = mesh.size - 1
        self.degree = int(degree)
        self.periods = np.array([s.period or 0.0 for s in model.states])
        self._cm = model.compiled
        self._h = np.ascontiguousarray(np.diff(mesh))
        _, self._L, self._D = collocation_matrices(self.degree)
        self._rows = np.ascontiguousarray(self._cm.jac_rows, dtype=np.int64)
        self._cols = np.ascontiguousarray(self._cm.jac_cols, dtype=np.int64)
        self._pattern()
        self._cache: OrderedDict[bytes, CollocationEvaluation] = OrderedDict()
        self.n_evaluations = 0
        self._collocate = fast_entry(_collocate)
        kernels = (self._cm.rhs, self._cm.jsp, self._cm.dfdp)
        try:
            self._kernels = tuple(Address(int(k.address)) for k in kernels)
        except AttributeError:  # pragma: no cover - kernels that are not numba cfuncs
            self._kernels = kernels
        self._pw = self.p.copy()
        n, nnz = self.n, self._rows.size
        self._work = (np.empty(n), np.empty(n), np.empty(nnz), np.empty((n, self.p.size)))

    # ---------------------------------------------------------------- layout
    @property
    def size(self) -> int:
        """Number of unknowns :math:`n(Nm + 1) + 2`."""
        return self.n * (self.intervals * self.degree + 1) + 2

    @property
    def nodes(self) -> np.ndarray:
        r"""The node times :math:`\tau_j + (i/m) h_j`, ``(Nm + 1,)``."""
        m = self.degree
        s = np.arange(m) / m
        inner = (self.mesh[:-1, None] + s[None, :] * self._h[:, None]).ravel()
        return np.append(inner, 1.0)

    def params_at(self, u: np.ndarray) -> np.ndarray:
        p = self.p.copy()
        p[self.j] = u[-1]
        return p

    def split(self, u: np.ndarray) -> tuple[np.ndarray, float, float]:
        """``(X (Nm + 1, n), T, p)`` from ``u``."""
        return u[:self.size - 2].reshape(-1, self.n), float(u[-2]), float(u[-1])

    def norm_scale(self) -> np.ndarray:
        r"""Scale :math:`s` of the unknowns for the arclength norm: with :math:`w = u/s`,
        :math:`\lVert w\rVert^2 = \sum_i \omega_i \lVert X_i\rVert^2 + T^2 + p^2`, the
        trapezoidal weights :math:`\omega_i` of the nodes (:math:`\sum_i\omega_i = 1`), so
        that :math:`\lVert w\rVert` approximates :math:`\bigl(\int_0^1\lVert x\rVert^2
        d\tau + T^2 + p^2\bigr)^{1/2}` whatever the mesh (the counterpart of the
        :math:`\sqrt m` of shooting)."""
        dt = np.diff(self.nodes)
        w = np.zeros(dt.size + 1)
        w[:-1] += dt / 2
        w[1:] += dt / 2
        scale = np.ones(self.size)
        scale[:self.size - 2] = np.repeat(1.0 / np.sqrt(w), self.n)
        return scale

    def _pattern(self) -> None:
        """The coordinates of every value written by the compiled evaluation (in its order),
        their positions in the CSC data array, and the local coordinates of the interval
        node blocks used by the condensation."""
        n, m, N = self.n, self.degree, self.intervals
        rows, cols = self._rows, self._cols
        size = self.size
        ar = np.arange(n)
        r_parts, c_parts = [], []
        lrow, lcol = [], []
        for c in range(m):
            for i in range(m + 1):
                lrow += [c * n + ar, c * n + rows]
                lcol += [i * n + ar, i * n + cols]
            lrow += [c * n + ar, c * n + ar]
            lcol += [np.full(n, -1), np.full(n, -1)]
        lrow_a = np.concatenate(lrow).astype(np.int64)
        lcol_a = np.concatenate(lcol).astype(np.int64)
        for iv in range(N):
            base = iv * m * n
            r_parts.append(base + lrow_a)
            c_parts.append(np.where(lcol_a >= 0, base + lcol_a, 0))
            # the T and p columns of this interval's rows, n of each per Gauss point
            c_parts[-1][lcol_a < 0] = np.tile(np.concatenate([np.full(n, size - 2),
                                                              np.full(n, size - 1)]), m)
        r = N * m * n
        ph = np.flatnonzero(rows == self.phase)
        r_parts += [np.repeat(r + ar, 2), np.full(ph.size + 1, r + n)]
        c_parts += [np.column_stack([N * m * n + ar, ar]).ravel(),
                    np.append(cols[ph], size - 1)]
        rr = np.concatenate(r_parts)
        cc = np.concatenate(c_parts)
        nrows = size - 1
        key = cc.astype(np.int64) * nrows + rr
        uniq, pos = np.unique(key, return_inverse=True)
        self._pos = np.ascontiguousarray(pos.reshape(-1), dtype=np.int64)
        self._indices = np.ascontiguousarray(uniq % nrows, dtype=np.int32)
        self._indptr = np.searchsorted(uniq // nrows, np.arange(size + 1)).astype(np.int32)
        self._n_values = rr.size
        self._per_interval = lrow_a.size
        self._lrow = lrow_a
        self._lcol = lcol_a
        # the bordered matrix [H_u; r]: one more entry (the last row) at the end of every column
        counts = np.diff(self._indptr)
        self._b_indptr = (self._indptr + np.arange(size + 1)).astype(np.int32)
        self._b_dpos = np.arange(uniq.size) + np.repeat(np.arange(size), counts)
        self._b_rpos = self._b_indptr[1:] - 1
        self._b_indices = np.empty(uniq.size + size, dtype=np.int32)
        self._b_indices[self._b_dpos] = self._indices
        self._b_indices[self._b_rpos] = nrows

    # ------------------------------------------------------------ evaluation
    def evaluate(self, u: np.ndarray) -> CollocationEvaluation:
        """Residual and Jacobian at ``u`` (cached for the last few ``u``)."""
        return last_few(self._cache, u, self._evaluate)

    def _evaluate(self, u: np.ndarray) -> CollocationEvaluation:
        size = self.size
        data = np.empty(self._indices.size)
        if not (u.shape == (size,) and np.all(np.isfinite(u)) and u[-2] > 0):
            data[:] = np.nan
            return CollocationEvaluation(None, np.full(size - 1, np.nan), self._matrix(data),
                                         None, -1, "non-finite unknowns or period <= 0")
        self.n_evaluations += 1
        res = np.empty(size - 1)
        vals = np.empty(self._n_values)
        finite = self._collocate(*self._kernels, u, self._pw, self.j, self.phase,
                                 self.periods, self._h, self._L, self._D, self._rows,
                                 self._cols, self._pos, res, vals, data, *self._work)
        if not finite:
            res[:] = np.nan
            return CollocationEvaluation(None, res, self._matrix(data), None, -1,
                                         "non-finite values")
        return CollocationEvaluation(self, res, self._matrix(data), vals, SUCCESS, "ok", u)

    def _matrix(self, data: np.ndarray) -> sparse.csc_matrix:
        return sparse.csc_matrix((data, self._indices, self._indptr),
                                 shape=(self.size - 1, self.size))

    def solve_bordered(self, jac: sparse.csc_matrix, row: np.ndarray, b: np.ndarray
                       ) -> np.ndarray | None:
        r""":math:`\begin{pmatrix} J \\ r^{\mathsf T}\end{pmatrix}^{-1} b` for a matrix
        ``jac`` with the pattern of :meth:`jacobian` (columns possibly rescaled), by a sparse
        LU of the bordered matrix assembled in its precomputed pattern; ``None`` if it is
        singular or the solution is not finite."""
        data = np.empty(self._b_indices.size)
        data[self._b_dpos] = jac.data
        data[self._b_rpos] = row
        a = sparse.csc_matrix((data, self._b_indices, self._b_indptr),
                              shape=(self.size, self.size))
        if not np.all(np.isfinite(data)):
            return None
        try:
            x = splu(a).solve(np.asarray(b, dtype=float))
        except RuntimeError:  # "Factor is exactly singular"
            return None
        return x if np.all(np.isfinite(x)) else None

    def residual(self, u: np.ndarray) -> np.ndarray:
        """:math:`H(u)` (NaN when not finite)."""
        return self.evaluate(u).residual

    def jacobian(self, u: np.ndarray) -> sparse.csc_matrix:
        """:math:`H_u`, ``(size - 1, size)``, sparse."""
        return self.evaluate(u).jacobian

    def _transfer(self, vals: np.ndarray) -> list[np.ndarray]:
        """The transfer matrices :math:`M_j` by condensation (module text)."""
        n, m, N = self.n, self.degree, self.intervals
        chunk = max(1, _BLOCK_CHUNK // (m * n * (m + 1) * n))
        out: list[np.ndarray] = []
        for first in range(0, N, chunk):
            count = min(chunk, N - first)
            a = np.empty((count, m * n, (m + 1) * n))
            _interval_blocks(vals, first, self._per_interval, self._lrow, self._lcol, a)
            x = np.linalg.solve(a[:, :, n:], -a[:, :, :n])
            out.extend(x[:, -n:, :])
        return out

    def multipliers(self, u: np.ndarray) -> np.ndarray:
        """Floquet multipliers at ``u``, by decreasing modulus."""
        from dynsys.analysis.orbits.floquet import product_multipliers

        blocks = self.evaluate(u).blocks
        if not blocks:
            return np.full(self.n, np.nan + 0j)
        return product_multipliers(list(blocks))

    # ------------------------------------------------------- interpolation
    def interpolate(self, v: np.ndarray, tau: np.ndarray) -> np.ndarray:
        r"""The piecewise polynomial of the node values of ``v`` (an unknown vector, or a
        tangent) at the times ``tau`` in :math:`[0, 1]`, ``(len(tau), n)``."""
        n, m = self.n, self.degree
        x = np.asarray(v[:self.size - 2]).reshape(-1, n)
        tau = np.clip(np.asarray(tau, dtype=float), 0.0, 1.0)
        iv = np.clip(np.searchsorted(self.mesh, tau, side="right") - 1, 0, self.intervals - 1)
        s = (tau - self.mesh[iv]) / self._h[iv]
        weights = _lagrange(m, s)
        idx = iv[:, None] * m + np.arange(m + 1)[None, :]
        return np.einsum("ki,kia->ka", weights, x[idx])

    def amplitude(self, u: np.ndarray, samples: int = 201, component: int = 0) -> float:
        r""":math:`\max_k x_c(\tau_k) - \min_k x_c(\tau_k)` over ``samples`` equally spaced
        :math:`\tau_k \in [0, 1]` of the collocation polynomial (the sampling of
        :attr:`~dynsys.analysis.orbits.shooting.Evaluation.amplitude`)."""
        y = self.interpolate(u, np.linspace(0.0, 1.0, samples))[:, component]
        return float(np.max(y) - np.min(y))

    def initial_unknowns(self, x0: np.ndarray, T: float, p: float) -> np.ndarray:
        """Unknowns from one point ``x0`` of a (near-)cycle of period ``T``: the nodes are the
        orbit integrated from ``x0`` (DOPRI5, rtol 1e-10) at the node times."""
        from dynsys.integration.drivers import integrate

        pv = self.p.copy()
        pv[self.j] = p
        tr = integrate(self.model, np.asarray(x0, dtype=float), (0.0, float(T)), pv,
                       t_eval=self.nodes * float(T), rtol=1e-10, atol=1e-12)
        if tr.status[0] < 0:
            raise ValueError(f"the initial orbit could not be integrated: {tr.message[0]}")
        u = np.empty(self.size)
        u[:-2] = tr.y[0].ravel()
        u[-2] = T
        u[-1] = p
        return u

    def with_mesh(self, mesh: np.ndarray) -> Collocation:
        """The same problem on another mesh."""
        return Collocation(self.model, self.param, self.p, degree=self.degree,
                           phase=self.phase, mesh=mesh)

    def resample(self, source: Collocation, v: np.ndarray) -> np.ndarray:
        """A vector of ``source`` (unknowns or tangent) on this mesh: the node values of the
        ``source`` polynomial at this mesh's nodes, ``T`` and ``p`` components kept."""
        out = np.empty(self.size)
        out[:-2] = source.interpolate(v, self.nodes).ravel()
        out[-2:] = v[-2:]
        return out

    def monitor(self, u: np.ndarray) -> np.ndarray:
        r"""De Boor's monitor per interval, :math:`\tfrac12(\lVert x^{(m+1)}(\tau_j)
        \rVert^{1/(m+1)} + \lVert x^{(m+1)}(\tau_{j+1})\rVert^{1/(m+1)})` (module text)."""
        n, m, N = self.n, self.degree, self.intervals
        x = np.asarray(u[:self.size - 2]).reshape(-1, n)
        idx = np.arange(N)[:, None] * m + np.arange(m + 1)[None, :]
        coef = np.array([(-1.0) ** (m - i) * math.comb(m, i) for i in range(m + 1)])
        dm = np.einsum("i,jia->ja", coef, x[idx]) * ((m / self._h) ** m)[:, None]
        hp = np.roll(self._h, 1)
        jump = 2.0 * (dm - np.roll(dm, 1, axis=0)) / (hp + self._h)[:, None]
        g = np.linalg.norm(jump, axis=1) ** (1.0 / (m + 1))
        return 0.5 * (g + np.roll(g, -1))

    def adapt(self, u: np.ndarray, intervals: int | None = None
              ) -> tuple[Collocation, np.ndarray]:
        r"""A mesh of ``intervals`` (default: as many) that equidistributes
        :meth:`monitor`: :math:`E(\tau) = \int_0^\tau \theta`, piecewise linear, and
        :math:`\tau'_i = E^{-1}(i E(1)/N')`; the new problem and ``u`` resampled onto it."""
        N = self.intervals if intervals is None else int(intervals)
        theta = self.monitor(u)
        theta = theta + 1e-6 * max(float(np.max(theta)), 1e-300)
        E = np.concatenate([[0.0], np.cumsum(theta * self._h)])
        mesh = np.interp(np.arange(N + 1) * E[-1] / N, E, self.mesh)
        mesh[0], mesh[-1] = 0.0, 1.0
        new = self.with_mesh(mesh)
        return new, new.resample(self, u)
