r"""Dense linear solves inside compiled kernels: Gaussian elimination with partial pivoting.

One small solver for the Newton iterations of :mod:`dynsys.analysis.equilibria` and the
compiled pseudo-arclength step of :mod:`dynsys.analysis.continuation` (systems of a few to a
few hundred unknowns, where calling LAPACK through NumPy would cost more than the solve).
The two differ only in when a pivot counts as zero, the argument ``rel_tol``.  Importing this
module compiles nothing (the solver is typed on its first call).

References
----------
.. [1] G. H. Golub and C. F. Van Loan, *Matrix Computations*, 4th ed. (Johns Hopkins, 2013),
   sec. 3.4 (Gaussian elimination with partial pivoting).
"""

from __future__ import annotations

import numba
import numpy as np

__all__: list[str] = []


@numba.njit(cache=True)
def _solve_inplace(a: np.ndarray, b: np.ndarray, rel_tol: float) -> bool:  # pragma: no cover
    r"""Solve :math:`a x = b` in place (``b`` becomes :math:`x`, ``a`` is destroyed) by
    Gaussian elimination with partial pivoting.

    Returns ``False`` when a pivot :math:`|u_{kk}|` is not above ``rel_tol`` times the largest
    entry of ``a`` (``rel_tol = 0``: an exactly zero pivot), or a pivot or the solution is not
    finite.
    """
    n = b.shape[0]
    scale = 0.0
    for i in range(n):
        for j in range(n):
            scale = max(scale, abs(a[i, j]))
    for k in range(n):
        piv = k
        big = abs(a[k, k])
        for i in range(k + 1, n):
            if abs(a[i, k]) > big:
                big = abs(a[i, k])
                piv = i
        if not big > rel_tol * scale or not np.isfinite(big):
            return False
        if piv != k:
            for j in range(n):
                a[k, j], a[piv, j] = a[piv, j], a[k, j]
            b[k], b[piv] = b[piv], b[k]
        for i in range(k + 1, n):
            f = a[i, k] / a[k, k]
            if f != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= f * a[k, j]
                b[i] -= f * b[k]
    for k in range(n - 1, -1, -1):
        acc = b[k]
        for j in range(k + 1, n):
            acc -= a[k, j] * b[j]
        b[k] = acc / a[k, k]
        if not np.isfinite(b[k]):
            return False
    return True
