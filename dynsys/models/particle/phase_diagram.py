r"""The particle's dynamical phase diagram: classification over a (γ, b₃) grid.

The paper's Fig. "diagram" marks, on a grid of :math:`(\gamma, b_3)` at
:math:`\kappa=0.5, a_1=-1, a_2=0.75, b_1=-0.5, b_2=1, \zeta=2, c_2=2`, which state a
particle reaches. Here each grid point is classified by
:func:`classify_particle` and the grid is run by the generic
:func:`dynsys.analysis.sweeps.sweep`, so a long diagram checkpoints every point, resumes after
an interruption and can run on several processes or a dask cluster.

References
----------
M. Tarama, Y. Itino, A. M. Menzel, T. Ohta, Eur. Phys. J. Special Topics 223(1)
(2014), arXiv:1309.5438, Fig. 3 and section 4.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import xarray as xr

from dynsys.analysis.classification import Classification, classify
from dynsys.analysis.sweeps import sweep
from dynsys.core import limits
from dynsys.core.model import ModelError

from .naming import IC_BOX, particle_state
from .reduced import reduced_particle

__all__ = ["check_phase_diagram", "classify_particle", "classify_point",
           "phase_diagram"]

_AXES = ("gamma", "b3")


def classify_particle(
    params: Mapping[str, float] | None = None,
    *,
    n_ics: int = 8,
    seed: int = 0,
    transient: float = 1000.0,
    **kw: float,
) -> Classification:
    """Classify the spinning particle at one parameter point with the paper's names.

    Runs :func:`dynsys.analysis.classification.classify` on the regular-chart reduced system
    :func:`~dynsys.models.particle.reduced_particle` with initial conditions drawn
    from :data:`~dynsys.models.particle.naming.IC_BOX` and the naming hook
    :func:`~dynsys.models.particle.naming.particle_state`. This is what
    ``dynsys classify`` runs.

    Parameters
    ----------
    params, **kw
        Parameter overrides (``gamma``, ``b3``, ...); the rest are the paper's.
    n_ics, seed, transient
        Number of seeded initial conditions, their seed, and the transient time.
    """
    return classify(reduced_particle(), {**(params or {}), **kw}, n_ics=n_ics, seed=seed,
                    ic_box=IC_BOX, transient=transient, namer=particle_state)


def classify_point(point: Mapping[str, float], *, n_ics: int = 8, transient: float = 1000.0,
                   seed: int = 0, **fixed: float) -> dict[str, Any]:
    """One grid point of a phase diagram, as a flat record for :func:`dynsys.analysis.sweeps.sweep`.

    Returns ``state`` (largest basin), ``basin`` (its fraction), ``states`` (all
    distinct names, ``+``-joined, sorted), ``n_attractors`` and ``lambda1`` (the
    largest Lyapunov exponent of the first attractor with that name).
    """
    result = classify_particle({**fixed, **point}, n_ics=n_ics, seed=seed, transient=transient)
    main = next(r for r in result.attractors if r.state == result.state)
    exponents = np.ravel(main.attractor.lyapunov) if main.attractor.lyapunov is not None else []
    return {
        "state": result.state,
        "basin": result.basin(result.state),
        "states": "+".join(sorted(set(result.states))),
        "n_attractors": len(result.attractors),
        "lambda1": float(exponents[0]) if len(exponents) else float("nan"),
    }


def check_phase_diagram(
    gamma: Sequence[float],
    b3: Sequence[float],
    *,
    params: Mapping[str, float] | None = None,
    n_ics: int = 8,
    transient: float = 1000.0,
) -> dict[str, Any]:
    """Validate the arguments of :func:`phase_diagram` before any work; return its fixed ones.

    Parameters
    ----------
    gamma, b3, params, n_ics, transient
        As for :func:`phase_diagram`.

    Returns
    -------
    dict
        The ``fixed`` arguments of the sweep: ``n_ics``, ``transient`` and ``params``.

    Raises
    ------
    ModelError
        An unknown parameter, a value outside its range (the extremes of both axes
        are checked), ``gamma`` or ``b3`` in ``params`` (they are the axes), or a
        transient that is not in ``(0, dynsys.core.limits.MAX_TRANSIENT]``.
    dynsys.core.limits.LimitError
        More than :data:`~dynsys.core.limits.MAX_ICS` initial conditions or
        :data:`~dynsys.core.limits.MAX_GRID_POINTS` grid points.
    """
    params = dict(params or {})
    swept = [name for name in _AXES if name in params]
    if swept:
        raise ModelError(f"{', '.join(swept)} is swept (a grid axis) and cannot also be a "
                         "fixed parameter")
    n_ics = limits.check_count("initial conditions", n_ics, limits.MAX_ICS, minimum=1)
    if not 0 < float(transient) <= limits.MAX_TRANSIENT:  # NaN fails too
        raise ModelError(f"transient must be in (0, {limits.MAX_TRANSIENT:g}] time units, "
                         f"got {transient!r}")
    limits.check_count("grid points", len(gamma) * len(b3), limits.MAX_GRID_POINTS, minimum=1)
    model = reduced_particle()
    for pick in (np.min, np.max):  # parameter ranges are intervals: the extremes suffice
        model.param_vector({**params, "gamma": pick(gamma), "b3": pick(b3)})
    return {"n_ics": n_ics, "transient": float(transient), **params}


def phase_diagram(
    gamma: Sequence[float],
    b3: Sequence[float],
    *,
    params: Mapping[str, float] | None = None,
    n_ics: int = 8,
    seed: int = 0,
    transient: float = 1000.0,
    store: str | os.PathLike | None = None,
    workers: int = 1,
    client: Any = None,
    progress: bool = False,
) -> xr.Dataset:
    """Classify the particle on the grid ``gamma × b3``.

    Parameters
    ----------
    gamma, b3
        Grid values.
    params
        Other parameters held fixed (defaults: the paper's); not ``gamma`` or ``b3``.
    n_ics, seed, transient
        As for :func:`classify_particle`; every point gets its own seed derived
        from ``seed`` (see :func:`dynsys.analysis.sweeps.sweep`). ``transient`` is at most
        :data:`~dynsys.core.limits.MAX_TRANSIENT`. All arguments are checked by
        :func:`check_phase_diagram` before any point is computed.
    store, workers, client, progress
        Checkpoint file and parallelism, as for :func:`dynsys.analysis.sweeps.sweep`.

    Returns
    -------
    xarray.Dataset
        Dimensions ``gamma``, ``b3``; variables ``state``, ``basin``, ``states``,
        ``n_attractors``, ``lambda1``, ``completed`` (and ``error`` where a point
        failed). Plot with :func:`dynsys.analysis.sweeps.plot_categorical`.
    """
    # fail at once on a bad argument: inside the sweep it would be recorded as an error at
    # every grid point instead
    fixed = check_phase_diagram(gamma, b3, params=params, n_ics=n_ics, transient=transient)
    ds = sweep(classify_point, dict(zip(_AXES, (gamma, b3))), fixed=fixed, store=store,
               seed=seed, workers=workers, client=client, progress=progress)
    ds.attrs["model"] = "spinning particle (regular chart), Tarama et al. (2014)"
    return ds
