"""``dynsys models``, ``dynsys show`` and ``dynsys lyapunov`` on catalogue models and files."""

from __future__ import annotations

import json
import re
import subprocess
import sys

import numpy as np
import pytest
from click.testing import CliRunner

from dynsys.cli import main


def run(*args):
    return CliRunner().invoke(main, list(args))


def test_models_lists_the_catalogue():
    res = run("models")
    assert res.exit_code == 0
    assert "lorenz" in res.output and "henon_map" in res.output


def test_models_lists_the_particle_without_building_it():
    """The particle's summary is listed without importing the particle package (numba) or
    deriving its equations."""
    code = ("import sys\nfrom dynsys.cli import main\nmain(['models'], standalone_mode=False)\n"
            "print(sorted(m for m in ('numba', 'dynsys.models.particle') if m in sys.modules))\n")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         timeout=120)
    assert res.returncode == 0, res.stderr
    *listing, loaded = res.stdout.splitlines()
    assert loaded == "[]"
    assert any(line.startswith("particle       ode  4D  spinning particle (regular chart): "
                               "M. Tarama") for line in listing)


def test_show_particle():
    res = run("show", "particle")
    assert res.exit_code == 0, res.output
    assert "b3=0.5" in res.output and "citation: M. Tarama, Y. Itino" in res.output
    for state in ("X", "Y", "v", "omega"):
        assert f"\n  {state}' = " in res.output


def test_lyapunov_particle_from_its_reference_state_is_chaotic():
    """At gamma = 1, b3 = 0.844 the reference state is on the chaotic attractor: lambda1 about
    0.07 (0.073 from the classification's longer estimate) with the default T."""
    res = run("lyapunov", "particle", "--param", "gamma=1", "--param", "b3=0.844", "--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.output)
    lam, err = out["exponents"][0], out["error"][0]
    assert lam > 3 * err and lam == pytest.approx(0.073, abs=max(3 * err, 0.01))
    assert sum(out["exponents"]) == pytest.approx(out["trace_average"], abs=1e-6)


def test_show_a_model_file(tmp_path):
    path = tmp_path / "decay.toml"
    path.write_text('name = "decay"\nstates = ["u"]\n[parameters]\nk = 0.5\n'
                    '[equations]\nu = "-k*u"\n')
    res = run("show", str(path))
    assert res.exit_code == 0, res.output
    assert "u' = -k*u" in res.output and "divergence (tr J): -k" in res.output


def test_lyapunov_json_sum_rule():
    """Hénon map: λ₁ + λ₂ = ln b exactly (constant Jacobian determinant −b), here to 1e-12."""
    res = run("lyapunov", "henon_map", "--T", "2000", "--json")
    assert res.exit_code == 0, res.output
    out = json.loads(res.output)
    assert sum(out["exponents"]) == pytest.approx(np.log(0.3), abs=1e-12)
    assert out["params"] == {"a": 1.4, "b": 0.3}


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (("lyapunov", "nope"), "unknown model 'nope'"),
        (("lyapunov", "lorenz", "--param", "rho=abc"), "is not a number"),
        (("lyapunov", "lorenz", "--param", "gamma=1"), "unknown parameter"),
        (("lyapunov", "lorenz", "--y0", "1,2"), "3 components"),
        (("lyapunov", "lorenz", "--T", "-1"), "--T"),
        (("lyapunov", "logistic_map", "--param", "r=5"), "outside its range"),
    ],
)
def test_bad_input_exits_2(args, message):
    res = run(*args)
    assert res.exit_code == 2
    assert message in res.output and "Traceback" not in res.output


def test_malformed_model_file_exits_2(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text('name = "x"\nstates = ["u"]\n[equations]\nu = "__import__(\'os\').system(1)"\n')
    res = run("show", str(path))
    assert res.exit_code == 2 and "attribute access" in res.output


def test_diverging_lorenz_stops_at_the_step_limit_with_one_line():
    """Issue "Trust" item 3: at sigma = -100 Lorenz heads for a blow-up with ever smaller
    steps; the run stops at the default step limit (10^7, about a second) with exit 1 and
    one line, instead of grinding through 10^8 steps (52 s)."""
    res = run("lyapunov", "lorenz", "--param", "sigma=-100")
    assert res.exit_code == 1, res.output
    assert res.output.splitlines() == ["Error: Lorenz: failed: maximum number of steps reached"]


@pytest.mark.parametrize("args", [
    ("lyapunov", "lorenz", "--transient", "1e308"),
    ("lyapunov", "lorenz", "--T", "9e8", "--transient", "2e8"),
    ("lyapunov", "henon_map", "--T", "10.5"),
])
def test_spans_refused_at_once(args):
    res = run(*args)
    assert res.exit_code == 2 and res.output.count("Error:") == 1, res.output


def test_lyapunov_k_prints_the_k_largest_without_the_sum_rule():
    """``--k 2`` on Lorenz: two exponents, the largest ≈ 0.9 (Sprott 2003: 0.9056; T = 200 is
    within 0.1), and no Kaplan-Yorke dimension or sum rule claimed for a partial spectrum."""
    res = CliRunner().invoke(main, ["lyapunov", "lorenz", "--T", "200", "--transient", "10",
                                    "--k", "2"])
    assert res.exit_code == 0, res.output
    lam = [float(v) for v in re.findall(r"([-+]\d+\.\d+) ±", res.output)]
    assert len(lam) == 2 and abs(lam[0] - 0.906) < 0.1 and abs(lam[1]) < 0.1
    assert "the 2 largest of 3 exponents" in res.output and "Kaplan-Yorke" not in res.output
