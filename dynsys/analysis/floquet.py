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
complex single-shift QR sweeps whose bulge is chased through all the factors with Givens
rotations, with deflation on the Hessenberg factor.  With one block this is the ordinary
(complex) QR algorithm.

References
----------
.. [1] A. Bojanczyk, G. H. Golub and P. Van Dooren, "The periodic Schur decomposition.
   Algorithms and applications", Proc. SPIE 1770, Advanced Signal Processing Algorithms,
   Architectures, and Implementations III (1992), 31-42.
.. [2] D. Kressner, *Numerical Methods for General and Structured Eigenvalue Problems*,
   Lecture Notes in Computational Science and Engineering 46 (Springer, 2005), ch. 3.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["periodic_schur", "product_multipliers"]

_EPS = np.finfo(float).eps


def _givens(a: complex, b: complex) -> np.ndarray:
    """Unitary ``G = [[c, -conj(s)], [s, c]]`` (``c`` real) with ``G^H @ [a, b] = [r, 0]``."""
    na = abs(a)
    nb = abs(b)
    if nb == 0.0:
        return np.eye(2, dtype=complex)
    if na == 0.0:
        c, s = 0.0, b / nb
    else:
        r = np.hypot(na, nb)
        c, s = na / r, b * np.conj(a) / (na * r)
    return np.array([[c, -np.conj(s)], [s, c]], dtype=complex)


def _rot_rows(a: np.ndarray, i: int, j: int, g: np.ndarray) -> None:
    """``a[[i, j], :] = G^H a[[i, j], :]``."""
    rows = a[[i, j], :]
    a[[i, j], :] = g.conj().T @ rows


def _rot_cols(a: np.ndarray, i: int, j: int, g: np.ndarray) -> None:
    """``a[:, [i, j]] = a[:, [i, j]] G``."""
    cols = a[:, [i, j]]
    a[:, [i, j]] = cols @ g


def _norm(x: np.ndarray) -> float:
    """Euclidean norm of a complex vector by ``hypot`` (no squares: ``np.linalg.norm`` squares
    the entries, which underflows near 1e-160 and made the Householder transforms of
    :func:`_hessenberg_triangular` non-unitary there)."""
    return float(np.hypot.reduce(np.abs(x))) if x.size else 0.0


def _hessenberg_triangular(f: list[np.ndarray]) -> None:
    """Reduce ``f`` (product ``f[-1] @ ... @ f[0]``) in place: ``f[:-1]`` upper triangular,
    ``f[-1]`` upper Hessenberg, by unitary transforms ``f[i] <- Q_{i+1}^H f[i] Q_i``."""
    m = len(f)
    n = f[0].shape[0]
    for i in range(m - 1):
        q, r = np.linalg.qr(f[i])
        f[i] = np.triu(r).astype(complex)
        f[i + 1] = f[i + 1] @ q
    h = f[-1]
    for j in range(n - 2):
        x = h[j + 1:, j].copy()
        alpha = _norm(x)
        if alpha == 0.0 or np.all(x[1:] == 0):
            continue
        # Householder P = I - 2 v v^H / (v^H v) with P x = beta e_1
        a0 = abs(x[0])
        phase = complex(x[0].real / a0, x[0].imag / a0) if a0 != 0 else 1.0
        v = x.copy()
        v[0] += phase * alpha
        nv = _norm(v)
        v = v.real / nv + 1j * (v.imag / nv)  # real divisions: no reciprocal of a tiny nv
        p = np.eye(n, dtype=complex)
        p[j + 1:, j + 1:] -= 2.0 * np.outer(v, v.conj())
        h[:] = p @ h  # row transform of the Hessenberg factor (P is Hermitian, unitary)
        h[j + 2:, j] = 0.0
        if m == 1:
            h[:] = h @ p
            h[j + 2:, j] = 0.0
            continue
        f[0] = f[0] @ p  # column transform of the first factor
        for i in range(m - 1):
            q, r = np.linalg.qr(f[i][j + 1:, j + 1:])
            f[i][j + 1:, j + 1:] = np.triu(r)
            f[i][j + 1:, :j + 1] = 0.0
            # the rows above j+1 are unchanged; the column transform goes to the next factor
            nxt = f[i + 1]
            nxt[:, j + 1:] = nxt[:, j + 1:] @ q
        h[j + 2:, j] = 0.0


def _chase(f: list[np.ndarray], a: int, g: np.ndarray) -> None:
    """Apply the row rotation ``g`` at ``(a, a+1)`` to the Hessenberg factor and propagate it
    through the triangular factors (restoring their triangularity) back to its columns."""
    m = len(f)
    b = a + 1
    _rot_rows(f[-1], a, b, g)
    for i in range(m - 1):
        _rot_cols(f[i], a, b, g)
        g = _givens(f[i][a, a], f[i][b, a])
        _rot_rows(f[i], a, b, g)
        f[i][b, a] = 0.0
    _rot_cols(f[-1], a, b, g)


def _trailing_shift(f: list[np.ndarray], k: int) -> complex:
    """Wilkinson-type shift: the eigenvalue of the product of the 2x2 blocks at ``(k-1, k)``
    nearest to the product of the ``(k, k)`` entries."""
    p = np.eye(2, dtype=complex)
    d = 1.0 + 0j
    for fi in f:
        p = fi[k - 1:k + 1, k - 1:k + 1] @ p
        d *= fi[k, k]
    ev = np.linalg.eigvals(p)
    return complex(ev[np.argmin(np.abs(ev - d))])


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
    f = [np.array(b, dtype=complex) for b in blocks]
    n = f[0].shape[0]
    for b in f:
        if b.shape != (n, n):
            raise ValueError(f"blocks must all be square of the same shape, got {b.shape}")
        if not np.all(np.isfinite(b)):
            raise ValueError("blocks must be finite")
    if n == 1:
        mu = np.array([np.prod([b[0, 0] for b in f])])
        return mu, f, True
    _hessenberg_triangular(f)
    h = f[-1]
    sweeps = max_sweeps if max_sweeps is not None else 30 * n
    hi = n - 1
    it_since = 0
    total = 0
    converged = True
    while hi > 0:
        # deflation on the Hessenberg factor
        lo = hi
        while lo > 0:
            scale = abs(h[lo, lo]) + abs(h[lo - 1, lo - 1])
            if scale == 0.0:
                scale = np.linalg.norm(h, 1)
            if abs(h[lo, lo - 1]) <= _EPS * scale:
                h[lo, lo - 1] = 0.0
                break
            lo -= 1
        if lo == hi:
            hi -= 1
            it_since = 0
            continue
        if total >= sweeps:
            converged = False
            break
        total += 1
        it_since += 1
        if it_since % 11 == 10:  # exceptional shift
            sigma = complex(np.prod([fi[hi, hi] for fi in f])) * (1 + 0.75j) + abs(h[hi, hi - 1])
        else:
            sigma = _trailing_shift(f, hi)
        t = 1.0 + 0j
        for fi in f[:-1]:
            t *= fi[lo, lo]
        x0 = t * h[lo, lo] - sigma
        x1 = t * h[lo + 1, lo]
        g = _givens(x0, x1)
        _chase(f, lo, g)
        for k in range(lo, hi - 1):
            g = _givens(h[k + 1, k], h[k + 2, k])
            _chase(f, k + 1, g)
            h[k + 2, k] = 0.0
    mu = np.ones(n, dtype=complex)
    for fi in f:
        mu *= np.diag(fi)
    return mu, f, converged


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
