"""``find_branches(switch=True)``: every branch through a range, with the branches crossing
at its branch points, checked against the closed-form solution sets of normal forms.

Normal forms (Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed., 2004, sec. 3.4
and 10.3): the pitchfork :math:`x' = \\mu x - x^3` has the branches :math:`x = 0` and
:math:`x^2 = \\mu`, crossing at :math:`\\mu = 0`; the transcritical :math:`x' = \\mu x - x^2`
the lines :math:`x = 0` and :math:`x = \\mu`; the logistic map's fixed points are 0 and
:math:`1 - 1/r`, crossing at :math:`r = 1`.  Tolerances: the tracer's Newton residual is
1e-10 and its location 1e-11 in arclength (``ArclengthOptions``), so a point of a branch lies
on its curve to 1e-9 and a branch point sits at its closed-form parameter to 1e-8.
"""

from __future__ import annotations

import numpy as np
import pytest

import dynsys
from dynsys.analysis.continuation.curve import REACHED_BOUND
from dynsys.analysis.continuation.switching import find_branches

ON_CURVE = 1e-9   # Newton's residual 1e-10, amplified at most by |f_x|^-1 ~ 10 off the bp
LOC = 1e-8        # the branch point's parameter (location to 1e-11 in arclength)


def pitchfork() -> dynsys.Model:
    return dynsys.ODE("pitchfork", ["x"], ["mu*x - x**3"], {"mu": -1.0})


def transcritical() -> dynsys.Model:
    return dynsys.ODE("transcritical", ["x"], ["mu*x - x**2"], {"mu": -1.0})


def branch_points(branches) -> list[float]:
    return sorted(sp.param for b in branches for sp in b.points_of("branch_point"))


def test_pitchfork_three_branches_and_the_branch_point_at_zero() -> None:
    """From mu = -1 only x = 0 exists; switching at the branch point mu = 0 adds both halves
    of the parabola x = +-sqrt(mu), stable (f_x = mu - 3x^2 = -2 mu < 0), while x = 0 loses
    its stability there (f_x = mu)."""
    m = pitchfork()
    (alone,) = find_branches(m, "mu", 1.0)                 # without switching: one branch
    trivial, plus, minus = find_branches(m, "mu", 1.0, switch=True)
    assert np.max(np.abs(alone.states - trivial.states)) == 0.0   # the same first branch
    assert np.max(np.abs(trivial.states)) < ON_CURVE
    assert np.array_equal(trivial.stable, trivial.param_values < 0)
    for b, sign in ((plus, 1.0), (minus, -1.0)):
        assert b.status == REACHED_BOUND and b.param_values[-1] == pytest.approx(1.0, abs=1e-12)
        x, mu = b.states[:, 0], b.param_values
        assert np.all(np.sign(x) == sign) and np.all(mu > 0)
        assert np.max(np.abs(x - sign * np.sqrt(mu))) < ON_CURVE * 10   # sqrt amplifies near 0
        assert np.max(np.abs(x**2 - mu)) < ON_CURVE
        assert b.stable.all()
        assert b.states[-1, 0] == pytest.approx(sign, abs=ON_CURVE)
    (bp,) = trivial.points_of("branch_point")
    assert abs(bp.param) < LOC and abs(bp.state[0]) < LOC


def test_pitchfork_from_above_is_one_parabola_and_not_switched_again() -> None:
    """From mu = 1 down to -1: at mu = 1 the equilibria are 0 and +-1.  The branch from +1
    turns through the pitchfork and returns to mu = 1 as -1, so -1 is not continued again;
    the branch point is then passed by both branches found and no switch adds a third."""
    m = pitchfork()
    bs = find_branches(m, "mu", -1.0, start=1.0, switch=True)
    assert len(bs) == 2
    parabola = [b for b in bs if np.max(np.abs(b.states)) > 0.5]
    assert len(parabola) == 1
    (p,) = parabola
    assert np.max(np.abs(p.states[:, 0] ** 2 - p.param_values)) < ON_CURVE
    assert sorted([p.states[0, 0], p.states[-1, 0]]) == pytest.approx([-1.0, 1.0], abs=ON_CURVE)
    assert branch_points(bs) == pytest.approx([0.0, 0.0], abs=LOC)


def test_transcritical_switches_toward_both_ends() -> None:
    """From x = 0 alone (x0): switching at mu = 0 follows x = mu toward both ends of the
    range, two branches (one on each side of the point), stable where mu > 0
    (f_x = mu - 2x = -mu)."""
    m = transcritical()
    trivial, up, down = find_branches(m, "mu", 1.0, x0=[0.0], switch=True)
    assert np.max(np.abs(trivial.states)) < ON_CURVE
    for b, end in ((up, 1.0), (down, -1.0)):
        x, mu = b.states[:, 0], b.param_values
        assert np.max(np.abs(x - mu)) < ON_CURVE
        assert b.param_values[-1] == pytest.approx(end, abs=1e-12)
        assert np.all(np.sign(mu[1:]) == end)
        assert np.array_equal(b.stable[1:], mu[1:] > 0)
    # from every equilibrium at mu = -1 (0 and -1) both lines are found directly: both pass
    # the branch point, so nothing is switched onto and the two are all there is
    both = find_branches(m, "mu", 1.0, switch=True)
    assert len(both) == 2
    assert branch_points(both) == pytest.approx([0.0, 0.0], abs=LOC)
    assert sorted(abs(b.states[-1, 0]) for b in both) == pytest.approx([0.0, 1.0],
                                                                        abs=ON_CURVE)


def test_logistic_map_transcritical_and_flip() -> None:
    """x -> r x (1 - x) from r = 0.5 with x = 0: switching at r = 1 gives x* = 1 - 1/r on
    both sides, with the flip at r = 3 (multiplier 2 - r) on the upper part (May 1976)."""
    m = dynsys.Map("logistic", ["x"], ["r*x*(1 - x)"], {"r": 0.5})
    trivial, up, down = find_branches(m, "r", 3.5, x0=[0.0], switch=True)
    (bp,) = trivial.points_of("branch_point")
    assert bp.param == pytest.approx(1.0, abs=LOC)
    for b in (up, down):
        assert np.max(np.abs(b.states[:, 0] - (1 - 1 / b.param_values))) < ON_CURVE
    assert up.param_values[-1] == pytest.approx(3.5) and down.param_values[-1] == \
        pytest.approx(0.5)
    (flip,) = up.points_of("flip")
    assert flip.param == pytest.approx(3.0, abs=LOC)
    assert not down.points_of("flip")


def test_a_product_of_normal_forms_gives_each_solution_curve_once() -> None:
    """(x, y)' = (mu x - x^3, (mu - 1/2) y - y^2) on mu in [-1, 1]: the equilibria are the
    products of x in {0, +sqrt(mu), -sqrt(mu)} and y in {0, mu - 1/2}, six curves (the
    halves of the parabola counted apart, as switching yields them).  Found at mu = -1: two;
    the other four by switching at (0, 0, 0) and (0, -1/2, 0); the transcritical crossings at
    mu = 1/2 are passed by both branches and not switched at again."""
    m = dynsys.ODE("product", ["x", "y"], ["mu*x - x**3", "(mu - 0.5)*y - y**2"],
                   {"mu": -1.0})
    bs = find_branches(m, "mu", 1.0, switch=True)
    assert len(bs) == 6
    curves = {(sx, sy): 0 for sx in (0, 1, -1) for sy in (0, 1)}
    for b in bs:
        x, y, mu = b.states[:, 0], b.states[:, 1], b.param_values
        hits = [(sx, sy) for sx, sy in curves
                if np.max(np.abs(x - sx * np.sqrt(np.maximum(mu, 0.0)))) < 1e-8
                and (sx == 0 or np.all(np.sign(x[1:]) == sx))
                and np.max(np.abs(y - sy * (mu - 0.5))) < ON_CURVE]
        assert len(hits) == 1, (b.states[[0, -1]], b.param_values[[0, -1]])
        curves[hits[0]] += 1
    assert all(n == 1 for n in curves.values()), curves


def test_max_branches_and_bad_input() -> None:
    m = pitchfork()
    bs = find_branches(m, "mu", 1.0, switch=True, max_branches=2)
    assert len(bs) == 2 and np.all(bs[1].states[:, 0] > 0)   # the first ones found are kept
    for bad in (0, -1, 1.5, True):
        with pytest.raises(ValueError, match="max_branches"):
            find_branches(m, "mu", 1.0, switch=True, max_branches=bad)
    none = dynsys.ODE("none", ["x"], ["mu + x**2"], {"mu": 1.0})
    with pytest.raises(ValueError, match="no equilibrium found at mu = 1"):
        find_branches(none, "mu", 2.0, switch=True)
