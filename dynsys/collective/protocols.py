r"""Protocols: density ramps (compression/expansion) and the Vicsek band collision.

Density ramp
------------
The paper changes the density "by changing the system size" in steps of
:math:`\Delta\rho = 1/1024`, relaxing for a time :math:`T = 4096` after each
step and reporting the mean and standard deviation of :math:`\Phi` over that
interval (the paper's Fig. 9).  :func:`density_ramp` does this for any list of
densities; :func:`ramp` builds the up-then-down list.  Each change rescales the
box and all positions affinely, :math:`\mathbf r \to f\mathbf r` with
:math:`f = (\rho_{\rm old}/\rho_{\rm new})^{1/2}`; velocities and deformations are kept.

Band collision
--------------
For the Vicsek model, :func:`find_bands` locates high-density bands in the
density profile along the long box axis, :func:`reverse_band` reverses the
headings of all particles of one band, and :func:`band_collision` runs the
experiment of the paper's Fig. 2 and records a density kymograph.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from dynsys.core.results import version_attrs

from .box import Box
from .deformable import check_dt
from .observables import profiles, vicsek_observables
from .results import CollectiveResult
from .rng import check_seed
from .simulation import CollectiveModel, State, run_attrs, simulate, state_digest, steps_of
from .state import VicsekState
from .vicsek import Vicsek


def set_density(state: State, rho: float) -> None:
    r"""Rescale ``state``'s box and positions (in place) to number density ``rho``."""
    box, factor = state.box.rescaled(state.n, rho)
    state.r *= factor
    state.box = box


def ramp(rho_start: float, rho_stop: float, step: float = 1.0 / 1024.0) -> np.ndarray:
    r"""Densities from ``rho_start`` to ``rho_stop`` and back, spacing ``step``."""
    if not (math.isfinite(step) and step > 0):
        raise ValueError(f"density 'step' must be finite and > 0; got {step!r}")
    for name, rho in (("rho_start", rho_start), ("rho_stop", rho_stop)):
        if not (math.isfinite(rho) and rho > 0):
            raise ValueError(f"density {name!r} must be finite and > 0; got {rho!r}")
    count = int(round(abs(rho_stop - rho_start) / step))
    up = np.linspace(rho_start, rho_stop, count + 1)
    return np.concatenate([up, up[-2::-1]])


def density_ramp(
    model: CollectiveModel,
    state: State,
    densities: Sequence[float],
    relax_time: float,
    dt: float | None = None,
    seed: int = 0,
    checkpoint: str | os.PathLike | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> CollectiveResult:
    r"""Change the density stage by stage, relaxing ``relax_time`` at each.

    Parameters
    ----------
    model, state
        Model and initial state (advanced in place).
    densities : sequence of float
        Density of each stage (e.g. :func:`ramp`).
    relax_time : float
        Duration :math:`T` of each stage; observables are averaged over it.
    dt, seed
        As in :func:`~dynsys.collective.simulate` (the noise continues across stages).
    checkpoint : path, optional
        Resumable checkpoint (``.npz``) of the ramp (written after every stage; stage
        ``k`` in progress uses ``<path>.stage-<k>.npz``).  It is kept when the ramp is
        finished: remove it once the result is stored, or run the ramp through
        :func:`~dynsys.collective.results.run_to_file`, which does so after a verified
        save.
    progress : callable, optional
        ``progress(stage, n_stages)`` after each stage.

    Returns
    -------
    CollectiveResult
        Around a Dataset over dimension ``stage`` (coordinate ``rho``, and ``direction`` =
        +1 compression, -1 expansion, 0 first stage): ``<obs>_mean`` and ``<obs>_std`` of
        every recorded observable over the stage.
    """
    densities = [float(x) for x in densities]
    if not densities:
        raise ValueError("'densities' must not be empty")
    for rho in densities:
        if not (math.isfinite(rho) and rho > 0):
            raise ValueError(f"every density must be finite and > 0; got {rho!r}")
    step = model.default_dt if dt is None else check_dt(dt)
    steps_of(relax_time, step, "relax_time")
    plan = {"densities": densities, "relax_time": relax_time, "n": state.n,
            "initial": state_digest(state), "attrs": run_attrs(model, check_seed(seed), step)}
    path = Path(checkpoint) if checkpoint is not None else None
    rows: list[dict[str, float]] = []
    if path is not None and path.exists():
        with np.load(path) as data:
            meta = json.loads(str(data["meta"]))
            if meta["plan"] != json.loads(json.dumps(plan)):
                raise ValueError(f"checkpoint {str(path)!r} belongs to a different ramp "
                                 "(model, parameters, seed, dt, initial state or densities "
                                 "differ); remove it or choose another path")
            for name, array in state.arrays().items():
                array[...] = data[f"state_{name}"]
        rows = meta["rows"]
        state.step, state.time, state.box = meta["step"], meta["time"], Box(*meta["box"])
        _stage_checkpoint(path, len(rows) - 1).unlink(missing_ok=True)  # stale if killed
    for stage in range(len(rows), len(densities)):
        set_density(state, densities[stage])
        stage_path = None if path is None else _stage_checkpoint(path, stage)
        ds = simulate(model, state, relax_time, dt=step, seed=seed, checkpoint=stage_path)
        row = {"rho": densities[stage]}
        for name in ds.data_vars:
            if ds[name].dims == ("time",):
                values = ds[name].values[1:]
                row[f"{name}_mean"] = float(values.mean())
                row[f"{name}_std"] = float(values.std())
        rows.append(row)
        if path is not None:
            meta = {"plan": plan, "rows": rows, "step": state.step, "time": state.time,
                    "box": [state.box.lx, state.box.ly]}
            tmp = path.with_name(path.name + ".tmp.npz")
            np.savez(tmp, meta=np.array(json.dumps(meta)),
                     **{f"state_{k}": v for k, v in state.arrays().items()})
            os.replace(tmp, path)
            _stage_checkpoint(path, stage).unlink(missing_ok=True)  # now in the ramp checkpoint
        if progress is not None:
            progress(stage + 1, len(densities))
    rho = np.array(densities)
    direction = np.concatenate([[0.0], np.sign(np.diff(rho))])
    data = {k: ("stage", np.array([row[k] for row in rows])) for k in rows[0] if k != "rho"}
    attrs = {**plan["attrs"], "relax_time": relax_time, "n": state.n, **version_attrs()}
    return CollectiveResult.of(
        xr.Dataset(data, coords={"rho": ("stage", rho), "direction": ("stage", direction)},
                   attrs=attrs), "density ramp")


def _stage_checkpoint(path: Path, stage: int) -> Path:
    """Checkpoint of stage ``stage`` of the ramp checkpointed in ``path``."""
    return path.with_name(f"{path.name}.stage-{stage}.npz")


def find_bands(state: VicsekState, axis: int = 0, bins: int = 128, threshold: float = 1.5,
               min_width: int = 2) -> list[tuple[float, float]]:
    r"""High-density bands along ``axis``: intervals where the density exceeds ``threshold`` x mean.

    The profile is smoothed over three bins; runs of at least ``min_width`` bins
    above the threshold are bands (periodic: a band may wrap around, then
    ``lo > hi``).  Returns the intervals ``(lo, hi)`` in box coordinates.
    """
    centres, density, _ = profiles(state.r, state.v, state.box, bins, axis)
    smooth = (np.roll(density, 1) + density + np.roll(density, -1)) / 3.0
    above = smooth > threshold * density.mean()
    if np.all(above) or not np.any(above):
        return []
    shift = int(np.argmin(above))
    rolled = np.roll(above, -shift)
    width = centres[1] - centres[0]
    bands, start = [], None
    for k, flag in enumerate(np.append(rolled, False)):
        if flag and start is None:
            start = k
        elif not flag and start is not None:
            if k - start >= min_width:
                lo = ((start + shift) % bins) * width
                hi = ((k + shift) % bins) * width
                bands.append((float(lo), float(hi)))
            start = None
    return bands


def reverse_band(state: VicsekState, band: tuple[float, float], axis: int = 0) -> int:
    r"""Reverse the headings (:math:`\vartheta \to \vartheta + \pi`) of the particles in ``band``.

    ``band = (lo, hi)`` along ``axis`` (wrapping if ``lo > hi``).  Returns the number of
    particles reversed.
    """
    x = np.mod(state.r[:, axis], state.box.lengths[axis])
    lo, hi = band
    inside = (x >= lo) & (x < hi) if lo <= hi else (x >= lo) | (x < hi)
    state.theta[inside] += np.pi
    return int(inside.sum())


def band_collision(model: Vicsek, state: VicsekState, t_form: float, t_after: float,
                   seed: int = 0, axis: int = 0, every: float = 10.0, bins: int = 128,
                   threshold: float = 1.5, band_bins: int = 64) -> CollectiveResult:
    r"""The band-collision experiment of the paper's Fig. 2.

    Run for ``t_form`` (bands form from disorder), reverse the headings of the
    particles of the band found first by :func:`find_bands` (if at least two bands
    exist), and run ``t_after`` more.  Returns a Dataset with the density and
    :math:`v_{\rm axis}` kymographs (``density(time, x)``, ``velocity(time, x)``), the polar
    order over time, and in ``attrs`` the bands found before the reversal
    (``bands_before``, JSON; found with :func:`find_bands` at ``threshold`` x mean density
    on ``band_bins`` bins) and the number of reversed particles, as a
    :class:`~dynsys.collective.results.CollectiveResult`.
    """
    dt = model.default_dt
    chunk = max(1, int(round(every / dt)))
    times, dens, vel, phis = [], [], [], []
    reversed_count, bands_before = 0, []

    def run(duration: float) -> None:
        for _ in range(int(round(duration / dt)) // chunk):
            model.advance(state, chunk, dt, seed)
            centres, density, velocity = profiles(state.r, state.v, state.box, bins, axis)
            times.append(state.time)
            dens.append(density)
            vel.append(velocity)
            phis.append(vicsek_observables(state)["phi_v"])

    run(t_form)
    bands_before = find_bands(state, axis, band_bins, threshold)
    if len(bands_before) >= 2:
        reversed_count = reverse_band(state, bands_before[0], axis)
    t_reverse = state.time
    run(t_after)
    centres = profiles(state.r, state.v, state.box, bins, axis)[0]
    attrs: dict[str, Any] = {**run_attrs(model, seed, dt), "t_reverse": t_reverse,
                             "bands_before": json.dumps(bands_before),
                             "reversed_particles": reversed_count, **version_attrs()}
    return CollectiveResult.of(xr.Dataset(
        {"density": (("time", "x"), np.array(dens)), "velocity": (("time", "x"), np.array(vel)),
         "phi_v": ("time", np.array(phis))},
        coords={"time": np.array(times), "x": centres}, attrs=attrs), "band collision")


def band_speed(ds: CollectiveResult | xr.Dataset, t_min: float = -np.inf,
               t_max: float = np.inf) -> float:
    r"""Velocity of the density pattern of a kymograph (``band_collision`` result).

    For consecutive records in ``t_min < t <= t_max``, the shift maximising the periodic
    cross-correlation of the density profiles (mean removed) is divided by the time between
    them; returns the median over pairs (signed, along the kymograph axis).  Resolution: one
    bin per record interval; the pattern must move less than half the box length between
    records.
    """
    t = ds["time"].values
    dens = ds["density"].values
    x = ds["x"].values
    bins, width = len(x), float(x[1] - x[0])
    keep = np.flatnonzero((t > t_min) & (t <= t_max))
    speeds = []
    for a, b in zip(keep[:-1], keep[1:]):
        if b != a + 1:
            continue
        fa = np.fft.rfft(dens[a] - dens[a].mean())
        fb = np.fft.rfft(dens[b] - dens[b].mean())
        corr = np.fft.irfft(np.conj(fa) * fb, bins)
        shift = int(np.argmax(corr))
        shift = shift - bins if shift > bins // 2 else shift
        speeds.append(shift * width / (t[b] - t[a]))
    if not speeds:
        raise ValueError("need at least two consecutive records in (t_min, t_max]")
    return float(np.median(speeds))
