"""The model catalogue: classic models for teaching and validation, and the spinning particle.

Each classic model's equations, parameter defaults (from the original paper), citation
and reference values (published Lyapunov exponents, periods, a standard initial
state) live in one TOML file in ``models/data``; ``model.metadata["reference"]`` holds the
latter. :data:`CATALOGUE` maps each name to its factory; it is what ``dynsys models`` lists
and what ``dynsys show``, ``dynsys lyapunov`` and ``dynsys classify`` accept as ``MODEL``.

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
:func:`particle`       the spinning soft particle, rotation-reduced (Tarama, Itino, Menzel &
                       Ohta 2014), the paper's parameters; catalogue name ``particle``
``particle3d``         the particle in 3D, comoving chart, with / without spin
                       (``particle3d_deformable``; :mod:`dynsys.models.particle3d`)
``lorenz96``           Lorenz-96 on 40 sites, :math:`F = 8`
                       (:func:`dynsys.models.lattice.lorenz96`; any size from Python)
``brusselator_1d``     the Brusselator on 128 cells, zero flux, 256 states
                       (:func:`dynsys.models.lattice.brusselator_1d`)
=================  ======================================================

Reference values may include ``ic_box``, the ``(low, high)`` range of each state from
which ``dynsys classify`` draws its initial conditions.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import cache
from importlib import resources

from dynsys.core.model import Model
from dynsys.core.modelfile import load_model

__all__ = [
    "CATALOGUE",
    "Summary",
    "duffing",
    "henon_heiles",
    "henon_map",
    "logistic_map",
    "lorenz",
    "particle",
    "rossler",
    "summary",
    "van_der_pol",
]


@cache
def _load(key: str) -> Model:
    with resources.as_file(resources.files("dynsys.models") / "data" / f"{key}.toml") as path:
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


@cache
def particle() -> Model:
    r"""The spinning particle, rotation-reduced, with the paper's parameters (catalogue entry).

    :func:`dynsys.models.particle.reduced_particle` (regular chart, states
    ``X, Y, v, omega``; defaults :data:`~dynsys.models.particle.PAPER_PARAMS`, the
    revolution I point γ = 1, b₃ = 0.5) with reference values for the commands:
    ``initial_state``, a point on the chaotic attractor at γ = 1, b₃ = 0.844 (where
    ``dynsys lyapunov particle`` gives :math:`\lambda_1 \approx 0.07`), and ``ic_box``,
    :data:`~dynsys.models.particle.naming.IC_BOX`.

    Importing the particle package loads the analysis modules (numba), and the reduced
    system is derived by SymPy: a few seconds, so :func:`summary` lists it without
    building it.
    """
    from dynsys.models.particle import IC_BOX, reduced_particle

    m = reduced_particle()
    reference = {
        "initial_state": [0.4627, 0.6691, 1.0664, -0.8142],
        "initial_state_source": "a point on the chaotic attractor at gamma = 1, b3 = 0.844 "
                                "(dynsys classify --gamma 1 --b3 0.844, after the transient)",
        "ic_box": [list(r) for r in IC_BOX],
    }
    return replace(m, metadata={**m.metadata, "reference": reference})


#: Catalogue name -> factory (each returns the same cached model on every call).
CATALOGUE: dict[str, Callable[[], Model]] = {
    "lorenz": lorenz,
    "rossler": rossler,
    "van_der_pol": van_der_pol,
    "duffing": duffing,
    "henon_heiles": henon_heiles,
    "henon_map": henon_map,
    "logistic_map": logistic_map,
    "particle": particle,
    "particle3d": lambda: _particle3d(True),
    "particle3d_deformable": lambda: _particle3d(False),
    "lorenz96": lambda: _lattice("lorenz96"),
    "brusselator_1d": lambda: _lattice("brusselator_1d"),
}


def _particle3d(spin: bool) -> Model:
    """The 3D particle in the comoving chart (:func:`dynsys.models.particle3d.catalogue_model`)."""
    from dynsys.models.particle3d import catalogue_model

    return catalogue_model(spin)


@cache
def _lattice(key: str) -> Model:
    """The catalogue's lattice models at their default sizes, with reference values."""
    from dynsys.models import lattice

    if key == "lorenz96":
        m = lattice.lorenz96()
        reference = {"initial_state": [8.0 + 0.01 * i / 40 for i in range(40)],
                     "ic_box": [[-10.0, 10.0]] * 40}
    else:
        m = lattice.brusselator_1d()
        reference = {"initial_state": [2.0] * 128 + [1.0] * 128,
                     "ic_box": [[0.0, 4.0]] * 256}
    return replace(m, metadata={**m.metadata, "reference": reference})


@dataclass(frozen=True)
class Summary:
    """What ``dynsys models`` lists about a catalogue model: name, kind, dimension, citation."""

    name: str
    kind: str
    dim: int
    citation: str


#: Summaries of the models that are slow to build (:func:`particle`), so that listing the
#: catalogue does not build them; ``tests/models/test_catalogue.py`` checks them against the models.
_SUMMARIES = {
    "brusselator_1d": Summary("Brusselator 1D (n = 128)", "ode", 256,
                              "I. Prigogine and R. Lefever, J. Chem. Phys. 48, 1695 (1968)"),
    "particle": Summary("spinning particle (regular chart)", "ode", 4,
                        "M. Tarama, Y. Itino, A. M. Menzel, T. Ohta, Eur. Phys. J. Special "
                        "Topics 223(1) (2014), arXiv:1309.5438"),
    "particle3d": Summary("spinning particle 3D (comoving chart)", "ode", 9,
                          "M. Tarama, Y. Itino, A. M. Menzel, T. Ohta, Eur. Phys. J. Special "
                          "Topics 223(1) (2014), arXiv:1309.5438"),
    "particle3d_deformable": Summary("deformable particle 3D (comoving chart)", "ode", 6,
                                     "T. Hiraiwa, D. Shitara, T. Ohta, Soft Matter 7, 3083 "
                                     "(2011)"),
}


def summary(key: str) -> Summary:
    """The :class:`Summary` of catalogue model ``key``, without building a slow model.

    Raises
    ------
    KeyError
        If ``key`` is not in :data:`CATALOGUE`.
    """
    if key in _SUMMARIES:
        return _SUMMARIES[key]
    m = CATALOGUE[key]()
    return Summary(m.name, m.kind, m.dim, m.citation)
