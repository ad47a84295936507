"""Benchmark: Lorenz Lyapunov spectrum, T = 1000 after a transient of 100.

Run ``python benchmarks/bench_lyapunov.py``; prints a table.  Implementations:

* ``dynsys rk4``      :func:`dynsys.analysis.lyapunov.lyapunov_spectrum`, RK4, dt = 0.01, QR every
10 steps;
* ``dynsys dopri5``   the same with DOPRI5, rtol = 1e-8, atol = 1e-10, QR every 0.1;
* ``hand numba``      a minimal hand-written numba RK4 + modified Gram–Schmidt kernel for
  Lorenz with the Jacobian inlined (same dt and renormalisation as ``dynsys rk4``);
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
process that finds the disk cache; "warm" is the best of 3 further calls in the
process.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

T, TRANSIENT, DT = 1000.0, 100.0, 0.01
Y0 = [1.0, 1.0, 1.0]
SIGMA, RHO, BETA = 10.0, 28.0, 8.0 / 3.0


# ------------------------------------------------------------ implementations
def run_dynsys(method: str):
    from dynsys.analysis.lyapunov import lyapunov_spectrum
    from dynsys.models.classic import lorenz

    model = lorenz()
    if method == "rk4":
        def call():
            return lyapunov_spectrum(model, Y0, T=T, transient=TRANSIENT, dt=DT).exponents[0]
    else:
        def call():
            return lyapunov_spectrum(model, Y0, T=T, transient=TRANSIENT, method="dopri5",
                                     rtol=1e-8, atol=1e-10, renorm=0.1).exponents[0]
    return call


def run_hand():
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
        return spectrum(y0, DT, round(TRANSIENT / DT), round(T / DT), 10)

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


IMPLEMENTATIONS = {
    "dynsys rk4": lambda: run_dynsys("rk4"),
    "dynsys dopri5": lambda: run_dynsys("dopri5"),
    "hand numba": run_hand,
    "pynamicalsys": run_pynamicalsys,
    "solve_ivp 1e-6": lambda: run_solve_ivp(1e-6, 1e-9),
    "solve_ivp 1e-8": lambda: run_solve_ivp(1e-8, 1e-10),
}


def worker(name: str) -> None:
    t = time.perf_counter()
    call = IMPLEMENTATIONS[name]()
    lam = call()
    first = time.perf_counter() - t
    repeats = 1 if name.startswith("solve_ivp") else 3
    warm = min(_timed(call) for _ in range(repeats))
    print(json.dumps({"first": first, "warm": warm, "lam": [float(v) for v in lam]}))


def _timed(call) -> float:
    t = time.perf_counter()
    call()
    return time.perf_counter() - t


def _spawn(name: str, cache: str) -> dict | None:
    env = {**os.environ, "NUMBA_CACHE_DIR": cache, "DYNSYS_CACHE_DIR": cache}
    proc = subprocess.run([sys.executable, __file__, "--worker", name], env=env,
                          capture_output=True, text=True)
    if proc.returncode != 0:
        print(f"{name}: failed\n{proc.stderr.strip().splitlines()[-1]}", file=sys.stderr)
        return None
    return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    import numba
    import scipy

    rows = {}
    for name in IMPLEMENTATIONS:
        with tempfile.TemporaryDirectory() as cache:
            cold = _spawn(name, cache)
            cached = _spawn(name, cache) if cold and not name.startswith("solve_ivp") else None
        if cold:
            rows[name] = (cold["first"], cached["first"] if cached else float("nan"),
                          cold["warm"], cold["lam"])
    ref = rows["dynsys rk4"][2]
    print(f"Lorenz spectrum, T = {T:g} after transient {TRANSIENT:g}, y0 = {Y0}; "
          f"{os.cpu_count()} cores; numpy {np.__version__}, scipy {scipy.__version__}, "
          f"numba {numba.__version__}")
    print(f"| {'implementation':<14} | cold [s] | cached [s] | warm [s] | warm / dynsys rk4 "
          f"| exponents |")
    print(f"|{'-' * 16}|---------:|-----------:|---------:|------------------:|-----------|")
    for name, (cold, cached, warm, lam) in rows.items():
        print(f"| {name:<14} | {cold:8.3f} | {cached:10.3f} | {warm:8.4f} | {warm / ref:17.2f} "
              f"| {', '.join(f'{v:.4f}' for v in lam)} |")
    for ivp, ours in (("solve_ivp 1e-6", "dynsys rk4"), ("solve_ivp 1e-8", "dynsys dopri5")):
        if ivp in rows and ours in rows:
            print(f"{ivp} / {ours} (warm): {rows[ivp][2] / rows[ours][2]:.0f}x")
    if "hand numba" in rows:
        print(f"dynsys rk4 / hand-written numba (warm): {ref / rows['hand numba'][2]:.2f}")


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--worker":
        worker(sys.argv[2])
    else:
        main()
