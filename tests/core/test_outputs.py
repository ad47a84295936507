"""Output safety: checked before work, never clobbered, locked while written, atomic."""

from __future__ import annotations

import os
import subprocess
import sys

import click
import pytest
from click.testing import CliRunner

from dynsys.cli.main import SEED, Count, Number, assignments, merge_params
from dynsys.core.outputs import (
    OutputError,
    OutputLock,
    check_output,
    dumps_json,
    locked,
    same_file,
    write_atomic,
)


def test_check_output_refuses_existing_file_without_force(tmp_path):
    target = tmp_path / "d.nc"
    target.write_text("keep")
    with pytest.raises(OutputError, match="exists; pass --force"):
        check_output(target)
    assert check_output(target, force=True) == target
    assert target.read_text() == "keep"  # checking never writes the target


@pytest.mark.parametrize(("path", "match"), [
    ("", "empty path"),
    ("   ", "empty path"),
    ("/proc/dynsys-no-such/d.nc", "cannot create folder"),
    ("x.txt", "must end in .nc or .zarr"),
])
def test_check_output_refuses_bad_paths(tmp_path, path, match):
    with pytest.raises(OutputError, match=match):
        check_output(path if not path.endswith("txt") else tmp_path / path,
                     suffixes=(".nc", ".zarr"))


def test_check_output_refuses_a_directory_for_a_file(tmp_path):
    with pytest.raises(OutputError, match="is a directory"):
        check_output(tmp_path, force=True)


def test_check_output_needs_the_zarr_writer(tmp_path, monkeypatch):
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec",
                        lambda name, *a: None if name == "zarr" else real(name, *a))
    with pytest.raises(OutputError, match="needs the optional 'zarr' package"):
        check_output(tmp_path / "run.zarr")


def test_write_atomic_keeps_the_old_file_when_the_writer_fails(tmp_path):
    target = tmp_path / "d.nc"
    target.write_text("old")

    def broken(tmp):
        tmp.write_text("half")
        raise OSError(28, "No space left on device")

    with pytest.raises(OSError, match="No space"):
        write_atomic(target, broken)
    assert target.read_text() == "old"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.nc"]  # no temporary left
    write_atomic(target, lambda tmp: tmp.write_text("new"))
    assert target.read_text() == "new"


def test_write_atomic_replaces_a_folder_whole(tmp_path):
    target = tmp_path / "run.zarr"
    target.mkdir()
    (target / "old").write_text("x")

    def write(tmp):
        tmp.mkdir()
        (tmp / "new").write_text("y")

    write_atomic(target, write)
    assert sorted(p.name for p in target.iterdir()) == ["new"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run.zarr"]


def test_lock_refuses_a_second_writer_and_takes_over_a_stale_lock(tmp_path):
    target = tmp_path / "d.nc"
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        (tmp_path / "d.nc.lock").write_text(str(child.pid))  # held by a live process
        with pytest.raises(OutputError, match=f"another run \\(pid {child.pid}\\)"):
            OutputLock(target).acquire()
    finally:
        child.kill()
        child.wait()
    # the holder died: its lock is stale and is taken over, then released
    with locked(target):
        assert (tmp_path / "d.nc.lock").read_text() == str(os.getpid())
    assert not (tmp_path / "d.nc.lock").exists()


def test_same_file_sees_through_dots_and_links(tmp_path):
    (tmp_path / "a").mkdir()
    f = tmp_path / "a" / "x.nc"
    f.write_text("")
    (tmp_path / "link.nc").symlink_to(f)
    assert same_file(tmp_path / "a" / ".." / "a" / "x.nc", f)
    assert same_file(tmp_path / "link.nc", f)
    assert not same_file(tmp_path / "a" / "y.nc", f)


@click.command()
@click.option("--x", type=Number(min=0, min_open=True), default=1.0)
@click.option("--n", type=Count(1, 1000), default=1)
@click.option("--seed", type=SEED, default=0)
@click.option("--param", "extra", multiple=True, callback=assignments)
@click.option("--gamma", type=Number(), default=None)
def _probe(x, n, seed, extra, gamma):
    click.echo(repr((x, n, seed, merge_params({"gamma": gamma}, extra))))


@pytest.mark.parametrize(("args", "out"), [
    ([], "(1.0, 1, 0, {})"),
    (["--x", "2.5", "--n", "1e3", "--seed", "7"], "(2.5, 1000, 7, {})"),
    (["--param", "a=1", "--gamma", "2"], "(1.0, 1, 0, {'a': 1.0, 'gamma': 2.0})"),
])
def test_shared_cli_types_accept_good_values(args, out):
    res = CliRunner().invoke(_probe, args)
    assert res.exit_code == 0, res.output
    assert res.output.strip() == out


@pytest.mark.parametrize(("args", "message"), [
    (["--x", "nan"], "nan is not a finite number"),
    (["--x", "inf"], "inf is not a finite number"),
    (["--x", "0"], "0 is not > 0"),
    (["--x", "1e300"], "larger in magnitude than the limit"),
    (["--n", "0"], "0 is not in the range 1..1000"),
    (["--n", "1e8"], "100000000 is not in the range 1..1000"),
    (["--n", "1.5"], "'1.5' is not an integer"),
    (["--seed", "-1"], "-1 is not in the range"),
    (["--param", "a=1", "--param", "a=2"], "a is given twice"),
    (["--param", "a=nan"], "a: nan is not a finite number"),
    (["--param", "a"], "expected NAME=VALUE"),
    (["--param", "gamma=1", "--gamma", "2"], "--gamma and --param gamma=... conflict"),
])
def test_shared_cli_types_refuse_bad_values(args, message):
    res = CliRunner().invoke(_probe, args)
    assert res.exit_code == 2
    assert message in res.output


def _dead_pid() -> int:
    """The pid of a process that has exited (and been reaped)."""
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_lock_refuses_a_second_run_in_the_same_process(tmp_path):
    target = tmp_path / "d.nc"
    with OutputLock(target) as first:
        second = OutputLock(target)
        with pytest.raises(OutputError, match=f"another run \\(pid {os.getpid()}\\) is writing"):
            second.acquire()
        second.release()  # the refused lock removes nothing
        assert first.path.read_text() == str(os.getpid())
    assert not first.path.exists()


def test_a_file_that_appears_under_the_lock_is_never_replaced(tmp_path):
    target = tmp_path / "d.nc"
    with OutputLock(target):
        target.write_text("a user's file")
        with pytest.raises(OutputError, match="appeared or changed while this run held its lock"
                           ) as info:
            write_atomic(target, lambda tmp: tmp.write_text("result"))
    kept = tmp_path / f"d.new-{os.getpid()}.nc"
    assert str(kept) in str(info.value)
    assert target.read_text() == "a user's file"
    assert kept.read_text() == "result"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["d.nc", kept.name])


def test_a_folder_that_appears_under_the_lock_is_never_replaced(tmp_path):
    target = tmp_path / "run.zarr"
    kept = tmp_path / f"run.new-{os.getpid()}.zarr"
    kept.mkdir()  # taken: the next free name is used

    def write(tmp):
        tmp.mkdir()
        (tmp / "result").write_text("new")

    with OutputLock(target):
        target.mkdir()
        (target / "mine").write_text("keep")
        with pytest.raises(OutputError, match=f"result is in '.*run.new-{os.getpid()}-2.zarr'"):
            write_atomic(target, write)
    assert sorted(p.name for p in target.iterdir()) == ["mine"]
    assert (tmp_path / f"run.new-{os.getpid()}-2.zarr" / "result").read_text() == "new"


def test_the_lock_lets_its_run_replace_what_it_found_and_what_it_wrote(tmp_path):
    target = tmp_path / "d.nc"
    target.write_text("old")  # there when the run started (a --force run, or a resume)
    with OutputLock(target):
        write_atomic(target, lambda tmp: tmp.write_text("first"))
        write_atomic(target, lambda tmp: tmp.write_text("second"))
        target.write_text("changed by someone else")
        with pytest.raises(OutputError, match="appeared or changed"):
            write_atomic(target, lambda tmp: tmp.write_text("third"))
    assert target.read_text() == "changed by someone else"


@pytest.mark.parametrize("how", ["lock", "write"])
def test_temporaries_of_dead_processes_are_removed_live_ones_kept(tmp_path, how):
    dead = _dead_pid()
    stale = [tmp_path / f".d.nc.{dead}.tmp.nc", tmp_path / f".d.nc.{dead}.old"]
    kept = [tmp_path / f".d.nc.{os.getppid()}.tmp.nc",  # a live process's write in progress
            tmp_path / f".e.nc.{dead}.tmp.nc",          # another output's
            tmp_path / f"d.nc.{dead}.tmp.nc"]           # not a name write_atomic makes
    if how == "lock":  # (write_atomic itself uses this process's name)
        kept.append(tmp_path / f".d.nc.{os.getpid()}.tmp.nc")
    stale[0].write_text("half")
    stale[1].mkdir()
    (stale[1] / "chunk").write_text("old")
    for p in kept:
        p.write_text("x")
    target = tmp_path / "d.nc"
    if how == "lock":
        with OutputLock(target):
            assert not any(p.exists() for p in stale)
    else:
        write_atomic(target, lambda tmp: tmp.write_text("new"))
        assert target.read_text() == "new"
    assert not any(p.exists() for p in stale)
    assert all(p.read_text() == "x" for p in kept)


def _refuse(constant: str) -> None:
    raise ValueError(f"not strict JSON: {constant}")


def test_dumps_json_writes_strict_json_with_null_for_non_finite_numbers():
    import json

    import numpy as np

    obj = {"a": float("nan"), "b": [np.inf, -np.inf, np.float32(1.5), np.int64(7)],
           "c": np.array([[1.0, np.nan], [np.inf, 2.0]]), "d": (np.float64(-np.inf),),
           "e": {"f": complex(1.0, np.nan), "g": np.bool_(True), "h": None, "i": "NaN"},
           3: np.nan}
    text = dumps_json(obj, sort_keys=True)
    assert json.loads(text, parse_constant=_refuse) == {
        "a": None, "b": [None, None, 1.5, 7], "c": [[1.0, None], [None, 2.0]], "d": [None],
        "e": {"f": [1.0, None], "g": True, "h": None, "i": "NaN"}, "3": None}
    assert "NaN" not in text.replace('"NaN"', "") and "Infinity" not in text
    with pytest.raises(TypeError):
        dumps_json({"x": object()})


def test_a_missing_folder_is_made_only_for_the_run_and_removed_if_left_empty(tmp_path):
    """The check before the work makes nothing (a run refused after it left an empty folder
    behind); the lock makes the folder and removes it again if nothing was written."""
    target = tmp_path / "a" / "b" / "d.nc"
    assert check_output(target) == target
    assert list(tmp_path.iterdir()) == []
    with OutputLock(target):
        assert target.parent.is_dir()
    assert list(tmp_path.iterdir()) == []
    with OutputLock(target):
        write_atomic(target, lambda tmp: tmp.write_text("result"))
    assert target.read_text() == "result" and not (tmp_path / "a" / "b" / "d.nc.lock").exists()
    (tmp_path / "f").write_text("a file")
    with pytest.raises(OutputError, match=r"cannot create folder .*/f': .*/f' is a file"):
        check_output(tmp_path / "f" / "d.nc")
