"""Command-line interface: ``dynsys <command> ...``.

Sub-commands live next to the analyses they drive (``classify_cli``,
``phase_diagram_cli``, ``model_cli``, ``collective.cli``) and are registered here by name.

Bad input has one error path: every value passes a shared parameter type of this module
(:class:`Number`, :class:`Count`, :data:`SEED`, :func:`assignments`), and any
:class:`ValueError` (model, limit, output and sweep errors are all ``ValueError``\\ s),
:class:`TypeError` (a value of the wrong kind, e.g. in a model file's reference table),
:class:`ArithmeticError` (an overflow that a value caused) or :class:`OSError` raised by a
command is printed as one ``Error:`` line with exit status 2, never a traceback. Set
``DYNSYS_DEBUG=1`` to see the traceback instead.
"""

from __future__ import annotations

import importlib
import math
import os
from collections.abc import Mapping
from typing import Any

import click

from dynsys.core.limits import MAX_CLI_FLOAT

__all__ = ["COMMANDS", "Count", "InputError", "Number", "SEED", "assignments", "main",
           "merge_params", "output_path"]

#: sub-command name -> "module:attribute" of a :class:`click.Command`
COMMANDS: dict[str, str] = {
    "classify": "dynsys.cli.classify:classify",
    "collective": "dynsys.cli.collective:collective",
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
            self.fail(f"{n} is not in the range {self.min}..{self.max}", param, ctx)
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
