"""Classic models for teaching and validation, loaded from the data files in ``models/data``.

Each model's equations, parameter defaults (from the original paper), citation
and reference values (published Lyapunov exponents, periods, a standard initial
state) live in one TOML file; ``model.metadata["reference"]`` holds the latter.

=================  ======================================================
function           model
=================  ======================================================
:func:`lorenz`         Lorenz (1963), :math:`\\sigma=10,\\rho=28,\\beta=8/3`
:func:`rossler`        Rössler (1976), :math:`a=b=0.2, c=5.7`
:func:`van_der_pol`    Van der Pol (1926), :math:`\\mu=1`
:func:`duffing`        forced Duffing, autonomous with the forcing phase
:func:`henon_heiles`   Hénon–Heiles (1964), with the energy as an observable
:func:`henon_map`      Hénon map (1976), :math:`a=1.4, b=0.3`
:func:`logistic_map`   logistic map (May 1976), :math:`r=4`
=================  ======================================================
"""

from __future__ import annotations

from functools import cache
from importlib import resources

from dynsys.core.model import Model
from dynsys.core.modelfile import load_model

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

#: Model key -> data file name.
CATALOGUE = {
    "lorenz": "lorenz.toml",
    "rossler": "rossler.toml",
    "van_der_pol": "van_der_pol.toml",
    "duffing": "duffing.toml",
    "henon_heiles": "henon_heiles.toml",
    "henon_map": "henon_map.toml",
    "logistic_map": "logistic_map.toml",
}


@cache
def _load(key: str) -> Model:
    with resources.as_file(resources.files("dynsys.models") / "data" / CATALOGUE[key]) as path:
        return load_model(path)


def lorenz() -> Model:
    r"""Lorenz system :math:`\dot x=\sigma(y-x),\ \dot y=x(\rho-z)-y,\ \dot z=xy-\beta z`."""
    return _load("lorenz")


def rossler() -> Model:
    r"""Rössler system :math:`\dot x=-y-z,\ \dot y=x+ay,\ \dot z=b+z(x-c)`."""
    return _load("rossler")


def van_der_pol() -> Model:
    r"""Van der Pol oscillator :math:`\dot x=v,\ \dot v=\mu(1-x^2)v-x`."""
    return _load("van_der_pol")


def duffing() -> Model:
    r"""Forced Duffing oscillator, autonomous:
    :math:`\dot x=v,\ \dot v=-\delta v-\alpha x-\beta x^3+F\cos\theta,\ \dot\theta=\omega`."""
    return _load("duffing")


def henon_heiles() -> Model:
    r"""Hénon–Heiles system, :math:`H=\tfrac12(p_x^2+p_y^2+x^2+y^2)+x^2y-\tfrac13y^3`."""
    return _load("henon_heiles")


def henon_map() -> Model:
    r"""Hénon map :math:`x_{n+1}=1-ax_n^2+y_n,\ y_{n+1}=bx_n`."""
    return _load("henon_map")


def logistic_map() -> Model:
    r"""Logistic map :math:`x_{n+1}=rx_n(1-x_n)`."""
    return _load("logistic_map")
