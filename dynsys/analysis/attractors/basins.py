r"""Basins of attraction at scale: known attractors recognised cheaply, the rest detected.

:func:`basin_fractions` maps every initial condition of a batch to the attractor it reaches,
and returns the attractors with their basin fractions.  Full detection
(:func:`dynsys.analysis.attractors.detection.detect`: sampling, Poincaré section, shooting, Lyapunov
spectrum; about 0.1 s per initial condition on a 3-D flow) is run only for trajectories that
are not recognised cheaply:

1. All trajectories are advanced together, in one batched compiled integration per *chunk*
   of ``chunk`` time units (maps: iterates), with ``n_check`` states sampled per chunk.
2. After each chunk, every sampled state of every unlabelled trajectory is looked up in the
   sampled sets :math:`A_j` of the attractors known so far (k-d trees): the *hit fraction*
   :math:`h_j` is the share of the chunk's states within :math:`\varepsilon` of
   :math:`A_j`, with :math:`\varepsilon` = ``eps`` times the largest extent of the known
   attractors (at least ``eps`` for point attractors).  A trajectory whose hit fraction
   reaches ``hit_fraction`` for some :math:`j` in ``n_confirm`` consecutive chunks is
   labelled :math:`j` (the one with the largest :math:`h_j`, then the smallest mean
   distance).  This is the proximity criterion of Attractors.jl's ``AttractorsViaProximity``
   [1]_, checked on short chunks of the batched integration instead of every step.
3. Trajectories still unlabelled after ``transient`` are handed to full detection, a few at
   a time (``detect_batch``); each new attractor is merged with the known ones
   (:func:`~dynsys.analysis.attractors.classification.same_attractor`) or added to them, and the
   rest are
   checked against the enlarged set after one more chunk.  ``seeds`` (e.g. the attractors of a
   neighbouring parameter value) are detected first, so their attractors are known from the
   start.

A trajectory the integrator stops (divergence, step limit) is labelled ``divergent`` or
``unresolved`` at once.  The fractions are Monte-Carlo estimates over the initial conditions
(seeds are not counted), with binomial standard error :math:`\sqrt{f(1-f)/n}`.

:func:`basins_of_attraction` labels a 2-D grid of initial conditions (two chosen states, the
others fixed) and draws the basins.

Caveat (shared with every proximity method): a long chaotic transient that shadows a known
attractor for ``n_confirm`` chunks is labelled with it; raise ``n_confirm`` or lower ``eps``
when basins are riddled or transients long.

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
from scipy.spatial import cKDTree

from dynsys.analysis.attractors.classification import model_inputs
from dynsys.analysis.attractors.detection import Attractor, DetectOptions, detect, failed_trajectory
from dynsys.core import limits
from dynsys.core.model import Model
from dynsys.core.results import Result, flat_attrs, jsonable, make_meta, new_axis
from dynsys.core.validate import ModelError
from dynsys.integration.drivers import integrate, iterate
from dynsys.integration.inputs import check_backend, check_iterations, check_span, positive

if TYPE_CHECKING:
    import xarray

__all__ = ["BasinFractions", "Basins", "attractor_cloud", "basin_fractions",
           "basins_of_attraction", "set_distance"]

#: Largest grid of :func:`basins_of_attraction` (points per side).
MAX_BASIN_SIDE = 4096


def attractor_cloud(a: Attractor) -> np.ndarray:
    """The sampled set ``(m, dim)`` of an attractor (its refined point for an equilibrium)."""
    if a.kind == "equilibrium" and a.equilibrium is not None:
        return np.asarray(a.equilibrium.point, dtype=float)[None, :]
    if a.samples.size:
        return np.asarray(a.samples, dtype=float)
    return np.asarray(a.point, dtype=float)[None, :]


def set_distance(a: np.ndarray, b: np.ndarray) -> float:
    r"""Symmetric mean nearest-neighbour distance between two sampled sets.

    .. math:: d(A, B) = \max\Bigl(\tfrac{1}{|A|}\sum_{x\in A}\min_{y\in B}\lVert x-y\rVert,\;
              \tfrac{1}{|B|}\sum_{y\in B}\min_{x\in A}\lVert x-y\rVert\Bigr)

    Zero for the same set; for two points their distance.  Less sensitive to a few outlying
    samples than the Hausdorff distance (which takes the maxima instead of the means).
    """
    a = np.atleast_2d(np.asarray(a, dtype=float))
    b = np.atleast_2d(np.asarray(b, dtype=float))
    return float(max(cKDTree(b).query(a)[0].mean(), cKDTree(a).query(b)[0].mean()))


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


def _check_ics(model: Model, ics: Any, what: str = "ics") -> np.ndarray:
    y = np.array(ics, dtype=float, ndmin=2)
    if y.ndim != 2 or y.shape[1] != model.dim:
        raise ModelError(f"{what} must have shape (k, {model.dim}), got {y.shape}")
    if not np.all(np.isfinite(y)):
        raise ValueError(f"{what} must be finite")
    limits.check_count(f"initial conditions ({what})", y.shape[0], limits.MAX_ICS)
    return y


class _Mapper:
    """The known attractors and their k-d trees, the proximity test, and the detection."""

    def __init__(self, model: Model, p: np.ndarray, opts: DetectOptions, eps: float,
                 hit_fraction: float, same_tol: float, backend: str) -> None:
        self.model, self.p, self.opts, self.backend = model, p, opts, backend
        self.eps, self.hit, self.same_tol = eps, hit_fraction, same_tol
        self.attractors: list[Attractor] = []
        self.trees: list[cKDTree | None] = []
        self.radius = eps

    def add(self, a: Attractor) -> int:
        """Label of ``a``: a known attractor it matches, or a new one."""
        from dynsys.analysis.attractors.classification import same_attractor

        for j, b in enumerate(self.attractors):
            if same_attractor(b, a, self.same_tol):
                return j
        self.attractors.append(a)
        ok = a.kind not in ("divergent", "unresolved", "unknown")
        self.trees.append(cKDTree(attractor_cloud(a)) if ok else None)
        clouds = [attractor_cloud(b) for b, t in zip(self.attractors, self.trees)
                  if t is not None]
        extent = max([float(np.max(np.ptp(c, axis=0))) for c in clouds] + [0.0])
        self.radius = self.eps * (extent if extent > 0.0 else 1.0)
        return len(self.attractors) - 1

    def recognise(self, chunk: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Best label ``(k,)`` (``-1``: none) of each trajectory's chunk ``(k, m, dim)``."""
        k, m, _ = chunk.shape
        best = np.full(k, -1, dtype=np.int64)
        if not any(t is not None for t in self.trees) or k == 0:
            return best, np.zeros(k)
        flat = chunk.reshape(k * m, -1)
        finite = np.all(np.isfinite(flat), axis=1)
        score = np.full((k, len(self.trees)), -np.inf)
        for j, tree in enumerate(self.trees):
            if tree is None:
                continue
            d = np.full(k * m, np.inf)
            d[finite] = tree.query(flat[finite], distance_upper_bound=2 * self.radius)[0]
            d = d.reshape(k, m)
            h = np.mean(d <= self.radius, axis=1)
            mean_d = np.where(np.isfinite(d), d, 2 * self.radius).mean(axis=1)
            score[:, j] = np.where(h >= self.hit, h - 1e-3 * mean_d / self.radius, -np.inf)
        j = np.argmax(score, axis=1)
        ok = np.isfinite(score[np.arange(k), j])
        best[ok] = j[ok]
        return best, score[np.arange(k), j]


def _advance(model: Model, y: np.ndarray, p: np.ndarray, chunk: float, n_check: int,
             opts: DetectOptions, backend: str) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                         tuple[str, ...]]:
    """One chunk of every trajectory: sampled states ``(k, n_check, dim)``, end states,
    status, messages."""
    if model.kind == "map":
        steps = int(chunk)
        every = max(steps // n_check, 1)
        tr = iterate(model, y, steps, p, every=every, bound=opts.bound)
        return tr.y[:, 1:], tr.y_final, tr.status, tr.message
    t_eval = np.linspace(chunk / n_check, chunk, n_check)
    tr = integrate(model, y, (0.0, chunk), p, t_eval=t_eval, rtol=opts.rtol, atol=opts.atol,
                   bound=opts.bound, max_steps=opts.max_steps, backend=backend)
    return tr.y, tr.y_final, tr.status, tr.message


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
    chunk
        Length of one recognition chunk (default ``transient / 20``; maps: iterations).
    n_check
        States sampled per chunk for the proximity test.
    eps
        Neighbourhood radius relative to the largest extent of the known attractors.
    hit_fraction, n_confirm
        A trajectory is labelled when at least ``hit_fraction`` of a chunk's states lie within
        the neighbourhood of one attractor in ``n_confirm`` consecutive chunks.
    detect_batch
        Unrecognised trajectories detected per round.
    options, same_tol, backend
        As for :func:`~dynsys.analysis.attractors.classification.classify`.

    Returns
    -------
    BasinFractions

    Raises
    ------
    ValueError, TypeError
        For bad shapes, counts, spans or tolerances, before any work starts.
    """
    p, opts = model_inputs(model, params, options)
    backend = check_backend(backend, model)
    y0 = _check_ics(model, ics)
    if y0.shape[0] == 0:
        raise ValueError("no initial conditions")
    s0 = np.empty((0, model.dim)) if seeds is None else _check_ics(model, seeds, "seeds")
    if model.kind == "map":
        _, transient = check_iterations(1, transient)
        chunk = max(int(chunk if chunk is not None else transient // 20), 1)
    else:
        transient = check_span(transient, None, "basin transient")
        chunk = positive("chunk", chunk if chunk is not None else transient / 20)
    n_check = limits.check_count("n_check", n_check, limits.MAX_GRID_POINTS, minimum=2)
    eps = positive("eps", eps)
    hit_fraction = positive("hit_fraction", hit_fraction)
    if hit_fraction > 1:
        raise ValueError(f"hit_fraction must be in (0, 1], got {hit_fraction}")
    n_confirm = limits.check_count("n_confirm", n_confirm, 1000, minimum=1)
    detect_batch = limits.check_count("detect_batch", detect_batch, limits.MAX_ICS, minimum=1)
    same_tol = positive("same_tol", same_tol)

    mapper = _Mapper(model, p, opts, eps, hit_fraction, same_tol, backend)
    n = y0.shape[0]
    if s0.shape[0]:
        for a in detect(model, s0, p, transient=transient, options=opts, backend=backend):
            mapper.add(a)
    y = y0.copy()
    labels = np.full(n, -1, dtype=np.int64)
    recognised = np.zeros(n, dtype=bool)
    streak = np.zeros(n, dtype=np.int64)
    candidate = np.full(n, -1, dtype=np.int64)
    elapsed = np.zeros(n)
    n_detected = int(s0.shape[0])

    def step(idx: np.ndarray) -> None:
        """Advance trajectories ``idx`` by one chunk and label those recognised."""
        samples, y_end, status, messages = _advance(model, y[idx], p, chunk, n_check, opts,
                                                    backend)
        y[idx] = y_end
        elapsed[idx] += chunk
        for r in np.flatnonzero(status < 0):
            i = idx[r]
            a = failed_trajectory(y0[i], int(status[r]), messages[r])
            assert a is not None
            labels[i] = mapper.add(a)
        live = status >= 0
        best, _ = mapper.recognise(samples)
        for r in np.flatnonzero(live):
            i = idx[r]
            if best[r] >= 0 and best[r] == candidate[i]:
                streak[i] += 1
            else:
                candidate[i] = best[r]
                streak[i] = 1 if best[r] >= 0 else 0
            if streak[i] >= n_confirm:
                labels[i] = candidate[i]
                recognised[i] = True

    while True:
        todo = np.flatnonzero((labels < 0) & (elapsed < transient))
        if todo.size == 0:
            break
        step(todo)
    while True:
        todo = np.flatnonzero(labels < 0)
        if todo.size == 0:
            break
        batch = todo[:detect_batch]
        found = detect(model, y[batch], p, transient=0.0 if model.kind == "ode" else 0,
                       options=opts, backend=backend)
        n_detected += batch.size
        for i, a in zip(batch, found):
            labels[i] = mapper.add(a)
        rest = np.flatnonzero(labels < 0)
        for _ in range(n_confirm):
            rest = rest[labels[rest] < 0]
            if rest.size:
                step(rest)
    counts = np.bincount(labels, minlength=len(mapper.attractors)).astype(float)
    frac = counts / n
    meta = make_meta("proximity recognition of known attractors, full detection of the rest",
                     model.param_dict(p), model=model.name, n_ics=n, n_seeds=int(s0.shape[0]),
                     transient=transient, chunk=chunk, n_check=n_check, eps=eps,
                     hit_fraction=hit_fraction, n_confirm=n_confirm, same_tol=same_tol,
                     options=jsonable(opts), state_names=list(model.state_names),
                     backend=backend)
    return BasinFractions(attractors=tuple(mapper.attractors), labels=labels, fractions=frac,
                          errors=np.sqrt(frac * (1 - frac) / n), initial_conditions=y0,
                          recognised=recognised, n_detected=n_detected, meta=meta,
                          status=np.array([mapper.attractors[j].status for j in labels],
                                          dtype=np.int64),
                          message=tuple(str(mapper.attractors[j].message) for j in labels))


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
