"""``dynsys classify [MODEL]``: the attractors of any model at a parameter point.

Runs :func:`dynsys.analysis.attractors.classification.classify` on ``MODEL`` (a catalogue name, see
``dynsys models``, or a model file, as for ``dynsys lyapunov``) and prints a short report or,
with ``--json``, one JSON object with ``params``, ``attractors`` (each with ``state``,
``basin_fraction``, ``lyapunov`` and the numbers of its type), ``state`` (the largest basin)
and ``meta``.

Without ``MODEL`` the model is ``particle``, the spinning particle (Tarama, Itino, Menzel &
Ohta 2014) in the regular chart, and ``--gamma``/``--b3`` are shorthands for its parameters:
``dynsys classify --gamma 1 --b3 0.844`` is ``dynsys classify particle --param gamma=1
--param b3=0.844`` (the same as :func:`dynsys.models.particle.classify_particle`). For the
particle the attractors carry the paper's names (the naming hook
:func:`dynsys.studies.particle.naming.particle_state`); for the 3D particle (``particle3d``,
``particle3d_deformable``) the names of :func:`dynsys.models.particle3d.naming.particle3d_state`
(``straight``, ``rotating``, ``helical``, ``spinning``, ...) and, with ``--json``, a ``helix``
object (``radius``, ``pitch``, ``angular_velocity``, ``speed``, ``axial_speed``,
``handedness``) on each attractor that moves on a helix or a circle; for any other model the
generic type, ``periodic_<k>`` for a cycle with ``k`` section points.

The initial conditions are drawn uniformly (``--seed``) from the box ``--box LO:HI,...``: one
range per state, or one range for all states. By default the box is the model's reference
box (``ic_box`` in its ``[reference]`` table; the particle's is
:data:`~dynsys.models.particle.reduced.IC_BOX`), else :data:`REFERENCE_HALF_WIDTH` times
``max(1, |y0|)`` either side of each component of its reference initial state ``y0``
(``initial_state``), else :math:`[-1, 1]` for every state.

Every value passes the shared parameter types of :mod:`dynsys.cli.main`; bad input, a span over
the limit (``--transient`` at most :data:`~dynsys.core.limits.MAX_SPAN` time units; whole
iterations for a map), a parameter given twice (``--gamma 1 --param gamma=2``), ``--gamma`` or
``--b3`` with a model other than the particle, an unknown model or a bad ``--box`` (wrong
number of ranges, ``LO >= HI``, not a finite number) exits with status 2 and one ``Error:``
line, before any work starts. A trajectory that runs out of integration steps is reported as
``unresolved``, never as ``divergent``.

``--backend scipy`` runs the same classification on SciPy (``solve_ivp`` with ``DOP853``,
``scipy.optimize.root``; :func:`~dynsys.analysis.attractors.classification.classify` with
``backend="scipy"``), the independent check of the compiled engine, recorded in
``meta["backend"]``; a map on it exits with status 2 (SciPy has no map integrator).

The exponents are per unit time for a flow and per iterate for a map (``lyapunov_unit`` in
``meta``, and in the report).  On stderr, when it is a terminal (``--progress``/``--quiet``:
always / never), a stage line announces the batched run, and a first run on a new machine
says that it is compiling kernels.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import click

from dynsys.cli.main import SEED, Count, Number, assignments, merge_params, progress_option
from dynsys.cli.models import BACKENDS
from dynsys.core.limits import MAX_ICS, MAX_SPAN
from dynsys.core.outputs import dumps_json

if TYPE_CHECKING:
    from dynsys.analysis.attractors.classification import Namer
    from dynsys.core.model import Model

__all__ = ["PARTICLE", "PARTICLE3D", "REFERENCE_HALF_WIDTH", "classify", "default_box"]

#: The catalogue model that ``dynsys classify`` runs without ``MODEL``; ``--gamma``/``--b3``
#: are its parameters and its attractors get the paper's names.
PARTICLE = "particle"
#: The 3D particle's catalogue models (comoving chart): names from
#: :func:`dynsys.models.particle3d.naming.particle3d_state`, and each helical or rotating
#: attractor's ``helix`` (radius, pitch, ...) in the JSON.
PARTICLE3D = ("particle3d", "particle3d_deformable")
#: Half-width of the default box around a reference initial state, relative to
#: ``max(1, |y0|)`` per component: small, so that models with a bounded basin (the logistic
#: and Hénon maps) start inside it.
REFERENCE_HALF_WIDTH = 0.1


def _box(ctx: click.Context, param: click.Parameter,
         value: str | None) -> list[tuple[float, float]] | None:
    """``LO:HI,LO:HI,...`` as ``(lo, hi)`` pairs of finite numbers with ``lo < hi``."""
    if value is None:
        return None
    box = []
    for item in value.split(","):
        lo, sep, hi = item.partition(":")
        if not sep:
            raise click.BadParameter(f"expected LO:HI, got {item!r}", ctx, param)
        pair = (Number().convert(lo, param, ctx), Number().convert(hi, param, ctx))
        if not pair[0] < pair[1]:
            raise click.BadParameter(f"{item!r}: LO must be less than HI", ctx, param)
        box.append(pair)
    return box


def default_box(model: Model) -> list[tuple[float, float]]:
    """The initial-condition box of ``dynsys classify MODEL`` without ``--box``.

    Parameters
    ----------
    model
        Any model.

    Returns
    -------
    list of (float, float)
        ``model.metadata["reference"]["ic_box"]`` if given; else
        :data:`REFERENCE_HALF_WIDTH` ``* max(1, |y0_i|)`` either side of each component of
        the reference ``initial_state``; else ``(-1, 1)`` for every state.

    Raises
    ------
    dynsys.core.validate.ModelError
        For a malformed reference initial state (a malformed ``ic_box`` is refused by
        :func:`~dynsys.analysis.attractors.classification.classify`).
    """
    reference = model.metadata.get("reference", {})
    if "ic_box" in reference:
        return reference["ic_box"]
    if "initial_state" in reference:
        y0 = model.state_vector(reference["initial_state"]).tolist()
        return [(y - REFERENCE_HALF_WIDTH * max(1.0, abs(y)),
                 y + REFERENCE_HALF_WIDTH * max(1.0, abs(y))) for y in y0]
    return [(-1.0, 1.0)] * model.dim


def _namer(name: str) -> Namer | None:
    """The naming hook of model ``name``: the paper's names for the particle (2D and 3D),
    else generic."""
    if name in PARTICLE3D:
        from dynsys.models.particle3d.naming import particle3d_state

        return particle3d_state
    if name != PARTICLE:
        return None
    from dynsys.studies.particle.naming import particle_state

    return particle_state


def _symmetry(name: str, model: Model) -> Any:
    """The canonical form under the model's symmetry, for merging symmetric copies of an
    attractor: for the 3D particle the rotation about its velocity
    (:func:`dynsys.models.particle3d.reduced.comoving_symmetry`), else none."""
    if name not in PARTICLE3D:
        return None
    from dynsys.models.particle3d.reduced import comoving_symmetry

    return comoving_symmetry(spin=model.dim == 9)


def _helix_report(out: dict, result: object, model: Model) -> None:
    """Add ``helix`` (radius, pitch, angular velocity, speeds, handedness) to each attractor
    of the 3D particle that moves on a helix or a circle
    (:func:`dynsys.models.particle3d.naming.particle3d_geometry`)."""
    from dynsys.models.particle3d.naming import particle3d_geometry

    p = model.param_vector(out["params"])
    for report, entry in zip(result.attractors, out["attractors"], strict=True):  # type: ignore[attr-defined]
        geometry = particle3d_geometry(report.attractor, model, p)
        if geometry is not None:
            entry["helix"] = geometry.to_dict()


@click.command("classify")
@click.argument("model", required=False)
@click.option("--gamma", type=Number(), default=None,
              help="The particle's self-propulsion coefficient γ (MODEL particle only).")
@click.option("--b3", type=Number(), default=None,
              help="The particle's coupling b₃ of the deformation to the spin (MODEL particle "
                   "only).")
@click.option("--param", "extra", multiple=True, callback=assignments, metavar="NAME=VALUE",
              help="Model parameter (for the particle: kappa, a1, a2, b1, b2, zeta, c2); "
                   "repeatable.")
@click.option("--ics", "n_ics", type=Count(1, MAX_ICS), default=8, show_default=True,
              help="Number of seeded initial conditions.")
@click.option("--box", callback=_box, default=None, metavar="LO:HI,...",
              help="Box of the initial conditions: one range per state, or one for all "
                   "(default: the model's reference box, else around its reference state, "
                   "else -1:1).")
@click.option("--seed", type=SEED, default=0, show_default=True,
              help="Seed of the initial conditions.")
@click.option("--transient", type=Number(min=0, min_open=True, limit=MAX_SPAN), default=1000.0,
              show_default=True,
              help="Transient discarded before detection (iterations for a map).")
@click.option("--backend", type=click.Choice(BACKENDS), default="numba", show_default=True,
              help="Engine: the compiled one, or SciPy (solve_ivp, scipy.optimize.root) as an "
                   "independent check; flows only.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@progress_option
def classify(model: str | None, gamma: float | None, b3: float | None, extra: dict[str, float],
             n_ics: int, box: list[tuple[float, float]] | None, seed: int, transient: float,
             backend: str, as_json: bool) -> None:
    """Classify the attractors of MODEL (default: the spinning particle of Tarama, Itino,
    Menzel & Ohta 2014), with basin fractions, exponents, periods and multipliers.

    MODEL is a catalogue name (dynsys models) or a .toml/.yaml model file.
    """
    from dynsys.analysis.attractors.classification import classify as run_classify
    from dynsys.cli.models import require_iterations, resolve_model
    from dynsys.core.progress import stage
    from dynsys.integration.inputs import check_backend

    name = PARTICLE if model is None else model
    if name != PARTICLE and (gamma is not None or b3 is not None):
        raise click.UsageError(f"--gamma and --b3 are the particle's parameters; for {name} "
                               "give --param NAME=VALUE")
    m = resolve_model(name)
    check_backend(backend, m)
    require_iterations(m, "--transient", transient)
    params = merge_params({"gamma": gamma, "b3": b3}, extra)
    if box is None:
        box = default_box(m)
    elif len(box) == 1:
        box = box * m.dim
    elif len(box) != m.dim:
        raise click.BadParameter(f"{len(box)} ranges for the {m.dim} states of {m.name!r} "
                                 f"({', '.join(m.state_names)}): give one per state, or one "
                                 "for all", param_hint="'--box'")
    what = "iterations" if m.kind == "map" else "time units"
    stage(f"classify: {n_ics} initial conditions of {m.name}, a transient of {transient:g} "
          f"{what}, in one batch; then the attractors, their exponents and periods")
    result = run_classify(m, params, n_ics=n_ics, seed=seed, ic_box=box, transient=transient,
                          namer=_namer(name), backend=backend, symmetry=_symmetry(name, m))
    if as_json:
        out = result.to_dict()
        if name in PARTICLE3D:
            _helix_report(out, result, m)
        click.echo(dumps_json(out))
    else:
        click.echo(result.summary())
