"""Parameter sweeps: checkpointed, resumable, on worker processes or a dask cluster.

:mod:`~dynsys.sweeps.parameter_sweep`
    :func:`sweep` of any function over a parameter grid, JSON-lines or tiled stores, resume,
    :func:`read_tiles`.
:mod:`~dynsys.sweeps.tiles`
    The Zarr tile store (:class:`TileStore`) with its checksums and format checks.
"""

from __future__ import annotations

from dynsys._lazy import lazy_exports

#: public name -> module that defines it (imported on first access)
_EXPORTS: dict[str, str] = {
    "SweepError": "dynsys.sweeps.parameter_sweep",
    "read_tiles": "dynsys.sweeps.parameter_sweep",
    "sweep": "dynsys.sweeps.parameter_sweep",
    "TileStore": "dynsys.sweeps.tiles",
}

__all__ = [
    "SweepError",
    "TileStore",
    "read_tiles",
    "sweep",
]

__getattr__, __dir__ = lazy_exports(__name__, globals(), _EXPORTS)
