"""Predefined models: the catalogue and the paper's soft-particle models.

:data:`CATALOGUE` maps every name that the commands accept as ``MODEL`` to its factory:
the classic models below and ``particle``, the spinning particle's reduced system
(:func:`dynsys.models.classic.particle`; not re-exported here, where ``particle`` is the
subpackage :mod:`dynsys.models.particle`).
"""

from dynsys.models.classic import (
    CATALOGUE,
    duffing,
    henon_heiles,
    henon_map,
    logistic_map,
    lorenz,
    rossler,
    van_der_pol,
)
from dynsys.models.lattice import brusselator_1d, lattice_ode, lorenz96

__all__ = [
    "CATALOGUE",
    "brusselator_1d",
    "duffing",
    "henon_heiles",
    "henon_map",
    "lattice_ode",
    "logistic_map",
    "lorenz",
    "lorenz96",
    "rossler",
    "van_der_pol",
]
