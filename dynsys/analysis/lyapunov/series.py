r"""The largest Lyapunov exponent of a measured time series (Rosenstein's method, via nolds).

:func:`largest_lyapunov_from_series` estimates :math:`\lambda_1` from one scalar series when no
model is known: the mean logarithmic divergence of nearest neighbours in a delay embedding
(Rosenstein, Collins and De Luca [1]_), as implemented by :func:`nolds.lyap_r`.  With a model,
:func:`dynsys.analysis.lyapunov.spectrum.lyapunov_spectrum` is exact to its error bar and
should be preferred; the series estimate is the check from data.

References
----------
.. [1] M. T. Rosenstein, J. J. Collins and C. J. De Luca, "A practical method for calculating
   largest Lyapunov exponents from small data sets", *Physica D* 65, 117-134 (1993).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from dynsys.integration.inputs import (
    positive,
)

if TYPE_CHECKING:
    pass

__all__ = ["largest_lyapunov_from_series"]


def largest_lyapunov_from_series(
    x: Sequence[float] | np.ndarray, dt: float, **kwargs: Any
) -> float:
    r"""Largest Lyapunov exponent of a scalar time series (Rosenstein et al. 1993, via nolds).

    Parameters
    ----------
    x
        Equally spaced samples.
    dt
        Sampling interval; ``nolds.lyap_r`` returns an exponent per sample,
        which is divided by ``dt``.
    **kwargs
        Passed to ``nolds.lyap_r`` (``emb_dim``, ``lag``, ``min_tsep``,
        ``trajectory_len``, ``fit``, ...). ``fit`` defaults to ``"poly"`` (a
        least-squares line; nolds' own default, RANSAC, needs scikit-learn and
        otherwise falls back to it with a warning).

    Returns
    -------
    float
        The exponent per unit time.  An independent cross-check only: the
        estimate depends on the embedding and fit range and is typically
        within some tens of per cent.
    """
    try:
        import nolds
    except Exception as exc:  # nolds 0.6.3 fails to import on Python 3.11
        raise ImportError(
            "largest_lyapunov_from_series needs nolds (pip install 'nolds!=0.6.3'); "
            f"importing it failed: {exc}"
        ) from exc
    arr = np.asarray(x, dtype=float).ravel()
    if arr.size < 100 or not np.all(np.isfinite(arr)):
        raise ValueError("x must be a finite series of at least 100 samples")
    kwargs.setdefault("fit", "poly")
    return float(nolds.lyap_r(arr, **kwargs)) / positive("dt", dt)
