"""``dynsys continue MODEL``: branches of equilibria, cycles and bifurcation curves.

``dynsys continue MODEL --sweep NAME=START:STOP [--param NAME=VALUE]... [--from V1,V2,...]
[--cycles] [--two-param NAME2=START:STOP] [--json] [--plot FIG.png [--force]]``

(the grammar of every command, :func:`dynsys.cli.main.sweep_options`: ``--sweep`` the
continued parameter, ``--param`` the fixed ones; the older ``--param NAME=START:STOP`` and
``--fix NAME=VALUE`` still work, with a deprecation line on stderr).

* The equilibrium branches start at ``NAME = START`` — from the equilibrium Newton's method
  reaches from ``--from`` (the one nearest it), or from every equilibrium
  :func:`~dynsys.analysis.orbits.equilibria.find_equilibria` finds there when ``--from`` is omitted
  (:func:`~dynsys.analysis.continuation.switching.find_branches`) — and are followed by
  pseudo-arclength continuation toward ``STOP`` (``START > STOP`` sweeps downward), through
  folds, until the range edge.  Special points: fold, Hopf (frequency, first Lyapunov
  coefficient, criticality), branch point, neutral saddle (never reported as Hopf); for
  maps fold, flip, Neimark–Sacker.
* ``--cycles`` continues the cycles born at every Hopf point found, and the period-doubled
  cycles born at each period doubling met on them
  (:func:`dynsys.analysis.continuation.cycles.continue_cycle`).
* ``--two-param NAME2=START:STOP`` runs the one-parameter branches at ``NAME2 = START`` and
  continues every fold and Hopf point found in ``(NAME, NAME2)`` toward ``NAME2 = STOP``
  (:func:`~dynsys.analysis.continuation.codim2.continue_bifurcation`), with their Bogdanov–Takens,
  zero-Hopf, cusp and Bautin points, and with ``--cycles`` every period doubling of the
  cycles too; for maps every fold, flip and Neimark–Sacker point, with their strong
  resonances (R1–R4) and fold-flip points; the curves stay inside ``NAME``'s range.
* ``--json`` prints one object ``{"model", "branches": [{"kind", "parameter",
  ["parameter2",] "points", "status", "message", "last": {"param", ["param2"]},
  "special_points": [{"type", "param", ["param2",] "state", "status", ...data}]}]}``;
  otherwise one line per branch (numbered as in ``branches``) and per special point, in
  which a number below :data:`ZERO_TOL` times its scale (the largest component of the state;
  the larger end of the parameter's range, at least 1) prints as 0, and a branch that is the
  mirror image of an earlier one under a symmetry of the model (a sign flip of some
  coordinates, :func:`~dynsys.analysis.continuation.branch.mirror_signs`) says so (``mirror image of
  branch 2 under (x, y, z) -> (-x, -y, z)``; in the JSON ``"mirror_of"``, the index of that
  branch in ``branches``, and ``"mirror_signs"``).  A bar of the points traced is shown on
  stderr when it is a terminal (``--progress``/``--quiet``: always / never).  ``--plot`` draws the
  one-parameter branches (first state against ``NAME``, or the amplitude of cycles; stable
  solid, unstable dashed, AUTO labels) and the two-parameter curves in the
  ``(NAME, NAME2)`` plane; an existing figure is replaced only with ``--force``, and the
  figure is locked while the command runs (a second run drawing it is refused; a file that
  appears there meanwhile is not replaced: :mod:`dynsys.core.outputs`).

``MODEL`` is a catalogue name (``dynsys models``, including ``particle``) or a model file.
Bad input — an unknown model or parameter, a malformed or empty range, a value outside a
parameter's bounds, ``--from`` of the wrong length, a parameter given twice, a start that
does not converge, an existing ``--plot`` without ``--force`` — exits with status 2 and one
``Error:`` line, before the continuation runs.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

import click
import numpy as np

from dynsys.cli.main import (
    Count,
    Number,
    Sweep,
    output_path,
    parse_sweep,
    progress_option,
    sweep_options,
)
from dynsys.core.outputs import dumps_json, write_atomic

if TYPE_CHECKING:
    from dynsys.analysis.continuation.branch import Branch, SpecialPoint
    from dynsys.core.model import Model

__all__ = ["MAX_CYCLE_BRANCHES", "MAX_SWITCHED_BRANCHES", "SEEDS_PER_SCALE", "SEED_SCALES",
           "ZERO_TOL", "branch_summary", "continue_"]

#: At most this many cycle branches are continued by ``--cycles`` (Hopf points and period
#: doublings together), so that a cascade cannot run away.
MAX_CYCLE_BRANCHES = 16
#: At most this many equilibrium branches (found at START plus switched onto at branch
#: points: ``max_branches`` of :func:`~dynsys.analysis.continuation.switching.find_branches`).
MAX_SWITCHED_BRANCHES = 16
#: Without ``--from``, Newton's method starts from ``SEEDS_PER_SCALE`` seeds in each cube
#: ``[-s, s]^dim`` for ``s`` in ``SEED_SCALES``.
SEED_SCALES = (2.0, 20.0, 200.0)
SEEDS_PER_SCALE = 64
#: In the text output a number below ``ZERO_TOL`` times its scale prints as 0: it is far
#: below what the continuation resolves (Newton's tolerance 1e-10 on the residual, location
#: to 1e-11 in arclength: :class:`~dynsys.analysis.continuation.curve.ArclengthOptions`), so its
#: digits (``4.7e-164`` for the origin of Lorenz) are rounding noise.  The JSON keeps them.
ZERO_TOL = 1e-12


def _range_callback(ctx: click.Context, param: click.Parameter,
                    value: str | None) -> Sweep | None:
    return None if value is None else parse_sweep(value, param.opts[0], points=False)


def _floats(ctx: click.Context, param: click.Parameter, value: str | None) -> list[float] | None:
    if value is None:
        return None
    return [Number().convert(v.strip(), param, ctx) for v in value.split(",")]


def _check_name(m: Model, name: str, option: str) -> None:
    if name not in m.param_names:
        raise click.BadParameter(f"unknown parameter {name!r} of {m.name!r} "
                                 f"({', '.join(m.param_names)})", param_hint=option)


def _special_dict(sp: SpecialPoint, parameter2: str | None) -> dict[str, Any]:
    from dynsys.core.results import jsonable

    d: dict[str, Any] = {"type": sp.type, "param": jsonable(float(sp.param))}
    if parameter2 is not None:
        d["param2"] = jsonable(float(sp.params.get(parameter2, math.nan)))
    d["state"] = jsonable(sp.state)
    d["status"] = int(sp.status)
    for key, value in dict(sp.data).items():
        if key not in d and key not in ("eigenvalues", "test"):
            d[key] = jsonable(value)
    return d


def branch_summary(branch: Branch) -> dict[str, Any]:
    """The JSON form of one branch printed by ``dynsys continue --json``."""
    from dynsys.core.results import jsonable

    d: dict[str, Any] = {"kind": branch.kind, "parameter": branch.parameter}
    if branch.parameter2 is not None:
        d["parameter2"] = branch.parameter2
    last: dict[str, Any] = {"param": jsonable(float(branch.param_values[-1]))}
    if branch.param2_values is not None:
        last["param2"] = jsonable(float(branch.param2_values[-1]))
    d.update({"points": len(branch), "status": int(branch.status),
              "message": str(branch.message), "last": last,
              "special_points": [_special_dict(sp, branch.parameter2)
                                 for sp in branch.special_points]})
    return d


def _num(x: float, scale: float, spec: str) -> str:
    """``x`` formatted by ``spec``, or ``0`` when ``|x| < ZERO_TOL * max(1, |scale|)``."""
    return "0" if abs(x) < ZERO_TOL * max(1.0, abs(scale)) else format(x, spec)


def _signs_text(signs: np.ndarray, names: tuple[str, ...]) -> str:
    """``(x, y, z) -> (-x, -y, z)`` for the sign flip ``signs``."""
    image = ", ".join(f"-{n}" if s < 0 else n for n, s in zip(names, signs))
    return f"({', '.join(names)}) -> ({image})"


def _text(branch: Branch, number: int, mirror: tuple[int, np.ndarray] | None,
          scales: dict[str, float], names: tuple[str, ...]) -> list[str]:
    """The text lines of branch ``number`` (1-based): a header, then one per special point;
    near-zero numbers print as 0 (:func:`_num`), a mirror image says of which branch."""
    from dynsys.analysis.continuation.branch import AUTO_LABELS

    what = (f"{branch.kind} curve in ({branch.parameter}, {branch.parameter2})"
            if branch.parameter2 else f"{branch.kind} branch in {branch.parameter}")
    tag = f"branch {number}"
    if mirror is not None:
        tag += f", mirror image of branch {mirror[0] + 1} under {_signs_text(mirror[1], names)}"
    lines = [f"{what} ({tag}): {len(branch)} points, {branch.message}"]
    p1 = scales.get(branch.parameter, 1.0)
    for sp in branch.special_points:
        label = AUTO_LABELS.get(sp.type) or "--"
        where = f"{branch.parameter} = {_num(sp.param, p1, '.8g')}"
        if branch.parameter2:
            value2 = float(sp.params.get(branch.parameter2, math.nan))
            where += (f", {branch.parameter2} = "
                      f"{_num(value2, scales.get(branch.parameter2, 1.0), '.8g')}")
        extra = ""
        if "first_lyapunov" in sp.data and sp.data["first_lyapunov"] is not None:
            extra = f", l1 = {sp.data['first_lyapunov']:.4g}"
            if "criticality" in sp.data:
                extra += f" ({sp.data['criticality']})"
        if "frequency" in sp.data and sp.data["frequency"] is not None:
            extra = f", omega = {sp.data['frequency']:.6g}" + extra
        state = np.asarray(sp.state, dtype=float)
        size = float(np.max(np.abs(state), initial=0.0)) if np.all(np.isfinite(state)) else 1.0
        text = ", ".join(_num(float(v), size, ".6g") for v in state)
        lines.append(f"  {label:<3} {sp.type:<16} {where}  state = ({text}){extra}")
    return lines


def _mirrors(m: Model, branches: list[Branch]) -> dict[int, tuple[int, np.ndarray]]:
    """``{k: (j, signs)}``: branch ``k`` is the mirror image of the earlier branch ``j``
    under the sign flip ``signs`` (:func:`~dynsys.analysis.continuation.branch.mirror_signs`)."""
    from dynsys.analysis.continuation.branch import mirror_signs

    out: dict[int, tuple[int, np.ndarray]] = {}
    for k, b in enumerate(branches):
        for j in range(k):
            if j in out:
                continue
            signs = mirror_signs(branches[j], b, m)
            if signs is not None:
                out[k] = (j, signs)
                break
    return out


def _mirror_dict(mirror: tuple[int, np.ndarray] | None) -> dict[str, Any]:
    """The JSON keys of a mirror image: ``mirror_of`` (index in ``branches``) and
    ``mirror_signs``; none for any other branch."""
    if mirror is None:
        return {}
    return {"mirror_of": mirror[0], "mirror_signs": [int(s) for s in mirror[1]]}


def _cycles(m: Model, branches: list[Branch], name: str, stop: float,
            params: dict[str, float]) -> list[Branch]:
    """Cycle branches from every Hopf point, then from each period doubling met."""
    try:
        from dynsys.analysis.continuation.cycles import continue_cycle
    except ImportError:
        raise click.UsageError("--cycles needs dynsys.analysis.continuation.cycles (periodic-orbit "
                               "continuation), which is not installed") from None
    out: list[Branch] = []
    queue = [sp for b in branches for sp in b.special_points
             if sp.type == "hopf" and sp.status >= 0]
    while queue and len(out) < MAX_CYCLE_BRANCHES:
        source = queue.pop(0)
        cyc = continue_cycle(m, source, name, stop, params=dict(source.params))
        out.append(cyc)
        queue.extend(sp for sp in cyc.special_points
                     if sp.type == "period_doubling" and sp.status >= 0)
    return out


def _plot(path: Any, one: list[Branch], two: list[Branch], name: str,
          name2: str | None) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from dynsys.analysis.continuation.branch import overlay

    ncols = 2 if two else 1
    fig, axes = plt.subplots(1, ncols, figsize=(6 * ncols, 4.5), squeeze=False)
    ax = axes[0, 0]
    for b in one:
        b.plot(ax, y=0 if b.period is None else "amplitude" if b.amplitude is not None else 0)
    ax.set_title(f"branches in {name}")
    if two:
        overlay(two, axes[0, 1], x=name)
        axes[0, 1].set_xlabel(name)
        axes[0, 1].set_ylabel(str(name2))
        axes[0, 1].set_title("two-parameter curves")
    fig.tight_layout()
    fmt = str(path.suffix).lstrip(".")
    write_atomic(path, lambda tmp: fig.savefig(tmp, format=fmt, dpi=120))
    plt.close(fig)


@click.command("continue")
@click.argument("model")
@sweep_options("continued", points=False)
@click.option("--from", "from_", callback=_floats, default=None, metavar="V1,V2,...",
              help="Start from the equilibrium nearest this state (default: every "
                   "equilibrium found at START).")
@click.option("--cycles", is_flag=True,
              help="Also continue the cycles born at Hopf points and at period doublings.")
@click.option("--two-param", "two_param", callback=_range_callback, default=None,
              metavar="NAME2=START:STOP",
              help="Continue every fold and Hopf point (with --cycles: period doubling; "
                   "maps: fold, flip, Neimark-Sacker) in (NAME, NAME2), NAME2 from START "
                   "(where the one-parameter run is done) toward STOP.")
@click.option("--max-points", type=Count(2, 100_000), default=2000, show_default=True,
              help="Largest number of points of each branch.")
@click.option("--json", "as_json", is_flag=True, help="Print one JSON object.")
@click.option("--plot", "plot", default=None, metavar="FIG.png",
              help="Draw the branches into this figure (.png, .pdf or .svg).")
@click.option("--force", is_flag=True, help="Replace an existing --plot figure.")
@progress_option
def continue_(model: str, sweep: Sweep, params: dict[str, float], from_: list[float] | None,
              cycles: bool, two_param: Sweep | None, max_points: int, as_json: bool,
              plot: str | None, force: bool) -> None:
    """Continue equilibria of MODEL in a parameter and locate their bifurcations.

    MODEL is a catalogue name (dynsys models) or a .toml/.yaml model file.
    """
    from dynsys.analysis.continuation.curve import ArclengthOptions
    from dynsys.cli.models import resolve_model
    from dynsys.core.progress import task

    name, start, stop = sweep.name, sweep.start, sweep.stop
    m = resolve_model(model)
    _check_name(m, name, sweep.option)
    fixed = params
    for key in fixed:
        _check_name(m, key, "--param")
        if key == name:
            raise click.UsageError(f"{name} is the continued parameter ({sweep.option}): do "
                                   "not also fix it with --param")
    params = dict(fixed)
    name2 = None
    if two_param is not None:
        name2, start2, stop2 = two_param.name, two_param.start, two_param.stop
        _check_name(m, name2, "--two-param")
        if name2 == name:
            raise click.UsageError(f"--two-param {name2} is the continued parameter: give "
                                   "another one")
        if name2 in fixed:
            raise click.UsageError(f"{name2} is given by --param and --two-param: give one")
        params[name2] = start2
        m.param_vector({**params, name2: stop2})   # STOP2 within the parameter's bounds
    for value in (start, stop):
        m.param_vector({**params, name: value})    # ModelError (exit 2) if out of bounds
    if from_ is not None and len(from_) != m.dim:
        raise click.BadParameter(f"{len(from_)} values for the {m.dim} states of "
                                 f"{m.name!r} ({', '.join(m.state_names)})",
                                 param_hint="--from")
    target = None if plot is None else output_path(plot, force=force, what="--plot",
                                                   suffixes=(".png", ".pdf", ".svg"), lock=True)
    if cycles:
        try:
            import dynsys.analysis.continuation.cycles  # noqa: F401
        except ImportError:
            raise click.UsageError("--cycles needs dynsys.analysis.continuation.cycles "
                                   "(periodic-orbit continuation), which is not available"
                                   ) from None
    options = ArclengthOptions(max_points=max_points)
    with task(f"continue {name}", unit="point") as bar:
        branches = _equilibrium_branches(m, name, start, stop, params, from_, options)
        bar.set_postfix_str(f"{len(branches)} equilibrium branch(es)")
        cycle_branches = _cycles(m, branches, name, stop, params) if cycles else []
        curves: list[Branch] = []
        if two_param is not None:
            from dynsys.analysis.continuation.codim2 import (
                CURVE_TYPES,
                DEFAULT_OPTIONS,
                PD_OPTIONS,
                continue_bifurcation,
            )

            opt2 = ArclengthOptions(**{**DEFAULT_OPTIONS, "max_points": max_points})
            opt_pd = ArclengthOptions(**{**PD_OPTIONS, "max_points": max_points})
            for b in [*branches, *cycle_branches]:
                for sp in b.special_points:
                    if sp.type in CURVE_TYPES[m.kind] and sp.status >= 0:
                        curves.append(continue_bifurcation(
                            m, sp, name2, two_param.stop, param=name, stop=(start, stop),
                            options=opt_pd if sp.type == "period_doubling" else opt2))
                        bar.set_postfix_str(f"{len(curves)} two-parameter curve(s)")
    all_branches = [*branches, *cycle_branches, *curves]
    mirrors = _mirrors(m, all_branches)
    if target is not None:
        _plot(target, [*branches, *cycle_branches], curves, name, name2)
    if as_json:
        click.echo(dumps_json({"model": m.name, "branches": [
            {**branch_summary(b), **_mirror_dict(mirrors.get(k))}
            for k, b in enumerate(all_branches)]}))
    else:
        scales = {name: max(1.0, abs(start), abs(stop))}
        if two_param is not None:
            scales[two_param.name] = max(1.0, abs(two_param.start), abs(two_param.stop))
        for k, b in enumerate(all_branches):
            for line in _text(b, k + 1, mirrors.get(k), scales, m.state_names):
                click.echo(line)


def _equilibrium_branches(m: Model, name: str, start: float, stop: float,
                          params: dict[str, float], from_: list[float] | None,
                          options: Any) -> list[Branch]:
    """The branches from START, then those switched onto at their branch points
    (:func:`~dynsys.analysis.continuation.switching.find_branches` with ``switch=True``,
    at most :data:`MAX_SWITCHED_BRANCHES`; Newton's seeds from :func:`_seeds`)."""
    from dynsys.analysis.continuation.switching import find_branches

    try:
        branches = find_branches(m, name, stop, start=start, params=params, options=options,
                                 seeds=None if from_ is not None else _seeds(m), x0=from_,
                                 switch=True, max_branches=MAX_SWITCHED_BRANCHES)
    except ValueError as exc:
        if from_ is None and str(exc).startswith("no equilibrium found"):
            raise ValueError(f"{exc}; give --from") from None
        raise
    return list(branches)


def _seeds(m: Model) -> np.ndarray:
    """Newton's seeds for the equilibria at START, on several scales (``SEED_SCALES``).

    The seeds fill the model's reference box (``ic_box``) if it has one, and the cubes
    :math:`[-s, s]^n` for each scale :math:`s` (equilibria of Lorenz at large rho lie
    far outside :math:`[-2, 2]^3`); seeded, so the run is reproducible.
    """
    from dynsys.integration.inputs import check_box

    rng = np.random.default_rng(0)
    boxes = [np.array([(-s, s)] * m.dim, dtype=float) for s in SEED_SCALES]
    ref = m.metadata.get("reference", {}).get("ic_box")
    if ref is not None:
        boxes.insert(0, check_box(ref, m.dim, "the model's reference ic_box"))
    return np.vstack([rng.uniform(b[:, 0], b[:, 1], size=(SEEDS_PER_SCALE, m.dim))
                      for b in boxes])
