"""Tests of the generic pseudo-arclength tracer
:func:`dynsys.analysis.continuation.arclength.trace`.

Every curve here has a closed form, so points, folds and located zeros are checked against
exact values.
"""

from __future__ import annotations

import numpy as np
import pytest

from dynsys.analysis.continuation.arclength import _step_consistent, trace
from dynsys.analysis.continuation.curve import (
    CLOSED_LOOP,
    MAX_POINTS,
    NEWTON_FAILED,
    REACHED_BOUND,
    STEP_UNDERFLOW,
    ArclengthOptions,
)
from dynsys.analysis.continuation.problem import null_vector
from dynsys.core.limits import LimitError


def circle(u: np.ndarray) -> np.ndarray:
    """x^2 + p^2 = 1: folds in p at (0, +-1)."""
    return np.array([u[0] ** 2 + u[1] ** 2 - 1.0])


def circle_jac(u: np.ndarray) -> np.ndarray:
    return np.array([[2.0 * u[0], 2.0 * u[1]]])


def test_circle_is_followed_through_both_folds_and_closes() -> None:
    """The unit circle from (1, 0): it turns at p = +-1 (x = 0) and closes after 2*pi."""
    c = trace(circle, circle_jac, np.array([1.0, 0.0]),
              tests=lambda u, j, t: np.array([t[-1]]),
              options=ArclengthOptions(max_points=1000))
    assert c.status == CLOSED_LOOP
    # every point on the circle to the Newton tolerance (1e-10 on the residual)
    assert np.max(np.abs(np.hypot(c.u[:, 0], c.u[:, 1]) - 1.0)) < 1e-10
    # the first step goes up in p (direction=+1), and the curve visits all four quadrants
    assert c.u[1, 1] > 0
    assert c.u[:, 0].min() < -0.99 and c.u[:, 1].min() < -0.99
    # tangents: unit, orthogonal to the gradient, continuous (t_k . t_k-1 > 0.5)
    assert np.allclose(np.linalg.norm(c.tangent, axis=1), 1.0)
    assert np.max(np.abs(np.sum(c.tangent * c.u, axis=1))) < 1e-8
    assert np.min(np.sum(c.tangent[1:] * c.tangent[:-1], axis=1)) > 0.5
    # the two folds of p (t_p = 0) located at (0, 1) then (0, -1); locate_tol = 1e-11 in
    # arclength, so |x| (the arclength distance from the fold) is below 1e-9; p to the
    # Newton tolerance: |x^2 + p^2 - 1| <= 1e-10 gives |p -+ 1| <= 5e-11
    assert [e.test for e in c.events] == [0, 0]
    assert all(e.converged for e in c.events)
    assert abs(c.events[0].u[0]) < 1e-9 and abs(c.events[0].u[1] - 1.0) < 1e-10
    assert abs(c.events[1].u[0]) < 1e-9 and abs(c.events[1].u[1] + 1.0) < 1e-10
    assert c.events[0].index < c.events[1].index


def test_direction_and_bound_on_the_parameter() -> None:
    """direction=-1 goes down in p; the last point is placed exactly on the bound, on the curve."""
    c = trace(circle, circle_jac, np.array([1.0, 0.0]), direction=-1,
              bounds=[(1, -0.5, 0.5)])
    assert c.status == REACHED_BOUND
    assert c.u[1, 1] < 0
    assert c.u[-1, 1] == pytest.approx(-0.5, abs=1e-13)
    assert c.u[-1, 0] == pytest.approx(np.sqrt(0.75), abs=1e-10)


def test_bound_on_a_state_component_and_start_correction() -> None:
    """x = p^3 from a start off the curve: corrected with p fixed, stops at x = 8 (p = 2)."""
    def h(u: np.ndarray) -> np.ndarray:
        return np.array([u[0] - u[1] ** 3])

    def j(u: np.ndarray) -> np.ndarray:
        return np.array([[1.0, -3.0 * u[1] ** 2]])

    c = trace(h, j, np.array([0.3, 0.5]), bounds=[(0, -10.0, 8.0)],
              options=ArclengthOptions(ds_max=0.5))
    assert c.u[0, 0] == pytest.approx(0.125, abs=1e-12)  # x = 0.5^3 after correction
    assert c.status == REACHED_BOUND
    assert c.u[-1, 0] == pytest.approx(8.0, abs=1e-12)
    assert c.u[-1, 1] == pytest.approx(2.0, abs=1e-10)


def test_located_zero_of_a_state_test_function() -> None:
    """x = p^3 - p crosses x = 0.2 at the real root of p^3 - p - 0.2 near 1.088 (numpy.roots)."""
    def h(u: np.ndarray) -> np.ndarray:
        return np.array([u[0] - u[1] ** 3 + u[1]])

    def j(u: np.ndarray) -> np.ndarray:
        return np.array([[1.0, -3.0 * u[1] ** 2 + 1.0]])

    c = trace(h, j, np.array([0.0, 0.0]), bounds=[(1, -2.0, 2.0)],
              tests=lambda u, jj, t: np.array([u[0] - 0.2]))
    roots = np.roots([1.0, 0.0, -1.0, -0.2])
    real = np.sort(roots[np.abs(roots.imag) < 1e-12].real)
    located = np.sort([e.u[1] for e in c.events])
    # from p = 0 upward the curve crosses x = 0.2 once (near p = 1.088); 1e-9: locate_tol in
    # arclength times the slope factor
    assert located == pytest.approx(real[real > 0], abs=1e-9)


def test_max_points_status() -> None:
    c = trace(circle, circle_jac, np.array([1.0, 0.0]),
              options=ArclengthOptions(max_points=5))
    assert c.status == MAX_POINTS and len(c.u) == 5


def test_newton_failure_is_reported_not_jumped_over() -> None:
    """H = x - p, undefined (NaN) for p > 1: the run stops before p = 1 with NEWTON_FAILED."""
    def h(u: np.ndarray) -> np.ndarray:
        return np.array([u[0] - u[1] if u[1] <= 1.0 else np.nan])

    c = trace(h, lambda u: np.array([[1.0, -1.0]]), np.array([0.0, 0.0]),
              options=ArclengthOptions(ds_min=1e-6))
    assert c.status == NEWTON_FAILED
    assert "did not converge" in c.message
    assert np.all(c.u[:, 1] <= 1.0)
    # it stops within a few ds_min of the edge (in arclength: p distance * sqrt 2)
    assert 1.0 - c.u[-1, 1] < 1e-5


def test_corner_gives_step_underflow_not_a_jump() -> None:
    """x = -p (p < 0), 0.3 p (p > 0): the tangent turns by 62 degrees at the corner (a step
    may turn by 30 at most); the corrector converges beyond it, but the step is refused:
    STEP_UNDERFLOW."""
    def h(u: np.ndarray) -> np.ndarray:
        return np.array([u[0] - (-u[1] if u[1] < 0 else 0.3 * u[1])])

    def j(u: np.ndarray) -> np.ndarray:
        return np.array([[1.0, 1.0 if u[1] < 0 else -0.3]])

    c = trace(h, j, np.array([1.0, -1.0]), bounds=[(1, -2.0, 2.0)],
              options=ArclengthOptions(ds_min=1e-6))
    assert c.status == STEP_UNDERFLOW
    assert "underflow" in c.message
    assert np.all(c.u[:, 1] < 1e-5) and c.u[-1, 1] > -1e-5


def test_parallel_corrector_is_a_newton_failure() -> None:
    """x = |p|: past the corner the corrector hyperplane is parallel to the curve, Newton
    cannot converge: NEWTON_FAILED, and no point beyond the corner."""
    def h(u: np.ndarray) -> np.ndarray:
        return np.array([u[0] - abs(u[1])])

    def j(u: np.ndarray) -> np.ndarray:
        return np.array([[1.0, -np.sign(u[1]) if u[1] != 0 else -1.0]])

    c = trace(h, j, np.array([1.0, -1.0]), bounds=[(1, -2.0, 2.0)],
              options=ArclengthOptions(ds_min=1e-6))
    assert c.status == NEWTON_FAILED
    assert np.all(c.u[:, 1] < 1e-5)


def test_theta_weight_gives_the_same_curve() -> None:
    """A weighted arclength norm changes the steps, not the curve (the circle again)."""
    c = trace(circle, circle_jac, np.array([1.0, 0.0]), bounds=[(1, -0.5, 0.5)],
              options=ArclengthOptions(theta=3.0))
    assert c.status == REACHED_BOUND
    assert c.u[-1, 1] == pytest.approx(0.5, abs=1e-12)
    assert np.max(np.abs(np.hypot(c.u[:, 0], c.u[:, 1]) - 1.0)) < 1e-10
    assert np.allclose(np.linalg.norm(c.tangent, axis=1), 1.0)


def test_nonfinite_test_values_are_ignored() -> None:
    c = trace(circle, circle_jac, np.array([1.0, 0.0]),
              tests=lambda u, j, t: np.array([np.nan, t[-1]]),
              options=ArclengthOptions(max_points=1000))
    assert {e.test for e in c.events} == {1}


def test_null_vector() -> None:
    a = np.array([[1.0, 2.0, 3.0], [0.0, 1.0, 1.0]])
    v = null_vector(a)
    assert np.linalg.norm(a @ v) < 1e-14 and np.linalg.norm(v) == pytest.approx(1.0)


def test_bad_input() -> None:
    with pytest.raises(ValueError, match="does not converge"):
        trace(lambda u: np.array([u[0] ** 2 + 1.0]), lambda u: np.array([[2 * u[0], 0.0]]),
              np.array([1.0, 0.0]))
    with pytest.raises(ValueError, match="finite"):
        trace(circle, circle_jac, np.array([np.nan, 0.0]))
    with pytest.raises(ValueError, match="vector"):
        trace(circle, circle_jac, np.array([1.0]))
    with pytest.raises(ValueError, match="direction"):
        trace(circle, circle_jac, np.array([1.0, 0.0]), direction=0)
    with pytest.raises(ValueError, match="residual must return"):
        trace(lambda u: np.zeros(2), circle_jac, np.array([1.0, 0.0]))
    with pytest.raises(ValueError, match="jacobian must return"):
        trace(circle, lambda u: np.zeros((2, 2)), np.array([1.0, 0.0]))
    with pytest.raises(ValueError, match="lo <= hi"):
        trace(circle, circle_jac, np.array([1.0, 0.0]), bounds=[(1, 1.0, 0.0)])
    with pytest.raises(ValueError, match="ds_min <= ds <= ds_max"):
        ArclengthOptions(ds=1.0, ds_max=0.1)
    with pytest.raises(ValueError, match="finite"):
        ArclengthOptions(ds=float("inf"))
    with pytest.raises(LimitError):
        ArclengthOptions(max_points=10**9)
    with pytest.raises(TypeError):
        trace(circle, circle_jac, np.array([1.0, 0.0]), options={"ds": 0.1})


def test_start_on_a_bound_moving_out_stops_at_once() -> None:
    """From (1, 0) with p in [-1, 0] and direction +1 the curve leaves the box at its first
    step: it stops on the start (which lies on the bound) instead of running on outside."""
    c = trace(circle, circle_jac, np.array([1.0, 0.0]), bounds=[(1, -1.0, 0.0)])
    assert c.status == REACHED_BOUND and len(c.u) == 1
    with pytest.raises(ValueError, match="outside its bounds"):
        trace(circle, circle_jac, np.array([1.0, 0.0]), bounds=[(1, 0.5, 1.0)])


def parabola_and_line(k: float):
    """H = (p - k x^2)(p - x): the parabola p = k x^2 and the line p = x cross at two simple
    branch points, (1/k, 1/k) (transversally) and the parabola's vertex (0, 0), where its
    curvature is 2k and its tangent is (1, 0)."""
    def h(u: np.ndarray) -> np.ndarray:
        x, p = u
        return np.array([(p - k * x * x) * (p - x)])

    def j(u: np.ndarray) -> np.ndarray:
        x, p = u
        a, b = p - k * x * x, p - x
        return np.array([[-2.0 * k * x * b - a, b + a]])

    return h, j


def bordered_det(u: np.ndarray, j: np.ndarray, t: np.ndarray) -> np.ndarray:
    return np.array([np.linalg.det(np.vstack([j, t]))])


@pytest.mark.parametrize("k", [10.0, 30.0])
def test_parabola_is_followed_through_both_branch_points(k: float) -> None:
    """The parabola p = k x^2 from x = 1 down through its crossings with the line p = x and
    back up to p = k at x = -1.  Before the curvature-aware step control, the distance check and
    the branch-point handling, the default run jumped onto the line at one of the two branch
    points (k = 10: at the vertex; k = 30: at (1/k, 1/k)) and ended at p = -1 on the line,
    with the branch points unlocated.  Now every point is on the parabola, the run ends at
    x = -1, and both branch points are located (Newton on the minimally augmented system) to
    the Newton tolerance, with the parabola's tangent (1, 2)/sqrt(5) resp. (1, 0)."""
    h, j = parabola_and_line(k)
    c = trace(h, j, np.array([1.0, k]), direction=-1, bounds=[(1, -1.0, k)],
              tests=bordered_det, branch_test=0)
    assert c.status == REACHED_BOUND
    # on the parabola: |H| <= 1e-10 and |p - x| >= ~1e-2 away from the crossings, so the
    # residual of the parabola factor is small; 1e-7 covers the points next to the crossings
    assert np.max(np.abs(c.u[:, 1] - k * c.u[:, 0] ** 2)) < 1e-7
    assert c.u[-1, 0] == pytest.approx(-1.0, abs=1e-9)
    assert [e.test for e in c.events] == [0, 0] and all(e.converged for e in c.events)
    first, vertex = c.events
    assert np.allclose(first.u, [1.0 / k, 1.0 / k], atol=1e-9)
    assert np.allclose(vertex.u, [0.0, 0.0], atol=1e-9)
    # tangents along the parabola (oriented along the run: x decreasing); central differences
    # of the Jacobian in the bifurcation equation leave ~1e-8
    assert np.allclose(first.tangent, -np.array([1.0, 2.0]) / np.sqrt(5.0), atol=1e-6)
    assert np.allclose(vertex.tangent, [-1.0, 0.0], atol=1e-6)


def test_step_checks_accept_arcs_and_refuse_jumps() -> None:
    """A step on a circle of radius R (turn theta = asin(ds/R)) is accepted up to 30 degrees;
    the same step with the corrected point moved sideways by ds (tan(theta/2) + 0.15) (a
    parallel branch: same tangent; 2 ds tan(theta/2) + 0.1 ds from the predictor is allowed,
    the arc itself is at ds tan(theta/2)), or turning by 35 degrees, is refused.  Closed
    forms: from (0, 0) along t = (1, 0), the circle point in the hyperplane x = ds is
    (ds, R - sqrt(R^2 - ds^2)), its tangent (cos, sin) of asin(ds/R)."""
    tk = np.array([1.0, 0.0])
    vk = np.zeros(2)
    ds = 0.1
    for deg in (1.0, 10.0, 29.0):
        th = np.radians(deg)
        radius = ds / np.sin(th)
        v_new = np.array([ds, radius - np.sqrt(radius ** 2 - ds ** 2)])
        t_new = np.array([np.cos(th), np.sin(th)])
        assert _step_consistent(vk, tk, v_new, t_new, ds, float(t_new @ tk))
        shifted = v_new + np.array([0.0, ds * (np.tan(th / 2) + 0.15)])
        assert not _step_consistent(vk, tk, shifted, t_new, ds, float(t_new @ tk))
    th = np.radians(35.0)
    radius = ds / np.sin(th)
    v_new = np.array([ds, radius - np.sqrt(radius ** 2 - ds ** 2)])
    t_new = np.array([np.cos(th), np.sin(th)])
    assert not _step_consistent(vk, tk, v_new, t_new, ds, float(t_new @ tk))
    with pytest.raises(ValueError, match="branch_test"):
        trace(circle, circle_jac, np.array([1.0, 0.0]), branch_test=-1)


def test_a_continuation_problem_is_traced_as_its_parts():
    """``trace(ContinuationProblem(...), u0)`` follows the same curve, with the same events, as
    ``trace(residual, jacobian, u0, tests=...)``: the unit circle x² + p² = 1 from (0.6, -0.8)
    with the test function x, whose zeros on the circle are p = ±1 exactly (located to the
    tracer's 1e-11 in arclength, checked to 1e-9)."""
    from dynsys.analysis.continuation.problem import ContinuationProblem

    def res(u):
        return np.array([u[0] ** 2 + u[1] ** 2 - 1.0])

    def jac(u):
        return np.array([[2.0 * u[0], 2.0 * u[1]]])

    def tests(u, j, t):
        return np.array([u[0]])

    opts = ArclengthOptions(ds=0.05, ds_max=0.1, max_points=200)
    u0 = np.array([0.6, -0.8])
    a = trace(res, jac, u0, tests=tests, options=opts)
    b = trace(ContinuationProblem(res, jac, tests=tests), u0, options=opts)
    np.testing.assert_array_equal(a.u, b.u)
    assert [e.test for e in a.events] == [e.test for e in b.events]
    zeros = sorted(abs(e.u[1]) for e in b.events)
    assert zeros and all(z == pytest.approx(1.0, abs=1e-9) for z in zeros)
    with pytest.raises(TypeError, match="belong to the problem"):
        trace(ContinuationProblem(res, jac), u0, tests=tests)
    with pytest.raises(TypeError, match="must be callable"):
        ContinuationProblem(res, "not a function")
