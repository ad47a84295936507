r"""Pseudo-arclength continuation of a curve :math:`H(u) = 0`, :math:`H: R^{m+1} \to R^m`.

This module is generic: it knows nothing of models.  The unknown ``u = (x, p)`` holds the
``m`` state unknowns followed by the continued parameter ``p`` (the last component).

Method (Keller's pseudo-arclength continuation [1]_, [2]_ ch. 10):

1. *Start*: ``u0`` is corrected by Newton's method on :math:`H(x, p_0) = 0` with the
   parameter fixed; failure raises :class:`ValueError` ("the start does not converge").
2. *Tangent*: the unit null vector :math:`t` of the :math:`m\times(m+1)` Jacobian
   :math:`H_u = [H_x \mid H_p]`, from the SVD at the first point and afterwards from the
   bordered solve :math:`\begin{pmatrix}H_u\\ t_{k-1}^{\mathsf T}\end{pmatrix} t
   = \begin{pmatrix}0\\1\end{pmatrix}`, normalised, which orients it by continuity
   (:math:`t_k\cdot t_{k-1} > 0`) so that a branch that folds back is followed through
   the fold.
3. *Predictor* :math:`u^{(0)} = u_k + \Delta s\, t_k + \Delta s^2 a`, the parabola tangent
   to :math:`t_k` at :math:`u_k` through :math:`u_{k-1}` (:func:`_predictor`; the tangent
   predictor at the first step: it saves a quarter of the corrector's iterations on the
   Lorenz cycle branch); *corrector*: Newton's method on the bordered system
   :math:`H(u) = 0`, :math:`t_k\cdot(u - u_k) = \Delta s` (the hyperplane through
   :math:`u_k + \Delta s\,t_k`, orthogonal to the tangent).
4. *Step control*: a step is accepted when Newton converged
   (:math:`\lVert H\rVert_\infty \le` ``newton_tol``) within ``newton_max_iter``
   iterations and the step looks like one arc of a smooth curve (:func:`_step_consistent`):
   the tangent turned by at most 30 degrees, the corrected point lies within
   :math:`2\Delta s` of the previous one and within
   :math:`\Delta s\,(2\tan(\theta/2) + 0.1)` of the predicted point (a circular arc of
   turn :math:`\theta` gives :math:`\Delta s\tan(\theta/2)`), and the secant agrees with
   one of the two tangents.  Otherwise the step is halved and retried (a rejected step is
   never accepted).  After a fast step (at most 3 Newton iterations) :math:`\Delta s`
   grows by 1.5, up to ``ds_max``; after a step that turned by more than 10 degrees it is
   scaled to aim at a 10-degree turn with the curvature extrapolated from the last two
   steps (:func:`_next_step`), so that the vertex of a parabola or a fold is resolved
   before the corrector can reach another branch.  Below ``ds_min`` the run stops with
   :data:`NEWTON_FAILED` (the corrector did not converge) or :data:`STEP_UNDERFLOW`
   (steps were rejected by these checks).
5. *Bounds* ``(component, lo, hi)``: when a step leaves the box, the last point is placed
   *on* the bound (Newton on :math:`H = 0` with :math:`u_c` held at the bound, started from linear
   interpolation) and the run stops with :data:`REACHED_BOUND`.
6. *Test functions* :math:`g(u, H_u, t)` are evaluated at every accepted point; a sign
   change of a component between two points is located by a safeguarded secant (Illinois)
   iteration on the arclength :math:`\sigma` along the step, each trial point corrected
   onto :math:`H = 0` in the hyperplane :math:`t_k\cdot(u - u_k) = \sigma`
   ([2]_ sec. 10.2; [3]_).  Non-finite test values are ignored for that interval.
   With ``branch_test`` (the index of a branch-point test such as
   :math:`\det\begin{pmatrix}H_u\\ t^{\mathsf T}\end{pmatrix}`), its sign changes are
   located by Newton's method on the minimally augmented system
   :math:`H + \beta\phi = 0`, :math:`H_u^{\mathsf T}\phi = 0`, :math:`\phi_0\cdot\phi = 1`
   (:func:`_locate_branch_point`), the event's tangent is the root of the algebraic
   bifurcation equation nearest the incoming tangent, and a step whose corrector went onto the
   *crossing* branch (decided by which branch the step's ends lie on; also looked for when the
   determinant drops fourfold in a step that turned by more than 5 degrees without changing
   sign) is redone from the branch point along the branch followed (counted in the message).
7. *Closed loops*: when the curve returns to its first point (after at least three
   points), the run stops with :data:`CLOSED_LOOP`.

The optional weight ``theta`` scales the parameter in the arclength norm,
:math:`\lVert u\rVert^2 = \lVert x\rVert^2 + \theta^2 p^2`; all outputs are in the
original coordinates with tangents of unit Euclidean norm.

References
----------
.. [1] H. B. Keller, "Numerical solution of bifurcation and nonlinear eigenvalue
   problems", in *Applications of Bifurcation Theory* (Academic Press, 1977), 359-384.
.. [2] Yu. A. Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed. (Springer,
   2004), ch. 10.
.. [3] E. L. Allgower and K. Georg, *Introduction to Numerical Continuation Methods*
   (SIAM, 2003), ch. 9 (detection and location of bifurcation points).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from dynsys.analysis.continuation.branch_points import (
    _locate_branch_point,
    _past_branch_point,
    _segment_distance,
)
from dynsys.analysis.continuation.curve import (
    _COS_MAX_TURN,
    CLOSED_LOOP,
    MAX_CONTINUATION_POINTS,
    MAX_POINTS,
    NEWTON_FAILED,
    REACHED_BOUND,
    STATUS_MESSAGES,
    STEP_UNDERFLOW,
    ArclengthOptions,
    Curve,
    Event,
    _CorrectorFn,
    _ResidualFn,
    _TestFn,
)
from dynsys.analysis.continuation.problem import (
    ContinuationProblem,
    ScaledProblem,
    _correct_start,
    _finite,
    null_vector,
)
from dynsys.core.progress import advance

__all__ = [
    "CLOSED_LOOP",
    "MAX_CONTINUATION_POINTS",
    "MAX_POINTS",
    "NEWTON_FAILED",
    "REACHED_BOUND",
    "STATUS_MESSAGES",
    "STEP_UNDERFLOW",
    "ArclengthOptions",
    "Curve",
    "Event",
    "null_vector",
    "trace",
]


def _locate(prob: ScaledProblem, k: int, vk: np.ndarray, tk: np.ndarray, sigma1: float,
            g0: float, g1: float, which: int, tol: float) -> tuple[np.ndarray, np.ndarray, bool]:
    """Zero of test ``which`` on the step from ``vk`` (sigma=0) to sigma1 (Illinois)."""
    a, b = 0.0, sigma1
    ga, gb = g0, g1
    base = tk @ vk
    best: tuple[np.ndarray, np.ndarray] | None = None
    side = 0
    converged = False
    for it in range(100):
        if abs(b - a) <= tol:
            converged = True
            break
        s = b - gb * (b - a) / (gb - ga) if gb != ga else 0.5 * (a + b)
        if it % 3 == 2 or not (min(a, b) < s < max(a, b)):
            s = 0.5 * (a + b)  # safeguard: a bisection every third iteration
        v, _ = prob.correct(vk + s * tk, tk, base + s)
        if v is None:
            break
        jv = prob.jacobian(v)
        t = prob.tangent(jv, tk)
        if t is None:
            break
        g = prob.tests(v, jv, t, which)[which]
        best = (v, t)
        if not math.isfinite(g):
            break
        if g == 0.0:
            converged = True
            break
        if (g > 0) == (gb > 0):
            b, gb = s, g
            if side == -1:
                ga *= 0.5
            side = -1
        else:
            a, ga = s, g
            if side == 1:
                gb *= 0.5
            side = 1
    if best is None:
        s = 0.5 * (a + b)
        v, _ = prob.correct(vk + s * tk, tk, base + s)
        if v is None:
            return vk, tk, False
        t = prob.tangent(prob.jacobian(v), tk)
        best = (v, tk if t is None else t)
        converged = False
    return best[0], best[1], converged


#: Turn of the tangent per step aimed at: after a step that turned by theta more than this, the
#: next step is scaled by ``_TARGET_TURN / theta`` (not below one half).
_TARGET_TURN = math.radians(10.0)
_COS_TARGET_TURN = math.cos(_TARGET_TURN)


#: Allowance (relative to ``ds``, resp. in radians) of the distance and secant checks beyond the
#: values of a circular arc with the same turn.
_DIST_SLACK = 0.1
_SECANT_SLACK = 0.1


#: Below this step the distance and secant checks are skipped: the corrected points are then
#: known only to about ``newton_tol / ds`` in direction.
_CHECK_MIN_DS = 1e-6


#: A drop of the branch-point test by this factor in one step that turned by more than
#: 5 degrees triggers the branch-point locator even without a sign change.
_BP_DROP = 0.25
_COS_BP_TURN = math.cos(math.radians(5.0))


def _step_consistent(vk: np.ndarray, tk: np.ndarray, v_new: np.ndarray, t_new: np.ndarray,
                     ds: float, cos_turn: float) -> bool:
    r"""Whether a converged step looks like one arc of a smooth curve.

    With the turn :math:`\theta = \angle(t_k, t_{k+1})`, the chord :math:`c = u_{k+1} - u_k`
    and the predicted point :math:`u^{(0)} = u_k + \Delta s\,t_k` (the corrector keeps
    :math:`t_k\cdot c = \Delta s`, so :math:`\lVert u_{k+1} - u^{(0)}\rVert^2 =
    \lVert c\rVert^2 - \Delta s^2`), a step is accepted when

    * :math:`\theta \le 30^\circ` (:data:`_COS_MAX_TURN`);
    * :math:`\lVert c\rVert \le 2\Delta s`;
    * :math:`\lVert u_{k+1} - u^{(0)}\rVert \le \Delta s\,(2\tan(\theta/2) + 0.1)`:
      on a circular arc of turn :math:`\theta` the corrector moves the predicted point by
      :math:`\Delta s\tan(\theta/2)`; a corrector that converged much farther went to
      another branch;
    * the secant :math:`c/\lVert c\rVert` is within :math:`\theta + 0.1` of at least one of
      the two tangents (on an arc it lies between them).

    The last two checks are skipped for :math:`\Delta s <` :data:`_CHECK_MIN_DS`.
    """
    if cos_turn < _COS_MAX_TURN:
        return False
    dv = v_new - vk
    l2 = float(dv @ dv)
    if l2 > 4.0 * ds * ds:
        return False
    if ds < _CHECK_MIN_DS or l2 <= 0.0:
        return True
    length = math.sqrt(l2)
    theta = math.acos(min(cos_turn, 1.0))
    dist = math.sqrt(max(l2 - ds * ds, 0.0))
    if dist > ds * (2.0 * math.tan(0.5 * theta) + _DIST_SLACK):
        return False
    if math.acos(min(ds / length, 1.0)) <= theta + _SECANT_SLACK:
        return True  # the secant agrees with t_k (the new tangent need not be looked at)
    cos_b2 = max(min(float(t_new @ dv) / length, 1.0), -1.0)
    return math.acos(cos_b2) <= theta + _SECANT_SLACK


def _next_step(ds: float, its: int, cos_turn: float, ds_min: float, ds_max: float,
               kappa_prev: float) -> tuple[float, float]:
    r"""Step after an accepted one, and the curvature estimate :math:`\kappa = \theta/\Delta s`.

    :math:`\times 1.5` after a fast corrector (at most 3 Newton iterations); after a step
    that turned by :math:`\theta > \theta^* = 10^\circ`, at most
    :math:`\theta^*/\hat\kappa` with the curvature extrapolated from the last two steps,
    :math:`\hat\kappa = \kappa\min(\kappa/\kappa_{\rm prev}, 4)` when it grows
    (a fold or the vertex of a parabola ahead), not below :math:`\Delta s/4`; within
    ``[ds_min, ds_max]``."""
    f = 1.5 if its <= 3 else 1.0
    theta = math.acos(max(min(cos_turn, 1.0), -1.0))
    kappa = theta / ds
    if cos_turn < _COS_TARGET_TURN:
        k_hat = kappa * min(kappa / kappa_prev, 4.0) if 0.0 < kappa_prev < kappa else kappa
        f = min(f, max(0.25, _TARGET_TURN / (k_hat * ds)))
    return min(max(ds * f, ds_min), ds_max), kappa


def _on_bound(prob: ScaledProblem, v0: np.ndarray, v1: np.ndarray, t0: np.ndarray, comp: int,
              value: float) -> tuple[np.ndarray, np.ndarray] | None:
    """The curve point with ``v[comp] = value`` between v0 and v1."""
    d = v1[comp] - v0[comp]
    lam = (value - v0[comp]) / d if d != 0 else 0.5
    guess = v0 + min(max(lam, 0.0), 1.0) * (v1 - v0)
    guess[comp] = value
    row = np.zeros(prob.m + 1)
    row[comp] = 1.0
    v, _ = prob.correct(guess, row, value)
    if v is None:
        return None
    v[comp] = value  # exact (the constraint is linear: Newton leaves at most an ulp)
    t = prob.tangent(prob.jacobian(v), t0)
    return (v, t0 if t is None else t)


def _checked_inputs(u0: np.ndarray, direction: int, branch_test: int | None,
                    bounds: Sequence[tuple[int, float, float]]
                    ) -> tuple[np.ndarray, list[tuple[int, float, float]]]:
    """``u0`` as a finite float vector and ``bounds`` with their components made
    non-negative, after the checks of :func:`trace` (``ValueError`` naming the input)."""
    u0 = np.array(u0, dtype=float)
    if u0.ndim != 1 or u0.size < 2:
        raise ValueError(f"u0 must be a vector (unknowns..., parameter), got shape {u0.shape}")
    if not np.all(np.isfinite(u0)):
        raise ValueError("u0 must be finite")
    if direction not in (1, -1):
        raise ValueError(f"direction must be +1 or -1, got {direction!r}")
    if branch_test is not None and (isinstance(branch_test, bool) or
                                    not isinstance(branch_test, int | np.integer)
                                    or branch_test < 0):
        raise ValueError(f"branch_test must be None or a test index >= 0, got {branch_test!r}")
    n = u0.size
    checked_bounds: list[tuple[int, float, float]] = []
    for b in bounds:
        comp, lo, hi = b
        comp = int(comp)
        if not -n <= comp < n:
            raise ValueError(f"bound component {comp} out of range for {n} unknowns")
        lo, hi = float(lo), float(hi)
        if math.isnan(lo) or math.isnan(hi) or lo > hi:
            raise ValueError(f"bound ({comp}, {lo}, {hi}) needs lo <= hi")
        if not lo <= u0[comp] <= hi:
            raise ValueError(f"u0[{comp}] = {u0[comp]!r} lies outside its bounds [{lo}, {hi}]")
        checked_bounds.append((comp % n, lo, hi))
    return u0, checked_bounds


def _start(prob: ScaledProblem, u0: np.ndarray, tangent: np.ndarray | None,
           direction: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The corrected start ``v`` (scaled coordinates), ``H_u`` there and the unit tangent:
    ``tangent`` projected onto the null space of ``H_u``, or the null vector oriented by
    ``direction``."""
    n = u0.size
    m = n - 1
    h0 = prob.residual(prob.to_v(u0))
    if h0.shape != (m,):
        raise ValueError(f"residual must return {m} values for {n} unknowns, got {h0.shape}")
    j0 = prob.jacobian(prob.to_v(u0))
    if j0.shape != (m, n):
        raise ValueError(f"jacobian must return an ({m}, {n}) matrix, got {j0.shape}")
    v = _correct_start(prob, u0)
    jv = prob.jacobian(v)
    if tangent is not None:
        t = prob.to_v(np.array(tangent, dtype=float).reshape(-1))
        if t.shape != (n,) or not np.all(np.isfinite(t)) or not np.any(t):
            raise ValueError(f"tangent must be a finite non-zero vector of length {n}")
        t = t / np.linalg.norm(t)
        # project onto the null space of H_u (keeps the given orientation)
        t2 = prob.tangent(jv, t)
        t = t if t2 is None else t2
    else:
        if not _finite(jv):
            raise ValueError("the Jacobian at the start is not finite")
        t = null_vector(jv)
        ref = t[-1] if abs(t[-1]) > 1e-12 else t[int(np.argmax(np.abs(t)))]
        if ref * direction < 0:
            t = -t
    return v, jv, t


def _predictor(vk: np.ndarray, tk: np.ndarray, ds: float, v_prev: np.ndarray | None
               ) -> np.ndarray:
    r"""The start of the corrector: :math:`v_k + \Delta s\,t_k + \Delta s^2 a` on the parabola
    :math:`v(\sigma) = v_k + \sigma t_k + \sigma^2 a` tangent to :math:`t_k` at :math:`v_k`
    through the previous point :math:`v_{k-1}` (at :math:`\sigma = -h`,
    :math:`h = t_k\cdot(v_k - v_{k-1})`), so that the curvature of the last step is
    extrapolated; the tangent predictor :math:`v_k + \Delta s\,t_k` at the first step."""
    pred = vk + ds * tk
    if v_prev is not None:
        h = float(tk @ (vk - v_prev))
        if h > 0.0:
            pred += (ds * ds / (h * h)) * (v_prev - vk + h * tk)
    return pred


def _corrector_step(prob: ScaledProblem, fast: _CorrectorFn | None, vk: np.ndarray,
                    tk: np.ndarray, ds: float, v_prev: np.ndarray | None = None
                    ) -> tuple[bool, Any, int, Any, Any, float, str]:
    """One pseudo-arclength step of length ``ds`` from ``(vk, tk)``: predictor
    (:func:`_predictor`, with the previous point ``v_prev``), Newton corrector (the compiled
    ``fast`` one when given, which may start from that prediction or its own), tangent and the
    consistency checks.

    Returns ``(ok, v, iterations, H_u(v), t, cos(turn), cause)``; ``cause`` says why a step
    was not ``ok`` (``"newton"`` when the corrector failed).
    """
    jn, cause = None, ""
    base = tk @ vk
    if fast is not None:
        v_new, its, jn_fast, t_new = fast(vk, tk, ds, prob.tol, prob.max_iter,
                                          _predictor(vk, tk, ds, v_prev))
        ok = v_new is not None
        if ok:
            jn = jn_fast
            if t_new is None:
                t_new = prob.tangent(jn, tk) if _finite(jn) else None
    else:
        v_new, its = prob.correct(_predictor(vk, tk, ds, v_prev), tk, base + ds)
        t_new = None
        ok = v_new is not None
        if ok:
            jn = prob.jacobian(v_new)
            t_new = prob.tangent(jn, tk) if _finite(jn) else None
    cos_turn = 1.0
    if ok:
        if t_new is None:
            ok, cause = False, "singular or non-finite Jacobian"
        else:
            cos_turn = float(t_new @ tk)
            if not _step_consistent(vk, tk, v_new, t_new, ds, cos_turn):
                ok, cause = False, ("rejected step (tangent turned, jump too long or "
                                    "corrector far from the predictor)")
    else:
        cause = "newton"
    return ok, v_new, its, jn, t_new, cos_turn, cause


def _bound_hit(vbounds: list[tuple[int, float, float]], vk: np.ndarray, v_new: np.ndarray
               ) -> tuple[float, int, float] | None:
    """The first bound the step from ``vk`` to ``v_new`` reaches: ``(fraction of the step,
    component, bound value)``, or ``None`` when it stays inside the box."""
    hit = None
    for c, lo, hi in vbounds:
        if v_new[c] < lo or (v_new[c] == lo and vk[c] != lo):
            bval = lo
        elif v_new[c] > hi or (v_new[c] == hi and vk[c] != hi):
            bval = hi
        else:
            continue
        d = v_new[c] - vk[c]
        lam = (bval - vk[c]) / d if d != 0 else 1.0
        if hit is None or lam < hit[0]:
            hit = (lam, c, bval)
    return hit


def _step_events(prob: ScaledProblem, k: int, vk: np.ndarray, tk: np.ndarray,
                 v_new: np.ndarray, t_new: np.ndarray, g_last: np.ndarray, g_new: np.ndarray,
                 branch_test: int | None, bp_found: Any, locate: bool, locate_tol: float
                 ) -> list[Event]:
    """The events of the step ``k`` from ``vk`` to ``v_new``: every test whose sign changed,
    located on the step by :func:`_locate` (a branch-point test by
    :func:`~dynsys.analysis.continuation.branch_points._locate_branch_point`, or the point
    ``bp_found`` already located), or the step's end when ``locate`` is false."""
    found: list[Event] = []
    sigma1 = float(tk @ (v_new - vk))
    for i in range(g_new.size):
        g0, g1 = g_last[i], g_new[i]
        if i == branch_test and bp_found is not None:
            found.append(Event(i, k, prob.to_u(bp_found[0]).copy(),
                               prob.tangent_u(bp_found[1]).copy(), True))
        elif math.isfinite(g0) and math.isfinite(g1) and g0 * g1 < 0:
            if locate:
                located = None
                if i == branch_test:  # the step was shortened by a bound
                    bp = _locate_branch_point(prob, vk, tk, v_new, g0, g1)
                    located = None if bp is None else (bp[0], bp[1], True)
                if located is None:
                    located = _locate(prob, k, vk, tk, sigma1, g0, g1, i, locate_tol)
                ue, te, conv = located
            else:
                ue, te, conv = v_new, t_new, False
            found.append(Event(i, k, prob.to_u(ue).copy(), prob.tangent_u(te).copy(),
                               bool(conv)))
    return found


def trace(residual: _ResidualFn | ContinuationProblem, *args: Any,
          direction: int = +1, tangent: np.ndarray | None = None,
          bounds: Sequence[tuple[int, float, float]] = (), tests: _TestFn | None = None,
          locate: bool = True, options: ArclengthOptions | None = None,
          corrector: _CorrectorFn | None = None, branch_test: int | None = None,
          counts: Callable[[], tuple[int, ...]] | None = None) -> Curve:
    r"""Follow the curve :math:`H(u) = 0` from ``u0`` by pseudo-arclength continuation.

    Called as ``trace(problem, u0, ...)`` with a :class:`ContinuationProblem`, or as
    ``trace(residual, jacobian, u0, ...)`` with its parts (``tests``, ``branch_test``,
    ``counts`` and ``corrector`` then given as keywords).

    Parameters
    ----------
    residual
        :math:`H(u)`, ``(m+1,) -> (m,)``; or the whole :class:`ContinuationProblem`.
    jacobian
        :math:`H_u = [H_x \mid H_p]`, ``(m+1,) -> (m, m+1)``.
    u0
        Start ``(x0..., p0)``; corrected with the parameter (last component) fixed.
    direction
        ``+1`` or ``-1``: sign of the last (parameter) component of the first tangent.
    tangent
        Initial tangent (e.g. for branch switching); overrides ``direction``.
    bounds
        ``(component, lo, hi)`` triples: the run stops when a component leaves
        ``[lo, hi]``, with the last point placed on the bound.
    tests
        ``tests(u, H_u, t) -> (n_tests,)``: test functions evaluated at every point;
        their sign changes are events.  If it takes a keyword ``which``, the iterations that
        locate a zero of component ``which`` call it with ``which=`` (the other components
        may then be left NaN: an expensive test, such as eigenvalues, need not be computed).
        ``H_u`` is a NumPy array, or a :mod:`scipy.sparse` matrix when ``jacobian`` returns
        one: every solve is then a sparse LU (:mod:`dynsys.core.sparse_linear`).
    locate
        Locate the zeros of the tests accurately (otherwise an event is the point
        ``index + 1``, flagged ``converged=False``).
    options
        :class:`ArclengthOptions` (defaults if ``None``).
    corrector
        Optional fast path for the main step (e.g. compiled):
        ``corrector(u_k, t_k, ds, newton_tol, newton_max_iter, u_pred) -> (u, iterations,
        H_u(u), t)`` doing the same Newton corrector, from the tracer's prediction ``u_pred``
        (:func:`_predictor`) or its own, and the bordered tangent solve; ``u = None`` when
        Newton failed, ``t = None`` when the tangent solve was singular.
        Used only with ``theta == 1``; event location and bound placement stay in Python.
    branch_test
        Index of the test that is the branch-point determinant
        :math:`\det\begin{pmatrix}H_u\\ t^{\mathsf T}\end{pmatrix}` (or one with the
        same zeros), if any: its sign changes are located by Newton's method on the
        minimally augmented system of :func:`_locate_branch_point` (a regular system at a
        simple branch point, where the secant on the determinant is ill-conditioned), and
        the event's tangent is the root of the algebraic bifurcation equation nearest the
        step's chord.  Falls back to the secant when that Newton fails.

    counts
        ``counts() -> (c_1, ...)``: numbers that ``tests`` has just computed at the point it
        was called on, each changed by one at a single event (e.g. the unstable eigenvalues,
        a complex pair counted once).  A step across which one of them changes by more than
        one is halved (down to ``ds_min``), so that two crossings close together (the Turing
        modes of a discretised PDE) are not taken in one step, where a test function's two
        sign changes would cancel.

    Returns
    -------
    Curve
        The points, tangents, test values, located events and a status
        (:data:`REACHED_BOUND`, :data:`MAX_POINTS`, :data:`CLOSED_LOOP`,
        :data:`NEWTON_FAILED`, :data:`STEP_UNDERFLOW`).

    Raises
    ------
    ValueError
        Non-finite or ill-shaped ``u0``/``tangent``/``bounds``, a Jacobian of the wrong
        shape, or a start that does not converge.
    """
    if isinstance(residual, ContinuationProblem):
        if len(args) != 1:
            raise TypeError("trace(problem, u0, ...) takes the start u0 after the problem")
        given = [k for k, v in (("tests", tests), ("corrector", corrector),
                                ("branch_test", branch_test), ("counts", counts)) if v is not None]
        if given:
            raise TypeError(f"trace(problem, ...): {', '.join(given)} belong to the problem")
        prob_in = residual
        residual, jacobian, tests = prob_in.residual, prob_in.jacobian, prob_in.tests
        corrector, branch_test, counts = (prob_in.corrector, prob_in.branch_test,
                                          prob_in.counts)
        solver = prob_in.solve_bordered
        (u0,) = args
    elif len(args) == 2:
        jacobian, u0 = args
        solver = None
    else:
        raise TypeError("trace takes (problem, u0) or (residual, jacobian, u0)")
    opt = options if options is not None else ArclengthOptions()
    if not isinstance(opt, ArclengthOptions):
        raise TypeError(f"options must be ArclengthOptions, got {type(opt).__name__}")
    u0, checked_bounds = _checked_inputs(u0, direction, branch_test, bounds)
    n = u0.size
    m = n - 1

    prob = ScaledProblem(residual, jacobian, tests, m, float(opt.theta),
                         float(opt.newton_tol), int(opt.newton_max_iter), solver)
    v, jv, t = _start(prob, u0, tangent, direction)
    # scaled bounds
    vbounds = [(c, lo * (prob.theta if c == m else 1.0), hi * (prob.theta if c == m else 1.0))
               for c, lo, hi in checked_bounds]

    fast = corrector if prob.theta == 1.0 else None
    vs = [v]
    ts = [t]
    g = prob.tests(v, jv, t)
    gs = [g]
    c_last = counts() if counts is not None and tests is not None else None
    events: list[Event] = []
    ds = float(opt.ds)
    status, message = MAX_POINTS, STATUS_MESSAGES[MAX_POINTS]
    v_first = v.copy()
    cause = ""
    switched_back = 0
    switched_to: list[list[float]] = []
    kappa = 0.0
    ds_min, ds_max = float(opt.ds_min), float(opt.ds_max)
    check_bp = branch_test is not None and locate and branch_test < len(gs[0])
    while len(vs) < opt.max_points:
        vk, tk = vs[-1], ts[-1]
        v_prev = vs[-2] if len(vs) > 1 else None
        ok, v_new, its, jn, t_new, cos_turn, cause = _corrector_step(prob, fast, vk, tk, ds,
                                                                      v_prev)
        if not ok:
            ds *= 0.5
            if ds < opt.ds_min:
                if cause == "newton":
                    status = NEWTON_FAILED
                    message = (f"{STATUS_MESSAGES[NEWTON_FAILED]} (ds < ds_min = {opt.ds_min:g}) "
                               f"after {len(vs)} points, at u = {prob.to_u(vk).tolist()}")
                else:
                    status = STEP_UNDERFLOW
                    message = (f"{STATUS_MESSAGES[STEP_UNDERFLOW]} (ds < ds_min = "
                               f"{opt.ds_min:g}, {cause}) after {len(vs)} points, at "
                               f"u = {prob.to_u(vk).tolist()}")
                break
            continue
        assert v_new is not None and t_new is not None
        g_new = prob.tests(v_new, jn, t_new)
        c_new = counts() if c_last is not None else None
        if c_last is not None:
            if ds > 2.0 * ds_min and any(abs(a - b) > 1 for a, b in zip(c_new, c_last)):
                ds *= 0.5  # two crossings in one step: keep each in a step of its own
                continue
        bp_found = None
        if check_bp:
            g0, g1 = gs[-1][branch_test], g_new[branch_test]
            crossed = g0 * g1 < 0
            # no sign change, but the step turned and the determinant dropped sharply: the
            # corrector may have gone through a branch point onto the crossing branch (on
            # which the determinant keeps its sign)
            near = not crossed and cos_turn < _COS_BP_TURN and \
                abs(g1) < _BP_DROP * abs(g0)
            if math.isfinite(g0) and math.isfinite(g1) and (crossed or near):
                bp_found = _locate_branch_point(prob, vk, tk, v_new, g0 if crossed else 1.0,
                                                g1 if crossed else -1e-300)
                switched = bp_found is not None and bp_found[2] is not None and (
                    bp_found[3] if bp_found[3] is not None else
                    abs(t_new @ bp_found[2]) > abs(t_new @ bp_found[1]))
                if switched:
                    assert bp_found is not None
                    # the corrector went onto the crossing branch past the branch point:
                    # restart from the branch point along the branch followed
                    back = _past_branch_point(prob, bp_found[0], bp_found[1],
                                              float(np.linalg.norm(v_new - bp_found[0])))
                    if back is not None:
                        v_new, t_new, jn = back
                        g_new = prob.tests(v_new, jn, t_new)
                        c_new = counts() if c_last is not None else None
                        switched_back += 1
                    else:
                        switched_to.append(prob.to_u(bp_found[0]).tolist())
                if near and not switched:
                    bp_found = None  # a branch point ahead, not crossed
        # bounds: leave the box -> place the last point on the bound
        hit = _bound_hit(vbounds, vk, v_new)
        placed_ok = True
        if hit is not None:
            if hit[0] <= 0.0:  # the previous point is on the bound and the curve leaves the box
                status = REACHED_BOUND
                names = "parameter" if hit[1] == m else f"component {hit[1]}"
                message = (f"{STATUS_MESSAGES[REACHED_BOUND]}: {names} = "
                           f"{prob.to_u(vk)[hit[1]]:.12g} after {len(vs)} points")
                break
            placed = _on_bound(prob, vk, v_new, tk, hit[1], hit[2])
            if placed is not None:
                v_new, t_new = placed
                jn = prob.jacobian(v_new)
                g_new = prob.tests(v_new, jn, t_new)
                c_new = counts() if c_last is not None else None
            else:
                placed_ok = False
        k = len(vs) - 1
        events += _step_events(prob, k, vk, tk, v_new, t_new, gs[-1], g_new, branch_test,
                               bp_found, locate, float(opt.locate_tol))
        vs.append(v_new)
        ts.append(t_new)
        gs.append(g_new)
        c_last = c_new
        advance()  # one point more (dynsys.core.progress)
        if hit is not None:
            status = REACHED_BOUND
            names = "parameter" if hit[1] == m else f"component {hit[1]}"
            message = (f"{STATUS_MESSAGES[REACHED_BOUND]}: {names} = "
                       f"{prob.to_u(v_new)[hit[1]]:.12g} after {len(vs)} points")
            if not placed_ok:
                message += " (the last point lies past the bound: placing it failed)"
            break
        if len(vs) > 3 and t_new @ ts[0] > 0.5 and \
                _segment_distance(v_first, vk, v_new) < 0.25 * max(ds, 1e-300):
            status = CLOSED_LOOP
            message = f"{STATUS_MESSAGES[CLOSED_LOOP]} after {len(vs)} points"
            break
        if cos_turn >= _COS_TARGET_TURN:  # the common case (:func:`_next_step`), inline
            kappa = math.acos(min(cos_turn, 1.0)) / ds
            if its <= 3:
                ds = min(ds * 1.5, ds_max)
        else:
            ds, kappa = _next_step(ds, its, cos_turn, ds_min, ds_max, kappa)
    if status == MAX_POINTS:
        message = f"{STATUS_MESSAGES[MAX_POINTS]} ({opt.max_points})"
    if switched_back:
        message += (f"; {switched_back} step(s) whose corrector went onto the crossing branch at "
                    "a branch point were redone along the branch followed")
    if switched_to:
        message += ("; the run went onto the crossing branch at the branch point(s) "
                    f"u = {switched_to} (redoing the step along the branch failed)")
    u_arr = prob.to_u(np.array(vs))
    t_arr = np.array([prob.tangent_u(t) for t in ts])
    n_tests = gs[0].size
    g_arr = np.array(gs).reshape(len(gs), n_tests)
    events.sort(key=lambda e: (e.index, float(np.linalg.norm(e.u - u_arr[e.index]))))
    return Curve(u_arr, t_arr, g_arr, tuple(events), int(status), message)


