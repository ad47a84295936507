"""Benchmark: Lorenz Lyapunov spectrum, T = 1000 after a transient of 100.

Run ``python benchmarks/bench_lyapunov.py``; prints one table per machine state.
Implementations:

* ``dynsys rk4``      :func:`dynsys.analysis.lyapunov.spectrum.lyapunov_spectrum`, RK4, dt = 0.01,
QR every
  10 steps;
* ``dynsys rk4 generic`` the same through the generic compiled kernel (``_lyapunov_core``,
  the model's kernels called through function pointers), i.e. with the per-model loops of the
  generated modules (``dynsys.core.kernel_source._TEMPLATE``: each module's straight-line RK4 step,
  stages in registers, for the transient and the variational equations) switched off;
  bit-identical exponents;
* ``dynsys rk4 1thr`` the same in a process started with ``NUMBA_NUM_THREADS=1`` (tests whether
  numba's thread pool matters for a single trajectory);
* ``dynsys dopri5``   the same with DOPRI5, rtol = 1e-8, atol = 1e-10, QR every 0.1;
* ``tight numba``     the tightest hand-written kernel: state and the three tangent columns are 12
  scalars in registers, advanced by the same fused RK4 stages with the Lorenz Jacobian inlined,
  modified Gram–Schmidt every 10 steps, nothing allocated or stored to memory in the loop, the
  parameters passed as arguments, no ``fastmath`` (IEEE arithmetic and the stage formulas of
  ``dynsys rk4``: over T = 5 after a transient of 5 the two spectra agree to 3e-13);
* ``old numba``       the previous hand-written kernel of this benchmark (RK4 stages in small
  work arrays, a right-hand-side helper called per stage, tangent stages also computed during the
  transient, the parameters compiled in as constants);
* ``pynamicalsys``    ``ContinuousDynamicalSystem("lorenz system").lyapunov`` with its RK4,
  time step 0.01 (optional extra ``bench``: ``pip install pynamicalsys``);
* ``solve_ivp``       the same Benettin method in plain SciPy: the 12-dimensional
  (y, Q) system (NumPy right-hand side with ``J @ Q``) integrated by
  ``solve_ivp(method="RK45")`` between renormalisations every 0.5 time units
  (longer intervals than ours to cut SciPy's per-call overhead), at
  rtol/atol = 1e-6/1e-9 (about the accuracy of RK4 with dt = 0.01) and at
  1e-8/1e-10 (the tolerance of ``dynsys dopri5``: same method family, same
  tolerance, hence about the same steps).  Full T, not scaled.

Each implementation runs in a fresh process with an empty numba cache
(``NUMBA_CACHE_DIR`` / ``DYNSYS_CACHE_DIR`` pointing to a new directory):
"cold" is import + compilation + first call; "cached" is the same in a second
process that finds the disk cache; "warm" is the best (and the median) of 7 further calls
in the process (1 for solve_ivp); "cpu/wall" is the process CPU time of the best call over its
wall time: about 1 for these single-threaded calls, below 1 when the process had to share a
core with other work (jobs outside the benchmark, or the busy loop) — a row with cpu/wall
well below 1 measures the machine, not the implementation.

Machine states, all measured in the same run (``--states``, default ``idle,busy``):

* ``idle``    nothing started by the benchmark;
* ``busy``    a busy loop ``python -c "while True: pass"`` runs during the measurement, on any
  core (``--pin-busy CPU`` pins it to one core with ``sched_setaffinity``); it is started
  by the benchmark and killed by its pid afterwards.

"sum + 13.6667" is the sum of the exponents minus tr J = ``-(sigma + 1 + beta)`` (constant for
Lorenz; the Gram–Schmidt logs sum to ln|det| of the computed propagator).  For the RK4 rows it
is the RK4 truncation error of that determinant, the same in every RK4 implementation:
1.0e-4 at dt = 0.01 (6.2e-6 at 0.005, 3.8e-7 at 0.0025, i.e. proportional to dt**4); the
adaptive rows are limited by their tolerance.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np
from requirements import require

T, TRANSIENT, DT, RENORM_STEPS = 1000.0, 100.0, 0.01, 10
Y0 = [1.0, 1.0, 1.0]
SIGMA, RHO, BETA = 10.0, 28.0, 8.0 / 3.0
TRACE = -(SIGMA + 1.0 + BETA)


# ------------------------------------------------------------ implementations
def run_dynsys(method: str):
    from dynsys.analysis.lyapunov.spectrum import lyapunov_spectrum
    from dynsys.models.classic import lorenz

    model = lorenz()
    if method == "rk4 generic":
        from dynsys.analysis.lyapunov.spectrum import TangentSystem

        TangentSystem._fused = lambda self, *args: False
        method = "rk4"
    if method == "rk4":
        def call():
            return lyapunov_spectrum(model, Y0, T=T, transient=TRANSIENT, dt=DT).exponents[0]
    else:
        def call():
            return lyapunov_spectrum(model, Y0, T=T, transient=TRANSIENT, method="dopri5",
                                     rtol=1e-8, atol=1e-10, renorm=0.1).exponents[0]
    return call


def run_tight():
    """Fused RK4 of (y, Q) in 12 scalars; see the module docstring."""
    import numba

    inline = numba.njit(inline="always")

    @inline
    def lorenz(x, y, z, s, r, b):
        return s * (y - x), x * (r - z) - y, x * y - b * z

    @inline
    def slopes(S, s, r, b):
        """(f(y), J(y) q0, J(y) q1, J(y) q2) for S = (y, q0, q1, q2), q_j the columns of Q."""
        x, y, z = S[0], S[1], S[2]
        rz = r - z
        return (s * (y - x), x * rz - y, x * y - b * z,
                s * (S[4] - S[3]), rz * S[3] - S[4] - x * S[5], y * S[3] + x * S[4] - b * S[5],
                s * (S[7] - S[6]), rz * S[6] - S[7] - x * S[8], y * S[6] + x * S[7] - b * S[8],
                s * (S[10] - S[9]), rz * S[9] - S[10] - x * S[11],
                y * S[9] + x * S[10] - b * S[11])

    @inline
    def shift(S, h, K):
        """S + h K."""
        return (S[0] + h * K[0], S[1] + h * K[1], S[2] + h * K[2], S[3] + h * K[3],
                S[4] + h * K[4], S[5] + h * K[5], S[6] + h * K[6], S[7] + h * K[7],
                S[8] + h * K[8], S[9] + h * K[9], S[10] + h * K[10], S[11] + h * K[11])

    @inline
    def combine(S, h6, a, b, c, d):
        """S + h/6 (a + 2 (b + c) + d), the RK4 update written as in dynsys."""
        return (S[0] + h6 * (a[0] + 2.0 * (b[0] + c[0]) + d[0]),
                S[1] + h6 * (a[1] + 2.0 * (b[1] + c[1]) + d[1]),
                S[2] + h6 * (a[2] + 2.0 * (b[2] + c[2]) + d[2]),
                S[3] + h6 * (a[3] + 2.0 * (b[3] + c[3]) + d[3]),
                S[4] + h6 * (a[4] + 2.0 * (b[4] + c[4]) + d[4]),
                S[5] + h6 * (a[5] + 2.0 * (b[5] + c[5]) + d[5]),
                S[6] + h6 * (a[6] + 2.0 * (b[6] + c[6]) + d[6]),
                S[7] + h6 * (a[7] + 2.0 * (b[7] + c[7]) + d[7]),
                S[8] + h6 * (a[8] + 2.0 * (b[8] + c[8]) + d[8]),
                S[9] + h6 * (a[9] + 2.0 * (b[9] + c[9]) + d[9]),
                S[10] + h6 * (a[10] + 2.0 * (b[10] + c[10]) + d[10]),
                S[11] + h6 * (a[11] + 2.0 * (b[11] + c[11]) + d[11]))

    @numba.njit(cache=True, nogil=True, error_model="numpy")
    def spectrum(y0, s, r, b, dt, n_transient, n_int, renorm, out):
        h2, h6 = 0.5 * dt, dt / 6.0
        x, y, z = y0[0], y0[1], y0[2]
        for _ in range(n_transient):  # state only
            ax, ay, az = lorenz(x, y, z, s, r, b)
            bx, by, bz = lorenz(x + h2 * ax, y + h2 * ay, z + h2 * az, s, r, b)
            cx, cy, cz = lorenz(x + h2 * bx, y + h2 * by, z + h2 * bz, s, r, b)
            dx, dy, dz = lorenz(x + dt * cx, y + dt * cy, z + dt * cz, s, r, b)
            x = x + h6 * (ax + 2.0 * (bx + cx) + dx)
            y = y + h6 * (ay + 2.0 * (by + cy) + dy)
            z = z + h6 * (az + 2.0 * (bz + cz) + dz)
        S = (x, y, z, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
        l0 = l1 = l2 = 0.0
        for _ in range(n_int):
            for _ in range(renorm):
                k1 = slopes(S, s, r, b)
                k2 = slopes(shift(S, h2, k1), s, r, b)
                k3 = slopes(shift(S, h2, k2), s, r, b)
                k4 = slopes(shift(S, dt, k3), s, r, b)
                S = combine(S, h6, k1, k2, k3, k4)
            # modified Gram–Schmidt on the columns (u, v, w)
            u0, u1, u2 = S[3], S[4], S[5]
            n0 = np.sqrt(u0 * u0 + u1 * u1 + u2 * u2)
            u0, u1, u2 = u0 / n0, u1 / n0, u2 / n0
            v0, v1, v2 = S[6], S[7], S[8]
            p = u0 * v0 + u1 * v1 + u2 * v2
            v0, v1, v2 = v0 - p * u0, v1 - p * u1, v2 - p * u2
            n1 = np.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
            v0, v1, v2 = v0 / n1, v1 / n1, v2 / n1
            w0, w1, w2 = S[9], S[10], S[11]
            p = u0 * w0 + u1 * w1 + u2 * w2
            w0, w1, w2 = w0 - p * u0, w1 - p * u1, w2 - p * u2
            p = v0 * w0 + v1 * w1 + v2 * w2
            w0, w1, w2 = w0 - p * v0, w1 - p * v1, w2 - p * v2
            n2 = np.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
            w0, w1, w2 = w0 / n2, w1 / n2, w2 / n2
            l0 += np.log(n0)
            l1 += np.log(n1)
            l2 += np.log(n2)
            S = (S[0], S[1], S[2], u0, u1, u2, v0, v1, v2, w0, w1, w2)
        tm = n_int * renorm * dt
        out[0], out[1], out[2] = l0 / tm, l1 / tm, l2 / tm

    y0 = np.array(Y0)
    out = np.empty(3)
    n_int = round(T / DT) // RENORM_STEPS

    def call():
        spectrum(y0, SIGMA, RHO, BETA, DT, round(TRANSIENT / DT), n_int, RENORM_STEPS, out)
        return out.copy()

    return call


def run_old():
    """The previous hand-written kernel of this benchmark, unchanged."""
    import numba

    @numba.njit(cache=True)
    def rhs(y, q, dy, dq):
        x, yy, z = y[0], y[1], y[2]
        dy[0] = SIGMA * (yy - x)
        dy[1] = x * (RHO - z) - yy
        dy[2] = x * yy - BETA * z
        for j in range(3):
            dq[0, j] = SIGMA * (q[1, j] - q[0, j])
            dq[1, j] = (RHO - z) * q[0, j] - q[1, j] - x * q[2, j]
            dq[2, j] = yy * q[0, j] + x * q[1, j] - BETA * q[2, j]

    @numba.njit(cache=True)
    def spectrum(y0, dt, n_transient, n_steps, renorm):
        y = y0.copy()
        q = np.eye(3)
        ks = np.empty((4, 3))
        kq = np.empty((4, 3, 3))
        yt = np.empty(3)
        qt = np.empty((3, 3))
        acc = np.zeros(3)
        cs = (0.0, 0.5, 0.5, 1.0)
        for step in range(n_transient + n_steps):
            for s in range(4):
                c = cs[s] * dt
                for i in range(3):
                    yt[i] = y[i] + c * ks[s - 1, i] if s > 0 else y[i]
                    for j in range(3):
                        qt[i, j] = q[i, j] + c * kq[s - 1, i, j] if s > 0 else q[i, j]
                rhs(yt, qt, ks[s], kq[s])
            for i in range(3):
                y[i] += dt / 6 * (ks[0, i] + 2 * ks[1, i] + 2 * ks[2, i] + ks[3, i])
            if step < n_transient:
                continue
            for i in range(3):
                for j in range(3):
                    q[i, j] += dt / 6 * (kq[0, i, j] + 2 * kq[1, i, j] + 2 * kq[2, i, j]
                                         + kq[3, i, j])
            if (step - n_transient + 1) % renorm == 0:
                for c in range(3):
                    for p in range(c):
                        r = q[0, p] * q[0, c] + q[1, p] * q[1, c] + q[2, p] * q[2, c]
                        for i in range(3):
                            q[i, c] -= r * q[i, p]
                    nrm = np.sqrt(q[0, c] ** 2 + q[1, c] ** 2 + q[2, c] ** 2)
                    acc[c] += np.log(nrm)
                    for i in range(3):
                        q[i, c] /= nrm
        return acc / (n_steps * dt)

    y0 = np.array(Y0)

    def call():
        return spectrum(y0, DT, round(TRANSIENT / DT), round(T / DT), RENORM_STEPS)

    return call


def run_pynamicalsys():
    from pynamicalsys import ContinuousDynamicalSystem

    ds = ContinuousDynamicalSystem(model="lorenz system")
    ds.integrator("rk4", time_step=DT)

    def call():
        return np.asarray(ds.lyapunov(Y0, total_time=T + TRANSIENT, parameters=[SIGMA, RHO, BETA],
                                      transient_time=TRANSIENT))

    return call


def run_solve_ivp(rtol: float, atol: float):
    from scipy.integrate import solve_ivp

    def f(t, u):
        x, y, z = u[0], u[1], u[2]
        q = u[3:].reshape(3, 3)
        jac = np.array([[-SIGMA, SIGMA, 0.0], [RHO - z, -1.0, -x], [y, x, -BETA]])
        return np.concatenate(([SIGMA * (y - x), x * (RHO - z) - y, x * y - BETA * z],
                               (jac @ q).ravel()))

    def f_state(t, u):
        x, y, z = u
        return [SIGMA * (y - x), x * (RHO - z) - y, x * y - BETA * z]

    def call():
        tol = {"method": "RK45", "rtol": rtol, "atol": atol}
        y = solve_ivp(f_state, (0, TRANSIENT), Y0, **tol).y[:, -1]
        u = np.r_[y, np.eye(3).ravel()]
        acc = np.zeros(3)
        tau = 0.5
        for k in range(round(T / tau)):
            u = solve_ivp(f, (k * tau, (k + 1) * tau), u, **tol).y[:, -1]
            q, r = np.linalg.qr(u[3:].reshape(3, 3))
            sign = np.sign(np.diag(r))
            acc += np.log(np.abs(np.diag(r)))
            u[3:] = (q * sign).ravel()
        return acc / T

    return call


#: name -> (factory, extra environment of the worker process)
IMPLEMENTATIONS = {
    "dynsys rk4": (lambda: run_dynsys("rk4"), {}),
    "dynsys rk4 generic": (lambda: run_dynsys("rk4 generic"), {}),
    "dynsys rk4 1thr": (lambda: run_dynsys("rk4"), {"NUMBA_NUM_THREADS": "1"}),
    "dynsys dopri5": (lambda: run_dynsys("dopri5"), {}),
    "tight numba": (run_tight, {}),
    "old numba": (run_old, {}),
    "pynamicalsys": (run_pynamicalsys, {}),
    "solve_ivp 1e-6": (lambda: run_solve_ivp(1e-6, 1e-9), {}),
    "solve_ivp 1e-8": (lambda: run_solve_ivp(1e-8, 1e-10), {}),
}


def worker(name: str) -> None:
    t = time.perf_counter()
    call = IMPLEMENTATIONS[name][0]()
    lam = call()
    first = time.perf_counter() - t
    repeats = 1 if name.startswith("solve_ivp") else 7
    timed = [_timed(call) for _ in range(repeats)]
    times = [wall for wall, _ in timed]
    wall, cpu = min(timed)
    print(json.dumps({"first": first, "best": wall, "median": statistics.median(times),
                      "cpu": cpu / wall, "lam": [float(v) for v in lam]}))


def _timed(call) -> tuple[float, float]:
    """Wall and process CPU time of one call."""
    t, c = time.perf_counter(), time.process_time()
    call()
    return time.perf_counter() - t, time.process_time() - c


def _spawn(name: str, cache: str) -> dict | None:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache, "DYNSYS_CACHE_DIR": cache,
           **IMPLEMENTATIONS[name][1]}
    proc = subprocess.run([sys.executable, __file__, "--worker", name], env=env,
                          capture_output=True, text=True)
    if proc.returncode != 0:
        print(f"{name}: failed\n{proc.stderr.strip().splitlines()[-1]}", file=sys.stderr)
        return None
    return json.loads(proc.stdout.strip().splitlines()[-1])


def _measure(names: list[str]) -> dict[str, dict]:
    rows = {}
    for name in names:
        with tempfile.TemporaryDirectory() as cache:
            cold = _spawn(name, cache)
            cached = _spawn(name, cache) if cold and not name.startswith("solve_ivp") else None
        if cold:
            rows[name] = {**cold, "cached": cached["first"] if cached else float("nan")}
    return rows


def _start_busy(pin: int | None) -> subprocess.Popen:
    def affinity() -> None:
        if pin is not None:
            os.sched_setaffinity(0, {pin})

    return subprocess.Popen([sys.executable, "-c", "while True: pass"], preexec_fn=affinity)


def _load() -> str:
    return "load average " + ", ".join(f"{v:.2f}" for v in os.getloadavg())


def _table(state: str, rows: dict[str, dict]) -> None:
    ref = rows["dynsys rk4"]["best"]
    tight = rows.get("tight numba", {}).get("best", float("nan"))
    print(f"\n{state}")
    print(f"| {'implementation':<18} | cold [s] | cached [s] | warm best [s] | warm median [s] "
          f"| / dynsys rk4 | / tight | cpu/wall | exponents | sum + 13.6667 |")
    print(f"|{'-' * 20}|---------:|-----------:|--------------:|----------------:"
          f"|-------------:|--------:|---------:|-----------|--------------:|")
    for name, r in rows.items():
        lam = r["lam"]
        print(f"| {name:<18} | {r['first']:8.3f} | {r['cached']:10.3f} | {r['best']:13.4f} "
              f"| {r['median']:15.4f} | {r['best'] / ref:12.2f} | {r['best'] / tight:7.2f} "
              f"| {r['cpu']:8.2f} | {', '.join(f'{v:.4f}' for v in lam)} "
              f"| {sum(lam) - TRACE:13.1e} |")

    def ratio(a: str, b: str) -> str:
        return f"{rows[a]['best'] / rows[b]['best']:.2f}" if a in rows and b in rows else "n/a"

    print(f"dynsys rk4 / tight numba: {ratio('dynsys rk4', 'tight numba')} (target <= 2); "
          f"dynsys rk4 generic / tight numba: {ratio('dynsys rk4 generic', 'tight numba')}; "
          f"dynsys rk4 1thr / tight numba: {ratio('dynsys rk4 1thr', 'tight numba')}; "
          f"old numba / tight numba: {ratio('old numba', 'tight numba')}; "
          f"pynamicalsys / dynsys rk4: {ratio('pynamicalsys', 'dynsys rk4')} (target >= 50); "
          f"pynamicalsys / dynsys rk4 generic: {ratio('pynamicalsys', 'dynsys rk4 generic')}; "
          f"solve_ivp 1e-6 / dynsys rk4: {ratio('solve_ivp 1e-6', 'dynsys rk4')}; "
          f"solve_ivp 1e-8 / dynsys dopri5: {ratio('solve_ivp 1e-8', 'dynsys dopri5')}")


def main() -> None:
    import numba
    import scipy

    import dynsys

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--states", default="idle,busy",
                        help="comma-separated machine states to measure: idle, busy")
    parser.add_argument("--pin-busy", type=int, default=None, metavar="CPU",
                        help="pin the busy loop to this CPU (default: not pinned)")
    parser.add_argument("--only", default=None,
                        help="comma-separated implementations (default: all)")
    args = parser.parse_args()
    names = args.only.split(",") if args.only else list(IMPLEMENTATIONS)
    if "dynsys rk4" not in names:
        names.insert(0, "dynsys rk4")
    if "pynamicalsys" in names:
        require("pynamicalsys")
    print(f"Lorenz spectrum, T = {T:g} after transient {TRANSIENT:g}, y0 = {Y0}, RK4 dt = {DT:g},"
          f" QR every {RENORM_STEPS} steps; {os.cpu_count()} cores; numpy {np.__version__}, "
          f"scipy {scipy.__version__}, numba {numba.__version__} "
          f"(threading layer default, NUMBA_NUM_THREADS={numba.config.NUMBA_NUM_THREADS}); "
          f"dynsys from {os.path.dirname(dynsys.__file__)}")
    for state in args.states.split(","):
        busy = None
        if state == "busy":
            busy = _start_busy(args.pin_busy)
            time.sleep(1.0)
        elif state != "idle":
            raise SystemExit(f"unknown state {state!r}")
        try:
            before = _load()
            rows = _measure(names)
            after = _load()
        finally:
            if busy is not None:
                busy.kill()
                busy.wait()
        pin = "" if state == "idle" else (
            f", busy loop pinned to CPU {args.pin_busy}" if args.pin_busy is not None
            else ", busy loop not pinned")
        _table(f"{state}{pin} ({before} before, {after} after)", rows)


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--worker":
        worker(sys.argv[2])
    else:
        main()
