"""Real-space reconstruction and drawing of particle trajectories."""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from dynsys.core.validate import ModelError
from dynsys.models.particle import (
    circular_state,
    plot_trajectory,
    realspace_trajectory,
    reduced_particle,
    spinning_particle,
    to_cartesian,
)

matplotlib.use("Agg")
TIGHT = {"method": "DOP853", "rtol": 1e-12, "atol": 1e-12}


def _run(model, y0, params, t):
    sol = solve_ivp(model.numpy_rhs(params), (t[0], t[-1]), y0, t_eval=t, **TIGHT)
    return realspace_trajectory(model, t, sol.y.T)


def test_chart_and_cartesian_give_the_same_realspace_trajectory() -> None:
    """Revolution I (gamma = 1, b3 = 0.5): r(t), phi(t), theta(t), s(t) agree to 1e-8
    (both integrations at 1e-12; see test_particle_reduced for the error budget)."""
    t = np.linspace(0.0, 60.0, 1201)
    chart = reduced_particle(with_phase=True, position=True)
    y0 = np.array([0.3, -0.2, 0.5, 0.8, 0.4, 1.0, -2.0])
    a = _run(chart, y0, {}, t)
    b = _run(spinning_particle(), to_cartesian(y0), {}, t)
    for name in ("x", "y", "phi", "theta", "s", "v"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-8, err_msg=name)
    polar = reduced_particle("polar", with_phase=True, position=True)
    c = _run(polar, np.array([np.hypot(0.3, 0.2), 0.5 * np.arctan2(-0.2, 0.3), 0.8, 0.5, 0.4,
                              1.0, -2.0]), {}, t)
    np.testing.assert_allclose(c.x, a.x, atol=1e-8)
    np.testing.assert_allclose(c.theta, a.theta, atol=1e-8)


def test_circular_state_draws_a_circle_of_the_closed_form_radius() -> None:
    """Started on the circular state (gamma = 3), the centre of mass stays on a circle of radius
    v/phi_dot (closed form) to 1e-8 and the long axis turns with the velocity."""
    st = circular_state(gamma=3.0)
    t = np.linspace(0.0, 30.0, 601)
    traj = _run(reduced_particle(with_phase=True, position=True),
                np.concatenate([st.chart, [0.0, 0.0, 0.0]]), {"gamma": 3.0}, t)
    centre = np.array([0.0, st.radius])  # phi(0) = 0, counter-clockwise
    np.testing.assert_allclose(np.hypot(traj.x - centre[0], traj.y - centre[1]), st.radius,
                               atol=1e-8)
    np.testing.assert_allclose(traj.theta - traj.phi, st.psi, atol=1e-8)


def test_plot_and_errors() -> None:
    """The drawing shows the trajectory: its first line is (x, y); the n_shapes ellipses sit at
    the equally spaced samples k = 0, 25, ..., 100 with axes 2R(1 + s/2), 2R/(1 + s/2) and
    angle theta in degrees (to 1e-12: a handful of flops on O(1) numbers); one velocity mark
    per moving sample.  Bad radius or input arrays are refused."""
    t = np.linspace(0.0, 10.0, 101)
    traj = _run(spinning_particle(), np.array([0.5, 0, 0.1, 0, 0.8, 0, 0]), {}, t)
    ax = plot_trajectory(traj, n_shapes=5, radius=0.3)
    assert len(ax.patches) == 5
    np.testing.assert_array_equal(ax.get_lines()[0].get_xdata(), traj.x)
    np.testing.assert_array_equal(ax.get_lines()[0].get_ydata(), traj.y)
    assert len(ax.get_lines()) == 1 + np.count_nonzero(traj.v[::25] > 0)
    for k, ellipse in zip(range(0, 101, 25), ax.patches, strict=True):
        stretch = 1 + traj.s[k] / 2
        np.testing.assert_allclose(
            [*ellipse.center, ellipse.width, ellipse.height, ellipse.angle],
            [traj.x[k], traj.y[k], 0.6 * stretch, 0.6 / stretch, np.degrees(traj.theta[k])],
            rtol=1e-12, atol=1e-12)
    assert (ax.get_xlabel(), ax.get_ylabel()) == ("$x$", "$y$")
    assert len(plot_trajectory(traj, n_shapes=0).patches) == 0
    with pytest.raises(ValueError, match="radius"):
        plot_trajectory(traj, radius=0.0)
    with pytest.raises(ModelError, match="position"):
        realspace_trajectory(reduced_particle(), t, np.zeros((101, 4)))
    with pytest.raises(ModelError, match="sol.y.T"):
        realspace_trajectory(spinning_particle(), t, np.zeros((7, 101)))
    matplotlib.pyplot.close("all")
