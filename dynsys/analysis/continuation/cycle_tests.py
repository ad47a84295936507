r"""Floquet multipliers of a cycle branch and its test functions.

The multipliers of a cycle are those of the product of its segment (shooting) or interval
(collocation) transfer matrices, by the periodic Schur decomposition
(:func:`~dynsys.analysis.orbits.floquet.product_multipliers`).  With the trivial multiplier
(the one nearest 1) left out, the test functions of
:func:`~dynsys.analysis.continuation.cycles.continue_cycle` are the parameter component of the
tangent (folds), :math:`\Re\prod_i (1+\mu_i)` (period doubling) and
:math:`\Re\prod_{i<j}(\mu_i\mu_j-1)` (Neimark–Sacker), as in Kuznetsov, *Elements of Applied
Bifurcation Theory*, 3rd ed. (Springer, 2004), sec. 10.3.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np

from dynsys.analysis.orbits.floquet import product_multipliers

__all__ = ["CyclePoint", "cycle_multipliers", "multiplier_tests"]


class CyclePoint(NamedTuple):
    """What a cycle branch keeps of the evaluation at one of its points."""

    multipliers: np.ndarray  #: Floquet multipliers, by decreasing modulus
    amplitude: float  #: max - min of the first state over the cycle


def _nontrivial(mu: np.ndarray) -> tuple[np.ndarray, int]:
    k = int(np.argmin(np.abs(mu - 1.0)))
    return np.delete(mu, k), k


def cycle_multipliers(blocks: list[np.ndarray]) -> np.ndarray:
    """Floquet multipliers (incl. the trivial one) from the segment blocks, by decreasing
    modulus (:func:`dynsys.analysis.orbits.floquet.product_multipliers`)."""
    return product_multipliers(blocks)


def _tests(mu: np.ndarray, tangent: np.ndarray) -> np.ndarray:
    nt, _ = _nontrivial(mu)
    pd = np.prod(1.0 + nt).real if nt.size else 1.0
    ns = 1.0 + 0j
    for i in range(nt.size):
        for j in range(i + 1, nt.size):
            ns *= nt[i] * nt[j] - 1.0
    return np.array([tangent[-1], pd, ns.real if nt.size > 1 else 1.0])


def multiplier_tests(evaluate: Callable[[np.ndarray], Any], memo: dict[bytes, CyclePoint],
                     tests: bool) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """The test functions of a cycle branch at the unknowns ``u`` with tangent ``t``
    (:func:`_tests`; without ``tests`` the fold test alone, which finds the end at a Hopf
    point), the multipliers from ``evaluate(u).blocks`` and its ``amplitude`` kept in
    ``memo`` by ``u`` (:class:`CyclePoint`); NaN where the discretisation could not be
    evaluated."""

    def test_fn(u: np.ndarray, t: np.ndarray) -> np.ndarray:
        ev = evaluate(u)
        if ev.status < 0 or not ev.blocks:
            return np.full(3 if tests else 1, np.nan)
        try:
            mu = cycle_multipliers(list(ev.blocks))
        except ValueError:
            return np.full(3 if tests else 1, np.nan)
        memo[u.tobytes()] = CyclePoint(mu, float(ev.amplitude))
        return _tests(mu, t) if tests else np.array([t[-1]])

    return test_fn
