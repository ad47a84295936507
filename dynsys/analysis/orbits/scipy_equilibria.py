r"""The SciPy backend of equilibrium location: :func:`scipy.optimize.root` from every seed.

``find_equilibria(..., backend="scipy")`` (and the equilibrium refinement of
:func:`~dynsys.analysis.attractors.detection.detect`) go through
:func:`~dynsys.analysis.orbits.equilibria.newton_batch`, which checks its input and then, on this
backend, calls :func:`root_batch` in place of the compiled damped Newton iteration.
:func:`root_batch` has the same contract (roots, status codes of
:data:`~dynsys.analysis.orbits.equilibria.NEWTON_MESSAGES`, iterations, residuals), so
deduplication, linearisation and the result are shared.

Each seed is solved by MINPACK's ``hybrj`` (Powell's hybrid method [Powell70]_, ``method="hybr"``
of :func:`scipy.optimize.root`) on :math:`F = f` (flows) or :math:`F = f - \mathrm{id}`
(maps), with the symbolic Jacobian of the model as ``jac``; both are the model's NumPy
callables (:meth:`~dynsys.core.model.Model.numpy_rhs`, :meth:`~dynsys.core.model.Model.numpy_jac`).
A root counts only when verified: :math:`\lVert F\rVert_\infty \le` ``tol`` at the returned
point, as on the compiled engine.  The layout of the SciPy backend is described in
:mod:`dynsys.integration.scipy_drivers`.

References
----------
.. [Powell70] M. J. D. Powell, "A hybrid method for nonlinear equations", in *Numerical Methods
   for Nonlinear Algebraic Equations*, P. Rabinowitz (ed.), Gordon and Breach (1970), 87-114.
.. [MINPACK] J. J. Moré, B. S. Garbow and K. E. Hillstrom, *User Guide for MINPACK-1*,
   Argonne National Laboratory report ANL-80-74 (1980).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import root

from dynsys.core.model import Model

__all__ = ["root_batch"]

#: ``scipy.optimize.root`` status (MINPACK ``info``) of a stop at ``maxfev`` evaluations.
_MAXFEV = 2


def root_batch(model: Model, x: np.ndarray, p: np.ndarray, *, tol: float, xtol: float,
               max_iter: int, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    r"""Solve :math:`F(y) = 0` from every row of ``x`` with :func:`scipy.optimize.root`.

    Parameters
    ----------
    model
        The model (flow or map).
    x
        Checked seeds ``(k, dim)``; overwritten with the final iterates.
    p
        Checked parameter vector.
    tol, xtol
        A root needs :math:`\lVert F\rVert_\infty \le` ``tol``; ``xtol`` is MINPACK's relative
        step tolerance.
    max_iter
        At most ``max_iter`` evaluations of :math:`F` per seed (``maxfev``; ``hybrj`` takes one
        per iteration, and the Jacobian only when its rank-one updates stop helping).
    t
        Time at which a non-autonomous model is evaluated.

    Returns
    -------
    roots, status, n_iter, residual
        As for :func:`~dynsys.analysis.orbits.equilibria.newton_batch`: status 0 converged, 1
        ``maxfev`` reached, 3 non-finite residual, 5 no further progress; ``n_iter`` counts
        evaluations of :math:`F`.
    """
    f, jac = model.numpy_rhs(p), model.numpy_jac(p)
    is_map = float(model.kind == "map")
    eye = np.eye(model.dim)

    def F(y: np.ndarray) -> np.ndarray:
        return f(t, y) - is_map * y

    def DF(y: np.ndarray) -> np.ndarray:
        return jac(t, y) - is_map * eye

    k = x.shape[0]
    status = np.zeros(k, dtype=np.int64)
    n_iter = np.zeros(k, dtype=np.int64)
    resid = np.zeros(k)
    with np.errstate(all="ignore"):  # a seed running off to inf fails with status 3
        for s in range(k):
            sol = root(F, x[s], jac=DF, method="hybr", options={"xtol": xtol, "maxfev": max_iter})
            r = float(np.max(np.abs(sol.fun)))
            x[s], n_iter[s], resid[s] = sol.x, sol.nfev, r
            if not (np.isfinite(r) and np.all(np.isfinite(sol.x))):
                status[s] = 3
            elif r > tol:
                status[s] = 1 if sol.status == _MAXFEV else 5
    return x, status, n_iter, resid
