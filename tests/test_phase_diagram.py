"""The particle's phase diagram: a (γ, b₃) sweep of classifications, and its CLI."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from dynsys.cli import main
from dynsys.core.model import ModelError
from dynsys.core.outputs import OutputLock
from dynsys.models.particle import classify_particle, phase_diagram


def test_classify_particle_validates_and_names():
    """(γ, b₃) = (3, 0.5) is the paper's circular state (Fig. 'rotating' (c))."""
    result = classify_particle(gamma=3.0, b3=0.5, n_ics=4)
    assert result.state == "circular"
    with pytest.raises(ModelError, match="unknown parameter"):
        classify_particle(gamma=1.0, nope=2.0)


def test_phase_diagram_resumes_from_store(tmp_path):
    store = tmp_path / "pd.jsonl"
    ds = phase_diagram([1.0, 3.0], [0.5], n_ics=4, store=store)
    assert ds["state"].sel(gamma=1.0, b3=0.5).item() == "revolution_I"
    assert ds["state"].sel(gamma=3.0, b3=0.5).item() == "circular"
    lines = store.read_text()
    again = phase_diagram([1.0, 3.0], [0.5], n_ics=4, store=store)
    assert store.read_text() == lines  # nothing recomputed
    np.testing.assert_array_equal(again["state"].values, ds["state"].values)


def test_cli_writes_netcdf_and_json(tmp_path):
    out = tmp_path / "pd.nc"
    runner = CliRunner()
    res = runner.invoke(main, ["phase-diagram", "--gamma", "3", "--b3", "0.4:0.5:2", "--ics",
                               "3", "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    payload = json.loads(res.stdout.strip().splitlines()[-1])
    assert payload["b3"] == [0.4, 0.5] and payload["state"] == [["circular", "circular"]]
    ds = xr.open_dataset(out, engine="scipy")
    assert ds["state"].shape == (1, 2)
    assert (tmp_path / "pd.jsonl").exists()


def test_cli_bad_input_exits_2(tmp_path):
    runner = CliRunner()
    out = str(tmp_path / "x.nc")
    for args in (["--gamma", "1:x:3", "--b3", "0.5"], ["--gamma", "1", "--b3", "0.5",
                                                        "--param", "kappa=-1"],
                 ["--gamma", "1", "--b3", "1,1"]):
        res = runner.invoke(main, ["phase-diagram", *args, "--out", out])
        assert res.exit_code == 2, res.output
        assert "Traceback" not in res.output


def test_api_refuses_bad_arguments_before_any_work(tmp_path):
    store = tmp_path / "s.jsonl"
    for kwargs, message in [({"params": {"gamma": 1.0}}, "gamma is swept"),
                            ({"n_ics": 0}, "initial conditions must be >= 1"),
                            ({"transient": 1e8}, r"transient must be in \(0, 1e\+07\]"),
                            ({"transient": float("nan")}, "transient must be"),
                            ({"params": {"kappa": -1.0}}, "outside its range")]:
        with pytest.raises(ValueError, match=message):
            phase_diagram([1.0], [0.5], store=store, **kwargs)
    with pytest.raises(ModelError, match="'gamma' must be finite"):
        phase_diagram([1.0, float("nan")], [0.5], store=store)
    assert not store.exists()


TINY = ["--gamma", "1:1.5:2", "--b3", "0.5:0.6:2", "--ics", "1", "--transient", "50"]
ONE = ["phase-diagram", "--gamma", "1", "--b3", "0.5", "--ics", "1", "--transient", "50"]


def _dynsys(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    """``python -m dynsys.cli ARGS`` in a fresh process (in ``cwd``, not this checkout)."""
    return subprocess.run([sys.executable, "-m", "dynsys.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=600)


def test_cli_with_two_workers_matches_one_worker(tmp_path):
    """The README's ``--workers 2`` example, tiny: it crashed in fork() (GNU OpenMP)."""
    states = []
    for workers in ("2", "1"):
        out = tmp_path / f"w{workers}.nc"
        res = _dynsys(tmp_path, "phase-diagram", *TINY, "--workers", workers, "--out", str(out))
        assert res.returncode == 0, res.stderr
        assert "Traceback" not in res.stderr
        with xr.open_dataset(out, engine="scipy") as ds:
            assert bool(ds["completed"].all())
            states.append(ds["state"].values.tolist())
    assert states[0] == states[1]


def test_cli_refuses_an_output_another_run_is_writing(tmp_path):
    out = tmp_path / "d.nc"
    with OutputLock(out):
        res = _dynsys(tmp_path, *ONE, "--out", str(out))
    assert res.returncode == 2, res.stderr
    errors = [ln for ln in res.stderr.splitlines() if ln.startswith("Error:")]
    assert len(errors) == 1 and "d.nc.lock" in errors[0] and "another run" in errors[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # no store, no result


def test_cli_never_overwrites_without_force_but_resumes(tmp_path):
    out, store = tmp_path / "d.nc", tmp_path / "d.jsonl"
    runner = CliRunner()
    assert runner.invoke(main, [*ONE, "--out", str(out)]).exit_code == 0
    checkpoint = store.read_text()
    res = runner.invoke(main, [*ONE, "--out", str(out)])  # the same command: a resume
    assert res.exit_code == 0, res.output
    assert store.read_text() == checkpoint  # nothing recomputed
    out.write_text("a user's file\n")  # not this sweep's result
    res = runner.invoke(main, [*ONE, "--out", str(out)])
    assert res.exit_code == 2 and "exists; pass --force" in res.output
    assert out.read_text() == "a user's file\n"
    assert runner.invoke(main, [*ONE, "--out", str(out), "--force"]).exit_code == 0
    with xr.open_dataset(out, engine="scipy") as ds:
        assert ds["state"].item() == "revolution_I"
        assert ds.attrs["sweep_checksum"] == json.loads(checkpoint.splitlines()[0])["checksum"]


def test_cli_writes_the_result_atomically(tmp_path, monkeypatch):
    out = tmp_path / "d.nc"
    runner = CliRunner()
    assert runner.invoke(main, [*ONE, "--out", str(out)]).exit_code == 0
    before = out.read_bytes()

    def disk_full(self, path, **kw):
        Path(path).write_text("half a file")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", disk_full)
    res = runner.invoke(main, [*ONE, "--out", str(out)])
    assert res.exit_code == 2 and "No space left on device" in res.output
    assert out.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.jsonl", "d.nc"]  # no temporary


def test_cli_checks_the_output_before_any_work(tmp_path):
    store = tmp_path / "s.jsonl"
    res = CliRunner().invoke(main, [*ONE, "--out", "/proc/dynsys-test/d.nc", "--store",
                                    str(store)])
    assert res.exit_code == 2 and "cannot create folder" in res.output
    assert not store.exists()


@pytest.mark.parametrize("store", ["sub/../d.nc", "link.jsonl"])
def test_cli_refuses_a_store_that_is_the_output(tmp_path, store):
    (tmp_path / "sub").mkdir()
    (tmp_path / "link.jsonl").symlink_to(tmp_path / "d.nc")
    res = CliRunner().invoke(main, [*ONE, "--out", str(tmp_path / "d.nc"), "--store",
                                    str(tmp_path / store)])
    assert res.exit_code == 2 and "same file as --out" in res.output
    assert not (tmp_path / "d.nc").exists()
