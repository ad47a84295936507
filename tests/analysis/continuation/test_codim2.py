"""Two-parameter curves of folds and Hopf points and their codimension-2 points.

Independent references: closed forms of the cusp, Bogdanov–Takens and Bautin normal forms
(Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed., ch. 8), the characteristic
polynomial of the Jacobian solved by ``scipy.optimize.fsolve`` (a second method), the
T -> -T symmetry of the extended Lorenz-84 model, and BifurcationKit.jl's test
``test/hopf_codim_2/lorenz84.jl`` (R. Veltz, BifurcationKit.jl).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import fsolve

from dynsys.analysis.continuation.branch import Branch, SpecialPoint
from dynsys.analysis.continuation.codim2 import continue_bifurcation
from dynsys.analysis.continuation.curve import ArclengthOptions
from dynsys.analysis.continuation.normal_forms import (
    first_lyapunov_coefficient,
    first_lyapunov_on_hopf_curve,
)
from dynsys.core.model import ODE, Map

# Newton converges to ||H|| <= 1e-10 and events are located to 1e-11 in arclength, so
# parameters on the curves are right to ~1e-9 where the curve is not degenerate.
TOL = 1e-8


@pytest.fixture(scope="module")
def cusp():
    return ODE("cusp", ["x"], ["b1 + b2*x - x**3"], {"b1": 0.0, "b2": 1.0})


@pytest.fixture(scope="module")
def bt():
    # x' = y, y' = b1 + b2 y + x^2 + s x y with s = -1
    return ODE("bt", ["x", "y"], ["y", "b1 + b2*y + x**2 - x*y"], {"b1": 0.0, "b2": 1.0})


@pytest.fixture(scope="module")
def bautin():
    r2 = "(x**2 + y**2)"
    return ODE("bautin", ["x", "y"],
               [f"b1*x - y + {r2}*b2*x - {r2}**2*x", f"x + b1*y + {r2}*b2*y - {r2}**2*y"],
               {"b1": 0.0, "b2": 1.0})


def test_cusp_normal_form(cusp):
    """x' = b1 + b2 x - x^3: fold curve 27 b1^2 = 4 b2^3, cusp at the origin."""
    x = math.sqrt(1 / 3)
    start = SpecialPoint("fold", 0, -2 * x**3 + 1e-3, np.array([x + 0.01]),
                         {"b1": -2 * x**3, "b2": 1.0})   # a rough start: corrected
    br = continue_bifurcation(cusp, start, "b2", -1.0, param="b1")
    assert isinstance(br, Branch) and br.kind == "fold" and br.parameter2 == "b2"
    b1, b2 = br.param_values, br.param2_values
    # on the curve b1 = -2x^3, b2 = 3x^2 with |x| <= 1: |27 b1^2 - 4 b2^3| ~ 108 |x|^5 dx
    assert np.max(np.abs(27 * b1**2 - 4 * b2**3)) < 1e-8
    # the curve turns at the cusp and comes back to b2 = 1 on the other fold (x < 0)
    assert br.status == 0 and b2[-1] == pytest.approx(1.0) and br.states[-1, 0] < 0
    (cp,) = br.special_points
    assert cp.type == "cusp" and cp.status == 0
    assert abs(cp.param) < TOL and abs(cp.params["b2"]) < TOL and abs(cp.state[0]) < 1e-6


def test_bogdanov_takens_normal_form(bt):
    """Fold curve b1 = 0 meets BT at b2 = 0; the Hopf curve b1 = -x^2, b2 = x (x < 0)
    ends there and continues as a neutral saddle (kappa < 0)."""
    fold = SpecialPoint("fold", 0, 0.0, np.array([0.0, 0.0]), {"b1": 0.0, "b2": 1.0})
    br = continue_bifurcation(bt, fold, "b2", -1.0, param="b1")
    assert np.max(np.abs(br.param_values)) < 1e-12 and br.param2_values[-1] == -1.0
    (p,) = br.special_points
    assert p.type == "bogdanov_takens" and abs(p.params["b2"]) < TOL
    xh = -0.5
    hopf = SpecialPoint("hopf", 0, -xh**2, np.array([xh, 0.0]), {"b1": -xh**2, "b2": xh})
    hb = continue_bifurcation(bt, hopf, "b2", 0.5, param="b1")
    x = hb.states[:, 0]
    assert np.max(np.abs(hb.param_values + x**2)) < 1e-9
    assert np.max(np.abs(hb.param2_values - x)) < 1e-9
    (q,) = hb.special_points
    assert q.type == "bogdanov_takens" and abs(q.param) < TOL and abs(q.params["b2"]) < TOL
    # omega^2 = kappa = det J = -2x on the Hopf part, NaN on the neutral-saddle part
    omega = np.array(hb.meta["frequency"], dtype=float)
    hopf_part = x < -1e-6
    assert np.allclose(omega[hopf_part] ** 2, -2 * x[hopf_part], rtol=1e-8)
    assert np.all(np.isnan(omega[x > 1e-6]))


def test_bautin_normal_form(bautin):
    r"""z' = (b1 + i) z + b2 z|z|^2 - z|z|^4 in z = x + iy: Hopf curve b1 = 0 with omega = 1;
    with <q, q> = 1 the coordinate is zeta = z / sqrt 2, so l1 = 2 b2 (see
    first_lyapunov_coefficient); the Bautin point is b2 = 0."""
    for b2 in (1.0, -0.5, 0.3):
        p = np.array([0.0, b2])
        omega, l1 = first_lyapunov_coefficient(bautin, np.zeros(2), p, omega=1.0)
        assert omega == pytest.approx(1.0, abs=1e-12)
        assert l1 == pytest.approx(2 * b2, abs=1e-12)
        assert first_lyapunov_on_hopf_curve(bautin, np.zeros(2), p, 1.0) == pytest.approx(
            2 * b2, abs=1e-12)
    start = SpecialPoint("hopf", 0, 0.0, np.zeros(2), {"b1": 0.0, "b2": 1.0})
    hb = continue_bifurcation(bautin, start, "b2", -1.0, param="b1")
    assert hb.kind == "hopf" and np.max(np.abs(hb.param_values)) < 1e-12
    assert np.allclose(hb.meta["frequency"], 1.0, atol=1e-12)
    (gh,) = hb.special_points
    assert gh.type == "bautin" and abs(gh.params["b2"]) < TOL
    assert gh.data["frequency"] == pytest.approx(1.0)


def test_l1_of_a_hopf_curve_point_is_the_one_first_lyapunov_coefficient():
    """Lorenz's Hopf point rho = 470/19: l1 > 0 (subcritical, the issue's reference); a
    Hopf curve's test function is the same function with the curve's omega = sqrt(kappa)."""
    from dynsys.models.classic import CATALOGUE

    m = CATALOGUE["lorenz"]()
    rho = 470 / 19
    beta = 8 / 3
    c = math.sqrt(beta * (rho - 1))
    x = np.array([c, c, rho - 1])
    p = m.param_vector({"rho": rho})
    jac = m.compiled.eval_jac(0.0, x, p)
    omega = float(np.max(np.linalg.eigvals(jac).imag))
    w2, l1 = first_lyapunov_coefficient(m, x, p)
    assert l1 > 0 and w2 == pytest.approx(omega, rel=1e-10)
    assert first_lyapunov_on_hopf_curve(m, x, p, omega**2) == pytest.approx(l1, rel=1e-12)
    assert math.isnan(first_lyapunov_on_hopf_curve(m, x, p, -1.0))


# ---------------------------------------------------------------- extended Lorenz-84
L84 = {"alpha": 0.25, "beta": 1.0, "G": 0.25, "delta": 1.04, "gamma": 0.987, "F": 3.0,
       "T": 0.04}
Z0 = [2.9787004394953343, -0.03868302503393752, 0.058232737694740085, -0.02105288273117459]


@pytest.fixture(scope="module")
def lorenz84():
    """BifurcationKit's extended Lorenz-84 model (test/hopf_codim_2/lorenz84.jl)."""
    return ODE("lorenz84", ["X", "Y", "Z", "U"], [
        "-Y**2 - Z**2 - alpha*X + alpha*F - gamma*U**2",
        "X*Y - beta*X*Z - Y + G",
        "beta*X*Y + X*Z - Z",
        "-delta*U + gamma*U*X + T"], L84)


@pytest.fixture(scope="module")
def l84_branch(lorenz84):
    from dynsys.analysis.continuation.equilibria import continue_equilibrium

    return continue_equilibrium(lorenz84, "F", -1.5, start=3.0, params=L84, x0=Z0,
                                options=ArclengthOptions(ds=1e-3, ds_max=0.025))


def _charpoly_solve(model, kind, guess):
    """BT: f = 0, c0 = c1 = 0; ZH: f = 0, c0 = 0, a0 = a2 a1 for the cubic factor
    lambda^3 + a2 lambda^2 + a1 lambda + a0 (a pair +-i sqrt(a1)). Unknowns (x, F, T)."""
    def eqs(y):
        x, p = y[:4], model.param_vector({**L84, "F": y[4], "T": y[5]})
        c = np.poly(model.compiled.eval_jac(0.0, x, p))   # [1, a2, a1, a0, c0]
        extra = [c[4], c[3]] if kind == "bogdanov_takens" else [c[4], c[3] - c[1] * c[2]]
        return np.concatenate([model.compiled.eval_rhs(0.0, x, p), extra])

    sol, info, ier, _ = fsolve(eqs, guess, full_output=True, xtol=1e-13)
    assert ier == 1 and np.max(np.abs(info["fvec"])) < 1e-12
    return sol


def test_lorenz84_one_parameter(l84_branch):
    """BifurcationKit's bisection intervals (lorenz84.jl): Hopf (2.859863413561998,
    2.859897757930758), (2.467211879219629, 2.467246154619121), (1.619657484413436,
    1.6196654620692468); fold (1.546648372620807, 1.5466483727182652)."""
    hopf = sorted(sp.param for sp in l84_branch.points_of("hopf"))
    (fold,) = l84_branch.points_of("fold")
    for value, (lo, hi) in zip(hopf, [(1.619657484413436, 1.6196654620692468),
                                      (2.467211879219629, 2.467246154619121),
                                      (2.859863413561998, 2.859897757930758)]):
        assert lo - 1e-9 <= value <= hi + 1e-9
    assert 1.546648372620807 - 1e-9 <= fold.param <= 1.5466483727182652 + 1e-9


def test_lorenz84_fold_curve(lorenz84, l84_branch):
    """The fold curve in (F, T) from T = 0.04 down: BT, ZH, CP, ZH, BT.

    BifurcationKit reports (its bisection ends, rtol 1e-5 / atol 1e-8 there) BT at
    T = 0.02058724 and -0.02135893, ZH at 4.983e-5 and -4.5281e-4.  The model is symmetric
    under (U, T) -> (-U, -T), so the exact points come in pairs +-T; solving the
    characteristic-polynomial conditions with fsolve gives BT at T = +-0.0209401697 and
    ZH at +-1.26540834e-4 (F = 1.44671670, 1.28341930): BifurcationKit's values are
    within its detection intervals (|dT| < 5e-4) of these, ours agree with them to 1e-9.
    """
    (fold,) = l84_branch.points_of("fold")
    br = continue_bifurcation(lorenz84, fold, "T", -0.1, stop=(-1.5, 3.2))
    assert br.status == 0 and br.param2_values[-1] == pytest.approx(-0.1)
    types = [sp.type for sp in br.special_points]
    assert types == ["bogdanov_takens", "zero_hopf", "cusp", "zero_hopf", "bogdanov_takens"]
    assert all(sp.status == 0 for sp in br.special_points)
    bk = {0: 0.02058724, 1: 4.983e-5, 3: -4.5281e-4, 4: -0.02135893}
    for k, sp in enumerate(br.special_points):
        T = sp.params["T"]
        if sp.type == "cusp":
            assert abs(T) < 1e-9    # on the symmetry plane U = T = 0
            continue
        guess = np.concatenate([sp.state, [sp.param, T]]) * (1 + 1e-3)
        ref = _charpoly_solve(lorenz84, sp.type, guess)
        assert sp.param == pytest.approx(ref[4], abs=1e-9)
        assert T == pytest.approx(ref[5], abs=1e-9)
        assert abs(T - bk[k]) < 5e-4
    assert br.special_points[0].params["T"] == pytest.approx(0.0209401697, abs=1e-9)
    assert br.special_points[1].params["T"] == pytest.approx(1.26540834e-4, abs=1e-11)
    assert br.special_points[1].data["frequency"] == pytest.approx(1.09905164, abs=1e-7)
    # the pairs are mirror images
    assert br.special_points[0].params["T"] == pytest.approx(
        -br.special_points[4].params["T"], abs=1e-9)


def test_lorenz84_hopf_curves(lorenz84, l84_branch):
    """Hopf curves meet the fold curve's codimension-2 points (a consistency check of two
    different augmented systems), and the Bautin point's frequency is BifurcationKit's
    nf.ω = 0.6903636672622595 (atol 1e-5 there)."""
    hopf = sorted(l84_branch.points_of("hopf"), key=lambda sp: sp.param)
    h1 = continue_bifurcation(lorenz84, hopf[0], "T", -0.1, stop=(-1.5, 3.2))
    types = [sp.type for sp in h1.special_points]
    assert types == ["bogdanov_takens", "bogdanov_takens", "bautin", "hopf_hopf"]
    for sp, T in zip(h1.special_points[:2], (0.0209401697, -0.0209401697)):
        assert sp.params["T"] == pytest.approx(T, abs=1e-9)
        assert sp.param == pytest.approx(1.4467167011, abs=1e-9)
    gh = h1.special_points[2]
    assert gh.data["frequency"] == pytest.approx(0.6903636672622595, abs=1e-5)
    assert abs(gh.data["first_lyapunov"]) < 1e-8
    h3 = continue_bifurcation(lorenz84, hopf[2], "T", -0.1, stop=(-1.5, 3.2))
    assert [sp.type for sp in h3.special_points] == ["hopf_hopf", "zero_hopf", "zero_hopf",
                                                     "hopf_hopf"]
    # double-Hopf points: where the two Hopf curves cross, each carrying the other's
    # frequency; BifurcationKit (hp_codim2_test): T = +0.02627393 (rtol 1e-5) and
    # -0.02627430 (its detection value; the symmetric pair is +-0.0262739430)
    hh1 = h1.points_of("hopf_hopf")[0]
    hh3 = h3.points_of("hopf_hopf")[-1]
    assert hh1.params["T"] == pytest.approx(hh3.params["T"], abs=1e-9)
    assert hh1.param == pytest.approx(hh3.param, abs=1e-9)
    assert hh1.data["frequency"] == pytest.approx(hh3.data["frequency2"], abs=1e-8)
    assert hh3.data["frequency"] == pytest.approx(hh1.data["frequency2"], abs=1e-8)
    assert h3.special_points[0].params["T"] == pytest.approx(0.02627393, rel=1e-5)
    assert hh1.params["T"] == pytest.approx(-0.02627430, rel=2e-5)
    zh = h3.points_of("zero_hopf")
    assert [sp.params["T"] for sp in zh] == pytest.approx([1.26540834e-4, -1.26540834e-4],
                                                          abs=1e-11)
    assert all(sp.param == pytest.approx(1.2834192961, abs=1e-8) for sp in zh)


def test_branch_round_trip(bt, tmp_path):
    fold = SpecialPoint("fold", 0, 0.0, np.array([0.0, 0.0]), {"b1": 0.0, "b2": 1.0})
    br = continue_bifurcation(bt, fold, "b2", 0.5, param="b1", tests=False)
    assert br.special_points == () and br.param2_values[-1] == 0.5
    br.save(tmp_path / "fold.json")
    back = Branch.load(tmp_path / "fold.json")
    assert np.array_equal(back.param2_values, br.param2_values)
    assert back.parameter2 == "b2"


@pytest.mark.parametrize("change, error", [
    (dict(param2="nope"), ValueError),
    (dict(param2="b1"), ValueError),         # the continued parameter itself
    (dict(stop2=1.0), ValueError),           # the start value: nothing to do
    (dict(stop2=float("nan")), ValueError),
    (dict(point="branch_point"), ValueError),
    (dict(point=42), TypeError),
    (dict(param="nope"), ValueError),
])
def test_bad_input(bt, change, error):
    fold = SpecialPoint("fold", 0, 0.0, np.array([0.0, 0.0]), {"b1": 0.0, "b2": 1.0})
    kwargs = dict(point=fold, param2="b2", stop2=-1.0, param="b1")
    kwargs.update(change)
    if kwargs["point"] == "branch_point":
        kwargs["point"] = SpecialPoint("branch_point", 0, 0.0, np.zeros(2),
                                       {"b1": 0.0, "b2": 1.0})
    with pytest.raises(error):
        continue_bifurcation(bt, kwargs.pop("point"), kwargs.pop("param2"),
                             kwargs.pop("stop2"), **kwargs)


def test_bad_system():
    logistic = Map("logistic", ["x"], ["r*x*(1 - x)"], {"r": 3.0, "s": 0.0})
    fold = SpecialPoint("fold", 0, 3.0, np.array([0.5]), {"r": 3.0, "s": 0.0})
    hopf = SpecialPoint("hopf", 0, 3.0, np.array([0.5]), {"r": 3.0, "s": 0.0})
    with pytest.raises(ValueError, match="'fold', 'flip', 'neimark_sacker'"):
        continue_bifurcation(logistic, hopf, "s", 1.0, param="r")  # a map has no Hopf points
    with pytest.raises(TypeError):
        continue_bifurcation("lorenz", fold, "s", 1.0)


def test_start_does_not_converge(bt):
    far = SpecialPoint("fold", 0, 5.0, np.array([50.0, 3.0]), {"b1": 5.0, "b2": 1.0})
    with pytest.raises(ValueError, match="does not converge"):
        continue_bifurcation(bt, far, "b2", -1.0, param="b1",
                             options=ArclengthOptions(newton_max_iter=3))


def test_lure_period_doubling_curve():
    """BifurcationKit's Lur'e system x' = y, y' = z, z' = -alpha z - beta y - x + x^2
    (test/testLure.jl): at beta = 1 the cycle born at the Hopf point alpha = 1/beta has a
    period doubling at alpha = 0.63030.  Its curve in (alpha, beta) is checked at its end
    (beta = 1.2) against an independent one-parameter run there (B's continue_cycle from
    the Hopf point alpha = 1/1.2, with its own test function prod(1 + mu_i))."""
    from dynsys.analysis.continuation.cycles import continue_cycle
    from dynsys.analysis.continuation.equilibria import continue_equilibrium

    lure = ODE("lure", ["x", "y", "z"], ["y", "z", "-alpha*z - beta*y - x + x**2"],
               {"alpha": 1.5, "beta": 1.0})

    def pd_at(beta):
        eq = continue_equilibrium(lure, "alpha", 0.2, start=1.5, params={"beta": beta},
                                  x0=[0, 0, 0])
        (hopf,) = eq.points_of("hopf")
        cyc = continue_cycle(lure, hopf, "alpha", 0.2)
        return cyc.points_of("period_doubling")[0]

    pd = pd_at(1.0)
    assert pd.param == pytest.approx(0.63030, abs=5e-6)   # BifurcationKit: 0.63030
    curve = continue_bifurcation(lure, pd, "beta", 1.2, stop=(0.0, 3.0),
                                 options=ArclengthOptions(ds=1e-2, ds_max=0.05,
                                                          max_points=200))
    assert curve.kind == "period_doubling" and curve.status == 0
    assert curve.param2_values[-1] == pytest.approx(1.2)
    # the multiplier -1 along the whole curve (to the shooting's accuracy, rtol 1e-10)
    assert np.all(np.min(np.abs(curve.eigenvalues + 1.0), axis=1) < 1e-6)
    ref = pd_at(1.2)
    assert curve.param_values[-1] == pytest.approx(ref.param, abs=1e-7)
    assert curve.period[-1] == pytest.approx(ref.data["period"], abs=1e-6)
