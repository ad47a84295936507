"""Wall time of the particle's ``classify`` on the compiled and the SciPy backend, and the ratio.

The same call as ``dynsys classify --gamma G --b3 B`` (the regular-chart reduced particle,
``IC_BOX``, the paper's names, transient 1000, seeded ICs), once with ``backend="numba"``
and once with ``backend="scipy"`` (:mod:`dynsys.integration.scipy_drivers`), in one warm
process: both backends first classify one IC over a short transient, so kernel loading,
numba dispatch and SymPy lambdification are not timed.  The default point (1, 0.8),
quasi-periodic I, is cheap on SciPy; at the chaotic point (1, 0.844) every IC needs a
Lyapunov spectrum over 2000 time units, minutes on SciPy, so use few ICs there.

    python benchmarks/bench_backends.py [--gamma 1 --b3 0.8] [--n-ics 8] [--repeat 1]
"""

from __future__ import annotations

import argparse
import os
import time

from dynsys.analysis.attractors.classification import Classification, classify
from dynsys.models.particle.reduced import reduced_particle
from dynsys.studies.particle.naming import IC_BOX, particle_state


def run(gamma: float, b3: float, n_ics: int, backend: str,
        transient: float = 1000.0) -> Classification:
    return classify(reduced_particle(), {"gamma": gamma, "b3": b3}, n_ics=n_ics, seed=0,
                    ic_box=IC_BOX, transient=transient, namer=particle_state, backend=backend)


def timed(gamma: float, b3: float, n_ics: int, backend: str,
          repeat: int) -> tuple[float, Classification]:
    best, result = float("inf"), None
    for _ in range(repeat):
        t = time.perf_counter()
        result = run(gamma, b3, n_ics, backend)
        best = min(best, time.perf_counter() - t)
    assert result is not None
    return best, result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--gamma", type=float, default=1.0)
    ap.add_argument("--b3", type=float, default=0.8)
    ap.add_argument("--n-ics", type=int, default=8)
    ap.add_argument("--repeat", type=int, default=1, help="best of this many runs")
    args = ap.parse_args()
    for backend in ("numba", "scipy"):
        run(args.gamma, args.b3, 1, backend, transient=10.0)
    rows = {b: timed(args.gamma, args.b3, args.n_ics, b, args.repeat) for b in ("numba", "scipy")}
    print(f"classify (gamma, b3) = ({args.gamma:g}, {args.b3:g}), {args.n_ics} ICs, transient "
          f"1000, best of {args.repeat}, on {os.cpu_count()} cores")
    print("| backend | wall [s] | state | attractors |")
    print("|---------|---------:|-------|------------|")
    for backend, (wall, c) in rows.items():
        print(f"| {backend:<7} | {wall:8.2f} | {c.state} | {', '.join(c.states)} |")
    (tn, cn), (ts, cs) = rows["numba"], rows["scipy"]
    print(f"scipy / numba: {ts / tn:.1f}x; same names: {cn.states == cs.states}")


if __name__ == "__main__":
    main()
