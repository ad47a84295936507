r"""Lyapunov exponents: spectra of flows, maps and Poincaré maps, and estimates from data.

:mod:`~dynsys.analysis.lyapunov.spectrum`
    Benettin's method on compiled tangent dynamics: :func:`lyapunov_spectrum`, its result
    :class:`LyapunovResult` with error bars and consistency checks, :func:`kaplan_yorke`,
    the reusable :class:`TangentSystem`.
:mod:`~dynsys.analysis.lyapunov.kernels`
    The compiled cores (flows and maps, Poincaré maps), serial and batched.
:mod:`~dynsys.analysis.lyapunov.series`
    :func:`largest_lyapunov_from_series`: :math:`\lambda_1` of a measured series (nolds).
:mod:`~dynsys.analysis.lyapunov.scipy_lyapunov`
    The same spectra on SciPy's ``solve_ivp``, the independent check of the compiled engine.
"""

from __future__ import annotations

from dynsys._lazy import lazy_exports

#: public name -> module that defines it (imported on first access)
_EXPORTS: dict[str, str] = {
    "LyapunovResult": "dynsys.analysis.lyapunov.spectrum",
    "TangentSystem": "dynsys.analysis.lyapunov.spectrum",
    "gram_schmidt": "dynsys.analysis.lyapunov.kernels",
    "kaplan_yorke": "dynsys.analysis.lyapunov.spectrum",
    "largest_lyapunov_from_series": "dynsys.analysis.lyapunov.series",
    "lyapunov_spectrum": "dynsys.analysis.lyapunov.spectrum",
    "tangent_system": "dynsys.analysis.lyapunov.spectrum",
}

__all__ = [
    "LyapunovResult",
    "TangentSystem",
    "gram_schmidt",
    "kaplan_yorke",
    "largest_lyapunov_from_series",
    "lyapunov_spectrum",
    "tangent_system",
]

__getattr__, __dir__ = lazy_exports(__name__, globals(), _EXPORTS)
