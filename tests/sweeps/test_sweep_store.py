"""The sweep's checkpoint store (format ``dynsys-sweep-2``): torn lines, damage, checksums, lock."""

from __future__ import annotations

import hashlib
import json
import subprocess

import pytest
import xarray as xr

from dynsys.core.outputs import OutputError
from dynsys.sweeps.parameter_sweep import SweepError, read_header, resumes, sweep

GRID = {"a": [0.0, 1.0, 2.0], "b": [10.0, 20.0]}


def f(point):
    return {"f": point["a"] + point["b"]}


class Counter:
    def __init__(self):
        self.calls = 0

    def __call__(self, point):
        self.calls += 1
        return f(point)


def checksum(obj) -> str:
    """The documented record checksum: SHA-256 of the canonical JSON, first 16 hex digits."""
    canonical = json.dumps(obj, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()[:16]


def body(rec) -> dict:
    return {k: rec[k] for k in ("index", "point", "result")}


@pytest.fixture
def store(tmp_path):
    path = tmp_path / "s.jsonl"
    sweep(f, GRID, store=path)
    return path


def lines(path) -> list[str]:
    return path.read_text().splitlines()


def rewrite(path, lineno: int, text: str) -> None:
    """Replace line ``lineno`` (1-based) of the store."""
    old = lines(path)
    old[lineno - 1] = text
    path.write_text("\n".join(old) + "\n")


def test_every_line_carries_a_checksum_of_its_canonical_json(store):
    header, *records = (json.loads(ln) for ln in lines(store))
    assert header["format"] == "dynsys-sweep-2"
    assert header["checksum"] == checksum({k: v for k, v in header.items() if k != "checksum"})
    assert len(records) == 6
    for rec in records:
        assert rec["checksum"] == checksum(body(rec))


def test_torn_last_line_is_cut_off_before_appending(store):
    """A kill mid-write leaves a fragment; the resume must not append onto it."""
    text = store.read_text()
    store.write_text(text[:-20])  # the last record loses its end and its newline
    counter = Counter()
    sweep(counter, GRID, store=store)
    assert counter.calls == 1  # the torn point is recomputed
    assert store.read_text() == text  # the fragment is gone, every line whole again
    again = Counter()
    assert bool(sweep(again, GRID, store=store)["completed"].all())
    assert again.calls == 0  # no record after the tear was lost


def test_torn_header_starts_afresh(tmp_path):
    path = tmp_path / "s.jsonl"
    sweep(f, GRID, store=path)
    header = lines(path)[0]
    path.write_text(header[:30])
    counter = Counter()
    sweep(counter, GRID, store=path)
    assert counter.calls == 6 and lines(path)[0] == header


@pytest.mark.parametrize(("lineno", "edit", "message"), [
    (3, lambda rec: "{garbage", "line 3: not a JSON record"),
    (3, lambda rec: json.dumps({**rec, "result": {"f": 99.0}}), "line 3: the record fails its"),
    (4, lambda rec: json.dumps({**rec, "index": 17,
                                "checksum": checksum({**body(rec), "index": 17})}),
     r"line 4: index 17 is not on the grid \(0..5\)"),
    (2, lambda rec: json.dumps({**rec, "point": {"a": 5.0, "b": 10.0},
                                "checksum": checksum({**body(rec), "point": {"a": 5.0,
                                                                              "b": 10.0}})}),
     "line 2: point .* is not grid point 0"),
    (2, lambda rec: json.dumps({"index": 0}), "line 2: not a sweep record"),
])
def test_a_damaged_record_is_refused_with_its_line_number(store, lineno, edit, message):
    rec = json.loads(lines(store)[lineno - 1])
    rewrite(store, lineno, edit(rec))
    before = store.read_text()
    counter = Counter()
    with pytest.raises(SweepError, match=message):
        sweep(counter, GRID, store=store)
    assert counter.calls == 0 and store.read_text() == before  # nothing used, nothing written


def test_a_point_recorded_twice_is_refused(store):
    text = lines(store)
    store.write_text("\n".join(text + [text[2]]) + "\n")
    with pytest.raises(SweepError, match="line 8: grid point 1 is recorded twice"):
        sweep(f, GRID, store=store)


def test_an_edited_header_is_refused(store):
    header = json.loads(lines(store)[0])
    rewrite(store, 1, json.dumps({**header, "seed": 3}))
    with pytest.raises(SweepError, match="header fails its checksum"):
        sweep(f, GRID, store=store)


def test_an_old_format_store_is_refused_with_a_message_saying_so(tmp_path):
    path = tmp_path / "old.jsonl"
    path.write_text(json.dumps({"format": "dynsys-sweep-1", "grid": {"a": [0.0]}, "fixed": {},
                                "seed": None}) + "\n")
    before = path.read_text()
    with pytest.raises(SweepError, match="format 'dynsys-sweep-1'; this version reads "
                                         "'dynsys-sweep-2' only"):
        sweep(f, {"a": [0.0], "b": [1.0]}, store=path)
    assert path.read_text() == before


def test_a_file_that_is_not_a_store_is_left_alone(tmp_path):
    path = tmp_path / "notes.txt"
    path.write_text("my notes\nmore notes")
    with pytest.raises(SweepError, match="not a dynsys sweep store"):
        sweep(f, GRID, store=path)
    assert path.read_text() == "my notes\nmore notes"


def test_a_directory_is_not_a_store(tmp_path):
    with pytest.raises(SweepError, match="is a directory"):
        sweep(f, GRID, store=tmp_path)


def test_swapped_axes_are_another_grid(store):
    with pytest.raises(SweepError, match="different axes"):
        sweep(f, {"b": GRID["b"], "a": GRID["a"]}, store=store)


def test_a_store_being_written_by_another_process_is_refused(store):
    holder = subprocess.Popen(["sleep", "30"])
    try:
        (store.parent / "s.jsonl.lock").write_text(str(holder.pid))
        with pytest.raises(OutputError, match=r"s\.jsonl\.lock.*another run"):
            sweep(f, GRID, store=store)
    finally:
        holder.kill()
        holder.wait()


def test_the_dataset_records_the_store_header_checksum(store, tmp_path):
    ds = sweep(f, GRID, store=store)
    assert ds.attrs["sweep_checksum"] == read_header(store)["checksum"]
    out = tmp_path / "d.nc"
    ds.to_netcdf(out, engine="scipy")
    assert resumes(out, store)
    other = tmp_path / "other.jsonl"
    sweep(f, {"a": [0.0], "b": [1.0]}, store=other)
    assert not resumes(out, other)
    (tmp_path / "user.nc").write_text("not a dataset")
    assert not resumes(tmp_path / "user.nc", store)
    assert xr.open_dataset(out, engine="scipy").attrs["seed"] == "null"
