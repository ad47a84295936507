"""``dynsys collective``: run model I, model II or the Vicsek model from the command line.

Example::

    dynsys collective model1 --n 512 --rho 0.0625 --eta 0.6 --t 2000 --seed 1 \\
        --out run.nc --json

writes the observables and snapshots (NetCDF, or Zarr for ``*.zarr``), reports
progress on stderr, and with ``--json`` prints the final order parameters and kinetic
energy as one JSON object.  ``--number-fluctuations`` adds the giant-number-fluctuation
exponent of the frames of the second half of the run
(:func:`dynsys.collective.fluctuations.result_fluctuations`): ``zeta``, ``zeta_error``
(bootstrap over those frames), ``zeta_block_error`` (batch means over 4 blocks of them, the
error to quote when it is the larger: the frames are then correlated) and the curve,
``number_fluctuations``.  Every value is
checked before any work starts (and before any file or folder is created); invalid input
exits with status 2 and a one-line message (through the ``dynsys`` group), a diverging run
with status 1.

Outputs are never lost or clobbered (:func:`dynsys.collective.results.run_to_file`):
an existing ``--out`` is only replaced with ``--force``; a checkpoint
``<out>.checkpoint.npz`` is kept while running and until the output has been written
and read back, so the same command run again after an interruption or a failed write
resumes from it; the same command run again after it finished reports the existing
result instead of recomputing it; and a second run writing the same ``--out`` at the
same time is refused.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

import click

from dynsys.cli.main import SEED, Count, Number, assignments, merge_params
from dynsys.core.limits import MAX_PARTICLES, MAX_RESULT_BYTES
from dynsys.core.outputs import dumps_json

if TYPE_CHECKING:
    from dynsys.collective.results import CollectiveResult

__all__ = ["MAX_FRAMES", "MAX_SPECIES", "MODEL_NAMES", "collective"]

#: The models of :data:`dynsys.collective.MODELS`, named here so that ``--help`` imports
#: no simulation code (a test checks the two agree).
MODEL_NAMES = ("model1", "model2", "vicsek")

#: Largest ``--frames`` (the memory of all frames is limited separately, by
#: :data:`dynsys.collective.simulation.MAX_RESULT_BYTES`).
MAX_FRAMES = 100_000
#: Largest ``--species``: every species adds an observable, measured in O(N) per record.
MAX_SPECIES = 64

def _param_values(ctx: click.Context, param: click.Parameter,
                  values: tuple[str, ...]) -> dict[str, float | str]:
    """click callback of ``--param NAME=VALUE``: numbers and, for choice parameters, words.

    Numbers pass :func:`dynsys.cli.main.assignments` (finite, within the CLI limit); a name
    given twice is refused; unknown names are refused by the model.
    """
    from dynsys.collective import MODELS

    # parameters whose values are words (noise=ito, core=wca), in any model
    choices = {name for cls in MODELS.values() for name in cls.choice_names()}
    words = [item for item in values if item.partition("=")[0].strip() in choices]
    out: dict[str, float | str] = dict(
        assignments(ctx, param, tuple(item for item in values if item not in words)))
    for item in words:
        name, _, value = (part.strip() for part in item.partition("="))
        if name in out:
            raise click.BadParameter(f"{name} is given twice", ctx, param)
        out[name] = value
    return out


def _progress_printer() -> Callable[[int, int], None]:
    """A ``progress(done, total)`` callback printing every 5% on stderr."""
    last = [-1]

    def progress(done: int, total: int) -> None:
        percent = 100 * done // max(total, 1)
        if percent // 5 != last[0]:
            last[0] = percent // 5
            click.echo(f"\rprogress {percent:3d}%", err=True, nl=percent == 100)

    return progress


def _final_order(instance: Any, ds: CollectiveResult) -> tuple[float, float]:
    """Nematic order and kinetic energy of the final frame of a result."""
    import numpy as np

    from dynsys.collective.observables import nematic_order
    from dynsys.collective.vicsek import Vicsek

    if isinstance(instance, Vicsek):
        heading = np.exp(2j * ds["theta"].values[-1])
        return (nematic_order(np.column_stack([heading.real, heading.imag])),
                0.5 * instance.v0**2)
    return float(ds["phi"][-1]), float(ds["kinetic_energy"][-1])


@click.command("collective")
@click.argument("model", type=click.Choice(MODEL_NAMES))
@click.option("--n", "n", type=Count(1, MAX_PARTICLES), required=True,
              help="Number of particles.")
@click.option("--rho", type=Number(min=0, min_open=True), required=True,
              help="Number density N / (Lx Ly).")
@click.option("--eta", type=Number(min=0), default=None,
              help="Noise strength (model default if unset).")
@click.option("--param", "params", multiple=True, callback=_param_values, metavar="NAME=VALUE",
              help="Set a model parameter (repeatable), e.g. --param Q=50 --param noise=ito.")
@click.option("--t", "t", type=Number(min=0, min_open=True), required=True,
              help="Duration (> 0, a whole number of time steps).")
@click.option("--dt", type=Number(min=0, min_open=True), default=None,
              help="Time step (0.01; Vicsek 1).")
@click.option("--seed", type=SEED, default=0, show_default=True,
              help="Seed (initial state, noise).")
@click.option("--aspect", type=Number(min=0, min_open=True), default=1.0, show_default=True,
              help="Box aspect Lx/Ly.")
@click.option("--species", type=Count(1, MAX_SPECIES), default=None,
              help=f"Vicsek species (1; vicsek only; at most {MAX_SPECIES}).")
@click.option("--frames", type=Count(1, MAX_FRAMES), default=20, show_default=True,
              help="Snapshots saved (frames and records of a run: at most "
                   f"{MAX_RESULT_BYTES / 2**30:g} GiB).")
@click.option("--out", required=True, help="Output file (.nc NetCDF, .zarr Zarr).")
@click.option("--force", is_flag=True,
              help="Replace an existing --out (recompute even if it holds this run).")
@click.option("--json", "as_json", is_flag=True, help="Print final results as JSON on stdout.")
@click.option("--number-fluctuations", "fluctuations", is_flag=True,
              help="Measure Delta N ~ <N>^zeta over the frames of the second half of the run "
                   "(JSON: zeta, zeta_error).")
def collective(model: str, n: int, rho: float, eta: float | None, params: dict[str, float | str],
               t: float, dt: float | None, seed: int, aspect: float, species: int | None,
               frames: int, out: str, force: bool, as_json: bool, fluctuations: bool) -> None:
    """Simulate MODEL (model1, model2 or vicsek) and write the trajectory and observables.

    An existing --out is never replaced without --force.  While running,
    OUT.checkpoint.npz is kept (until OUT is written and read back): the same command
    run again after an interruption or a failed write resumes from it.  Run again after
    it finished, the command finds the complete result in OUT, does not recompute it,
    and reports it (exit 0; --force recomputes).  A second run writing the same OUT at
    the same time is refused.
    """
    from dynsys.collective import MODELS
    from dynsys.collective.deformable import SimulationDiverged
    from dynsys.collective.results import run_to_file
    from dynsys.collective.simulation import plan_digest, run_plan, simulate
    from dynsys.collective.vicsek import Vicsek

    model_cls = MODELS[model]
    instance = model_cls.from_mapping(merge_params({"eta": eta}, params))
    if model_cls is Vicsek:
        state = instance.random_state(n, rho, seed, aspect, species or 1)
    elif species is not None:
        raise click.BadParameter("applies to the vicsek model only", param_hint="--species")
    else:
        state = instance.random_state(n, rho, seed, aspect)
    if fluctuations:
        _check_fluctuations(state)
    options = {"dt": dt, "seed": seed, "frame_every": t / frames}
    digest = plan_digest(run_plan(instance, state, t, **options))

    def run(checkpoint: Path) -> CollectiveResult:
        return simulate(instance, state, t, **options, checkpoint=checkpoint,
                        checkpoint_every=30.0, progress=_progress_printer())

    try:
        ds = run_to_file(out, run, force=force, digest=digest, what="--out",
                         report=lambda text: click.echo(text, err=True))
    except SimulationDiverged as exc:
        raise click.ClickException(str(exc)) from None
    scaling = None
    if fluctuations:
        from dynsys.collective.fluctuations import result_fluctuations

        scaling = result_fluctuations(ds, seed=seed)
    if as_json:
        phi, energy = _final_order(instance, ds)
        result = {"model": model, "n": n, "rho": rho, "t": t, "seed": seed,
                  "params": instance.to_dict(), "phi": phi, "phi_v": float(ds["phi_v"][-1]),
                  "kinetic_energy": energy, "out": out}
        if scaling is not None:
            curve = scaling.to_dict()
            result.update(zeta=scaling.zeta, zeta_error=scaling.zeta_error,
                          zeta_block_error=curve["zeta_block_error"],
                          number_fluctuations=curve)
        click.echo(dumps_json(result))
    elif scaling is not None:
        blocks = ("" if math.isnan(scaling.zeta_block_error)
                  else f"; +- {scaling.zeta_block_error:.4f} over blocks of snapshots")
        click.echo(f"zeta = {scaling.zeta:.4f} +- {scaling.zeta_error:.4f} "
                   f"({scaling.error_method}, {scaling.snapshots} snapshots{blocks})")


def _check_fluctuations(state: Any) -> None:
    """Refuse ``--number-fluctuations`` before any work if its default fit would be empty."""
    from dynsys.collective.fluctuations import plan_sizes

    side, fitted = plan_sizes(state.box, state.n)
    if fitted.sum() < 2:
        raise click.BadParameter(
            f"{state.n} particles give {int(fitted.sum())} box sizes with <N> >= 10 and at "
            "most 1/16 of the box (two are needed): use more particles",
            param_hint="--number-fluctuations")
