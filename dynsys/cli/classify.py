"""``dynsys classify``: the state of the spinning particle at a parameter point.

Runs :func:`dynsys.models.particle.classify_particle`
(:func:`dynsys.analysis.classification.classify`
on the rotation-reduced particle in the regular chart with the paper's naming hook
:func:`dynsys.models.particle.naming.particle_state`), and prints a
short report or, with ``--json``, one JSON object with ``params``,
``attractors`` (each with ``state``, ``basin_fraction``, ``lyapunov`` and the
numbers of its type) and ``state`` (the largest basin).

Every value passes the shared parameter types of :mod:`dynsys.cli.main`; bad input, a span over
the limit (``--transient`` at most :data:`~dynsys.core.limits.MAX_SPAN`) or a parameter given
twice (``--gamma 1 --param gamma=2``) exits with status 2 and one ``Error:`` line, before any
work starts. A trajectory that runs out of integration steps is reported as ``unresolved``,
never as ``divergent``.
"""

from __future__ import annotations

import json

import click

from dynsys.cli.main import SEED, Count, Number, assignments, merge_params
from dynsys.core.limits import MAX_ICS, MAX_SPAN

__all__ = ["classify"]


@click.command("classify")
@click.option("--gamma", type=Number(), default=None, help="Self-propulsion coefficient γ.")
@click.option("--b3", type=Number(), default=None,
              help="Coupling b₃ of the deformation to the spin.")
@click.option("--param", "extra", multiple=True, callback=assignments, metavar="NAME=VALUE",
              help="Any other model parameter (kappa, a1, a2, b1, b2, zeta, c2); repeatable.")
@click.option("--ics", "n_ics", type=Count(1, MAX_ICS), default=8, show_default=True,
              help="Number of seeded initial conditions.")
@click.option("--seed", type=SEED, default=0, show_default=True,
              help="Seed of the initial conditions.")
@click.option("--transient", type=Number(min=0, min_open=True, limit=MAX_SPAN), default=1000.0,
              show_default=True, help="Transient time discarded before detection.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
def classify(gamma: float | None, b3: float | None, extra: dict[str, float], n_ics: int,
             seed: int, transient: float, as_json: bool) -> None:
    """Classify the state of the spinning particle (Tarama, Itino, Menzel & Ohta 2014)."""
    from dynsys.models.particle.phase_diagram import classify_particle

    params = merge_params({"gamma": gamma, "b3": b3}, extra)
    result = classify_particle(params, n_ics=n_ics, seed=seed, transient=transient)
    if as_json:
        click.echo(json.dumps(result.to_dict()))
    else:
        click.echo(result.summary())
