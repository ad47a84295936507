"""Analyses of any system, by subpackage.

:mod:`dynsys.analysis.orbits`
    Equilibria, Poincaré maps, periodic orbits with their Floquet multipliers.
:mod:`dynsys.analysis.lyapunov`
    Lyapunov spectra of flows, maps and Poincaré maps.
:mod:`dynsys.analysis.continuation`
    Continuation of equilibria, cycles and bifurcation curves in one and two parameters.
:mod:`dynsys.analysis.attractors`
    Detection and classification of attractors, basins, following, orbit diagrams.

Each depends only on the ones above it (and on :mod:`dynsys.core`, :mod:`dynsys.integration`).
"""
