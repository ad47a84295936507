r"""Branch points on a traced curve: location by a regular augmented system, and the other branch.

A simple branch point of :math:`H(u) = 0` is where :math:`H_u` loses rank; the determinant
test changes sign there but a secant on it is ill-conditioned.  :func:`_locate_branch_point`
solves the minimally augmented system of Allgower and Georg [1]_ (regular at a simple branch
point) by Newton's method; :func:`_branch_tangent` takes the root of the algebraic bifurcation
equation (Keller [2]_) nearest the step's chord as the continuing tangent, and
:func:`_past_branch_point` steps over the point along it.

References
----------
.. [1] E. L. Allgower and K. Georg, *Introduction to Numerical Continuation Methods*
   (SIAM, 2003), ch. 8-9.
.. [2] H. B. Keller, "Numerical solution of bifurcation and nonlinear eigenvalue
   problems", in *Applications of Bifurcation Theory* (Academic Press, 1977), 359-384.
"""

from __future__ import annotations

import math

import numpy as np

from dynsys.analysis.continuation.curve import (
    _COS_MAX_TURN,
)
from dynsys.analysis.continuation.problem import (
    ScaledProblem,
    _finite,
    _solve,
)

__all__: list[str] = []


def _branch_tangent(prob: ScaledProblem, v: np.ndarray, phi: np.ndarray, chord: np.ndarray,
                    h: float) -> tuple[np.ndarray, np.ndarray | None]:
    r"""Tangent at a simple branch point ``v`` of the branch along ``chord``.

    The null space of :math:`H_u` is spanned by :math:`e_1, e_2`; the branch directions
    :math:`w = a e_1 + b e_2` solve the algebraic bifurcation equation
    :math:`\phi^{\mathsf T} H_{uu}[w, w] = 0` ([2]_ sec. 10.3, [3]_ sec. 8.3) with the left null
    vector :math:`\phi`; :math:`H_{uu}[a, b]` by central differences of :math:`H_u`.  The root
    nearest the chord is returned (oriented along it); the chord projected onto the null space
    when the equation has no real root pair.
    """
    _, _, vt = np.linalg.svd(prob.jacobian(v))
    e1, e2 = vt[-2], vt[-1]

    def bq(a: np.ndarray, b: np.ndarray) -> float:
        return float(phi @ ((prob.jacobian(v + h * b) - prob.jacobian(v - h * b)) @ a)) / (2 * h)

    q11, q22 = bq(e1, e1), bq(e2, e2)
    q12 = 0.5 * (bq(e1, e2) + bq(e2, e1))
    disc = q12 * q12 - q11 * q22
    cands: list[np.ndarray] = []
    if disc > 0.0 and math.isfinite(disc):
        r = math.sqrt(disc)
        if abs(q22) >= abs(q11) and q22 != 0.0:
            cands = [e1 + ((-q12 + sg * r) / q22) * e2 for sg in (1.0, -1.0)]
        elif q11 != 0.0:
            cands = [((-q12 + sg * r) / q11) * e1 + e2 for sg in (1.0, -1.0)]
    if not cands:
        cands = [(e1 @ chord) * e1 + (e2 @ chord) * e2]
    cands = [w / np.linalg.norm(w) for w in cands if np.linalg.norm(w) > 0]
    if not cands:
        return chord / np.linalg.norm(chord), None
    cands.sort(key=lambda w: -abs(float(w @ chord)))
    w = cands[0] if cands[0] @ chord >= 0 else -cands[0]
    return w, (cands[1] if len(cands) > 1 else None)


def _locate_branch_point(prob: ScaledProblem, vk: np.ndarray, tk: np.ndarray, v1: np.ndarray,
                         g0: float, g1: float
                         ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, bool | None] | None:
    r"""A simple branch point on the step from ``vk`` to ``v1`` by Newton's method.

    Unknowns :math:`(u, \beta, \phi) \in R^{m+1}\times R\times R^m`, equations

    .. math::

        H(u) + \beta\phi = 0, \qquad H_u(u)^{\mathsf T}\phi = 0, \qquad
        \phi_0^{\mathsf T}\phi = 1,

    :math:`2m+2` equations, regular at a simple branch point, where :math:`\beta = 0`
    ([3]_ sec. 8.3; the branch-point locator of MatCont, Dhooge et al. 2003).  The second
    derivatives :math:`\partial_u(H_u^{\mathsf T}\phi)` are central differences of
    :math:`H_u`.  Start: the linear interpolation of the determinant's zero on the chord,
    :math:`\phi_0` its left singular vector of the smallest singular value.  Returns
    ``None`` (the caller falls back to the secant) unless Newton converged to a point on
    :math:`H = 0` (``newton_tol``) within one chord length of the step; otherwise
    ``(point, tangent of the branch followed, tangent of the crossing branch or None,
    whether v1 lies on the crossing branch or None if undecided)``: the branch followed is
    the one ``vk`` lies on (:func:`_on_which`), else the root of :func:`_branch_tangent`
    nearest the incoming tangent ``tk``.
    """
    m = prob.m
    chord = v1 - vk
    clen = float(np.linalg.norm(chord))
    if not clen > 0.0:
        return None
    lam = min(max(g0 / (g0 - g1), 0.0), 1.0)
    v = vk + lam * chord
    j = prob.jacobian(v)
    if not np.all(np.isfinite(j)):
        return None
    u_svd, _, _ = np.linalg.svd(j)
    phi0 = u_svd[:, -1].copy()
    phi = phi0.copy()
    hres = prob.residual(v)
    beta = -float(phi @ hres)
    scale = 1.0 + float(np.max(np.abs(v)))
    h = 6e-6 * scale
    n2 = 2 * m + 2
    a = np.zeros((n2, n2))
    g = np.empty(n2)
    eye = np.eye(m)
    converged = False
    for _ in range(max(prob.max_iter, 20)):
        hres = prob.residual(v)
        j = prob.jacobian(v)
        g[:m] = hres + beta * phi
        g[m:2 * m + 1] = j.T @ phi
        g[-1] = phi0 @ phi - 1.0
        if not np.all(np.isfinite(g)):
            return None
        a[:m, :m + 1] = j
        a[:m, m + 1] = phi
        a[:m, m + 2:] = beta * eye
        for c in range(m + 1):
            e = np.zeros(m + 1)
            e[c] = h
            a[m:2 * m + 1, c] = (prob.jacobian(v + e).T @ phi
                                 - prob.jacobian(v - e).T @ phi) / (2 * h)
        a[m:2 * m + 1, m + 1] = 0.0
        a[m:2 * m + 1, m + 2:] = j.T
        a[-1, :m + 2] = 0.0
        a[-1, m + 2:] = phi0
        d = _solve(a, g)
        if d is None:
            return None
        v = v - d[:m + 1]
        beta -= float(d[m + 1])
        phi = phi - d[m + 2:]
        if np.max(np.abs(d)) <= 1e-12 * (scale + float(np.max(np.abs(phi)))):
            converged = True
            break
    if not converged:
        return None
    hres = prob.residual(v)
    if not (np.all(np.isfinite(hres)) and np.max(np.abs(hres)) <= prob.tol):
        return None
    if _segment_distance(v, vk, v1) > clen:
        return None
    t, other = _branch_tangent(prob, v, phi / np.linalg.norm(phi), tk, h)
    switched = None
    if other is not None:
        # which branch the two ends of the step lie on (the incoming tangent can point nearer
        # the crossing branch when the approach to the branch point is under-resolved)
        tol = 1e-6 * scale
        start_on = _on_which(prob, v, t, other, vk, tol)
        if start_on == 1:
            t, other = other, t
        if float(t @ (v - vk)) < 0.0 or (float(np.linalg.norm(v - vk)) <= tol and t @ tk < 0):
            t = -t
        end_on = _on_which(prob, v, t, other, v1, tol)
        switched = None if end_on is None else end_on == 1
    return v, t, other, switched


def _on_which(prob: ScaledProblem, vb: np.ndarray, w0: np.ndarray, w1: np.ndarray,
              point: np.ndarray, tol: float) -> int | None:
    r"""Whether ``point`` lies on the branch through the branch point ``vb`` with tangent
    ``w0`` (0) or on the one with tangent ``w1`` (1): for each, the branch point in the
    hyperplane :math:`w\cdot(v - v_b) = w\cdot(\text{point} - v_b)` (Newton from the linear
    predictor); the nearer one to ``point`` wins.  ``None`` when ``point`` is within ``tol``
    of ``vb`` or neither is nearer by a factor 10."""
    if float(np.linalg.norm(point - vb)) <= tol:
        return None
    dist = []
    for w in (w0, w1):
        s = float(w @ (point - vb))
        q, _ = prob.correct(vb + s * w, w, float(w @ vb) + s)
        dist.append(math.inf if q is None else float(np.linalg.norm(q - point)))
    if dist[0] <= 0.1 * dist[1] or (dist[0] <= tol and dist[1] > tol):
        return 0
    if dist[1] <= 0.1 * dist[0] or (dist[1] <= tol and dist[0] > tol):
        return 1
    return None


def _past_branch_point(prob: ScaledProblem, vb: np.ndarray, tb: np.ndarray, s: float
                       ) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The point at arclength ``s`` past the branch point ``vb`` on the branch with tangent
    ``tb`` there: Newton on ``H = 0``, ``tb . (v - vb) = s`` from ``vb + s tb``; ``(v, t, H_u)``
    or ``None`` when Newton fails or the tangent there turns away from ``tb`` by more than
    the step control allows, also with ``s`` divided by 4, 16 and 64."""
    s = max(s, 1e-8)
    for _ in range(4):  # s, s/4, s/16, s/64: the first whose tangent stays within 30 degrees
        v, _ = prob.correct(vb + s * tb, tb, float(tb @ vb) + s)
        if v is not None:
            jn = prob.jacobian(v)
            t = prob.tangent(jn, tb) if _finite(jn) else None
            if t is not None and t @ tb >= _COS_MAX_TURN:
                return v, t, jn
        s *= 0.25
    return None


def _segment_distance(p: np.ndarray, a: np.ndarray, b: np.ndarray) -> float:
    d = b - a
    dd = d @ d
    lam = 0.0 if dd == 0 else min(max(((p - a) @ d) / dd, 0.0), 1.0)
    return float(np.linalg.norm(a + lam * d - p))
