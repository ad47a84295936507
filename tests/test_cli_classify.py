"""``dynsys classify``: report, JSON, and bad input (exit status 2, no traceback)."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest
from click.testing import CliRunner

from dynsys.cli import main
from dynsys.models.particle.naming import STATE_NAMES


def test_json_output() -> None:
    res = CliRunner().invoke(main, ["classify", "--gamma", "1", "--b3", "0.82", "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    assert d["params"]["gamma"] == 1.0 and d["params"]["b3"] == 0.82
    assert d["state"] == "period_doubled"
    for a in d["attractors"]:
        assert a["state"] in STATE_NAMES
        assert {"basin_fraction", "lyapunov", "kind"} <= set(a)
    pd = next(a for a in d["attractors"] if a["state"] == "period_doubled")
    assert pd["period_k"] == 2 and pd["orbit"]["period"] > 0 and len(pd["orbit"]["multipliers"])


def test_human_report_and_extra_param() -> None:
    res = CliRunner().invoke(main, ["classify", "--gamma", "-0.5", "--b3", "0.1", "--ics", "2",
                                    "--param", "kappa=0.5"])
    assert res.exit_code == 0, res.output
    assert res.output.startswith("state: motionless")


@pytest.mark.parametrize("args", [
    ["--gamma", "abc"],
    ["--param", "nosuch=1"],
    ["--param", "kappa=-1"],
    ["--param", "kappa"],
    ["--param", "kappa=x"],
    ["--ics", "0"],
])
def test_bad_input_exits_2(args: list[str]) -> None:
    res = CliRunner().invoke(main, ["classify", *args])
    assert res.exit_code == 2
    assert "Traceback" not in res.output
    assert sum(line.startswith("Error:") for line in res.output.splitlines()) == 1


def test_subprocess() -> None:
    out = subprocess.run([sys.executable, "-m", "dynsys", "classify", "--gamma", "3", "--b3",
                          "0.5", "--ics", "2", "--json"], capture_output=True, text=True,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout)["state"] == "circular"
    bad = subprocess.run([sys.executable, "-m", "dynsys", "classify", "--b3", "x"],
                         capture_output=True, text=True, timeout=300)
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
