r"""What the pseudo-arclength tracer takes and returns: options, the traced curve, its events.

* :class:`ArclengthOptions` — step sizes, Newton tolerance and iterations, point limit,
  scaling :math:`\theta` (one immutable object with defaults; :func:`with_options` changes
  some fields);
* :class:`Curve` — the points :math:`u_k = (x_k, p_k)`, unit tangents, test-function values,
  the located :class:`Event` objects (zeros of the tests) and how the run ended
  (:data:`STATUS_MESSAGES`: :data:`REACHED_BOUND`, :data:`MAX_POINTS`, :data:`CLOSED_LOOP`,
  :data:`NEWTON_FAILED`, :data:`STEP_UNDERFLOW`).

The tracer is :func:`dynsys.analysis.continuation.arclength.trace`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from dynsys.core.limits import check_count

__all__ = ["CLOSED_LOOP", "MAX_CONTINUATION_POINTS", "MAX_POINTS", "NEWTON_FAILED",
           "REACHED_BOUND", "STATUS_MESSAGES", "STEP_UNDERFLOW", "ArclengthOptions", "Curve",
           "Event", "with_options"]

#: The run reached one of the ``bounds`` (last point placed on it).
REACHED_BOUND = 0

#: ``max_points`` points were computed.
MAX_POINTS = 1

#: The curve returned to its first point.
CLOSED_LOOP = 2

#: The corrector did not converge even with the smallest step ``ds_min``.
NEWTON_FAILED = -1

#: The step size fell below ``ds_min`` (steps rejected by the angle or distance checks).
STEP_UNDERFLOW = -2


STATUS_MESSAGES = {
    REACHED_BOUND: "reached the bound",
    MAX_POINTS: "reached max_points",
    CLOSED_LOOP: "the curve closed on itself",
    NEWTON_FAILED: "Newton's method did not converge with the smallest step",
    STEP_UNDERFLOW: "step size underflow",
}

#: Upper limit of ``ArclengthOptions.max_points`` (a 1000-point equilibrium branch takes
#: well under a second; 10^6 points of a 200-dimensional system would hold 1.6 GB of
#: points and tangents).
MAX_CONTINUATION_POINTS = 1_000_000


_ResidualFn = Callable[[np.ndarray], np.ndarray]


_TestFn = Callable[[np.ndarray, np.ndarray, np.ndarray], np.ndarray]


_CorrectorFn = Callable[[np.ndarray, np.ndarray, float, float, int, np.ndarray],
                        tuple[np.ndarray | None, int, np.ndarray | None, np.ndarray | None]]


@dataclass(frozen=True)
class ArclengthOptions:
    """Settings of :func:`trace` (one immutable object with defaults).

    Attributes
    ----------
    ds
        Initial step (arclength).
    ds_min
        Smallest step; below it the run stops (:data:`NEWTON_FAILED`/:data:`STEP_UNDERFLOW`).
    ds_max
        Largest step.
    max_points
        Maximal number of accepted points (at most :data:`MAX_CONTINUATION_POINTS`).
    newton_tol
        Convergence test :math:`\\lVert H\\rVert_\\infty \\le` ``newton_tol``.
    newton_max_iter
        Newton iterations per corrector call.
    theta
        Weight of the parameter in the arclength norm.
    locate_tol
        Width of the arclength interval at which the location of a zero of a test
        function stops (the parameter is then known to about this accuracy).
    """

    ds: float = 1e-2
    ds_min: float = 1e-8
    ds_max: float = 0.1
    max_points: int = 2000
    newton_tol: float = 1e-10
    newton_max_iter: int = 10
    theta: float = 1.0
    locate_tol: float = 1e-11

    def __post_init__(self) -> None:
        for name in ("ds", "ds_min", "ds_max", "newton_tol", "theta", "locate_tol"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float | np.floating | np.integer):
                raise TypeError(f"ArclengthOptions.{name} must be a number, got {v!r}")
            if not (math.isfinite(v) and v > 0):
                raise ValueError(f"ArclengthOptions.{name} must be finite and > 0, got {v!r}")
        if not self.ds_min <= self.ds <= self.ds_max:
            raise ValueError(f"ArclengthOptions: need ds_min <= ds <= ds_max, got "
                             f"{self.ds_min!r}, {self.ds!r}, {self.ds_max!r}")
        check_count("ArclengthOptions.max_points", self.max_points, MAX_CONTINUATION_POINTS,
                    minimum=2)
        check_count("ArclengthOptions.newton_max_iter", self.newton_max_iter, 1000, minimum=1)


@dataclass(frozen=True, eq=False)
class Event:
    """A located zero of a test function.

    Attributes
    ----------
    test
        Index of the test function whose sign changed.
    index
        The event lies between points ``index`` and ``index + 1`` of :attr:`Curve.u`.
    u
        Located point (corrected onto :math:`H = 0`), where ``|test|`` is small.
    tangent
        Unit tangent there (oriented along the run).
    converged
        Whether the location converged (interval below ``locate_tol``).
    """

    test: int
    index: int
    u: np.ndarray
    tangent: np.ndarray
    converged: bool


@dataclass(frozen=True, eq=False)
class Curve:
    """Raw output of :func:`trace`.

    Attributes
    ----------
    u
        ``(N, m+1)`` accepted points, in order.
    tangent
        ``(N, m+1)`` unit tangents, oriented along the run.
    tests
        ``(N, n_tests)`` test-function values at each point (``n_tests = 0`` without tests).
    events
        Located zeros of test functions, ordered along the curve.
    status
        :data:`REACHED_BOUND`, :data:`MAX_POINTS`, :data:`CLOSED_LOOP` (success, ``>= 0``),
        :data:`NEWTON_FAILED`, :data:`STEP_UNDERFLOW` (failure).
    message
        What happened, in words.
    """

    u: np.ndarray
    tangent: np.ndarray
    tests: np.ndarray
    events: tuple[Event, ...]
    status: int
    message: str


#: Largest turn of the tangent in one accepted step (30 degrees); a step that turns more is
#: rejected and retried with half the step.
_COS_MAX_TURN = math.cos(math.radians(30.0))


def with_options(options: ArclengthOptions | None, **changes: float) -> ArclengthOptions:
    """``options`` (default :class:`ArclengthOptions`) with some fields replaced."""
    return replace(options if options is not None else ArclengthOptions(), **changes)
