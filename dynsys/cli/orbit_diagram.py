"""``dynsys orbit-diagram MODEL``: orbit diagram, largest exponent and bifurcations.

Runs :func:`dynsys.analysis.attractors.orbit_diagram.orbit_diagram` on ``MODEL`` (catalogue name or
model file) over ``--sweep NAME=START:STOP:N`` (``START < STOP``), the other parameters fixed by
``--param NAME=VALUE`` (the grammar of every command, :func:`dynsys.cli.main.sweep_options`;
the older ``--param NAME=START:STOP:N`` and ``--fix NAME=VALUE`` still work, with a
deprecation line on stderr).  A map is iterated directly; a flow through its Poincaré map on
``--section STATE=VALUE[:DIR]`` (the hyperplane ``STATE = VALUE`` crossed upwards, ``DIR``
``+`` or ``-``; default: the principal section through the attractor at the first value,
:func:`~dynsys.analysis.orbits.poincare.principal_section`).  The initial state is the model's
reference state (else the centre of its default box).

:math:`\\lambda_1` is per iterate of the map: per iterate for a map, per return to the section
for a flow (not per unit time, the unit of ``dynsys lyapunov`` and ``dynsys classify`` on a
flow); the unit is ``lyapunov_unit`` in the JSON, the ``units`` of ``lambda1`` in the NetCDF,
the first line of the text output and the axis label of ``--plot``.

``--out`` receives NetCDF (``.nc``,
:meth:`~dynsys.analysis.attractors.orbit_diagram.OrbitDiagram.to_xarray`)
or JSON (``.json``); never replaced without ``--force``, locked while the command runs (as for
``dynsys follow``); a figure given as ``--out`` is refused with the hint to use ``--plot``.
``--json`` prints ``{"param", "values", "lyapunov", "lyapunov_unit", "period",
"bifurcations": [{"kind", "value", "bracket", "period_before", "period_after", "method"},
...]}``.  ``--plot FIG.png`` draws the diagram with :math:`\\lambda_1` in a panel below.  The
batched run is announced by stage lines on stderr when it is a terminal
(``--progress``/``--quiet``: always / never).  Bad input exits with status 2 and one
``Error:`` line.
"""

from __future__ import annotations

from typing import Any

import click
import numpy as np

from dynsys.cli.follow import check_swept, output_options, output_paths, write_outputs
from dynsys.cli.main import Count, Number, Sweep, progress_option, sweep_options

__all__ = ["orbit_diagram"]


def _section(ctx: click.Context, param: click.Parameter, value: str | None) -> Any:
    """``STATE=VALUE[:DIR]`` as ``(state, value, direction)``."""
    if value is None:
        return None
    name, sep, spec = value.partition("=")
    offset, _, direction = spec.partition(":")
    if not sep or not name.strip():
        raise click.BadParameter(f"expected STATE=VALUE[:DIR], got {value!r}", ctx, param)
    if direction not in ("", "+", "-", "+1", "-1"):
        raise click.BadParameter(f"{value!r}: DIR must be + or -", ctx, param)
    return name.strip(), Number().convert(offset, param, ctx), -1 if direction.startswith(
        "-") else 1


def payload(od: Any) -> dict[str, Any]:
    """The documented JSON object of an orbit diagram."""
    from dynsys.core.results import jsonable

    return {"param": od.parameter, "values": jsonable(od.values),
            "lyapunov": jsonable(od.lyapunov), "lyapunov_unit": od.lyapunov_unit,
            "period": jsonable(od.period),
            "bifurcations": [{k: v for k, v in jsonable(b).items() if k != "state"}
                             for b in od.bifurcations]}


@click.command("orbit-diagram")
@click.argument("model")
@sweep_options("swept", points=True)
@click.option("--section", callback=_section, default=None, metavar="STATE=VALUE[:DIR]",
              help="Flows: the Poincaré section (default: principal section).")
@click.option("--transient", "n_transient", type=Count(0, 10**8), default=500,
              show_default=True, help="Iterates (returns) discarded.")
@click.option("--keep", "n_keep", type=Count(1, 10**6), default=200, show_default=True,
              help="Iterates (returns) kept.")
@click.option("--coordinate", default=None, help="State recorded (default: the first).")
@output_options("Draw the diagram and lambda_1 to this image.")
@progress_option
def orbit_diagram(model: str, sweep: Sweep, params: dict[str, float],
                  section: tuple[str, float, int] | None, n_transient: int, n_keep: int,
                  coordinate: str | None, out: str, force: bool, as_json: bool,
                  figure: str | None) -> None:
    """Orbit diagram of MODEL over one parameter, with lambda_1 and the bifurcations found."""
    from dynsys.analysis.attractors.orbit_diagram import orbit_diagram as run
    from dynsys.analysis.orbits.poincare import principal_section
    from dynsys.cli.classify import default_box
    from dynsys.cli.models import resolve_model
    from dynsys.core.progress import stage
    from dynsys.integration.drivers import integrate
    from dynsys.integration.events import Hyperplane

    out_path, fig_path = output_paths(out, figure, force)
    name = sweep.name
    m = resolve_model(model)
    check_swept(m, sweep, params, "swept")
    if sweep.start > sweep.stop:
        raise click.BadParameter(f"{name}={sweep.start:g}:{sweep.stop:g}:{sweep.n}: the "
                                 "bifurcation search runs upward: give START < STOP",
                                 param_hint=sweep.option)
    values = sweep.values()
    if m.kind == "map" and section is not None:
        raise click.BadParameter(f"{m.name!r} is a map: no section", param_hint="'--section'")
    if coordinate is not None and coordinate not in m.state_names:
        raise click.BadParameter(f"unknown state {coordinate!r}; states: "
                                 f"{', '.join(m.state_names)}", param_hint="'--coordinate'")
    if section is not None and section[0] not in m.state_names:
        raise click.BadParameter(f"unknown state {section[0]!r}; states: "
                                 f"{', '.join(m.state_names)}", param_hint="'--section'")
    reference = m.metadata.get("reference", {})
    y0 = np.asarray(reference["initial_state"], dtype=float) if "initial_state" in reference \
        else np.mean(np.array(default_box(m), dtype=float), axis=1)
    plane = None
    if m.kind == "ode":
        if section is not None:
            plane = Hyperplane(section[0], section[1], direction=section[2])
        else:
            stage(f"orbit-diagram: principal section from a trajectory at {name} = "
                  f"{values[0]:g}")
            p0 = m.param_vector({**params, name: float(values[0])})
            tr = integrate(m, y0, (0.0, 300.0), p0, t_eval=np.linspace(100.0, 300.0, 2001))
            plane = principal_section(tr.y[0], direction=1)
    what = "returns" if m.kind == "ode" else "iterates"
    stage(f"orbit-diagram: {values.size} values of {name}, {n_transient} + {n_keep} {what} "
          "each, in one batch; then lambda_1, the periods and the bifurcations")
    od = run(m, name, values, y0, params=params, n_transient=n_transient, n_keep=n_keep,
             coordinate=coordinate or 0, section=plane)
    lines = [f"lambda_1 {od.lyapunov_unit}: the largest exponent of the "
             f"{'Poincaré map' if m.kind == 'ode' else 'map'} at each value (--json, --out)"]
    lines += [f"{b.kind:<16s} {name} = {b.value:.8g}  periods {b.period_before} -> "
              f"{b.period_after}  ({b.method})" for b in od.bifurcations]
    write_outputs(out_path, fig_path, od, payload(od), as_json, lines)
