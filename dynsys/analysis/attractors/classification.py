r"""Attractor classification: which attractors exist at a parameter point, and their basins.

:func:`classify` maps ``n_ics`` seeded initial conditions with an
:class:`~dynsys.analysis.attractors.mappers.AttractorMapper` that detects every one of them
(``proximity=False``): :func:`dynsys.analysis.attractors.detection.detect` runs them through the
transient and the sampled window (one batched compiled integration) and decides what each
trajectory settled on, and the mapper merges trajectories that reached the same attractor
(:func:`~dynsys.analysis.attractors.mappers.same_attractor`).  It returns a
:class:`Classification` whose attractors carry

* a generic type (:data:`dynsys.analysis.attractors.detection.ATTRACTOR_KINDS`) and its numbers:
  equilibrium values and eigenvalues, period and Floquet multipliers, the
  Lyapunov spectrum with error bars;
* the basin fraction: the share of the initial conditions that reached it
  (a Monte-Carlo estimate with binomial standard error
  :math:`\sqrt{f(1-f)/n}`, so "coexisting" needs enough ICs);
* a model-specific ``state`` name from a *naming hook*
  ``namer(attractor, model, params) -> str`` (default: the generic type, with
  the period for periodic orbits).  The general code knows nothing about any
  particular model; the spinning particle's names live in
  :mod:`dynsys.studies.particle.naming`.

Two trajectories reached the same attractor when they have the same type
(and period) and their sampled points overlap: the mean distance from each
sample of one to the nearest sample of the other, relative to the attractor's
extent, is below ``same_tol`` in both directions.

The overall ``state`` is the name with the largest total basin fraction (mirror-image
copies of one state add up); a tie goes to the attractor listed first (the
larger single basin, then the lower IC index).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from dynsys.analysis.attractors.detection import Attractor, DetectOptions
from dynsys.analysis.attractors.mappers import AttractorMapper, model_inputs, same_attractor
from dynsys.core import limits
from dynsys.core.model import Model
from dynsys.core.results import Result, flat_attrs, jsonable, make_meta, new_axis
from dynsys.core.system import exponent_unit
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

__all__ = ["AttractorReport", "Classification", "Namer", "classify", "generic_name",
           "same_attractor"]

Namer = Callable[[Attractor, Model, np.ndarray], str]


def generic_name(attractor: Attractor, model: Model, params: np.ndarray) -> str:
    """Default naming hook: the generic type, ``periodic_<k>`` for a period-``k`` orbit."""
    if attractor.kind == "periodic" and attractor.period_k:
        return f"periodic_{attractor.period_k}"
    return attractor.kind


@dataclass(frozen=True)
class AttractorReport:
    """One distinct attractor of a :class:`Classification`.

    Attributes
    ----------
    state
        Name from the naming hook.
    basin_fraction, basin_error
        Fraction of initial conditions that reached it and its binomial standard error.
    ics
        Indices of those initial conditions.
    attractor
        The detected attractor (type, numbers, samples).
    """

    state: str
    basin_fraction: float
    basin_error: float
    ics: tuple[int, ...]
    attractor: Attractor

    @property
    def kind(self) -> str:
        return self.attractor.kind

    def to_dict(self) -> dict[str, Any]:
        d = {"state": self.state, "basin_fraction": self.basin_fraction,
             "basin_error": self.basin_error, "ics": list(self.ics)}
        d.update(self.attractor.to_dict())
        return d


@dataclass(frozen=True)
class Classification(Result):
    """Result of :func:`classify`.

    Attributes
    ----------
    params
        Parameter values by name.
    attractors
        Distinct attractors, largest basin first.
    state
        The name with the largest total basin fraction.
    initial_conditions
        The ICs used ``(n_ics, dim)``.
    status, message
        Per initial condition ``(n_ics,)``: the :attr:`Attractor.status` and message of the
        attractor it reached (negative for divergent and unresolved trajectories).
    meta
        As in :class:`~dynsys.core.results.Result`; ``meta["lyapunov_unit"]`` is the unit of
        the exponents (``"per unit time"``, ``"per iterate"``:
        :func:`~dynsys.core.system.exponent_unit`).
    """

    params: Mapping[str, float] = field(default_factory=dict)
    attractors: tuple[AttractorReport, ...] = ()
    state: str = ""
    initial_conditions: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))

    @property
    def states(self) -> tuple[str, ...]:
        """Names of all attractors found (largest basin first, repeats for symmetric copies)."""
        return tuple(a.state for a in self.attractors)

    def basin(self, state: str) -> float:
        """Total basin fraction of the attractors named ``state``."""
        return float(sum(a.basin_fraction for a in self.attractors if a.state == state))

    def to_xarray(self) -> xarray.Dataset:
        """An :class:`xarray.Dataset` over ``ic``: ``y0(ic, state)``, the index ``attractor``
        into :attr:`attractors`, its ``name`` and ``kind``, and ``status``."""
        import xarray as xr

        index = np.empty(len(self.initial_conditions), dtype=np.int64)
        for j, a in enumerate(self.attractors):
            index[list(a.ics)] = j
        return xr.Dataset(
            {
                "y0": (("ic", "state"), self.initial_conditions),
                "attractor": ("ic", index),
                "name": ("ic", np.array([self.attractors[j].state for j in index], dtype=str)),
                "kind": ("ic", np.array([self.attractors[j].kind for j in index], dtype=str)),
                "status": ("ic", self.status),
            },
            coords={"ic": np.arange(len(index)), "state": list(self.meta["state_names"])},
            attrs=flat_attrs(self.meta),
        )

    def _copies(self) -> list[list[AttractorReport]]:
        r"""Attractors grouped into symmetric copies, e.g. the clockwise and counter-clockwise
        orbits: same name, and for periodic orbits the same period (to 1e-6 relative) and
        Floquet multipliers (to :math:`10^{-6}(1 + |\mu|)`, the accuracy of shooting), else the
        same exponents (within three error bars, at least 1e-3). Exponents of a cycle are
        not compared: one of a multiplier at rounding level, :math:`\ln|\mu|/T` with
        :math:`|\mu| \approx 10^{-14}`, differs between two exact copies (-2.32 and -2.30
        for the particle's b3 = 0.856 cycles)."""
        groups: list[list[AttractorReport]] = []
        for a in self.attractors:
            for g in groups:
                if _same_copy(a, g[0]):
                    g.append(a)
                    break
            else:
                groups.append([a])
        return groups

    def summary(self) -> str:
        """A short human-readable report; symmetric copies of an attractor share one line."""
        pars = ", ".join(f"{k}={v:g}" for k, v in self.params.items())
        lines = [f"state: {self.state}   ({pars})"]
        for group in self._copies():
            a = group[0]
            basin = sum(g.basin_fraction for g in group)
            err = float(np.sqrt(basin * (1 - basin) / max(len(self.initial_conditions), 1)))
            copies = f" ({len(group)} symmetric copies)" if len(group) > 1 else ""
            lam = ", ".join(f"{v:+.4f}" for v in a.attractor.lyapunov)
            unit = self.meta.get("lyapunov_unit")
            line = (f"  {a.state:<20s} basin {basin:5.1%} ± {err:4.1%}"
                    f"  [{a.kind}]  lyapunov{f' {unit}' if unit else ''} ({lam}){copies}")
            orb = a.attractor.orbit
            if orb is not None and a.kind == "periodic":
                mu = ", ".join(f"{m:.4g}" for m in orb.multipliers)
                line += f"\n{'':24s}period {orb.period:.6g}, multipliers ({mu})"
            if a.kind in ("divergent", "unresolved"):
                line += f"\n{'':24s}{a.attractor.message}"
            lines.append(line)
        return "\n".join(lines)

    def plot(self, ax: Any = None, dims: tuple[int, int] = (0, 1)) -> Any:
        """Sampled attractors projected on state indices ``dims``, labelled by name."""
        ax = new_axis(ax)
        i, j = dims
        for a in self.attractors:
            s = a.attractor.samples
            if s.size:
                ax.plot(s[:, i], s[:, j], ".", ms=1.5,
                        label=f"{a.state} ({a.basin_fraction:.0%})")
        names = self.meta.get("state_names", ())
        if names:
            ax.set_xlabel(names[i])
            ax.set_ylabel(names[j])
        ax.legend(fontsize="small")
        return ax


def _same_copy(a: AttractorReport, b: AttractorReport) -> bool:
    """Whether two reports are symmetric copies of one attractor (see
    :meth:`Classification._copies`)."""
    if b.state != a.state or b.kind != a.kind:
        return False
    pa, pb = a.attractor.orbit, b.attractor.orbit
    if (pa is None) != (pb is None):
        return False
    if pa is not None:
        ma = np.sort_complex(np.asarray(pa.multipliers, dtype=complex))
        mb = np.sort_complex(np.asarray(pb.multipliers, dtype=complex))
        return bool(abs(pa.period - pb.period) <= 1e-6 * pb.period and ma.shape == mb.shape
                    and np.all(np.abs(ma - mb) <= 1e-6 * (1 + np.abs(mb))))
    lam = np.asarray(a.attractor.lyapunov, dtype=float)
    err = np.asarray(a.attractor.lyapunov_error if a.attractor.lyapunov_error is not None
                     else np.zeros_like(lam), dtype=float)
    lb = np.asarray(b.attractor.lyapunov, dtype=float)
    return bool(lb.shape == lam.shape and np.all(np.abs(lb - lam) <= np.maximum(3 * err, 1e-3)))


def classify(
    model: Model,
    params: Mapping[str, float] | Sequence[float] | np.ndarray | None = None,
    *,
    n_ics: int = 8,
    seed: int = 0,
    ics: np.ndarray | None = None,
    ic_box: Sequence[tuple[float, float]] | None = None,
    transient: float = 1000.0,
    namer: Namer | None = None,
    options: DetectOptions | None = None,
    same_tol: float = 0.05,
    spectrum: Any = None,
    backend: str = "numba",
    symmetry: Callable[[np.ndarray], np.ndarray] | None = None,
) -> Classification:
    r"""Find the attractors reached from seeded initial conditions, with basin fractions and names.

    Parameters
    ----------
    model
        Flow or map.
    params
        Parameter overrides (mapping) or vector.
    n_ics, seed
        Number of initial conditions drawn uniformly from ``ic_box`` with
        ``numpy.random.default_rng(seed)`` (ignored if ``ics`` is given).
    ics
        Explicit initial conditions ``(k, dim)``.
    ic_box
        ``[(low, high)] * dim``; default :math:`[-1, 1]^{\dim}`.
    transient
        Time (flows, at most :data:`~dynsys.core.limits.MAX_SPAN`) or iterations (maps)
        discarded before detection.  A trajectory that reaches the step limit
        ``options.max_steps`` on the way is ``unresolved``, never ``divergent``.
    namer
        Naming hook ``namer(attractor, model, params) -> str``
        (default :func:`generic_name`).
    options
        :class:`~dynsys.analysis.attractors.detection.DetectOptions`.
    same_tol
        Relative overlap tolerance for merging trajectories into one attractor.
    spectrum
        Lyapunov estimator passed to :func:`~dynsys.analysis.attractors.detection.detect`.
    backend
        ``"numba"`` (compiled) or, for flows, ``"scipy"``: the transient and everything
        :func:`~dynsys.analysis.attractors.detection.detect` integrates or refines run on
        ``solve_ivp``/:func:`scipy.optimize.root` (:mod:`dynsys.integration.scipy_drivers`), the
        independent check of the compiled engine; recorded in ``meta["backend"]``.  The naming
        hook is called as given.
    symmetry
        Canonical form of states under a symmetry of the model
        (:func:`~dynsys.analysis.attractors.mappers.same_attractor`): attractors related by
        the symmetry are reported as one, with their basins added.

    Returns
    -------
    Classification

    Raises
    ------
    ValueError, TypeError
        For invalid parameters, counts, seeds, spans or tolerances, or a badly shaped
        ``ic_box``/``ics`` (:class:`~dynsys.core.validate.ModelError` and
        :class:`~dynsys.core.limits.LimitError` are ``ValueError``\ s), before any work starts.
    """
    p, opts = model_inputs(model, params, options)
    namer = namer or generic_name
    if not callable(namer):
        raise TypeError(f"namer must be callable, got {type(namer).__name__}")
    same_tol = positive("same_tol", same_tol)
    backend = check_backend(backend, model)
    seed = limits.check_count("seed", seed, 2**63 - 1)
    if model.kind == "map":
        _, transient = check_iterations(1, transient)
    else:
        transient = check_span(transient, None, "classify transient")
    if ics is None:
        n = limits.check_count("initial conditions (n_ics)", n_ics, limits.MAX_ICS, minimum=1)
        box = check_box(ic_box if ic_box is not None else [(-1.0, 1.0)] * model.dim,
                        model.dim)
        ics = np.random.default_rng(seed).uniform(box[:, 0], box[:, 1], size=(n, model.dim))
    ics = model.state_vector(np.array(ics, dtype=float, ndmin=2))
    if ics.ndim != 2:
        raise ModelError(f"ics must have shape (k, {model.dim}), got {ics.shape}")
    limits.check_count("initial conditions (ics)", ics.shape[0], limits.MAX_ICS, minimum=1)
    limits.check_work("classify", ics.shape[0], transient)
    mapper = AttractorMapper(model, p, transient=transient, proximity=False, options=opts,
                             same_tol=same_tol, spectrum=spectrum, backend=backend,
                             symmetry=symmetry)
    mapped = mapper.map(ics)
    reached = [a if a is not None else mapper.attractors[j]
               for a, j in zip(mapped.detected, mapped.labels)]  # per initial condition
    groups = [(a, np.flatnonzero(mapped.labels == j).tolist())
              for j, a in enumerate(mapper.attractors)]
    n = len(ics)
    reports = []
    for a, members in groups:
        f = len(members) / n
        reports.append(AttractorReport(state=namer(a, model, p), basin_fraction=f,
                                       basin_error=float(np.sqrt(f * (1 - f) / n)),
                                       ics=tuple(members), attractor=a))
    reports.sort(key=lambda r: (-r.basin_fraction, r.ics[0]))
    totals: dict[str, float] = {}
    for r in reports:
        totals[r.state] = totals.get(r.state, 0.0) + r.basin_fraction
    state = max(totals, key=lambda s: totals[s]) if totals else "unknown"
    return Classification(
        meta=make_meta("seeded initial conditions, transient, detection", model.param_dict(p),
                       model=model.name, n_ics=n, seed=seed, transient=transient,
                       same_tol=same_tol, options=jsonable(opts),
                       state_names=list(model.state_names), backend=backend,
                       lyapunov_unit=exponent_unit(model)),
        params=model.param_dict(p), attractors=tuple(reports), state=state,
        initial_conditions=ics, status=np.array([a.status for a in reached], dtype=np.int64),
        message=tuple(a.message for a in reached),
    )
