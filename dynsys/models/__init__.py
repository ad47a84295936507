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

__all__ = [
    "CATALOGUE",
    "duffing",
    "henon_heiles",
    "henon_map",
    "logistic_map",
    "lorenz",
    "rossler",
    "van_der_pol",
]
