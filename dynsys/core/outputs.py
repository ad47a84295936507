"""Output files that are never lost: checked before work, locked while written, never clobbered.

Every command or function that writes a result uses the same three steps:

1. :func:`check_output` *before* the work starts: the path is not empty, its folder
   exists (or can be made) and is writable, the needed optional writer is installed,
   and an existing file or folder is only replaced with ``force=True``;
2. :class:`OutputLock` (or :func:`locked`) from then until the result is written, so that
   a second run writing the same output is refused instead of interleaving with the first
   (a second ``dynsys`` command exits with status 2). Taking the lock notes what is at the
   output (nothing, or the file the run may replace) and removes the temporaries that
   runs killed earlier left next to it (:func:`remove_stale`);
3. :func:`write_atomic` (a sibling temporary file or folder renamed over the target),
   so that a failed write leaves the previous content, and the caller removes its
   checkpoint only after the write returned. Under the lock it first checks that the
   target is still what the lock found: a file or folder that appeared (or changed) at
   the target while the run lasted is never replaced, with or without ``force``; the
   run's result is kept beside it as ``<stem>.new-<pid><suffix>`` and the write fails.

:func:`dumps_json` is the one encoder of the JSON that dynsys prints or writes: strict
JSON, with NaN and infinities as ``null``.

All failures are :class:`OutputError` (a :class:`ValueError`), one line each.
"""

from __future__ import annotations

import contextlib
import errno
import importlib.util
import json
import os
import re
import shutil
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

__all__ = ["OutputError", "OutputLock", "check_output", "dumps_json", "locked", "pid_alive",
           "remove_dead", "remove_stale", "same_file", "write_atomic"]

#: Optional packages needed to write a suffix.
_WRITERS = {".zarr": "zarr"}

#: What is at a path: ``None`` (nothing) or its device, inode, size and modification time.
_State = tuple[int, int, int, int] | None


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
    # the folder is made when the output is locked or written, not here: a run refused after
    # this check leaves nothing behind; its nearest existing ancestor must be a writable folder
    folder, missing = _missing_folders(p)
    if not folder.is_dir():
        raise OutputError(f"{what}: cannot create folder {str(p.parent)!r}: "
                          f"{str(folder)!r} is a file")
    try:
        _probe_writable(folder)
    except OutputError as exc:
        if not missing:
            raise OutputError(f"{what}: {exc}") from None
        raise OutputError(f"{what}: cannot create folder {str(p.parent)!r}: {exc}") from None
    return p


def _missing_folders(target: Path) -> tuple[Path, list[Path]]:
    """The nearest existing ancestor of ``target``'s folder, and the folders missing below
    it, deepest first (none when the folder exists)."""
    missing = []
    folder = target.parent.absolute()
    while not folder.exists() and folder != folder.parent:
        missing.append(folder)
        folder = folder.parent
    return folder, missing


def _make_folder(target: Path) -> list[Path]:
    """Make the missing folders of ``target``'s parent; return those made, deepest first."""
    _, made = _missing_folders(target)
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputError(f"cannot create folder {str(target.parent)!r}: "
                          f"{exc.strerror or exc}") from None
    return made


def dumps_json(obj: Any, **kwargs: Any) -> str:
    """``obj`` as strict JSON text: the one encoder of every JSON that dynsys prints or writes.

    ``obj`` is converted by :func:`dynsys.core.results.jsonable` first: NumPy arrays and
    tuples become lists, NumPy scalars Python numbers, complex numbers ``[re, im]``, and
    NaN and ±inf become ``null`` (JSON has no such numbers; strict readers such as
    JavaScript's ``JSON.parse`` refuse ``NaN`` and ``Infinity``). A ``null`` is only
    a number that was not finite: whether a computation failed is said by the status and
    message of its result.

    Parameters
    ----------
    obj
        Nested dicts, lists, tuples, numbers, strings, arrays, results.
    **kwargs
        Passed to :func:`json.dumps` (``indent``, ``sort_keys``, ...).

    Raises
    ------
    TypeError
        For an object JSON cannot represent.
    """
    from dynsys.core.results import jsonable

    return json.dumps(jsonable(obj), allow_nan=False, **kwargs)


def _kept(target: Path) -> Path:
    """A free name next to ``target`` for a result that must not replace it:
    ``<stem>.new-<pid><suffix>`` (``<stem>.new-<pid>-<n><suffix>`` if that is taken)."""
    name = f"{target.stem}.new-{os.getpid()}"
    kept, n = target.with_name(name + target.suffix), 1
    while kept.exists() or kept.is_symlink():
        n += 1
        kept = target.with_name(f"{name}-{n}{target.suffix}")
    return kept


def remove_stale(path: str | os.PathLike) -> None:
    """Remove the temporaries of :func:`write_atomic` that dead processes left next to ``path``.

    These are ``.<name>.<pid>.tmp<suffix>`` files or folders and ``.<name>.<pid>.old``
    folders whose process ``pid`` is no longer alive on this machine (a run killed while
    it wrote); those of live processes, this one included, are kept. :class:`OutputLock`
    and :func:`write_atomic` call it; a lock file left by a dead process is taken over by
    the next :class:`OutputLock`.
    """
    target = Path(path)
    remove_dead(target.parent, re.compile(
        rf"\.{re.escape(target.name)}\.([0-9]+)\.(?:tmp{re.escape(target.suffix)}|old)"))


def remove_dead(folder: Path, pattern: re.Pattern[str]) -> None:
    """Remove the files and folders in ``folder`` whose names match ``pattern`` in full and
    whose first matched group, a pid, names no live process on this machine (the temporaries
    of killed runs); the others, and a missing ``folder``, are left alone."""
    try:
        names = os.listdir(folder)
    except OSError:  # no folder (yet): nothing left there
        return
    for name in names:
        match = pattern.fullmatch(name)
        if match and not pid_alive(int(next(g for g in match.groups() if g))):
            with contextlib.suppress(OSError):  # removed meanwhile by another run
                _remove(folder / name)


def write_atomic(path: str | os.PathLike, write: Callable[[Path], None]) -> Path:
    """Call ``write(tmp)`` for a sibling temporary path, then rename it over ``path``.

    The previous content of ``path`` (a file, or a folder such as a Zarr store)
    survives any failure of ``write``; the temporary is removed then. On success
    the old content is replaced in one rename (for a folder: the old one is moved
    aside first and deleted after the new one is in place). Temporaries left by
    processes that died (killed during a write) are removed first.

    While this process holds the :class:`OutputLock` of ``path``, the target must still be
    what the lock found when it was taken (or what this process last wrote there).

    Raises
    ------
    OutputError
        ``path`` appeared or changed while the lock was held: it is left as it is, and the
        new content is kept in ``<stem>.new-<pid><suffix>`` next to it (the message names
        it).
    """
    target = Path(path)
    _make_folder(target)
    remove_stale(target)
    tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp{target.suffix}")
    _remove(tmp)
    try:
        write(tmp)
    except BaseException:
        _remove(tmp)
        raise
    lock = _HELD.get(_key(target))
    if lock is not None and _state(target) != lock.found:
        kept = _kept(target)
        os.replace(tmp, kept)
        raise OutputError(f"{str(target)!r} appeared or changed while this run held its lock "
                          f"(written by another program?): it is left as it is, and this run's "
                          f"result is in {str(kept)!r}")
    if tmp.is_dir() and target.exists():
        old = target.with_name(f".{target.name}.{os.getpid()}.old")
        _remove(old)
        os.replace(target, old)
        os.replace(tmp, target)
        _remove(old)
    else:
        os.replace(tmp, target)
    if lock is not None:
        lock.found = _state(target)
    return target


def _remove(p: Path) -> None:
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p)
    elif p.exists() or p.is_symlink():
        p.unlink()


def pid_alive(pid: int) -> bool:
    """Whether a process ``pid`` runs on this machine (``False`` for pids no process has)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except OverflowError:
        return False
    except OSError as exc:
        return exc.errno == errno.EPERM
    return True


def _state(p: Path) -> _State:
    try:
        st = os.lstat(p)
    except (FileNotFoundError, NotADirectoryError):
        return None
    return st.st_dev, st.st_ino, st.st_size, st.st_mtime_ns


def _key(target: Path) -> Path:
    """The absolute path of ``target`` (its folder resolved) that :data:`_HELD` is keyed by."""
    return target.parent.resolve() / target.name


#: The locks this process holds, by :func:`_key` of the output they guard.
_HELD: dict[Path, OutputLock] = {}


class OutputLock:
    """An exclusive lock file ``<path>.lock`` naming the process that writes ``path``.

    A second run that tries to write the same output while the first is alive, in another
    process or in this one, is refused with :class:`OutputError`; a lock left by a process
    that died is taken over. Taking the lock removes the temporaries dead processes left
    next to ``path`` and notes what is at ``path`` (:attr:`found`), which
    :func:`write_atomic` requires to be unchanged when it replaces ``path``.

    Examples
    --------
    >>> with OutputLock("diagram.nc"):          # doctest: +SKIP
    ...     run_and_write()
    """

    def __init__(self, path: str | os.PathLike) -> None:
        self.target = Path(path)
        self.path = self.target.with_name(self.target.name + ".lock")
        #: What was at the target when the lock was taken (or after this process wrote it).
        self.found: _State = None
        self._key: Path | None = None
        self._made: list[Path] = []

    def _holder(self) -> int | None:
        """The pid of the live run that holds the existing lock file, or ``None`` if stale."""
        try:
            pid = int(self.path.read_text().strip() or 0)
        except (OSError, ValueError):
            return None
        if pid == os.getpid():
            return pid if _key(self.target) in _HELD else None
        return pid if pid_alive(pid) else None

    def acquire(self) -> None:
        """Take the lock.

        Raises
        ------
        OutputError
            Another live run holds it, or the lock file cannot be created.
        """
        self._made = _make_folder(self.target)
        try:
            self._take()
        except BaseException:
            self._remove_made()
            raise

    def _take(self) -> None:
        for _ in range(2):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                pid = self._holder()
                if pid is not None:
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
            self._key = _key(self.target)
            _HELD[self._key] = self
            remove_stale(self.target)
            self.found = _state(self.target)
            return
        raise OutputError(f"{str(self.path)!r}: could not take the lock")

    def release(self) -> None:
        """Remove the lock file (if this object holds the lock)."""
        if _HELD.get(self._key) is not self:
            return
        del _HELD[self._key]
        with contextlib.suppress(OSError):
            self.path.unlink()
        self._remove_made()

    def _remove_made(self) -> None:
        """Remove the folders :meth:`acquire` made, if the run left them empty."""
        for folder in self._made:
            with contextlib.suppress(OSError):
                folder.rmdir()

    def __enter__(self) -> OutputLock:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()


@contextlib.contextmanager
def locked(*paths: str | os.PathLike | None) -> Iterator[None]:
    """Hold :class:`OutputLock` on every path (in order; ``None`` entries skipped) for the
    duration of the block."""
    with contextlib.ExitStack() as stack:
        for p in paths:
            if p is not None:
                stack.enter_context(OutputLock(p))
        yield
