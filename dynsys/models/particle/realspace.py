r"""Real-space view of a particle trajectory: centre of mass, velocity direction, long axis.

:func:`realspace_trajectory` turns a trajectory of any particle model with position
(Cartesian, regular chart or polar, see :mod:`dynsys.models.particle`) into the
centre of mass :math:`\mathbf r(t)`, the direction of motion :math:`\phi(t)`, the
orientation of the long axis :math:`\theta(t)` (continuous, defined modulo
:math:`\pi`), the deformation :math:`s(t)` and the speed :math:`v(t)`.
:func:`plot_trajectory` draws it with the particle as an ellipse at a few instants,
as in the paper's Figs. 4, 5 and 6 (matplotlib is imported lazily).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from dynsys.core.model import Model
from dynsys.core.validate import ModelError

from .reduced import to_polar

if TYPE_CHECKING:
    from matplotlib.axes import Axes

__all__ = ["RealSpaceTrajectory", "plot_trajectory", "realspace_trajectory"]


@dataclass(frozen=True)
class RealSpaceTrajectory:
    """A particle trajectory in real space (all arrays of shape ``(n_times,)``).

    Attributes
    ----------
    t, x, y
        Times and centre-of-mass coordinates.
    phi
        Direction of the velocity, unwrapped (continuous).
    theta
        Direction of the long axis, unwrapped modulo :math:`\\pi` (continuous).
    s, v
        Deformation :math:`s\\ge0` and speed :math:`v\\ge0`.
    """

    t: np.ndarray
    x: np.ndarray
    y: np.ndarray
    phi: np.ndarray
    theta: np.ndarray
    s: np.ndarray
    v: np.ndarray


def _unwrap_pi(angle: np.ndarray) -> np.ndarray:
    """Unwrap an angle defined modulo pi."""
    return np.unwrap(2.0 * angle) / 2.0


def realspace_trajectory(model: Model, t: np.ndarray, states: np.ndarray) -> RealSpaceTrajectory:
    """Real-space quantities along a trajectory of a particle model with position.

    Parameters
    ----------
    model
        A model from :func:`~dynsys.models.particle.spinning_particle`,
        :func:`~dynsys.models.particle.deformable_particle` (``position=True``) or
        :func:`~dynsys.models.particle.reduced_particle` (``with_phase=True, position=True``).
    t
        Times, shape ``(n,)``.
    states
        States, shape ``(n, model.dim)`` (e.g. ``sol.y.T`` of :func:`scipy.integrate.solve_ivp`).

    Returns
    -------
    RealSpaceTrajectory

    Raises
    ------
    ModelError
        If the model is not a particle model with position, or the shapes do not match.
    """
    info = model.metadata.get("particle")
    if not info or not info.get("position"):
        raise ModelError(
            f"{model.name!r} has no position: use spinning_particle(position=True), "
            "deformable_particle(position=True) or reduced_particle(..., with_phase=True, "
            "position=True)"
        )
    t = np.asarray(t, dtype=float)
    y = np.asarray(states, dtype=float)
    if y.ndim != 2 or y.shape != (t.size, model.dim):
        raise ModelError(f"states must have shape (len(t), {model.dim}) = ({t.size}, "
                         f"{model.dim}), got {y.shape} (pass sol.y.T for a solve_ivp result)")
    name = model.state_names.index
    if info["chart"] == "cartesian":
        vx, vy = y[:, name("v_x")], y[:, name("v_y")]
        sxx, sxy = y[:, name("S_xx")], y[:, name("S_xy")]
        phi = np.unwrap(np.arctan2(vy, vx))
        theta = _unwrap_pi(0.5 * np.arctan2(sxy, sxx))
        s, v = 2.0 * np.hypot(sxx, sxy), np.hypot(vx, vy)
    else:
        # polar layout (s, psi, [omega,] v, phi, x, y)
        polar = to_polar(y, omega=info["omega"]) if info["chart"] == "regular" else y
        k = 3 if info["omega"] else 2
        s, psi, v, phi = polar[:, 0], polar[:, 1], polar[:, k], np.unwrap(polar[:, k + 1])
        theta = phi + _unwrap_pi(psi)
    return RealSpaceTrajectory(t=t, x=y[:, name("x")], y=y[:, name("y")], phi=phi,
                               theta=theta, s=s, v=v)


def plot_trajectory(
    traj: RealSpaceTrajectory,
    ax: Axes | None = None,
    *,
    n_shapes: int = 12,
    radius: float = 0.25,
    line_kw: dict[str, Any] | None = None,
    shape_kw: dict[str, Any] | None = None,
) -> Axes:
    r"""Draw the centre-of-mass trajectory and the particle as ellipses along it.

    The particle is drawn at ``n_shapes`` equally spaced instants as an ellipse of
    semi-axes :math:`R(1 + s/2)` along :math:`\mathbf n = (\cos\theta, \sin\theta)` and
    :math:`R/(1 + s/2)` across it (area preserving; a visualisation choice — the model fixes
    only the quadrupole amplitude :math:`s`), with :math:`R` = ``radius`` in the units of
    :math:`\mathbf r`.  A short line from the centre marks the velocity direction.

    Parameters
    ----------
    traj
        From :func:`realspace_trajectory`.
    ax
        Axes to draw on (a new figure if ``None``).
    n_shapes
        Number of particle outlines (0 for the trajectory only).
    radius
        Radius :math:`R` of the undeformed particle.
    line_kw, shape_kw
        Keyword arguments for the trajectory line (``Axes.plot``) and the ellipses
        (``matplotlib.patches.Ellipse``).

    Returns
    -------
    matplotlib.axes.Axes
    """
    import matplotlib.pyplot as plt
    from matplotlib.patches import Ellipse

    if n_shapes < 0 or radius <= 0:
        raise ValueError(f"need n_shapes >= 0 and radius > 0, got {n_shapes}, {radius}")
    if ax is None:
        _, ax = plt.subplots()
    ax.plot(traj.x, traj.y, **{"lw": 0.8, "color": "0.3", **(line_kw or {})})
    style = {"fill": False, "color": "C0", "lw": 1.0, **(shape_kw or {})}
    for k in np.linspace(0, traj.t.size - 1, n_shapes).astype(int) if n_shapes else []:
        stretch = 1.0 + traj.s[k] / 2.0
        centre = (traj.x[k], traj.y[k])
        ax.add_patch(Ellipse(centre, 2 * radius * stretch, 2 * radius / stretch,
                             angle=float(np.degrees(traj.theta[k])), **style))
        if traj.v[k] > 0:
            tip = radius * stretch * np.array([np.cos(traj.phi[k]), np.sin(traj.phi[k])])
            ax.plot([centre[0], centre[0] + tip[0]], [centre[1], centre[1] + tip[1]],
                    color=style["color"], lw=style["lw"])
    ax.set_aspect("equal")
    ax.set_xlabel("$x$")
    ax.set_ylabel("$y$")
    return ax
