"""``dynsys classify [MODEL]``: report, JSON, any catalogue model, and bad input (exit status 2,
no traceback)."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from click.testing import CliRunner

from dynsys.cli import main
from dynsys.cli.classify import REFERENCE_HALF_WIDTH, default_box
from dynsys.models.classic import lorenz, van_der_pol
from dynsys.studies.particle.naming import STATE_NAMES


def _json(*args: str) -> dict:
    res = CliRunner().invoke(main, ["classify", *args, "--json"])
    assert res.exit_code == 0, res.output
    return json.loads(res.output)


def _inside(ics: list, box: list) -> bool:
    lo, hi = np.array(box, dtype=float).T
    return bool(np.all((lo <= np.array(ics)) & (np.array(ics) <= hi)))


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


def test_particle_as_model_is_the_default_command() -> None:
    """``classify particle --param gamma=G --param b3=B`` is ``classify --gamma G --b3 B``:
    the same model, initial-condition box and naming hook, so the same JSON."""
    args = ["--ics", "4"]
    default = _json("--gamma", "1", "--b3", "0.844", *args)
    assert default == _json("particle", "--param", "gamma=1", "--param", "b3=0.844", *args)
    assert {a["state"] for a in default["attractors"]} == {"chaotic", "revolution_II"}


def test_lorenz_is_chaotic_with_sprotts_exponent() -> None:
    """Lorenz at the classic parameters: one chaotic attractor, lambda1 = 0.9056 (Sprott 2003,
    the model's reference) within three reported error bars, and at least 0.03."""
    d = _json("lorenz")
    assert d["state"] == "chaotic" and len(d["attractors"]) == 1
    a = d["attractors"][0]
    assert a["kind"] == "chaotic" and a["basin_fraction"] == 1.0
    reference = lorenz().metadata["reference"]["lyapunov"][0]
    assert reference == 0.9056
    assert a["lyapunov"][0] == pytest.approx(reference, abs=max(3 * a["lyapunov_error"][0], 0.03))
    # default box: REFERENCE_HALF_WIDTH either side of the reference state (1, 1, 1)
    assert default_box(lorenz()) == [(1 - REFERENCE_HALF_WIDTH, 1 + REFERENCE_HALF_WIDTH)] * 3
    assert _inside(d["initial_conditions"], default_box(lorenz()))


def test_van_der_pol_is_periodic_with_the_reference_period() -> None:
    d = _json("van_der_pol")
    assert d["state"] == "periodic_1"
    (a,) = d["attractors"]
    assert a["kind"] == "periodic" and a["period_k"] == 1
    assert van_der_pol().metadata["reference"]["period"] == pytest.approx(6.663286859323, abs=1e-12)
    assert a["orbit"]["period"] == pytest.approx(6.663286859323, abs=1e-3)


def test_box_one_range_for_all_states_and_the_human_report() -> None:
    res = CliRunner().invoke(main, ["classify", "van_der_pol", "--box", "1:2", "--ics", "2",
                                    "--transient", "50"])
    assert res.exit_code == 0, res.output
    assert res.output.startswith("state: periodic_1   (mu=1)")
    d = _json("van_der_pol", "--box", "-3:-2,2:3", "--ics", "2", "--transient", "50")
    assert _inside(d["initial_conditions"], [(-3, -2), (2, 3)])


@pytest.mark.parametrize(("reference", "box"), [
    ("", [(-1.0, 1.0)] * 2),
    ("initial_state = [0.5, -20.0]", [(0.4, 0.6), (-22.0, -18.0)]),
    ("ic_box = [[-3, 3], [0, 1]]", [[-3, 3], [0, 1]]),
])
def test_default_box_of_a_model_file(tmp_path, reference: str, box: list) -> None:
    """The model's ``ic_box``, else around its reference state, else [-1, 1] for every state."""
    from dynsys.core.modelfile import load_model

    path = tmp_path / "osc.toml"
    path.write_text('name = "osc"\nstates = ["x", "v"]\n[parameters]\nmu = 1.0\n'
                    '[equations]\nx = "v"\nv = "mu*(1 - x**2)*v - x"\n'
                    f"[reference]\n{reference}\n")
    np.testing.assert_allclose(np.array(default_box(load_model(path)), dtype=float), box)
    d = _json(str(path), "--ics", "2", "--transient", "20")
    assert d["state"] == "periodic_1" and _inside(d["initial_conditions"], box)


@pytest.mark.parametrize("args", [
    ["--gamma", "abc"],
    ["--param", "nosuch=1"],
    ["--param", "kappa=-1"],
    ["--param", "kappa"],
    ["--param", "kappa=x"],
    ["--ics", "0"],
    ["no_such_model"],
    ["lorenz", "--box", "0:1,0:1"],
    ["lorenz", "--box", "0:1,0:1,0:1,0:1"],
    ["particle", "--box", "0:1,0:1"],
    ["lorenz", "--box", "1:0"],
    ["lorenz", "--box", "0:1,1:1,0:1"],
    ["lorenz", "--box", "0:nan"],
    ["lorenz", "--box", "nan:1"],
    ["lorenz", "--box", "-inf:1"],
    ["lorenz", "--box", "0:1e308"],
    ["lorenz", "--box", "0-1"],
    ["lorenz", "--box", "a:b"],
    ["lorenz", "--box", ""],
    ["lorenz", "--gamma", "1"],
    ["van_der_pol", "--b3", "0.5"],
    ["lorenz", "--param", "gamma=1"],
    ["lorenz", "--param", "rho=nan"],
    ["particle", "--gamma", "1", "--param", "gamma=2"],
    ["henon_map", "--transient", "10.5"],
    ["lorenz", "--transient", "1e308"],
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


@pytest.mark.parametrize(("model", "unit"), [("lorenz", "per unit time"),
                                              ("logistic_map", "per iterate")])
def test_exponents_carry_their_unit(model: str, unit: str) -> None:
    """classify and lyapunov say per unit time for a flow, per iterate for a map."""
    args = ["classify", model, "--ics", "2", "--transient", "50"]
    res = CliRunner().invoke(main, [*args, "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["meta"]["lyapunov_unit"] == unit
    text = CliRunner().invoke(main, args)
    assert f"lyapunov {unit} (" in text.stdout
    lyap = ["lyapunov", model, "--T", "50", "--transient", "0"]
    res = CliRunner().invoke(main, [*lyap, "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["unit"] == unit
    assert f": lambda {unit} = (" in CliRunner().invoke(main, lyap).stdout
