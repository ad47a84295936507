"""Old import paths of modules that moved, kept for one release.

dynsys 0.2 grouped the flat ``dynsys.analysis`` modules into subpackages
(:mod:`dynsys.analysis.lyapunov`, :mod:`~dynsys.analysis.orbits`,
:mod:`~dynsys.analysis.continuation`, :mod:`~dynsys.analysis.attractors`), moved the sweeps to
:mod:`dynsys.sweeps`, the shared numba helpers to :mod:`dynsys.core`, and the paper's particle
study (state names, phase diagram) to :mod:`dynsys.studies.particle`.  Importing an old path
gives the module at its new path (the same object, so ``monkeypatch`` and ``isinstance`` see
one module) with a :class:`DeprecationWarning` naming the new path.  The table is
:data:`MOVED`; the finder is installed by ``import dynsys``.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
import warnings
from types import ModuleType

__all__ = ["MOVED", "install"]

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
    "dynsys.models.particle.phase_diagram": "dynsys.studies.particle.diagram",
}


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
