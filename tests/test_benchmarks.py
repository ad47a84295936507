"""The benchmarks' dependencies: what they import is installed by the package and its ``bench``
extra, and a missing optional package stops a benchmark at once (``bench_phase_diagram.py``
failed after 5 minutes of work for want of zarr, then of dask)."""

from __future__ import annotations

import ast
import re
import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).parent.parent
BENCH = ROOT / "benchmarks"
#: import name -> distribution name, where they differ
DISTRIBUTION = {"yaml": "pyyaml"}


def _requirements(spec: list[str]) -> set[str]:
    return {re.split(r"[\[<>=!~ ;]", s, maxsplit=1)[0].lower() for s in spec}


def _imports(path: Path) -> set[str]:
    names = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            names |= {a.name.split(".")[0] for a in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            names.add(node.module.split(".")[0])
    return names


def test_every_package_a_benchmark_imports_is_installed_by_the_bench_extra():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    installed = (_requirements(project["dependencies"])
                 | _requirements(project["optional-dependencies"]["bench"]))
    local = {p.stem for p in BENCH.glob("*.py")} | {"dynsys", "__future__"}
    scripts = sorted(BENCH.glob("bench_*.py"))
    assert len(scripts) >= 10
    for path in scripts:
        third_party = _imports(path) - set(sys.stdlib_module_names) - local
        missing = {DISTRIBUTION.get(n, n) for n in third_party} - installed
        assert not missing, f"{path.name} imports {missing}, not in dependencies or [bench]"


def test_a_missing_optional_package_is_one_line_and_exit_2():
    code = ("import sys; sys.path.insert(0, 'benchmarks'); from requirements import require; "
            "require('numpy', 'no_such_package', 'no_such_parent.child')")
    run = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True)
    assert run.returncode == 2
    assert run.stderr.strip().splitlines() == [
        '-c: needs no_such_package, no_such_parent.child: pip install -e ".[bench]"']
