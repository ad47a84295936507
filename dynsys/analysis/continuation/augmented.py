r"""Defining systems of codimension-1 bifurcation curves in two parameters, with their tests.

The curves of :func:`dynsys.analysis.continuation.codim2.continue_bifurcation` are traced as
solutions of minimally augmented systems (Govaerts [1]_; Kuznetsov [2]_ ch. 10):

* ``_Fold`` — :math:`f(x; p) = 0`, :math:`g(x, p) = 0` with :math:`g` the bordered
  determinant of :math:`J` (maps: :math:`J - I`, and for the flip curve :math:`J + I`);
* ``_Hopf`` — :math:`f = 0` and the bordered determinant of :math:`J^2 + \kappa I` with the
  extra unknown :math:`\kappa = \omega^2`;
* ``_NeimarkSacker`` — the same for maps, on :math:`J^2 - 2\nu J + I`,
  :math:`\nu = \cos\theta`.

Each carries the test functions of its codimension-2 points (:data:`FOLD_TESTS`,
:data:`HOPF_TESTS`, :data:`MAP_FOLD_TESTS`, :data:`MAP_FLIP_TESTS`, :data:`NS_TESTS`), whose
zeros the tracer locates.

References
----------
.. [1] W. Govaerts, *Numerical Methods for Bifurcations of Dynamical Equilibria* (SIAM, 2000).
.. [2] Yu. A. Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed. (Springer, 2004).
"""

from __future__ import annotations

import math
from itertools import combinations
from typing import TYPE_CHECKING

import numpy as np

from dynsys.analysis.continuation.normal_forms import (
    MultilinearForms,
    first_lyapunov_on_hopf_curve,
    flip_coefficient,
    neimark_sacker_coefficient,
)

if TYPE_CHECKING:
    from dynsys.core.model import Model


__all__ = ["FOLD_TESTS", "HOPF_TESTS", "MAP_FLIP_TESTS", "MAP_FOLD_TESTS", "NS_TESTS", "PD_TESTS"]

#: The test functions on a fold curve, in order (the special-point types they locate).
FOLD_TESTS = ("bogdanov_takens", "zero_hopf", "cusp")

#: The test functions on a fold curve of map fixed points (a multiplier 1), in order.
MAP_FOLD_TESTS = ("resonance_1_1", "fold_flip", "fold_neimark_sacker", "cusp")

#: The test functions on a flip curve of map fixed points (a multiplier -1), in order.
MAP_FLIP_TESTS = ("resonance_1_2", "fold_flip", "flip_neimark_sacker", "generalized_flip")

#: The test functions on a Neimark–Sacker curve of map fixed points, in order.
NS_TESTS = ("resonance_1_1", "resonance_1_2", "resonance_1_3", "resonance_1_4",
            "fold_neimark_sacker", "flip_neimark_sacker", "chenciner",
            "double_neimark_sacker")

#: The test functions on a Hopf curve, in order.
HOPF_TESTS = ("bogdanov_takens", "zero_hopf", "bautin", "hopf_hopf")

#: The test functions on a period-doubling curve of cycles, in order.
PD_TESTS = ("fold_flip", "resonance_1_2", "flip_neimark_sacker")

#: A located zero is kept when |test| there is at most this fraction of |test| at the
#: neighbouring points (rejects sign changes through a pole).
_ZERO_FRACTION = 1e-2


def _orth(m: np.ndarray) -> np.ndarray:
    """Orthonormal basis of the columns of ``m`` (QR)."""
    return np.linalg.qr(m)[0]


class _Augmented:
    """Common part of the fold and Hopf systems: the model, the parameters, the forms."""

    def __init__(self, model: Model, p: np.ndarray, i1: int, i2: int,
                 forms: MultilinearForms) -> None:
        self.model = model
        self.cm = model.compiled
        self.n = model.dim
        self.p = p.copy()
        self.i1, self.i2 = i1, i2
        self.forms = forms
        self.is_map = model.kind == "map"

    def params(self, a: float, b: float) -> np.ndarray:
        p = self.p.copy()
        p[self.i1] = a
        p[self.i2] = b
        return p

    def h(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """The equilibrium residual: :math:`f` (flows) or :math:`f - x` (maps)."""
        f = self.cm.eval_rhs(0.0, x, p)
        return f - x if self.is_map else f

    def jac(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        """:math:`J = f_x` (for maps not shifted by the identity)."""
        return self.cm.eval_jac(0.0, x, p)

    def hx(self, jac: np.ndarray) -> np.ndarray:
        """The residual's state Jacobian: :math:`J` (flows) or :math:`J - I` (maps)."""
        return jac - np.eye(self.n) if self.is_map else jac

    def fp(self, x: np.ndarray, p: np.ndarray) -> np.ndarray:
        return self.cm.eval_dfdp(0.0, x, p)[:, [self.i1, self.i2]]


def _keep_zero(value: float, g0: float, g1: float) -> bool:
    """A located zero (not a pole): |value| small against the values at the ends."""
    return math.isfinite(value) and abs(value) <= _ZERO_FRACTION * max(abs(g0), abs(g1))


class _Fold(_Augmented):
    r"""Minimally augmented fold or flip system; ``u = (x, alpha, beta)``.

    The bordered system is on :math:`J - \sigma I`: :math:`\sigma = 0` for folds of flows,
    :math:`\sigma = 1` (a multiplier 1) for folds and :math:`\sigma = -1` (a multiplier
    :math:`-1`) for flips of map fixed points; :math:`g_z = -w^{\mathsf T} J_z v` in all
    three cases.
    """

    def __init__(self, model: Model, p: np.ndarray, i1: int, i2: int,
                 forms: MultilinearForms, x0: np.ndarray, sigma: float = 0.0) -> None:
        super().__init__(model, p, i1, i2, forms)
        self.sigma = sigma
        u_, _, vt = np.linalg.svd(self.jac(x0, p) - sigma * np.eye(self.n))
        self.b = u_[:, -1].copy()   # ~ left null vector
        self.c = vt[-1].copy()      # ~ right null vector

    def split(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        n = self.n
        return u[:n], self.params(u[n], u[n + 1])

    def bordered(self, jac: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        n = self.n
        m = np.zeros((n + 1, n + 1))
        m[:n, :n] = jac - self.sigma * np.eye(n)
        m[:n, n] = self.b
        m[n, :n] = self.c
        e = np.zeros(n + 1)
        e[n] = 1.0
        s = np.linalg.solve(m, e)
        st = np.linalg.solve(m.T, e)
        return s[:n], float(s[n]), st[:n]

    def residual(self, u: np.ndarray) -> np.ndarray:
        x, p = self.split(u)
        try:
            _, g, _ = self.bordered(self.jac(x, p))
        except np.linalg.LinAlgError:
            g = float("nan")
        return np.append(self.h(x, p), g)

    def jacobian(self, u: np.ndarray) -> np.ndarray:
        x, p = self.split(u)
        n = self.n
        jac = self.jac(x, p)
        out = np.empty((n + 1, n + 2))
        out[:n, :n] = self.hx(jac)
        out[:n, n:] = self.fp(x, p)
        try:
            v, _, w = self.bordered(jac)
        except np.linalg.LinAlgError:
            out[n] = np.nan
            return out
        out[n, :n] = -w @ self.forms.dJv_dx(x, p, v)
        out[n, n:] = -w @ self.forms.dJv_dp(x, p, v)[:, [self.i1, self.i2]]
        return out

    def null_vectors(self, x: np.ndarray, p: np.ndarray, jac: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
        v, _, w = self.bordered(jac)
        return v / np.linalg.norm(v), w / np.linalg.norm(w)

    @property
    def names(self) -> tuple[str, ...]:
        """The special-point types of :meth:`tests`, in order."""
        if not self.is_map:
            return FOLD_TESTS
        return MAP_FOLD_TESTS if self.sigma > 0 else MAP_FLIP_TESTS

    def tests(self, u: np.ndarray, hu: np.ndarray, t: np.ndarray) -> np.ndarray:
        x, p = self.split(u)
        jac = self.jac(x, p)
        try:
            v, w = self.null_vectors(x, p, jac)
        except np.linalg.LinAlgError:
            return np.full(len(self.names), np.nan)
        self.b, self.c = w.copy(), v.copy()   # borders follow the null vectors
        ev = np.linalg.eigvals(jac)
        if self.is_map:   # the other multipliers: prod (mu + sigma), prod (mu_i mu_j - 1)
            rest = np.delete(ev, int(np.argmin(np.abs(ev - self.sigma))))
            return np.array([w @ v, float(np.prod(rest + self.sigma).real),
                             _pair_product(rest), self._normal_form(x, p, v, w)])
        return np.array([w @ v, _pair_sum_product(ev), w @ self.forms.B(x, p, v, v)])

    def _normal_form(self, x: np.ndarray, p: np.ndarray, v: np.ndarray, w: np.ndarray
                     ) -> float:
        r"""The normal-form test of a map curve: :math:`\hat w\cdot B(\hat v, \hat v)` on
        fold curves (cusp), the flip coefficient :math:`c` of
        :func:`~dynsys.analysis.continuation.normal_forms.flip_coefficient` on flip curves (GPD)."""
        if self.sigma > 0:
            return float(w @ self.forms.B(x, p, v, v))

        try:
            return flip_coefficient(self.model, x, p)
        except np.linalg.LinAlgError:
            return float("nan")


def _pair_sum_product(ev: np.ndarray) -> float:
    r""":math:`\prod_{i<j}(\lambda_i + \lambda_j)` over the eigenvalues but the one nearest 0."""
    return _sum_product(np.delete(ev, int(np.argmin(np.abs(ev)))))


def _sum_product(rest: np.ndarray) -> float:
    r""":math:`\prod_{i<j}(\lambda_i + \lambda_j)` (real for a real matrix's spectrum)."""
    prod = complex(1.0)
    for i, j in combinations(range(rest.size), 2):
        prod *= rest[i] + rest[j]
    return float(prod.real)


class _Hopf(_Augmented):
    """Minimally augmented Hopf system on J^2 + kappa I; ``u = (x, alpha, kappa, beta)``."""

    #: The special-point types of :meth:`tests`, in order.
    names: tuple[str, ...] = HOPF_TESTS

    def __init__(self, model: Model, p: np.ndarray, i1: int, i2: int,
                 forms: MultilinearForms, x0: np.ndarray, kappa0: float) -> None:
        super().__init__(model, p, i1, i2, forms)
        self._set_borders(self.matrix(self.jac(x0, p), kappa0))
        self.pair = ((0, 0), (0, 1))

    @staticmethod
    def coefficients(s: float) -> tuple[float, float, float, float]:
        r""":math:`(c_1, c_0, c_1', c_0')` of :math:`M = J^2 + c_1(s) J + c_0(s) I`
        (here :math:`c_1 = 0`, :math:`c_0 = \kappa`)."""
        return 0.0, s, 0.0, 1.0

    def matrix(self, jac: np.ndarray, s: float) -> np.ndarray:
        c1, c0, _, _ = self.coefficients(s)
        return jac @ jac + c1 * jac + c0 * np.eye(self.n)

    def critical(self, ev: np.ndarray, s: float) -> np.ndarray:
        r"""Indices of the two eigenvalues nearest the roots of
        :math:`\lambda^2 + c_1\lambda + c_0`."""
        c1, c0, _, _ = self.coefficients(s)
        return np.argsort(np.abs(ev * ev + c1 * ev + c0))[:2]

    def _set_borders(self, m0: np.ndarray) -> None:
        u_, _, vt = np.linalg.svd(m0)
        self.B = u_[:, -2:].copy()
        self.C = vt[-2:].T.copy()

    def split(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        n = self.n
        return u[:n], self.params(u[n], u[n + 2]), float(u[n + 1])

    def bordered(self, jac: np.ndarray, kappa: float
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        n = self.n
        m = np.zeros((n + 2, n + 2))
        m[:n, :n] = self.matrix(jac, kappa)
        m[:n, n:] = self.B
        m[n:, :n] = self.C.T
        e = np.zeros((n + 2, 2))
        e[n:] = np.eye(2)
        s = np.linalg.solve(m, e)
        st = np.linalg.solve(m.T, e)
        return s[:n], s[n:], st[:n]

    def residual(self, u: np.ndarray) -> np.ndarray:
        x, p, kappa = self.split(u)
        try:
            _, g, _ = self.bordered(self.jac(x, p), kappa)
            gs = [g[self.pair[0]], g[self.pair[1]]]
        except np.linalg.LinAlgError:
            gs = [np.nan, np.nan]
        return np.concatenate([self.h(x, p), gs])

    def _g_rows(self, x: np.ndarray, p: np.ndarray, kappa: float, jac: np.ndarray
                ) -> np.ndarray:
        r"""Gradients of the four entries of G, ``(2, 2, n + 3)`` in u's order:
        :math:`M_z v = J_z J v + J J_z v + c_1 J_z v`, :math:`M_s v = c_1' J v + c_0' v`."""
        n = self.n
        v, _, w = self.bordered(jac, kappa)
        c1, _, dc1, dc0 = self.coefficients(kappa)
        rows = np.empty((2, 2, n + 3))
        idx = [self.i1, self.i2]
        for j in range(2):
            vj = v[:, j]
            jvj = jac @ vj
            ax, ap = self.forms.dJv_dx(x, p, vj), self.forms.dJv_dp(x, p, vj)
            dx = self.forms.dJv_dx(x, p, jvj) + jac @ ax + c1 * ax
            dp = (self.forms.dJv_dp(x, p, jvj) + jac @ ap + c1 * ap)[:, idx]
            ds = dc1 * jvj + dc0 * vj
            for i in range(2):
                wi = w[:, i]
                rows[i, j, :n] = -wi @ dx
                rows[i, j, n] = -wi @ dp[:, 0]
                rows[i, j, n + 1] = -wi @ ds
                rows[i, j, n + 2] = -wi @ dp[:, 1]
        return rows

    def _f_rows(self, x: np.ndarray, p: np.ndarray, jac: np.ndarray) -> np.ndarray:
        n = self.n
        out = np.zeros((n, n + 3))
        out[:, :n] = self.hx(jac)
        fp = self.fp(x, p)
        out[:, n] = fp[:, 0]
        out[:, n + 2] = fp[:, 1]
        return out

    def jacobian(self, u: np.ndarray) -> np.ndarray:
        x, p, kappa = self.split(u)
        jac = self.jac(x, p)
        top = self._f_rows(x, p, jac)
        try:
            rows = self._g_rows(x, p, kappa, jac)
        except np.linalg.LinAlgError:
            return np.vstack([top, np.full((2, self.n + 3), np.nan)])
        return np.vstack([top, rows[self.pair[0]], rows[self.pair[1]]])

    def choose_pair(self, x: np.ndarray, p: np.ndarray, kappa: float,
                    jac: np.ndarray) -> None:
        """Use the two entries of G that make the Jacobian best conditioned."""
        top = self._f_rows(x, p, jac)
        rows = self._g_rows(x, p, kappa, jac)
        entries = [(0, 0), (0, 1), (1, 0), (1, 1)]
        best, best_s = self.pair, -1.0
        for e1, e2 in combinations(entries, 2):
            s = np.linalg.svd(np.vstack([top, rows[e1], rows[e2]]), compute_uv=False)[-1]
            if s > best_s:
                best, best_s = (e1, e2), s
        self.pair = best

    def tests(self, u: np.ndarray, hu: np.ndarray, t: np.ndarray) -> np.ndarray:
        x, p, kappa = self.split(u)
        jac = self.jac(x, p)
        try:
            v, _, w = self.bordered(jac, kappa)
            self.B, self.C = _orth(w), _orth(v)    # borders follow the null spaces
            self.choose_pair(x, p, kappa, jac)
        except np.linalg.LinAlgError:
            return np.full(len(self.names), np.nan)
        return self.values(x, p, kappa, jac)

    def values(self, x: np.ndarray, p: np.ndarray, kappa: float, jac: np.ndarray
               ) -> np.ndarray:
        """The test functions :attr:`names` at a point of the curve."""
        ev = np.linalg.eigvals(jac)
        l1 = first_lyapunov_on_hopf_curve(self.model, x, p, kappa)
        rest = np.delete(ev, self.critical(ev, kappa))
        return np.array([kappa, float(np.prod(rest).real), l1, _sum_product(rest)])


class _NeimarkSacker(_Hopf):
    r"""Minimally augmented Neimark–Sacker system of map fixed points on
    :math:`M = J^2 - 2\nu J + I`; ``u = (x, alpha, nu, beta)``.

    :math:`M` is singular with a two-dimensional null space exactly when :math:`J` has the
    multipliers :math:`e^{\pm i\theta}`, :math:`\nu = \cos\theta` (:math:`|\nu| < 1`), or
    a real pair :math:`\mu, 1/\mu` with :math:`\nu = (\mu + 1/\mu)/2` (:math:`|\nu| > 1`,
    a neutral saddle); :math:`\partial M/\partial\nu = -2J` (Kuznetsov [2]_ sec. 10.3).
    """

    names = NS_TESTS

    @staticmethod
    def coefficients(s: float) -> tuple[float, float, float, float]:
        return -2.0 * s, 1.0, -2.0, 0.0

    def values(self, x: np.ndarray, p: np.ndarray, kappa: float, jac: np.ndarray
               ) -> np.ndarray:
        r""":data:`NS_TESTS`: :math:`\nu - 1`, :math:`\nu + 1`, :math:`\nu + 1/2`,
        :math:`\nu`, :math:`\prod_i(\mu_i - 1)` and :math:`\prod_i(\mu_i + 1)` over the
        multipliers other than the critical pair, the Chenciner coefficient :math:`d` and
        :math:`\mathrm{Re}\prod_{i<j}(\mu_i\mu_j - 1)` over the same multipliers."""
        ev = np.linalg.eigvals(jac)
        rest = np.delete(ev, self.critical(ev, kappa))
        return np.array([kappa - 1.0, kappa + 1.0, kappa + 0.5, kappa,
                         float(np.prod(rest - 1.0).real), float(np.prod(rest + 1.0).real),
                         self._coefficient(x, p, kappa), _pair_product(rest)])

    def _coefficient(self, x: np.ndarray, p: np.ndarray, nu: float) -> float:
        r"""The Chenciner test: the coefficient :math:`d` of
        :func:`~dynsys.analysis.continuation.normal_forms.neimark_sacker_coefficient` where
        :math:`|\nu| < 1`; NaN on the neutral-saddle part and where it is undefined."""

        if not abs(nu) < 1.0:
            return float("nan")
        try:
            return neimark_sacker_coefficient(self.model, x, p)[1]
        except (ValueError, np.linalg.LinAlgError):
            return float("nan")


def _unit_pair_angle(rest: np.ndarray) -> float | None:
    r"""The argument :math:`\theta \in [0, \pi]` of the pair of ``rest`` nearest to
    :math:`\mu_i\mu_j = 1`, or None when that pair is real (:math:`\mu, 1/\mu`: no
    bifurcation), for the tests :func:`_pair_product` locates."""
    i = min(combinations(range(rest.size), 2),
            key=lambda ij: abs(rest[ij[0]] * rest[ij[1]] - 1.0))[0]
    if abs(float(rest[i].imag)) <= 1e-6 * max(1.0, abs(rest[i])):
        return None
    return abs(float(np.angle(rest[i])))


def _pair_product(rest: np.ndarray) -> float:
    r""":math:`\mathrm{Re}\prod_{i<j}(\mu_i\mu_j - 1)` (1 for fewer than two multipliers)."""
    prod = complex(1.0)
    for i, j in combinations(range(rest.size), 2):
        prod *= rest[i] * rest[j] - 1.0
    return float(prod.real)
