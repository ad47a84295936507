r"""Attractors followed across a parameter, and hysteresis sweeps.

:func:`follow` finds the attractors at each value :math:`p_i` of one parameter and tracks them
from value to value (global continuation in the sense of Attractors.jl's
``global_continuation`` with ``AttractorSeedContinueMatch`` / ``RecurrencesFindAndMatch``
[1]_):

1. **Seeds.** At :math:`p_i` the initial conditions are ``n_ics`` fresh states drawn with a
   seeded generator (``numpy.random.default_rng([seed, i])``) plus, as extra seeds, a point of
   every attractor found at :math:`p_{i-1}` (kicked by ``kick`` times its extent, so that an
   attractor that lost stability is left).  Basin fractions count the fresh states only.
2. **Recognition.** They are mapped by
   :func:`dynsys.analysis.attractors.basins.basin_fractions`: the seeds are detected first;
   fresh states that land on a known attractor are recognised cheaply, the rest go through
   full detection.
3. **Matching.** The attractors at :math:`p_i` are matched one-to-one to the attractors
   already tracked by the set distance :func:`~dynsys.analysis.attractors.mappers.set_distance`
   between their sampled sets (the optimal assignment minimising the total distance,
   :func:`scipy.optimize.linear_sum_assignment`), first to those present at
   :math:`p_{i-1}`, then to those that vanished earlier (compared with their last sampled
   set), so an attractor that vanishes and returns keeps its ID.  A pair farther apart than
   ``threshold`` is not matched: the attractor gets a new ID.  Divergent (and unresolved)
   trajectories are one pseudo-attractor each, matched by type.

:func:`hysteresis` follows one attractor upward then downward through the values, each value
started from the previous value's final state: a state that jumps at different values in the
two directions reveals coexistence (a hysteresis loop).

References
----------
.. [1] G. Datseris, K. L. Rossi, A. Wagemakers, "Framework for global stability analysis of
   dynamical systems", Chaos 33, 073151 (2023); Attractors.jl documentation,
   ``global_continuation``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from dynsys import _moved
from dynsys.analysis.attractors.basins import basin_fractions
from dynsys.analysis.attractors.classification import Namer, generic_name
from dynsys.analysis.attractors.detection import Attractor, DetectOptions, detect
from dynsys.analysis.attractors.mappers import attractor_cloud, set_distance
from dynsys.core import limits
from dynsys.core.model import Model
from dynsys.core.progress import advance
from dynsys.core.results import Result, flat_attrs, jsonable, make_meta, new_axis
from dynsys.core.validate import ModelError
from dynsys.integration.inputs import (
    check_backend,
    check_box,
    check_iterations,
    check_span,
    positive,
)

if TYPE_CHECKING:
    import xarray

__all__ = ["FollowResult", "Hysteresis", "TrackedAttractor", "follow", "hysteresis"]

#: Sampler of fresh initial conditions: ``sampler(rng, k) -> (k, dim)``.
Sampler = Callable[[np.random.Generator, int], np.ndarray]

_PSEUDO = ("divergent", "unresolved")


def _param_values(model: Model, param: str, values: Any,
                  params: Mapping[str, float] | None) -> tuple[np.ndarray, np.ndarray]:
    if not isinstance(model, Model):
        raise TypeError(f"expected a dynsys Model, got {type(model).__name__}")
    if param not in model.param_names:
        raise ModelError(f"unknown parameter {param!r}; parameters: "
                         f"{', '.join(model.param_names)}")
    vals = np.asarray(values, dtype=float).ravel()
    if vals.size == 0 or not np.all(np.isfinite(vals)):
        raise ValueError(f"values of {param!r} must be finite and not empty")
    limits.check_count("parameter values", vals.size, limits.MAX_GRID_POINTS)
    fixed = dict(params or {})
    if param in fixed:
        raise ValueError(f"{param!r} is the followed parameter; do not fix it too")
    P = np.array([model.param_vector({**fixed, param: v}) for v in vals])
    return vals, P


@dataclass(frozen=True)
class TrackedAttractor:
    """One attractor followed across the values: ``None`` where it is absent."""

    id: int
    name: str
    attractors: tuple[Attractor | None, ...]
    basin_fraction: tuple[float | None, ...]
    basin_error: tuple[float | None, ...]

    def to_dict(self) -> dict[str, Any]:
        return {"id": self.id, "state": self.name,
                "basin_fraction": jsonable(list(self.basin_fraction)),
                "basin_error": jsonable(list(self.basin_error)),
                "kind": [None if a is None else a.kind for a in self.attractors]}


@dataclass(frozen=True)
class FollowResult(Result):
    """Result of :func:`follow`.

    Attributes
    ----------
    param, values
        The followed parameter and its values.
    tracked
        The attractors, by ID (IDs count from 1 in order of appearance).
    names
        ``names[i][id]``: the state name of attractor ``id`` at ``values[i]``.
    """

    param: str = ""
    values: np.ndarray = field(default_factory=lambda: np.empty(0))
    tracked: tuple[TrackedAttractor, ...] = ()
    names: tuple[Mapping[int, str], ...] = ()
    state_names: tuple[str, ...] = ()

    @property
    def ids(self) -> tuple[int, ...]:
        return tuple(t.id for t in self.tracked)

    def __getitem__(self, ident: int) -> TrackedAttractor:
        for t in self.tracked:
            if t.id == ident:
                return t
        raise KeyError(ident)

    def to_dict(self) -> dict[str, Any]:
        """``{"param", "values", "attractors": [{"id", "state", "basin_fraction", ...}]}``."""
        return {"param": self.param, "values": jsonable(self.values),
                "attractors": [t.to_dict() for t in self.tracked], "meta": jsonable(self.meta)}

    def to_xarray(self) -> xarray.Dataset:
        """Dataset over ``(param, attractor)``: ``basin_fraction``, ``basin_error``,
        ``lambda1``, ``period`` (time for flows, iterations for maps; NaN unless periodic),
        ``period_k``, ``name``, ``kind``, and ``mean``/``min``/``max`` of each state over the
        attractor's samples ``(param, attractor, state)``; NaN (or ``""``) where absent."""
        import xarray as xr

        nv, na, d = self.values.size, len(self.tracked), len(self.state_names)
        frac = np.full((nv, na), np.nan)
        err = np.full((nv, na), np.nan)
        lam = np.full((nv, na), np.nan)
        per = np.full((nv, na), np.nan)
        perk = np.zeros((nv, na), dtype=np.int64)
        stats = {s: np.full((nv, na, d), np.nan) for s in ("mean", "min", "max")}
        name = np.full((nv, na), "", dtype=object)
        kind = np.full((nv, na), "", dtype=object)
        for j, t in enumerate(self.tracked):
            for i, a in enumerate(t.attractors):
                if a is None:
                    continue
                frac[i, j] = t.basin_fraction[i]
                err[i, j] = t.basin_error[i]
                if a.lyapunov.size:
                    lam[i, j] = a.lyapunov[0]
                if a.kind == "periodic" and a.orbit is not None:
                    per[i, j] = a.orbit.period
                    perk[i, j] = a.period_k or 0
                if a.kind not in _PSEUDO:
                    c = attractor_cloud(a)
                    stats["mean"][i, j], stats["min"][i, j], stats["max"][i, j] = (
                        c.mean(axis=0), c.min(axis=0), c.max(axis=0))
                name[i, j] = self.names[i].get(t.id, a.kind)
                kind[i, j] = a.kind
        dims = (self.param, "attractor")
        data = {"basin_fraction": (dims, frac), "basin_error": (dims, err),
                "lambda1": (dims, lam), "period": (dims, per), "period_k": (dims, perk),
                "name": (dims, name.astype(str)), "kind": (dims, kind.astype(str))}
        for s, v in stats.items():
            data[s] = ((*dims, "state"), v)
        return xr.Dataset(data, coords={self.param: self.values, "attractor": list(self.ids),
                                        "state": list(self.state_names)},
                          attrs=flat_attrs(self.meta))

    def plot(self, ax: Any = None) -> Any:
        """Basin fractions against the parameter as stacked bands, one colour per ID."""
        ax = new_axis(ax)
        frac = np.nan_to_num(np.array([[f if f is not None else 0.0 for f in t.basin_fraction]
                                       for t in self.tracked]).reshape(len(self.tracked), -1))
        base = np.zeros(self.values.size)
        for j, t in enumerate(self.tracked):
            ax.fill_between(self.values, base, base + frac[j], step=None, alpha=0.8,
                            color=f"C{j % 10}", label=f"{t.id}: {t.name}")
            base = base + frac[j]
        ax.set_xlabel(self.param)
        ax.set_ylabel("basin fraction")
        ax.set_ylim(0, 1)
        ax.legend(fontsize="small")
        return ax

    def plot_observable(self, state: int | str = 0, ax: Any = None) -> Any:
        """Mean of one state over each attractor against the parameter, with its min–max
        range as a band."""
        ax = new_axis(ax)
        j = self.state_names.index(state) if isinstance(state, str) else int(state)
        ds = self.to_xarray()
        for n, ident in enumerate(self.ids):
            sub = ds.sel(attractor=ident).isel(state=j)
            ax.plot(self.values, sub["mean"], "o-", ms=3, color=f"C{n % 10}",
                    label=f"{ident}: {self[ident].name}")
            ax.fill_between(self.values, sub["min"], sub["max"], alpha=0.25,
                            color=f"C{n % 10}")
        ax.set_xlabel(self.param)
        ax.set_ylabel(self.state_names[j])
        ax.legend(fontsize="small")
        return ax


def _match(current: list[Attractor], tracks: dict[int, Attractor], previous: set[int],
           threshold: float) -> list[int | None]:
    """IDs for ``current`` (``None``: new), one-to-one, previous-value tracks first."""
    from scipy.optimize import linear_sum_assignment

    out: list[int | None] = [None] * len(current)
    for i, a in enumerate(current):  # pseudo-attractors match by type
        if a.kind in _PSEUDO:
            out[i] = next((k for k, b in tracks.items() if b.kind == a.kind), None)
    used = {k for k in out if k is not None}
    for pool in (sorted(previous), sorted(set(tracks) - previous)):
        rows = [i for i, a in enumerate(current) if out[i] is None and a.kind not in _PSEUDO]
        cols = [k for k in pool if k not in used and tracks[k].kind not in _PSEUDO]
        if not rows or not cols:
            continue
        dist = np.array([[set_distance(attractor_cloud(current[i]), attractor_cloud(tracks[k]))
                          for k in cols] for i in rows])
        r, c = linear_sum_assignment(np.where(dist <= threshold, dist, 1e300))
        for ri, ci in zip(r, c):
            if dist[ri, ci] <= threshold:
                out[rows[ri]] = cols[ci]
                used.add(cols[ci])
    return out


@_moved.renamed(ics="n_ics")
def follow(
    model: Model,
    param: str,
    values: Sequence[float] | np.ndarray,
    *,
    params: Mapping[str, float] | None = None,
    n_ics: int = 100,
    seed: int = 0,
    ic_box: Sequence[tuple[float, float]] | None = None,
    sampler: Sampler | None = None,
    transient: float = 1000.0,
    threshold: float | None = None,
    kick: float = 1e-3,
    namer: Namer | None = None,
    options: DetectOptions | None = None,
    backend: str = "numba",
    **mapper: Any,
) -> FollowResult:
    r"""Follow the attractors of ``model`` and their basin fractions across ``param``.

    Parameters
    ----------
    model
        Flow or map.
    param, values
        The parameter and its values, in the order followed.
    params
        The other parameters (overrides of the defaults).
    n_ics, seed
        Fresh initial conditions per value, drawn with ``default_rng([seed, i])`` uniformly
        from ``ic_box`` (default :math:`[-1, 1]^{\dim}`) or by ``sampler(rng, n_ics)``.
    transient
        As for :func:`~dynsys.analysis.attractors.classification.classify`.
    threshold
        Largest set distance for a match (default: a tenth of the largest side of the
        bounding box of the first value's initial conditions and attractors).
    kick
        Seeds from the previous value are displaced by ``kick`` times the attractor's extent
        (at least ``kick``), seeded.
    namer
        Naming hook (default :func:`~dynsys.analysis.attractors.classification.generic_name`).
    options, backend
        As for ``classify``.
    **mapper
        Passed to :func:`~dynsys.analysis.attractors.basins.basin_fractions` (``eps``, ``chunk``,
        ...).

    Returns
    -------
    FollowResult
    """
    vals, P = _param_values(model, param, values, params)
    n = limits.check_count("initial conditions (n_ics)", n_ics, limits.MAX_ICS, minimum=1)
    seed = limits.check_count("seed", seed, 2**63 - 1)
    namer = namer or generic_name
    if not callable(namer):
        raise TypeError(f"namer must be callable, got {type(namer).__name__}")
    backend = check_backend(backend, model)
    if model.kind == "map":
        _, transient = check_iterations(1, transient)
    else:
        transient = check_span(transient, None, "follow transient")
    limits.check_work("follow", len(vals) * n, transient)
    kick = float(kick)
    if not (np.isfinite(kick) and kick >= 0):
        raise ValueError(f"kick must be finite and >= 0, got {kick}")
    if sampler is None:
        box = check_box(ic_box if ic_box is not None else [(-1.0, 1.0)] * model.dim,
                        model.dim)

        def sampler(rng: np.random.Generator, k: int) -> np.ndarray:
            return rng.uniform(box[:, 0], box[:, 1], size=(k, model.dim))
    elif not callable(sampler):
        raise TypeError(f"sampler must be callable, got {type(sampler).__name__}")
    first = np.asarray(sampler(np.random.default_rng([seed, 0]), n), dtype=float)
    if first.shape != (n, model.dim):
        raise ModelError(f"sampler returned shape {first.shape}, expected {(n, model.dim)}")
    if threshold is not None:
        threshold = positive("threshold", threshold)
    opts = options or DetectOptions()

    tracks: dict[int, Attractor] = {}
    history: dict[int, list[tuple[Attractor, float, float] | None]] = {}
    names: list[dict[int, str]] = []
    previous: set[int] = set()
    next_id = 1
    for i, p in enumerate(P):
        rng = np.random.default_rng([seed, i])
        fresh = first if i == 0 else np.asarray(sampler(rng, n), dtype=float)
        seeds = []
        for k in sorted(previous):
            a = tracks[k]
            if a.kind in _PSEUDO:
                continue
            c = attractor_cloud(a)
            size = max(float(np.max(np.ptp(c, axis=0))), 1.0) * kick
            seeds.append(c[len(c) // 2] + size * rng.standard_normal(model.dim))
        fr = basin_fractions(model, p, fresh, seeds=np.array(seeds) if seeds else None,
                             transient=transient, options=opts, backend=backend, **mapper)
        present = list(range(len(fr.attractors)))
        current = [fr.attractors[j] for j in present]
        if threshold is None:  # a tenth of the region the first value explored
            pts = np.vstack([fresh] + [attractor_cloud(a) for a in current
                                       if a.kind not in _PSEUDO])
            pts = pts[np.all(np.isfinite(pts), axis=1)]
            threshold = 0.1 * (float(np.max(np.ptp(pts, axis=0))) or 1.0)
        ids = _match(current, tracks, previous, threshold)
        now: dict[int, str] = {}
        for j, a, ident in zip(present, current, ids):
            if ident is None:
                ident = next_id
                next_id += 1
                history[ident] = [None] * i
            tracks[ident] = a
            history[ident].append((a, float(fr.fractions[j]), float(fr.errors[j])))
            now[ident] = namer(a, model, p)
        for ident in history:
            if len(history[ident]) < i + 1:
                history[ident].append(None)
        names.append(now)
        previous = set(now)
        advance()  # one value done (dynsys.core.progress)
    tracked = []
    for ident in sorted(history):
        h = history[ident]
        seen = [names[i][ident] for i in range(vals.size) if ident in names[i]]
        common = max(dict.fromkeys(seen), key=seen.count) if seen else ""
        tracked.append(TrackedAttractor(
            id=ident, name=common, attractors=tuple(None if e is None else e[0] for e in h),
            basin_fraction=tuple(None if e is None else e[1] for e in h),
            basin_error=tuple(None if e is None else e[2] for e in h)))
    meta = make_meta("attractors followed: seeded ICs + previous attractors, proximity "
                     "recognition, one-to-one matching by set distance",
                     dict(zip(model.param_names, P[0].tolist())), model=model.name,
                     param=param, ics=n, seed=seed, transient=transient, threshold=threshold,
                     kick=kick, options=jsonable(opts), backend=backend,
                     mapper=jsonable(mapper))
    return FollowResult(param=param, values=vals, tracked=tuple(tracked), names=tuple(names),
                        state_names=tuple(model.state_names), meta=meta,
                        message=f"{len(tracked)} attractor(s) over {vals.size} values")


@dataclass(frozen=True)
class Hysteresis(Result):
    """Result of :func:`hysteresis`: the attractor reached at each value, per direction.

    ``up[i]`` / ``down[i]`` is the attractor at ``values[i]`` on the upward / downward sweep
    (``down`` is stored in the order of ``values``, though it was run in reverse).
    """

    param: str = ""
    values: np.ndarray = field(default_factory=lambda: np.empty(0))
    up: tuple[Attractor, ...] = ()
    down: tuple[Attractor, ...] = ()
    up_names: tuple[str, ...] = ()
    down_names: tuple[str, ...] = ()
    state_names: tuple[str, ...] = ()

    def jumps(self, direction: str = "up") -> list[tuple[float, float, str, str]]:
        """``(value_before, value_after, name_before, name_after)`` where the name changes,
        in the direction of the sweep."""
        names = self.up_names if direction == "up" else self.down_names[::-1]
        vals = self.values if direction == "up" else self.values[::-1]
        return [(float(vals[i]), float(vals[i + 1]), names[i], names[i + 1])
                for i in range(len(names) - 1) if names[i] != names[i + 1]]

    def to_dict(self) -> dict[str, Any]:
        return {"param": self.param, "values": jsonable(self.values),
                "up": list(self.up_names), "down": list(self.down_names),
                "jumps_up": self.jumps("up"), "jumps_down": self.jumps("down"),
                "meta": jsonable(self.meta)}

    def to_xarray(self) -> xarray.Dataset:
        """``name``, ``kind``, ``lambda1`` and the state ``mean``/``max`` over the samples,
        over ``(direction, param)``."""
        import xarray as xr

        d = len(self.state_names)
        lam = np.full((2, self.values.size), np.nan)
        mean = np.full((2, self.values.size, d), np.nan)
        mx = np.full((2, self.values.size, d), np.nan)
        for r, row in enumerate((self.up, self.down)):
            for i, a in enumerate(row):
                if a.lyapunov.size:
                    lam[r, i] = a.lyapunov[0]
                if a.kind not in _PSEUDO:
                    c = attractor_cloud(a)
                    mean[r, i], mx[r, i] = c.mean(axis=0), c.max(axis=0)
        dims = ("direction", self.param)
        return xr.Dataset(
            {"name": (dims, np.array([self.up_names, self.down_names], dtype=str)),
             "kind": (dims, np.array([[a.kind for a in self.up], [a.kind for a in self.down]],
                                     dtype=str)),
             "lambda1": (dims, lam), "mean": ((*dims, "state"), mean),
             "max": ((*dims, "state"), mx)},
            coords={"direction": ["up", "down"], self.param: self.values,
                    "state": list(self.state_names)}, attrs=flat_attrs(self.meta))

    def plot(self, state: int | str = 0, ax: Any = None) -> Any:
        """The maximum of one state over the attractor, upward (▲) and downward (▼)."""
        ax = new_axis(ax)
        j = self.state_names.index(state) if isinstance(state, str) else int(state)
        ds = self.to_xarray()
        ax.plot(self.values, ds["max"].sel(direction="up").isel(state=j), "^-", label="up")
        ax.plot(self.values, ds["max"].sel(direction="down").isel(state=j), "v--",
                label="down")
        ax.set_xlabel(self.param)
        ax.set_ylabel(f"max {self.state_names[j]}")
        ax.legend(fontsize="small")
        return ax


def hysteresis(
    model: Model,
    param: str,
    values: Sequence[float] | np.ndarray,
    y0: Sequence[float] | np.ndarray,
    *,
    params: Mapping[str, float] | None = None,
    transient: float = 1000.0,
    kick: float = 1e-6,
    seed: int = 0,
    namer: Namer | None = None,
    options: DetectOptions | None = None,
    backend: str = "numba",
) -> Hysteresis:
    r"""Follow one attractor upward through ``values`` and back down.

    The upward sweep starts from ``y0`` at ``values[0]``; each further value starts from the
    previous value's last sampled state, displaced by ``kick`` (times ``1 + |y|``, seeded) so
    that a state that became unstable is left; the downward sweep starts from the upward
    sweep's last state and runs through the values in reverse.  Each value is one
    :func:`~dynsys.analysis.attractors.detection.detect` call after ``transient``.

    Returns
    -------
    Hysteresis
    """
    vals, P = _param_values(model, param, values, params)
    namer = namer or generic_name
    backend = check_backend(backend, model)
    if model.kind == "map":
        _, transient = check_iterations(1, transient)
    else:
        transient = check_span(transient, None, "hysteresis transient")
    seed = limits.check_count("seed", seed, 2**63 - 1)
    kick = float(kick)
    if not (np.isfinite(kick) and kick >= 0):
        raise ValueError(f"kick must be finite and >= 0, got {kick}")
    y = model.state_vector(y0)
    opts = options or DetectOptions()
    rng = np.random.default_rng(seed)

    def sweep(order: np.ndarray, y: np.ndarray) -> tuple[list[Attractor], np.ndarray]:
        out = []
        for i in order:
            a = detect(model, y, P[i], transient=transient, options=opts, backend=backend)[0]
            out.append(a)
            last = a.samples[-1] if a.samples.size else a.point
            if np.all(np.isfinite(last)):
                y = last + kick * (1 + np.abs(last)) * rng.standard_normal(model.dim)
        return out, y

    up, y_end = sweep(np.arange(vals.size), y)
    down_rev, _ = sweep(np.arange(vals.size)[::-1], y_end)
    down = down_rev[::-1]
    meta = make_meta("hysteresis sweep: each value started from the previous final state",
                     dict(zip(model.param_names, P[0].tolist())), model=model.name,
                     param=param, transient=transient, kick=kick, seed=seed,
                     options=jsonable(opts), backend=backend)
    return Hysteresis(param=param, values=vals, up=tuple(up), down=tuple(down),
                      up_names=tuple(namer(a, model, p) for a, p in zip(up, P)),
                      down_names=tuple(namer(a, model, p) for a, p in zip(down, P)),
                      state_names=tuple(model.state_names), meta=meta)
