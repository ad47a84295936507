"""Acceptance: the paper's states at its parameter points (Tarama et al. 2014, figs. 2-6).

All runs use the reduced regular chart, 8 seeded ICs from ``IC_BOX``, a transient of 1000
time units and the default detection options.  Names come from
:func:`dynsys.studies.particle.naming.particle_state`.
"""

from __future__ import annotations

import numpy as np
import pytest

from dynsys.analysis.attractors.classification import Classification, classify
from dynsys.models.particle.reduced import reduced_particle
from dynsys.studies.particle.naming import IC_BOX, particle_state


def run(gamma: float, b3: float, n_ics: int = 8) -> Classification:
    return classify(reduced_particle(), {"gamma": gamma, "b3": b3}, n_ics=n_ics, seed=0,
                    ic_box=IC_BOX, namer=particle_state)


def test_revolution_I() -> None:
    c = run(1.0, 0.5)
    assert c.state == "revolution_I"
    # coexistence region of revolution I and II (the paper's fig. 1): both are stable foci
    assert set(c.states) <= {"revolution_I", "revolution_II"}
    rev = next(a for a in c.attractors if a.state == "revolution_I").attractor
    assert rev.equilibrium is not None and rev.equilibrium.stable


def test_quasi_periodic_I() -> None:
    c = run(1.0, 0.8)
    assert c.state == "quasi_periodic_I"
    qp = next(a for a in c.attractors if a.state == "quasi_periodic_I").attractor
    # a stable cycle of the reduced system: period ~4.9, multiplier near -1 (close to the flip)
    assert qp.orbit is not None and qp.orbit.stability == "stable"
    assert -1.0 < np.delete(qp.orbit.multipliers, qp.orbit.trivial).real.min() < -0.9


def test_period_doubled() -> None:
    c = run(1.0, 0.82)
    assert c.state == "period_doubled"
    pd = next(a for a in c.attractors if a.state == "period_doubled").attractor
    assert pd.period_k == 2 and pd.orbit is not None and pd.orbit.stability == "stable"
    # the period-1 parent has a Floquet multiplier through -1 and half the period (to 1e-3:
    # the parent is not the period-2 orbit traversed halfway, only close to it)
    assert pd.parent is not None and pd.parent.flip
    assert pd.parent.period == pytest.approx(pd.orbit.period / 2, rel=1e-2)


def test_chaotic() -> None:
    c = run(1.0, 0.844)
    assert c.state == "chaotic"
    ch = next(a for a in c.attractors if a.state == "chaotic").attractor
    lam, err = ch.lyapunov, ch.lyapunov_error
    assert err is not None and lam[0] > 3 * err[0] and lam[0] > 0.03
    # a flow: one exponent is zero within its error bar (the direction along the flow)
    assert abs(lam[1]) < max(3 * err[1], 5e-3)


def test_quasi_periodic_II_with_revolution_II() -> None:
    # seed 0: 5 of 8 ICs reach QP II (both mirror copies), 3 revolution II; with 16 ICs the
    # split is 8/8 (basin fractions 0.5 +- 0.125 each), so the largest basin is not decisive
    c = run(1.0, 0.9)
    assert c.state == "quasi_periodic_II"
    assert "revolution_II" in c.states
    assert c.basin("quasi_periodic_II") + c.basin("revolution_II") == pytest.approx(1.0)


def test_circular() -> None:
    c = run(3.0, 0.5)
    assert c.states and set(c.states) == {"circular"}


def test_motionless() -> None:
    assert set(run(-0.5, 0.1).states) == {"motionless"}


def test_spinning() -> None:
    # gamma < 0, b3 zeta > kappa: the deformation s^2 = (b3 zeta - kappa)/(b3 c2) survives
    c = run(-0.5, 0.5)
    assert set(c.states) == {"spinning"}
    eq = c.attractors[0].attractor.equilibrium
    assert eq is not None
    s = np.hypot(eq.point[0], eq.point[1])
    assert s == pytest.approx(np.sqrt((0.5 * 2 - 0.5) / (0.5 * 2)), abs=1e-9)
    assert abs(eq.point[3]) == pytest.approx(1.0, abs=1e-9)  # omega^2 = kappa / b3


def test_fixed_points_agree_with_the_closed_forms() -> None:
    # the classified states against dynsys.models.particle.states (SymPy closed forms); both
    # are exact up to Newton's tolerance 1e-10 -> 1e-8.  Mirror copies differ in the sign of
    # (Y, omega), so compare |Y| and |omega|.
    from dynsys.models.particle.states import circular_state, motionless_state, spinning_state

    circ = circular_state({"gamma": 3.0, "b3": 0.5})
    pt = run(3.0, 0.5).attractors[0].attractor.point
    np.testing.assert_allclose(np.abs(pt), np.abs(circ.chart), atol=1e-8)
    still = motionless_state({"gamma": -0.5, "b3": 0.1})
    pt = run(-0.5, 0.1).attractors[0].attractor.point
    np.testing.assert_allclose(np.abs(pt), np.abs(still.chart), atol=1e-8)
    spin = spinning_state({"gamma": -0.5, "b3": 0.5})
    pt = run(-0.5, 0.5).attractors[0].attractor.point
    assert np.hypot(pt[0], pt[1]) == pytest.approx(spin.s, abs=1e-8)
    assert abs(pt[3]) == pytest.approx(abs(spin.omega), abs=1e-8)


def test_slow_convergence_near_the_hopf_point() -> None:
    # at b3 = 0.6 revolution I is a focus with Re(lambda) = -0.010 (Hopf between 0.60 and
    # 0.62): after the transient the trajectories still spiral in, the detector must still
    # name the state (Newton refinement of a stable equilibrium), not report "unknown"
    c = run(1.0, 0.6)
    assert "unknown" not in c.states and c.state == "revolution_I"
    rev = next(a for a in c.attractors if a.state == "revolution_I").attractor
    assert rev.equilibrium is not None and -0.02 < rev.lyapunov[0] < 0


def test_summary_merges_mirror_copies() -> None:
    """The model is symmetric under (Y, ω) → (−Y, −ω) (mirror image: clockwise ↔
    counter-clockwise), so revolution I is found twice; the report shows it once with the
    summed basin, while ``attractors`` keeps both copies."""
    c = run(1.0, 0.5)
    copies = [a for a in c.attractors if a.state == "revolution_I"]
    assert len(copies) == 2
    pts = [a.attractor.point for a in copies]
    np.testing.assert_allclose(pts[0][[0, 2]], pts[1][[0, 2]], rtol=1e-8)  # X, v equal
    np.testing.assert_allclose(pts[0][[1, 3]], -pts[1][[1, 3]], rtol=1e-8)  # Y, ω mirrored
    line = next(ln for ln in c.summary().splitlines()[1:] if "revolution_I " in ln)
    assert "87.5%" in line and "2 symmetric copies" in line
