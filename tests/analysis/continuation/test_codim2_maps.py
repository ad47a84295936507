r"""Two-parameter curves of folds, flips and Neimark–Sacker points of map fixed points.

Closed forms of the Hénon map (M. Hénon, "A two-dimensional mapping with a strange
attractor", *Commun. Math. Phys.* 50, 69-77 (1976)) in the catalogue's form

.. math:: x' = 1 - a x^2 + y, \qquad y' = b x .

Fixed points: :math:`y = bx` and :math:`a x^2 + (1 - b) x - 1 = 0`.  The Jacobian
:math:`J = \begin{pmatrix} -2ax & 1\\ b & 0\end{pmatrix}` has :math:`\det J = -b`,
:math:`\operatorname{tr} J = -2ax`, so the multipliers solve :math:`\mu^2 + 2ax\mu - b = 0`
and :math:`\mu_1\mu_2 = -b`.

* Fold (:math:`\mu = 1`): :math:`1 + 2ax - b = 0`, i.e. :math:`x = 2/(1 - b)`; with the
  fixed-point equation (a double root) :math:`a = -(1 - b)^2/4`.  The other multiplier is
  :math:`-b`: 1:1 resonance (double multiplier 1) at :math:`b = -1`, :math:`a = -1`,
  :math:`x = 1`; fold-flip at :math:`b = 1`, but there :math:`x = 2/(1-b) \to \infty`
  (at :math:`a = 0, b = 1` the map is affine without fixed points), so it is not at a
  finite point of the curve.
* Flip (:math:`\mu = -1`): :math:`1 - 2ax - b = 0`, :math:`x = (1 - b)/(2a)`; the
  fixed-point equation gives :math:`a = 3(1 - b)^2/4`, :math:`x = 2/(3(1 - b))`.  The
  other multiplier is :math:`b`: 1:2 resonance at :math:`b = -1`, :math:`a = 3`,
  :math:`x = 1/3` (fold-flip at :math:`b = 1` again at infinity).
* Neimark–Sacker (:math:`\mu = e^{\pm i\theta}`): :math:`\mu_1\mu_2 = 1 = -b`, so
  :math:`b = -1`; then :math:`a x^2 + 2x - 1 = 0`, and
  :math:`\nu = \cos\theta = \operatorname{tr}J/2 = -ax`.  The root
  :math:`x = (\sqrt{1+a} - 1)/a` gives :math:`\nu = 1 - \sqrt{1 + a}`, with
  :math:`|\nu| < 1` exactly for :math:`-1 < a < 3`; the other root gives
  :math:`\nu = 1 + \sqrt{1+a} > 1` (a neutral saddle, real :math:`\mu, 1/\mu`).  In
  :math:`(a, \nu)` the curve :math:`(1 - \nu)^2 = 1 + a` is smooth: R1 (:math:`\nu = 1`) at
  :math:`a = -1`, R4 (:math:`\nu = 0`) at :math:`a = 0`, R3 (:math:`\nu = -1/2`) at
  :math:`a = 5/4`, R2 (:math:`\nu = -1`) at :math:`a = 3`.

Tolerances: Newton stops at :math:`\lVert H\rVert_\infty \le 10^{-10}` and zeros of test
functions are located to :math:`10^{-11}` in arclength; the closed forms are checked to
``TOL = 1e-8`` (a factor 100 for the conditioning of the curves; the largest deviations
measured are 2e-10 on the curves and 5e-11 at the located points).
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
from dynsys.core.model import Map
from dynsys.models.classic import CATALOGUE

TOL = 1e-8


@pytest.fixture(scope="module")
def henon():
    return CATALOGUE["henon_map"]()


def _specials(branch):
    return {sp.type: sp for sp in branch.special_points}


def test_labels():
    """MatCont's labels of the map codimension-2 points."""
    assert [AUTO_LABELS[t] for t in NS_TESTS] == ["R1", "R2", "R3", "R4", "LPNS", "PDNS", "CH",
                                                   "NSNS"]
    assert [AUTO_LABELS[t] for t in MAP_FOLD_TESTS] == ["R1", "LPPD", "LPNS", "CP"]
    assert [AUTO_LABELS[t] for t in MAP_FLIP_TESTS] == ["R2", "LPPD", "PDNS", "GPD"]


def test_henon_fold_curve(henon):
    """a = -(1-b)^2/4, x = 2/(1-b), other multiplier -b; R1 at (a, b) = (-1, -1).

    The start is off the curve (a by 1e-3, x by 1e-2) and is corrected with b fixed."""
    b0 = 0.3
    a0, x0 = -(1 - b0) ** 2 / 4, 2 / (1 - b0)
    start = SpecialPoint("fold", 0, a0 + 1e-3, np.array([x0 + 1e-2, b0 * x0]),
                         {"a": a0 + 1e-3, "b": b0})
    br = continue_bifurcation(henon, start, "b", -1.5, param="a")
    assert br.kind == "fold" and br.system_kind == "map" and br.status == 0
    a, b, x = br.param_values, br.param2_values, br.states
    assert b[0] == b0 and b[-1] == -1.5 and len(b) > 100
    assert np.max(np.abs(a + (1 - b) ** 2 / 4)) < TOL
    assert np.max(np.abs(x[:, 0] - 2 / (1 - b))) < TOL
    assert np.max(np.abs(x[:, 1] - b * x[:, 0])) < TOL
    # multipliers {1, -b}; the fold is stable (but for the critical 1) iff |b| < 1
    expected = np.sort(np.stack([np.ones_like(b), -b], axis=1), axis=1)
    assert np.max(np.abs(np.sort(br.eigenvalues.real, axis=1) - expected)) < 1e-7
    away = np.abs(np.abs(b) - 1) > 1e-3
    assert np.array_equal(br.stable[away], (np.abs(b) < 1)[away])
    (r1,) = br.special_points   # fold-flip (b = 1) is at infinity: not on this curve
    assert r1.type == "resonance_1_1" and r1.label == "R1" and r1.status == 0
    assert abs(r1.param + 1) < TOL and abs(r1.params["b"] + 1) < TOL
    assert np.allclose(r1.state, [1.0, -1.0], atol=1e-7)
    assert np.allclose(r1.data["multipliers"], [[1.0, 0.0], [1.0, 0.0]], atol=1e-5)


def test_henon_flip_curve(henon):
    """a = 3(1-b)^2/4, x = 2/(3(1-b)), other multiplier b; R2 at (a, b) = (3, -1)."""
    b0 = 0.3
    a0, x0 = 3 * (1 - b0) ** 2 / 4, 2 / (3 * (1 - b0))
    start = SpecialPoint("flip", 0, a0 - 2e-3, np.array([x0 - 1e-2, b0 * x0]),
                         {"a": a0 - 2e-3, "b": b0})
    br = continue_bifurcation(henon, start, "b", -1.5, param="a")
    assert br.kind == "flip" and br.status == 0 and br.param2_values[-1] == -1.5
    a, b, x = br.param_values, br.param2_values, br.states
    assert np.max(np.abs(a - 3 * (1 - b) ** 2 / 4)) < TOL
    assert np.max(np.abs(x[:, 0] - 2 / (3 * (1 - b)))) < TOL
    expected = np.sort(np.stack([-np.ones_like(b), b], axis=1), axis=1)
    assert np.max(np.abs(np.sort(br.eigenvalues.real, axis=1) - expected)) < 1e-7
    (r2,) = br.special_points
    assert r2.type == "resonance_1_2" and r2.label == "R2" and r2.status == 0
    assert abs(r2.param - 3) < TOL and abs(r2.params["b"] + 1) < TOL
    assert np.allclose(r2.state, [1 / 3, -1 / 3], atol=1e-7)


def test_henon_neimark_sacker_curve(henon):
    """From the NS point that continue_equilibrium finds in b at a = 1/2 (b = -1), the
    curve in (b, a) is b = -1 with cos(theta) = 1 - sqrt(1 + a): R3 at a = 5/4 and R2 at
    a = 3 upward; R4 at a = 0 and R1 at a = -1 downward, where the curve turns onto the
    neutral-saddle branch nu = 1 + sqrt(1 + a)."""
    a0 = 0.5
    x0 = (math.sqrt(1 + a0) - 1) / a0
    eq = continue_equilibrium(henon, "b", -1.5, start=0.0, params={"a": a0}, x0=[x0, 0.0])
    (ns,) = [sp for sp in eq.special_points if sp.type == "neimark_sacker"]
    assert abs(ns.param + 1) < TOL
    up = continue_bifurcation(henon, ns, "a", 3.5)
    down = continue_bifurcation(henon, ns, "a", -1.5,
                                options=ArclengthOptions(ds=1e-3, ds_max=1e-2, max_points=400))
    assert up.kind == "neimark_sacker" and up.parameter == "b" and up.parameter2 == "a"
    assert up.status == 0 and up.param2_values[-1] == 3.5
    for br in (up, down):
        b, a = br.param_values, br.param2_values
        assert np.max(np.abs(b + 1)) < TOL
        nu = np.cos(np.array(br.meta["angle"], dtype=float))
        ns_part = np.isfinite(nu)
        assert ns_part.sum() > 100
        # the NS part is the root x = (sqrt(1+a) - 1)/a: nu = 1 - sqrt(1+a)
        assert np.max(np.abs(nu[ns_part] - (1 - np.sqrt(1 + a[ns_part])))) < TOL
        mods = np.abs(br.eigenvalues[ns_part])
        assert np.max(np.abs(mods - 1)) < 1e-7
    assert np.max(up.param2_values) == 3.5 and np.min(down.param2_values) > -1 - TOL
    # the down run turns at R1 and goes back up in a on the neutral saddle (nu > 1)
    a_end, mu = down.param2_values[-1], down.eigenvalues[-1]
    assert a_end > -0.9 and np.isnan(down.meta["angle"][-1])
    assert mu[0].real > 1 and np.max(np.abs(mu.imag)) == 0 and abs(mu.prod() - 1) < 1e-9
    assert abs(down.states[-1, 0] - (-1 - math.sqrt(1 + a_end)) / a_end) < TOL
    s_up, s_down = _specials(up), _specials(down)
    assert set(s_up) == {"resonance_1_3", "resonance_1_2"}
    assert set(s_down) == {"resonance_1_4", "resonance_1_1"}
    expected = {"resonance_1_1": (-1.0, 0.0), "resonance_1_2": (3.0, math.pi),
                "resonance_1_3": (1.25, 2 * math.pi / 3), "resonance_1_4": (0.0, math.pi / 2)}
    for sp in (*up.special_points, *down.special_points):
        a_cf, theta = expected[sp.type]
        assert sp.status == 0 and abs(sp.params["a"] - a_cf) < TOL
        assert abs(sp.params["b"] + 1) < TOL
        assert sp.data["angle"] == pytest.approx(theta, abs=1e-6)


def test_fold_flip_on_fold_and_flip_curves():
    r"""x' = x + alpha + x^2, y' = -(1 + beta) y + x y (a closed form with a finite
    fold-flip point).  Fixed points y = 0, x^2 = -alpha; multipliers 1 + 2x and
    x - (1 + beta).  Fold curve: alpha = 0 (x = 0), other multiplier -(1 + beta);
    flip curve: x = beta, alpha = -beta^2, other multiplier 1 + 2 beta.  Both meet the
    fold-flip point (multipliers {1, -1}) at alpha = beta = 0."""
    m = Map("ff", ["x", "y"], ["x + alpha + x**2", "-(1 + beta)*y + x*y"],
            {"alpha": 0.0, "beta": 0.5})
    fold = SpecialPoint("fold", 0, 0.01, np.array([0.05, 0.01]), {"alpha": 0.01, "beta": 0.5})
    fb = continue_bifurcation(m, fold, "beta", -0.5, param="alpha")
    assert fb.status == 0 and np.max(np.abs(fb.param_values)) < TOL
    assert np.max(np.abs(fb.states)) < TOL
    (ff,) = fb.special_points
    assert ff.type == "fold_flip" and ff.label == "LPPD" and abs(ff.params["beta"]) < TOL
    beta0 = 0.5
    flip = SpecialPoint("flip", 0, -beta0**2, np.array([beta0, 0.0]),
                        {"alpha": -beta0**2, "beta": beta0})
    pb = continue_bifurcation(m, flip, "beta", -0.5, param="alpha")
    assert pb.kind == "flip" and pb.status == 0
    beta = pb.param2_values
    assert np.max(np.abs(pb.param_values + beta**2)) < TOL
    assert np.max(np.abs(pb.states[:, 0] - beta)) < TOL
    (ff2,) = pb.special_points
    assert ff2.type == "fold_flip" and abs(ff2.params["beta"]) < TOL
    assert abs(ff2.param) < TOL


def test_fold_and_flip_neimark_sacker():
    r"""x' = x + alpha + x^2 with a rotation (y, z)' = (1 + beta) R(1) (y, z) by 1 rad:
    multipliers 1 + 2x and (1 + beta) e^{+-i}.  Fold curve alpha = 0 (x = 0) and flip curve
    alpha = -1 (x = -1) each meet the Neimark-Sacker curve beta = 0 (nu = cos 1), at the
    fold-NS point (alpha, beta) = (0, 0) and the flip-NS point (-1, 0), with angle 1."""
    m = Map("lpns", ["x", "y", "z"],
            ["x + alpha + x**2", "(1 + beta)*(cos(1)*y - sin(1)*z)",
             "(1 + beta)*(sin(1)*y + cos(1)*z)"], {"alpha": 0.0, "beta": 0.5})
    fold = SpecialPoint("fold", 0, 0.0, np.zeros(3), {"alpha": 0.0, "beta": 0.5})
    flip = SpecialPoint("flip", 0, -1.0, np.array([-1.0, 0.0, 0.0]),
                        {"alpha": -1.0, "beta": 0.5})
    for start, alpha, typ in ((fold, 0.0, "fold_neimark_sacker"),
                              (flip, -1.0, "flip_neimark_sacker")):
        br = continue_bifurcation(m, start, "beta", -0.5, param="alpha")
        assert br.status == 0 and np.max(np.abs(br.param_values - alpha)) < TOL
        (sp,) = br.special_points
        assert sp.type == typ and abs(sp.params["beta"]) < TOL
        assert sp.data["angle"] == pytest.approx(1.0, abs=1e-8)
    # the NS curve beta = 0 in (beta, alpha) from x = -0.5: alpha = -x^2, nu = cos 1
    ns = SpecialPoint("neimark_sacker", 0, 0.0, np.array([-0.5, 0.0, 0.0]),
                      {"alpha": -0.25, "beta": 0.0})
    down = continue_bifurcation(m, ns, "alpha", -2.0, param="beta")
    up = continue_bifurcation(m, ns, "alpha", 0.5, param="beta")
    for br, typ, alpha in ((down, "flip_neimark_sacker", -1.0),
                           (up, "fold_neimark_sacker", 0.0)):
        assert br.status == 0 and np.max(np.abs(br.param_values)) < TOL
        assert np.max(np.abs(br.param2_values + br.states[:, 0] ** 2)) < TOL
        assert np.allclose(br.meta["angle"], 1.0, atol=1e-8)
        (sp,) = br.special_points
        assert sp.type == typ and abs(sp.params["alpha"] - alpha) < TOL


def test_delayed_logistic_neimark_sacker():
    r"""Delayed logistic map x' = r x (1 - y) with y' = k x + (1 - k) y (k = 1: the
    classical y' = x, whose fixed point x = y = 1 - 1/r has its Neimark-Sacker point at
    r = 2 with theta = pi/3).  For any k != 0 the fixed point is x = y = 1 - 1/r and
    J = [[1, 1 - r], [k, 1 - k]]: det J = 1 + k (r - 2), tr J = 2 - k.  So the NS curve is
    r = 2 with nu = 1 - k/2: R4 at k = 2, R3 at k = 3, R2 at k = 4."""
    m = Map("delayed_logistic_k", ["x", "y"], ["r*x*(1 - y)", "k*x + (1 - k)*y"],
            {"r": 1.5, "k": 1.0})
    eq = continue_equilibrium(m, "r", 2.5, start=1.5, x0=[1 / 3, 1 / 3])
    (ns,) = [sp for sp in eq.special_points if sp.type == "neimark_sacker"]
    assert abs(ns.param - 2) < TOL and ns.data["angle"] == pytest.approx(math.pi / 3)
    br = continue_bifurcation(m, ns, "k", 4.5)
    assert br.status == 0 and br.param2_values[-1] == 4.5
    k = br.param2_values
    assert np.max(np.abs(br.param_values - 2)) < TOL
    assert np.max(np.abs(br.states - 0.5)) < TOL
    nu = np.cos(np.array(br.meta["angle"], dtype=float))
    part = k < 4 - 1e-6
    assert np.max(np.abs(nu[part] - (1 - k[part] / 2))) < TOL
    assert np.all(np.isnan(nu[k > 4 + 1e-6]))   # nu < -1: a neutral saddle
    got = {sp.type: sp.params["k"] for sp in br.special_points}
    assert got.keys() == {"resonance_1_4", "resonance_1_3", "resonance_1_2"}
    for typ, k_cf in (("resonance_1_4", 2.0), ("resonance_1_3", 3.0), ("resonance_1_2", 4.0)):
        assert abs(got[typ] - k_cf) < TOL


def test_analytic_jacobians_match_differences(henon):
    r"""The Newton Jacobians of the flip (g_z = -w^T J_z v) and Neimark-Sacker
    (G_z = -W^T M_z V, M_z = J_z J + J J_z - 2 nu J_z, M_nu = -2J) systems equal central
    differences of their residuals (step 1e-6: truncation ~1e-12, rounding ~1e-10), at a
    point near, not on, the curves of the Hénon map and a 3-d map whose J depends on both
    parameters."""
    from dynsys.analysis.continuation.augmented import _Fold, _NeimarkSacker
    from dynsys.analysis.continuation.normal_forms import multilinear_forms

    m3 = Map("m3", ["x", "y", "z"],
             ["a*x - x**2*y + z", "b*y + x*z", "0.5*z + a*b*x*y"], {"a": -0.8, "b": 0.6})
    for model, u in ((henon, np.array([0.4, -0.35, 1.1, 0.3, -0.9])),
                     (m3, np.array([0.2, -0.1, 0.3, -0.8, 0.1, 0.6]))):
        n = model.dim
        p = model.param_vector({})
        forms = multilinear_forms(model)
        x = u[:n]
        systems = [(_Fold(model, p, 0, 1, forms, x, -1.0), np.r_[x, u[n], u[-1]]),
                   (_NeimarkSacker(model, p, 0, 1, forms, x, u[n + 1]), u)]
        for aug, z in systems:
            if isinstance(aug, _NeimarkSacker):
                aug.choose_pair(x, aug.params(z[n], z[-1]), z[n + 1],
                                aug.jac(x, aug.params(z[n], z[-1])))
            h = 1e-6
            fd = np.column_stack([(aug.residual(z + h * e) - aug.residual(z - h * e)) / (2 * h)
                                  for e in np.eye(z.size)])
            jac = aug.jacobian(z)
            assert np.all(np.isfinite(jac))
            assert np.max(np.abs(jac - fd)) < 1e-7 * max(1.0, np.max(np.abs(fd)))


def test_map_refusals(henon):
    hopf = SpecialPoint("hopf", 0, 0.5, np.zeros(2), {"a": 0.5, "b": -1.0})
    with pytest.raises(ValueError, match="'fold', 'flip', 'neimark_sacker'"):
        continue_bifurcation(henon, hopf, "b", 0.0, param="a")
    flow = CATALOGUE["lorenz"]()
    flip = SpecialPoint("flip", 0, 1.0, np.zeros(3), {"rho": 1.0})
    with pytest.raises(ValueError, match="'fold', 'hopf', 'period_doubling'"):
        continue_bifurcation(flow, flip, "beta", 2.0, param="rho")
    real = SpecialPoint("neimark_sacker", 0, 0.5, np.array([0.1, 0.1]), {"a": 0.5, "b": 0.3})
    with pytest.raises(ValueError, match="no complex multiplier pair"):
        continue_bifurcation(henon, real, "b", 0.0, param="a")
