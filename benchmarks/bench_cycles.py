"""Benchmark: a 200-point cycle branch of the particle and the Lorenz cycle branch.

Run ``python benchmarks/bench_cycles.py [--baseline-every K] [--only particle|lorenz]
[--pydstool PYTHON] [--json]``.  All rows in one run.  The particle (target <= 10 s):

* ``dynsys m=4 cold``  :func:`dynsys.analysis.continuation.cycles.continue_cycle` from the Hopf
point of
  revolution I (gamma = 1, in b3), 4 shooting segments, ``ArclengthOptions(ds = ds_max = 0.004,
  max_points = 200)``: exactly 200 points from b3 = 0.61 upward, with Floquet multipliers,
  stability and test functions (the first PD is located on the way).  "cold" includes building
  and compiling the sensitivity model in this process (the kernels may be on disk already);
* ``dynsys m=K warm``  the same branch again (best of 3), for K = 1 (single shooting), 2, 4, 8
  segments: the measurement behind the default of 4 segments;
* ``scipy natural``   natural-parameter stepping over the same 200 b3 values: at each value
  :func:`scipy.optimize.root` (``hybr``, exact Jacobian) on the single-shooting system with
  ``solve_ivp`` (DOP853) on the variational equations, at the same tolerances
  (rtol 1e-10, atol 1e-12), started from the previous orbit (``find_periodic_orbit(...,
  backend="scipy")`` with the period given), multipliers by ``eig`` of the monodromy matrix.
  ``--baseline-every K`` solves only every K-th point and scales the time by K (reported).

The table gives wall time, points, the PD value located on the way, the number of shooting
evaluations and, for the scipy row, failures and the largest period difference between the
scipy orbits and the dynsys branch (m = 4) at the same parameter values.  With other segment
counts the 200 points end at slightly different parameter values (``last_param``): the
arclength steps are the same size but the curves are parametrised differently.

The Lorenz cycle branch (sigma = 10, beta = 8/3): ``continue_cycle`` from the Hopf point at
rho = 24.7368 down to ``stop`` = 13.9266, next to the homoclinic orbit (rho = 13.92656), where
the large multiplier reaches 2e8 and the period grows without bound (``max_period = 20``):

* ``lorenz dynsys cold`` / ``warm``: default options (``ds_max = 0.2``, 4 segments), first
  call in the process and best of 7; ``lorenz dynsys ds_max=D warm``: the same branch with
  larger steps (fewer points, each converged to the same tolerances);
* ``lorenz dynsys collocation warm``: the same branch with ``method="collocation"`` (40
  intervals, degree 4, mesh adapted every 10 points), best of 5; ``max_dperiod_vs_m4``: the
  largest relative difference of its periods from 16-segment shooting at 8 of its rho values
  whose largest multiplier is below 100;
* ``ring n=100 collocation``: a ring of 50 diffusively coupled Stuart-Landau oscillators
  (100 states), the synchronous cycle continued by collocation (10 intervals) from its Hopf
  point mu = 0 to mu = 0.5, second call in the process; ``max_dperiod``: the largest
  difference from the closed-form period 2 pi;
* ``lorenz scipy natural``: as for the particle, at the dynsys branch's rho values;
* ``lorenz pydstool LC-C``: PyDSTool's PyCont LC-C (AUTO's orthogonal collocation, NTST = 50,
  NCOL = 4, adaptive mesh), from its own Hopf point to the first cycle with rho <= stop, best
  of 5 (``benchmarks/pydstool_lorenz_cycles.py``, run with ``--pydstool PYTHON``, the
  interpreter of an environment that has PyDSTool: it needs Python <= 3.9, NumPy < 1.24, SWIG
  and a C compiler, so it is not part of the bench extra).  ``max_dperiod_vs_dynsys``: the
  largest relative difference between its periods and dynsys's ``find_periodic_orbit`` at
  the same rho (8 points along the branch).
"""

from __future__ import annotations

import argparse
import gc
import json
import subprocess
import time
from pathlib import Path

import numpy as np

from dynsys.analysis.continuation.curve import ArclengthOptions
from dynsys.analysis.continuation.cycles import continue_cycle
from dynsys.analysis.continuation.equilibria import continue_equilibrium
from dynsys.analysis.orbits.periodic import find_periodic_orbit
from dynsys.integration.events import Hyperplane
from dynsys.models.classic import lorenz, particle

OPTIONS = ArclengthOptions(ds=0.004, ds_min=1e-8, ds_max=0.004, max_points=200,
                           newton_tol=1e-9)


def _hopf():
    m = particle()
    eq = continue_equilibrium(m, "b3", 0.9, x0=[0.0, -0.47, 1.0, 1.25])
    return m, eq.points_of("hopf")[0]


def _dynsys(m, hp, segments):
    t = time.perf_counter()
    b = continue_cycle(m, hp, "b3", 2.0, options=OPTIONS, segments=segments)
    return time.perf_counter() - t, b


def _scipy(m, branch, every, param="b3"):
    """Natural-parameter stepping with SciPy shooting over the branch's parameter values."""
    fixed = dict(branch.fixed)
    x = branch.states[0]
    T = float(branch.period[0])
    idx = list(range(0, len(branch), every))
    periods = {}
    failures = 0
    t = time.perf_counter()
    for i in idx:
        params = {**fixed, param: float(branch.param_values[i])}
        f0 = m.compiled.eval_rhs(0.0, x, m.param_vector(params))
        sec = Hyperplane(tuple(f0), float(f0 @ x), direction=1)
        orb = find_periodic_orbit(m, x, params, period=T, section=sec, backend="scipy",
                                  rtol=1e-10, atol=1e-12, tol=1e-8, max_iter=50)
        if not orb.success:
            failures += 1
            continue
        x, T = orb.point, orb.period
        periods[i] = T
    wall = time.perf_counter() - t
    dT = max(abs(periods[i] - branch.period[i]) for i in periods) if periods else float("nan")
    return wall * every, len(idx), failures, dT


LORENZ_STOP = 13.9266


def _lorenz_branch(m, hp, options=None, method="shooting"):
    """``(wall s, branch)``, timed as :mod:`timeit` does: after a garbage collection, with
    the collector off during the call (the PyDSTool rows are timed the same way), so that a
    full collection of the model's SymPy objects does not land in some runs only."""
    gc.collect()
    gc.disable()
    try:
        t = time.perf_counter()
        b = continue_cycle(m, hp, "rho", LORENZ_STOP, max_period=20.0, options=options,
                           method=method)
        return time.perf_counter() - t, b
    finally:
        gc.enable()


def _shooting_dperiod(m, b, samples=8):
    """Largest relative period difference of ``b`` from 16-segment shooting at ``samples``
    of its rho values with a largest multiplier below 100 (4 Newton steps, rho fixed)."""
    from dynsys.analysis.orbits.shooting import MultipleShooting

    big = np.max(np.abs(b.eigenvalues), axis=1)
    idx = np.flatnonzero(big < 100.0)
    worst = 0.0
    for i in idx[np.linspace(0, idx.size - 1, samples).astype(int)]:
        rho = float(b.param_values[i])
        sh = MultipleShooting(m, "rho", m.param_vector({**b.fixed, "rho": rho}), 16,
                              b.meta["phase_component"])
        u = sh.initial_unknowns(b.states[i], float(b.period[i]), rho)
        row = np.zeros(sh.size)
        row[-1] = 1.0
        for _ in range(4):
            ev = sh.evaluate(u)
            u = u - np.linalg.solve(np.vstack([ev.jacobian, row]),
                                    np.append(ev.residual, u[-1] - rho))
        worst = max(worst, abs(u[-2] - b.period[i]) / u[-2])
    return worst


def _ring_row():
    """The synchronous cycle of a ring of 50 Stuart-Landau oscillators by collocation."""
    from dynsys.analysis.continuation.branch import SpecialPoint
    from dynsys.models.lattice import lattice_ode

    def rule(s):
        x, y, p = s("x"), s("y"), s.p
        r2 = x**2 + y**2
        return {"x": p["mu"] * x - p["om"] * y - x * r2 + p["K"] * (s("x", -1) - 2 * x
                                                                     + s("x", 1)),
                "y": p["om"] * x + p["mu"] * y - y * r2 + p["K"] * (s("y", -1) - 2 * y
                                                                     + s("y", 1))}

    m = lattice_ode("stuart_landau_ring", ["x", "y"], 50, rule, {"mu": 0.0, "om": 1.0,
                                                                 "K": 0.2})
    hp = SpecialPoint("hopf", 0, 0.0, np.zeros(m.dim), {"mu": 0.0, "om": 1.0, "K": 0.2},
                      {"frequency": 1.0})
    walls = []
    for _ in range(2):
        t = time.perf_counter()
        b = continue_cycle(m, hp, "mu", 0.5, method="collocation", intervals=10,
                           amplitude=0.05)
        walls.append(time.perf_counter() - t)
    return {"impl": "ring n=100 collocation", "wall_s": walls[-1], "points": len(b),
            "cold_s": walls[0], "ms_per_point": 1e3 * walls[-1] / len(b),
            "max_dperiod": float(np.max(np.abs(b.period - 2 * np.pi)))}


def _pydstool(python, m, branch):
    """PyDSTool's LC-C run in the interpreter ``python``; its periods checked against dynsys's
    ``find_periodic_orbit`` at the same rho (started from the nearest dynsys cycle)."""
    script = Path(__file__).with_name("pydstool_lorenz_cycles.py")
    run = subprocess.run([python, str(script), "--stop", str(LORENZ_STOP)],
                         capture_output=True, text=True, timeout=900)
    lines = [ln for ln in run.stdout.splitlines() if ln.startswith('{"cold_s"')]
    if run.returncode != 0 or not lines:
        tail = (run.stderr.strip().splitlines() or ["no output"])[-1]
        return {"impl": "lorenz pydstool LC-C", "wall_s": float("nan"), "points": 0,
                "error": tail}
    d = json.loads(lines[-1])
    rho, period = np.array(d["rho"]), np.array(d["period"])
    worst = 0.0
    for k in np.linspace(1, rho.size - 1, 8).astype(int):
        i = int(np.argmin(np.abs(branch.param_values - rho[k])))
        params = {**branch.fixed, "rho": float(rho[k])}
        orb = find_periodic_orbit(m, branch.states[i], params, period=float(branch.period[i]),
                                  rtol=1e-11, atol=1e-12, tol=1e-10)
        if orb.success:
            worst = max(worst, abs(orb.period - period[k]) / orb.period)
    return {"impl": "lorenz pydstool LC-C warm", "wall_s": d["warm_s"], "points": d["points"],
            "cold_s": d["cold_s"], "last_param": float(rho[-1]), "last_period": float(period[-1]),
            "max_dperiod_vs_dynsys": worst}


def _lorenz_rows(args):
    rows = []
    m = lorenz()
    eq = continue_equilibrium(m, "rho", 30.0, params={"rho": 20.0}, x0=[7.0, 7.0, 19.0])
    hp = eq.points_of("hopf")[0]
    wall, ref = _lorenz_branch(m, hp)
    rows.append({"impl": "lorenz dynsys cold", "wall_s": wall, "points": len(ref),
                 "last_param": float(ref.param_values[-1]),
                 "last_period": float(ref.period[-1]),
                 "max_multiplier": float(np.max(np.abs(ref.eigenvalues)))})
    for dmax in (None, 0.5, 1.0):
        opts = None if dmax is None else ArclengthOptions(ds=1e-2, ds_max=dmax, newton_tol=1e-9,
                                                          max_points=500)
        best = None
        for _ in range(7):
            w, b = _lorenz_branch(m, hp, opts)
            best = w if best is None else min(best, w)
        rows.append({"impl": "lorenz dynsys warm" + ("" if dmax is None else f" ds_max={dmax}"),
                     "wall_s": best, "points": len(b), "ms_per_point": 1e3 * best / len(b),
                     "last_param": float(b.param_values[-1]),
                     "last_period": float(b.period[-1])})
    warm = rows[1]["wall_s"]
    best = None
    for _ in range(5):
        w, bc = _lorenz_branch(m, hp, method="collocation")
        best = w if best is None else min(best, w)
    rows.append({"impl": "lorenz dynsys collocation warm", "wall_s": best, "points": len(bc),
                 "ms_per_point": 1e3 * best / len(bc),
                 "last_param": float(bc.param_values[-1]),
                 "last_period": float(bc.period[-1]),
                 "max_dperiod_vs_m4": _shooting_dperiod(m, bc),
                 "ratio_vs_dynsys_warm": best / warm})
    rows.append(_ring_row())
    wall, n, fails, dT = _scipy(m, ref, args.baseline_every, "rho")
    rows.append({"impl": "lorenz scipy natural" + (f" (every {args.baseline_every}, scaled)"
                                                   if args.baseline_every > 1 else ""),
                 "wall_s": wall, "points": n, "failures": fails, "max_dperiod_vs_m4": dT,
                 "ratio_vs_dynsys_warm": wall / warm})
    if args.pydstool:
        row = _pydstool(args.pydstool, m, ref)
        row["ratio_vs_dynsys_warm"] = row["wall_s"] / warm
        rows.append(row)
    return rows


def _particle_rows(args):
    rows = []
    m, hp = _hopf()
    wall, b = _dynsys(m, hp, 4)
    pd = b.points_of("period_doubling")
    rows.append({"impl": "dynsys m=4 cold", "wall_s": wall, "points": len(b),
                 "status": b.message, "pd": pd[0].param if pd else None,
                 "evaluations": b.meta["n_evaluations"]})
    ref = b
    for seg in (1, 2, 4, 8):
        best = None
        for _ in range(3):
            w, bb = _dynsys(m, hp, seg)
            best = w if best is None else min(best, w)
        pdv = bb.points_of("period_doubling")
        rows.append({"impl": f"dynsys m={seg} warm", "wall_s": best, "points": len(bb),
                     "status": bb.message, "pd": pdv[0].param if pdv else None,
                     "evaluations": bb.meta["n_evaluations"],
                     "last_param": float(bb.param_values[-1])})
    wall, n, fails, dT = _scipy(m, ref, args.baseline_every)
    rows.append({"impl": "scipy natural" + (f" (every {args.baseline_every}, scaled)"
                                            if args.baseline_every > 1 else ""),
                 "wall_s": wall, "points": n, "failures": fails, "max_dperiod_vs_m4": dT})
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline-every", type=int, default=1)
    ap.add_argument("--only", choices=("particle", "lorenz"))
    ap.add_argument("--pydstool", metavar="PYTHON",
                    help="interpreter of an environment with PyDSTool (Lorenz row)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows = []
    if args.only != "lorenz":
        rows += _particle_rows(args)
    if args.only != "particle":
        rows += _lorenz_rows(args)
    if args.json:
        print(json.dumps(rows, indent=1))
        return
    print(f"{'implementation':34s} {'wall s':>8s} {'points':>6s}  notes")
    for r in rows:
        notes = ", ".join(f"{k}={v:.6g}" if isinstance(v, float) else f"{k}={v}"
                          for k, v in r.items() if k not in ("impl", "wall_s", "points"))
        print(f"{r['impl']:34s} {r['wall_s']:8.3f} {r['points']:6d}  {notes}")


if __name__ == "__main__":
    main()
