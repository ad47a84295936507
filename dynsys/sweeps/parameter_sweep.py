r"""Parameter sweeps that checkpoint every point and resume after an interruption.

:func:`sweep` evaluates a function at every point of a rectangular parameter grid
and returns an :class:`xarray.Dataset` whose dimensions are the swept parameters
and whose variables are the quantities the function returns (numbers, booleans or
strings such as a state name). It is independent of what is computed: a
classification, a Lyapunov exponent, an order parameter of a many-particle run.

Robustness
----------
* With ``store=PATH`` each finished point is appended to a JSON-lines file and
  flushed to disk immediately, so an interrupted sweep loses at most the points in
  flight; calling :func:`sweep` again with the same arguments skips what is done.
  The store's header records the grid, the fixed arguments and the seed; resuming
  with different ones is refused rather than silently mixing results. The store is
  never deleted: it is the checkpoint, remove it yourself once the result is saved.
* The store is format ``dynsys-sweep-2``: the header and every record carry a
  checksum (the first 16 hex digits of the SHA-256 of their canonical JSON), and a
  record is used only if its checksum holds, its index is on the grid and its
  ``point`` is that grid point. A torn last line (a write cut short by a kill or a
  full disk) is cut off before new records are appended; any other damaged line is a
  :class:`SweepError` naming the line. Stores of the older format ``dynsys-sweep-1``
  are refused (their points are recomputed in a new store).
* While a sweep writes a store it holds :class:`dynsys.core.outputs.OutputLock` on it, so
  a second sweep appending to the same store is refused.
* With ``store=PATH.zarr`` the grid is cut into tiles (``tile=``, default about 64
  points: 8 × 8 on a 2-D grid) and each finished tile is written to a Zarr store
  atomically (complete or absent): see :mod:`dynsys.sweeps.tiles`. Its header also
  records the function's identity (``module:qualname``), the dynsys version and the tile
  shape; a resume recomputes no finished tile. This is the store for long sweeps: the
  JSON-lines store is one line per point and suits small ones.
* An exception at one point is recorded (variable ``error``) and the sweep goes on.
* With ``seed`` each point receives its own reproducible seed,
  ``SeedSequence([seed, flat_index])``, independent of the order of evaluation and
  of the number of workers.
* Sizes are checked before any work: at most :data:`dynsys.core.limits.MAX_GRID_POINTS`
  grid points, ``1 <= workers <=`` :data:`~dynsys.core.limits.MAX_WORKERS`.

Result types
------------
A variable whose values are all numbers or booleans is numeric: ``int64`` if every
point returned a Python or NumPy integer that fits, else ``float64`` with NaN where
a point is missing or failed, as long as every integer is exact as a float
(:math:`|n| \le 2^{53}`). Integers that would lose precision (beyond ``int64``, or
beyond :math:`2^{53}` next to floats or missing points) and every other value are
stored as text (exact decimal digits for integers; ``""`` where missing). A grid
axis of integers is ``int64`` (its points are Python ints), any other axis is
``float64``. The names ``completed``, ``error`` and the grid axes are set by the
sweep; a function that returns one of them is a :class:`SweepError`.

Parallelism
-----------
``workers=1`` runs in-process; ``workers=n`` uses a pool of processes started with
the ``spawn`` method (``fork`` would copy a parent that already runs OpenMP or
other threads, e.g. Numba's, and crash or deadlock); passing a
``dask.distributed.Client`` as ``client`` spreads points (or tiles) over a cluster
(the ``distributed`` extra); dask reruns the task of a worker that dies, and the result is
the same as a local run because every point's seed depends only on its index. The
function must then be picklable and importable by a fresh process: defined at module
level in a module or script, not in a notebook or REPL (refused before any work); in a
script, start the sweep under
``if __name__ == "__main__":``.

A worker process of the pool that dies (killed, out of memory) breaks the pool; the sweep
starts a new one and reruns the points (tiles) that were in flight, at most
:data:`POOL_RESTARTS` times, then stops with a :class:`SweepError` (the store keeps what
was finished).

Workers never outlive the sweep: an exception or Ctrl-C in the parent cancels the
pending points and terminates them, and each worker exits by itself within a
fraction of a second when its parent process dies (even by ``SIGKILL``).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import itertools
import json
import math
import multiprocessing
import numbers
import os
import pickle
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import IO, Any

import numpy as np
import xarray as xr

from dynsys.core import limits
from dynsys.core.outputs import OutputLock
from dynsys.core.progress import bar
from dynsys.core.results import version_attrs
from dynsys.sweeps.tiles import SweepError, TileStore, block_indices, default_tile

__all__ = ["SweepError", "function_identity", "plot_categorical", "read_header", "read_tiles",
           "resumes", "sweep"]

_FORMAT = "dynsys-sweep-2"
#: Times a sweep replaces a process pool broken by a dying worker before it gives up.
POOL_RESTARTS = 3
#: Seconds between a worker's checks that its parent process is still alive.
_PARENT_POLL = 0.2
_INT64 = (-(2**63), 2**63 - 1)
#: Integers beyond this magnitude are not all exact as float64.
_EXACT_FLOAT_INT = 2**53


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"))


def _checksum(obj: Any) -> str:
    """First 16 hex digits of the SHA-256 of the canonical JSON of ``obj``."""
    return hashlib.sha256(_canonical(obj).encode()).hexdigest()[:16]


def _axis(name: str, values: Sequence[float]) -> np.ndarray:
    raw = np.atleast_1d(np.asarray(values))
    if raw.ndim != 1 or raw.size == 0:
        raise SweepError(f"grid axis {name!r} must be a non-empty 1-D sequence of numbers")
    items = raw.tolist()
    try:
        if all(isinstance(v, numbers.Integral) and not isinstance(v, bool) for v in items):
            arr = np.array(items, dtype=np.int64)
        else:
            arr = raw.astype(float)
    except OverflowError:
        raise SweepError(f"grid axis {name!r} has integers beyond int64") from None
    except (TypeError, ValueError):
        raise SweepError(f"grid axis {name!r} must hold numbers") from None
    if not np.all(np.isfinite(arr)):
        raise SweepError(f"grid axis {name!r} contains NaN or inf")
    if len(np.unique(arr)) != arr.size:
        raise SweepError(f"grid axis {name!r} has repeated values")
    return arr


def _axes(grid: Mapping[str, Sequence[float]]) -> dict[str, np.ndarray]:
    if not grid:
        raise SweepError("the grid needs at least one axis")
    axes = {str(name): _axis(str(name), values) for name, values in grid.items()}
    limits.check_count("grid points", math.prod(a.size for a in axes.values()),
                       limits.MAX_GRID_POINTS)
    return axes


def _jsonable(value: Any) -> Any:
    """NumPy scalars as Python ones. Non-finite floats stay floats: :mod:`json` writes and
    reads them back as ``NaN``/``Infinity``, so a NaN result stays numeric after a resume."""
    return value.item() if isinstance(value, np.generic) else value


def _header(axes: dict[str, np.ndarray], fixed: Mapping[str, Any], seed: int | None) -> dict:
    """The store header, normalised through JSON (tuples as lists) and with its checksum."""
    header = json.loads(_canonical({
        "format": _FORMAT,
        "axes": list(axes),  # the order of the axes: the grid's keys are sorted in the file
        "grid": {k: v.tolist() for k, v in axes.items()},
        "fixed": {k: _jsonable(v) for k, v in fixed.items()},
        "seed": seed,
    }))
    return {**header, "checksum": _checksum(header)}


def _parse_header(path: Path, first: bytes) -> dict:
    """The validated header line of a store (format and checksum), or :class:`SweepError`."""
    try:
        stored = json.loads(first) if first.endswith(b"\n") else None
    except (json.JSONDecodeError, UnicodeDecodeError):
        stored = None
    if not isinstance(stored, dict) or not isinstance(stored.get("format"), str):
        raise SweepError(f"{path} is not a dynsys sweep store")
    if stored["format"] != _FORMAT:
        raise SweepError(
            f"{path} is a sweep store of format {stored['format']!r}; this version reads "
            f"{_FORMAT!r} only: delete it or use another store (its points are recomputed)"
        )
    body = {k: v for k, v in stored.items() if k != "checksum"}
    if stored.get("checksum") != _checksum(body):
        raise SweepError(f"{path}: the header fails its checksum (the store is damaged or edited)")
    return stored


def _is_tile_store(path: Path) -> bool:
    return path.suffix == ".zarr"


def read_header(path: str | os.PathLike) -> dict | None:
    """The header of a sweep store, or ``None`` if the file is missing or empty.

    A path ending in ``.zarr`` is read as a tile store
    (:meth:`dynsys.sweeps.tiles.TileStore.read_header`), whose header also has
    ``function``, ``version`` and ``tile``.

    Returns
    -------
    dict or None
        ``format``, ``axes`` (names in order), ``grid``, ``fixed``, ``seed`` and
        ``checksum`` (the checksum of the rest, also recorded as ``sweep_checksum``
        in the dataset's ``attrs``).

    Raises
    ------
    SweepError
        The file is not a store of this format, or its header fails its checksum.
    """
    p = Path(path)
    if _is_tile_store(p):
        return TileStore.read_header(p)
    if not p.is_file() or p.stat().st_size == 0:
        return None
    with p.open("rb") as fh:
        return _parse_header(p, fh.readline())


def resumes(result: str | os.PathLike, store: str | os.PathLike) -> bool:
    """Whether the dataset file ``result`` was written from the sweep checkpointed in ``store``.

    Re-running that sweep then resumes and rewrites its own result rather than
    overwriting someone else's: the file's ``sweep_checksum`` attribute equals the
    store's header checksum. A missing or unreadable ``result`` is not a resume.

    Raises
    ------
    SweepError
        ``store`` exists but is not a valid store (see :func:`read_header`).
    """
    header = read_header(store)
    if header is None or not Path(result).is_file():
        return False
    try:
        with xr.open_dataset(result) as ds:
            return ds.attrs.get("sweep_checksum") == header["checksum"]
    except (OSError, ValueError, TypeError):  # not a dataset file xarray can read
        return False


def _record(path: Path, lineno: int, line: bytes, points: list[dict[str, Any]]
            ) -> tuple[int, dict[str, Any]]:
    """Index and result of one store line, verified (checksum, index, point)."""
    where = f"{path}, line {lineno}"
    try:
        rec = json.loads(line)
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise SweepError(f"{where}: not a JSON record (the store is damaged)") from None
    if (not isinstance(rec, dict) or set(rec) != {"index", "point", "result", "checksum"}
            or not isinstance(rec["result"], dict)):
        raise SweepError(f"{where}: not a sweep record")
    if rec["checksum"] != _checksum({k: rec[k] for k in ("index", "point", "result")}):
        raise SweepError(f"{where}: the record fails its checksum (the store is damaged)")
    index = rec["index"]
    if not (isinstance(index, int) and not isinstance(index, bool)
            and 0 <= index < len(points)):
        raise SweepError(f"{where}: index {index!r} is not on the grid "
                         f"(0..{len(points) - 1})")
    if rec["point"] != points[index]:
        raise SweepError(f"{where}: point {rec['point']} is not grid point {index}, "
                         f"{points[index]}")
    return index, rec["result"]


def _read_store(path: Path, fh: IO[bytes], header: dict, points: list[dict[str, Any]]
                ) -> tuple[dict[int, dict[str, Any]], int]:
    """Completed points of an open store and the byte length of its complete lines.

    A last line without its newline is an interrupted write: it is not read, and the
    caller truncates the file to the returned length before appending.
    """
    fh.seek(0)
    first = fh.readline()
    if not first.endswith(b"\n") and (_canonical(header) + "\n").encode().startswith(first):
        return {}, 0  # empty, or only a torn header of this very sweep
    stored = _parse_header(path, first)
    if stored != header:
        diff = [k for k in header if k != "checksum" and stored.get(k) != header[k]]
        raise SweepError(
            f"{path} holds a sweep with different {', '.join(diff)}; "
            "use another store or delete it"
        )
    done: dict[int, dict[str, Any]] = {}
    end = len(first)
    for lineno, line in enumerate(fh, start=2):
        if not line.endswith(b"\n"):
            break  # torn last line
        index, result = _record(path, lineno, line, points)
        if index in done:
            raise SweepError(f"{path}, line {lineno}: grid point {index} is recorded twice")
        done[index] = result
        end += len(line)
    return done, end


def _open_store(path: Path, header: dict, points: list[dict[str, Any]]
                ) -> tuple[IO[bytes], dict[int, dict[str, Any]]]:
    """Open (or create) a store for appending; return it and the points it holds."""
    fh = path.open("a+b")
    try:
        done, end = _read_store(path, fh, header, points)
        if end == 0:
            fh.truncate(0)
            _append(fh, _canonical(header))
        elif end < fh.seek(0, os.SEEK_END):
            fh.truncate(end)
            os.fsync(fh.fileno())
    except BaseException:
        fh.close()
        raise
    return fh, done


def _append(fh: IO[bytes], line: str) -> None:
    fh.write((line + "\n").encode())
    fh.flush()
    os.fsync(fh.fileno())


def _call(func: Callable[..., Mapping[str, Any]], point: dict[str, Any],
          fixed: Mapping[str, Any], seed: int | None) -> dict[str, Any]:
    kwargs = dict(fixed)
    if seed is not None:
        kwargs["seed"] = seed
    try:
        out = func(point, **kwargs)
    except Exception as exc:  # recorded per point; the sweep goes on
        return {"error": f"{type(exc).__name__}: {exc}"}
    if not isinstance(out, Mapping):
        return {"error": f"sweep function returned {type(out).__name__}, not a mapping"}
    result = {str(k): _jsonable(v) for k, v in out.items()}
    reserved = sorted({"completed", "error", *point} & set(result))
    if reserved:
        raise SweepError(
            f"the sweep function returned {', '.join(map(repr, reserved))} at {point}: "
            f"'completed', 'error' and the grid axes ({', '.join(point)}) are set by the "
            "sweep; rename the returned quantity"
        )
    return result


def _point_seed(seed: int | None, index: int) -> int | None:
    if seed is None:
        return None
    return int(np.random.SeedSequence([seed, index]).generate_state(1, dtype=np.uint32)[0])


def _exit_with_parent(parent: int) -> None:
    """Pool initializer: ignore Ctrl-C (the parent handles it) and exit when ``parent`` dies."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(_PARENT_POLL)
        os._exit(1)

    threading.Thread(target=watch, name="dynsys-sweep-parent-watch", daemon=True).start()


@contextlib.contextmanager
def _pool(workers: int) -> Iterator[ProcessPoolExecutor]:
    """A spawn process pool that is torn down, workers killed, if the block is left early."""
    pool = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn"),
                               initializer=_exit_with_parent, initargs=(os.getpid(),))
    try:
        yield pool
    except BaseException:
        # the executor has no public way to stop running calls (before Python 3.14)
        processes = list((pool._processes or {}).values())
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in processes:
            proc.terminate()
        for proc in processes:
            proc.join(timeout=5)
        raise
    pool.shutdown()


def _call_tile(func: Callable[..., Mapping[str, Any]], points: list[dict[str, Any]],
               fixed: Mapping[str, Any], seeds: list[int | None]) -> list[dict[str, Any]]:
    """The results of the points of one tile, in order."""
    return [_call(func, pt, fixed, s) for pt, s in zip(points, seeds)]


#: One unit of work: (tag, callable, arguments); the runners yield (tag, result).
_Task = tuple[Any, Callable[..., Any], tuple[Any, ...]]


def _run(tasks: list[_Task], workers: int, client: Any) -> Iterator[tuple[Any, Any]]:
    """Run ``tasks`` in-process, on a spawn pool of ``workers`` or on a dask ``client``;
    yield ``(tag, result)`` as they finish (in any order)."""
    if client is not None:
        from dask.distributed import as_completed

        futures = {client.submit(fn, *args, pure=False): tag for tag, fn, args in tasks}
        try:
            for fut in as_completed(futures):
                yield futures[fut], fut.result()
        finally:
            client.cancel(list(futures))
        return
    if workers <= 1 or len(tasks) <= 1:
        for tag, fn, args in tasks:
            yield tag, fn(*args)
        return
    yield from _run_pool(tasks, workers)


def _run_pool(tasks: list[_Task], workers: int) -> Iterator[tuple[Any, Any]]:
    """:func:`_run` on a spawn pool; a pool broken by a dying worker (killed, out of memory)
    is replaced and the tasks that were in flight are run again, up to
    :data:`POOL_RESTARTS` times per sweep, as dask does on a cluster."""
    left = dict(enumerate(tasks))  # not yet yielded, by position
    restarts = 0
    while left:
        order = iter(list(left))
        try:
            with _pool(min(workers, len(left))) as pool:
                pending: dict[Future, int] = {}
                for k in itertools.islice(order, 2 * workers):
                    pending[pool.submit(left[k][1], *left[k][2])] = k
                while pending:
                    finished, _ = wait(pending, return_when=FIRST_COMPLETED)
                    for fut in finished:
                        k = pending.pop(fut)
                        result = fut.result()
                        tag = left.pop(k)[0]
                        yield tag, result
                        for k2 in itertools.islice(order, 1):
                            pending[pool.submit(left[k2][1], *left[k2][2])] = k2
        except BrokenProcessPool:
            restarts += 1
            if restarts > POOL_RESTARTS:
                raise SweepError(f"worker processes died {restarts} times (killed, or out of "
                                 "memory?); the finished points are in the store: re-run to "
                                 "resume") from None


def _column(vals: list[Any]) -> np.ndarray:
    """One variable's values (``None`` where missing) as an array; see "Result types"."""
    present = [v for v in vals if v is not None]
    if all(isinstance(v, int | float) for v in present):  # numbers and booleans
        ints = [v for v in present if isinstance(v, int) and not isinstance(v, bool)]
        if len(ints) == len(vals) and all(_INT64[0] <= v <= _INT64[1] for v in ints):
            return np.array(ints, dtype=np.int64)
        if all(abs(v) <= _EXACT_FLOAT_INT for v in ints):
            return np.array([np.nan if v is None else float(v) for v in vals])
    return np.array(["" if v is None else str(v) for v in vals], dtype=object)


def _to_dataset(axes: dict[str, np.ndarray], results: dict[int, dict[str, Any]],
                attrs: dict[str, Any]) -> xr.Dataset:
    shape = tuple(v.size for v in axes.values())
    n = math.prod(shape)
    keys: list[str] = []
    for rec in results.values():
        keys += [k for k in rec if k not in keys]
    data_vars = {}
    for key in keys:
        column = _column([results.get(i, {}).get(key) for i in range(n)])
        data_vars[key] = (tuple(axes), column.reshape(shape))
    done = np.zeros(n, dtype=bool)
    done[list(results)] = True
    data_vars["completed"] = (tuple(axes), done.reshape(shape))
    return xr.Dataset(data_vars, coords=dict(axes), attrs=attrs)


def function_identity(func: Callable[..., Any]) -> str:
    """``module:qualname`` of a sweep function (of its class for a callable object, of the
    wrapped function for a :func:`functools.partial`), recorded in a tile store's header."""
    target = func.func if isinstance(func, functools.partial) else func
    module = getattr(target, "__module__", None) or type(target).__module__
    qualname = getattr(target, "__qualname__", None) or type(target).__qualname__
    return f"{module}:{qualname}"


def _dataset_attrs(header: Mapping[str, Any], store: str | os.PathLike | None
                   ) -> dict[str, Any]:
    """The dataset's provenance attributes for a sweep of ``header``."""
    attrs = {
        "grid": json.dumps(header["grid"]),
        "fixed": json.dumps(header["fixed"]),
        "seed": json.dumps(header["seed"]),  # text: NetCDF-3 attributes hold no int64
        **version_attrs(),
        "store": "" if store is None else str(store),
        "sweep_checksum": header["checksum"],
    }
    if "function" in header:
        attrs["function"] = header["function"]
        attrs["tile"] = json.dumps(header["tile"])
    return attrs


def _check_tile(tile: Any, shape: tuple[int, ...]) -> tuple[int, ...]:
    if tile is None:
        return default_tile(shape)
    sizes = [tile] * len(shape) if isinstance(tile, numbers.Integral) else list(tile)
    if (len(sizes) != len(shape) or not all(isinstance(t, numbers.Integral)
                                            and not isinstance(t, bool) for t in sizes)):
        raise SweepError(f"tile must be an integer or {len(shape)} integers (one per axis), "
                         f"got {tile!r}")
    if not all(t >= 1 for t in sizes):
        raise SweepError(f"tile sizes must be >= 1, got {tile!r}")
    return tuple(min(int(t), n) for t, n in zip(sizes, shape))


def _check_workers(workers: Any, func: Callable[..., Any], fixed: Mapping[str, Any],
                   client: Any) -> None:
    if not isinstance(workers, numbers.Integral) or isinstance(workers, bool):
        raise TypeError(f"workers must be an integer, got {workers!r}")
    if not 1 <= workers <= limits.MAX_WORKERS:
        raise SweepError(f"workers must be in 1..{limits.MAX_WORKERS} (four per CPU), "
                         f"got {workers}")
    if workers == 1 or client is not None:
        return
    main_file = getattr(sys.modules["__main__"], "__file__", None)
    if (getattr(func, "__module__", None) == "__main__"
            and not (main_file and os.path.isfile(main_file))):
        raise SweepError("with workers > 1 the function must be importable by the worker "
                         "processes: move it from this interactive session into a module")
    try:
        pickle.dumps((func, fixed))
    except (pickle.PicklingError, AttributeError, TypeError) as exc:
        raise SweepError(
            "with workers > 1 the function and fixed arguments must be picklable "
            f"(define the function at module level): {exc}"
        ) from None


def sweep(
    func: Callable[..., Mapping[str, Any]],
    grid: Mapping[str, Sequence[float]],
    *,
    fixed: Mapping[str, Any] | None = None,
    store: str | os.PathLike | None = None,
    seed: int | None = None,
    workers: int = 1,
    client: Any = None,
    progress: bool | None = False,
    tile: int | Sequence[int] | None = None,
) -> xr.Dataset:
    r"""Evaluate ``func`` on every point of a parameter grid.

    Parameters
    ----------
    func
        ``func(point, **fixed[, seed=...]) -> mapping``; ``point`` maps each
        axis name to its value. The mapping's values (numbers, booleans,
        strings) become the dataset's variables; ``completed``, ``error`` and
        the axis names are reserved.
    grid
        Axis name -> values, e.g. ``{"gamma": np.linspace(-1, 3, 41),
        "b3": np.linspace(0, 1.2, 61)}``; at most
        :data:`dynsys.core.limits.MAX_GRID_POINTS` points in all.
    fixed
        Keyword arguments passed unchanged to every call (recorded in the store).
    store
        Checkpoint: a JSON-lines file (one line per point), or a folder ending in
        ``.zarr``, a tile store (:mod:`dynsys.sweeps.tiles`; needs ``zarr``). Finished
        points (tiles) are skipped on a re-run. It is locked while the sweep runs and
        never deleted.
    seed
        Base seed (an integer in ``0..2**63-1``); each point gets
        ``SeedSequence([seed, flat_index])``.
    workers, client
        Process-pool size (an integer in ``1..MAX_WORKERS``), or a
        ``dask.distributed.Client``.
    progress
        A progress bar (tqdm) on stderr with the points (tiles with a tile store) done
        and the time left: ``True`` always, ``False`` never, ``None`` when stderr is a
        terminal.
    tile
        Tile shape of a tile store: one integer for every axis or one per axis (default
        about 64 points, :func:`dynsys.sweeps.tiles.default_tile`); recorded in the
        header. Only with a ``.zarr`` store.

    Returns
    -------
    xarray.Dataset
        Dimensions: the grid axes, in order. Variables: the returned quantities
        (NaN / empty string where a point failed or is missing; types as in the
        module's "Result types"), ``error`` for failed points, ``completed``
        (bool). ``attrs`` carry the grid, fixed arguments, seed, the function's
        identity, library versions and ``sweep_checksum``, the checksum of the store
        header (see :func:`resumes`). The result does not depend on ``workers``,
        ``client``, ``store`` or ``tile``.

    Raises
    ------
    TypeError
        ``workers`` or ``seed`` is not an integer.
    SweepError
        A bad grid, ``workers`` or ``tile``, a store that is damaged, of another format
        or of another sweep, a returned quantity with a reserved name, or a tile store
        without ``zarr`` installed.
    dynsys.core.limits.LimitError
        More than :data:`dynsys.core.limits.MAX_GRID_POINTS` grid points, or a seed
        outside ``0..2**63-1``.
    dynsys.core.outputs.OutputError
        Another sweep is writing the same store.
    """
    axes = _axes(grid)
    fixed = dict(fixed or {})
    if seed is not None:
        seed = limits.check_count("seed", seed, 2**63 - 1)
    _check_workers(workers, func, fixed, client)
    if progress is not None and not isinstance(progress, bool):
        raise TypeError(f"progress must be True, False or None, got {progress!r}")
    path = None if store is None else Path(store)
    tiled = path is not None and _is_tile_store(path)
    if tile is not None and not tiled:
        raise SweepError("tile= needs a tile store (store='....zarr')")
    names = list(axes)
    points = [dict(zip(names, vals))
              for vals in itertools.product(*(a.tolist() for a in axes.values()))]
    if tiled:
        return _sweep_tiles(func, axes, points, fixed, path, seed, workers, client, progress,
                            tile)
    header = _header(axes, fixed, seed)
    results: dict[int, dict[str, Any]] = {}
    with contextlib.ExitStack() as stack:
        fh = None
        if path is not None:
            if path.is_dir():
                raise SweepError(f"store {str(path)!r} is a directory")
            path.parent.mkdir(parents=True, exist_ok=True)
            stack.enter_context(OutputLock(path))
            fh, results = _open_store(path, header, points)
            stack.enter_context(fh)
        todo = [(i, _call, (func, pt, fixed, _point_seed(seed, i)))
                for i, pt in enumerate(points) if i not in results]
        shown_bar = stack.enter_context(bar(len(points), desc="sweep", unit="point",
                                            initial=len(results), show=progress))
        finished = stack.enter_context(contextlib.closing(_run(todo, workers, client)))
        for i, res in finished:
            if fh is not None:
                rec = {"index": i, "point": points[i], "result": res}
                _append(fh, _canonical({**rec, "checksum": _checksum(rec)}))
            results[i] = res
            shown_bar.update(1)
    return _to_dataset(axes, results, {**_dataset_attrs(header, store),
                                       "function": function_identity(func)})


def _sweep_tiles(func: Callable[..., Mapping[str, Any]], axes: dict[str, np.ndarray],
                 points: list[dict[str, Any]], fixed: dict[str, Any], path: Path,
                 seed: int | None, workers: int, client: Any, progress: bool | None,
                 tile: Any) -> xr.Dataset:
    """:func:`sweep` into a tile store: a task per unfinished tile, each written atomically."""
    from dynsys.core import version
    shape = tuple(a.size for a in axes.values())
    tshape = _check_tile(tile, shape)
    header = TileStore.make_header(axes, fixed, seed, function_identity(func), version.__version__,
                                   tshape)
    if path.exists() and not path.is_dir():
        raise SweepError(f"tile store {str(path)!r} exists and is not a folder")
    path.parent.mkdir(parents=True, exist_ok=True)
    results: dict[int, dict[str, Any]] = {}
    with OutputLock(path):
        store = TileStore.open(path, header)
        done = store.finished()
        blocks = store.blocks()
        for key, block in blocks:
            if key in done:
                results.update(zip(block_indices(shape, block), store.read(key)))
        tasks: list[_Task] = []
        for key, block in blocks:
            if key not in done:
                idx = block_indices(shape, block)
                tasks.append(((key, block, idx), _call_tile,
                              (func, [points[i] for i in idx], fixed,
                               [_point_seed(seed, i) for i in idx])))
        with (bar(len(blocks), desc="sweep", unit="tile", initial=len(blocks) - len(tasks),
                  show=progress) as shown_bar,
              contextlib.closing(_run(tasks, workers, client)) as finished):
            for (key, block, idx), res in finished:
                store.write(key, block, res)
                results.update(zip(idx, res))
                shown_bar.update(1)
    return _to_dataset(axes, results, _dataset_attrs(header, path))


def plot_categorical(ds: xr.Dataset, var: str = "state", ax: Any = None,
                     markers: Mapping[str, str] | None = None) -> Any:
    """Scatter a categorical variable of a 2-D sweep (a phase diagram), one marker per value.

    Parameters
    ----------
    ds
        A 2-D dataset from :func:`sweep`; its first dimension is the x axis.
    var
        The categorical variable, e.g. the state name.
    markers
        Optional value -> matplotlib marker.
    """
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots()
    xdim, ydim = ds[var].dims
    da = ds[var].transpose(xdim, ydim)
    xs, ys = np.meshgrid(ds[xdim].values, ds[ydim].values, indexing="ij")
    default = itertools.cycle("osD^v+x*<>ph")
    for value in sorted({str(v) for v in np.ravel(da.values)} - {""}):
        mask = da.values == value
        ax.scatter(xs[mask], ys[mask], marker=(markers or {}).get(value, next(default)),
                   label=value, s=18)
    ax.set_xlabel(xdim)
    ax.set_ylabel(ydim)
    ax.legend(fontsize="small", loc="upper left", bbox_to_anchor=(1.01, 1.0))
    ax.figure.tight_layout()
    return ax


def read_tiles(path: str | os.PathLike) -> Any:
    """The (possibly partial) result of the sweep in a tile store, as a dataset.

    Works while the sweep is still running (finished tiles only) or after it was
    killed; missing points are NaN / ``""`` with ``completed`` false.

    Returns
    -------
    xarray.Dataset
        As :func:`dynsys.sweeps.parameter_sweep.sweep` returns it.

    Raises
    ------
    SweepError
        No store at ``path``, or a damaged one.
    """
    header = TileStore.read_header(path)
    if header is None:
        raise SweepError(f"no tile store at {os.fspath(path)!r}")
    store = TileStore(Path(path), header)
    axes = {a: np.asarray(header["grid"][a]) for a in header["axes"]}
    axes = {a: (v.astype(np.int64) if v.dtype.kind == "i" else v.astype(float))
            for a, v in axes.items()}
    return _to_dataset(axes, dict(store.results()), _dataset_attrs(header, path))
