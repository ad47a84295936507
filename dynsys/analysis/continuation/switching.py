r"""Branches of equilibria found and switched: every branch through a range, and branch switching.

* :func:`find_branches` — the equilibria that
  :func:`~dynsys.analysis.orbits.equilibria.find_equilibria` finds at the start of a parameter
  range, each continued across it by
  :func:`~dynsys.analysis.continuation.equilibria.continue_equilibrium`;
* :func:`switch_branch` — the other branch through a branch point (pitchfork or
  transcritical), started along the second root of the algebraic bifurcation equation
  (Keller [1]_; the tangent stored with the point by the tracer).

References
----------
.. [1] H. B. Keller, "Numerical solution of bifurcation and nonlinear eigenvalue problems", in
   *Applications of Bifurcation Theory* (Academic Press, 1977), 359-384.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from dynsys import _moved
from dynsys.analysis.continuation.arclength import trace
from dynsys.analysis.continuation.branch import Branch, SpecialPoint
from dynsys.analysis.continuation.curve import ArclengthOptions
from dynsys.analysis.continuation.equilibria import (
    _BP_TEST,
    EquilibriumProblem,
    _branch,
    _prepare,
    continue_equilibrium,
)
from dynsys.core.model import Model

__all__ = ["MAX_BRANCHES", "SAME_POINT", "find_branches", "switch_branch"]


#: :func:`find_branches` with ``switch=True`` follows at most this many branches (those found
#: at ``start`` and those switched onto), so that a cascade of branch points cannot run away.
MAX_BRANCHES = 16
#: Two points of a continuation are the same when all their coordinates (states and
#: parameter) agree to this relative and absolute tolerance: far above the tracer's accuracy
#: (Newton to 1e-10, location to 1e-11 in arclength), far below any distance between
#: distinct equilibria that the seeds can resolve.
SAME_POINT = 1e-6


def _same(u: np.ndarray, v: np.ndarray) -> bool:
    return bool(np.allclose(u, v, rtol=SAME_POINT, atol=SAME_POINT))


def _end(branch: Branch) -> np.ndarray:
    """The last point of ``branch`` as ``(state, parameter)``."""
    return np.append(branch.states[-1], branch.param_values[-1])


@_moved.renamed(system="model")
def find_branches(model: Model, param: str, stop: float, *, start: float | None = None,
                  params: Mapping[str, float] | Sequence[float] | np.ndarray | None = None,
                  options: ArclengthOptions | None = None, tests: bool = True,
                  n_seeds: int = 64, box: Sequence[tuple[float, float]] | None = None,
                  seed: int = 0, seeds: np.ndarray | None = None,
                  x0: Sequence[float] | np.ndarray | Mapping[str, float] | None = None,
                  switch: bool = False, max_branches: int = MAX_BRANCHES,
                  linear_algebra: str = "auto") -> tuple[Branch, ...]:
    r"""Every branch of equilibria (flows) or fixed points (maps) through a parameter range.

    Method: :func:`~dynsys.analysis.orbits.equilibria.find_equilibria` finds the equilibria
    at ``start`` by Newton's method from many seeds; each is continued toward ``stop`` by
    :func:`~dynsys.analysis.continuation.equilibria.continue_equilibrium` (pseudo-arclength,
    Keller [1]_).  An equilibrium already reached as the far end of an earlier branch (a
    branch that folded back to ``start``) is not continued twice.  With ``switch=True`` every
    branch point met is then followed onto the other branches through it by
    :func:`switch_branch`: toward ``stop`` and toward ``start``, each with both halves
    (``direction=±1``) where the new tangent has no parameter component (a pitchfork), in
    breadth-first order, so that branches switched onto are searched for branch points
    too.

    Parameters
    ----------
    model, param, stop, start, params, options, tests, linear_algebra
        As for :func:`~dynsys.analysis.continuation.equilibria.continue_equilibrium`.
    n_seeds, box, seed, seeds
        The seeds of :func:`~dynsys.analysis.orbits.equilibria.find_equilibria`: ``seeds``
        an array ``(k, dim)``, or else ``n_seeds`` points drawn (``seed``) from ``box``.
    x0
        A guess of one equilibrium at ``start``: continue the branch through the equilibrium
        Newton's method reaches from it (and, with ``switch``, the branches switched onto
        from there) instead of every equilibrium found.
    switch
        Also follow the branches crossing at every branch point met (pitchfork,
        transcritical).  A branch point already passed by two of the branches, or visited
        before, is not switched at again; a direction that finds no branch, or whose branch
        leaves the range at once, is skipped; of the branches switched onto at one point,
        one ending where another ends (states and parameter within :data:`SAME_POINT`) is
        kept once.
    max_branches
        With ``switch``, at most this many branches in all (the first found are kept).

    Returns
    -------
    tuple of Branch
        The branches from ``start`` in the order of the equilibria found, then those
        switched onto, in the order they were met.

    Raises
    ------
    ValueError
        No equilibrium found at ``start``, or any input error of
        :func:`~dynsys.analysis.continuation.equilibria.continue_equilibrium`.

    Examples
    --------
    The pitchfork :math:`x' = \mu x - x^3` from :math:`\mu = -1` to 1: the trivial branch
    and the two halves :math:`x = \pm\sqrt{\mu}` of the parabola, switched onto at the
    branch point :math:`\mu = 0`.

    >>> import dynsys
    >>> m = dynsys.ODE("pitchfork", ["x"], ["mu*x - x**3"], {"mu": -1.0})
    >>> bs = find_branches(m, "mu", 1.0, switch=True)
    >>> [round(float(b.states[-1, 0]), 6) for b in bs]
    [0.0, 1.0, -1.0]
    """
    model, param, p0, p1, pvec = _prepare(model, param, stop, start, params)
    if isinstance(max_branches, bool) or not isinstance(max_branches, int | np.integer) \
            or max_branches < 1:
        raise ValueError(f"max_branches must be a positive integer, got {max_branches!r}")
    pmap = model.param_dict(pvec)

    def cont(x: object) -> Branch:
        return continue_equilibrium(model, param, p1, start=p0, params=pmap, x0=x,
                                    options=options, tests=tests, linear_algebra=linear_algebra)

    if x0 is not None:
        out = [cont(x0)]
    else:
        from dynsys.analysis.orbits.equilibria import find_equilibria

        res = find_equilibria(model, pvec, seeds=seeds, n_seeds=n_seeds, box=box, seed=seed)
        if not res.equilibria:
            raise ValueError(f"no equilibrium found at {param} = {p0:g} ({res.message})")
        out = []
        for eq in res.equilibria:
            x = np.asarray(eq.point, dtype=float)
            if not any(abs(b.param_values[-1] - p0) <= 1e-9 * (1.0 + abs(p0))
                       and _same(b.states[-1], x) for b in out):
                out.append(cont(x))
    if switch:
        _switch_all(model, out, param, p0, p1, options, tests, max_branches)
    return tuple(out)


def _switch_all(model: Model, branches: list[Branch], param: str, p0: float, p1: float,
                options: ArclengthOptions | None, tests: bool, max_branches: int) -> None:
    """Append to ``branches`` the branches switched onto at their branch points (breadth
    first, at most ``max_branches`` in all; :func:`find_branches`)."""
    visited: list[np.ndarray] = []
    k = 0
    while k < len(branches) and len(branches) < max_branches:
        for sp in branches[k].special_points:
            if sp.type != "branch_point" or sp.status < 0:
                continue
            u = np.append(np.asarray(sp.state, dtype=float), sp.param)
            if any(_same(u, v) for v in visited):
                continue
            visited.append(u)
            through = sum(any(q.type == "branch_point" and _same(np.append(q.state, q.param), u)
                              for q in b.special_points) for b in branches)
            if through >= 2:
                continue   # both branches through this point are followed already
            found: list[Branch] = []
            for end in (p1, p0):
                for direction in (1, -1):
                    try:
                        b = switch_branch(model, sp, end, param=param, direction=direction,
                                          options=options, tests=tests)
                    except ValueError:
                        continue   # no branch this way, or one leaving the range at once
                    if not any(_same(_end(b), _end(o)) for o in found):
                        found.append(b)
            branches.extend(found[:max(0, max_branches - len(branches))])
        k += 1


@_moved.renamed(system="model")
def switch_branch(model: Model, point: SpecialPoint, stop: float, *,
                  param: str | None = None, direction: int = 1,
                  options: ArclengthOptions | None = None, tests: bool = True) -> Branch:
    r"""Continue the *other* branch through a branch point, from the point toward ``stop``.

    At a simple branch point :math:`u^*` the Jacobian :math:`H_u` has a two-dimensional null
    space, spanned by the tangent :math:`t_1` of the branch that found it
    (``point.data["tangent"]``) and a second direction :math:`t_2 \perp t_1`.  The first
    point of the new branch solves :math:`H(u) = 0`, :math:`t_2\cdot(u - u^*) = \Delta s`
    (Newton on the bordered system, ``Δs = options.ds``), and :func:`continue_equilibrium`'s
    tracer follows it from there with :math:`t_2` as the initial tangent (Kuznetsov 2004,
    sec. 10.3; Allgower & Georg 2003, ch. 8).  This finds the crossing branch of a
    transcritical or pitchfork bifurcation; the orthogonal direction is exact for a
    pitchfork and a good predictor otherwise.

    Parameters
    ----------
    model
        The model the point was found on.
    point
        A ``"branch_point"`` :class:`~dynsys.analysis.continuation.branch.SpecialPoint` of
        :func:`continue_equilibrium`.
    stop
        The other end of the range (the point's parameter value is the first end).
    param
        The continued parameter (default: recorded in ``point.meta["parameter"]``).
    direction
        ``+1``/``-1``: which half of the new branch, when :math:`t_2` has no parameter
        component to point toward ``stop`` (a pitchfork): the sign of the largest state
        component of :math:`t_2`.
    options, tests
        As for :func:`continue_equilibrium`.

    Raises
    ------
    ValueError
        Not a branch point, an unknown parameter, a bad ``stop``, or a new branch that
        leaves the range at once (choose ``stop`` on the other side of the point).
    """
    if not isinstance(point, SpecialPoint) or point.type != "branch_point":
        raise ValueError("switch_branch needs a 'branch_point' SpecialPoint, got "
                         f"{getattr(point, 'type', type(point).__name__)!r}")
    if direction not in (1, -1):
        raise ValueError(f"direction must be +1 or -1, got {direction!r}")
    name = param if param is not None else point.meta.get("parameter")
    if name is None:
        raise ValueError("the branch point does not record its parameter: pass param=")
    model, name, p0, p1, pvec = _prepare(model, name, stop, float(point.param),
                                         dict(point.params))
    opt = options if options is not None else ArclengthOptions()
    if not isinstance(opt, ArclengthOptions):
        raise TypeError(f"options must be ArclengthOptions, got {type(opt).__name__}")
    prob = EquilibriumProblem(model, name, pvec, "dense")  # the SVDs below are dense
    n = model.dim
    u_star = np.append(np.asarray(point.state, dtype=float), p0)
    if u_star.shape != (n + 1,) or not np.all(np.isfinite(u_star)):
        raise ValueError(f"the branch point's state must be {n} finite numbers")
    hu = prob.jacobian(u_star)
    _, _, vt = np.linalg.svd(hu)
    basis = vt[-2:]                                 # (approximate) 2-D null space
    t1 = np.asarray(point.data.get("tangent", basis[-1]), dtype=float)
    t1 = basis.T @ (basis @ t1)
    t1 /= np.linalg.norm(t1)
    t2 = basis[0] - (basis[0] @ t1) * t1
    t2 = basis[1] - (basis[1] @ t1) * t1 if np.linalg.norm(t2) < 0.5 else t2
    t2 /= np.linalg.norm(t2)
    if abs(t2[-1]) > 1e-6:
        t2 *= np.sign(t2[-1]) * np.sign(p1 - p0)
    else:
        k = int(np.argmax(np.abs(t2[:-1])))
        t2 *= np.sign(t2[k]) * direction
    h = float(opt.ds)
    u = u_star + h * t2
    row = t2
    a = np.empty((n + 1, n + 1))
    rhs = np.empty(n + 1)
    for _ in range(2 * opt.newton_max_iter):
        hv = prob.residual(u)
        rhs[:n] = hv
        rhs[n] = row @ (u - u_star) - h
        if np.max(np.abs(rhs)) <= opt.newton_tol:
            break
        a[:n] = prob.jacobian(u)
        a[n] = row
        try:
            u = u - np.linalg.solve(a, rhs)
        except np.linalg.LinAlgError:
            break
    else:
        u = None  # type: ignore[assignment]
    if u is None or not np.all(np.isfinite(u)) or np.max(np.abs(prob.residual(u))) > \
            opt.newton_tol:
        raise ValueError("switch_branch: no second branch found next to the branch point "
                         f"({name} = {p0:g}); it may not be a simple branch point")
    lo, hi = min(p0, p1), max(p0, p1)
    if not lo <= u[-1] <= hi:
        raise ValueError(f"switch_branch: the other branch leaves [{lo:g}, {hi:g}] toward "
                         f"{name} = {u[-1]:.6g}; give stop on the other side of {p0:g}")
    curve = trace(prob.residual, prob.jacobian, u, tangent=t2, bounds=[(n, lo, hi)],
                  tests=prob.tests if tests else None, options=opt, corrector=prob.step,
                  branch_test=_BP_TEST)
    return _branch(prob, curve, name, pvec, opt)
