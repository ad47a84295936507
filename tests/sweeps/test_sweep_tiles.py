"""The Zarr tile store of sweeps: exact values, header, atomic tiles, resume after a kill."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from dynsys.core.outputs import OutputError
from dynsys.sweeps.parameter_sweep import SweepError, read_header, read_tiles, sweep
from dynsys.sweeps.tiles import FORMAT, TileStore, default_tile, tile_blocks

pytest.importorskip("zarr")

GRID = {"a": [0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6], "b": [1, 2, 3]}


def rich(point, seed):
    """Every kind of value the store must give back exactly (see dynsys.sweeps.tiles)."""
    a, b = point["a"], point["b"]
    if a == 0.2 and b == 2:
        raise ValueError("no convergence")
    out = {"x": a * b, "n": b * 7, "name": "big" if a > 0.3 else "small", "flag": a > 0.3,
           "u": float(np.random.default_rng(seed).uniform()),
           "huge": 2**70 + b if a == 0.6 else b, "exact": 2**53 + 1 + b,
           "nan": math.nan if b == 1 else math.inf}
    if a == 0.4:
        out["mixed"] = "text"
    elif a == 0.5:
        out["mixed"] = [1, None]
    return out


def simple(point, **fixed):
    return {"f": point["a"] + point["b"]}


def tile_folders(path: Path) -> list[str]:
    """Names of the folders under ``tiles/``, partial (hidden) ones included."""
    return sorted(p.name for p in (path / "tiles").iterdir() if p.is_dir())


def test_tiles_cover_the_grid_once():
    blocks = tile_blocks((7, 3), (4, 2))
    assert [k for k, _ in blocks] == [(0, 0), (0, 1), (1, 0), (1, 1)]
    cover = np.zeros((7, 3), int)
    for _, block in blocks:
        cover[block] += 1
    assert (cover == 1).all()
    assert default_tile((100,)) == (64,) and default_tile((64, 64)) == (8, 8)
    assert default_tile((3, 100)) == (3, 8) and default_tile((10, 10, 10)) == (4, 4, 4)


def test_tile_store_gives_back_exactly_what_the_function_returned(tmp_path):
    """Resumed from tiles, or read with read_tiles, the dataset equals a sweep without a store:
    int64 beyond 2**53, text beyond int64, NaN and inf, booleans, mixed kinds, errors."""
    path = tmp_path / "s.zarr"
    ref = sweep(rich, GRID, seed=3)
    first = sweep(rich, GRID, seed=3, store=path, tile=(3, 2))
    resumed = sweep(rich, GRID, seed=3, store=path, tile=(3, 2))
    for ds in (first, resumed, read_tiles(path)):
        xr.testing.assert_identical(ds.drop_attrs(), ref.drop_attrs())
        # beyond 2**53 next to a missing point (the error): exact decimal text, not a float
        assert ds["exact"].sel(a=0.0, b=1).item() == str(2**53 + 2)
        assert ds["n"].dtype == float and float(ds["n"].sel(a=0.0, b=3)) == 21.0
    assert ref["huge"].sel(a=0.6, b=3).item() == str(2**70 + 3)
    assert ref["error"].sel(a=0.2, b=2).item() == "ValueError: no convergence"
    assert ref["mixed"].sel(a=0.5, b=1).item() == "[1, None]"
    assert np.isposinf(ref["nan"].sel(b=3)).all() and np.isnan(ref["nan"].sel(b=1)).all()
    tiles = tile_folders(path)
    assert tiles == [f"{i}.{j}" for i in range(3) for j in range(2)]  # ceil(7/3) x ceil(3/2)


def test_header_records_the_sweep(tmp_path):
    path = tmp_path / "s.zarr"
    ds = sweep(simple, GRID, store=path, fixed={}, seed=11, tile=4)
    header = read_header(path)
    assert header["format"] == FORMAT
    assert header["axes"] == ["a", "b"] and header["grid"] == GRID
    assert header["seed"] == 11 and header["tile"] == [4, 3]  # clipped to the axis length
    assert header["function"] == f"{__name__}:simple"
    assert header["version"] == __import__("dynsys").__version__
    assert ds.attrs["sweep_checksum"] == header["checksum"]
    stored = json.loads((path / "zarr.json").read_text())["attributes"]["dynsys_sweep"]
    assert stored == header  # the header is the root group's attribute, readable by any Zarr


def other_function(point):
    return {"f": point["a"] + point["b"]}


@pytest.mark.parametrize(
    ("change", "what"),
    [({"grid": {"a": [0.0, 1.0], "b": [1, 2, 3]}}, "grid"), ({"seed": 12}, "seed"),
     ({"fixed": {"scale": 2.0}}, "fixed"), ({"func": other_function}, "function"),
     ({"tile": 2}, "tile"), ({"version": "9.9"}, "version")],
)
def test_a_store_of_another_sweep_is_refused(tmp_path, monkeypatch, change, what):
    path = tmp_path / "s.zarr"
    sweep(simple, GRID, store=path, seed=11, tile=4)
    before = tile_folders(path)
    kwargs = {"func": simple, "grid": GRID, "seed": 11, "tile": 4, "fixed": None}
    if "version" in change:
        from dynsys.core import version

        monkeypatch.setattr(version, "__version__", change["version"])
    else:
        kwargs.update(change)
    func = kwargs.pop("func")
    with pytest.raises(SweepError, match=f"different {what}"):
        sweep(func, kwargs.pop("grid"), store=path, **kwargs)
    assert tile_folders(path) == before


def test_a_failed_tile_write_leaves_no_tile(tmp_path, monkeypatch):
    """A write cut short (here: an error after the first array) leaves the tile absent, and the
    next run computes exactly that tile."""
    import zarr

    path = tmp_path / "s.zarr"
    real = zarr.Group.create_array
    state = {"arrays": 0}

    def flaky(self, *args, **kw):
        state["arrays"] += 1
        if state["arrays"] == 6:  # two arrays per tile (values/f, present/f): the third
            raise OSError(28, "No space left on device")  # tile fails after its first array
        return real(self, *args, **kw)

    monkeypatch.setattr(zarr.Group, "create_array", flaky)
    with pytest.raises(OSError, match="No space left"):
        sweep(simple, GRID, store=path, tile=(2, 3))
    monkeypatch.setattr(zarr.Group, "create_array", real)
    names = tile_folders(path)
    assert names == ["0.0", "1.0"]  # the two finished tiles, no partial folder of the third
    done = len(names)
    calls = []

    def count(point):
        calls.append(point)
        return simple(point)

    count.__qualname__ = "simple"  # the same function identity as the sweep in the store
    count.__module__ = simple.__module__
    ds = sweep(count, GRID, store=path, tile=(2, 3))
    assert len(calls) == 21 - 6 * done  # tiles of 2 x 3 = 6 points; the last has 1 x 3
    xr.testing.assert_identical(ds.drop_attrs(), sweep(simple, GRID).drop_attrs())


def test_a_damaged_tile_is_refused(tmp_path):
    import zarr

    path = tmp_path / "s.zarr"
    sweep(simple, GRID, store=path, tile=(4, 3))
    arr = zarr.open_array(str(path / "tiles" / "1.0" / "values" / "f"), mode="r+")
    arr[0, 0] = 99.0
    with pytest.raises(SweepError, match=r"tiles/1\.0: the tile fails its checksum"):
        sweep(simple, GRID, store=path, tile=(4, 3))


def test_partial_tiles_of_a_killed_run_are_removed(tmp_path):
    path = tmp_path / "s.zarr"
    sweep(simple, GRID, store=path, tile=(4, 3))
    partial = path / "tiles" / ".partial-1.0-dead"
    (partial / "values").mkdir(parents=True)
    sweep(simple, GRID, store=path, tile=(4, 3))
    assert not partial.exists()


def test_a_store_being_written_is_refused(tmp_path):
    path = tmp_path / "s.zarr"
    holder = subprocess.Popen(["sleep", "30"])
    try:
        (tmp_path / "s.zarr.lock").write_text(str(holder.pid))
        with pytest.raises(OutputError, match="another run"):
            sweep(simple, GRID, store=path)
    finally:
        holder.kill()
        holder.wait()
    assert not path.exists()


def test_other_folders_are_not_stores(tmp_path):
    (tmp_path / "data.zarr").mkdir()
    with pytest.raises(SweepError, match="not a dynsys tile store"):
        sweep(simple, GRID, store=tmp_path / "data.zarr")
    with pytest.raises(SweepError, match="tile= needs a tile store"):
        sweep(simple, GRID, store=tmp_path / "s.jsonl", tile=2)
    for bad in (0, (2,), (2, 2.5), True):
        with pytest.raises(SweepError, match="tile"):
            sweep(simple, GRID, store=tmp_path / "t.zarr", tile=bad)


def test_without_zarr_the_error_names_the_package(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "zarr", None)  # import zarr raises ImportError
    with pytest.raises(SweepError, match=r"needs the optional 'zarr' package: pip install"):
        sweep(simple, GRID, store=tmp_path / "s.zarr")
    assert not (tmp_path / "s.zarr").exists()


def test_progress_bar_counts_tiles_on_stderr(tmp_path, capsys):
    sweep(simple, GRID, store=tmp_path / "s.zarr", tile=(4, 3), progress=True)
    err = capsys.readouterr().err
    assert "2/2" in err and "tile" in err
    sweep(simple, GRID, store=tmp_path / "s.zarr", tile=(4, 3), progress=False)
    sweep(simple, GRID, progress=None)  # stderr is captured, not a terminal: no bar
    assert capsys.readouterr().err == ""
    sweep(simple, GRID, progress=True)
    err = capsys.readouterr().err
    assert "21/21" in err and "point" in err


KILLED_MODULE = """
import os, time

def slow(point, folder):
    open(os.path.join(folder, "calls", f"{point['a']}-{point['b']}-{os.getpid()}"), "w").close()
    time.sleep(0.05)
    return {"f": point["a"] * 10 + point["b"]}
"""

KILLED_SCRIPT = """
import sys
sys.path.insert(0, sys.argv[1])
from killmod import slow
from dynsys.sweeps.parameter_sweep import sweep

sweep(slow, {"a": list(range(8)), "b": list(range(8))}, fixed={"folder": sys.argv[1]},
      store=sys.argv[2], tile=(2, 4))
"""


def test_a_killed_run_resumes_without_recomputing_a_finished_tile(tmp_path):
    """SIGKILL the sweep's process after some tiles are on disk: every tile it finished is kept,
    the resumed run computes only the others, and the result equals an uninterrupted run."""
    (tmp_path / "killmod.py").write_text(KILLED_MODULE)
    (tmp_path / "run.py").write_text(KILLED_SCRIPT)
    (tmp_path / "calls").mkdir()
    path = tmp_path / "s.zarr"
    proc = subprocess.Popen([sys.executable, str(tmp_path / "run.py"), str(tmp_path), str(path)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 60
        while not (path / "tiles").is_dir() or len(
                [n for n in tile_folders(path) if not n.startswith(".")]) < 3:
            assert proc.poll() is None, proc.stderr.read()
            assert time.monotonic() < deadline
            time.sleep(0.02)
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait()
    sys.path.insert(0, str(tmp_path))
    try:
        from killmod import slow
    finally:
        sys.path.remove(str(tmp_path))
    header = read_header(path)
    assert header["function"] == "killmod:slow"
    store = TileStore(path, header)
    kept = store.finished()
    assert 3 <= len(kept) < 8
    kept_points = {(a, b) for key in kept for a, b in
                   ((i // 8, i % 8) for i in _indices(store, key))}
    for p in (tmp_path / "calls").iterdir():
        p.unlink()
    ds = sweep(slow, {"a": list(range(8)), "b": list(range(8))}, fixed={"folder": str(tmp_path)},
               store=path, tile=(2, 4))
    recomputed = {tuple(int(v) for v in p.name.split("-")[:2])
                  for p in (tmp_path / "calls").iterdir()}
    assert not recomputed & kept_points  # no finished tile recomputed
    assert len(recomputed) == 64 - 8 * len(kept)  # and every other point computed once
    a, b = np.meshgrid(np.arange(8), np.arange(8), indexing="ij")
    np.testing.assert_array_equal(ds["f"].values, a * 10 + b)
    assert bool(ds["completed"].all())


def _indices(store: TileStore, key) -> list[int]:
    from dynsys.sweeps.tiles import block_indices

    return block_indices(store.shape, dict(store.blocks())[key])


def test_killed_run_result_is_readable_while_partial(tmp_path):
    path = tmp_path / "s.zarr"
    with pytest.raises(KeyboardInterrupt):
        sweep(_Stop(8), GRID, store=path, tile=(2, 3))  # stops inside the second tile
    ds = read_tiles(path)
    assert int(ds["completed"].sum()) == 6  # the first tile, complete
    assert bool(ds["completed"].isel(a=slice(0, 2)).all())
    np.testing.assert_array_equal(ds["f"].isel(a=slice(0, 2)).values,
                                  np.add.outer([0.0, 0.1], [1, 2, 3]))


class _Stop:
    """Ctrl-C at the n-th call."""

    def __init__(self, n: int) -> None:
        self.n, self.calls = n, 0

    def __call__(self, point):
        self.calls += 1
        if self.calls == self.n:
            raise KeyboardInterrupt
        return simple(point)


def test_paths_are_checked(tmp_path):
    (tmp_path / "file.zarr").write_text("x")
    with pytest.raises(SweepError, match="exists and is not a folder"):
        sweep(simple, GRID, store=tmp_path / "file.zarr")
    assert Path(tmp_path / "file.zarr").read_text() == "x"


def test_read_tiles_and_sweep_error_keep_their_old_import_paths():
    """``read_tiles`` builds a sweep's dataset and lives in sweeps (tiles, the storage below
    sweeps, imports nothing of them); the old path still gives the same objects."""
    import dynsys
    from dynsys.sweeps import parameter_sweep as sweeps
    from dynsys.sweeps import tiles

    with pytest.warns(DeprecationWarning, match="has moved"):
        old = tiles.read_tiles
    assert old is sweeps.read_tiles is dynsys.read_tiles
    assert tiles.SweepError is sweeps.SweepError is dynsys.SweepError
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        _ = tiles.nope
