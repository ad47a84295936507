"""Tests of the continuation results :class:`Branch` / :class:`SpecialPoint` (issue 9, item 4)."""

from __future__ import annotations

import json

import matplotlib
import numpy as np
import pytest

import dynsys
from dynsys.analysis.continuation.branch import AUTO_LABELS, Branch, SpecialPoint, overlay
from dynsys.analysis.continuation.equilibria import continue_equilibrium

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


@pytest.fixture(scope="module")
def hopf_branch() -> Branch:
    """Supercritical Hopf normal form: stable for p < 0, unstable for p > 0, H at p = 0."""
    m = dynsys.ODE("hopf_nf", ["x", "y"], ["p*x - y - x*(x**2 + y**2)",
                                           "x + p*y - y*(x**2 + y**2)"], {"p": -1.0})
    return continue_equilibrium(m, "p", 1.0, x0=[0.0, 0.0])


def two_param_curve() -> Branch:
    t = np.linspace(0.0, 1.0, 5)
    sp = SpecialPoint("bogdanov_takens", 2, 0.5, np.array([0.1, 0.2]),
                      {"a": 0.5, "b": 0.25}, {"note": "synthetic"})
    return Branch("hopf", "ode", "a", "b", ("x", "y"), t, t ** 2, np.zeros((5, 2)),
                  np.ones(5, bool), np.zeros((5, 2), complex), special_points=(sp,),
                  fixed={"c": 1.0})


def test_save_load_round_trip_is_exact(hopf_branch: Branch, tmp_path) -> None:
    path = tmp_path / "branch.json"
    hopf_branch.save(path)
    back = Branch.load(path)
    assert back.to_dict() == hopf_branch.to_dict()
    for name in ("param_values", "states", "stable", "eigenvalues"):
        a, b = getattr(hopf_branch, name), getattr(back, name)
        assert a.dtype == b.dtype and np.array_equal(a, b), name
    h0, h1 = hopf_branch.points_of("hopf")[0], back.points_of("hopf")[0]
    assert h1.param == h0.param and np.array_equal(h1.state, h0.state)
    assert h1.data["first_lyapunov"] == h0.data["first_lyapunov"]
    assert back.status == hopf_branch.status and back.meta == json.loads(
        json.dumps(hopf_branch.meta))


def test_round_trip_with_nan_and_two_parameters(tmp_path) -> None:
    b = two_param_curve()
    states = b.states.copy()
    states[1, 0] = np.nan
    b = Branch(b.kind, b.system_kind, b.parameter, b.parameter2, b.state_names,
               b.param_values, b.param2_values, states, b.stable, b.eigenvalues,
               period=np.arange(5.0), special_points=b.special_points, fixed=b.fixed)
    path = tmp_path / "curve.json"
    b.save(path)
    back = Branch.load(path)
    assert np.isnan(back.states[1, 0]) and np.array_equal(back.param2_values, b.param2_values)
    assert back.parameter2 == "b" and back.special_points[0].type == "bogdanov_takens"
    assert np.array_equal(back.period, np.arange(5.0)) and back.amplitude is None


def test_load_refuses_other_files(tmp_path) -> None:
    p = tmp_path / "x.json"
    p.write_text('{"a": 1}')
    with pytest.raises(ValueError, match="not a saved dynsys Branch"):
        Branch.load(p)
    p.write_text("not json")
    with pytest.raises(ValueError, match="not a JSON file"):
        Branch.load(p)


def test_to_xarray(hopf_branch: Branch) -> None:
    ds = hopf_branch.to_xarray()
    n = len(hopf_branch)
    assert ds.sizes["point"] == n and list(ds["state"].values) == ["x", "y"]
    assert np.array_equal(ds["param"].values, hopf_branch.param_values)
    # eigenvalues of the normal form on the origin: p +- i
    lam = ds["eigenvalue_real"].values + 1j * ds["eigenvalue_imag"].values
    assert np.allclose(np.sort_complex(lam), np.sort_complex(np.stack(
        [hopf_branch.param_values - 1j, hopf_branch.param_values + 1j], axis=1)), atol=1e-12)
    assert ds.attrs["parameter"] == "p" and ds.attrs["kind"] == "equilibrium"
    sps = json.loads(ds.attrs["special_points"])
    assert [s["type"] for s in sps] == ["hopf"]


def test_plot_stable_solid_unstable_dashed_and_labels(hopf_branch: Branch) -> None:
    fig, ax = plt.subplots()
    hopf_branch.plot(ax, y="norm")
    styles = {line.get_linestyle() for line in ax.lines if len(line.get_xdata()) > 1}
    assert styles == {"-", "--"}
    for line in ax.lines:
        x = np.asarray(line.get_xdata())
        if len(x) > 1 and line.get_linestyle() == "-":
            # stable part: p <= 0, ending on the Hopf point (located to 1e-8)
            assert x.max() <= 1e-8 and x[-1] == hopf_branch.points_of("hopf")[0].param
        if len(x) > 1 and line.get_linestyle() == "--":
            assert x.min() >= -1e-8
    assert [t.get_text() for t in ax.texts] == ["H"]
    assert ax.get_xlabel() == "p" and ax.get_ylabel() == "norm"
    with pytest.raises(ValueError, match="unknown y"):
        hopf_branch.plot(ax, y="nope")
    with pytest.raises(ValueError, match="no period"):
        hopf_branch.plot(ax, y="period")
    plt.close(fig)


def test_overlay_on_orbit_and_phase_diagrams(hopf_branch: Branch) -> None:
    fig, ax = plt.subplots()
    overlay([hopf_branch], ax, x="p", y="x")
    drawn = np.concatenate([line.get_xdata() for line in ax.lines
                            if len(line.get_xdata()) > 1])
    # every point of the branch, plus the Hopf point where the solid and dashed parts meet
    expected = {*np.round(hopf_branch.param_values, 12),
                *(round(sp.param, 12) for sp in hopf_branch.special_points)}
    assert set(np.round(drawn, 12)) == expected
    with pytest.raises(ValueError, match="continued in 'p'"):
        overlay(hopf_branch, ax, x="q")
    curve = two_param_curve()
    fig2, ax2 = plt.subplots()
    overlay(curve, ax2, x="b")  # swapped axes: x = parameter2
    line = ax2.lines[0]
    assert np.array_equal(line.get_xdata(), curve.param2_values)
    assert np.array_equal(line.get_ydata(), curve.param_values)
    assert [t.get_text() for t in ax2.texts] == [AUTO_LABELS["bogdanov_takens"]]
    assert ax2.texts[0].xy == (0.25, 0.5)
    with pytest.raises(ValueError, match="is drawn against"):
        overlay(curve, ax2, x="a", y="x")
    plt.close(fig)
    plt.close(fig2)


def test_special_point_fields_and_labels() -> None:
    sp = SpecialPoint("neutral_saddle", 3, 0.1, np.zeros(2), {"p": 0.1})
    assert sp.label is None and sp.success
    assert SpecialPoint.from_dict(sp.to_dict()).to_dict() == sp.to_dict()
    assert AUTO_LABELS["fold"] == "LP" and AUTO_LABELS["hopf"] == "H"
    assert AUTO_LABELS["fold_of_cycles"] == "LPC" and AUTO_LABELS["bautin"] == "GH"
    # every type a curve reports has a label (MatCont's for the codimension-2 points)
    from dynsys.analysis.continuation.codim2 import FOLD_TESTS, HOPF_TESTS, PD_TESTS

    assert all(AUTO_LABELS[t] for t in (*FOLD_TESTS, *HOPF_TESTS, *PD_TESTS))
    assert [AUTO_LABELS[t] for t in PD_TESTS] == ["LPPD", "R2", "PDNS"]


def test_overlay_on_a_simulated_orbit_diagram_matches_the_stable_part() -> None:
    """Logistic map r in [2.5, 3.9]: the simulated attractor (orbit_diagram, 2000 transient
    iterates) is the stable fixed point x* = 1 - 1/r for r < 3 and leaves the (now dashed,
    unstable) branch after the flip at r = 3 (PD): simulation and continuation agree."""
    from dynsys.analysis.attractors.orbit_diagram import orbit_diagram

    m = dynsys.Map("logistic", ["x"], ["r*x*(1 - x)"], {"r": 2.5})
    values = np.linspace(2.5, 3.9, 29)
    od = orbit_diagram(m, "r", values, [0.3], n_transient=2000, n_keep=50, lyapunov=False)
    b = continue_equilibrium(m, "r", 3.9, x0=[0.6])
    branch_x = np.interp(values, b.param_values, b.states[:, 0])
    stable_at = np.interp(values, b.param_values, b.stable.astype(float)) > 0.5
    below = values < 2.95  # convergence rate |2 - r|^2000 is below 1e-9 there
    # linear interpolation between branch points (steps <= 0.1 in r): error <= |x''| h^2/8
    # with x'' = -2/r^3 > -0.13, i.e. below 2e-4
    assert np.allclose(od.points[below], branch_x[below, None], atol=2e-4)
    assert np.allclose(od.points[below], (1 - 1 / values[below])[:, None], atol=1e-8)
    assert stable_at[below].all() and not stable_at[values > 3.05].any()
    above = values > 3.05
    assert np.all(np.max(np.abs(od.points[above] - branch_x[above, None]), axis=1) > 1e-2)
    fig, ax = plt.subplots()
    od.plot(ax)
    overlay(b, ax, x="r", y="x")
    assert "PD" in [t.get_text() for t in ax.texts]
    plt.close(fig)
