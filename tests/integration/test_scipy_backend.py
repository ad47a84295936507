"""The SciPy backend against the compiled engine: the same interface, results and statuses.

``backend="scipy"`` runs :func:`scipy.integrate.solve_ivp` (DOP853) and
:func:`scipy.optimize.root` on the model's NumPy callables, an implementation independent of
the compiled kernels (:mod:`dynsys.integration.scipy_drivers`).  Every tolerance below is
derived from the integration tolerance ``rtol`` (or from the statistics of the estimate) in
a comment, with the difference observed.  The SciPy path runs in Python, so spans are short
and few initial conditions are used.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from dynsys import (
    ODE,
    Hyperplane,
    ObservableCrossing,
    classify,
    find_equilibria,
    find_periodic_orbit,
    integrate,
    lyapunov_spectrum,
)
from dynsys.integration.steps import DIVERGED, LEFT_BOUND, MAX_STEPS, SUCCESS, TERMINAL_EVENT
from dynsys.integration.trajectory import Trajectory
from dynsys.models.classic import henon_map, lorenz, van_der_pol
from dynsys.models.particle.reduced import reduced_particle
from dynsys.studies.particle.naming import IC_BOX, particle_state

RTOL, ATOL = 1e-10, 1e-12
#: Period of the Van der Pol limit cycle at mu = 1 (reference value of the issue).
VDP_PERIOD = 6.663286859323
#: Largest Lorenz exponent at the classic parameters (Sprott, *Chaos and Time-Series
#: Analysis*, 2003: 0.9056), which sets the growth of the difference of two runs.
LORENZ_LAMBDA1 = 0.9056


def both(run, **kw):
    """``run(backend=...)`` on the compiled engine and on SciPy."""
    return run(backend="numba", **kw), run(backend="scipy", **kw)


# ------------------------------------------------------------------ integrate
@pytest.mark.parametrize(("model", "y0", "T", "growth"), [
    # chaotic: an error of rtol * |y| made early is amplified by up to exp(lambda_1 T)
    (lorenz(), [1.0, 1.0, 1.0], 5.0, math.exp(LORENZ_LAMBDA1 * 5.0)),
    # on (and towards) a stable limit cycle errors are not amplified, they accumulate along
    # the orbit as a phase drift: at most about T per unit time
    (van_der_pol(), [[2.0, 0.0], [0.1, 0.0]], 20.0, 20.0),
], ids=["lorenz", "van_der_pol"])
def test_trajectories_agree(model, y0, T, growth) -> None:
    te = np.linspace(0.0, T, 201)
    a, b = both(lambda **k: integrate(model, y0, (0.0, T), t_eval=te, rtol=RTOL, atol=ATOL,
                                      **k))
    assert isinstance(b, Trajectory) and b.y.shape == a.y.shape
    assert np.all(a.status == SUCCESS) and np.all(b.status == SUCCESS)
    assert a.meta["backend"] == "numba"
    assert b.meta["backend"] == "scipy" and b.meta["solver"] == "DOP853"
    scale = np.max(np.abs(a.y))
    # each run's global error is about rtol * |y| * growth; a factor 10 for the constants of
    # two different methods (DOPRI5 and DOP853).  Observed: 2e-8 (Lorenz), 3e-9 (VdP)
    assert np.max(np.abs(a.y - b.y)) <= 10 * RTOL * scale * growth
    assert not np.array_equal(a.y, b.y)  # two engines, not one run twice
    np.testing.assert_allclose(b.t_final, T)


def test_section_crossings_agree() -> None:
    model = van_der_pol()
    sec = Hyperplane("x", 0.0, direction=1)
    never = Hyperplane("x", 10.0)  # beyond the cycle's amplitude (about 2)
    a, b = both(lambda **k: integrate(model, [2.0, 0.0], (0.0, 30.0), t_eval=[],
                                      events=(sec, never), rtol=RTOL, atol=ATOL, **k))
    assert a.n_events[0, 0] == b.n_events[0, 0] == 4
    assert a.n_events[0, 1] == b.n_events[0, 1] == 0 and np.all(np.isnan(b.t_events[0, 1]))
    # a crossing time is off by the state error over the crossing speed |dx/dt| = |v| = 2.17
    # on the cycle at x = 0; the state error is below 10 * rtol * |y| * T (see above), 5e-8.
    # Observed 2e-10
    np.testing.assert_allclose(b.events()[0], a.events()[0], rtol=0, atol=5e-8 / 2)
    np.testing.assert_allclose(np.diff(b.events()[0])[1:], VDP_PERIOD, atol=1e-7)
    # the crossing states are on the section to the root finder's accuracy
    assert np.max(np.abs(b.events()[1][:, 0])) < 1e-10


def test_observable_crossings_agree() -> None:
    # an ObservableCrossing goes through the model's NumPy observables on SciPy
    model = reduced_particle()
    ev = ObservableCrossing("s", 0.3, direction=1)
    a, b = both(lambda **k: integrate(model, [0.1, 0.1, 0.5, 0.1], (0.0, 50.0),
                                      {"gamma": 1.0, "b3": 0.8}, t_eval=[], events=ev, **k))
    assert a.n_events[0, 0] == b.n_events[0, 0] > 0
    # default rtol 1e-9, a decaying transient (no chaos): crossing times to 1e4 rtol
    np.testing.assert_allclose(b.events()[0], a.events()[0], rtol=0, atol=1e-5)


@pytest.mark.parametrize(("kw", "status"), [
    ({"events": Hyperplane("z", 27.0, direction=-1, terminal=3)}, TERMINAL_EVENT),
    ({"bound": 15.0}, LEFT_BOUND),
    ({"max_steps": 50}, MAX_STEPS),
])
def test_statuses_agree(kw, status) -> None:
    te = np.linspace(0.0, 20.0, 101)
    a, b = both(lambda **k: integrate(lorenz(), [1.0, 1.0, 1.0], (0.0, 20.0), t_eval=te,
                                      **kw, **k))
    assert a.status[0] == b.status[0] == status
    assert b.message[0].split(" (at t")[0] == a.message[0].split(" (at t")[0]
    # samples after the stop are NaN, those before it are not
    assert np.all(np.isnan(b.y[0, te > b.t_final[0]]))
    assert np.all(np.isfinite(b.y[0, te <= b.t_final[0]]))
    if status == TERMINAL_EVENT:
        # the third downward crossing of z = 27 at t ~ 1.77 (no chaos amplification yet):
        # the same instant to 1e4 rtol (default 1e-9)
        np.testing.assert_allclose(b.t_final, a.t_final, atol=1e-5)
        assert b.y_final[0, 2] == pytest.approx(27.0)
    if status == MAX_STEPS:
        assert b.meta["n_accepted"] == [50]


def test_blow_up_is_diverged_on_both() -> None:
    # x' = x^2, x(0) = 1 blows up at t = 1: both stop there with DIVERGED
    model = ODE("blow-up", ["x"], ["x**2"])
    a, b = both(lambda **k: integrate(model, [1.0], (0.0, 2.0), t_eval=[0.0, 0.5, 1.5], **k))
    assert a.status[0] == b.status[0] == DIVERGED
    np.testing.assert_allclose([a.t_final[0], b.t_final[0]], 1.0, atol=1e-6)
    np.testing.assert_allclose(b.y[0, :2, 0], [1.0, 2.0], rtol=1e-8)
    assert np.isnan(b.y[0, 2, 0])


# ------------------------------------------------------------------- Lyapunov
def test_lyapunov_lorenz_agrees() -> None:
    model = lorenz()
    p = model.defaults
    a, b = both(lambda **k: lyapunov_spectrum(model, [1.0, 1.0, 1.0], T=200.0, transient=20.0,
                                              renorm=0.1, **k))
    assert b.meta["backend"] == "scipy" and b.meta["renorm"] == a.meta["renorm"] == 0.1
    assert a.status[0] == b.status[0] == SUCCESS
    # the runs decorrelate after ~25 time units (chaos amplifies their 1e-9 differences), so
    # they are independent estimates of the same exponents: their difference has the
    # standard error sqrt(e_a^2 + e_b^2) of the block estimates; 3 of those (observed:
    # |d lambda_1| = 0.023 against 3 * 0.035)
    combined = np.hypot(a.error[0], b.error[0])
    assert np.all(np.abs(a.exponents[0] - b.exponents[0]) <= 3 * combined)
    assert a.exponents[0, 0] > 0.8 and b.exponents[0, 0] > 0.8
    # the sum rule holds on every finite-time estimate: sum lambda_i = tr J = -(s + 1 + b),
    # up to the integration and QR round-off (observed 2e-9)
    div = -(p["sigma"] + 1.0 + p["beta"])
    for res in (a, b):
        assert res.exponents[0].sum() == pytest.approx(div, abs=1e-3)
        assert res.trace_average[0] == pytest.approx(div, abs=1e-9)


# -------------------------------------------------- equilibria, periodic orbits
def test_equilibria_agree() -> None:
    model = lorenz()
    box = [(-20.0, 20.0), (-20.0, 20.0), (0.0, 40.0)]
    a, b = both(lambda **k: find_equilibria(model, box=box, **k))
    assert b.meta["backend"] == "scipy" and b.n_seeds == a.n_seeds == 64
    p = model.defaults
    r = math.sqrt(p["beta"] * (p["rho"] - 1.0))
    exact = np.array([[-r, -r, p["rho"] - 1.0], [0.0, 0.0, 0.0], [r, r, p["rho"] - 1.0]])
    for res in (a, b):
        pts = np.array(sorted((e.point for e in res.equilibria), key=lambda q: q[0]))
        # a verified root has |f| <= tol = 1e-10 and J is well conditioned at these points
        # (eigenvalues of modulus >= 2.67), so the point is within ~1e-10 of the exact one
        np.testing.assert_allclose(pts, exact, atol=1e-9)
        assert [e.type for e in res.equilibria] == ["saddle"] * 3


def test_periodic_orbit_agrees() -> None:
    model = van_der_pol()
    a, b = both(lambda **k: find_periodic_orbit(model, [2.0, 0.0], **k))
    assert a.success and b.success and b.meta["backend"] == "scipy"
    # shooting to |G| <= tol = 1e-9 with rtol = 1e-11: the period to ~1e-9; 1e-6 required
    assert a.period == pytest.approx(VDP_PERIOD, abs=1e-6)
    assert b.period == pytest.approx(VDP_PERIOD, abs=1e-6)
    # the non-trivial Floquet multiplier exp(-1.0614 T) ~ 8.6e-4, to the monodromy's accuracy
    np.testing.assert_allclose(np.abs(b.multipliers), np.abs(a.multipliers), atol=1e-8)
    assert b.stability == a.stability == "stable"


# ------------------------------------------------------------- classification
def particle(gamma: float, b3: float, **kw):
    return lambda backend: classify(reduced_particle(), {"gamma": gamma, "b3": b3},
                                    ic_box=IC_BOX, namer=particle_state, seed=0,
                                    backend=backend, **kw)


@pytest.mark.parametrize(("gamma", "b3", "n_ics", "transient", "state"), [
    # 3 ICs: seed 0 reaches revolution II once and revolution I twice (the coexistence
    # region of the paper's fig. 1); both stable foci collapse well within 200 time units
    (1.0, 0.5, 3, 200.0, "revolution_I"),
    (3.0, 0.5, 3, 100.0, "circular"),
])
def test_classify_equilibrium_states_agree(gamma, b3, n_ics, transient, state) -> None:
    a, b = both(particle(gamma, b3, n_ics=n_ics, transient=transient))
    assert a.state == b.state == state
    assert a.states == b.states
    assert b.meta["backend"] == "scipy" and a.meta["backend"] == "numba"
    for ra, rb in zip(a.attractors, b.attractors):
        assert ra.ics == rb.ics
        # Newton / hybrj to |f| <= 1e-10 at a stable focus: the same point to 1e-8
        np.testing.assert_allclose(rb.attractor.point, ra.attractor.point, atol=1e-8)


def test_classify_quasi_periodic_I_agrees() -> None:
    # the paper's settings (8 ICs, transient 1000) on the compiled engine pick the ICs that
    # reach the QP I cycle; both engines then classify two of them (both mirror copies)
    ref = particle(1.0, 0.8, n_ics=8)("numba")
    assert ref.state == "quasi_periodic_I"
    ics = [r.ics[0] for r in ref.attractors if r.state == "quasi_periodic_I"]
    assert len(ics) == 2
    x0 = ref.initial_conditions[ics]
    a, b = both(lambda **k: classify(reduced_particle(), {"gamma": 1.0, "b3": 0.8}, ics=x0,
                                     namer=particle_state, **k))
    assert a.states == b.states == ("quasi_periodic_I",) * len(a.attractors)
    for ra, rb in zip(a.attractors, b.attractors):
        oa, ob = ra.attractor.orbit, rb.attractor.orbit
        assert oa is not None and ob is not None and ob.stability == "stable"
        # detection shoots to |G| <= 1e-7 with rtol = 1e-10 on both engines: the periods
        # agree to far better than the bound 1e-4 (observed 2e-11)
        assert ob.period == pytest.approx(oa.period, abs=1e-4)
        np.testing.assert_allclose(np.sort(np.abs(ob.multipliers)),
                                   np.sort(np.abs(oa.multipliers)), atol=1e-6)


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize("call", [
    lambda b: integrate(van_der_pol(), [1.0, 0.0], (0.0, 1.0), backend=b),
    lambda b: lyapunov_spectrum(van_der_pol(), [1.0, 0.0], T=1.0, backend=b),
    lambda b: find_equilibria(van_der_pol(), backend=b),
    lambda b: find_periodic_orbit(van_der_pol(), [2.0, 0.0], backend=b),
    lambda b: classify(van_der_pol(), n_ics=1, transient=1.0, backend=b),
])
@pytest.mark.parametrize("backend", ["cuda", "SciPy", None, 1])
def test_unknown_backend_is_refused(call, backend) -> None:
    with pytest.raises(ValueError, match="unknown backend .*choose one of numba, scipy"):
        call(backend)


def test_maps_have_no_scipy_backend() -> None:
    model = henon_map()
    with pytest.raises(ValueError, match="is a map, use backend='numba'"):
        lyapunov_spectrum(model, [0.1, 0.1], T=10, backend="scipy")
    with pytest.raises(ValueError, match="is a map, use backend='numba'"):
        classify(model, n_ics=1, transient=1, backend="scipy")
    # root finding does not care: the fixed points of the Henon map on SciPy too
    a, b = both(lambda **k: find_equilibria(model, **k))
    np.testing.assert_allclose(sorted(e.point[0] for e in b.equilibria),
                               sorted(e.point[0] for e in a.equilibria), atol=1e-9)


# ------------------------------------------------------------------ command line
def _cli(*args: str):
    from click.testing import CliRunner

    from dynsys.cli.main import main

    return CliRunner().invoke(main, list(args))


def _cli_both(*args: str) -> tuple[dict, dict]:
    """The ``--json`` output of ``dynsys ARGS --backend numba`` and ``--backend scipy``."""
    import json

    out = []
    for backend in ("numba", "scipy"):
        res = _cli(*args, "--backend", backend, "--json")
        assert res.exit_code == 0, res.output
        out.append(json.loads(res.output))
        assert out[-1]["meta"]["backend"] == backend
    return out[0], out[1]


def test_cli_backends_are_the_library_backends() -> None:
    from dynsys.cli.models import BACKENDS as CLI_BACKENDS
    from dynsys.integration.inputs import BACKENDS

    assert CLI_BACKENDS == BACKENDS


def test_cli_lyapunov_agrees_on_both_backends() -> None:
    """``dynsys lyapunov van_der_pol --backend numba|scipy``: the same finite-time spectrum.

    The limit cycle is stable, so the two integrations (DOPRI5 and DOP853 at rtol = 1e-9) stay
    within ~rtol of each other instead of diverging as on a chaotic attractor, and the two
    estimates of ``sum ln R_ii / T`` differ by ~rtol / T: 1e-7 allows 100 times that
    (observed 1.1e-10).  ``<tr J>`` is the same integral of the same trajectory (observed
    1.9e-11)."""
    a, b = _cli_both("lyapunov", "van_der_pol", "--T", "50", "--transient", "20")
    np.testing.assert_allclose(b["exponents"], a["exponents"], atol=1e-7)
    assert b["trace_average"] == pytest.approx(a["trace_average"], abs=1e-7)
    # a limit cycle: one exponent near 0 (finite T: within its error bar), one negative
    assert abs(a["exponents"][0]) < 3 * a["error"][0] and a["exponents"][1] < -0.5


def test_cli_classify_agrees_on_both_backends() -> None:
    """``dynsys classify van_der_pol --backend numba|scipy``: the same state name and basin,
    the period within 1e-8 of each other and of the reference 6.663286859323 (shooting to
    tol = 1e-10 on integrations at rtol = 1e-9: the period carries ~rtol * T = 7e-9; observed
    6.8e-10 apart), the non-trivial multiplier within 1e-8 (observed 8e-13), the non-zero
    exponent within 1e-6 (a finite-time estimate on the same stable cycle; observed 3.5e-11).
    """
    ra, rb = _cli_both("classify", "van_der_pol", "--ics", "2", "--transient", "50")
    a, b = ra["attractors"], rb["attractors"]
    assert [x["state"] for x in a] == [x["state"] for x in b] == ["periodic_1"]
    assert ra["state"] == rb["state"] == "periodic_1"
    assert a[0]["basin_fraction"] == b[0]["basin_fraction"] == 1.0
    for x in (a[0], b[0]):
        assert x["orbit"]["period"] == pytest.approx(VDP_PERIOD, abs=1e-8)
    assert b[0]["orbit"]["period"] == pytest.approx(a[0]["orbit"]["period"], abs=1e-8)
    assert min(b[0]["orbit"]["multipliers"]) == pytest.approx(min(a[0]["orbit"]["multipliers"]),
                                                             abs=1e-8)
    np.testing.assert_allclose(b[0]["lyapunov"], a[0]["lyapunov"], atol=1e-6)


@pytest.mark.parametrize("args", [
    ("lyapunov", "lorenz", "--backend", "cuda"),
    ("classify", "lorenz", "--backend", "SciPy"),
    ("lyapunov", "henon_map", "--backend", "scipy"),  # maps: no SciPy map integrator
    ("classify", "henon_map", "--backend", "scipy"),
])
def test_cli_bad_backend_is_one_line_exit_2(args) -> None:
    res = _cli(*args)
    errors = [line for line in res.output.splitlines() if line.startswith("Error:")]
    assert res.exit_code == 2 and len(errors) == 1, res.output
    assert "Traceback" not in res.output
    if "henon_map" in args:
        assert "is a map, use backend='numba'" in errors[0]
    else:
        assert "is not one of 'numba', 'scipy'" in errors[0]
