r"""Poincaré sections and return maps; map-like systems and the orbit diagram.

A section is a :class:`~dynsys.integration.events.Hyperplane` :math:`\Sigma = \{y : n\cdot y = c\}`
crossed in a given direction.  Its Poincaré (first-return) map
:math:`P:\Sigma\to\Sigma` is represented by :class:`PoincareMap`, which is a
*map-like system* in the sense of :class:`MapLike`: it has ``kind == "map"``, a
``dim`` and a batched ``iterate``.  The map analyses here (:func:`orbit_diagram`,
:func:`map_orbit`, :func:`map_exponents`) accept a discrete
:class:`~dynsys.core.model.Model` and the Poincaré map of a flow interchangeably.

The crossings are located during the compiled integration of :mod:`dynsys.integration.drivers`
by :mod:`dynsys.integration.location` (root finding on the dense output of every accepted
step, several crossings per step resolved); Python runs once per batch of orbits, never per step.

For the spinning particle the paper's return maps (Tarama *et al.*, Eur. Phys. J. Spec. Top. 2014,
Figs. ``qp1``, ``qp2``) are taken in real space, where the centre of mass
crosses a horizontal line: with the Cartesian model with position that is
``PoincareMap(spinning_particle(position=True), Hyperplane("y", y_c, direction=+1))``
and the return map is :math:`x_n \mapsto x_{n+1}` (see ``docs/analysis.md``).

References
----------
.. [1] J. Guckenheimer and P. Holmes, *Nonlinear Oscillations, Dynamical Systems, and
   Bifurcations of Vector Fields* (Springer, 1983), sec. 1.4.
.. [2] G. Datseris and U. Parlitz, *Nonlinear Dynamics: A Concise Introduction Interlaced
   with Code* (Springer, 2022), ch. 4 (Poincaré maps as discrete systems).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Any, Protocol, runtime_checkable

import numpy as np

from dynsys.core import limits
from dynsys.core.model import Model, ModelError
from dynsys.core.results import Result, make_meta, new_axis
from dynsys.integration.drivers import integrate, iterate
from dynsys.integration.events import Hyperplane
from dynsys.integration.inputs import check_iterations, check_span, positive

__all__ = [
    "MapExponents",
    "MapLike",
    "OrbitDiagram",
    "PoincareMap",
    "Returns",
    "map_exponents",
    "map_orbit",
    "orbit_diagram",
    "principal_section",
]

Params = Mapping[str, float] | Sequence[float] | np.ndarray | None

#: Crossings at times up to this after the start are the start point itself (a state on the
#: section to rounding error); they are not returns.
_T_START = 1e-9


@runtime_checkable
class MapLike(Protocol):
    """Protocol of discrete systems accepted by the map analyses.

    ``kind`` is ``"map"``; ``iterate(y0, n, params=None, *, transient=0)``
    returns the orbit as an array ``(k, n + 1, dim)`` for a batch ``y0 (k, dim)``,
    NaN after an orbit stops (divergence, or no further return to a section).
    """

    kind: str
    dim: int

    def iterate(self, y0: np.ndarray, n: int, params: Params = None, *,
                transient: int = 0) -> np.ndarray: ...


def map_orbit(system: Model | MapLike, y0: np.ndarray, n: int, params: Params = None, *,
              transient: int = 0) -> np.ndarray:
    """Orbit ``(k, n + 1, dim)`` of a map :class:`~dynsys.core.model.Model` or any
    :class:`MapLike`."""
    if isinstance(system, Model):
        if system.kind != "map":
            raise ModelError(f"{system.name!r} is a flow; wrap it in a PoincareMap")
        return iterate(system, y0, n, params, transient=transient).y
    if getattr(system, "kind", None) != "map":
        raise TypeError(f"expected a map-like system, got {type(system).__name__}")
    return system.iterate(y0, n, params, transient=transient)


@dataclass(frozen=True)
class Returns:
    """Crossings of a section: times ``(k, n)`` and states ``(k, n, dim)``, NaN-padded.

    ``status`` are the integrator's codes per orbit (``>= 0`` success), and
    ``count`` the number of crossings found per orbit.
    """

    t: np.ndarray
    y: np.ndarray
    count: np.ndarray
    status: np.ndarray

    @property
    def return_times(self) -> np.ndarray:
        """Times between successive crossings, ``(k, n - 1)``."""
        return np.diff(self.t, axis=1)


class PoincareMap:
    r"""The first-return map of a flow to a hyperplane, as a map-like system.

    Parameters
    ----------
    model
        A flow.
    section
        The hyperplane and crossing direction (``terminal`` is ignored).
    params
        Default parameters for :meth:`iterate`.
    max_return_time
        Give up on an orbit when no crossing occurs within this time (the
        state then has no image; the remaining outputs are NaN).
    integrator
        Keyword arguments for :func:`dynsys.integration.drivers.integrate` (``method``,
        ``rtol``, ``atol``, ``dt``, ``bound``...).

    Notes
    -----
    The state of the map is the full state of the flow at the crossing (it
    satisfies :math:`n\cdot y = c`), so ``dim`` equals the flow's dimension and
    all flow-level tools (naming, plotting) apply to its points.
    """

    kind = "map"

    def __init__(self, model: Model, section: Hyperplane, params: Params = None, *,
                 max_return_time: float = 1e3, **integrator: Any) -> None:
        if not isinstance(model, Model):
            raise TypeError(f"expected a dynsys Model, got {type(model).__name__}")
        if model.kind != "ode":
            raise ModelError(f"{model.name!r} is already a map")
        if not isinstance(section, Hyperplane):
            raise TypeError(f"section must be a Hyperplane, got {type(section).__name__}")
        section.normal_vector(model)  # validates
        self.model = model
        self.section = replace(section, terminal=0)
        self.params = model.param_vector(params)
        self.max_return_time = check_span(positive("max_return_time", max_return_time), None,
                                          "max_return_time")
        self.integrator = {"rtol": 1e-10, "atol": 1e-12, **integrator}
        self.dim = model.dim
        self.state_names = model.state_names
        self.name = f"Poincaré map of {model.name}"

    def __repr__(self) -> str:
        return f"<PoincareMap of {self.model.name!r} on {self.section}>"

    def crossings(self, y0: np.ndarray, n: int, params: Params = None, *,
                  transient: int = 0) -> Returns:
        """Crossings ``transient + 1 ... transient + n`` of the orbits from ``y0 (k, dim)``."""
        p = self.params if params is None else params
        n, transient = check_iterations(n, transient, minimum=0)
        total = transient + n
        # one spare event: a start on the section (to rounding) may register at t ~ 0
        sec = replace(self.section, terminal=total + 1)
        traj = integrate(self.model, y0, (0.0, (total + 1) * self.max_return_time), p,
                         t_eval=np.empty(0), events=sec, max_events=total + 1,
                         **self.integrator)
        t_all, y_all = traj.t_events[:, 0], traj.y_events[:, 0]
        spurious = t_all[:, 0] <= _T_START
        t = np.where(spurious[:, None], t_all[:, 1:], t_all[:, :-1])[:, transient:total]
        y = np.where(spurious[:, None, None], y_all[:, 1:], y_all[:, :-1])[:, transient:total]
        found = np.minimum(traj.n_events[:, 0], total + 1) - spurious
        return Returns(t=t, y=y, count=np.clip(np.minimum(found, total) - transient, 0, None),
                       status=traj.status)

    @cached_property
    def _tangent_map(self) -> PoincareMap:
        """The same section for the tangent system (normal padded with zeros)."""
        n = self.dim
        normal = self.section.normal_vector(self.model)
        sec = replace(self.section, normal=tuple(np.concatenate([normal, np.zeros(n * n)])))
        return PoincareMap(self.model.tangent(), sec, self.params,
                           max_return_time=self.max_return_time, **self.integrator)

    def step_with_jacobian(self, y: np.ndarray, params: Params = None
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        r"""One return from each row of ``y (k, dim)`` with the Jacobian of the map.

        .. math:: DP(x) = \Bigl(I - \frac{f(y)\,n^{\mathsf T}}{n\cdot f(y)}\Bigr)\Phi(\tau),
                  \qquad y = P(x) = \varphi_\tau(x),

        with :math:`\Phi` the monodromy over the return time :math:`\tau`, from the
        variational equations (``model.tangent()``) integrated to the crossing; the
        projection removes the component along the flow that the variable return
        time absorbs [1]_.  One eigenvalue of :math:`DP` is 0 (the normal direction).

        Returns
        -------
        tau, images, jacobians
            ``(k,)``, ``(k, dim)``, ``(k, dim, dim)``; NaN where no return occurred.
        """
        n = self.dim
        normal = self.section.normal_vector(self.model)
        y = np.atleast_2d(np.asarray(y, dtype=float))
        aug = np.concatenate([y, np.broadcast_to(np.eye(n).ravel(), (y.shape[0], n * n))], axis=1)
        ret = self._tangent_map.crossings(aug, 1, params)
        images = ret.y[:, 0, :n]
        phi = ret.y[:, 0, n:].reshape(-1, n, n)
        p = self.params if params is None else self.model.param_vector(params)
        f = self.model.compiled.eval_rhs(0.0, np.nan_to_num(images), p).reshape(-1, n)
        proj = np.eye(n) - f[:, :, None] * normal[None, None, :] / (f @ normal)[:, None, None]
        return ret.t[:, 0], images, proj @ phi

    def iterate(self, y0: np.ndarray, n: int, params: Params = None, *,
                transient: int = 0) -> np.ndarray:
        """Orbit ``(k, n + 1, dim)``; row 0 is the ``transient``-th crossing (or ``y0``)."""
        y0 = np.atleast_2d(np.asarray(y0, dtype=float))
        n, transient = check_iterations(n, transient, minimum=0)
        ret = self.crossings(y0, n if transient == 0 else n + 1, params,
                             transient=max(transient - 1, 0))
        if transient == 0:
            return np.concatenate([y0[:, None, :], ret.y], axis=1)
        return ret.y


@dataclass(frozen=True)
class MapExponents(Result):
    r"""Lyapunov exponents of a map-like system (per iterate).

    Attributes
    ----------
    exponents, error
        ``(k, dim)``, decreasing, and standard errors from ``blocks`` block means.
    mean_return_time
        For a Poincaré map, the mean return time per trajectory ``(k,)``:
        ``exponents / mean_return_time`` are the flow's exponents (the
        non-trivial ones; the flow's zero exponent has no counterpart, and the
        map's last exponent is :math:`-\infty`, the direction off the section).
        ``None`` for a discrete model.
    """

    exponents: np.ndarray = None  # type: ignore[assignment]
    error: np.ndarray = None  # type: ignore[assignment]
    mean_return_time: np.ndarray | None = None


def map_exponents(system: Model | PoincareMap, y0: np.ndarray, n: int, params: Params = None,
                  *, transient: int = 0, blocks: int = 10) -> MapExponents:
    r"""Lyapunov exponents of a discrete :class:`~dynsys.core.model.Model` or a
    :class:`PoincareMap`.

    Models go to :func:`dynsys.analysis.lyapunov.lyapunov_spectrum` (compiled tangent map).
    A Poincaré map is advanced one return at a time for the whole batch
    (:meth:`PoincareMap.step_with_jacobian`), the tangent basis re-orthonormalised
    by a QR decomposition after every return (Benettin *et al.* 1980):
    :math:`\lambda_i = rac1n\sum_j \ln|R^{(j)}_{ii}|`.

    Parameters
    ----------
    system
        A map model or a Poincaré map.
    y0
        Initial states ``(k, dim)`` (or one state).
    n, transient
        Iterates measured, after ``transient`` discarded.
    blocks
        Number of blocks for the standard error.
    """
    y = np.atleast_2d(np.asarray(y0, dtype=float))
    n, transient = check_iterations(n, transient, minimum=2)
    blocks = limits.check_count("blocks", blocks, n, minimum=2)
    if isinstance(system, Model):
        from dynsys.analysis.lyapunov import lyapunov_spectrum

        res = lyapunov_spectrum(system, y, params, T=n, transient=transient, blocks=blocks)
        return MapExponents(meta=res.meta, exponents=res.exponents, error=res.error)
    if not isinstance(system, PoincareMap):
        raise TypeError(f"expected a map Model or a PoincareMap, got {type(system).__name__}")
    if transient:
        y = system.iterate(y, 0, params, transient=transient)[:, 0]
    k, d = y.shape
    q = np.broadcast_to(np.eye(d), (k, d, d)).copy()
    logs = np.empty((n, k, d))
    tau = np.empty((n, k))
    with np.errstate(divide="ignore", invalid="ignore"):
        for j in range(n):
            tau[j], y, dp = system.step_with_jacobian(y, params)
            q, r = np.linalg.qr(dp @ q)
            logs[j] = np.log(np.abs(np.diagonal(r, axis1=1, axis2=2)))
        lam = logs.mean(axis=0)
        ends = np.array_split(np.arange(n), blocks)
        est = np.array([logs[e].mean(axis=0) for e in ends])
        err = est.std(axis=0, ddof=1) / np.sqrt(blocks)
    order = np.argsort(-np.nan_to_num(lam, nan=-np.inf), axis=1)
    return MapExponents(
        meta=make_meta("QR (Benettin) on the Poincaré map", system.model.param_dict(
            system.params if params is None else params), n=n, transient=transient,
            blocks=blocks),
        exponents=np.take_along_axis(lam, order, 1), error=np.take_along_axis(err, order, 1),
        mean_return_time=tau.mean(axis=0),
    )


def principal_section(samples: np.ndarray, direction: int = 1) -> Hyperplane:
    r"""A hyperplane through the mean of ``samples (m, dim)``, normal to their principal axis.

    The normal is the leading eigenvector of the sample covariance (PCA), with
    the sign fixed so that its largest component is positive.  A simple closed
    curve is cut by this hyperplane once in each direction per turn, so a
    period-``k`` cycle gives ``k`` distinct points — the generic choice of
    section used by :mod:`dynsys.analysis.detection` when none is given.
    """
    x = np.asarray(samples, dtype=float)
    if x.ndim != 2 or x.shape[0] < 2 or not np.all(np.isfinite(x)):
        raise ValueError(f"samples must be a finite (m, dim) array with m >= 2, got shape "
                         f"{x.shape}")
    mean = x.mean(axis=0)
    cov = np.cov((x - mean).T)
    w, v = np.linalg.eigh(np.atleast_2d(cov))
    normal = v[:, -1]
    normal = normal * np.sign(normal[np.argmax(np.abs(normal))])
    return Hyperplane(tuple(normal), float(normal @ mean), direction=direction)


@dataclass(frozen=True)
class OrbitDiagram(Result):
    """Result of :func:`orbit_diagram`; ``points[i, j]`` is iterate ``j`` at ``values[i]``."""

    parameter: str = ""
    values: np.ndarray = None  # type: ignore[assignment]
    points: np.ndarray = None  # type: ignore[assignment]
    coordinate: str = ""

    def plot(self, ax: Any = None) -> Any:
        """The classic bifurcation picture: kept iterates against the parameter."""
        ax = new_axis(ax)
        x = np.repeat(self.values, self.points.shape[1])
        ax.plot(x, self.points.ravel(), ",k")
        ax.set_xlabel(self.parameter)
        ax.set_ylabel(self.coordinate)
        return ax


def orbit_diagram(
    system: Model | MapLike,
    parameter: str,
    values: Sequence[float] | np.ndarray,
    y0: np.ndarray,
    *,
    params: Mapping[str, float] | None = None,
    n_transient: int = 500,
    n_keep: int = 200,
    coordinate: int | str = 0,
) -> OrbitDiagram:
    r"""Orbit (bifurcation) diagram of a discrete model or a Poincaré map over one parameter.

    Parameters
    ----------
    system
        A map :class:`~dynsys.core.model.Model` or any :class:`MapLike`
        (e.g. a :class:`PoincareMap`).
    parameter, values
        The swept parameter and its values; all values run as one batch.
    y0
        Initial state (the same for every value).
    params
        Other parameter overrides.
    n_transient, n_keep
        Iterates discarded, then kept.
    coordinate
        State index or name recorded.

    Returns
    -------
    OrbitDiagram
    """
    model = system if isinstance(system, Model) else system.model  # type: ignore[attr-defined]
    vals = np.asarray(values, dtype=float).ravel()
    if vals.size == 0 or not np.all(np.isfinite(vals)):
        raise ValueError(f"values of {parameter!r} must be finite and not empty")
    limits.check_count("parameter values", vals.size, limits.MAX_GRID_POINTS)
    n_keep, n_transient = check_iterations(n_keep, n_transient)
    sweep = {**(params or {}), parameter: vals}
    p = np.array([model.param_vector({k: (v[i] if k == parameter else v)
                                      for k, v in sweep.items()}) for i in range(vals.size)])
    if isinstance(coordinate, str):
        if coordinate not in model.state_names:
            raise ModelError(f"unknown state {coordinate!r}; states of {model.name!r}: "
                             f"{', '.join(model.state_names)}")
        j = model.state_names.index(coordinate)
    else:
        j = limits.check_count("coordinate", coordinate, model.dim - 1)
    y = np.broadcast_to(np.asarray(y0, dtype=float), (vals.size, model.dim))
    orbit = map_orbit(system, y, n_keep - 1, p, transient=n_transient)
    return OrbitDiagram(
        meta=make_meta("orbit diagram", model.param_dict(p[0]), n_transient=n_transient,
                       n_keep=n_keep, system=repr(system)),
        parameter=parameter, values=vals, points=orbit[:, :, j],
        coordinate=model.state_names[j],
    )
