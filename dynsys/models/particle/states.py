r"""Closed-form states of the single particle and the Lyapunov functional, derived by SymPy.

All expressions come from the derived equations of
:mod:`~dynsys.models.particle.equations` and :mod:`~dynsys.models.particle.reduced`
by :func:`sympy.solve` and linearisation; :func:`closed_forms` returns them, the
other functions evaluate them for given parameters (defaults :data:`PAPER_PARAMS`).

States (one rotation sense is returned; the mirror image
:math:`(X, Y, v, \omega)\to(X, -Y, v, -\omega)` is a solution too):

* **straight** (:math:`\omega = 0`, :math:`Y = 0`): :math:`v^2 = \gamma/(1+B)`,
  :math:`X = b_1 v^2/\kappa` (:math:`\psi = 0` for :math:`b_1 > 0`, :math:`\pi/2` for
  :math:`b_1 < 0`).  Unstable to :math:`Y` at :math:`\gamma = \gamma_c`,
  eq. (1.7): :math:`\gamma_c = \kappa^2/(a_1b_1) + \kappa/2 = \kappa(1+B)/(2B)`,
  :math:`B = a_1b_1/(2\kappa)` [3]_.
* **circular** (:math:`\omega = 0`, :math:`Y\neq0`): :math:`X = \kappa/a_1`,
  :math:`v^2 = \gamma - \kappa/2`, :math:`Y^2 = (b_1/a_1)(\gamma - \gamma_c)`.
* **motionless** (:math:`v = 0`, :math:`s = 0`): :math:`\omega^2 = \zeta`; stable for
  :math:`\gamma < 0` and :math:`b_3 < \kappa/\zeta` (the broken line of the paper's diagram).
* **spinning** (:math:`v = 0`, :math:`s\neq0`, :math:`\omega\neq0`): :math:`\omega^2 = \kappa/b_3`,
  :math:`s^2 = (\zeta - \kappa/b_3)/c_2`, exists for :math:`b_3 > \kappa/\zeta`; the long axis
  turns at :math:`\dot\theta = b_2\omega`.  :math:`v = 0` is stable for
  :math:`\gamma < -\sqrt{\max(D, 0)}`, :math:`D = a_1^2s^2/4 - (b_2 - a_2)^2\omega^2`
  (the thin solid line).
* :math:`\omega = 0` states (straight, circular) are unstable to spin where
  :math:`s^2 < \zeta/c_2` (the dotted line; :math:`\gamma = 2.25` on the circular branch at
  the paper's parameters).

References
----------
.. [1] M. Tarama, Y. Itino, A. M. Menzel, T. Ohta, Eur. Phys. J. Special Topics 223(1) (2014),
   arXiv:1309.5438.
.. [2] M. Tarama, T. Ohta, J. Phys.: Condens. Matter 24, 464129 (2012).
.. [3] T. Ohta, T. Ohkuma, Phys. Rev. Lett. 102, 154101 (2009).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import cache
from typing import Any

import numpy as np
import sympy as sp

from dynsys.core.validate import ModelError

from .equations import (
    A1,
    A2,
    B1,
    B2,
    B3,
    C2,
    GAMMA,
    KAPPA,
    OMEGA,
    S_XX,
    S_XY,
    V_X,
    V_Y,
    ZETA,
    cartesian_equations,
)
from .reduced import (
    CHART_X,
    CHART_Y,
    DEFORM,
    SPEED,
    chart_equations,
    polar_equations,
    reduced_particle,
    to_polar,
)

__all__ = [
    "ClosedForms",
    "SteadyState",
    "circular_state",
    "closed_forms",
    "gamma_c",
    "lyapunov_functional",
    "motionless_state",
    "phase_boundaries",
    "spinning_state",
    "straight_state",
]

_ALL = (GAMMA, KAPPA, A1, A2, B1, B2, B3, ZETA, C2)


@dataclass(frozen=True)
class ClosedForms:
    r"""Symbolic closed-form results (SymPy expressions in the model's parameter symbols).

    Attributes
    ----------
    B, gamma_c
        :math:`B = a_1b_1/(2\kappa)` and the straight→circular threshold :math:`\gamma_c`.
    straight, circular, motionless, spinning
        ``{"X", "Y", "v", "omega"}`` → expression (squares where the sign is a branch choice:
        keys ``"v2"``, ``"Y2"``, ``"omega2"``, ``"s2"``).
    straight_lambda_Y
        Growth rate of :math:`Y` at the straight state, :math:`-\kappa + a_1X`.
    omega_threshold_s2
        :math:`s^2 = \zeta/c_2`: :math:`\omega = 0` is linearly unstable for smaller :math:`s`.
    gamma_omega_straight, gamma_omega_circular
        :math:`\gamma` at which the straight / circular state reaches that :math:`s`.
    motionless_eigenvalues
        Eigenvalues of the Cartesian Jacobian at the motionless state (:math:`\omega=\sqrt\zeta`).
    b3_spinning
        :math:`b_3 = \kappa/\zeta`, onset of spinning from the motionless state.
    spinning_D, spinning_v_rates, spinning_sw_jacobian
        :math:`D`, the growth rates :math:`\gamma\pm\sqrt D` of a small velocity in the frame
        co-rotating with the spinning particle, and the Jacobian of the :math:`(s,\omega)`
        subsystem at :math:`v = 0`.
    lyapunov
        :math:`\alpha_1..\alpha_4, L_1, L_2` of the variational case (normalised :math:`L_1=1`).
    """

    B: sp.Expr
    gamma_c: sp.Expr
    straight: dict[str, sp.Expr]
    straight_lambda_Y: sp.Expr
    circular: dict[str, sp.Expr]
    omega_threshold_s2: sp.Expr
    gamma_omega_straight: sp.Expr
    gamma_omega_circular: sp.Expr
    motionless: dict[str, sp.Expr]
    motionless_eigenvalues: tuple[sp.Expr, ...]
    b3_spinning: sp.Expr
    spinning: dict[str, sp.Expr]
    spinning_D: sp.Expr
    spinning_v_rates: tuple[sp.Expr, ...]
    spinning_sw_jacobian: sp.Matrix
    lyapunov: dict[str, sp.Expr]


def _unique(solutions: list, what: str) -> Any:
    if len(solutions) != 1:
        raise ModelError(f"expected one solution for {what}, got {solutions}")
    return solutions[0]


def _lyapunov_coefficients() -> dict[str, sp.Expr]:
    r"""Match eqs. (1.1)-(1.2) (:math:`a_2=b_2=b_3=0`, no spin) to a gradient flow of F."""
    al = sp.symbols("alpha1:5", real=True)
    l2 = sp.Symbol("L2", real=True)
    m = sp.Matrix(2, 2, lambda i, j: sp.Symbol(f"M_{i + 1}{j + 1}", real=True))
    v = sp.Matrix([V_X, V_Y])
    v2 = (v.T * v)[0]
    f = (al[0] * v2 / 2 + al[1] * v2**2 / 4 + al[2] * sum(m.multiply_elementwise(m)) / 2
         + al[3] * (v.T * m * v)[0])
    on_s = {m[0, 0]: S_XX, m[0, 1]: S_XY, m[1, 0]: S_XY, m[1, 1]: -S_XX}
    dv = -sp.Matrix([f.diff(c) for c in v]).xreplace(on_s)  # L1 = 1
    ds = (-l2 * sp.Matrix(2, 2, lambda i, j: f.diff(m[i, j]))
          + l2 * al[3] * v2 / 2 * sp.eye(2)).xreplace(on_s)
    rhs = cartesian_equations(omega=False)
    residual = [dv[0] - rhs[V_X], dv[1] - rhs[V_Y], ds[0, 0] - rhs[S_XX], ds[0, 1] - rhs[S_XY]]
    coeffs = []
    for r in residual:
        coeffs += sp.Poly(sp.expand(r), V_X, V_Y, S_XX, S_XY).coeffs()
    sol = _unique(sp.solve(coeffs, [*al, l2], dict=True), "the Lyapunov coefficients")
    return {**{f"alpha{i + 1}": sol[a] for i, a in enumerate(al)}, "L1": sp.Integer(1),
            "L2": sol[l2]}


@cache
def closed_forms() -> ClosedForms:
    """Derive all closed-form results (cached; a fraction of a second)."""
    # squares solved for (v^2, Y^2, s^2, omega^2): real symbols, positivity is existence
    v2, y2, s2, om2 = sp.symbols("v2 Y2 s2 omega2", real=True)
    big_b = A1 * B1 / (2 * KAPPA)
    # ---- straight and circular states: fixed points of the chart without spin
    chart = chart_equations(omega=False)
    coords = (CHART_X, CHART_Y, SPEED)
    jac = sp.Matrix([chart[k] for k in coords]).jacobian(sp.Matrix(coords))
    x_rate = chart[CHART_X].subs({CHART_Y**2: y2, SPEED**2: v2})
    v_rate = sp.cancel(chart[SPEED] / SPEED).subs(SPEED**2, v2)
    y_rate = sp.cancel(chart[CHART_Y] / CHART_Y)
    st = _unique(sp.solve([x_rate.subs(y2, 0), v_rate], [CHART_X, v2], dict=True),
                 "the straight state")
    jst = jac.subs({CHART_X: st[CHART_X], CHART_Y: 0, SPEED: sp.sqrt(st[v2])})
    if any(jst[1, k] != 0 or jst[k, 1] != 0 for k in (0, 2)):
        raise ModelError("Y does not decouple at the straight state")
    lam_y = sp.factor(jst[1, 1])
    g_c = sp.factor(_unique(sp.solve(lam_y, GAMMA, dict=True), "gamma_c")[GAMMA])
    ci = _unique(sp.solve([y_rate, v_rate, x_rate], [CHART_X, v2, y2], dict=True),
                 "the circular state")
    circular = {"X": ci[CHART_X], "Y2": sp.factor(ci[y2]), "v2": ci[v2], "omega": sp.Integer(0)}
    # ---- spin threshold of omega = 0 states
    omega_rate = chart_equations(omega=True)[OMEGA]
    lin = omega_rate.diff(OMEGA).xreplace({OMEGA: 0}).xreplace({CHART_Y: 0, CHART_X: sp.sqrt(s2)})
    s2_omega = _unique(sp.solve(lin, s2, dict=True), "the omega threshold")[s2]
    # on the straight branch s = |X| grows with v^2 = gamma/(1+B) > 0: solve for v^2 > 0
    v2_pos, k_pos = sp.Symbol("v2_pos", positive=True), sp.Symbol("kappa_pos", positive=True)
    x_of_v2 = _unique(sp.solve(x_rate.subs(y2, 0), CHART_X, dict=True), "X(v^2)")[CHART_X]
    v2_om = _unique(sp.solve(sp.Abs(x_of_v2.subs({v2: v2_pos, KAPPA: k_pos}))
                             - sp.sqrt(s2_omega), v2_pos, dict=True), "v^2 at the spin onset")
    g_om_st = _unique(sp.solve(v_rate.subs({CHART_X: x_of_v2, v2: v2_om[v2_pos]}), GAMMA),
                      "gamma_omega (straight)")
    g_om_st = sp.factor(g_om_st.subs(k_pos, KAPPA))
    circ_s2 = circular["X"] ** 2 + circular["Y2"]
    g_om_ci = _unique(sp.solve(circ_s2 - s2_omega, GAMMA, dict=True), "gamma_omega")[GAMMA]
    # ---- v = 0 states of the spinning model (polar form, v = 0)
    polar = polar_equations(omega=True)
    w_rate = sp.cancel(polar[OMEGA] / OMEGA).xreplace({OMEGA**2: om2})
    motionless_om2 = _unique(sp.solve(w_rate.xreplace({DEFORM: 0}), om2, dict=True),
                             "the motionless state")[om2]
    # Cartesian Jacobian at rest, omega = sqrt(zeta) (zeta > 0 so that re() simplifies)
    zeta_pos = sp.Symbol("zeta_pos", positive=True)
    cart = cartesian_equations(omega=True)
    cvars = (V_X, V_Y, S_XX, S_XY, OMEGA)
    cjac = sp.Matrix([cart[k] for k in cvars]).jacobian(sp.Matrix(cvars))
    at_rest = {V_X: 0, V_Y: 0, S_XX: 0, S_XY: 0, OMEGA: sp.sqrt(zeta_pos), ZETA: zeta_pos}
    eig_pos = [sp.expand(e) for e in cjac.xreplace(at_rest).eigenvals(multiple=True)]
    eig = tuple(e.xreplace({zeta_pos: ZETA}) for e in eig_pos)
    # the deformation modes are the ones that carry b3: onset of spinning where Re = 0
    re_s = {sp.re(e) for e in eig_pos if e.has(B3)}
    b3_spin = _unique([sp.solve(r, B3) for r in re_s], "the spinning onset")[0].xreplace(
        {zeta_pos: ZETA})
    s_rate = sp.cancel(polar[DEFORM].xreplace({SPEED: 0}) / DEFORM).xreplace({OMEGA**2: om2})
    sp_sol = _unique(sp.solve([s_rate, w_rate.xreplace({DEFORM: sp.sqrt(s2)})], [om2, s2],
                              dict=True), "the spinning state")
    spinning = {"s2": sp.factor(sp_sol[s2]), "omega2": sp_sol[om2], "v": sp.Integer(0)}
    # small velocity at the spinning state, in the frame co-rotating with S (theta = 0 there)
    theta_dot = polar[sp.Symbol("theta", real=True)].xreplace({SPEED: 0})
    rot = sp.Matrix([[0, -1], [1, 0]])  # generator of rotations
    vjac = sp.Matrix([cart[V_X], cart[V_Y]]).jacobian(sp.Matrix([V_X, V_Y]))
    m_v = vjac.xreplace({V_X: 0, V_Y: 0, S_XX: DEFORM / 2, S_XY: 0}) - theta_dot * rot
    v_rates = tuple(m_v.eigenvals(multiple=True))
    d_disc = sp.expand(((v_rates[0] - v_rates[1]) / 2) ** 2)
    sw = sp.Matrix([polar[DEFORM], polar[OMEGA]]).xreplace({SPEED: 0})
    sw_jac = sw.jacobian(sp.Matrix([DEFORM, OMEGA]))
    return ClosedForms(
        B=big_b,
        gamma_c=g_c,
        straight={"X": st[CHART_X], "Y": sp.Integer(0), "v2": st[v2], "omega": sp.Integer(0)},
        straight_lambda_Y=lam_y,
        circular=circular,
        omega_threshold_s2=s2_omega,
        gamma_omega_straight=g_om_st,
        gamma_omega_circular=g_om_ci,
        motionless={"X": sp.Integer(0), "Y": sp.Integer(0), "v": sp.Integer(0),
                    "omega2": motionless_om2},
        motionless_eigenvalues=eig,
        b3_spinning=b3_spin,
        spinning=spinning,
        spinning_D=d_disc,
        spinning_v_rates=v_rates,
        spinning_sw_jacobian=sw_jac,
        lyapunov=_lyapunov_coefficients(),
    )


# ------------------------------------------------------------------------------ numerics
def _values(params: Mapping[str, float] | None, kw: Mapping[str, float],
            omega: bool = True) -> dict[sp.Symbol, float]:
    """Validated parameter values (defaults :data:`PAPER_PARAMS`) keyed by symbol."""
    model = reduced_particle(omega=omega)
    vec = model.param_vector(dict(params or {}), **kw)
    return dict(zip(model.param_symbols, vec.tolist()))


def _num(expr: sp.Expr, vals: Mapping[sp.Symbol, float], **extra: float) -> complex:
    """Evaluate an expression; division by zero or undefined values give NaN."""
    subs = {**vals, **{sp.Symbol(k, real=True): v for k, v in extra.items()}}
    out = complex(sp.sympify(sp.sympify(expr).xreplace(subs)).evalf())
    return out if math.isfinite(abs(out)) else complex(math.nan)


def _real(z: complex, tol: float = 1e-12) -> float:
    """The real value of ``z``, or NaN if it is genuinely complex."""
    return z.real if abs(z.imag) <= tol * max(1.0, abs(z.real)) else math.nan


@dataclass(frozen=True)
class SteadyState:
    r"""A closed-form state of the single particle, evaluated for given parameters.

    Attributes
    ----------
    name
        ``"straight"``, ``"circular"``, ``"motionless"`` or ``"spinning"``.
    exists
        Whether the state exists (the solved squares are positive) for these parameters.
    chart
        The state of :func:`~dynsys.models.particle.reduced_particle` (``omega`` as chosen):
        ``(X, Y, v, omega)`` or ``(X, Y, v)``; NaN where it does not exist.  For ``spinning``,
        :math:`(X, Y) = (s, 0)` is one point of the orbit (the chart is not stationary there:
        the long axis turns relative to the undefined velocity direction).
    phi_dot, theta_dot
        Turning rates of the velocity and of the long axis (NaN where undefined:
        :math:`\phi` at :math:`v=0`, :math:`\theta` at :math:`s=0`).
    eigenvalues
        Linearisation, with the neutral rotation mode removed: the chart Jacobian (straight,
        circular), the Cartesian Jacobian (motionless), or for spinning the rates
        :math:`\gamma\pm\sqrt D` of a small velocity in the co-rotating frame and the
        eigenvalues of the :math:`(s, \omega)` subsystem.  Empty if the state does not exist.
    condition
        The existence condition in words.
    """

    name: str
    exists: bool
    chart: np.ndarray
    phi_dot: float
    theta_dot: float
    eigenvalues: np.ndarray
    condition: str

    @property
    def polar(self) -> np.ndarray:
        """``(s, psi, [omega,] v)`` (see :func:`~dynsys.models.particle.to_polar`)."""
        return to_polar(self.chart, omega=self.chart.size == 4)

    @property
    def s(self) -> float:
        return float(self.polar[0])

    @property
    def psi(self) -> float:
        return float(self.polar[1])

    @property
    def v(self) -> float:
        return float(self.polar[-1])

    @property
    def omega(self) -> float:
        return float(self.chart[3]) if self.chart.size == 4 else 0.0

    @property
    def stable(self) -> bool:
        """Exists and all eigenvalues have negative real part."""
        return self.exists and bool(np.all(self.eigenvalues.real < 0))

    @property
    def radius(self) -> float:
        r"""Radius :math:`v/|\dot\phi|` of the centre-of-mass circle (inf if straight)."""
        return self.v / abs(self.phi_dot) if self.phi_dot != 0 else math.inf


def _fixed_point(name: str, exists: bool, chart: list[float], vals: Mapping[sp.Symbol, float],
                 omega: bool, condition: str) -> SteadyState:
    """A state that is a fixed point of the chart (with ``v != 0``)."""
    dim = 4 if omega else 3
    if not exists:
        return SteadyState(name, False, np.full(dim, np.nan), math.nan, math.nan,
                           np.empty(0, complex), condition)
    model = reduced_particle(omega=omega)
    y = np.asarray(chart[:dim], dtype=float)
    p = np.array([vals[s] for s in model.param_symbols])
    eig = np.linalg.eigvals(model.numpy_jac(p)(0.0, y))
    phi_dot = _real(_num(chart_equations(omega)[sp.Symbol("phi", real=True)], vals,
                         X=y[0], Y=y[1], omega=y[3] if omega else 0.0))
    return SteadyState(name, True, y, phi_dot, phi_dot, eig, condition)


def straight_state(params: Mapping[str, float] | None = None, *, omega: bool = True,
                   **kw: float) -> SteadyState:
    r"""The straight-motion state (:math:`\omega = 0`, :math:`\psi = 0` or :math:`\pi/2`).

    :math:`v^2 = \gamma/(1+B)`, :math:`X = b_1v^2/\kappa`, :math:`Y = 0`: the long axis is along
    the velocity for :math:`b_1 > 0` and perpendicular to it for :math:`b_1 < 0`.  It exists for
    :math:`\gamma/(1+B) > 0`; it is unstable to :math:`Y` (→ circular) for
    :math:`\gamma > \gamma_c` (when :math:`a_1b_1 > 0`) and, with spin, to :math:`\omega` where
    :math:`s^2 < \zeta/c_2`.

    Parameters
    ----------
    params, **kw
        Parameter values overriding :data:`PAPER_PARAMS` (unknown names are rejected).
    omega
        ``True``: the spinning model (stability includes the spin); ``False``: without spin.
    """
    vals = _values(params, kw, omega)
    cf = closed_forms()
    v2 = _real(_num(cf.straight["v2"], vals))
    exists = bool(v2 > 0)
    x = _real(_num(cf.straight["X"], vals)) if exists else math.nan
    return _fixed_point("straight", exists, [x, 0.0, math.sqrt(v2) if exists else 0.0, 0.0],
                        vals, omega, "gamma/(1+B) > 0")


def circular_state(params: Mapping[str, float] | None = None, *, omega: bool = True,
                   **kw: float) -> SteadyState:
    r"""The circular state: :math:`\omega = 0`, constant :math:`\psi\neq0,\pi/2`; counter-clockwise.

    :math:`X = \kappa/a_1`, :math:`v^2 = \gamma - \kappa/2`,
    :math:`Y^2 = (b_1/a_1)(\gamma - \gamma_c)`, the sign of :math:`Y` chosen so that
    :math:`\dot\phi = -a_1Y/2 > 0`.  Exists where both squares are positive (for
    :math:`a_1b_1 > 0`: :math:`\gamma > \gamma_c`).  Parameters as :func:`straight_state`.
    """
    vals = _values(params, kw, omega)
    cf = closed_forms()
    v2, y2 = (_real(_num(cf.circular[k], vals)) for k in ("v2", "Y2"))
    exists = bool(v2 > 0 and y2 > 0 and vals[A1] != 0)
    chart = [math.nan] * 4
    if exists:
        y = -math.copysign(math.sqrt(y2), vals[A1])
        chart = [_real(_num(cf.circular["X"], vals)), y, math.sqrt(v2), 0.0]
    return _fixed_point("circular", exists, chart, vals, omega,
                        "gamma - kappa/2 > 0 and (b1/a1)(gamma - gamma_c) > 0")


def motionless_state(params: Mapping[str, float] | None = None, **kw: float) -> SteadyState:
    r"""The motionless state: :math:`v = 0`, :math:`s = 0`, :math:`\omega = \sqrt\zeta`.

    Exists for every :math:`\zeta\ge0` (for :math:`\zeta > 0` the state :math:`\omega = 0` is
    unstable, rate :math:`\zeta`).  Eigenvalues of the Cartesian Jacobian:
    :math:`\gamma\pm ia_2\sqrt\zeta`, :math:`-\kappa + b_3\zeta\pm2ib_2\sqrt\zeta`,
    :math:`-2\zeta`: stable for :math:`\gamma < 0` and :math:`b_3 < \kappa/\zeta`.
    """
    vals = _values(params, kw)
    cf = closed_forms()
    om = math.sqrt(_real(_num(cf.motionless["omega2"], vals)))
    eig = np.array([_num(e, vals) for e in cf.motionless_eigenvalues])
    return SteadyState("motionless", True, np.array([0.0, 0.0, 0.0, om]), math.nan, math.nan,
                       eig, "zeta >= 0")


def spinning_state(params: Mapping[str, float] | None = None, **kw: float) -> SteadyState:
    r"""The spinning state: :math:`v = 0` with constant :math:`s\neq0` and :math:`\omega\neq0`.

    Exists for :math:`b_3 > \kappa/\zeta` (with :math:`b_3 > 0`); the long axis turns at
    :math:`\dot\theta = b_2\omega` (:math:`\omega > 0` returned).  It is stable against a
    small velocity for :math:`\gamma < -\sqrt{\max(D, 0)}`,
    :math:`D = a_1^2s^2/4 - (b_2 - a_2)^2\omega^2`.
    """
    vals = _values(params, kw)
    cf = closed_forms()
    s2, om2 = (_real(_num(cf.spinning[k], vals)) for k in ("s2", "omega2"))
    cond = "b3 > kappa/zeta and b3 > 0"
    if not (s2 > 0 and om2 > 0):
        return SteadyState("spinning", False, np.full(4, np.nan), math.nan, math.nan,
                           np.empty(0, complex), cond)
    s, om = math.sqrt(s2), math.sqrt(om2)
    at = {"s": s, "omega": om}
    rates = [_num(r, vals, **at) for r in cf.spinning_v_rates]
    sw = np.array(cf.spinning_sw_jacobian.xreplace(
        {**vals, DEFORM: s, OMEGA: om}).evalf(), dtype=float)
    eig = np.concatenate([np.array(rates), np.linalg.eigvals(sw)])
    theta_dot = _real(_num(polar_equations()[sp.Symbol("theta", real=True)], vals,
                           s=s, omega=om, v=0.0, psi=0.0))
    return SteadyState("spinning", True, np.array([s, 0.0, 0.0, om]), math.nan, theta_dot,
                       eig, cond)


def gamma_c(params: Mapping[str, float] | None = None, **kw: float) -> float:
    r"""The straight→circular threshold :math:`\gamma_c = \kappa^2/(a_1b_1) + \kappa/2`, eq. (1.7).

    Parameters
    ----------
    params, **kw
        Values of ``kappa, a1, b1`` (others accepted and ignored); defaults :data:`PAPER_PARAMS`.

    Raises
    ------
    ModelError
        If :math:`a_1b_1 = 0` (no threshold).

    Examples
    --------
    >>> gamma_c()
    0.75
    """
    vals = _values(params, kw)
    if vals[A1] * vals[B1] == 0:
        raise ModelError("gamma_c is undefined for a1*b1 = 0")
    return _real(_num(closed_forms().gamma_c, vals))


def phase_boundaries(params: Mapping[str, float] | None = None, **kw: float) -> dict[str, float]:
    r"""The theoretical lines of the paper's phase diagram, for given parameters.

    Returns
    -------
    dict
        ``gamma_c`` (straight → circular, eq. 1.7); ``b3_spinning`` = :math:`\kappa/\zeta`
        (motionless → spinning, the broken line); ``gamma_v`` (the :math:`v = 0` /
        :math:`v\neq0` boundary at this ``b3``, the thin solid line: 0 below ``b3_spinning``,
        :math:`-\sqrt{\max(D,0)}` of the spinning state above); ``gamma_omega_circular`` and
        ``gamma_omega_straight`` (where the :math:`\omega = 0` states reach
        :math:`s^2 = \zeta/c_2` and become unstable to spin, the dotted line).  NaN where
        undefined.
    """
    vals = _values(params, kw)
    cf = closed_forms()
    spin = spinning_state(params, **kw)
    if spin.exists:
        d = _real(_num(cf.spinning_D, vals, s=spin.s, omega=spin.omega))
        gamma_v = -math.sqrt(max(d, 0.0))
    else:
        gamma_v = 0.0
    return {
        "gamma_c": _real(_num(cf.gamma_c, vals)),
        "b3_spinning": _real(_num(cf.b3_spinning, vals)),
        "gamma_v": gamma_v,
        "gamma_omega_circular": _real(_num(cf.gamma_omega_circular, vals)),
        "gamma_omega_straight": _real(_num(cf.gamma_omega_straight, vals)),
    }


def lyapunov_functional(v: np.ndarray, S: np.ndarray, params: Mapping[str, float] | None = None,
                        **kw: float) -> np.ndarray:
    r"""The Lyapunov functional of the variational case, per particle.

    .. math::

        F = \frac{\alpha_1}{2}v^2 + \frac{\alpha_2}{4}v^4 + \frac{\alpha_3}{2}S_{\nu\lambda}
            S_{\nu\lambda} + \alpha_4\,v_\nu S_{\nu\lambda}v_\lambda,

    with, from matching :math:`\dot v = -L_1\partial F/\partial v` and
    :math:`\dot S = -L_2\partial F/\partial S + \tfrac12L_2\alpha_4v^2\mathsf I` to eqs.
    (1.1)-(1.2) with :math:`\mathsf\Omega = 0` (normalisation :math:`L_1 = 1`):
    :math:`\alpha_1 = -\gamma`, :math:`\alpha_2 = 1`, :math:`\alpha_3 = -\kappa a_1/(2b_1)`,
    :math:`\alpha_4 = a_1/2`, :math:`L_2 = -2b_1/a_1`.  :math:`L_2 > 0` requires
    :math:`a_1b_1 < 0`; then :math:`dF/dt = -|\partial_vF|^2 - L_2|(\partial_SF)_0|^2\le0`
    (:math:`(\cdot)_0` the traceless part).

    Parameters
    ----------
    v
        Velocities, shape ``(..., 2)``.
    S
        Deformation tensors, shape ``(..., 2, 2)`` (see
        :func:`~dynsys.models.particle.cartesian_tensors`).
    params, **kw
        ``gamma, kappa, a1, b1`` (the model without spin).

    Raises
    ------
    ModelError
        If :math:`a_1b_1\ge0` (not variational: :math:`L_2\le0`) or the shapes do not match.
    """
    vals = _values(params, kw, omega=False)
    if vals[A1] * vals[B1] >= 0:
        raise ModelError(f"F is a Lyapunov functional only for a1*b1 < 0, got a1*b1 = "
                         f"{vals[A1] * vals[B1]:g}")
    v, S = np.asarray(v, dtype=float), np.asarray(S, dtype=float)
    if v.shape[-1:] != (2,) or S.shape[-2:] != (2, 2) or S.shape[:-2] != v.shape[:-1]:
        raise ModelError(f"need v of shape (..., 2) and S of shape (..., 2, 2), "
                         f"got {v.shape} and {S.shape}")
    a1, a2, a3, a4 = (_real(_num(closed_forms().lyapunov[f"alpha{i}"], vals)) for i in range(1, 5))
    v2 = np.einsum("...i,...i", v, v)
    return (a1 * v2 / 2 + a2 * v2**2 / 4 + a3 * np.einsum("...ij,...ij", S, S) / 2
            + a4 * np.einsum("...i,...ij,...j", v, S, v))
