"""The notebooks run top to bottom without errors and print the right numbers.

Code cells are executed in order in one namespace with each cell's standard output and error
captured, as Jupyter would show them.  A notebook passes when no cell produced an error output
(an exception, or a traceback printed on stderr), no stored output in the file is an error,
and the numbers it prints agree with closed forms or with the library's value computed here
(one checker per notebook in :data:`CHECKS`; a notebook without one fails).

Notebooks tagged ``{"dynsys": {"test": "slow"}}`` in their metadata reproduce the paper's
figures and run only with ``pytest -m slow``.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import re
import traceback
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

NOTEBOOKS = sorted((Path(__file__).parent.parent / "notebooks").glob("*.ipynb"))
NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")


def numbers(text: str) -> list[float]:
    """All decimal numbers in ``text``, in order.

    Parameters
    ----------
    text : str
        Printed output.

    Returns
    -------
    list of float
    """
    return [float(m) for m in NUMBER.findall(text)]


def line_with(text: str, prefix: str) -> str:
    """The first line of ``text`` that starts with ``prefix`` (fails the test if none does).

    Parameters
    ----------
    text : str
        Printed output.
    prefix : str
        Start of the wanted line.

    Returns
    -------
    str
        The line without ``prefix``.
    """
    for line in text.splitlines():
        if line.startswith(prefix):
            return line[len(prefix):]
    raise AssertionError(f"no line starting with {prefix!r} in:\n{text}")


def execute(path: Path) -> tuple[dict, dict[str, list[dict]]]:
    """Run the code cells of a notebook in order, capturing outputs like Jupyter.

    Parameters
    ----------
    path : Path
        The ``.ipynb`` file.

    Returns
    -------
    namespace : dict
        The variables after the last cell that ran.
    outputs : dict
        Cell id -> list of nbformat-style outputs: ``{"output_type": "stream", "name":
        "stdout" | "stderr", "text": ...}`` and, for a cell that raised (execution stops
        there), ``{"output_type": "error", "ename", "evalue", "traceback"}``.
    """
    nb = json.loads(path.read_text())
    namespace: dict = {"display": lambda *a, **k: None, "__name__": "__main__"}
    outputs: dict[str, list[dict]] = {}
    for number, cell in enumerate(nb["cells"]):
        if cell["cell_type"] != "code":
            continue
        cell_id = cell.get("id", str(number))
        out, err = io.StringIO(), io.StringIO()
        cell_outputs = outputs.setdefault(cell_id, [])
        try:
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                source = "".join(cell["source"])
                exec(compile(source, f"{path.name}:{cell_id}", "exec"), namespace)
        except Exception as exc:  # recorded as the cell's error output, as Jupyter does
            cell_outputs.append({"output_type": "error", "ename": type(exc).__name__,
                                 "evalue": str(exc), "traceback": traceback.format_exc()})
        finally:
            for name, stream in (("stdout", out), ("stderr", err)):
                if stream.getvalue():
                    cell_outputs.insert(0, {"output_type": "stream", "name": name,
                                            "text": stream.getvalue()})
        if any(o["output_type"] == "error" for o in cell_outputs):
            break
    return namespace, outputs


def stdout(outputs: dict[str, list[dict]], cell_id: str) -> str:
    """Everything cell ``cell_id`` printed on standard output."""
    return "".join(o["text"] for o in outputs[cell_id]
                   if o["output_type"] == "stream" and o["name"] == "stdout")


def check_models_and_kernels(ns: dict, outputs: dict[str, list[dict]]) -> None:
    """Check 01: kernel values against the closed form of the Lorenz right-hand side.

    At rho = 20, y = (1, 2, 3): f = (sigma (y - x), x (rho - z) - y, x y - beta z) = (10, 15, -6)
    and J = [[-10, 10, 0], [rho - z, -1, -x], [y, x, -beta]]; printed to 8 decimals (tolerance
    1e-8).  The bad parameter and the four hostile expressions are refused; the tangent system
    of a 2-state model has the 2 + 4 states (x, v, d_i_j).
    """
    text = stdout(outputs, "c07")
    lines = text.splitlines()
    np.testing.assert_allclose(numbers(lines[0]), [10.0, 15.0, -6.0], rtol=0, atol=1e-8)
    jac = [[-10.0, 10.0, 0.0], [17.0, -1.0, -1.0], [2.0, 1.0, -8.0 / 3.0]]
    np.testing.assert_allclose(numbers(" ".join(lines[1:4])), np.ravel(jac), rtol=0, atol=1e-8)
    np.testing.assert_allclose(numbers(line_with(text, "NumPy reference:")), [10.0, 15.0, -6.0],
                               rtol=0, atol=1e-8)
    assert "unknown parameter(s) ['gamma']" in stdout(outputs, "c08")
    refused = stdout(outputs, "c13").splitlines()
    assert len(refused) == 4 and all(" -> " in line for line in refused)
    assert stdout(outputs, "c10").strip() == str(("x", "v", "d_0_0", "d_0_1", "d_1_0", "d_1_1"))


def check_spinning_particle(ns: dict, outputs: dict[str, list[dict]]) -> None:
    """Check 02: the threshold gamma_c, the states of the figures, the v = 0 row of the diagram.

    gamma_c = kappa^2 / (a1 b1) + kappa / 2 = 0.75 (eq. 1.7; printed in full, to 1e-12); the
    states of the paper's figures at their parameters; and in the phase diagram at gamma = -0.5
    (v = 0 branch, below gamma_v = -0.25) spinning exactly where b3 > kappa / zeta = 0.25 (the
    spinning state has s^2 = (zeta - kappa / b3) / c2 > 0).
    """
    from dynsys.models.particle import PAPER_PARAMS

    p = PAPER_PARAMS
    printed = numbers(line_with(stdout(outputs, "c01"), "gamma_c = "))
    assert printed == [pytest.approx(p["kappa"] ** 2 / (p["a1"] * p["b1"]) + p["kappa"] / 2,
                                     abs=1e-12)]
    assert printed == [pytest.approx(0.75, abs=1e-12)]
    text = "".join(stdout(outputs, c) for c in ("c05", "c07", "c09"))
    states = {(float(g), float(b)): s
              for g, b, s in re.findall(r"gamma=([\d.]+), b3=([\d.]+): state: (\w+)", text)}
    assert states == {(1.0, 0.5): "revolution_I", (1.0, 0.9): "quasi_periodic_II",
                      (3.0, 0.5): "circular", (1.0, 0.8): "quasi_periodic_I",
                      (1.0, 0.82): "period_doubled", (1.0, 0.844): "chaotic"}
    row = ns["ds"]["state"].sel(gamma=-0.5)
    expected = ["spinning" if b3 > p["kappa"] / p["zeta"] else "motionless"
                for b3 in row["b3"].values]
    assert list(row.values) == expected and "motionless" in expected


def check_classic_systems(ns: dict, outputs: dict[str, list[dict]]) -> None:
    """Check 03: printed numbers against closed forms and published references.

    Lorenz vs solve_ivp below 1e-4 (chaos amplifies 1e-13 by ~7e7 by t = 20, see the
    notebook); exponent sum = -(sigma + 1 + beta) = -41/3 to 1e-6 (it is the time average of
    the constant tr J; measured 2e-9); lambda_1 and lambda_2 within 4 of their printed
    standard errors of Sprott's (0.9056, 0); Kaplan-Yorke 2 + (l1 + l2) / |l3| from the
    printed exponents (to 1e-6, they are printed to 9 digits).  Henon: sum = ln b = ln 0.3
    (each step adds ln|det J| = ln 0.3; round-off only, to 1e-10).  Logistic r = 4: ln 2 within
    0.015 (standard error ~0.003 for 1e5 iterates, 5 sigma).  Van der Pol period = the
    reference 6.663286859 to 1e-6 (orbit solved to ~1e-9).  Classification: chaotic.
    """
    assert numbers(line_with(stdout(outputs, "c03"), "max |dynsys - solve_ivp| up to t=20:")
                   )[0] < 1e-4
    text = stdout(outputs, "c05")
    exps = numbers(line_with(text, "exponents").split("+-")[0])
    errs = numbers(line_with(text, "exponents").split("+-")[1])
    assert len(exps) == len(errs) == 3
    assert abs(exps[0] - 0.9056) < 4 * errs[0] and abs(exps[1]) < 4 * errs[1]
    total, trace, closed = numbers(line_with(text, "sum").replace("(sigma+1+beta)", ""))
    assert total == pytest.approx(-41 / 3, abs=1e-6) and trace == pytest.approx(-41 / 3, abs=1e-6)
    assert closed == pytest.approx(-41 / 3, abs=1e-12)
    ky = numbers(line_with(text, "Kaplan-Yorke dimension"))[0]
    assert ky == pytest.approx(2 + (exps[0] + exps[1]) / abs(exps[2]), abs=1e-6)
    text = stdout(outputs, "c06")
    henon = numbers(line_with(text, "Henon").split("ln 0.3")[0])
    assert henon[2] == pytest.approx(math.log(0.3), abs=1e-10)
    assert henon[0] + henon[1] == pytest.approx(henon[2], abs=1e-8)  # printed to 9 digits
    logistic = numbers(line_with(text, "logistic r=4").split("ln 2")[0])
    assert logistic == [pytest.approx(math.log(2), abs=0.015)]
    text = stdout(outputs, "c08")
    period, reference = numbers(line_with(text, "period"))
    assert period == pytest.approx(6.663286859, abs=1e-6)
    assert reference == pytest.approx(6.663286859, abs=1e-6)
    assert line_with(stdout(outputs, "c10"), "state: ").split()[0] == "chaotic"


def check_collective(ns: dict, outputs: dict[str, list[dict]]) -> None:
    """Check 04: printed order parameters against independent computations of them.

    The lane state's <s>, Phi and Phi_v against the same quantities computed here by NumPy from
    the final state (printed to 3 decimals: tolerance 5e-4 plus round-off), and the notebook's
    by-hand species polar orders against the library's polar_order (printed to 2 decimals).
    """
    from dynsys.collective import polar_order

    stl = ns["stl"]
    text = stdout(outputs, "c09")
    s_mean, phi, phi_v, _ = numbers(text.replace("Phi_v", "P").replace("Phi", "P"))
    z = stl.S[:, 0] + 1j * stl.S[:, 1]
    u = stl.v / np.hypot(stl.v[:, 0], stl.v[:, 1])[:, None]
    assert s_mean == pytest.approx(2 * np.abs(z).mean(), abs=5.1e-4)
    assert phi == pytest.approx(abs(np.mean(z / np.abs(z))), abs=5.1e-4)
    assert phi_v == pytest.approx(np.hypot(*u.mean(axis=0)), abs=5.1e-4)
    sts = ns["sts"]
    printed = re.findall(r"species (\d): polar order ([\d.]+)", stdout(outputs, "c13"))
    assert [int(k) for k, _ in printed] == [0, 1]
    for k, value in printed:
        members = sts.species == int(k)
        assert float(value) == pytest.approx(polar_order(sts.v[members]), abs=5.1e-3)


CHECKS: dict[str, Callable[[dict, dict[str, list[dict]]], None]] = {
    "01_models_and_kernels": check_models_and_kernels,
    "02_spinning_particle": check_spinning_particle,
    "03_methods_on_classic_systems": check_classic_systems,
    "04_collective": check_collective,
}


def _params():
    for path in NOTEBOOKS:
        meta = json.loads(path.read_text())["metadata"].get("dynsys", {})
        marks = [pytest.mark.slow] if meta.get("test") == "slow" else []
        yield pytest.param(path, id=path.stem, marks=marks)


@pytest.mark.parametrize("path", list(_params()))
def test_notebook_runs(path, tmp_path, monkeypatch):
    """Runs without error outputs, and the printed numbers pass the notebook's checker."""
    import matplotlib
    import matplotlib.pyplot as plt

    matplotlib.use("Agg")
    assert path.stem in CHECKS, f"add a check of what {path.name} prints to CHECKS"
    stored = [o for cell in json.loads(path.read_text())["cells"]
              for o in cell.get("outputs", []) if o.get("output_type") == "error"]
    assert not stored, f"{path.name} is saved with error outputs: {stored}"
    monkeypatch.chdir(tmp_path)
    namespace, outputs = execute(path)
    plt.close("all")
    errors = [(cell, o) for cell, outs in outputs.items() for o in outs
              if o["output_type"] == "error"
              or (o["name"] == "stderr" and "Traceback (most recent call last)" in o["text"])]
    assert not errors, "\n".join(
        f"{path.name}:{cell}: {o.get('traceback') or o.get('text')}" for cell, o in errors)
    CHECKS[path.stem](namespace, outputs)
