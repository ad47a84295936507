"""Attractors: detection and classification, basins, attractors followed across a parameter.

:mod:`~dynsys.analysis.attractors.detection`
    What one trajectory settles on: equilibrium, cycle, torus, chaos or divergence.
:mod:`~dynsys.analysis.attractors.mappers`
    Initial conditions mapped to attractors: each detected once, the rest recognised.
:mod:`~dynsys.analysis.attractors.classification`
    Every attractor of a system at one point, from a box of initial conditions.
:mod:`~dynsys.analysis.attractors.basins`
    Basin fractions and basins of attraction on a grid.
:mod:`~dynsys.analysis.attractors.following`
    Attractors followed across a parameter, with hysteresis.
:mod:`~dynsys.analysis.attractors.orbit_diagram`
    Orbit (bifurcation) diagrams with their period doublings and windows.
"""

from __future__ import annotations

from dynsys._lazy import lazy_exports

#: public name -> module that defines it (imported on first access)
_EXPORTS: dict[str, str] = {
    "Attractor": "dynsys.analysis.attractors.detection",
    "DetectOptions": "dynsys.analysis.attractors.detection",
    "detect": "dynsys.analysis.attractors.detection",
    "Classification": "dynsys.analysis.attractors.classification",
    "classify": "dynsys.analysis.attractors.classification",
    "AttractorMapper": "dynsys.analysis.attractors.mappers",
    "MappedICs": "dynsys.analysis.attractors.mappers",
    "same_attractor": "dynsys.analysis.attractors.mappers",
    "BasinFractions": "dynsys.analysis.attractors.basins",
    "Basins": "dynsys.analysis.attractors.basins",
    "basin_fractions": "dynsys.analysis.attractors.basins",
    "basins_of_attraction": "dynsys.analysis.attractors.basins",
    "FollowResult": "dynsys.analysis.attractors.following",
    "Hysteresis": "dynsys.analysis.attractors.following",
    "follow": "dynsys.analysis.attractors.following",
    "hysteresis": "dynsys.analysis.attractors.following",
    "Bifurcation": "dynsys.analysis.attractors.orbit_diagram",
    "OrbitDiagram": "dynsys.analysis.attractors.orbit_diagram",
}

__all__ = [
    "Attractor",
    "AttractorMapper",
    "BasinFractions",
    "Basins",
    "Bifurcation",
    "Classification",
    "DetectOptions",
    "FollowResult",
    "Hysteresis",
    "MappedICs",
    "OrbitDiagram",
    "basin_fractions",
    "basins_of_attraction",
    "classify",
    "detect",
    "follow",
    "hysteresis",
    "same_attractor",
]

__getattr__, __dir__ = lazy_exports(__name__, globals(), _EXPORTS)
