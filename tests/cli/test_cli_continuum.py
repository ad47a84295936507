"""``dynsys continuum toner-tu``: results checked against independent numbers, outputs never
clobbered, and every bad value refused before any work (exit 2, one ``Error:`` line, nothing
left behind)."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from dynsys.cli import main
from dynsys.continuum import DispersionRelation, TonerTu, band_widths
from dynsys.core.outputs import OutputLock

#: A reduced 1D band run (64 points, dt = 0.2: 3000 steps, about a second).
BAND = ["continuum", "toner-tu", "--dim", "1", "--n", "64", "--dt", "0.2", "--snapshots", "41"]
#: A short 2D run: the linear growth of the seeded mode (1, 1).
GROWTH = ["continuum", "toner-tu", "--dim", "2", "--n", "16", "--t", "4", "--dt", "0.1",
          "--amplitude", "1e-7", "--snapshots", "5"]


def _run(args: list[str]):
    return CliRunner().invoke(main, args)


def test_1d_band_json_matches_the_file_and_the_travelling_wave_orbit(tmp_path):
    """The band of docs/continuum.md at 64 points: its speed is the orbit's (the orbit is
    selected from L and the mean density alone) to 1e-4 -- the issue asks 1 %; the
    profile error at 64 points is 4e-4 (docs), so the peaks agree to 2e-3; front < rear
    (the paper's steep front); the JSON's widths are those of the final profile in the file
    and the mass is conserved to rounding."""
    out = tmp_path / "band.nc"
    res = _run(BAND + ["--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    band = d["band"]
    assert set(band) >= {"speed", "speed_orbit", "peak_density", "front_width", "rear_width"}
    assert band["n_bands"] == 1
    assert band["speed"] == pytest.approx(band["speed_orbit"], rel=1e-4)
    assert band["speed_orbit"] == pytest.approx(1.55194, abs=2e-5)  # docs: 1.5519399 at L = 40
    assert band["peak_density"] == pytest.approx(band["peak_density_orbit"], abs=2e-3)
    assert band["front_width"] < band["rear_width"] / 4
    ds = xr.open_dataset(out, engine="scipy")
    rho = ds["rho"].values
    assert rho.shape == (41, 64) and float(ds["t"][-1]) == pytest.approx(600.0)
    assert (band["front_width"], band["rear_width"]) == pytest.approx(
        band_widths(rho[-1], 40.0), rel=1e-12)
    assert band["peak_density"] == pytest.approx(rho[-1].max(), rel=1e-12)
    assert d["mass_final"] == pytest.approx(44.0, rel=1e-12)


def test_2d_seeded_mode_grows_at_the_rate_of_the_dispersion_relation(tmp_path):
    """Mode (1, 1) of a 40 x 40 box at amplitude 1e-7 (linear): |rho_k(t)| / |rho_k(0)| =
    exp(Re sigma t), sigma from the SymPy dispersion relation, to 1e-4 relative."""
    out = tmp_path / "g.nc"
    res = _run(GROWTH + ["--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert "band" not in d
    ds = xr.open_dataset(out, engine="scipy")
    amp = np.abs(np.fft.fft2(ds["rho"].values)[:, 1, 1])
    k = 2 * np.pi / 40.0
    sigma = DispersionRelation(TonerTu(), 1.1, 2).sigma((k, k))
    lead = sigma[np.argmax(sigma.real)]
    assert d["sigma"] == pytest.approx([lead.real, lead.imag], rel=1e-12)
    np.testing.assert_allclose(amp / amp[0], np.exp(lead.real * ds["t"].values), rtol=1e-4)


def test_stable_ordered_state_reports_no_band(tmp_path):
    """Above the banding threshold (rho0 = 4/3 for the defaults) the ordered state is linearly
    stable: the seeded mode decays and there is no band."""
    res = _run(BAND + ["--rho0", "1.6", "--t", "100", "--out", str(tmp_path / "s.nc"),
                       "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert d["band"] is None and d["band_reason"].startswith("no band")
    assert d["sigma"][0] < 0


def test_existing_output_needs_force_and_a_held_lock_is_refused(tmp_path):
    out = tmp_path / "g.nc"
    out.write_text("keep")
    res = _run(GROWTH + ["--out", str(out)])
    assert res.exit_code == 2 and out.read_text() == "keep"
    assert "--force" in res.output
    with OutputLock(out):
        res = _run(GROWTH + ["--out", str(out), "--force"])
        assert res.exit_code == 2 and f"another run (pid {os.getpid()})" in res.output
    res = _run(GROWTH + ["--out", str(out), "--force"])
    assert res.exit_code == 0, res.output
    assert "rho" in xr.open_dataset(out, engine="scipy")


def test_diverging_run_exits_1_with_one_line(tmp_path):
    """dt = 5 is far beyond the advective limit h k_max |lambda v| ~ 1 (k_max = 5 at 64
    points): the fields blow up."""
    res = _run(BAND + ["--dt", "5", "--t", "2000", "--out", str(tmp_path / "d.nc")])
    assert res.exit_code == 1
    assert res.output.strip().splitlines()[-1].startswith("Error:")
    assert "reduce dt" in res.output and "Traceback" not in res.output


BAD: list[list[str]] = [
    ["--n", "7"], ["--n", "4"], ["--n", "1e9"], ["--n", "abc"], ["--n", "64.5"],
    ["--dim", "3"], ["--dim", "0"],
    ["--t", "0"], ["--t", "nan"], ["--t", "-1"], ["--t", "1e308"],
    ["--dt", "0"], ["--dt", "inf"], ["--dt", "1e-300"],
    ["--snapshots", "1"], ["--snapshots", "1e7"],
    ["--length", "0"], ["--length", "nan"],
    ["--rho0", "0.5"], ["--rho0", "0"], ["--rho0", "inf"],
    ["--alpha", "__import__('os')"], ["--alpha", "rho + x"], ["--alpha", ""],
    ["--pressure", "log(-rho) * I"],
    ["--param", "beta=-1"], ["--param", "nope=1"], ["--param", "beta"], ["--param", "D_2=nan"],
    ["--param", "D_T=0", "--param", "D_B=0"], ["--param", "noise=-1"],
    ["--param", "beta=1", "--param", "beta=2"],
    ["--amplitude", "-1"], ["--seed", "-1"],
    ["--out", "OUT/x.json"], ["--out", "EXISTING"], ["--out", "DIR"],
    ["--out", "/proc/dynsys-test/x.nc"], ["--out", ""],
]


@pytest.mark.parametrize("extra", BAD, ids=[" ".join(b) for b in BAD])
def test_bad_input_is_one_line_exit_2_and_leaves_nothing(extra, tmp_path):
    existing = tmp_path / "existing.nc"
    existing.write_text("x")
    (tmp_path / "dir").mkdir()
    subs = {"OUT": str(tmp_path / "new"), "EXISTING": str(existing), "DIR": str(tmp_path / "dir")}
    extra = [subs.get(a.split("/")[0], a.split("/")[0]) + a[len(a.split("/")[0]):]
             if a.split("/")[0] in subs else a for a in extra]
    args = BAND + extra if "--out" in extra else BAND + extra + ["--out",
                                                                 str(tmp_path / "new/x.nc")]
    before = sorted(p.name for p in tmp_path.rglob("*"))
    res = _run(args)
    assert res.exit_code == 2, res.output
    lines = [ln for ln in res.output.strip().splitlines() if ln.startswith("Error")]
    assert len(lines) == 1 and "Traceback" not in res.output
    assert sorted(p.name for p in tmp_path.rglob("*")) == before
    assert existing.read_text() == "x"
