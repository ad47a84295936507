r"""Dense linear algebra inside compiled kernels: Gaussian elimination and Gram–Schmidt.

One small solver for the Newton iterations of :mod:`dynsys.analysis.orbits.equilibria` and the
compiled pseudo-arclength step of :mod:`dynsys.analysis.continuation.equilibria` (systems of a few
to a few hundred unknowns, where calling LAPACK through NumPy would cost more than the solve).
The two differ only in when a pivot counts as zero, the argument ``rel_tol``.

The Gram–Schmidt renormalisation of tangent vectors is the QR step of Benettin's method
[B80]_: ``k`` tangent vectors, the columns of :math:`Q`, are replaced every renormalisation
interval by the orthonormal factor of :math:`Q = \tilde Q R`; the Lyapunov exponents are the
time averages of :math:`\ln R_{ii}`.  These helpers are generic in the dimension and inlined
into their callers (:data:`~dynsys.core.jit.INLINE`): the generic kernel of
:mod:`dynsys.analysis.lyapunov.spectrum`, where ``n`` is a run-time value, and the fixed
template of every generated kernel module (:mod:`dynsys.core.compile`), where it is a
compile-time constant.  Importing this module compiles nothing.

References
----------
.. [1] G. H. Golub and C. F. Van Loan, *Matrix Computations*, 4th ed. (Johns Hopkins, 2013),
   sec. 3.4 (Gaussian elimination with partial pivoting).
.. [B80] G. Benettin, L. Galgani, A. Giorgilli and J.-M. Strelcyn, "Lyapunov characteristic
   exponents for smooth dynamical systems and for Hamiltonian systems; a method for computing
   all of them", *Meccanica* 15, 9-30 (1980).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from dynsys.core.jit import INLINE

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



@numba.njit(cache=True)
def _bordered_newton(a: np.ndarray, r: np.ndarray, hu: np.ndarray, h: np.ndarray,
                     row: np.ndarray, row_res: float, v: np.ndarray) -> float:  # pragma: no cover
    r"""One Newton step on the bordered system of pseudo-arclength continuation.

    Solves :math:`egin{pmatrix} H_u \ r^{\mathsf T}\end{pmatrix}\delta =
    egin{pmatrix} H \ r\cdot v - c\end{pmatrix}` (``row_res`` the last entry) in the
    work arrays ``a`` ``(m+1, m+1)`` and ``r`` ``(m+1,)`` and updates :math:`v \leftarrow
    v - \delta`.  Returns :math:`\max|\delta| / (1 + \max|v|)`, or ``-1.0`` when the bordered
    matrix is singular (:func:`_solve_inplace` with an exactly zero pivot) or not finite.
    """
    m = h.shape[0]
    for i in range(m):
        for j in range(m + 1):
            a[i, j] = hu[i, j]
        r[i] = h[i]
    for j in range(m + 1):
        a[m, j] = row[j]
    r[m] = row_res
    if not _solve_inplace(a, r, 0.0):
        return -1.0
    dmax = 0.0
    vmax = 0.0
    for i in range(m + 1):
        v[i] -= r[i]
        dmax = max(dmax, abs(r[i]))
        vmax = max(vmax, abs(v[i]))
    return dmax / (1.0 + vmax)


@numba.njit(cache=True)
def _bordered_tangent(a: np.ndarray, hu: np.ndarray, row: np.ndarray,
                      t: np.ndarray) -> bool:  # pragma: no cover
    r"""The unit tangent :math:`t \propto egin{pmatrix} H_u \ r^{\mathsf T}\end{pmatrix}^{-1}
    e_{m+1}` (``r`` the previous tangent, so that :math:`t\cdot r > 0`), written to ``t``;
    ``False`` when the bordered matrix is singular (``a`` is the work array)."""
    m = hu.shape[0]
    for i in range(m):
        for j in range(m + 1):
            a[i, j] = hu[i, j]
    for j in range(m + 1):
        a[m, j] = row[j]
        t[j] = 0.0
    t[m] = 1.0
    if not _solve_inplace(a, t, 0.0):
        return False
    nrm = 0.0
    for j in range(m + 1):
        nrm += t[j] * t[j]
    nrm = math.sqrt(nrm)
    if not nrm > 0.0:
        return False
    for j in range(m + 1):
        t[j] /= nrm
    return True


@numba.njit(**INLINE)
def _gram_schmidt(Y, n, log_r):  # pragma: no cover - compiled
    r"""Orthonormalise in place the ``n × n`` matrix stored row-major in ``Y[n:n+n*n]``
    (:func:`_orthonormalise` of all ``n`` columns)."""
    _orthonormalise(Y, n, n, log_r)


@numba.njit(**INLINE)
def _orthonormalise(Y, n, k, log_r):  # pragma: no cover - compiled
    r"""Orthonormalise in place the ``n × k`` matrix stored row-major in ``Y[n:n+n*k]``.

    Modified Gram–Schmidt on the ``k`` columns, :math:`Q = \tilde Q R`, :math:`O(n k^2)`;
    writes :math:`\ln R_{ii}` to ``log_r[:k]`` (``-inf`` for a vanishing column).
    """
    for c in range(k):
        for q in range(c):
            r = 0.0
            for i in range(n):
                r += Y[n + i * k + q] * Y[n + i * k + c]
            for i in range(n):
                Y[n + i * k + c] -= r * Y[n + i * k + q]
        nrm = 0.0
        for i in range(n):
            nrm += Y[n + i * k + c] ** 2
        nrm = math.sqrt(nrm)
        log_r[c] = math.log(nrm)
        if nrm > 0.0:
            for i in range(n):
                Y[n + i * k + c] /= nrm


@numba.njit(**INLINE)
def _renormalise(Y, n, k, j, stride, log_r, total, cum):  # pragma: no cover - compiled
    r"""End of renormalisation interval ``j`` (counted from 1): :func:`_orthonormalise` on the
    ``k`` tangent vectors in ``Y``, :math:`\ln R_{ii}` added to ``total``, and ``total`` stored
    in row ``j / stride - 1`` of ``cum`` every ``stride`` intervals."""
    _orthonormalise(Y, n, k, log_r)
    for i in range(k):
        total[i] += log_r[i]
    if j % stride == 0 and j // stride <= cum.shape[0]:
        for i in range(k):
            cum[j // stride - 1, i] = total[i]
