"""``dynsys collective ... --number-fluctuations``: zeta and its error bar in the JSON."""

from __future__ import annotations

import json

import numpy as np
from click.testing import CliRunner

from dynsys.cli import main
from dynsys.collective import load, result_fluctuations

ARGS = ["collective", "vicsek", "--n", "2048", "--rho", "2", "--eta", "1", "--t", "200",
        "--frames", "20", "--seed", "4"]


def test_json_has_zeta_of_the_written_frames(tmp_path):
    """The printed zeta is the analysis of the frames of the second half of the run in --out
    (recomputed here from the file); at eta = 1 the headings are uniform and independent, the
    particles random walkers: zeta is the binomial slope of uncorrelated points,
    sqrt(N p (1 - p)) against N p over the fitted sizes, within 4 error bars."""
    out = tmp_path / "v.nc"
    res = CliRunner().invoke(main, ARGS + ["--out", str(out), "--json",
                                           "--number-fluctuations"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout.strip().splitlines()[-1])
    again = result_fluctuations(load(out), seed=4)
    assert d["zeta"] == again.zeta and d["zeta_error"] == again.zeta_error
    assert d["number_fluctuations"]["snapshots"] == 11  # frames at t = 100, 110, ..., 200
    assert d["number_fluctuations"]["error_method"] == "bootstrap over snapshots"
    fitted = np.array(d["number_fluctuations"]["fitted"])
    mean = np.array(d["number_fluctuations"]["mean"])[fitted]
    p = mean / 2048
    binomial = np.polyfit(np.log(mean), 0.5 * np.log(mean * (1 - p)), 1)[0]
    assert 0 < d["zeta_error"] < 0.05
    assert d["zeta_block_error"] == d["number_fluctuations"]["zeta_block_error"] > 0
    assert abs(d["zeta"] - binomial) < 4 * d["zeta_error"]


def test_text_output_names_the_error_method(tmp_path):
    res = CliRunner().invoke(main, ARGS + ["--out", str(tmp_path / "v.nc"),
                                           "--number-fluctuations"])
    assert res.exit_code == 0, res.output
    assert "(bootstrap over snapshots, 11 snapshots; +- " in res.stdout
    assert res.stdout.rstrip().endswith(" over blocks of snapshots)")
    assert res.stdout.startswith("zeta = ")


def test_too_few_particles_is_one_line_and_exit_2_before_any_work(tmp_path):
    out = tmp_path / "sub" / "v.nc"
    args = ["collective", "vicsek", "--n", "64", "--rho", "2", "--t", "10", "--out", str(out),
            "--number-fluctuations"]
    res = CliRunner().invoke(main, args)
    assert res.exit_code == 2
    lines = res.output.strip().splitlines()
    assert lines[-1].startswith("Error:") and "--number-fluctuations" in lines[-1]
    assert "Traceback" not in res.output
    assert not (tmp_path / "sub").exists()
