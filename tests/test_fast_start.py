"""Importing dynsys, and asking any command for ``--help``, loads no compiled code.

Each check runs in a fresh interpreter (this test process has numba loaded already) and
asserts on :data:`sys.modules`, so an eager import anywhere on the path fails it.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

import dynsys
from dynsys.cli.main import COMMANDS


def _fresh(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=120)


def test_import_dynsys_and_the_cli_loads_no_numba():
    res = _fresh("import sys, dynsys, dynsys.cli; "
                 "print(sorted(m for m in ('numba', 'sympy', 'xarray') if m in sys.modules))")
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "[]"


@pytest.mark.parametrize("command", [None, *sorted(COMMANDS)])
def test_help_loads_no_numba(command):
    argv = ["--help"] if command is None else [command, "--help"]
    res = _fresh("import sys\nfrom dynsys.cli import main\n"
                 f"main({argv!r}, standalone_mode=False)\n"
                 "assert 'numba' not in sys.modules, 'numba imported'\n")
    assert res.returncode == 0, res.stderr
    assert "Usage:" in res.stdout


def test_every_public_name_resolves_from_its_module():
    for name in dynsys.__all__:
        value = getattr(dynsys, name)
        if name in dynsys._EXPORTS:
            assert value is getattr(sys.modules[dynsys._EXPORTS[name]], name)
        else:  # a subpackage
            assert value is sys.modules[f"dynsys.{name}"]
        assert name in dir(dynsys)
    assert set(dynsys.__all__) == set(dynsys._EXPORTS) | {"collective", "models"}
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        dynsys.nope  # noqa: B018


def test_collective_cli_names_the_models_it_runs():
    from dynsys.cli.collective import MODEL_NAMES
    from dynsys.collective import MODELS

    assert sorted(MODEL_NAMES) == sorted(MODELS)
