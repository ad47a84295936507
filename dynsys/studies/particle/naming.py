r"""The paper's names for the states of the spinning particle: a naming hook for :func:`classify`.

The general classifier (:mod:`dynsys.analysis.attractors.classification`) reports generic attractor
types of the rotation-reduced particle in the regular chart
(:func:`~dynsys.models.particle.reduced_particle`, states ``X, Y, v, omega`` with
:math:`X + iY = s e^{2i\psi}`).  :func:`particle_state` turns them into the names
of Tarama, Itino, Menzel & Ohta (2014), section "Numerical Results of Spinning
Motion", by the rules below.  Each rule restates a sentence of the paper in
terms of the reduced system; where the paper gives no criterion (revolution I
vs II, quasi-periodic I vs II) the rule is derived from the computed states at
the paper's parameter points (``docs/analysis.md`` has the evidence).

==================  ========================================================================
name                rule (reduced regular chart; tolerances in :data:`TOL`)
==================  ========================================================================
``motionless``      fixed point with :math:`v = 0` and :math:`s = 0` ("the shape of the
                    particle is circular ..., :math:`s = 0`", :math:`\omega` finite)
``spinning``        :math:`v = 0` and :math:`s > 0` on the attractor (fixed point, or a
                    cycle of :math:`\psi` at :math:`v = 0`): elongated, not migrating,
                    :math:`\theta` rotating at :math:`\dot\theta = b_2\omega`
``straight``        fixed point, :math:`v > 0`, :math:`\omega = 0` and
                    :math:`\dot\phi = 0` (migration along a fixed direction)
``circular``        fixed point, :math:`v > 0`, :math:`\omega = 0`, :math:`\dot\phi \ne 0`
                    ("ω = 0 while v and s are finite constants ... ψ is constant")
``revolution_I``    fixed point, :math:`v, s, \omega \ne 0`, :math:`\omega Y < 0`
                    (:math:`\sin 2\psi` opposite to the spin)
``revolution_II``   fixed point, :math:`v, s, \omega \ne 0`, :math:`\omega Y > 0`
``quasi_periodic_I``   period-1 cycle (one loop) of the reduced system whose :math:`(X, Y)`
                    loop does not wind around :math:`s = 0` (:math:`\psi` librates)
``quasi_periodic_II``  period-1 cycle whose :math:`(X, Y)` loop winds around :math:`s = 0`
                    (:math:`\psi` advances by :math:`\pi` per cycle)
``period_doubled``  periodic with :math:`k \ge 2` loops and a flip parent of :math:`k/2`
                    loops and half the period, lying between the points it split into
                    (:attr:`Attractor.period_doubled`,
                    :func:`~dynsys.analysis.attractors.periods.flip_parent`; the period is
                    ``attractor.period_k`` and ``attractor.orbit.period``)
``periodic_k``      any other cycle of :math:`k \ge 2` loops, e.g. a periodic window's own
                    cycle: the generic name
                    (:func:`~dynsys.analysis.attractors.classification.generic_name`)
``chaotic``         generic type ``chaotic``
``divergent``       generic type ``divergent``
==================  ========================================================================

A cycle of the reduced system is quasi-periodic in real space: the co-moving
frame rotates by :math:`\int_0^T\dot\phi\,dt` per period, incommensurate with
:math:`2\pi` in general.  Anything not covered (e.g. a torus of the reduced
system) keeps its generic type.

:math:`k` is the period label ``attractor.period_k``: the loops of the cycle
(:func:`~dynsys.analysis.attractors.periods.period_label`, the fewest maxima per period of any
coordinate, never fewer than the returns to the detection's section).  The stable cycle of the
periodic window at :math:`\gamma = 1`, :math:`b_3 = 0.856` (period 14.0454, three maxima of
:math:`X, Y, v, \omega` per period; born in a fold of cycles at :math:`b_3 = 0.85326`, it flips
at 0.85940, by :func:`~dynsys.analysis.continuation.cycles.continue_cycle`) is ``periodic_3``,
although its small middle loop does not reach the section (through the mean of the attractor, normal
to
its principal axis: 2 returns, ``attractor.n_returns``).  It is not ``period_doubled``: the
flipped cycles that coexist with it (of period 10.03 at 0.856, 5.05 at 0.854) have periods far
from half its own.  Its doubling at 0.86 (6 loops, 4 returns) is ``period_doubled``.

Revolution I vs II (evidence, ``docs/analysis.md``): at :math:`\gamma = 1` there are
two branches of fixed points with :math:`\omega \ne 0`.  The :math:`\omega Y < 0`
branch (:math:`|\omega|\approx 1.25`, :math:`s\approx 0.47` at :math:`b_3 = 0.5`) is
the only one for :math:`b_3 \le 0.45`, holds most of the basin at
:math:`b_3 = 0.5` (the paper's revolution I point) and loses stability by a Hopf
bifurcation between :math:`b_3 = 0.60` and 0.65, where the quasi-periodic I cycle is born
(the paper: QP I appears around :math:`b_3 = 0.75`).  The :math:`\omega Y > 0` branch
(:math:`|\omega|\approx 0.7`, :math:`s\approx 0.87`) appears in a saddle-node between
:math:`b_3 = 0.45` and 0.5 and stays stable up to at least 1.0 — it coexists
with revolution I near 0.5 and with quasi-periodic I and II at 0.8 and 0.9,
exactly as the paper says of revolution II.
"""

from __future__ import annotations

from functools import cache

import numpy as np

from dynsys.analysis.attractors.classification import generic_name
from dynsys.analysis.attractors.detection import Attractor
from dynsys.core.model import Model
from dynsys.models.particle.reduced import IC_BOX, reduced_particle

__all__ = ["IC_BOX", "STATE_NAMES", "TOL", "loop_winding", "particle_state"]

#: All names :func:`particle_state` can return (snake_case, as in the CLI's JSON).
STATE_NAMES = (
    "motionless", "spinning", "straight", "circular", "revolution_I", "revolution_II",
    "quasi_periodic_I", "quasi_periodic_II", "period_doubled", "chaotic", "divergent",
)

#: Absolute tolerances of the rules: a quantity is "zero" below these.  Fixed points
#: are Newton-refined to ~1e-10, so 1e-6 separates exact zeros from the O(0.1)
#: values of the non-zero branches by five orders of magnitude.
TOL = {"v": 1e-6, "s": 1e-6, "omega": 1e-6, "phi_dot": 1e-6}


@cache
def _phase_model() -> Model:
    return reduced_particle(with_phase=True)


def _phi_dot(point: np.ndarray, params: np.ndarray) -> float:
    """:math:`\\dot\\phi` at a chart state, from the model with the phase appended."""
    m = _phase_model()
    rate = m.compiled.eval_rhs(0.0, np.append(point[:4], 0.0), params)
    return float(rate[m.state_names.index("phi")])


def loop_winding(xy: np.ndarray) -> float:
    r"""Winding number of the closed polygon ``xy (m, 2)`` about the origin.

    The sum of the turning angles :math:`\arg z_{j+1} - \arg z_j` (each reduced
    to :math:`(-\pi, \pi]`) over :math:`2\pi`; exact for the polygon, and equal
    to the curve's winding when the chords stay on the curve's side of the
    origin (dense sampling).
    """
    z = xy[:, 0] + 1j * xy[:, 1]
    z = np.append(z, z[0])
    return float(np.sum(np.angle(z[1:] / z[:-1])) / (2 * np.pi))


def _cycle_winding(model: Model, attractor: Attractor) -> float:
    """Winding about :math:`s = 0` of the :math:`(X, Y)` loop of a period-1 cycle: one period of
    the detection's samples (already on the cycle), so nothing is integrated again."""
    orbit = attractor.orbit
    assert orbit is not None
    m = int(np.ceil(orbit.period / attractor.sample_dt))
    ix, iy = model.state_names.index("X"), model.state_names.index("Y")
    return loop_winding(attractor.samples[:m + 1, [ix, iy]])


def particle_state(attractor: Attractor, model: Model, params: np.ndarray) -> str:
    """Name a detected attractor of :func:`reduced_particle` (regular chart) as in the paper.

    Parameters
    ----------
    attractor
        From :func:`dynsys.analysis.attractors.detection.detect` /
        :func:`dynsys.analysis.attractors.classification.classify`.
    model
        The regular-chart reduced particle (states ``X, Y, v, omega``).
    params
        Its parameter vector.

    Returns
    -------
    str
        One of :data:`STATE_NAMES`, or the generic type when no rule applies.
    """
    names = model.state_names
    ix, iy, iv, iw = (names.index(n) for n in ("X", "Y", "v", "omega"))
    kind = attractor.kind
    if kind in ("chaotic", "divergent"):
        return kind
    samples = attractor.samples
    if samples.size and np.max(np.abs(samples[:, iv])) <= TOL["v"]:
        s = np.hypot(samples[:, ix], samples[:, iy])
        return "motionless" if np.max(s) <= TOL["s"] else "spinning"
    if kind == "equilibrium":
        pt = attractor.point
        if abs(pt[iv]) <= TOL["v"]:
            return "motionless" if np.hypot(pt[ix], pt[iy]) <= TOL["s"] else "spinning"
        if abs(pt[iw]) <= TOL["omega"]:
            return "straight" if abs(_phi_dot(pt, params)) <= TOL["phi_dot"] else "circular"
        return "revolution_I" if pt[iw] * pt[iy] < 0 else "revolution_II"
    if kind == "periodic" and attractor.orbit is not None:
        if (attractor.period_k or 1) >= 2:
            return ("period_doubled" if attractor.period_doubled
                    else generic_name(attractor, model, params))
        winds = abs(_cycle_winding(model, attractor)) >= 0.5
        return "quasi_periodic_II" if winds else "quasi_periodic_I"
    return kind
