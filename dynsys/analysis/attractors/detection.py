r"""Detect the type of attractor a trajectory has settled on.

Given states after a transient, :func:`detect` decides, for flows and maps alike,

``divergent``
    the integrator stopped the trajectory (non-finite state, step-size
    underflow or the ``bound`` exceeded) — never numbers that look valid;
``unresolved``
    the integrator reached its step limit (``max_steps``) before the end of the
    transient or of the sampled window: the trajectory is bounded as far as it got, and
    nothing is known about its fate (raise ``max_steps`` or shorten the span);
``equilibrium``
    the samples have collapsed to a point; the point is refined by Newton's
    method (:func:`dynsys.analysis.orbits.equilibria.newton_batch`) and linearised;
``periodic``
    the points on a Poincaré section repeat with period :math:`k` (``k``
    distinct points; for maps the iterates themselves); the orbit is refined by
    shooting (:func:`dynsys.analysis.orbits.periodic.find_periodic_orbit`), which gives the
    period and the Floquet multipliers.  Every orbit is named by its period label
    ``period_k``: for maps its least period (:func:`least_period`); for flows the number of
    loops of the cycle (:func:`period_label`: the least period :math:`k` in returns, or more
    when every coordinate turns more often per period than the section is cut — a loop that
    stays on one side of the section).  A period-doubled orbit is an orbit of label
    :math:`2l` and :math:`k = 2m` section points with a flip parent (:func:`flip_parent`: an
    orbit of :math:`m` returns and label :math:`l` with a multiplier below :math:`-1`, half
    the period, lying between the points it split into; recorded as ``parent``,
    :attr:`Attractor.period_doubled`).  Any other orbit — e.g. the orbit of a periodic window
    inside chaos, born in a saddle-node, which coexists with unstable flipped cycles of other
    periods — is named by its label alone: ``periodic`` with ``period_k``, never a period
    doubling;
``chaotic``
    no repetition, and the largest Lyapunov exponent is positive beyond its
    error bar, :math:`\lambda_1 > z\,\sigma_{\lambda_1}` and
    :math:`\lambda_1 > \lambda_{\min}`;
``quasi_periodic``
    no repetition, (flows) two exponents compatible with zero and the others
    negative (maps: one), and the section points fill a closed curve
    (:func:`torus_analysis`) with a rotation number :math:`\rho`: a 2-torus with
    the two frequencies :math:`f_1 = 1/\bar\tau` (mean return time) and
    :math:`f_2 = \rho f_1` (modulo :math:`f_1`);
``unknown``
    anything else (e.g. an orbit that repeats but whose shooting failed),
    with the reason in ``message``.

The section of a flow is chosen from the attractor itself
(:func:`dynsys.analysis.orbits.poincare.principal_section`: through the mean, normal to the
principal axis), unless one is given.

References
----------
.. [1] T. S. Parker and L. O. Chua, *Practical Numerical Algorithms for Chaotic Systems*
   (Springer, 1989), ch. 6 (steady-state classification).
.. [2] G. Benettin, L. Galgani, A. Giorgilli, J.-M. Strelcyn, Meccanica 15, 9-20 (1980)
   (Lyapunov exponents).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from functools import partial
from typing import TYPE_CHECKING, Any

import numpy as np

from dynsys.analysis.attractors.periods import (
    LOOP_PROMINENCE,
    LOOP_SAMPLES,
    PARENT_PERIOD_RTOL,
    flip_parent,
    least_period,
    loop_count,
    period_label,
    repetition_period,
)
from dynsys.analysis.orbits.equilibria import Equilibrium, equilibrium_at, newton_batch
from dynsys.analysis.orbits.periodic import PeriodicOrbit, find_periodic_orbit
from dynsys.analysis.orbits.poincare import PoincareMap, principal_section
from dynsys.core import limits
from dynsys.core.model import Model
from dynsys.core.results import Result, flat_attrs, jsonable, make_meta
from dynsys.integration.drivers import integrate, iterate
from dynsys.integration.events import Hyperplane
from dynsys.integration.inputs import check_backend, check_span, non_negative, positive
from dynsys.integration.steps import DIVERGED, MAX_STEPS, SUCCESS

if TYPE_CHECKING:
    import xarray

__all__ = [
    "ATTRACTOR_KINDS", "LOOP_PROMINENCE", "LOOP_SAMPLES", "PARENT_PERIOD_RTOL", "Attractor",
    "DetectOptions", "detect", "failed_trajectory", "flip_parent", "least_period", "loop_count",
    "period_label", "repetition_period", "torus_analysis",
]

ATTRACTOR_KINDS = ("equilibrium", "periodic", "quasi_periodic", "chaotic", "divergent",
                   "unresolved", "unknown")


@dataclass(frozen=True)
class DetectOptions:
    r"""Numerical choices of :func:`detect` (one immutable object with defaults).

    Attributes
    ----------
    window, sample_dt
        Length of the sampled stretch after the transient and its spacing
        (flows; for maps ``window`` iterates are sampled).
    collapse_tol
        Equilibrium when every coordinate's range over the window is below
        ``collapse_tol * (1 + max|y|)``.
    n_section
        Section crossings examined for repetition.
    repeat_tol
        Points :math:`P_i, P_{i+k}` repeat when :math:`\max|P_{i+k}-P_i|` is below
        ``repeat_tol`` times the attractor's extent.  It must exceed the
        residual contraction onto a stable cycle after the transient and stay
        below the spread of a chaotic or quasi-periodic section.
    max_period
        Largest :math:`k` tested.
    n_torus, gap_tol
        Section points collected for a torus candidate, and the largest gap
        between neighbours along the closed curve, relative to its extent.
    lyap_time, lyap_z, lyap_min
        Duration of the Lyapunov estimate; chaos needs
        :math:`\lambda_1 > z\sigma` and :math:`\lambda_1 > \lambda_{\min}`.
    zero_tol
        An exponent counts as zero when :math:`|\lambda| \le \max(z\sigma, \text{zero\_tol})`.
    rtol, atol, bound
        Integrator tolerances and divergence bound.
    max_steps
        Step limit of each integration (per trajectory; the transient and the sampled window
        are one integration); reaching it makes the trajectory ``unresolved``, not
        ``divergent``.

    All values are checked on construction (``ValueError``/``TypeError``).
    """

    window: float = 200.0
    sample_dt: float = 0.05
    collapse_tol: float = 1e-6
    n_section: int = 40
    repeat_tol: float = 1e-4
    max_period: int = 8
    n_torus: int = 400
    gap_tol: float = 0.25
    lyap_time: float = 2000.0
    lyap_z: float = 3.0
    lyap_min: float = 1e-3
    zero_tol: float = 5e-3
    rtol: float = 1e-9
    atol: float = 1e-11
    bound: float = 1e6
    max_steps: int = limits.DEFAULT_MAX_STEPS

    def __post_init__(self) -> None:
        for name in ("window", "sample_dt", "collapse_tol", "repeat_tol", "gap_tol",
                     "lyap_time", "rtol", "bound"):
            positive(name, getattr(self, name))
        for name in ("lyap_z", "lyap_min", "zero_tol", "atol"):
            non_negative(name, getattr(self, name))
        for name in ("n_section", "max_period", "n_torus", "max_steps"):
            limits.check_count(name, getattr(self, name), limits.MAX_STEPS, minimum=1)
        check_span(self.window + self.lyap_time, None, "detection window")
        if self.window / self.sample_dt > limits.MAX_GRID_POINTS:
            raise limits.LimitError(
                f"window / sample_dt = {self.window / self.sample_dt:.3g} samples exceed the "
                f"limit of {limits.MAX_GRID_POINTS} (dynsys.core.limits.MAX_GRID_POINTS)")


@dataclass(frozen=True)
class Attractor(Result):
    r"""What one trajectory settled on.

    Attributes
    ----------
    kind
        One of :data:`ATTRACTOR_KINDS`.
    point
        A representative state (the equilibrium, a point of the orbit, or the
        last sampled state).
    samples
        The sampled post-transient states ``(m, dim)`` (for naming rules and
        plots; empty for divergent trajectories).
    sample_dt
        Spacing of ``samples`` in time (1 for maps).
    section_points, section_times
        Crossings of the section ``(q, dim)`` and their times (flows), or the
        iterates (maps; times ``None``).
    period_k
        The period label of a periodic orbit (its name ``periodic_k``), else ``None``: for maps
        the least period; for flows the loops of the cycle (:func:`period_label`, at least
        ``n_returns``).
    n_returns
        Number of distinct section points of a periodic orbit (maps: its period), the returns
        the orbit was shot with, else ``None``.
    equilibrium, orbit, parent
        The refined equilibrium, periodic orbit, and for a period-doubled
        orbit the unstable period-:math:`k/2` parent orbit (if located;
        :func:`flip_parent`).
    lyapunov, lyapunov_error
        Exponents (decreasing) and their standard errors (``None`` when the
        exponents are exact consequences of an equilibrium or orbit).
    frequencies
        The two frequencies :math:`(f_1, f_2)` of a quasi-periodic attractor.
    status
        ``0``, or for a ``divergent`` or ``unresolved`` trajectory the integrator's negative
        code of :mod:`dynsys.integration.steps` (the type is ``kind``, not ``status``).
    message
        How the decision was made.
    meta
        Parameters, :class:`DetectOptions` and backend of :func:`detect`.
    """

    kind: str
    point: np.ndarray
    samples: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))
    sample_dt: float = 1.0
    section_points: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))
    section_times: np.ndarray | None = None
    period_k: int | None = None
    n_returns: int | None = None
    equilibrium: Equilibrium | None = None
    orbit: PeriodicOrbit | None = None
    parent: PeriodicOrbit | None = None
    lyapunov: np.ndarray = field(default_factory=lambda: np.empty(0))
    lyapunov_error: np.ndarray | None = None
    frequencies: tuple[float, float] | None = None

    @property
    def period_doubled(self) -> bool:
        """A periodic orbit born by period doubling: label ``2l`` (``k = 2m`` section points)
        with a flip parent of label ``l`` (``m`` returns) located (:func:`flip_parent`).
        ``False`` for a window's own orbit (e.g. period 3 inside chaos), whatever unstable
        cycles coexist with it."""
        return self.kind == "periodic" and self.parent is not None

    def to_dict(self) -> dict[str, Any]:
        """Every field but the samples and section points, ``period_doubled`` and
        ``success``."""
        d = {k: v for k, v in super().to_dict().items()
             if k not in ("samples", "sample_dt", "section_points", "section_times")}
        d["period_doubled"] = self.period_doubled
        return d

    def to_xarray(self) -> xarray.Dataset:
        """``samples(sample, state)`` with their times, ``section(crossing, state)`` and
        ``lyapunov(exponent)``; type, period and meta as attributes."""
        import xarray as xr

        dim = self.point.size
        names = list(self.meta.get("state_names", [f"y{i}" for i in range(dim)]))
        samples = self.samples if self.samples.size else np.empty((0, dim))
        section = self.section_points if self.section_points.size else np.empty((0, dim))
        data = {"samples": (("sample", "state"), samples),
                "section": (("crossing", "state"), section),
                "lyapunov": ("exponent", np.asarray(self.lyapunov, dtype=float)),
                "point": ("state", self.point)}
        if self.section_times is not None and len(self.section_times) == section.shape[0]:
            data["section_time"] = ("crossing", np.asarray(self.section_times))
        attrs = flat_attrs(self.meta)
        attrs.update(kind=self.kind, period_k=int(self.period_k or 0),
                     n_returns=int(self.n_returns or 0),
                     period_doubled=int(self.period_doubled), message=str(self.message))
        if self.orbit is not None:
            attrs["period"] = float(self.orbit.period)
        return xr.Dataset(data, coords={"sample": np.arange(samples.shape[0]) * self.sample_dt,
                                        "state": names}, attrs=attrs)


def torus_analysis(points: np.ndarray, times: np.ndarray | None = None,
                   gap_tol: float = 0.25) -> tuple[bool, float, tuple[float, float]]:
    r"""Do section points lie on a closed curve, and with which rotation number?

    The points are projected on their two principal axes; :math:`\theta_j` is the
    angle about their mean.  The rotation number is the mean increment
    :math:`\rho = \langle\Delta\theta\rangle / 2\pi \bmod 1` (each increment reduced
    to :math:`(-\pi, \pi]`; exact for a rigid rotation, error :math:`O(1/m)` for a
    smooth star-shaped invariant curve).  The curve is *closed* when, sorted by
    :math:`\theta`, consecutive points (cyclically) are never farther apart than
    ``gap_tol`` times the extent of the points — a finite set of points or a
    two-dimensional cloud fails this.

    Parameters
    ----------
    points
        ``(m, dim)`` successive section points (or iterates of a map).
    times
        Their times (flows); ``None`` for maps (one iterate = unit time).

    Returns
    -------
    closed, rho, (f1, f2)
        :math:`f_1 = 1/\bar\tau`, :math:`f_2 = \rho f_1` (NaN with fewer than two times).
    """
    x = np.asarray(points, dtype=float)
    if times is None:
        f1 = 1.0
    else:  # a mean return time needs two returns; fewer (a trajectory that barely returned)
        t = np.asarray(times, dtype=float)
        f1 = 1.0 / float(np.mean(np.diff(t))) if t.size >= 2 else math.nan
    if x.ndim != 2 or x.shape[1] < 2 or x.shape[0] < 3:  # no closed curve in one dimension
        return False, math.nan, (f1, math.nan)
    centred = x - x.mean(axis=0)
    _, _, vt = np.linalg.svd(centred, full_matrices=False)
    uv = centred @ vt[:2].T
    theta = np.arctan2(uv[:, 1], uv[:, 0])
    rho = float(np.mean(np.angle(np.exp(1j * np.diff(theta)))) / (2 * np.pi)) % 1.0
    ring = x[np.argsort(theta)]
    gaps = np.max(np.abs(np.diff(np.vstack([ring, ring[:1]]), axis=0)), axis=1)
    extent = float(np.max(np.ptp(x, axis=0)))
    closed = bool(extent > 0 and np.max(gaps) <= gap_tol * extent)
    return closed, rho, (f1, rho * f1)


def failed_trajectory(y: np.ndarray, status: int, message: str) -> Attractor | None:
    """The attractor of a trajectory the integrator stopped with ``status < 0``, else ``None``.

    Step-limit exhaustion (:data:`~dynsys.integration.steps.MAX_STEPS`) is ``unresolved``: the
    trajectory was bounded as far as it got. Anything else (non-finite state, step-size
    underflow, bound exceeded) is ``divergent``.
    """
    if status >= SUCCESS:
        return None
    kind = "unresolved" if status == MAX_STEPS else "divergent"
    return Attractor(kind, y, status=status, message=message)


def _samples(model: Model, y: np.ndarray, p: np.ndarray, opts: DetectOptions, transient: float,
             backend: str) -> tuple:
    """The one batched run of every trajectory: ``transient``, then the sampled window.

    Returns the samples ``(k, m, dim)``, their spacing, the end states, status and messages.
    """
    if model.kind == "map":
        tr = iterate(model, y, int(opts.window), p, transient=int(transient), bound=opts.bound)
        return tr.y, 1.0, tr.y_final, tr.status, tr.message
    t_eval = transient + np.arange(0.0, opts.window + 0.5 * opts.sample_dt, opts.sample_dt)
    tr = integrate(model, y, (0.0, t_eval[-1]), p, t_eval=t_eval, rtol=opts.rtol, atol=opts.atol,
                   bound=opts.bound, max_steps=opts.max_steps, backend=backend)
    return tr.y, opts.sample_dt, tr.y_final, tr.status, tr.message


def _equilibrium(model: Model, y: np.ndarray, p: np.ndarray, samples: np.ndarray,
                 dt: float, backend: str) -> Attractor:
    root, status, _, resid = newton_batch(model, y[None, :], p, backend=backend)
    if status[0] != 0:
        return Attractor("unknown", y, samples, dt,
                         message="samples collapsed but Newton did not converge")
    eq = equilibrium_at(model, root[0], p, residual=resid[0])
    return Attractor("equilibrium", eq.point, samples, dt, equilibrium=eq, lyapunov=eq.lyapunov,
                     message=f"samples collapsed to a point; {eq.type}")


def _periodic(model: Model, pts: np.ndarray, times: np.ndarray | None, k: int, p: np.ndarray,
              section: Hyperplane | None, opts: DetectOptions, samples: np.ndarray, dt: float,
              backend: str) -> Attractor:
    """Shoot the period-``k`` orbit (and a flip parent) from the detection's section crossings.

    The period guesses come from the crossing times (flows); the orbit is shot with its
    :func:`least_period` of returns and named by its :func:`period_label`, and a period-``k/2``
    orbit shot from the midpoint of ``pts[0]`` and ``pts[k/2]`` is its parent if
    :func:`flip_parent` accepts it and its label is half the orbit's.
    """
    def shoot(y0: np.ndarray, n: int) -> PeriodicOrbit:
        if model.kind == "map":
            return find_periodic_orbit(model, y0, p, tol=1e-7, period=n)
        assert times is not None
        return find_periodic_orbit(model, y0, p, tol=1e-7, period=(times[k] - times[0]) * n / k,
                                   section=section, n_returns=n, rtol=min(opts.rtol, 1e-10),
                                   atol=opts.atol, backend=backend)

    orbit = shoot(pts[0], k)
    if orbit.success and k > 1:
        # an orbit still contracting slowly onto a cycle (a multiplier near -1) can repeat
        # only every 2m returns, and shooting then finds the period-m cycle run k/m times:
        # name the orbit by its least period
        m = least_period(_returns(model, orbit.point, p, k, section, opts, backend), k)
        if m == 1 and model.kind == "map":  # a fixed point of a map is an equilibrium
            return _equilibrium(model, orbit.point, p, samples, dt, backend)
        if m < k:
            least = shoot(orbit.point, m)
            if least.success:
                k, orbit = m, least
    if not orbit.success:
        return Attractor("unknown", pts[0], samples, dt, section_points=pts, section_times=times,
                         period_k=k, n_returns=k, orbit=orbit,
                         message=f"period-{k} repetition, but {orbit.message}")

    def label(o: PeriodicOrbit, n: int) -> int:
        return period_label(model, o.point, o.period, p, n, rtol=min(opts.rtol, 1e-10),
                            atol=opts.atol, max_steps=opts.max_steps, backend=backend)

    name = label(orbit, k)
    parent = None
    if k % 2 == 0 and name % 2 == 0:
        half = shoot(0.5 * (pts[0] + pts[k // 2]), k // 2)
        # the returns (and the loops) of the candidate are integrated only for a converged
        # flipped orbit
        if half.success and half.flip and flip_parent(
                orbit, pts[:k], half, _returns(model, half.point, p, k // 2, section, opts,
                                               backend)) and 2 * label(half, k // 2) == name:
            parent = half
    loops = f", {name} loops" if name != k else ""
    return Attractor("periodic", orbit.point, samples, dt, section_points=pts,
                     section_times=times, period_k=name, n_returns=k, orbit=orbit,
                     parent=parent, lyapunov=orbit.lyapunov,
                     message=f"{k} distinct section point(s){loops}; orbit {orbit.stability}"
                     + (f"; parent period-{name // 2} orbit (period {parent.period:.6g}) has a "
                        "multiplier below -1" if parent is not None else ""))


def _returns(model: Model, x: np.ndarray, p: np.ndarray, n: int, section: Hyperplane | None,
             opts: DetectOptions, backend: str) -> np.ndarray:
    """``x`` and its first ``n`` iterates (maps) or returns to ``section`` (flows; fewer if it
    stops returning), ``(<= n + 1, dim)``."""
    if model.kind == "map":
        return iterate(model, x, n, p).y[0]
    assert section is not None
    ret = PoincareMap(model, section, p, max_return_time=opts.window, rtol=opts.rtol,
                      atol=opts.atol, max_steps=opts.max_steps,
                      backend=backend).crossings(x[None, :], n)
    return np.vstack([x, ret.y[0, :int(ret.count[0])]])


def detect(
    model: Model,
    y: np.ndarray,
    params: np.ndarray,
    *,
    transient: float = 0.0,
    options: DetectOptions | None = None,
    section: Hyperplane | None = None,
    spectrum: Any = None,
    backend: str = "numba",
) -> list[Attractor]:
    r"""Classify the attractor reached from each state in ``y (k, dim)``.

    Each trajectory is run once, in one batched integration (or iteration): ``transient``, then
    the sampled window.  Its record (samples, the section crossings that continue from its end
    state, the end state) is handed through the tests and refinements below; a trajectory the
    integrator stopped is ``divergent`` or ``unresolved`` and nothing more is computed for it.
    The section crossings of all flow trajectories that neither failed nor collapsed to a point
    are one more batched integration, each trajectory on its own section
    (:meth:`~dynsys.analysis.orbits.poincare.PoincareMap.crossings` with ``sections``), and so are
    the continued crossings of every torus candidate; shooting and Newton run per trajectory.

    Parameters
    ----------
    model
        Flow or map.
    y
        Initial states, one per trajectory.
    params
        Parameter vector.
    transient
        Time (flows) or iterations (maps, an integer) run before the window; ``transient``
        plus ``options.window`` is checked by :func:`~dynsys.integration.inputs.check_span`.
    options
        :class:`DetectOptions`.
    section
        Flows: the section used for repetition (default per trajectory:
        :func:`~dynsys.analysis.orbits.poincare.principal_section`).
    spectrum
        ``spectrum(model, y0 (k, dim), params, duration) -> (lambdas (k, n), errors (k, n))``,
        the Lyapunov estimator used for non-repeating attractors (default
        :func:`dynsys.analysis.lyapunov.spectrum.lyapunov_spectrum` via :func:`_default_spectrum`).
    backend
        ``"numba"`` or, for flows, ``"scipy"``: every integration (samples, sections, torus
        points, the default spectrum) and refinement (Newton, shooting) runs on that engine
        (see :mod:`dynsys.integration.scipy_drivers`).  A custom ``spectrum`` is called as given.

    Returns
    -------
    list of Attractor
        One per row of ``y``.
    """
    opts = options or DetectOptions()
    backend = check_backend(backend, model)
    spectrum = spectrum or partial(_default_spectrum, backend=backend)
    y = np.atleast_2d(np.asarray(y, dtype=float))
    check_span(transient + opts.window, None, "detection transient and window")
    samples, dt, y_end, status, messages = _samples(model, y, params, opts, transient, backend)
    out: list[Attractor | None] = [None] * y.shape[0]
    # 1. the verdicts the samples alone give; the rest wait for their section crossings
    todo: list[tuple[int, float]] = []  # (trajectory, extent of its samples)
    for i in range(y.shape[0]):
        s = samples[i]
        out[i] = failed_trajectory(y[i], int(status[i]), messages[i])
        if out[i] is not None:
            continue
        if not np.all(np.isfinite(s)):
            out[i] = Attractor("divergent", y[i], status=DIVERGED, message="trajectory diverged")
            continue
        scale = 1.0 + np.max(np.abs(s))
        extent = float(np.max(np.ptp(s, axis=0)))
        if extent <= opts.collapse_tol * scale:
            out[i] = _equilibrium(model, s[-1], params, s, dt, backend)
            continue
        todo.append((i, extent))
    # 2. the section crossings of every remaining flow trajectory, each on its own section,
    #    continued from its end state: one batched integration
    secs: list[Hyperplane | None] = [None] * len(todo)
    found: list[tuple[np.ndarray, np.ndarray | None]] = [(samples[i], None) for i, _ in todo]
    if model.kind != "map" and todo:
        secs = [section or principal_section(samples[i], direction=1) for i, _ in todo]
        found = _crossings(model, secs, y_end[[i for i, _ in todo]], opts.n_section, params,
                           opts, backend, shared=section is not None)
    # 3. repetition -> shooting; no repetition -> the Lyapunov spectrum below
    irregular: list[tuple[int, np.ndarray]] = []
    for (i, extent), sec, (pts, times) in zip(todo, secs, found):
        s = samples[i]
        k = repetition_period(pts, opts.repeat_tol * extent, opts.max_period)
        if k is not None:
            out[i] = _periodic(model, pts, times, k, params, sec, opts, s, dt, backend)
        else:
            out[i] = Attractor("unknown", s[-1], s, dt, section_points=pts, section_times=times)
            irregular.append((i, y_end[i]))
    if irregular:
        idx = [i for i, _ in irregular]
        lam, err = spectrum(model, np.array([v for _, v in irregular]), params, opts.lyap_time)
        pending = [out[i] for i in idx]
        assert all(a is not None for a in pending)
        tori = [j for j in range(len(idx))
                if _exponent_verdict(model, lam[j], err[j], opts)[0] == "torus"]
        torus = dict(zip(tori, _torus_points(model, [pending[j] for j in tori], params, opts,
                                             section, backend)))
        for j, i in enumerate(idx):
            out[i] = _irregular(model, pending[j], lam[j], err[j], params, opts, section,
                                backend, torus.get(j))
    meta = make_meta("sampling, section repetition, Lyapunov spectrum",
                     dict(zip(model.param_names, np.asarray(params).tolist())),
                     model=model.name, options=jsonable(opts), backend=backend,
                     state_names=list(model.state_names))
    return [replace(a, meta=meta) for a in out if a is not None]


def _exponent_verdict(model: Model, lam: np.ndarray, err: np.ndarray,
                      opts: DetectOptions) -> tuple[str, np.ndarray]:
    """``("chaotic" | "torus" | "other", zero)``: what the exponents of a non-repeating
    trajectory say, with the mask of exponents compatible with zero.  ``"torus"``: two zero
    exponents (flows; maps one) and the others negative, so the torus test decides."""
    zero = np.abs(lam) <= np.maximum(opts.lyap_z * err, opts.zero_tol)
    l1, e1 = float(lam[0]), float(err[0])
    if l1 > opts.lyap_z * e1 and l1 > opts.lyap_min and not zero[0]:
        return "chaotic", zero
    need = 2 if model.kind == "ode" else 1
    if int(zero.sum()) >= need and np.all(lam[~zero] < 0):
        return "torus", zero
    return "other", zero


def _irregular(model: Model, a: Attractor, lam: np.ndarray, err: np.ndarray,
               params: np.ndarray, opts: DetectOptions, section: Hyperplane | None,
               backend: str,
               torus: tuple[np.ndarray, np.ndarray | None] | None = None) -> Attractor:
    """The verdict on a non-repeating trajectory from its exponents; ``torus`` are its
    :func:`_torus_points` when :func:`_exponent_verdict` asks for the torus test (computed
    here if not given)."""
    verdict, zero = _exponent_verdict(model, lam, err, opts)
    l1, e1 = float(lam[0]), float(err[0])
    kw = {"section_points": a.section_points, "section_times": a.section_times,
          "lyapunov": lam, "lyapunov_error": err}
    if verdict == "chaotic":
        return Attractor("chaotic", a.point, a.samples, a.sample_dt,
                         message=f"lambda_1 = {l1:.4g} +- {e1:.2g} > 0", **kw)
    if verdict == "torus":
        pts, times = torus if torus is not None else _torus_points(model, [a], params, opts,
                                                                   section, backend)[0]
        closed, rho, freqs = torus_analysis(pts, times, opts.gap_tol)
        if closed:
            kw.update(section_points=pts, section_times=times)
            return Attractor("quasi_periodic", a.point, a.samples, a.sample_dt,
                             frequencies=freqs,
                             message=f"{int(zero.sum())} zero exponent(s); section points on a "
                             f"closed curve, rotation number {rho:.6f}", **kw)
        return Attractor("unknown", a.point, a.samples, a.sample_dt,
                         message="zero exponents, but the section points are not on a closed "
                         "curve", **kw)
    slow = _slow_convergence(model, a, lam, zero, params, opts, section, backend)
    if slow is not None:
        return slow
    return Attractor("unknown", a.point, a.samples, a.sample_dt,
                     message=f"no repetition; exponents {np.round(lam, 4)} fit no rule", **kw)


def _slow_convergence(model: Model, a: Attractor, lam: np.ndarray, zero: np.ndarray,
                      params: np.ndarray, opts: DetectOptions,
                      section: Hyperplane | None, backend: str) -> Attractor | None:
    """A trajectory still spiralling onto a weakly stable equilibrium or cycle (near a
    bifurcation) at the end of the transient: all exponents negative -> Newton for an
    equilibrium; one zero exponent and the rest negative (flows) -> shooting for a cycle.
    Accepted only if the refined object is stable, so nothing is invented."""
    if np.all(lam < 0):
        eq = _equilibrium(model, a.point, params, a.samples, a.sample_dt, backend)
        if eq.kind == "equilibrium" and eq.equilibrium is not None and eq.equilibrium.stable:
            return replace(eq, message=eq.message.replace(
                "samples collapsed to a point", "slow convergence (all exponents negative)"))
    elif model.kind == "ode" and int(zero.sum()) == 1 and np.all(lam[~zero] < 0):
        sec = section or principal_section(a.samples, direction=1)
        pts = a.section_points
        if pts.shape[0] >= 2:
            per = _periodic(model, pts, a.section_times, 1, params, sec, opts, a.samples,
                            a.sample_dt, backend)
            if per.kind == "periodic" and per.orbit is not None and \
                    per.orbit.stability == "stable":
                return replace(per, message="slow convergence to a stable cycle; "
                               + per.message)
    return None


def _torus_points(model: Model, found: list[Attractor], params: np.ndarray,
                  opts: DetectOptions, section: Hyperplane | None,
                  backend: str) -> list[tuple[np.ndarray, np.ndarray | None]]:
    """``opts.n_torus`` section points (maps: iterates after the first) of each attractor in
    ``found``: the detection's, continued from the last of them (or from the attractor's point
    when there are none).

    The continuations of all attractors that lack the same number of points run in one batched
    integration (each on its own section) or iteration, so that every row integrates exactly
    the span a call of its own would.
    """
    n = opts.n_torus + (model.kind == "map")
    out: list[tuple[np.ndarray, np.ndarray | None] | None] = [None] * len(found)
    groups: dict[int, list[int]] = {}
    for j, a in enumerate(found):
        pts, times = a.section_points, a.section_times
        if pts.shape[0] >= n:
            out[j] = pts[:n], None if times is None else times[:n]
        else:
            groups.setdefault(n - pts.shape[0], []).append(j)
    for more, rows in groups.items():
        starts = np.array([found[j].section_points[-1] if found[j].section_points.shape[0]
                           else found[j].point for j in rows])
        if model.kind == "map":
            cont = iterate(model, starts, more, params).y
            for j, c in zip(rows, cont):
                out[j] = np.concatenate([found[j].section_points[:-1], c]), None
            continue
        secs = [section or principal_section(found[j].samples, direction=1) for j in rows]
        cont = _crossings(model, secs, starts, more, params, opts, backend,
                          shared=section is not None)
        for j, (pts, times) in zip(rows, cont):
            a = found[j]
            prev = a.section_times
            t0 = prev[-1] if prev is not None and prev.size else 0.0
            assert times is not None
            out[j] = (np.concatenate([a.section_points, pts]),
                      np.concatenate([prev if prev is not None else np.empty(0), t0 + times]))
    assert all(o is not None for o in out)
    return out  # type: ignore[return-value]


def _crossings(model: Model, sections: list[Hyperplane], starts: np.ndarray, n: int,
               params: np.ndarray, opts: DetectOptions, backend: str, *,
               shared: bool = False) -> list[tuple[np.ndarray, np.ndarray]]:
    """Up to ``n`` crossings of ``sections[j]`` from ``starts[j]``, and their times, for every
    ``j`` in one batched integration (:meth:`PoincareMap.crossings` with one section per row;
    ``shared``: every row has the same section, given once)."""
    pm = PoincareMap(model, sections[0], params, max_return_time=opts.window, rtol=opts.rtol,
                     atol=opts.atol, max_steps=opts.max_steps, backend=backend)
    ret = pm.crossings(starts, n, sections=None if shared else sections)
    return [(ret.y[j, :c], ret.t[j, :c]) for j, c in enumerate(ret.count.astype(int))]


def _default_spectrum(model: Model, y0: np.ndarray, params: np.ndarray,
                      duration: float, backend: str = "numba") -> tuple[np.ndarray, np.ndarray]:
    """Lyapunov spectrum and its standard error from :mod:`dynsys.analysis.lyapunov.spectrum`."""
    from dynsys.analysis.lyapunov.spectrum import lyapunov_spectrum

    res = lyapunov_spectrum(model, y0, params, T=duration, backend=backend)
    return res.exponents, res.error
