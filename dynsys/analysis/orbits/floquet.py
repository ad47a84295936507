r"""Floquet multipliers of a product of monodromy blocks by the periodic QR algorithm.

Multiple shooting splits the monodromy matrix of a cycle into segment blocks,
:math:`M = \Phi_m\cdots\Phi_2\Phi_1` (:math:`\Phi_i` the state-transition matrix of segment
:math:`i`).  Forming the product and calling ``eig`` loses every multiplier much smaller
than the largest one: the backward error of the product, :math:`\varepsilon\lVert M\rVert`,
swamps a multiplier of size :math:`10^{-8}` next to one of size :math:`10^{8}`.  The
*periodic Schur decomposition* [1]_ [2]_ avoids the product: unitary
:math:`Q_1,\dots,Q_m` (:math:`Q_{m+1} = Q_1`) with

.. math::

    T_i = Q_{i+1}^{\mathsf H}\,\Phi_i\,Q_i \quad\text{upper triangular}, \qquad
    \mu_j = \prod_{i=1}^m (T_i)_{jj},

so each multiplier is a product of numbers computed from one block each, and is accurate
*relative to its own size* (each :math:`T_i` is a backward-stable transform of
:math:`\Phi_i`).  It is computed by the periodic QR algorithm [1]_: a reduction of the
blocks to Hessenberg-triangular form (one Hessenberg factor, the others triangular), then
complex single-shift QR sweeps whose bulge is chased through all the factors, with deflation
on the Hessenberg factor.  Every transform is a Givens rotation
:math:`G = \begin{pmatrix} c & -\bar s\\ s & c\end{pmatrix}` acting on two adjacent rows
of one factor and the same two columns of the next, so the product stays similar to
:math:`M` and each factor is changed by a backward-stable unitary transform.  With one block
this is the ordinary (complex) QR algorithm.  The iteration is compiled (numba, cached on
disk): on the 4 blocks of a 3-dimensional cycle it costs some 10 µs.

References
----------
.. [1] A. Bojanczyk, G. H. Golub and P. Van Dooren, "The periodic Schur decomposition.
   Algorithms and applications", Proc. SPIE 1770, Advanced Signal Processing Algorithms,
   Architectures, and Implementations III (1992), 31-42.
.. [2] D. Kressner, *Numerical Methods for General and Structured Eigenvalue Problems*,
   Lecture Notes in Computational Science and Engineering 46 (Springer, 2005), ch. 3.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numba
import numpy as np
from numba import types

from dynsys.core.jit import JIT

__all__ = ["periodic_schur", "product_multipliers"]

_EPS = float(np.finfo(float).eps)
_C3 = types.complex128[:, :, ::1]


# ------------------------------------------------------------------------ compiled
@numba.njit(cache=True)
def _givens(a: complex, b: complex) -> tuple[float, complex]:  # pragma: no cover - compiled
    r"""``(c, s)`` of the unitary :math:`G = \begin{pmatrix} c & -\bar s\\ s & c
    \end{pmatrix}` (``c`` real) with :math:`G^{\mathsf H} (a, b)^{\mathsf T} = (r, 0)^{\mathsf
    T}`: :math:`c = |a|/\rho`, :math:`s = (\bar a/|a|)\,b/\rho`,
    :math:`\rho = \operatorname{hypot}(|a|, |b|)` (no squares: no underflow near
    :math:`10^{-160}`)."""
    na = abs(a)
    nb = abs(b)
    if nb == 0.0:
        return 1.0, 0j
    if na == 0.0:
        return 0.0, b / nb
    r = math.hypot(na, nb)
    return na / r, (a.conjugate() / na) * (b / r)


@numba.njit(cache=True)
def _rot_rows(a: np.ndarray, i: int, c: float, s: complex) -> None:  # pragma: no cover
    r"""Rows ``(i, i+1)`` of ``a`` times :math:`G^{\mathsf H}`."""
    sc = s.conjugate()
    for k in range(a.shape[1]):
        x = a[i, k]
        y = a[i + 1, k]
        a[i, k] = c * x + sc * y
        a[i + 1, k] = c * y - s * x


@numba.njit(cache=True)
def _rot_cols(a: np.ndarray, i: int, c: float, s: complex) -> None:  # pragma: no cover
    """Columns ``(i, i+1)`` of ``a`` times :math:`G`."""
    sc = s.conjugate()
    for k in range(a.shape[0]):
        x = a[k, i]
        y = a[k, i + 1]
        a[k, i] = c * x + s * y
        a[k, i + 1] = c * y - sc * x


@numba.njit(cache=True)
def _chase(f: np.ndarray, a: int, c: float, s: complex) -> None:  # pragma: no cover
    """Apply the row rotation ``(c, s)`` at ``(a, a+1)`` to the Hessenberg factor ``f[-1]`` and
    propagate it through the triangular factors (each column rotation fills in ``(a+1, a)``,
    which a row rotation removes and passes on) back to the columns of ``f[-1]``."""
    m = f.shape[0]
    _rot_rows(f[m - 1], a, c, s)
    for i in range(m - 1):
        _rot_cols(f[i], a, c, s)
        c, s = _givens(f[i, a, a], f[i, a + 1, a])
        _rot_rows(f[i], a, c, s)
        f[i, a + 1, a] = 0.0
    _rot_cols(f[m - 1], a, c, s)


@numba.njit(cache=True)
def _hessenberg_triangular(f: np.ndarray) -> None:  # pragma: no cover - compiled
    """Reduce ``f`` (product ``f[-1] @ ... @ f[0]``) in place to ``f[:-1]`` upper triangular,
    ``f[-1]`` upper Hessenberg, by Givens rotations ``f[i] <- Q_{i+1}^H f[i] Q_i``: a QR
    factorisation of each ``f[i]``, ``i < m - 1``, whose ``Q`` goes to the columns of
    ``f[i+1]``; then the entries of ``f[-1]`` below the subdiagonal are zeroed bottom-up,
    each rotation chased through the triangular factors (:func:`_chase`)."""
    m, n = f.shape[0], f.shape[1]
    for i in range(m - 1):
        for j in range(n - 1):
            for k in range(n - 1, j, -1):
                if f[i, k, j] != 0.0:
                    c, s = _givens(f[i, k - 1, j], f[i, k, j])
                    _rot_rows(f[i], k - 1, c, s)
                    f[i, k, j] = 0.0
                    _rot_cols(f[i + 1], k - 1, c, s)
    h = f[m - 1]
    for j in range(n - 2):
        for k in range(n - 1, j + 1, -1):
            if h[k, j] != 0.0:
                c, s = _givens(h[k - 1, j], h[k, j])
                _chase(f, k - 1, c, s)
                h[k, j] = 0.0


@numba.njit(cache=True)
def _trailing_shift(f: np.ndarray, k: int) -> complex:  # pragma: no cover - compiled
    """Wilkinson-type shift: the eigenvalue of the product of the 2x2 blocks at ``(k-1, k)``
    nearest to the product of the ``(k, k)`` entries (roots of the characteristic quadratic,
    the smaller one as the determinant over the larger)."""
    p00, p01, p10, p11 = 1.0 + 0j, 0j, 0j, 1.0 + 0j
    d = 1.0 + 0j
    for i in range(f.shape[0]):
        a00, a01 = f[i, k - 1, k - 1], f[i, k - 1, k]
        a10, a11 = f[i, k, k - 1], f[i, k, k]
        p00, p01, p10, p11 = (a00 * p00 + a01 * p10, a00 * p01 + a01 * p11,
                              a10 * p00 + a11 * p10, a10 * p01 + a11 * p11)
        d *= a11
    half = 0.5 * (p00 + p11)
    disc = np.sqrt(0.25 * (p00 - p11) ** 2 + p01 * p10)
    big = half + disc if abs(half + disc) >= abs(half - disc) else half - disc
    small = (p00 * p11 - p01 * p10) / big if big != 0.0 else 0j
    return big if abs(big - d) <= abs(small - d) else small


@numba.njit(types.boolean(_C3, types.int64), **JIT)
def _periodic_qr(f: np.ndarray, sweeps: int) -> bool:  # pragma: no cover - compiled
    """The periodic QR algorithm on ``f`` in place (module text): Hessenberg-triangular
    reduction, then single-shift sweeps with deflation on ``f[-1]``; ``False`` if ``sweeps``
    sweeps did not make ``f[-1]`` triangular."""
    m, n = f.shape[0], f.shape[1]
    _hessenberg_triangular(f)
    h = f[m - 1]
    hi = n - 1
    it_since = 0
    total = 0
    while hi > 0:
        lo = hi
        while lo > 0:
            scale = abs(h[lo, lo]) + abs(h[lo - 1, lo - 1])
            if scale == 0.0:  # the matrix 1-norm of h
                for col in range(n):
                    acc = 0.0
                    for row in range(n):
                        acc += abs(h[row, col])
                    scale = max(scale, acc)
            if abs(h[lo, lo - 1]) <= _EPS * scale:
                h[lo, lo - 1] = 0.0
                break
            lo -= 1
        if lo == hi:
            hi -= 1
            it_since = 0
            continue
        if total >= sweeps:
            return False
        total += 1
        it_since += 1
        if it_since % 11 == 10:  # exceptional shift
            sigma = 1.0 + 0j
            for i in range(m):
                sigma *= f[i, hi, hi]
            sigma = sigma * (1.0 + 0.75j) + abs(h[hi, hi - 1])
        else:
            sigma = _trailing_shift(f, hi)
        t = 1.0 + 0j
        for i in range(m - 1):
            t *= f[i, lo, lo]
        c, s = _givens(t * h[lo, lo] - sigma, t * h[lo + 1, lo])
        _chase(f, lo, c, s)
        for k in range(lo, hi - 1):
            c, s = _givens(h[k + 1, k], h[k + 2, k])
            _chase(f, k + 1, c, s)
            h[k + 2, k] = 0.0
    return True


def periodic_schur(blocks: Sequence[np.ndarray], max_sweeps: int | None = None
                   ) -> tuple[np.ndarray, list[np.ndarray], bool]:
    r"""Eigenvalues of :math:`\Phi_m\cdots\Phi_1` from the periodic Schur form of the blocks.

    Parameters
    ----------
    blocks
        :math:`\Phi_1, \dots, \Phi_m` (each ``(n, n)``, real or complex), in the order they act:
        the product is ``blocks[-1] @ ... @ blocks[0]``.
    max_sweeps
        Bound on the QR sweeps (default ``30 n``).

    Returns
    -------
    mu
        ``(n,)`` complex eigenvalues :math:`\mu_j = \prod_i (T_i)_{jj}`, in the order of the
        Schur form.
    factors
        The upper triangular :math:`T_1, \dots, T_m`.
    converged
        ``False`` if the sweeps did not reduce the Hessenberg factor to triangular form
        (the eigenvalues are then those of the diagonal products and less accurate).

    Raises
    ------
    ValueError
        Blocks of different or non-square shapes, or non-finite entries.
    """
    if len(blocks) == 0:
        raise ValueError("periodic_schur needs at least one block")
    arrs = [np.asarray(b) for b in blocks]
    n = arrs[0].shape[0] if arrs[0].ndim == 2 else -1
    for b in arrs:
        if b.shape != (n, n):
            raise ValueError(f"blocks must all be square of the same shape, got {b.shape}")
    f = np.array(arrs, dtype=complex)
    if not np.all(np.isfinite(f)):
        raise ValueError("blocks must be finite")
    sweeps = max_sweeps if max_sweeps is not None else 30 * n
    converged = bool(_periodic_qr(f, int(sweeps)))
    mu = np.prod(np.diagonal(f, axis1=1, axis2=2), axis=0)
    return mu, list(f), converged


def product_multipliers(blocks: Sequence[np.ndarray]) -> np.ndarray:
    r"""Floquet multipliers of :math:`\Phi_m\cdots\Phi_1` by :func:`periodic_schur`, sorted by
    decreasing modulus; falls back to the eigenvalues of the formed product (less accurate
    for widely spread multipliers) if the periodic QR sweeps do not converge."""
    mu, _, ok = periodic_schur(blocks)
    if not ok:
        prod = np.eye(np.asarray(blocks[0]).shape[0])
        for b in blocks:
            prod = np.asarray(b) @ prod
        mu = np.linalg.eigvals(prod)
    return mu[np.lexsort((-mu.imag, -np.abs(mu)))]
