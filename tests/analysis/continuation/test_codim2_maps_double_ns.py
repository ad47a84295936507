r"""Double Neimark–Sacker points (MatCont's NSNS) on Neimark–Sacker curves of maps.

Closed forms (Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed., 2004, sec. 9.1
and 10.3): two uncoupled rotations with radial scaling and cubic terms, in complex form

.. math:: z_1 \mapsto e^{i}(1 + \alpha) z_1 - z_1|z_1|^2, \qquad
          z_2 \mapsto e^{2i}(1 + \beta) z_2 - z_2|z_2|^2,

:math:`z_k = x_k + i y_k`.  The fixed point 0 has the multipliers
:math:`(1 + \alpha)e^{\pm i}` and :math:`(1 + \beta)e^{\pm 2i}`: the Neimark–Sacker curve
of the first pair is :math:`\alpha = 0` for every :math:`\beta`, with
:math:`\nu = \cos 1`; the test over the other multipliers is
:math:`\mu\bar\mu - 1 = (1 + \beta)^2 - 1 = \beta(2 + \beta)`, a simple zero at
:math:`\beta = 0` where the second pair :math:`e^{\pm 2i}` is on the unit circle
(``angle2`` = 2).  Nothing else is on the curve: :math:`\theta = 1` rad is not a root of
unity of order 1–4 (R1–R4 tests :math:`\nu - 1, \nu + 1, \nu + 1/2, \nu` are the nonzero
constants :math:`\cos 1 - 1` ...), LPNS/PDNS are
:math:`|(1 + \beta)e^{2i} \mp 1|^2 > 0` (:math:`e^{2i} \ne \pm 1`), and the Chenciner
coefficient is the constant :math:`d = 2\,\mathrm{Re}(e^{-i}\cdot(-1)) = -2\cos 1`
(``neimark_sacker_coefficient``'s normalisation, see
``tests/analysis/continuation/test_codim2_maps_degenerate.py``).

Tolerances: Newton stops at :math:`\lVert H\rVert_\infty \le 10^{-10}` and zeros of test
functions are located to :math:`10^{-11}` in arclength; the curve is :math:`\alpha = 0`,
:math:`x = 0` exactly (the equations are linear in the state at 0) and the test has slope
2 in :math:`\beta`, so ``TOL = 1e-8`` (as in ``tests/analysis/continuation/test_codim2_maps.py``)
leaves a factor 100 for conditioning; the multipliers at the located point are eigenvalues of a
block-diagonal rotation matrix, exact to rounding.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dynsys.analysis.continuation import codim2
from dynsys.analysis.continuation.branch import AUTO_LABELS, SpecialPoint
from dynsys.analysis.continuation.codim2 import NS_TESTS, continue_bifurcation
from dynsys.analysis.continuation.normal_forms import neimark_sacker_coefficient
from dynsys.core.model import Map

TOL = 1e-8


def _rotation(x: str, y: str, angle: float, scale: str) -> list[str]:
    r"""Real form of :math:`z \mapsto e^{i\,\mathrm{angle}}\,\mathrm{scale}\,z - z|z|^2`."""
    c, s, r2 = math.cos(angle), math.sin(angle), f"({x}**2 + {y}**2)"
    return [f"{scale}*({c!r}*{x} - {s!r}*{y}) - {x}*{r2}",
            f"{scale}*({s!r}*{x} + {c!r}*{y}) - {y}*{r2}"]


def _start(m: Map) -> SpecialPoint:
    return SpecialPoint("neimark_sacker", 0, 0.0, np.zeros(m.dim), {"alpha": 0.0, "beta": 0.5})


def test_label():
    """MatCont's NSNS, the last Neimark–Sacker-curve test."""
    assert NS_TESTS[-1] == "double_neimark_sacker"
    assert AUTO_LABELS["double_neimark_sacker"] == "NSNS"


def test_double_neimark_sacker_of_two_rotations():
    """NSNS at beta = 0 on the NS curve alpha = 0, angle 1, angle2 2 (module docstring)."""
    m = Map("nsns", ["x1", "y1", "x2", "y2"],
            _rotation("x1", "y1", 1.0, "(1 + alpha)") + _rotation("x2", "y2", 2.0, "(1 + beta)"),
            {"alpha": 0.0, "beta": 0.5})
    _, d = neimark_sacker_coefficient(m, np.zeros(4), {"alpha": 0.0, "beta": 0.3})
    assert d == pytest.approx(-2 * math.cos(1.0), abs=1e-12)   # no Chenciner point
    br = continue_bifurcation(m, _start(m), "beta", -0.5, param="alpha")
    assert br.kind == "neimark_sacker" and br.status == 0
    assert br.param2_values[0] == 0.5 and br.param2_values[-1] == -0.5
    assert np.max(np.abs(br.param_values)) < TOL and np.max(np.abs(br.states)) < TOL
    assert np.allclose(br.meta["angle"], 1.0, atol=1e-8)
    # stable (but for the critical pair) iff |1 + beta| < 1
    away = np.abs(br.param2_values) > 1e-6
    assert np.array_equal(br.stable[away], (br.param2_values < 0)[away])
    (sp,) = br.special_points
    assert sp.type == "double_neimark_sacker" and sp.label == "NSNS" and sp.status == 0
    assert abs(sp.params["beta"]) < TOL and abs(sp.param) < TOL
    assert sp.data["angle"] == pytest.approx(1.0, abs=1e-8)
    assert sp.data["angle2"] == pytest.approx(2.0, abs=1e-8)
    assert abs(sp.data["test"]) < 2 * TOL   # beta (2 + beta)
    mu = np.array([complex(*z) for z in sp.data["multipliers"]])
    expected = np.exp(1j * np.array([1.0, -1.0, 2.0, -2.0]))
    assert np.max(np.min(np.abs(mu[:, None] - expected[None, :]), axis=0)) < TOL


def test_real_pair_product_one_is_not_reported(monkeypatch):
    r"""z_1 as above and a saddle block u' = 2u - u^3, w' = (1 + beta) w/2 - w^3: the other
    multipliers 2 and (1 + beta)/2 are real with product 1 + beta, so the test is beta,
    located at beta = 0, but mu_i mu_j = 1 of a real pair is no bifurcation (a neutral
    saddle of the second block); LPNS (2 - 1)((1 + beta)/2 - 1) vanishes only at beta = 1,
    outside the run, PDNS 3((1 + beta)/2 + 1) > 0."""
    m = Map("nsns_saddle", ["x1", "y1", "u", "w"],
            _rotation("x1", "y1", 1.0, "(1 + alpha)") + ["2*u - u**3", "(1 + beta)*w/2 - w**3"],
            {"alpha": 0.0, "beta": 0.5})
    located = []
    special = codim2._special

    def record(model, aug, kind, typ, event, *args):
        sp = special(model, aug, kind, typ, event, *args)
        located.append((typ, float(event.u[-1]), sp))
        return sp

    monkeypatch.setattr(codim2, "_special", record)
    br = continue_bifurcation(m, _start(m), "beta", -0.5, param="alpha")
    assert br.status == 0 and br.param2_values[-1] == -0.5
    assert np.max(np.abs(br.param_values)) < TOL and np.max(np.abs(br.states)) < TOL
    ((typ, beta, sp),) = located
    assert typ == "double_neimark_sacker" and abs(beta) < TOL and sp is None
    assert br.special_points == ()
