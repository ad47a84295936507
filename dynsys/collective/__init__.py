"""Collective dynamics of self-propelled particles (Tarama, Itino, Menzel & Ohta 2014, sec. 5-6).

Models (frozen parameter dataclasses with the paper's defaults):

* :class:`ModelI` -- Gaussian core with shape-alignment factor and velocity noise;
* :class:`ModelII` -- anisotropic soft core coupled to the deformation;
* :class:`Vicsek` -- the Vicsek model with several species.

Run them with :func:`simulate` (checkpointed, returns an :class:`xarray.Dataset`),
change the density with :func:`density_ramp`, store either in a file without ever
losing the run with :func:`run_to_file`, measure with the functions of
:mod:`dynsys.collective.observables` (giant number fluctuations:
:mod:`dynsys.collective.fluctuations`), and draw with :mod:`dynsys.collective.plotting`.
See ``docs/collective.md``.
"""

from .box import Box
from .deformable import SimulationDiverged, noise_amplitude
from .fluctuations import (
    FluctuationScaling,
    field_fluctuations,
    particle_fluctuations,
    result_fluctuations,
)
from .model_i import ModelI
from .model_ii import ModelII
from .neighbours import CellList
from .observables import (
    clusters,
    hexatic_order,
    is_laned,
    kinetic_energy,
    lane_order,
    mean_deformation,
    mean_square_displacement,
    nematic_order,
    number_fluctuations,
    polar_order,
    profiles,
    self_intermediate_scattering,
)
from .protocols import band_collision, band_speed, density_ramp, find_bands, reverse_band
from .results import CollectiveResult, load, run_to_file, save, state_from_dataset
from .simulation import simulate
from .state import ParticleState, VicsekState
from .vicsek import Vicsek

MODELS = {"model1": ModelI, "model2": ModelII, "vicsek": Vicsek}

__all__ = [
    "MODELS",
    "Box",
    "CellList",
    "CollectiveResult",
    "FluctuationScaling",
    "ModelI",
    "ModelII",
    "ParticleState",
    "SimulationDiverged",
    "Vicsek",
    "VicsekState",
    "band_collision",
    "band_speed",
    "clusters",
    "density_ramp",
    "field_fluctuations",
    "find_bands",
    "hexatic_order",
    "is_laned",
    "kinetic_energy",
    "lane_order",
    "load",
    "mean_deformation",
    "mean_square_displacement",
    "nematic_order",
    "noise_amplitude",
    "number_fluctuations",
    "particle_fluctuations",
    "polar_order",
    "profiles",
    "result_fluctuations",
    "reverse_band",
    "run_to_file",
    "save",
    "self_intermediate_scattering",
    "simulate",
    "state_from_dataset",
]
