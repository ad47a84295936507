r"""A Zarr tile store for long parameter sweeps: a tile is either complete or absent.

:func:`dynsys.sweeps.parameter_sweep.sweep` with ``store="NAME.zarr"`` splits its grid into
rectangular *tiles* (blocks of consecutive grid points, e.g. 8 × 8 of a 2-D grid) and
computes and stores a tile at a time. This module is that store.

Layout (Zarr format 3, a folder)::

    NAME.zarr/zarr.json            root group; attribute "dynsys_sweep" = the header
    NAME.zarr/tiles/zarr.json      group of the finished tiles
    NAME.zarr/tiles/3.1/           tile (3, 1): group with attributes "tile", "block",
        values/<var>               "checksum"; one array per returned quantity, of the
        present/<var>              tile's shape, and a boolean mask of where it was returned

Guarantees
----------
* **Atomic tiles.** A tile is written into a hidden sibling folder
  (``tiles/.partial-...``), its files are flushed to disk (fsync), and it is renamed to
  its final name in one :func:`os.rename`, which POSIX makes atomic. A reader or a resumed
  sweep sees each tile complete or not at all; partial folders left by a killed run are
  deleted when the store is opened again. The store's creation is atomic the same way.
* **Exact values.** Each quantity is stored with the narrowest type that holds all its
  values in the tile exactly (``int64``, ``float64`` with NaN/inf, ``bool``, text) and
  as JSON text otherwise, so a tile read back gives the very Python values the function
  returned: a sweep resumed from tiles equals one that ran through.
* **Checksums.** Each tile records the checksum of its canonical JSON (as the JSON-lines
  store does for each record); a tile whose content fails it is refused when read.
* **A store belongs to one sweep.** The header holds the format, the axes and their
  values, the fixed arguments, the seed, the function's identity (``module:qualname``),
  the dynsys version and the tile shape; a sweep with any of them different is refused
  (:class:`~dynsys.sweeps.parameter_sweep.SweepError`) instead of mixing results.

Zarr is optional (the ``io`` and ``dev`` extras); without it a tile store is refused with
an error naming the package to install. Only a local (or network-mounted POSIX) folder is
supported: the atomic rename is what makes a tile complete.

References
----------
Zarr storage specification version 3, https://zarr-specs.readthedocs.io/en/latest/v3/core/
"""

from __future__ import annotations

import contextlib
import hashlib
import itertools
import json
import math
import os
import shutil
import uuid
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from dynsys import _moved

__all__ = ["FORMAT", "SweepError", "TileStore", "default_tile", "tile_blocks"]

#: Format tag in the header of a tile store.
FORMAT = "dynsys-tiles-1"
#: Target number of grid points in a default tile.
_TILE_POINTS = 64
_INT64 = (-(2**63), 2**63 - 1)
_PARTIAL = ".partial-"


class SweepError(ValueError):
    """Invalid sweep arguments or a store that does not match them (also
    :class:`dynsys.sweeps.parameter_sweep.SweepError`)."""


def _zarr() -> Any:
    try:
        import zarr
    except ImportError:
        raise SweepError("a Zarr tile store (store='....zarr') needs the optional 'zarr' "
                           "package: pip install 'dynsys[io]' (or use a .jsonl store)") from None
    return zarr


def _canonical(obj: Any) -> str:
    return json.dumps(obj, sort_keys=True, separators=(",", ":"))


def _checksum(obj: Any) -> str:
    return hashlib.sha256(_canonical(obj).encode()).hexdigest()[:16]


def default_tile(shape: Sequence[int]) -> tuple[int, ...]:
    """A tile shape of about 64 points: 64 for one axis, 8 × 8 for two, 4 × 4 × 4 for three.

    Each axis gets :math:`\\lceil 64^{1/d} \\rceil` points (at most the axis length), ``d``
    the number of axes.
    """
    side = max(1, math.ceil(_TILE_POINTS ** (1.0 / len(shape)) - 1e-9))
    return tuple(min(side, n) for n in shape)


def tile_blocks(shape: Sequence[int], tile: Sequence[int]
                ) -> list[tuple[tuple[int, ...], tuple[slice, ...]]]:
    """The tiles of a grid of ``shape``: ``(key, slices)`` in C order of their keys.

    Tile ``key = (k_0, k_1, ...)`` covers grid indices ``k_i * tile_i`` up to (excluding)
    ``min((k_i + 1) * tile_i, shape_i)`` along axis ``i``; edge tiles are smaller.
    """
    counts = [math.ceil(n / t) for n, t in zip(shape, tile)]
    return [(key, tuple(slice(k * t, min((k + 1) * t, n)) for k, t, n in zip(key, tile, shape)))
            for key in itertools.product(*(range(c) for c in counts))]


def block_indices(shape: Sequence[int], block: Sequence[slice]) -> list[int]:
    """Flat (C-order) grid indices of the points of a tile, in C order within the tile."""
    ranges = [range(s.start, s.stop) for s in block]
    return [int(np.ravel_multi_index(ix, tuple(shape))) for ix in itertools.product(*ranges)]


def _key_name(key: Sequence[int]) -> str:
    return ".".join(str(k) for k in key)


# --------------------------------------------------------------------------- encoding

def _kind(values: list[Any]) -> str:
    """Storage kind of one quantity's present values in a tile (see "Exact values")."""
    if all(isinstance(v, bool) for v in values):
        return "bool"
    if all(isinstance(v, int) and not isinstance(v, bool) and _INT64[0] <= v <= _INT64[1]
           for v in values):
        return "int64"
    if all(isinstance(v, float) for v in values):
        return "float64"
    if all(isinstance(v, str) for v in values):
        return "str"
    return "json"


_FILL = {"bool": False, "int64": 0, "float64": np.nan, "str": "", "json": ""}


def _encode(kind: str, vals: list[Any], mask: Sequence[bool]) -> np.ndarray:
    """Values (any where ``mask`` is false) as an array of ``kind``, fill where not present."""
    fill = _FILL[kind]
    if kind == "json":
        return np.array([json.dumps(v) if m else fill for v, m in zip(vals, mask)],
                        dtype=object)
    return np.array([v if m else fill for v, m in zip(vals, mask)],
                    dtype=object if kind == "str" else kind)


def _decode(kind: str, arr: np.ndarray, mask: np.ndarray) -> list[Any]:
    """Python values of a stored array (``None`` where not present)."""
    if kind == "json":
        return [json.loads(str(v)) if m else None for v, m in zip(arr, mask)]
    if kind == "str":
        return [str(v) if m else None for v, m in zip(arr, mask)]
    return arr.tolist()  # int64 -> int, float64 -> float, bool -> bool


def _fsync_tree(root: Path) -> None:
    for folder, _, files in os.walk(root):
        for name in files:
            fd = os.open(os.path.join(folder, name), os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        _fsync_dir(Path(folder))


def _fsync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):  # not every file system lets a folder be fsynced
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


class TileStore:
    """A sweep's tile store on disk (see the module docstring for layout and guarantees).

    Open it with :meth:`open`; :func:`dynsys.sweeps.parameter_sweep.sweep` does this for a
    ``store`` ending in ``.zarr``.

    Attributes
    ----------
    path
        The store's folder.
    header
        The validated header (``format``, ``axes``, ``grid``, ``fixed``, ``seed``,
        ``function``, ``version``, ``tile``, ``checksum``).
    """

    def __init__(self, path: Path, header: dict[str, Any]) -> None:
        self.path = path
        self.header = header
        self.shape = tuple(len(header["grid"][a]) for a in header["axes"])
        self.tile = tuple(header["tile"])

    # ---------------------------------------------------------------- header
    @staticmethod
    def read_header(path: str | os.PathLike) -> dict[str, Any] | None:
        """The validated header of the store at ``path``, or ``None`` if there is none.

        Raises
        ------
        SweepError
            ``path`` is a folder that is not a tile store of this format, or its header
            fails its checksum.
        """
        p = Path(path)
        if not p.exists():
            return None
        meta = p / "zarr.json"
        if not p.is_dir() or not meta.is_file():
            raise SweepError(f"{p} is not a dynsys tile store (no zarr.json)")
        try:
            stored = json.loads(meta.read_text()).get("attributes", {}).get("dynsys_sweep")
        except (OSError, ValueError, AttributeError):
            stored = None
        if not isinstance(stored, dict) or not isinstance(stored.get("format"), str):
            raise SweepError(f"{p} is a Zarr store but not a dynsys sweep store")
        if stored["format"] != FORMAT:
            raise SweepError(f"{p} is a sweep store of format {stored['format']!r}; this "
                               f"version reads {FORMAT!r}: delete it or use another store")
        body = {k: v for k, v in stored.items() if k != "checksum"}
        if stored.get("checksum") != _checksum(body):
            raise SweepError(f"{p}: the header fails its checksum (the store is damaged "
                               "or edited)")
        return stored

    @classmethod
    def make_header(cls, axes: Mapping[str, np.ndarray], fixed: Mapping[str, Any],
                    seed: int | None, function: str, version: str,
                    tile: Sequence[int]) -> dict[str, Any]:
        """The header of a new store, normalised through JSON, with its checksum."""
        header = json.loads(_canonical({
            "format": FORMAT,
            "axes": list(axes),
            "grid": {k: np.asarray(v).tolist() for k, v in axes.items()},
            "fixed": {k: v.item() if isinstance(v, np.generic) else v for k, v in fixed.items()},
            "seed": seed,
            "function": function,
            "version": version,
            "tile": [int(t) for t in tile],
        }))
        return {**header, "checksum": _checksum(header)}

    @classmethod
    def open(cls, path: str | os.PathLike, header: dict[str, Any]) -> TileStore:
        """Open the store at ``path`` for the sweep of ``header``, creating it if missing.

        Partial tiles left by a killed run are removed.

        Raises
        ------
        SweepError
            Zarr is not installed, ``path`` is something else, or the store holds another
            sweep (the message names what differs).
        """
        zarr = _zarr()
        p = Path(path)
        stored = cls.read_header(p)
        if stored is None:
            tmp = p.with_name(f"{_PARTIAL}{p.name}-{uuid.uuid4().hex}")
            try:
                root = zarr.open_group(str(tmp), mode="w", zarr_format=3,
                                       attributes={"dynsys_sweep": header})
                root.create_group("tiles")
                _fsync_tree(tmp)
                os.rename(tmp, p)  # atomic: a store exists with its header or not at all
                _fsync_dir(p.parent)
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
            stored = header
        elif stored != header:
            diff = [k for k in header if k != "checksum" and stored.get(k) != header[k]]
            raise SweepError(f"{p} holds a sweep with different {', '.join(diff)}; "
                               "use another store or delete it")
        store = cls(p, stored)
        for leftover in (p / "tiles").glob(f"{_PARTIAL}*"):
            shutil.rmtree(leftover, ignore_errors=True)
        return store

    # ---------------------------------------------------------------- tiles
    def blocks(self) -> list[tuple[tuple[int, ...], tuple[slice, ...]]]:
        """All tiles of the grid (see :func:`tile_blocks`)."""
        return tile_blocks(self.shape, self.tile)

    def finished(self) -> set[tuple[int, ...]]:
        """Keys of the tiles on disk (complete by construction)."""
        keys = set()
        for entry in (self.path / "tiles").iterdir():
            if entry.is_dir() and not entry.name.startswith("."):
                with contextlib.suppress(ValueError):
                    keys.add(tuple(int(k) for k in entry.name.split(".")))
        return keys

    def write(self, key: Sequence[int], block: Sequence[slice],
              results: Sequence[Mapping[str, Any]]) -> None:
        """Write one tile atomically: ``results`` for its points in C order within the tile."""
        zarr = _zarr()
        tshape = tuple(s.stop - s.start for s in block)
        if len(results) != math.prod(tshape):
            raise ValueError(f"tile {tuple(key)} has {math.prod(tshape)} points, "
                             f"got {len(results)} results")
        keys: list[str] = []
        for rec in results:
            keys += [k for k in rec if k not in keys]
        name = _key_name(key)
        tiles = self.path / "tiles"
        tmp = tiles / f"{_PARTIAL}{name}-{uuid.uuid4().hex}"
        final = tiles / name
        try:
            group = zarr.open_group(str(tmp), mode="w", zarr_format=3, attributes={
                "tile": list(key), "block": [[s.start, s.stop] for s in block],
                "checksum": _checksum({"tile": list(key), "results": list(results)}),
                "kinds": {},
            })
            values, present = group.create_group("values"), group.create_group("present")
            kinds = {}
            for var in keys:
                vals = [rec.get(var) for rec in results]
                mask = np.array([var in rec for rec in results])
                kinds[var] = kind = _kind([v for v, m in zip(vals, mask) if m])
                data = _encode(kind, vals, mask).reshape(tshape)
                dtype = str if kind in ("str", "json") else kind
                arr = values.create_array(var, shape=tshape, chunks=tshape, dtype=dtype,
                                          fill_value=_FILL[kind])
                arr[...] = data
                pm = present.create_array(var, shape=tshape, chunks=tshape, dtype="bool",
                                          fill_value=False)
                pm[...] = mask.reshape(tshape)
            group.attrs["kinds"] = kinds
            _fsync_tree(tmp)
            if final.exists():  # a tile computed twice (a duplicate task): identical content
                return
            os.rename(tmp, final)
            _fsync_dir(tiles)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)

    def read(self, key: Sequence[int]) -> list[dict[str, Any]]:
        """The results of a finished tile, in C order within it, checksum verified."""
        zarr = _zarr()
        where = self.path / "tiles" / _key_name(key)
        try:
            group = zarr.open_group(str(where), mode="r")
            attrs = dict(group.attrs)
            kinds: dict[str, str] = attrs["kinds"]
            n = math.prod(e - s for s, e in attrs["block"])
            results: list[dict[str, Any]] = [{} for _ in range(n)]
            for var, kind in kinds.items():
                mask = np.ravel(group[f"present/{var}"][...])
                vals = _decode(kind, np.ravel(group[f"values/{var}"][...]), mask)
                for rec, v, m in zip(results, vals, mask):
                    if m:
                        rec[var] = v
        except (KeyError, OSError, ValueError, TypeError) as exc:
            raise SweepError(f"{where}: not a readable tile ({type(exc).__name__}: {exc}); "
                               "delete the tile folder to recompute it") from None
        if attrs.get("checksum") != _checksum({"tile": list(key), "results": results}):
            raise SweepError(f"{where}: the tile fails its checksum (damaged or edited); "
                               "delete the tile folder to recompute it")
        return results

    def results(self) -> Iterator[tuple[int, dict[str, Any]]]:
        """``(flat index, result)`` of every point of every finished tile."""
        done = self.finished()
        for key, block in self.blocks():
            if key in done:
                yield from zip(block_indices(self.shape, block), self.read(key))


__getattr__ = _moved.forwarder(__name__)
