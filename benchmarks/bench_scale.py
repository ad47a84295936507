"""Benchmark: cost against model size — Lorenz-96 with N = 10 … 1000 states.

Run ``python benchmarks/bench_scale.py`` (``--sizes 10,20,40,100,200,1000``, ``--skip-jitcode``);
prints two tables.

1. **Building a model** (a fresh process and an empty kernel cache for each N, the package's
   own compiled drivers already cached): ``model s``, building the SymPy model from its
   stencil; ``kernels s``, the sparse Jacobian, common subexpressions, code or tape, writing
   and verifying the module and compiling its kernels; the layout chosen (``straight`` code
   or ``tape``), expression nodes E of the equations and Jacobian non-zeros.
   The same N in a second process that finds the cache is the ``cached`` column.
2. **First exponents** (``k = 5``; N = 1000: ``k = 10``), RK4, dt = 0.01, T = 100 after a
   transient of 10, from ``8 + 0.01 i/N``:

   * ``dynsys first``  the first call in a new process with an empty kernel cache (model,
     compilation, run);
   * ``dynsys warm``   the best of 3 further calls in that process;
   * ``hand kernel``   a hand-written numba kernel of the same computation (state and ``k``
     tangent vectors, the Lorenz-96 Jacobian applied in closed form, the same RK4 stages,
     modified Gram–Schmidt every 10 steps): what compiled code for this one model costs;
   * ``jitcode``       ``jitcode_lyap`` (the ``bench`` extra; ``--skip-jitcode`` without it;
     it needs a C compiler) with the same ``k``, its default integrator (``dopri5``),
     sampled every 0.1; first call includes generating and compiling its C code.  Only up
     to ``--jitcode-max`` states (default 200): at N = 1000 jitcode was still generating its
     code symbolically after 5 minutes.

Ratios are ``dynsys warm / hand kernel`` and ``dynsys warm / jitcode warm``.  The machine and
its load (``os.getloadavg``) are printed beside the tables.

3. **Periodic orbits** (``--cycles 4,6,8,20,40,100``, ``--symbolic-max`` 40): Lorenz-96 at
   F = 1.5, where it settles on a stable travelling wave, in a fresh process with an empty
   kernel cache per N and tangent path (``runtime``: the run-time tangent and sensitivity
   kernels; ``symbolic``: the generated ``n + n²`` and ``n + n² + n`` systems; the thresholds
   :data:`dynsys.core.compile.RUNTIME_TANGENT_MIN_DIM` and
   :data:`dynsys.analysis.orbits.shooting.SENSITIVITY_RUNTIME_MIN_DIM` are overridden for the
   measurement).  ``orbit 1st``: the first :func:`~dynsys.find_periodic_orbit` call after the
   model's own kernels exist and the trajectory has settled (T = 1500), i.e. what the
   tangent path costs to build and run; ``orbit warm``: the best of 3 further calls;
   ``cycle 1st`` / ``cycle warm``: a 50-point :func:`~dynsys.continue_cycle` in F from the
   orbit (first, then once more).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np
from requirements import require

_CHILD = r'''
import json, sys, time
t0 = time.perf_counter()
import numpy as np
import dynsys
from dynsys.models.lattice import lorenz96
t_import = time.perf_counter()
n, k, T = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
m = lorenz96(n)
nodes = sum(sum(1 for _ in __import__("sympy").preorder_traversal(e)) for e in m.equations)
t_model = time.perf_counter()
nnz = len(m.jacobian_entries)
c = m.compiled
t_compiled = time.perf_counter()
y0 = 8.0 + 0.01 * np.arange(n) / n
opts = dict(T=T, transient=10.0, dt=0.01, k=k)
r = dynsys.lyapunov_spectrum(m, y0, **opts)
t_first = time.perf_counter()
warm = []
for _ in range(3):
    s = time.perf_counter()
    dynsys.lyapunov_spectrum(m, y0, **opts)
    warm.append(time.perf_counter() - s)
print(json.dumps({"import": t_import - t0, "model": t_model - t_import,
                  "compile": t_compiled - t_model, "first": t_first - t_import,
                  "warm": min(warm), "nodes": nodes, "nnz": nnz,
                  "tape": hasattr(c._module, "_TAPES"), "lambda1": float(r.exponents[0, 0])}))
'''

_CYCLE_CHILD = r'''
import json, sys, time
import numpy as np
import dynsys
import dynsys.analysis.orbits.periodic as periodic
import dynsys.analysis.orbits.shooting as shooting
from dynsys.analysis.continuation.curve import ArclengthOptions
from dynsys.models.lattice import lorenz96
n, path = int(sys.argv[1]), sys.argv[2]
threshold = 1 if path == "runtime" else 10**9
periodic.RUNTIME_TANGENT_MIN_DIM = shooting.SENSITIVITY_RUNTIME_MIN_DIM = threshold
m = lorenz96(n, F=1.5)
x0 = 1.5 + 0.01 * np.sin(6 * np.pi * np.arange(n) / n) + 1e-3 * np.arange(n) / n
y = dynsys.integrate(m, x0, (0.0, 1500.0), t_eval=[1500.0]).y[0, -1]
s = time.perf_counter()
orbit = dynsys.find_periodic_orbit(m, y)
first = time.perf_counter() - s
warm = []
for _ in range(3):
    s = time.perf_counter()
    dynsys.find_periodic_orbit(m, y)
    warm.append(time.perf_counter() - s)
opts = ArclengthOptions(max_points=50, ds=0.01, ds_max=0.01)
s = time.perf_counter()
br = dynsys.continue_cycle(m, orbit, "F", 3.0, options=opts)
c_first = time.perf_counter() - s
s = time.perf_counter()
dynsys.continue_cycle(m, orbit, "F", 3.0, options=opts)
c_warm = time.perf_counter() - s
print(json.dumps({"first": first, "warm": min(warm), "period": orbit.period,
                  "status": int(orbit.status), "c_first": c_first, "c_warm": c_warm,
                  "points": int(br.param_values.size), "F_end": float(br.param_values[-1])}))
'''

_JITCODE = r'''
import json, sys, time
import numpy as np
t0 = time.perf_counter()
from jitcode import jitcode_lyap, y
n, k, T = int(sys.argv[1]), int(sys.argv[2]), float(sys.argv[3])
f = [(y((i + 1) % n) - y((i - 2) % n)) * y((i - 1) % n) - y(i) + 8.0 for i in range(n)]
ode = jitcode_lyap(f, n_lyap=k, verbose=False)
ode.set_integrator("dopri5")
def run():
    ode.set_initial_value(8.0 + 0.01 * np.arange(n) / n, 0.0)
    for t in np.arange(0.1, 10.0 + 1e-9, 0.1):
        ode.integrate(t)
    lyaps = []
    for t in np.arange(10.1, 10.0 + T + 1e-9, 0.1):
        lyaps.append(ode.integrate(t)[1])
    return np.mean(lyaps, axis=0)
lam = run()
t_first = time.perf_counter() - t0
warm = []
for _ in range(2):
    s = time.perf_counter(); run(); warm.append(time.perf_counter() - s)
print(json.dumps({"first": t_first, "warm": min(warm), "lambda1": float(lam[0])}))
'''


def _hand_kernel(n: int, k: int, T: float) -> tuple[float, float]:
    """(best of 3 seconds, λ₁) of the hand-written Lorenz-96 tangent kernel."""
    import numba

    @numba.njit(cache=False, error_model="numpy")
    def rhs(x, q, dx, dq, n, k):
        for i in range(n):
            ip, im, imm = (i + 1) % n, (i - 1) % n, (i - 2) % n
            dx[i] = (x[ip] - x[imm]) * x[im] - x[i] + 8.0
            for j in range(k):
                dq[i, j] = ((q[ip, j] - q[imm, j]) * x[im]
                            + (x[ip] - x[imm]) * q[im, j] - q[i, j])

    @numba.njit(cache=False, error_model="numpy")
    def run(x0, n, k, T, transient, dt):
        x = x0.copy()
        q = np.zeros((n, k))
        for j in range(k):
            q[j, j] = 1.0
        kx = np.empty((4, n))
        kq = np.empty((4, n, k))
        xs = np.empty(n)
        qs = np.empty((n, k))
        total = np.zeros(k)
        steps_tr = int(round(transient / dt))
        steps = int(round(T / dt))
        for s in range(steps_tr + steps):
            rhs(x, q, kx[0], kq[0], n, k)
            xs[:] = x + 0.5 * dt * kx[0]
            qs[:] = q + 0.5 * dt * kq[0]
            rhs(xs, qs, kx[1], kq[1], n, k)
            xs[:] = x + 0.5 * dt * kx[1]
            qs[:] = q + 0.5 * dt * kq[1]
            rhs(xs, qs, kx[2], kq[2], n, k)
            xs[:] = x + dt * kx[2]
            qs[:] = q + dt * kq[2]
            rhs(xs, qs, kx[3], kq[3], n, k)
            x += dt / 6.0 * (kx[0] + 2.0 * (kx[1] + kx[2]) + kx[3])
            if s < steps_tr:
                q[:, :] = 0.0
                for j in range(k):
                    q[j, j] = 1.0
                continue
            q += dt / 6.0 * (kq[0] + 2.0 * (kq[1] + kq[2]) + kq[3])
            if (s - steps_tr + 1) % 10 == 0:
                for c in range(k):
                    for p in range(c):
                        r = 0.0
                        for i in range(n):
                            r += q[i, p] * q[i, c]
                        for i in range(n):
                            q[i, c] -= r * q[i, p]
                    nrm = np.sqrt(np.sum(q[:, c] ** 2))
                    total[c] += np.log(nrm)
                    q[:, c] /= nrm
        return total / T

    x0 = 8.0 + 0.01 * np.arange(n) / n
    lam = run(x0, n, k, T, 10.0, 0.01)
    best = np.inf
    for _ in range(3):
        s = time.perf_counter()
        run(x0, n, k, T, 10.0, 0.01)
        best = min(best, time.perf_counter() - s)
    return best, float(lam[0])


def _child(code: str, args: list[str], cache: str, timeout: float = 3600) -> dict | None:
    env = {**os.environ, "DYNSYS_CACHE_DIR": cache}
    try:
        out = subprocess.run([sys.executable, "-c", code, *args], capture_output=True,
                             text=True, env=env, timeout=timeout)
    except subprocess.TimeoutExpired:
        print(f"  ({' '.join(args)}: not done after {timeout:g} s)")
        return None
    if out.returncode != 0:
        print(f"  (failed: {out.stderr.strip().splitlines()[-1] if out.stderr else '?'})")
        return None
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="10,20,40,100,200,1000")
    ap.add_argument("--skip-jitcode", action="store_true")
    ap.add_argument("--jitcode-max", type=int, default=200)
    ap.add_argument("--cycles", default="", help="sizes of table 3 (e.g. 4,6,8,20,40,100)")
    ap.add_argument("--symbolic-max", type=int, default=40)
    ap.add_argument("--timeout", type=float, default=600.0, help="seconds per child of table 3")
    args = ap.parse_args()
    if args.cycles:
        _cycles([int(s) for s in args.cycles.split(",")], args.symbolic_max, args.timeout)
        return
    sizes = [int(s) for s in args.sizes.split(",")]
    have_jitcode = not args.skip_jitcode
    if have_jitcode:
        require("jitcode")
    print(f"machine: {os.cpu_count()} cores, load average before {os.getloadavg()}")
    rows = []
    for n in sizes:
        k, T = (10, 100.0) if n >= 1000 else (min(5, n), 100.0)
        with tempfile.TemporaryDirectory() as cache:
            first = _child(_CHILD, [str(n), str(k), str(T)], cache)
            cached = _child(_CHILD, [str(n), str(k), str(T)], cache)
        hand = _hand_kernel(n, k, T)
        jit = None
        if have_jitcode and n <= args.jitcode_max:
            with tempfile.TemporaryDirectory() as d:
                jit = _child(_JITCODE, [str(n), str(k), str(T)], d)
        rows.append((n, k, first, cached, hand, jit))
        print(f"  N = {n} done (load {os.getloadavg()[0]:.2f})", flush=True)

    print("\n1. Building a model: Lorenz-96, a new model (empty kernel cache)")
    print(f"{'N':>6} {'layout':>8} {'nodes E':>8} {'nnz':>6} {'model s':>8} {'kernels s':>9}"
          f" {'cached s':>9}")
    for n, _, first, cached, _, _ in rows:
        if first is None:
            continue
        cm = cached["model"] + cached["compile"] if cached else float("nan")
        print(f"{n:>6} {'tape' if first['tape'] else 'straight':>8} {first['nodes']:>8}"
              f" {first['nnz']:>6} {first['model']:>8.2f} {first['compile']:>9.2f} {cm:>9.2f}")
    print("\n2. First k exponents, RK4 dt = 0.01, T = 100 + 10 (seconds)")
    print(f"{'N':>6} {'k':>3} {'first':>7} {'warm':>7} {'hand':>7} {'ratio':>6}"
          f" {'jitcode 1st':>11} {'jitcode':>8} {'ratio':>6} {'lambda1':>8}")
    for n, k, first, _, hand, jit in rows:
        if first is None:
            continue
        jf, jw = (jit["first"], jit["warm"]) if jit else (float("nan"), float("nan"))
        print(f"{n:>6} {k:>3} {first['first']:>7.2f} {first['warm']:>7.3f} {hand[0]:>7.3f}"
              f" {first['warm'] / hand[0]:>6.2f} {jf:>11.2f} {jw:>8.3f}"
              f" {first['warm'] / jw:>6.2f} {first['lambda1']:>8.3f}")
    print(f"\nload average after {os.getloadavg()}")


def _cycles(sizes: list[int], symbolic_max: int, timeout: float) -> None:
    """Table 3: periodic orbits and cycle continuation, both tangent paths."""
    print(f"machine: {os.cpu_count()} cores, load average before {os.getloadavg()}")
    print("\n3. Lorenz-96 at F = 1.5: find_periodic_orbit and a 50-point continue_cycle in F "
          "(seconds)")
    print(f"{'N':>6} {'path':>9} {'orbit 1st':>9} {'orbit warm':>10} {'cycle 1st':>9}"
          f" {'cycle warm':>10} {'period':>9} {'load':>5}")
    for n in sizes:
        for path in ("symbolic", "runtime"):
            if path == "symbolic" and n > symbolic_max:
                continue
            with tempfile.TemporaryDirectory() as cache:
                r = _child(_CYCLE_CHILD, [str(n), path], cache, timeout=timeout)
            if r is None:
                continue
            print(f"{n:>6} {path:>9} {r['first']:>9.2f} {r['warm']:>10.3f} {r['c_first']:>9.2f}"
                  f" {r['c_warm']:>10.2f} {r['period']:>9.5f} {os.getloadavg()[0]:>5.2f}",
                  flush=True)


if __name__ == "__main__":
    main()
