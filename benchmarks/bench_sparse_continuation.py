"""Benchmark: continuation of equilibria of a discretised PDE, sparse against dense.

Run ``python benchmarks/bench_sparse_continuation.py`` (``--cells 128,256,1024``,
``--dense-max 256`` states, ``--crossover`` for the crossover tables); prints its tables, the
machine and its load (``os.getloadavg``).

The model: the 1D Brusselator (``dynsys.models.lattice.brusselator_1d``: A = 2, D_u = 1,
D_v = 8, zero flux) on a line of length L = 64 with 128, 256 and 1024 cells (256, 512 and
2048 states; h = 0.5, 0.25, 1/16: the same PDE refined), its homogeneous state continued in B
from 2 to 3.5.  Every branch point is a discrete Turing threshold (closed form); the
``error`` columns are the largest distance of a located one from its threshold.

1. **Continuation** (seconds, the model compiled beforehand; best of ``--repeat``):

   * ``sparse``  ``continue_equilibrium`` as chosen automatically above the crossover: sparse
     LU corrector, certified rightmost eigenvalues, branch points from the LU determinant;
   * ``dense``   the same call with ``linear_algebra="dense"`` (compiled dense corrector,
     ``numpy.linalg.eigvals`` at every point), up to ``--dense-max`` states;
   * ``scipy``   a minimal SciPy baseline: natural-parameter continuation on a uniform grid of
     B with as many points as dynsys's branch, each point by Newton's method with
     ``scipy.sparse.linalg.spsolve`` and the compiled sparse Jacobian from the previous
     point, and the number of unstable eigenvalues from ``scipy.sparse.linalg.eigs``
     (shift-invert about 0, k = 40, not certified); a branch point is a change of that
     number, placed at the midpoint of its grid interval (no location).

   Ratios: ``dense / sparse`` and ``scipy / sparse``.
2. **Crossover** (``--crossover``): the same continuation from B = 2 to 3.2 with h = 0.5 on
   8 … 64 cells (16 … 128 states), dense and sparse forced; and Newton's method
   (``newton_batch``) from 16 seeds near the homogeneous state at B = 2.5, 32 … 1024 states.
"""

from __future__ import annotations

import argparse
import math
import os
import time
from functools import partial

import numpy as np
from scipy.sparse import linalg as spla

import dynsys
from dynsys.analysis.orbits.equilibria import newton_batch
from dynsys.models.lattice import brusselator_1d

A, DU, DV = 2.0, 1.0, 8.0


def _thresholds(n: int, L: float) -> list[float]:
    h = L / n
    mus = [4 / h**2 * math.sin(k * math.pi / (2 * n)) ** 2 for k in range(1, n)]
    return sorted((1 + DU * mu) * (A**2 + DV * mu) / (DV * mu) for mu in mus)


def _homogeneous(n: int, B: float) -> np.ndarray:
    return np.concatenate([np.full(n, A), np.full(n, B / A)])


def _best(fn, repeat: int) -> tuple[float, object]:
    best, out = math.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _error(found: list[float], exact: list[float]) -> float:
    if len(found) != len(exact):
        return math.nan
    return float(np.max(np.abs(np.sort(found) - np.array(exact)))) if exact else 0.0


def _continue(m: dynsys.Model, n: int, stop: float, la: str) -> dynsys.Branch:
    return dynsys.continue_equilibrium(m, "B", stop, x0=_homogeneous(n, 2.0),
                                       params={"B": 2.0}, linear_algebra=la)


def _scipy_natural(m: dynsys.Model, n: int, stop: float, points: int) -> list[float]:
    """Natural-parameter continuation with spsolve Newton; branch points to grid accuracy."""
    c = m.compiled
    grid = np.linspace(2.0, stop, points)
    x = _homogeneous(n, 2.0)
    counts, bps = [], []
    v0 = np.random.default_rng(0).standard_normal(2 * n)
    for B in grid:
        p = m.param_vector({"B": B})
        for _ in range(20):
            f = c.eval_rhs(0.0, x, p)
            if np.max(np.abs(f)) <= 1e-10:
                break
            x = x - spla.spsolve(c.eval_jac_sparse(0.0, x, p).tocsc(), f)
        ev = spla.eigs(c.eval_jac_sparse(0.0, x, p).tocsc(), k=40, sigma=0.0, v0=v0,
                       return_eigenvectors=False)
        counts.append(int(np.count_nonzero(ev.real > 0)))
    for i in range(1, points):
        bps += [0.5 * (grid[i - 1] + grid[i])] * abs(counts[i] - counts[i - 1])
    return bps


def _continuation_table(cells: list[int], dense_max: int, repeat: int) -> None:
    L, stop = 64.0, 3.5
    print(f"\n1. Continuation of the Brusselator's homogeneous state, B = 2 -> {stop}, "
          f"L = {L:g} (seconds)")
    print(f"{'states':>6} {'build':>6} {'points':>6} {'BPs':>4} {'sparse':>7} {'error':>8}"
          f" {'dense':>7} {'error':>8} {'ratio':>6} {'scipy':>7} {'error':>8} {'ratio':>6}")
    for n in cells:
        t0 = time.perf_counter()
        m = brusselator_1d(n=n, L=L, B=2.0)
        _ = m.compiled
        build = time.perf_counter() - t0
        exact = [b for b in _thresholds(n, L) if b < stop]
        ts, br = _best(partial(_continue, m, n, stop, "auto"), repeat)
        bps = [s.param for s in br.special_points if s.type == "branch_point"]
        td, ed = math.nan, math.nan
        if 2 * n <= dense_max:
            td, brd = _best(partial(_continue, m, n, stop, "dense"), 1)
            ed = _error([s.param for s in brd.special_points if s.type == "branch_point"],
                        exact)
        tb, sbps = _best(partial(_scipy_natural, m, n, stop, len(br)), repeat)
        print(f"{2 * n:>6} {build:>6.1f} {len(br):>6} {len(exact):>4} {ts:>7.2f}"
              f" {_error(bps, exact):>8.1e} {td:>7.2f} {ed:>8.1e} {td / ts:>6.1f} {tb:>7.2f}"
              f" {_error(sbps, exact):>8.1e} {tb / ts:>6.2f}", flush=True)


def _crossover_tables(repeat: int) -> None:
    print("\n2a. Crossover, continuation B = 2 -> 3.2, h = 0.5 (seconds, best of "
          f"{repeat})")
    print(f"{'states':>6} {'dense':>7} {'sparse':>7} {'dense/sparse':>12}")
    for n in (8, 16, 24, 32, 40, 48, 64):
        m = brusselator_1d(n=n, L=n / 2, B=2.0)
        _continue(m, n, 2.2, "dense")
        _continue(m, n, 2.2, "sparse")
        td, _ = _best(partial(_continue, m, n, 3.2, "dense"), repeat)
        ts, _ = _best(partial(_continue, m, n, 3.2, "sparse"), repeat)
        print(f"{2 * n:>6} {td:>7.3f} {ts:>7.3f} {td / ts:>12.2f}", flush=True)
    print(f"\n2b. Crossover, Newton from 16 seeds, B = 2.5, h = 0.5 (ms, best of {repeat})")
    print(f"{'states':>6} {'dense':>7} {'sparse':>7} {'dense/sparse':>12}")
    for n in (16, 32, 64, 96, 128, 256, 512):
        m = brusselator_1d(n=n, L=n / 2, B=2.5)
        p = m.param_vector()
        seeds = _homogeneous(n, 2.5) + 0.01 * np.random.default_rng(0).standard_normal(
            (16, 2 * n))
        newton_batch(m, seeds[:2], p, linear_algebra="dense")
        newton_batch(m, seeds[:2], p, linear_algebra="sparse")
        td, _ = _best(partial(newton_batch, m, seeds, p, linear_algebra="dense"), repeat)
        ts, _ = _best(partial(newton_batch, m, seeds, p, linear_algebra="sparse"), repeat)
        print(f"{2 * n:>6} {1e3 * td:>7.1f} {1e3 * ts:>7.1f} {td / ts:>12.2f}", flush=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", default="128,256,1024")
    ap.add_argument("--dense-max", type=int, default=256, help="largest dense run (states)")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--crossover", action="store_true")
    args = ap.parse_args()
    print(f"machine: {os.cpu_count()} cores, load average before {os.getloadavg()}")
    _continuation_table([int(c) for c in args.cells.split(",")], args.dense_max, args.repeat)
    if args.crossover:
        _crossover_tables(args.repeat)
    print(f"\nload average after {os.getloadavg()}")


if __name__ == "__main__":
    main()
