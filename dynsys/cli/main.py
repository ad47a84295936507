"""Command-line interface: ``dynsys <command> ...``.

Sub-commands live next to the analyses they drive (``classify_cli``,
``phase_diagram_cli``, ``model_cli``, ``collective.cli``) and are registered here by name.

One grammar for parameters in every command: ``--param NAME=VALUE`` (repeatable,
:func:`assignments`) fixes a value, and ``--sweep NAME=START:STOP[:N]`` (:func:`parse_sweep`,
:func:`sweep_options`) is the parameter a command varies — ``N`` values from ``START`` to
``STOP`` inclusive (``follow``, ``orbit-diagram``), or without ``N`` the range a continuation
traces (``continue``).  The older spellings ``--param NAME=START:STOP[:N]`` and ``--fix
NAME=VALUE`` still work and print one deprecation line on stderr naming the new one
(:func:`deprecated`).  :func:`progress_option` gives a command ``--progress/--quiet``
(:mod:`dynsys.core.progress`: bars and stage lines on stderr, shown by default when stderr
is a terminal).

Bad input has one error path: every value passes a shared parameter type of this module
(:class:`Number`, :class:`Count`, :data:`SEED`, :func:`assignments`, :func:`parse_sweep`),
and any
:class:`ValueError` (model, limit, output and sweep errors are all ``ValueError``\\ s),
:class:`TypeError` (a value of the wrong kind, e.g. in a model file's reference table),
:class:`ArithmeticError` (an overflow that a value caused) or :class:`OSError` raised by a
command is printed as one ``Error:`` line with exit status 2, never a traceback. Set
``DYNSYS_DEBUG=1`` to see the traceback instead.
"""

from __future__ import annotations

import functools
import importlib
import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, TypeVar

import click

from dynsys.core.limits import MAX_CLI_FLOAT, MAX_GRID_POINTS

if TYPE_CHECKING:
    import numpy as np

__all__ = ["COMMANDS", "Count", "InputError", "Number", "SEED", "Sweep", "assignments",
           "deprecated", "main", "merge_params", "output_path", "parse_sweep",
           "progress_option", "sweep_options"]

_F = TypeVar("_F", bound=Callable[..., Any])

#: sub-command name -> "module:attribute" of a :class:`click.Command`
COMMANDS: dict[str, str] = {
    "classify": "dynsys.cli.classify:classify",
    "collective": "dynsys.cli.collective:collective",
    "continuum": "dynsys.cli.continuum:continuum",
    "phase-diagram": "dynsys.cli.phase_diagram:phase_diagram",
    "models": "dynsys.cli.models:list_models",
    "show": "dynsys.cli.models:show",
    "lyapunov": "dynsys.cli.models:lyapunov",
    "follow": "dynsys.cli.follow:follow",
    "orbit-diagram": "dynsys.cli.orbit_diagram:orbit_diagram",
    "continue": "dynsys.cli.continuation:continue_",
}


class InputError(click.ClickException):
    """Bad input found while a command runs: one ``Error:`` line, exit status 2."""

    exit_code = 2


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    if isinstance(exc, OSError) and exc.filename is not None and str(exc.filename) not in text:
        text = f"{exc.filename}: {text}"
    return text


def _check_number(x: float, *, lo: float | None, hi: float | None, lo_open: bool,
                  hi_open: bool, limit: float) -> str | None:
    """Why ``x`` is not acceptable, or ``None``."""
    if not math.isfinite(x):
        return f"{x} is not a finite number"
    if abs(x) > limit:
        return f"{x:g} is larger in magnitude than the limit {limit:g}"
    if lo is not None and (x < lo or (lo_open and x == lo)):
        return f"{x:g} is not {'>' if lo_open else '>='} {lo:g}"
    if hi is not None and (x > hi or (hi_open and x == hi)):
        return f"{x:g} is not {'<' if hi_open else '<='} {hi:g}"
    return None


class Number(click.ParamType):
    """A finite float in an optional range, at most ``limit`` in magnitude.

    ``nan``, ``inf`` and values like ``1e308`` are refused before any work starts.
    """

    name = "number"

    def __init__(self, min: float | None = None, max: float | None = None, *,
                 min_open: bool = False, max_open: bool = False,
                 limit: float = MAX_CLI_FLOAT) -> None:
        self.bounds = dict(lo=min, hi=max, lo_open=min_open, hi_open=max_open, limit=limit)

    def convert(self, value: Any, param: click.Parameter | None,
                ctx: click.Context | None) -> float:
        try:
            x = float(value)
        except (TypeError, ValueError):
            self.fail(f"{value!r} is not a number", param, ctx)
        why = _check_number(x, **self.bounds)
        if why:
            self.fail(why, param, ctx)
        return x


class Count(click.ParamType):
    """An integer in ``[min, max]``; ``1e3`` is accepted as 1000, ``1.5`` is not."""

    name = "integer"

    def __init__(self, min: int = 0, max: int = 2**63 - 1) -> None:
        self.min, self.max = min, max

    def convert(self, value: Any, param: click.Parameter | None,
                ctx: click.Context | None) -> int:
        if isinstance(value, int) and not isinstance(value, bool):
            n = value
        else:
            text = str(value).strip()
            try:
                n = int(text)
            except ValueError:
                try:
                    x = float(text)
                except ValueError:
                    self.fail(f"{value!r} is not an integer", param, ctx)
                if not (math.isfinite(x) and x == int(x)):
                    self.fail(f"{value!r} is not an integer", param, ctx)
                n = int(x)
        if not self.min <= n <= self.max:
            shown = n if abs(n) < 10**15 else f"{float(n):.3g}"  # not 100 digits of 1e99
            self.fail(f"{shown} is not in the range {self.min}..{self.max}", param, ctx)
        return n


#: Seeds: non-negative integers below 2**63 (numpy's SeedSequence and the counter RNG).
SEED = Count(0, 2**63 - 1)


def assignments(ctx: click.Context, param: click.Parameter,
                values: tuple[str, ...]) -> dict[str, float]:
    """click callback: ``NAME=VALUE`` options (repeatable) as ``{name: float(value)}``.

    Values must be finite numbers within :data:`~dynsys.core.limits.MAX_CLI_FLOAT`; a name
    given twice is refused (it would be resolved silently otherwise).
    """
    out: dict[str, float] = {}
    for item in values:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name:
            raise click.BadParameter(f"expected NAME=VALUE, got {item!r}", ctx, param)
        if name in out:
            raise click.BadParameter(f"{name} is given twice", ctx, param)
        try:
            x = float(value)
        except ValueError:
            raise click.BadParameter(f"{name}: {value!r} is not a number", ctx, param) from None
        why = _check_number(x, lo=None, hi=None, lo_open=False, hi_open=False,
                            limit=MAX_CLI_FLOAT)
        if why:
            raise click.BadParameter(f"{name}: {why}", ctx, param)
        out[name] = x
    return out


@dataclass(frozen=True)
class Sweep:
    """The parameter a command varies: ``--sweep NAME=START:STOP[:N]``.

    Attributes
    ----------
    name
        The parameter.
    start, stop
        The ends of the range (``START > STOP`` runs downward).
    n
        The number of values (``None`` for a continuation, which chooses its own steps).
    option
        The option as typed (``--sweep``, or ``--param`` in the deprecated spelling), for
        messages.
    """

    name: str
    start: float
    stop: float
    n: int | None = None
    option: str = "--sweep"

    def values(self) -> np.ndarray:
        """The ``n`` values from ``start`` to ``stop`` inclusive (``numpy.linspace``)."""
        import numpy as np

        if self.n is None:
            raise ValueError(f"{self.option} {self.name}=START:STOP has no number of values")
        return np.linspace(self.start, self.stop, self.n)


def parse_sweep(text: str, option: str = "--sweep", *, points: bool) -> Sweep:
    """``NAME=START:STOP:N`` (``points``) or ``NAME=START:STOP`` (not ``points``) as a
    :class:`Sweep`.

    ``START`` and ``STOP`` are finite numbers within
    :data:`~dynsys.core.limits.MAX_CLI_FLOAT` and differ; ``N`` is an integer in
    ``2..MAX_GRID_POINTS``.

    Raises
    ------
    click.BadParameter
        For any other form, naming ``option`` (exit status 2).
    """
    form = "NAME=START:STOP:N" if points else "NAME=START:STOP"
    name, sep, spec = text.partition("=")
    name = name.strip()
    parts = [part.strip() for part in spec.split(":")]
    if sep and name and not points and len(parts) == 3:
        raise click.BadParameter(f"{text!r}: a continuation chooses its own steps; give "
                                 f"{form}, without N", param_hint=option)
    if not sep or not name or len(parts) != (3 if points else 2):
        raise click.BadParameter(f"expected {form}, got {text!r}", param_hint=option)
    try:
        start, stop = (Number().convert(part, None, None) for part in parts[:2])
        n = Count(2, MAX_GRID_POINTS).convert(parts[2], None, None) if points else None
    except click.BadParameter as exc:
        raise click.BadParameter(f"{text!r}: {exc.message}", param_hint=option) from None
    if start == stop:
        raise click.BadParameter(f"{text!r}: START and STOP must differ", param_hint=option)
    return Sweep(name, start, stop, n, option)


def deprecated(old: str, new: str) -> None:
    """Print ``Warning: OLD is deprecated; use NEW`` on stderr, once per command run."""
    ctx = click.get_current_context(silent=True)
    said = ctx.meta.setdefault("dynsys.deprecated", set()) if ctx is not None else set()
    if old not in said:
        said.add(old)
        click.echo(f"Warning: {old} is deprecated; use {new}", err=True)


def _swept_and_fixed(ctx: click.Context, sweep: str | None, param: tuple[str, ...],
                     fix: tuple[str, ...], points: bool) -> tuple[Sweep, dict[str, float]]:
    """The :class:`Sweep` and the fixed values of :func:`sweep_options`' three options."""
    form = "NAME=START:STOP:N" if points else "NAME=START:STOP"
    ranges = [item for item in param if ":" in item.partition("=")[2]]
    if ranges:
        deprecated(f"--param {form} (a range)", f"--sweep {form}")
    if fix:
        deprecated("--fix NAME=VALUE", "--param NAME=VALUE")
    given = [(sweep, "--sweep")] if sweep is not None else []
    given += [(item, "--param") for item in ranges]
    if not given:
        raise click.UsageError(f"Missing option '--sweep' ({form}).", ctx)
    if len(given) > 1:
        raise click.UsageError("give one swept parameter: --sweep " + form + " once", ctx)
    swept = parse_sweep(given[0][0], given[0][1], points=points)
    option = next(p for p in ctx.command.params if p.name == "param")
    fixed = assignments(ctx, option, tuple(i for i in param if i not in ranges) + tuple(fix))
    return swept, fixed


def sweep_options(role: str, *, points: bool) -> Callable[[_F], _F]:
    """``--sweep NAME=START:STOP[:N]`` (the ``role`` parameter: "continued", "followed",
    "swept"; ``N`` only with ``points``) and ``--param NAME=VALUE`` (the others, repeatable),
    with the deprecated ``--param NAME=START:STOP[:N]`` and ``--fix NAME=VALUE``.

    The command function receives ``sweep`` (a :class:`Sweep`) and ``params`` (the fixed
    values, ``{name: value}``) instead of the options' text; a missing or twice-given swept
    parameter is a usage error (exit status 2).
    """
    form = "NAME=START:STOP:N" if points else "NAME=START:STOP"
    what = "and its N values (inclusive)" if points else "and its range (START > STOP: downward)"

    def decorate(f: _F) -> _F:
        @functools.wraps(f)
        def command(*args: Any, sweep: str | None, param: tuple[str, ...],
                    fix: tuple[str, ...], **kwargs: Any) -> Any:
            swept, fixed = _swept_and_fixed(click.get_current_context(), sweep, param, fix,
                                            points)
            return f(*args, sweep=swept, params=fixed, **kwargs)

        command = click.option("--fix", multiple=True, hidden=True, metavar="NAME=VALUE",
                               help="Deprecated: --param NAME=VALUE.")(command)
        command = click.option("--param", multiple=True, metavar="NAME=VALUE",
                               help="Another parameter held fixed; repeatable.")(command)
        command = click.option("--sweep", default=None, metavar=form,
                               help=f"The {role} parameter {what}.")(command)
        return command  # type: ignore[return-value]
    return decorate


def progress_option(f: _F) -> _F:
    """``--progress/--quiet``: progress on stderr always / never (default: when stderr is a
    terminal), for the whole command run (:func:`dynsys.core.progress.reporting`; the
    compile notice included)."""
    def enter(ctx: click.Context, param: click.Parameter, value: bool | None) -> None:
        from dynsys.core.progress import reporting

        ctx.with_resource(reporting(value))

    return click.option("--progress/--quiet", "progress", default=None, expose_value=False,
                        callback=enter,
                        help="Progress on stderr: always / never (default: when a "
                             "terminal).")(f)


def merge_params(named: Mapping[str, Any], extra: Mapping[str, Any],
                 option: str = "--param") -> dict[str, Any]:
    """``extra`` plus the options in ``named`` that were given (not ``None``).

    A parameter given both as its own option (``--gamma 1``) and in ``extra``
    (``--param gamma=2``) is refused rather than resolved silently.
    """
    out = dict(extra)
    for name, value in named.items():
        if value is None:
            continue
        if name in out:
            raise click.UsageError(f"--{name} and {option} {name}=... conflict: give one")
        out[name] = value
    return out


def output_path(path: Any, *, force: bool, what: str = "--out",
                suffixes: tuple[str, ...] | None = None, lock: bool = False) -> Any:
    """:func:`dynsys.core.outputs.check_output` with its error as a one-line usage error.

    With ``lock`` the checked path is also locked (:class:`~dynsys.core.outputs.OutputLock`)
    until the command returns: a second run writing it is refused (exit status 2), and
    :func:`~dynsys.core.outputs.write_atomic` does not replace a file that appears there
    meanwhile.
    """
    from dynsys.core.outputs import OutputError, OutputLock, check_output

    try:
        checked = check_output(path, force=force, what=what, suffixes=suffixes)
    except OutputError as exc:
        raise click.BadParameter(str(exc).removeprefix(f"{what}: "),
                                 param_hint=what) from None
    if lock:
        click.get_current_context().with_resource(OutputLock(checked))
    return checked


class _LazyGroup(click.Group):
    def list_commands(self, ctx: click.Context) -> list[str]:
        return sorted(COMMANDS)

    def get_command(self, ctx: click.Context, cmd_name: str) -> click.Command | None:
        target = COMMANDS.get(cmd_name)
        if target is None:
            return None
        module, attr = target.split(":")
        return getattr(importlib.import_module(module), attr)

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except (click.ClickException, click.exceptions.Exit, click.Abort):
            raise
        except (ValueError, TypeError, ArithmeticError, OSError, MemoryError) as exc:
            if os.environ.get("DYNSYS_DEBUG"):
                raise
            raise InputError(_one_line(exc)) from None


@click.group(cls=_LazyGroup)
@click.version_option(package_name="dynsys")
def main() -> None:
    """dynsys: analyse nonlinear dynamical systems (and soft self-propelled particles)."""


if __name__ == "__main__":
    main()
