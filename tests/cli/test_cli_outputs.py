"""Every command that writes: locked for the whole run, never replacing a file that appeared
meanwhile, removing what killed runs left; every ``--json`` is strict JSON."""

from __future__ import annotations

import importlib
import json
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import click
import pytest
from click.testing import CliRunner, Result

from dynsys.cli.main import COMMANDS, main
from dynsys.core.outputs import OutputLock

FOLLOW = ["follow", "logistic_map", "--sweep", "r=3.2:3.6:2", "--ics", "4", "--transient", "50"]
ORBIT = ["orbit-diagram", "logistic_map", "--sweep", "r=3.4:3.6:3", "--transient", "50",
         "--keep", "20"]
CONTINUE = ["continue", "logistic_map", "--sweep", "r=0.5:2.5"]
PHASE = ["phase-diagram", "--gamma", "1", "--b3", "0.5", "--ics", "1", "--transient", "50"]
COLLECTIVE = ["collective", "model1", "--n", "16", "--rho", "0.05", "--t", "0.1"]
USER = "a user's file\n"


def run(*args: Any) -> Result:
    return CliRunner().invoke(main, [str(a) for a in args])


def error_line(res: Result) -> str:
    """The one ``Error:`` line of a run that failed with exit status 2."""
    assert res.exit_code == 2, res.output
    errors = [line for line in res.output.splitlines() if line.startswith("Error:")]
    assert len(errors) == 1 and "Traceback" not in res.output, res.output
    return errors[0]


# (command, the file the second run writes too): every output of every writing command
LOCKED = [
    (FOLLOW, ["--out", "d.nc"], "d.nc"),
    (FOLLOW, ["--out", "d.json", "--plot", "f.png"], "f.png"),
    (ORBIT, ["--out", "d.json"], "d.json"),
    (ORBIT, ["--out", "d.nc", "--plot", "f.png"], "f.png"),
    (CONTINUE, ["--plot", "f.png"], "f.png"),
    (PHASE, ["--out", "d.nc"], "d.nc"),
    (PHASE, ["--out", "d.nc", "--plot", "f.png"], "f.png"),
    (COLLECTIVE, ["--out", "d.nc"], "d.nc"),
]


@pytest.mark.parametrize(("command", "outputs", "held"), LOCKED,
                         ids=[f"{c[0]}-{h}" for c, _, h in LOCKED])
def test_a_second_run_on_the_same_output_is_refused(tmp_path: Path, command: list[str],
                                                    outputs: list[str], held: str) -> None:
    args = [str(tmp_path / a) if "." in a else a for a in outputs]
    with OutputLock(tmp_path / held) as lock:
        res = run(*command, *args)
        line = error_line(res)
        assert f"{held}.lock" in line and f"another run (pid {os.getpid()})" in line
        assert lock.path.read_text() == str(os.getpid())  # the first run's lock is intact
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # nothing written


def _appears(monkeypatch: pytest.MonkeyPatch, where: str, target: Path) -> None:
    """Make ``where`` (``module:function``, called by the command during its run) write a
    user's file at ``target`` before it does its work."""
    module, name = where.split(":")
    real = getattr(importlib.import_module(module), name)

    def meanwhile(*args: Any, **kwargs: Any) -> Any:
        target.write_text(USER)
        return real(*args, **kwargs)

    monkeypatch.setattr(importlib.import_module(module), name, meanwhile)


APPEARS = [
    (FOLLOW, ["--out", "d.nc"], "d.nc", "dynsys.analysis.attractors.following:follow"),
    (FOLLOW, ["--out", "d.json", "--plot", "f.png"], "f.png",
     "dynsys.analysis.attractors.following:follow"),
    (ORBIT, ["--out", "d.json"], "d.json",
     "dynsys.analysis.attractors.orbit_diagram:orbit_diagram"),
    (CONTINUE, ["--plot", "f.png"], "f.png", "dynsys.cli.continuation:_equilibrium_branches"),
    (PHASE, ["--out", "d.nc"], "d.nc", "dynsys.studies.particle.diagram:phase_diagram"),
    (PHASE, ["--out", "d.nc", "--plot", "f.png"], "f.png",
     "dynsys.studies.particle.diagram:phase_diagram"),
    (COLLECTIVE, ["--out", "d.nc"], "d.nc", "dynsys.collective.simulation:simulate"),
]


@pytest.mark.parametrize(("command", "outputs", "target", "where"), APPEARS,
                         ids=[f"{c[0]}-{t}" for c, _, t, _ in APPEARS])
def test_a_file_that_appears_during_the_run_is_kept(tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch,
                                                    command: list[str], outputs: list[str],
                                                    target: str, where: str) -> None:
    path = tmp_path / target
    _appears(monkeypatch, where, path)
    res = run(*command, *[str(tmp_path / a) if "." in a else a for a in outputs])
    line = error_line(res)
    kept = path.with_name(f"{path.stem}.new-{os.getpid()}{path.suffix}")
    assert "appeared or changed while this run held its lock" in line and str(kept) in line
    assert path.read_text() == USER
    assert kept.stat().st_size > 0  # the run's result, kept beside it
    assert not any(p.name.endswith(".lock") or ".tmp" in p.name for p in tmp_path.iterdir())


def test_force_does_not_replace_a_file_that_appears_during_the_run(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    out = tmp_path / "d.json"
    out.write_text("replace me")  # --force replaces this one ...
    _appears(monkeypatch, "dynsys.analysis.attractors.following:follow", out)  # ... not this one
    res = run(*FOLLOW, "--out", out, "--force")
    assert "appeared or changed" in error_line(res)
    assert out.read_text() == USER
    kept = tmp_path / f"d.new-{os.getpid()}.json"
    assert json.loads(kept.read_text())["param"] == "r"


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


@pytest.mark.parametrize("command", [FOLLOW, COLLECTIVE], ids=["follow", "collective"])
def test_a_run_removes_the_temporaries_of_killed_runs(tmp_path: Path,
                                                      command: list[str]) -> None:
    out, dead = tmp_path / "o.nc", _dead_pid()
    tmp, old = tmp_path / f".o.nc.{dead}.tmp.nc", tmp_path / f".o.nc.{dead}.old"
    live = tmp_path / f".o.nc.{os.getppid()}.tmp.nc"  # another run, still writing
    tmp.write_text("half a result")
    old.mkdir()
    live.write_text("in progress")
    (tmp_path / "o.nc.lock").write_text(str(dead))
    res = run(*command, "--out", out)
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in tmp_path.iterdir() if not p.name.endswith(".npz")) == [
        live.name, "o.nc"]
    assert live.read_text() == "in progress"


def _refuse(constant: str) -> None:
    raise ValueError(f"not strict JSON: {constant}")


#: A map whose iterates overflow to a non-finite Lyapunov exponent.
OVERFLOW = """name = "overflow"
kind = "map"
states = ["x"]
[parameters]
a = 1.0
[equations]
x = "1e300*sin(a*x)"
[reference]
initial_state = [0.5]
"""

JSON_RUNS = {
    "classify": ["classify", "logistic_map", "--ics", "2", "--transient", "50"],
    "lyapunov": ["lyapunov", "henon_map", "--T", "5", "--transient", "0"],
    "follow": [*FOLLOW, "--out", "{tmp}/f.json"],
    "orbit-diagram": [*ORBIT, "--out", "{tmp}/o.nc"],
    "orbit-diagram-overflow": ["orbit-diagram", "{tmp}/overflow.toml", "--sweep", "a=1:2:3",
                               "--transient", "5", "--keep", "5", "--out", "{tmp}/o.json"],
    "continue": CONTINUE,
    "phase-diagram": [*PHASE, "--out", "{tmp}/p.nc"],
    "collective": [*COLLECTIVE, "--out", "{tmp}/c.nc"],
}


def test_every_command_with_json_is_tested() -> None:
    def has_json(name: str) -> bool:
        module, attr = COMMANDS[name].split(":")
        command: click.Command = getattr(importlib.import_module(module), attr)
        return any("--json" in p.opts for p in command.params)

    assert {name for name in COMMANDS if has_json(name)} == {
        args[0] for args in JSON_RUNS.values()}


@pytest.mark.parametrize("case", list(JSON_RUNS))
def test_every_json_output_is_strict_json(tmp_path: Path, case: str) -> None:
    (tmp_path / "overflow.toml").write_text(OVERFLOW)
    res = CliRunner().invoke(main, [a.format(tmp=tmp_path) for a in JSON_RUNS[case]]
                             + ["--json"])
    assert res.exit_code == 0, res.output
    data = json.loads(res.stdout, parse_constant=_refuse)
    for written in tmp_path.glob("*.json"):
        json.loads(written.read_text(), parse_constant=_refuse)
    if case == "lyapunov":  # 5 iterations: too few blocks for error bars
        assert data["error"] == [None, None] and len(data["exponents"]) == 2
    if case == "orbit-diagram-overflow":
        assert data["lyapunov"] == [None, None, None]
