r"""Normal-form coefficients of codimension-1 bifurcations of equilibria and fixed points.

* :func:`first_lyapunov_coefficient` — :math:`\ell_1` at a Hopf point of a flow, Kuznetsov's
  invariant formula ([1]_, sec. 3.5, 5.4 and 10.2)

  .. math::

      \ell_1 = \frac{1}{2\omega}\,\Re\Big[\langle p, C(q,q,\bar q)\rangle
        - 2\langle p, B(q, A^{-1}B(q,\bar q))\rangle
        + \langle p, B(\bar q, (2i\omega I - A)^{-1}B(q,q))\rangle\Big],

  with :math:`Aq = i\omega q`, :math:`A^{\mathsf T}p = -i\omega p`,
  :math:`\langle q, q\rangle = \langle p, q\rangle = 1`, the normalisation of MatCont [2]_;
  :math:`\ell_1 < 0`: supercritical, :math:`\ell_1 > 0`: subcritical;
* :func:`flip_coefficient` and :func:`neimark_sacker_coefficient` — the cubic coefficients of
  the flip and Neimark–Sacker normal forms of a map ([1]_, sec. 5.4, 10.2);
* :class:`MultilinearForms` — the second and third derivatives :math:`B(u, v)`,
  :math:`C(u, v, w)` and the directional derivatives of :math:`J v` from SymPy, memoised per
  model (:func:`multilinear_forms`); above :data:`SYMBOLIC_MAX_DIM` states the forms are
  central differences of the compiled (dense or sparse) Jacobian instead.

The same coefficients are evaluated along two-parameter curves by
:mod:`dynsys.analysis.continuation.codim2`.

References
----------
.. [1] Yu. A. Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed. (Springer,
   2004), sec. 3.5, 5.4, 10.2.
.. [2] A. Dhooge, W. Govaerts, Yu. A. Kuznetsov, "MATCONT: a MATLAB package for numerical
   bifurcation analysis of ODEs", ACM TOMS 29, 141-164 (2003).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from time import perf_counter
from typing import Any

import numpy as np

from dynsys.core import limits, sparse_linear
from dynsys.core.limits import LimitError
from dynsys.core.model import Model

__all__ = ["SYMBOLIC_MAX_DIM", "MultilinearForms", "first_lyapunov_coefficient",
           "first_lyapunov_on_hopf_curve", "flip_coefficient", "multilinear_forms",
           "neimark_sacker_coefficient"]


class MultilinearForms:
    r"""Second and third derivatives of a model's right-hand side, from SymPy, as NumPy callables.

    For the right-hand side :math:`f(x; p)` with Jacobian :math:`J = f_x`:

    * :meth:`dJv_dx` ``(x, p, v)``: :math:`\partial_x (J v)`, shape ``(n, n)``
      (column ``k`` is :math:`J_{x_k} v`);
    * :meth:`dJv_dp` ``(x, p, v)``: :math:`\partial_p (J v)`, shape ``(n, n_params)``;
    * :meth:`B` ``(x, p, u, v)``: :math:`B(u, v)_i = \sum_{jk} \partial^2 f_i/\partial x_j
      \partial x_k\, u_j v_k`;
    * :meth:`C` ``(x, p, u, v, w)``: the third derivative :math:`C(u, v, w)`.

    The vector arguments may be complex.  Non-autonomous models are evaluated at ``t = 0``.

    Raises
    ------
    LimitError
        If the symbolic derivatives take longer than
        :data:`dynsys.core.limits.SYMBOLIC_SECONDS`.
    """

    def __init__(self, model: Model) -> None:
        import sympy as sp

        start = perf_counter()
        n = model.dim
        xs = list(model.state_symbols)
        ps = list(model.param_symbols)
        u = sp.Matrix([sp.Dummy(f"u{i}") for i in range(n)])
        v = sp.Matrix([sp.Dummy(f"v{i}") for i in range(n)])
        w = sp.Matrix([sp.Dummy(f"w{i}") for i in range(n)])

        def check(what: str) -> None:
            if perf_counter() - start > limits.SYMBOLIC_SECONDS:
                raise LimitError(f"model {model.name!r}: the {what} took more than "
                                 f"{limits.SYMBOLIC_SECONDS:g} s "
                                 "(dynsys.core.limits.SYMBOLIC_SECONDS)")

        jv = model.jacobian * v
        check("second derivatives")
        a = jv.jacobian(xs)
        ap = jv.jacobian(ps) if ps else sp.zeros(n, 0)
        check("second derivatives")
        b = (model.jacobian * u).jacobian(xs) * v
        check("second derivatives")
        c = b.jacobian(xs) * w
        check("third derivatives")
        t = model.time
        self.n, self.n_params = n, len(ps)

        def lam(args: list[Any], m: Any) -> Any:
            return sp.lambdify([t, xs, ps, *args], list(m), modules="numpy", cse=True)

        self._a = lam([list(v)], a)
        self._ap = lam([list(v)], ap)
        self._b = lam([list(u), list(v)], b)
        self._c = lam([list(u), list(v), list(w)], c)
        check("lambdified derivatives")

    @staticmethod
    def _arr(vals: list[Any], shape: tuple[int, ...], complex_: bool) -> np.ndarray:
        return np.array(vals, dtype=complex if complex_ else float).reshape(shape)

    def dJv_dx(self, x: np.ndarray, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        """:math:`\\partial_x (J v)`, ``(n, n)``."""
        return self._arr(self._a(0.0, x, p, v), (self.n, self.n), np.iscomplexobj(v))

    def dJv_dp(self, x: np.ndarray, p: np.ndarray, v: np.ndarray) -> np.ndarray:
        """:math:`\\partial_p (J v)`, ``(n, n_params)``."""
        return self._arr(self._ap(0.0, x, p, v), (self.n, self.n_params), np.iscomplexobj(v))

    def B(self, x: np.ndarray, p: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The bilinear form :math:`B(u, v)`, ``(n,)``."""
        cplx = np.iscomplexobj(u) or np.iscomplexobj(v)
        return self._arr(self._b(0.0, x, p, u, v), (self.n,), cplx)

    def C(self, x: np.ndarray, p: np.ndarray, u: np.ndarray, v: np.ndarray,
          w: np.ndarray) -> np.ndarray:
        """The trilinear form :math:`C(u, v, w)`, ``(n,)``."""
        cplx = any(np.iscomplexobj(z) for z in (u, v, w))
        return self._arr(self._c(0.0, x, p, u, v, w), (self.n,), cplx)


_FORMS: dict[int, tuple[Any, MultilinearForms]] = {}


def multilinear_forms(model: Model) -> MultilinearForms:
    """:class:`MultilinearForms` of ``model``, memoised per model object."""
    hit = _FORMS.get(id(model))
    if hit is not None and hit[0] is model:
        return hit[1]
    forms = MultilinearForms(model)
    if len(_FORMS) > 64:
        _FORMS.clear()
    _FORMS[id(model)] = (model, forms)
    return forms


def first_lyapunov_on_hopf_curve(model: Model, x: np.ndarray, p: np.ndarray, kappa: float) -> float:
    r""":math:`\ell_1` at a point of a Hopf curve, whose critical pair is
    :math:`\pm i\sqrt\kappa`
    (:func:`first_lyapunov_coefficient`);
    NaN where :math:`\kappa \le 0`, :math:`J` is singular (a zero-Hopf point) or the value
    is not finite."""
    if not kappa > 0:
        return float("nan")
    try:
        with np.errstate(all="ignore"):
            l1 = first_lyapunov_coefficient(model, x, p, omega=math.sqrt(kappa))[1]
    except (np.linalg.LinAlgError, ValueError):
        return float("nan")
    return l1 if math.isfinite(l1) else float("nan")


#: Up to this dimension the derivative tensors of l1 are symbolic (n^4 third derivatives);
#: above, directional finite differences of the compiled Jacobian.
SYMBOLIC_MAX_DIM = 10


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
    """B(u, v) and C(u, v, w) of f at ``x``: the SymPy forms of :func:`multilinear_forms` when
    ``symbolic``, else :func:`_fd_forms`."""
    if not symbolic:
        return _fd_forms(model, x, pv)
    forms = multilinear_forms(model)

    def bform(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return forms.B(x, pv, u, v)

    def cform(u: np.ndarray, v: np.ndarray, w: np.ndarray) -> np.ndarray:
        return forms.C(x, pv, u, v, w)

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
    :data:`SYMBOLIC_MAX_DIM` states) or from central differences of the compiled Jacobian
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
        method == "auto" and x.size <= SYMBOLIC_MAX_DIM))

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
    bform, cform = _forms(model, x, pv, x.size <= SYMBOLIC_MAX_DIM)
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
    bform, cform = _forms(model, x, pv, x.size <= SYMBOLIC_MAX_DIM)
    qb = np.conj(q)
    n = x.size
    h11 = np.linalg.solve(np.eye(n) - a, bform(q, qb))
    h20 = np.linalg.solve(mu * mu * np.eye(n) - a, bform(q, q))
    val = np.vdot(pl, cform(q, q, qb)) + 2.0 * np.vdot(pl, bform(q, h11)) + np.vdot(
        pl, bform(qb, h20))
    return theta, float(0.5 * (np.conj(mu) / abs(mu) * val).real)
