"""Sweeps on a real dask.distributed LocalCluster (loopback, 2 worker processes, 1 thread each):
the same result as a local run on every backend and worker count, also when a worker dies."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from dynsys.sweeps.parameter_sweep import sweep

distributed = pytest.importorskip("distributed")

GRID = {"a": [0.0, 0.2, 0.4, 0.6, 0.8, 1.0], "b": [1, 2, 3, 4]}


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       host="127.0.0.1", dashboard_address=None,
                                       silence_logs=40)
    with distributed.Client(cluster) as c:
        yield c
    cluster.close()


def seeded(point, seed, scale=1.0):
    """Depends on the point, its seed and a fixed argument: any mix-up of seeds or points
    between tasks shows in the values."""
    rng = np.random.default_rng(seed)
    return {"u": float(rng.uniform()) * scale + point["a"] * point["b"],
            "n": int(rng.integers(0, 2**62)), "name": "hi" if point["a"] > 0.5 else "lo"}


def dies_once(point, seed, marker, scale=1.0):
    """``seeded``, but the worker process that first reaches (0.6, 3) dies there (os._exit, as
    an OOM kill or a lost node would end it), in the middle of its task."""
    if point["a"] == 0.6 and point["b"] == 3 and not os.path.exists(marker):
        Path(marker).write_text(str(os.getpid()))
        os._exit(1)
    return seeded(point, seed, scale)


def data(ds: xr.Dataset) -> xr.Dataset:
    """The dataset without its provenance attributes (store path, function name)."""
    return ds.drop_attrs()


def test_every_backend_and_worker_count_gives_the_same_result(client, tmp_path):
    kw = {"seed": 7, "fixed": {"scale": 2.0}}
    ref = sweep(seeded, GRID, **kw)
    assert len(np.unique(ref["n"].values)) == 24  # 24 distinct seeds
    runs = {
        "dask": sweep(seeded, GRID, client=client, **kw),
        "dask, jsonl": sweep(seeded, GRID, client=client, store=tmp_path / "s.jsonl", **kw),
        "dask, tiles": sweep(seeded, GRID, client=client, store=tmp_path / "s.zarr",
                             tile=(4, 3), **kw),
        "workers=2, tiles": sweep(seeded, GRID, workers=2, store=tmp_path / "w.zarr",
                                  tile=(2, 2), **kw),
        "serial, tiles": sweep(seeded, GRID, store=tmp_path / "t.zarr", tile=5, **kw),
    }
    for name, ds in runs.items():
        assert data(ds).identical(data(ref)), name
    assert ref["n"].dtype == np.int64  # integers stayed exact on every backend


def test_a_worker_killed_mid_sweep_changes_nothing(client, tmp_path):
    """A worker process dies inside a tile; dask reruns that tile on a live worker (the nanny
    restarts the dead one) and the sweep's result equals a local run exactly."""
    marker = tmp_path / "killed"
    pids = set(client.run(os.getpid).values())
    ds = sweep(dies_once, GRID, seed=7, fixed={"marker": str(marker), "scale": 2.0},
               client=client, store=tmp_path / "s.zarr", tile=(2, 2))
    assert marker.exists() and int(marker.read_text()) in pids  # a worker really died
    ref = sweep(seeded, GRID, seed=7, fixed={"scale": 2.0})
    xr.testing.assert_identical(data(ds), data(ref))
    assert bool(ds["completed"].all())
    client.wait_for_workers(2, timeout=60)  # the nanny brought the worker back


def test_point_tasks_survive_a_killed_worker_too(client, tmp_path):
    marker = tmp_path / "killed"
    ds = sweep(dies_once, GRID, seed=7, fixed={"marker": str(marker), "scale": 2.0},
               client=client)
    assert marker.exists()
    xr.testing.assert_identical(data(ds), data(sweep(seeded, GRID, seed=7,
                                                     fixed={"scale": 2.0})))
    client.wait_for_workers(2, timeout=60)


def test_a_local_pool_replaces_a_killed_worker(tmp_path):
    """Without dask: a worker of the spawn pool dies inside a tile; the sweep starts a new pool,
    reruns the tiles in flight and gives the serial result."""
    marker = tmp_path / "killed"
    ds = sweep(dies_once, GRID, seed=7, fixed={"marker": str(marker), "scale": 2.0},
               workers=2, store=tmp_path / "s.zarr", tile=(2, 2))
    assert marker.exists()
    xr.testing.assert_identical(data(ds), data(sweep(seeded, GRID, seed=7,
                                                     fixed={"scale": 2.0})))


def test_a_local_pool_gives_up_on_a_task_that_always_kills_its_worker(monkeypatch):
    from dynsys.sweeps import parameter_sweep as sweeps

    monkeypatch.setattr(sweeps, "POOL_RESTARTS", 1)  # default 3: 4 pools, 4 spawn start-ups
    with pytest.raises(sweeps.SweepError, match="died 2 times"):
        sweep(always_dies, {"a": [0.0, 1.0]}, workers=2)


def always_dies(point):
    os._exit(1)


def test_progress_bar_with_a_client(client, tmp_path, capsys):
    sweep(seeded, GRID, seed=1, client=client, store=tmp_path / "s.zarr", tile=(3, 4),
          progress=True)
    err = capsys.readouterr().err
    assert "2/2" in err and "tile" in err


def test_cli_scheduler_gives_the_local_diagram(client, tmp_path):
    """``dynsys phase-diagram --scheduler ADDRESS`` on the cluster, into a tile store, equals
    the same command run locally (1 × 2 particle points in one tile, so one worker loads the
    compiled model: (1, 0.5) is revolution I, the paper's Fig. 'rotating' (a))."""
    from click.testing import CliRunner

    from dynsys.cli import main

    args = ["phase-diagram", "--gamma", "1", "--b3", "0.5:0.6:2", "--ics", "1",
            "--transient", "50", "--quiet"]
    runner = CliRunner()
    address = client.scheduler.address
    res = runner.invoke(main, [*args, "--scheduler", address, "--out", str(tmp_path / "d.nc"),
                               "--store", str(tmp_path / "d.zarr"), "--tile", "2"])
    assert res.exit_code == 0, res.output
    res = runner.invoke(main, [*args, "--out", str(tmp_path / "l.nc")])
    assert res.exit_code == 0, res.output
    with (xr.open_dataset(tmp_path / "d.nc", engine="scipy") as dist,
          xr.open_dataset(tmp_path / "l.nc", engine="scipy") as local):
        xr.testing.assert_identical(data(dist), data(local))
        assert dist["state"].sel(gamma=1.0, b3=0.5).item() == "revolution_I"
