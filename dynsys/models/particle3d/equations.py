r"""Cartesian equations of the deformable self-propelled particle in three dimensions.

Eqs. (1.1)-(1.4) of Tarama, Itino, Menzel & Ohta (2014) with :math:`d = 3`, derived by
:func:`dynsys.models.particle.tensor.tensor_equations` (one derivation for every
:math:`d`): velocity :math:`\mathbf v\in\mathbb R^3`, symmetric traceless
:math:`\mathsf S` (5 components, :math:`S_{zz} = -S_{xx} - S_{yy}`) and the spin vector
:math:`\boldsymbol\omega`,
:math:`\Omega_{\alpha\beta} = \varepsilon_{\alpha\beta\gamma}\omega_\gamma`:

.. math::

    \dot{\mathbf v} &= \gamma\mathbf v - |\mathbf v|^2\mathbf v - a_1\mathsf S\mathbf v
                       - a_2\,\mathbf v\times\boldsymbol\omega,\\
    \dot{\mathsf S} &= -\kappa\mathsf S + b_1(\mathbf v\mathbf v^{\mathsf T}
        - \tfrac13|\mathbf v|^2\mathsf I) + b_2[\mathsf S, \mathsf\Omega]
        + b_3(\mathsf\Omega\mathsf S\mathsf\Omega - \tfrac13\,
              \boldsymbol\omega\!\cdot\!\mathsf S\boldsymbol\omega\,\mathsf I),\\
    \dot{\mathsf\Omega} &= \zeta\mathsf\Omega + \mathsf\Omega^3
        + 4c_2\,\mathsf S\mathsf\Omega\mathsf S,\qquad
    \mathsf\Omega^3 = -|\boldsymbol\omega|^2\mathsf\Omega .

State order ``(v_x, v_y, v_z, S_xx, S_yy, S_xy, S_xz, S_yz, omega_x, omega_y, omega_z[, x, y,
z])``: 11 states (8 without the spin), the centre of mass :math:`\dot{\mathbf r} = \mathbf v`
last.  The planar subspace :math:`v_z = S_{xz} = S_{yz} = \omega_x = \omega_y = 0` is
invariant, but it is *not* the 2D model: :math:`S_{zz} = -b_1 v^2/(3\kappa)\ne 0` there and
the :math:`1/d` of the projections is :math:`1/3` (thresholds move, see
:mod:`dynsys.models.particle3d.states`).

References
----------
.. [1] M. Tarama, Y. Itino, A. M. Menzel, T. Ohta, Eur. Phys. J. Special Topics 223(1) (2014),
   arXiv:1309.5438, eqs. (1.1)-(1.4).
.. [2] T. Hiraiwa, D. Shitara, T. Ohta, "Dynamics of a deformable self-propelled particle in
   three dimensions", Soft Matter 7, 3083 (2011).
"""

from __future__ import annotations

from functools import cache

import numpy as np
import sympy as sp

from dynsys.core.model import ODE, Model, State
from dynsys.core.validate import ModelError
from dynsys.models.particle import PAPER_PARAMS, spinning_particle
from dynsys.models.particle.tensor import PARAMETERS, tensor_equations

__all__ = [
    "CITATION",
    "NO_SPIN_PARAMS",
    "PAPER_PARAMS",
    "POSITION",
    "cartesian3d_tensors",
    "deformable_particle3d",
    "spinning_particle3d",
]

_R = {"real": True}
#: Centre-of-mass symbols ``x, y, z``.
POSITION: tuple[sp.Symbol, ...] = tuple(sp.Symbol(n, **_R) for n in "xyz")

#: The parameters of the 3D particle without spin used in the documentation: the paper's
#: :math:`\kappa, a_1, b_1` (:data:`PAPER_PARAMS`), :math:`B = a_1b_1/(2\kappa) = 1/2`.
NO_SPIN_PARAMS: dict[str, float] = {k: PAPER_PARAMS[k] for k in ("gamma", "kappa", "a1", "b1")}

CITATION = (
    "M. Tarama, Y. Itino, A. M. Menzel, T. Ohta, Eur. Phys. J. Special Topics 223(1) (2014), "
    "arXiv:1309.5438, eqs. (1.1)-(1.4) with d = 3; "
    "T. Hiraiwa, D. Shitara, T. Ohta, Soft Matter 7, 3083 (2011)"
)

_DESCRIPTIONS = {
    "v": "component of the centre-of-mass velocity",
    "S": "component of the symmetric traceless deformation tensor (S_zz = -S_xx - S_yy)",
    "o": "component of the spin vector, Omega_ab = eps_abc omega_c",
    "p": "coordinate of the centre of mass",
}


def _state(sym: sp.Symbol) -> State:
    name = sym.name
    kind = "p" if name in "xyz" else name[0]
    latex = {"v": f"v_{name[2:]}", "S": f"S_{{{name[2:]}}}", "o": rf"\omega_{name[6:]}",
             "p": name}[kind]
    return State(sym, latex, description=f"{name[-1] if kind != 'S' else name[2:]} "
                 + _DESCRIPTIONS[kind])


def _observables(spin: bool) -> dict[str, sp.Expr]:
    e = tensor_equations(3, spin=False)
    vx, vy, vz, sxx, syy, sxy, sxz, syz = list(e)
    szz = -sxx - syy
    obs = {
        "v": sp.sqrt(vx**2 + vy**2 + vz**2),
        # s^2 = (3/2) tr S^2: s for a uniaxial S = s (n n - I/3)
        "s": sp.sqrt(sp.Rational(3, 2) * (sxx**2 + syy**2 + szz**2
                                          + 2 * (sxy**2 + sxz**2 + syz**2))),
        "vSv": (sxx * vx**2 + syy * vy**2 + szz * vz**2
                + 2 * (sxy * vx * vy + sxz * vx * vz + syz * vy * vz)),
    }
    if spin:
        wx, wy, wz = (sp.Symbol(f"omega_{a}", **_R) for a in "xyz")
        obs["omega"] = sp.sqrt(wx**2 + wy**2 + wz**2)
        obs["v_dot_omega"] = vx * wx + vy * wy + vz * wz
    return obs


def _model(spin: bool, position: bool) -> Model:
    eqs = dict(tensor_equations(3, spin=spin))
    if position:
        vx, vy, vz = list(eqs)[:3]
        eqs.update(zip(POSITION, (vx, vy, vz), strict=True))
    names = ("gamma", "kappa", "a1", "a2", "b1", "b2", "b3", "zeta", "c2") if spin else (
        "gamma", "kappa", "a1", "b1")
    by_name = {p.name: p for p in spinning_particle(position=False).parameters}
    params = [by_name[n] for n in names]
    if any(p.symbol != PARAMETERS[p.name] for p in params):
        raise ModelError("internal: parameter symbols of the 2D and 3D particle differ")
    kind = "spinning" if spin else "deformable"
    return ODE(
        f"{kind} particle 3D (Cartesian{', with position' if position else ''})",
        [_state(k) for k in eqs],
        list(eqs.values()),
        params,
        observables=_observables(spin),
        citation=CITATION,
        description=("Eqs. (1.1)-(1.4) in three dimensions" if spin else
                     "Eqs. (1.1)-(1.2) in three dimensions, without spin")
        + ", derived from the tensor equations for general d. Observables: v = |v|, "
          "s = sqrt(3/2 tr S^2), vSv = v.S.v" + (", omega = |omega|, v.omega." if spin else "."),
        metadata={"particle3d": {"chart": "cartesian", "omega": spin, "position": position}},
    )


@cache
def spinning_particle3d(position: bool = True) -> Model:
    r"""The spinning particle in 3D, eqs. (1.1)-(1.4), Cartesian components.

    Parameters
    ----------
    position
        Append the centre of mass ``x, y, z``.

    Returns
    -------
    Model
        11 states (+3), parameters ``gamma, kappa, a1, a2, b1, b2, b3, zeta, c2`` with the 2D
        model's defaults :data:`PAPER_PARAMS`.

    Examples
    --------
    >>> spinning_particle3d(position=False).dim
    11
    """
    return _model(True, bool(position))


@cache
def deformable_particle3d(position: bool = True) -> Model:
    r"""The particle without spin in 3D, eqs. (1.1)-(1.2) with :math:`\mathsf\Omega = 0`.

    The model of Hiraiwa, Shitara & Ohta [2]_ in its lowest-order form (the couplings
    :math:`a_1, b_1` only): 8 states (+3 with the position), parameters
    ``gamma, kappa, a1, b1``.
    """
    return _model(False, bool(position))


def cartesian3d_tensors(y: np.ndarray, *, spin: bool = True
                        ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    r"""Split Cartesian 3D states into :math:`\mathbf v`, :math:`\mathsf S` and the spin.

    Parameters
    ----------
    y
        Shape ``(..., n)``: 11 components with the spin, 8 without, +3 with the position.
    spin
        Whether the states carry the spin (11 and 8 + 3 components cannot be told apart).

    Returns
    -------
    v : ndarray ``(..., 3)``
    S : ndarray ``(..., 3, 3)``
    omega : ndarray ``(..., 3)`` (zeros without spin)
    """
    y = np.asarray(y, dtype=float)
    n = y.shape[-1] if y.ndim else 0
    core = 11 if spin else 8
    if n not in (core, core + 3):
        raise ModelError(f"a Cartesian 3D particle state {'with' if spin else 'without'} spin "
                         f"has {core} or {core + 3} components, got shape {y.shape}")
    v = y[..., :3]
    sxx, syy, sxy, sxz, syz = (y[..., k] for k in range(3, 8))
    szz = -sxx - syy
    s = np.stack([np.stack([sxx, sxy, sxz], -1), np.stack([sxy, syy, syz], -1),
                  np.stack([sxz, syz, szz], -1)], -2)
    omega = y[..., 8:11] if spin else np.zeros(y.shape[:-1] + (3,))
    return v, s, omega
