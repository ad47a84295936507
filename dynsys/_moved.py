"""Old import paths of modules that moved, kept for one release.

dynsys 0.2 grouped the flat ``dynsys.analysis`` modules into subpackages
(:mod:`dynsys.analysis.lyapunov`, :mod:`~dynsys.analysis.orbits`,
:mod:`~dynsys.analysis.continuation`, :mod:`~dynsys.analysis.attractors`), moved the sweeps to
:mod:`dynsys.sweeps`, the shared numba helpers to :mod:`dynsys.core`, and the paper's particle
study (state names, phase diagram) to :mod:`dynsys.studies.particle`.  Importing an old path
gives the module at its new path (the same object, so ``monkeypatch`` and ``isinstance`` see
one module) with a :class:`DeprecationWarning` naming the new path.  The table is
:data:`MOVED`; the finder is installed by ``import dynsys``.  Names that left a module that
stays (:data:`MOVED_NAMES`) are found through its ``__getattr__`` (:func:`forwarder`), with
the same warning.  (``dynsys.models.particle.phase_diagram`` is that name, the function,
not the module, which is :mod:`dynsys.studies.particle.diagram`.)
"""

from __future__ import annotations

import functools
import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
import warnings
from collections.abc import Callable
from types import ModuleType
from typing import Any

__all__ = ["MOVED", "MOVED_NAMES", "forwarder", "install", "renamed"]

_A = "dynsys.analysis"

#: old dotted module path -> new dotted module path
MOVED: dict[str, str] = {
    f"{_A}.scipy_lyapunov": f"{_A}.lyapunov.scipy_lyapunov",
    f"{_A}.renormalisation": "dynsys.core.linalg",
    f"{_A}.linear_solve": "dynsys.core.linalg",
    f"{_A}.sparse_linear": "dynsys.core.sparse_linear",
    **{f"{_A}.{m}": f"{_A}.orbits.{m}" for m in (
        "equilibria", "scipy_equilibria", "periodic", "scipy_periodic", "poincare",
        "shooting", "floquet")},
    **{f"{_A}.{m}": f"{_A}.continuation.{m}" for m in (
        "arclength", "branch", "cycles", "codim2")},
    **{f"{_A}.{m}": f"{_A}.attractors.{m}" for m in (
        "detection", "classification", "basins", "following", "orbit_diagram")},
    f"{_A}.sweeps": "dynsys.sweeps.parameter_sweep",
    f"{_A}.tiles": "dynsys.sweeps.tiles",
    "dynsys.integration.jit": "dynsys.core.jit",
    "dynsys.models.particle.naming": "dynsys.studies.particle.naming",
}


_STUDY = "dynsys.studies.particle"

#: module that stays -> {name that left it: module that defines it now}
MOVED_NAMES: dict[str, dict[str, str]] = {
    f"{_A}.orbits.poincare": dict.fromkeys(("OrbitDiagram", "orbit_diagram"),
                                           f"{_A}.attractors.orbit_diagram"),
    "dynsys.sweeps.tiles": {"read_tiles": "dynsys.sweeps.parameter_sweep"},
    "dynsys.models.particle": dict.fromkeys(
        ("STATE_NAMES", "boundary_lines", "classify_particle", "classify_point",
         "particle_state", "phase_diagram", "plot_phase_diagram"), _STUDY),
}


def forwarder(module: str) -> Callable[[str], Any]:
    """The module-level ``__getattr__`` of ``module``: the names of :data:`MOVED_NAMES` that
    left it, found at their new module with a :class:`DeprecationWarning`."""
    moved = MOVED_NAMES[module]

    def __getattr__(name: str) -> Any:
        if name not in moved:
            raise AttributeError(f"module {module!r} has no attribute {name!r}")
        warnings.warn(f"{module}.{name} has moved to {moved[name]}.{name}; the old name is "
                      "kept for one release", DeprecationWarning, stacklevel=2)
        return getattr(importlib.import_module(moved[name]), name)

    return __getattr__


class _MovedFinder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Finds the old paths of :data:`MOVED` and loads them as the module at the new path."""

    def __init__(self) -> None:
        self._specs: dict[str, importlib.machinery.ModuleSpec] = {}

    def find_spec(self, fullname: str, path: object = None, target: object = None
                  ) -> importlib.machinery.ModuleSpec | None:
        if fullname not in MOVED:
            return None
        return importlib.util.spec_from_loader(fullname, self)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        new = MOVED[spec.name]
        warnings.warn(f"{spec.name} has moved to {new}; the old path is kept for one release",
                      DeprecationWarning, stacklevel=2)
        module = importlib.import_module(new)
        self._specs[spec.name] = module.__spec__  # the import system sets the old path's
        return module

    def exec_module(self, module: ModuleType) -> None:
        # the module keeps its own spec (reload, pickling by module path)
        module.__spec__ = self._specs.pop(module.__spec__.name)


def install() -> None:
    """Put the finder on :data:`sys.meta_path` (once)."""
    if not any(isinstance(f, _MovedFinder) for f in sys.meta_path):
        sys.meta_path.append(_MovedFinder())


def renamed(**old_to_new: str) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Decorator: keyword arguments renamed in dynsys 0.2, accepted under their old names
    (``old=value`` is passed on as ``new=value``) with a :class:`DeprecationWarning`; giving
    both is a :class:`TypeError`."""

    def decorate(func: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(func)
        def wrapper(*args: Any, **kwargs: Any) -> Any:
            for old, new in old_to_new.items():
                if old in kwargs:
                    if new in kwargs:
                        raise TypeError(f"{func.__name__}() got both {old!r} (the old name) "
                                        f"and {new!r}")
                    warnings.warn(f"{func.__name__}(): the argument {old!r} is now called "
                                  f"{new!r}; the old name is kept for one release",
                                  DeprecationWarning, stacklevel=2)
                    kwargs[new] = kwargs.pop(old)
            return func(*args, **kwargs)

        return wrapper

    return decorate
