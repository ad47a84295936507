"""``dynsys follow MODEL``: the documented JSON, the output file, the figure, and bad input
(one ``Error:`` line, exit status 2)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from dynsys.analysis.attractors.classification import classify
from dynsys.cli import main
from dynsys.models.classic import logistic_map

ARGS = ["follow", "logistic_map", "--sweep", "r=2.9:3.3:3", "--ics", "20", "--transient",
        "2000"]


def test_json_matches_classify_and_the_file(tmp_path: Path) -> None:
    out = tmp_path / "f.nc"
    fig = tmp_path / "f.png"
    res = CliRunner().invoke(main, [*ARGS, "--out", str(out), "--json", "--plot", str(fig)])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    assert set(d) == {"param", "values", "attractors"} and d["param"] == "r"
    np.testing.assert_allclose(d["values"], [2.9, 3.1, 3.3])
    for a in d["attractors"]:
        assert set(a) == {"id", "state", "basin_fraction"} and len(a["basin_fraction"]) == 3
    # one attractor per value (fixed point 1 - 1/r at 2.9, 2-cycles at 3.1 and 3.3): each
    # value's fractions add up to 1, and the states agree with classify at that value
    for i, r in enumerate(d["values"]):
        fr = [a["basin_fraction"][i] for a in d["attractors"] if a["basin_fraction"][i]]
        assert sum(fr) == pytest.approx(1.0)
        c = classify(logistic_map(), {"r": r}, n_ics=4, ic_box=[(0.2, 0.4)], transient=2000)
        names = {a["state"] for a in d["attractors"] if a["basin_fraction"][i] is not None}
        assert names == set(c.states)
    ds = xr.open_dataset(out)
    assert ds["basin_fraction"].dims == ("r", "attractor")
    assert list(ds["attractor"].values) == [a["id"] for a in d["attractors"]]
    assert fig.stat().st_size > 1000
    # never overwritten without --force
    again = CliRunner().invoke(main, [*ARGS, "--out", str(out)])
    assert again.exit_code == 2 and "--force" in again.output
    forced = CliRunner().invoke(main, [*ARGS, "--out", str(out), "--force"])
    assert forced.exit_code == 0, forced.output


def test_json_out_file_is_the_printed_object(tmp_path: Path) -> None:
    out = tmp_path / "f.json"
    res = CliRunner().invoke(main, [*ARGS, "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(out.read_text()) == json.loads(res.output)


BAD = [
    (["--sweep", "r=2.9:3.3"], "NAME=START:STOP:N"),
    (["--sweep", "r=3:3:3"], "differ"),
    (["--sweep", "r=2.9:3.3:1"], "range"),
    (["--sweep", "r=2.9:nan:3"], "finite"),
    (["--sweep", "q=2.9:3.3:3"], "no parameter"),
    (["--sweep", "r=2.9:3.3:3", "--param", "r=1"], "followed parameter"),
    (["--sweep", "r=2.9:3.3:3", "--param", "q=1"], "q"),
    (["--sweep", "r=2.9:3.3:3", "--ics", "0"], "range"),
    (["--sweep", "r=2.9:3.3:3", "--transient", "10.5"], "iterations"),
    ([], "Missing option '--sweep'"),
    (["--sweep", "r=2.9:3.3:3", "--param", "r=2.9:3.3:3"], "one swept parameter"),
    # the deprecated spellings are checked as strictly
    (["--param", "r=2.9:3.3"], "NAME=START:STOP:N"),
    (["--param", "r=2.9:3.3:3", "--fix", "r=1"], "followed parameter"),
]


@pytest.mark.parametrize(("extra", "message"), BAD)
def test_bad_input_is_one_line_exit_2(tmp_path: Path, extra: list[str], message: str) -> None:
    res = CliRunner().invoke(main, ["follow", "logistic_map", *extra, "--out",
                                    str(tmp_path / "x.nc")])
    assert res.exit_code == 2, res.output
    err = [line for line in res.output.splitlines() if line.startswith("Error:")]
    assert len(err) == 1 and message in err[0], res.output
    assert "Traceback" not in res.output and not (tmp_path / "x.nc").exists()


def test_bad_suffix(tmp_path: Path) -> None:
    res = CliRunner().invoke(main, [*ARGS, "--out", str(tmp_path / "x.txt")])
    assert res.exit_code == 2 and "Error:" in res.output


def test_particle_follows_the_papers_coexistence(tmp_path: Path) -> None:
    """MODEL ``particle``: at γ = 1 revolution II coexists with quasi-periodic I at b₃ = 0.8 and
    with quasi-periodic II at b₃ = 0.9 (Tarama, Itino, Menzel & Ohta 2014, the coexistence the
    README's tour checks with classify); the revolution II attractor keeps its IDs."""
    res = CliRunner().invoke(main, ["follow", "particle", "--sweep", "b3=0.8:0.9:2",
                                    "--param", "gamma=1", "--ics", "6", "--out",
                                    str(tmp_path / "p.json"), "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    at = [{a["state"] for a in d["attractors"] if a["basin_fraction"][i] is not None}
          for i in range(2)]
    assert at == [{"revolution_II", "quasi_periodic_I"}, {"revolution_II", "quasi_periodic_II"}]
    rev = [a for a in d["attractors"] if a["state"] == "revolution_II"]
    assert rev and all(None not in a["basin_fraction"] for a in rev)
