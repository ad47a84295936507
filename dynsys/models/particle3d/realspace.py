r"""Real-space 3D trajectories of the particle, with its ellipsoid drawn along them.

:func:`realspace_trajectory3d` splits a trajectory of the Cartesian model with position
(:func:`~dynsys.models.particle3d.spinning_particle3d` or
:func:`~dynsys.models.particle3d.deformable_particle3d`) into :math:`\mathbf r(t)`,
:math:`\mathbf v(t)`, :math:`\mathsf S(t)`, :math:`\boldsymbol\omega(t)`;
:func:`measure_helix` measures the helix of a converged trajectory from the positions alone
(an independent check of the closed forms of :mod:`~dynsys.models.particle3d.states`);
:func:`plot_trajectory3d` draws it with matplotlib 3D (imported lazily).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from dynsys.core.model import Model
from dynsys.core.validate import ModelError

from .equations import cartesian3d_tensors

if TYPE_CHECKING:
    from mpl_toolkits.mplot3d import Axes3D

__all__ = ["RealSpaceTrajectory3D", "measure_helix", "plot_trajectory3d",
           "realspace_trajectory3d"]


@dataclass(frozen=True)
class RealSpaceTrajectory3D:
    """A 3D particle trajectory: ``t (n,)``, ``r, v, omega (n, 3)``, ``S (n, 3, 3)``."""

    t: np.ndarray
    r: np.ndarray
    v: np.ndarray
    S: np.ndarray
    omega: np.ndarray


def realspace_trajectory3d(model: Model, t: np.ndarray, states: np.ndarray
                           ) -> RealSpaceTrajectory3D:
    """Real-space fields along a trajectory of a Cartesian 3D model with position.

    Parameters
    ----------
    model
        :func:`~dynsys.models.particle3d.spinning_particle3d` or
        :func:`~dynsys.models.particle3d.deformable_particle3d` with ``position=True``.
    t, states
        Times ``(n,)`` and states ``(n, dim)`` (e.g. ``traj.t``, ``traj.y[0]`` of
        :func:`dynsys.integrate`).

    Returns
    -------
    RealSpaceTrajectory3D
    """
    meta = model.metadata.get("particle3d", {})
    if meta.get("chart") != "cartesian" or not meta.get("position"):
        raise ModelError("realspace_trajectory3d needs a Cartesian 3D particle model with "
                         "position")
    y = np.asarray(states, dtype=float)
    t = np.asarray(t, dtype=float)
    if y.ndim != 2 or y.shape != (t.size, model.dim):
        raise ModelError(f"states must have shape ({t.size}, {model.dim}), got {y.shape}")
    v, s, w = cartesian3d_tensors(y, spin=bool(meta.get("omega")))
    return RealSpaceTrajectory3D(t, y[:, -3:].copy(), v.copy(), s, w)


def _circumradius(p: np.ndarray) -> float:
    a, b, c = (np.linalg.norm(p[i] - p[j]) for i, j in ((1, 2), (0, 2), (0, 1)))
    area2 = np.linalg.norm(np.cross(p[1] - p[0], p[2] - p[0]))  # twice the area
    return float(a * b * c / (2.0 * area2))


def measure_helix(traj: RealSpaceTrajectory3D, indices: tuple[int, int, int] | None = None
                  ) -> dict[str, float]:
    r"""Radius, pitch, angular velocity and axis of a helical trajectory, from three samples.

    On a helix :math:`\mathbf v(t)` turns on a cone about the axis :math:`\hat{\mathbf a}`, so
    the tips of three velocity samples span a plane normal to :math:`\hat{\mathbf a}`; the
    positions projected onto that plane lie on a circle of radius :math:`R` (the circumradius
    of the three projections); the advance along :math:`\hat{\mathbf a}` over the time
    between them and the turning angle of the projected velocity give the pitch and
    :math:`\Omega`.  Exact for an exact helix: the accuracy is that of the trajectory.

    Parameters
    ----------
    traj
        A trajectory on the helix (after the transient).
    indices
        Three sample indices less than half a turn apart (default: the first sample and
        the next two whose velocity has turned by about 60° and 120°).

    Returns
    -------
    dict
        ``radius``, ``pitch``, ``angular_velocity``, ``axial_speed`` and ``axis`` (a list).
    """
    v, r, t = traj.v, traj.r, traj.t
    if indices is None:
        i0 = 0
        # angle turned by the velocity, from the first sample (monotonic until half a turn)
        cos = v @ v[i0] / (np.linalg.norm(v, axis=1) * np.linalg.norm(v[i0]))
        turn = np.arccos(np.clip(cos, -1.0, 1.0))
        peak = int(np.argmax(turn))
        if peak < 2:
            raise ModelError("the velocity does not turn: not a helix")
        i1 = int(np.argmin(np.abs(turn[:peak] - turn[peak] / 3)))
        i2 = int(np.argmin(np.abs(turn[:peak] - 2 * turn[peak] / 3)))
        indices = (i0, i1, i2)
    i0, i1, i2 = indices
    normal = np.cross(v[i1] - v[i0], v[i2] - v[i0])
    if not np.linalg.norm(normal) > 0:
        raise ModelError("the three velocity samples are collinear: not a helix")
    axis = normal / np.linalg.norm(normal)
    axial = float(np.dot(v[i0], axis))
    if axial < 0:
        axis, axial = -axis, -axial
    proj = [r[k] - np.dot(r[k], axis) * axis for k in (i0, i1, i2)]
    radius = _circumradius(np.array(proj))
    u0 = v[i0] - axial * axis
    u2 = v[i2] - np.dot(v[i2], axis) * axis
    angle = float(np.arctan2(np.linalg.norm(np.cross(u0, u2)), np.dot(u0, u2)))
    omega = angle / (t[i2] - t[i0])
    advance = float(np.dot(r[i2] - r[i0], axis)) / (t[i2] - t[i0])
    return {"radius": radius, "pitch": float(2 * np.pi * advance / omega),
            "angular_velocity": float(omega), "axial_speed": advance, "axis": axis.tolist()}


def _ellipsoid(centre: np.ndarray, s: np.ndarray, radius: float, n: int = 12
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    lam, vec = np.linalg.eigh(s)
    u, w = np.meshgrid(np.linspace(0, 2 * np.pi, 2 * n), np.linspace(0, np.pi, n))
    sphere = np.stack([np.cos(u) * np.sin(w), np.sin(u) * np.sin(w), np.cos(w)], -1)
    pts = (sphere * (radius * np.exp(lam))) @ vec.T + centre
    return pts[..., 0], pts[..., 1], pts[..., 2]


def plot_trajectory3d(traj: RealSpaceTrajectory3D, ax: Axes3D | None = None, *,
                      n_shapes: int = 10, radius: float = 0.3,
                      line_kw: dict[str, Any] | None = None,
                      shape_kw: dict[str, Any] | None = None) -> Axes3D:
    r"""Draw the centre-of-mass trajectory in 3D and the particle's ellipsoid along it.

    The particle is drawn at ``n_shapes`` equally spaced instants as the ellipsoid with
    principal axes along the eigenvectors of :math:`\mathsf S` and semi-axes
    :math:`R e^{\lambda_i}` (:math:`\lambda_i` the eigenvalues; volume preserving since
    :math:`\operatorname{tr}\mathsf S = 0` — a visualisation choice, the model fixes only the
    quadrupole :math:`\mathsf S`), :math:`R` = ``radius``.

    Parameters
    ----------
    traj
        From :func:`realspace_trajectory3d`.
    ax
        A 3D axes (``projection="3d"``); a new figure if ``None``.
    n_shapes
        Number of ellipsoids (0: the trajectory only).
    radius
        :math:`R`, in the units of :math:`\mathbf r`.
    line_kw, shape_kw
        Keyword arguments of the line (``plot``) and the ellipsoids (``plot_wireframe``).

    Returns
    -------
    mpl_toolkits.mplot3d.Axes3D
    """
    import matplotlib.pyplot as plt

    if n_shapes < 0 or not radius > 0:
        raise ValueError(f"need n_shapes >= 0 and radius > 0, got {n_shapes}, {radius}")
    if ax is None:
        fig = plt.figure()
        ax = fig.add_subplot(projection="3d")
    r = traj.r
    ax.plot(r[:, 0], r[:, 1], r[:, 2], **{"lw": 0.8, "color": "0.3", **(line_kw or {})})
    style = {"color": "C0", "lw": 0.4, **(shape_kw or {})}
    for k in np.linspace(0, traj.t.size - 1, n_shapes).astype(int) if n_shapes else []:
        ax.plot_wireframe(*_ellipsoid(r[k], traj.S[k], radius), **style)
    ax.set_xlabel("$x$")
    ax.set_ylabel("$y$")
    ax.set_zlabel("$z$")
    span = np.ptp(r, axis=0).max() / 2 + radius * 2
    mid = (r.max(axis=0) + r.min(axis=0)) / 2
    ax.set_xlim(mid[0] - span, mid[0] + span)
    ax.set_ylim(mid[1] - span, mid[1] + span)
    ax.set_zlim(mid[2] - span, mid[2] + span)
    return ax
