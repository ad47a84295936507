"""Continuation wall times: dynsys versus natural-parameter stepping with SciPy, same points.

Each row traces one branch with dynsys and then recomputes the *same* points (the parameter
values dynsys accepted) by natural-parameter stepping: at each value,
:func:`scipy.optimize.root` (``hybr``, with the analytic Jacobian) started from the previous
solution, then the eigenvalues of the Jacobian, which is what a SciPy user writes by hand.
Natural-parameter stepping cannot pass a fold, so the equilibrium row uses revolution I of
the particle (γ = 1) from b₃ = 0.5 upward, a branch without folds (it has the Hopf point at
b₃ ≈ 0.6102).  The SciPy baseline runs twice: with the NumPy-lambdified model
(``model.numpy_rhs``/``numpy_jac``, the usual way) and with the compiled kernels as callbacks
(``model.compiled.eval_rhs``/``eval_jac``), to separate the algorithm from the callbacks.

Both are warm: one untimed run first (kernel loading, SymPy lambdification of l1's
derivatives).  Times are the best of ``--repeat`` runs.

    python benchmarks/bench_continuation.py [--repeat 3] [--points 1000]

Adding a row: write a function ``(args) -> Row`` and append it to :data:`ROWS`.
"""

from __future__ import annotations

import argparse
import os
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Row:
    """One line of the table."""

    what: str          # branch description
    points: int        # points on the branch (the same points for both methods)
    dynsys_s: float    # dynsys wall time (s)
    baseline: str      # what the baseline is
    baseline_s: float  # baseline wall time (s)
    check: str         # agreement between the two (max difference, ...)

    @property
    def ratio(self) -> float:
        return self.baseline_s / self.dynsys_s


def best_of(repeat: int, fn: Callable[[], object]) -> tuple[float, object]:
    best, out = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t)
    return best, out


def natural_stepping(rhs: Callable, jac: Callable, params: np.ndarray, ip: int,
                     values: np.ndarray, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """scipy.optimize.root at each parameter value from the previous solution + eigenvalues."""
    from scipy.optimize import root

    pv = params.copy()
    x = np.array(x0, dtype=float)
    states = np.empty((values.size, x.size))
    eig = np.empty((values.size, x.size), dtype=complex)
    for k, p in enumerate(values):
        pv[ip] = p
        sol = root(lambda y, pv=pv: rhs(y, pv), x, jac=lambda y, pv=pv: jac(y, pv),
                   method="hybr", tol=1e-12)
        if not sol.success:
            raise RuntimeError(f"scipy root failed at {p}: {sol.message}")
        x = sol.x
        states[k] = x
        eig[k] = np.linalg.eigvals(jac(x, pv))
    return states, eig


def particle_equilibrium_rows(args: argparse.Namespace) -> list[Row]:
    from dynsys.analysis.continuation.curve import ArclengthOptions
    from dynsys.analysis.continuation.equilibria import continue_equilibrium
    from dynsys.models.classic import particle

    m = particle()
    prm = {"gamma": 1.0}
    x0 = [0.1169, -0.4594, 1.0288, 1.2452]
    opt = ArclengthOptions(ds=5e-4, ds_max=5e-4, max_points=args.points)

    def run(tests: bool = True) -> object:
        return continue_equilibrium(m, "b3", 1.5, start=0.5, params=prm, x0=x0, options=opt,
                                    tests=tests)

    run()  # warm
    t_dyn, branch = best_of(args.repeat, run)
    t_plain, _ = best_of(args.repeat, lambda: run(False))
    values = branch.param_values
    pvec = m.param_vector(prm)
    ip = m.param_names.index("b3")
    np_rhs_f, np_jac_f = m._np_rhs, m._np_jac

    def np_rhs(y: np.ndarray, pv: np.ndarray) -> np.ndarray:
        return np.array(np_rhs_f(0.0, y, pv), dtype=float)

    def np_jac(y: np.ndarray, pv: np.ndarray) -> np.ndarray:
        return np.array(np_jac_f(0.0, y, pv), dtype=float).reshape(m.dim, m.dim)

    c = m.compiled

    def c_rhs(y: np.ndarray, pv: np.ndarray) -> np.ndarray:
        return c.eval_rhs(0.0, y, pv)

    def c_jac(y: np.ndarray, pv: np.ndarray) -> np.ndarray:
        return c.eval_jac(0.0, y, pv)

    rows = []
    for label, rhs, jac in (("scipy root, lambdified NumPy model", np_rhs, np_jac),
                            ("scipy root, compiled kernels", c_rhs, c_jac)):
        natural_stepping(rhs, jac, pvec, ip, values[:5], branch.states[0])  # warm
        t_sp, (states, eig) = best_of(args.repeat, lambda rhs=rhs, jac=jac: natural_stepping(
            rhs, jac, pvec, ip, values, branch.states[0]))
        diff = float(np.max(np.abs(states - branch.states)))
        rows.append(Row("particle rev. I equilibria, γ=1, b₃ from 0.5, with tests "
                        f"(found {', '.join(s.type for s in branch.special_points)})",
                        len(values), t_dyn, label, t_sp, f"max |Δx| = {diff:.1e}"))
        rows.append(Row("the same, tests=False (points + eigenvalues only, as the baseline)",
                        len(values), t_plain, label, t_sp, f"max |Δx| = {diff:.1e}"))
    return rows


def particle_cycle_rows(args: argparse.Namespace) -> list[Row]:
    """200-point cycle branch of the particle from its Hopf point (helper B; details and the
    single- vs multiple-shooting rows in ``benchmarks/bench_cycles.py``).  The SciPy baseline
    (root + solve_ivp shooting, natural stepping over the same 200 values) runs once: ~30-90 s.
    """
    from bench_cycles import _dynsys, _hopf, _scipy

    m, hp = _hopf()
    _dynsys(m, hp, 4)  # warm-up (model build and kernels)
    t_dyn, branch = best_of(args.repeat, lambda: _dynsys(m, hp, 4)[1])
    t_sp, n, fails, d_t = _scipy(m, branch, 1)
    return [Row("particle QP I cycles from the Hopf point, γ=1, b₃ from 0.61, 4 segments, "
                "multipliers + tests", len(branch), t_dyn,
                "scipy root + solve_ivp shooting, natural stepping", t_sp,
                f"max |ΔT| = {d_t:.1e}, {fails} failures")]


#: The table: functions ``(args) -> Row | list[Row]``; append cycle rows here.
ROWS: list[Callable[[argparse.Namespace], Row | list[Row]]] = [particle_equilibrium_rows,
                                                               particle_cycle_rows]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="best of this many runs")
    ap.add_argument("--points", type=int, default=1000, help="points of the equilibrium branch")
    args = ap.parse_args()
    rows: list[Row] = []
    for make in ROWS:
        r = make(args)
        rows.extend(r if isinstance(r, list) else [r])
    print(f"continuation benchmarks, warm, best of {args.repeat}, on {os.cpu_count()} cores")
    print("| branch | points | dynsys [s] | baseline | baseline [s] | ratio | agreement |")
    print("|---|---:|---:|---|---:|---:|---|")
    for r in rows:
        print(f"| {r.what} | {r.points} | {r.dynsys_s:.3f} | {r.baseline} | "
              f"{r.baseline_s:.3f} | {r.ratio:.1f}x | {r.check} |")


if __name__ == "__main__":
    main()
