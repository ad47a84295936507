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

__all__ = ["find_branches", "switch_branch"]


@_moved.renamed(system="model")
def find_branches(model: Model, param: str, stop: float, *, start: float | None = None,
                  params: Mapping[str, float] | Sequence[float] | np.ndarray | None = None,
                  options: ArclengthOptions | None = None, tests: bool = True,
                  n_seeds: int = 64, box: Sequence[tuple[float, float]] | None = None,
                  seed: int = 0, linear_algebra: str = "auto") -> tuple[Branch, ...]:
    """Continue every equilibrium :func:`~dynsys.analysis.orbits.equilibria.find_equilibria` finds
    at
    ``start`` (seeds ``n_seeds``, ``box``, ``seed``), each toward ``stop``.

    An equilibrium already reached as the far end of an earlier branch (a branch that
    folded back to ``start``) is not continued twice.  Arguments as for
    :func:`continue_equilibrium`; returns the branches in the order of the equilibria.
    """
    model, param, p0, p1, pvec = _prepare(model, param, stop, start, params)
    from dynsys.analysis.orbits.equilibria import find_equilibria

    res = find_equilibria(model, pvec, n_seeds=n_seeds, box=box, seed=seed)
    if not res.equilibria:
        raise ValueError(f"no equilibrium found at {param} = {p0:g} ({res.message})")
    out: list[Branch] = []
    pmap = model.param_dict(pvec)
    for eq in res.equilibria:
        x = np.asarray(eq.point, dtype=float)
        seen = False
        for b in out:
            if abs(b.param_values[-1] - p0) <= 1e-9 * (1.0 + abs(p0)) and np.allclose(
                    b.states[-1], x, rtol=1e-6, atol=1e-6):
                seen = True
        if not seen:
            out.append(continue_equilibrium(model, param, p1, start=p0, params=pmap, x0=x,
                                            options=options, tests=tests,
                                            linear_algebra=linear_algebra))
    return tuple(out)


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
