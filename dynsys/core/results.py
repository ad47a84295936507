r"""Shared base for analysis results: frozen dataclasses with a ``meta`` block.

Every analysis of :mod:`dynsys` (equilibria, periodic orbits, Poincaré
sections, classification) returns a frozen dataclass derived from
:class:`Result`.  The ``meta`` mapping records how the numbers were obtained
(method, tolerances, seed, parameter values, library versions), so that a
result serialised with :meth:`Result.to_json` is self-describing.

NumPy arrays become nested lists, complex numbers become ``[re, im]`` pairs
and non-finite floats become ``null`` in the JSON form (JSON has no NaN).
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["Result", "jsonable", "make_meta"]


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


def make_meta(method: str, params: Mapping[str, float] | None = None, **extra: Any) -> dict:
    """A ``meta`` block: method, parameter values, options and library versions."""
    import numba
    import scipy

    from dynsys import __version__

    meta: dict[str, Any] = {"method": method}
    if params is not None:
        meta["params"] = dict(params)
    meta.update(extra)
    meta["versions"] = {
        "dynsys": __version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "numba": numba.__version__,
    }
    return meta


@dataclasses.dataclass(frozen=True)
class Result:
    """Base class of analysis results.

    Subclasses are frozen dataclasses; they inherit :meth:`to_dict`,
    :meth:`to_json` and override :meth:`plot`.
    """

    meta: Mapping[str, Any]

    def to_dict(self) -> dict[str, Any]:
        """The result as plain JSON-compatible Python objects."""
        return {f.name: jsonable(getattr(self, f.name)) for f in dataclasses.fields(self)}

    def to_json(self, **kwargs: Any) -> str:
        """The result as a JSON string (keyword arguments go to :func:`json.dumps`)."""
        return json.dumps(self.to_dict(), **kwargs)

    def plot(self, ax: Any = None) -> Any:  # pragma: no cover - overridden
        """Plot the result on a matplotlib axis (created if ``None``); returns the axis."""
        raise NotImplementedError(f"{type(self).__name__} has no plot")


def new_axis(ax: Any) -> Any:
    """``ax``, or a fresh matplotlib axis when ``ax`` is ``None``."""
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots()
    return ax
