"""Attractors followed across a parameter, and hysteresis sweeps, on the subcritical Hopf normal
form, whose attractors, bifurcations and basins are known in closed form.

In polar form :math:`\\dot r = \\mu r + r^3 - r^5`, :math:`\\dot\\theta = 1`: the origin is stable
for :math:`\\mu < 0`; for :math:`-1/4 < \\mu < 0` it coexists with the stable cycle
:math:`r_s^2 = (1 + \\sqrt{1 + 4\\mu})/2`, the basins separated by the unstable cycle
:math:`r_u^2 = (1 - \\sqrt{1 + 4\\mu})/2`; for :math:`\\mu > 0` only the cycle is left
(S. H. Strogatz, *Nonlinear Dynamics and Chaos*, Westview 1994, sec. 8.2, "Subcritical Hopf
bifurcation", with :math:`\\omega = 1, b = 0`; the roots of :math:`\\mu + r^2 - r^4 = 0`).
For initial conditions uniform in the unit disc the origin's
basin fraction is :math:`r_u^2`.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from dynsys.analysis.attractors.following import follow, hysteresis
from dynsys.core.model import ODE
from dynsys.core.validate import ModelError

x, y, s, mu = sp.symbols("x y s mu", real=True)
R2 = x**2 + y**2


def hopf(mu_expr: sp.Expr, params: dict) -> ODE:
    g = mu_expr + R2 - R2**2
    return ODE("subcritical Hopf", [x, y], [g * x - y, g * y + x], params)


def disc(rng: np.random.Generator, k: int) -> np.ndarray:
    """Uniform in the unit disc (r = sqrt(u))."""
    r = np.sqrt(rng.uniform(size=k))
    t = rng.uniform(0.0, 2 * np.pi, size=k)
    return np.c_[r * np.cos(t), r * np.sin(t)]


def r_u2(m: float) -> float:
    return (1 - np.sqrt(1 + 4 * m)) / 2


@pytest.fixture(scope="module")
def followed():
    # mu = 0.05 - s^2: the equilibrium exists for |s| > sqrt(0.05) and vanishes in between,
    # so it is present at s = -0.5, -0.4, absent at 0, and returns at 0.4, 0.5
    model = hopf(0.05 - s**2, {s: 0.0})
    values = [-0.5, -0.4, 0.0, 0.4, 0.5]
    return follow(model, "s", values, n_ics=300, seed=3, sampler=disc, transient=200.0)


def test_ids_persist_and_a_returning_attractor_keeps_its_id(followed) -> None:
    assert len(followed.tracked) == 2  # one cycle, one equilibrium: no spurious new IDs
    cycle = next(t for t in followed.tracked if t.name == "periodic_1")
    eq = next(t for t in followed.tracked if t.name == "equilibrium")
    assert all(a is not None and a.kind == "periodic" for a in cycle.attractors)
    present = [a is not None for a in eq.attractors]
    assert present == [True, True, False, True, True]
    d = followed.to_dict()
    assert sorted(a["id"] for a in d["attractors"]) == sorted([cycle.id, eq.id])
    assert d["attractors"][[a["id"] for a in d["attractors"]].index(eq.id)][
        "basin_fraction"][2] is None


def test_basin_fractions_match_the_closed_form(followed) -> None:
    eq = next(t for t in followed.tracked if t.name == "equilibrium")
    for i, sv in enumerate(followed.values):
        m = 0.05 - sv**2
        f = eq.basin_fraction[i]
        if m > 0:
            assert f is None
            continue
        # 300 ICs: binomial standard error <= 0.03; 3.5 sigma keeps the test from flaking
        exact = r_u2(m)
        assert abs(f - exact) < 3.5 * np.sqrt(exact * (1 - exact) / 300) + 1e-9
        assert eq.basin_error[i] == pytest.approx(np.sqrt(f * (1 - f) / 300))
    cycle = next(t for t in followed.tracked if t.name == "periodic_1")
    total = np.array(cycle.basin_fraction) + np.nan_to_num(
        np.array([np.nan if f is None else f for f in eq.basin_fraction]))
    np.testing.assert_allclose(total, 1.0)  # nothing else is reached


def test_dataset_has_the_cycle_radius_period_and_exponents(followed) -> None:
    ds = followed.to_xarray()
    cycle = next(t for t in followed.tracked if t.name == "periodic_1")
    eq = next(t for t in followed.tracked if t.name == "equilibrium")
    sub = ds.sel(attractor=cycle.id)
    m = 0.05 - ds["s"].values**2
    r_s = np.sqrt((1 + np.sqrt(1 + 4 * m)) / 2)
    # the cycle is the circle r = r_s: max x over its samples (dt = 0.05) is r_s to 1e-3
    np.testing.assert_allclose(sub["max"].sel(state="x"), r_s, atol=1e-3)
    np.testing.assert_allclose(sub["period"], 2 * np.pi, rtol=1e-6)  # theta' = 1
    np.testing.assert_allclose(sub["lambda1"], 0.0, atol=1e-9)
    # the origin's exponents are mu (double): exact for an equilibrium
    lam = ds["lambda1"].sel(attractor=eq.id).values
    np.testing.assert_allclose(lam[[0, 1, 3, 4]], m[[0, 1, 3, 4]], atol=1e-9)
    assert np.isnan(lam[2]) and ds["name"].sel(attractor=eq.id).values[2] == ""
    ax = followed.plot()
    assert len(ax.collections) == 2  # one band per ID
    ax2 = followed.plot_observable("x")
    np.testing.assert_allclose(ax2.lines[0].get_ydata(),
                               ds["mean"].sel(attractor=followed.ids[0], state="x"))


def test_hysteresis_loop_of_the_subcritical_hopf() -> None:
    """Upward the origin is kept until it loses stability at mu = 0; downward the cycle is
    kept until it disappears in the saddle-node at mu = -1/4: the two jumps bracket the closed
    forms."""
    model = hopf(mu, {mu: 0.0})
    values = np.linspace(-0.375, 0.175, 12)  # step 0.05, no value at 0 or -1/4
    h = hysteresis(model, "mu", values, [0.01, 0.0], transient=300.0)
    (a_up, b_up, n0, n1), = h.jumps("up")
    assert (n0, n1) == ("equilibrium", "periodic_1") and a_up < 0.0 < b_up
    (a_dn, b_dn, n0, n1), = h.jumps("down")
    assert (n0, n1) == ("periodic_1", "equilibrium") and b_dn < -0.25 < a_dn
    ds = h.to_xarray()
    both = (values > -0.25) & (values < 0)
    assert set(ds["name"].sel(direction="up").values[both]) == {"equilibrium"}
    assert set(ds["name"].sel(direction="down").values[both]) == {"periodic_1"}


def test_bad_input() -> None:
    model = hopf(mu, {mu: 0.0})
    with pytest.raises(ModelError, match="unknown parameter"):
        follow(model, "nope", [0.0, 0.1])
    with pytest.raises(ValueError, match="finite"):
        follow(model, "mu", [0.0, np.nan])
    with pytest.raises(ValueError, match="n_ics"):
        follow(model, "mu", [0.0], n_ics=0)
    with pytest.raises(ValueError, match="followed parameter"):
        follow(model, "mu", [0.0], params={"mu": 1.0})
    with pytest.raises(ModelError, match="sampler"):
        follow(model, "mu", [0.0], sampler=lambda rng, k: np.zeros((k, 3)))


def test_result_contract(followed) -> None:
    import json

    d = json.loads(json.dumps(followed.to_dict(), allow_nan=False))
    assert d["param"] == "s" and "versions" in d["meta"]
    assert followed.success and followed.meta["seed"] == 3
