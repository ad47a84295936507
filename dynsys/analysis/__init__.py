"""Analyses of any system: Lyapunov spectra, equilibria, periodic orbits, sections,
detection, classification, sweeps."""
