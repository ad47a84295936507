r"""Compiled location of event crossings on the interpolant of an accepted step.

The events themselves (:class:`~dynsys.integration.events.Hyperplane`,
:class:`~dynsys.integration.events.ObservableCrossing`) are defined, validated and flattened
into :class:`~dynsys.integration.events.EventArrays` by :mod:`dynsys.integration.events`; this
module holds the numba kernels that find their crossings during an integration:

* :func:`_event_value` — the value :math:`g_e(t, y)` of one event;
* :func:`_event_root` — one crossing refined by the Illinois method on the step's interpolant
  (:func:`~dynsys.integration.steps.interpolate`);
* :func:`_locate_events` — all crossings of an accepted step, recorded and counted in time
  order, with terminal events.

They are package-internal kernels without argument checks, called by the trajectory core of
:mod:`dynsys.integration.drivers`.
"""

from __future__ import annotations

import numba
import numpy as np

from dynsys.core.compile import RHS_TYPE
from dynsys.core.jit import A1, A2, A3, I1, NOALLOC, f8, i8
from dynsys.integration.steps import _EPS, _interpolate

__all__: list[str] = []


@numba.njit(f8(RHS_TYPE, i8, f8, A1, A1, A2, I1, A1, A1), **NOALLOC)
def _event_value(obs, e, t, y, p, ev_n, ev_obs, ev_c, obs_buf):  # pragma: no cover - compiled
    r"""Value :math:`g_e(t, y) = n_e\cdot y + [\mathrm{obs}_{k_e}(t, y)] - c_e` of event ``e``.

    The observable term is present when ``ev_obs[e] >= 0``; ``obs_buf`` is a
    work vector of the model's observable count.
    """
    g = -ev_c[e]
    for j in range(y.size):
        g += ev_n[e, j] * y[j]
    if ev_obs[e] >= 0:
        obs(t, y, p, obs_buf)
        g += obs_buf[ev_obs[e]]
    return g


@numba.njit(f8(RHS_TYPE, i8, i8, f8, f8, f8, f8, f8, f8, A1, A1, A2, A1, A2, I1,
                A1, A1, A1), **NOALLOC)
def _event_root(obs, method, e, t, h, a, b, ga, gb, y, y_out, k, p, ev_n, ev_obs, ev_c, obs_buf,
                y_work):  # pragma: no cover - compiled
    r"""Root in θ ∈ [a, b] of event ``e`` on the step's interpolant (Illinois method).

    ``ga`` and ``gb`` bracket a sign change.  Returns the bracket end on the
    *after* side of the crossing once the bracket is narrower than
    :math:`4\epsilon\max(|t|, h)` in time (or after 200 iterations), so the
    returned point is on the far side of the section.
    """
    tol = 4.0 * _EPS * max(abs(t), abs(h)) / abs(h)
    side = 0
    for _ in range(200):
        if b - a <= tol:
            break
        c = (a * gb - b * ga) / (gb - ga)
        if not (a < c < b):
            c = 0.5 * (a + b)
        _interpolate(method, c, h, y, y_out, k, y_work)
        gc = _event_value(obs, e, t + c * h, y_work, p, ev_n, ev_obs, ev_c, obs_buf)
        if gc == 0.0:
            return c
        if (gc > 0.0) == (gb > 0.0):
            b, gb = c, gc
            if side == -1:
                ga *= 0.5
            side = -1
        else:
            a, ga = c, gc
            if side == 1:
                gb *= 0.5
            side = 1
    return b


@numba.njit(f8(RHS_TYPE, i8, f8, f8, A1, A1, A2, A1, A2, I1, A1, I1, I1, i8,
                A1, A2, A3, I1, A2, A1, A1, A1, I1), **NOALLOC)
def _locate_events(obs, method, t, h, y, y_out, k, p, ev_n, ev_obs, ev_c, ev_dir, ev_term,
                   n_sub, g_prev, ev_t, ev_y, ev_cnt, g_work, y_work, obs_buf, roots,
                   which):  # pragma: no cover - compiled
    r"""Find, record and count all event crossings in the accepted step ``(t, t+h]``.

    The interpolant is sampled at θ = j/``n_sub``, j = 1..``n_sub`` (θ = 1 is
    ``y_out`` itself), and each sub-interval with a sign change in the
    requested direction (+1: g increasing through 0, -1: decreasing, 0: both)
    is refined by :func:`_event_root`, so several crossings per step are found.
    Crossings are processed in time order: each is stored (while storage
    ``ev_t.shape[1]`` lasts) and counted in ``ev_cnt``; event ``e`` with
    ``ev_term[e] > 0`` terminates at its ``ev_term[e]``-th occurrence and later
    crossings of the step are discarded.

    ``g_prev`` holds g at θ = 0 on entry and g at θ = 1 on exit; ``g_work`` is
    ``(n_sub + 1, m)``, ``roots`` and ``which`` are work vectors of length
    ``m * n_sub``.  Returns the θ of the terminating crossing, or 2.0.
    """
    m = ev_c.size
    for e in range(m):
        g_work[0, e] = g_prev[e]
    for j in range(1, n_sub + 1):
        theta = j / n_sub
        if j == n_sub:
            for i in range(y.size):
                y_work[i] = y_out[i]
        else:
            _interpolate(method, theta, h, y, y_out, k, y_work)
        for e in range(m):
            g_work[j, e] = _event_value(obs, e, t + theta * h, y_work, p, ev_n, ev_obs, ev_c,
                                        obs_buf)
    for e in range(m):
        g_prev[e] = g_work[n_sub, e]
    # roots (theta, event) of the step, at most one per event and sub-interval
    nr = 0
    for e in range(m):
        for j in range(n_sub):
            ga = g_work[j, e]
            gb = g_work[j + 1, e]
            up = ga < 0.0 <= gb
            down = ga > 0.0 >= gb
            if (up and ev_dir[e] >= 0) or (down and ev_dir[e] <= 0):
                if gb == 0.0:
                    roots[nr] = (j + 1) / n_sub
                else:
                    roots[nr] = _event_root(obs, method, e, t, h, j / n_sub, (j + 1) / n_sub,
                                            ga, gb, y, y_out, k, p, ev_n, ev_obs, ev_c, obs_buf,
                                            y_work)
                which[nr] = e
                nr += 1
    cap = ev_t.shape[1]
    for _ in range(nr):  # in time order: select the earliest unprocessed root
        r = 0
        for q in range(1, nr):
            if roots[q] < roots[r]:
                r = q
        e = which[r]
        theta = roots[r]
        roots[r] = np.inf
        c = ev_cnt[e]
        if c < cap:
            ev_t[e, c] = t + theta * h
            _interpolate(method, theta, h, y, y_out, k, y_work)
            for i in range(y.size):
                ev_y[e, c, i] = y_work[i]
        ev_cnt[e] = c + 1
        if 0 < ev_term[e] <= c + 1:
            return theta
    return 2.0
