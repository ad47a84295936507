r"""Continuation of equilibria (flows) and fixed points (maps) in one parameter.

:func:`continue_equilibrium` follows the curve of solutions of

.. math::

    H(x, p) = f(x; p) = 0 \quad\text{(flow)}, \qquad H(x, p) = f(x; p) - x = 0
    \quad\text{(map)}

by pseudo-arclength continuation (:func:`dynsys.analysis.continuation.arclength.trace`) with the
compiled symbolic Jacobian :math:`H_u = [f_x \mid f_p]` (``model.compiled.eval_jac`` and
``eval_dfdp``; :math:`f_x - I` for maps), from ``start`` toward ``stop`` (either order),
through folds, stopping at the range edges.  At every point the eigenvalues of
:math:`f_x` are stored (multipliers for maps) and the stability decided
(:math:`\max\Re\lambda < 0`, resp. :math:`\max|\mu| < 1`).

Test functions (sign changes are located by a secant/bisection iteration on the arclength
to about ``1e-11`` in arclength, i.e. well below ``1e-8`` in the parameter):

* ``fold``: the last tangent component :math:`\dot p` (maps: multiplier :math:`+1`);
  data: the null ``eigenvector`` (maps also ``multiplier``).
* ``hopf``: :math:`\prod_{i<j}(\lambda_i+\lambda_j)`, which is the bialternate-product
  determinant :math:`\det(2f_x\odot I)`, each factor scaled by
  :math:`1+|\lambda_i|+|\lambda_j|`; at its zero the eigenvalues must show a pair
  :math:`\pm i\omega`; data: ``frequency``, ``period``, ``first_lyapunov``, ``criticality``.
* ``neutral_saddle``: the same zero with a real pair :math:`\pm\lambda` (never reported as
  Hopf); data: ``eigenvalues``.
* ``branch_point``: :math:`\det\begin{pmatrix}H_u\\ t^{\mathsf T}\end{pmatrix}`; data:
  ``tangent``.
* ``flip`` (maps): :math:`\prod_i (1+\mu_i)` (the sign of :math:`\det(f_x+I)`); data:
  ``multiplier`` :math:`-1`.
* ``neimark_sacker`` (maps): :math:`\prod_{i<j}(\mu_i\mu_j-1)` with a complex pair
  :math:`e^{\pm i\theta}` at the zero (a real pair :math:`\mu, 1/\mu` is a
  ``neutral_saddle``); data: ``multiplier``, ``angle`` :math:`\theta`, ``modulus``.

The first Lyapunov coefficient at a Hopf point is Kuznetsov's invariant formula
([1]_, sec. 3.5 for the plane, sec. 5.4 and 10.2 in :math:`n` dimensions)

.. math::

    \ell_1 = \frac{1}{2\omega}\,\Re\Big[\langle p, C(q,q,\bar q)\rangle
      - 2\langle p, B(q, A^{-1}B(q,\bar q))\rangle
      + \langle p, B(\bar q, (2i\omega I - A)^{-1}B(q,q))\rangle\Big],

with :math:`Aq = i\omega q`, :math:`A^{\mathsf T}p = -i\omega p`,
:math:`\langle q, q\rangle = \langle p, q\rangle = 1`
(:math:`\langle a, b\rangle = \bar a^{\mathsf T} b`), the normalisation of MatCont [2]_.
:math:`B` and :math:`C` are the second and third derivatives of :math:`f`, obtained by SymPy
from the model's expressions and lambdified to NumPy (cached per model).  :math:`\ell_1 < 0`:
supercritical (a stable cycle is born), :math:`\ell_1 > 0`: subcritical.  For the plane
normal form :math:`\dot z = (\beta + i\omega) z + c\,z|z|^2` written in :math:`z = x + iy`,
this normalisation gives :math:`\ell_1 = 2\Re c/\omega` (Guckenheimer and Holmes' [3]_
coefficient :math:`a = \Re c` times :math:`2/\omega`).

References
----------
.. [1] Yu. A. Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed. (Springer,
   2004), sec. 3.5, 5.4, 10.2.
.. [2] A. Dhooge, W. Govaerts, Yu. A. Kuznetsov, "MATCONT: a MATLAB package for numerical
   bifurcation analysis of ODEs", ACM TOMS 29, 141-164 (2003).
.. [3] J. Guckenheimer and P. Holmes, *Nonlinear Oscillations, Dynamical Systems, and
   Bifurcations of Vector Fields* (Springer, 1983), sec. 3.4, eq. (3.4.11).
.. [4] E. J. Doedel et al., *AUTO-07P* (Concordia University, 2007), demo ``ab``.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numba
import numpy as np
from numba import types

from dynsys.analysis.continuation.arclength import ArclengthOptions, Curve, trace
from dynsys.analysis.continuation.branch import Branch, SpecialPoint
from dynsys.core import sparse_linear
from dynsys.core.compile import MAT_TYPE, RHS_TYPE
from dynsys.core.jit import Address, fast_entry
from dynsys.core.linalg import _solve_inplace
from dynsys.core.model import Model
from dynsys.core.results import make_meta

__all__ = ["EquilibriumProblem", "continue_equilibrium", "find_branches",
           "first_lyapunov_coefficient", "flip_coefficient", "neimark_sacker_coefficient",
           "switch_branch"]

#: Relative size of the imaginary part below which an eigenvalue pair counts as real.
_REAL_PAIR_TOL = 1e-7
#: Index of the branch-point test in :attr:`EquilibriumProblem.test_names` (flows and maps).
_BP_TEST = 2


# ---------------------------------------------------------------------------- kernels
_EVAL_SIG = types.void(RHS_TYPE, MAT_TYPE, MAT_TYPE, types.float64[::1], types.float64[::1],
                       types.int64, types.boolean, types.float64[::1], types.float64[:, ::1],
                       types.float64[:, ::1], types.float64[:, ::1])


@numba.njit(_EVAL_SIG, cache=True)
def _eval_h_hu(rhs, jac, dfdp, u, p, ip, is_map, h, hu, jb, db):  # pragma: no cover - compiled
    """H(u) and H_u(u) = [f_x | f_p] (minus the identity for maps) in one compiled call."""
    n = u.shape[0] - 1
    x = u[:n]
    p[ip] = u[n]
    rhs(0.0, x, p, h)
    jac(0.0, x, p, jb)
    dfdp(0.0, x, p, db)
    for i in range(n):
        for j in range(n):
            hu[i, j] = jb[i, j]
        hu[i, n] = db[i, ip]
        if is_map:
            hu[i, i] -= 1.0
            h[i] -= x[i]


@numba.njit(types.float64(*_EVAL_SIG.args), cache=True)
def _eval_h_norm(rhs, jac, dfdp, u, p, ip, is_map, h, hu, jb, db):  # pragma: no cover - compiled
    r""":func:`_eval_h_hu`, then :math:`\max_i |H_i|`, or ``-1.0`` if a component of ``H`` is
    not finite."""
    _eval_h_hu(rhs, jac, dfdp, u, p, ip, is_map, h, hu, jb, db)
    hmax = 0.0
    for i in range(h.shape[0]):
        if not np.isfinite(h[i]):
            return -1.0
        hmax = max(hmax, abs(h[i]))
    return hmax


@numba.njit(types.void(MAT_TYPE, types.float64[:, ::1], types.float64[::1], types.int64,
                       types.float64[:, :, ::1]), cache=True)
def _eval_jacs(jac, us, p, ip, out):  # pragma: no cover - compiled
    """f_x at every point ``us[k] = (x, p_ip)`` of a branch."""
    n = us.shape[1] - 1
    for k in range(us.shape[0]):
        p[ip] = us[k, n]
        jac(0.0, us[k, :n], p, out[k])


_STEP_SIG = types.int64(RHS_TYPE, MAT_TYPE, MAT_TYPE, types.float64[::1], types.float64[::1],
                        types.float64, types.float64[::1], types.int64, types.boolean,
                        types.float64, types.int64, types.float64[::1], types.float64[::1],
                        types.float64[:, ::1], types.float64[::1], types.float64[:, ::1],
                        types.float64[:, ::1])


@numba.njit(_STEP_SIG, cache=True)
def _arclength_step(rhs, jac, dfdp, vk, tk, ds, p, ip, is_map, tol, max_iter, v, t, hu, h, jb,
                    db):  # pragma: no cover - compiled
    """One predictor-corrector step of :func:`~dynsys.analysis.continuation.arclength.trace`,
    compiled.

    The same iteration as ``arclength._Problem.correct`` followed by the bordered tangent
    solve: predictor ``vk + ds tk``, Newton on ``H = 0``, ``tk . (v - vk) = ds``; returns the
    Newton iterations (>= 0), -1 when Newton failed, -2 when the tangent solve is singular
    (``v`` and ``hu`` are then valid and the caller computes the tangent).
    """
    m = vk.shape[0] - 1
    a = np.empty((m + 1, m + 1))
    r = np.empty(m + 1)
    base = ds
    for i in range(m + 1):
        v[i] = vk[i] + ds * tk[i]
        base += tk[i] * vk[i]
    its = -1
    for it in range(1, max_iter + 2):
        hmax = _eval_h_norm(rhs, jac, dfdp, v, p, ip, is_map, h, hu, jb, db)
        if hmax < 0.0:
            return -1
        row = -base
        for i in range(m + 1):
            row += tk[i] * v[i]
        if hmax <= tol and abs(row) <= tol:
            its = it - 1
            break
        if it > max_iter:
            return -1
        for i in range(m):
            for j in range(m + 1):
                a[i, j] = hu[i, j]
            r[i] = h[i]
        for j in range(m + 1):
            a[m, j] = tk[j]
        r[m] = row
        if not _solve_inplace(a, r, 0.0):
            return -1
        dmax = 0.0
        vmax = 0.0
        for i in range(m + 1):
            v[i] -= r[i]
            dmax = max(dmax, abs(r[i]))
            vmax = max(vmax, abs(v[i]))
        if dmax <= 1e-14 * (1.0 + vmax):
            hmax = _eval_h_norm(rhs, jac, dfdp, v, p, ip, is_map, h, hu, jb, db)
            if hmax < 0.0:
                return -1
            if hmax <= max(tol, 1e-3 * np.sqrt(tol)):
                its = it
                break
            return -1
    if its < 0:
        return -1
    for i in range(m):
        for j in range(m + 1):
            a[i, j] = hu[i, j]
    for j in range(m + 1):
        a[m, j] = tk[j]
        t[j] = 0.0
    t[m] = 1.0
    if not _solve_inplace(a, t, 0.0):
        return -2
    nrm = 0.0
    for j in range(m + 1):
        nrm += t[j] * t[j]
    nrm = np.sqrt(nrm)
    if not nrm > 0.0:
        return -2
    for j in range(m + 1):
        t[j] /= nrm
    return its


# ---------------------------------------------------------------------------- problem
class EquilibriumProblem:
    r"""``H(u)`` and ``H_u(u)`` of the equilibria of ``model`` in parameter ``param``.

    ``u = (x, p)``; ``H = f(x; p)`` for flows, ``f(x; p) - x`` for maps, with the other
    parameters at ``pvec``.  ``residual``, ``jacobian`` and ``tests`` are the callables
    :func:`~dynsys.analysis.continuation.arclength.trace` takes.

    ``linear_algebra`` (``"auto"``, ``"dense"``, ``"sparse"``;
    :func:`dynsys.core.sparse_linear.choose_sparse`): on the *sparse path* (flows only)
    ``jacobian`` returns :math:`H_u` as a :class:`scipy.sparse.csc_matrix` assembled from the
    ``jsp`` kernel's non-zeros and :math:`f_p`, and every solve is a sparse LU
    (:mod:`dynsys.core.sparse_linear`); no :math:`n \times n` array is formed.  Its test
    functions (:meth:`tests`):

    * fold: :math:`\dot p` as on the dense path; by Cramer's rule
      :math:`\dot p = \det H_x / \det\begin{pmatrix}H_u\\ t_{k-1}^{\mathsf T}\end{pmatrix}`
      (Govaerts 2000, sec. 4.4), so its sign is the product of the two LU determinant signs;
    * Hopf: :math:`(-1)^{c}\min_j |\Re\lambda_j|/(1 + |\lambda_j|)` over the complex pairs
      among the rightmost eigenvalues
      (:func:`~dynsys.core.sparse_linear.rightmost_eigenvalues`),
      :math:`c` the number of unstable pairs: continuous, and zero exactly when a pair
      crosses the imaginary axis, where :math:`c` changes by one; its zero is located by the
      secant/bisection iteration on the real part of that pair;
    * branch point: the sign of :math:`\det\begin{pmatrix}H_u\\ t^{\mathsf T}\end{pmatrix}`
      from its LU factors (:func:`~dynsys.core.sparse_linear.lu_sign_logdet`) times
      :math:`|\det|^{1/(n+1)}`.
    """

    def __init__(self, model: Model, param: str, pvec: np.ndarray,
                 linear_algebra: str = "auto") -> None:
        self.model = model
        self.is_map = model.kind == "map"
        self.ip = model.param_names.index(param)
        self.n = model.dim
        self.pvec = np.array(pvec, dtype=float)
        c = model.compiled
        self._compiled = c
        self.sparse = sparse_linear.choose_sparse(self.n, c.nnz, linear_algebra)
        if self.sparse and self.is_map:
            if linear_algebra == "sparse":
                raise ValueError("the sparse linear algebra is for flows; continue the fixed "
                                 "points of a map with linear_algebra='dense' or 'auto'")
            self.sparse = False
        self._at: np.ndarray | None = None
        self._counts = (0,)
        if self.sparse:
            self._sparse_setup()
            return
        self._kernel = fast_entry(_eval_h_hu)
        self._step = fast_entry(_arclength_step)
        try:
            self._funcs = tuple(Address(int(f.address)) for f in (c.rhs, c.jac, c.dfdp))
        except AttributeError:  # pragma: no cover - kernels that are not numba cfuncs
            self._funcs = (c.rhs, c.jac, c.dfdp)
        self._pairs = np.triu_indices(self.n, 1)
        self._bordered = np.empty((self.n + 1, self.n + 1))
        self._eye = np.eye(self.n)
        self._h = np.empty(self.n)
        self._hu = np.empty((self.n, self.n + 1))
        self._jb = np.empty((self.n, self.n))
        self._db = np.empty((self.n, self.pvec.size))

    def _sparse_setup(self) -> None:
        r"""The CSC layout of :math:`H_u = [f_x \mid f_p]`: ``jsp``'s non-zeros, then the
        parameter column (all ``n`` rows), permuted once into column order."""
        from scipy import sparse

        c, n = self._compiled, self.n
        rows = np.concatenate([c.jac_rows, np.arange(n)])
        cols = np.concatenate([c.jac_cols, np.full(n, n)])
        order = sparse.csc_matrix((np.arange(rows.size, dtype=float) + 1.0, (rows, cols)),
                                  shape=(n, n + 1))
        self._csc_perm = order.data.astype(np.int64) - 1
        self._csc_indices, self._csc_indptr = order.indices.copy(), order.indptr.copy()
        self._spectra: dict[bytes, np.ndarray] = {}
        self._k = sparse_linear.K_MIN

    def _sparse_evaluate(self, u: np.ndarray) -> None:
        from scipy import sparse

        c, n = self._compiled, self.n
        pv = self.params_at(float(u[n]))
        x = u[:n]
        h = c.eval_rhs(0.0, x, pv)
        data = np.concatenate([c.eval_jsp(0.0, x, pv), c.eval_dfdp(0.0, x, pv)[:, self.ip]])
        hu = sparse.csc_matrix((data[self._csc_perm], self._csc_indices, self._csc_indptr),
                               shape=(n, n + 1))
        self._h, self._hu, self._at = h, hu, u.copy()

    def spectrum(self, u: np.ndarray, hu: Any = None) -> np.ndarray:
        """Eigenvalues of :math:`f_x` at ``u``: all of them (dense path), or the rightmost ones
        (sparse path, :func:`~dynsys.core.sparse_linear.rightmost_eigenvalues`; cached per
        point, so that a branch stores the spectra its tests computed)."""
        u = np.ascontiguousarray(u, dtype=np.float64)
        hu = self.jacobian(u) if hu is None else hu
        if not self.sparse:
            return self.eigenvalues_of(hu)
        key = u.tobytes()
        if key not in self._spectra:
            jx = hu[:, :self.n].tocsc()
            factors = sparse_linear.lu(jx)
            if factors is None:  # exactly singular: shift off the zero eigenvalue
                from scipy import sparse

                jx = jx - 1e-12 * (1.0 + abs(jx).max()) * sparse.identity(self.n, format="csc")
                factors = sparse_linear.lu(jx)
            ev = sparse_linear.rightmost_eigenvalues(jx, factors, self._k)
            # the next point starts from the number that sufficed here
            self._k = max(sparse_linear.K_MIN, min(ev.size, self.n - 2))
            self._spectra[key] = ev
        return self._spectra[key]

    def params_at(self, p: float) -> np.ndarray:
        pv = self.pvec.copy()
        pv[self.ip] = p
        return pv

    def _evaluate(self, u: np.ndarray) -> None:
        u = np.ascontiguousarray(u, dtype=np.float64)
        if self._at is not None and np.array_equal(u, self._at):
            return
        if self.sparse:
            self._sparse_evaluate(u)
            return
        h, hu = np.empty(self.n), np.empty((self.n, self.n + 1))
        f = self._funcs
        self._kernel(f[0], f[1], f[2], u, self.pvec, self.ip, self.is_map, h, hu, self._jb,
                     self._db)
        self._h, self._hu, self._at = h, hu, u.copy()

    def step(self, vk: np.ndarray, tk: np.ndarray, ds: float, tol: float, max_iter: int
             ) -> tuple[np.ndarray | None, int, np.ndarray | None, np.ndarray | None]:
        """One compiled predictor-corrector step (the ``corrector`` hook of
        :func:`~dynsys.analysis.continuation.arclength.trace`): ``(v, iterations, H_u(v),
        tangent)``, or
        ``(None, iterations, None, None)`` when Newton failed; the tangent is ``None`` when
        its bordered system is singular (trace then projects the previous one)."""
        n = self.n
        v, t = np.empty(n + 1), np.empty(n + 1)
        hu, h = np.empty((n, n + 1)), np.empty(n)
        f = self._funcs
        its = self._step(f[0], f[1], f[2], np.ascontiguousarray(vk, dtype=np.float64),
                         np.ascontiguousarray(tk, dtype=np.float64), float(ds), self.pvec,
                         self.ip, self.is_map, float(tol), int(max_iter), v, t, hu, h,
                         self._jb, self._db)
        if its == -1:
            return None, max_iter, None, None
        if its == -2:
            return v, max_iter, hu, None
        return v, int(its), hu, t

    def residual(self, u: np.ndarray) -> np.ndarray:
        """:math:`H(u)`, ``(n,)`` (a fresh array)."""
        self._evaluate(u)
        return self._h

    def jacobian(self, u: np.ndarray) -> np.ndarray:
        """:math:`H_u(u) = [H_x \\mid H_p]`, ``(n, n+1)`` (a fresh array; do not modify)."""
        self._evaluate(u)
        return self._hu

    def state_jacobian(self, u: np.ndarray) -> np.ndarray:
        """:math:`f_x` (not shifted by the identity for maps; sparse on the sparse path)."""
        if self.sparse:
            return self.jacobian(u)[:, :self.n].tocsc()
        j = self.jacobian(u)[:, :self.n].copy()
        return j + self._eye if self.is_map else j

    def state_jacobians(self, us: np.ndarray) -> np.ndarray:
        """:math:`f_x` at every row of ``us``, ``(N, n, n)``, in one compiled call."""
        us = np.ascontiguousarray(us, dtype=np.float64)
        out = np.empty((us.shape[0], self.n, self.n))
        _eval_jacs(self._compiled.jac, us, self.pvec.copy(), self.ip, out)
        return out

    def eigenvalues_of(self, hu: np.ndarray) -> np.ndarray:
        a = hu[:, :self.n]
        return np.linalg.eigvals(a + self._eye if self.is_map else a)

    # test functions --------------------------------------------------------------
    @property
    def test_names(self) -> tuple[str, ...]:
        if self.is_map:
            return ("fold", "neimark_sacker", "branch_point", "flip")
        return ("fold", "hopf", "branch_point")

    def unstable_counts(self) -> tuple[int]:
        """The unstable real eigenvalues plus the unstable complex pairs (eigenvalues with
        positive real part; maps: multipliers outside the unit circle) at the point of the last
        :meth:`tests` call: the ``counts`` hook of
        :func:`~dynsys.analysis.continuation.arclength.trace`.
        Each crossing (real, or a Hopf pair) changes it by one, and so does a pair that
        splits into two real eigenvalues off the axis (no halving for that); two crossings
        change it by two."""
        return self._counts

    def tests(self, u: np.ndarray, hu: np.ndarray, t: np.ndarray, which: int | None = None
              ) -> np.ndarray:
        """Test functions at ``u``: fold, Hopf (maps: Neimark–Sacker), branch point, (flip).

        ``which``: only that test is wanted (while its zero is located); the sparse path then
        leaves the others NaN and skips the eigenvalues unless the Hopf test is wanted."""
        if self.sparse:
            return self._sparse_tests(u, hu, t, which)
        ev = self.eigenvalues_of(hu)
        out = (np.abs(ev) > 1.0) if self.is_map else (ev.real > 0.0)
        real = np.abs(ev.imag) <= _REAL_PAIR_TOL * (1.0 + np.abs(ev))
        self._counts = (int(np.count_nonzero(out & real))
                        + int(np.count_nonzero(out & ~real & (ev.imag > 0))),)
        bordered = self._bordered
        bordered[:self.n] = hu
        bordered[self.n] = t
        i, j = self._pairs
        if self.n + 1 > _LARGE:
            sign, logdet = np.linalg.slogdet(bordered)
            bp = float(sign * np.exp(logdet / (self.n + 1)))
        else:
            bp = float(np.linalg.det(bordered))
        if self.is_map:
            prod = ev[i] * ev[j]
            ns = _product((prod - 1.0) / (1.0 + np.abs(prod)))
            flip = _product((1.0 + ev) / (1.0 + np.abs(ev)))
            return np.array([t[-1], ns, bp, flip])
        hopf = _product((ev[i] + ev[j]) / (1.0 + np.abs(ev[i]) + np.abs(ev[j])))
        return np.array([t[-1], hopf, bp])


    def _sparse_tests(self, u: np.ndarray, hu: Any, t: np.ndarray, which: int | None
                      ) -> np.ndarray:
        """The sparse path's fold, Hopf and branch-point tests (see the class docstring)."""
        hopf = bp = math.nan
        if which is None or which == 1:
            ev = self.spectrum(u, hu)
            out = ev.real > 0.0
            real = np.abs(ev.imag) <= _REAL_PAIR_TOL * (1.0 + np.abs(ev))
            pairs = ~real & (ev.imag > 0)
            unstable = int(np.count_nonzero(out & pairs))
            if which is None:
                self._counts = (int(np.count_nonzero(out & real)) + unstable,)
            dist = np.abs(ev.real[pairs]) / (1.0 + np.abs(ev[pairs]))
            hopf = (-1.0) ** unstable * (float(np.min(dist)) if dist.size else 1.0)
        if which is None or which == _BP_TEST:
            factors = sparse_linear.lu(sparse_linear.bordered(hu, t))
            sign, logdet = ((0.0, -math.inf) if factors is None
                            else sparse_linear.lu_sign_logdet(factors))
            bp = sign * math.exp(logdet / (self.n + 1))
        return np.array([t[-1], hopf, bp])


#: Above this many factors the product test functions are replaced by their signed
#: geometric mean (a product of thousands of factors below 1 in modulus underflows).
_LARGE = 200


def _product(factors: np.ndarray) -> float:
    """Real part of the product of ``factors`` (conjugate pairs make it real); for more than
    :data:`_LARGE` factors the signed geometric mean, which has the same zeros and signs."""
    if factors.size == 0:
        return 1.0
    if factors.size <= _LARGE:
        return float(np.prod(factors).real)
    with np.errstate(divide="ignore"):
        logs = np.log(factors.astype(complex))
    total = np.sum(logs)
    return float(np.exp(total.real / factors.size) * np.cos(total.imag))


# ------------------------------------------------------------------ Lyapunov coefficient
_DERIVATIVES: dict[str, tuple[Callable[..., Any], Callable[..., Any]]] = {}


def _derivative_tensors(model: Model) -> tuple[Callable[..., Any], Callable[..., Any]]:
    """Lambdified second and third derivative tensors ``(x, p) -> (n, n, n)``, ``(n,)*4``."""
    import sympy as sp

    key = model.compiled.key
    if key not in _DERIVATIVES:
        xs = list(model.state_symbols)
        n = len(xs)
        f = list(model.rhs)
        second = [[[sp.S(0)] * n for _ in range(n)] for _ in range(n)]
        third = [[[[sp.S(0)] * n for _ in range(n)] for _ in range(n)] for _ in range(n)]
        for i in range(n):
            for j in range(n):
                dj = sp.diff(f[i], xs[j])
                for k in range(j, n):
                    djk = sp.diff(dj, xs[k])
                    for a, b in ((j, k), (k, j)):
                        second[i][a][b] = djk
                    if djk == 0:
                        continue
                    for m in range(k, n):
                        djkm = sp.diff(djk, xs[m])
                        if djkm == 0:
                            continue
                        for a, b, c in {(j, k, m), (j, m, k), (k, j, m), (k, m, j), (m, j, k),
                                        (m, k, j)}:
                            third[i][a][b][c] = djkm
        args = [model.time, xs, list(model.param_symbols)]
        flat2 = [second[i][j][k] for i in range(n) for j in range(n) for k in range(n)]
        flat3 = [third[i][j][k][m] for i in range(n) for j in range(n) for k in range(n)
                 for m in range(n)]
        f2 = sp.lambdify(args, flat2, modules="numpy", cse=True)
        f3 = sp.lambdify(args, flat3, modules="numpy", cse=True)

        def t2(x: np.ndarray, p: np.ndarray, f2: Any = f2, n: int = n) -> np.ndarray:
            return np.array(f2(0.0, x, p), dtype=float).reshape(n, n, n)

        def t3(x: np.ndarray, p: np.ndarray, f3: Any = f3, n: int = n) -> np.ndarray:
            return np.array(f3(0.0, x, p), dtype=float).reshape(n, n, n, n)

        _DERIVATIVES[key] = (t2, t3)
    return _DERIVATIVES[key]


#: Up to this dimension the derivative tensors of l1 are symbolic (n^4 third derivatives);
#: above, directional finite differences of the compiled Jacobian.
_SYMBOLIC_MAX_DIM = 10


def _fd_forms(model: Model, x: np.ndarray, pv: np.ndarray, sparse: bool = False
              ) -> tuple[Any, Any]:
    """B(u, v) and C(u, v, w) by central differences of the compiled Jacobian (dense, or its
    sparse non-zeros when ``sparse``).

    :math:`B(u,v) = [J(x+hv) - J(x-hv)]u/(2h)`, :math:`C(u,v,w) = [J(x+h(v+w)) -
    J(x+h(v-w)) - J(x-h(v-w)) + J(x-h(v+w))]u/(4h^2)`, complex arguments by
    multilinearity.  Truncation error O(h^2), round-off O(eps/h^2) in C: with
    :math:`h = 10^{-4}(1 + \\lVert x\\rVert_\\infty)` (about eps^(1/4)) both are near 1e-8
    relative for O(1) derivatives.
    """
    jac = model.compiled.eval_jac_sparse if sparse else model.compiled.eval_jac
    h = 1e-4 * (1.0 + float(np.max(np.abs(x))))

    def b_real(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return (jac(0.0, x + h * v, pv) - jac(0.0, x - h * v, pv)) @ u / (2.0 * h)

    def c_real(u: np.ndarray, v: np.ndarray, w: np.ndarray) -> np.ndarray:
        return (jac(0.0, x + h * (v + w), pv) - jac(0.0, x + h * (v - w), pv)
                - jac(0.0, x - h * (v - w), pv) + jac(0.0, x - h * (v + w), pv)) @ u / (
                    4.0 * h * h)

    def bform(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        v = np.asarray(v, dtype=complex)
        return b_real(u, v.real) + 1j * b_real(u, v.imag)

    def cform(u: np.ndarray, v: np.ndarray, w: np.ndarray) -> np.ndarray:
        v = np.asarray(v, dtype=complex)
        w = np.asarray(w, dtype=complex)
        return (c_real(u, v.real, w.real) - c_real(u, v.imag, w.imag)
                + 1j * (c_real(u, v.real, w.imag) + c_real(u, v.imag, w.real)))

    return bform, cform


def _forms(model: Model, x: np.ndarray, pv: np.ndarray, symbolic: bool) -> tuple[Any, Any]:
    """B(u, v) and C(u, v, w) of f at ``x``: contractions of the SymPy tensors of
    :func:`_derivative_tensors` when ``symbolic``, else :func:`_fd_forms`."""
    if not symbolic:
        return _fd_forms(model, x, pv)
    t2, t3 = _derivative_tensors(model)
    b_t, c_t = t2(x, pv), t3(x, pv)

    def bform(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.einsum("ijk,j,k->i", b_t, u, v)

    def cform(u: np.ndarray, v: np.ndarray, w: np.ndarray) -> np.ndarray:
        return np.einsum("ijkl,j,k,l->i", c_t, u, v, w)

    return bform, cform


def _linearisation(model: Model, x: Any, params: Any
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(x, pv, A, eigenvalues, right eigenvectors)``: ``x`` as floats, the parameter
    vector and the compiled Jacobian :math:`A = f_x(x)` with its eigen-decomposition."""
    pv = model.param_vector(params)
    x = np.asarray(x, dtype=float)
    a = model.compiled.eval_jac(0.0, x, pv)
    ev, vr = np.linalg.eig(a)
    return x, pv, a, ev, vr


def _complex_pair(ev: np.ndarray, key: Callable[[int], float], error: str) -> int:
    """Index of the eigenvalue with positive imaginary part that minimises ``key``
    (``ValueError(error)`` when there is none)."""
    cand = [k for k in range(ev.size) if ev[k].imag > 0]
    if not cand:
        raise ValueError(error)
    return min(cand, key=key)


def _adjoint(a: np.ndarray, q: np.ndarray, target: complex) -> np.ndarray:
    r"""The eigenvector :math:`p` of :math:`A^{\mathsf T}` whose eigenvalue is nearest
    ``target``, scaled so that :math:`\langle p, q\rangle = \bar p^{\mathsf T} q = 1`."""
    evl, vl = np.linalg.eig(a.T)
    p = vl[:, int(np.argmin(np.abs(evl - target)))]
    return p / np.conj(np.vdot(p, q))


def first_lyapunov_coefficient(model: Model, x: np.ndarray,
                               params: Mapping[str, float] | np.ndarray | None = None,
                               *, method: str = "auto", omega: float | None = None
                               ) -> tuple[float, float]:
    r"""Frequency :math:`\omega` and first Lyapunov coefficient :math:`\ell_1` at a Hopf point.

    Kuznetsov's invariant formula with MatCont's normalisation
    :math:`\langle q,q\rangle = \langle p,q\rangle = 1` (see the module docstring); the
    second and third derivatives come from SymPy (``method="symbolic"``, the default up to
    :data:`_SYMBOLIC_MAX_DIM` states) or from central differences of the compiled Jacobian
    (``method="finite_differences"``, the default above; :func:`_fd_forms`).  ``x`` must be
    an equilibrium whose
    Jacobian has a pair :math:`\pm i\omega`, :math:`\omega > 0`: the eigenvalue nearest
    :math:`i\,`\ ``omega`` if ``omega`` is given (a point of a Hopf curve, whose critical pair
    is known, e.g. near a double Hopf point), else the one closest to the imaginary axis
    with positive imaginary part.

    Returns
    -------
    (omega, l1)

    Raises
    ------
    ValueError
        For a map, or when the Jacobian has no complex pair.
    """
    if model.kind != "ode":
        raise ValueError("the first Lyapunov coefficient is defined here for flows only")
    x, pv, a, ev, vr = _linearisation(model, x, params)
    if omega is None:
        k = _complex_pair(ev, lambda k: abs(ev[k].real) / (1.0 + abs(ev[k])),
                          "the Jacobian has no complex eigenvalue pair: not a Hopf point")
    elif not omega > 0:
        raise ValueError(f"omega must be > 0, got {omega!r}")
    else:
        k = int(np.argmin(np.abs(ev - 1j * omega)))
    omega = float(ev[k].imag)
    q = vr[:, k] / np.linalg.norm(vr[:, k])
    p = _adjoint(a, q, -1j * omega)  # A^T p = -i w p
    if method not in ("auto", "symbolic", "finite_differences"):
        raise ValueError(f"method must be 'auto', 'symbolic' or 'finite_differences', "
                         f"got {method!r}")
    bform, cform = _forms(model, x, pv, method == "symbolic" or (
        method == "auto" and x.size <= _SYMBOLIC_MAX_DIM))

    n = x.size
    return omega, _l1(p, q, omega, bform, cform, lambda b: np.linalg.solve(a, b),
                      lambda b: np.linalg.solve(2j * omega * np.eye(n) - a, b))


def _l1(p: np.ndarray, q: np.ndarray, omega: float, bform: Any, cform: Any,
        solve_a: Callable[[np.ndarray], np.ndarray],
        solve_2iw: Callable[[np.ndarray], np.ndarray]) -> float:
    r"""Kuznetsov's invariant :math:`\ell_1` (module docstring) from the eigenvectors, the
    multilinear forms and the solvers of :math:`A` and :math:`2i\omega I - A`."""
    qb = np.conj(q)
    h11 = solve_a(bform(q, qb))
    h20 = solve_2iw(bform(q, q))
    val = (np.vdot(p, cform(q, q, qb)) - 2.0 * np.vdot(p, bform(q, h11))
           + np.vdot(p, bform(qb, h20)))
    return float(val.real / (2.0 * omega))


def _sparse_first_lyapunov(model: Model, x: np.ndarray, pv: np.ndarray, ev: np.ndarray
                           ) -> tuple[float, float]:
    r""":math:`(\omega, \ell_1)` at a Hopf point of a large sparse model: the formula of
    :func:`first_lyapunov_coefficient` with the sparse Jacobian :math:`A`, its eigenvectors
    :math:`q` (:math:`(A - i\omega I)q = 0`) and :math:`p` (:math:`(A^{\mathsf T} +
    i\omega I)p = 0`) by inverse iteration with complex sparse LU factors
    (:func:`~dynsys.core.sparse_linear.near_null_vector`), the forms by central
    differences of the sparse Jacobian (:func:`_fd_forms`) and the two solves by sparse LU.
    ``ev``: the rightmost eigenvalues at ``x``; the pair nearest the axis is used."""
    from scipy import sparse

    k = _complex_pair(ev, lambda k: abs(ev[k].real) / (1.0 + abs(ev[k])),
                      "the Jacobian has no complex eigenvalue pair: not a Hopf point")
    omega = float(ev[k].imag)
    a = sparse.csc_matrix(model.compiled.eval_jac_sparse(0.0, x, pv))
    eye = sparse.identity(x.size, format="csc")
    q = sparse_linear.near_null_vector(a - 1j * omega * eye)
    p = sparse_linear.near_null_vector(sparse.csc_matrix(a.T) + 1j * omega * eye)
    p = p / np.conj(np.vdot(p, q))
    bform, cform = _fd_forms(model, x, pv, sparse=True)

    def solver(m: Any) -> Callable[[np.ndarray], np.ndarray]:
        def solve(b: np.ndarray) -> np.ndarray:
            out = sparse_linear.solve(m, b)
            if out is None:
                raise ValueError("singular matrix in the Lyapunov coefficient")
            return out
        return solve

    return omega, _l1(p, q, omega, bform, cform, solver(a), solver(2j * omega * eye - a))


def flip_coefficient(model: Model, x: np.ndarray,
                     params: Mapping[str, float] | np.ndarray | None = None) -> float:
    r"""Normal-form coefficient :math:`c` of a flip (period doubling) of a map's fixed point.

    Kuznetsov (*Elements of Applied Bifurcation Theory*, 2004, sec. 5.4), with
    :math:`Aq = -q`, :math:`A^{\mathsf T}p = -p`, :math:`\lVert q\rVert = 1`,
    :math:`\langle p, q\rangle = 1`:

    .. math::

        c = \tfrac16\langle p, C(q,q,q)\rangle
            - \tfrac12\langle p, B(q, (A - I)^{-1}B(q,q))\rangle,

    the normal form being :math:`\xi \mapsto -(1+\beta)\xi + c\,\xi^3`: for
    :math:`c > 0` a stable period-2 cycle is born (supercritical), for :math:`c < 0` an
    unstable one (subcritical).  In one dimension, :math:`f = -\xi + a\xi^2 + b\xi^3`
    gives :math:`c = a^2 + b` (the cubic coefficient of :math:`f\circ f` is
    :math:`-2c`).
    """
    if model.kind != "map":
        raise ValueError("flip_coefficient is for maps")
    x, pv, a, ev, vr = _linearisation(model, x, params)
    k = int(np.argmin(np.abs(ev + 1.0)))
    q = vr[:, k].real
    q /= np.linalg.norm(q)
    evl, vl = np.linalg.eig(a.T)
    pl = vl[:, int(np.argmin(np.abs(evl + 1.0)))].real
    overlap = float(pl @ q)
    if not abs(overlap) > 1e-12 * np.linalg.norm(pl):
        # p ⟂ q: -1 is a double multiplier with one eigenvector (a 1:2 resonance), where the
        # normal form above does not apply and c is not defined
        return math.nan
    pl /= overlap
    bform, cform = _forms(model, x, pv, x.size <= _SYMBOLIC_MAX_DIM)
    bqq = np.real(bform(q, q))
    with np.errstate(divide="ignore", invalid="ignore"):  # A - I singular: c is not finite
        val = (pl @ np.real(cform(q, q, q))) / 6.0 - 0.5 * (
            pl @ np.real(bform(q, np.linalg.solve(a - np.eye(x.size), bqq))))
    return float(val)


def neimark_sacker_coefficient(model: Model, x: np.ndarray,
                               params: Mapping[str, float] | np.ndarray | None = None
                               ) -> tuple[float, float]:
    r"""Angle :math:`\theta` and normal-form coefficient :math:`d` of a Neimark–Sacker point.

    Kuznetsov (*Elements of Applied Bifurcation Theory*, 2004, sec. 5.4), with
    :math:`Aq = e^{i\theta}q`, :math:`A^{\mathsf T}p = e^{-i\theta}p`,
    :math:`\langle q,q\rangle = \langle p,q\rangle = 1`:

    .. math::

        d = \tfrac12\Re\Big\{e^{-i\theta}\Big[\langle p, C(q,q,\bar q)\rangle
          + 2\langle p, B(q, (I - A)^{-1}B(q,\bar q))\rangle
          + \langle p, B(\bar q, (e^{2i\theta}I - A)^{-1}B(q,q))\rangle\Big]\Big\};

    :math:`d < 0`: a stable closed invariant curve is born (supercritical), :math:`d > 0`:
    subcritical.  For :math:`z \mapsto e^{i\theta}z + c\,z|z|^2` in :math:`z = x + iy`
    this normalisation gives :math:`d = 2\Re(e^{-i\theta}c)`.
    """
    if model.kind != "map":
        raise ValueError("neimark_sacker_coefficient is for maps")
    x, pv, a, ev, vr = _linearisation(model, x, params)
    k = _complex_pair(ev, lambda k: abs(abs(ev[k]) - 1.0),
                      "no complex multiplier pair: not a Neimark-Sacker point")
    mu = ev[k]
    theta = float(np.angle(mu))
    q = vr[:, k] / np.linalg.norm(vr[:, k])
    pl = _adjoint(a, q, np.conj(mu))
    bform, cform = _forms(model, x, pv, x.size <= _SYMBOLIC_MAX_DIM)
    qb = np.conj(q)
    n = x.size
    h11 = np.linalg.solve(np.eye(n) - a, bform(q, qb))
    h20 = np.linalg.solve(mu * mu * np.eye(n) - a, bform(q, q))
    val = np.vdot(pl, cform(q, q, qb)) + 2.0 * np.vdot(pl, bform(q, h11)) + np.vdot(
        pl, bform(qb, h20))
    return theta, float(0.5 * (np.conj(mu) / abs(mu) * val).real)


# ---------------------------------------------------------------------------- checks
def _number(value: Any, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise TypeError(f"{what} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{what} must be finite, got {value!r}")
    return v


def _prepare(system: Any, param: Any, stop: Any, start: Any, params: Any
             ) -> tuple[Model, str, float, float, np.ndarray]:
    if not isinstance(system, Model):
        raise TypeError("continue_equilibrium takes a dynsys Model (dynsys.ODE or dynsys.Map), "
                        f"got {type(system).__name__}")
    if not system.is_autonomous:
        raise ValueError(f"model {system.name!r} is not autonomous: its equilibria are not "
                         "defined (continue the fixed points of a stroboscopic map instead)")
    if not isinstance(param, str) or param not in system.param_names:
        raise ValueError(f"unknown parameter {param!r} for model {system.name!r}; valid: "
                         f"{', '.join(system.param_names) or '(none)'}")
    if params is not None and isinstance(params, Mapping):
        for k, v in params.items():
            _number(v, f"parameter {k!r}")
    pvec = system.param_vector(params)
    ip = system.param_names.index(param)
    start_v = float(pvec[ip]) if start is None else _number(start, "start")
    stop_v = _number(stop, "stop")
    if stop_v == start_v:
        raise ValueError(f"stop equals start ({start_v:g}): give a range of {param!r} to "
                         "continue over")
    prm = system.parameters[ip]
    prm.check(start_v)
    prm.check(stop_v)
    pvec[ip] = start_v
    return system, param, start_v, stop_v, pvec


def _start_state(model: Model, pvec: np.ndarray, x0: Any) -> np.ndarray:
    if x0 is not None:
        arr = np.asarray(x0, dtype=float) if not isinstance(x0, Mapping) else x0
        if not isinstance(arr, Mapping) and arr.shape != (model.dim,):
            raise ValueError(f"x0 must have shape ({model.dim},) for model {model.name!r} "
                             f"({', '.join(model.state_names)}), got {np.shape(x0)}")
        return model.state_vector(arr)
    from dynsys.analysis.orbits.equilibria import find_equilibria

    res = find_equilibria(model, pvec)
    if not res.equilibria:
        raise ValueError(f"no equilibrium found at the start ({res.message}); pass x0")
    return np.array(res.equilibria[0].point, dtype=float)


# ---------------------------------------------------------------------- special points
def _classify_pair(ev: np.ndarray, is_map: bool) -> tuple[str, dict[str, Any]]:
    """Hopf / NS versus neutral saddle at a zero of the pair test."""
    n = ev.size
    best, bi, bj = math.inf, 0, 1
    for i in range(n):
        for j in range(i + 1, n):
            if is_map:
                v = abs(ev[i] * ev[j] - 1.0) / (1.0 + abs(ev[i] * ev[j]))
            else:
                v = abs(ev[i] + ev[j]) / (1.0 + abs(ev[i]) + abs(ev[j]))
            if v < best:
                best, bi, bj = v, i, j
    a, b = ev[bi], ev[bj]
    scale = 1.0 + abs(a) + abs(b)
    complex_pair = min(abs(a.imag), abs(b.imag)) > _REAL_PAIR_TOL * scale and \
        abs(a - np.conj(b)) <= 1e-5 * scale
    if is_map:
        mu = a if a.imag >= 0 else b
        if complex_pair:
            return "neimark_sacker", {"multiplier": [float(mu.real), float(mu.imag)],
                                      "angle": float(abs(np.angle(mu))),
                                      "modulus": float(abs(mu))}
        return "neutral_saddle", {"multipliers": [float(a.real), float(b.real)]}
    if complex_pair:
        w = float(abs(a.imag))
        return "hopf", {"frequency": w, "period": 2.0 * math.pi / w,
                        "eigenvalue": [float(a.real), w]}
    return "neutral_saddle", {"eigenvalues": [float(a.real), float(b.real)]}


#: On the sparse path a zero of the Hopf test is a Hopf point only if the pair found there has
#: :math:`|\Re\lambda| \le` this times :math:`1 + \omega` (else the test jumped sign where a
#: complex pair split into two real eigenvalues in the right half plane).
_SPARSE_HOPF_TOL = 1e-6


def _special_point(prob: EquilibriumProblem, name: str, ev_u: np.ndarray,
                   tangent: np.ndarray, index: int, converged: bool,
                   meta: Mapping[str, Any]) -> SpecialPoint | None:
    model = prob.model
    x, p = ev_u[:-1].copy(), float(ev_u[-1])
    pv = prob.params_at(p)
    hu = prob.jacobian(ev_u)
    ev = prob.spectrum(ev_u, hu)
    data: dict[str, Any] = {}
    typ = name
    status, message = 0, f"{name} located"
    if name in ("hopf", "neimark_sacker"):
        typ, data = _classify_pair(ev, prob.is_map)
        if prob.sparse and (typ != "hopf" or abs(data["eigenvalue"][0]) > _SPARSE_HOPF_TOL * (
                1.0 + abs(data["frequency"]))):
            return None  # the pair test jumped (a pair split on the real axis): no crossing
        if typ == "hopf":
            try:
                omega, l1 = (_sparse_first_lyapunov(model, x, pv, ev) if prob.sparse
                             else first_lyapunov_coefficient(model, x, pv))
                data["first_lyapunov"] = l1
                data["criticality"] = ("subcritical" if l1 > 0 else "supercritical" if l1 < 0
                                       else "degenerate")
                data["frequency"] = omega
                data["period"] = 2.0 * math.pi / omega
            except (ValueError, np.linalg.LinAlgError) as exc:
                data["first_lyapunov"] = None
                message = f"hopf located; l1 not computed: {exc}"
        if typ == "neimark_sacker":
            try:
                _, d = neimark_sacker_coefficient(model, x, pv)
                data["normal_form_coefficient"] = d
                data["criticality"] = ("supercritical" if d < 0 else "subcritical" if d > 0
                                       else "degenerate")
            except (ValueError, np.linalg.LinAlgError) as exc:
                data["normal_form_coefficient"] = None
                message = f"neimark_sacker located; normal form not computed: {exc}"
        if typ not in ("hopf", "neimark_sacker") or data.get("first_lyapunov",
                                                             data.get("normal_form_coefficient")
                                                             ) is not None:
            message = f"{typ} located"
    elif name == "fold" and prob.sparse:
        data["eigenvector"] = sparse_linear.near_null_vector(hu[:, :prob.n]).tolist()
    elif name == "fold":
        a = hu[:, :prob.n]
        _, _, vt = np.linalg.svd(a)
        data["eigenvector"] = vt[-1].tolist()
        if prob.is_map:
            data["multiplier"] = [1.0, 0.0]
    elif name == "flip":
        k = int(np.argmin(np.abs(ev + 1.0)))
        data["multiplier"] = [float(ev[k].real), float(ev[k].imag)]
        try:
            c = flip_coefficient(model, x, pv)
            data["normal_form_coefficient"] = c
            data["criticality"] = ("supercritical" if c > 0 else "subcritical" if c < 0
                                   else "degenerate")
        except (ValueError, np.linalg.LinAlgError) as exc:
            message = f"flip located; normal form not computed: {exc}"
    elif name == "branch_point":
        data["tangent"] = tangent.tolist()
    if not converged:
        status, message = -1, f"{typ}: location did not converge (point between {index} and " \
                              f"{index + 1})"
    return SpecialPoint(typ, int(index), p, x, model.param_dict(pv), data, status=status,
                        message=message, meta=dict(meta))


# -------------------------------------------------------------------------- entry points
def continue_equilibrium(system: Model, param: str, stop: float, *,
                         start: float | None = None,
                         params: Mapping[str, float] | Sequence[float] | np.ndarray | None = None,
                         x0: Sequence[float] | np.ndarray | Mapping[str, float] | None = None,
                         options: ArclengthOptions | None = None,
                         tests: bool = True, linear_algebra: str = "auto") -> Branch:
    r"""Follow a branch of equilibria (flow) or fixed points (map) from ``start`` to ``stop``.

    Parameters
    ----------
    system
        An autonomous :class:`~dynsys.core.model.Model` (``dynsys.ODE`` or ``dynsys.Map``).
    param
        The parameter to continue.
    stop
        Where to stop; ``stop < start`` runs downward.  The run ends on whichever of
        ``start`` and ``stop`` the branch reaches (a branch that folds back can return
        to ``start``), after ``options.max_points`` points, or on a failure status.
    start
        Starting value of ``param`` (default: its value in ``params``/the defaults).
    params
        Other parameter values (mapping or full vector); defaults from the model.
    x0
        Guess of the equilibrium at ``start`` (corrected by Newton); default: the first
        equilibrium :func:`~dynsys.analysis.orbits.equilibria.find_equilibria` returns (stable
        ones first).  :func:`find_branches` starts from all of them.
    options
        :class:`~dynsys.analysis.continuation.arclength.ArclengthOptions`.
    tests
        Detect and locate special points (fold, Hopf, branch point, neutral saddle; for
        maps fold, flip, Neimark–Sacker).
    linear_algebra
        ``"auto"`` (default), ``"dense"`` or ``"sparse"``
        (:func:`~dynsys.core.sparse_linear.choose_sparse`): ``"auto"`` takes the sparse
        path for a flow of at least
        :data:`~dynsys.core.sparse_linear.SPARSE_MIN_DIM` states whose Jacobian fills
        at most :data:`~dynsys.core.sparse_linear.SPARSE_MAX_DENSITY` of the matrix:
        sparse LU solves of the bordered corrector, stability from the rightmost
        eigenvalues only (:class:`EquilibriumProblem`).  The branch then stores those
        eigenvalues (NaN-padded to the widest set), not the full spectrum; branch points are
        located by the secant on the LU determinant (not the dense minimally augmented
        system), neutral saddles are not reported, and :math:`\ell_1` of a Hopf point uses
        central differences of the sparse Jacobian (:func:`_sparse_first_lyapunov`).

    Returns
    -------
    Branch
        ``kind="equilibrium"``; eigenvalues (flow) or multipliers (map) and stability per
        point; special points ordered along the branch.  ``status``: 0 reached ``start``
        or ``stop``, 1 ``max_points``, 2 closed loop, -1 Newton failed, -2 step underflow.

    Raises
    ------
    ValueError
        Unknown parameter, ``stop == start``, non-finite numbers, ``x0`` of the wrong
        shape, a start that does not converge, a model that is not autonomous.
    TypeError
        A system that is not a Model, a non-numeric value.
    """
    model, param, p0, p1, pvec = _prepare(system, param, stop, start, params)
    x_start = _start_state(model, pvec, x0)
    opt = options if options is not None else ArclengthOptions()
    if not isinstance(opt, ArclengthOptions):
        raise TypeError(f"options must be ArclengthOptions, got {type(opt).__name__}")
    prob = EquilibriumProblem(model, param, pvec, linear_algebra)
    u0 = np.append(x_start, p0)
    lo, hi = min(p0, p1), max(p0, p1)
    try:
        curve = trace(prob.residual, prob.jacobian, u0, direction=1 if p1 > p0 else -1,
                      bounds=[(model.dim, lo, hi)], tests=prob.tests if tests else None,
                      options=opt, corrector=None if prob.sparse else prob.step,
                      branch_test=None if prob.sparse else _BP_TEST,
                      counts=prob.unstable_counts if tests else None)
    except ValueError as exc:
        if "does not converge" in str(exc):
            raise ValueError(f"continue_equilibrium: {exc} (model {model.name!r}, "
                             f"{param} = {p0:g}, x0 = {x_start.tolist()})") from None
        raise
    return _branch(prob, curve, param, pvec, opt)


def _branch(prob: EquilibriumProblem, curve: Curve, param: str, pvec: np.ndarray,
            opt: ArclengthOptions) -> Branch:
    model = prob.model
    n = model.dim
    u = curve.u
    if prob.sparse:
        spectra = [prob.spectrum(row) for row in u]
        eig = np.full((len(spectra), max(s.size for s in spectra)), np.nan + 1j * np.nan)
        for k, s in enumerate(spectra):
            eig[k, :s.size] = s
        prob._spectra.clear()
    else:
        eig = np.linalg.eigvals(prob.state_jacobians(u)).astype(complex).reshape(-1, n)
    growth = np.abs(eig) if prob.is_map else eig.real
    if prob.sparse:
        growth = np.where(np.isnan(growth), -np.inf, growth)  # the padding last
    order = np.argsort(-growth, axis=1, kind="stable")
    eig = np.take_along_axis(eig, order, axis=1)
    stable = (np.abs(eig[:, 0]) < 1.0) if prob.is_map else (eig[:, 0].real < 0.0)
    fixed = {k: v for k, v in model.param_dict(pvec).items() if k != param}
    meta = make_meta("pseudo-arclength continuation (Keller), compiled Jacobian"
                     + (", sparse LU" if prob.sparse else ""),
                     None, model=model.name, parameter=param, fixed=fixed,
                     options=dataclasses.asdict(opt))
    sps = []
    names = prob.test_names
    for ev in curve.events:
        sp = _special_point(prob, names[ev.test], ev.u, ev.tangent, ev.index, ev.converged,
                            {"method": "secant/bisection on arclength", "test": names[ev.test],
                             "parameter": param, "model": model.name})
        if sp is not None:
            sps.append(sp)
    # a fold located at a branch point (a pitchfork seen along its parabola) is the branch
    # point: keep one label, as AUTO does.  A fold in the same step as a branch point is that
    # branch point too (t_p vanishes at the vertex of the parabola; the secant on t_p next to a
    # branch point is ill-conditioned and may end on the crossing branch)
    bps = [sp for sp in sps if sp.type == "branch_point"]
    sps = [sp for sp in sps if not (sp.type == "fold" and any(
        sp.index == b.index or (abs(sp.param - b.param) <= 1e-7 * (1.0 + abs(b.param))
                                and np.allclose(sp.state, b.state, rtol=1e-6, atol=1e-6))
        for b in bps))]
    return Branch("equilibrium", model.kind, param, None, model.state_names, u[:, -1].copy(),
                  None, u[:, :-1].copy(), stable, eig, None, None, tuple(sps), fixed,
                  status=curve.status, message=curve.message, meta=meta)


def find_branches(system: Model, param: str, stop: float, *, start: float | None = None,
                  params: Mapping[str, float] | Sequence[float] | np.ndarray | None = None,
                  options: ArclengthOptions | None = None, tests: bool = True,
                  n_seeds: int = 64, box: Sequence[tuple[float, float]] | None = None,
                  seed: int = 0, linear_algebra: str = "auto") -> tuple[Branch, ...]:
    """Continue every equilibrium :func:`~dynsys.analysis.orbits.equilibria.find_equilibria` finds
    at
    ``start`` (seeds ``n_seeds``, ``box``, ``seed``), each toward ``stop``.

    An equilibrium already reached as the far end of an earlier branch (a branch that
    folded back to ``start``) is not continued twice.  Arguments as for
    :func:`continue_equilibrium`; returns the branches in the order of the equilibria.
    """
    model, param, p0, p1, pvec = _prepare(system, param, stop, start, params)
    from dynsys.analysis.orbits.equilibria import find_equilibria

    res = find_equilibria(model, pvec, n_seeds=n_seeds, box=box, seed=seed)
    if not res.equilibria:
        raise ValueError(f"no equilibrium found at {param} = {p0:g} ({res.message})")
    out: list[Branch] = []
    pmap = model.param_dict(pvec)
    for eq in res.equilibria:
        x = np.asarray(eq.point, dtype=float)
        seen = False
        for b in out:
            if abs(b.param_values[-1] - p0) <= 1e-9 * (1.0 + abs(p0)) and np.allclose(
                    b.states[-1], x, rtol=1e-6, atol=1e-6):
                seen = True
        if not seen:
            out.append(continue_equilibrium(model, param, p1, start=p0, params=pmap, x0=x,
                                            options=options, tests=tests,
                                            linear_algebra=linear_algebra))
    return tuple(out)


def switch_branch(system: Model, point: SpecialPoint, stop: float, *,
                  param: str | None = None, direction: int = 1,
                  options: ArclengthOptions | None = None, tests: bool = True) -> Branch:
    r"""Continue the *other* branch through a branch point, from the point toward ``stop``.

    At a simple branch point :math:`u^*` the Jacobian :math:`H_u` has a two-dimensional null
    space, spanned by the tangent :math:`t_1` of the branch that found it
    (``point.data["tangent"]``) and a second direction :math:`t_2 \perp t_1`.  The first
    point of the new branch solves :math:`H(u) = 0`, :math:`t_2\cdot(u - u^*) = \Delta s`
    (Newton on the bordered system, ``Δs = options.ds``), and :func:`continue_equilibrium`'s
    tracer follows it from there with :math:`t_2` as the initial tangent (Kuznetsov 2004,
    sec. 10.3; Allgower & Georg 2003, ch. 8).  This finds the crossing branch of a
    transcritical or pitchfork bifurcation; the orthogonal direction is exact for a
    pitchfork and a good predictor otherwise.

    Parameters
    ----------
    system
        The model the point was found on.
    point
        A ``"branch_point"`` :class:`~dynsys.analysis.continuation.branch.SpecialPoint` of
        :func:`continue_equilibrium`.
    stop
        The other end of the range (the point's parameter value is the first end).
    param
        The continued parameter (default: recorded in ``point.meta["parameter"]``).
    direction
        ``+1``/``-1``: which half of the new branch, when :math:`t_2` has no parameter
        component to point toward ``stop`` (a pitchfork): the sign of the largest state
        component of :math:`t_2`.
    options, tests
        As for :func:`continue_equilibrium`.

    Raises
    ------
    ValueError
        Not a branch point, an unknown parameter, a bad ``stop``, or a new branch that
        leaves the range at once (choose ``stop`` on the other side of the point).
    """
    if not isinstance(point, SpecialPoint) or point.type != "branch_point":
        raise ValueError("switch_branch needs a 'branch_point' SpecialPoint, got "
                         f"{getattr(point, 'type', type(point).__name__)!r}")
    if direction not in (1, -1):
        raise ValueError(f"direction must be +1 or -1, got {direction!r}")
    name = param if param is not None else point.meta.get("parameter")
    if name is None:
        raise ValueError("the branch point does not record its parameter: pass param=")
    model, name, p0, p1, pvec = _prepare(system, name, stop, float(point.param),
                                         dict(point.params))
    opt = options if options is not None else ArclengthOptions()
    if not isinstance(opt, ArclengthOptions):
        raise TypeError(f"options must be ArclengthOptions, got {type(opt).__name__}")
    prob = EquilibriumProblem(model, name, pvec, "dense")  # the SVDs below are dense
    n = model.dim
    u_star = np.append(np.asarray(point.state, dtype=float), p0)
    if u_star.shape != (n + 1,) or not np.all(np.isfinite(u_star)):
        raise ValueError(f"the branch point's state must be {n} finite numbers")
    hu = prob.jacobian(u_star)
    _, _, vt = np.linalg.svd(hu)
    basis = vt[-2:]                                 # (approximate) 2-D null space
    t1 = np.asarray(point.data.get("tangent", basis[-1]), dtype=float)
    t1 = basis.T @ (basis @ t1)
    t1 /= np.linalg.norm(t1)
    t2 = basis[0] - (basis[0] @ t1) * t1
    t2 = basis[1] - (basis[1] @ t1) * t1 if np.linalg.norm(t2) < 0.5 else t2
    t2 /= np.linalg.norm(t2)
    if abs(t2[-1]) > 1e-6:
        t2 *= np.sign(t2[-1]) * np.sign(p1 - p0)
    else:
        k = int(np.argmax(np.abs(t2[:-1])))
        t2 *= np.sign(t2[k]) * direction
    h = float(opt.ds)
    u = u_star + h * t2
    row = t2
    a = np.empty((n + 1, n + 1))
    rhs = np.empty(n + 1)
    for _ in range(2 * opt.newton_max_iter):
        hv = prob.residual(u)
        rhs[:n] = hv
        rhs[n] = row @ (u - u_star) - h
        if np.max(np.abs(rhs)) <= opt.newton_tol:
            break
        a[:n] = prob.jacobian(u)
        a[n] = row
        try:
            u = u - np.linalg.solve(a, rhs)
        except np.linalg.LinAlgError:
            break
    else:
        u = None  # type: ignore[assignment]
    if u is None or not np.all(np.isfinite(u)) or np.max(np.abs(prob.residual(u))) > \
            opt.newton_tol:
        raise ValueError("switch_branch: no second branch found next to the branch point "
                         f"({name} = {p0:g}); it may not be a simple branch point")
    lo, hi = min(p0, p1), max(p0, p1)
    if not lo <= u[-1] <= hi:
        raise ValueError(f"switch_branch: the other branch leaves [{lo:g}, {hi:g}] toward "
                         f"{name} = {u[-1]:.6g}; give stop on the other side of {p0:g}")
    curve = trace(prob.residual, prob.jacobian, u, tangent=t2, bounds=[(n, lo, hi)],
                  tests=prob.tests if tests else None, options=opt, corrector=prob.step,
                  branch_test=_BP_TEST)
    return _branch(prob, curve, name, pvec, opt)
