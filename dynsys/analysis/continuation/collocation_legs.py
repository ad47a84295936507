r"""Continuation of collocation cycles in legs, the mesh adapted between legs.

:func:`~dynsys.analysis.continuation.cycles.continue_cycle` with ``method="collocation"``
runs :func:`~dynsys.analysis.continuation.arclength.trace` on the collocation problem
(:class:`~dynsys.analysis.orbits.collocation.Collocation`) in legs of :data:`LEG_POINTS`
points; after each leg the mesh is adapted to the leg's last point (equidistribution of the
error monitor, :meth:`~dynsys.analysis.orbits.collocation.Collocation.adapt`), as AUTO adapts
its mesh every few steps (E. J. Doedel et al., *AUTO-07P*, Concordia University, 2007, ch. 6,
``IAD``).  :class:`Legs` looks up each point's mesh for the post-processing.
"""

from __future__ import annotations

import dataclasses
import re
from typing import Any

import numpy as np
from scipy import sparse

from dynsys.analysis.continuation.arclength import trace
from dynsys.analysis.continuation.curve import MAX_POINTS, ArclengthOptions, Curve, Event
from dynsys.analysis.continuation.cycle_tests import CyclePoint, multiplier_tests
from dynsys.analysis.continuation.problem import ContinuationProblem
from dynsys.analysis.orbits.collocation import Collocation

__all__ = ["LEG_POINTS", "Legs", "trace_legs"]

#: Points per leg of a collocation run: the mesh is adapted to the last point of each leg.
LEG_POINTS = 10


class Legs:
    """The collocation problems of the legs of a run, looked up by the unknowns of each point
    and event (every leg has its own mesh), with the merged curve and multipliers."""

    def __init__(self, first: Collocation) -> None:
        self.first = first
        self.last = first
        self.adaptations = 0
        self._of: dict[bytes, Collocation] = {}
        self._problems = [first]
        self.memo: dict[bytes, CyclePoint] = {}
        self.curve: Curve | None = None
        self.n, self.size, self.p, self.phase = first.n, first.size, first.p, first.phase
        self.model, self.param = first.model, first.param
        self.intervals, self.degree = first.intervals, first.degree

    def add(self, problem: Collocation, curve: Curve) -> None:
        if problem is not self.last:
            self._problems.append(problem)
            self.last = problem
        for u in [*curve.u, *(e.u for e in curve.events)]:
            self._of[np.ascontiguousarray(u).tobytes()] = problem

    def at(self, u: np.ndarray) -> Collocation:
        return self._of.get(np.ascontiguousarray(u).tobytes(), self.last)

    @property
    def n_evaluations(self) -> int:
        return sum(c.n_evaluations for c in self._problems)

    def evaluate(self, u: np.ndarray) -> Any:
        return self.at(u).evaluate(u)

    def split(self, u: np.ndarray) -> tuple[np.ndarray, float, float]:
        return self.at(u).split(u)

    def params_at(self, u: np.ndarray) -> np.ndarray:
        return self.first.params_at(u)


def _trace_leg(col: Collocation, u0: np.ndarray, direction: int, tangent: np.ndarray | None,
               bounds: list, options: ArclengthOptions, tests: bool,
               memo: dict[bytes, CyclePoint]) -> Curve:
    """One leg of :func:`trace` on the collocation problem, in the arclength coordinates
    :math:`w = u / s` of :meth:`~dynsys.analysis.orbits.collocation.Collocation.norm_scale`,
    every bordered solve by
    :meth:`~dynsys.analysis.orbits.collocation.Collocation.solve_bordered` (the pattern of the
    collocation Jacobian is known); the curve returned is in ``u``."""
    scale = col.norm_scale()

    def res_w(w: np.ndarray) -> np.ndarray:
        return col.residual(w * scale)

    def jac_w(w: np.ndarray) -> Any:
        ju = col.jacobian(w * scale)
        data = ju.data * np.repeat(scale, np.diff(ju.indptr))  # column j times s_j
        return sparse.csc_matrix((data, ju.indices, ju.indptr), shape=ju.shape)

    at_u = multiplier_tests(col.evaluate, memo, tests)

    def test_fn(w: np.ndarray, jac: Any, t: np.ndarray) -> np.ndarray:
        return at_u(np.ascontiguousarray(w * scale), t)

    def unit(t: np.ndarray) -> np.ndarray:
        t = t * scale
        return t / np.linalg.norm(t, axis=-1, keepdims=True)

    cw = trace(ContinuationProblem(res_w, jac_w, tests=test_fn,
                                   solve_bordered=col.solve_bordered), u0 / scale,
               direction=direction, tangent=None if tangent is None else tangent / scale,
               bounds=bounds, locate=True, options=options)
    return Curve(cw.u * scale, unit(cw.tangent), cw.tests,
                 tuple(Event(e.test, e.index, e.u * scale, unit(e.tangent), e.converged)
                       for e in cw.events), cw.status, cw.message)


def trace_legs(col: Collocation, u0: np.ndarray, direction: int, tangent: np.ndarray | None,
                bounds: list, options: ArclengthOptions, tests: bool) -> Legs:
    """:func:`trace` in legs of :data:`LEG_POINTS` points; after each leg the mesh is adapted
    to its last point (:meth:`~dynsys.analysis.orbits.collocation.Collocation.adapt`), which
    starts the next leg with the last tangent resampled and the last step size."""
    legs = Legs(col)
    total = int(options.max_points)
    ds = float(options.ds)
    parts: list[Curve] = []
    count = 0
    while True:
        leg_max = min(LEG_POINTS, total - count + (1 if parts else 0))
        opts = dataclasses.replace(options, ds=ds, max_points=max(leg_max, 2))
        curve = _trace_leg(col, u0, direction, tangent, bounds, opts, tests, legs.memo)
        legs.add(col, curve)
        parts.append(curve)
        count += curve.u.shape[0] - (1 if len(parts) > 1 else 0)
        if curve.status != MAX_POINTS or count >= total or curve.u.shape[0] < 2:
            break
        # the last step (in the arclength norm of the leg) is the next leg's first
        scale = col.norm_scale()
        dv = (curve.u[-1] - curve.u[-2]) / scale
        dv[-1] *= options.theta
        ds = min(max(float(np.linalg.norm(dv)), options.ds_min), options.ds_max)
        new, u0 = col.adapt(curve.u[-1])
        tangent = new.resample(col, curve.tangent[-1])
        col = new
        legs.adaptations += 1
    legs.curve = _merge(parts)
    return legs


def _merge(parts: list[Curve]) -> Curve:
    """One curve from legs whose first point repeats the last point of the leg before."""
    us, ts, gs, events = [], [], [], []
    offset = 0
    for k, c in enumerate(parts):
        skip = 1 if k else 0
        us.append(c.u[skip:])
        ts.append(c.tangent[skip:])
        gs.append(c.tests[skip:])
        events += [Event(e.test, e.index + offset, e.u, e.tangent, e.converged)
                   for e in c.events]
        offset += c.u.shape[0] - 1
    u = np.vstack(us)
    last = parts[-1]
    message = re.sub(r"after \d+ points", f"after {u.shape[0]} points", last.message)
    return Curve(u, np.vstack(ts), np.vstack(gs), tuple(events), last.status, message)
