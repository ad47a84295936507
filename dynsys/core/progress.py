"""Progress on stderr: bars, stage lines and a notice when kernels are compiled.

Long computations say what they are doing through calls that cost next to nothing when
nobody shows them:

* :func:`advance` — units of work done (a value followed, a point of a continued branch);
  it moves the bar of the innermost :func:`task`, if any;
* :func:`stage` — one line naming what runs now (a batched kernel that has no finer steps);
* :func:`compile_notice` — the first compilation in the process prints
  :data:`COMPILE_NOTICE` once; numba's ``"numba:compile"`` event (fired for real
  compilations only, not for loads from numba's cache) calls it, and so does
  :func:`dynsys.core.compile.load_generated_module` when it generates a model's kernels.

Nothing is shown unless a block of code runs inside :func:`reporting`: ``show=True`` always,
``False`` never, ``None`` when stderr is a terminal (the command line's default, so piped or
captured stderr gets no bars).  Called from Python without :func:`reporting`, the library is
silent.  Everything goes to stderr; stdout is never written.

:func:`bar` is the one tqdm bar factory (the sweeps' bar and :func:`task` use it).
"""

from __future__ import annotations

import contextlib
import sys
from collections.abc import Iterator
from contextvars import ContextVar
from typing import Any

__all__ = ["COMPILE_NOTICE", "advance", "bar", "compile_notice", "reporting", "shown",
           "stage", "task"]

#: The line printed before the first compilation of a process.
COMPILE_NOTICE = "compiling kernels (first run only; later runs load them from the cache)..."

_SHOW: ContextVar[bool] = ContextVar("dynsys_progress_show", default=False)
_ACTIVE: ContextVar[Any] = ContextVar("dynsys_progress_bar", default=None)
_noticed = False


def _resolve(show: bool | None) -> bool:
    if show is None:
        isatty = getattr(sys.stderr, "isatty", None)
        return bool(isatty and isatty())
    if not isinstance(show, bool):
        raise TypeError(f"show must be True, False or None, got {show!r}")
    return show


def bar(total: int | None, *, desc: str, unit: str = "it", initial: int = 0,
        show: bool | None = None) -> Any:
    """A tqdm bar on stderr.

    Parameters
    ----------
    total
        Units of work in all (``None``: unknown, a counter).
    desc, unit
        The bar's label and the name of one unit.
    initial
        Units already done (a resumed sweep).
    show
        ``True`` always, ``False`` never, ``None`` when stderr is a terminal.

    Returns
    -------
    tqdm.tqdm
        Disabled (every call a no-op) when not shown.
    """
    from tqdm import tqdm  # not tqdm.auto: its notebook bar needs ipywidgets

    return tqdm(total=total, initial=initial, unit=unit, desc=desc, file=sys.stderr,
                disable=not _resolve(show), dynamic_ncols=True, smoothing=0.1)


def shown() -> bool:
    """Whether progress is shown here (inside :func:`reporting` with a true setting)."""
    return _SHOW.get()


def _write(text: str) -> None:
    if _ACTIVE.get() is not None:
        from tqdm import tqdm

        tqdm.write(text, file=sys.stderr)  # above the bar, which is redrawn below
    else:
        print(text, file=sys.stderr, flush=True)


def stage(text: str) -> None:
    """Print ``text`` as one line on stderr, if progress is shown."""
    if _SHOW.get():
        _write(text)


def compile_notice() -> None:
    """Print :data:`COMPILE_NOTICE` on stderr the first time it is called in this process
    while progress is shown; afterwards do nothing."""
    global _noticed
    if _SHOW.get() and not _noticed:
        _noticed = True
        _write(COMPILE_NOTICE)


def advance(n: int = 1) -> None:
    """Count ``n`` units of work done on the bar of the innermost :func:`task` (no-op
    without one)."""
    active = _ACTIVE.get()
    if active is not None:
        active.update(n)


@contextlib.contextmanager
def task(desc: str, *, total: int | None = None, unit: str = "it") -> Iterator[Any]:
    """A bar (:func:`bar`, shown if :func:`shown`) that :func:`advance` moves while the block
    runs; yields it (``set_postfix_str`` etc. work, and are no-ops when not shown)."""
    with bar(total, desc=desc, unit=unit, show=_SHOW.get()) as b:
        token = _ACTIVE.set(b if _SHOW.get() else None)
        try:
            yield b
        finally:
            _ACTIVE.reset(token)


def _compile_listener() -> Any:
    """A numba event listener calling :func:`compile_notice` when a compilation starts."""
    from numba.core import event

    class _Listener(event.Listener):
        def on_start(self, ev: Any) -> None:
            compile_notice()

        def on_end(self, ev: Any) -> None:
            pass

    return _Listener()


@contextlib.contextmanager
def reporting(show: bool | None = None) -> Iterator[None]:
    """Show progress inside the block: ``show`` True (always), False (never), None (when
    stderr is a terminal).

    While it is shown, a listener on numba's ``"numba:compile"`` event is installed, so that
    the first compilation prints :data:`COMPILE_NOTICE` (numba is imported only then).
    """
    on = _resolve(show)
    token = _SHOW.set(on)
    try:
        if on:
            from numba.core import event

            with event.install_listener("numba:compile", _compile_listener()):
                yield
        else:
            yield
    finally:
        _SHOW.reset(token)
