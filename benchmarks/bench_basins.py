"""Basin fractions at scale: cheap recognition against brute-force ``classify``.

System: the Wang–Chen flow :math:`\\dot x = yz + a,\\ \\dot y = x^2 - y,\\ \\dot z = 1 - 4x` at
:math:`a = 0.01`, where a stable equilibrium :math:`(1/4, 1/16, -16a)`, a limit cycle and a
strange attractor coexist (J. C. Sprott, X. Wang, G. Chen, "Coexistence of point, periodic and
strange attractors", Int. J. Bifurcation Chaos 23, 1350093 (2013); X. Wang, G. Chen, Commun.
Nonlinear Sci. Numer. Simul. 17, 1264 (2012)).

1000 initial conditions uniform in :math:`[-1.5, 1.5]^3` (seed 0) are mapped by
:func:`dynsys.analysis.attractors.basins.basin_fractions` (each attractor detected once, the other
ICs recognised by proximity).  The brute-force reference is today's
:func:`dynsys.analysis.attractors.classification.classify` (full detection of every IC, including a
Lyapunov spectrum for every chaotic one) on the first ``--subset`` ICs of the same set, in the
same run; the fast mapper's labels on that subset are compared IC by IC.  Both use the same
transient (500).  Times are wall clock after a warm-up (compilation excluded).

    python benchmarks/bench_basins.py [--n 1000] [--subset 200]
"""

from __future__ import annotations

import argparse
import os
import time

import numpy as np
import sympy as sp

from dynsys.analysis.attractors.basins import basin_fractions
from dynsys.analysis.attractors.classification import classify
from dynsys.core.model import ODE

BOX = ((-1.5, 1.5),) * 3
TRANSIENT = 500.0


def wang_chen() -> ODE:
    x, y, z, a = sp.symbols("x y z a", real=True)
    return ODE("Wang-Chen", [x, y, z], [y * z + a, x**2 - y, 1 - 4 * x], {a: 0.01},
               citation="Sprott, Wang & Chen, Int. J. Bifurcation Chaos 23, 1350093 (2013)")


def kinds_of(labels: np.ndarray, attractors: tuple) -> np.ndarray:
    return np.array([attractors[j].kind for j in labels])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--subset", type=int, default=200)
    args = ap.parse_args()
    m = wang_chen()
    lo, hi = np.array(BOX).T
    ics = np.random.default_rng(0).uniform(lo, hi, size=(args.n, 3))
    basin_fractions(m, None, ics[:4], transient=50.0)  # warm-up: compile the kernels
    classify(m, ics=ics[:2], transient=50.0)

    t0 = time.perf_counter()
    fast = basin_fractions(m, None, ics, transient=TRANSIENT)
    t_fast = time.perf_counter() - t0
    kinds = kinds_of(fast.labels, fast.attractors)

    sub = ics[:args.subset]
    t0 = time.perf_counter()
    brute = classify(m, ics=sub, transient=TRANSIENT)
    t_brute = time.perf_counter() - t0
    kind_brute = np.empty(args.subset, dtype=object)
    for rep in brute.attractors:
        kind_brute[list(rep.ics)] = rep.kind
    agree = float(np.mean(kind_brute == kinds[:args.subset]))

    print(f"Wang-Chen a = 0.01, {args.n} ICs in [-1.5, 1.5]^3, transient {TRANSIENT:g}, "
          f"{os.cpu_count()} cores")
    print(f"basin_fractions: {t_fast:.1f} s for {args.n} ICs ({1e3 * t_fast / args.n:.1f} ms/IC);"
          f" full detection for {fast.n_detected}, recognised {int(fast.recognised.sum())}")
    for kind in ("equilibrium", "periodic", "chaotic", "divergent", "unknown"):
        f = float(np.mean(kinds == kind))
        if f or kind in ("equilibrium", "periodic", "chaotic"):
            print(f"  {kind:<12s} {f:6.3f} +- {np.sqrt(f * (1 - f) / args.n):.3f}")
    print(f"classify (brute force, first {args.subset} ICs, labelled subset): {t_brute:.1f} s "
          f"({1e3 * t_brute / args.subset:.1f} ms/IC); "
          f"estimated for {args.n} ICs: {t_brute * args.n / args.subset:.0f} s")
    for kind in ("equilibrium", "periodic", "chaotic"):
        fb = float(np.mean(kind_brute == kind))
        ff = float(np.mean(kinds[:args.subset] == kind))
        print(f"  {kind:<12s} classify {fb:6.3f}   basin_fractions on the same subset {ff:6.3f}")
    print(f"per-IC agreement on the subset: {agree:.3f}; speed-up per IC "
          f"{(t_brute / args.subset) / (t_fast / args.n):.1f}x")


if __name__ == "__main__":
    main()
