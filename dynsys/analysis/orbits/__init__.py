"""Invariant sets of one system at one parameter point: equilibria, periodic orbits, sections.

:mod:`~dynsys.analysis.orbits.equilibria`
    Equilibria and fixed points by batched Newton, with their linear type.
:mod:`~dynsys.analysis.orbits.poincare`
    Poincaré (first-return) maps of flows, themselves maps that every analysis accepts.
:mod:`~dynsys.analysis.orbits.periodic`
    Periodic orbits by single or multiple shooting, with Floquet multipliers.
:mod:`~dynsys.analysis.orbits.shooting`, :mod:`~dynsys.analysis.orbits.floquet`
    The multiple-shooting system and the periodic Schur factorisation of its monodromy.
:mod:`~dynsys.analysis.orbits.scipy_equilibria`, :mod:`~dynsys.analysis.orbits.scipy_periodic`
    The same on SciPy (``root``, ``solve_ivp``), the independent check.
"""

from __future__ import annotations

from dynsys._lazy import lazy_exports

#: public name -> module that defines it (imported on first access)
_EXPORTS: dict[str, str] = {
    "EquilibriaResult": "dynsys.analysis.orbits.equilibria",
    "Equilibrium": "dynsys.analysis.orbits.equilibria",
    "find_equilibria": "dynsys.analysis.orbits.equilibria",
    "PeriodicOrbit": "dynsys.analysis.orbits.periodic",
    "find_periodic_orbit": "dynsys.analysis.orbits.periodic",
    "floquet_stability": "dynsys.analysis.orbits.periodic",
    "PoincareMap": "dynsys.analysis.orbits.poincare",
    "map_orbit": "dynsys.analysis.orbits.poincare",
    "principal_section": "dynsys.analysis.orbits.poincare",
    "MultipleShooting": "dynsys.analysis.orbits.shooting",
}

__all__ = [
    "EquilibriaResult",
    "Equilibrium",
    "MultipleShooting",
    "PeriodicOrbit",
    "PoincareMap",
    "find_equilibria",
    "find_periodic_orbit",
    "floquet_stability",
    "map_orbit",
    "principal_section",
]

__getattr__, __dir__ = lazy_exports(__name__, globals(), _EXPORTS)
