"""Every command, driven with a table of bad values: exit 2, one ``Error:`` line, no traceback,
and no file left behind (the issue "Trust", item 13).

Each row is ``(command, arguments)``; ``OUT`` in an argument is replaced by a path in a
fresh temporary folder, ``EXISTING`` by a file that already exists there, ``DIR`` by a
folder that exists. Every row must fail *before* any work starts, so the whole table runs
in seconds.
"""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from dynsys.cli import main

CLASSIFY = ["classify", "--gamma", "1", "--b3", "0.5", "--ics", "1", "--transient", "10"]
LYAPUNOV = ["lyapunov", "lorenz", "--T", "1", "--transient", "0"]
PHASE = ["phase-diagram", "--gamma", "1", "--b3", "0.5", "--ics", "1", "--transient", "10"]
COLLECTIVE = ["collective", "model1", "--n", "16", "--rho", "0.05", "--t", "0.1"]


def _replace(args: list[str], option: str, value: str) -> list[str]:
    i = args.index(option)
    return args[:i + 1] + [value] + args[i + 2:]


ROWS: list[tuple[str, list[str]]] = []
for opt, values in {"--gamma": ["nan", "inf", "-inf", "1e308", "abc"],
                    "--b3": ["nan", "1e300"],
                    "--transient": ["nan", "inf", "0", "-1", "1e308"],
                    "--ics": ["0", "-3", "1.5", "1e8", "abc"]}.items():
    ROWS += [("classify", _replace(CLASSIFY, opt, v)) for v in values]
ROWS += [
    ("classify", CLASSIFY + ["--seed", "-1"]),
    ("classify", CLASSIFY + ["--seed", "1e30"]),
    ("classify", CLASSIFY + ["--param", "gamma=2"]),
    ("classify", CLASSIFY + ["--param", "kappa=nan"]),
    ("classify", CLASSIFY + ["--param", "kappa=1", "--param", "kappa=2"]),
    ("classify", CLASSIFY + ["--param", "nope=1"]),
    ("classify", CLASSIFY + ["--param", "kappa"]),
]
for opt, values in {"--T": ["nan", "inf", "0", "-1", "1e308"],
                    "--transient": ["nan", "-1", "1e308"]}.items():
    ROWS += [("lyapunov", _replace(LYAPUNOV, opt, v)) for v in values]
ROWS += [
    ("lyapunov", LYAPUNOV + ["--dt", "nan"]),
    ("lyapunov", LYAPUNOV + ["--dt", "0"]),
    ("lyapunov", LYAPUNOV + ["--dt", "1e-300"]),
    ("lyapunov", LYAPUNOV + ["--y0", "nan,1,1"]),
    ("lyapunov", LYAPUNOV + ["--y0", "1,2"]),
    ("lyapunov", LYAPUNOV + ["--y0", "1,,2"]),
    ("lyapunov", LYAPUNOV + ["--param", "sigma=inf"]),
    ("lyapunov", LYAPUNOV + ["--param", "sigma=1e300"]),
    ("lyapunov", LYAPUNOV + ["--k", "0"]),
    ("lyapunov", LYAPUNOV + ["--k", "nan"]),
    ("lyapunov", LYAPUNOV + ["--k", "4"]),  # more exponents than states
    ("lyapunov", ["lyapunov", "no_such_model"]),
    ("lyapunov", ["lyapunov", "DIR"]),
    ("show", ["show", "no_such_model"]),
    ("show", ["show", "EXISTING"]),
]
for opt, values in {"--gamma": ["nan:1:3", "0:1:0", "0:1:1e11", "0:1:2.5", "1,1", "a:b:c", ""],
                    "--b3": ["0:inf:3", "1e308"],
                    "--ics": ["0", "1e8"],
                    "--transient": ["nan", "1e308"]}.items():
    ROWS += [("phase-diagram", _replace(PHASE, opt, v) + ["--out", "OUT/d.nc"])
             for v in values]
ROWS += [
    ("phase-diagram", PHASE + ["--out", ""]),
    ("phase-diagram", PHASE + ["--out", "/proc/dynsys-test/d.nc"]),
    ("phase-diagram", PHASE + ["--out", "DIR"]),
    ("phase-diagram", PHASE + ["--out", "EXISTING"]),
    ("phase-diagram", PHASE + ["--out", "OUT/d.jsonl"]),
    ("phase-diagram", PHASE + ["--out", "OUT/d.nc", "--store", "OUT/d.nc"]),
    ("phase-diagram", PHASE + ["--out", "OUT/d.nc", "--store", "DIR"]),
    ("phase-diagram", PHASE + ["--out", "OUT/d.nc", "--workers", "0"]),
    ("phase-diagram", PHASE + ["--out", "OUT/d.nc", "--workers", "100000"]),
    ("phase-diagram", PHASE + ["--out", "OUT/d.nc", "--seed", "-1"]),
    ("phase-diagram", PHASE + ["--out", "OUT/d.nc", "--param", "gamma=1"]),
    ("phase-diagram", PHASE + ["--out", "OUT/d.nc", "--param", "kappa=inf"]),
    ("phase-diagram", PHASE + ["--out", "OUT/d.nc", "--param", "nope=1"]),
]
for opt, values in {"--n": ["0", "-5", "1e12", "2.5", "abc"],
                    "--rho": ["nan", "inf", "0", "-1", "1e300"],
                    "--t": ["nan", "inf", "-1", "1e308", "0.001"]}.items():
    ROWS += [("collective", _replace(COLLECTIVE, opt, v) + ["--out", "OUT/r.nc"])
             for v in values]
ROWS += [
    ("collective", COLLECTIVE + ["--dt", "nan", "--out", "OUT/r.nc"]),
    ("collective", COLLECTIVE + ["--dt", "0", "--out", "OUT/r.nc"]),
    ("collective", COLLECTIVE + ["--dt", "1e-300", "--out", "OUT/r.nc"]),
    ("collective", COLLECTIVE + ["--dt", "1", "--out", "OUT/r.nc"]),
    ("collective", COLLECTIVE + ["--seed", "-1", "--out", "OUT/r.nc"]),
    ("collective", COLLECTIVE + ["--frames", "0", "--out", "OUT/r.nc"]),
    ("collective", COLLECTIVE + ["--frames", "1e9", "--out", "OUT/r.nc"]),
    ("collective", COLLECTIVE + ["--aspect", "nan", "--out", "OUT/r.nc"]),
    ("collective", COLLECTIVE + ["--aspect", "0", "--out", "OUT/r.nc"]),
    ("collective", COLLECTIVE + ["--eta", "nan", "--out", "OUT/r.nc"]),
    ("collective", COLLECTIVE + ["--eta", "0.5", "--param", "eta=0.3", "--out", "OUT/r.nc"]),
    ("collective", COLLECTIVE + ["--param", "nope=1", "--out", "OUT/r.nc"]),
    ("collective", COLLECTIVE + ["--param", "Q=abc", "--out", "OUT/r.nc"]),
    ("collective", COLLECTIVE + ["--param", "Q=1", "--param", "Q=2", "--out", "OUT/r.nc"]),
    ("collective", COLLECTIVE + ["--out", ""]),
    ("collective", COLLECTIVE + ["--out", "/proc/dynsys-test/r.nc"]),
    ("collective", COLLECTIVE + ["--out", "OUT/r.txt"]),
    ("collective", COLLECTIVE + ["--out", "EXISTING"]),
    ("collective", COLLECTIVE + ["--out", "DIR"]),
    ("collective", ["collective", "vicsek", "--n", "16", "--rho", "0.05", "--t", "2",
                    "--species", "0", "--out", "OUT/r.nc"]),
    # each factor within its limit, their product (MAX_WORK) not: these ran for ever (and the
    # output's missing folder, made when the output is locked, is removed again)
    ("follow", ["follow", "logistic_map", "--sweep", "r=3:4:1000000", "--ics", "100000",
                "--out", "OUT/f.nc"]),
    ("follow", ["follow", "lorenz", "--sweep", "rho=20:30:3", "--transient", "1e9",
                "--out", "OUT/f.nc"]),
    ("orbit-diagram", ["orbit-diagram", "logistic_map", "--sweep", "r=3:4:200",
                       "--transient", "1e8", "--out", "OUT/o.nc"]),
    ("classify", ["classify", "lorenz", "--ics", "100000", "--transient", "1e6"]),
]


def _ids() -> list[str]:
    return [" ".join(args) for _, args in ROWS]


@pytest.mark.parametrize(("command", "args"), ROWS, ids=_ids())
def test_bad_input_is_one_line_and_exit_2(tmp_path, command, args):
    existing = tmp_path / "existing.nc"
    existing.write_text("a user's file\n")
    folder = tmp_path / "folder"
    folder.mkdir()
    subst = {"OUT": str(tmp_path / "new"), "EXISTING": str(existing), "DIR": str(folder)}
    argv = [next((a.replace(k, v) for k, v in subst.items() if a.startswith(k)), a)
            for a in args]
    before = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))

    res = CliRunner().invoke(main, argv)

    assert res.exit_code == 2, (res.output, res.exception)
    errors = [ln for ln in res.output.splitlines() if ln.startswith("Error:")]
    assert len(errors) == 1, res.output
    assert "Traceback" not in res.output
    after = sorted(p.relative_to(tmp_path) for p in tmp_path.rglob("*"))
    assert after == before, f"files left behind: {set(after) - set(before)}"
    assert existing.read_text() == "a user's file\n"
