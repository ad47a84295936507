"""Tests of the compiled integrators (:mod:`dynsys.integration.drivers`, their steps in
:mod:`dynsys.integration.steps`) and events (:mod:`dynsys.integration.events`,
:mod:`dynsys.integration.location`).

Reference solutions are closed forms where they exist, otherwise
``solve_ivp(method="DOP853", rtol=1e-12, atol=1e-12)``, whose own error on these
short spans is below 1e-9 and negligible against the tolerances used.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy as sp
from scipy.integrate import solve_ivp
from scipy.linalg import expm

import dynsys
from dynsys.core.validate import ModelError
from dynsys.integration.drivers import _integrate_batch, _integrate_core, integrate, iterate
from dynsys.integration.events import Hyperplane, ObservableCrossing
from dynsys.integration.steps import DIVERGED, LEFT_BOUND, MAX_STEPS, SUCCESS, TERMINAL_EVENT
from dynsys.models.classic import lorenz, van_der_pol

X, V, W = sp.symbols("x v omega", real=True)


@pytest.fixture(scope="module")
def oscillator() -> dynsys.Model:
    """Harmonic oscillator x'' = -ω² x, with the energy as an observable."""
    return dynsys.ODE("oscillator", [X, V], [V, -W**2 * X], {W: 1.0},
                      observables={"energy": (V**2 + W**2 * X**2) / 2})


def _reference(model: dynsys.Model, y0, t_eval, params=None) -> np.ndarray:
    sol = solve_ivp(model.numpy_rhs(params), (t_eval[0], t_eval[-1]), y0, method="DOP853",
                    rtol=1e-12, atol=1e-12, t_eval=t_eval)
    return sol.y.T


# ---------------------------------------------------------------- accuracy
@pytest.mark.parametrize("make, y0, T", [(lorenz, [1.0, 1.0, 1.0], 2.0),
                                         (van_der_pol, [2.0, 0.0], 10.0)])
def test_dopri5_matches_solve_ivp(make, y0, T):
    """DOPRI5 at rtol=1e-11 agrees with DOP853 to 1e-7 (absolute, states of size ~20).

    Lorenz is chaotic (error growth e^{0.9 t}), so the span is kept to 2 time
    units; the global error of a 1e-11 tolerance grows to ~1e-9 there.
    """
    model = make()
    te = np.linspace(0, T, 41)
    traj = integrate(model, y0, (0, T), rtol=1e-11, atol=1e-12, t_eval=te)
    assert traj.status[0] == SUCCESS
    np.testing.assert_allclose(traj.y[0], _reference(model, y0, te), atol=1e-7, rtol=0)


@pytest.mark.parametrize("make, y0, T", [(lorenz, [1.0, 1.0, 1.0], 2.0),
                                         (van_der_pol, [2.0, 0.0], 10.0)])
def test_rk4_matches_solve_ivp(make, y0, T):
    """RK4 with dt=1e-3: global error C dt^4 ~ 1e-8 here; tolerance 1e-6."""
    model = make()
    traj = integrate(model, y0, (0, T), method="rk4", dt=1e-3)
    assert traj.y.shape == (1, round(T / 1e-3) + 1, model.dim)
    np.testing.assert_allclose(traj.y[0, ::50], _reference(model, y0, traj.t[::50]),
                               atol=1e-6, rtol=0)


def test_rk4_order_four(oscillator):
    """Error ratio between dt and dt/2 is 2^4 = 16 within 10% (asymptotic regime, dt <= 0.05)."""
    errs = []
    for dt in (0.05, 0.025):
        traj = integrate(oscillator, [1.0, 0.0], (0, 10), method="rk4", dt=dt, t_eval=[10.0])
        errs.append(abs(traj.y[0, -1, 0] - math.cos(10.0)))
    order = math.log2(errs[0] / errs[1])
    assert abs(order - 4.0) < 0.15


def test_rk4_off_grid_output_uses_hermite(oscillator):
    """Output between RK4 steps: cubic Hermite, error O(dt^4); with dt=0.01 below 1e-8."""
    te = np.linspace(0, 3, 17) + 0.0037
    te[-1] = 3.0
    traj = integrate(oscillator, [1.0, 0.0], (0, 3), method="rk4", dt=0.01, t_eval=te)
    np.testing.assert_allclose(traj.y[0, :, 0], np.cos(te), atol=1e-8)


def test_dopri5_linear_system_matrix_exponential():
    """y' = A y with a non-normal A: y(t) = expm(A t) y0; tolerance 1e-8 relative at rtol=1e-10."""
    a = np.array([[-0.3, 2.0, 0.0], [-2.0, -0.3, 1.0], [0.0, 0.0, -1.0]])
    ys = sp.symbols("u0:3", real=True)
    rhs = sp.Matrix(a) * sp.Matrix(ys)
    model = dynsys.ODE("linear", ys, list(rhs))
    y0 = np.array([1.0, 0.5, 2.0])
    te = np.linspace(0, 5, 11)
    traj = integrate(model, y0, (0, 5), rtol=1e-10, atol=1e-14, t_eval=te)
    exact = np.array([expm(a * t) @ y0 for t in te])
    np.testing.assert_allclose(traj.y[0], exact, rtol=1e-8, atol=1e-12)


def test_dopri5_dense_output_between_steps(oscillator):
    """Dense output (order 4) at 1001 points with rtol=1e-10: error below 1e-8."""
    traj = integrate(oscillator, [1.0, 0.0], (0, 20), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(traj.y[0, :, 0], np.cos(traj.t), atol=1e-8)


def test_dopri5_energy_conservation(oscillator):
    """DOPRI5 is not symplectic: energy drifts ~ rtol * t; over t=100 at rtol=1e-10, < 1e-7."""
    traj = integrate(oscillator, [1.0, 0.0], (0, 100), rtol=1e-10, atol=1e-12)
    energy = 0.5 * (traj.y[0, :, 0] ** 2 + traj.y[0, :, 1] ** 2)
    assert np.max(np.abs(energy - 0.5)) < 1e-7


# ------------------------------------------------------------------ events
def test_event_times_closed_form(oscillator):
    """x = cos t crosses 0.5 at ±π/3 + 2πn; located to 1e-9 (dense output, rtol 1e-11)."""
    up = Hyperplane("x", 0.5, direction=+1)
    down = Hyperplane({"x": 1.0}, 0.5, direction=-1)
    both = Hyperplane([1.0, 0.0], 0.5)
    traj = integrate(oscillator, [1.0, 0.0], (0, 30), rtol=1e-11, atol=1e-13,
                     events=[up, down, both])
    n = np.arange(5)
    t_down = np.pi / 3 + 2 * np.pi * n
    t_up = 2 * np.pi - np.pi / 3 + 2 * np.pi * n
    np.testing.assert_allclose(traj.events(0)[0], t_up[t_up < 30], atol=1e-9)
    np.testing.assert_allclose(traj.events(1)[0], t_down[t_down < 30], atol=1e-9)
    t_all = np.sort(np.r_[t_up, t_down])
    np.testing.assert_allclose(traj.events(2)[0], t_all[t_all < 30], atol=1e-9)
    # states at the crossings lie on the section
    np.testing.assert_allclose(traj.events(2)[1][:, 0], 0.5, atol=1e-9)


def test_two_crossings_in_one_rk4_step(oscillator):
    """x = cos(t - 1.25) exceeds 0.99 only on 1.25 ± 0.1415, inside the single step [1, 1.5].

    With dt = 0.5 both step ends are below the section, so only the sampling
    of the interpolant inside the step finds the pair.  RK4 (dt = 0.5) and the
    Hermite interpolant are accurate to ~1e-3 in x here, i.e. ~1e-2 in time
    where |x'| = 0.14; tolerance 2e-2.
    """
    y0 = [math.cos(1.25), math.sin(1.25)]
    ev = Hyperplane("x", 0.99)
    traj = integrate(oscillator, y0, (0, 1.5), method="rk4", dt=0.5, events=ev)
    exact = 1.25 + np.array([-1, 1]) * math.acos(0.99)
    np.testing.assert_allclose(traj.events(0)[0], exact, atol=2e-2)
    missed = integrate(oscillator, y0, (0, 1.5), method="rk4", dt=0.5, events=ev,
                       event_subdivisions=1)
    assert missed.n_events[0, 0] == 0


def test_two_crossings_in_one_dopri5_step():
    """Fast oscillation (ω = 20): x > 0.99 only during 0.014 time units per period.

    At rtol=1e-4 DOPRI5 takes 45 steps over t = 1.2 (mean 0.027, twice the
    window), so pairs of crossings share a step: sampling only the step ends
    (``event_subdivisions=1``) misses them, 8 samples per step find all 7.
    The dense output is accurate to ~1e-4 in x, i.e. ~1e-4 in time where
    |x'| ≈ 2.8; tolerance 1e-3.
    """
    model = dynsys.ODE("fast", [X, V], [V, -W**2 * X], {W: 20.0})
    ev = Hyperplane("x", 0.99)
    kw = dict(rtol=1e-4, atol=1e-6, events=ev)
    traj = integrate(model, [1.0, 0.0], (0, 1.2), event_subdivisions=8, **kw)
    delta = math.acos(0.99) / 20
    centres = 2 * np.pi * np.arange(1, 4) / 20
    exact = np.r_[delta, np.sort(np.r_[centres - delta, centres + delta])]
    np.testing.assert_allclose(traj.events(0)[0], exact, atol=1e-3)
    coarse = integrate(model, [1.0, 0.0], (0, 1.2), event_subdivisions=1, **kw)
    assert coarse.n_events[0, 0] < 7


def test_terminal_event_and_count(oscillator):
    """terminal=3 stops at the 3rd upward zero crossing of x = sin t (t = 6π); later samples NaN."""
    ev = Hyperplane("x", 0.0, direction=+1, terminal=3)
    traj = integrate(oscillator, [0.0, 1.0], (0, 100), events=ev)
    assert traj.status[0] == TERMINAL_EVENT and traj.success[0]
    np.testing.assert_allclose(traj.events(0)[0], 2 * np.pi * np.arange(1, 4), atol=1e-8)
    assert traj.t_final[0] == pytest.approx(6 * np.pi, abs=1e-8)
    np.testing.assert_allclose(traj.y_final[0], [0.0, 1.0], atol=1e-7)
    after = traj.t > 6 * np.pi + 1e-6
    assert np.all(np.isnan(traj.y[0, after])) and np.all(np.isfinite(traj.y[0, ~after]))


def test_observable_crossing(oscillator):
    r"""Crossings of the observable x = cos t (oscillator from x = 1, v = 0, omega = 1).

    x = 1/2 is crossed downwards at t = pi/3 + 2 pi k and upwards at t = 5 pi/3 + 2 pi k: on
    (0, 20) 4 down, 3 up, 7 for direction 0, with x = 1/2, v = -sin t = -/+ sqrt(3)/2 there.
    Times to 1e-7: the default rtol = 1e-9 gives a global error ~1e-9 over these three periods
    (measured 1.3e-9 at t = 20; |dx/dt| = 0.87 turns it into the same time error), while a
    locator that does not root-find on the interpolant is off by ~1e-3.  States to 1e-7 (same
    global error).  Levels never reached (x = 1.5; the conserved energy 1/2 against 1/4) give
    zero crossings, and in a parameter batch x = cos(omega t) crosses 1/2 within t < 1 only for
    omega = 2 (at pi/6; pi/3 > 1 for omega = 1).
    """
    model = dynsys.ODE("oscillator_x", [X, V], [V, -W**2 * X], {W: 1.0},
                       observables={"x": X, "energy": (V**2 + W**2 * X**2) / 2})
    events = [ObservableCrossing("x", 0.5, -1), ObservableCrossing("x", 0.5, +1),
              ObservableCrossing("x", 0.5), ObservableCrossing("x", 1.5),
              ObservableCrossing("energy", 0.25)]
    traj = integrate(model, [1.0, 0.0], (0, 20), events=events)
    assert traj.n_events.tolist() == [[4, 3, 7, 0, 0]]
    down = math.pi / 3 + 2 * math.pi * np.arange(4)
    up = 5 * math.pi / 3 + 2 * math.pi * np.arange(3)
    half = math.sqrt(3) / 2
    for e, times, v in ((0, down, -half), (1, up, half),
                        (2, np.sort(np.concatenate([down, up])), None)):
        t_ev, y_ev = traj.events(e)
        np.testing.assert_allclose(t_ev, times, rtol=0, atol=1e-7)
        np.testing.assert_allclose(y_ev[:, 0], 0.5, rtol=0, atol=1e-7)
        np.testing.assert_allclose(y_ev[:, 1], -np.sin(times) if v is None else v, atol=1e-7)
    # the fixture's energy (omega^2 / 2 = 0.5, conserved) never reaches 0.25
    traj = integrate(oscillator, [1.0, 0.0], (0, 10), events=ObservableCrossing("energy", 0.25))
    assert traj.n_events.tolist() == [[0]]
    traj = integrate(model, [1.0, 0.0], (0, 1), params={"omega": [1.0, 2.0]},
                     events=ObservableCrossing("x", 0.5))
    assert traj.n_events.tolist() == [[0], [1]]
    assert traj.events(0, 1)[0][0] == pytest.approx(math.pi / 6, abs=1e-7)
    with pytest.raises(ModelError, match="unknown observable"):
        integrate(oscillator, [1.0, 0.0], (0, 1), events=ObservableCrossing("nope", 1.0))


def test_observable_crossing_located():
    """Observable r² = x² + v² of a growing spiral r = e^{0.1 t} crosses 4 at t = 10 ln 2."""
    model = dynsys.ODE("spiral", [X, V], [0.1 * X - V, X + 0.1 * V],
                       observables={"r2": X**2 + V**2})
    traj = integrate(model, [1.0, 0.0], (0, 10), events=ObservableCrossing("r2", 4.0, +1, True))
    assert traj.status[0] == TERMINAL_EVENT
    assert traj.t_final[0] == pytest.approx(10 * math.log(2), abs=1e-8)


# ---------------------------------------------------------------- batching
def test_batch_events_one_section_per_trajectory(oscillator):
    r"""``batch_events``: a different section per trajectory, in one compiled call.

    The oscillator from (1, 0) (omega = 1) has x = cos t: it crosses x = c downwards at
    t = arccos c + 2 pi k.  Three trajectories with the levels c = 0.5, 0, -0.5 (times to 1e-7,
    the global error of rtol = 1e-9 over three periods, as in test_observable_crossing), and a
    fourth with the hyperplane v = 0 upwards (x = -1 at t = pi + 2 pi k).  Each set's events
    are bit-identical to those of its own integrate call (the same core, the same steps), and
    the SciPy backend locates the same crossings to 1e-7."""
    levels = [0.5, 0.0, -0.5]
    sets = [[Hyperplane("x", c, direction=-1)] for c in levels] + [[Hyperplane("v", 0.0, +1)]]
    y0 = np.tile([1.0, 0.0], (4, 1))
    traj = integrate(oscillator, y0, (0, 20), t_eval=np.empty(0), batch_events=sets)
    expected = [t[t < 20] for t in (np.arccos(c) + 2 * math.pi * np.arange(4)
                                    for c in [*levels, -1.0])]  # v = 0 upwards: x = -1
    assert traj.n_events[:, 0].tolist() == [len(e) for e in expected] == [4, 3, 3, 3]
    for i, times in enumerate(expected):
        t_ev, y_ev = traj.events(0, i)
        np.testing.assert_allclose(t_ev, times, rtol=0, atol=1e-7)
        one = integrate(oscillator, y0[i], (0, 20), t_eval=np.empty(0), events=sets[i])
        np.testing.assert_array_equal(t_ev, one.events(0)[0])
        np.testing.assert_array_equal(y_ev, one.events(0)[1])
    np.testing.assert_allclose(traj.events(0, 3)[1][:, 0], -1.0, atol=1e-7)
    assert traj.meta["events"][1] == [repr(sets[1][0])]
    ref = integrate(oscillator, y0, (0, 20), t_eval=np.empty(0), batch_events=sets,
                    backend="scipy")
    assert ref.n_events.tolist() == traj.n_events.tolist()
    for i in range(4):
        np.testing.assert_allclose(ref.events(0, i)[0], traj.events(0, i)[0], atol=1e-7)


@pytest.mark.parametrize(("kwargs", "match"), [
    (dict(batch_events=[[Hyperplane("x", 0.0)]]), "one set of events per trajectory: 2"),
    (dict(batch_events=[[Hyperplane("x", 0.0)], []]), "same number of events"),
    (dict(batch_events=[[Hyperplane("x", 0.0)], [ObservableCrossing("energy", 0.1)]]),
     "same number of events, of the same kinds"),
    (dict(batch_events=[[], []], events=Hyperplane("x", 0.0)), "not both"),
])
def test_batch_events_bad_input(oscillator, kwargs, match):
    with pytest.raises(ValueError, match=match):
        integrate(oscillator, [[1.0, 0.0], [0.5, 0.0]], (0, 1), **kwargs)


def test_batch_equals_one_by_one():
    """Batched (parallel) and single runs give bit-identical results (same operations)."""
    model = lorenz()
    rng = np.random.default_rng(1)
    y0 = rng.normal(size=(5, 3)) * 5 + [0, 0, 25]
    rho = np.linspace(20, 30, 5)
    params = {"rho": rho}
    batch = integrate(model, y0, (0, 3), params, events=Hyperplane("z", 25.0, direction=-1))
    for i in range(5):
        one = integrate(model, y0[i], (0, 3), {"rho": rho[i]},
                        events=Hyperplane("z", 25.0, direction=-1))
        np.testing.assert_array_equal(batch.y[i], one.y[0])
        np.testing.assert_array_equal(batch.events(0, i)[0], one.events(0)[0])
        assert batch.nfev[i] == one.nfev[0]
    np.testing.assert_array_equal(batch.params[:, model.param_names.index("rho")], rho)


def test_params_broadcast_and_array():
    """One y0 against a (k, n_params) array; and k y0 against one parameter point."""
    model = van_der_pol()
    p = np.array([[0.5], [1.0], [2.0]])
    a = integrate(model, [2.0, 0.0], (0, 5), p, method="rk4", dt=0.01)
    assert a.y.shape[0] == 3
    b = integrate(model, [[2.0, 0.0], [1.0, 0.0]], (0, 5), {"mu": 2.0}, method="rk4", dt=0.01)
    np.testing.assert_array_equal(a.y[2], b.y[0])
    with pytest.raises(ModelError, match="broadcast"):
        integrate(model, np.zeros((2, 2)) + 1, (0, 1), p)


def test_parameter_change_does_not_recompile():
    """New parameter values and models reuse the single compiled specialisation."""
    model = lorenz()
    integrate(model, [1.0, 1.0, 1.0], (0, 0.1))
    integrate(model, [[1.0, 1.0, 1.0]] * 2, (0, 0.1))
    integrate(model, [1.0, 1.0, 1.0], (0, 0.1), {"rho": [99.0, 5.0]}, method="rk4", dt=0.01)
    integrate(van_der_pol(), [1.0, 0.0], (0, 0.1), {"mu": 3.0})
    assert len(_integrate_batch.signatures) == len(_integrate_core.signatures) == 1


# --------------------------------------------------------------- divergence
def test_blowup_reported_before_singularity():
    """x' = x², x(0) = 1 blows up at t = 1: status DIVERGED, t_final < 1, NaN from there on."""
    model = dynsys.ODE("blowup", [X], [X**2])
    te = np.linspace(0, 2, 201)
    traj = integrate(model, [1.0], (0, 2), t_eval=te)
    assert traj.status[0] == DIVERGED and traj.diverged[0] and not traj.success[0]
    assert traj.t_final[0] < 1.0
    assert "diverged" in traj.message[0]
    assert not np.any(np.isfinite(traj.y[0, te >= 1.0]))
    # samples before the blow-up are accurate: x = 1/(1-t) at t = 0.9 is 10
    assert traj.y[0, 90, 0] == pytest.approx(10.0, rel=1e-7)


def test_bound_exceeded():
    """With bound=100 the blow-up stops at x(t) = 100, i.e. just after t = 0.99."""
    model = dynsys.ODE("blowup", [X], [X**2])
    traj = integrate(model, [1.0], (0, 2), bound=100.0)
    assert traj.status[0] == LEFT_BOUND and traj.diverged[0]
    assert 0.98 < traj.t_final[0] < 0.991
    assert np.all(np.abs(traj.y[0][np.isfinite(traj.y[0])]) <= 100.0)


def test_rk4_nonfinite_stops_and_nan():
    """RK4 overflows to inf shortly after the pole: DIVERGED, and nothing finite after t_final."""
    model = dynsys.ODE("blowup", [X], [X**2])
    traj = integrate(model, [1.0], (0, 2), method="rk4", dt=0.01)
    assert traj.status[0] == DIVERGED
    assert np.all(np.isnan(traj.y[0, traj.t > traj.t_final[0]]))


def test_max_steps():
    model = van_der_pol()
    traj = integrate(model, [2.0, 0.0], (0, 100), max_steps=10)
    assert traj.status[0] == MAX_STEPS and "maximum number of steps" in traj.message[0]


# --------------------------------------------------------------- bad input
@pytest.mark.parametrize("kwargs, match", [
    (dict(y0=[1.0, 2.0]), "3 components"),
    (dict(y0=[1.0, np.nan, 0.0]), "NaN"),
    (dict(t_span=(1.0, 0.0)), "t1 > t0"),
    (dict(t_span=(1.0, 1.0)), "t1 > t0"),
    (dict(method="rk4", dt=0.0), "dt must be positive"),
    (dict(method="rk4", dt=-1e-3), "dt must be positive"),
    (dict(method="rk4"), "needs a step size"),
    (dict(dt=0.01), "dt applies to method='rk4'"),
    (dict(method="euler"), "unknown method"),
    (dict(params={"gamma": 1.0}), "unknown parameter"),
    (dict(t_eval=[0.0, 2.0]), "within t_span"),
    (dict(t_eval=[0.5, 0.2]), "non-decreasing"),
    (dict(rtol=0.0), "rtol must be positive"),
    (dict(events=Hyperplane("w", 0.0)), "unknown state"),
    (dict(bound=-1.0), "bound must be positive"),
])
def test_bad_input(kwargs, match):
    args = {"y0": [1.0, 1.0, 1.0], "t_span": (0.0, 1.0), **kwargs}
    with pytest.raises(ValueError, match=match):
        integrate(lorenz(), args.pop("y0"), args.pop("t_span"), **args)


def test_event_validation():
    with pytest.raises(ValueError, match="direction"):
        Hyperplane("x", 0.0, direction=2)
    with pytest.raises(ModelError, match="non-zero"):
        integrate(lorenz(), [1.0, 1.0, 1.0], (0, 1), events=Hyperplane([0, 0, 0], 1.0))


# ------------------------------------------------------------------- maps
def test_iterate_map_and_batch():
    """Logistic map at r=4 from x0 = sin²(πθ): x_n = sin²(2^n πθ) (exact to ~1e-12 for n<=10)."""
    x, r = sp.symbols("x r", real=True)
    logistic = dynsys.Map("logistic", [x], [r * x * (1 - x)], {r: 4.0})
    theta = np.array([0.1, 0.2])
    orbit = iterate(logistic, np.sin(np.pi * theta)[:, None] ** 2, 10)
    n = np.arange(11)
    exact = np.sin(np.pi * theta[:, None] * 2.0 ** n[None, :]) ** 2
    np.testing.assert_allclose(orbit.y[:, :, 0], exact, atol=1e-9)
    assert orbit.status.tolist() == [SUCCESS, SUCCESS]
    thin = iterate(logistic, [0.3], 10, transient=5, every=5)
    full = iterate(logistic, [0.3], 15)
    np.testing.assert_array_equal(thin.y[0, :, 0], full.y[0, 5::5, 0])
    esc = iterate(logistic, [0.3], 100, {"r": 5.0}, bound=10.0)
    assert esc.status[0] == LEFT_BOUND and np.isnan(esc.y[0, -1, 0])
    with pytest.raises(ValueError, match="is a map"):
        integrate(logistic, [0.3], (0, 1))


# ------------------------------------------------------------- the result
def test_result_provenance_and_xarray(oscillator):
    traj = integrate(oscillator, [[1.0, 0.0], [0.0, 1.0]], (0, 1), {"omega": 2.0},
                     method="rk4", dt=0.1)
    assert traj.meta["method"] == "rk4" and traj.meta["dt"] == 0.1
    assert {"dynsys", "numpy", "numba"} <= set(traj.meta["versions"])
    ds = traj.to_xarray()
    assert ds["y"].dims == ("ic", "time", "state")
    assert list(ds["state"].values) == ["x", "v"]
    assert float(ds["params"].sel(param="omega")[0]) == 2.0
    assert ds.attrs["method"] == "rk4"
    # phase portrait (two states named): one line per trajectory, v against x; time series
    # (default): one line per state and trajectory against t.  Exact: arrays passed unchanged.
    import matplotlib.pyplot as plt

    ax = traj.plot(["x", "v"])
    lines = ax.get_lines()
    assert len(lines) == 2 and (ax.get_xlabel(), ax.get_ylabel()) == ("x", "v")
    for i, line in enumerate(lines):
        np.testing.assert_array_equal(line.get_xdata(), traj.y[i, :, 0])
        np.testing.assert_array_equal(line.get_ydata(), traj.y[i, :, 1])
    ax = traj.plot(ic=1)
    assert [line.get_label() for line in ax.get_lines()] == ["x [1]", "v [1]"]
    for j, line in enumerate(ax.get_lines()):
        np.testing.assert_array_equal(line.get_xdata(), traj.t)
        np.testing.assert_array_equal(line.get_ydata(), traj.y[1, :, j])
    assert ax.get_xlabel() == "t"
    plt.close("all")


# ------------------------------------------------------- low-level public API
def test_low_level_steps_checked_from_python_and_compiled_in_numba():
    """Issue "Trust" item 2: ``rk4_step`` from Python refuses short arrays (it used to write
    past them) and takes the model; from numba code the same name compiles to the kernel and
    gives the same step."""
    import numba

    from dynsys.integration.steps import rk4_step

    model = lorenz()
    p = model.param_vector()
    y = np.array([1.0, 1.0, 1.0])
    k = np.zeros((5, 3))
    k[0] = model.compiled.eval_rhs(0.0, y, p)
    out = np.empty(3)
    rk4_step(model, 0.0, y, 0.01, p, k, out)
    ref = integrate(model, y, (0.0, 0.01), method="rk4", dt=0.01).y_final[0]
    np.testing.assert_array_equal(out, ref)
    for bad in (np.empty(2), np.empty((1, 3)), np.empty(3, dtype=np.float32)):
        with pytest.raises((ValueError, TypeError), match="y_out"):
            rk4_step(model, 0.0, y, 0.01, p, k, bad)
    with pytest.raises(ValueError, match="k must have shape"):
        rk4_step(model, 0.0, y, 0.01, p, np.zeros((4, 3)), out)
    with pytest.raises(TypeError, match="pass the Model"):
        rk4_step(model.compiled.rhs, 0.0, y, 0.01, p, k, out)

    @numba.njit
    def step_in_numba(f, y, p, k0):
        k = np.empty((5, y.size))
        k[0] = k0
        y_out = np.empty(y.size)
        rk4_step(f, 0.0, y, 0.01, p, k, y_out)
        return y_out

    np.testing.assert_array_equal(step_in_numba(model.compiled.rhs, y, p, k[0]), ref)


def test_spans_are_capped_up_front():
    """Issue "Trust" item 3: work is refused from the requested span before it starts."""
    from dynsys.core.limits import MAX_SPAN, LimitError
    from dynsys.integration.inputs import check_span

    model = lorenz()
    with pytest.raises(LimitError, match="MAX_SPAN"):
        integrate(model, [1.0, 1.0, 1.0], (0.0, 2 * MAX_SPAN), t_eval=[0.0])
    with pytest.raises(LimitError, match="MAX_STEPS"):
        integrate(model, [1.0, 1.0, 1.0], (0.0, 1.0), method="rk4", dt=1e-300, t_eval=[0.0])
    with pytest.raises(LimitError, match="transient iterations exceed"):
        iterate(dynsys.models.classic.henon_map(), [0.1, 0.1], 10, transient=10**15)
    assert check_span(10.0) == 10.0 and check_span(10.0, 0.01) == 10.0
