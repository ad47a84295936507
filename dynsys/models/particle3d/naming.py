r"""Names of the 3D particle's states: a naming hook for :func:`dynsys.classify`.

The classifier runs on the comoving chart (:func:`~dynsys.models.particle3d.reduced_particle3d`,
``chart="comoving"``), where straight motion and rotation on a plane are equilibria and a
helix is a cycle that only turns the charged components about the velocity.
:func:`particle3d_state` takes each detected attractor to the adapted chart (the quotient by
all rotations, :func:`~dynsys.models.particle3d.reduced.to_adapted`); if its samples are
constant there it is a relative equilibrium — the frame turns rigidly with angular
velocity :math:`\mathbf w` and :func:`particle3d_geometry` gives the helix.  Rotation on a
plane is a circle of equilibria in the comoving chart (the plane's tilt about the velocity is
free), so Newton's refinement cannot converge there and the detection reports ``unknown``
with its samples collapsed to a point; the hook treats such an attractor as the equilibrium at
its last sample (accurate to the detection's integration tolerance, ~1e-9).

=====================  ==================================================================
name                   rule (tolerances :data:`TOL`)
=====================  ==================================================================
``motionless``         :math:`v = 0` and :math:`\mathsf S = 0` on the attractor
``spinning``           :math:`v = 0`, :math:`\mathsf S\ne 0`
``straight``           relative equilibrium, :math:`v\ne0`, :math:`\mathbf w = 0`,
                       no spin
``straight_spinning``  as ``straight`` with a spin along the velocity
``rotating``           relative equilibrium, :math:`w_1 = 0` (:math:`\mathbf w\perp\mathbf v`:
                       a circle in a plane), no spin — the 2D ``circular``
``revolution_I/II``    as ``rotating`` with a spin (normal to the plane), by the 2D rule
                       (:math:`\omega'_3 S'_{12} < 0`: I) — the 2D names
``helical``            relative equilibrium with :math:`w_1\ne0` and
                       :math:`(w_2, w_3)\ne0`: a helix of radius
                       :math:`R = v\sqrt{w_2^2+w_3^2}/|\mathbf w|^2` and pitch
                       :math:`P = 2\pi v|w_1|/|\mathbf w|^2`
``quasi_periodic``     a cycle of the comoving chart that is not a relative equilibrium
                       (periodic in the quotient, quasi-periodic in real space)
``chaotic``,           the generic types; anything else keeps its generic name
``divergent``
=====================  ==================================================================
"""

from __future__ import annotations

from functools import cache
from typing import Any

import numpy as np
import sympy as sp

from dynsys.core.model import Model

from .reduced import frame_rates, to_adapted
from .states import Helix, helix_geometry

__all__ = ["IC_BOX", "IC_BOX_NO_SPIN", "STATE_NAMES", "TOL", "particle3d_geometry",
           "particle3d_state"]

#: All names :func:`particle3d_state` returns besides the generic ones.
STATE_NAMES = ("motionless", "spinning", "straight", "straight_spinning", "rotating",
               "revolution_I", "revolution_II", "helical", "quasi_periodic", "chaotic",
               "divergent")

#: Absolute tolerances: ``v``, ``S``, ``omega`` are zero below 1e-6 (fixed points are refined
#: to ~1e-10); a relative equilibrium has adapted-chart samples constant to ``invariant``
#: (1e-5: the detection window samples a converged attractor, the O(0.1) oscillations of a
#: genuine quotient cycle are four orders larger); ``w_1`` is zero below 1e-6.
TOL = {"v": 1e-6, "S": 1e-6, "omega": 1e-6, "invariant": 1e-5, "w": 1e-6}

#: Initial conditions of :func:`dynsys.classify` in the comoving chart with spin
#: ``(v, S_11, S_22, S_12, S_13, S_23, omega_1, omega_2, omega_3)``: ``v >= 0`` (one mirror
#: copy), order-one deformations and spins.
IC_BOX = ((0.0, 1.0),) + ((-0.5, 0.5),) * 5 + ((-1.0, 1.0),) * 3
#: The same without spin (6 states).
IC_BOX_NO_SPIN = ((0.0, 1.0),) + ((-0.5, 0.5),) * 5


@cache
def _rates(spin: bool) -> Any:
    from dynsys.models.particle.tensor import PARAMETERS

    from .reduced import FRAME_SYMBOLS

    xs = [s for s in FRAME_SYMBOLS if s.name != "S_13"]
    if not spin:
        xs = xs[:5]
    names = ("gamma", "kappa", "a1", "a2", "b1", "b2", "b3", "zeta", "c2") if spin else (
        "gamma", "kappa", "a1", "b1")
    w = frame_rates("adapted", spin=spin)
    return sp.lambdify([xs, [PARAMETERS[n] for n in names]], list(w), "numpy"), names


def _spin(model: Model) -> bool:
    return model.dim == 9


def _adapted(model: Model, y: np.ndarray) -> np.ndarray:
    return to_adapted(np.asarray(y, dtype=float)[..., :model.dim], spin=_spin(model))


def _effective(attractor: Any) -> tuple[str, np.ndarray]:
    """The attractor's type and point; a circle of equilibria (rotation on a plane in the
    comoving chart) is not isolated, Newton's refinement fails there and the detection
    reports ``unknown`` with samples collapsed to a point: that is an equilibrium."""
    samples = attractor.samples
    if (attractor.kind == "unknown" and samples.size
            and float(np.max(np.ptp(samples, axis=0))) <= TOL["invariant"]):
        return "equilibrium", np.asarray(samples[-1], dtype=float)
    return attractor.kind, np.asarray(attractor.point, dtype=float)


def _relative_equilibrium(attractor: Any, model: Model) -> bool:
    samples = attractor.samples
    kind = _effective(attractor)[0]
    if kind == "equilibrium":
        return True
    if kind != "periodic" or not samples.size:
        return False
    inv = _adapted(model, samples)
    return bool(np.max(np.ptp(inv, axis=0)) <= TOL["invariant"])


def _frame_w(model: Model, point: np.ndarray, params: np.ndarray) -> np.ndarray:
    spin = _spin(model)
    fn, names = _rates(spin)
    values = dict(zip(model.param_names, np.asarray(params, dtype=float), strict=True))
    adapted = _adapted(model, point)
    return np.array(fn(list(adapted), [values[n] for n in names]), dtype=float)


def particle3d_geometry(attractor: Any, model: Model, params: np.ndarray) -> Helix | None:
    """The helix (or circle) of a relative-equilibrium attractor, else ``None``.

    Parameters
    ----------
    attractor, model, params
        As for :func:`particle3d_state` (``model`` the comoving chart).

    Returns
    -------
    Helix or None
        From the frame's angular velocity at ``attractor.point``
        (:func:`~dynsys.models.particle3d.states.helix_geometry`); ``None`` for attractors
        at rest, straight motion or anything that is not a relative equilibrium.
    """
    kind, pt = _effective(attractor)
    if kind not in ("equilibrium", "periodic") or not _relative_equilibrium(attractor, model):
        return None
    z1 = float(np.hypot(pt[3], pt[4]))
    if abs(pt[0]) <= TOL["v"] or z1 <= TOL["S"]:
        return None
    return helix_geometry(pt[0], _frame_w(model, pt, params))


def particle3d_state(attractor: Any, model: Model, params: np.ndarray) -> str:
    """Name an attractor of the comoving-chart 3D particle (with or without spin).

    Parameters
    ----------
    attractor
        From :func:`dynsys.detect` / :func:`dynsys.classify`.
    model
        :func:`~dynsys.models.particle3d.reduced_particle3d` with ``chart="comoving"``.
    params
        Its parameter vector.

    Returns
    -------
    str
        One of :data:`STATE_NAMES`, or the generic type when no rule applies.
    """
    kind, pt = _effective(attractor)
    if kind in ("chaotic", "divergent", "unresolved"):
        return kind
    spin = _spin(model)
    samples = attractor.samples
    if samples.size and np.max(np.abs(samples[:, 0])) <= TOL["v"]:
        return ("motionless" if np.max(np.abs(samples[:, 1:6])) <= TOL["S"] else "spinning")
    if kind not in ("equilibrium", "periodic"):
        return kind
    if not _relative_equilibrium(attractor, model):
        return "quasi_periodic"
    if abs(pt[0]) <= TOL["v"]:
        return "motionless" if np.max(np.abs(pt[1:6])) <= TOL["S"] else "spinning"
    spin_perp = float(np.hypot(pt[7], pt[8])) if spin else 0.0
    if float(np.hypot(pt[3], pt[4])) <= TOL["S"] and spin_perp <= TOL["omega"]:
        return "straight_spinning" if spin and abs(pt[6]) > TOL["omega"] else "straight"
    w = _frame_w(model, pt, params)
    if abs(w[0]) <= TOL["w"]:
        if not spin or np.max(np.abs(pt[6:9])) <= TOL["omega"]:
            return "rotating"
        adapted = _adapted(model, pt)
        return "revolution_I" if adapted[7] * adapted[3] < 0 else "revolution_II"
    return "helical"
