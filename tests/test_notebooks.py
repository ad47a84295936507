"""The notebooks: Jupytext text files, paired, sized by DYNSYS_DOCS_SIZE, ending in checks.

The notebooks (``notebooks/*.md``, MyST Markdown read by Jupytext) are executed at every
docs build (``python -m sphinx -W -b html docs docs/_build/html``, run by CI), where a
failing cell, e.g. one of the ``assert`` checks each notebook ends with, fails the build.
Here, quickly: their structure (paired with ``.ipynb``, the size variable read and
validated, a last cell of checks that prints "all checks passed", only public names
imported), and one fast notebook executed top to bottom. ``pytest -m slow`` executes all
of them in the small setting, as the docs build does.
"""

from __future__ import annotations

import ast
import contextlib
import io
import os
from pathlib import Path

import pytest

# the docs extra (jupytext) reads the notebooks; with only the dev extra these tests skip
jupytext = pytest.importorskip("jupytext")

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.md"))
#: notebooks executed in the default (fast) run: under ~5 s each with warm kernels (the
#: others, 10-60 s, run in the docs build and with `pytest -m slow`)
FAST = {"03_trajectories", "04_quasi_periodic", "05_chaos", "07_teaching", "08_models_and_kernels"}
SIZE_READ = 'os.environ.get("DYNSYS_DOCS_SIZE", "small")'


def code_cells(path: Path) -> list[str]:
    """Sources of the code cells of a text notebook, in order."""
    nb = jupytext.read(path)
    return [c.source for c in nb.cells if c.cell_type == "code"]


def run_notebook(path: Path) -> str:
    """Execute the code cells of ``path`` in one namespace; return what they printed.

    ``display`` is a no-op (it exists only in IPython); an exception in a cell propagates,
    so a failing check fails the test with the notebook's own message.
    """
    namespace: dict = {"display": lambda *a, **k: None, "__name__": "__main__"}
    out = io.StringIO()
    for k, source in enumerate(code_cells(path)):
        with contextlib.redirect_stdout(out):
            exec(compile(source, f"{path.name}:cell{k}", "exec"), namespace)
    return out.getvalue()


def test_there_are_the_notebooks_of_the_paper_the_model_layer_and_three_dimensions():
    stems = [p.stem for p in NOTEBOOKS]
    assert stems == ["01_particle_model", "02_phase_diagram", "03_trajectories",
                     "04_quasi_periodic", "05_chaos", "06_collective", "07_teaching",
                     "08_models_and_kernels", "09_three_dimensions", "10_continuum"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_is_a_paired_myst_text_notebook(path):
    nb = jupytext.read(path)
    meta = nb.metadata
    assert meta["kernelspec"]["name"] == "python3"
    assert meta["jupytext"]["formats"] == "ipynb,md:myst"  # paired with an .ipynb
    assert nb.cells[0].cell_type == "markdown" and nb.cells[0].source.startswith("# ")
    # the text round-trips: what jupytext writes back is the file, below the front matter
    # (which gains jupytext's version numbers), so diffs of the source stay reviewable
    def body(text: str) -> str:
        return text.split("\n---\n", 1)[1]

    assert body(jupytext.writes(nb, fmt="md:myst")) == body(path.read_text())


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_reads_and_checks_the_size_setting(path):
    first = code_cells(path)[0]
    assert SIZE_READ in first
    assert 'assert SIZE in {"small", "full"}' in first


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_ends_with_checks(path):
    nb = jupytext.read(path)
    last = [c for c in nb.cells if c.cell_type == "code"][-1]
    before = nb.cells[nb.cells.index(last) - 1]
    assert before.cell_type == "markdown" and "## Checks" in before.source
    tree = ast.parse(last.source)
    asserts = [n for n in ast.walk(tree) if isinstance(n, ast.Assert)
               or (isinstance(n, ast.Call) and "assert" in ast.unparse(n.func))]
    assert len(asserts) >= 3, "a notebook checks the numbers it shows"
    assert 'print("all checks passed")' in last.source.splitlines()[-1]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_uses_public_names_only(path):
    for source in code_cells(path):
        for node in ast.walk(ast.parse(source)):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("dynsys"):
                assert not any(part.startswith("_") for part in node.module.split("."))
                assert not any(a.name.startswith("_") for a in node.names), ast.unparse(node)


def test_no_unpaired_ipynb_is_kept():
    """The .md files are the source; an .ipynb next to one is its Jupytext pair, not in git."""
    ignore = (ROOT / "notebooks" / ".gitignore").read_text().split()
    assert "*.ipynb" in ignore
    for ipynb in (ROOT / "notebooks").glob("*.ipynb"):
        assert ipynb.with_suffix(".md").exists(), f"{ipynb.name} has no .md source"


def _params():
    for path in NOTEBOOKS:
        marks = [] if path.stem in FAST else [pytest.mark.slow]
        yield pytest.param(path, id=path.stem, marks=marks)


@pytest.mark.parametrize("path", list(_params()))
def test_notebook_runs_and_passes_its_checks(path, tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    monkeypatch.chdir(tmp_path)  # files a notebook writes (checkpoints) stay out of the tree
    monkeypatch.setenv("DYNSYS_DOCS_SIZE", "small")
    assert os.environ["DYNSYS_DOCS_SIZE"] == "small"
    try:
        printed = run_notebook(path)
    finally:
        plt.close("all")
    assert printed.rstrip().endswith("all checks passed")
