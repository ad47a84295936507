"""The particle's phase diagram: a (γ, b₃) sweep of classifications, and its CLI."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from dynsys.cli import main
from dynsys.core.outputs import OutputLock
from dynsys.core.validate import ModelError
from dynsys.studies.particle import classify_particle, phase_diagram


def test_classify_particle_validates_and_names():
    """(γ, b₃) = (3, 0.5) is the paper's circular state (Fig. 'rotating' (c))."""
    result = classify_particle(gamma=3.0, b3=0.5, n_ics=4)
    assert result.state == "circular"
    with pytest.raises(ModelError, match="unknown parameter"):
        classify_particle(gamma=1.0, nope=2.0)


def test_phase_diagram_resumes_from_store(tmp_path):
    store = tmp_path / "pd.jsonl"
    ds = phase_diagram([1.0, 3.0], [0.5], n_ics=4, store=store)
    assert ds["state"].sel(gamma=1.0, b3=0.5).item() == "revolution_I"
    assert ds["state"].sel(gamma=3.0, b3=0.5).item() == "circular"
    lines = store.read_text()
    again = phase_diagram([1.0, 3.0], [0.5], n_ics=4, store=store)
    assert store.read_text() == lines  # nothing recomputed
    np.testing.assert_array_equal(again["state"].values, ds["state"].values)


def test_cli_writes_netcdf_and_json(tmp_path):
    out = tmp_path / "pd.nc"
    runner = CliRunner()
    res = runner.invoke(main, ["phase-diagram", "--gamma", "3", "--b3", "0.4:0.5:2", "--ics",
                               "3", "--out", str(out), "--json"])
    assert res.exit_code == 0, res.output
    payload = json.loads(res.stdout.strip().splitlines()[-1])
    assert payload["b3"] == [0.4, 0.5] and payload["state"] == [["circular", "circular"]]
    ds = xr.open_dataset(out, engine="scipy")
    assert ds["state"].shape == (1, 2)
    assert (tmp_path / "pd.jsonl").exists()


def test_cli_bad_input_exits_2(tmp_path):
    runner = CliRunner()
    out = str(tmp_path / "x.nc")
    for args in (["--gamma", "1:x:3", "--b3", "0.5"], ["--gamma", "1", "--b3", "0.5",
                                                        "--param", "kappa=-1"],
                 ["--gamma", "1", "--b3", "1,1"]):
        res = runner.invoke(main, ["phase-diagram", *args, "--out", out])
        assert res.exit_code == 2, res.output
        assert "Traceback" not in res.output


def test_api_refuses_bad_arguments_before_any_work(tmp_path):
    store = tmp_path / "s.jsonl"
    for kwargs, message in [({"params": {"gamma": 1.0}}, "gamma is swept"),
                            ({"n_ics": 0}, "initial conditions must be >= 1"),
                            ({"transient": 1e8}, r"transient must be in \(0, 1e\+07\]"),
                            ({"transient": float("nan")}, "transient must be"),
                            ({"params": {"kappa": -1.0}}, "outside its range")]:
        with pytest.raises(ValueError, match=message):
            phase_diagram([1.0], [0.5], store=store, **kwargs)
    with pytest.raises(ModelError, match="'gamma' must be finite"):
        phase_diagram([1.0, float("nan")], [0.5], store=store)
    assert not store.exists()


TINY = ["--gamma", "1:1.5:2", "--b3", "0.5:0.6:2", "--ics", "1", "--transient", "50"]
ONE = ["phase-diagram", "--gamma", "1", "--b3", "0.5", "--ics", "1", "--transient", "50"]


def _dynsys(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    """``python -m dynsys.cli ARGS`` in a fresh process (in ``cwd``, not this checkout)."""
    return subprocess.run([sys.executable, "-m", "dynsys.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=600)


def test_cli_with_two_workers_matches_one_worker(tmp_path):
    """The README's ``--workers 2`` example, tiny: it crashed in fork() (GNU OpenMP)."""
    states = []
    for workers in ("2", "1"):
        out = tmp_path / f"w{workers}.nc"
        res = _dynsys(tmp_path, "phase-diagram", *TINY, "--workers", workers, "--out", str(out))
        assert res.returncode == 0, res.stderr
        assert "Traceback" not in res.stderr
        with xr.open_dataset(out, engine="scipy") as ds:
            assert bool(ds["completed"].all())
            states.append(ds["state"].values.tolist())
    assert states[0] == states[1]


def test_cli_refuses_an_output_another_run_is_writing(tmp_path):
    out = tmp_path / "d.nc"
    with OutputLock(out):
        res = _dynsys(tmp_path, *ONE, "--out", str(out))
    assert res.returncode == 2, res.stderr
    errors = [ln for ln in res.stderr.splitlines() if ln.startswith("Error:")]
    assert len(errors) == 1 and "d.nc.lock" in errors[0] and "another run" in errors[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == []  # no store, no result


def test_cli_never_overwrites_without_force_but_resumes(tmp_path):
    out, store = tmp_path / "d.nc", tmp_path / "d.jsonl"
    runner = CliRunner()
    assert runner.invoke(main, [*ONE, "--out", str(out)]).exit_code == 0
    checkpoint = store.read_text()
    res = runner.invoke(main, [*ONE, "--out", str(out)])  # the same command: a resume
    assert res.exit_code == 0, res.output
    assert store.read_text() == checkpoint  # nothing recomputed
    out.write_text("a user's file\n")  # not this sweep's result
    res = runner.invoke(main, [*ONE, "--out", str(out)])
    assert res.exit_code == 2 and "exists; pass --force" in res.output
    assert out.read_text() == "a user's file\n"
    assert runner.invoke(main, [*ONE, "--out", str(out), "--force"]).exit_code == 0
    with xr.open_dataset(out, engine="scipy") as ds:
        assert ds["state"].item() == "revolution_I"
        assert ds.attrs["sweep_checksum"] == json.loads(checkpoint.splitlines()[0])["checksum"]


def test_cli_writes_the_result_atomically(tmp_path, monkeypatch):
    out = tmp_path / "d.nc"
    runner = CliRunner()
    assert runner.invoke(main, [*ONE, "--out", str(out)]).exit_code == 0
    before = out.read_bytes()

    def disk_full(self, path, **kw):
        Path(path).write_text("half a file")
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(xr.Dataset, "to_netcdf", disk_full)
    res = runner.invoke(main, [*ONE, "--out", str(out)])
    assert res.exit_code == 2 and "No space left on device" in res.output
    assert out.read_bytes() == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.jsonl", "d.nc"]  # no temporary


def test_cli_checks_the_output_before_any_work(tmp_path):
    store = tmp_path / "s.jsonl"
    res = CliRunner().invoke(main, [*ONE, "--out", "/proc/dynsys-test/d.nc", "--store",
                                    str(store)])
    assert res.exit_code == 2 and "cannot create folder" in res.output
    assert not store.exists()


@pytest.mark.parametrize("store", ["sub/../d.nc", "link.jsonl"])
def test_cli_refuses_a_store_that_is_the_output(tmp_path, store):
    (tmp_path / "sub").mkdir()
    (tmp_path / "link.jsonl").symlink_to(tmp_path / "d.nc")
    res = CliRunner().invoke(main, [*ONE, "--out", str(tmp_path / "d.nc"), "--store",
                                    str(tmp_path / store)])
    assert res.exit_code == 2 and "same file as --out" in res.output
    assert not (tmp_path / "d.nc").exists()


# ------------------------------------------------------------------ the picture and its lines

V_ZERO = {"motionless", "spinning"}
SLOW = 0.02


def _analytic_region(gamma: float, b3: float) -> str:
    """Region of (γ, b₃) by the closed forms (phase_boundaries): v ≠ 0 beyond γ_v(b₃), else
    spinning above b₃ = κ/ζ and motionless below."""
    from dynsys.models.particle.states import phase_boundaries

    lines = phase_boundaries(b3=b3)
    if gamma > lines["gamma_v"]:
        return "moving"
    return "spinning" if b3 > lines["b3_spinning"] else "motionless"


def test_numerical_boundaries_match_the_analytic_lines_to_the_grid_resolution():
    """An 8 × 8 diagram across the broken line (b₃ = κ/ζ = 0.25) and the thin solid line
    (γ_v = 0 for b₃ < 0.375, −√D above: −0.204 at b₃ = 0.45, −0.354 at b₃ = 0.75): along every
    column the classified region changes exactly once, between the two grid points that
    bracket the closed-form line, and a strip across γ_ω = 2.25 finds the circular state
    (ω = 0) only beyond the dotted line. The grids avoid the lines themselves (critical
    slowing down there makes any finite transient ambiguous)."""
    from dynsys.models.particle.states import phase_boundaries

    gamma, b3 = np.linspace(-0.45, 0.25, 8), np.linspace(0.1, 0.8, 8)
    ds = phase_diagram(gamma, b3, n_ics=2, seed=0)
    num = np.vectorize(lambda s: s if s in V_ZERO else "moving")(ds["state"].values)
    ana = np.array([[_analytic_region(g, b) for b in b3] for g in gamma])
    assert {"motionless", "spinning", "moving"} <= set(num.ravel())
    for j, b in enumerate(b3):  # along γ: v = 0 up to the line, v ≠ 0 after it
        moving = num[:, j] == "moving"
        first = int(np.argmax(moving))
        assert moving.any() and not moving[:first].any() and moving[first:].all(), (b, num[:, j])
        g_v = phase_boundaries(b3=b)["gamma_v"]
        # to the grid resolution: the line lies between the last v = 0 point and the first
        # v != 0 one, up to SLOW: within |γ − γ_v| < SLOW a small v grows or decays at a rate
        # below SLOW and does not cross the namer's 1e-6 in the 1000-unit transient
        # (ln(1e6)/1000 = 0.014); at b₃ = 0.5 the line is on a grid point, γ_v = −0.25
        assert gamma[first - 1] - SLOW < g_v < gamma[first] + SLOW, (b, g_v, gamma[first])
    g_v = np.array([phase_boundaries(b3=b)["gamma_v"] for b in b3])
    for i, g in enumerate(gamma):  # along b₃ inside v = 0: motionless below 0.25, spinning above
        still = (ana[i] != "moving") & (np.abs(g - g_v) > SLOW)
        assert (num[i][still] == ana[i][still]).all(), (g, num[i], ana[i])
    strip = phase_diagram(np.linspace(1.9, 2.6, 8), [0.3, 0.6], n_ics=2, seed=0)
    circular = np.vectorize(lambda s: "circular" in s.split("+"))(strip["states"].values)
    beyond = strip["gamma"].values > 2.25
    np.testing.assert_array_equal(circular, np.repeat(beyond[:, None], 2, axis=1))


def test_boundary_lines_are_the_closed_forms():
    """The paper's values (notes/issue-2-particle.md, from the closed forms): b₃ = κ/ζ = 0.25,
    γ_v = 0 below b₃ = 0.375 and −0.25 at b₃ = 0.5, γ_ω = 2.25; with ζ = 4, κ/ζ = 0.125."""
    from dynsys.studies.particle.diagram import boundary_lines

    lines = boundary_lines((-0.5, 3.0), (0.0, 1.2), n=13)  # b3 = 0, 0.1, ..., 1.2 (+ 0.25)
    gs, bs = lines["motionless_spinning"]
    np.testing.assert_allclose(bs, 0.25)
    np.testing.assert_allclose(gs, [-0.5, 0.0], atol=1e-12)
    gv, bv = lines["v_onset"]
    np.testing.assert_allclose(gv[bv < 0.375], 0.0, atol=1e-12)
    np.testing.assert_allclose(gv[np.isclose(bv, 0.5)], -0.25, rtol=1e-9)
    np.testing.assert_allclose(lines["omega_unstable"][0], 2.25)
    assert "omega_unstable" not in boundary_lines((-0.5, 2.0), (0.0, 1.2))
    other = boundary_lines((-0.5, 3.0), (0.0, 1.2), {"zeta": 4.0})
    np.testing.assert_allclose(other["motionless_spinning"][1], 0.125)


class _Curve:
    """Stands in for a continued fold/Hopf curve: anything with ``overlay(ax, x=, y=)``."""

    def __init__(self):
        self.calls = []

    def overlay(self, ax, *, x, y):
        self.calls.append((x, y))
        ax.plot([0.5, 1.5], [0.3, 0.9], gid="fold")


def test_plot_colours_states_splits_coexistence_and_draws_the_lines():
    """2 × 3 cells: one with two coexisting states is split in two stripes of their colours,
    one not computed is blank; the lines and the branch hook are drawn on top."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import to_rgba

    from dynsys.studies.particle.diagram import (
        STATE_COLOURS,
        boundary_lines,
        plot_phase_diagram,
        state_colour,
    )

    state = np.array([["motionless", "spinning", "revolution_II"],
                      ["revolution_I", "circular", ""]], dtype=object)
    states = np.array([["motionless", "spinning", "revolution_II"],
                       ["revolution_I+revolution_II", "circular+periodic_3", ""]], dtype=object)
    ds = xr.Dataset({"state": (("gamma", "b3"), state), "states": (("gamma", "b3"), states),
                     "completed": (("gamma", "b3"), states != "")},
                    coords={"gamma": [-0.4, 2.4], "b3": [0.1, 0.5, 0.9]},
                    attrs={"fixed": json.dumps({"n_ics": 2, "transient": 10.0})})
    curve = _Curve()
    ax = plot_phase_diagram(ds, branches=[curve])
    cells = next(c for c in ax.collections if c.get_gid() == "states")
    faces = [tuple(f) for f in cells.get_facecolors()]
    expected = ["motionless", "spinning", "revolution_II", "revolution_I", "revolution_II",
                "circular", "periodic_3"]  # C order of the cells, split ones as two stripes
    assert faces == [to_rgba(state_colour(s)) for s in expected]
    assert state_colour("circular") == STATE_COLOURS["circular"]
    assert len({state_colour(s) for s in [*STATE_COLOURS, "periodic_3"]}) == len(STATE_COLOURS) + 1
    lines = {ln.get_gid(): ln for ln in ax.get_lines()}
    assert curve.calls == [("gamma", "b3")] and "fold" in lines
    window = boundary_lines(ax.get_xlim(), ax.get_ylim())
    assert set(window) == {"motionless_spinning", "v_onset", "omega_unstable"}
    for name, (gs, bs) in window.items():
        np.testing.assert_array_equal(lines[name].get_xdata(), gs)
        np.testing.assert_array_equal(lines[name].get_ydata(), bs)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels[:6] == ["motionless", "spinning", "circular", "revolution I", "revolution II",
                          "periodic 3"]  # the paper's states in order, then periodic windows
    assert any("split cell" in t for t in labels)
    plt.close("all")


def test_cli_plot_zarr_store_quiet_and_progress(tmp_path):
    """--plot writes the figure and is not overwritten without --force; a .zarr store is a
    tile store; --quiet prints no bar, --progress prints one with the tiles done."""
    out, fig, store = tmp_path / "d.nc", tmp_path / "d.png", tmp_path / "d.zarr"
    args = [*TINY, "--out", str(out), "--store", str(store), "--tile", "1", "--plot", str(fig)]
    runner = CliRunner()
    res = runner.invoke(main, ["phase-diagram", *args, "--progress"])
    assert res.exit_code == 0, res.output
    assert "4/4" in res.stderr and "tile" in res.stderr
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(p.name for p in (store / "tiles").iterdir() if p.is_dir()) == [
        "0.0", "0.1", "1.0", "1.1"]
    res = runner.invoke(main, ["phase-diagram", *args, "--quiet"])  # resume, but the plot exists
    assert res.exit_code == 2 and "--plot" in res.output and "exists; pass --force" in res.output
    res = runner.invoke(main, ["phase-diagram", *args, "--quiet", "--force"])
    assert res.exit_code == 0 and res.stderr == ""
    with xr.open_dataset(out, engine="scipy") as ds:
        assert ds.attrs["tile"] == "[1, 1]" and bool(ds["completed"].all())


@pytest.mark.parametrize(("extra", "message"), [
    (["--tile", "2"], "needs a tile store"),
    (["--scheduler", "nonsense://x"], "unknown address scheme"),
    (["--scheduler", "tcp://127.0.0.1:1", "--workers", "2"], "not both"),
    (["--plot", "fig.jpg"], "must end in .png or .pdf or .svg"),
])
def test_cli_refuses_bad_new_options_before_work(tmp_path, extra, message):
    res = CliRunner().invoke(main, [*ONE, "--out", str(tmp_path / "d.nc"), *extra])
    assert res.exit_code == 2 and message in res.output, res.output
    assert "Traceback" not in res.output
    assert list(tmp_path.iterdir()) == []


def test_plot_draws_a_continued_two_parameter_curve_given_as_a_branch():
    """A fold curve continued in (b₃, γ) — parameter order swapped on purpose — is drawn in the
    diagram's (γ, b₃) axes through dynsys.analysis.continuation.branch.overlay."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from dynsys.analysis.continuation.branch import Branch
    from dynsys.studies.particle.diagram import plot_phase_diagram

    fold = Branch(
        kind="fold", system_kind="ode", parameter="b3", parameter2="gamma",
        state_names=("X", "Y", "v", "omega"), param_values=np.array([0.3, 0.5, 0.7]),
        param2_values=np.array([1.0, 1.25, 1.5]), states=np.zeros((3, 4)),
        stable=np.ones(3, bool), eigenvalues=np.zeros((3, 4), complex))
    ds = xr.Dataset({"state": (("gamma", "b3"), np.full((2, 2), "circular", dtype=object))},
                    coords={"gamma": [1.0, 2.0], "b3": [0.2, 0.6]})
    ax = plot_phase_diagram(ds, branches=[fold], boundaries=False)
    (line,) = ax.get_lines()
    np.testing.assert_array_equal(line.get_xdata(), [1.0, 1.25, 1.5])  # γ across
    np.testing.assert_array_equal(line.get_ydata(), [0.3, 0.5, 0.7])  # b₃ up
    plt.close("all")
