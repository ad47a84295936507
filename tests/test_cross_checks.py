r"""Cross-checks of independent methods on the paper's spinning particle (γ = 1, along b₃).

The catalogue ``particle`` (rotation-reduced regular chart, states ``X, Y, v, omega``,
Tarama, Itino, Menzel & Ohta, Eur. Phys. J. Special Topics 223 (2014), arXiv:1309.5438) is
studied along :math:`b_3` at :math:`\gamma = 1` by four methods that share only the model:

* continuation of equilibria (:func:`dynsys.analysis.continuation.equilibria.continue_equilibrium`:
  pseudo-arclength, test functions, Kuznetsov's first Lyapunov coefficient),
* continuation of cycles (:func:`dynsys.analysis.continuation.cycles.continue_cycle`: multiple
shooting,
  periodic-QR Floquet multipliers, period-doubling test function, branch switching),
* the orbit diagram of a Poincaré map
(:func:`dynsys.analysis.attractors.orbit_diagram.orbit_diagram`:
  brute-force iteration, detected periods, bisection on the period, then Newton on
  :math:`F^m(x) = x,\ \det(DF^m + I) = 0`),
* simulation and classification (:func:`dynsys.studies.particle.diagram.classify_particle`,
  plain :func:`dynsys.integration.drivers.integrate`).

Checked: (1) the first period doubling of the quasi-periodic I cycle (issue 9's acceptance:
"the cycle born at that Hopf point, continued in b3, reaches the first period doubling the
orbit diagram shows"), with its state, return time and the multipliers behind the orbit
diagram's :math:`\lambda_1`; (2) the saddle-node (revolution II born) and the supercritical
Hopf point (revolution I → quasi-periodic I) against simulation, including the
:math:`\sqrt{b_3 - b_{3,H}}` amplitude law predicted from :math:`\ell_1`; (3) the period
doubling cascade 1 → 2 → 4 → 8 → 16 and its Feigenbaum ratios, by both methods.

Symmetry used: the reduced equations are invariant under
:math:`(X, Y, v, \omega) \mapsto (X, -Y, v, -\omega)` (Y and ω enter the X, v equations only
as :math:`Y^2, Y\omega, \omega^2`), so every cycle has a mirror copy with the same
bifurcation values; the orbit diagram below runs on one copy, the continuation on the other.
"""

from __future__ import annotations

import numpy as np
import pytest

from dynsys.analysis.attractors.orbit_diagram import orbit_diagram
from dynsys.analysis.continuation.curve import ArclengthOptions
from dynsys.analysis.continuation.cycles import continue_cycle
from dynsys.analysis.continuation.equilibria import continue_equilibrium
from dynsys.analysis.orbits.equilibria import newton_batch
from dynsys.analysis.orbits.poincare import PoincareMap
from dynsys.integration.drivers import integrate
from dynsys.integration.events import Hyperplane
from dynsys.studies.particle.diagram import classify_particle

GAMMA = {"gamma": 1.0}
#: Values from notes/issue-9-equilibria.md and notes/issue-9-cycles.md.
B3_SN, B3_H, B3_PD = 0.4753120, 0.6102126, 0.803206
#: Seeds at b3 = 0.5: revolution I (issue-3 notes) and the stable revolution II node
#: (continuation converges there to (-1/2, -1/sqrt 2, sqrt 3/2, -1/sqrt 2)).
X0_REV_I = [0.0, -0.47, 1.0, 1.25]
X0_REV_II = [-0.50, -0.70, 0.87, -0.71]
#: Poincaré section for the orbit diagrams: X = 0.23 upwards, through the middle of the
#: quasi-periodic I cycle of the (Y > 0, omega < 0) copy at b3 = 0.8 (X in [-0.07, 0.47]
#: there); the catalogue's initial state lies in that copy's basin.
SECTION = Hyperplane("X", 0.23, direction=1)
#: Tight continuation options (the default newton_tol is 1e-9).
TIGHT = ArclengthOptions(ds=0.01, ds_max=0.2, newton_tol=1e-12, newton_max_iter=20,
                         max_points=500)


def mirror(x: np.ndarray) -> np.ndarray:
    """(X, Y, v, omega) -> (X, -Y, v, -omega), the symmetry of the reduced equations."""
    return np.asarray(x, dtype=float) * np.array([1.0, -1.0, 1.0, -1.0])


# ------------------------------------------------------------------ fixtures
@pytest.fixture(scope="module")
def model():
    from dynsys.models.classic import particle

    return particle()


@pytest.fixture(scope="module")
def hopf(model):
    eq = continue_equilibrium(model, "b3", 0.9, params=GAMMA, x0=X0_REV_I)
    (hp,) = eq.points_of("hopf")
    return hp


def _cascade(model, hopf, options):
    """The four period doublings 1->2, 2->4, 4->8, 8->16 by continuation and switching."""
    b = continue_cycle(model, hopf, "b3", 0.9, options=options)
    pds = [b.points_of("period_doubling")[0]]
    for _ in range(3):
        b = continue_cycle(model, pds[-1], "b3", 0.9, options=options)
        assert b.success
        pds.append(b.points_of("period_doubling")[0])
    return pds


@pytest.fixture(scope="module")
def cascade(model, hopf):
    return _cascade(model, hopf, None)


@pytest.fixture(scope="module")
def cascade_tight(model, hopf):
    return _cascade(model, hopf, TIGHT)


@pytest.fixture(scope="module")
def y0(model):
    return np.asarray(model.metadata["reference"]["initial_state"], dtype=float)


@pytest.fixture(scope="module")
def od_first(model, y0):
    """A narrow orbit diagram around the first period doubling (9 values, step 0.002)."""
    return orbit_diagram(model, "b3", np.linspace(0.795, 0.811, 9), y0, params=GAMMA,
                         section=SECTION, n_transient=500, n_keep=200)


@pytest.fixture(scope="module")
def od_cascade(model, y0):
    """The cascade after the first doubling, uniform step 5e-4 (smaller than the gap
    PD4 - PD3 = 1.08e-3 from continuation) up to the chaos at 0.8375."""
    return orbit_diagram(model, "b3", np.linspace(0.8285, 0.8375, 19), y0, params=GAMMA,
                         section=SECTION, n_transient=500, n_keep=200)


# -------------------------------------------------- 1. the first period doubling
def test_first_period_doubling_orbit_diagram_vs_continuation(od_first, cascade):
    """Issue 9's acceptance: the cycle born at the Hopf point reaches the period doubling
    the orbit diagram shows.

    Tolerance 2e-9: both sides solve "Floquet multiplier = -1" with integrations at
    rtol 1e-10 (tightening either to 1e-12 moves its value by < 2e-12, measured); the orbit
    diagram's Newton stops at a relative step < 1e-11, and the continuation's corrector at
    ||H||_inf <= newton_tol = 1e-9 (default), which bounds its PD value's error at the
    1e-9 level (measured shifts on tightening newton_tol to 1e-12: 3.0e-11, 1e-15, 8.5e-10,
    7e-12 for the four doublings; the tightened values then agree with the orbit diagram's
    to < 1e-12, next test)."""
    (pd,) = od_first.period_doublings()
    assert (pd.period_before, pd.period_after, pd.method) == (1, 2, "multiplier")
    assert pd.bracket[0] < pd.value < pd.bracket[1]
    assert list(od_first.period[:4]) == [1] * 4 and list(od_first.period[-4:]) == [2] * 4
    assert cascade[0].param == pytest.approx(B3_PD, abs=1e-6)
    assert pd.value == pytest.approx(cascade[0].param, abs=2e-9)


def test_period_doubling_agreement_tightens_with_newton_tol(od_first, od_cascade,
                                                            cascade_tight):
    """With the continuation's newton_tol = 1e-12 all four doublings agree with the orbit
    diagram's to 3e-11 (measured <= 9.2e-13): the orbit diagram's Newton stops at a
    relative step 1e-11 (x (1 + |z|) <= 2.1, so <= 2.1e-11), the integration error of
    either side is < 2e-12 (measured by tightening rtol to 1e-12).  A disagreement that did
    not shrink with the tolerance would be a bias of one method."""
    od = [b.value for b in (*od_first.period_doublings(), *od_cascade.period_doublings())]
    assert len(od) == 4
    assert od == pytest.approx([sp.param for sp in cascade_tight], abs=3e-11)


def test_period_doubling_state_and_return_time(model, od_first, cascade):
    """The orbit diagram's flip point (on the section X = 0.23 of the Y > 0 copy) is the
    mirror image of the continuation's PD cycle crossing that section, and the Poincaré
    return time there is the continued period 4.9155.

    Tolerances: state 1e-7 (the continuation's cycle is corrected to ||H|| <= 1e-9 and the
    flip points differ by < 2e-9 in b3; the state of the period-1 orbit moves with b3 by
    dx/db3 = O(10) near a flip, and transport to the section amplifies by the monodromy's
    norm, O(1)); period 1e-8 (event location on the interpolant plus rtol 1e-10)."""
    (pd,) = od_first.period_doublings()
    sp = cascade[0]
    pm = PoincareMap(model, SECTION, sp.params)
    ret = pm.crossings(mirror(sp.state)[None, :], 3)
    assert int(ret.count[0]) == 3
    np.testing.assert_allclose(ret.y[0, 0], np.asarray(pd.state), atol=1e-7)
    np.testing.assert_allclose(np.diff(ret.t[0]), sp.data["period"], atol=1e-8)


def test_orbit_diagram_exponent_is_the_floquet_multiplier(model, hopf, od_first, cascade):
    """The orbit diagram's lambda_1 (per return) on a period-1 orbit is ln|mu| of the
    continued cycle's leading non-trivial Floquet multiplier, on a period-2 orbit half the
    log of the doubled cycle's (two returns per period).

    Tolerance ln(10)/200 = 0.0115: lambda_1 is a finite-time average over n_keep = 200
    returns from an arbitrary initial vector; its error is at most |ln c|/200 for an
    initial projection c >= 0.1 on the leading direction (the next multiplier ratio is
    1e-4, so alignment is immediate)."""
    def leading(branch):
        mu = np.asarray(branch.eigenvalues[-1])
        mu = mu[np.argsort(np.abs(mu - 1.0))][1:]  # drop the trivial multiplier
        return mu[np.argmax(np.abs(mu))]

    i1 = 1  # b3 = 0.797, period 1
    b1 = continue_cycle(model, hopf, "b3", float(od_first.values[i1]))
    assert b1.param_values[-1] == od_first.values[i1] and od_first.period[i1] == 1
    mu1 = leading(b1)
    assert -1.0 < mu1.real < -0.9 and abs(mu1.imag) < 1e-12
    assert od_first.lyapunov[i1] == pytest.approx(np.log(abs(mu1)), abs=0.0115)
    i2 = 7  # b3 = 0.809, period 2
    b2 = continue_cycle(model, cascade[0], "b3", float(od_first.values[i2]))
    assert b2.param_values[-1] == od_first.values[i2] and od_first.period[i2] == 2
    mu2 = leading(b2)
    assert od_first.lyapunov[i2] == pytest.approx(0.5 * np.log(abs(mu2)), abs=0.0115)


# ------------------------------------- 2. the saddle-node and the Hopf point vs simulation
@pytest.fixture(scope="module")
def fold(model):
    br = continue_equilibrium(model, "b3", 0.4, start=0.5, params=GAMMA, x0=X0_REV_II)
    (sp,) = br.points_of("fold")
    return sp


def test_saddle_node_revolution_II_born(model, fold):
    """Continuation: revolution II (omega*Y > 0) is born in a saddle-node at b3 = 0.4753120.
    Simulation (16 seeded ICs from the paper's box): absent 2e-3 below, present 2e-3 above,
    and the simulated equilibrium (Newton-refined by the detector) is the continued stable
    branch point at the same b3, to 1e-8 (both are Newton roots of f = 0 at residual
    <= 1e-10; near the fold the smallest eigenvalue is 0.06, so the root error is
    <= 1e-10 / 0.06 ~ 2e-9)."""
    assert fold.param == pytest.approx(B3_SN, abs=1e-7)
    below = classify_particle({**GAMMA, "b3": fold.param - 2e-3}, n_ics=16)
    above = classify_particle({**GAMMA, "b3": fold.param + 2e-3}, n_ics=16)
    assert "revolution_II" not in below.states and "revolution_I" in below.states
    assert "revolution_II" in above.states and "revolution_I" in above.states
    rev2 = next(a.attractor for a in above.attractors if a.state == "revolution_II")
    br = continue_equilibrium(model, "b3", fold.param + 2e-3, start=0.5, params=GAMMA,
                              x0=X0_REV_II)
    assert br.param_values[-1] == fold.param + 2e-3 and br.stable[-1]
    x = br.states[-1]
    x = x if np.sign(x[1]) == np.sign(rev2.point[1]) else mirror(x)
    np.testing.assert_allclose(rev2.point, x, atol=1e-8)


def test_saddle_node_located_from_simulation_alone(fold):
    r"""The fold located from the simulated revolution II states alone: near a saddle-node
    the parameter is a regular function of the critical eigenvalue with no linear term,
    :math:`b_3 = b_{SN} + a\lambda^2 + c\lambda^3 + e\lambda^4 + \dots` (the branch is
    regular in arclength s, :math:`\lambda \propto s`, :math:`b_3 - b_{SN} \propto s^2`).
    The slowest eigenvalue of the detected equilibrium at 4 values above the fold, fitted
    with 3 and with 4 terms, gives b_SN; the 4-term value must agree with continuation's
    to within the a-posteriori error estimate |b(3 terms) - b(4 terms)| (measured:
    4.2e-6; the 4-term value is 8e-8 off)."""
    deltas = np.array([1e-3, 2e-3, 4e-3, 8e-3])
    lam = []
    for d in deltas:
        c = classify_particle({**GAMMA, "b3": fold.param + d}, n_ics=16)
        eq = next(a.attractor.equilibrium for a in c.attractors if a.state == "revolution_II")
        ev = np.asarray(eq.eigenvalues)
        lam.append(ev[np.argmax(ev.real)].real)
    lam = np.array(lam)
    b = fold.param + deltas
    assert np.all(lam < 0) and np.allclose(lam**2 / deltas, lam[0] ** 2 / deltas[0], rtol=0.1)
    b3_terms = np.linalg.solve(np.c_[np.ones(3), lam[:3] ** 2, lam[:3] ** 3], b[:3])[0]
    b4_terms = np.linalg.solve(np.c_[np.ones(4), lam**2, lam**3, lam**4], b)[0]
    assert abs(b4_terms - fold.param) < abs(b3_terms - b4_terms) < 1e-5


def _hopf_prediction(model, hopf):
    """(d Re lambda / d b3, omega, l1, |q_X|) at the Hopf point, for the normal-form radius.

    MatCont/Kuznetsov normalisation: x = x_H + 2 Re(z q), <q, q> = 1, and
    dz/dt = (d delta + i omega) z + omega l1 |z|^2 z (Re c1 = omega l1), so the stable
    cycle has |z|^2 = -d delta / (omega l1) and X oscillates with peak-to-peak amplitude
    A = 4 |q_X| |z| (Kuznetsov, Elements of Applied Bifurcation Theory, 3rd ed., sec. 3.5)."""
    p_h = model.param_vector(hopf.params)
    J = model.compiled.eval_jac(0.0, hopf.state, p_h)
    ev, V = np.linalg.eig(J)
    omega = hopf.data["frequency"]
    q = V[:, np.argmin(np.abs(ev - 1j * omega))]
    q = q / np.linalg.norm(q)

    def re_lambda(b3):  # Newton on f = 0 (equilibria.newton_batch), then eigenvalues
        p = model.param_vector({**GAMMA, "b3": b3})
        x, *_ = newton_batch(model, hopf.state[None, :], p)
        return np.max(np.linalg.eigvals(model.compiled.eval_jac(0.0, x[0], p)).real)

    h = 1e-4
    d = (re_lambda(hopf.param + h) - re_lambda(hopf.param - h)) / (2 * h)
    return d, omega, hopf.data["first_lyapunov"], abs(q[0])


def test_hopf_revolution_I_to_quasi_periodic_I(model, hopf):
    """Continuation: revolution I loses stability at b3 = 0.6102126, supercritical.
    Simulation: revolution I (and no QP I) 0.01 below, quasi_periodic_I (and no revolution
    I) 0.01 above; there the simulated cycle (the classifier's samples) has the continued
    cycle's X amplitude and period.

    Tolerances: amplitude rel 2e-4 — continue_cycle's amplitude is max - min over 201
    samples per period, each extremum missed by at most (A/2)(pi/200)^2/2, i.e. a bias
    <= 1.2e-4 A, plus the classifier's sampling bias (A/2)(omega dt/2)^2/2 per extremum
    (dt = 0.05 its sample spacing: 5.7e-4 A; measured agreement 9e-8, the samples cover many
    periods); period 1e-8 relative (the continuation's multiple shooting vs the detector's
    single shooting from the simulated orbit, both at rtol 1e-10; measured 1.5e-10)."""
    assert hopf.param == pytest.approx(B3_H, abs=1e-7)
    assert hopf.data["first_lyapunov"] < 0 and hopf.data["criticality"] == "supercritical"
    below = classify_particle({**GAMMA, "b3": hopf.param - 0.01})
    above = classify_particle({**GAMMA, "b3": hopf.param + 0.01})
    assert "revolution_I" in below.states and "quasi_periodic_I" not in below.states
    assert "quasi_periodic_I" in above.states and "revolution_I" not in above.states
    b = continue_cycle(model, hopf, "b3", hopf.param + 0.01)
    assert b.param_values[-1] == hopf.param + 0.01 and b.stable[-1]
    qp = next(a.attractor for a in above.attractors if a.state == "quasi_periodic_I")
    amp_sim = float(np.ptp(qp.samples[:, 0]))
    omega = 2 * np.pi / b.period[-1]
    rel = 1.25e-4 + (omega * qp.sample_dt / 2) ** 2 / 2
    assert amp_sim == pytest.approx(b.amplitude[-1], rel=rel)
    assert qp.orbit.period == pytest.approx(b.period[-1], rel=1e-8)


def test_hopf_amplitude_square_root_law(model, hopf):
    r"""Simulated cycle amplitudes at b3 = b_H + delta, delta = 0.00125 ... 0.01 (doubling),
    against the normal form with continuation's l1: A = 4|q_X| sqrt(-d delta / (omega l1)).

    * A / A_pred = 1 + O(delta): measured 0.9985 ... 0.9879 (the O(delta) slope -1.2), so
      |A/A_pred - 1| <= 2 delta (a wrong l1 or d would give a constant offset).
    * The simulated Hopf point and slope: delta is a regular function of A^2 with no
      constant term at the Hopf point, b3 = b_H + alpha A^2 + beta A^4 + ..., fitted through
      the four points with 4 terms.  It must agree with continuation's b_H and with the
      predicted slope 1/alpha = 16 |q_X|^2 d / (omega |l1|) to within the a-posteriori error
      estimate (the change from the 3-term fit on the three smallest delta; measured:
      b_H 3e-9 vs estimate 1.2e-7, slope 5e-6 vs 1.6e-4; the 3-term errors scale as
      delta_max^2, x4 per doubling, as a truncated series should).
    * The continued cycles' amplitudes at the same points agree with the simulated ones
      to the 1.2e-4 sampling bias of continue_cycle's amplitude (see above).

    Simulation: integrate from the (unstable) equilibrium plus A_pred/2 in X, rtol 1e-11,
    for 8000 time units (radial contraction 2 d delta >= 0.0024: e^{-19}), X sampled every
    1e-3 over the last 20 time units (extremum bias 1e-7 A)."""
    d, omega, l1, qx = _hopf_prediction(model, hopf)
    assert d > 0
    deltas = np.array([0.00125, 0.0025, 0.005, 0.01])
    pred = 4 * qx * np.sqrt(-d * deltas / (omega * l1))
    amp = []
    for delta, a0 in zip(deltas, pred):
        p = model.param_vector({**GAMMA, "b3": hopf.param + delta})
        x, *_ = newton_batch(model, hopf.state[None, :], p)
        tr = integrate(model, x[0] + [a0 / 2, 0.0, 0.0, 0.0], (0.0, 8000.0), p,
                       t_eval=np.linspace(7980.0, 8000.0, 20001), rtol=1e-11, atol=1e-13)
        amp.append(float(np.ptp(tr.y[0, :, 0])))
        # amplitude=0.005: the default start (r = 0.02, b3 = b_H + 1.4e-3) lies beyond the
        # smallest stop (see test_cycle_from_hopf_with_stop_before_the_first_cycle)
        cyc = continue_cycle(model, hopf, "b3", hopf.param + delta, amplitude=0.005)
        assert cyc.param_values[-1] == hopf.param + delta
        assert cyc.amplitude[-1] == pytest.approx(amp[-1], rel=1.25e-4)
    amp = np.array(amp)
    assert np.all(np.abs(amp / pred - 1) <= 2 * deltas)
    a2, b3 = amp**2, hopf.param + deltas
    b_h3, alpha3, _ = np.linalg.solve(np.c_[np.ones(3), a2[:3], a2[:3] ** 2], b3[:3])
    b_h4, alpha4, *_ = np.linalg.solve(np.c_[np.ones(4), a2, a2**2, a2**3], b3)
    s_pred = 16 * qx**2 * d / (omega * abs(l1))
    assert abs(b_h4 - hopf.param) <= abs(b_h3 - b_h4) < 1e-6
    assert abs(1 / (alpha4 * s_pred) - 1) <= abs(alpha4 / alpha3 - 1) < 1e-3


def test_cycle_from_hopf_with_stop_before_the_first_cycle(model, hopf):
    """The default Hopf start (r = 1e-2 (1 + max|x_e|)) puts the first cycle at
    b3 = b_H + 1.4e-3.  A stop at b_H + 1.25e-3 must be reached (the start amplitude is
    shrunk until the first cycle lies before it; it once ran away from the stop to an
    artificial bound and reported success)."""
    stop = hopf.param + 1.25e-3
    b = continue_cycle(model, hopf, "b3", stop)
    assert b.success and b.param_values[-1] == stop
    assert np.all(np.diff(b.param_values) > 0)   # from the Hopf point toward the stop



# --------------------------------------------------------- 3. the cascade, Feigenbaum
def test_cascade_and_feigenbaum_ratios(od_first, od_cascade, cascade):
    """The orbit diagram resolves the doublings 2 -> 4, 4 -> 8 and 8 -> 16 as well (step
    5e-4 below the gaps); with the first from the narrow diagram, all four agree with
    continue_cycle's (default options) to 2e-9 (see the first test), the periods before
    each doubling are 1, 2, 4, 8 returns and the continued periods double; the Feigenbaum
    ratios (PD_{k+1} - PD_k)/(PD_{k+2} - PD_{k+1}) of both agree to the propagated
    tolerance.  Measured: 5.4083, 4.7287 (delta = 4.669).  The diagram's "chaos" onset
    (bisection on the detected period, max_period 32) lies after PD4 and no later than the
    accumulation point extrapolated geometrically with delta, and lambda_1 > 0 at 0.8375."""
    od = (*od_first.period_doublings(), *od_cascade.period_doublings())
    assert [b.period_before for b in od] == [1, 2, 4, 8]
    assert all(b.method == "multiplier" for b in od)
    v_od = np.array([b.value for b in od])
    v_c = np.array([sp.param for sp in cascade])
    np.testing.assert_allclose(v_od, v_c, rtol=0, atol=2e-9)
    periods = np.array([sp.data["period"] for sp in cascade])
    # 2 up to the drift of the underlying period with b3 (measured ratios 2.023, 2.003, 2.001;
    # the period-1 cycle's period is 4.9155 at PD1 and 4.9556 at b3 = 0.82, issue-3 notes)
    np.testing.assert_allclose(periods[1:] / periods[:-1], 2.0, rtol=0.025)

    def ratios(v):
        g = np.diff(v)
        return g[:-1] / g[1:]

    r_od, r_c = ratios(v_od), ratios(v_c)
    g = np.diff(v_c)
    # each value within 2e-9 of the other: |d ratio| <= ratio * (2 * 2e-9) * (1/g_k + 1/g_k+1)
    tol = r_c * 4e-9 * (1 / g[:-1] + 1 / g[1:])
    assert np.all(np.abs(r_od - r_c) <= tol)
    assert r_c == pytest.approx([5.408, 4.729], abs=2e-3)
    (chaos,) = [b for b in od_cascade.bifurcations if b.kind == "chaos"]
    b_inf = v_c[-1] + g[-1] / (4.669 - 1)
    assert v_c[-1] < chaos.value <= b_inf
    assert od_cascade.lyapunov[-1] > 0.05 and od_cascade.period[-1] == 0


@pytest.mark.slow
def test_uniform_orbit_diagram_over_the_whole_cascade(model, y0, cascade_tight):
    """One uniform orbit diagram (76 values, step 5e-4) over [0.80, 0.8375], on another
    section (omega = -1.17 downwards, through the middle of the cycle's omega range): the four
    doublings, to the tight continuation's values within 3e-11 (as above; the section does
    not enter the flip condition)."""
    sec = Hyperplane("omega", -1.17, direction=-1)
    od = orbit_diagram(model, "b3", np.linspace(0.80, 0.8375, 76), y0, params=GAMMA,
                       section=sec, n_transient=500, n_keep=200)
    pds = od.period_doublings()
    assert [b.period_before for b in pds] == [1, 2, 4, 8]
    assert [b.value for b in pds] == pytest.approx([sp.param for sp in cascade_tight],
                                                   abs=3e-11)
