"""Names of a package imported from their modules on first use (:pep:`562`).

A package ``__init__`` lists ``name -> defining module`` and gets the module-level
``__getattr__`` and ``__dir__`` from :func:`lazy_exports`: ``import dynsys.analysis.orbits``
then imports none of its modules (and no numba), and ``from dynsys.analysis.orbits import
find_equilibria`` imports only :mod:`dynsys.analysis.orbits.equilibria`.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable, Mapping
from typing import Any

__all__ = ["lazy_exports"]


def lazy_exports(package: str, namespace: dict[str, Any], exports: Mapping[str, str],
                 subpackages: Iterable[str] = ()) -> tuple[Callable[[str], Any],
                                                           Callable[[], list[str]]]:
    """The ``__getattr__`` and ``__dir__`` of ``package``.

    Parameters
    ----------
    package : str
        Dotted name of the package (its ``__name__``).
    namespace : dict
        The package's ``globals()``; a name is stored there on first access, so later
        accesses skip ``__getattr__``.
    exports : mapping of str to str
        Public name -> dotted name of the module defining it.
    subpackages : iterable of str
        Submodules available as attributes (``package.<name>``).

    Returns
    -------
    (callable, callable)
        ``__getattr__(name)`` (``AttributeError`` for an unknown name, as for any module) and
        ``__dir__()``.
    """
    subs = frozenset(subpackages)

    def __getattr__(name: str) -> Any:
        if name in exports:
            value = getattr(importlib.import_module(exports[name]), name)
        elif name in subs:
            value = importlib.import_module(f"{package}.{name}")
        else:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        namespace[name] = value
        return value

    def __dir__() -> list[str]:
        return sorted({*namespace, *exports, *subs})

    return __getattr__, __dir__
