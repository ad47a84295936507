"""The particle's (γ, b₃) phase diagram at scale: local processes, a dask cluster, SciPy.

One command prints one table:

1. the diagram on an N × N grid over the paper's region (γ ∈ [−0.5, 3], b₃ ∈ [0, 1.2]),
   ``--ics`` initial conditions per point, into a Zarr tile store, on a local pool of
   ``--workers`` processes (the target: ≤ 5 min for 64 × 64 with 4 ICs on 2 cores);
2. the same diagram on a ``dask.distributed.LocalCluster`` of as many worker processes
   (1 thread each) on loopback, its time against the local run (target ≤ 1.3×) and whether
   the two results are identical;
3. on a seeded sample of grid points, the same classification with ``backend="scipy"``
   (``solve_ivp``/``scipy.optimize``) against the compiled backend, in this process, warm.

With ``--n`` below 64 the 64 × 64 times are also given extrapolated by the number of points
(the grid spans the same region, so the mix of states is the same), clearly labelled.

    python benchmarks/bench_phase_diagram.py                  # the full 64 x 64 benchmark
    python benchmarks/bench_phase_diagram.py --n 16           # reduced, with extrapolation
    python benchmarks/bench_phase_diagram.py --n 16 --no-dask --sample 4
    python benchmarks/bench_phase_diagram.py --plot diagram64.png    # and draw the diagram

Worker start-up (spawning, loading the compiled kernels) is inside both timed runs; the
cluster's own start is timed separately. The numbers depend on what else runs on the
machine: the table prints the load average before and after.
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from pathlib import Path

import numpy as np
from requirements import require

from dynsys.analysis.attractors.classification import classify
from dynsys.models.particle.reduced import reduced_particle
from dynsys.studies.particle.diagram import phase_diagram
from dynsys.studies.particle.naming import IC_BOX, particle_state

GAMMA = (-0.5, 3.0)
B3 = (0.0, 1.2)
FULL = 64


def classify_timed(gamma: float, b3: float, n_ics: int, seed: int, backend: str
                   ) -> tuple[float, str]:
    t = time.perf_counter()
    result = classify(reduced_particle(), {"gamma": gamma, "b3": b3}, n_ics=n_ics, seed=seed,
                      ic_box=IC_BOX, transient=1000.0, namer=particle_state, backend=backend)
    return time.perf_counter() - t, result.state


def _cpu_children() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _cpu_self() -> float:
    usage = resource.getrusage(resource.RUSAGE_SELF)
    return usage.ru_utime + usage.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=FULL, help="grid points per axis (default 64)")
    ap.add_argument("--ics", type=int, default=4, help="initial conditions per point")
    ap.add_argument("--workers", type=int, default=2, help="local processes / dask workers")
    ap.add_argument("--tile", type=int, default=8, help="tile side of the Zarr store")
    ap.add_argument("--sample", type=int, default=6, help="points for the SciPy ratio")
    ap.add_argument("--no-dask", action="store_true", help="skip the LocalCluster run")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--plot", default=None,
                    help="also draw the local diagram to this file (and save it beside, .nc)")
    args = ap.parse_args()
    require("zarr", *(() if args.no_dask else ("dask.distributed",)))

    gamma, b3 = np.linspace(*GAMMA, args.n), np.linspace(*B3, args.n)
    points = args.n * args.n
    rows: list[tuple[str, str]] = []
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory() as tmp:
        t, c = time.perf_counter(), _cpu_children() + _cpu_self()
        local = phase_diagram(gamma, b3, n_ics=args.ics, seed=args.seed, workers=args.workers,
                              store=Path(tmp) / "local.zarr", tile=args.tile, progress=None)
        t_local = time.perf_counter() - t
        c_local = _cpu_children() + _cpu_self() - c  # this process writes the tiles
        rows.append((f"{args.n}x{args.n} diagram, {args.ics} ICs, {args.workers} local "
                     "processes, tile store", f"{t_local:.1f} s ({1e3 * t_local / points:.0f} "
                     "ms/point)"))
        rows.append(("  CPU time (workers + this process); / workers = idle-machine wall",
                     f"{c_local:.1f} s; {c_local / args.workers:.1f} s"))
        if args.n != FULL:
            scale = FULL**2 / points
            rows.append((f"  extrapolated to {FULL}x{FULL} (x{scale:g} points): measured wall, "
                         "idle-machine wall", f"{t_local * scale:.0f} s, "
                         f"{c_local / args.workers * scale:.0f} s (target <= 300 s)"))
        if not args.no_dask:
            from dask.distributed import Client, LocalCluster

            t = time.perf_counter()
            cluster = LocalCluster(n_workers=args.workers, threads_per_worker=1,
                                   processes=True, host="127.0.0.1", dashboard_address=None,
                                   silence_logs=40)
            client = Client(cluster)
            t_start = time.perf_counter() - t
            try:
                c0 = sum(client.run(_cpu_self).values())
                t = time.perf_counter()
                dist = phase_diagram(gamma, b3, n_ics=args.ics, seed=args.seed, client=client,
                                     store=Path(tmp) / "dask.zarr", tile=args.tile,
                                     progress=None)
                t_dask = time.perf_counter() - t
                c_dask = sum(client.run(_cpu_self).values()) - c0
            finally:
                client.close()
                cluster.close()
            same = all(np.array_equal(local[v].values, dist[v].values, equal_nan=True)
                       if local[v].dtype.kind == "f" else
                       np.array_equal(local[v].values, dist[v].values)
                       for v in local.data_vars)
            rows.append((f"same on a {args.workers}-worker LocalCluster (start "
                         f"{t_start:.1f} s, not included)",
                         f"{t_dask:.1f} s = {t_dask / t_local:.2f}x local (target <= 1.3x)"))
            rows.append(("  CPU time of the dask workers; / workers", f"{c_dask:.1f} s; "
                         f"{c_dask / args.workers:.1f} s = {c_dask / c_local:.2f}x local"))
            rows.append(("  results identical to the local run", str(same)))
        if args.plot:
            import matplotlib

            matplotlib.use("Agg")
            from dynsys.studies.particle.diagram import plot_phase_diagram

            ax = plot_phase_diagram(local)
            ax.set_title(f"{args.n}x{args.n}, {args.ics} ICs per point", fontsize="small")
            ax.figure.savefig(args.plot, dpi=150)
            data = Path(args.plot).with_suffix(".nc")
            local.to_netcdf(data, engine="scipy")
            rows.append(("figure, data", f"{args.plot}, {data}"))
        states, counts = np.unique(local["state"].values, return_counts=True)
        rows.append(("states (points)", ", ".join(f"{s} {c}" for s, c in zip(states, counts))))

    rng = np.random.default_rng(args.seed)
    picks = rng.choice(points, size=min(args.sample, points), replace=False)
    classify_timed(1.0, 0.5, 1, 0, "numba")  # warm both backends (kernels, lambdify)
    classify_timed(1.0, 0.5, 1, 0, "scipy")
    t_nb = t_sp = 0.0
    for k in picks:
        g, b = gamma[k // args.n], b3[k % args.n]
        dn, sn = classify_timed(g, b, args.ics, args.seed, "numba")
        ds_, ss = classify_timed(g, b, args.ics, args.seed, "scipy")
        t_nb, t_sp = t_nb + dn, t_sp + ds_
        rows.append((f"  ({g:.3f}, {b:.3f}): {sn} / scipy {ss}",
                     f"{dn:.2f} s / {ds_:.2f} s"))
    rows.insert(len(rows) - len(picks), (f"SciPy backend on {len(picks)} sampled points "
                                         "(sum, this process, warm)",
                                         f"{t_sp:.1f} s vs {t_nb:.2f} s = {t_sp / t_nb:.0f}x"))
    load1 = os.getloadavg()
    rows.append(("load average before / after (2 cores)",
                 f"{load0[0]:.1f} / {load1[0]:.1f}"))
    width = max(len(r[0]) for r in rows)
    print(f"{'quantity':<{width}}  value")
    for name, value in rows:
        print(f"{name:<{width}}  {value}")


if __name__ == "__main__":
    main()
