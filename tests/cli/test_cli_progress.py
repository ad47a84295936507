"""Progress on stderr (:mod:`dynsys.core.progress`): the compile notice, printed once when a
compilation really happens; bars and stage lines when shown, none by default when stderr is
not a terminal; stdout byte-identical either way."""

from __future__ import annotations

import io
import json
import sys
from pathlib import Path

import numba
import pytest
from click.testing import CliRunner

from dynsys.cli import main
from dynsys.core import progress
from dynsys.core.compile import load_generated_module
from dynsys.core.kernel_source import UnsafeKernelError
from dynsys.core.progress import COMPILE_NOTICE


@pytest.fixture
def fresh(monkeypatch: pytest.MonkeyPatch) -> None:
    """As in a new process: no compile notice printed yet."""
    monkeypatch.setattr(progress, "_noticed", False)


def _fresh_function(k: int):  # a new function object: numba has no overload, no cache
    def f(x):
        return x * k + 1.0
    return numba.njit(cache=False)(f)


def test_a_real_compilation_prints_the_notice_once(fresh, capsys) -> None:
    with progress.reporting(True):
        assert _fresh_function(2)(1.0) == 3.0      # compiled: numba fires "numba:compile"
        assert _fresh_function(3)(1.0) == 4.0      # another compilation: no second notice
    captured = capsys.readouterr()
    assert captured.err.splitlines() == [COMPILE_NOTICE] and captured.out == ""
    assert "first run only" in COMPILE_NOTICE


def test_no_notice_when_not_shown_or_outside_reporting(fresh, capsys) -> None:
    with progress.reporting(False):
        _fresh_function(4)(1.0)
    _fresh_function(5)(1.0)                          # the library called from Python
    assert capsys.readouterr().err == ""
    f = _fresh_function(6)
    f(1.0)
    with progress.reporting(True):
        f(2.0)                                       # compiled already: no event, no notice
    assert capsys.readouterr().err == ""


def test_a_new_generated_module_prints_the_notice(fresh, capsys, monkeypatch,
                                                  tmp_path: Path) -> None:
    """Model kernels are cfuncs, whose compilation fires no numba event: the cache miss of
    :func:`load_generated_module` prints the notice (before it generates the source)."""
    monkeypatch.setenv("DYNSYS_CACHE_DIR", str(tmp_path / "cache"))

    class Generating(Exception):
        pass

    def make_source() -> str:
        raise Generating

    with progress.reporting(True), pytest.raises(Generating):
        load_generated_module("0123abcd" * 2, make_source)
    assert capsys.readouterr().err.splitlines() == [COMPILE_NOTICE]
    # a module found in the cache is loaded, not compiled: no notice (this one is refused)
    progress._noticed = False
    (tmp_path / "cache" / "kernels" / f"dynsys_kernels_{'4567abcd' * 2}.py").write_text("x = 1\n")
    with progress.reporting(True), pytest.raises(UnsafeKernelError):
        load_generated_module("4567abcd" * 2, make_source)
    assert capsys.readouterr().err == ""


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_default_is_on_for_a_terminal_only(monkeypatch) -> None:
    monkeypatch.setattr(sys, "stderr", _Terminal())
    with progress.reporting(None):
        assert progress.shown()
    monkeypatch.setattr(sys, "stderr", io.StringIO())
    with progress.reporting(None):
        assert not progress.shown()
    assert not progress.shown()                      # outside reporting: never
    with pytest.raises(TypeError):
        progress.bar(3, desc="x", show="yes")        # type: ignore[arg-type]


def test_task_counts_what_advance_reports(capsys) -> None:
    with progress.reporting(True), progress.task("work", total=4, unit="item"):
        for _ in range(4):
            progress.advance()
        progress.stage("a stage line")
    err = capsys.readouterr().err
    assert "work" in err and "4/4" in err and "item" in err and "a stage line" in err
    with progress.reporting(False), progress.task("work", total=4) as bar:
        progress.advance()
        bar.set_postfix_str("ignored")
    progress.advance()                               # no task: nothing to count
    assert capsys.readouterr().err == ""


# --------------------------------------------------------------------------- the CLI
def _runs(args: list[str]) -> tuple:
    quiet = CliRunner().invoke(main, [*args, "--quiet"])
    default = CliRunner().invoke(main, args)
    shown = CliRunner().invoke(main, [*args, "--progress"])
    for res in (quiet, default, shown):
        assert res.exit_code == 0, res.output
    # progress never changes stdout; without a terminal it is off by default
    assert quiet.stdout == default.stdout == shown.stdout
    assert quiet.stderr == default.stderr == ""
    return shown.stdout, shown.stderr


def test_follow_shows_a_bar_of_the_values(tmp_path: Path) -> None:
    out, err = _runs(["follow", "logistic_map", "--sweep", "r=2.9:3.3:3", "--ics", "4",
                      "--transient", "200", "--out", str(tmp_path / "f.json"), "--force",
                      "--json"])
    assert json.loads(out)["param"] == "r"
    assert "follow r" in err and "3/3" in err and "value" in err


def test_continue_counts_the_points_traced() -> None:
    out, err = _runs(["continue", "lorenz", "--sweep", "rho=0.5:30", "--json"])
    branches = json.loads(out)["branches"]
    points = sum(b["points"] for b in branches)
    assert "continue rho" in err and f"{len(branches)} equilibrium branch(es)" in err
    # every point traced is counted; the first of each branch is its start, not traced
    assert f" {points - len(branches)}point " in err, err[-300:]


def test_classify_and_orbit_diagram_name_their_batched_run(tmp_path: Path) -> None:
    _, err = _runs(["classify", "logistic_map", "--ics", "2", "--transient", "50", "--json"])
    assert err.splitlines() == ["classify: 2 initial conditions of Logistic map, a transient "
                                "of 50 iterations, in one batch; then the attractors, their "
                                "exponents and periods"]
    _, err = _runs(["orbit-diagram", "logistic_map", "--sweep", "r=3.4:3.6:3", "--transient",
                    "50", "--keep", "20", "--out", str(tmp_path / "o.json"), "--force"])
    assert err.splitlines() == ["orbit-diagram: 3 values of r, 50 + 20 iterates each, in one "
                                "batch; then lambda_1, the periods and the bifurcations"]


def test_the_cli_prints_the_notice_for_a_new_model(fresh, monkeypatch, tmp_path: Path) -> None:
    """A model file no one compiled before: ``--progress`` says it is compiling, once; the
    run after it (kernels loaded) says nothing; stdout is the same."""
    monkeypatch.setenv("DYNSYS_CACHE_DIR", str(tmp_path / "cache"))
    model = tmp_path / "m.toml"
    model.write_text('name = "probe"\nkind = "map"\nstates = ["x"]\n[parameters]\n'
                     'r = 2.5\n[equations]\nx = "r*x*(1 - x) + 0.000317*x**3"\n')
    args = ["lyapunov", str(model), "--y0", "0.3", "--T", "20", "--transient", "0", "--json"]
    first = CliRunner().invoke(main, [*args, "--progress"])
    assert first.exit_code == 0, first.output
    assert first.stderr.splitlines() == [COMPILE_NOTICE]
    again = CliRunner().invoke(main, [*args, "--progress"])
    assert again.exit_code == 0 and again.stderr == "" and again.stdout == first.stdout
    assert json.loads(first.stdout)["unit"] == "per iterate"
