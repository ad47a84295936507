r"""Sparse linear algebra for Newton's method and continuation of large models.

A discretised PDE of :math:`n` states has a Jacobian with :math:`O(n)` structural non-zeros.
Dense Gaussian elimination costs :math:`O(n^3)` a solve and a dense eigenvalue decomposition
about :math:`10 n^3`; a sparse LU factorisation of a banded pattern costs :math:`O(n)`.  This
module holds what Newton's method and pseudo-arclength continuation need, for a
:class:`scipy.sparse` matrix and nothing else (it knows no model):

* :func:`choose_sparse`: the rule.  The sparse path is taken when the dimension is at least
  a crossover and the pattern fills at most :data:`SPARSE_MAX_DENSITY` of the matrix.  The
  crossovers were measured on the 1D Brusselator (``notes/scale.md``, 2-core machine):
  continuation, whose dense cost is dominated by ``numpy.linalg.eigvals`` at every point
  (:math:`\approx 10 n^3`), is faster sparse from 64–96 states on (:data:`SPARSE_MIN_DIM`
  = 96, also used for the linearisation of an equilibrium); the compiled dense Newton
  iteration, parallel over the seeds with no Python in its loop, only from 320–384 states on
  (:data:`NEWTON_SPARSE_MIN_DIM` = 384).
* :func:`lu`: the SuperLU factorisation :math:`P_r A P_c = L U` (:func:`scipy.sparse.linalg.splu`)
  and :func:`lu_sign_logdet`: :math:`\det A = \det P_r\,\det P_c\,\prod_i U_{ii}` (:math:`L`
  has a unit diagonal), so :math:`\operatorname{sign}\det A` is the product of the two
  permutation parities and of the signs of :math:`U_{ii}`, and
  :math:`\ln|\det A| = \sum_i \ln|U_{ii}|` (Golub and Van Loan [1]_, sec. 3.4).
* :func:`bordered` and :func:`solve_bordered`: the pseudo-arclength system
  :math:`\begin{pmatrix} H_u \\ r^{\mathsf T}\end{pmatrix} \delta = b` (Keller [2]_), factored
  as one sparse matrix of size :math:`n + 1`.  The bordered matrix stays regular at a fold,
  where :math:`H_x` alone is singular, so no block elimination with :math:`H_x` is used
  (Govaerts [3]_, ch. 3: block elimination with a singular block is unstable).
* :func:`null_vector`: the unit null vector of an :math:`n \times (n+1)` matrix of rank
  :math:`n`, from one bordered solve.
* :func:`rightmost_eigenvalues`: the eigenvalues of largest real part by ARPACK
  (Lehoucq, Sorensen and Yang [4]_) in shift-invert mode about :math:`\sigma = 0` with the LU
  factors of :math:`A`, as many as it takes to hold every eigenvalue of non-negative real
  part (:func:`bendixson_radius`); see its notes for ``k`` and the fallback.

References
----------
.. [1] G. H. Golub and C. F. Van Loan, *Matrix Computations*, 4th ed. (Johns Hopkins, 2013),
   sec. 3.4 (the determinant from the LU factors).
.. [2] H. B. Keller, "Numerical solution of bifurcation and nonlinear eigenvalue problems",
   in *Applications of Bifurcation Theory* (Academic Press, 1977), 359-384.
.. [3] W. Govaerts, *Numerical Methods for Bifurcations of Dynamical Equilibria* (SIAM, 2000),
   ch. 3 (bordered matrices and block elimination) and sec. 4.4 (test functions).
.. [4] R. B. Lehoucq, D. C. Sorensen and C. Yang, *ARPACK Users' Guide* (SIAM, 1998),
   sec. 3.2 (shift-invert spectral transformation).
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numba
import numpy as np
from scipy import sparse
from scipy.sparse import linalg as spla

from dynsys.core import limits

__all__ = [
    "LINEAR_ALGEBRA",
    "NEWTON_SPARSE_MIN_DIM",
    "SPARSE_MAX_DENSITY",
    "SPARSE_MIN_DIM",
    "bendixson_radius",
    "bordered",
    "check_linear_algebra",
    "choose_sparse",
    "is_sparse",
    "lu",
    "lu_sign_logdet",
    "near_null_vector",
    "null_vector",
    "permutation_parity",
    "rightmost_eigenvalues",
    "solve",
    "solve_bordered",
]

#: The values of the ``linear_algebra`` argument of Newton's method and continuation.
LINEAR_ALGEBRA = ("auto", "dense", "sparse")
#: ``"auto"`` continues equilibria and linearises them sparse from this many states on
#: (measured crossover 64-96 states: see the module docstring and ``notes/scale.md``).
SPARSE_MIN_DIM = 96
#: ``"auto"`` runs Newton's method for equilibria sparse from this many states on (measured
#: crossover 320-384 states against the compiled parallel dense iteration).
NEWTON_SPARSE_MIN_DIM = 384
#: ... and only when the Jacobian's structural non-zeros fill at most this fraction of it.
SPARSE_MAX_DENSITY = 0.05
#: Fewest eigenvalues :func:`rightmost_eigenvalues` asks ARPACK for.
K_MIN = 8


def choose_sparse(n: int, nnz: int, linear_algebra: str = "auto", *,
                  min_dim: int | None = None) -> bool:
    r"""Whether a problem of ``n`` unknowns whose Jacobian has ``nnz`` structural non-zeros
    takes the sparse path: ``"sparse"`` always, ``"dense"`` never, ``"auto"`` when
    :math:`n \ge` ``min_dim`` (default :data:`SPARSE_MIN_DIM`; Newton's method passes
    :data:`NEWTON_SPARSE_MIN_DIM`) and :math:`\mathrm{nnz} \le`
    :data:`SPARSE_MAX_DENSITY` :math:`n^2`.

    Raises
    ------
    ValueError
        ``linear_algebra`` not one of :data:`LINEAR_ALGEBRA`.
    """
    if check_linear_algebra(linear_algebra) != "auto":
        return linear_algebra == "sparse"
    return n >= (SPARSE_MIN_DIM if min_dim is None else min_dim) and \
        nnz <= SPARSE_MAX_DENSITY * n * n


def check_linear_algebra(value: Any) -> str:
    """``value`` if it is one of :data:`LINEAR_ALGEBRA`, else a clear ``ValueError``."""
    if not isinstance(value, str) or value not in LINEAR_ALGEBRA:
        raise ValueError(f"linear_algebra must be one of {LINEAR_ALGEBRA}, got {value!r}")
    return value


def is_sparse(a: Any) -> bool:
    """Whether ``a`` is a :mod:`scipy.sparse` matrix or array."""
    return sparse.issparse(a)


def _square_csc(a: Any, what: str) -> sparse.csc_matrix:
    """``a`` as a CSC matrix of floats (complex ones stay complex)."""
    if not sparse.issparse(a):
        raise TypeError(f"{what} must be a scipy.sparse matrix, got {type(a).__name__}")
    if a.ndim != 2 or a.shape[0] != a.shape[1] or a.shape[0] == 0:
        raise ValueError(f"{what} must be square and non-empty, got shape {a.shape}")
    return sparse.csc_matrix(a, dtype=np.complex128 if np.iscomplexobj(a.data)
                             else np.float64)


def lu(a: Any) -> spla.SuperLU | None:
    """SuperLU factors of the square sparse ``a``, or ``None`` when ``a`` has a non-finite
    entry or is exactly singular (SuperLU met a zero pivot)."""
    a = _square_csc(a, "a")
    if not np.all(np.isfinite(a.data)):
        return None
    try:
        return spla.splu(a)
    except RuntimeError:  # "Factor is exactly singular"
        return None


@numba.njit(cache=True)
def _cycles(perm: np.ndarray) -> int:  # pragma: no cover - compiled
    n = perm.shape[0]
    seen = np.zeros(n, dtype=np.bool_)
    cycles = 0
    for i in range(n):
        if not seen[i]:
            cycles += 1
            j = i
            while not seen[j]:
                seen[j] = True
                j = perm[j]
    return cycles


def permutation_parity(perm: np.ndarray) -> int:
    r"""The sign :math:`\pm 1` of the permutation ``perm`` of ``0 … n-1``:
    :math:`(-1)^{n - c}` with :math:`c` its number of cycles.

    Raises
    ------
    ValueError
        ``perm`` is not a permutation of ``0 … n-1``.
    """
    p = np.asarray(perm)
    if p.ndim != 1 or not np.issubdtype(p.dtype, np.integer) or not np.array_equal(
            np.sort(p), np.arange(p.size)):
        raise ValueError("perm must be a permutation of 0 ... n-1")
    return 1 if (p.size - _cycles(p.astype(np.int64))) % 2 == 0 else -1


def lu_sign_logdet(factors: spla.SuperLU) -> tuple[float, float]:
    r"""``(sign, log|det|)`` of the matrix factored as :math:`P_r A P_c = L U`.

    :math:`\det A = \operatorname{sgn}(P_r)\operatorname{sgn}(P_c)\prod_i U_{ii}` (the unit
    lower triangle contributes 1): the counterpart of :func:`numpy.linalg.slogdet`, from
    factors that are already there.  ``sign`` is 0 and ``log|det|`` :math:`-\infty` when a
    diagonal entry of :math:`U` is zero.
    """
    if not isinstance(factors, spla.SuperLU):
        raise TypeError(f"factors must be a scipy SuperLU object, got {type(factors).__name__}")
    d = factors.U.diagonal()
    if np.any(d == 0.0):
        return 0.0, -math.inf
    sign = permutation_parity(factors.perm_r) * permutation_parity(factors.perm_c)
    sign *= -1 if np.count_nonzero(d < 0.0) % 2 else 1
    return float(sign), float(np.sum(np.log(np.abs(d))))


def bordered(a: Any, row: np.ndarray) -> sparse.csc_matrix:
    r"""The square matrix :math:`\begin{pmatrix} A \\ r^{\mathsf T}\end{pmatrix}` for a sparse
    :math:`A` of shape :math:`(m, m+1)` and a dense row :math:`r` of :math:`m + 1` numbers."""
    if not sparse.issparse(a) or a.ndim != 2 or a.shape[1] != a.shape[0] + 1:
        raise ValueError(f"a must be a sparse (m, m+1) matrix, got {getattr(a, 'shape', a)!r}")
    r = np.asarray(row, dtype=np.float64).reshape(1, -1)
    if r.shape[1] != a.shape[1]:
        raise ValueError(f"row must have {a.shape[1]} entries, got {r.shape[1]}")
    return sparse.csc_matrix(sparse.vstack([a, sparse.csr_matrix(r)], format="csc"))


def solve(a: Any, b: np.ndarray) -> np.ndarray | None:
    """:math:`A^{-1} b` by a sparse LU of the square ``a`` (real or complex; a complex ``b``
    with a real ``a`` is solved as two real systems); ``None`` if ``a`` is singular or the
    solution not finite."""
    factors = lu(a)
    if factors is None:
        return None
    b = np.asarray(b)
    if np.iscomplexobj(b) and factors.U.dtype.kind != "c":
        x = factors.solve(np.ascontiguousarray(b.real)) + 1j * factors.solve(
            np.ascontiguousarray(b.imag))
    else:
        x = factors.solve(b.astype(factors.U.dtype, copy=False))
    return x if np.all(np.isfinite(x)) else None


def solve_bordered(a: Any, row: np.ndarray, b: np.ndarray) -> np.ndarray | None:
    r""":math:`\begin{pmatrix} A \\ r^{\mathsf T}\end{pmatrix}^{-1} b` for a sparse
    :math:`(m, m+1)` ``a`` (:func:`bordered`, :func:`solve`): the Newton step of the
    pseudo-arclength corrector and the tangent solve."""
    return solve(bordered(a, row), b)


def null_vector(a: Any) -> np.ndarray | None:
    r"""Unit null vector of a sparse :math:`(m, m+1)` matrix of rank :math:`m`.

    The bordered system :math:`\begin{pmatrix} A \\ e_j^{\mathsf T}\end{pmatrix} t = e_{m+1}`
    with :math:`j = m+1` (the last unknown, the parameter of a continuation); when that is
    singular (the null vector has no last component: a fold), the border is a fixed random
    unit row.  ``None`` when neither is regular.
    """
    m = a.shape[0]
    rhs = np.zeros(m + 1)
    rhs[m] = 1.0
    last = np.zeros(m + 1)
    last[m] = 1.0
    for row in (last, np.random.default_rng(0).standard_normal(m + 1)):
        t = solve_bordered(a, row, rhs)
        if t is not None and np.linalg.norm(t) > 0:
            return t / np.linalg.norm(t)
    return None


def near_null_vector(a: Any, iterations: int = 3) -> np.ndarray:
    r"""Unit vector :math:`q` with :math:`A q \approx 0` for a nearly singular sparse square
    ``a``, real or complex (the null eigenvector at a fold; :math:`A - i\omega I` at a Hopf
    point): inverse iteration :math:`q \leftarrow A^{-1}q /
    \lVert A^{-1} q\rVert` from a fixed random vector, which converges with the ratio of the
    two smallest eigenvalues in modulus.  An exactly singular ``a`` is shifted by
    :math:`10^{-12}\max|A_{ij}|`."""
    a = _square_csc(a, "a")
    factors = lu(a)
    if factors is None:
        shift = 1e-12 * (1.0 + float(abs(a).max()))
        factors = lu(a - shift * sparse.identity(a.shape[0], format="csc"))
        if factors is None:
            raise ValueError("near_null_vector: the matrix is not finite")
    q = np.random.default_rng(0).standard_normal(a.shape[0]).astype(a.dtype)
    for _ in range(iterations):
        q = factors.solve(q)
        q /= np.linalg.norm(q)
    return q


def bendixson_radius(a: Any) -> tuple[float, float]:
    r"""``(omega, radius)``: a bound :math:`\omega \ge \max\Re\lambda` and the radius of a
    disc about 0 that holds every eigenvalue :math:`\lambda` of ``a`` with
    :math:`\Re\lambda \ge 0`.

    Bendixson's theorem [5]_: every eigenvalue lies in the rectangle
    :math:`[\lambda_{\min}(S), \lambda_{\max}(S)] \times [-\lVert K\rVert_2,
    \lVert K\rVert_2]` with :math:`S = (A + A^{\mathsf T})/2`, :math:`K = (A -
    A^{\mathsf T})/2`.  Bounded in :math:`O(\mathrm{nnz})`: :math:`\lambda_{\max}(S) \le
    \omega = \max_i (S_{ii} + \sum_{j \ne i}|S_{ij}|)` (Gershgorin) and
    :math:`\lVert K\rVert_2 \le \kappa = \max_i \sum_j |K_{ij}|`
    (:math:`\lVert K\rVert_2^2 \le \lVert K\rVert_1\lVert K\rVert_\infty` and
    :math:`\lVert K\rVert_1 = \lVert K\rVert_\infty` for a skew matrix); the radius is
    :math:`\sqrt{\max(\omega, 0)^2 + \kappa^2}`.  For a discretised diffusion operator the
    Laplacian's rows sum to zero and drop out of :math:`\omega`, and it is symmetric and
    drops out of :math:`\kappa`: the bound is set by the reaction terms alone.
    """
    a = _square_csc(a, "a")
    s = (a + a.T) * 0.5
    k = (a - a.T) * 0.5
    diag = s.diagonal()
    off = np.asarray(abs(s).sum(axis=1)).ravel() - np.abs(diag)
    omega = float(np.max(diag + off))
    kappa = float(np.max(np.asarray(abs(k).sum(axis=1)).ravel()))
    return omega, math.hypot(max(omega, 0.0), kappa)


def rightmost_eigenvalues(a: Any, factors: spla.SuperLU | None = None, k: int = K_MIN, *,
                          vectors: bool = False) -> Any:
    r"""Eigenvalues of the sparse square ``a`` with the largest real parts, sorted by
    decreasing real part (conjugate pairs: positive imaginary part first); with ``vectors``
    the pair ``(eigenvalues, right eigenvectors as columns)``.

    ARPACK in shift-invert mode about :math:`\sigma = 0`: the Krylov space of
    :math:`A^{-1}` (applied by the LU ``factors`` of ``a``, made here if not given), whose
    dominant eigenvalues :math:`1/\lambda` are those of :math:`A` nearest the origin: the
    ``k`` returned are every eigenvalue in the disc :math:`|\lambda| \le R`,
    :math:`R = |\lambda_k|`.  ``k`` is doubled until :math:`R` reaches the
    :func:`bendixson_radius`, so that the set holds *every* eigenvalue with
    :math:`\Re\lambda \ge 0`: the count of unstable eigenvalues is exact, and the set is
    all eigenvalues with :math:`\Re\lambda \ge -\sqrt{R^2 - \kappa^2}`.  When the bound
    :math:`\omega` is negative the matrix is stable and the ``k`` eigenvalues nearest 0 are
    returned.

    Notes
    -----
    *Why shift-invert about 0.*  The eigenvalues that decide stability and bifurcations are
    those near the imaginary axis; a discretised diffusion operator adds eigenvalues down to
    :math:`-4D/h^2`, so in ARPACK's regular mode (largest real part) the wanted ones are
    clustered relative to the spread and converge slowly, while :math:`A^{-1}` maps them to the
    largest, well separated, ones (Meerbergen, Spence and Roose [6]_).  Nearest to 0 is not
    rightmost, though (an eigenvalue :math:`0.12` lies farther out than :math:`-0.02`): the
    disc must reach the Bendixson bound before the set can be trusted.
    *k.*  At least :data:`K_MIN` (a few pairs beyond the crossing ones); while the disc falls
    short of the radius, ``k`` grows by the ratio of the radii (times 1.25; at least 8 more,
    at most twice as many).  A caller that continues a branch passes the size that sufficed at
    the previous point, so that one ARPACK run per point is the rule.  A conjugate pair that
    would be cut at the edge of the disc is completed by ARPACK (it returns ``k`` or ``k + 1``
    values for a real matrix).
    *Fallback.*  When ARPACK's subspace of :math:`2k + 1` vectors would span the whole space
    (there it is slower than a dense decomposition; ARPACK not converging doubles ``k``), the
    dense spectrum (:func:`numpy.linalg.eigvals`, refused above
    :data:`~dynsys.core.limits.MAX_DENSE_ENTRIES`).  The start vector is a fixed random one:
    results are reproducible, and it is not orthogonal to the symmetric modes of a lattice
    (a constant vector would be).

    Raises
    ------
    ValueError
        ``a`` is singular (shift-invert about 0 needs :math:`A^{-1}`; shift the matrix).

    References
    ----------
    .. [5] I. Bendixson, "Sur les racines d'une équation fondamentale", *Acta Math.* 25,
       359-365 (1902); R. A. Horn and C. R. Johnson, *Matrix Analysis*, 2nd ed. (Cambridge,
       2013), sec. 6.1 (Gershgorin discs).
    .. [6] K. Meerbergen, A. Spence and D. Roose, "Shift-invert and Cayley transforms for
       detection of rightmost eigenvalues of nonsymmetric matrices", *BIT* 34, 409-423 (1994).
    """
    a = _square_csc(a, "a")
    n = a.shape[0]
    k = limits.check_count("k", k, 10**6, minimum=1)
    if factors is None:
        factors = lu(a)
        if factors is None:
            raise ValueError("rightmost_eigenvalues: the matrix is singular or not finite")
    omega, radius = bendixson_radius(a)
    op = spla.LinearOperator((n, n), matvec=factors.solve, dtype=np.float64)
    v0 = np.random.default_rng(0).standard_normal(n)
    while 2 * k + 1 < n:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", sparse.SparseEfficiencyWarning)
                out = spla.eigs(a, k=k, sigma=0.0, OPinv=op, v0=v0, which="LM",
                                ncv=min(n - 1, max(2 * k + 1, 20)),
                                return_eigenvectors=vectors)
        except spla.ArpackNoConvergence:
            k *= 2
            continue
        ev = out[0] if vectors else out
        reach = float(np.max(np.abs(ev)))
        if omega < 0.0 or reach >= radius:
            return _sorted(ev, out[1] if vectors else None)
        # as many more as a count growing linearly with the radius asks for (the count of a
        # lattice grows more slowly), at least 8 more, at most twice as many
        k = min(2 * k, max(k + 8, math.ceil(1.25 * k * radius / max(reach, 1e-300))))
    limits.check_limit("dense eigenvalues of a sparse matrix", n * n, "MAX_DENSE_ENTRIES")
    if vectors:
        return _sorted(*np.linalg.eig(a.toarray()))
    return _sorted(np.linalg.eigvals(a.toarray()))


def _sorted(ev: np.ndarray, vec: np.ndarray | None = None) -> Any:
    ev = np.asarray(ev, dtype=complex)
    order = np.lexsort((-ev.imag, -ev.real))
    return ev[order] if vec is None else (ev[order], np.asarray(vec, dtype=complex)[:, order])
