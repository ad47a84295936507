"""Output files that are never lost: checked before work, locked while written, never clobbered.

Every command or function that writes a result uses the same three steps:

1. :func:`check_output` *before* the work starts: the path is not empty, its folder
   exists (or can be made) and is writable, the needed optional writer is installed,
   and an existing file or folder is only replaced with ``force=True``;
2. :class:`OutputLock` while the run lasts, so that a second run writing the same
   output is refused instead of interleaving with the first;
3. :func:`write_atomic` (a sibling temporary file or folder renamed over the target),
   so that a failed write leaves the previous content, and the caller removes its
   checkpoint only after the write returned.

All failures are :class:`OutputError` (a :class:`ValueError`), one line each.
"""

from __future__ import annotations

import contextlib
import errno
import importlib.util
import os
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path

__all__ = ["OutputError", "OutputLock", "check_output", "locked", "same_file", "write_atomic"]

#: Optional packages needed to write a suffix.
_WRITERS = {".zarr": "zarr"}


class OutputError(ValueError):
    """An output path that cannot or must not be written."""


def same_file(a: str | os.PathLike, b: str | os.PathLike) -> bool:
    """Whether two paths name the same file (resolving links and ``..``; either may not exist)."""
    pa, pb = Path(a), Path(b)
    if pa.exists() and pb.exists():
        return os.path.samefile(pa, pb)
    return pa.resolve() == pb.resolve()


def _probe_writable(folder: Path) -> None:
    """Create and remove a file in ``folder``: the only reliable test (read-only mounts, ACLs)."""
    probe = folder / f".dynsys-probe-{os.getpid()}"
    try:
        probe.touch()
        probe.unlink()
    except OSError as exc:
        raise OutputError(f"cannot write in {str(folder)!r}: {exc.strerror}") from None


def check_output(path: str | os.PathLike, *, force: bool = False, what: str = "output",
                 suffixes: tuple[str, ...] | None = None) -> Path:
    """Validate an output path before any work is done; return it as a :class:`Path`.

    Parameters
    ----------
    path
        The file (or, for ``.zarr``, folder) to be written.
    force
        Allow replacing an existing file or folder.
    what
        Name of the option for messages (``"--out"``).
    suffixes
        Allowed suffixes (e.g. ``(".nc", ".zarr")``), or ``None`` for any.

    Raises
    ------
    OutputError
        Empty path, wrong suffix, a missing writer package, an existing target
        without ``force``, a directory where a file is wanted, or a folder that
        cannot be created or written.
    """
    text = os.fspath(path)
    if not str(text).strip():
        raise OutputError(f"{what}: empty path")
    p = Path(text)
    if suffixes is not None and p.suffix not in suffixes:
        raise OutputError(f"{what}: {text!r} must end in {' or '.join(suffixes)}")
    package = _WRITERS.get(p.suffix)
    if package is not None and importlib.util.find_spec(package) is None:
        raise OutputError(f"{what}: writing {p.suffix!r} needs the optional {package!r} package "
                          "(pip install 'dynsys[io]')")
    if p.is_dir() and p.suffix not in _WRITERS:
        raise OutputError(f"{what}: {text!r} is a directory")
    if (p.exists() or p.is_symlink()) and not force:
        raise OutputError(f"{what}: {text!r} exists; pass --force (force=True) to replace it")
    folder = p.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"{what}: cannot create folder {str(folder)!r}: "
                          f"{exc.strerror or exc}") from None
    _probe_writable(folder)
    return p


def write_atomic(path: str | os.PathLike, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp)`` for a sibling temporary path, then rename it over ``path``.

    The previous content of ``path`` (a file, or a folder such as a Zarr store)
    survives any failure of ``write``; the temporary is removed then. On success
    the old content is replaced in one rename (for a folder: the old one is moved
    aside first and deleted after the new one is in place).
    """
    target = Path(path)
    tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp{target.suffix}")
    _remove(tmp)
    try:
        write(tmp)
    except BaseException:
        _remove(tmp)
        raise
    if tmp.is_dir() and target.exists():
        old = target.with_name(f".{target.name}.{os.getpid()}.old")
        _remove(old)
        os.replace(target, old)
        os.replace(tmp, target)
        _remove(old)
    else:
        os.replace(tmp, target)
    return target


def _remove(p: Path) -> None:
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p)
    elif p.exists() or p.is_symlink():
        p.unlink()


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except OSError as exc:
        return exc.errno == errno.EPERM
    return True


class OutputLock:
    """An exclusive lock file ``<path>.lock`` naming the process that writes ``path``.

    A second run that tries to write the same output while the first is alive is
    refused with :class:`OutputError`; a lock left by a process that died is
    taken over.

    Examples
    --------
    >>> with OutputLock("diagram.nc"):          # doctest: +SKIP
    ...     run_and_write()
    """

    def __init__(self, path: str | os.PathLike) -> None:
        target = Path(path)
        self.path = target.with_name(target.name + ".lock")

    def acquire(self) -> None:
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                try:
                    pid = int(self.path.read_text().strip() or 0)
                except (OSError, ValueError):
                    pid = 0
                if pid and _pid_alive(pid) and pid != os.getpid():
                    raise OutputError(
                        f"{str(self.path)!r}: another run (pid {pid}) is writing this output"
                    ) from None
                self.path.unlink(missing_ok=True)  # stale: its process is gone
                continue
            except OSError as exc:
                raise OutputError(f"cannot create lock {str(self.path)!r}: "
                                  f"{exc.strerror}") from None
            with os.fdopen(fd, "w") as fh:
                fh.write(str(os.getpid()))
            return
        raise OutputError(f"{str(self.path)!r}: could not take the lock")

    def release(self) -> None:
        with contextlib.suppress(OSError):
            self.path.unlink()

    def __enter__(self) -> OutputLock:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


@contextlib.contextmanager
def locked(*paths: str | os.PathLike) -> Iterator[None]:
    """Hold :class:`OutputLock` on every path (in order) for the duration of the block."""
    with contextlib.ExitStack() as stack:
        for p in paths:
            stack.enter_context(OutputLock(p))
        yield
