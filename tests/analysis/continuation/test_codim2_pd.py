r"""Codimension-2 points on period-doubling curves of cycles (``PD_TESTS``).

Independent reference: a flow built so that its cycle, period and Floquet multipliers are
known in closed form (no reference software needed).  States ``(x, y, z1, z2, z3, z4, z5)``:

* ``x' = x(1 - r^2) - y``, ``y' = y(1 - r^2) + x``: the cycle ``r = 1``, ``theta = t``,
  period ``2 pi``, multipliers 1 (trivial) and ``exp(-4 pi)`` (radial, ``r' = -2(r - 1)``);
* a Möbius half-twist ``z' = (R(theta/2) N R(-theta/2) + J/2) z`` with ``J = [[0, -1],
  [1, 0]]`` (``R(phi) = exp(phi J)``, so ``J`` commutes with ``R``): the frame
  ``w = R(-theta/2) z`` obeys ``w' = -(theta'/2) J w + N w + (1/2) J w = N w`` exactly
  (``theta' = 1`` everywhere), and ``z(2 pi) = R(pi) w(2 pi) = -exp(2 pi N) z(0)``: the
  multipliers are ``-exp(2 pi lambda)`` over the eigenvalues ``lambda`` of ``N``.  The
  conjugation rotates the traceless symmetric part of ``N`` (as ``p + iq``) by ``theta`` and
  leaves its antisymmetric part, which the ``J/2`` turns into ``(a/2) J``, so the field needs
  only ``cos theta = x/r``, ``sin theta = y/r`` (smooth near the cycle).
  ``N = [[0, 1], [a, b]]``: ``lambda^2 - b lambda - a = 0``; ``det N = -a``, so the PD curve
  is ``a = 0`` (one smooth curve, the minimally augmented system regular), and at
  ``a = b = 0`` ``N`` is a nilpotent Jordan block: the multiplier -1 is double and
  geometrically simple, a genuine strong 1:2 resonance.  (The brief's ``N = [[a, 1],
  [0, b]]`` has the eigenvalues ``a`` and ``b``: its PD set is ``{a = 0} u {b = 0}``, two
  crossing curves, where the bordered condition has a critical point, not an R2 point.)
* ``z3' = c - z3^2``: cycles with ``z3 = +-sqrt(c)``, a fold of cycles at ``c = 0``, the
  multiplier ``exp(-4 pi z3)``; on the PD curve ``a = 0`` the fold-flip is ``c = z3 = 0``,
  where the curve turns back in ``c`` (``c = z3^2``).  (The brief's ``z3' = c z3`` gives a
  continuum of cycles at ``c = 0``, where the shooting Jacobian is singular.)
* ``(z4, z5)' = [[d, nu], [-nu, d + s]] (z4, z5)``: the multipliers ``exp(2 pi lambda)``,
  ``lambda = d + s/2 +- sqrt(s^2/4 - nu^2)``; with ``s = 0`` the pair
  ``exp(2 pi (d +- i nu))`` and a flip–Neimark–Sacker point at ``a = d = 0`` with angle
  ``2 pi nu``; with ``nu = 0`` two real multipliers whose product is 1 at ``d = -s/2``
  (not a bifurcation: the test function changes sign there but nothing may be reported).

Location tolerance: the shooting integrates with rtol 1e-10, so the monodromy matrix and the
test functions (slopes of order 1 to 4 pi in the curve's arclength here) carry errors
~1e-10; the secant stops at 1e-11 in arclength (``ArclengthOptions.locate_tol``).  The
located parameters are therefore asserted to ``LOC = 1e-8`` (measured: at most 4e-11).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dynsys.analysis.continuation.augmented import _pair_product
from dynsys.analysis.continuation.branch import SpecialPoint
from dynsys.analysis.continuation.codim2 import PD_TESTS, continue_bifurcation
from dynsys.analysis.continuation.curve import ArclengthOptions
from dynsys.analysis.continuation.cycles import cycle_multipliers
from dynsys.analysis.continuation.period_doubling import _pd_rest
from dynsys.analysis.orbits.periodic import find_periodic_orbit
from dynsys.core.model import ODE

TWO_PI = 2 * math.pi
LOC = 1e-8
BASE = {"a": 0.0, "b": -0.3, "c": 0.16, "d": -0.5, "nu": 0.3, "s": 0.0}
# short curves: every PD curve here lies on a = 0 with T = 2 pi
OPTS = ArclengthOptions(ds=0.05, ds_max=0.1, max_points=60)


@pytest.fixture(scope="module")
def twist():
    r = "sqrt(x**2 + y**2)"
    p = f"(-(b/2)*x - ((1 + a)/2)*y)/{r}"     # rotated traceless symmetric part of N
    q = f"(-(b/2)*y + ((1 + a)/2)*x)/{r}"
    return ODE("half-twist", ["x", "y", "z1", "z2", "z3", "z4", "z5"], [
        "x*(1 - x**2 - y**2) - y",
        "y*(1 - x**2 - y**2) + x",
        f"(b/2 + {p})*z1 + ({q} - a/2)*z2",
        f"({q} + a/2)*z1 + (b/2 - {p})*z2",
        "c - z3**2",
        "d*z4 + nu*z5",
        "-nu*z4 + (d + s)*z5"], dict(BASE))


def closed_form(a, b, c, d, nu, z3, s=0.0):
    """The seven multipliers of the cycle through (1, 0, 0, 0, z3, 0, 0), c = z3^2."""
    assert c == pytest.approx(z3 * z3, abs=1e-9)
    disc = np.sqrt(complex(b * b + 4 * a))
    lam = np.array([(b + disc) / 2, (b - disc) / 2])
    rot = np.sqrt(complex(s * s / 4 - nu * nu))
    return np.concatenate([[1.0, math.exp(-4 * math.pi)], -np.exp(TWO_PI * lam),
                           [math.exp(-4 * math.pi * z3)],
                           np.exp(TWO_PI * (d + s / 2 + np.array([rot, -rot])))])


def match_error(mu, ref):
    """Largest distance between the multisets ``mu`` and ``ref`` (greedy nearest matching)."""
    left = list(np.asarray(mu, dtype=complex))
    worst = 0.0
    for z in ref:
        k = int(np.argmin([abs(w - z) for w in left]))
        worst = max(worst, abs(left.pop(k) - z))
    return worst


def multipliers_of(sp):
    return np.array([complex(re, im) for re, im in sp.data["multipliers"]])


def pd_point(**changes):
    params = {**BASE, **changes}
    z3 = math.sqrt(params["c"])
    return SpecialPoint("period_doubling", 0, params["a"],
                        np.array([1.0, 0.0, 0.0, 0.0, z3, 0.0, 0.0]), params,
                        {"period": TWO_PI})


@pytest.mark.parametrize("a, b, c, d, nu, s", [
    (0.0, -0.3, 0.16, -0.5, 0.3, 0.0),    # the PD start: multipliers -1 and -exp(-0.6 pi)
    (0.05, -0.3, 0.04, 0.1, 0.2, 0.0),    # N with two real eigenvalues
    (-0.1, 0.2, 0.25, -0.2, 0.45, 0.0),   # N with a complex pair 0.1 +- 0.3 i
    (0.0, -0.3, 0.16, -0.3, 0.0, 0.5),    # (z4, z5): two real multipliers, product 0.53
])
def test_model_multipliers_closed_form(twist, a, b, c, d, nu, s):
    """find_periodic_orbit (rtol 1e-11) gives the cycle r = 1, T = 2 pi and the closed-form
    multipliers: this validates the model (half-twist sign conventions included)."""
    z3 = math.sqrt(c)
    orb = find_periodic_orbit(twist, [1.0, 0.0, 0.0, 0.0, z3, 0.0, 0.0],
                              {"a": a, "b": b, "c": c, "d": d, "nu": nu, "s": s},
                              period=TWO_PI)
    assert orb.status >= 0
    assert orb.period == pytest.approx(TWO_PI, abs=1e-8)
    assert math.hypot(orb.point[0], orb.point[1]) == pytest.approx(1.0, abs=1e-8)
    assert np.max(np.abs(orb.point[2:] - [0, 0, z3, 0, 0])) < 1e-8
    # simple multipliers, all of modulus <= 4: absolute errors ~ 10 rtol
    assert match_error(orb.multipliers, closed_form(a, b, c, d, nu, z3, s)) < 1e-7


def test_resonance_1_2(twist):
    """PD curve in (a, b) from b = -0.3 to 0.3: a = 0, T = 2 pi along it, the closed-form
    multipliers at every point, and exactly one point, R2 at b = 0."""
    br = continue_bifurcation(twist, pd_point(), "b", 0.3, param="a", options=OPTS)
    assert br.kind == "period_doubling" and br.status == 0
    assert br.param2_values[-1] == pytest.approx(0.3)
    assert np.max(np.abs(br.param_values)) < 1e-9
    assert np.max(np.abs(br.period - TWO_PI)) < 1e-8
    for b, mu in zip(br.param2_values, br.eigenvalues):
        assert match_error(mu, closed_form(0.0, b, 0.16, -0.5, 0.3, 0.4)) < 1e-7
    (sp,) = br.special_points
    assert sp.type == "resonance_1_2" and sp.status == 0
    assert abs(sp.params["b"]) < LOC and abs(sp.param) < LOC and sp.params["a"] == sp.param
    assert sp.data["param2"] == sp.params["b"]
    assert sp.data["period"] == pytest.approx(TWO_PI, abs=1e-8)
    assert sp.params["c"] == 0.16 and sp.params["nu"] == 0.3
    assert np.max(np.abs(sp.state - [1, 0, 0, 0, 0.4, 0, 0])) < 1e-8
    # independently: at the reported parameters two multipliers are at -1.  The -1 is
    # defective there, so a perturbation eps of M moves it by ~sqrt(2 pi eps): 1e-4
    # covers eps ~ 1e-9 (an error in a or b of 1e-9 moves it by the same sqrt law).
    orb = find_periodic_orbit(twist, sp.state, sp.params, period=sp.data["period"])
    assert orb.status >= 0
    assert np.sort(np.abs(orb.multipliers + 1.0))[:2].max() < 1e-4
    assert np.sort(np.abs(multipliers_of(sp) + 1.0))[:2].max() < 1e-4
    # off the point the second multiplier -exp(2 pi b) is far from -1
    assert np.sort(np.abs(br.eigenvalues[0] + 1.0))[1] > 0.8


@pytest.fixture(scope="module")
def fold_flip_curve(twist):
    return continue_bifurcation(twist, pd_point(), "c", -0.1, param="a", options=OPTS)


def test_fold_flip(twist, fold_flip_curve):
    """PD curve in (a, c) from c = 0.16 down: the cycle z3 = sqrt(c) reaches the fold of
    cycles at c = 0 (a second multiplier exp(-4 pi z3) through +1) and the curve returns
    on z3 = -sqrt(c) to c = 0.16; exactly one point, fold-flip at c = z3 = 0."""
    br = fold_flip_curve
    assert br.status == 0
    z3 = br.states[:, 4]
    assert np.max(np.abs(br.param_values)) < 1e-9
    assert np.max(np.abs(br.param2_values - z3**2)) < 1e-9
    assert z3[0] == pytest.approx(0.4) and z3[-1] == pytest.approx(-0.4)
    assert br.param2_values[-1] == pytest.approx(0.16)
    # every point is a period doubling of the closed-form cycle: multipliers by
    # find_periodic_orbit (eigenvalues of the monodromy matrix, LAPACK) at its parameters
    for k in range(0, len(z3), 3):
        orb = find_periodic_orbit(twist, br.states[k], {**BASE, "c": br.param2_values[k]},
                                  period=br.period[k])
        ref = closed_form(0.0, -0.3, br.param2_values[k], -0.5, 0.3, z3[k])
        assert match_error(orb.multipliers, ref) < 1e-7
        # and the curve's own multipliers (periodic QR of the shooting blocks)
        assert match_error(br.eigenvalues[k], ref) < 1e-7
    (sp,) = br.special_points
    assert sp.type == "fold_flip" and sp.status == 0
    # c - z3^2 is held by Newton to ~1e-10 / (2 pi), so c itself is known to ~1e-10 only
    assert abs(sp.state[4]) < LOC and abs(sp.params["c"]) < 1e-10 and abs(sp.param) < LOC
    # two multipliers at +1 and one at -1 there (all simple or semisimple: ~1e-9)
    mu = multipliers_of(sp)
    assert np.sort(np.abs(mu - 1.0))[:2].max() < 1e-7
    assert np.min(np.abs(mu + 1.0)) < 1e-8


def test_periodic_qr_tiny_entries():
    """The multipliers the PD tests use (cycle_multipliers, periodic QR) of a monodromy-like
    matrix with an entry 1e-160: LAPACK's eigenvalues are 1, -0.99999999973 and
    -0.15184000027; periodic QR gives -0.99997 (found on the fold-flip curve above, where
    one point's M has such entries and its -1 came out as -0.9999981) before the Householder
    vectors of dynsys.analysis.orbits.floquet were normalised by hypot norms (the squares of ~1e-160
    underflowed in np.linalg.norm, so the transform was not unitary)."""
    m = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, -2.8272], [-1e-160, 8e-11, -0.15184]])
    ref = np.linalg.eigvals(m)
    assert match_error(cycle_multipliers([m]), ref) < 1e-12


def test_flip_neimark_sacker(twist):
    """PD curve in (a, d) from d = -0.5 to 0.3: the pair exp(2 pi (d +- i nu)) crosses the
    unit circle at d = 0 with angle 2 pi nu = 0.6 pi; exactly one point."""
    br = continue_bifurcation(twist, pd_point(), "d", 0.3, param="a", options=OPTS)
    assert br.status == 0 and br.param2_values[-1] == pytest.approx(0.3)
    assert np.max(np.abs(br.param_values)) < 1e-9
    (sp,) = br.special_points
    assert sp.type == "flip_neimark_sacker" and sp.status == 0
    assert abs(sp.params["d"]) < LOC and abs(sp.param) < LOC
    assert sp.data["angle"] == pytest.approx(0.6 * math.pi, abs=1e-8)
    # independently: the pair on the unit circle at the reported parameters
    orb = find_periodic_orbit(twist, sp.state, sp.params, period=sp.data["period"])
    pair = orb.multipliers[np.abs(orb.multipliers.imag) > 0.1]
    assert pair.size == 2 and np.max(np.abs(np.abs(pair) - 1.0)) < 1e-7
    assert np.abs(np.angle(pair)) == pytest.approx([0.6 * math.pi] * 2, abs=1e-7)
    assert np.min(np.abs(orb.multipliers + 1.0)) < 1e-7


def test_no_point_where_none_exists(twist):
    """b from -0.3 to -0.05 (c = 0.16, d = -0.5): no multiplier other than the critical one
    reaches -1 or +1 and the complex pair stays inside the circle: nothing is reported.
    With tests=False nothing is reported even across the R2 point b = 0."""
    br = continue_bifurcation(twist, pd_point(), "b", -0.05, param="a", options=OPTS)
    assert br.status == 0 and br.special_points == ()
    assert br.param2_values[-1] == pytest.approx(-0.05)
    assert PD_TESTS == ("fold_flip", "resonance_1_2", "flip_neimark_sacker")
    short = continue_bifurcation(twist, pd_point(), "b", 0.05, param="a", options=OPTS,
                                 tests=False)
    assert short.status == 0 and short.special_points == ()
    assert short.param2_values[-1] == pytest.approx(0.05)


def test_real_pair_not_flip_neimark_sacker(twist):
    """nu = 0, s = 0.5, d from -0.35 to -0.1: the real multipliers exp(2 pi d) < 1 and
    exp(2 pi (d + 0.5)) > 1 have product exp(2 pi (2 d + 0.5)) = 1 at d = -0.25, where
    Re prod (mu_i mu_j - 1) changes sign; no multiplier crosses 1 or -1 and no complex pair
    reaches the circle, so nothing is reported."""
    start = pd_point(d=-0.35, nu=0.0, s=0.5)
    br = continue_bifurcation(twist, start, "d", -0.1, param="a", options=OPTS)
    assert br.status == 0 and br.param2_values[-1] == pytest.approx(-0.1)
    d = br.param2_values
    assert d.min() < -0.25 < d.max()
    for dk, mu in zip(d, br.eigenvalues):
        assert match_error(mu, closed_form(0.0, -0.3, 0.16, dk, 0.0, 0.4, 0.5)) < 1e-7
    # the flip-Neimark-Sacker test (PD_TESTS[2]) of the stored multipliers changes sign ...
    ns = [_pair_product(_pd_rest(mu)) for mu in br.eigenvalues]
    assert ns[0] * ns[-1] < 0
    # ... and the located zero is rejected as a real pair
    assert br.special_points == ()


def test_lure_resonance_1_2_at_zero_divergence():
    """BifurcationKit's Lur'e system (test/testLure.jl; the PD point alpha = 0.63030 at
    beta = 1, see tests/analysis/continuation/test_codim2.py) x' = y, y' = z, z' = -alpha z - beta y
    - x + x^2:
    div f = -alpha, so by Liouville's formula mu_1 mu_2 mu_3 = exp(-alpha T).  On the PD
    curve (mu_1 = 1, mu_2 = -1) the third multiplier is -exp(-alpha T): a second -1 exactly
    at alpha = 0, and nowhere else.  The curve toward beta = 3, allowed down to alpha = -0.5,
    has exactly one point, R2 at alpha = 0 (measured there: beta = 1.69871069,
    T = 4.8418351; the other way, toward beta = 0.3, the curve meets alpha = 0 at
    beta = 0.67827832, T = 9.0583182)."""
    from dynsys.analysis.continuation.cycles import continue_cycle
    from dynsys.analysis.continuation.equilibria import continue_equilibrium

    lure = ODE("lure", ["x", "y", "z"], ["y", "z", "-alpha*z - beta*y - x + x**2"],
               {"alpha": 1.5, "beta": 1.0})
    eq = continue_equilibrium(lure, "alpha", 0.2, start=1.5, params={"beta": 1.0},
                              x0=[0, 0, 0])
    cyc = continue_cycle(lure, eq.points_of("hopf")[0], "alpha", 0.2)
    pd = cyc.points_of("period_doubling")[0]
    br = continue_bifurcation(lure, pd, "beta", 3.0, stop=(-0.5, 3.0),
                              options=ArclengthOptions(ds=1e-2, ds_max=0.05, max_points=200))
    assert br.status == 0 and br.param_values[-1] == pytest.approx(-0.5)
    # Liouville along the curve (multipliers from periodic QR; shooting rtol 1e-10)
    prod = np.prod(br.eigenvalues, axis=1)
    assert np.max(np.abs(prod - np.exp(-br.param_values * br.period))) < 1e-7
    (sp,) = br.special_points
    assert sp.type == "resonance_1_2" and sp.status == 0
    assert abs(sp.param) < LOC and sp.params["alpha"] == sp.param
    # independently: two multipliers at -1 at the reported point (defective: ~sqrt(eps))
    orb = find_periodic_orbit(lure, sp.state, sp.params, period=sp.data["period"])
    assert orb.status >= 0 and orb.period == pytest.approx(sp.data["period"], abs=1e-8)
    assert np.sort(np.abs(orb.multipliers + 1.0))[:2].max() < 1e-4
