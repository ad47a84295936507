"""dynsys: symbolic models compiled to fast kernels, and the analyses built on them.

Data flows one way: model (:mod:`dynsys.core.model`, :mod:`dynsys.core.modelfile`) → compiled
kernels (:mod:`dynsys.core.compile`) → integration (:mod:`dynsys.integration.drivers`,
:mod:`dynsys.integration.events`) → analyses (:mod:`dynsys.analysis.lyapunov`,
:mod:`dynsys.analysis.equilibria`,
:mod:`dynsys.analysis.periodic`, :mod:`dynsys.analysis.poincare`, :mod:`dynsys.analysis.detection`,
:mod:`dynsys.analysis.classification`, :mod:`dynsys.analysis.sweeps`) → results → plots and the CLI.

Modules are named after the concept they hold (``core``, ``integration``, ``analysis``,
``cli``); the functions re-exported here do not shadow them.
"""

from dynsys.core.compile import CompiledModel, compile_model
from dynsys.core.model import ODE, TIME, Map, Model, ModelError, Parameter, State
from dynsys.core.modelfile import ModelFileError, load_model

# isort: split
from dynsys.analysis.lyapunov import (
    LyapunovResult,
    kaplan_yorke,
    largest_lyapunov_from_series,
    lyapunov_spectrum,
    tangent_system,
)
from dynsys.integration.drivers import Trajectory, integrate, iterate
from dynsys.integration.events import Hyperplane, ObservableCrossing

# isort: split
from dynsys.analysis.equilibria import EquilibriaResult, Equilibrium, find_equilibria
from dynsys.analysis.periodic import PeriodicOrbit, find_periodic_orbit
from dynsys.analysis.poincare import PoincareMap, map_exponents, map_orbit, orbit_diagram

# isort: split
from dynsys.analysis.classification import Classification, classify
from dynsys.analysis.detection import Attractor, DetectOptions, detect
from dynsys.analysis.sweeps import SweepError, sweep

# isort: split
from dynsys import collective, models

__version__ = "0.1.0"

__all__ = [
    "Attractor",
    "Classification",
    "CompiledModel",
    "DetectOptions",
    "EquilibriaResult",
    "Equilibrium",
    "Hyperplane",
    "LyapunovResult",
    "Map",
    "Model",
    "ModelError",
    "ModelFileError",
    "ODE",
    "ObservableCrossing",
    "Parameter",
    "PeriodicOrbit",
    "PoincareMap",
    "State",
    "SweepError",
    "TIME",
    "Trajectory",
    "classify",
    "collective",
    "compile_model",
    "detect",
    "find_equilibria",
    "find_periodic_orbit",
    "integrate",
    "iterate",
    "kaplan_yorke",
    "largest_lyapunov_from_series",
    "load_model",
    "lyapunov_spectrum",
    "map_exponents",
    "map_orbit",
    "models",
    "orbit_diagram",
    "sweep",
    "tangent_system",
]
