"""One meaning per flag: ``--param NAME=VALUE`` fixes a value and ``--sweep
NAME=START:STOP[:N]`` is the varied parameter in every command; the older spellings
(``--param NAME=START:STOP[:N]``, ``--fix NAME=VALUE``) give the same results with one
deprecation line on stderr; ``--out FIG.png`` names the flag that draws."""

from __future__ import annotations

import importlib
import json
from pathlib import Path

import click
import numpy as np
import pytest
from click.testing import CliRunner

from dynsys.cli.main import COMMANDS, main, parse_sweep
from dynsys.core.limits import MAX_GRID_POINTS


def run(*args: str) -> click.testing.Result:
    return CliRunner().invoke(main, list(args))


def _command(name: str) -> click.Command:
    module, attr = COMMANDS[name].split(":")
    return getattr(importlib.import_module(module), attr)


def _options(name: str) -> dict[str, click.Option]:
    return {opt: p for p in _command(name).params if isinstance(p, click.Option)
            for opt in p.opts}


# ------------------------------------------------------------------------- the grammar
def test_parse_sweep_values() -> None:
    s = parse_sweep("r = 2.9:3.3:3", points=True)
    assert (s.name, s.start, s.stop, s.n, s.option) == ("r", 2.9, 3.3, 3, "--sweep")
    np.testing.assert_allclose(s.values(), [2.9, 3.1, 3.3])
    down = parse_sweep("r=3.3:2.9:3", points=True)  # downward: the values in that order
    np.testing.assert_allclose(down.values(), [3.3, 3.1, 2.9])
    c = parse_sweep("rho=30:0.5", "--two-param", points=False)
    assert (c.name, c.start, c.stop, c.n, c.option) == ("rho", 30.0, 0.5, None, "--two-param")
    assert parse_sweep("r=0:1:1e3", points=True).n == 1000   # N as for every count
    with pytest.raises(ValueError, match="no number of values"):
        c.values()


@pytest.mark.parametrize(("text", "points", "message"), [
    ("r=1:2", True, "expected NAME=START:STOP:N"),
    ("r=1:2:3", False, "without N"),
    ("r=1", False, "expected NAME=START:STOP"),
    ("=1:2", False, "expected NAME=START:STOP"),
    ("r1:2", False, "expected NAME=START:STOP"),
    ("r=1:1:5", True, "must differ"),
    ("r=a:2:5", True, "not a number"),
    ("r=nan:2:5", True, "finite"),
    ("r=1:inf", False, "finite"),
    ("r=1:1e300", False, "limit"),
    ("r=1:2:1", True, "range"),
    ("r=1:2:2.5", True, "not an integer"),
    (f"r=1:2:{MAX_GRID_POINTS + 1}", True, "range"),
    ("r=1:2:1e99", True, r"1e\+99 is not in the range"),  # not a 100-digit integer
])
def test_parse_sweep_refuses(text: str, points: bool, message: str) -> None:
    with pytest.raises(click.BadParameter, match=message) as info:
        parse_sweep(text, "--sweep", points=points)
    assert info.value.param_hint == "--sweep"


def test_every_command_has_one_meaning_per_flag() -> None:
    """``--param`` is NAME=VALUE wherever it exists; the commands that vary a parameter take
    it as ``--sweep``; ``--fix`` is hidden (deprecated)."""
    for name in ("classify", "lyapunov", "phase-diagram", "collective", "continue", "follow",
                 "orbit-diagram"):
        assert _options(name)["--param"].metavar == "NAME=VALUE", name
    assert _options("continue")["--sweep"].metavar == "NAME=START:STOP"
    assert _options("continue")["--two-param"].metavar == "NAME2=START:STOP"
    for name in ("follow", "orbit-diagram"):
        assert _options(name)["--sweep"].metavar == "NAME=START:STOP:N"
    for name in ("continue", "follow", "orbit-diagram"):
        assert _options(name)["--fix"].hidden
        assert "--fix" not in run(name, "--help").stdout


# ------------------------------------------------------------- old and new spellings
FOLLOW = ["follow", "henon_map", "--ics", "4", "--transient", "200", "--json"]
ORBIT = ["orbit-diagram", "logistic_map", "--transient", "200", "--keep", "20", "--json"]
CONTINUE = ["continue", "henon_map", "--json", "--max-points", "200"]

SPELLINGS = {
    "follow": (FOLLOW, ["--sweep", "a=0.2:0.4:2", "--param", "b=0.2"],
               ["--param", "a=0.2:0.4:2", "--fix", "b=0.2"]),
    "orbit-diagram": (ORBIT, ["--sweep", "r=3.4:3.6:3"], ["--param", "r=3.4:3.6:3"]),
    "continue": (CONTINUE, ["--sweep", "a=0.5:-0.5", "--param", "b=0.3"],
                 ["--param", "a=0.5:-0.5", "--fix", "b=0.3"]),
}


@pytest.mark.parametrize("command", list(SPELLINGS))
def test_old_spellings_give_the_same_result_and_one_warning_each(tmp_path: Path,
                                                                 command: str) -> None:
    base, new, old = SPELLINGS[command]
    out = ["--out", str(tmp_path / "new.json")] if command != "continue" else []
    res_new = run(*base, *new, *out)
    assert res_new.exit_code == 0, res_new.output
    assert res_new.stderr == ""
    out = ["--out", str(tmp_path / "old.json")] if command != "continue" else []
    res_old = run(*base, *old, *out)
    assert res_old.exit_code == 0, res_old.output
    assert res_old.stdout == res_new.stdout          # the same JSON, byte for byte
    warnings = res_old.stderr.splitlines()
    assert all(w.startswith("Warning: ") and "deprecated; use --" in w for w in warnings)
    form = "NAME=START:STOP" if command == "continue" else "NAME=START:STOP:N"
    assert f"Warning: --param {form} (a range) is deprecated; use --sweep {form}" in warnings
    assert ("Warning: --fix NAME=VALUE is deprecated; use --param NAME=VALUE" in warnings) \
        == ("--fix" in old)
    assert len(warnings) == len(set(warnings)) == 1 + ("--fix" in old)


def test_fix_given_twice_warns_once_and_values_agree() -> None:
    new = run("continue", "lorenz", "--sweep", "rho=0.5:5", "--param", "sigma=9",
              "--param", "beta=2", "--json", "--max-points", "100")
    old = run("continue", "lorenz", "--sweep", "rho=0.5:5", "--fix", "sigma=9",
              "--fix", "beta=2", "--json", "--max-points", "100")
    assert new.exit_code == old.exit_code == 0, old.output
    assert old.stdout == new.stdout
    assert old.stderr.splitlines() == [
        "Warning: --fix NAME=VALUE is deprecated; use --param NAME=VALUE"]
    # the fixed values reached the model: the branch point of the origin is at rho = 1
    # for every sigma, beta; the neutral saddle at 1 + (beta^2 + (sigma + 1) beta)/sigma
    sps = {sp["type"]: sp["param"] for b in json.loads(new.stdout)["branches"]
           for sp in b["special_points"]}
    assert sps["branch_point"] == pytest.approx(1.0, abs=1e-8)
    assert sps["neutral_saddle"] == pytest.approx(1 + (4 + 10 * 2) / 9, abs=1e-8)


def test_a_value_given_by_param_and_fix_is_refused() -> None:
    res = run("continue", "lorenz", "--sweep", "rho=1:3", "--param", "sigma=9", "--fix",
              "sigma=8")
    assert res.exit_code == 2
    errors = [ln for ln in res.output.splitlines() if ln.startswith("Error:")]
    assert len(errors) == 1 and "sigma is given twice" in errors[0]


def test_follow_runs_downward(tmp_path: Path) -> None:
    res = run("follow", "logistic_map", "--sweep", "r=3.3:2.9:3", "--ics", "4",
              "--transient", "200", "--out", str(tmp_path / "f.json"), "--json")
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    np.testing.assert_allclose(d["values"], [3.3, 3.1, 2.9])
    # a 2-cycle at 3.3 and 3.1, the fixed point 1 - 1/r at 2.9
    assert [a["state"] for a in d["attractors"] if a["basin_fraction"][2]] == ["equilibrium"]


# ------------------------------------------------------------------- --out FIG.png
@pytest.mark.parametrize("command", [
    ["orbit-diagram", "logistic_map", "--sweep", "r=3:4:5"],
    ["follow", "logistic_map", "--sweep", "r=3:4:5"],
])
def test_a_figure_as_out_names_plot(tmp_path: Path, command: list[str]) -> None:
    fig = tmp_path / "od.png"
    res = run(*command, "--out", str(fig))
    assert res.exit_code == 2
    errors = [ln for ln in res.output.splitlines() if ln.startswith("Error:")]
    assert len(errors) == 1 and f"use --plot {fig} to draw it" in errors[0], res.output
    assert ".nc or .json" in errors[0] and not fig.exists()
