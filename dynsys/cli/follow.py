"""``dynsys follow MODEL``: attractors and their basin fractions followed across a parameter.

Runs :func:`dynsys.analysis.attractors.following.follow` on ``MODEL`` (a catalogue name,
``particle`` included, or a model file, resolved as by ``dynsys classify``) over ``--sweep
NAME=START:STOP:N`` (``N`` values from ``START`` to ``STOP`` inclusive, as ``numpy.linspace``,
followed in that order: ``START > STOP`` follows downward), the other parameters fixed by
``--param NAME=VALUE`` (the grammar of every command, :func:`dynsys.cli.main.sweep_options`;
the older ``--param NAME=START:STOP:N`` and ``--fix NAME=VALUE`` still work, with a
deprecation line on stderr).  The initial conditions are drawn from the model's default box
(:func:`dynsys.cli.classify.default_box`); the particle's attractors get the paper's names.

``--out`` receives the result: NetCDF (``.nc``, the Dataset of
:meth:`~dynsys.analysis.attractors.following.FollowResult.to_xarray`) or JSON (``.json``, the object
printed by ``--json``); it is never replaced without ``--force``.  ``--out`` and ``--plot``
are locked while the command runs (a second run writing either is refused), and a file that
appears at either meanwhile is not replaced (:mod:`dynsys.core.outputs`).  With ``--json`` one
object is printed::

    {"param": NAME, "values": [...],
     "attractors": [{"id": 1, "state": NAME, "basin_fraction": [f or null per value]}, ...]}

``--plot FIG.png`` draws the basin fractions as stacked bands (a figure given as ``--out`` is
refused with the hint to use ``--plot``).  A bar of the values done is shown on stderr when it
is a terminal (``--progress``/``--quiet``: always / never).  Bad input (a malformed range, an
unknown parameter, ``N`` below 2, an existing ``--out``) exits with status 2 and one
``Error:`` line before any work starts.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeVar

import click
import numpy as np

from dynsys.cli.main import SEED, Count, Number, Sweep, output_path, progress_option, sweep_options
from dynsys.core.limits import MAX_ICS, MAX_SPAN
from dynsys.core.outputs import dumps_json, write_atomic

if TYPE_CHECKING:
    from dynsys.core.model import Model

__all__ = ["FIGURE_SUFFIXES", "OUT_SUFFIXES", "follow", "output_options", "write_result"]

#: Accepted ``--out`` suffixes.
OUT_SUFFIXES = (".nc", ".json")
#: Accepted ``--plot`` suffixes.
FIGURE_SUFFIXES = (".png", ".pdf", ".svg")

_F = TypeVar("_F", bound=Callable[..., Any])


def write_result(path: Path, result: Any, payload: dict[str, Any]) -> None:
    """Write ``result`` to ``path``: NetCDF of ``result.to_xarray()`` or the JSON ``payload``,
    through a temporary file renamed over ``path`` (:func:`~dynsys.core.outputs.write_atomic`)."""
    if path.suffix == ".json":
        write_atomic(path, lambda tmp: tmp.write_text(dumps_json(payload), encoding="utf-8"))
    else:
        write_atomic(path, lambda tmp: result.to_xarray().to_netcdf(tmp))


def save_figure(path: Path, ax: Any) -> None:
    """Save the figure of ``ax`` (an axis or an array of axes) to ``path``, atomically."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    fig = np.ravel(ax)[0].figure
    write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=120, bbox_inches="tight"))


def output_options(plot_help: str) -> Callable[[_F], _F]:
    """``--out`` (required), ``--force``, ``--json`` (as ``as_json``) and ``--plot`` (as
    ``figure``, help ``plot_help``)."""
    def decorate(f: _F) -> _F:
        f = click.option("--plot", "figure", type=click.Path(dir_okay=False), default=None,
                         help=plot_help)(f)
        f = click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")(f)
        f = click.option("--force", is_flag=True, help="Replace an existing --out / --plot.")(f)
        return click.option("--out", required=True, type=click.Path(dir_okay=False),
                            help="Output file: .nc (NetCDF) or .json.")(f)
    return decorate


def output_paths(out: str, figure: str | None, force: bool) -> tuple[Path, Path | None]:
    """The checked ``--out`` and ``--plot`` paths (``None`` without ``--plot``), locked until
    the command returns (:func:`~dynsys.cli.main.output_path`)."""
    if Path(out).suffix.lower() in FIGURE_SUFFIXES:
        raise click.BadParameter(f"{out} is a figure, and --out writes the data (.nc or "
                                 f".json): use --plot {out} to draw it", param_hint="--out")
    out_path = output_path(out, force=force, suffixes=OUT_SUFFIXES, lock=True)
    fig_path = None if figure is None else output_path(figure, force=force, what="--plot",
                                                       suffixes=FIGURE_SUFFIXES, lock=True)
    return out_path, fig_path


def check_swept(m: Model, sweep: Sweep, params: dict[str, float], role: str) -> None:
    """The swept parameter must be a parameter of ``m`` and not also fixed; the fixed values
    are checked by ``m.param_vector`` (unknown or out of bounds) before any work."""
    if sweep.name not in m.param_names:
        raise click.BadParameter(f"{m.name!r} has no parameter {sweep.name!r} (parameters: "
                                 f"{', '.join(m.param_names)})", param_hint=sweep.option)
    if sweep.name in params:
        raise click.BadParameter(f"{sweep.name} is the {role} parameter ({sweep.option}): do "
                                 "not also fix it", param_hint="--param")
    m.param_vector(params)


def write_outputs(out_path: Path, fig_path: Path | None, result: Any, payload: dict[str, Any],
                  as_json: bool, lines: Iterable[str]) -> None:
    """:func:`write_result` to ``out_path``, ``result.plot()`` saved to ``fig_path`` if given;
    then ``payload`` printed as one JSON object (``--json``) or else the text ``lines``."""
    write_result(out_path, result, payload)
    if fig_path is not None:
        save_figure(fig_path, result.plot())
    if as_json:
        click.echo(dumps_json(payload))
    else:
        for line in lines:
            click.echo(line)


def json_payload(result: Any) -> dict[str, Any]:
    """The documented JSON object of a
    :class:`~dynsys.analysis.attractors.following.FollowResult`."""
    from dynsys.core.results import jsonable

    return {"param": result.param, "values": jsonable(result.values),
            "attractors": [{"id": t.id, "state": t.name,
                            "basin_fraction": jsonable(list(t.basin_fraction))}
                           for t in result.tracked]}


def _text_line(t: Any) -> str:
    """One tracked attractor as text: ID, name, basin fraction per value (``-``: absent)."""
    fr = ", ".join("-" if f is None else f"{f:.2f}" for f in t.basin_fraction)
    return f"{t.id:3d} {t.name:<20s} {fr}"


@click.command("follow")
@click.argument("model")
@sweep_options("followed", points=True)
@click.option("--ics", "n_ics", type=Count(1, MAX_ICS), default=50, show_default=True,
              help="Fresh seeded initial conditions per value.")
@click.option("--seed", type=SEED, default=0, show_default=True, help="Seed of the ICs.")
@click.option("--transient", type=Number(min=0, min_open=True, limit=MAX_SPAN), default=1000.0,
              show_default=True, help="Transient (iterations for a map).")
@output_options("Draw the basin fractions (stacked bands) to this image.")
@progress_option
def follow(model: str, sweep: Sweep, params: dict[str, float], n_ics: int, seed: int,
           transient: float, out: str, force: bool, as_json: bool,
           figure: str | None) -> None:
    """Follow the attractors of MODEL and their basin fractions across one parameter."""
    from dynsys.analysis.attractors.following import follow as run_follow
    from dynsys.cli.classify import _namer, default_box
    from dynsys.cli.models import require_iterations, resolve_model
    from dynsys.core.progress import task

    out_path, fig_path = output_paths(out, figure, force)
    m = resolve_model(model)
    require_iterations(m, "--transient", transient)
    check_swept(m, sweep, params, "followed")
    values = sweep.values()
    with task(f"follow {sweep.name}", total=values.size, unit="value"):
        result = run_follow(m, sweep.name, values, params=params, n_ics=n_ics, seed=seed,
                            ic_box=default_box(m), transient=transient, namer=_namer(model))
    write_outputs(out_path, fig_path, result, json_payload(result), as_json,
                  map(_text_line, result.tracked))
