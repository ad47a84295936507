r"""Basins of attraction at scale: known attractors recognised cheaply, the rest detected.

The basin fraction of an attractor is the share of initial conditions that reach it.
:func:`basin_fractions` maps a batch of initial conditions with an
:class:`~dynsys.analysis.attractors.mappers.AttractorMapper`: each attractor is detected once
(:func:`dynsys.analysis.attractors.detection.detect`: sampling, Poincaré section, shooting,
Lyapunov spectrum; about 0.1 s per initial condition on a 3-D flow), the other trajectories
are recognised by their proximity to the attractors known so far (in short chunks of one
batched compiled integration), as Attractors.jl's ``AttractorsViaProximity`` does [1]_; the
method and its caveat are described in :mod:`dynsys.analysis.attractors.mappers`.  ``seeds``
(e.g. the attractors of a neighbouring parameter value) are detected first, so their
attractors are known from the start.  The fractions are Monte-Carlo estimates over the
initial conditions (seeds are not counted), with binomial standard error
:math:`\sqrt{f(1-f)/n}`.

:func:`basins_of_attraction` labels a 2-D grid of initial conditions (two chosen states, the
others fixed) and draws the basins.

References
----------
.. [1] G. Datseris and A. Wagemakers, "Effortless estimation of basins of attraction",
   Chaos 32, 023104 (2022); Attractors.jl documentation, ``AttractorsViaProximity`` and
   ``basins_fractions``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from dynsys.analysis.attractors.detection import Attractor, DetectOptions
from dynsys.analysis.attractors.mappers import (
    AttractorMapper,
    attractor_cloud,
    check_ics,
    set_distance,
)
from dynsys.core import limits
from dynsys.core.model import Model
from dynsys.core.results import Result, flat_attrs, jsonable, make_meta, new_axis
from dynsys.core.validate import ModelError
from dynsys.integration.inputs import check_span

if TYPE_CHECKING:
    import xarray

__all__ = ["BasinFractions", "Basins", "attractor_cloud", "basin_fractions",
           "basins_of_attraction", "set_distance"]

#: Largest grid of :func:`basins_of_attraction` (points per side).
MAX_BASIN_SIDE = 4096


@dataclass(frozen=True)
class BasinFractions(Result):
    """Result of :func:`basin_fractions`.

    Attributes
    ----------
    attractors
        The distinct attractors reached (label ``j`` is ``attractors[j]``).
    labels
        Label of each initial condition ``(n,)``.
    fractions, errors
        Basin fraction of each attractor over the initial conditions (seeds not counted) and
        its binomial standard error.
    initial_conditions
        ``(n, dim)``.
    recognised
        Per initial condition: ``True`` if labelled by proximity, ``False`` if by full
        detection (or by the integrator's failure status).
    n_detected
        Number of trajectories that went through full detection (seeds included).
    status, message
        Per initial condition: those of the attractor it reached (negative for divergent and
        unresolved trajectories).
    """

    attractors: tuple[Attractor, ...] = ()
    labels: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=np.int64))
    fractions: np.ndarray = field(default_factory=lambda: np.empty(0))
    errors: np.ndarray = field(default_factory=lambda: np.empty(0))
    initial_conditions: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))
    recognised: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=bool))
    n_detected: int = 0

    def fraction_of(self, kind: str) -> float:
        """Total basin fraction of the attractors of type ``kind``."""
        return float(sum(f for a, f in zip(self.attractors, self.fractions) if a.kind == kind))

    def to_dict(self) -> dict[str, Any]:
        return {"attractors": [a.to_dict() for a in self.attractors],
                "labels": jsonable(self.labels), "fractions": jsonable(self.fractions),
                "errors": jsonable(self.errors), "n_detected": self.n_detected,
                "recognised": jsonable(self.recognised), "meta": jsonable(self.meta),
                "status": jsonable(self.status), "success": jsonable(self.success)}

    def to_xarray(self) -> xarray.Dataset:
        """``y0(ic, state)``, ``label(ic)``, ``kind(ic)``, ``recognised(ic)``, and per attractor
        ``fraction(attractor)``, ``error(attractor)``."""
        import xarray as xr

        kinds = np.array([a.kind for a in self.attractors] or [""], dtype=str)
        return xr.Dataset(
            {"y0": (("ic", "state"), self.initial_conditions),
             "label": ("ic", self.labels),
             "kind": ("ic", kinds[self.labels] if self.attractors else
                      np.full(self.labels.size, "", dtype=str)),
             "recognised": ("ic", self.recognised),
             "fraction": ("attractor", self.fractions),
             "error": ("attractor", self.errors)},
            coords={"ic": np.arange(self.labels.size),
                    "attractor": np.arange(len(self.attractors)),
                    "state": list(self.meta.get("state_names", range(
                        self.initial_conditions.shape[1])))},
            attrs=flat_attrs(self.meta))


def basin_fractions(
    model: Model,
    params: Mapping[str, float] | Sequence[float] | np.ndarray | None,
    ics: np.ndarray,
    *,
    seeds: np.ndarray | None = None,
    transient: float = 1000.0,
    chunk: float | None = None,
    n_check: int = 40,
    eps: float = 0.02,
    hit_fraction: float = 0.95,
    n_confirm: int = 2,
    detect_batch: int = 4,
    options: DetectOptions | None = None,
    same_tol: float = 0.05,
    backend: str = "numba",
) -> BasinFractions:
    r"""Basin fractions of the attractors reached from ``ics``, detecting each attractor once.

    Parameters
    ----------
    model
        Flow or map.
    params
        Parameter overrides (mapping) or vector.
    ics
        Initial conditions ``(n, dim)``.
    seeds
        States detected first (not counted in the fractions), e.g. the attractors of a
        neighbouring parameter value.
    transient
        Time (maps: iterations) after which unrecognised trajectories go to full detection;
        as ``classify``'s transient.
    chunk, n_check, eps, hit_fraction, n_confirm, detect_batch
        The recognition chunks and the proximity test, as for
        :class:`~dynsys.analysis.attractors.mappers.AttractorMapper` (``chunk`` defaults to
        ``transient / 20``, ``eps`` is relative to the largest extent of the known
        attractors).
    options, same_tol, backend
        As for :func:`~dynsys.analysis.attractors.classification.classify`.

    Returns
    -------
    BasinFractions

    See Also
    --------
    dynsys.analysis.attractors.mappers.AttractorMapper : the mapping, for a caller that keeps
        the attractors found across several batches.

    Raises
    ------
    ValueError, TypeError
        For bad shapes, counts, spans or tolerances, before any work starts.
    """
    if isinstance(model, Model) and model.kind == "ode":
        transient = check_span(transient, None, "basin transient")
    mapper = AttractorMapper(model, params, transient=transient, chunk=chunk, n_check=n_check,
                             eps=eps, hit_fraction=hit_fraction, n_confirm=n_confirm,
                             detect_batch=detect_batch, options=options, same_tol=same_tol,
                             backend=backend)
    y0 = check_ics(model, ics)
    if y0.shape[0] == 0:
        raise ValueError("no initial conditions")
    s0 = np.empty((0, model.dim)) if seeds is None else check_ics(model, seeds, "seeds")
    mapper.seed(s0)
    mapped = mapper.map(y0)
    labels, n = mapped.labels, y0.shape[0]
    attractors = mapper.attractors
    frac = np.bincount(labels, minlength=len(attractors)).astype(float) / n
    meta = make_meta("proximity recognition of known attractors, full detection of the rest",
                     model.param_dict(mapper.params), model=model.name, n_ics=n,
                     n_seeds=int(s0.shape[0]), transient=mapper.transient, chunk=mapper.chunk,
                     n_check=mapper.n_check, eps=mapper.eps, hit_fraction=mapper.hit_fraction,
                     n_confirm=mapper.n_confirm, same_tol=mapper.same_tol,
                     options=jsonable(mapper.options), state_names=list(model.state_names),
                     backend=mapper.backend)
    return BasinFractions(attractors=attractors, labels=labels, fractions=frac,
                          errors=np.sqrt(frac * (1 - frac) / n), initial_conditions=y0,
                          recognised=mapped.recognised, n_detected=mapper.n_detected, meta=meta,
                          status=np.array([attractors[j].status for j in labels],
                                          dtype=np.int64),
                          message=tuple(str(attractors[j].message) for j in labels))


@dataclass(frozen=True)
class Basins(Result):
    """Result of :func:`basins_of_attraction`: labels on a 2-D grid of initial conditions.

    Attributes
    ----------
    x, y
        Grid values of the two varied states (names in ``dims``).
    dims
        Names of the varied states.
    labels
        ``(len(y), len(x))`` attractor label per grid point.
    fractions
        :class:`BasinFractions` of the grid (attractors, fractions, errors).
    """

    x: np.ndarray = field(default_factory=lambda: np.empty(0))
    y: np.ndarray = field(default_factory=lambda: np.empty(0))
    dims: tuple[str, str] = ("", "")
    labels: np.ndarray = field(default_factory=lambda: np.empty((0, 0), dtype=np.int64))
    fractions: BasinFractions = field(default_factory=BasinFractions)

    def to_dict(self) -> dict[str, Any]:
        return {"x": jsonable(self.x), "y": jsonable(self.y), "dims": list(self.dims),
                "labels": jsonable(self.labels), "fractions": self.fractions.to_dict(),
                "meta": jsonable(self.meta)}

    def to_xarray(self) -> xarray.Dataset:
        """``label(dims[1], dims[0])`` with the grid as coordinates, ``kind(attractor)`` and
        ``fraction(attractor)``."""
        import xarray as xr

        fr = self.fractions
        return xr.Dataset(
            {"label": ((self.dims[1], self.dims[0]), self.labels),
             "kind": ("attractor", np.array([a.kind for a in fr.attractors], dtype=str)),
             "fraction": ("attractor", fr.fractions)},
            coords={self.dims[0]: self.x, self.dims[1]: self.y,
                    "attractor": np.arange(len(fr.attractors))},
            attrs=flat_attrs(self.meta))

    def plot(self, ax: Any = None) -> Any:
        """The basins as an image, one colour per attractor, legend with type and fraction."""
        from matplotlib.colors import ListedColormap
        from matplotlib.patches import Patch

        ax = new_axis(ax)
        n = max(len(self.fractions.attractors), 1)
        colours = [f"C{j % 10}" for j in range(n)]
        dx = (self.x[1] - self.x[0]) / 2 if self.x.size > 1 else 0.5
        dy = (self.y[1] - self.y[0]) / 2 if self.y.size > 1 else 0.5
        ax.imshow(self.labels, origin="lower", cmap=ListedColormap(colours), vmin=-0.5,
                  vmax=n - 0.5, interpolation="nearest", aspect="auto",
                  extent=(self.x[0] - dx, self.x[-1] + dx, self.y[0] - dy, self.y[-1] + dy))
        ax.legend(handles=[Patch(color=colours[j], label=f"{j}: {a.kind} ({f:.0%})")
                           for j, (a, f) in enumerate(zip(self.fractions.attractors,
                                                          self.fractions.fractions))],
                  fontsize="small", loc="upper right")
        ax.set_xlabel(self.dims[0])
        ax.set_ylabel(self.dims[1])
        return ax


def basins_of_attraction(
    model: Model,
    params: Mapping[str, float] | Sequence[float] | np.ndarray | None,
    x: Sequence[float] | np.ndarray,
    y: Sequence[float] | np.ndarray,
    *,
    dims: tuple[int | str, int | str] = (0, 1),
    base: Sequence[float] | np.ndarray | None = None,
    **kwargs: Any,
) -> Basins:
    r"""Basins of attraction on a 2-D grid of initial conditions.

    The initial conditions are ``base`` (default: zeros) with states ``dims`` set to every
    pair of ``x`` × ``y``; they are labelled by :func:`basin_fractions` (keyword arguments go
    to it).

    Returns
    -------
    Basins
        ``labels[i, j]`` is the attractor reached from ``(x[j], y[i])``.
    """
    if not isinstance(model, Model):
        raise TypeError(f"expected a dynsys Model, got {type(model).__name__}")
    gx = np.asarray(x, dtype=float).ravel()
    gy = np.asarray(y, dtype=float).ravel()
    for name, g in (("x", gx), ("y", gy)):
        limits.check_count(f"grid size ({name})", g.size, MAX_BASIN_SIDE, minimum=1)
        if not np.all(np.isfinite(g)):
            raise ValueError(f"grid {name} must be finite")
    limits.check_count("grid points", gx.size * gy.size, limits.MAX_ICS, minimum=1)
    names = model.state_names
    idx = []
    for d in dims:
        if isinstance(d, str):
            if d not in names:
                raise ModelError(f"unknown state {d!r}; states: {', '.join(names)}")
            idx.append(names.index(d))
        else:
            idx.append(limits.check_count("dims", d, model.dim - 1))
    if len(idx) != 2 or idx[0] == idx[1]:
        raise ValueError(f"dims must name two different states, got {dims!r}")
    b = np.zeros(model.dim) if base is None else model.state_vector(base)
    X, Y = np.meshgrid(gx, gy)
    ics = np.tile(b, (X.size, 1))
    ics[:, idx[0]] = X.ravel()
    ics[:, idx[1]] = Y.ravel()
    fr = basin_fractions(model, params, ics, **kwargs)
    return Basins(x=gx, y=gy, dims=(names[idx[0]], names[idx[1]]),
                  labels=fr.labels.reshape(gy.size, gx.size), fractions=fr,
                  meta={**fr.meta, "method": "basins on a grid: " + fr.meta["method"]},
                  message=f"{len(fr.attractors)} attractor(s); {int(fr.recognised.sum())} of "
                  f"{fr.labels.size} grid points recognised by proximity")
