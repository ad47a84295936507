r"""The one result contract of :mod:`dynsys` and its one provenance builder.

Every analysis (integration, Lyapunov spectra, equilibria, periodic orbits, Poincaré
sections, detection and classification) returns a frozen dataclass derived from
:class:`Result`, whose docstring defines ``status``, ``message``, ``success`` and the
export methods once.  The ``meta`` mapping, always built by :func:`make_meta`, records how
the numbers were obtained (method, tolerances, seed, parameter values, the package versions
of :func:`versions`), so that a result serialised with :meth:`Result.to_json` is
self-describing; :func:`flat_attrs` and :func:`version_attrs` give the same provenance as
NetCDF attributes (results as :class:`xarray.Dataset`, collective simulations, sweeps).

NumPy arrays become nested lists, complex numbers become ``[re, im]`` pairs
and non-finite floats become ``null`` in the JSON form (JSON has no NaN).
"""

from __future__ import annotations

import dataclasses
import functools
import importlib.metadata
import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["VERSIONED", "Result", "flat_attrs", "jsonable", "make_meta", "version_attrs",
           "versions"]


def jsonable(x: Any) -> Any:
    """Convert ``x`` to plain JSON types (recursively).

    Objects with a ``to_dict`` method use it, other dataclasses become dicts of
    their fields, arrays and tuples become lists, complex numbers become
    ``[re, im]``, NaN and infinities become ``None``.
    """
    if dataclasses.is_dataclass(x) and callable(getattr(x, "to_dict", None)):
        return x.to_dict()
    if dataclasses.is_dataclass(x) and not isinstance(x, type):
        return {f.name: jsonable(getattr(x, f.name)) for f in dataclasses.fields(x)}
    if isinstance(x, Mapping):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, np.ndarray):
        return jsonable(x.tolist())
    if isinstance(x, list | tuple):
        return [jsonable(v) for v in x]
    if isinstance(x, complex | np.complexfloating):
        return [jsonable(float(x.real)), jsonable(float(x.imag))]
    if isinstance(x, bool | np.bool_):
        return bool(x)
    if isinstance(x, int | np.integer):
        return int(x)
    if isinstance(x, float | np.floating):
        v = float(x)
        return v if math.isfinite(v) else None
    return x


#: Packages whose versions every ``meta`` block records (``meta["versions"]``).
VERSIONED = ("dynsys", "numpy", "scipy", "numba", "sympy", "xarray")


@functools.cache
def _versions() -> tuple[tuple[str, str | None], ...]:
    """Installed versions of :data:`VERSIONED` (``None`` for a package not installed)."""
    from dynsys.core import version as dynsys_version

    def version(name: str) -> str | None:
        if name == "dynsys":
            return dynsys_version.__version__
        try:
            return importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            return None

    return tuple((name, version(name)) for name in VERSIONED)


def versions() -> dict[str, str | None]:
    """Versions of dynsys and its numerical dependencies (:data:`VERSIONED`)."""
    return dict(_versions())


def version_attrs(vers: Mapping[str, str | None] | None = None) -> dict[str, str]:
    """``vers`` (default: :func:`versions`) as NetCDF attributes ``<package>_version``."""
    return {f"{name}_version": str(v) for name, v in (vers or versions()).items()}


def make_meta(method: str, params: Mapping[str, float] | None = None,
              **options: Any) -> dict[str, Any]:
    """The ``meta`` block of a result: the one provenance builder of :mod:`dynsys`.

    Parameters
    ----------
    method
        How the numbers were obtained.
    params
        Parameter values by name (stored as ``meta["params"]``); ``None`` for batched
        results, which carry their parameter vectors as an array.
    **options
        Tolerances, step, seed, model name and any other setting, stored as given.

    Returns
    -------
    dict
        ``{"method": ..., "params": ..., **options, "versions": versions()}``.
    """
    meta: dict[str, Any] = {"method": method}
    if params is not None:
        meta["params"] = dict(params)
    meta.update(options)
    meta["versions"] = versions()
    return meta


def flat_attrs(meta: Mapping[str, Any]) -> dict[str, Any]:
    """``meta`` as NetCDF-compatible attributes (numbers and strings only).

    ``versions`` become ``<package>_version`` strings; other values that are not numbers or
    strings are stored as JSON text.
    """
    attrs: dict[str, Any] = {}
    for k, v in meta.items():
        if k == "versions":
            attrs.update(version_attrs(v))
        elif isinstance(v, str | int | float) and not isinstance(v, bool):
            attrs[k] = v
        else:
            attrs[k] = json.dumps(jsonable(v))
    return attrs


@dataclasses.dataclass(frozen=True)
class Result:
    """Base class of every analysis result of :mod:`dynsys` (the result contract).

    Subclasses are frozen dataclasses; all share these members:

    ``status``
        Integer outcome code: a scalar for a single result, an integer array ``(k,)``
        (one code per trajectory, initial condition or parameter point) for a batched
        one.  ``>= 0`` is success, negative is failure.  Integration-based results use
        the codes of :mod:`dynsys.integration.steps` (:data:`~dynsys.integration.steps.SUCCESS`,
        :data:`~dynsys.integration.steps.TERMINAL_EVENT`,
        :data:`~dynsys.integration.steps.DIVERGED`, ...; meanings in
        :data:`~dynsys.integration.steps.STATUS_MESSAGES`); other results document their
        own negative codes.  A named outcome (an attractor type, a state name) is never a
        status: it lives in ``kind`` or ``state``.
    ``message``
        Human-readable outcome: a string, or a tuple of strings matching a batched
        ``status``.
    ``success``
        ``status >= 0`` (a bool, or a boolean array for a batched result).
    ``meta``
        Provenance from :func:`make_meta`: method, parameters, tolerances, seed and the
        package versions ``meta["versions"]``.
    :meth:`to_dict`, :meth:`to_json`
        Plain JSON form (``to_dict`` includes ``success``).
    :meth:`to_xarray`
        Batched results only: an :class:`xarray.Dataset` over the batch dimension, with
        :func:`flat_attrs` of ``meta`` as attributes.
    :meth:`plot`
        Where a picture fits; returns the matplotlib axis.

    ``status``, ``message`` and ``meta`` are keyword-only fields with defaults (success,
    empty, no provenance), so subclasses may declare positional fields.
    """

    status: Any = dataclasses.field(default=0, kw_only=True)
    message: Any = dataclasses.field(default="", kw_only=True)
    meta: Mapping[str, Any] = dataclasses.field(default_factory=dict, kw_only=True)

    @property
    def success(self) -> Any:
        """``status >= 0``: a bool, or a boolean array for a batched result."""
        ok = np.asarray(self.status) >= 0
        return bool(ok) if ok.ndim == 0 else ok

    def to_dict(self) -> dict[str, Any]:
        """The result as plain JSON-compatible Python objects (every field and ``success``)."""
        d = {f.name: jsonable(getattr(self, f.name)) for f in dataclasses.fields(self)}
        d["success"] = jsonable(self.success)
        return d

    def to_json(self, **kwargs: Any) -> str:
        """The result as a JSON string (keyword arguments go to :func:`json.dumps`)."""
        return json.dumps(self.to_dict(), **kwargs)

    def to_xarray(self) -> Any:  # pragma: no cover - overridden by batched results
        """The batched result as an :class:`xarray.Dataset`."""
        raise NotImplementedError(f"{type(self).__name__} is not batched")

    def plot(self, ax: Any = None) -> Any:  # pragma: no cover - overridden
        """Plot the result on a matplotlib axis (created if ``None``); returns the axis."""
        raise NotImplementedError(f"{type(self).__name__} has no plot")


def new_axis(ax: Any) -> Any:
    """``ax``, or a fresh matplotlib axis when ``ax`` is ``None``."""
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots()
    return ax
