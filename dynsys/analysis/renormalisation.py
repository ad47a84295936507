r"""Gram–Schmidt renormalisation of tangent vectors, the QR step of Benettin's method.

Benettin *et al.* [B80]_ follow ``n`` tangent vectors, the columns of :math:`Q`, and every
renormalisation interval replace them by the orthonormal factor of :math:`Q = \tilde Q R`; the
Lyapunov exponents are the time averages of :math:`\ln R_{ii}`.  The two helpers here are
generic in the dimension and inlined into their callers (:data:`~dynsys.integration.jit.INLINE`):
the generic kernel :func:`dynsys.analysis.lyapunov._lyapunov_core`, where ``n`` is a run-time
value, and the fixed template of every generated kernel module
(:data:`dynsys.core.compile._TEMPLATE`), where it is a compile-time constant.  Importing this
module compiles nothing.

References
----------
.. [B80] G. Benettin, L. Galgani, A. Giorgilli and J.-M. Strelcyn, "Lyapunov characteristic
   exponents for smooth dynamical systems and for Hamiltonian systems; a method for computing
   all of them", *Meccanica* 15, 9-30 (1980).
"""

from __future__ import annotations

import math

import numba

from dynsys.integration.jit import INLINE

__all__: list[str] = []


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
