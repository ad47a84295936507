"""``dynsys orbit-diagram MODEL``: bifurcations in the JSON, the NetCDF file, the figure, flows
through a section, and bad input (one ``Error:`` line, exit status 2)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from dynsys.cli import main


def test_logistic_period_doublings_and_window(tmp_path: Path) -> None:
    out, fig = tmp_path / "od.nc", tmp_path / "od.png"
    res = CliRunner().invoke(main, ["orbit-diagram", "logistic_map", "--sweep", "r=2.9:3.9:201",
                                    "--transient", "2000", "--out", str(out), "--plot",
                                    str(fig), "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    assert d["param"] == "r" and len(d["values"]) == len(d["lyapunov"]) == 201
    pd = [b["value"] for b in d["bifurcations"] if b["kind"] == "period_doubling"]
    # r1 = 3 and r2 = 1 + sqrt 6 exactly (Strogatz 1994, Table 10.2.1)
    assert pd[0] == pytest.approx(3.0, abs=1e-9) and pd[1] == pytest.approx(1 + np.sqrt(6),
                                                                            abs=1e-9)
    (w3,) = [b for b in d["bifurcations"] if b["kind"] == "window" and b["period_after"] == 3]
    assert w3["value"] == pytest.approx(1 + np.sqrt(8), abs=1e-9)  # saddle-node of F^3
    ds = xr.open_dataset(out)
    np.testing.assert_allclose(ds["lambda1"].values, d["lyapunov"])
    assert fig.stat().st_size > 1000


def test_flow_through_a_section(tmp_path: Path) -> None:
    res = CliRunner().invoke(main, ["orbit-diagram", "rossler", "--sweep", "c=2.5:3.3:5",
                                    "--section", "x=0:+", "--transient", "300", "--keep", "70",
                                    "--out", str(tmp_path / "r.json"), "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.output)
    (b,) = d["bifurcations"]
    # the flip of the period-1 cycle, c = 2.8324 (tests/analysis/attractors/test_orbit_diagram.py
    # checks the
    # multiplier -1 there by shooting)
    assert b["kind"] == "period_doubling" and b["value"] == pytest.approx(2.8324, abs=1e-3)
    assert json.loads((tmp_path / "r.json").read_text()) == d


BAD = [
    (["logistic_map", "--sweep", "r=3:4"], "NAME=START:STOP:N"),
    (["logistic_map", "--sweep", "q=3:4:5"], "no parameter"),
    (["logistic_map", "--sweep", "r=4:3:5"], "START < STOP"),
    (["logistic_map", "--sweep", "r=3:4:5", "--section", "x=0"], "map"),
    (["rossler", "--sweep", "c=3:4:5", "--section", "q=0"], "unknown state"),
    (["rossler", "--sweep", "c=3:4:5", "--section", "x=0:up"], "DIR"),
    (["logistic_map", "--sweep", "r=3:4:5", "--coordinate", "y"], "unknown state"),
    (["logistic_map", "--sweep", "r=3:4:5", "--param", "r=1"], "swept parameter"),
    (["logistic_map", "--param", "r=3:4:5", "--fix", "r=1"], "swept parameter"),
]


@pytest.mark.parametrize(("args", "message"), BAD)
def test_bad_input_is_one_line_exit_2(tmp_path: Path, args: list[str], message: str) -> None:
    res = CliRunner().invoke(main, ["orbit-diagram", *args, "--out", str(tmp_path / "x.nc")])
    assert res.exit_code == 2, res.output
    err = [line for line in res.output.splitlines() if line.startswith("Error:")]
    assert len(err) == 1 and message in err[0], res.output
    assert not (tmp_path / "x.nc").exists()


def test_never_overwrites_without_force(tmp_path: Path) -> None:
    out = tmp_path / "x.nc"
    out.write_text("keep")
    res = CliRunner().invoke(main, ["orbit-diagram", "logistic_map", "--sweep", "r=3:3.2:3",
                                    "--out", str(out)])
    assert res.exit_code == 2 and out.read_text() == "keep"


@pytest.mark.parametrize(("args", "unit", "what"), [
    (["logistic_map", "--sweep", "r=3.4:3.9:3", "--transient", "200", "--keep", "50"],
     "per iterate", "map"),
    (["rossler", "--sweep", "c=2.5:3.3:3", "--section", "x=0:+", "--transient", "100",
      "--keep", "20"], "per return", "Poincaré map"),
])
def test_lambda1_carries_its_unit(tmp_path: Path, args: list[str], unit: str,
                                  what: str) -> None:
    """λ₁ of an orbit diagram is per iterate of the map: per return to the section for a
    flow, not per unit time; so say the JSON, the NetCDF, the text and the figure."""
    import matplotlib

    matplotlib.use("Agg")
    from dynsys.analysis.attractors.orbit_diagram import OrbitDiagram

    out = tmp_path / "od.nc"
    res = CliRunner().invoke(main, ["orbit-diagram", *args, "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["lyapunov_unit"] == unit
    ds = xr.open_dataset(out)
    assert ds["lambda1"].attrs["units"] == unit
    assert ds["lambda1"].attrs["long_name"] == "largest Lyapunov exponent"
    text = CliRunner().invoke(main, ["orbit-diagram", *args, "--out", str(tmp_path / "t.json")])
    assert text.stdout.splitlines()[0] == (f"lambda_1 {unit}: the largest exponent of the "
                                           f"{what} at each value (--json, --out)")
    od = OrbitDiagram(parameter="r", values=np.array([1.0, 2.0]), points=np.zeros((2, 3)),
                      coordinate="x", lyapunov=np.array([0.1, -0.2]), lyapunov_unit=unit)
    ax, ax2 = od.plot()
    assert ax2.get_ylabel() == rf"$\lambda_1$ {unit}"
