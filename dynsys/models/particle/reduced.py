r"""The reduced (rotation-invariant) particle: polar form and a regular chart.

The Cartesian equations (:mod:`~dynsys.models.particle.equations`) are invariant
under rotations of the plane.  Writing

.. math::

    \mathbf v = v(\cos\phi, \sin\phi),\qquad \mathbf n = (\cos\theta, \sin\theta),\qquad
    \mathsf S = s\,(\mathbf n\mathbf n^{\mathsf T} - \tfrac12\mathsf I),

and projecting the Cartesian right-hand side onto these coordinates (solving
:math:`(\partial\mathbf P/\partial\mathbf q)\,\dot{\mathbf q} = \mathbf F(\mathbf P(\mathbf q))`
symbolically) gives :math:`\dot v, \dot\phi, \dot s, \dot\theta`; after the substitution
:math:`\theta = \phi + \psi` they depend on :math:`\theta, \phi` only through
:math:`\psi` — and only through :math:`2\psi`, so :math:`\psi` is defined modulo
:math:`\pi`.  The closed polar system is

.. math::

    \dot s &= (-\kappa + b_3\omega^2)\,s + b_1 v^2\cos 2\psi,\\
    \dot\psi &= (b_2 - a_2)\,\omega + \Bigl(\frac{a_1 s}{2} - \frac{b_1 v^2}{2 s}\Bigr)\sin 2\psi,\\
    \dot\omega &= (\zeta - c_2 s^2)\,\omega - \omega^3,\\
    \dot v &= \Bigl(\gamma - v^2 - \frac{a_1 s}{2}\cos 2\psi\Bigr) v,

with :math:`\dot\phi = a_2\omega - \tfrac12 a_1 s\sin 2\psi` and
:math:`\dot\theta = b_2\omega - b_1 v^2\sin 2\psi/(2s)` to rebuild the orientation.
(These are printed by SymPy from the derivation below, not typed in.)  The polar
form is singular at :math:`s = 0` (the :math:`1/s` in :math:`\dot\psi`) and its
angles are undefined at :math:`v = 0`.

**Regular chart.**  The deformation in the frame co-moving with the velocity,
:math:`X + iY = s\,e^{2i\psi} = 2(S_{xx} + iS_{xy})\,e^{-2i\phi}`, with signed
:math:`v` (the equations are invariant under :math:`v\to -v`, :math:`\phi\to\phi+\pi`):

.. math::

    \dot X &= (-\kappa + b_3\omega^2)X - \bigl(2(b_2-a_2)\omega + a_1 Y\bigr)Y + b_1 v^2,\\
    \dot Y &= (-\kappa + b_3\omega^2)Y + \bigl(2(b_2-a_2)\omega + a_1 Y\bigr)X,\\
    \dot v &= \bigl(\gamma - v^2 - \tfrac12 a_1 X\bigr)v,\qquad
    \dot\omega = \bigl(\zeta - c_2(X^2+Y^2)\bigr)\omega - \omega^3,\\
    \dot\phi &= a_2\omega - \tfrac12 a_1 Y .

The vector field is polynomial, hence regular everywhere, including :math:`s = 0`
and :math:`v = 0`.  It is derived by the same projection with the chart as the
coordinates.  For :math:`v\neq0` the chart is a diffeomorphism onto the
Cartesian states modulo the rotation; at :math:`v = 0` any :math:`\phi` gives a
valid (co-rotating) frame, so integrating the chart through :math:`v = 0` is still
an exact solution of the Cartesian equations (``docs/particle.md``).

References
----------
.. [1] M. Tarama, T. Ohta, J. Phys.: Condens. Matter 24, 464129 (2012).
.. [2] M. Tarama, Y. Itino, A. M. Menzel, T. Ohta, Eur. Phys. J. Special Topics 223(1) (2014),
   arXiv:1309.5438.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from functools import cache
from typing import Literal

import numpy as np
import sympy as sp
from sympy.polys.matrices import DomainMatrix

from dynsys.core.model import ODE, Model, State
from dynsys.core.validate import ModelError

from .equations import (
    A1,
    A2,
    B1,
    B2,
    B3,
    C2,
    CITATION,
    DEFORMABLE_CITATION,
    GAMMA,
    KAPPA,
    OMEGA,
    POS_X,
    POS_Y,
    S_XX,
    S_XY,
    V_X,
    V_Y,
    ZETA,
    _parameters,
    cartesian_equations,
)

__all__ = [
    "IC_BOX",
    "chart_equations",
    "from_cartesian",
    "from_polar",
    "polar_equations",
    "reduced_particle",
    "to_cartesian",
    "to_polar",
]

#: Initial conditions for :func:`~dynsys.analysis.attractors.classification.classify` in the regular
#: chart
#: ``(X, Y, v, omega)``.  ``v >= 0`` picks one of the two mirror copies
#: (:math:`v\to -v` is the rotation by :math:`\pi`); the box spans the deformations,
#: speeds and spins of all the paper's states at order-one values.
IC_BOX = ((-1.0, 1.0), (-1.0, 1.0), (0.0, 1.0), (-1.0, 1.0))

_R = {"real": True}
CHART_X, CHART_Y, SPEED, PHI, DEFORM, PSI, THETA = sp.symbols("X Y v phi s psi theta", **_R)
# placeholders for cos and sin of an angle: all trigonometry becomes polynomial algebra
# modulo c^2 + s^2 = 1, which is fast and exact
_COS = {a: sp.Symbol(f"cos_{a.name}", **_R) for a in (PHI, THETA, PSI)}
_SIN = {a: sp.Symbol(f"sin_{a.name}", **_R) for a in (PHI, THETA, PSI)}


def _circle_reduce(expr: sp.Expr, angles: Sequence[sp.Symbol]) -> sp.Expr:
    """Reduce a rational function of cos/sin placeholders modulo ``cos^2 + sin^2 = 1``."""
    num, den = sp.fraction(sp.together(expr))

    def reduce(poly: sp.Expr) -> sp.Expr:
        poly = sp.expand(poly)
        for a in angles:
            c, s = _COS[a], _SIN[a]
            terms = sp.Poly(poly, s).terms()
            poly = sp.expand(sum(k * s ** (n % 2) * (1 - c**2) ** (n // 2) for (n,), k in terms))
        return poly

    return sp.cancel(reduce(num) / reduce(den))


def _project(
    rhs: Mapping[sp.Symbol, sp.Expr], embedding: Sequence[sp.Expr], coords: Sequence[sp.Symbol]
) -> dict[sp.Symbol, sp.Expr]:
    r"""Solve :math:`(\partial P/\partial q)\,\dot q = F(P(q))` for :math:`\dot q`.

    ``embedding`` gives :math:`(v_x, v_y, S_{xx}, S_{xy})` in terms of the coordinates, angles
    entering only through the placeholders ``cos_a, sin_a``, with
    :math:`\partial/\partial a = -\sin a\,\partial_{\cos a} + \cos a\,\partial_{\sin a}`.
    The spin :math:`\omega`, if in ``rhs``, is a coordinate of its own: its rate is
    :math:`F_\omega(P(q))`.  Returns ``{coordinate: rate}`` in the order ``coords`` (+ omega).
    """
    p = sp.Matrix(embedding)
    cols = [
        p.diff(_COS[q]) * -_SIN[q] + p.diff(_SIN[q]) * _COS[q] if q in _COS else p.diff(q)
        for q in coords
    ]
    on_p = dict(zip((V_X, V_Y, S_XX, S_XY), embedding))
    f = DomainMatrix.from_Matrix(sp.Matrix([sp.expand(rhs[k].xreplace(on_p))
                                            for k in (V_X, V_Y, S_XX, S_XY)]))
    jac = DomainMatrix.from_Matrix(sp.Matrix.hstack(*cols))
    field = jac.domain.unify(f.domain).get_field()  # exact rational-function arithmetic
    solution = jac.convert_to(field).lu_solve(f.convert_to(field)).to_Matrix()
    rates = dict(zip(coords, solution))
    if OMEGA in rhs:
        rates[OMEGA] = rhs[OMEGA].xreplace(on_p)
    angles = [q for q in coords if q in _COS]
    return {k: _circle_reduce(r, angles) for k, r in rates.items()}


def _polar_embedding(theta_cos: sp.Expr, theta_sin: sp.Expr) -> list[sp.Expr]:
    n = sp.Matrix([theta_cos, theta_sin])
    s = DEFORM * (n * n.T - sp.eye(2) / 2)
    return [SPEED * _COS[PHI], SPEED * _SIN[PHI], s[0, 0], s[0, 1]]


def _trig(expr: sp.Expr) -> sp.Expr:
    """Replace the placeholders by ``cos``/``sin`` of their angles."""
    return expr.xreplace({**{c: sp.cos(a) for a, c in _COS.items()},
                          **{s: sp.sin(a) for a, s in _SIN.items()}})


def _double_angle(expr: sp.Expr, angle: sp.Symbol) -> sp.Expr:
    r"""Rewrite a (reduced) rational function of ``cos a, sin a`` in :math:`\cos 2a, \sin 2a`.

    Raises if a monomial is not even in :math:`(\cos a, \sin a)`, i.e. the expression is not
    :math:`\pi`-periodic in ``a``.
    """
    c, s = _COS[angle], _SIN[angle]
    half = {(0, 0): sp.Integer(1), (2, 0): (1 + sp.cos(2 * angle)) / 2,
            (1, 1): sp.sin(2 * angle) / 2}

    def rewrite(poly: sp.Expr) -> sp.Expr:
        out = sp.Integer(0)
        for (i, j), k in sp.Poly(poly, c, s).terms():
            if (i, j) not in half:
                raise ModelError(f"{expr} is not a function of 2*{angle} (monomial c^{i} s^{j})")
            out += k * half[(i, j)]
        return sp.expand(out)

    num, den = sp.fraction(sp.together(expr))
    return sp.expand(rewrite(num) / rewrite(den))


@cache
def polar_equations(omega: bool = True, general: bool = False) -> dict[sp.Symbol, sp.Expr]:
    r"""The polar equations, derived from the Cartesian ones by projection.

    Parameters
    ----------
    omega
        With the spin (eqs. 1.1-1.3) or without (eqs. 1.1-1.2).
    general
        ``True``: the rates :math:`\dot v, \dot\phi, \dot s, \dot\theta` as functions of
        :math:`v, s, \phi, \theta` (before using rotational invariance) — for checking it.
        ``False``: the closed system in :math:`(s, \psi, \omega, v)` plus :math:`\dot\phi`,
        :math:`\dot\theta`.

    Returns
    -------
    dict
        Symbol → rate.  Keys ``v, phi, s, theta`` (general) or ``s, psi, omega, v, phi, theta``.

    Raises
    ------
    ModelError
        If, after :math:`\theta = \phi + \psi`, a rate still depends on :math:`\phi` or is not
        :math:`\pi`-periodic in :math:`\psi` (a check of the derivation, never expected).
    """
    rates = _project(cartesian_equations(omega),
                     _polar_embedding(_COS[THETA], _SIN[THETA]), (SPEED, PHI, DEFORM, THETA))
    if general:
        return {k: _trig(r) for k, r in rates.items()}
    # theta = phi + psi via the addition theorems, then reduce modulo both circles
    add = {_COS[THETA]: _COS[PHI] * _COS[PSI] - _SIN[PHI] * _SIN[PSI],
           _SIN[THETA]: _SIN[PHI] * _COS[PSI] + _COS[PHI] * _SIN[PSI]}
    rates = {k: _circle_reduce(r.xreplace(add), (PHI, PSI)) for k, r in rates.items()}
    out = {DEFORM: rates[DEFORM], PSI: rates[THETA] - rates[PHI]}
    if omega:
        out[OMEGA] = rates[OMEGA]
    out.update({SPEED: rates[SPEED], PHI: rates[PHI], THETA: rates[THETA]})
    for k, r in out.items():
        if r.has(_COS[PHI], _SIN[PHI]):
            raise ModelError(f"d{k}/dt depends on phi: rotational invariance violated")
    return {k: _double_angle(r, PSI) for k, r in out.items()}


@cache
def chart_equations(omega: bool = True) -> dict[sp.Symbol, sp.Expr]:
    r"""The regular-chart equations :math:`(X, Y, v, \omega)` and :math:`\dot\phi`.

    Derived by projecting the Cartesian equations onto the coordinates
    :math:`(X, Y, v, \phi)` of the embedding
    :math:`v_x + iv_y = v e^{i\phi}`, :math:`S_{xx} + iS_{xy} = \tfrac12(X+iY)e^{2i\phi}`.

    Parameters
    ----------
    omega
        With the spin (eqs. 1.1-1.3) or without (eqs. 1.1-1.2).

    Returns
    -------
    dict
        ``{X: ..., Y: ..., v: ...[, omega: ...], phi: ...}`` — polynomials, free of :math:`\phi`.
    """
    c, s = _COS[PHI], _SIN[PHI]
    c2, s2 = c**2 - s**2, 2 * c * s
    embedding = [SPEED * c, SPEED * s, (CHART_X * c2 - CHART_Y * s2) / 2,
                 (CHART_X * s2 + CHART_Y * c2) / 2]
    rates = _project(cartesian_equations(omega), embedding, (CHART_X, CHART_Y, SPEED, PHI))
    out = {k: rates[k] for k in (CHART_X, CHART_Y, SPEED, OMEGA, PHI) if k in rates}
    for k, r in out.items():
        if r.has(c, s) or not r.is_polynomial(*out):
            raise ModelError(f"d{k}/dt is not a phi-free polynomial: {r}")
    return {k: sp.expand(r) for k, r in out.items()}


_STATES = {
    CHART_X: State(CHART_X, "X", description="s cos 2psi: deformation along the velocity"),
    CHART_Y: State(CHART_Y, "Y", description="s sin 2psi: deformation at 45 deg to the velocity"),
    SPEED: State(SPEED, "v", description="speed (signed in the regular chart)"),
    OMEGA: State(OMEGA, r"\omega", description="spin"),
    DEFORM: State(DEFORM, "s", description="degree of deformation, s >= 0"),
    PSI: State(PSI, r"\psi", description="theta - phi, angle of the long axis to the velocity",
               period=math.pi),
    PHI: State(PHI, r"\phi", description="direction of the velocity", period=2 * math.pi),
    POS_X: State(POS_X, "x", description="x coordinate of the centre of mass"),
    POS_Y: State(POS_Y, "y", description="y coordinate of the centre of mass"),
}


@cache
def reduced_particle(
    chart: Literal["regular", "polar"] = "regular",
    *,
    with_phase: bool = False,
    position: bool = False,
    omega: bool = True,
) -> Model:
    r"""The rotation-reduced particle as a :class:`~dynsys.core.model.Model`.

    Parameters
    ----------
    chart
        ``"regular"``: states ``(X, Y, v, omega)`` with :math:`X + iY = s e^{2i\psi}` and signed
        ``v`` — polynomial, regular everywhere; use it for integration and analysis.
        ``"polar"``: states ``(s, psi, omega, v)`` — singular at ``s = 0``, for reporting and
        for analysis away from it.
    with_phase
        Append the velocity direction ``phi`` (:math:`\dot\phi` as in the module docstring),
        so that the orientation :math:`\theta = \phi + \psi` can be rebuilt.
    position
        Also append the centre of mass ``(x, y)``, :math:`\dot x + i\dot y = v e^{i\phi}`;
        requires ``with_phase=True``.
    omega
        ``False``: the particle without spin (eqs. 1.1-1.2; no ``omega`` state).

    Returns
    -------
    Model
        Parameters as :func:`~dynsys.models.particle.spinning_particle` (or
        :func:`~dynsys.models.particle.deformable_particle` without spin).  Observables:
        ``s, psi`` (regular chart) or ``X, Y`` (polar chart).

    Raises
    ------
    ModelError
        For an unknown ``chart`` or ``position=True`` without ``with_phase=True``.

    Examples
    --------
    >>> reduced_particle().state_names
    ('X', 'Y', 'v', 'omega')
    >>> reduced_particle("polar", with_phase=True, position=True).state_names
    ('s', 'psi', 'omega', 'v', 'phi', 'x', 'y')
    """
    if chart not in ("regular", "polar"):
        raise ModelError(f"chart must be 'regular' or 'polar', not {chart!r}")
    if position and not with_phase:
        raise ModelError("position=True needs the velocity direction: pass with_phase=True")
    if chart == "regular":
        eqs = dict(chart_equations(omega))
        obs = {"s": sp.sqrt(CHART_X**2 + CHART_Y**2), "psi": sp.atan2(CHART_Y, CHART_X) / 2}
    else:
        eqs = dict(polar_equations(omega))
        del eqs[THETA]
        obs = {"X": DEFORM * sp.cos(2 * PSI), "Y": DEFORM * sp.sin(2 * PSI)}
    phi_dot = eqs.pop(PHI)
    if with_phase:
        eqs[PHI] = phi_dot
    if position:
        eqs[POS_X], eqs[POS_Y] = SPEED * sp.cos(PHI), SPEED * sp.sin(PHI)
    params = (GAMMA, KAPPA, A1, A2, B1, B2, B3, ZETA, C2) if omega else (GAMMA, KAPPA, A1, B1)
    extra = " + phase" if with_phase else ""
    extra += " + position" if position else ""
    return ODE(
        f"{'spinning' if omega else 'deformable'} particle ({chart} chart{extra})",
        [_STATES[k] for k in eqs],
        list(eqs.values()),
        _parameters(params),
        observables=obs,
        citation=CITATION if omega else DEFORMABLE_CITATION,
        description=(
            "Rotation-reduced single particle, derived by SymPy from the Cartesian tensor "
            "equations; " + ("X + iY = s exp(2 i psi), v signed; regular everywhere."
                             if chart == "regular" else "singular at s = 0 (1/s in dpsi/dt).")
        ),
        metadata={"particle": {"chart": chart, "omega": omega, "phase": with_phase,
                               "position": position}},
    )


# --------------------------------------------------------------------------- conversions
def _layout(y: np.ndarray, omega: bool, base: int) -> tuple[np.ndarray, int]:
    """Validate a reduced state array: ``base`` (+1 with spin) core components, then phi, x, y."""
    y = np.asarray(y, dtype=float)
    core = base + int(omega)
    n = y.shape[-1] if y.ndim else 0
    if n not in (core, core + 1, core + 3):
        raise ModelError(
            f"a reduced state {'with' if omega else 'without'} spin has {core} components "
            f"(+1 with phi, +3 with phi, x, y), got shape {y.shape}"
        )
    return y, core


def to_polar(chart_state: np.ndarray, *, omega: bool = True) -> np.ndarray:
    r"""Regular chart → polar coordinates.

    Parameters
    ----------
    chart_state
        Shape ``(..., n)``: ``(X, Y, v[, omega][, phi[, x, y]])`` as in :func:`reduced_particle`.
    omega
        Whether the states carry the spin.

    Returns
    -------
    ndarray
        ``(s, psi, [omega,] v[, phi[, x, y]])`` with :math:`s = \sqrt{X^2+Y^2}`,
        :math:`\psi = \tfrac12\operatorname{atan2}(Y, X)\in(-\pi/2, \pi/2]`, :math:`v\ge0`;
        a negative chart ``v`` becomes :math:`|v|` with :math:`\phi\to\phi+\pi`
        (:math:`\psi` is unchanged modulo :math:`\pi`).
    """
    y, core = _layout(chart_state, omega, 3)
    out = y.copy()
    speed = y[..., 2]
    out[..., 0] = np.hypot(y[..., 0], y[..., 1])
    out[..., 1] = 0.5 * np.arctan2(y[..., 1], y[..., 0])
    if omega:
        out[..., 2] = y[..., 3]
    out[..., core - 1] = np.abs(speed)
    if y.shape[-1] > core:
        out[..., core] = np.where(speed < 0, y[..., core] + np.pi, y[..., core])
    return out


def from_polar(polar_state: np.ndarray, *, omega: bool = True) -> np.ndarray:
    """Polar ``(s, psi, [omega,] v, ...)`` → regular chart ``(X, Y, v, [omega,] ...)``."""
    y, core = _layout(polar_state, omega, 3)
    out = y.copy()
    out[..., 0] = y[..., 0] * np.cos(2 * y[..., 1])
    out[..., 1] = y[..., 0] * np.sin(2 * y[..., 1])
    if omega:
        out[..., 2], out[..., 3] = y[..., 3], y[..., 2]
    return out


def from_cartesian(cart_state: np.ndarray) -> np.ndarray:
    r"""Cartesian states → regular chart with phase.

    Parameters
    ----------
    cart_state
        Shape ``(..., n)``: ``(v_x, v_y, S_xx, S_xy[, omega][, x, y])`` (``n`` = 4 or 6 without
        spin, 5 or 7 with).

    Returns
    -------
    ndarray
        ``(X, Y, v, [omega,] phi[, x, y])`` with :math:`v = |\mathbf v|`,
        :math:`\phi = \operatorname{atan2}(v_y, v_x)` and
        :math:`X + iY = 2(S_{xx} + iS_{xy})e^{-2i\phi}`.  At :math:`v = 0`, :math:`\phi = 0`
        (any :math:`\phi` is a valid frame there).
    """
    y = np.asarray(cart_state, dtype=float)
    n = y.shape[-1] if y.ndim else 0
    if n not in (4, 5, 6, 7):
        raise ModelError(f"a Cartesian particle state has 4 to 7 components, got shape {y.shape}")
    omega = n in (5, 7)
    phi = np.arctan2(y[..., 1], y[..., 0])
    q = 2.0 * (y[..., 2] + 1j * y[..., 3]) * np.exp(-2j * phi)
    cols = [q.real, q.imag, np.hypot(y[..., 0], y[..., 1])]
    cols += [y[..., 4]] if omega else []
    cols += [phi] + [y[..., k] for k in range(4 + omega, n)]
    return np.stack(cols, axis=-1)


def to_cartesian(
    chart_state: np.ndarray, *, omega: bool = True, phi: float | np.ndarray | None = None
) -> np.ndarray:
    r"""Regular chart → Cartesian states.

    Parameters
    ----------
    chart_state
        ``(X, Y, v[, omega][, phi[, x, y]])``.
    omega
        Whether the states carry the spin.
    phi
        The velocity direction, required when ``chart_state`` has no ``phi`` component
        (the chart alone fixes the state only up to a rotation).

    Returns
    -------
    ndarray
        ``(v_x, v_y, S_xx, S_xy[, omega][, x, y])`` with :math:`v_x + iv_y = v e^{i\phi}`,
        :math:`S_{xx} + iS_{xy} = \tfrac12(X + iY)e^{2i\phi}`.
    """
    y, core = _layout(chart_state, omega, 3)
    has_phase = y.shape[-1] > core
    if has_phase == (phi is not None):
        raise ModelError("give phi either as a state component or as the 'phi' argument, "
                         "exactly once")
    angle = y[..., core] if has_phase else np.broadcast_to(phi, y.shape[:-1])
    w = y[..., 2] * np.exp(1j * angle)
    z = 0.5 * (y[..., 0] + 1j * y[..., 1]) * np.exp(2j * angle)
    cols = [w.real, w.imag, z.real, z.imag] + ([y[..., 3]] if omega else [])
    cols += [y[..., k] for k in range(core + 1, y.shape[-1])]
    return np.stack(cols, axis=-1)
