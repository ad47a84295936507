"""CLI exit codes and JSON; density ramps; result files; pictures."""

from __future__ import annotations

import json

import matplotlib
import numpy as np
import pytest
from click.testing import CliRunner

from dynsys.cli import main
from dynsys.collective import ModelI, ModelII, Vicsek, band_collision, density_ramp, load, simulate
from dynsys.collective.protocols import ramp, set_density
from dynsys.collective.results import save, state_from_dataset

matplotlib.use("Agg")


def run_cli(*args):
    """``dynsys collective ARGS`` (through the group, which reports bad input: exit 2)."""
    return CliRunner().invoke(main, ["collective", *map(str, args)])


def test_cli_json_and_output(tmp_path):
    out = tmp_path / "run.nc"
    result = run_cli("model1", "--n", "64", "--rho", "0.1", "--t", "0.5", "--seed", "3",
                     "--param", "Q=40", "--out", str(out), "--json")
    assert result.exit_code == 0, result.output
    payload = json.loads(result.stdout.strip().splitlines()[-1])
    assert set(payload) >= {"phi", "phi_v", "kinetic_energy", "params"}
    assert payload["params"]["Q"] == 40.0
    ds = load(out)
    assert ds.attrs["param_Q"] == 40.0 and ds.attrs["seed"] == 3
    assert payload["phi_v"] == pytest.approx(float(ds["phi_v"][-1]))
    assert not (tmp_path / "run.nc.checkpoint.npz").exists()


@pytest.mark.parametrize("args, message", [
    (["model1", "--n", "0", "--rho", "0.1", "--t", "1"], "'--n'"),
    (["model1", "--n", "10", "--rho", "-0.1", "--t", "1"], "'--rho'"),
    (["model2", "--n", "10", "--rho", "0.1", "--t", "1", "--param", "nope=1"], "'nope'"),
    (["model2", "--n", "10", "--rho", "0.1", "--t", "1", "--param", "mu"], "NAME=VALUE"),
    (["model1", "--n", "10", "--rho", "0.1", "--t", "1", "--eta", "nan"], "'--eta'"),
    (["model1", "--n", "10", "--rho", "0.1", "--t", "1", "--param", "noise=x"], "'noise'"),
    (["model3", "--n", "10", "--rho", "0.1", "--t", "1"], "model3"),
])
def test_cli_bad_input_exits_2(tmp_path, args, message):
    result = run_cli(*args, "--out", str(tmp_path / "x.nc"))
    assert result.exit_code == 2
    assert message in result.output and "Traceback" not in result.output


def test_cli_resumes_from_checkpoint(tmp_path):
    """A checkpoint left by an interrupted run is picked up (and removed on completion)."""
    out = tmp_path / "v.nc"
    args = ["vicsek", "--n", "200", "--rho", "1", "--t", "20", "--seed", "2"]
    assert run_cli(*args, "--out", tmp_path / "reference.nc").exit_code == 0
    reference = load(tmp_path / "reference.nc")
    model = Vicsek()
    state = model.random_state(200, 1.0, 2)

    def stop(done, total):
        if done >= 10:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        simulate(model, state, 20.0, seed=2, frame_every=1.0,
                 checkpoint=tmp_path / "v.nc.checkpoint.npz", checkpoint_every=0.0,
                 progress=stop)
    result = run_cli(*args, "--out", out)
    assert result.exit_code == 0 and "resuming" in result.output
    assert np.array_equal(load(out)["theta"].values, reference["theta"].values)
    assert not (tmp_path / "v.nc.checkpoint.npz").exists()


def test_density_ramp_and_resume(tmp_path):
    model = ModelI(eta=0.1)
    densities = ramp(0.1, 0.12, step=0.01)
    np.testing.assert_allclose(densities, [0.1, 0.11, 0.12, 0.11, 0.1])
    state = model.random_state(64, 0.1, 1)
    full = density_ramp(model, state, densities, relax_time=0.5, seed=4)
    assert full.sizes["stage"] == 5 and list(full["direction"].values) == [0, 1, 1, -1, -1]
    assert state.density == pytest.approx(0.1)
    assert {"phi_mean", "phi_std", "kinetic_energy_mean"} <= set(full.data_vars)

    def stop(stage, total):
        if stage == 2:
            raise KeyboardInterrupt

    ckpt = tmp_path / "ramp.npz"
    with pytest.raises(KeyboardInterrupt):
        density_ramp(model, model.random_state(64, 0.1, 1), densities, 0.5, seed=4,
                     checkpoint=ckpt, progress=stop)
    with pytest.raises(ValueError, match="different ramp"):
        density_ramp(model, model.random_state(64, 0.1, 1), densities, 0.5, seed=5,
                     checkpoint=ckpt)
    stale = tmp_path / "ramp.npz.stage-1.npz"  # as if killed before removing it
    stale.write_bytes(b"")
    resumed = density_ramp(model, model.random_state(64, 0.1, 1), densities, 0.5, seed=4,
                           checkpoint=ckpt)
    assert np.array_equal(resumed["phi_mean"].values, full["phi_mean"].values)
    assert [p.name for p in tmp_path.iterdir()] == ["ramp.npz"]  # kept until stored


def test_set_density_rescales_positions():
    model = ModelII()
    state = model.random_state(100, 0.14, 0)
    r0 = state.r.copy()
    set_density(state, 0.56)
    assert state.density == pytest.approx(0.56)
    np.testing.assert_allclose(state.r, 0.5 * r0)


def test_results_round_trip_and_pictures(tmp_path):
    """Saved and loaded results are identical; the pictures show the loaded data.

    Snapshot: one ellipse per particle at its position folded into the box, coloured by the
    long-axis angle theta = atan2(S_xy, S_xx) / 2 mod pi, and one velocity bar of length 1/2
    per particle; order plot: phi and phi_v against time; movie: one GIF frame per frame.
    Positions and colours to 1e-12 (an np.mod and an arctan2 of O(10) numbers), the bars to
    1e-12 (a normalisation); the line data exactly (passed unchanged).
    """
    from PIL import Image

    from dynsys.collective import plotting

    model = ModelII()
    ds = simulate(model, model.random_state(60, 0.14, 0), 1.0, seed=1, frame_every=0.5)
    path = save(ds, tmp_path / "m2.nc")
    back = load(path)
    assert np.array_equal(back["S"].values, ds["S"].values)
    state = state_from_dataset(back)
    assert state.n == 60 and state.step == 100
    ax = plotting.plot_snapshot(back, velocity_bars=True)
    assert len(ax.collections) == 2 and ax.get_title() == "model2  t = 1"
    ellipses, bars = ax.collections
    lengths = [float(back["box_lx"][-1]), float(back["box_ly"][-1])]
    r, v, S = (back[name].values[-1] for name in ("r", "v", "S"))
    np.testing.assert_allclose(ellipses.get_offsets(), np.mod(r, lengths), rtol=0, atol=1e-12)
    np.testing.assert_allclose(ellipses.get_array(),
                               np.mod(0.5 * np.arctan2(S[:, 1], S[:, 0]), np.pi), atol=1e-12)
    assert bars.N == 60
    bar = 0.5 * v / np.linalg.norm(v, axis=1)[:, None]
    np.testing.assert_allclose(np.column_stack([bars.U, bars.V]), bar, rtol=0, atol=1e-12)
    ax = plotting.plot_order(back)
    assert [line.get_label() for line in ax.get_lines()] == ["phi", "phi_v"]
    for line in ax.get_lines():
        np.testing.assert_array_equal(line.get_xdata(), back["time"].values)
        np.testing.assert_array_equal(line.get_ydata(), back[line.get_label()].values)
    movie = plotting.animate(back, tmp_path / "m2.gif", fps=2)
    assert str(movie).endswith(".gif")
    with Image.open(tmp_path / "m2.gif") as gif:
        assert gif.n_frames == back.sizes["frame"] == 3
    matplotlib.pyplot.close("all")


def test_band_collision_runs_and_records():
    model = Vicsek(eta=0.1)
    state = model.random_state(800, 2.0, 0, aspect=8.0)
    ds = band_collision(model, state, t_form=20.0, t_after=20.0, seed=1, every=5.0, bins=32)
    assert ds["density"].shape == (8, 32)
    np.testing.assert_allclose(ds["density"].mean("x"), 2.0, rtol=1e-12)
    assert ds.attrs["t_reverse"] == 20.0
