"""Every public analysis, driven with a table of bad arguments: a ``ValueError`` or
``TypeError`` naming the problem, raised before any work starts (the issue "Trust", item 5).

Each row is ``(id, call, exception, message fragment)``; ``call`` receives the models of
:func:`models`. The whole table runs in seconds: no row may integrate anything.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

from dynsys.analysis.attractors.classification import classify
from dynsys.analysis.attractors.detection import DetectOptions
from dynsys.analysis.attractors.orbit_diagram import orbit_diagram
from dynsys.analysis.lyapunov.kernels import gram_schmidt
from dynsys.analysis.lyapunov.spectrum import lyapunov_spectrum
from dynsys.analysis.orbits.equilibria import find_equilibria, newton_batch
from dynsys.analysis.orbits.periodic import find_periodic_orbit
from dynsys.analysis.orbits.poincare import PoincareMap, map_orbit, principal_section
from dynsys.core.limits import MAX_SPAN
from dynsys.integration.drivers import integrate, iterate
from dynsys.integration.events import Hyperplane
from dynsys.integration.steps import advance, dopri5_step, rk4_step
from dynsys.models.classic import henon_map, lorenz

NAN, INF = float("nan"), float("inf")
Y0 = [1.0, 1.0, 1.0]


@pytest.fixture(scope="module")
def models() -> dict[str, Any]:
    return {"flow": lorenz(), "map": henon_map()}


def _flow(m: dict[str, Any]) -> Any:
    return m["flow"]


def _step_args(m: dict[str, Any], **replace: Any) -> tuple:
    """Arguments of ``rk4_step``/``dopri5_step`` for Lorenz, with some replaced."""
    model = _flow(m)
    a = {"f": model, "t": 0.0, "y": np.ones(3), "h": 0.01, "p": model.param_vector(),
         "k": np.zeros((7, 3)), "y_out": np.empty(3), "y_err": np.empty(3)}
    a.update(replace)
    return tuple(a.values())


def _integ(m, **kw):
    return integrate(_flow(m), Y0, kw.pop("t_span", (0.0, 1.0)), **kw)


def _lyap(m, **kw):
    return lyapunov_spectrum(_flow(m), kw.pop("y0", Y0), **{"T": 1.0, **kw})


def _classify(m, **kw):
    return classify(_flow(m), **{"n_ics": 1, "transient": 1.0, **kw})


def _section() -> Hyperplane:
    return Hyperplane("z", 27.0, direction=-1)


def _return_map(m: dict[str, Any], **integrator: Any) -> PoincareMap:
    return PoincareMap(_flow(m), _section(), **integrator)


ROWS: list[tuple[str, Callable[[dict[str, Any]], Any], type, str]] = [
    # integrate
    ("integrate t1=nan", lambda m: _integ(m, t_span=(0.0, NAN)), ValueError, "t_span"),
    ("integrate t1=inf", lambda m: _integ(m, t_span=(0.0, INF)), ValueError, "t_span"),
    ("integrate span>MAX_SPAN", lambda m: _integ(m, t_span=(0.0, 1e300)), ValueError, "MAX_SPAN"),
    ("integrate dt=nan", lambda m: _integ(m, method="rk4", dt=NAN), ValueError, "dt"),
    ("integrate dt=1e-300", lambda m: _integ(m, method="rk4", dt=1e-300), ValueError,
     "MAX_STEPS"),
    ("integrate rtol=nan", lambda m: _integ(m, rtol=NAN), ValueError, "rtol"),
    ("integrate atol=-1", lambda m: _integ(m, atol=-1.0), ValueError, "atol"),
    ("integrate atol=nan", lambda m: _integ(m, atol=NAN), ValueError, "atol"),
    ("integrate max_steps=0", lambda m: _integ(m, max_steps=0), ValueError, "max_steps"),
    ("integrate max_steps=1.5", lambda m: _integ(m, max_steps=1.5), TypeError, "max_steps"),
    ("integrate max_events=1e12", lambda m: _integ(m, events=_section(), max_events=10**12),
     ValueError, "max_events"),
    ("integrate event_subdivisions=1e9", lambda m: _integ(m, event_subdivisions=10**9),
     ValueError, "event_subdivisions"),
    ("integrate first_step=-1", lambda m: _integ(m, first_step=-1.0), ValueError, "first_step"),
    ("integrate y0 wrong shape", lambda m: integrate(_flow(m), [1.0, 2.0], (0, 1)), ValueError,
     "3 components"),
    ("integrate y0 nan", lambda m: integrate(_flow(m), [NAN, 1, 1], (0, 1)), ValueError, "NaN"),
    ("integrate params wrong length", lambda m: _integ(m, params=[1.0, 2.0]), ValueError,
     "3 parameters"),
    ("integrate params nan", lambda m: _integ(m, params={"rho": NAN}), ValueError, "rho"),
    ("integrate not a model", lambda m: integrate("lorenz", Y0, (0, 1)), TypeError, "Model"),
    # iterate
    ("iterate n=0", lambda m: iterate(m["map"], [0.1, 0.1], 0), ValueError, "iterations"),
    ("iterate n=1.5", lambda m: iterate(m["map"], [0.1, 0.1], 1.5), TypeError, "iterations"),
    ("iterate transient=-1", lambda m: iterate(m["map"], [0.1, 0.1], 5, transient=-1),
     ValueError, "transient"),
    ("iterate transient huge", lambda m: iterate(m["map"], [0.1, 0.1], 5, transient=10**15),
     ValueError, "limit"),
    ("iterate every=0", lambda m: iterate(m["map"], [0.1, 0.1], 5, every=0), ValueError, "every"),
    ("iterate y0 wrong shape", lambda m: iterate(m["map"], [0.1], 5), ValueError, "2 components"),
    # lyapunov_spectrum
    ("lyapunov T=0", lambda m: _lyap(m, T=0.0), ValueError, "T must be positive"),
    ("lyapunov T=nan", lambda m: _lyap(m, T=NAN), ValueError, "T must be positive"),
    ("lyapunov T=inf", lambda m: _lyap(m, T=INF), ValueError, "T must be positive"),
    ("lyapunov T huge", lambda m: _lyap(m, T=2 * MAX_SPAN), ValueError, "MAX_SPAN"),
    ("lyapunov transient=-1", lambda m: _lyap(m, transient=-1.0), ValueError, "transient"),
    ("lyapunov transient=nan", lambda m: _lyap(m, transient=NAN), ValueError, "transient"),
    ("lyapunov transient=1e308", lambda m: _lyap(m, transient=1e308), ValueError, "MAX_SPAN"),
    ("lyapunov dt=0", lambda m: _lyap(m, dt=0.0), ValueError, "dt"),
    ("lyapunov dt=1e-300", lambda m: _lyap(m, dt=1e-300), ValueError, "MAX_STEPS"),
    ("lyapunov renorm=1e-300", lambda m: _lyap(m, renorm=1e-300), ValueError, "renormalisation"),
    ("lyapunov renorm=nan", lambda m: _lyap(m, renorm=NAN), ValueError, "renorm"),
    ("lyapunov rtol=-1", lambda m: _lyap(m, rtol=-1.0), ValueError, "rtol"),
    ("lyapunov blocks=1", lambda m: _lyap(m, blocks=1), ValueError, "blocks"),
    ("lyapunov k=0", lambda m: _lyap(m, k=0), ValueError, "k"),
    ("lyapunov k=1.5", lambda m: _lyap(m, k=1.5), TypeError, "k"),
    ("lyapunov max_steps=0", lambda m: _lyap(m, max_steps=0), ValueError, "max_steps"),
    ("lyapunov t0=nan", lambda m: _lyap(m, t0=NAN), ValueError, "t0"),
    ("lyapunov y0 wrong shape", lambda m: _lyap(m, y0=[1.0]), ValueError, "3 components"),
    ("lyapunov map T=2.5", lambda m: lyapunov_spectrum(m["map"], [0.1, 0.1], T=2.5), TypeError,
     "iterations"),
    ("lyapunov map T not multiple", lambda m: lyapunov_spectrum(m["map"], [0.1, 0.1], T=10,
                                                                renorm=3),
     ValueError, "multiple"),
    # find_equilibria
    ("equilibria tol=-1", lambda m: find_equilibria(_flow(m), tol=-1.0), ValueError, "tol"),
    ("equilibria tol=0", lambda m: find_equilibria(_flow(m), tol=0.0), ValueError, "tol"),
    ("equilibria tol=nan", lambda m: find_equilibria(_flow(m), tol=NAN), ValueError, "tol"),
    ("equilibria xtol=inf", lambda m: find_equilibria(_flow(m), xtol=INF), ValueError, "xtol"),
    ("equilibria dedup_tol=-1", lambda m: find_equilibria(_flow(m), dedup_tol=-1.0), ValueError,
     "dedup_tol"),
    ("equilibria max_iter=0", lambda m: find_equilibria(_flow(m), max_iter=0), ValueError,
     "max_iter"),
    ("equilibria n_seeds=0", lambda m: find_equilibria(_flow(m), n_seeds=0), ValueError,
     "n_seeds"),
    ("equilibria n_seeds=1e9", lambda m: find_equilibria(_flow(m), n_seeds=10**9), ValueError,
     "n_seeds"),
    ("equilibria seed=-1", lambda m: find_equilibria(_flow(m), seed=-1), ValueError, "seed"),
    ("equilibria seed=1.5", lambda m: find_equilibria(_flow(m), seed=1.5), TypeError, "seed"),
    ("equilibria box nan", lambda m: find_equilibria(_flow(m), box=[(0, NAN)] * 3), ValueError,
     "box"),
    ("equilibria box shape", lambda m: find_equilibria(_flow(m), box=[(0, 1)]), ValueError,
     "box"),
    ("equilibria seeds wrong shape", lambda m: find_equilibria(_flow(m), seeds=np.ones((4, 2))),
     ValueError, "3 components"),
    ("equilibria seeds nan", lambda m: find_equilibria(_flow(m), seeds=[[NAN, 0, 0]]),
     ValueError, "NaN"),
    ("equilibria t=nan", lambda m: find_equilibria(_flow(m), t=NAN), ValueError, "t must"),
    ("newton_batch params short", lambda m: newton_batch(_flow(m), np.ones((2, 3)), np.ones(2)),
     ValueError, "params"),
    # find_periodic_orbit
    ("periodic tol=0", lambda m: find_periodic_orbit(_flow(m), Y0, tol=0.0), ValueError, "tol"),
    ("periodic rtol=nan", lambda m: find_periodic_orbit(_flow(m), Y0, rtol=NAN), ValueError,
     "rtol"),
    ("periodic period=-1", lambda m: find_periodic_orbit(_flow(m), Y0, period=-1.0), ValueError,
     "period"),
    ("periodic period=1e300", lambda m: find_periodic_orbit(_flow(m), Y0, period=1e300),
     ValueError, "MAX_SPAN"),
    ("periodic max_iter=0", lambda m: find_periodic_orbit(_flow(m), Y0, max_iter=0), ValueError,
     "max_iter"),
    ("periodic n_returns=0", lambda m: find_periodic_orbit(_flow(m), Y0, n_returns=0),
     ValueError, "n_returns"),
    ("periodic y0 batch", lambda m: find_periodic_orbit(_flow(m), np.ones((2, 3))), ValueError,
     "one state"),
    ("periodic map period=2.5", lambda m: find_periodic_orbit(m["map"], [0.1, 0.1], period=2.5),
     TypeError, "iterations"),
    ("periodic map period=0", lambda m: find_periodic_orbit(m["map"], [0.1, 0.1], period=0),
     ValueError, "iterations"),
    # Poincaré sections
    ("poincare max_return_time=0", lambda m: PoincareMap(_flow(m), _section(),
                                                         max_return_time=0.0),
     ValueError, "max_return_time"),
    ("poincare max_return_time=inf", lambda m: PoincareMap(_flow(m), _section(),
                                                           max_return_time=INF),
     ValueError, "max_return_time"),
    ("poincare section not a plane", lambda m: PoincareMap(_flow(m), "z"), TypeError,
     "Hyperplane"),
    ("poincare crossings n=-1", lambda m: PoincareMap(_flow(m), _section()).crossings(
        np.ones((1, 3)), -1), ValueError, "iterations"),
    ("poincare crossings n=2.5", lambda m: PoincareMap(_flow(m), _section()).crossings(
        np.ones((1, 3)), 2.5), TypeError, "iterations"),
    ("poincare iterate transient=-1", lambda m: PoincareMap(_flow(m), _section()).iterate(
        np.ones((1, 3)), 2, transient=-1), ValueError, "transient"),
    ("lyapunov poincare T=0", lambda m: lyapunov_spectrum(_return_map(m), Y0, T=0), ValueError,
     "iterations"),
    ("lyapunov poincare blocks=1", lambda m: lyapunov_spectrum(_return_map(m), Y0, T=10,
                                                               blocks=1), ValueError, "blocks"),
    ("lyapunov poincare dt", lambda m: lyapunov_spectrum(_return_map(m), Y0, T=10, dt=0.1),
     ValueError, "do not apply to maps"),
    ("lyapunov poincare scipy", lambda m: lyapunov_spectrum(_return_map(m), Y0, T=10,
                                                            backend="scipy"), ValueError, "map"),
    ("lyapunov poincare rtol=-1", lambda m: lyapunov_spectrum(_return_map(m, rtol=-1.0), Y0,
                                                              T=10), ValueError, "rtol"),
    ("equilibria poincare tol=0", lambda m: find_equilibria(_return_map(m), tol=0.0), ValueError,
     "tol"),
    ("equilibria poincare scipy", lambda m: find_equilibria(_return_map(m), backend="scipy"),
     ValueError, "map"),
    ("equilibria not a model", lambda m: find_equilibria("lorenz"), TypeError, "PoincareMap"),
    ("map_orbit of a flow", lambda m: map_orbit(_flow(m), Y0, 3), ValueError, "flow"),
    ("map_orbit not a system", lambda m: map_orbit("henon", Y0, 3), TypeError, "system"),
    ("poincare step_with_jacobian on scipy", lambda m: _return_map(m, backend="scipy")
     .step_with_jacobian(Y0), ValueError, "compiled engine"),
    ("orbit_diagram values nan", lambda m: orbit_diagram(m["map"], "a", [1.0, NAN], [0.1, 0.1]),
     ValueError, "finite"),
    ("orbit_diagram values empty", lambda m: orbit_diagram(m["map"], "a", [], [0.1, 0.1]),
     ValueError, "empty"),
    ("orbit_diagram n_keep=0", lambda m: orbit_diagram(m["map"], "a", [1.0], [0.1, 0.1],
                                                       n_keep=0), ValueError, "iterations"),
    ("orbit_diagram coordinate=5", lambda m: orbit_diagram(m["map"], "a", [1.0], [0.1, 0.1],
                                                           coordinate=5), ValueError,
     "coordinate"),
    ("orbit_diagram coordinate name", lambda m: orbit_diagram(m["map"], "a", [1.0], [0.1, 0.1],
                                                              coordinate="q"), ValueError,
     "unknown state"),
    ("principal_section nan", lambda m: principal_section(np.array([[0.0, 1.0], [NAN, 0.0]])),
     ValueError, "finite"),
    ("principal_section one sample", lambda m: principal_section(np.ones((1, 3))), ValueError,
     "m >= 2"),
    # classify
    ("classify n_ics=0", lambda m: _classify(m, n_ics=0), ValueError, "n_ics"),
    ("classify n_ics=1e8", lambda m: _classify(m, n_ics=10**8), ValueError, "n_ics"),
    ("classify n_ics=1.5", lambda m: _classify(m, n_ics=1.5), TypeError, "n_ics"),
    ("classify seed=-1", lambda m: _classify(m, seed=-1), ValueError, "seed"),
    ("classify seed=2**64", lambda m: _classify(m, seed=2**64), ValueError, "seed"),
    ("classify transient=nan", lambda m: _classify(m, transient=NAN), ValueError, "transient"),
    ("classify transient=-1", lambda m: _classify(m, transient=-1.0), ValueError, "transient"),
    ("classify transient=1e308", lambda m: _classify(m, transient=1e308), ValueError,
     "MAX_SPAN"),
    ("classify map transient=2.5", lambda m: classify(m["map"], n_ics=1, transient=2.5),
     TypeError, "transient"),
    ("classify same_tol=0", lambda m: _classify(m, same_tol=0.0), ValueError, "same_tol"),
    ("classify ic_box nan", lambda m: _classify(m, ic_box=[(0, NAN)] * 3), ValueError, "ic_box"),
    ("classify ic_box reversed", lambda m: _classify(m, ic_box=[(1, 0)] * 3), ValueError,
     "ic_box"),
    ("classify ics wrong shape", lambda m: _classify(m, ics=np.ones((2, 2))), ValueError,
     "3 components"),
    ("classify ics nan", lambda m: _classify(m, ics=[[NAN, 0, 0]]), ValueError, "NaN"),
    ("classify params unknown", lambda m: classify(_flow(m), {"nope": 1.0}), ValueError,
     "unknown parameter"),
    ("classify options type", lambda m: _classify(m, options={"window": 1}), TypeError,
     "DetectOptions"),
    ("DetectOptions window=nan", lambda m: DetectOptions(window=NAN), ValueError, "window"),
    ("DetectOptions sample_dt=0", lambda m: DetectOptions(sample_dt=0.0), ValueError,
     "sample_dt"),
    ("DetectOptions window/sample_dt huge", lambda m: DetectOptions(sample_dt=1e-9), ValueError,
     "samples"),
    ("DetectOptions max_steps=0", lambda m: DetectOptions(max_steps=0), ValueError, "max_steps"),
    ("DetectOptions n_section=0.5", lambda m: DetectOptions(n_section=0.5), TypeError,
     "n_section"),
    # low-level steps called from Python (they would write past short arrays)
    ("rk4_step short y_out", lambda m: rk4_step(*_step_args(m, y_out=np.empty(2))[:7]),
     ValueError, "y_out"),
    ("rk4_step short k", lambda m: rk4_step(*_step_args(m, k=np.zeros((4, 3)))[:7]), ValueError,
     "k must have shape"),
    ("rk4_step k wrong columns", lambda m: rk4_step(*_step_args(m, k=np.zeros((5, 2)))[:7]),
     ValueError, "k must have shape"),
    ("rk4_step y 2-D", lambda m: rk4_step(*_step_args(m, y=np.ones((1, 3)))[:7]), ValueError,
     "y must have shape"),
    ("rk4_step short p", lambda m: rk4_step(*_step_args(m, p=np.ones(1))[:7]), ValueError,
     "p must have shape"),
    ("rk4_step float32", lambda m: rk4_step(*_step_args(m, y=np.ones(3, np.float32))[:7]),
     TypeError, "float64"),
    ("rk4_step raw kernel", lambda m: rk4_step(*_step_args(m, f=_flow(m).compiled.rhs)[:7]),
     TypeError, "pass the Model"),
    ("dopri5_step k of 5 rows", lambda m: dopri5_step(*_step_args(m, k=np.zeros((5, 3)))),
     ValueError, "k must have shape"),
    ("advance short ctl", lambda m: advance(_flow(m), 1, 0.0, 1.0, np.ones(3),
                                            _flow(m).param_vector(), np.zeros((7, 3)),
                                            np.empty(3), np.empty(3), 0.0, 1e-9, 1e-12, INF,
                                            INF, np.zeros(5), 100), ValueError, "ctl"),
    ("advance method=7", lambda m: advance(_flow(m), 7, 0.0, 1.0, np.ones(3),
                                           _flow(m).param_vector(), np.zeros((7, 3)),
                                           np.empty(3), np.empty(3), 0.0, 1e-9, 1e-12, INF,
                                           INF, np.zeros(6), 100), ValueError, "method"),
    ("gram_schmidt short Y", lambda m: gram_schmidt(np.ones(5), 2, np.empty(2)), ValueError,
     "Y must have shape"),
]


@pytest.mark.parametrize(("call", "exc", "fragment"), [r[1:] for r in ROWS],
                         ids=[r[0] for r in ROWS])
def test_bad_api_call_is_refused(models, call, exc, fragment):
    with pytest.raises(exc, match=fragment):
        call(models)
