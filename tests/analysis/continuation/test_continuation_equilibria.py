"""Acceptance tests of equilibrium/fixed-point continuation (issue 9, items 1, 4, 6).

Each special point is checked against a closed form, a published value (source in the
docstring) or an independent computation (SciPy's ``fsolve`` on a minimally augmented system
written with the NumPy-lambdified model, finite-difference multilinear forms).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import dynsys
from dynsys.analysis.continuation.curve import REACHED_BOUND, ArclengthOptions
from dynsys.analysis.continuation.equilibria import continue_equilibrium
from dynsys.analysis.continuation.normal_forms import (
    first_lyapunov_coefficient,
    flip_coefficient,
    neimark_sacker_coefficient,
)
from dynsys.analysis.continuation.switching import find_branches, switch_branch
from dynsys.core.model import Model

# Location tolerance: the issue asks for ~1e-8 in the parameter; the tracer stops the
# secant/bisection at 1e-11 in arclength, and the residual tolerance is 1e-10.
LOC = 1e-8


def only(branch, typ):
    pts = branch.points_of(typ)
    assert len(pts) == 1, [(s.type, s.param) for s in branch.special_points]
    assert pts[0].success
    return pts[0]


def hopf_normal_form(s: int, omega: float = 1.0) -> Model:
    return dynsys.ODE("hopf_nf", ["x", "y"],
                      [f"p*x - {omega}*y + ({s})*x*(x**2 + y**2)",
                       f"{omega}*x + p*y + ({s})*y*(x**2 + y**2)"], {"p": -1.0})


# --------------------------------------------------------------------- normal forms
def test_saddle_node_normal_form() -> None:
    """x' = p - x^2: equilibria x = +-sqrt(p), fold at p = 0 (Kuznetsov 2004, sec. 3.3).

    The branch from (p, x) = (1, 1) toward p = -1 turns at the fold and comes back to p = 1
    on x = -1: it is followed through the fold and stops at the range edge.
    """
    m = dynsys.ODE("sn", ["x"], ["p - x**2"], {"p": 1.0})
    b = continue_equilibrium(m, "p", -1.0, x0=[1.0])
    assert b.status == REACHED_BOUND and b.success
    fold = only(b, "fold")
    assert abs(fold.param) < LOC and abs(fold.state[0]) < 1e-5  # x ~ sqrt(p-tolerance)
    assert b.param_values[-1] == pytest.approx(1.0, abs=1e-12)
    assert b.states[-1, 0] == pytest.approx(-1.0, abs=1e-9)
    # stability: x > 0 stable (f_x = -2x < 0), x < 0 unstable
    assert np.all(b.stable[b.states[:, 0] > 1e-6]) and not np.any(b.stable[b.states[:, 0] < -1e-6])
    # eigenvalue stored per point: -2x
    assert np.allclose(b.eigenvalues[:, 0].real, -2.0 * b.states[:, 0], atol=1e-12)
    assert b.param_values.min() > -1e-8  # never past the fold


@pytest.mark.parametrize("s", [1, -1])
def test_hopf_normal_form_and_first_lyapunov_coefficient(s: int) -> None:
    """x' = px - y + s x r^2, y' = x + py + s y r^2 (z' = (p + i) z + s z|z|^2).

    Hopf at p = 0 with omega = 1.  Closed form: in MatCont's normalisation
    <q, q> = <p, q> = 1 (Kuznetsov 2004, sec. 10.2) the first Lyapunov coefficient is
    l1 = 2 Re(c)/omega = 2 s; its sign says subcritical (s = +1) or supercritical (s = -1).
    """
    b = continue_equilibrium(hopf_normal_form(s), "p", 1.0, x0=[0.0, 0.0])
    h = only(b, "hopf")
    assert abs(h.param) < LOC
    assert h.data["frequency"] == pytest.approx(1.0, abs=1e-10)
    assert h.data["period"] == pytest.approx(2 * math.pi, abs=1e-9)
    assert h.data["first_lyapunov"] == pytest.approx(2.0 * s, abs=1e-10)
    assert h.data["criticality"] == ("subcritical" if s > 0 else "supercritical")
    # stable for p < 0, unstable for p > 0
    assert np.all(b.stable[b.param_values < -1e-9]) and not np.any(b.stable[b.param_values > 1e-9])


def test_first_lyapunov_coefficient_matches_guckenheimer_holmes_with_quadratic_terms() -> None:
    """A planar Hopf point with quadratic and cubic terms and omega = 2.

    Independent closed form: Guckenheimer & Holmes (1983), eq. (3.4.11),
    a = [f_xxx + f_xyy + g_xxy + g_yyy]/16 + [f_xy(f_xx + f_yy) - g_xy(g_xx + g_yy)
    - f_xx g_xx + f_yy g_yy]/(16 omega), and l1 = 2a/omega in MatCont's normalisation
    (the relation checked on the pure cubic case above).
    """
    w, a1, a2, a3, c, b1, b2, b3, d = 2.0, 0.3, -0.7, 0.4, -0.25, 0.5, 0.2, -0.6, 0.15
    m = dynsys.ODE("gh", ["x", "y"],
                   [f"p*x - {w}*y + {a1}*x**2 + {a2}*x*y + {a3}*y**2 + {c}*x**3",
                    f"{w}*x + p*y + {b1}*x**2 + {b2}*x*y + {b3}*y**2 + {d}*y**3"], {"p": 0.0})
    fxx, fxy, fyy, fxxx = 2 * a1, a2, 2 * a3, 6 * c
    gxx, gxy, gyy, gyyy = 2 * b1, b2, 2 * b3, 6 * d
    a = (fxxx + gyyy) / 16 + (fxy * (fxx + fyy) - gxy * (gxx + gyy) - fxx * gxx
                              + fyy * gyy) / (16 * w)
    omega, l1 = first_lyapunov_coefficient(m, np.zeros(2), {"p": 0.0})
    assert omega == pytest.approx(w, abs=1e-12)
    assert l1 == pytest.approx(2 * a / w, rel=1e-10)
    # invariant under a rotation of the coordinates (the normalisation |q| = 1 is)
    th = 0.7
    cs, sn = math.cos(th), math.sin(th)
    # x = cs X - sn Y, y = sn X + cs Y; X' = cs x' + sn y', Y' = -sn x' + cs y'
    fx = (f"p*x - {w}*y + {a1}*x**2 + {a2}*x*y + {a3}*y**2 + {c}*x**3")
    gy = (f"{w}*x + p*y + {b1}*x**2 + {b2}*x*y + {b3}*y**2 + {d}*y**3")
    sub = {"x": f"({cs}*X - {sn}*Y)", "y": f"({sn}*X + {cs}*Y)"}

    def rot(e: str) -> str:
        return e.replace("x", "§").replace("y", sub["y"]).replace("§", sub["x"])

    mr = dynsys.ODE("gh_rot", ["X", "Y"], [f"{cs}*({rot(fx)}) + {sn}*({rot(gy)})",
                                           f"-{sn}*({rot(fx)}) + {cs}*({rot(gy)})"],
                    {"p": 0.0})
    _, l1r = first_lyapunov_coefficient(mr, np.zeros(2), {"p": 0.0})
    assert l1r == pytest.approx(l1, rel=1e-9)


def test_large_system_uses_scaled_tests_and_finite_difference_l1() -> None:
    """The supercritical Hopf normal form plus 19 decoupled stable states (z_k' = -k z_k with
    a quadratic coupling z_k' += x^2 that does not feed back): n = 21, so the pair test has
    210 factors (signed geometric mean) and l1 uses finite differences (n > 10).  The Hopf
    point is still p = 0 with omega = 1 and l1 = -2 (the z_k do not enter the x, y equations,
    so the centre-manifold reduction is the planar normal form)."""
    zs = [f"z{k}" for k in range(1, 20)]
    eqs = ["p*x - y - x*(x**2 + y**2)", "x + p*y - y*(x**2 + y**2)"]
    eqs += [f"-{k}*z{k} + x**2" for k in range(1, 20)]
    m = dynsys.ODE("big_hopf", ["x", "y", *zs], eqs, {"p": -0.5})
    b = continue_equilibrium(m, "p", 0.5, x0=np.zeros(21))
    h = only(b, "hopf")
    assert abs(h.param) < LOC and h.data["frequency"] == pytest.approx(1.0, abs=1e-9)
    # finite differences: O(h^2) with h = 1e-4 and round-off eps/h^2 ~ 2e-8
    assert h.data["first_lyapunov"] == pytest.approx(-2.0, abs=1e-6)


def test_symbolic_and_finite_difference_l1_agree() -> None:
    """The two derivative paths of first_lyapunov_coefficient on AUTO's ab reactor (smooth,
    exponential nonlinearity) at its Hopf point: agreement to the FD accuracy (~1e-8)."""
    b = continue_equilibrium(ab_reactor(), "Da", 0.2, start=0.0, x0=[0.0, 0.0])
    h = only(b, "hopf")
    w1, l_sym = first_lyapunov_coefficient(ab_reactor(), h.state, h.params, method="symbolic")
    w2, l_fd = first_lyapunov_coefficient(ab_reactor(), h.state, h.params,
                                          method="finite_differences")
    assert w1 == w2 and l_sym == pytest.approx(l_fd, rel=1e-6)
    with pytest.raises(ValueError, match="method"):
        first_lyapunov_coefficient(ab_reactor(), h.state, h.params, method="exact")


def test_pitchfork_is_a_branch_point_not_a_fold() -> None:
    """x' = px - x^3: the trivial branch meets x = +-sqrt(p) at p = 0 (Kuznetsov sec. 7.1)."""
    m = dynsys.ODE("pf", ["x"], ["p*x - x**3"], {"p": -1.0})
    b = continue_equilibrium(m, "p", 1.0, x0=[0.0])
    bp = only(b, "branch_point")
    assert abs(bp.param) < LOC
    assert not b.points_of("fold") and not b.points_of("hopf")
    # on the trivial branch the eigenvalue is p
    assert np.allclose(b.eigenvalues[:, 0].real, b.param_values, atol=1e-12)


def test_switch_branch_at_pitchfork_and_transcritical() -> None:
    """Branch switching onto the crossing branch: x' = px - x^3 from its branch point at 0
    gives x = +-sqrt(p) (stable, supercritical pitchfork), both halves by ``direction``; the
    logistic map's transcritical point r = 1 on x = 0 gives x* = 1 - 1/r with its flip at 3."""
    m = dynsys.ODE("pf", ["x"], ["p*x - x**3"], {"p": -1.0})
    bp = only(continue_equilibrium(m, "p", 1.0, x0=[0.0]), "branch_point")
    assert bp.meta["parameter"] == "p"
    for direction in (1, -1):
        nb = switch_branch(m, bp, 1.0, direction=direction)
        assert nb.status == REACHED_BOUND and nb.param_values[-1] == pytest.approx(1.0)
        assert np.all(np.sign(nb.states[:, 0]) == direction)
        assert np.max(np.abs(nb.states[:, 0] ** 2 - nb.param_values)) < 1e-9
        assert nb.stable.all()
    # subcritical side: the new branch lies in p > 0 only, so stop < 0 is refused clearly
    with pytest.raises(ValueError, match="other side"):
        switch_branch(m, bp, -1.0)
    lm = dynsys.Map("logistic", ["x"], ["r*x*(1 - x)"], {"r": 2.0})
    tc = only(continue_equilibrium(lm, "r", 2.0, start=0.5, x0=[0.0]), "branch_point")
    nb = switch_branch(lm, tc, 3.5)
    assert np.max(np.abs(nb.states[:, 0] - (1 - 1 / nb.param_values))) < 1e-9
    assert only(nb, "flip").param == pytest.approx(3.0, abs=LOC)
    with pytest.raises(ValueError, match="branch_point"):
        switch_branch(lm, only(nb, "flip"), 3.5)


# ------------------------------------------------------------------------------ maps
def test_logistic_map_flip_and_transcritical() -> None:
    """x -> r x (1 - x): x* = 1 - 1/r has multiplier 2 - r, flip at r = 3 (x* = 2/3);
    x* = 0 exchanges stability with it at r = 1, a branch point (May 1976)."""
    m = dynsys.Map("logistic", ["x"], ["r*x*(1 - x)"], {"r": 2.0})
    b = continue_equilibrium(m, "r", 3.5, x0=[0.5])
    f = only(b, "flip")
    assert abs(f.param - 3.0) < LOC and f.state[0] == pytest.approx(2 / 3, abs=1e-8)
    assert f.data["multiplier"][0] == pytest.approx(-1.0, abs=1e-8)
    assert np.allclose(b.eigenvalues[:, 0].real, 2.0 - b.param_values, atol=1e-10)
    assert np.all(b.stable[b.param_values < 3 - 1e-9])
    assert not np.any(b.stable[b.param_values > 3 + 1e-9])
    zero = continue_equilibrium(m, "r", 2.0, start=0.5, x0=[0.0])
    assert abs(only(zero, "branch_point").param - 1.0) < LOC


def two_cycle_residual(x: np.ndarray, r: np.ndarray) -> np.ndarray:
    """The 2-cycle factor of the logistic map: f(f(x)) - x = -x (r x - r + 1) G(x, r) with
    G = r^2 x^2 - r (r + 1) x + (r + 1), whose roots x = ((r+1) +- sqrt((r+1)(r-3)))/(2r)
    are the 2-cycle (May 1976).  On the fixed-point branch x = 1 - 1/r, G = 3 - r."""
    return r * r * x * x - r * (r + 1) * x + (r + 1)


@pytest.mark.parametrize("options", [None, ArclengthOptions(ds_max=0.02)],
                         ids=["default", "ds_max=0.02"])
def test_logistic_two_cycle_turns_at_the_pitchfork_instead_of_jumping(options) -> None:
    """Regression (issue 9 item 6, "never a silent jump to another branch"): the logistic
    map's 2-cycle continued as fixed points of F o F from r = 3.6 down to 2.9.  The 2-cycle
    exists for r > 3 only and meets the fixed-point branch x = 1 - 1/r at the pitchfork
    r = 3, x = 2/3 (the flip of F), where the curve of 2-cycle points in (x, r) has its vertex
    (curvature r''(x) = 18).  With default options the tracer used to jump onto x = 1 - 1/r
    (status 0 after 13 points, no branch point); with ds_max = 0.02 it turned but the branch
    point and a spurious fold came back unlocated (status -1).  The branch must turn at the
    vertex, come back to r = 3.6 on the other point of the 2-cycle, and report exactly one
    branch point (located, r = 3, x = 2/3) and no fold; the 2-cycle's own flip at
    r = 1 + sqrt(6) (multiplier of F o F = -1) appears on both halves."""
    m = dynsys.Map("logistic2", ["x"], ["r*(r*x*(1 - x))*(1 - r*x*(1 - x))"], {"r": 3.6})
    r0 = 3.6
    x_up = ((r0 + 1) + math.sqrt((r0 + 1) * (r0 - 3))) / (2 * r0)
    b = continue_equilibrium(m, "r", 2.9, start=r0, x0=[x_up], options=options)
    assert b.status == REACHED_BOUND
    r, x = b.param_values, b.states[:, 0]
    # back at the start value on the lower point of the 2-cycle
    lo = ((r0 + 1) - math.sqrt((r0 + 1) * (r0 - 3))) / (2 * r0)
    assert r[-1] == pytest.approx(r0, abs=1e-12) and x[-1] == pytest.approx(lo, abs=1e-9)
    # every point on the 2-cycle (G = 0; on the other branch |G| = |3 - r| >= 0.1 at r = 2.9):
    # the residual of F o F is <= 1e-10 and |dG/dx| / |d(F^2 - x)/dx| is O(1-10) here
    assert np.max(np.abs(two_cycle_residual(x, r))) < 1e-8
    assert r.min() > 3.0 - 1e-9
    bp = only(b, "branch_point")
    # location: Newton on the minimally augmented system, to the Newton tolerance
    assert abs(bp.param - 3.0) < LOC and bp.state[0] == pytest.approx(2 / 3, abs=1e-8)
    # the branch's tangent at the vertex is along x (dr/dx = 0 there); central differences
    # of the Jacobian (h ~ 6e-6) leave ~1e-8
    assert abs(bp.data["tangent"][1]) < 1e-6
    assert not b.points_of("fold")
    flips = b.points_of("flip")
    assert len(flips) == 2 and all(f.success for f in flips)
    for f in flips:
        assert f.param == pytest.approx(1 + math.sqrt(6), abs=LOC)
    # the located branch point is usable: switching gives the fixed points x = 1 - 1/r of F
    nb = switch_branch(m, bp, 2.9)
    assert nb.param_values[-1] == pytest.approx(2.9)
    assert np.max(np.abs(nb.states[:, 0] - (1 - 1 / nb.param_values))) < 1e-9


def test_flip_normal_form_coefficient() -> None:
    """Logistic map at r = 3: c = 9, supercritical.  Independent closed form: the 2-cycle
    x+- = [(r+1) +- sqrt((r+1)(r-3))]/(2r) has half-width^2 (r+1)(r-3)/(4r^2) ~ (r-3)/9, and the
    normal form xi -> -(1+beta) xi + c xi^3 with beta = r - 3 gives xi^2 = beta/c.  The
    one-dimensional formula c = a^2 + b for f = -xi + a xi^2 + b xi^3 (a = -r = -3, b = 0)
    says the same.  Hénon's flip at a = 0.3675 starts the period-doubling cascade: c > 0."""
    m = dynsys.Map("logistic", ["x"], ["r*x*(1 - x)"], {"r": 2.0})
    f = only(continue_equilibrium(m, "r", 3.5, x0=[0.5]), "flip")
    assert f.data["normal_form_coefficient"] == pytest.approx(9.0, rel=1e-9)
    assert f.data["criticality"] == "supercritical"
    cubic = dynsys.Map("cubic", ["x"], ["-x + 0.7*x**2 - 0.2*x**3"], {"p": 0.0})
    assert flip_coefficient(cubic, np.zeros(1), {}) == pytest.approx(0.7 ** 2 - 0.2, rel=1e-12)
    h = dynsys.Map("henon", ["x", "y"], ["1 - a*x**2 + y", "b*x"], {"a": 0.1, "b": 0.3})
    hf = only(continue_equilibrium(h, "a", 1.0, x0=[0.7, 0.2]), "flip")
    assert hf.data["criticality"] == "supercritical"


def test_neimark_sacker_normal_form_coefficient() -> None:
    """Closed form: z -> e^{i theta} z + c z|z|^2 gives d = 2 Re(e^{-i theta} c) in the
    <q,q> = 1 normalisation.  The delayed logistic map (quadratic terms only) has d = -1 at
    a = 2 (supercritical; Aronson et al., Commun. Math. Phys. 83, 303 (1982) describe the
    attracting invariant circle): checked against the circle itself, whose x half-width
    2|z||q_x| with |z|^2 = (|mu| - 1)/(-d) = (a - 2)/2 and |q_x| = 1/sqrt 2 must match the
    iterated orbit to O(a - 2) (measured 7e-4 relative at a = 2.002)."""
    th, c = 0.9, complex(-0.3, 0.2)
    cs, sn = math.cos(th), math.sin(th)
    cubic = dynsys.Map("ns_nf", ["x", "y"],
                       [f"{cs}*x - {sn}*y + ({c.real}*x - {c.imag}*y)*(x**2 + y**2)",
                        f"{sn}*x + {cs}*y + ({c.imag}*x + {c.real}*y)*(x**2 + y**2)"],
                       {"p": 0.0})
    theta, d = neimark_sacker_coefficient(cubic, np.zeros(2), {})
    assert theta == pytest.approx(th, abs=1e-12)
    assert d == pytest.approx(2 * (np.exp(-1j * th) * c).real, rel=1e-10)
    m = dynsys.Map("delayed_logistic", ["x", "y"], ["y", "a*y*(1 - x)"], {"a": 1.5})
    ns = only(continue_equilibrium(m, "a", 2.5, x0=[1 / 3, 1 / 3]), "neimark_sacker")
    d = ns.data["normal_form_coefficient"]
    assert ns.data["criticality"] == "supercritical"
    a = 2.002
    orbit = m.iterate([1 - 1 / a + 0.01, 1 - 1 / a], 20000, {"a": a}, transient=400000)[0]
    width = (orbit[:, 0].max() - orbit[:, 0].min()) / 2
    predicted = 2 * math.sqrt((a - 2) / 2 / -d) / math.sqrt(2)  # |mu| - 1 = (a - 2)/2
    assert width == pytest.approx(predicted, rel=5e-3)  # O(a - 2) = 2e-3 corrections


def test_map_fold_multiplier_plus_one() -> None:
    """x -> x + p - x^2: fixed points x = +-sqrt(p), multiplier 1 - 2x, fold at p = 0."""
    m = dynsys.Map("fold_map", ["x"], ["x + p - x**2"], {"p": 1.0})
    b = continue_equilibrium(m, "p", -1.0, x0=[1.0])
    f = only(b, "fold")
    assert abs(f.param) < LOC
    assert f.data["multiplier"] == [1.0, 0.0]


def test_delayed_logistic_map_neimark_sacker() -> None:
    """x' = y, y' = a y (1 - x): fixed point x = y = 1 - 1/a, multipliers solve
    mu^2 - mu + (a - 1) = 0, so |mu| = 1 at a = 2 with mu = exp(+-i pi/3)
    (Kuznetsov 2004, example 4.1 / Maynard Smith's delayed logistic map)."""
    m = dynsys.Map("delayed_logistic", ["x", "y"], ["y", "a*y*(1 - x)"], {"a": 1.5})
    b = continue_equilibrium(m, "a", 2.5, x0=[1 / 3, 1 / 3])
    ns = only(b, "neimark_sacker")
    assert abs(ns.param - 2.0) < LOC
    assert ns.state == pytest.approx([0.5, 0.5], abs=1e-8)
    assert ns.data["angle"] == pytest.approx(math.pi / 3, abs=1e-7)
    assert ns.data["modulus"] == pytest.approx(1.0, abs=1e-8)


def test_henon_flip() -> None:
    """Hénon map x' = 1 - a x^2 + y, y' = b x (b = 0.3): the fixed point with x > 0
    period-doubles at a = 3 (1 - b)^2 / 4 = 0.3675 (Hénon 1976)."""
    m = dynsys.Map("henon", ["x", "y"], ["1 - a*x**2 + y", "b*x"], {"a": 0.1, "b": 0.3})
    b = continue_equilibrium(m, "a", 1.0, x0=[0.7, 0.2])
    f = only(b, "flip")
    assert abs(f.param - 0.3675) < LOC
    x = (-(1 - 0.3) + math.sqrt((1 - 0.3) ** 2 + 4 * 0.3675)) / (2 * 0.3675)
    assert f.state == pytest.approx([x, 0.3 * x], abs=1e-8)


# ------------------------------------------------------------------------ Lorenz, ab
def _fd_first_lyapunov(model: Model, x: np.ndarray, params: dict, h: float = 1e-4) -> float:
    """l1 by the same invariant formula with B and C from central differences of the compiled
    Jacobian (an independent path to the derivatives).  Error O(h^2) ~ 1e-8 relative for
    smooth f, round-off ~ eps/h^2 ~ 2e-8 on C."""
    pv = model.param_vector(params)

    def jac(y: np.ndarray) -> np.ndarray:
        return model.compiled.eval_jac(0.0, y, pv)

    def b_real(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return (jac(x + h * v) - jac(x - h * v)) @ u / (2 * h)

    def c_real(u: np.ndarray, v: np.ndarray, w: np.ndarray) -> np.ndarray:
        return (jac(x + h * (v + w)) - jac(x + h * (v - w)) - jac(x - h * (v - w))
                + jac(x - h * (v + w))) @ u / (4 * h * h)

    def bform(u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return b_real(u, v.real) + 1j * b_real(u, v.imag)

    def cform(u: np.ndarray, v: np.ndarray, w: np.ndarray) -> np.ndarray:
        return (c_real(u, v.real, w.real) - c_real(u, v.imag, w.imag)
                + 1j * (c_real(u, v.real, w.imag) + c_real(u, v.imag, w.real)))

    a = jac(x)
    ev, vr = np.linalg.eig(a)
    k = int(np.argmin(np.abs(ev.real) + (ev.imag <= 0) * 1e9))
    w = ev[k].imag
    q = vr[:, k] / np.linalg.norm(vr[:, k])
    evl, vl = np.linalg.eig(a.T)
    p = vl[:, int(np.argmin(np.abs(evl + 1j * w)))]
    p = p / np.conj(np.vdot(p, q))
    qb = q.conj()
    h11 = np.linalg.solve(a, bform(q, qb))
    h20 = np.linalg.solve(2j * w * np.eye(x.size) - a, bform(q, q))
    val = np.vdot(p, cform(q, q, qb)) - 2 * np.vdot(p, bform(q, h11)) + np.vdot(p, bform(qb, h20))
    return float(val.real / (2 * w))


def test_lorenz_branch_point_and_subcritical_hopf() -> None:
    """Lorenz (sigma = 10, beta = 8/3) in rho.

    Closed forms (Sparrow, *The Lorenz Equations*, 1982, ch. 1; issue 9): the origin has a
    branch point (pitchfork) at rho = 1; on C+- = (+-sqrt(beta(rho-1)), ..., rho - 1) the Hopf
    point is rho_H = sigma (sigma + beta + 3)/(sigma - beta - 1) = 470/19 = 24.7368, state
    (+-7.95602, +-7.95602, 23.7368), frequency omega^2 = beta (sigma + rho_H) (the middle
    coefficient of lambda^3 + (sigma + beta + 1) lambda^2 + beta (sigma + rho) lambda
    + 2 sigma beta (rho - 1)) -> onset period 2 pi/omega = 0.65283; the bifurcation is
    subcritical (l1 > 0).
    The origin also has a neutral saddle (eigenvalues -beta and +beta, from
    beta^2 + (sigma + 1) beta + sigma (1 - rho) = 0, so rho = 1 + (beta^2 + 11 beta)/10
    = 418/90), which must not be reported as Hopf.
    """
    from dynsys.models.classic import lorenz

    m = lorenz()
    sigma, beta = 10.0, 8.0 / 3.0
    origin = continue_equilibrium(m, "rho", 30.0, start=0.5, x0=[0.0, 0.0, 0.0])
    assert abs(only(origin, "branch_point").param - 1.0) < LOC
    ns = only(origin, "neutral_saddle")
    # -beta and +beta: beta^2 + (sigma+1) beta + sigma (1 - rho) = 0
    assert abs(ns.param - (1 + (beta ** 2 + (sigma + 1) * beta) / sigma)) < LOC
    assert not origin.points_of("hopf")
    rho0 = 2.0
    x0 = math.sqrt(beta * (rho0 - 1))
    c = continue_equilibrium(m, "rho", 30.0, start=rho0, x0=[x0, x0, rho0 - 1])
    h = only(c, "hopf")
    rho_h = sigma * (sigma + beta + 3) / (sigma - beta - 1)
    assert rho_h == pytest.approx(470 / 19, abs=1e-12)
    assert abs(h.param - rho_h) < LOC
    # published digits (5 and 4 decimals): half a unit of the last digit
    assert h.state[:2] == pytest.approx([7.95602, 7.95602], abs=5e-6)
    assert h.state[2] == pytest.approx(23.7368, abs=5e-5)
    assert h.state[2] == pytest.approx(rho_h - 1, abs=1e-9)  # z = rho - 1 on C+-
    omega = math.sqrt(beta * (sigma + rho_h))
    assert h.data["frequency"] == pytest.approx(omega, rel=1e-9)
    assert h.data["period"] == pytest.approx(0.65283, abs=5e-6)
    assert h.data["criticality"] == "subcritical" and h.data["first_lyapunov"] > 0
    l1_fd = _fd_first_lyapunov(m, h.state, h.params)
    assert h.data["first_lyapunov"] == pytest.approx(l1_fd, rel=1e-6)
    # stable before the Hopf point, unstable after
    assert np.all(c.stable[c.param_values < rho_h - 1e-6])
    assert not np.any(c.stable[c.param_values > rho_h + 1e-6])


def test_lorenz_find_branches_follows_the_pitchfork_parabola() -> None:
    """From rho = 2 down to 0.5: the origin (branch point at 1) and C+, which turns through
    the pitchfork at rho = 1 and returns to rho = 2 as C-; C- is therefore not continued
    again, and the fold of the parabola is reported once, as the branch point."""
    from dynsys.models.classic import lorenz

    bs = find_branches(lorenz(), "rho", 0.5, start=2.0)
    assert len(bs) == 2
    kinds = sorted(len(b.special_points) for b in bs)
    assert kinds == [1, 1]
    for b in bs:
        assert abs(only(b, "branch_point").param - 1.0) < 1e-7


def ab_reactor() -> Model:
    return dynsys.ODE("ab", ["u1", "u2"],
                      ["-u1 + Da*(1 - u1)*exp(u2)",
                       "-u2 + B*Da*(1 - u1)*exp(u2) - beta*u2"],
                      {"Da": 0.0, "B": 14.0, "beta": 2.0})


def test_ab_reactor_folds_hopf_and_neutral_saddle() -> None:
    """AUTO-07P demo ``ab`` (Doedel et al., AUTO-07P manual, ch. 'ab'; issue 9): B = 14,
    beta = 2, continuation in Da from the trivial state at Da = 0.  Published: folds at
    Da = 0.105739 and 0.0889318, Hopf at 0.130900; the neutral saddle (a real pair +-lambda)
    near 0.10571 must not be reported as a Hopf point."""
    b = continue_equilibrium(ab_reactor(), "Da", 0.2, start=0.0, x0=[0.0, 0.0])
    folds = sorted(s.param for s in b.points_of("fold"))
    assert folds == pytest.approx([0.0889318, 0.105739], abs=5e-7)  # published digits
    h = only(b, "hopf")
    assert h.param == pytest.approx(0.130900, abs=5e-7)
    nsad = only(b, "neutral_saddle")
    assert nsad.param == pytest.approx(0.10571, abs=5e-6)
    ev = nsad.data["eigenvalues"]
    assert ev[0] == pytest.approx(-ev[1], abs=1e-7)
    # l1 against finite-difference derivatives (same formula, independent derivatives)
    assert h.data["first_lyapunov"] == pytest.approx(
        _fd_first_lyapunov(ab_reactor(), h.state, h.params), rel=1e-5)
    # order along the branch: fold, neutral saddle region, fold, Hopf
    assert [s.type for s in b.special_points if s.type != "neutral_saddle"] == [
        "fold", "fold", "hopf"]


# -------------------------------------------------------------------------- particle
def _augmented_root(model: Model, params: dict, guess: np.ndarray, which: str) -> float:
    """b3 of a fold (det J = 0) or Hopf point (Hurwitz determinant Delta_{n-1} = 0 of the
    characteristic polynomial) by scipy.optimize.fsolve on (f(x, b3) = 0, condition = 0),
    with the NumPy-lambdified model: independent of the continuation code."""
    from scipy.optimize import fsolve

    names = model.param_names
    ib = names.index("b3")

    def cond(z: np.ndarray) -> np.ndarray:
        pv = model.param_vector(params).copy()
        pv[ib] = z[-1]
        x = z[:-1]
        f = np.asarray(model.numpy_rhs(pv)(0.0, x))
        jac = np.asarray(model.numpy_jac(pv)(0.0, x))
        if which == "fold":
            g = np.linalg.det(jac)
        else:  # lambda^4 + a1 l^3 + a2 l^2 + a3 l + a4: Delta_3 = a1 a2 a3 - a3^2 - a1^2 a4
            _, a1, a2, a3, a4 = np.poly(jac)
            g = a1 * a2 * a3 - a3 ** 2 - a1 ** 2 * a4
        return np.append(f, g)

    z, info, ier, msg = fsolve(cond, guess, full_output=True, xtol=1e-13)
    assert ier == 1, msg
    return float(z[-1])


def test_particle_revolution_saddle_node_and_hopf() -> None:
    """The particle at gamma = 1 along b3 (rotation-reduced chart X, Y, v, omega, where the
    revolution states are equilibria).

    Revolution II (omega Y > 0) is born in a saddle-node, revolution I (omega Y < 0) loses
    stability in a supercritical Hopf bifurcation (the quasi-periodic I cycle is born).
    notes/issue-3-analysis.md brackets them by hand: saddle-node in (0.45, 0.5), Hopf in
    (0.60, 0.65).  Both values are checked against fsolve on the minimally augmented system.
    """
    from dynsys.models.classic import particle

    m = particle()
    prm = {"gamma": 1.0}
    rev1 = continue_equilibrium(m, "b3", 1.0, start=0.5, params=prm,
                                x0=[0.1169, -0.4594, 1.0288, 1.2452])
    h = only(rev1, "hopf")
    assert 0.60 < h.param < 0.65
    assert h.data["criticality"] == "supercritical"
    assert h.state[3] * h.state[1] < 0  # revolution I
    guess = np.append(h.state, h.param + 1e-3)
    assert h.param == pytest.approx(_augmented_root(m, prm, guess, "hopf"), abs=1e-9)
    rev2 = continue_equilibrium(m, "b3", 0.2, start=0.5, params=prm,
                                x0=[-0.5, -0.7071, 0.8660, -0.7071])
    sn = only(rev2, "fold")
    assert 0.45 < sn.param < 0.5
    assert sn.state[3] * sn.state[1] > 0  # revolution II
    guess = np.append(sn.state, sn.param + 1e-3)
    assert sn.param == pytest.approx(_augmented_root(m, prm, guess, "fold"), abs=1e-9)
    # the node (stable, revolution II) and the saddle meet there; the branch returns to 0.5
    assert rev2.stable[0] and not rev2.stable[-1]
    assert rev2.param_values[-1] == pytest.approx(0.5, abs=1e-12)


# ------------------------------------------------------------------------ bad input
def test_bad_input_is_refused_before_work() -> None:
    m = dynsys.ODE("sn", ["x"], ["p - x**2"], {"p": 1.0, "q": 0.0})
    with pytest.raises(ValueError, match="unknown parameter 'r'.*valid: p, q"):
        continue_equilibrium(m, "r", 1.0, x0=[1.0])
    with pytest.raises(ValueError, match="stop equals start"):
        continue_equilibrium(m, "p", 1.0, x0=[1.0])
    with pytest.raises(ValueError, match="finite"):
        continue_equilibrium(m, "p", float("nan"), x0=[1.0])
    with pytest.raises(ValueError, match="finite"):
        continue_equilibrium(m, "p", 2.0, start=float("inf"), x0=[1.0])
    with pytest.raises(ValueError):
        continue_equilibrium(m, "p", 2.0, params={"q": float("nan")}, x0=[1.0])
    with pytest.raises(ValueError, match="x0 must have shape"):
        continue_equilibrium(m, "p", 2.0, x0=[1.0, 2.0])
    with pytest.raises(ValueError, match="NaN or inf"):
        continue_equilibrium(m, "p", 2.0, x0=[float("nan")])
    # p = -1: p - x^2 has no real root, Newton from x0 = 1 cannot converge
    with pytest.raises(ValueError, match="start does not converge"):
        continue_equilibrium(m, "p", 0.0, start=-1.0, x0=[1.0])
    with pytest.raises(TypeError, match="Model"):
        continue_equilibrium(object(), "p", 2.0)
    with pytest.raises(TypeError, match="number"):
        continue_equilibrium(m, "p", "2", x0=[1.0])
    with pytest.raises(TypeError, match="ArclengthOptions"):
        continue_equilibrium(m, "p", 2.0, x0=[1.0], options={"ds": 0.1})


def test_start_found_by_find_equilibria_and_max_points_status() -> None:
    """Without x0 the start is an equilibrium from find_equilibria (here x = +-1 at p = 1)."""
    m = dynsys.ODE("sn", ["x"], ["p - x**2"], {"p": 1.0})
    b = continue_equilibrium(m, "p", 2.0, options=ArclengthOptions(max_points=4))
    assert abs(abs(b.states[0, 0]) - 1.0) < 1e-10
    assert b.status == 1 and len(b) == 4 and b.success


def test_isola_is_followed_around_its_fold_back_to_the_start_value() -> None:
    """x' = 1 - x^2 - p^2: the equilibria form the unit circle (an isola).  From (p, x) =
    (0, 1) toward p = 2 the branch turns at the fold p = 1 (x = 0) and ends on the range edge
    p = 0 at x = -1 (the start value is an edge too; trace's CLOSED_LOOP status is tested on
    the same circle in test_arclength.py)."""
    m = dynsys.ODE("isola", ["x"], ["1 - x**2 - p**2"], {"p": 0.0})
    b = continue_equilibrium(m, "p", 2.0, start=0.0, x0=[1.0])
    assert b.status == REACHED_BOUND
    assert only(b, "fold").param == pytest.approx(1.0, abs=LOC)
    assert b.param_values[-1] == pytest.approx(0.0, abs=1e-12)
    assert b.states[-1, 0] == pytest.approx(-1.0, abs=1e-9)
    assert np.max(np.abs(b.states[:, 0] ** 2 + b.param_values ** 2 - 1)) < 1e-9
    # f_x = -2x: the upper half is stable, the lower half unstable
    assert np.array_equal(b.stable, b.states[:, 0] > 0)


def test_compiled_corrector_matches_the_python_one() -> None:
    """The compiled predictor-corrector (EquilibriumProblem.step) and trace's Python corrector
    take the same steps: the same points to round-off, the same located Hopf point."""
    from dynsys.analysis.continuation.arclength import trace
    from dynsys.analysis.continuation.equilibria import EquilibriumProblem
    from dynsys.models.classic import lorenz

    m = lorenz()
    rho0 = 2.0
    x0 = math.sqrt(8 / 3 * (rho0 - 1))
    u0 = np.array([x0, x0, rho0 - 1, rho0])
    prob = EquilibriumProblem(m, "rho", m.param_vector({"rho": rho0}))
    kw = {"bounds": [(3, rho0, 30.0)], "tests": prob.tests}
    fast = trace(prob.residual, prob.jacobian, u0, corrector=prob.step, **kw)
    slow = trace(prob.residual, prob.jacobian, u0, **kw)
    assert fast.u.shape == slow.u.shape
    assert np.max(np.abs(fast.u - slow.u)) < 1e-10
    assert [e.test for e in fast.events] == [e.test for e in slow.events] == [1]
    assert abs(fast.events[0].u[-1] - slow.events[0].u[-1]) < 1e-12
