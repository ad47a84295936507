r"""Cusp, generalised flip and Chenciner points on fold, flip and Neimark–Sacker curves of
maps: closed-form normal forms (Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed.,
2004, sec. 9.2, 9.3, 9.4 and 10.3).

Tolerances: Newton stops at :math:`\lVert H\rVert_\infty \le 10^{-10}` and zeros of test
functions are located to :math:`10^{-11}` in arclength, so the located points are checked
to ``TOL = 1e-8`` (as in ``tests/analysis/continuation/test_codim2_maps.py``); the normal-form
coefficients of
:mod:`dynsys.analysis.continuation.equilibria` at exact fixed points are rounding-exact sums of a
few terms, checked to 1e-12.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dynsys.analysis.continuation.branch import AUTO_LABELS, SpecialPoint
from dynsys.analysis.continuation.codim2 import (
    MAP_FLIP_TESTS,
    MAP_FOLD_TESTS,
    NS_TESTS,
    continue_bifurcation,
)
from dynsys.analysis.continuation.curve import ArclengthOptions
from dynsys.analysis.continuation.equilibria import continue_equilibrium
from dynsys.analysis.continuation.normal_forms import flip_coefficient, neimark_sacker_coefficient
from dynsys.core.model import Map
from dynsys.models.classic import CATALOGUE

TOL = 1e-8


def _types(branch):
    return sorted(sp.type for sp in branch.special_points)


def test_labels_of_the_normal_form_tests():
    """MatCont's labels CP, GPD, CH, appended last to the map test tuples."""
    assert MAP_FOLD_TESTS[-1] == "cusp" and AUTO_LABELS["cusp"] == "CP"
    assert MAP_FLIP_TESTS[-1] == "generalized_flip" and AUTO_LABELS["generalized_flip"] == "GPD"
    assert NS_TESTS[6] == "chenciner" and AUTO_LABELS["chenciner"] == "CH"


def test_cusp_on_a_map_fold_curve():
    r"""x' = x + alpha + beta x - x^3, y' = y/2 + x^2.

    Fixed points: y = 2x^2 and alpha + beta x - x^3 = 0; J = [[1 + beta - 3x^2, 0],
    [2x, 1/2]].  Fold (multiplier 1): beta = 3x^2, so alpha = x^3 - beta x = -2x^3 and
    27 alpha^2 = 4 beta^3.  The null vectors of J - I are v ~ (1, 4x), w = (1, 0) and
    B(v, v) = (-6x v_1^2, 2 v_1^2), so w.B(v, v) = -6x v_1^2: one cusp at x = 0,
    alpha = beta = 0, where beta turns (beta >= 0 on the curve).  The other multiplier 1/2
    gives no other point."""
    m = Map("cusp_map", ["x", "y"], ["x + alpha + beta*x - x**3", "y/2 + x**2"],
            {"alpha": 0.0, "beta": 0.0})
    x0 = 0.5
    start = SpecialPoint("fold", 0, -2 * x0**3, np.array([x0, 2 * x0**2]),
                         {"alpha": -2 * x0**3, "beta": 3 * x0**2})
    br = continue_bifurcation(m, start, "beta", -1.0, param="alpha")
    assert br.kind == "fold" and br.status == 0
    a, b, x = br.param_values, br.param2_values, br.states[:, 0]
    assert x[0] == x0 and x[-1] < -0.4    # through the cusp to the other side
    assert np.max(np.abs(b - 3 * x**2)) < TOL and np.max(np.abs(a + 2 * x**3)) < TOL
    assert np.max(np.abs(br.states[:, 1] - 2 * x**2)) < TOL
    (cp,) = br.special_points
    assert cp.type == "cusp" and cp.label == "CP" and cp.status == 0
    assert abs(cp.state[0]) < TOL and abs(cp.param) < TOL and abs(cp.params["beta"]) < TOL
    g0, g1 = cp.data["coefficient_neighbours"]
    assert g0 * g1 < 0 and abs(cp.data["quadratic_coefficient"]) < 1e-6 * max(abs(g0), abs(g1))


def test_generalized_flip_on_a_map_flip_curve():
    r"""x' = -(1 + alpha) x + beta x^3 - x^5 + x y, y' = s y + x^2 with s = 0.3.

    x = y = 0 is a fixed point for all parameters, with multipliers -(1 + alpha) and s: the
    flip curve is alpha = 0 for every beta.  On the centre manifold y = k x^2 + ...,
    k x^2 = s k x^2 + x^2 (as x' = -x + ...) gives k = 1/(1 - s), so the restricted map is
    x' = -x + (beta + k) x^3 + O(x^5) and, by flip_coefficient's 1-d rule c = a^2 + b, the
    flip coefficient is c = beta + 1/(1 - s): GPD at beta = -10/7 (the quintic -x^5 makes
    it nondegenerate)."""
    s = 0.3
    k = 1 / (1 - s)
    m = Map("gpd_map", ["x", "y"], ["-(1 + alpha)*x + beta*x**3 - x**5 + x*y", "0.3*y + x**2"],
            {"alpha": 0.0, "beta": 0.0})
    for beta in (0.0, -2.0, 1.5):
        c = flip_coefficient(m, np.zeros(2), {"alpha": 0.0, "beta": beta})
        assert c == pytest.approx(beta + k, abs=1e-12)
    start = SpecialPoint("flip", 0, 0.0, np.zeros(2), {"alpha": 0.0, "beta": 0.0})
    br = continue_bifurcation(m, start, "beta", -3.0, param="alpha")
    assert br.kind == "flip" and br.status == 0 and br.param2_values[-1] == -3.0
    assert np.max(np.abs(br.param_values)) < TOL and np.max(np.abs(br.states)) < TOL
    (gpd,) = br.special_points
    assert gpd.type == "generalized_flip" and gpd.label == "GPD" and gpd.status == 0
    assert abs(gpd.params["beta"] + k) < TOL and abs(gpd.param) < TOL
    assert abs(gpd.data["flip_coefficient"]) < TOL
    g0, g1 = gpd.data["coefficient_neighbours"]
    assert g0 > 0 > g1    # c = beta + k decreases with beta along the run


def _chenciner_map() -> Map:
    r"""z' = e^{i} [(1 + alpha) z + (beta + i gamma) z|z|^2 - z|z|^4], gamma = 1/2, in
    z = x + iy."""
    r2 = "(x**2 + y**2)"
    pr = f"((1 + alpha) + beta*{r2} - {r2}**2)"
    u = f"(x*{pr} - 0.5*y*{r2})"
    v = f"(y*{pr} + 0.5*x*{r2})"
    return Map("chenciner_map", ["x", "y"],
               [f"cos(1)*{u} - sin(1)*{v}", f"sin(1)*{u} + cos(1)*{v}"],
               {"alpha": 0.0, "beta": 0.0})


def test_chenciner_on_a_neimark_sacker_curve():
    r"""z' = e^{i theta_0} [(1 + alpha) z + (beta + i gamma) z|z|^2 - z|z|^4], theta_0 = 1
    rad (no strong resonance).

    z = 0 has the multipliers (1 + alpha) e^{+-i}: the Neimark–Sacker curve is alpha = 0
    with nu = cos 1 for every beta.  For z' = e^{i theta} z + c z|z|^2
    neimark_sacker_coefficient's normalisation gives d = 2 Re(e^{-i theta} c), here with
    c = e^{i theta_0} (beta + i gamma): d = 2 beta, so the Chenciner point is beta = 0
    (the quintic -z|z|^4 makes it nondegenerate)."""
    m = _chenciner_map()
    for beta in (0.5, -0.25):
        theta, d = neimark_sacker_coefficient(m, np.zeros(2), {"alpha": 0.0, "beta": beta})
        assert theta == pytest.approx(1.0, abs=1e-12) and d == pytest.approx(2 * beta, abs=1e-12)
    start = SpecialPoint("neimark_sacker", 0, 0.0, np.zeros(2), {"alpha": 0.0, "beta": 0.5})
    br = continue_bifurcation(m, start, "beta", -0.5, param="alpha")
    assert br.kind == "neimark_sacker" and br.status == 0 and br.param2_values[-1] == -0.5
    assert np.max(np.abs(br.param_values)) < TOL and np.max(np.abs(br.states)) < TOL
    assert np.allclose(br.meta["angle"], 1.0, atol=1e-8)
    (ch,) = br.special_points
    assert ch.type == "chenciner" and ch.label == "CH" and ch.status == 0
    assert abs(ch.params["beta"]) < TOL and abs(ch.param) < TOL
    assert abs(ch.data["ns_coefficient"]) < TOL and ch.data["angle"] == pytest.approx(1.0)
    g0, g1 = ch.data["coefficient_neighbours"]
    assert g0 > 0 > g1    # d = 2 beta decreases along the run


@pytest.fixture(scope="module")
def henon():
    return CATALOGUE["henon_map"]()


def test_henon_flip_coefficient_has_no_zero(henon):
    r"""On the Hénon flip curve a = 3(1-b)^2/4, x = 2/(3(1-b)) (x' = 1 - ax^2 + y,
    y' = bx): J = [[b - 1, 1], [b, 0]], q ~ (1, -b), p ~ (1, -1), B(u, v) = (-2a u_1 v_1, 0),
    C = 0, and flip_coefficient's formula reduces to c = a^2/((1 + b^2)(1 - b^2))
    = 9(1 - b)^3/(16(1 + b^2)(1 + b)): no zero at finite b != 1, a pole at the 1:2
    resonance b = -1 (p.q = 0 there).  So the flip curve's GPD test changes sign only
    through that pole and no GPD is reported; the fold curve a = -(1-b)^2/4 has
    w.B(v, v) = -2a v_1^2 w_1 != 0 for b != 1 (no cusp)."""
    for b in (0.5, 0.0, -0.5, -0.9, -1.2):
        a, x = 3 * (1 - b) ** 2 / 4, 2 / (3 * (1 - b))
        c = flip_coefficient(henon, np.array([x, b * x]), {"a": a, "b": b})
        assert c == pytest.approx(9 * (1 - b) ** 3 / (16 * (1 + b**2) * (1 + b)), rel=1e-12)
    b0 = 0.3
    a0, x0 = 3 * (1 - b0) ** 2 / 4, 2 / (3 * (1 - b0))
    flip = SpecialPoint("flip", 0, a0, np.array([x0, b0 * x0]), {"a": a0, "b": b0})
    assert _types(continue_bifurcation(henon, flip, "b", -1.5, param="a")) == ["resonance_1_2"]
    a0, x0 = -(1 - b0) ** 2 / 4, 2 / (1 - b0)
    fold = SpecialPoint("fold", 0, a0, np.array([x0, b0 * x0]), {"a": a0, "b": b0})
    assert _types(continue_bifurcation(henon, fold, "b", -1.5, param="a")) == ["resonance_1_1"]


def test_no_chenciner_on_the_area_preserving_henon_curve(henon):
    r"""The Hénon Neimark–Sacker curve is b = -1, where det J = -b = 1: the map is
    area-preserving and d vanishes identically (the twist is purely imaginary), measured
    |d| <= 1e-13 along the curve.  Its rounding noise changes sign over a hundred times;
    none of those may be reported as a Chenciner point, only the resonances R1-R4."""
    a0 = 0.5
    x0 = (math.sqrt(1 + a0) - 1) / a0
    for a in (0.0, 1.0, 2.0):
        x = (math.sqrt(1 + a) - 1) / a if a else 0.5
        _, d = neimark_sacker_coefficient(henon, np.array([x, -x]), {"a": a, "b": -1.0})
        assert abs(d) < 1e-13
    eq = continue_equilibrium(henon, "b", -1.5, start=0.0, params={"a": a0}, x0=[x0, 0.0])
    (ns,) = [sp for sp in eq.special_points if sp.type == "neimark_sacker"]
    up = continue_bifurcation(henon, ns, "a", 3.5)
    down = continue_bifurcation(henon, ns, "a", -1.5,
                                options=ArclengthOptions(ds=1e-3, ds_max=1e-2, max_points=400))
    assert _types(up) == ["resonance_1_2", "resonance_1_3"]
    assert _types(down) == ["resonance_1_1", "resonance_1_4"]


def test_flip_coefficient_is_undefined_at_a_1_2_resonance_without_warnings():
    """Hénon at (a, b) = (3, -1), fixed point x = y/b = 1/3: J = [[-2, 1], [-1, 0]], trace -2
    and determinant 1, so -1 is a double multiplier with one eigenvector (left and right
    eigenvectors orthogonal). The flip normal form does not apply there: NaN, and no NumPy
    division warnings reach the user (``continue --two-param`` printed them)."""
    import warnings

    from dynsys.models.classic import henon_map

    m = henon_map()
    x = np.array([1.0 / 3.0, -1.0 / 3.0])
    p = {"a": 3.0, "b": -1.0}
    assert np.allclose(m.compiled.eval_rhs(0.0, x, m.param_vector(p)), x, atol=1e-15)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert math.isnan(flip_coefficient(m, x, p))
