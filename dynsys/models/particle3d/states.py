r"""Closed-form stationary states of the 3D particle, their stability and thresholds (SymPy).

Without spin (eqs. 1.1-1.2, :math:`d = 3`; Hiraiwa, Shitara & Ohta [1]_) every state is a
relative equilibrium; in the adapted chart (:mod:`~dynsys.models.particle3d.reduced`) the
branches follow from linear equations in :math:`S'_{11}, S'_{22}, v^2, S'^2_{12}, S'^2_{23}`,
solved by :func:`sympy.solve` in :func:`closed_forms3d`:

* **straight** (:math:`S'_{12} = S'_{23} = 0`):
  :math:`v^2 = 3\kappa\gamma/(3\kappa + 2a_1b_1)`, :math:`\mathsf S = (b_1/\kappa)
  (\mathbf v\mathbf v^{\mathsf T} - \tfrac13 v^2\mathsf I)`.  The charge-1 mode (a shear
  :math:`S'_{12}` turning the velocity) grows at :math:`\lambda = a_1b_1v^2/\kappa - \kappa`:

  .. math:: \gamma_{\rm rot} = \frac{\kappa^2}{a_1b_1} + \frac{2\kappa}{3}
            \qquad(\text{2D: } \kappa^2/(a_1b_1) + \kappa/2).

* **rotating on a plane** (:math:`S'_{23} = 0`): :math:`S'_{11} - S'_{22} = \kappa/a_1`,
  :math:`v^2 = 3\kappa(2\gamma - \kappa)/(6\kappa + a_1b_1)`,
  :math:`S'^2_{12} = \kappa(3a_1b_1\gamma - 2a_1b_1\kappa - 3\kappa^2)/(2a_1^2(6\kappa+a_1b_1))`;
  angular velocity :math:`|a_1S'_{12}|` about the plane's normal, radius :math:`v/|a_1S'_{12}|`.
  The out-of-plane shear :math:`S'_{23}` grows at :math:`a_1(S'_{11} + 2S'_{22}) - \kappa`:

  .. math:: \gamma_{\rm hel} = \frac{3\kappa^2}{a_1b_1} + \kappa .

* **helical** (:math:`S'_{12}, S'_{23}\ne 0`): :math:`S'_{11} = \kappa/a_1`, :math:`S'_{22} = 0`,
  :math:`v^2 = \gamma - \kappa`,
  :math:`S'^2_{12} = (2a_1b_1(\gamma-\kappa) - 3\kappa^2)/(6a_1^2)`,
  :math:`S'^2_{23} = (a_1b_1(\gamma-\kappa) - 3\kappa^2)/(6a_1^2)`.  The frame turns rigidly
  with :math:`\mathbf w = -a_1(S'_{23}, 0, S'_{12})`, so the centre of mass runs on a helix of
  axis :math:`\mathbf w`, angular velocity :math:`\Omega = |a_1|\sqrt{S'^2_{12}+S'^2_{23}}`,

  .. math:: R = \frac{v\,|S'_{12}|}{|a_1|(S'^2_{12}+S'^2_{23})},\qquad
            P = \frac{2\pi v\,|S'_{23}|}{|a_1|(S'^2_{12}+S'^2_{23})}
            \quad(\text{:func:`helix_geometry`}).

  Both handednesses exist (the equations are parity invariant).

With spin, the closed forms are the states at rest (:math:`\mathbf v = 0`), as in 2D:

* **motionless** (:math:`\mathsf S = 0`): :math:`|\boldsymbol\omega|^2 = \zeta`; stable for
  :math:`\gamma < 0` and :math:`b_3 < \kappa/\zeta`;
* **spinning** (:math:`\mathsf S` elongated normal to :math:`\boldsymbol\omega` and turning at
  :math:`b_2|\boldsymbol\omega|` about it): :math:`|\boldsymbol\omega|^2 = \kappa/b_3`,
  :math:`s^2 = (\zeta - \kappa/b_3)/c_2` (:math:`s^2 = 4(S_{xx}^2 + S_{xy}^2)` in the plane
  normal to the spin); :math:`\mathbf v = 0` is stable for
  :math:`\gamma < -\sqrt{\max(D, 0)}`, :math:`D = a_1^2s^2/4 - (b_2-a_2)^2|\boldsymbol\omega|^2`
  (a velocity along the spin grows at :math:`\gamma` only, so the 2D line holds).
  :func:`spinning_state3d` computes the full 11-dimensional spectrum in the frame turning
  with the deformation.

References
----------
.. [1] T. Hiraiwa, D. Shitara, T. Ohta, "Dynamics of a deformable self-propelled particle in
   three dimensions", Soft Matter 7, 3083 (2011).
.. [2] T. Ohta, T. Ohkuma, Phys. Rev. Lett. 102, 154101 (2009).
.. [3] M. Tarama, T. Ohta, J. Phys.: Condens. Matter 24, 464129 (2012); M. Tarama, Y. Itino,
   A. M. Menzel, T. Ohta, Eur. Phys. J. Special Topics 223(1) (2014), arXiv:1309.5438.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import numpy as np
import sympy as sp

from dynsys.core.validate import ModelError
from dynsys.models.particle.tensor import PARAMETERS, tensor_fields

from .equations import PAPER_PARAMS
from .reduced import S11, S12, S22, S23, SPEED, chart_equations

__all__ = [
    "ClosedForms3D",
    "Helix",
    "State3D",
    "closed_forms3d",
    "helical_state",
    "helix_geometry",
    "motionless_state3d",
    "rotating_state",
    "spinning_state3d",
    "straight_state3d",
    "thresholds3d",
]

_P = PARAMETERS
_V2, _P12, _P23 = sp.symbols("V2 P12 P23", real=True)


@dataclass(frozen=True)
class ClosedForms3D:
    r"""Symbolic results for the 3D particle (SymPy expressions in the parameter symbols).

    Attributes
    ----------
    straight, rotating, helical
        ``{"S_11", "S_22", "v2", "S_12^2", "S_23^2"}`` → expression (adapted chart).
    gamma_rotating, gamma_helical
        The thresholds :math:`\gamma_{\rm rot}`, :math:`\gamma_{\rm hel}`.
    lambda_straight, lambda_rotating
        Growth rates of the critical modes: :math:`S'_{12}` at straight motion,
        :math:`S'_{23}` at the rotation (functions of :math:`\gamma`).
    helix_omega, helix_radius, helix_pitch
        Angular velocity, radius and pitch of the helix.
    rotating_omega, rotating_radius
        Angular velocity and radius of the rotation on a plane.
    spinning
        ``{"omega2", "s2", "D"}`` of the spinning state at rest; ``b3_spinning``
        :math:`= \kappa/\zeta`.
    """

    straight: dict[str, sp.Expr]
    rotating: dict[str, sp.Expr]
    helical: dict[str, sp.Expr]
    gamma_rotating: sp.Expr
    gamma_helical: sp.Expr
    lambda_straight: sp.Expr
    lambda_rotating: sp.Expr
    helix_omega: sp.Expr
    helix_radius: sp.Expr
    helix_pitch: sp.Expr
    rotating_omega: sp.Expr
    rotating_radius: sp.Expr
    spinning: dict[str, sp.Expr]
    b3_spinning: sp.Expr


def _branch(nonzero: tuple[sp.Symbol, ...]) -> dict[str, sp.Expr]:
    """Solve the adapted chart (no spin) on the branch where ``nonzero`` do not vanish."""
    eqs = chart_equations("adapted", spin=False)
    squares = {SPEED**2: _V2, S12**2: _P12, S23**2: _P23}
    zero = {k: 0 for k in (SPEED, S12, S23) if k not in nonzero}
    system = []
    for k, e in eqs.items():
        if k in nonzero:
            e = sp.cancel(e / k)
        e = sp.expand(sp.expand(e).xreplace(zero)).subs(squares)
        if e != 0:
            system.append(e)
    unknowns = [S11, S22] + [{SPEED: _V2, S12: _P12, S23: _P23}[k] for k in nonzero]
    sols = sp.solve(system, unknowns, dict=True)
    if len(sols) != 1:
        raise ModelError(f"internal: {len(sols)} solutions on the branch {nonzero}")
    sol = sols[0]
    return {"S_11": sp.factor(sol[S11]), "S_22": sp.factor(sol[S22]),
            "v2": sp.factor(sol[_V2]), "S_12^2": sp.factor(sol.get(_P12, sp.Integer(0))),
            "S_23^2": sp.factor(sol.get(_P23, sp.Integer(0)))}


@cache
def closed_forms3d() -> ClosedForms3D:
    """Derive the closed forms (cached; a second or so of SymPy)."""
    gamma, kappa, a1 = _P["gamma"], _P["kappa"], _P["a1"]
    straight = _branch((SPEED,))
    rotating = _branch((SPEED, S12))
    helical = _branch((SPEED, S12, S23))
    eqs = chart_equations("adapted", spin=False)
    lam_s = sp.factor(sp.cancel(eqs[S12] / S12).xreplace(
        {S11: straight["S_11"], S22: straight["S_22"]}))
    lam_r = sp.factor(sp.cancel(eqs[S23] / S23).xreplace(
        {S11: rotating["S_11"], S22: rotating["S_22"]}))
    g_rot = sp.solve(rotating["S_12^2"], gamma)
    g_hel = sp.solve(helical["S_23^2"], gamma)
    if len(g_rot) != 1 or len(g_hel) != 1:
        raise ModelError("internal: thresholds are not unique")
    # the critical eigenvalues vanish exactly where the bifurcating branch is born
    if sp.simplify(lam_s.subs(gamma, g_rot[0])) != 0 or sp.simplify(
            lam_r.subs(gamma, g_hel[0])) != 0:
        raise ModelError("internal: threshold and critical eigenvalue disagree")
    h12, h23, hv2 = helical["S_12^2"], helical["S_23^2"], helical["v2"]
    omega_h = sp.sqrt(a1**2 * (h12 + h23))
    radius = sp.sqrt(hv2) * sp.sqrt(h12) / omega_h**2
    pitch = 2 * sp.pi * sp.sqrt(hv2) * sp.sqrt(h23) / omega_h**2
    b2, b3, a2 = _P["b2"], _P["b3"], _P["a2"]
    zeta, c2 = _P["zeta"], _P["c2"]
    omega2, s2 = kappa / b3, (zeta - kappa / b3) / c2
    return ClosedForms3D(
        straight=straight, rotating=rotating, helical=helical,
        gamma_rotating=sp.factor(g_rot[0]), gamma_helical=sp.factor(g_hel[0]),
        lambda_straight=lam_s, lambda_rotating=lam_r,
        helix_omega=omega_h, helix_radius=radius, helix_pitch=pitch,
        rotating_omega=sp.sqrt(a1**2 * rotating["S_12^2"]),
        rotating_radius=sp.sqrt(rotating["v2"]) / sp.sqrt(a1**2 * rotating["S_12^2"]),
        spinning={"omega2": omega2, "s2": s2,
                  "D": a1**2 * s2 / 4 - (b2 - a2)**2 * omega2},
        b3_spinning=kappa / zeta,
    )


# --------------------------------------------------------------------------- numbers
def _values(params: Mapping[str, float] | None, spin: bool) -> dict[str, float]:
    names = ("gamma", "kappa", "a1", "a2", "b1", "b2", "b3", "zeta", "c2") if spin else (
        "gamma", "kappa", "a1", "b1")
    out = {k: float(PAPER_PARAMS[k]) for k in names}
    for k, val in (params or {}).items():
        if k not in out:
            raise ModelError(f"unknown parameter {k!r} (expected one of {', '.join(names)})")
        x = float(val)
        if not math.isfinite(x):
            raise ModelError(f"parameter {k} must be finite, got {val!r}")
        out[k] = x
    if out["kappa"] <= 0:
        raise ModelError("kappa must be > 0")
    return out


def _num(expr: sp.Expr, values: Mapping[str, float]) -> float:
    sub = {_P[k]: sp.Float(v, 30) for k, v in values.items() if k in _P}
    return float(sp.N(expr.xreplace(sub), 20))


@cache
def _jacobian(chart: str, spin: bool) -> Any:
    eqs = chart_equations(chart, spin=spin)  # type: ignore[arg-type]
    xs = list(eqs)
    names = [n for n in ("gamma", "kappa", "a1", "a2", "b1", "b2", "b3", "zeta", "c2")
             if spin or n in ("gamma", "kappa", "a1", "b1")]
    jac = sp.Matrix(list(eqs.values())).jacobian(xs)
    return sp.lambdify([xs, [_P[n] for n in names]], jac, "numpy"), names


def _eigenvalues(chart: str, spin: bool, point: np.ndarray, values: Mapping[str, float]
                 ) -> np.ndarray:
    fn, names = _jacobian(chart, spin)
    jac = np.array(fn(list(point), [values[n] for n in names]), dtype=float)
    ev = np.linalg.eigvals(jac)
    return ev[np.argsort(-ev.real)]


@dataclass(frozen=True)
class Helix:
    """Geometry of a helical (or circular, ``pitch = 0``) centre-of-mass trajectory.

    Attributes
    ----------
    radius, pitch
        Radius and pitch (advance along the axis per turn).
    angular_velocity
        :math:`\\Omega`, the turning rate about the axis (period :math:`2\\pi/\\Omega`).
    speed, axial_speed
        :math:`v` and its component along the axis.
    handedness
        ``+1`` right-handed, ``-1`` left-handed, ``0`` planar.
    """

    radius: float
    pitch: float
    angular_velocity: float
    speed: float
    axial_speed: float
    handedness: int

    def to_dict(self) -> dict[str, float | int]:
        return {"radius": self.radius, "pitch": self.pitch,
                "angular_velocity": self.angular_velocity, "speed": self.speed,
                "axial_speed": self.axial_speed, "handedness": self.handedness}


def helix_geometry(speed: float, w: np.ndarray | tuple[float, float, float],
                   tol: float = 1e-12) -> Helix:
    r"""The helix traced by a rigidly turning frame with :math:`\mathbf v = v\mathbf e_1`.

    Parameters
    ----------
    speed
        Signed :math:`v` along :math:`\mathbf e_1`.
    w
        The frame's angular velocity (frame components), constant.
    tol
        Below this :math:`|\mathbf w|` the motion is straight (radius ``inf``).

    Returns
    -------
    Helix
        :math:`\Omega = |\mathbf w|`, axial speed :math:`v w_1/\Omega`,
        :math:`R = |v|\sqrt{w_2^2+w_3^2}/\Omega^2`, :math:`P = 2\pi|v w_1|/\Omega^2`,
        handedness :math:`\operatorname{sign}(v w_1)`.
    """
    w = np.asarray(w, dtype=float)
    om = float(np.linalg.norm(w))
    v = float(speed)
    if om <= tol:
        return Helix(math.inf, 0.0, 0.0, abs(v), abs(v), 0)
    axial = v * w[0] / om
    radius = abs(v) * float(np.hypot(w[1], w[2])) / om**2
    pitch = 2 * math.pi * abs(axial) / om
    hand = int(np.sign(v * w[0])) if abs(v * w[0]) > tol else 0
    return Helix(float(radius), float(pitch), om, abs(v), float(abs(axial)), hand)


@dataclass(frozen=True)
class State3D:
    """A stationary state of the 3D particle (or ``exists=False``).

    Attributes
    ----------
    name
        ``"straight"``, ``"rotating"``, ``"helical"``, ``"motionless"``, ``"spinning"``.
    exists
        Whether it exists at these parameters.
    chart, point
        The chart the state is an equilibrium of and its coordinates there (NaN if it does
        not exist).
    eigenvalues
        Spectrum there (sorted by decreasing real part), without the neutral modes of the
        symmetry where noted.
    stable
        All (non-neutral) eigenvalues in the open left half-plane.
    helix
        The trajectory's geometry (:class:`Helix`), ``None`` at rest.
    params
        The parameter values.
    """

    name: str
    exists: bool
    chart: str
    point: np.ndarray
    eigenvalues: np.ndarray
    stable: bool
    helix: Helix | None = None
    params: dict[str, float] = field(default_factory=dict)


def _missing(name: str, chart: str, n: int, values: dict[str, float]) -> State3D:
    return State3D(name, False, chart, np.full(n, np.nan), np.full(n, np.nan + 0j), False,
                   None, values)


def straight_state3d(params: Mapping[str, float] | None = None) -> State3D:
    r"""Straight motion without spin: a point of the comoving chart (6 states, regular there).

    ``eigenvalues`` are those of the comoving chart (charge-1 modes twice).
    """
    values = _values(params, False)
    cf = closed_forms3d().straight
    v2 = _num(cf["v2"], values)
    if not v2 > 0:
        return _missing("straight", "comoving", 6, values)
    pt = np.array([math.sqrt(v2), _num(cf["S_11"], values), _num(cf["S_22"], values),
                   0.0, 0.0, 0.0])
    ev = _eigenvalues("comoving", False, pt, values)
    return State3D("straight", True, "comoving", pt, ev, bool(np.all(ev.real < 0)),
                   helix_geometry(pt[0], (0.0, 0.0, 0.0)), values)


def rotating_state(params: Mapping[str, float] | None = None) -> State3D:
    r"""Rotation on a plane without spin: a point of the adapted chart
    ``(v, S_11, S_22, S_12, S_23)``, :math:`S'_{12} > 0`."""
    values = _values(params, False)
    cf = closed_forms3d().rotating
    v2, p12 = _num(cf["v2"], values), _num(cf["S_12^2"], values)
    if not (v2 > 0 and p12 > 0):
        return _missing("rotating", "adapted", 5, values)
    pt = np.array([math.sqrt(v2), _num(cf["S_11"], values), _num(cf["S_22"], values),
                   math.sqrt(p12), 0.0])
    ev = _eigenvalues("adapted", False, pt, values)
    w = (0.0, 0.0, -values["a1"] * pt[3])
    return State3D("rotating", True, "adapted", pt, ev, bool(np.all(ev.real < 0)),
                   helix_geometry(pt[0], w), values)


def helical_state(params: Mapping[str, float] | None = None, handedness: int = 1) -> State3D:
    r"""The helix without spin: a point of the adapted chart, :math:`S'_{12} > 0`.

    Parameters
    ----------
    params
        Parameter values (default :data:`~dynsys.models.particle3d.NO_SPIN_PARAMS`).
    handedness
        ``+1`` or ``-1`` (the sign of :math:`v w_1 = -a_1 v S'_{23}`); the mirror images.
    """
    if handedness not in (1, -1):
        raise ModelError(f"handedness must be +1 or -1, got {handedness!r}")
    values = _values(params, False)
    cf = closed_forms3d().helical
    v2, p12, p23 = (_num(cf[k], values) for k in ("v2", "S_12^2", "S_23^2"))
    if not (v2 > 0 and p12 > 0 and p23 > 0):
        return _missing("helical", "adapted", 5, values)
    s23 = math.sqrt(p23) * handedness * (1 if -values["a1"] > 0 else -1)
    pt = np.array([math.sqrt(v2), _num(cf["S_11"], values), _num(cf["S_22"], values),
                   math.sqrt(p12), s23])
    ev = _eigenvalues("adapted", False, pt, values)
    w = (-values["a1"] * pt[4], 0.0, -values["a1"] * pt[3])
    return State3D("helical", True, "adapted", pt, ev, bool(np.all(ev.real < 0)),
                   helix_geometry(pt[0], w), values)


def thresholds3d(params: Mapping[str, float] | None = None) -> dict[str, float]:
    r"""The thresholds as numbers: ``gamma_rotating``, ``gamma_helical`` (no spin) and
    ``b3_spinning`` (:math:`\kappa/\zeta`, with spin)."""
    cf = closed_forms3d()
    values = _values(params, True) if params and "zeta" in params else {
        **_values({k: v for k, v in (params or {}).items()
                   if k in ("gamma", "kappa", "a1", "b1")}, False),
        "zeta": PAPER_PARAMS["zeta"]}
    return {"gamma_rotating": _num(cf.gamma_rotating, values),
            "gamma_helical": _num(cf.gamma_helical, values),
            "b3_spinning": _num(cf.b3_spinning, values)}


# --------------------------------------------------------------------------- at rest
@cache
def _rest_jacobian() -> Any:
    """Jacobian of the Cartesian 3D equations in a frame turning at ``c`` about z."""
    f = tensor_fields(3, spin=True)
    c = sp.Symbol("c", real=True)
    wr = sp.Matrix([[0, -c, 0], [c, 0, 0], [0, 0, 0]])
    dv = f.dv - wr * f.v
    ds = f.dS - (wr * f.S - f.S * wr)
    do = f.dOmega - (wr * f.Omega - f.Omega * wr)
    rates = [dv[0], dv[1], dv[2], ds[0, 0], ds[1, 1], ds[0, 1], ds[0, 2], ds[1, 2],
             do[1, 2], do[2, 0], do[0, 1]]
    xs = list(f.symbols)
    names = ("gamma", "kappa", "a1", "a2", "b1", "b2", "b3", "zeta", "c2")
    jac = sp.Matrix(rates).jacobian(xs)
    return sp.lambdify([xs, [_P[n] for n in names], c], jac, "numpy"), names


def _rest(name: str, point: np.ndarray, c: float, values: dict[str, float]) -> State3D:
    fn, names = _rest_jacobian()
    jac = np.array(fn(list(point), [values[n] for n in names], c), dtype=float)
    ev = np.linalg.eigvals(jac)
    ev = ev[np.argsort(-ev.real)]
    # neutral modes of the rotations (tilts of the spin axis, turning in the plane)
    active = ev[np.abs(ev.real) > 1e-9]
    return State3D(name, True, "cartesian (turning frame)", point, ev,
                   bool(np.all(active.real < 0)), None, values)


def motionless_state3d(params: Mapping[str, float] | None = None) -> State3D:
    r"""At rest, round, spinning about :math:`z`: :math:`\omega_z = \sqrt\zeta`.

    ``eigenvalues`` is the Cartesian spectrum (11); the two zeros (tilts of the spin) are
    neutral and ignored in ``stable``.
    """
    values = _values(params, True)
    if values["zeta"] <= 0:
        return _missing("motionless", "cartesian", 11, values)
    pt = np.zeros(11)
    pt[10] = math.sqrt(values["zeta"])
    return _rest("motionless", pt, 0.0, values)


def spinning_state3d(params: Mapping[str, float] | None = None) -> State3D:
    r"""At rest, elongated normal to the spin, turning at :math:`b_2\omega` about it.

    The point is given in the frame turning with the deformation (Cartesian layout,
    :math:`S_{xx} = -S_{yy} = s/2`, :math:`\omega_z = \sqrt{\kappa/b_3}`); ``eigenvalues`` is
    the spectrum there (neutral rotation modes ignored in ``stable``).
    """
    values = _values(params, True)
    cf = closed_forms3d().spinning
    om2, s2 = _num(cf["omega2"], values), _num(cf["s2"], values)
    if not (om2 > 0 and s2 > 0):
        return _missing("spinning", "cartesian", 11, values)
    pt = np.zeros(11)
    pt[3], pt[4], pt[10] = math.sqrt(s2) / 2, -math.sqrt(s2) / 2, math.sqrt(om2)
    return _rest("spinning", pt, values["b2"] * math.sqrt(om2), values)
