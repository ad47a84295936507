"""The backend objects of ``integrate`` and the arrays they fill.

Reference: the harmonic oscillator x' = y, y' = -x from (1, 0) has x = cos t, y = -sin t;
a linear flow y' = A y has y(t) = exp(A t) y0 (matrix exponential, SciPy's ``expm``), which a
backend written here fills in closed form: the protocol is checked with an engine that
shares nothing with the two of dynsys.  Tolerances: DOPRI5 and DOP853 at rtol = 1e-11 keep
the global error of a few periods below 1e-8.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

import dynsys
from dynsys.analysis.attractors.classification import classify
from dynsys.integration.backends import (
    NUMBA,
    SCIPY,
    Backend,
    BatchArrays,
    BatchRun,
    get_backend,
)
from dynsys.integration.drivers import integrate
from dynsys.integration.inputs import check_backend
from dynsys.integration.steps import SUCCESS

T = np.linspace(0.0, 10.0, 21)
TOL = 1e-8   # global error of DOPRI5 / DOP853 at rtol 1e-11 over 10 time units


@pytest.fixture(scope="module")
def oscillator() -> dynsys.Model:
    return dynsys.ODE("oscillator", ["x", "y"], ["y", "-x"], {})


class ExactLinear:
    """A backend for linear flows y' = A y: y(t) = exp(A t) y0, no events, one 'step'."""

    name = "exact-linear"
    kinds = frozenset({"ode"})
    solver = "expm"
    counts_rejected = False

    def __init__(self, a: np.ndarray) -> None:
        self.a = np.asarray(a, dtype=float)

    def integrate_batch(self, run: BatchRun, out: BatchArrays) -> None:
        t0, t1 = run.t_span
        for i, y0 in enumerate(run.y0):
            out.y[i] = np.array([expm(self.a * (t - t0)) @ y0 for t in run.t_eval])
            out.y_final[i] = expm(self.a * (t1 - t0)) @ y0
            out.info_i[i, :3] = SUCCESS, 0, 1
            out.info_f[i, 0] = t1


def test_both_engines_by_name_or_object_give_the_closed_form(oscillator) -> None:
    exact = np.stack([np.cos(T), -np.sin(T)], axis=1)
    runs = {}
    for backend in ("numba", NUMBA, "scipy", SCIPY):
        tr = integrate(oscillator, [1.0, 0.0], (0.0, 10.0), t_eval=T, rtol=1e-11, atol=1e-13,
                       backend=backend)
        assert np.max(np.abs(tr.y[0] - exact)) < TOL
        assert tr.meta["backend"] == get_backend(backend).name
        runs[str(backend) if isinstance(backend, str) else backend.name + "-object"] = tr
    assert np.array_equal(runs["numba"].y, runs["numba-object"].y)   # the same engine
    assert np.array_equal(runs["scipy"].y, runs["scipy-object"].y)
    assert runs["scipy"].meta["solver"] == "DOP853" and runs["scipy"].meta["n_rejected"] is None
    assert "solver" not in runs["numba"].meta and runs["numba"].meta["n_rejected"] is not None


def test_a_backend_of_the_protocol_fills_the_arrays(oscillator) -> None:
    """A closed-form engine through integrate: its arrays become the Trajectory, and agree
    with the compiled engine's to the integration tolerance."""
    engine = ExactLinear([[0.0, 1.0], [-1.0, 0.0]])
    assert isinstance(engine, Backend) and get_backend(engine) is engine
    y0 = np.array([[1.0, 0.0], [0.5, -2.0]])
    tr = integrate(oscillator, y0, (0.0, 10.0), t_eval=T, backend=engine)
    ref = integrate(oscillator, y0, (0.0, 10.0), t_eval=T, rtol=1e-11, atol=1e-13)
    assert np.max(np.abs(tr.y - ref.y)) < 10 * TOL   # |y0| up to 2
    assert np.max(np.abs(tr.y_final - ref.y_final)) < 10 * TOL
    assert tr.meta["backend"] == "exact-linear" and tr.meta["solver"] == "expm"
    assert tr.meta["n_rejected"] is None and tr.meta["dt"] is None
    assert tr.success.all() and np.all(tr.t_final == 10.0)


def test_the_arrays_are_allocated_as_the_contract_says() -> None:
    a = BatchArrays.allocate(3, 5, 2, 1, 4)
    assert a.y.shape == (3, 5, 2) and np.isnan(a.y).all()
    assert a.t_events.shape == (3, 1, 4) and np.isnan(a.t_events).all()
    assert a.y_events.shape == (3, 1, 4, 2) and np.isnan(a.y_events).all()
    assert a.n_events.shape == (3, 1) and a.n_events.dtype == np.int64 and not a.n_events.any()
    assert a.info_i.shape == (3, 4) and a.info_i.dtype == np.int64 and not a.info_i.any()
    assert a.info_f.shape == (3, 2) and not a.info_f.any() and a.y_final.shape == (3, 2)


def test_names_are_normalised_and_bad_backends_refused(oscillator) -> None:
    lm = dynsys.Map("logistic", ["x"], ["r*x*(1 - x)"], {"r": 3.2})
    assert get_backend("numba") is NUMBA and get_backend("scipy", oscillator) is SCIPY
    assert check_backend(SCIPY, oscillator) == "scipy" and check_backend(NUMBA, lm) == "numba"
    with pytest.raises(ValueError, match="unknown backend 'fortran'"):
        get_backend("fortran")
    with pytest.raises(ValueError, match="unknown backend"):
        get_backend(3)
    with pytest.raises(ValueError, match="is a map"):
        get_backend("scipy", lm)
    with pytest.raises(ValueError, match="does not run map"):
        get_backend(SCIPY, lm)
    # the analyses dispatch on the two names: another engine is refused there
    with pytest.raises(ValueError, match="unknown backend"):
        check_backend(ExactLinear(np.eye(2)))
    with pytest.raises(ValueError, match="unknown backend"):
        integrate(oscillator, [1.0, 0.0], (0.0, 1.0), backend="fortran")


def test_an_analysis_takes_the_backend_object() -> None:
    """classify on x' = x - x^3 from x0 = -0.5 and 0.5 reaches -1 and +1 on either engine."""
    m = dynsys.ODE("bistable", ["x"], ["x - x**3"], {})
    ics = np.array([[-0.5], [0.5]])
    for backend in (NUMBA, SCIPY):
        cl = classify(m, ics=ics, transient=20.0, backend=backend)
        assert cl.meta["backend"] == backend.name
        points = sorted(float(r.attractor.equilibrium.point[0]) for r in cl.attractors)
        assert points == pytest.approx([-1.0, 1.0], abs=1e-8)
