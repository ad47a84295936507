"""Results that are never lost or clobbered, and runs that are checked before they start
(the issue "Trust"): a failed save keeps the checkpoint, outputs are only replaced with
``--force``, concurrent runs on one output are refused, and every size is bounded."""

from __future__ import annotations

import errno
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from dynsys.cli import main
from dynsys.collective import (
    CellList,
    ModelI,
    Vicsek,
    density_ramp,
    load,
    neighbours,
    run_to_file,
    save,
    simulate,
)
from dynsys.collective.protocols import ramp
from dynsys.collective.results import checkpoint_for
from dynsys.core import outputs

VICSEK = ["vicsek", "--n", "200", "--rho", "1", "--t", "20", "--seed", "2"]
MODEL1 = ["model1", "--n", "16", "--rho", "0.05", "--t", "0.1"]


def run_cli(*args):
    return CliRunner().invoke(main, ["collective", *map(str, args)])


def files(folder):
    return sorted(p.relative_to(folder) for p in folder.rglob("*"))


def no_space(*args, **kwargs):
    raise OSError(errno.ENOSPC, "No space left on device")


@pytest.fixture
def steps(monkeypatch):
    """Count the ``advance`` calls of every model (a run that is not recomputed makes none)."""
    calls = []
    for cls in (ModelI, Vicsek):
        original = cls.advance

        def advance(self, *args, _original=original, **kwargs):
            calls.append(type(self).__name__)
            return _original(self, *args, **kwargs)

        monkeypatch.setattr(cls, "advance", advance)
    return calls


def test_failed_save_keeps_the_checkpoint_and_the_rerun_resumes(tmp_path, monkeypatch, steps):
    assert run_cli(*VICSEK, "--out", tmp_path / "reference.nc").exit_code == 0
    out = tmp_path / "run.nc"
    with monkeypatch.context() as m:
        m.setattr(xr.Dataset, "to_netcdf", no_space)
        failed = run_cli(*VICSEK, "--out", out)
    assert failed.exit_code == 2 and "No space left on device" in failed.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["reference.nc",
                                                         "run.nc.checkpoint.npz"]
    steps.clear()
    again = run_cli(*VICSEK, "--out", out)
    assert again.exit_code == 0 and "resuming" in again.output
    assert steps == []  # the finished run came from the checkpoint
    assert not checkpoint_for(out).exists()
    xr.testing.assert_identical(load(out).to_xarray(), load(tmp_path / "reference.nc").to_xarray())


def test_failed_ramp_save_keeps_the_checkpoint_and_the_rerun_resumes(tmp_path, monkeypatch):
    model, densities = ModelI(eta=0.1), ramp(0.1, 0.12, step=0.01)
    full = density_ramp(model, model.random_state(64, 0.1, 1), densities, 0.5, seed=4)
    stages = []

    def run(checkpoint):
        return density_ramp(model, model.random_state(64, 0.1, 1), densities, 0.5, seed=4,
                            checkpoint=checkpoint, progress=lambda k, n: stages.append(k))

    out = tmp_path / "ramp.nc"
    with monkeypatch.context() as m:
        m.setattr(xr.Dataset, "to_netcdf", no_space)
        with pytest.raises(OSError, match="No space"):
            run_to_file(out, run)
    assert [p.name for p in tmp_path.iterdir()] == ["ramp.nc.checkpoint.npz"]
    stages.clear()
    resumed = run_to_file(out, run)
    assert stages == [] and not checkpoint_for(out).exists()
    assert np.array_equal(load(out)["phi_mean"].values, full["phi_mean"].values)
    assert np.array_equal(resumed["phi_std"].values, full["phi_std"].values)


def test_zarr_output_without_zarr_is_refused_before_the_run(tmp_path, monkeypatch, steps):
    monkeypatch.setitem(sys.modules, "zarr", None)
    result = run_cli(*MODEL1, "--out", tmp_path / "new" / "r.zarr")
    assert result.exit_code == 2 and "'zarr'" in result.output
    assert steps == [] and files(tmp_path) == []


def test_save_is_atomic_and_verified(tmp_path, monkeypatch):
    model = Vicsek()
    ds = simulate(model, model.random_state(50, 1.0, 0), 3.0, frame_every=1.0)
    path = save(ds, tmp_path / "r.nc")
    before = path.read_bytes()
    with monkeypatch.context() as m:
        m.setattr(xr.Dataset, "to_netcdf", no_space)
        with pytest.raises(OSError, match="No space"):
            save(ds, path)
    short = xr.Dataset.to_netcdf

    def truncated(self, target, **kwargs):  # a write that loses the last frame
        return short(self.isel(frame=slice(0, -1)), target, **kwargs)

    with monkeypatch.context() as m:
        m.setattr(xr.Dataset, "to_netcdf", truncated)
        with pytest.raises(ValueError, match="does not read back"):
            save(ds, path)
    assert path.read_bytes() == before and [p.name for p in tmp_path.iterdir()] == ["r.nc"]


@pytest.mark.filterwarnings("ignore:.*Zarr")
@pytest.mark.parametrize("name", ["r.nc", "r.zarr"])
def test_existing_output_is_only_replaced_with_force(tmp_path, name):
    out = tmp_path / name
    if out.suffix == ".zarr":
        out.mkdir()
        (out / "notes.txt").write_text("a user's data\n")
    else:
        out.write_text("a user's data\n")
    before = files(tmp_path)
    refused = run_cli(*MODEL1, "--out", out)
    assert refused.exit_code == 2 and "--force" in refused.output
    assert files(tmp_path) == before
    assert (out / "notes.txt" if out.is_dir() else out).read_text() == "a user's data\n"
    forced = run_cli(*MODEL1, "--out", out, "--force")
    assert forced.exit_code == 0, forced.output
    assert load(out).attrs["steps"] == 10 and not (out / "notes.txt").exists()


def test_complete_output_is_reported_not_recomputed(tmp_path, steps):
    out = tmp_path / "r.nc"
    first = run_cli(*MODEL1, "--out", out, "--json")
    written = out.read_bytes()
    steps.clear()
    again = run_cli(*MODEL1, "--out", out, "--json")
    assert again.exit_code == 0 and "already holds the complete result" in again.output
    assert steps == [] and out.read_bytes() == written
    assert again.stdout.splitlines()[-1] == first.stdout.splitlines()[-1]
    # a run killed after its rename but before removing the old copy left ``.r.nc.<pid>.old``:
    # the rerun that finds the complete result removes it (a dead pid: a finished child's)
    child = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"],
                           capture_output=True, text=True, check=True)
    stale = tmp_path / f".r.nc.{int(child.stdout)}.old"
    stale.mkdir()
    assert run_cli(*MODEL1, "--out", out).exit_code == 0 and not stale.exists()
    other = run_cli(*MODEL1, "--seed", "1", "--out", out)  # another run: not a re-run
    assert other.exit_code == 2 and "exists" in other.output and out.read_bytes() == written
    assert run_cli(*MODEL1, "--out", out, "--force").exit_code == 0 and steps


def test_second_run_on_the_same_output_is_refused(tmp_path, steps):
    out = tmp_path / "r.nc"
    holder = subprocess.Popen(  # loads dynsys/outputs.py alone (stdlib only) for a fast start
        [sys.executable, "-c", "import importlib.util as u, sys; "
         "s = u.spec_from_file_location('outputs', sys.argv[1]); m = u.module_from_spec(s); "
         "s.loader.exec_module(m); lock = m.OutputLock(sys.argv[2]); lock.acquire(); "
         "print('locked', flush=True); sys.stdin.read(); lock.release()",
         outputs.__file__, str(out)],
        stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        result = run_cli(*MODEL1, "--out", out)
    finally:
        holder.communicate("", timeout=30)
    assert result.exit_code == 2 and f"another run (pid {holder.pid})" in result.output
    assert steps == [] and files(tmp_path) == []


def test_runs_of_no_whole_number_of_steps_are_refused():
    model = ModelI()
    state = model.random_state(16, 0.05, 0)
    with pytest.raises(ValueError, match="shorter than one time step"):
        simulate(model, state, 0.004)
    with pytest.raises(ValueError, match="whole number of time steps"):
        simulate(model, state, 0.105)
    with pytest.raises(ValueError, match="MAX_STEPS"):
        simulate(model, state, 1e9)
    assert simulate(model, state, 0.0).attrs["steps"] == 0 and state.step == 0
    assert simulate(model, state, 0.1).attrs["steps"] == 10 and state.step == 10
    density = state.density
    with pytest.raises(ValueError, match="'relax_time'"):
        density_ramp(model, state, [0.06], relax_time=0.001)
    assert state.density == density


@pytest.mark.parametrize(("args", "message"), [
    (MODEL1 + ["--t", "0"], "'--t'"),
    (MODEL1 + ["--t", "1e10"], "MAX_STEPS"),
    (["model1", "--n", "100000", "--rho", "0.05", "--t", "1000", "--frames", "100000"], "GiB"),
    (MODEL1 + ["--param", "noise=ito", "--param", "noise=paper"], "noise is given twice"),
    (MODEL1 + ["--param", "Q=inf"], "Q: inf"),
    (MODEL1 + ["--param", "core=wca"], "'core'"),
    (MODEL1 + ["--species", "2"], "vicsek model only"),
    (["vicsek", "--n", "4", "--rho", "0.05", "--t", "2", "--species", "5"], "'species'"),
])
def test_cli_limits_are_checked_before_any_file_is_made(tmp_path, args, message, steps):
    result = run_cli(*args, "--out", tmp_path / "new" / "r.nc")
    assert result.exit_code == 2 and message in result.output, result.output
    assert len([ln for ln in result.output.splitlines() if ln.startswith("Error:")]) == 1
    assert steps == [] and files(tmp_path) == []


def test_cli_keeps_words_for_choice_parameters(tmp_path):
    result = run_cli(*MODEL1, "--param", "noise=ito", "--param", "Q=40", "--out",
                     tmp_path / "r.nc")
    assert result.exit_code == 0, result.output
    attrs = load(tmp_path / "r.nc").attrs
    assert attrs["param_noise"] == "ito" and attrs["param_Q"] == 40.0


def test_wide_integer_attributes_survive_netcdf(tmp_path):
    seed = 2**63 - 1
    assert run_cli(*VICSEK[:-2], "--seed", seed, "--out", tmp_path / "r.nc").exit_code == 0
    assert load(tmp_path / "r.nc").attrs["seed"] == seed


def test_cell_grid_of_a_sparse_box_is_bounded():
    """Uncoarsened, these grids would need more than 2**63 cells (refused by numpy at once)."""
    cells = CellList(16, 1e12, 1e12, 1.0)
    assert cells.ncx * cells.ncy <= neighbours.MAX_CELLS
    model = Vicsek()
    state = model.random_state(16, 1e-20, 0)
    simulate(model, state, 2.0)
    assert state.step == 2
