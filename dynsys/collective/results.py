"""Labelled results: recorded observables and snapshots as an :class:`xarray.Dataset`.

Layout of a simulation result ``ds``:

* ``ds[name]`` over dimension ``time`` for every scalar observable
  (``phi``, ``phi_v``, ``kinetic_energy``, ``mean_s`` for models I/II;
  ``phi_v`` and ``phi_v_<species>`` for Vicsek);
* snapshots over ``frame`` (coordinate ``frame_time``) and ``particle``:
  ``r`` and ``v`` with component dimension ``axis`` (x, y), ``S`` with ``component``
  (xx, xy), or ``theta``/``species`` for Vicsek, and the box sides
  ``box_lx``/``box_ly`` per frame (the box changes under compression);
* ``attrs``: model name, every parameter as ``param_<name>``, ``seed``, ``dt``,
  ``noise`` convention, integration scheme, the number of ``steps`` integrated, the
  ``run_digest`` of the run's plan and the package versions ``<package>_version`` of
  :func:`dynsys.core.results.versions`.

Every function that runs or reads a collective computation (:func:`~dynsys.collective.simulate`,
:func:`~dynsys.collective.density_ramp`, :func:`~dynsys.collective.protocols.band_collision`,
:func:`load`, :func:`run_to_file`) returns a :class:`CollectiveResult`: the result contract of
:class:`dynsys.core.results.Result` (``status``, ``message``, ``meta`` from
:func:`~dynsys.core.results.make_meta`, ``to_dict``, ``to_xarray``, ``plot``) around that
Dataset.  It also reads like the Dataset (``res["phi"]``, ``res.attrs``, ``res.phi_v.plot()``,
``"theta" in res``), so code written for the Dataset keeps working; ``res.to_xarray()`` is the
Dataset itself.

Files ending in ``.zarr`` are written with Zarr (if installed), anything else as
NetCDF through SciPy (``engine="scipy"``, no extra dependency). :func:`save` writes
atomically and reads the file back before it replaces anything; :func:`run_to_file`
runs a checkpointed computation into a file so that neither the result nor the
checkpoint can be lost (see :mod:`dynsys.core.outputs`).
"""

from __future__ import annotations

import dataclasses
import os
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from dynsys.core.outputs import (
    OutputError,
    OutputLock,
    check_output,
    remove_stale,
    write_atomic,
)
from dynsys.core.results import Result, jsonable, make_meta, new_axis, version_attrs

from .box import Box
from .state import ParticleState, VicsekState

_DIMS = {
    "r": ("frame", "particle", "axis"),
    "v": ("frame", "particle", "axis"),
    "S": ("frame", "particle", "component"),
    "theta": ("frame", "particle"),
}


#: ``attrs`` keys that are provenance of the run, not of the package (versions are separate).
_RUN_KEYS = ("model", "seed", "dt", "steps", "scheme", "noise_increment", "run_digest",
             "relax_time", "n", "t_reverse", "reversed_particles")


@dataclasses.dataclass(frozen=True, eq=False)
class CollectiveResult(Result):
    r"""A collective computation (a simulation, a density ramp, a band collision, a file read
    back) under the result contract of :class:`~dynsys.core.results.Result`.

    Attributes
    ----------
    dataset
        The :class:`xarray.Dataset` (layout in :mod:`dynsys.collective.results`); also what
        :meth:`to_xarray` returns.  Item access, ``in`` and unknown attributes go to it, so a
        ``CollectiveResult`` reads like the Dataset: ``res["phi"]``, ``res.attrs["seed"]``,
        ``res.sizes``, ``res.phi_v.plot()``.
    status, message
        0 and ``"success: ..."``: a run that fails raises instead
        (:class:`~dynsys.collective.simulation.SimulationDiverged`, ``ValueError``), so every
        returned result is a success.
    meta
        :func:`~dynsys.core.results.make_meta` of the run: ``method`` (the integration
        scheme), ``params`` (the model's parameters, from the ``param_<name>`` attributes),
        model, seed, dt, steps, ``run_digest`` where present, and the package versions.
    """

    dataset: xr.Dataset

    @classmethod
    def of(cls, ds: xr.Dataset, what: str = "simulation") -> CollectiveResult:
        """Wrap ``ds``, building ``meta`` from its attributes (see the class docstring)."""
        attrs = dict(ds.attrs)
        params = {k[len("param_"):]: v for k, v in attrs.items() if k.startswith("param_")}
        run = {k: attrs[k] for k in _RUN_KEYS if k in attrs}
        method = str(run.pop("scheme", what))
        sizes = ", ".join(f"{k}={v}" for k, v in ds.sizes.items())
        return cls(dataset=ds, status=0, message=f"success: {what} of {attrs.get('model', '?')}"
                                                 f" ({sizes})",
                   meta=make_meta(method, params=params, result=what, **run))

    def __getitem__(self, key: Any) -> Any:
        return self.dataset[key]

    def __contains__(self, key: Any) -> bool:
        return key in self.dataset

    def __getattr__(self, name: str) -> Any:
        # only reached for names that are not fields or methods; guard the field itself so
        # that copying or unpickling a half-built instance cannot recurse
        if name == "dataset" or name.startswith("__"):
            raise AttributeError(name)
        return getattr(self.dataset, name)

    def to_xarray(self) -> xr.Dataset:
        """The Dataset (not a copy)."""
        return self.dataset

    def to_dict(self) -> dict[str, Any]:
        """``status``, ``message``, ``success``, ``meta``, the dataset's ``sizes`` and every
        one-dimensional variable with its coordinate (the recorded observables; snapshots and
        kymographs, which can be large, are left to :meth:`to_xarray`)."""
        series = {name: {"dim": var.dims[0], "values": jsonable(var.values)}
                  for name, var in self.dataset.data_vars.items() if var.ndim == 1}
        coords = {name: jsonable(self.dataset[name].values) for name in self.dataset.dims
                  if name in self.dataset.coords}
        return {"status": self.status, "message": self.message, "success": self.success,
                "meta": jsonable(self.meta), "sizes": dict(self.dataset.sizes),
                "coords": coords, "series": series}

    def plot(self, names: list[str] | None = None, ax: Any = None) -> Any:
        """The one-dimensional variables ``names`` (default: all over the first such
        dimension, e.g. the order parameters over ``time``) against their coordinate."""
        ax = new_axis(ax)
        one_d = [n for n, v in self.dataset.data_vars.items() if v.ndim == 1]
        if names is None:
            dim = self.dataset[one_d[0]].dims[0] if one_d else None
            names = [n for n in one_d if self.dataset[n].dims[0] == dim]
        for name in names:
            var = self.dataset[name]
            if var.ndim != 1:
                raise ValueError(f"{name!r} is not one-dimensional (dims {var.dims})")
            ax.plot(self.dataset[var.dims[0]].values, var.values, lw=0.9, label=name)
        if names:
            ax.set_xlabel(self.dataset[names[0]].dims[0])
            ax.legend(fontsize="small")
        return ax


def as_dataset(result: CollectiveResult | xr.Dataset) -> xr.Dataset:
    """The Dataset of a :class:`CollectiveResult` (a Dataset is returned as it is)."""
    if isinstance(result, CollectiveResult):
        return result.dataset
    if isinstance(result, xr.Dataset):
        return result
    raise TypeError(f"expected a CollectiveResult or an xarray.Dataset, got "
                    f"{type(result).__name__}")


def build_dataset(records: dict[str, list[float]], record_times: list[float],
                  frames: dict[str, list[np.ndarray]], frame_times: list[float],
                  attrs: dict[str, Any]) -> xr.Dataset:
    """Assemble the result's :class:`~xarray.Dataset` from recorded lists (see module
    docstring)."""
    data: dict[str, Any] = {name: ("time", np.asarray(values)) for name, values in records.items()}
    for name, stack in frames.items():
        if name == "species":
            data[name] = ("particle", np.asarray(stack[-1], dtype=np.int32))
        elif name in ("box_lx", "box_ly"):
            data[name] = ("frame", np.asarray(stack))
        else:
            data[name] = (_DIMS[name], np.asarray(stack))
    coords: dict[str, Any] = {"time": np.asarray(record_times),
                              "frame_time": ("frame", frame_times)}
    if "r" in frames:
        coords["axis"] = ["x", "y"]
    if "S" in frames:
        coords["component"] = ["xx", "xy"]
    return xr.Dataset(data, coords=coords, attrs={**attrs, **version_attrs()})


def snapshot(state: ParticleState | VicsekState) -> dict[str, np.ndarray]:
    """Copies of a state's arrays plus the box sides, as recorded in a frame."""
    out: dict[str, Any] = {k: v.copy() for k, v in state.arrays().items()}
    out["box_lx"] = state.box.lx
    out["box_ly"] = state.box.ly
    return out


def state_from_dataset(ds: CollectiveResult | xr.Dataset,
                       frame: int = -1) -> ParticleState | VicsekState:
    """Rebuild the state recorded in ``frame`` of a result (a :class:`CollectiveResult` or its
    Dataset), e.g. to continue a run."""
    ds = as_dataset(ds)
    box = Box(float(ds["box_lx"][frame]), float(ds["box_ly"][frame]))
    time = float(ds["frame_time"][frame])
    step = int(round(time / float(ds.attrs["dt"])))
    r = ds["r"][frame].values
    if "theta" in ds:
        return VicsekState(r, ds["theta"][frame].values, ds["species"].values.astype(np.int64),
                           box, step, time)
    return ParticleState(r, ds["v"][frame].values, ds["S"][frame].values, box, step, time)


#: Suffixes :func:`run_to_file` writes.
SUFFIXES = (".nc", ".zarr")
_INT32 = range(-2**31, 2**31)
_INT64 = range(-2**63, 2**63)


def _encode_wide_ints(attrs: dict[str, Any]) -> dict[str, Any]:
    """NetCDF 3 has no 64-bit integers: integer attributes beyond int32 (a seed of up to
    ``2**63 - 1``, more than ``2**31`` steps) are written as decimal strings."""
    return {k: str(v) if isinstance(v, int | np.integer) and not isinstance(v, bool)
            and int(v) not in _INT32 else v for k, v in attrs.items()}


def _decode_wide_ints(attrs: dict[str, Any]) -> dict[str, Any]:
    """Inverse of :func:`_encode_wide_ints`."""
    return {k: int(v) if isinstance(v, str) and re.fullmatch(r"-?[0-9]+", v)
            and int(v) in _INT64 and int(v) not in _INT32 else v for k, v in attrs.items()}


def _open(path: Path) -> xr.Dataset:
    """Open a result lazily (Zarr for ``*.zarr``, NetCDF otherwise)."""
    if path.suffix == ".zarr":
        return xr.open_zarr(path)
    ds = xr.open_dataset(path, engine="scipy")
    ds.attrs = _decode_wide_ints(ds.attrs)
    return ds


def _same_last(a: xr.DataArray, b: xr.DataArray) -> bool:
    """Whether two variables agree in their last entry along the first dimension (or value)."""
    x, y = (v.values if v.ndim == 0 else v[-1].values for v in (a, b))
    return np.array_equal(x, y, equal_nan=y.dtype.kind in "fc")


def _verify(path: Path, ds: xr.Dataset) -> None:
    """Raise :class:`OutputError` unless ``path`` reads back with ``ds``'s sizes and last rows."""
    with _open(path) as back:
        same = (dict(back.sizes) == dict(ds.sizes) and set(back.data_vars) == set(ds.data_vars)
                and all(_same_last(back[name], var) for name, var in ds.data_vars.items()))
    if not same:
        raise OutputError(f"{str(path)!r} does not read back as written (sizes or final "
                          "values differ)")


def save(ds: CollectiveResult | xr.Dataset, path: str | os.PathLike) -> Path:
    """Write a result to ``path`` atomically and verified; an existing ``path`` is replaced.

    NetCDF (SciPy engine) or, for ``*.zarr``, Zarr.  The result is written to a temporary
    sibling, read back (sizes of all dimensions and the last entry of every variable
    compared), and only then renamed over ``path``, so a failed or short write (disk
    full, read-only folder) leaves the previous content untouched.

    Raises
    ------
    OutputError
        The folder cannot be written, ``path`` is a directory (other than a Zarr store),
        Zarr is not installed, or the file does not read back.
    OSError
        The write itself failed.
    """
    ds = as_dataset(ds)
    path = check_output(path, force=True, what="output")

    def write(tmp: Path) -> None:
        if tmp.suffix == ".zarr":
            ds.to_zarr(tmp, mode="w-")
        else:
            ds.assign_attrs(_encode_wide_ints(ds.attrs)).to_netcdf(tmp, engine="scipy")
        _verify(tmp, ds)

    return write_atomic(path, write)


def load(path: str | os.PathLike) -> CollectiveResult:
    """Read a result written by :func:`save` (fully loaded into memory)."""
    with _open(Path(path)) as ds:
        return CollectiveResult.of(ds.load(), "file " + Path(path).name)


def checkpoint_for(out: str | os.PathLike) -> Path:
    """The checkpoint :func:`run_to_file` keeps next to ``out``: ``<out>.checkpoint.npz``."""
    out = Path(out)
    return out.with_name(out.name + ".checkpoint.npz")


def _completed(out: Path, digest: str) -> CollectiveResult | None:
    """The result in ``out`` if it is the complete run ``digest``; ``None`` otherwise."""
    try:
        with _open(out) as ds:
            return (CollectiveResult.of(ds.load(), "file " + out.name)
                    if ds.attrs.get("run_digest") == digest else None)
    except Exception:  # missing, unreadable or foreign: not this run's result
        return None


def run_to_file(out: str | os.PathLike,
                run: Callable[[Path], CollectiveResult | xr.Dataset], *,
                force: bool = False, digest: str | None = None, what: str = "out",
                report: Callable[[str], None] | None = None) -> CollectiveResult:
    """Compute ``run(checkpoint)`` and store its result in ``out`` so that nothing is lost.

    1. With ``digest`` (``attrs["run_digest"]`` of the expected result, see
       :func:`~dynsys.collective.simulation.plan_digest`) and without ``force``: if ``out``
       already holds that complete result, it is loaded and returned, nothing is run.
    2. ``out`` is checked before any work (:func:`dynsys.core.outputs.check_output`: suffix
       ``.nc`` or ``.zarr``, writable folder, Zarr installed, an existing ``out`` only
       replaced with ``force``).
    3. An :class:`~dynsys.core.outputs.OutputLock` on ``out`` is held while the run and the
       write last: a second concurrent run writing ``out`` is refused.
    4. ``run`` gets the checkpoint path :func:`checkpoint_for` (``out``): it resumes from
       it if it exists and leaves it in place (as :func:`~dynsys.collective.simulate` and
       :func:`~dynsys.collective.density_ramp` do).
    5. :func:`save` writes ``out`` atomically and verified; only then is the checkpoint
       removed.  If the write fails, the checkpoint stays and calling again resumes.

    Parameters
    ----------
    out
        Output file (``.nc``) or Zarr store (``.zarr``).
    run
        ``run(checkpoint) -> Dataset``, e.g.
        ``lambda ck: simulate(model, state, t, checkpoint=ck)``.
    force
        Replace an existing ``out`` (and recompute a complete one).
    digest
        Run digest identifying a complete ``out`` (step 1); ``None`` skips that step.
    what
        Name of the output in messages (``"--out"`` for the CLI).
    report
        Called with a one-line message on resuming, skipping and writing.

    Raises
    ------
    OutputError
        ``out`` is not acceptable (step 2), another run holds the lock, or the written
        file does not read back.
    OSError
        The write failed (the checkpoint is kept).
    """
    say = report or (lambda text: None)
    out = Path(out)
    if digest is not None and not force and out.exists():
        done = _completed(out, digest)
        if done is not None:
            remove_stale(out)  # of a run killed after its result was in place
            say(f"{out} already holds the complete result of this run; nothing to do")
            return done
    out = check_output(out, force=force, what=what, suffixes=SUFFIXES)
    checkpoint = checkpoint_for(out)
    with OutputLock(out):
        if checkpoint.exists():
            say(f"resuming from {checkpoint}")
        ds = run(checkpoint)
        if not isinstance(ds, CollectiveResult):
            ds = CollectiveResult.of(as_dataset(ds), "run")
        save(ds, out)
        checkpoint.unlink(missing_ok=True)
    say(f"wrote {out}")
    return ds
