r"""The 3D particle in the frame co-moving with its velocity: rotation-reduced charts.

The Cartesian equations (:mod:`~dynsys.models.particle3d.equations`) are invariant under
:math:`SO(3)` (and parity).  Write every field in an orthonormal frame
:math:`(\mathbf e_1, \mathbf e_2, \mathbf e_3)` with :math:`\mathbf e_1 = \mathbf v/v`
(:math:`v` signed), turning with angular velocity :math:`\mathbf w` (frame components
:math:`w_1, w_2, w_3`):

.. math::

    \mathbf v' = (v, 0, 0),\qquad
    \dot{\mathsf S}' = \mathbf F_S' - [\mathsf W, \mathsf S'],\qquad
    \dot{\boldsymbol\omega}' = \mathbf F_\omega' - \mathbf w\times\boldsymbol\omega',\qquad
    \mathsf W\mathbf x = \mathbf w\times\mathbf x,

where :math:`\mathbf F'` are the Cartesian right-hand sides evaluated on the frame
components (they are equivariant).  Keeping :math:`\mathbf v'` on :math:`\mathbf e_1` fixes
the turning of :math:`\mathbf e_1`:

.. math::

    \dot v = (\gamma - v^2 - a_1S'_{11})\,v,\qquad
    w_2 = a_1S'_{13} + a_2\omega'_2,\qquad w_3 = -a_1S'_{12} + a_2\omega'_3 ,

polynomial, so regular also at :math:`v = 0` (as the 2D :math:`\dot\phi`).  The twist
:math:`w_1` about :math:`\mathbf e_1` is a gauge; two charts are provided
(:func:`reduced_particle3d`):

``"comoving"`` (twist-free, :math:`w_1 = 0`)
    9 states ``v, S_11, S_22, S_12, S_13, S_23, omega_1, omega_2, omega_3``
    (:math:`S'_{33} = -S'_{11} - S'_{22}`); polynomial, regular everywhere.  The residual
    symmetry is the rotation about :math:`\mathbf e_1`.  Straight motion is an isolated
    equilibrium; rotation on a plane (and the planar revolutions with spin) a circle of
    equilibria (the plane's tilt about :math:`\mathbf v`); a helix a cycle on which the
    charged components :math:`(S'_{12}, S'_{13})`, :math:`(\omega'_2, \omega'_3)` (charge 1) and
    :math:`(S'_{22} - S'_{33}, 2S'_{23})` (charge 2) turn uniformly, with period
    :math:`2\pi/|w_1^{\rm adapted}|`.
``"adapted"``
    :math:`\mathbf e_2` along the transverse part of :math:`\mathsf S\mathbf e_1`, so that
    :math:`S'_{13}\equiv 0`; 8 states ``v, S_11, S_22, S_12, S_23, omega_1, omega_2, omega_3`` — the
    full quotient by
    :math:`SO(3)` (8 = 11 - 3).  :math:`\dot S'_{13} = 0` fixes the twist,
    :math:`w_1 = N/S'_{12}` (:func:`frame_rates`): the chart is singular at
    :math:`S'_{12} = 0`.  Rotation and helices are isolated equilibria; the frame then turns
    rigidly and the centre of mass runs on a helix of axis :math:`\mathbf w`
    (:func:`~dynsys.models.particle3d.states.helix_geometry`).
``"planar"``
    The invariant subspace :math:`S'_{13} = S'_{23} = \omega'_1 = \omega'_2 = 0` of the
    comoving chart (motion in a plane, spin normal to it): 5 states
    ``v, S_11, S_22, S_12, omega_3``, polynomial; straight motion and the onset of rotation are
    regular points (the analogue of the 2D chart :math:`(X, Y, v, \omega)`).

Why no chart is regular everywhere: for :math:`v\ne0` the rotations about
:math:`\mathbf e_1` act on the frame components with a fixed point — a deformation
symmetric about :math:`\mathbf v` and a spin along it, which includes straight motion.  The
orbit space has a conical point there, so every 8-dimensional chart is singular at straight
motion; the comoving chart keeps the 9th (gauge) dimension instead and is regular.

References
----------
.. [1] T. Hiraiwa, D. Shitara, T. Ohta, Soft Matter 7, 3083 (2011).
.. [2] M. Tarama, Y. Itino, A. M. Menzel, T. Ohta, Eur. Phys. J. Special Topics 223(1) (2014),
   arXiv:1309.5438.
.. [3] R. L. Bishop, "There is more than one way to frame a curve", Amer. Math. Monthly 82,
   246 (1975) (the twist-free frame).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from functools import cache
from typing import Literal

import numpy as np
import sympy as sp

from dynsys.core.model import ODE, Model, State
from dynsys.core.validate import ModelError
from dynsys.models.particle import spinning_particle
from dynsys.models.particle.tensor import tensor_fields

from .equations import CITATION, cartesian3d_tensors

__all__ = [
    "CHARTS",
    "FRAME_SYMBOLS",
    "Chart",
    "chart_equations",
    "comoving_from_cartesian",
    "comoving_symmetry",
    "frame_rates",
    "reduced_particle3d",
    "to_adapted",
]

Chart = Literal["comoving", "adapted", "planar"]
CHARTS = ("comoving", "adapted", "planar")

_R = {"real": True}
SPEED = sp.Symbol("v", **_R)
S11, S22, S12, S13, S23 = (sp.Symbol(f"S_{k}", **_R) for k in ("11", "22", "12", "13", "23"))
W1, W2, W3 = (sp.Symbol(f"omega_{k}", **_R) for k in "123")
#: The frame components, comoving chart order.
FRAME_SYMBOLS: tuple[sp.Symbol, ...] = (SPEED, S11, S22, S12, S13, S23, W1, W2, W3)
_TWIST = sp.symbols("w_1 w_2 w_3", **_R)

_STATE_DOC = {
    SPEED: ("v", "speed, signed (v -> -v is a rotation by pi about e_3)"),
    S11: ("S'_{11}", "deformation along the velocity"),
    S22: ("S'_{22}", "deformation along e_2 (S'_33 = -S'_11 - S'_22)"),
    S12: ("S'_{12}", "shear between velocity and e_2 (turns the velocity)"),
    S13: ("S'_{13}", "shear between velocity and e_3"),
    S23: ("S'_{23}", "transverse shear e_2-e_3"),
    W1: (r"\omega'_1", "spin along the velocity"),
    W2: (r"\omega'_2", "spin along e_2"),
    W3: (r"\omega'_3", "spin along e_3"),
}


def _frame_matrices(spin: bool) -> tuple[sp.Matrix, sp.Matrix, sp.Matrix, dict]:
    f = tensor_fields(3, spin=spin)
    lab = f.symbols
    frame = [SPEED, 0, 0, S11, S22, S12, S13, S23] + ([W1, W2, W3] if spin else [])
    sub = dict(zip(lab, frame, strict=True))
    return (f.dv.xreplace(sub), f.dS.xreplace(sub), f.dOmega.xreplace(sub),
            {"S": f.S.xreplace(sub), "Omega": f.Omega.xreplace(sub)})


@cache
def _derive(spin: bool, chart: str) -> tuple[dict[sp.Symbol, sp.Expr], tuple[sp.Expr, ...]]:
    fv, fs, fo, fields = _frame_matrices(spin)
    s, om = fields["S"], fields["Omega"]
    w1, w2, w3 = _TWIST
    wm = sp.Matrix([[0, -w3, w2], [w3, 0, -w1], [-w2, w1, 0]])
    vvec = sp.Matrix([SPEED, 0, 0])
    dv = fv - wm * vvec
    # keep v on e_1: rows 2 and 3 vanish (linear in w2, w3 with coefficient v)
    sol = sp.solve([dv[1], dv[2]], [w2, w3], dict=True)[0]
    rates = {w2: sp.expand(sol[w2]), w3: sp.expand(sol[w3])}
    ds = (fs - (wm * s - s * wm)).xreplace(rates)
    do = (fo - (wm * om - om * wm)).xreplace(rates)
    if chart == "adapted":
        on_gauge = {S13: 0}
        ds, do = ds.xreplace(on_gauge), do.xreplace(on_gauge)
        num = ds[0, 2]
        coeff = sp.expand(num).coeff(w1)
        if sp.expand(coeff + S12) != 0:
            raise ModelError("internal: dS'_13/dt is not S'_12 w_1 + ...")
        rates[w1] = sp.cancel(sp.solve(num, w1)[0])
        rates = {k: sp.expand(e.xreplace(on_gauge)) if k != w1 else e
                 for k, e in rates.items()}
        ds, do = ds.xreplace({w1: rates[w1]}), do.xreplace({w1: rates[w1]})
    else:
        rates[w1] = sp.Integer(0)
        ds, do = ds.xreplace({w1: 0}), do.xreplace({w1: 0})
    if (ds - ds.T).applyfunc(sp.simplify) != sp.zeros(3, 3):
        raise ModelError("internal: dS'/dt is not symmetric")
    out = {SPEED: sp.expand(dv[0].xreplace(rates)), S11: ds[0, 0], S22: ds[1, 1],
           S12: ds[0, 1], S13: ds[0, 2], S23: ds[1, 2]}
    if spin:
        out[W1], out[W2], out[W3] = do[1, 2], do[2, 0], do[0, 1]
    if chart == "adapted":
        del out[S13]
        out = {k: sp.cancel(sp.together(e)) for k, e in out.items()}
    else:
        out = {k: sp.expand(e) for k, e in out.items()}
    if chart == "planar":
        plane = {S13: 0, S23: 0, W1: 0, W2: 0}
        for k in (S13, S23, W1, W2):
            if k in out and sp.expand(out[k].xreplace(plane)) != 0:
                raise ModelError("internal: the planar subspace is not invariant")
            out.pop(k, None)
        out = {k: sp.expand(e.xreplace(plane)) for k, e in out.items()}
        rates = {k: sp.expand(e.xreplace(plane)) for k, e in rates.items()}
    return out, (rates[w1], rates[w2], rates[w3])


def chart_equations(chart: Chart = "comoving", *, spin: bool = True
                    ) -> dict[sp.Symbol, sp.Expr]:
    r"""Right-hand sides of the reduced 3D particle in ``chart`` (SymPy).

    Parameters
    ----------
    chart
        ``"comoving"``, ``"adapted"`` or ``"planar"`` (module docstring).
    spin
        Include the spin (``False``: eqs. 1.1-1.2, the Hiraiwa-Shitara-Ohta particle).

    Returns
    -------
    dict
        State symbol → expression (polynomial, rational with denominator :math:`S'_{12}`
        in the adapted chart).
    """
    return dict(_derive(bool(spin), _check_chart(chart))[0])


def frame_rates(chart: Chart = "comoving", *, spin: bool = True) -> tuple[sp.Expr, ...]:
    r"""The frame's angular velocity :math:`(w_1, w_2, w_3)` in frame components, in ``chart``.

    :math:`w_2 = a_1S'_{13} + a_2\omega'_2`, :math:`w_3 = -a_1S'_{12} + a_2\omega'_3`; the twist
    :math:`w_1` is 0 (comoving, planar) or fixed by :math:`\dot S'_{13} = 0` (adapted).
    """
    return _derive(bool(spin), _check_chart(chart))[1]


def _check_chart(chart: str) -> str:
    if chart not in CHARTS:
        raise ModelError(f"chart must be one of {', '.join(CHARTS)}, not {chart!r}")
    return chart


@cache
def reduced_particle3d(chart: Chart = "comoving", *, spin: bool = True) -> Model:
    r"""The rotation-reduced 3D particle as a model.

    Parameters
    ----------
    chart
        ``"comoving"`` (9 states with spin, 6 without; regular everywhere), ``"adapted"``
        (8 / 5 states; singular at :math:`S'_{12} = 0`) or ``"planar"`` (5 / 4 states).
    spin
        Include the spin.

    Returns
    -------
    Model
        Parameters as :func:`~dynsys.models.particle3d.spinning_particle3d` (or the 4 of the
        model without spin); observables ``w_1, w_2, w_3`` (the frame's angular velocity) and
        ``v_axis``, ``omega_rigid`` (:math:`v w_1/|\mathbf w|` and :math:`|\mathbf w|`).

    Examples
    --------
    >>> reduced_particle3d("adapted", spin=False).state_names
    ('v', 'S_11', 'S_22', 'S_12', 'S_23')
    """
    chart = _check_chart(chart)  # type: ignore[assignment]
    eqs, w = _derive(bool(spin), chart)
    names = ("gamma", "kappa", "a1", "a2", "b1", "b2", "b3", "zeta", "c2") if spin else (
        "gamma", "kappa", "a1", "b1")
    by_name = {p.name: p for p in spinning_particle(position=False).parameters}
    wn = sp.sqrt(w[0]**2 + w[1]**2 + w[2]**2)
    obs = {"w_1": w[0], "w_2": w[1], "w_3": w[2], "omega_rigid": wn}
    return ODE(
        f"{'spinning' if spin else 'deformable'} particle 3D ({chart} chart)",
        [State(k, _STATE_DOC[k][0], description=_STATE_DOC[k][1]) for k in eqs],
        list(eqs.values()),
        [by_name[n] for n in names],
        observables=obs,
        citation=CITATION,
        description=(f"Rotation-reduced 3D particle in the {chart} chart (frame e_1 = v/v), "
                     "derived by SymPy from the tensor equations with d = 3."),
        metadata={"particle3d": {"chart": chart, "omega": bool(spin)}},
    )


# --------------------------------------------------------------------------- conversions
def _perpendicular(e1: np.ndarray, hint: np.ndarray) -> np.ndarray:
    """A unit vector normal to ``e1``: the normal part of ``hint``, else of the least-aligned
    axis."""
    h = hint - np.dot(hint, e1) * e1
    if np.linalg.norm(h) < 1e-300:
        axis = np.eye(3)[int(np.argmin(np.abs(e1)))]
        h = axis - np.dot(axis, e1) * e1
    return h / np.linalg.norm(h)


def comoving_from_cartesian(cart_state: np.ndarray, *, spin: bool = True
                            ) -> tuple[np.ndarray, np.ndarray]:
    r"""A Cartesian 3D state in the frame :math:`\mathbf e_1 = \mathbf v/v`,
    :math:`\mathbf e_2` along the transverse part of :math:`\mathsf S\mathbf e_1`.

    Parameters
    ----------
    cart_state
        One state ``(n,)`` of :func:`~dynsys.models.particle3d.spinning_particle3d`
        (or :func:`~dynsys.models.particle3d.deformable_particle3d` with ``spin=False``).
    spin
        Whether it carries the spin.

    Returns
    -------
    state : ndarray
        Comoving-chart state ``(v, S_11, S_22, S_12, S_13, S_23[, omega_1..3])`` with
        :math:`S'_{13} = 0` (so also an adapted-chart state after dropping ``S_13``),
        :math:`v\ge0`, :math:`S'_{12}\ge0`.
    frame : ndarray ``(3, 3)``
        The frame vectors as rows.

    Raises
    ------
    ModelError
        At :math:`v = 0`, where the velocity fixes no frame.
    """
    v, s, w = cartesian3d_tensors(np.asarray(cart_state, dtype=float), spin=spin)
    speed = float(np.linalg.norm(v))
    if not speed > 0:
        raise ModelError("the co-moving frame needs v != 0")
    e1 = v / speed
    e2 = _perpendicular(e1, s @ e1)
    frame = np.array([e1, e2, np.cross(e1, e2)])
    sp_ = frame @ s @ frame.T
    out = [speed, sp_[0, 0], sp_[1, 1], sp_[0, 1], sp_[0, 2], sp_[1, 2]]
    if spin:
        out += list(frame @ w)
    return np.array(out), frame


def to_adapted(comoving_state: np.ndarray, *, spin: bool = True) -> np.ndarray:
    r"""Comoving-chart states → adapted chart, rotating the frame about :math:`\mathbf e_1`.

    Parameters
    ----------
    comoving_state
        ``(..., 9)`` (6 without spin) states of the comoving chart.
    spin
        Whether they carry the spin.

    Returns
    -------
    ndarray ``(..., 8)`` (5 without spin)
        ``(v, S_11, S_22, S_12, S_23[, omega_1..3])`` with :math:`S'_{12} =
        \sqrt{S_{12}^2 + S_{13}^2}\ge 0` (the rotation by :math:`\alpha = \operatorname{atan2}
        (S_{13}, S_{12})`); charge-2 and charge-1 components turn by :math:`2\alpha`,
        :math:`\alpha`.
    """
    y = np.asarray(comoving_state, dtype=float)
    n = 9 if spin else 6
    if y.shape[-1:] != (n,):
        raise ModelError(f"a comoving-chart state {'with' if spin else 'without'} spin has {n} "
                         f"components, got shape {y.shape}")
    v, s11, s22, s12, s13, s23 = (y[..., k] for k in range(6))
    alpha = np.arctan2(s13, s12)
    c, sn = np.cos(alpha), np.sin(alpha)
    s33 = -s11 - s22
    new22 = c * c * s22 + 2 * c * sn * s23 + sn * sn * s33
    new23 = -c * sn * s22 + (c * c - sn * sn) * s23 + c * sn * s33
    cols = [v, s11, new22, np.hypot(s12, s13), new23]
    if spin:
        w1, w2, w3 = y[..., 6], y[..., 7], y[..., 8]
        cols += [w1, c * w2 + sn * w3, -sn * w2 + c * w3]
    return np.stack(cols, axis=-1)


def comoving_symmetry(spin: bool = True) -> Callable[[np.ndarray], np.ndarray]:
    r"""The canonical form of comoving-chart states under the chart's residual symmetry.

    The comoving frame keeps :math:`\mathbf e_1` along :math:`\mathbf v`; rotating it about
    :math:`\mathbf e_1` maps solutions to solutions, so every attractor off the axis comes with
    a circle of rotated copies (a rotating state is a circle of equilibria).  The canonical
    representative of a state is the state turned so that :math:`(S'_{12}, S'_{13})` lies along
    :math:`+\mathbf e_2`, i.e. its adapted-chart coordinates (:func:`to_adapted`).  Passed as
    ``symmetry=`` to :func:`dynsys.classify`, it merges the rotated copies into one attractor;
    mirror images (helices of opposite handedness) stay apart.

    Parameters
    ----------
    spin
        Whether the states carry the spin (9 components) or not (6).

    Returns
    -------
    callable
        ``(..., 9 | 6) -> (..., 8 | 5)``.
    """
    return functools.partial(to_adapted, spin=bool(spin))
