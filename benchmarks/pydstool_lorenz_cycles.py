r"""The Lorenz cycle branch by PyDSTool's PyCont LC-C (AUTO collocation), for bench_cycles.py.

Run by ``bench_cycles.py --pydstool PYTHON`` with the interpreter of an environment that has
PyDSTool (PyDSTool 0.91 imports the ``parser`` module, removed in Python 3.10, and
``numpy.int``, removed in NumPy 1.24: it runs on Python 3.9 with NumPy 1.23 and needs SWIG and
a C compiler to build its AUTO module; it compiles in a temporary directory).  Prints one
JSON object, the last line of its output:

* ``cold_s``: the generator (C code of the vector field, compiled), the equilibrium branch
  EP-C to the Hopf point and a first LC-C run of ``--probe-points`` points, which builds
  AUTO's module;
* ``points``: the number of LC-C points from the Hopf point up to the first cycle with
  :math:`\rho \le` ``--stop`` (the end of dynsys's branch with ``stop``), found by the first
  run (the branch goes on towards the homoclinic orbit at :math:`\rho \approx 13.92656`,
  its period growing without bound);
* ``warm_s``: best of ``--repeat`` LC-C runs of exactly that many points;
* ``probe_points``: the points of the first run (it stops by itself near the homoclinic
  orbit, periods of some 1e4);
* ``rho``, ``period``: the branch of the last warm run, from the Hopf point on.

AUTO's settings: NTST = ``--ntst`` mesh intervals, NCOL = 4 collocation points, adaptive
mesh every 3 steps (PyCont's defaults), step 0.1 to 0.5, Floquet multipliers and PD/LPC/NS
detection on.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import sys
import tempfile
import time

import numpy as np
import PyDSTool as dst


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--ntst", type=int, default=50)
    ap.add_argument("--stop", type=float, default=13.9266)
    ap.add_argument("--probe-points", type=int, default=300)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    # PyDSTool writes and imports its compiled modules in the working directory
    os.chdir(tempfile.mkdtemp(prefix="pydstool-"))
    sys.path.insert(0, os.getcwd())
    t0 = time.perf_counter()
    ds = dst.args(name="lorenz")
    ds.pars = {"sigma": 10.0, "rho": 20.0, "beta": 8.0 / 3.0}
    ds.varspecs = {"x": "sigma*(y-x)", "y": "x*(rho-z)-y", "z": "x*y-beta*z"}
    xe = float(np.sqrt(8.0 / 3.0 * 19.0))
    ds.ics = {"x": xe, "y": xe, "z": 19.0}
    ds.tdomain = [0, 100]
    pc = dst.ContClass(dst.Generator.Dopri_ODEsystem(ds))
    pc.newCurve(dst.args(name="EQ", type="EP-C", freepars=["rho"], StepSize=1e-2,
                         MaxNumPoints=200, MaxStepSize=0.5, LocBifPoints="H",
                         StopAtPoints="H", verbosity=0))
    pc["EQ"].forward()

    def cycles(name: str, points: int) -> tuple[float, np.ndarray, np.ndarray]:
        pc.newCurve(dst.args(name=name, type="LC-C", initpoint="EQ:H1", freepars=["rho"],
                             MaxNumPoints=points, NumIntervals=args.ntst, NumCollocation=4,
                             StepSize=0.1, MaxStepSize=0.5, MinStepSize=1e-5,
                             LocBifPoints="all", SaveEigen=True, SolutionMeasures="max",
                             verbosity=0))
        gc.collect()
        gc.disable()  # timed as bench_cycles.py times dynsys (timeit's convention)
        t = time.perf_counter()
        pc[name].backward()
        wall = time.perf_counter() - t
        gc.enable()
        sol = pc[name].sol
        rho, period = np.asarray(sol["rho"], float), np.asarray(sol["_T"], float)
        if rho.size > 1 and abs(rho[0] - rho[-1]) > 0 and period[0] > period[-1]:
            rho, period = rho[::-1], period[::-1]  # from the Hopf point on
        return wall, rho, period

    _, rho, period = cycles("probe", args.probe_points)
    probe = rho.size
    cold = time.perf_counter() - t0
    past = np.nonzero(rho <= args.stop)[0]
    points = int(past[0]) + 1 if past.size else int(rho.size)
    best = None
    for k in range(args.repeat):
        wall, rho, period = cycles(f"LC{k}", points)
        best = wall if best is None else min(best, wall)
    print(json.dumps({"cold_s": cold, "warm_s": best, "points": int(rho.size),
                      "probe_points": int(probe), "rho": rho.tolist(), "period": period.tolist()}))


if __name__ == "__main__":
    main()
