"""Reading a file that may not be what its name says: regular files only, never blocking,
of bounded size.

A path given as a model file, or found in the kernel cache, may name a FIFO (opening it for
reading waits for a writer, for ever), a device (``/dev/zero`` reads without end) or a file
of gigabytes.  :func:`read_regular_file` opens it without blocking, checks through the open
descriptor that it is a regular file (so the file checked is the file read; a symbolic link
is followed and what it points at is checked) and reads at most a named limit of
:mod:`dynsys.core.limits`.
"""

from __future__ import annotations

import os
import stat
from collections.abc import Callable
from pathlib import Path

from dynsys.core import limits

__all__ = ["read_regular_file"]


def read_regular_file(path: Path, limit: str, error: Callable[[str], Exception]) -> bytes:
    """The bytes of the regular file ``path``, of at most ``dynsys.core.limits.<limit>`` bytes.

    Parameters
    ----------
    path
        The file to read.
    limit
        Name of the size limit in :mod:`dynsys.core.limits` (``"MAX_MODEL_FILE_BYTES"``),
        read when called.
    error
        Makes the exception raised when the file cannot be opened or is not a regular file,
        from its message (an exception class, such as a caller's own error type).

    Raises
    ------
    Exception
        ``error(message)``, the message ``"<path>: cannot read: <reason>"`` or
        ``"<path>: not a regular file"`` (a FIFO, a device, a directory, or a link to one).
    LimitError
        If the file is larger than the limit (``"<path>: size in bytes (<n>) exceeds ..."``).
    """
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    except OSError as exc:
        raise error(f"{path}: cannot read: {exc.strerror}") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise error(f"{path}: not a regular file")
        limits.check_limit(f"{path}: size in bytes", info.st_size, limit)
    except BaseException:
        os.close(fd)
        raise
    with os.fdopen(fd, "rb") as f:
        data = f.read(getattr(limits, limit) + 1)  # the file may have grown since fstat
    limits.check_limit(f"{path}: size in bytes", len(data), limit)
    return data
