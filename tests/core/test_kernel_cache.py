"""The kernel cache on disk: what is read, how it is written, which directory is used.

A cached module is read only as a regular file of bounded size, without blocking; a failed
write leaves no temporary file; temporaries of dead processes are removed; the directory must
be the user's own and not writable by others.  Each refusal is one
:class:`~dynsys.core.kernel_source.UnsafeKernelError` naming the file and the fix.
"""

from __future__ import annotations

import contextlib
import errno
import os
import subprocess
import sys
import threading
from collections.abc import Callable
from pathlib import Path

import pytest
import sympy as sp

from dynsys import ODE
from dynsys.core import compile, limits

DOCS = Path(__file__).resolve().parents[2] / "docs" / "security.md"
x = sp.Symbol("x", real=True)
POSIX = pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="needs POSIX files and modes")


@pytest.fixture
def cache(tmp_path, monkeypatch) -> Path:
    """A private, empty kernel cache directory for this test."""
    monkeypatch.setenv("DYNSYS_CACHE_DIR", str(tmp_path / "cache"))
    return compile.cache_dir()


def _module(cache: Path, key: str) -> Path:
    return cache / f"dynsys_kernels_{key}.py"


def _no_source() -> str:
    raise AssertionError("a cached module was expected, not a cache miss")


def _raised(call: Callable[[], object], unblock: Callable[[], None] = lambda: None
            ) -> BaseException:
    """The exception ``call()`` raises, run in a thread given 60 s: a regression that blocks
    fails the test instead of hanging the run (``unblock`` then releases the thread)."""
    outcome: list[BaseException | None] = []

    def run() -> None:
        try:
            call()
        except BaseException as exc:  # handed to the test
            outcome.append(exc)
        else:
            outcome.append(None)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    thread.join(60)
    if thread.is_alive():
        unblock()
        pytest.fail("the call blocked for 60 s")
    assert outcome[0] is not None, "the call was expected to fail"
    return outcome[0]


@POSIX
def test_fifo_in_place_of_a_module_is_refused_without_blocking(cache):
    key = "a1" * 12
    fifo = _module(cache, key)
    os.mkfifo(fifo)

    def unblock() -> None:  # a reader blocked in open() returns once a writer comes and goes
        with contextlib.suppress(OSError):
            os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))

    exc = _raised(lambda: compile.load_generated_module(key, _no_source), unblock)
    assert isinstance(exc, compile.UnsafeKernelError)
    assert str(exc) == (f"refusing to load the cached kernel module {fifo}: not a regular file "
                        "(delete it to regenerate)")
    assert f"dynsys_kernels_{key}" not in sys.modules


@POSIX
@pytest.mark.skipif(not os.path.exists("/dev/zero"), reason="needs /dev/zero")
def test_symlink_to_a_device_is_refused_and_to_a_file_is_followed_and_verified(cache):
    key = "b2" * 12
    _module(cache, key).symlink_to("/dev/zero")
    exc = _raised(lambda: compile.load_generated_module(key, _no_source))
    assert isinstance(exc, compile.UnsafeKernelError)
    assert "not a regular file (delete it to regenerate)" in str(exc)
    key = "b3" * 12
    elsewhere = cache.parent / "elsewhere.py"
    elsewhere.write_text("import os\n")
    _module(cache, key).symlink_to(elsewhere)
    with pytest.raises(compile.UnsafeKernelError, match="not a dynsys kernel module"):
        compile.load_generated_module(key, _no_source)


def test_oversized_module_is_refused_before_it_is_read(cache):
    key = "c3" * 12
    path = _module(cache, key)
    with path.open("wb") as f:
        f.truncate(limits.MAX_KERNEL_MODULE_BYTES + 1)  # sparse: no disk space, no memory
    exc = _raised(lambda: compile.load_generated_module(key, _no_source))
    assert isinstance(exc, compile.UnsafeKernelError)
    assert str(exc) == (
        f"refusing to load the cached kernel module {path}: size in bytes "
        f"({limits.MAX_KERNEL_MODULE_BYTES + 1}) exceeds the limit of "
        f"{limits.MAX_KERNEL_MODULE_BYTES} (dynsys.core.limits.MAX_KERNEL_MODULE_BYTES) "
        "(delete it to regenerate)")


def test_limit_is_generous_for_a_large_model():
    from dynsys.models.lattice import lorenz96

    model = lorenz96(200)
    source = compile._model_source(model, compile._model_key(model))
    assert 1000 * len(source.encode()) < limits.MAX_KERNEL_MODULE_BYTES


def test_full_disk_leaves_no_temporary_and_says_so(cache, monkeypatch):
    model = ODE("full disk", [x], [-x + 0.3519])
    key = compile._model_key(model)
    source = compile._model_source(model, key)

    def full(self: Path, data: str, encoding: str | None = None) -> int:
        self.open("w").close()  # created, then nothing fits
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(Path, "write_text", full)
    with pytest.raises(OSError, match=r"cannot write the kernel module .*dynsys_kernels_.*: "
                                      r"No space left on device \(free space there, or set "
                                      r"DYNSYS_CACHE_DIR") as info:
        compile.load_generated_module(key, lambda: source)
    assert info.value.errno == errno.ENOSPC
    assert os.listdir(cache) == []
    assert f"dynsys_kernels_{key}" not in sys.modules


def test_temporaries_of_dead_processes_are_removed_when_a_module_is_written(cache):
    child = subprocess.Popen([sys.executable, "-c", ""])
    child.wait()
    dead, alive = child.pid, os.getpid()
    stale = [f".dynsys_kernels_{'d4' * 12}.py.{dead}.tmp.py",
             f"dynsys_kernels_{'d5' * 12}.{dead}.tmp"]
    kept = [f".dynsys_kernels_{'d6' * 12}.py.{alive}.tmp.py", f"other.{dead}.tmp"]
    for name in stale + kept:
        (cache / name).touch()
    model = ODE("stale", [x], [-x + 0.2207])
    key = compile._model_key(model)
    path = _module(cache, key)
    compile._write_module(path, compile._model_source(model, key))
    assert sorted(os.listdir(cache)) == sorted([path.name, *kept])


@POSIX
def test_cache_directory_must_be_private_and_yours(cache, monkeypatch):
    assert cache.stat().st_mode & 0o777 == 0o700  # created so
    for mode in (0o770, 0o707, 0o777):
        cache.chmod(mode)
        with pytest.raises(compile.UnsafeKernelError,
                           match=rf"refusing to use the kernel cache .*: it is writable by group "
                                 rf"or others \(mode {mode:o}\).*chmod 700.*DYNSYS_CACHE_DIR"):
            compile.cache_dir()
    cache.chmod(0o755)  # readable by others is not a risk
    assert compile.cache_dir() == cache
    uid = os.geteuid()
    monkeypatch.setattr(os, "geteuid", lambda: uid + 1)
    with pytest.raises(compile.UnsafeKernelError, match=rf"owned by uid {uid}, not by you"):
        compile.load_generated_module("e7" * 12, _no_source)


def test_the_check_is_of_the_form_not_of_the_values_as_documented():
    """docs/security.md says that an edited constant passes the source check: it does (the
    cache directory is trusted like the code), and the doc states the size limit."""
    model = ODE("form", [x], [-x + 0.6101])
    source = compile._model_source(model, compile._model_key(model))
    edited = source.replace("0.6101", "6.101")
    assert edited != source
    compile.verify_kernel_source(edited)
    doc = " ".join(DOCS.read_text().split())
    assert f"`MAX_KERNEL_MODULE_BYTES` ({limits.MAX_KERNEL_MODULE_BYTES} bytes" in doc
