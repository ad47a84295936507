r"""Two-parameter continuation of fold, Hopf, period-doubling, flip and Neimark–Sacker
bifurcations; codimension-2 points.

A fold (saddle-node) or Hopf point found on a one-parameter branch of equilibria of a flow
:math:`\dot x = f(x; \alpha, \beta)`, or a period doubling (flip) of one of its cycles, or a
fold, flip or Neimark–Sacker point of fixed points of a map, persists along a curve in the
plane of two parameters.
:func:`continue_bifurcation` follows that curve with the pseudo-arclength method of
:mod:`dynsys.analysis.continuation.arclength`, using *minimally augmented systems* (Govaerts [1]_,
Kuznetsov [2]_ sec. 10.2): the bifurcation condition is a scalar (fold, period doubling) or
two scalars (Hopf) obtained from a bordered linear system, so the unknowns are only the state
(the initial point and period for cycles), the parameters and, for Hopf,
:math:`\kappa = \omega^2`.

Fold curves
    Unknowns :math:`(x, \alpha, \beta)`; equations :math:`f = 0`, :math:`g = 0` with

    .. math:: \begin{pmatrix} J & b\\ c^{\mathsf T} & 0\end{pmatrix}
              \begin{pmatrix} v\\ g\end{pmatrix} = \begin{pmatrix}0\\1\end{pmatrix},
              \qquad
              \begin{pmatrix} J & b\\ c^{\mathsf T} & 0\end{pmatrix}^{\mathsf T}
              \begin{pmatrix} w\\ h\end{pmatrix} = \begin{pmatrix}0\\1\end{pmatrix},

    :math:`J = f_x`; :math:`g = 0` exactly when :math:`J` is singular, and
    :math:`g_z = -w^{\mathsf T} J_z v` for every unknown :math:`z`.
Hopf curves
    Unknowns :math:`(x, \alpha, \kappa, \beta)`; equations :math:`f = 0` and two entries of
    the :math:`2\times2` matrix :math:`G` of the bordered system on
    :math:`M = J^2 + \kappa I` ([2]_ sec. 10.2.2):

    .. math:: \begin{pmatrix} J^2 + \kappa I & B\\ C^{\mathsf T} & 0\end{pmatrix}
              \begin{pmatrix} V\\ G\end{pmatrix} = \begin{pmatrix}0\\ I_2\end{pmatrix},
              \qquad G_z = -W^{\mathsf T} M_z V.

    :math:`G = 0` exactly when :math:`J` has eigenvalues :math:`\pm i\sqrt\kappa`
    (:math:`\kappa > 0`: Hopf) or :math:`\pm\sqrt{-\kappa}` (:math:`\kappa < 0`: a neutral
    saddle); the curve passes smoothly through :math:`\kappa = 0`, the Bogdanov–Takens point.
    The two entries used are those that make the Jacobian of the system best conditioned.
Period-doubling curves of cycles
    Unknowns :math:`(x_0, T, \alpha, \beta)`; single shooting
    :math:`\varphi_T(x_0) - x_0 = 0`, the phase condition :math:`f_k(x_0) = 0` and
    :math:`g = 0` from the bordered system on :math:`M + I`, :math:`M = \partial_{x_0}
    \varphi_T(x_0)` the monodromy matrix (:class:`_PeriodDoubling`, Kuznetsov [2]_
    ch. 10):

    .. math:: \begin{pmatrix} M + I & b\\ c^{\mathsf T} & 0\end{pmatrix}
              \begin{pmatrix} v\\ g\end{pmatrix} = \begin{pmatrix}0\\1\end{pmatrix},

    :math:`g = 0` exactly when :math:`M` has the multiplier :math:`-1`; the derivatives of
    :math:`g` are central differences (:data:`PD_DIFFERENCE_STEP`).

Fixed points of maps
    For a map :math:`x \mapsto f(x; \alpha, \beta)` the equations :math:`f = 0` become
    :math:`F = f(x) - x = 0` (:math:`F_x = J - I`, :math:`J = f_x` whose eigenvalues are
    the multipliers :math:`\mu`), and the bordered systems are on (Kuznetsov [2]_
    sec. 10.3):

    * :math:`J - I` (fold, a multiplier 1) and :math:`J + I` (flip, a multiplier
      :math:`-1`): the fold system with :math:`J - \sigma I`, :math:`\sigma = \pm 1`
      (:math:`\sigma = 0` for flows), again :math:`g_z = -w^{\mathsf T} J_z v`;
    * :math:`M = J^2 - 2\nu J + I` (Neimark–Sacker, unknowns
      :math:`(x, \alpha, \nu, \beta)`): singular with a two-dimensional null space exactly
      when :math:`J` has the multipliers :math:`e^{\pm i\theta}`, :math:`\nu = \cos\theta`,
      or a real pair :math:`\mu, 1/\mu` (:math:`|\nu| > 1`, a neutral saddle, the
      continuation past a 1:1 or 1:2 resonance); the Hopf system with
      :math:`M_z = J_z J + J J_z - 2\nu J_z` and :math:`M_\nu = -2J` (MatCont's NS
      continuation of maps, [3]_).

The borders are replaced by the current null vectors at every accepted point (the zero set
of :math:`g`, :math:`G` does not depend on them), as in MatCont and BifurcationKit.

Second and third derivatives of :math:`f` come from SymPy: the directional derivatives
:math:`\partial_x(Jv)`, :math:`\partial_p(Jv)`, :math:`B(u, v)` and :math:`C(u, v, w)` are
differentiated from :attr:`~dynsys.core.model.Model.jacobian` and lambdified to NumPy
(:class:`MultilinearForms`); :math:`f`, :math:`J` and :math:`f_p` are the compiled kernels.

Codimension-2 points (test functions, located by the secant iteration of
:func:`~dynsys.analysis.continuation.arclength.trace`, [2]_ sec. 10.2.2 and 8.1–8.7):

on fold curves
    * Bogdanov–Takens: :math:`\psi_{BT} = \hat w\cdot\hat v` (unit null vectors; a Jordan
      block when they are orthogonal);
    * zero-Hopf: :math:`\psi_{ZH} = \prod_{i<j}(\lambda_i + \lambda_j)` over the eigenvalues
      other than the zero one (a located zero is reported only if the pair is imaginary,
      :math:`\pm i\omega`; a real pair :math:`\pm\lambda` is a neutral saddle);
    * cusp: :math:`\psi_{CP} = \hat w\cdot B(\hat v, \hat v)` (the quadratic coefficient
      of the fold normal form, up to a positive factor).
on Hopf curves
    * Bogdanov–Takens: :math:`\psi_{BT} = \kappa = \omega^2`;
    * zero-Hopf: :math:`\psi_{ZH} = \prod \lambda_i` over the eigenvalues other than the
      critical pair (another zero eigenvalue);
    * Bautin (generalised Hopf): :math:`\psi_{GH} = \ell_1`, the first Lyapunov coefficient
      (:func:`~dynsys.analysis.continuation.equilibria.first_lyapunov_coefficient`), evaluated where
      :math:`\kappa > 0`;
    * double Hopf (``"hopf_hopf"``): :math:`\psi_{HH} = \prod_{i<j}(\lambda_i+\lambda_j)`
      over the eigenvalues other than the critical pair (reported only for a second pair
      :math:`\pm i\omega_2`, ``data["frequency2"]``).

on fold and flip curves of maps
    :data:`MAP_FOLD_TESTS`, :data:`MAP_FLIP_TESTS` (Kuznetsov [2]_ ch. 9 and sec. 10.3,
    MatCont's [3]_ R1, R2, LPPD, LPNS, PDNS, CP, GPD):

    * 1:1 resonance (``"resonance_1_1"``, on fold curves) and 1:2 resonance
      (``"resonance_1_2"``, on flip curves), a double multiplier :math:`\pm 1` with a
      Jordan block: :math:`\hat w\cdot\hat v` of :math:`J \mp I`, as for
      Bogdanov–Takens points;
    * fold-flip (``"fold_flip"``, multipliers :math:`\{1, -1\}`):
      :math:`\prod_i(\mu_i + \sigma)` over the multipliers other than the critical one
      (real: complex pairs contribute :math:`|\mu + \sigma|^2 \ge 0`);
    * fold– and flip–Neimark–Sacker (``"fold_neimark_sacker"`` on fold curves,
      ``"flip_neimark_sacker"`` on flip curves, MatCont's LPNS, PDNS):
      :math:`\mathrm{Re}\prod_{i<j}(\mu_i\mu_j - 1)` over the same multipliers (reported
      only for a complex pair, ``data["angle"]`` :math:`\theta`);
    * cusp (``"cusp"``, CP, on fold curves; [2]_ sec. 9.2):
      :math:`\psi_{CP} = \hat w\cdot B(\hat v, \hat v)`, the quadratic coefficient of
      the fold normal form up to a positive factor, as on fold curves of flows
      (:math:`F = f - x` has the second derivatives of :math:`f`);
    * generalised flip (``"generalized_flip"``, GPD, on flip curves; [2]_ sec. 9.3):
      :math:`\psi_{GPD} = c`, the cubic coefficient of the flip normal form
      :math:`\xi \mapsto -(1 + \beta)\xi + c\,\xi^3` from
      :func:`~dynsys.analysis.continuation.equilibria.flip_coefficient` (it has a pole at a 1:2
      resonance, where :math:`\langle p, q\rangle \to 0`).
on Neimark–Sacker curves of maps (:data:`NS_TESTS`)
    The strong resonances R1–R4, :math:`e^{i\theta}` a root of unity of order 1–4:
    :math:`\nu - 1`, :math:`\nu + 1`, :math:`\nu + 1/2`, :math:`\nu` (``"resonance_1_1"``
    ... ``"resonance_1_4"``; ``data["angle"]`` :math:`= \arccos\nu`), LPNS, PDNS:
    :math:`\prod_i(\mu_i \mp 1)` over the multipliers other than the critical pair, and
    the Chenciner (degenerate Neimark–Sacker) point (``"chenciner"``, CH; [2]_ sec. 9.4):
    :math:`\psi_{CH} = d`, the real part of the cubic normal-form coefficient from
    :func:`~dynsys.analysis.continuation.equilibria.neimark_sacker_coefficient`, evaluated where
    :math:`|\nu| < 1` (NaN on the neutral-saddle part; poles at R1 and R3).  Where
    :math:`d` vanishes identically, as for area-preserving maps (Hénon's :math:`b = -1`),
    its rounding noise changes sign: a located zero whose neighbouring values are below
    :data:`_CH_ROUNDING` (:math:`10^{-10}`) times the size of the cubic terms
    (:func:`_cubic_scale`) is not reported.  The GPD, CP and CH points carry
    ``data["coefficient_neighbours"]``, the test's values at the two curve points around
    the zero (opposite signs), and
    ``data["flip_coefficient"]`` or ``data["ns_coefficient"]`` (GPD, CH) or
    ``data["quadratic_coefficient"]`` (CP) at the located point.  The double
    Neimark–Sacker point (``"double_neimark_sacker"``, MatCont's NSNS, multipliers
    :math:`\{e^{\pm i\theta}, e^{\pm i\theta_2}\}`; [2]_ sec. 9.1):
    :math:`\psi_{NSNS} = \mathrm{Re}\prod_{i<j}(\mu_i\mu_j - 1)` over the multipliers
    other than the critical pair, as for LPNS and PDNS on fold and flip curves (reported
    only for a complex pair, ``data["angle2"]`` :math:`= \theta_2 \in (0, \pi)`; a real
    pair :math:`\mu, 1/\mu` is a neutral saddle, not a bifurcation).

on period-doubling curves of cycles (:data:`PD_TESTS`)
    BifurcationKit's R2, foldFlip and pdNS [4]_, the codimension-2 points of the flip of
    the Poincaré map (Kuznetsov [2]_ ch. 9), with the Floquet multipliers :math:`\mu_i` of
    :math:`M` (periodic QR, :func:`~dynsys.analysis.continuation.cycles.cycle_multipliers`) other
    than
    the trivial one (nearest 1) and the critical one (nearest :math:`-1`):

    * fold-flip (``"fold_flip"``, multipliers :math:`\{1, 1, -1\}`):
      :math:`\psi_{LPPD} = \mathrm{Re}\prod_i(\mu_i - 1)`;
    * strong 1:2 resonance (``"resonance_1_2"``, R2, :math:`\{1, -1, -1\}` with a Jordan
      block): :math:`\psi_{R2} = \hat w\cdot\hat v`, the unit right and left null
      vectors of :math:`M + I` from the bordered system (orthogonal exactly at a Jordan
      block, as for Bogdanov–Takens points on fold curves).  It replaces
      :math:`\prod_i(\mu_i + 1)`, which has the same zero but, the double multiplier
      being defective, an error of order :math:`\sqrt{\varepsilon}` (about
      :math:`10^{-5}` for the shooting's relative error :math:`\varepsilon = 10^{-10}`),
      where :math:`\hat w\cdot\hat v` has one of order :math:`\varepsilon`;
    * flip–Neimark–Sacker (``"flip_neimark_sacker"``, :math:`\{-1, e^{\pm i\theta}\}`):
      :math:`\psi_{PDNS} = \mathrm{Re}\prod_{i<j}(\mu_i\mu_j - 1)` (reported only for a
      complex pair, ``data["angle"]`` :math:`= \theta \in (0, \pi)`; a real pair with
      :math:`\mu_i\mu_j = 1` is not a bifurcation).

The generalised period doubling (GPD, :math:`\{1, -1\}` with a vanishing cubic
coefficient of the flip normal form) is not detected on period-doubling curves of cycles
(on flip curves of maps it is): it needs the normal-form coefficient of the flip on the
period-doubling curve (periodic normalisation, Kuznetsov et al. [5]_), which is not
implemented.

A located zero is reported only where the test is small compared with its values at the
two neighbouring points (a sign change through a pole, e.g. of :math:`\ell_1` at a
zero-Hopf point, is not a zero).

References
----------
.. [1] W. Govaerts, *Numerical Methods for Bifurcations of Dynamical Equilibria* (SIAM,
   2000), ch. 4 (minimally augmented systems for folds and Hopf points).
.. [2] Yu. A. Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed. (Springer, 2004),
   ch. 3 (first Lyapunov coefficient, eq. (3.20)), ch. 8 (codimension-2 bifurcations of
   equilibria), ch. 9 (codimension-2 bifurcations of fixed points of maps: cusp 9.2,
   generalised flip 9.3, Chenciner 9.4, the strong resonances, fold-flip,
   flip–Neimark–Sacker) and ch. 10 (continuation of codimension-1
   bifurcations, test functions).
.. [3] A. Dhooge, W. Govaerts, Yu. A. Kuznetsov, "MATCONT: a MATLAB package for numerical
   bifurcation analysis of ODEs", *ACM Trans. Math. Softw.* 29 (2003) 141-164.
.. [4] R. Veltz, BifurcationKit.jl documentation, "Continuation of Period-doubling (PD)
   bifurcations of periodic orbits" (codimension-2 points R2, foldFlip, pdNS, gpd),
   https://bifurcationkit.github.io/BifurcationKitDocs.jl/stable/PDContinuationPO/
.. [5] Yu. A. Kuznetsov, W. Govaerts, E. J. Doedel, A. Dhooge, "Numerical periodic
   normalization for codim 1 bifurcations of limit cycles", *SIAM J. Numer. Anal.* 43
   (2005) 1407-1435.
"""

from __future__ import annotations

import math
from itertools import combinations
from time import perf_counter
from typing import TYPE_CHECKING, Any

import numpy as np

from dynsys.core import limits
from dynsys.core.limits import LimitError
from dynsys.core.results import make_meta

if TYPE_CHECKING:
    from dynsys.analysis.continuation.arclength import ArclengthOptions, Curve
    from dynsys.analysis.continuation.branch import Branch, SpecialPoint
    from dynsys.core.model import Model

__all__ = ["CURVE_TYPES", "DEFAULT_OPTIONS", "FOLD_TESTS", "HOPF_TESTS", "MAP_FLIP_TESTS",
           "MAP_FOLD_TESTS", "NS_TESTS", "PD_DIFFERENCE_STEP", "PD_OPTIONS", "PD_TESTS",
           "MultilinearForms",
           "continue_bifurcation", "multilinear_forms"]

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

#: The special-point types a two-parameter curve starts from, per model kind.
CURVE_TYPES: dict[str, tuple[str, ...]] = {"ode": ("fold", "hopf", "period_doubling"),
                                           "map": ("fold", "flip", "neimark_sacker")}

#: Default continuation settings of two-parameter curves: smaller steps than for
#: equilibrium branches, since codimension-2 points can lie close together (the two
#: zero-Hopf points of the extended Lorenz-84 fold curve are 5e-4 apart in T).
DEFAULT_OPTIONS: dict[str, float] = {"ds": 1e-3, "ds_max": 1e-2, "ds_min": 1e-9,
                                     "max_points": 2000}

#: Default settings of period-doubling curves of cycles: the period (an unknown) makes the
#: curves long in arclength, and each Newton iteration costs about 2n + 8 integrations of the
#: variational equations, so the steps are larger than for equilibria.
PD_OPTIONS: dict[str, float] = {"ds": 1e-2, "ds_max": 0.1, "ds_min": 1e-9, "max_points": 2000}

#: A located zero is kept when |test| there is at most this fraction of |test| at the
#: neighbouring points (rejects sign changes through a pole).
_ZERO_FRACTION = 1e-2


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


def _hopf_l1(model: Model, x: np.ndarray, p: np.ndarray, kappa: float) -> float:
    r""":math:`\ell_1` at a point of a Hopf curve, whose critical pair is
    :math:`\pm i\sqrt\kappa`
    (:func:`dynsys.analysis.continuation.equilibria.first_lyapunov_coefficient`);
    NaN where :math:`\kappa \le 0`, :math:`J` is singular (a zero-Hopf point) or the value
    is not finite."""
    from dynsys.analysis.continuation.equilibria import first_lyapunov_coefficient

    if not kappa > 0:
        return float("nan")
    try:
        with np.errstate(all="ignore"):
            l1 = first_lyapunov_coefficient(model, x, p, omega=math.sqrt(kappa))[1]
    except (np.linalg.LinAlgError, ValueError):
        return float("nan")
    return l1 if math.isfinite(l1) else float("nan")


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
        :func:`~dynsys.analysis.continuation.equilibria.flip_coefficient` on flip curves (GPD)."""
        if self.sigma > 0:
            return float(w @ self.forms.B(x, p, v, v))
        from dynsys.analysis.continuation.equilibria import flip_coefficient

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
        l1 = _hopf_l1(self.model, x, p, kappa)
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
        :func:`~dynsys.analysis.continuation.equilibria.neimark_sacker_coefficient` where
        :math:`|\nu| < 1`; NaN on the neutral-saddle part and where it is undefined."""
        from dynsys.analysis.continuation.equilibria import neimark_sacker_coefficient

        if not abs(nu) < 1.0:
            return float("nan")
        try:
            return neimark_sacker_coefficient(self.model, x, p)[1]
        except (ValueError, np.linalg.LinAlgError):
            return float("nan")


def _param_name(model: Model, point: Any, param: str | None) -> str:
    """The continued parameter of ``point``'s branch."""
    if param is not None:
        if param not in model.param_names:
            raise ValueError(f"unknown parameter {param!r} of {model.name!r} "
                             f"({', '.join(model.param_names)})")
        return param
    for source in (getattr(point, "meta", {}) or {}, getattr(point, "data", {}) or {}):
        name = source.get("parameter")
        if isinstance(name, str) and name in model.param_names:
            return name
    values = dict(point.params)
    hits = [k for k in model.param_names if k in values and values[k] == point.param]
    if len(hits) == 1:
        return hits[0]
    raise ValueError("cannot tell which parameter the special point was found in: give "
                     "param=NAME")


def _check_inputs(system: Any, point: Any, param2: str, stop2: float
                  ) -> tuple[Model, str, float]:
    from dynsys.core.model import Model

    if not isinstance(system, Model):
        raise TypeError(f"continue_bifurcation needs a dynsys Model, got "
                        f"{type(system).__name__}")
    if not all(hasattr(point, a) for a in ("type", "state", "params", "param")):
        raise TypeError(f"point must be a SpecialPoint, got {type(point).__name__}")
    types = CURVE_TYPES[system.kind]
    if point.type not in types:
        raise ValueError(f"two-parameter curves of a {system.kind} start from a "
                         f"{', '.join(repr(t) for t in types)} point, not {point.type!r}")
    if not isinstance(param2, str) or param2 not in system.param_names:
        raise ValueError(f"unknown parameter {param2!r} of {system.name!r} "
                         f"({', '.join(system.param_names)})")
    if isinstance(stop2, bool) or not isinstance(stop2, int | float | np.integer |
                                                 np.floating) or not math.isfinite(stop2):
        raise ValueError(f"stop2 must be a finite number, got {stop2!r}")
    return system, param2, float(stop2)


def continue_bifurcation(system: Model, point: SpecialPoint, param2: str, stop2: float, *,
                         stop: float | tuple[float, float] | None = None,
                         param: str | None = None,
                         options: ArclengthOptions | None = None,
                         tests: bool = True) -> Branch:
    r"""Follow a fold or Hopf point of equilibria, a period doubling of cycles, or a fold,
    flip or Neimark–Sacker point of map fixed points, in two parameters.

    Parameters
    ----------
    system
        A :class:`~dynsys.core.model.Model`, a flow or a map.
    point
        For a flow a ``"fold"``, ``"hopf"`` or ``"period_doubling"``, for a map a
        ``"fold"``, ``"flip"`` or ``"neimark_sacker"``
        :class:`~dynsys.analysis.continuation.branch.SpecialPoint` (:data:`CURVE_TYPES`; from
        :func:`~dynsys.analysis.continuation.equilibria.continue_equilibrium` or
        :func:`~dynsys.analysis.continuation.cycles.continue_cycle`, or built by hand: its
        ``state``,
        ``params`` and ``param`` need only be close; the start is corrected with ``param2``
        fixed).  For a Hopf point ``data["frequency"]`` is used if present, else the
        eigenvalue pair nearest the imaginary axis.  A period doubling needs
        ``data["period"]`` (and optionally ``data["phase"]``, the index of the state whose
        derivative vanishes at ``state``; default the smallest component of :math:`f`).
        For a Neimark–Sacker point ``data["angle"]`` :math:`\theta` is used if present,
        else the complex multiplier pair nearest the unit circle.
    param2
        The second parameter.
    stop2
        The curve is followed from ``point.params[param2]`` toward ``stop2`` and stops
        there (the last point on it).  It may fold back in ``param2``; it is followed.
    stop
        Optional bound on the first parameter: a value (the interval between the start
        and it) or ``(lo, hi)``.
    param
        The first parameter; default ``point.meta["parameter"]`` (or ``data``), else the
        one parameter whose value equals ``point.param``.
    options
        :class:`~dynsys.analysis.continuation.arclength.ArclengthOptions`; default
        :data:`DEFAULT_OPTIONS` (:data:`PD_OPTIONS` for period doubling).
    tests
        Detect and locate the codimension-2 points (:data:`FOLD_TESTS`,
        :data:`HOPF_TESTS`, :data:`PD_TESTS`, :data:`MAP_FOLD_TESTS`,
        :data:`MAP_FLIP_TESTS`, :data:`NS_TESTS`).

    Returns
    -------
    Branch
        ``kind`` ``point.type`` (``"fold"``, ``"hopf"``, ``"period_doubling"``,
        ``"flip"``, ``"neimark_sacker"``),
        ``parameter``/``parameter2``, their values, the states, the eigenvalues of
        :math:`J` (sorted by decreasing real part; for period doubling the Floquet
        multipliers by decreasing modulus, and ``period``; for maps the multipliers of
        :math:`J` by decreasing modulus) and ``stable`` (all eigenvalues but the critical
        one or pair in the open left half plane; all multipliers but the trivial and the
        critical one, for maps all but the critical one or pair, inside the unit
        circle).  Special points: ``"bogdanov_takens"``, ``"zero_hopf"``, ``"cusp"`` (fold curves),
        ``"bogdanov_takens"``, ``"zero_hopf"``, ``"bautin"``, ``"hopf_hopf"`` (Hopf
        curves), ``"fold_flip"``, ``"resonance_1_2"``, ``"flip_neimark_sacker"``
        (period-doubling curves; the generalised period doubling is not detected),
        ``"resonance_1_1"``, ``"fold_flip"``, ``"fold_neimark_sacker"`` (map fold
        curves), ``"resonance_1_2"``, ``"fold_flip"``, ``"flip_neimark_sacker"`` (flip
        curves), ``"resonance_1_1"`` ... ``"resonance_1_4"``, ``"fold_neimark_sacker"``,
        ``"flip_neimark_sacker"`` (Neimark–Sacker curves; ``data["angle"]``), each
        with ``params`` (both parameters) and ``data`` (``param2``, ``test`` (the test
        function there); ``frequency`` for zero-Hopf points and points on Hopf curves,
        ``first_lyapunov`` there, ``frequency2`` at double-Hopf points; ``period`` and
        ``multipliers`` (``[re, im]`` pairs) on period-doubling curves, ``angle``
        :math:`\theta` of the pair :math:`e^{\pm i\theta}` at flip–Neimark–Sacker
        points).  ``meta["frequency"]`` holds :math:`\omega = \sqrt\kappa` along a Hopf
        curve (NaN on its neutral-saddle part), ``meta["angle"]`` :math:`\theta =
        \arccos\nu` along a Neimark–Sacker curve (NaN where :math:`|\nu| > 1`).  On map
        curves the special points carry ``multipliers`` instead of ``eigenvalues``.

    Raises
    ------
    TypeError, ValueError
        Not a :class:`~dynsys.core.model.Model`, a point type not in
        :data:`CURVE_TYPES` for the model's kind, unknown parameters,
        ``param2`` equal to the first parameter, ``stop2`` equal to the start, or a start
        that does not converge.
    """
    from dynsys.analysis.continuation.arclength import ArclengthOptions, trace

    model, param2, stop2 = _check_inputs(system, point, param2, stop2)
    p1 = _param_name(model, point, param)
    if p1 == param2:
        raise ValueError(f"param2 must differ from the continued parameter {p1!r}")
    p = model.param_vector(dict(point.params))
    i1, i2 = model.param_names.index(p1), model.param_names.index(param2)
    p[i1] = float(point.param)
    b0 = float(p[i2])
    if stop2 == b0:
        raise ValueError(f"stop2 = {stop2:g} is the start value of {param2!r}: nothing to do")
    x0 = np.asarray(point.state, dtype=float).reshape(-1)
    if x0.shape != (model.dim,) or not np.all(np.isfinite(x0)):
        raise ValueError(f"point.state must be {model.dim} finite numbers")
    if options is None:
        options = ArclengthOptions(**(PD_OPTIONS if point.type == "period_doubling"
                                      else DEFAULT_OPTIONS))
    if point.type == "period_doubling":
        return _continue_period_doubling(model, point, p, p1, param2, b0, stop2, stop,
                                         options, tests)
    forms = multilinear_forms(model)
    n = model.dim
    if point.type in ("fold", "flip"):
        sigma = 0.0 if model.kind == "ode" else (1.0 if point.type == "fold" else -1.0)
        aug: _Fold | _Hopf = _Fold(model, p, i1, i2, forms, x0, sigma)
        u0 = np.concatenate([x0, [p[i1], b0]])
    elif point.type == "neimark_sacker":
        nu0 = _start_nu(model, point, x0, p)
        aug = _NeimarkSacker(model, p, i1, i2, forms, x0, nu0)
        u0 = np.concatenate([x0, [p[i1], nu0, b0]])
    else:
        kappa0 = _start_kappa(model, point, x0, p)
        aug = _Hopf(model, p, i1, i2, forms, x0, kappa0)
        u0 = np.concatenate([x0, [p[i1], kappa0, b0]])
    last = u0.size - 1
    bounds = [(last, min(b0, stop2), max(b0, stop2))]
    if stop is not None:
        lo, hi = (sorted((float(point.param), float(stop))) if np.isscalar(stop)
                  else sorted(float(s) for s in stop))  # type: ignore[union-attr]
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo == hi:
            raise ValueError(f"stop must bound an interval of {p1!r}, got {stop!r}")
        bounds.append((n, lo, hi))
    if isinstance(aug, _Hopf):   # choose the entries of G at the start
        aug.choose_pair(x0, p, float(u0[n + 1]), aug.jac(x0, p))
    curve = trace(aug.residual, aug.jacobian, u0, direction=1 if stop2 > b0 else -1,
                  bounds=bounds, tests=aug.tests if tests else None, locate=tests,
                  options=options)
    return _branch(model, aug, point.type, p1, param2, curve, options)


def _start_kappa(model: Model, point: Any, x0: np.ndarray, p: np.ndarray) -> float:
    omega = (getattr(point, "data", {}) or {}).get("frequency")
    if isinstance(omega, int | float) and math.isfinite(omega) and omega > 0:
        return float(omega) ** 2
    ev = np.linalg.eigvals(model.compiled.eval_jac(0.0, x0, p))
    cand = ev[ev.imag > 0]
    if cand.size == 0:
        raise ValueError("the Hopf point has no complex eigenvalue pair: give "
                         "data['frequency']")
    return float(cand[int(np.argmin(np.abs(cand.real)))].imag) ** 2


def _start_nu(model: Model, point: Any, x0: np.ndarray, p: np.ndarray) -> float:
    r""":math:`\nu_0 = \cos\theta` of a Neimark–Sacker point: ``data["angle"]`` if given,
    else the real part of the complex multiplier nearest the unit circle."""
    theta = (getattr(point, "data", {}) or {}).get("angle")
    if isinstance(theta, int | float) and math.isfinite(theta):
        return math.cos(float(theta))
    ev = np.linalg.eigvals(model.compiled.eval_jac(0.0, x0, p))
    cand = ev[ev.imag > 0]
    if cand.size == 0:
        raise ValueError("the Neimark-Sacker point has no complex multiplier pair: give "
                         "data['angle']")
    return float(cand[int(np.argmin(np.abs(np.abs(cand) - 1.0)))].real)


#: The meta description of each curve kind.
_DESCRIPTIONS = {"fold": "fold system", "hopf": "Hopf system on J^2 + kappa I",
                 "flip": "flip system on J + I",
                 "neimark_sacker": "Neimark-Sacker system on J^2 - 2 nu J + I"}


def _critical(aug: _Fold | _Hopf, ev: np.ndarray, u: np.ndarray) -> np.ndarray:
    """Indices of the critical eigenvalue (fold, flip) or pair (Hopf, Neimark–Sacker) at a
    point ``u`` of the curve."""
    if isinstance(aug, _Hopf):
        return aug.critical(ev, float(u[aug.n + 1]))
    return np.array([int(np.argmin(np.abs(ev - aug.sigma)))])


def _branch(model: Model, aug: _Fold | _Hopf, kind: str, p1: str, p2: str, curve: Curve,
            options: ArclengthOptions) -> Branch:
    from dataclasses import asdict

    from dynsys.analysis.continuation.branch import Branch, SpecialPoint

    n = model.dim
    u = curve.u
    states = u[:, :n].copy()
    a, b = u[:, n].copy(), u[:, -1].copy()
    eig = np.empty((len(u), n), dtype=complex)
    stable = np.empty(len(u), dtype=bool)
    for k in range(len(u)):
        ev = np.linalg.eigvals(aug.jac(states[k], aug.params(a[k], b[k])))
        ev = ev[np.lexsort((-ev.imag, -(np.abs(ev) if aug.is_map else ev.real)))]
        eig[k] = ev
        rest = np.delete(ev, _critical(aug, ev, u[k]))
        stable[k] = bool(np.all(np.abs(rest) < 1.0) if aug.is_map else np.all(rest.real < 0))
    specials = []
    for ev_ in curve.events:
        sp = _special(model, aug, kind, aug.names[ev_.test], ev_, curve, p1, p2,
                      SpecialPoint)
        if sp is not None:
            specials.append(sp)
    fixed = {k: float(v) for k, v in zip(model.param_names, aug.p)
             if k not in (p1, p2)}
    extra: dict[str, Any] = {}
    if kind == "hopf":
        extra["frequency"] = [math.sqrt(k) if k > 0 else float("nan")
                              for k in u[:, n + 1].tolist()]
    elif kind == "neimark_sacker":
        extra["angle"] = [math.acos(k) if abs(k) <= 1 else float("nan")
                          for k in u[:, n + 1].tolist()]
    meta = make_meta(
        "pseudo-arclength continuation of the minimally augmented " + _DESCRIPTIONS[kind],
        {**fixed}, model=model.name, parameter=p1, parameter2=p2,
        options=asdict(options), **extra)
    message = curve.message.replace("bound: parameter =", f"bound: {p2} =").replace(
        f"bound: component {n} =", f"bound: {p1} =")
    return Branch(kind, model.kind, p1, p2, tuple(model.state_names), a, b, states, stable,
                  eig, None, None, tuple(specials), fixed, status=int(curve.status),
                  message=message, meta=meta)


#: A located Chenciner zero whose neighbouring values of :math:`d` are at most this
#: multiple of :func:`_cubic_scale` is rounding noise of an identically vanishing
#: :math:`d`: on the Neimark–Sacker curve :math:`b = -1` of the Hénon map (area-preserving
#: there, so :math:`d \equiv 0`) 126 such sign changes have neighbours
#: :math:`|d| \le 6.4\cdot10^{-14}\,S`; a genuine zero is missed only if
#: :math:`|d| \le 10^{-10} S` at both ends of the step across it.
_CH_ROUNDING = 1e-10


def _cubic_scale(aug: _Hopf, x: np.ndarray, p: np.ndarray, nu: float) -> float:
    r""":math:`S = \max_{ij}\lVert B(e_i, e_j)\rVert^2 + \max_{ijk}\lVert C(e_i, e_j,
    e_k)\rVert` over an orthonormal basis :math:`e_1, e_2` of the critical null space of
    :math:`J^2 - 2\nu J + I`: the size of the terms of the cubic normal-form coefficient,
    so that the rounding error of :math:`d` is of order :math:`\epsilon S`."""
    e = _orth(aug.bordered(aug.jac(x, p), nu)[0])
    idx = range(e.shape[1])
    b2 = max(float(np.linalg.norm(aug.forms.B(x, p, e[:, i], e[:, j]))) ** 2
             for i in idx for j in idx)
    c = max(float(np.linalg.norm(aug.forms.C(x, p, e[:, i], e[:, j], e[:, k])))
            for i in idx for j in idx for k in idx)
    return b2 + c


def _special(model: Model, aug: _Fold | _Hopf, kind: str, typ: str, event: Any,
             curve: Curve, p1: str, p2: str, cls: Any) -> Any:
    """The SpecialPoint of a located event, or None if it is not a genuine zero."""
    n = model.dim
    u = event.u
    x = u[:n]
    a, b = float(u[n]), float(u[-1])
    p = aug.params(a, b)
    jac = aug.jac(x, p)
    ev = np.linalg.eigvals(jac)
    k = event.index
    g0, g1 = curve.tests[k, event.test], curve.tests[min(k + 1, len(curve.u) - 1), event.test]
    value = float(aug.tests(u, np.empty(0), event.tangent)[event.test])
    if not _keep_zero(value, g0, g1):
        return None
    if (typ == "chenciner" and isinstance(aug, _Hopf) and max(abs(g0), abs(g1))
            <= _CH_ROUNDING * _cubic_scale(aug, x, p, float(u[n + 1]))):
        return None   # d vanishes identically to rounding (e.g. an area-preserving map)
    data: dict[str, Any] = {"param2": b, "test": value}
    if (kind, typ) in (("fold", "zero_hopf"), ("hopf", "hopf_hopf")):
        rest = np.delete(ev, _critical(aug, ev, u))
        i, j = min(combinations(range(rest.size), 2),
                   key=lambda ij: abs(rest[ij[0]] + rest[ij[1]]))
        omega = abs(float(rest[i].imag))
        if omega <= 1e-6 * max(1.0, float(np.max(np.abs(ev)))):
            return None   # a real pair +-lambda: a neutral saddle, not a Hopf pair
        data["frequency" if kind == "fold" else "frequency2"] = omega
    if kind == "hopf":
        kappa = float(u[n + 1])
        data["frequency"] = math.sqrt(kappa) if kappa > 0 else 0.0
        if typ == "bautin":
            data["first_lyapunov"] = value
    if kind == "fold" and typ == "cusp":
        data["quadratic_coefficient"] = value
    if typ in ("generalized_flip", "chenciner"):
        data["flip_coefficient" if kind == "flip" else "ns_coefficient"] = value
    if aug.is_map and typ in ("cusp", "generalized_flip", "chenciner"):
        data["coefficient_neighbours"] = [float(g0), float(g1)]
    if kind == "neimark_sacker":
        nu = float(u[n + 1])
        data["angle"] = math.acos(max(-1.0, min(1.0, nu)))
    if aug.is_map and (typ == "double_neimark_sacker" if kind == "neimark_sacker"
                       else typ.endswith("neimark_sacker")):   # a pair mu_i mu_j = 1
        angle = _unit_pair_angle(np.delete(ev, _critical(aug, ev, u)))
        if angle is None:
            return None   # a real pair with mu_i mu_j = 1: no bifurcation
        data["angle2" if kind == "neimark_sacker" else "angle"] = angle
    data["multipliers" if aug.is_map else "eigenvalues"] = [[float(z.real), float(z.imag)]
                                                            for z in ev]
    params = dict(zip(model.param_names, (float(v) for v in p)))
    return cls(typ, int(k), a, x.copy(), params, data,
               status=0 if event.converged else -1,
               message=f"{typ} on the {kind} curve" + ("" if event.converged else
                                                        " (location did not converge)"),
               meta=make_meta("zero of a test function, secant on the arclength",
                              parameter=p1, parameter2=p2, curve=kind))


# ------------------------------------------------------------- period doubling of cycles
#: Relative step of the central differences of the period-doubling test function in the
#: Newton Jacobian: truncation ~ h^2 and integration noise ~ rtol / h (rtol = 1e-10) are
#: both ~1e-10..1e-5 relative; only Newton's rate depends on it, the residual is exact.
PD_DIFFERENCE_STEP = 1e-5


class _PeriodDoubling:
    r"""Single shooting with a period-doubling condition; ``u = (x0, T, alpha, beta)``.

    Equations: :math:`\varphi_T(x_0) - x_0 = 0`, :math:`f_k(x_0) = 0` (phase) and
    :math:`g = 0` from the bordered system on :math:`M + I` (:math:`M` the monodromy
    matrix): a Floquet multiplier :math:`-1`.
    """

    def __init__(self, model: Model, p: np.ndarray, p1: str, p2: str, phase: int,
                 rtol: float, atol: float) -> None:
        self.model = model
        self.n = model.dim
        self.p = p.copy()
        self.p1, self.p2 = p1, p2
        self.i1, self.i2 = model.param_names.index(p1), model.param_names.index(p2)
        self.phase = phase
        self.rtol, self.atol = rtol, atol
        self.b = np.zeros(self.n)
        self.c = np.zeros(self.n)
        self._last: tuple[bytes, Any] | None = None

    def params(self, a: float, b: float) -> np.ndarray:
        p = self.p.copy()
        p[self.i1] = a
        p[self.i2] = b
        return p

    def _shoot(self, u: np.ndarray, which: str) -> Any:
        from dynsys.analysis.orbits.shooting import MultipleShooting

        n = self.n
        key = u.tobytes() + which.encode()
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        pv = self.params(u[n + 1], u[n + 2])
        name, value = (self.p1, u[n + 1]) if which == "1" else (self.p2, u[n + 2])
        sh = MultipleShooting(self.model, name, pv, 1, self.phase, rtol=self.rtol,
                              atol=self.atol)
        ev = sh.evaluate(np.concatenate([u[:n + 1], [value]]))
        self._last = (key, ev)
        return ev

    def monodromy(self, u: np.ndarray) -> np.ndarray:
        ev = self._shoot(u, "1")
        return ev.blocks[0] if ev.blocks else np.full((self.n, self.n), np.nan)

    def set_borders(self, mono: np.ndarray) -> None:
        u_, _, vt = np.linalg.svd(mono + np.eye(self.n))
        self.b, self.c = u_[:, -1].copy(), vt[-1].copy()

    def bordered(self, mono: np.ndarray) -> tuple[np.ndarray, float, np.ndarray]:
        n = self.n
        m = np.zeros((n + 1, n + 1))
        m[:n, :n] = mono + np.eye(n)
        m[:n, n] = self.b
        m[n, :n] = self.c
        e = np.zeros(n + 1)
        e[n] = 1.0
        s = np.linalg.solve(m, e)
        return s[:n], float(s[n]), np.linalg.solve(m.T, e)[:n]

    def _g(self, u: np.ndarray) -> float:
        mono = self.monodromy(u)
        if not np.all(np.isfinite(mono)):
            return float("nan")
        try:
            return self.bordered(mono)[1]
        except np.linalg.LinAlgError:
            return float("nan")

    def residual(self, u: np.ndarray) -> np.ndarray:
        ev = self._shoot(u, "1")
        return np.append(ev.residual, self._g(u))

    def jacobian(self, u: np.ndarray) -> np.ndarray:
        n = self.n
        e1 = self._shoot(u, "1")
        out = np.empty((n + 2, n + 3))
        out[:n + 1, :n + 2] = e1.jacobian
        out[:n + 1, n + 2] = self._shoot(u, "2").jacobian[:, -1]
        for k in range(n + 3):
            h = PD_DIFFERENCE_STEP * (1.0 + abs(u[k]))
            up, um = u.copy(), u.copy()
            up[k] += h
            um[k] -= h
            out[n + 1, k] = (self._g(up) - self._g(um)) / (2.0 * h)
        return out

    def tests(self, u: np.ndarray, hu: np.ndarray, t: np.ndarray) -> np.ndarray:
        r""":data:`PD_TESTS` at ``u`` (module text); the borders follow the null vectors.

        ``(Re prod (mu_i - 1), w.v, Re prod_{i<j} (mu_i mu_j - 1))`` over the multipliers
        other than the trivial and the critical one; NaN where the monodromy matrix or the
        bordered solve fails.
        """
        from dynsys.analysis.continuation.cycles import cycle_multipliers

        mono = self.monodromy(u)
        nan = np.full(len(PD_TESTS), np.nan)
        if not np.all(np.isfinite(mono)):
            return nan
        try:
            v, _, w = self.bordered(mono)
        except np.linalg.LinAlgError:
            return nan
        v, w = v / np.linalg.norm(v), w / np.linalg.norm(w)
        self.b, self.c = w.copy(), v.copy()   # borders follow the null vectors
        rest = _pd_rest(cycle_multipliers([mono]))
        return np.array([float(np.prod(rest - 1.0).real), float(w @ v),
                         _pair_product(rest)])


def _pd_rest(mu: np.ndarray) -> np.ndarray:
    """The multipliers without the trivial one (nearest 1) and the critical one (nearest -1)."""
    rest = np.delete(mu, int(np.argmin(np.abs(mu - 1.0))))
    return np.delete(rest, int(np.argmin(np.abs(rest + 1.0))))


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


def _continue_period_doubling(model: Model, point: Any, p: np.ndarray, p1: str, p2: str,
                              b0: float, stop2: float, stop: Any,
                              options: ArclengthOptions, tests: bool) -> Branch:
    """Two-parameter curve of a period doubling of cycles (single shooting)."""
    from dataclasses import asdict

    from dynsys.analysis.continuation.arclength import trace
    from dynsys.analysis.continuation.branch import Branch, SpecialPoint
    from dynsys.analysis.continuation.cycles import cycle_multipliers

    n = model.dim
    data = dict(getattr(point, "data", {}) or {})
    T = data.get("period")
    if not (isinstance(T, int | float) and math.isfinite(T) and T > 0):
        raise ValueError("a period_doubling point needs data['period'] > 0")
    x0 = np.asarray(point.state, dtype=float).reshape(-1)
    if x0.shape != (n,) or not np.all(np.isfinite(x0)):
        raise ValueError(f"point.state must be {n} finite numbers")
    f0 = np.abs(model.compiled.eval_rhs(0.0, x0, p))
    phase = int(data.get("phase", int(np.argmin(f0))))
    i1 = model.param_names.index(p1)
    pd = _PeriodDoubling(model, p, p1, p2, phase, rtol=1e-10, atol=1e-12)
    u0 = np.concatenate([x0, [float(T), p[i1], b0]])
    pd.set_borders(pd.monodromy(u0))
    last = u0.size - 1
    bounds = [(last, min(b0, stop2), max(b0, stop2))]
    if stop is not None:
        lo, hi = (sorted((float(point.param), float(stop))) if np.isscalar(stop)
                  else sorted(float(s) for s in stop))
        bounds.append((n + 1, lo, hi))
    # the tests run even without detection: they keep the borders on the null vectors
    curve = trace(pd.residual, pd.jacobian, u0, direction=1 if stop2 > b0 else -1,
                  bounds=bounds, tests=pd.tests, locate=tests, options=options)
    u = curve.u
    mults = np.empty((len(u), n), dtype=complex)
    stable = np.empty(len(u), dtype=bool)
    for k in range(len(u)):
        ev = pd._shoot(u[k], "1")
        mu = cycle_multipliers(list(ev.blocks)) if ev.blocks else np.full(n, np.nan + 0j)
        mults[k] = mu
        stable[k] = bool(np.all(np.abs(_pd_rest(mu)) < 1.0))
    specials = []
    for event in curve.events if tests else ():
        sp = _pd_special(model, pd, event, curve, SpecialPoint)
        if sp is not None:
            specials.append(sp)
    fixed = {k: float(v) for k, v in zip(model.param_names, p) if k not in (p1, p2)}
    message = curve.message.replace("bound: parameter =", f"bound: {p2} =").replace(
        f"bound: component {n + 1} =", f"bound: {p1} =")
    meta = make_meta("pseudo-arclength continuation of single shooting with a minimally "
                     "augmented period-doubling condition on M + I", dict(fixed),
                     model=model.name, parameter=p1, parameter2=p2, phase=phase,
                     options=asdict(options), difference_step=PD_DIFFERENCE_STEP)
    return Branch("period_doubling", model.kind, p1, p2, tuple(model.state_names),
                  u[:, n + 1].copy(), u[:, -1].copy(), u[:, :n].copy(), stable, mults,
                  u[:, n].copy(), None, tuple(specials), fixed, status=int(curve.status),
                  message=message, meta=meta)


def _pd_special(model: Model, pd: _PeriodDoubling, event: Any, curve: Curve,
                cls: Any) -> Any:
    """The SpecialPoint of a located zero of a :data:`PD_TESTS` test, or None."""
    from dynsys.analysis.continuation.cycles import cycle_multipliers

    n = model.dim
    u = event.u
    typ = PD_TESTS[event.test]
    k = event.index
    g0, g1 = curve.tests[k, event.test], curve.tests[min(k + 1, len(curve.u) - 1), event.test]
    value = float(pd.tests(u, np.empty(0), event.tangent)[event.test])
    if not _keep_zero(value, g0, g1):
        return None
    mu = cycle_multipliers([pd.monodromy(u)])
    a, b, period = float(u[n + 1]), float(u[-1]), float(u[n])
    data: dict[str, Any] = {"param2": b, "period": period, "test": value}
    if typ == "flip_neimark_sacker":
        angle = _unit_pair_angle(_pd_rest(mu))
        if angle is None:
            return None   # a real pair with mu_i mu_j = 1: no bifurcation
        data["angle"] = angle
    data["multipliers"] = [[float(z.real), float(z.imag)] for z in mu]
    p = pd.params(a, b)
    params = dict(zip(model.param_names, (float(v) for v in p)))
    return cls(typ, int(k), a, u[:n].copy(), params, data,
               status=0 if event.converged else -1,
               message=f"{typ} on the period_doubling curve" + (
                   "" if event.converged else " (location did not converge)"),
               meta=make_meta("zero of a test function, secant on the arclength",
                              parameter=pd.p1, parameter2=pd.p2, curve="period_doubling"))
