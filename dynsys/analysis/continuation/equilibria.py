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

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numba
import numpy as np
from numba import types

from dynsys import _moved
from dynsys.analysis.continuation.arclength import trace
from dynsys.analysis.continuation.branch import Branch, SpecialPoint, branch_from_curve
from dynsys.analysis.continuation.curve import ArclengthOptions, Curve
from dynsys.analysis.continuation.normal_forms import (
    _sparse_first_lyapunov,
    first_lyapunov_coefficient,
    flip_coefficient,
    neimark_sacker_coefficient,
)
from dynsys.analysis.continuation.problem import ContinuationProblem
from dynsys.core import sparse_linear
from dynsys.core.compile import MAT_TYPE, RHS_TYPE
from dynsys.core.jit import Address, fast_entry
from dynsys.core.linalg import _bordered_newton, _bordered_tangent
from dynsys.core.model import Model
from dynsys.core.system import Params

__all__ = ["EquilibriumProblem", "continue_equilibrium"]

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

    The same iteration as ``arclength.ScaledProblem.correct`` followed by the bordered tangent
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
        step = _bordered_newton(a, r, hu, h, tk, row, v)
        if step < 0.0:
            return -1
        if step <= 1e-14:
            hmax = _eval_h_norm(rhs, jac, dfdp, v, p, ip, is_map, h, hu, jb, db)
            if hmax < 0.0:
                return -1
            if hmax <= max(tol, 1e-3 * np.sqrt(tol)):
                its = it
                break
            return -1
    if its < 0:
        return -1
    if not _bordered_tangent(a, hu, tk, t):
        return -2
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

    def step(self, vk: np.ndarray, tk: np.ndarray, ds: float, tol: float, max_iter: int,
             v_pred: np.ndarray | None = None
             ) -> tuple[np.ndarray | None, int, np.ndarray | None, np.ndarray | None]:
        """One compiled predictor-corrector step (the ``corrector`` hook of
        :func:`~dynsys.analysis.continuation.arclength.trace`): ``(v, iterations, H_u(v),
        tangent)``, or ``(None, iterations, None, None)`` when Newton failed; the tangent is
        ``None`` when its bordered system is singular (trace then projects the previous one).
        Newton starts from the tangent predictor ``vk + ds tk`` (``v_pred`` is not used)."""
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
@_moved.renamed(system="model")
def continue_equilibrium(model: Model, param: str, stop: float, *,
                         start: float | None = None,
                         params: Params = None,
                         x0: Sequence[float] | np.ndarray | Mapping[str, float] | None = None,
                         options: ArclengthOptions | None = None,
                         tests: bool = True, linear_algebra: str = "auto") -> Branch:
    r"""Follow a branch of equilibria (flow) or fixed points (map) from ``start`` to ``stop``.

    Parameters
    ----------
    model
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
        :class:`~dynsys.analysis.continuation.curve.ArclengthOptions`.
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
    model, param, p0, p1, pvec = _prepare(model, param, stop, start, params)
    x_start = _start_state(model, pvec, x0)
    opt = options if options is not None else ArclengthOptions()
    if not isinstance(opt, ArclengthOptions):
        raise TypeError(f"options must be ArclengthOptions, got {type(opt).__name__}")
    prob = EquilibriumProblem(model, param, pvec, linear_algebra)
    u0 = np.append(x_start, p0)
    lo, hi = min(p0, p1), max(p0, p1)
    try:
        problem = ContinuationProblem(
            prob.residual, prob.jacobian, tests=prob.tests if tests else None,
            branch_test=None if prob.sparse else _BP_TEST,
            counts=prob.unstable_counts if tests else None,
            corrector=None if prob.sparse else prob.step)
        curve = trace(problem, u0, direction=1 if p1 > p0 else -1,
                      bounds=[(model.dim, lo, hi)], options=opt)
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
    return branch_from_curve(
        "equilibrium", model, param, None, pvec, param_values=u[:, -1].copy(),
        states=u[:, :-1].copy(), stable=stable, eigenvalues=eig, special_points=sps,
        status=curve.status, message=curve.message, options=opt,
        method="pseudo-arclength continuation (Keller), compiled Jacobian"
               + (", sparse LU" if prob.sparse else ""))


