"""``dynsys models``, ``dynsys show`` and ``dynsys lyapunov``: any model from the shell.

``MODEL`` is a catalogue name (``dynsys models`` lists them, the slow-to-build ``particle``
from its :func:`~dynsys.models.classic.summary` without building it) or the path of a
TOML/YAML model file (see ``docs/models.md``). Every value passes the shared parameter types of
:mod:`dynsys.cli.main`: unknown models, unreadable or malformed files, unknown parameters, bad
values and spans over the limits (``--T + --transient`` at most
:data:`~dynsys.core.limits.MAX_SPAN`, or :data:`~dynsys.core.limits.MAX_STEPS` RK4 steps of
``--dt``) exit with status 2 and one ``Error:`` line, before any work starts. A trajectory
that diverges or runs out of steps (:data:`~dynsys.core.limits.DEFAULT_MAX_STEPS`) exits with
status 1 and one line saying which.

``dynsys lyapunov --backend scipy`` integrates the variational equations with SciPy's
``solve_ivp`` (``DOP853``; :func:`~dynsys.analysis.lyapunov.spectrum.lyapunov_spectrum` with
``backend="scipy"``), the independent check of the compiled engine; maps exit with status 2.
The exponents are per unit time for a flow, per iterate for a map (``unit`` in the JSON,
and in the text).  With ``--progress`` (default: when stderr is a terminal) a first run on a
new machine says on stderr that it is compiling kernels.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import click

from dynsys.cli.main import Number, assignments, progress_option
from dynsys.core.limits import MAX_SPAN
from dynsys.core.outputs import dumps_json

if TYPE_CHECKING:
    from dynsys.core.model import Model

__all__ = ["BACKENDS", "list_models", "lyapunov", "require_iterations", "resolve_model", "show"]

#: The engines of ``--backend``: :data:`dynsys.integration.inputs.BACKENDS` (a test checks
#: that they agree), spelled out because that module imports numba and ``--help`` must not.
BACKENDS = ("numba", "scipy")


def resolve_model(name: str) -> Model:
    """The model ``MODEL`` names: a :data:`~dynsys.models.classic.CATALOGUE` entry or a file.

    Parameters
    ----------
    name
        A catalogue name, or the path of a ``.toml``/``.yaml``/``.yml`` model file (any other
        existing path is tried as a model file too).

    Returns
    -------
    Model

    Raises
    ------
    click.UsageError
        If ``name`` is neither (exit status 2).
    dynsys.core.modelfile.ModelFileError, OSError
        For an unreadable or malformed file (one ``Error:`` line, exit status 2, by
        :mod:`dynsys.cli.main`).
    """
    from dynsys.core.modelfile import load_model
    from dynsys.models.classic import CATALOGUE

    if name in CATALOGUE:
        return CATALOGUE[name]()
    path = Path(name)
    if path.suffix.lower() in (".toml", ".yaml", ".yml") or path.exists():
        return load_model(path)
    raise click.UsageError(
        f"unknown model {name!r}: not in the catalogue ({', '.join(sorted(CATALOGUE))}) "
        "and not a .toml/.yaml file"
    )


def require_iterations(model: Model, options: str, *values: float) -> None:
    """Refuse a non-integer span for a map, whose spans count iterations.

    Parameters
    ----------
    model
        The model the spans are for.
    options
        The options that give ``values``, for the message (``"--T and --transient"``).
    values
        The spans.

    Raises
    ------
    click.UsageError
        If ``model`` is a map and a value is not a whole number (exit status 2).
    """
    if model.kind == "map" and not all(float(v).is_integer() for v in values):
        raise click.UsageError(f"{model.name!r} is a map, whose spans count iterations: give "
                               f"whole numbers for {options}")


def _floats(ctx: click.Context, param: click.Parameter, value: str | None) -> list[float] | None:
    """``V1,V2,...`` as finite numbers (each one a :class:`~dynsys.cli.main.Number`)."""
    if value is None:
        return None
    return [Number().convert(v, param, ctx) for v in value.split(",")]


@click.command("models")
def list_models() -> None:
    """List the model catalogue."""
    from dynsys.models.classic import CATALOGUE, summary

    for key in sorted(CATALOGUE):
        s = summary(key)
        click.echo(f"{key:<14} {s.kind:<4} {s.dim}D  {s.name}: {s.citation}")


@click.command("show")
@click.argument("model")
def show(model: str) -> None:
    """Show MODEL's equations, parameters, Jacobian and citation."""
    m = resolve_model(model)
    click.echo(repr(m))
    if m.citation:
        click.echo(f"citation: {m.citation}")
    arrow = "'" if m.kind == "ode" else "(n+1)"
    for s, e in zip(m.state_names, m.equations):
        click.echo(f"  {s}{arrow} = {e}")
    click.echo(f"Jacobian: {m.jacobian.tolist()}")
    if m.kind == "ode":
        click.echo(f"divergence (tr J): {m.divergence}")


@click.command("lyapunov")
@click.argument("model")
@click.option("--param", "extra", multiple=True, callback=assignments, metavar="NAME=VALUE",
              help="Parameter override; repeatable.")
@click.option("--y0", callback=_floats, default=None, metavar="V1,V2,...",
              help="Initial state (default: the model's reference state).")
@click.option("--T", "T", type=Number(min=0, min_open=True, limit=MAX_SPAN), default=1000.0,
              show_default=True, help="Measurement time (iterations for a map).")
@click.option("--transient", type=Number(min=0, limit=MAX_SPAN), default=100.0,
              show_default=True, help="Transient discarded first.")
@click.option("--dt", type=Number(min=0, min_open=True), default=None,
              help="RK4 step (default: adaptive Dormand-Prince).")
@click.option("--k", "k", type=click.IntRange(min=1), default=None,
              help="Number of exponents, the largest (default all); a model of 7 or more "
                   "states integrates only k tangent vectors.")
@click.option("--backend", type=click.Choice(BACKENDS), default="numba", show_default=True,
              help="Engine: the compiled one, or SciPy's solve_ivp (DOP853, for --dt too) as "
                   "an independent check; flows only.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@progress_option
def lyapunov(model: str, extra: dict[str, float], y0: list[float] | None, T: float,
             transient: float, dt: float | None, k: int | None, backend: str,
             as_json: bool) -> None:
    """Lyapunov spectrum of MODEL (Benettin/QR), with error bars and Kaplan-Yorke dimension."""
    from dynsys.analysis.lyapunov.spectrum import lyapunov_spectrum
    from dynsys.core.system import exponent_unit
    from dynsys.integration.inputs import check_backend

    m = resolve_model(model)
    check_backend(backend, m)
    require_iterations(m, "--T and --transient", T, transient)
    if y0 is None:
        y0 = m.metadata.get("reference", {}).get("initial_state")
        if y0 is None:
            raise click.UsageError(f"model {m.name!r} has no reference state: give --y0")
    y = m.state_vector(y0)
    p = m.param_vector(extra)
    res = lyapunov_spectrum(m, y, p, T=T, transient=transient, dt=dt, k=k, backend=backend)
    if not res.success.all():
        raise click.ClickException(f"{m.name}: {res.message[0]}")
    out = {"model": m.name, "params": m.param_dict(p), "y0": y.tolist(),
           "exponents": res.exponents[0].tolist(), "error": res.error[0].tolist(),
           "unit": exponent_unit(m),
           "kaplan_yorke": float(res.kaplan_yorke[0]),
           "trace_average": float(res.trace_average[0]), "meta": res.to_dict().get("meta", {})}
    if as_json:
        click.echo(dumps_json(out))
        return
    lam = ", ".join(f"{v:+.5f} ± {e:.1e}" for v, e in zip(out["exponents"], out["error"]))
    click.echo(f"{m.name}: lambda {out['unit']} = ({lam})")
    if len(out["exponents"]) < m.dim:  # the sum rule and D_KY need the whole spectrum
        click.echo(f"the {len(out['exponents'])} largest of {m.dim} exponents: sum = "
                   f"{sum(out['exponents']):+.6f}   <tr J> = {out['trace_average']:+.6f} "
                   "(the sum of all of them)")
        return
    click.echo(f"sum = {sum(out['exponents']):+.6f}   <tr J> = {out['trace_average']:+.6f}   "
               f"Kaplan-Yorke dimension = {out['kaplan_yorke']:.4f}")
