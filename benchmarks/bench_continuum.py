"""Benchmark of one 2D Toner–Tu step (dynsys.continuum) against a plain NumPy FFT step.

Run as ``python benchmarks/bench_continuum.py``.  At 256² and 1024² it times one ETDRK4 step
of :class:`dynsys.continuum.SpectralSolver` (four evaluations of the nonlinear terms, each
with the spectral derivatives, products and the 2/3-rule truncation) and, in the same run,
a plain step written with ``numpy.fft`` only: the same right-hand side evaluated once with
an explicit Euler update and exact viscous decay (the least a pseudo-spectral step of these
equations costs).  Printed: seconds per step, and the ratio dynsys / plain per right-hand
side evaluation (ETDRK4 needs four): near 1 means the solver adds no overhead to the FFTs.
"""

from __future__ import annotations

import time

import numpy as np

from dynsys.continuum import (
    DispersionRelation,
    PeriodicBox,
    SpectralSolver,
    TonerTu,
    eigenmode_fields,
)

DT = 0.05


def plain_step(rho, vx, vy, kx, ky, k2, mask, model, dt):
    """One Euler step in Fourier space with exact viscous decay, numpy.fft only."""
    f, fi = np.fft.rfft2, np.fft.irfft2
    shape = rho.shape
    rh, xh, yh = f(rho), f(vx), f(vy)
    d = {n: fi(1j * k * h, shape) for n, (k, h) in
         {"xx": (kx, xh), "xy": (ky, xh), "yx": (kx, yh), "yy": (ky, yh)}.items()}
    v2 = vx**2 + vy**2
    coef = (rho - 1.0) - model.beta * v2
    nx = coef * vx - (vx * d["xx"] + vy * d["xy"])
    ny = coef * vy - (vx * d["yx"] + vy * d["yy"])
    p = f(rho)
    n_rho = -1j * (kx * f(rho * vx) + ky * f(rho * vy))
    n_x = f(nx) - 1j * kx * p
    n_y = f(ny) - 1j * ky * p
    decay = np.exp(-model.D_T * k2 * dt)
    return (fi((rh + dt * n_rho) * mask, shape), fi((xh + dt * n_x) * decay * mask, shape),
            fi((yh + dt * n_y) * decay * mask, shape))


def best(f, repeat, *args):
    """The shortest of ``repeat`` timings of ``f(*args)``."""
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f(*args)
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    model = TonerTu()
    print(f"2D Toner-Tu (defaults), rho0 = 1.1, dt = {DT}; seconds per step")
    header = f"{'grid':>6} {'dynsys':>10} {'plain':>10} {'ratio/rhs':>10}"
    print(header)
    print("-" * len(header))
    for n in (256, 1024):
        box = PeriodicBox((n, n), 40.0)
        rho, v, _ = eigenmode_fields(DispersionRelation(model, 1.1, 2), box, (1, 1), 0.01)
        solver = SpectralSolver(model, box, DT)
        u = solver.to_spectral(rho, v)
        solver.step(u)  # coefficients built
        repeat = 5 if n <= 256 else 2
        t_dyn = best(solver.step, repeat, u)
        kx, ky = box.wavenumbers
        k2 = kx**2 + ky**2
        mask = box.dealias_mask()
        t_plain = best(plain_step, repeat, rho, v[0], v[1], kx, ky, k2, mask, model, DT)
        print(f"{n:>5}² {t_dyn:>10.4f} {t_plain:>10.4f} {t_dyn / (4 * t_plain):>10.2f}")


if __name__ == "__main__":
    main()
