"""``dynsys continue``: the issue's JSON shape, Lorenz's reference values, two-parameter
curves, plots, and a table of bad inputs (exit 2, one ``Error:`` line).

References: Lorenz (sigma = 10, beta = 8/3): pitchfork (branch point) of the origin at
rho = 1, Hopf of C+- at rho = sigma (sigma + beta + 3)/(sigma - beta - 1) = 470/19 with
state (+-sqrt(beta (rho - 1)), +-sqrt(beta (rho - 1)), rho - 1), subcritical (Kuznetsov,
*Elements of Applied Bifurcation Theory*, 3rd ed., example 3.? / Sparrow 1982).  On the
origin branch the eigenvalues are -beta and the roots of l^2 + 11 l - 10 (rho - 1); the
real pair l = +-beta (a neutral saddle, not a Hopf point) is at rho = 1 + (beta^2 + 11 beta)/10.
"""

from __future__ import annotations

import importlib.util
import json
import math

import numpy as np
import pytest
from click.testing import CliRunner

from dynsys.cli import main

RHO_H = 470 / 19
BETA = 8 / 3

BT_TOML = """\
name = "Bogdanov-Takens normal form"
kind = "ode"
states = ["x", "y"]

[parameters]
b1 = -0.25
b2 = -0.5

[equations]
x = "y"
y = "b1 + b2*y + x**2 - x*y"
"""

NO_EQUILIBRIUM = """\
name = "no equilibrium"
kind = "ode"
states = ["x"]

[parameters]
mu = 1.0

[equations]
x = "mu + x**2"
"""


def run(args, cwd=None):
    return CliRunner().invoke(main, args, catch_exceptions=False)


@pytest.fixture(scope="module")
def lorenz_json():
    res = run(["continue", "lorenz", "--sweep", "rho=0.5:30", "--json"])
    assert res.exit_code == 0, res.output
    return json.loads(res.output)


def test_lorenz_json_shape(lorenz_json):
    assert set(lorenz_json) == {"model", "branches"}
    for b in lorenz_json["branches"]:
        assert {"kind", "parameter", "points", "special_points"} <= set(b)
        assert b["kind"] == "equilibrium" and b["parameter"] == "rho" and b["points"] > 10
        for sp in b["special_points"]:
            assert {"type", "param", "state"} <= set(sp) and len(sp["state"]) == 3


def test_lorenz_reference_values(lorenz_json):
    sps = [sp for b in lorenz_json["branches"] for sp in b["special_points"]]
    (bp,) = [sp for sp in sps if sp["type"] == "branch_point"]
    assert bp["param"] == pytest.approx(1.0, abs=1e-8)
    hopf = [sp for sp in sps if sp["type"] == "hopf"]
    assert len(hopf) == 2   # on C+ and C- (switched onto at the branch point)
    c = math.sqrt(BETA * (RHO_H - 1))
    for sp in hopf:
        assert sp["param"] == pytest.approx(RHO_H, abs=1e-8)
        assert abs(sp["state"][0]) == pytest.approx(c, abs=1e-7)
        assert sp["state"][2] == pytest.approx(RHO_H - 1, abs=1e-7)
        assert sp["criticality"] == "subcritical" and sp["first_lyapunov"] > 0
        # onset period 0.65283 (the issue)
        assert sp["period"] == pytest.approx(0.65283, abs=1e-5)
    assert sorted(sp["state"][0] > 0 for sp in hopf) == [False, True]
    (ns,) = [sp for sp in sps if sp["type"] == "neutral_saddle"]
    assert ns["param"] == pytest.approx(1 + (BETA**2 + 11 * BETA) / 10, abs=1e-8)


def test_downward_sweep():
    """START > STOP: from rho = 30 down. C+ is followed through the pitchfork onto C- (a
    branch that folds back), so the branch point is not switched at again: each Hopf point
    is reported once."""
    res = run(["continue", "lorenz", "--sweep", "rho=30:0.5", "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    hopf = [sp for b in d["branches"] for sp in b["special_points"] if sp["type"] == "hopf"]
    assert [h["param"] for h in hopf] == pytest.approx([RHO_H, RHO_H], abs=1e-8)
    assert sorted(h["state"][0] > 0 for h in hopf) == [False, True]
    bps = [sp["param"] for b in d["branches"] for sp in b["special_points"]
           if sp["type"] == "branch_point"]
    assert bps and all(p == pytest.approx(1.0, abs=1e-8) for p in bps)


def test_from_and_text_output():
    res = run(["continue", "lorenz", "--sweep", "rho=20:30", "--from", "7,7,19"])
    assert res.exit_code == 0, res.output
    lines = res.output.splitlines()
    assert lines[0].startswith("equilibrium branch in rho")
    assert any(ln.strip().startswith("H ") and "rho = 24.736842" in ln for ln in lines)
    assert len([ln for ln in lines if ln.startswith("equilibrium")]) == 1


def test_two_param_and_plot(tmp_path):
    """The BT normal form at b2 = -0.5 in b1 from -1: a fold at b1 = 0 and a Hopf point at
    b1 = -b2^2 = -0.25 (x = b2 < 0); in (b1, b2) both curves end at the BT point (0, 0)."""
    model = tmp_path / "bt.toml"
    model.write_text(BT_TOML)
    fig = tmp_path / "bt.png"
    args = ["continue", str(model), "--sweep", "b1=-1:0.5", "--two-param", "b2=-0.5:0.5",
            "--json", "--plot", str(fig)]
    res = run(args)
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    kinds = [b["kind"] for b in d["branches"]]
    assert kinds.count("equilibrium") >= 1 and "fold" in kinds and "hopf" in kinds
    one = [sp for b in d["branches"] if b["kind"] == "equilibrium"
           for sp in b["special_points"]]
    assert any(sp["type"] == "fold" and abs(sp["param"]) < 1e-8 for sp in one)
    assert any(sp["type"] == "hopf" and sp["param"] == pytest.approx(-0.25, abs=1e-8)
               for sp in one)
    for b in d["branches"]:
        if b["kind"] in ("fold", "hopf"):
            assert b["parameter2"] == "b2"
            (bt,) = [sp for sp in b["special_points"] if sp["type"] == "bogdanov_takens"]
            assert abs(bt["param"]) < 1e-8 and abs(bt["param2"]) < 1e-8
    assert fig.stat().st_size > 1000
    again = run(args)      # an existing figure is not replaced without --force
    assert again.exit_code == 2 and "--force" in again.output
    assert run([*args, "--force"]).exit_code == 0


def test_cycles():
    """--cycles continues the cycle born at the Hopf point: its first point has the onset
    period 2 pi / omega = 0.65283 (the issue); without the cycles module: exit 2."""
    args = ["continue", "lorenz", "--sweep", "rho=20:30", "--from", "7,7,19", "--cycles",
            "--json"]
    res = run(args)
    if importlib.util.find_spec("dynsys.analysis.continuation.cycles") is None:
        assert res.exit_code == 2 and "dynsys.analysis.continuation.cycles" in res.output
        return
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    kinds = [b["kind"] for b in d["branches"]]
    assert kinds[0] == "equilibrium" and "periodic" in kinds
    periodic = d["branches"][kinds.index("periodic")]
    assert periodic["points"] > 2 and periodic["parameter"] == "rho"


LURE_TOML = """\
name = "Lur'e"
kind = "ode"
states = ["x", "y", "z"]

[parameters]
alpha = 1.5
beta = 1.0

[equations]
x = "y"
y = "z"
z = "-alpha*z - beta*y - x + x**2"
"""


def test_cycles_two_param_period_doubling(tmp_path):
    """Lur'e (BifurcationKit's test/testLure.jl): the cycle of the Hopf point alpha = 1/beta
    doubles its period at alpha = 0.63030 (beta = 1); --cycles --two-param follows that
    period doubling to beta = 0.9, where an independent one-parameter run (equilibrium ->
    Hopf -> cycle -> period doubling, all at beta = 0.9) must find the same alpha."""
    from dynsys.analysis.continuation.cycles import continue_cycle
    from dynsys.analysis.continuation.equilibria import continue_equilibrium
    from dynsys.core.modelfile import load_model

    path = tmp_path / "lure.toml"
    path.write_text(LURE_TOML)
    res = run(["continue", str(path), "--sweep", "alpha=1.5:0.6", "--from", "0,0,0",
               "--cycles", "--two-param", "beta=1:0.9", "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    pds = [sp for b in d["branches"] if b["kind"] == "periodic" for sp in b["special_points"]
           if sp["type"] == "period_doubling"]
    assert [sp["param"] for sp in pds] == pytest.approx([0.63030], abs=5e-6)
    (hopf,) = [b for b in d["branches"] if b["kind"] == "hopf"]
    # the Hopf curve of the origin is alpha beta = 1 (char. polynomial l^3 + a l^2 + b l + 1)
    assert hopf["last"]["param2"] == pytest.approx(0.9)
    assert hopf["last"]["param"] == pytest.approx(1 / 0.9, abs=1e-9)
    (curve,) = [b for b in d["branches"] if b["kind"] == "period_doubling"]
    assert curve["parameter2"] == "beta" and curve["last"]["param2"] == pytest.approx(0.9)
    m = load_model(path)
    eq = continue_equilibrium(m, "alpha", 0.6, start=1.5, params={"beta": 0.9}, x0=[0, 0, 0])
    ref = continue_cycle(m, eq.points_of("hopf")[0], "alpha", 0.6).points_of(
        "period_doubling")[0]
    # both to ~1e-9 (Newton 1e-10, location 1e-11 in arclength); shooting rtol 1e-10
    assert curve["last"]["param"] == pytest.approx(ref.param, abs=1e-7)


BAD = [
    (["nope", "--sweep", "rho=0.5:30"], "unknown model"),
    (["lorenz", "--sweep", "nope=0.5:30"], "unknown parameter"),
    (["lorenz", "--sweep", "rho=0.5"], "NAME=START:STOP"),
    (["lorenz", "--sweep", "rho0.5:30"], "NAME=START:STOP"),
    (["lorenz", "--sweep", "rho=1:1"], "differ"),
    (["lorenz", "--sweep", "rho=a:3"], "not a number"),
    (["lorenz", "--sweep", "rho=nan:3"], "finite"),
    (["lorenz", "--sweep", "rho=1:inf"], "finite"),
    (["lorenz", "--sweep", "rho=1:1e300"], "limit"),
    (["lorenz", "--sweep", "rho=1:3", "--param", "rho=2"], "continued parameter"),
    (["lorenz", "--sweep", "rho=1:3", "--param", "nope=2"], "unknown parameter"),
    (["lorenz", "--sweep", "rho=1:3", "--param", "sigma=2", "--param", "sigma=3"], "twice"),
    (["lorenz", "--sweep", "rho=1:3", "--param", "sigma=nan"], "finite"),
    (["lorenz", "--sweep", "rho=1:3", "--from", "1,2"], "3 states"),
    (["lorenz", "--sweep", "rho=1:3", "--from", "1,2,x"], "not a number"),
    (["lorenz", "--sweep", "rho=1:3", "--two-param", "rho=1:2"], "continued parameter"),
    (["lorenz", "--sweep", "rho=1:3", "--two-param", "nope=1:2"], "unknown parameter"),
    (["lorenz", "--sweep", "rho=1:3", "--two-param", "beta=1:1"], "differ"),
    (["lorenz", "--sweep", "rho=1:3", "--param", "beta=1", "--two-param", "beta=1:2"],
     "give one"),
    (["lorenz", "--sweep", "rho=1:3:10"], "without N"),
    (["lorenz"], "Missing option '--sweep'"),
    (["lorenz", "--sweep", "rho=1:3", "--param", "sigma=1:2"], "one swept parameter"),
    (["logistic_map", "--sweep", "r=2:3", "--two-param", "r=1:2"], "continued parameter"),
    (["lorenz", "--sweep", "rho=1:3", "--plot", "fig.txt"], ".png"),
    (["lorenz", "--sweep", "rho=1:3", "--max-points", "1"], "range"),
    (["logistic_map", "--sweep", "r=2:5"], "outside its range"),      # r in [0, 4]
    (["lorenz", "--sweep", "beta=-1:3"], "outside its range"),        # beta >= 0
    (["lorenz", "--sweep", "rho=1:3", "--two-param", "beta=1:-2"], "outside its range"),
]


@pytest.mark.parametrize("args, text", BAD, ids=[" ".join(a) for a, _ in BAD])
def test_bad_input(args, text):
    res = run(["continue", *args])
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.splitlines() if ln.strip()]
    assert "Traceback" not in res.output
    assert lines[-1].startswith("Error:") and text in res.output


def test_start_does_not_converge(tmp_path):
    """x' = mu + x^2 has no equilibrium for mu > 0: with --from the Newton start fails, and
    without it no equilibrium is found; both one line, exit 2."""
    model = tmp_path / "none.toml"
    model.write_text(NO_EQUILIBRIUM)
    for extra in (["--from", "0.3"], []):
        res = run(["continue", str(model), "--sweep", "mu=1:2", *extra])
        assert res.exit_code == 2, res.output
        lines = [ln for ln in res.output.splitlines() if ln.strip()]
        assert len(lines) == 1 and lines[0].startswith("Error:")
        assert ("does not converge" if extra else "no equilibrium") in lines[0]


def test_map_two_param():
    """Hénon map (Hénon, Commun. Math. Phys. 50, 69 (1976)) at b = 0.3, a from 3.5 down:
    flip at a = 3(1-b)^2/4 = 0.3675 and fold at a = -(1-b)^2/4 = -0.1225; --two-param
    follows both to b = -1.5 (inside a in [-1.5, 3.5]): the flip curve a = 3(1-b)^2/4 has
    its 1:2 resonance at (a, b) = (3, -1), the fold curve its 1:1 resonance at (-1, -1)
    (closed forms derived in tests/analysis/continuation/test_codim2_maps.py)."""
    res = run(["continue", "henon_map", "--sweep", "a=3.5:-1.5", "--two-param", "b=0.3:-1.5",
               "--max-points", "600", "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    one = {sp["type"]: sp["param"] for b in d["branches"] if b["kind"] == "equilibrium"
           for sp in b["special_points"]}
    assert one == pytest.approx({"flip": 0.3675, "fold": -0.1225}, abs=1e-8)
    curves = {b["kind"]: b for b in d["branches"] if b["kind"] != "equilibrium"}
    assert set(curves) == {"fold", "flip"}
    for kind, typ, a in (("flip", "resonance_1_2", 3.0), ("fold", "resonance_1_1", -1.0)):
        b = curves[kind]
        assert b["parameter2"] == "b" and b["status"] == 0
        (sp,) = b["special_points"]
        assert sp["type"] == typ
        assert sp["param"] == pytest.approx(a, abs=1e-8)
        assert sp["param2"] == pytest.approx(-1.0, abs=1e-8)
    # the flip curve ends on a = 3.5 (b = 1 - sqrt(4 a / 3)), the fold curve on a = -1.5
    assert curves["flip"]["last"]["param2"] == pytest.approx(1 - math.sqrt(14 / 3), abs=1e-8)
    assert curves["fold"]["last"]["param2"] == pytest.approx(1 - math.sqrt(6), abs=1e-8)


def test_map_two_param_docs_command():
    """The fold/flip command of docs/continuation-two-parameter.md, verbatim (default
    options, text output): the same two codimension-2 points as the JSON run above."""
    res = run(["continue", "henon_map", "--sweep", "a=3.5:-1.5", "--two-param", "b=0.3:-1.5"])
    assert res.exit_code == 0, res.output
    lines = [ln.strip() for ln in res.output.splitlines()]
    assert [ln for ln in lines if ln.startswith(("R1 ", "R2 "))] == [
        "R2  resonance_1_2    a = 3, b = -1  state = (0.333333, -0.333333)",
        "R1  resonance_1_1    a = -1, b = -1  state = (1, -1)"]


def test_map_two_param_neimark_sacker():
    """Hénon map at a = 1/2 in b: Neimark-Sacker at b = -1; its curve in (b, a) is b = -1
    with the 1:3 resonance at a = 5/4 (cos theta = 1 - sqrt(1 + a) = -1/2) and the 1:2
    resonance at a = 3 (cos theta = -1).  The command of docs/continuation-two-parameter.md,
    verbatim."""
    res = run(["continue", "henon_map", "--sweep", "b=0:-1.5", "--two-param", "a=0.5:3.5"])
    assert res.exit_code == 0, res.output
    lines = res.output.splitlines()
    assert any(ln.startswith("neimark_sacker curve in (b, a)") for ln in lines)
    (r3,) = [ln for ln in lines if ln.strip().startswith("R3 ")]
    assert "resonance_1_3" in r3 and "b = -1, a = 1.25 " in r3
    (r2,) = [ln for ln in lines if ln.strip().startswith("R2 ")]
    assert "resonance_1_2" in r2 and "b = -1, a = 3 " in r2


def test_errors_name_the_option_as_typed():
    """The message names ``--sweep`` / ``--two-param`` (``--param`` in the deprecated
    spelling), not the Python parameter's name."""
    res = run(["continue", "lorenz", "--sweep", "rho=nan:3"])
    assert res.exit_code == 2 and "Invalid value for --sweep:" in res.output
    res = run(["continue", "lorenz", "--param", "rho=nan:3"])
    assert res.exit_code == 2 and "Invalid value for --param:" in res.output
    res = run(["continue", "lorenz", "--sweep", "rho=1:3", "--two-param", "sigma=1:1"])
    assert res.exit_code == 2 and "Invalid value for --two-param:" in res.output


def test_text_prints_zero_for_rounding_noise_and_the_json_keeps_it(lorenz_json):
    """The origin of Lorenz is (0, 0, 0) exactly; the continuation gives components like
    4.7e-164, far below what it resolves (ZERO_TOL relative to the state's size): the text
    prints 0, the JSON keeps the digits."""
    from dynsys.cli.continuation import ZERO_TOL, _num

    res = run(["continue", "lorenz", "--sweep", "rho=0.5:30"])
    assert res.exit_code == 0, res.output
    (bp,) = [ln for ln in res.output.splitlines() if ln.strip().startswith("BP ")]
    assert bp.strip() == "BP  branch_point     rho = 1  state = (0, 0, 0)"
    assert not any("e-1" in ln or "e-2" in ln for ln in res.output.splitlines())
    (raw,) = [sp for b in lorenz_json["branches"] for sp in b["special_points"]
              if sp["type"] == "branch_point"]
    assert all(abs(v) < ZERO_TOL for v in raw["state"])
    assert _num(4.74557e-164, 1.0, ".6g") == "0" and _num(-3e-13, 0.5, ".6g") == "0"
    assert _num(1e-9, 1.0, ".6g") == "1e-09"                 # resolved: printed
    assert _num(1e-10, 1e3, ".6g") == "0"                    # below 1e-12 of the scale
    assert _num(2.5e-3, 1e3, ".6g") == "0.0025"


def test_mirror_branches_are_marked(lorenz_json):
    """C+ and C- of Lorenz are mirror images under (x, y, z) -> (-x, -y, z), a symmetry of
    the equations; the origin's branch is its own image, not a copy."""
    res = run(["continue", "lorenz", "--sweep", "rho=0.5:30"])
    heads = [ln for ln in res.output.splitlines() if ln.startswith("equilibrium branch")]
    assert [h.split(":")[0] for h in heads] == [
        "equilibrium branch in rho (branch 1)", "equilibrium branch in rho (branch 2)",
        "equilibrium branch in rho (branch 3, mirror image of branch 2 under (x, y, z) -> "
        "(-x, -y, z))"]
    marks = [(b.get("mirror_of"), b.get("mirror_signs")) for b in lorenz_json["branches"]]
    assert marks == [(None, None), (None, None), (1, [-1, -1, 1])]
    c_plus, c_minus = lorenz_json["branches"][1:]
    assert [sp["param"] for sp in c_plus["special_points"]] == pytest.approx(
        [sp["param"] for sp in c_minus["special_points"]], abs=1e-12)


def test_mirror_signs_checks_the_symmetry_of_the_model(tmp_path):
    """The same branches are no mirror images for a model without the symmetry (a constant
    added to x' breaks it), nor is a branch a mirror image of itself or of another one."""
    from dynsys.analysis.continuation.branch import mirror_signs
    from dynsys.analysis.continuation.equilibria import continue_equilibrium
    from dynsys.analysis.continuation.switching import switch_branch
    from dynsys.core.modelfile import load_model
    from dynsys.models.classic import lorenz

    m = lorenz()
    origin = continue_equilibrium(m, "rho", 30, start=0.5, x0=[0, 0, 0])
    (bp,) = origin.points_of("branch_point")
    plus, minus = (switch_branch(m, bp, 30, param="rho", direction=d) for d in (1, -1))
    assert plus.states[-1][0] * minus.states[-1][0] < 0
    np.testing.assert_array_equal(mirror_signs(plus, minus, m), [-1, -1, 1])
    np.testing.assert_array_equal(mirror_signs(minus, plus, m), [-1, -1, 1])
    assert mirror_signs(plus, plus, m) is None
    assert mirror_signs(origin, plus, m) is None
    path = tmp_path / "skewed.toml"
    path.write_text('name = "skewed Lorenz"\nstates = ["x", "y", "z"]\n[parameters]\n'
                    'sigma = 10.0\nrho = 28.0\nbeta = 2.6666666666666665\n[equations]\n'
                    'x = "sigma*(y - x) + 1e-6"\ny = "x*(rho - z) - y"\nz = "x*y - beta*z"\n')
    assert mirror_signs(plus, minus, load_model(path)) is None
