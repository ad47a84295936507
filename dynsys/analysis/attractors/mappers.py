r"""Attractor mappers: initial conditions mapped to the attractors they reach.

An :class:`AttractorMapper` holds the attractors of one model at one parameter point found so
far, and maps initial conditions to them (label ``j`` is ``mapper.attractors[j]``), detecting
each attractor once:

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
3. Trajectories still unlabelled after ``transient`` are handed to full detection
   (:func:`~dynsys.analysis.attractors.detection.detect`: sampling, Poincaré section,
   shooting, Lyapunov spectrum), a few at a time (``detect_batch``); each attractor detected
   is merged with a known one (:func:`same_attractor`) or added to them, and the rest are
   checked against the enlarged set after one more chunk.

A trajectory the integrator stops (divergence, step limit) is labelled ``divergent`` or
``unresolved`` at once.  With ``proximity=False`` steps 1 and 2 are skipped: every initial
condition is detected after ``transient`` (one batched run) and merged by
:func:`same_attractor`, the brute-force mapping of
:func:`~dynsys.analysis.attractors.classification.classify`.
:func:`~dynsys.analysis.attractors.basins.basin_fractions` maps with ``proximity=True``.

Caveat (shared with every proximity method): a long chaotic transient that shadows a known
attractor for ``n_confirm`` chunks is labelled with it; raise ``n_confirm`` or lower ``eps``
when basins are riddled or transients long.

References
----------
.. [1] G. Datseris and A. Wagemakers, "Effortless estimation of basins of attraction",
   Chaos 32, 023104 (2022); Attractors.jl documentation, ``AttractorMapper``,
   ``AttractorsViaProximity`` and ``basins_fractions``.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.spatial import cKDTree

from dynsys.analysis.attractors.detection import Attractor, DetectOptions, detect, failed_trajectory
from dynsys.core import limits
from dynsys.core.model import Model
from dynsys.core.validate import ModelError
from dynsys.integration.drivers import integrate, iterate
from dynsys.integration.inputs import check_backend, check_iterations, check_span, positive

__all__ = ["AttractorMapper", "MappedICs", "attractor_cloud", "check_ics", "model_inputs",
           "same_attractor", "set_distance"]

#: kinds of :class:`~dynsys.analysis.attractors.detection.Attractor` that are not a set in
#: state space (nothing to recognise a trajectory by)
NOT_A_SET = ("divergent", "unresolved", "unknown")


def model_inputs(model: Any, params: Any, options: Any) -> tuple[np.ndarray, DetectOptions]:
    """The checked ``(parameter vector, options)`` of a detection run on ``model``.

    Raises
    ------
    TypeError
        ``model`` is not a :class:`~dynsys.core.model.Model`, ``options`` neither ``None``
        nor :class:`~dynsys.analysis.attractors.detection.DetectOptions`.
    ValueError
        Unknown or invalid parameters (``model.param_vector``).
    """
    if not isinstance(model, Model):
        raise TypeError(f"expected a dynsys Model, got {type(model).__name__}")
    p = model.param_vector(params)
    opts = DetectOptions() if options is None else options
    if not isinstance(opts, DetectOptions):
        raise TypeError(f"options must be DetectOptions, got {type(opts).__name__}")
    return p, opts


def check_ics(model: Model, ics: Any, what: str = "ics") -> np.ndarray:
    """``ics`` as a finite array ``(k, model.dim)`` of at most
    :data:`~dynsys.core.limits.MAX_ICS` rows (``what`` names it in the errors)."""
    y = np.array(ics, dtype=float, ndmin=2)
    if y.ndim != 2 or y.shape[1] != model.dim:
        raise ModelError(f"{what} must have shape (k, {model.dim}), got {y.shape}")
    if not np.all(np.isfinite(y)):
        raise ValueError(f"{what} must be finite")
    limits.check_count(f"initial conditions ({what})", y.shape[0], limits.MAX_ICS)
    return y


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


def same_attractor(a: Attractor, b: Attractor, tol: float = 0.05,
                   symmetry: Callable[[np.ndarray], np.ndarray] | None = None) -> bool:
    """Did two trajectories reach the same attractor?

    Same type and period; equilibria within ``1e-5 (1 + |y|)``; otherwise the mean distance
    from each sample of one to the nearest sample of the other, relative to the extent of
    ``a``, is below ``tol`` both ways (the merging rule of :class:`AttractorMapper`).

    ``symmetry`` maps states ``(m, dim)`` to a canonical representative of their orbit under
    a symmetry group of the model (e.g. rotate a rotation-equivariant system so that one
    vector points along a fixed axis): the two are then compared as canonical sets, so that
    copies of one attractor related by the symmetry are the same (equilibria within
    ``1e-5 (1 + |y|)`` as above; otherwise the extent is floored at ``1e-6 (1 + max|y|)``, as
    a canonical set may collapse to a point), and an ``unknown`` trajectory whose samples
    collapsed to a point counts as an equilibrium (one of a continuum of equilibria, which
    a symmetry produces and Newton's method cannot refine).
    """
    if symmetry is not None:
        return _same_up_to_symmetry(a, b, tol, symmetry)
    if a.kind != b.kind or a.period_k != b.period_k:
        return False
    if a.kind in ("divergent", "unresolved"):
        return True
    if a.kind == "equilibrium":
        assert a.equilibrium is not None and b.equilibrium is not None
        d = np.abs(a.equilibrium.point - b.equilibrium.point)
        return bool(np.all(d <= 1e-5 * (1 + np.abs(a.equilibrium.point))))
    sa, sb = a.samples, b.samples
    extent = max(float(np.max(np.ptp(sa, axis=0))), 1e-12)
    return set_distance(sa, sb) <= tol * extent


def _collapsed(a: Attractor) -> bool:
    """An ``unknown`` trajectory whose samples sit at one point: an equilibrium that Newton's
    method could not refine (one of a continuum of equilibria, where the Jacobian is
    singular along the continuum)."""
    s = a.samples
    return (a.kind == "unknown" and s.size > 0 and bool(np.all(np.isfinite(s)))
            and float(np.max(np.ptp(s, axis=0))) <= 1e-6 * (1.0 + float(np.max(np.abs(s)))))


def _same_up_to_symmetry(a: Attractor, b: Attractor, tol: float,
                         symmetry: Callable[[np.ndarray], np.ndarray]) -> bool:
    """:func:`same_attractor` on the canonical sets ``symmetry(cloud)``; a collapsed
    ``unknown`` counts as an equilibrium (:func:`_collapsed`)."""
    kind_a = "equilibrium" if _collapsed(a) else a.kind
    kind_b = "equilibrium" if _collapsed(b) else b.kind
    if kind_a != kind_b or a.period_k != b.period_k:
        return False
    if kind_a in ("divergent", "unresolved"):
        return True
    raw = attractor_cloud(a)
    ca, cb = symmetry(raw), symmetry(attractor_cloud(b))
    scale = max(float(np.max(np.ptp(raw, axis=0))),
                1e-6 * (1.0 + float(np.max(np.abs(raw)))))
    if kind_a == "equilibrium":
        scale = max(scale, 1e-5 * (1.0 + float(np.max(np.abs(raw)))) / tol)
    return set_distance(ca, cb) <= tol * scale


def attractor_cloud(a: Attractor) -> np.ndarray:
    """The sampled set ``(m, dim)`` of an attractor (its refined point for an equilibrium)."""
    if a.kind == "equilibrium" and a.equilibrium is not None:
        return np.asarray(a.equilibrium.point, dtype=float)[None, :]
    if a.samples.size:
        return np.asarray(a.samples, dtype=float)
    return np.asarray(a.point, dtype=float)[None, :]


@dataclass(frozen=True)
class MappedICs:
    """What :meth:`AttractorMapper.map` found for a batch of initial conditions.

    Attributes
    ----------
    labels
        ``(n,)``: the attractor reached from each, an index into the mapper's
        :attr:`~AttractorMapper.attractors`.
    recognised
        ``(n,)``: ``True`` where labelled by proximity, ``False`` where by full detection or
        by the integrator's failure status.
    detected
        Per initial condition, the attractor its own detection returned (or the divergent or
        unresolved trajectory), ``None`` where it was recognised by proximity.
    n_detected
        The number of trajectories that went through full detection in this call.
    """

    labels: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=np.int64))
    recognised: np.ndarray = field(default_factory=lambda: np.empty(0, dtype=bool))
    detected: tuple[Attractor | None, ...] = ()
    n_detected: int = 0


class AttractorMapper:
    r"""Maps initial conditions of ``model`` at ``params`` to the attractors they reach.

    Method: each attractor is detected once by
    :func:`~dynsys.analysis.attractors.detection.detect`; the other trajectories are
    recognised by their proximity to the attractors known so far (:mod:`the module
    <dynsys.analysis.attractors.mappers>`; Datseris & Wagemakers [1]_).  The attractors found
    stay with the mapper: a later batch is recognised against them.

    Parameters
    ----------
    model
        Flow or map.
    params
        Parameter overrides (mapping) or vector.
    transient
        Time (flows, at most :data:`~dynsys.core.limits.MAX_SPAN`) or iterations (maps)
        after which an unrecognised trajectory goes to full detection (with
        ``proximity=False``: discarded before every detection).
    proximity
        Recognise trajectories by proximity before detecting them; ``False`` detects every
        initial condition (the brute force of
        :func:`~dynsys.analysis.attractors.classification.classify`).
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
    options
        :class:`~dynsys.analysis.attractors.detection.DetectOptions`.
    same_tol
        Relative overlap tolerance of :func:`same_attractor` for merging attractors.
    spectrum
        Lyapunov estimator passed to :func:`~dynsys.analysis.attractors.detection.detect`.
    backend
        ``"numba"`` (compiled) or, for flows, ``"scipy"`` (the reference drivers of
        :mod:`dynsys.integration.scipy_drivers`).
    symmetry
        Canonical form of states under a symmetry of the model (:func:`same_attractor`):
        copies of an attractor related by the symmetry are merged into one.

    Attributes
    ----------
    model, params, options, backend, transient, proximity, chunk
        The checked inputs (``params`` a vector in the model's order), and likewise
        ``n_check``, ``eps``, ``hit_fraction``, ``n_confirm``, ``detect_batch``,
        ``same_tol``, ``spectrum``.
    n_detected
        Trajectories that went through full detection so far (seeds included).

    Raises
    ------
    ValueError, TypeError
        For invalid parameters, spans, counts or tolerances, before any work starts.

    Examples
    --------
    >>> import numpy as np, dynsys
    >>> m = dynsys.ODE("bistable", ["x"], ["x - x**3"], {})
    >>> mapper = AttractorMapper(m, transient=20.0, detect_batch=1)
    >>> labels = mapper.map(np.linspace(-1.9, 1.9, 20)[:, None]).labels
    >>> [round(float(a.point[0]), 6) for a in mapper.attractors], mapper.n_detected
    ([-1.0, 1.0], 2)
    >>> labels.tolist() == [0] * 10 + [1] * 10, mapper([0.4])
    (True, 1)
    """

    def __init__(self, model: Model,
                 params: Mapping[str, float] | Sequence[float] | np.ndarray | None = None, *,
                 transient: float = 1000.0, proximity: bool = True, chunk: float | None = None,
                 n_check: int = 40, eps: float = 0.02, hit_fraction: float = 0.95,
                 n_confirm: int = 2, detect_batch: int = 4, options: DetectOptions | None = None,
                 same_tol: float = 0.05, spectrum: Any = None, backend: str = "numba",
                 symmetry: Callable[[np.ndarray], np.ndarray] | None = None) -> None:
        self.params, self.options = model_inputs(model, params, options)
        self.model = model
        self.backend = check_backend(backend, model)
        if model.kind == "map":
            _, self.transient = check_iterations(1, transient)
            self.chunk: float = max(int(chunk if chunk is not None else self.transient // 20), 1)
        else:
            self.transient = check_span(transient, None, "attractor mapper transient")
            self.chunk = positive("chunk", chunk if chunk is not None else self.transient / 20)
        self.n_check = limits.check_count("n_check", n_check, limits.MAX_GRID_POINTS, minimum=2)
        self.eps = positive("eps", eps)
        self.hit_fraction = positive("hit_fraction", hit_fraction)
        if self.hit_fraction > 1:
            raise ValueError(f"hit_fraction must be in (0, 1], got {hit_fraction}")
        self.n_confirm = limits.check_count("n_confirm", n_confirm, 1000, minimum=1)
        self.detect_batch = limits.check_count("detect_batch", detect_batch, limits.MAX_ICS,
                                               minimum=1)
        self.same_tol = positive("same_tol", same_tol)
        if symmetry is not None and not callable(symmetry):
            raise TypeError(f"symmetry must be callable, got {type(symmetry).__name__}")
        self.symmetry = symmetry
        self.proximity = bool(proximity)
        self.spectrum = spectrum
        self.n_detected = 0
        self._attractors: list[Attractor] = []
        self._trees: list[cKDTree | None] = []
        self._radius = self.eps

    @property
    def attractors(self) -> tuple[Attractor, ...]:
        """The distinct attractors found so far, in the order found (label ``j`` is
        ``attractors[j]``)."""
        return tuple(self._attractors)

    def add(self, attractor: Attractor) -> int:
        """The label of ``attractor``: a known one it matches (:func:`same_attractor`), or a
        new one, added to those known."""
        for j, b in enumerate(self._attractors):
            if same_attractor(b, attractor, self.same_tol, self.symmetry):
                return j
        self._attractors.append(attractor)
        ok = attractor.kind not in NOT_A_SET
        self._trees.append(cKDTree(attractor_cloud(attractor)) if ok else None)
        clouds = [attractor_cloud(b) for b, t in zip(self._attractors, self._trees)
                  if t is not None]
        extent = max([float(np.max(np.ptp(c, axis=0))) for c in clouds] + [0.0])
        self._radius = self.eps * (extent if extent > 0.0 else 1.0)
        return len(self._attractors) - 1

    def seed(self, states: np.ndarray) -> np.ndarray:
        """Detect the attractors reached from ``states (k, dim)`` (after ``transient``) and
        add them, so that they are known from the start; their labels ``(k,)``."""
        s = check_ics(self.model, states, "seeds")
        if s.shape[0] == 0:
            return np.empty(0, dtype=np.int64)
        found = self._detect(s, self.transient)
        return np.array([self.add(a) for a in found], dtype=np.int64)

    def recognise(self, samples: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The best label ``(k,)`` (``-1``: none) of each trajectory's sampled states
        ``(k, m, dim)``, and its score (hit fraction less a small multiple of the mean
        distance relative to the radius; ``-inf`` for none)."""
        k, m, _ = samples.shape
        best = np.full(k, -1, dtype=np.int64)
        if not any(t is not None for t in self._trees) or k == 0:
            return best, np.zeros(k)
        flat = samples.reshape(k * m, -1)
        finite = np.all(np.isfinite(flat), axis=1)
        score = np.full((k, len(self._trees)), -np.inf)
        r = self._radius
        for j, tree in enumerate(self._trees):
            if tree is None:
                continue
            d = np.full(k * m, np.inf)
            d[finite] = tree.query(flat[finite], distance_upper_bound=2 * r)[0]
            d = d.reshape(k, m)
            h = np.mean(d <= r, axis=1)
            mean_d = np.where(np.isfinite(d), d, 2 * r).mean(axis=1)
            score[:, j] = np.where(h >= self.hit_fraction, h - 1e-3 * mean_d / r, -np.inf)
        j = np.argmax(score, axis=1)
        ok = np.isfinite(score[np.arange(k), j])
        best[ok] = j[ok]
        return best, score[np.arange(k), j]

    def __call__(self, y0: Sequence[float] | np.ndarray) -> int:
        """The label of the attractor reached from one initial state ``y0 (dim,)``."""
        y = np.asarray(y0, dtype=float)
        if y.shape != (self.model.dim,):
            raise ModelError(f"y0 must have shape ({self.model.dim},), got {y.shape}")
        return int(self.map(y[None, :]).labels[0])

    def map(self, ics: np.ndarray) -> MappedICs:
        """Map the initial conditions ``ics (n, dim)`` to attractors (known ones, or new ones
        detected and added); see the module for the method."""
        y0 = check_ics(self.model, ics)
        n = y0.shape[0]
        if n == 0:
            return MappedICs()
        if not self.proximity:
            found = self._detect(y0, self.transient)
            labels = np.array([self.add(a) for a in found], dtype=np.int64)
            return MappedICs(labels=labels, recognised=np.zeros(n, dtype=bool),
                             detected=tuple(found), n_detected=n)
        return self._map_by_proximity(y0)

    def _detect(self, y: np.ndarray, transient: float) -> list[Attractor]:
        self.n_detected += y.shape[0]
        return detect(self.model, y, self.params, transient=transient, options=self.options,
                      spectrum=self.spectrum, backend=self.backend)

    def _advance(self, y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                               tuple[str, ...]]:
        """One chunk of every trajectory: sampled states ``(k, n_check, dim)``, end states,
        status, messages."""
        m, p, opts, chunk, n_check = self.model, self.params, self.options, self.chunk, \
            self.n_check
        if m.kind == "map":
            steps = int(chunk)
            tr = iterate(m, y, steps, p, every=max(steps // n_check, 1), bound=opts.bound)
            return tr.y[:, 1:], tr.y_final, tr.status, tr.message
        t_eval = np.linspace(chunk / n_check, chunk, n_check)
        tr = integrate(m, y, (0.0, chunk), p, t_eval=t_eval, rtol=opts.rtol, atol=opts.atol,
                       bound=opts.bound, max_steps=opts.max_steps, backend=self.backend)
        return tr.y, tr.y_final, tr.status, tr.message

    def _map_by_proximity(self, y0: np.ndarray) -> MappedICs:
        n = y0.shape[0]
        y = y0.copy()
        labels = np.full(n, -1, dtype=np.int64)
        recognised = np.zeros(n, dtype=bool)
        streak = np.zeros(n, dtype=np.int64)
        candidate = np.full(n, -1, dtype=np.int64)
        elapsed = np.zeros(n)
        detected: list[Attractor | None] = [None] * n
        before = self.n_detected

        def step(idx: np.ndarray) -> None:
            """Advance trajectories ``idx`` by one chunk and label those recognised."""
            samples, y_end, status, messages = self._advance(y[idx])
            y[idx] = y_end
            elapsed[idx] += self.chunk
            for r in np.flatnonzero(status < 0):
                i = idx[r]
                a = failed_trajectory(y0[i], int(status[r]), messages[r])
                assert a is not None
                detected[i] = a
                labels[i] = self.add(a)
            best, _ = self.recognise(samples)
            for r in np.flatnonzero(status >= 0):
                i = idx[r]
                if best[r] >= 0 and best[r] == candidate[i]:
                    streak[i] += 1
                else:
                    candidate[i] = best[r]
                    streak[i] = 1 if best[r] >= 0 else 0
                if streak[i] >= self.n_confirm:
                    labels[i] = candidate[i]
                    recognised[i] = True

        while True:
            todo = np.flatnonzero((labels < 0) & (elapsed < self.transient))
            if todo.size == 0:
                break
            step(todo)
        while True:
            todo = np.flatnonzero(labels < 0)
            if todo.size == 0:
                break
            batch = todo[:self.detect_batch]
            for i, a in zip(batch, self._detect(y[batch], 0.0 if self.model.kind == "ode" else 0)):
                detected[i] = a
                labels[i] = self.add(a)
            rest = np.flatnonzero(labels < 0)
            for _ in range(self.n_confirm):
                rest = rest[labels[rest] < 0]
                if rest.size:
                    step(rest)
        return MappedICs(labels=labels, recognised=recognised, detected=tuple(detected),
                         n_detected=self.n_detected - before)
