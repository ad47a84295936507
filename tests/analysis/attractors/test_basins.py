"""Basin fractions with cheap recognition, and basins on a grid, against closed forms and
against a brute-force run of ``classify``.

The subcritical Hopf normal form :math:`\\dot r = \\mu r + r^3 - r^5`, :math:`\\dot\\theta = 1`
at :math:`\\mu = -0.2` (Strogatz, *Nonlinear Dynamics and Chaos*, 1994, sec. 8.2): the origin
attracts exactly the disc :math:`r < r_u`, :math:`r_u^2 = (1 - \\sqrt{1 + 4\\mu})/2`, the cycle
:math:`r_s^2 = (1 + \\sqrt{1 + 4\\mu})/2` everything outside.
"""

from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

from dynsys.analysis.attractors.basins import basin_fractions, basins_of_attraction, set_distance
from dynsys.analysis.attractors.classification import classify
from dynsys.core.model import ODE
from dynsys.core.validate import ModelError

x, y, mu = sp.symbols("x y mu", real=True)
R2 = x**2 + y**2
G = mu + R2 - R2**2
HOPF = ODE("subcritical Hopf", [x, y], [G * x - y, G * y + x], {mu: -0.2})
RU = np.sqrt((1 - np.sqrt(1 - 0.8)) / 2)  # 0.5257


def test_every_label_matches_the_closed_form_basin() -> None:
    rng = np.random.default_rng(7)
    ics = rng.uniform(-1.2, 1.2, size=(500, 2))
    fr = basin_fractions(HOPF, None, ics, transient=200.0)
    kinds = np.array([fr.attractors[j].kind for j in fr.labels])
    r = np.hypot(ics[:, 0], ics[:, 1])
    # the separatrix repels at rate d(r')/dr = mu + 3 r_u^2 - 5 r_u^4 = 0.247: an IC at
    # distance 1e-6 is decided after ~ ln(1e6)/0.247 = 56 < 200 time units; none is closer
    assert np.min(np.abs(r - RU)) > 1e-6
    np.testing.assert_array_equal(kinds == "equilibrium", r < RU)
    # only a handful of full detections (one per attractor, in batches of 4); the rest
    # were recognised by proximity
    assert fr.n_detected <= 8 and fr.recognised.sum() >= 490
    eq = next(j for j, a in enumerate(fr.attractors) if a.kind == "equilibrium")
    assert fr.fractions[eq] == pytest.approx(np.mean(r < RU), abs=1e-12)
    assert fr.fraction_of("periodic") + fr.fraction_of("equilibrium") == pytest.approx(1.0)
    ds = fr.to_xarray()
    np.testing.assert_array_equal(ds["label"].values, fr.labels)


def test_same_labels_as_brute_force_classify() -> None:
    """The second method: today's classify detects every IC in full."""
    ics = np.random.default_rng(11).uniform(-1.0, 1.0, size=(24, 2))
    fast = basin_fractions(HOPF, None, ics, transient=200.0)
    slow = classify(HOPF, ics=ics, transient=200.0)
    kind_fast = [fast.attractors[j].kind for j in fast.labels]
    kind_slow = [""] * len(ics)
    for rep in slow.attractors:
        for i in rep.ics:
            kind_slow[i] = rep.kind
    assert kind_fast == kind_slow


def test_seeds_are_detected_but_not_counted() -> None:
    ics = np.array([[0.9, 0.0], [0.0, 1.0]])  # both outside r_u: the cycle
    fr = basin_fractions(HOPF, None, ics, seeds=np.array([[0.01, 0.0]]), transient=200.0)
    kinds = [a.kind for a in fr.attractors]
    assert sorted(kinds) == ["equilibrium", "periodic"]
    assert fr.fractions[kinds.index("equilibrium")] == 0.0
    assert fr.fractions[kinds.index("periodic")] == 1.0


def test_basins_on_a_grid_and_the_picture() -> None:
    g = np.linspace(-1.0, 1.0, 21)
    b = basins_of_attraction(HOPF, None, g, g, transient=200.0)
    X, Y = np.meshgrid(g, g)
    inside = np.hypot(X, Y) < RU
    eq = next(j for j, a in enumerate(b.fractions.attractors) if a.kind == "equilibrium")
    np.testing.assert_array_equal(b.labels == eq, inside)  # grid points all off the circle
    ax = b.plot()
    img = ax.images[0].get_array()
    np.testing.assert_array_equal(np.asarray(img), b.labels)
    assert ax.get_xlabel() == "x" and ax.get_ylabel() == "y"
    ds = b.to_xarray()
    assert ds["label"].dims == ("y", "x") and ds["x"].size == 21


def test_set_distance() -> None:
    t = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    c1 = np.c_[np.cos(t), np.sin(t)]
    # concentric circles of radii 1 and 1.5: every point is 0.5 from the other set
    assert set_distance(c1, 1.5 * c1) == pytest.approx(0.5, abs=1e-6)
    assert set_distance(c1, c1) == 0.0
    assert set_distance([[0.0, 0.0]], [[3.0, 4.0]]) == 5.0


def test_bad_input() -> None:
    with pytest.raises(ModelError, match="shape"):
        basin_fractions(HOPF, None, np.zeros((3, 3)))
    with pytest.raises(ValueError, match="finite"):
        basin_fractions(HOPF, None, [[np.nan, 0.0]])
    with pytest.raises(ValueError, match="hit_fraction"):
        basin_fractions(HOPF, None, [[0.1, 0.0]], hit_fraction=2.0)
    with pytest.raises(ValueError, match="dims"):
        basins_of_attraction(HOPF, None, [0.0], [0.0], dims=(0, 0))
    with pytest.raises(ModelError, match="unknown state"):
        basins_of_attraction(HOPF, None, [0.0], [0.0], dims=("x", "q"))


def test_result_contract() -> None:
    """JSON without NaN, provenance with versions, a batched status with one message per IC."""
    import json

    g = np.linspace(-1.0, 1.0, 3)
    b = basins_of_attraction(HOPF, None, g, g, transient=100.0)
    for r in (b, b.fractions):
        d = json.loads(json.dumps(r.to_dict(), allow_nan=False))
        assert "versions" in d["meta"] and isinstance(r.meta["method"], str)
    fr = b.fractions
    assert fr.status.shape == (9,) and len(fr.message) == 9 and np.all(fr.success)
