r"""The deformable self-propelled particle with a spinning degree of freedom.

Tarama, Itino, Menzel & Ohta (2014), eqs. (1.1)-(1.4), and Tarama & Ohta (2012):

* :func:`spinning_particle` / :func:`deformable_particle` — Cartesian models built from
  the tensor equations (with / without the spin :math:`\Omega`);
* :func:`reduced_particle` — the rotation-reduced system, in the regular chart
  :math:`(X, Y, v, \omega)`, :math:`X + iY = s e^{2i\psi}`, or the polar form
  :math:`(s, \psi, \omega, v)`; conversions :func:`to_polar`, :func:`from_polar`,
  :func:`from_cartesian`, :func:`to_cartesian`;
* :func:`closed_forms` and the states :func:`straight_state`, :func:`circular_state`,
  :func:`motionless_state`, :func:`spinning_state`, :func:`gamma_c`,
  :func:`phase_boundaries`, :func:`lyapunov_functional`;
* :func:`realspace_trajectory`, :func:`plot_trajectory`.

The paper's study of the model (its state names and phase diagram: ``classify_particle``,
``phase_diagram``, ...) is :mod:`dynsys.studies.particle`; those names are still found here,
with a :class:`DeprecationWarning`, for one release.  See ``docs/particle.md``.
"""

from dynsys import _moved

from .equations import (
    CITATION,
    DEFORMABLE_CITATION,
    PAPER_PARAMS,
    cartesian_equations,
    cartesian_tensors,
    deformable_particle,
    omega_equation,
    spinning_particle,
)
from .realspace import RealSpaceTrajectory, plot_trajectory, realspace_trajectory
from .reduced import (
    IC_BOX,
    chart_equations,
    from_cartesian,
    from_polar,
    polar_equations,
    reduced_particle,
    to_cartesian,
    to_polar,
)
from .states import (
    ClosedForms,
    SteadyState,
    circular_state,
    closed_forms,
    gamma_c,
    lyapunov_functional,
    motionless_state,
    phase_boundaries,
    spinning_state,
    straight_state,
)

__all__ = [
    "CITATION",
    "DEFORMABLE_CITATION",
    "IC_BOX",
    "PAPER_PARAMS",
    "ClosedForms",
    "RealSpaceTrajectory",
    "SteadyState",
    "cartesian_equations",
    "cartesian_tensors",
    "chart_equations",
    "circular_state",
    "closed_forms",
    "deformable_particle",
    "from_cartesian",
    "from_polar",
    "gamma_c",
    "lyapunov_functional",
    "motionless_state",
    "omega_equation",
    "phase_boundaries",
    "plot_trajectory",
    "polar_equations",
    "realspace_trajectory",
    "reduced_particle",
    "spinning_particle",
    "spinning_state",
    "straight_state",
    "to_cartesian",
    "to_polar",
]

__getattr__ = _moved.forwarder(__name__)
