r"""Cartesian equations of a deformable self-propelled particle, built from the tensor equations.

The single particle of Tarama, Itino, Menzel & Ohta (2014), eqs. (1.1)-(1.4), in
two dimensions: centre-of-mass velocity :math:`\mathbf v`, symmetric traceless
deformation tensor :math:`\mathsf S` and antisymmetric spin tensor
:math:`\mathsf\Omega`,

.. math::

    \mathsf S = \begin{pmatrix} S_{xx} & S_{xy}\\ S_{xy} & -S_{xx}\end{pmatrix},\qquad
    \mathsf\Omega = \begin{pmatrix} 0 & \omega\\ -\omega & 0\end{pmatrix},

.. math::

    \dot v_\alpha &= \gamma v_\alpha - v_\nu v_\nu v_\alpha - a_1 S_{\alpha\beta} v_\beta
                     - a_2\Omega_{\alpha\beta} v_\beta, \\
    \dot S_{\alpha\beta} &= -\kappa S_{\alpha\beta}
        + b_1\bigl(v_\alpha v_\beta - \tfrac12 v_\nu v_\nu\delta_{\alpha\beta}\bigr)
        + b_2(S_{\alpha\nu}\Omega_{\nu\beta} - \Omega_{\alpha\nu}S_{\nu\beta})
        + b_3\,\Omega_{\alpha\nu}S_{\nu\lambda}\Omega_{\lambda\beta}, \\
    \dot\Omega_{\alpha\beta} &= -\frac{\partial G}{\partial\Omega_{\alpha\beta}}
        + 4c_2\,S_{\alpha\nu}\Omega_{\nu\lambda}S_{\lambda\beta},\qquad
    G = \frac\zeta2\operatorname{tr}\mathsf\Omega^2 + \frac14\operatorname{tr}\mathsf\Omega^4 .

Everything is derived here with SymPy from these matrix expressions; nothing is
typed out component by component.  :math:`\partial G/\partial\Omega_{\alpha\beta}`
is taken entry by entry (the four :math:`\Omega_{\alpha\beta}` independent, then
:math:`\Omega_{12}=\omega`, :math:`\Omega_{21}=-\omega`), which gives

.. math:: \dot\omega = (\zeta - c_2 s^2)\,\omega - \omega^3,\qquad s^2 = 4(S_{xx}^2+S_{xy}^2).

Differentiating :math:`G(\omega) = -\zeta\omega^2 + \omega^4/2` with respect to
:math:`\omega` instead gives :math:`\dot\omega = (2\zeta - c_2 s^2)\omega - 2\omega^3`,
a different model (:func:`omega_equation` with ``method="scalar"``, for comparison only).

State order: ``(v_x, v_y, S_xx, S_xy, omega[, x, y])`` — the position, if
requested, comes last so that the first five components are the same with and
without it.

References
----------
.. [1] M. Tarama, Y. Itino, A. M. Menzel, T. Ohta, "Individual and collective dynamics
   of self-propelled soft particles", Eur. Phys. J. Special Topics 223(1) (2014), arXiv:1309.5438.
.. [2] M. Tarama, T. Ohta, "Spinning motion of a deformable self-propelled particle in
   two dimensions", J. Phys.: Condens. Matter 24, 464129 (2012).
.. [3] T. Ohta, T. Ohkuma, "Deformable self-propelled particles", Phys. Rev. Lett. 102,
   154101 (2009).
"""

from __future__ import annotations

from functools import cache
from typing import Literal

import numpy as np
import sympy as sp

from dynsys.core.model import ODE, Model, Parameter, State
from dynsys.core.validate import ModelError

__all__ = [
    "CITATION",
    "DEFORMABLE_CITATION",
    "PAPER_PARAMS",
    "cartesian_equations",
    "cartesian_tensors",
    "deformable_particle",
    "omega_equation",
    "spinning_particle",
]

_R = {"real": True}

# state symbols
V_X, V_Y, S_XX, S_XY, OMEGA, POS_X, POS_Y = sp.symbols("v_x v_y S_xx S_xy omega x y", **_R)
# parameter symbols
GAMMA, KAPPA, A1, A2, B1, B2, B3, ZETA, C2 = sp.symbols(
    "gamma kappa a1 a2 b1 b2 b3 zeta c2", **_R
)

#: Parameters of the paper's phase diagram (Fig. 3); ``gamma`` and ``b3`` are
#: varied there, the defaults below are the revolution I point (γ = 1, b₃ = 0.5).
PAPER_PARAMS: dict[str, float] = {
    "gamma": 1.0,
    "kappa": 0.5,
    "a1": -1.0,
    "a2": 0.75,
    "b1": -0.5,
    "b2": 1.0,
    "b3": 0.5,
    "zeta": 2.0,
    "c2": 2.0,
}

CITATION = (
    "M. Tarama, Y. Itino, A. M. Menzel, T. Ohta, 'Individual and collective dynamics of "
    "self-propelled soft particles', Eur. Phys. J. Special Topics 223(1) (2014), "
    "arXiv:1309.5438, eqs. (1.1)-(1.4); "
    "M. Tarama, T. Ohta, 'Spinning motion of a deformable self-propelled particle in two "
    "dimensions', J. Phys.: Condens. Matter 24, 464129 (2012)"
)
DEFORMABLE_CITATION = (
    "T. Ohta, T. Ohkuma, 'Deformable self-propelled particles', Phys. Rev. Lett. 102, 154101 "
    "(2009); M. Tarama, Y. Itino, A. M. Menzel, T. Ohta, Eur. Phys. J. Special Topics 223(1) "
    "(2014), arXiv:1309.5438, "
    "eqs. (1.1)-(1.2) without Omega"
)

_PARAM_INFO: dict[sp.Symbol, tuple[str, str, tuple[float | None, float | None]]] = {
    GAMMA: (r"\gamma", "self-propulsion (negative: damping) coefficient", (None, None)),
    KAPPA: (r"\kappa", "relaxation rate of the deformation (> 0)", (0.0, None)),
    A1: ("a_1", "coupling of the velocity to the deformation", (None, None)),
    A2: ("a_2", "coupling of the velocity to the spin", (None, None)),
    B1: ("b_1", "coupling of the deformation to the velocity", (None, None)),
    B2: ("b_2", "rotation of the deformation by the spin", (None, None)),
    B3: ("b_3", "coupling Omega S Omega of the deformation to the spin", (None, None)),
    ZETA: (r"\zeta", "linear coefficient of the spin potential G (> 0)", (0.0, None)),
    C2: ("c_2", "coupling S Omega S of the spin to the deformation", (None, None)),
}


def _parameters(symbols: tuple[sp.Symbol, ...]) -> tuple[Parameter, ...]:
    return tuple(
        Parameter(
            sym,
            PAPER_PARAMS[sym.name],
            latex=_PARAM_INFO[sym][0],
            description=_PARAM_INFO[sym][1],
            bounds=_PARAM_INFO[sym][2],
            exclusive=_PARAM_INFO[sym][2] != (None, None),
        )
        for sym in symbols
    )


def _tensors() -> tuple[sp.Matrix, sp.Matrix, sp.Matrix]:
    v = sp.Matrix([V_X, V_Y])
    s = sp.Matrix([[S_XX, S_XY], [S_XY, -S_XX]])
    omega = sp.Matrix([[0, OMEGA], [-OMEGA, 0]])
    return v, s, omega


def omega_equation(method: Literal["entrywise", "scalar"] = "entrywise") -> sp.Expr:
    r"""The spin equation :math:`\dot\omega`, eq. (1.3), read off from the (1, 2) entry.

    Parameters
    ----------
    method
        ``"entrywise"`` (the model): :math:`-\partial G/\partial\Omega_{\alpha\beta}` with the
        four entries of :math:`\mathsf\Omega` independent, then :math:`\Omega_{12}=\omega`,
        :math:`\Omega_{21}=-\omega`.  ``"scalar"``: :math:`-dG/d\omega` of
        :math:`G(\omega)`; this is **not** eq. (1.3) — it doubles the linear and cubic
        terms relative to the :math:`4c_2\mathsf S\mathsf\Omega\mathsf S` coupling and moves
        the thresholds (see ``docs/particle.md``).  Provided only to document the difference.

    Returns
    -------
    sympy.Expr
        :math:`\dot\omega` in terms of ``S_xx, S_xy, omega`` and the parameters.
    """
    _, s, omega = _tensors()
    entries = sp.Matrix(2, 2, lambda i, j: sp.Symbol(f"Omega_{i + 1}{j + 1}", **_R))
    g = ZETA / 2 * (entries**2).trace() + sp.Rational(1, 4) * (entries**4).trace()
    on_shell = {entries[i, j]: omega[i, j] for i in range(2) for j in range(2)}
    coupling = (4 * C2 * s * omega * s)[0, 1]
    if method == "entrywise":
        rate = -sp.diff(g, entries[0, 1]).xreplace(on_shell)
    elif method == "scalar":
        rate = -sp.diff(g.xreplace(on_shell), OMEGA)
    else:
        raise ModelError(f"method must be 'entrywise' or 'scalar', not {method!r}")
    return sp.expand(rate + coupling)


@cache
def cartesian_equations(omega: bool = True) -> dict[sp.Symbol, sp.Expr]:
    r"""Right-hand sides of eqs. (1.1)-(1.3) in Cartesian components, derived from the tensors.

    Parameters
    ----------
    omega
        Include the spin :math:`\mathsf\Omega` (eqs. 1.1-1.3); ``False`` gives eqs.
        (1.1)-(1.2) with :math:`\mathsf\Omega = 0`.

    Returns
    -------
    dict
        ``{v_x: ..., v_y: ..., S_xx: ..., S_xy: ...[, omega: ...]}`` (SymPy symbols to
        expressions).

    Raises
    ------
    ModelError
        If the derived :math:`\dot{\mathsf S}` is not symmetric and traceless, or
        :math:`\dot{\mathsf\Omega}` not antisymmetric (a consistency check of the derivation).
    """
    v, s, om = _tensors()
    if not omega:
        om = sp.zeros(2, 2)
    v2 = (v.T * v)[0]
    dv = GAMMA * v - v2 * v - A1 * s * v - A2 * om * v
    ds = (
        -KAPPA * s
        + B1 * (v * v.T - v2 / 2 * sp.eye(2))
        + B2 * (s * om - om * s)
        + B3 * om * s * om
    ).expand()
    if ds - ds.T != sp.zeros(2, 2) or ds.trace() != 0:
        raise ModelError("derived dS/dt is not symmetric traceless")
    out = {V_X: dv[0], V_Y: dv[1], S_XX: ds[0, 0], S_XY: ds[0, 1]}
    if omega:
        out[OMEGA] = omega_equation("entrywise")
    return {k: sp.expand(e) for k, e in out.items()}


def _observables() -> dict[str, sp.Expr]:
    # chart variables Q = X + iY = 2 (S_xx + i S_xy) exp(-2 i phi), exp(-i phi) = (v_x - i v_y)/v
    v2 = V_X**2 + V_Y**2
    q = sp.expand(2 * (S_XX + sp.I * S_XY) * (V_X - sp.I * V_Y) ** 2)
    q_re, q_im = sp.re(q), sp.im(q)
    return {
        "v": sp.sqrt(v2),
        "s": 2 * sp.sqrt(S_XX**2 + S_XY**2),
        "phi": sp.atan2(V_Y, V_X),
        "theta": sp.atan2(S_XY, S_XX) / 2,
        "psi": sp.atan2(q_im, q_re) / 2,
        "X": q_re / v2,
        "Y": q_im / v2,
    }


_STATE_INFO = {
    V_X: State(V_X, "v_x", description="x component of the centre-of-mass velocity"),
    V_Y: State(V_Y, "v_y", description="y component of the centre-of-mass velocity"),
    S_XX: State(S_XX, "S_{xx}", description="deformation tensor, S_xx = (s/2) cos 2 theta"),
    S_XY: State(S_XY, "S_{xy}", description="deformation tensor, S_xy = (s/2) sin 2 theta"),
    OMEGA: State(OMEGA, r"\omega", description="spin, Omega_12 = omega"),
    POS_X: State(POS_X, "x", description="x coordinate of the centre of mass"),
    POS_Y: State(POS_Y, "y", description="y coordinate of the centre of mass"),
}

_OBS_DOC = (
    "Observables: v = |v|, s = 2 sqrt(S_xx^2 + S_xy^2), phi = atan2(v_y, v_x), "
    "theta = atan2(S_xy, S_xx)/2 (long axis, mod pi), psi = theta - phi wrapped to "
    "(-pi/2, pi/2], and the regular-chart coordinates X + iY = s exp(2 i psi) (undefined at v = 0)."
)


def _cartesian_model(omega: bool, position: bool) -> Model:
    eqs = dict(cartesian_equations(omega))
    if position:
        eqs[POS_X], eqs[POS_Y] = V_X, V_Y
    params = (GAMMA, KAPPA, A1, A2, B1, B2, B3, ZETA, C2) if omega else (GAMMA, KAPPA, A1, B1)
    kind = "spinning" if omega else "deformable"
    return ODE(
        f"{kind} particle (Cartesian{', with position' if position else ''})",
        [_STATE_INFO[k] for k in eqs],
        list(eqs.values()),
        _parameters(params),
        observables=_observables(),
        citation=CITATION if omega else DEFORMABLE_CITATION,
        description=(
            ("Eqs. (1.1)-(1.4): velocity, deformation tensor and spin" if omega
             else "Eqs. (1.1)-(1.2) without the spin (Ohta-Ohkuma deformable particle)")
            + ". " + _OBS_DOC
        ),
        metadata={"particle": {"chart": "cartesian", "omega": omega, "position": position}},
    )


@cache
def spinning_particle(position: bool = True) -> Model:
    r"""The spinning deformable particle, eqs. (1.1)-(1.4), in Cartesian components.

    Parameters
    ----------
    position
        Append the centre of mass :math:`(x, y)`, :math:`\dot{\mathbf r} = \mathbf v`.

    Returns
    -------
    Model
        States ``(v_x, v_y, S_xx, S_xy, omega[, x, y])``; parameters ``gamma, kappa, a1, a2,
        b1, b2, b3, zeta, c2`` with defaults :data:`PAPER_PARAMS`; observables ``v, s, phi,
        theta, psi, X, Y`` (polar quantities and the regular chart of
        :func:`~dynsys.models.particle.reduced_particle`).

    Examples
    --------
    >>> m = spinning_particle(position=False)
    >>> m.state_names
    ('v_x', 'v_y', 'S_xx', 'S_xy', 'omega')
    """
    return _cartesian_model(True, position)


@cache
def deformable_particle(position: bool = True) -> Model:
    r"""The deformable particle without spin, eqs. (1.1)-(1.2) with :math:`\mathsf\Omega=0`.

    This is the Ohta-Ohkuma particle [3]_ that the collective models use per particle.

    Parameters
    ----------
    position
        Append the centre of mass :math:`(x, y)`.

    Returns
    -------
    Model
        States ``(v_x, v_y, S_xx, S_xy[, x, y])``; parameters ``gamma, kappa, a1, b1``
        (defaults from :data:`PAPER_PARAMS`); observables as :func:`spinning_particle`.

    References
    ----------
    .. [3] T. Ohta, T. Ohkuma, Phys. Rev. Lett. 102, 154101 (2009).
    """
    return _cartesian_model(False, position)


def cartesian_tensors(y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Split Cartesian states into :math:`\mathbf v`, :math:`\mathsf S` and :math:`\omega`.

    Parameters
    ----------
    y
        States of :func:`spinning_particle` or :func:`deformable_particle`, shape ``(..., n)``
        with the layout ``(v_x, v_y, S_xx, S_xy[, omega][, x, y])``.

    Returns
    -------
    v : ndarray, shape ``(..., 2)``
    S : ndarray, shape ``(..., 2, 2)``
    omega : ndarray, shape ``(...)``
        ``y[..., 4]`` for states with 5 or 7 components (with spin), else zeros.
    """
    y = np.asarray(y, dtype=float)
    n = y.shape[-1] if y.ndim else 0
    if n not in (4, 5, 6, 7):
        raise ModelError(f"a Cartesian particle state has 4 to 7 components, got shape {y.shape}")
    v = y[..., :2]
    sxx, sxy = y[..., 2], y[..., 3]
    s = np.stack([np.stack([sxx, sxy], -1), np.stack([sxy, -sxx], -1)], -2)
    omega = y[..., 4] if n in (5, 7) else np.zeros(y.shape[:-1])
    return v, s, omega
