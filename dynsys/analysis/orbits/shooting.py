r"""Multiple shooting for periodic orbits of flows, with exact derivatives, for continuation.

A cycle of :math:`\dot y = f(y; p)` of period :math:`T` is cut into :math:`m` segments of
duration :math:`\tau = T/m` starting at :math:`x_0, \dots, x_{m-1}`.  The unknowns
:math:`u = (x_0, \dots, x_{m-1}, T, p)` (:math:`nm + 2` numbers) satisfy the
:math:`nm + 1` equations

.. math::

    H(u) = \begin{pmatrix}
        \varphi_\tau(x_0; p) - x_1 \\ \vdots \\ \varphi_\tau(x_{m-1}; p) - x_0 \\
        f_k(x_0; p)
    \end{pmatrix} = 0,

the last one a phase condition: :math:`x_0` is an extremum of component :math:`k` along
the cycle (:math:`\dot y_k = 0`), an intrinsic condition that needs no reference orbit and
holds all along a branch.  State components that are angles (``State.period``) are compared
modulo their period, so a relative periodic orbit whose angle advances by a multiple of the
period counts as periodic.  The Jacobian
:math:`H_u` is exact: each segment integrates the state, its state-transition matrix
:math:`\Phi_i = \partial\varphi_\tau/\partial x_i` and its parameter sensitivity
:math:`w_i = \partial\varphi_\tau/\partial p`,

.. math::

    \dot y = f(y; p),\quad \dot\Phi = J(y)\,\Phi,\quad \dot w = J(y)\,w + f_p(y),
    \qquad \Phi(0) = I,\ w(0) = 0,

in one compiled loop over the segments.  Below :data:`SENSITIVITY_RUNTIME_MIN_DIM` states
the system is generated from the model's symbolic Jacobian and parameter Jacobian
(:func:`sensitivity_model`, :math:`n + n^2 + n` equations) and compiled; from there on the
model's run-time kernel :attr:`~dynsys.core.compile.CompiledModel.sensitivity` integrates
:math:`[\,\Phi \mid w\,]` as one :math:`n \times (n + 1)` matrix,
:math:`\tfrac{d}{dt}[\,\Phi \mid w\,] = J\,[\,\Phi \mid w\,] + [\,0 \mid f_p\,]`,
with :math:`J` applied from its structural non-zeros and :math:`f_p` from the compiled
``dfdp`` (nothing of size :math:`n^2` is derived or compiled).  The block row of
segment :math:`i` is :math:`[\,\Phi_i \mid -I\,]` in the columns of
:math:`(x_i, x_{i+1})`, :math:`f(\varphi_\tau(x_i))/m` in the :math:`T` column and
:math:`w_i` in the :math:`p` column; the Floquet multipliers are the eigenvalues of
:math:`\Phi_{m}\cdots\Phi_1` (:mod:`dynsys.analysis.orbits.floquet`).

The corrector of a continuation step runs compiled as a whole (:meth:`MultipleShooting.corrector`,
:func:`_correct`): Newton's method on the bordered system and the tangent solve, every residual
one :func:`_shoot` call, nothing in Python between the iterations.  The dense output of the
segments samples the first state at :data:`AMPLITUDE_SAMPLES` times of the period, so the
amplitude of the cycle (:attr:`Evaluation.amplitude`) costs no integration of its own.

With :math:`m = 1` this is single shooting.  Several segments keep the integration
intervals short, which bounds the growth of errors along unstable orbits (each
:math:`\Phi_i` stays moderate) and widens Newton's basin [1]_ [2]_.

References
----------
.. [1] R. Seydel, *Practical Bifurcation and Stability Analysis*, 3rd ed. (Springer, 2010),
   sec. 7.3 (shooting and multiple shooting for periodic solutions).
.. [2] Yu. A. Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed. (Springer, 2004),
   sec. 10.3.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numba
import numpy as np
from numba import types

from dynsys.core.compile import MAT_TYPE, RHS_TYPE, RUNTIME_TANGENT_MIN_DIM
from dynsys.core.jit import A1, A2, A3, I1, JIT, Address, f8, fast_entry, i8
from dynsys.core.linalg import _bordered_newton, _bordered_tangent
from dynsys.core.model import Model, State
from dynsys.integration.drivers import _integrate_core
from dynsys.integration.steps import DOPRI5, STATUS_MESSAGES, SUCCESS

__all__ = ["INTEGRATION_FAILED", "MAX_SEGMENTS", "NOT_CONVERGED", "SENSITIVITY_RUNTIME_MIN_DIM",
           "Evaluation", "MultipleShooting", "last_few", "sensitivity_model"]

#: :attr:`~dynsys.analysis.orbits.periodic.PeriodicOrbit.status` codes (``0`` converged): Newton
#: did not converge (the numbers are the last iterate and must not be trusted), and the
#: integration or iteration failed
NOT_CONVERGED = -1
INTEGRATION_FAILED = -2

#: Upper limit of the number of shooting segments (the bordered systems are dense:
#: ``(n m + 2)^2`` numbers).
MAX_SEGMENTS = 1000
#: smallest dimension whose segments integrate the run-time kernel
#: :attr:`~dynsys.core.compile.CompiledModel.sensitivity` instead of the generated
#: :func:`sensitivity_model` (``notes/scale.md``, "Periodic orbits")
SENSITIVITY_RUNTIME_MIN_DIM = RUNTIME_TANGENT_MIN_DIM
#: Samples of the first state over one period behind :attr:`Evaluation.amplitude` (at least;
#: ``m`` segments are sampled at ``ceil((AMPLITUDE_SAMPLES - 1) / m) + 1`` equally spaced
#: times each, the same times when ``m`` divides ``AMPLITUDE_SAMPLES - 1``)
AMPLITUDE_SAMPLES = 201


# ----------------------------------------------------------------- compiled
@numba.njit(types.void(RHS_TYPE, f8, f8, f8, f8, i8, A2, A1, A1, A2, I1, i8, A2), **JIT)
def _segments(f, tau, rtol, atol, hmax, max_steps, y0, p, t_eval, y_end, status, comp,
              samples):  # pragma: no cover - compiled
    """Integrate every row of ``y0`` over ``[0, tau]`` (DOPRI5, no events); component
    ``comp`` of row ``i`` at the times ``t_eval`` (dense output; may be empty) goes to
    ``samples[i]``."""
    m, n_all = y0.shape
    ev_n = np.zeros((0, n_all))
    ev_obs = np.zeros(0, dtype=np.int64)
    ev_c = np.zeros(0)
    ev_dir = np.zeros(0, dtype=np.int64)
    ev_term = np.zeros(0, dtype=np.int64)
    out_y = np.empty((t_eval.size, n_all))
    ev_t = np.empty((0, 1))
    ev_y = np.empty((0, 1, n_all))
    ev_cnt = np.zeros(0, dtype=np.int64)
    info_i = np.zeros(4, dtype=np.int64)
    info_f = np.zeros(2)
    yend = np.empty(n_all)
    for i in range(m):
        out_y[:, comp] = np.nan
        _integrate_core(f, f, 0, DOPRI5, 0.0, tau, y0[i], p, t_eval, 0.0, rtol, atol, 0.0,
                        hmax, max_steps, math.inf, ev_n, ev_obs, ev_c, ev_dir, ev_term, 1,
                        out_y, ev_t, ev_y, ev_cnt, yend, info_i, info_f)
        y_end[i, :] = yend
        status[i] = info_i[0]
        for k in range(t_eval.size):
            samples[i, k] = out_y[k, comp]


_SHOOT_SIG = types.boolean(RHS_TYPE, RHS_TYPE, MAT_TYPE, MAT_TYPE, A1, A1, A1, i8, i8,
                           types.boolean, A1, f8, f8, i8, A2, A2, I1, A1, A2, A3, A1, A1, A2, A2,
                           A1, A2, A1)


@numba.njit(_SHOOT_SIG, **JIT)
def _shoot(f, rhs, jac, dfdp, u, p, kp, j, phase, runtime, periods, rtol, atol, max_steps, y0,
           y_end, status, res, hu, blocks, xb, fb, jb, db, t_samp, samples,
           extent):  # pragma: no cover - compiled
    r""":math:`H(u)`, :math:`H_u(u)` and the blocks :math:`\Phi_i` in one compiled call.

    Sets the continued parameter ``u[-1]`` into ``p`` (the model's parameters) and ``kp`` (the
    segment kernel's), the segment starts into ``y0[:, :n]`` (the rest of ``y0`` holds the
    initial :math:`[\Phi \mid w] = [I \mid 0]`), integrates the segments
    (:func:`_segments`) and assembles ``res``, ``hu`` (every entry written) and ``blocks``
    (``runtime``: the run-time kernel's layout).  ``xb``, ``fb``, ``jb``, ``db`` are work
    arrays of the model kernels' shapes.  The first state is sampled at the times
    ``t_samp`` (``(K,)``, overwritten: ``K`` equally spaced times of ``[0, T/m]``) of every
    segment into ``samples`` (``(m, K)``) and ``extent[0]`` is its max - min (NaN if a sample
    is missing).  Returns whether ``res`` and ``hu`` are finite; the integrator's statuses are
    in ``status``.
    """
    m, n_all = y0.shape
    n = xb.shape[0]
    size = u.shape[0]
    T = u[size - 2]
    p[j] = u[size - 1]
    kp[j] = u[size - 1]
    for i in range(m):
        for a in range(n):
            y0[i, a] = u[i * n + a]
    n_t = t_samp.size
    for k in range(n_t):
        t_samp[k] = (T / m) * (k / (n_t - 1)) if n_t > 1 else 0.0  # the last one is T/m
    _segments(f, T / m, rtol, atol, math.inf, max_steps, y0, kp, t_samp, y_end, status, 0,
              samples)
    extent[0] = math.nan
    if n_t > 0 and np.all(np.isfinite(samples)):
        extent[0] = samples.max() - samples.min()
    hu[:, :] = 0.0
    for i in range(m):
        k = (i + 1) % m
        for a in range(n):
            d = y_end[i, a] - u[k * n + a]
            per = periods[a]
            if per > 0.0:
                d = (d + per / 2) % per - per / 2
            res[i * n + a] = d
            xb[a] = y_end[i, a]
        rhs(0.0, xb, p, fb)
        for a in range(n):
            r = i * n + a
            for b in range(n):
                if runtime:
                    phi = y_end[i, n + a * (n + 1) + b]
                else:
                    phi = y_end[i, n + a * n + b]
                blocks[i, a, b] = phi
                hu[r, i * n + b] += phi
            hu[r, k * n + a] -= 1.0
            hu[r, size - 2] = fb[a] / m
            hu[r, size - 1] = y_end[i, n + a * (n + 1) + n] if runtime else \
                y_end[i, n + n * n + a]
    for a in range(n):
        xb[a] = u[a]
    rhs(0.0, xb, p, fb)
    res[size - 2] = fb[phase]
    jac(0.0, xb, p, jb)
    dfdp(0.0, xb, p, db)
    for b in range(n):
        hu[size - 2, b] = jb[phase, b]
    hu[size - 2, size - 1] = db[phase, j]
    for r in range(size - 1):
        if not math.isfinite(res[r]):
            return False
        for c in range(size):
            if not math.isfinite(hu[r, c]):
                return False
    return True


@numba.njit(**JIT)
def _shot_norm(w, scale, count, f, rhs, jac, dfdp, u, p, kp, j, phase, runtime, periods, rtol,
               atol, max_steps, y0, y_end, status, res, hu, blocks, xb, fb, jb, db, t_samp,
               samples, extent, jw):  # pragma: no cover - compiled
    r""":func:`_shoot` at ``u = D w`` and ``jw = H_u D``; returns :math:`\max|H|`, or ``-1.0``
    when a segment failed or a value is not finite."""
    size = w.shape[0]
    for c in range(size):
        u[c] = w[c] * scale[c]
    count[0] += 1
    finite = _shoot(f, rhs, jac, dfdp, u, p, kp, j, phase, runtime, periods, rtol, atol,
                    max_steps, y0, y_end, status, res, hu, blocks, xb, fb, jb, db, t_samp,
                    samples, extent)
    if not finite:
        return -1.0
    for i in range(status.size):
        if status[i] < 0:
            return -1.0
    hmax = 0.0
    for i in range(size - 1):
        hmax = max(hmax, abs(res[i]))
        for c in range(size):
            jw[i, c] = hu[i, c] * scale[c]
    return hmax


_CORRECT_SIG = types.int64(A1, A1, f8, A1, f8, i8, A1, A2, A2, A1, I1, *_SHOOT_SIG.args)


@numba.njit(_CORRECT_SIG, **JIT)
def _correct(w, row, target, scale, tol, max_iter, t, jw, a, r, count, f, rhs, jac, dfdp, u, p,
             kp, j, phase, runtime, periods, rtol, atol, max_steps, y0, y_end, status, res, hu,
             blocks, xb, fb, jb, db, t_samp, samples, extent):  # pragma: no cover - compiled
    r"""Newton's method on :math:`H(Dw) = 0`, :math:`r\cdot w = c` from ``w`` (overwritten by
    the point), then the unit tangent ``t`` of the curve there: one pseudo-arclength
    corrector step of the shooting problem in the scaled unknowns :math:`w = D^{-1}u`,
    :math:`D = {\rm diag}(` ``scale`` :math:`)`, compiled.

    The iteration of ``ScaledProblem.correct`` and of the equilibria's compiled step
    (:func:`~dynsys.core.linalg._bordered_newton`, :func:`~dynsys.core.linalg._bordered_tangent`),
    each residual a :func:`_shoot` call (``count[0]`` counts them); on return ``u``, ``res``,
    ``hu``, ``blocks``, ``y_end``, ``status`` and ``extent`` are those of the last point
    shot and ``jw`` is :math:`H_u D`.  Returns the Newton iterations (``>= 0``), ``-1`` when
    Newton failed, ``-2`` when the tangent solve is singular (the point and ``jw`` valid).
    """
    size = w.shape[0]
    its = -1
    for it in range(1, max_iter + 2):
        hmax = _shot_norm(w, scale, count, f, rhs, jac, dfdp, u, p, kp, j, phase, runtime,
                          periods, rtol, atol, max_steps, y0, y_end, status, res, hu, blocks,
                          xb, fb, jb, db, t_samp, samples, extent, jw)
        if hmax < 0.0:
            return -1
        rr = -target
        for c in range(size):
            rr += row[c] * w[c]
        if hmax <= tol and abs(rr) <= tol:
            its = it - 1
            break
        if it > max_iter:
            return -1
        step = _bordered_newton(a, r, jw, res, row, rr, w)
        if step < 0.0:
            return -1
        if step <= 1e-14:
            hmax = _shot_norm(w, scale, count, f, rhs, jac, dfdp, u, p, kp, j, phase, runtime,
                              periods, rtol, atol, max_steps, y0, y_end, status, res, hu,
                              blocks, xb, fb, jb, db, t_samp, samples, extent, jw)
            if 0.0 <= hmax <= max(tol, 1e-3 * math.sqrt(tol)):
                its = it
                break
            return -1
    if its < 0:
        return -1
    if not _bordered_tangent(a, jw, row, t):
        return -2
    return its


# ------------------------------------------------------- sensitivity model
@lru_cache(maxsize=64)
def _sensitivity_model(model: Model, param: str) -> Model:
    import sympy as sp

    n = model.dim
    j = model.param_names.index(param)
    jac = model.jacobian
    fp = model.param_jacobian[:, j]
    q = sp.Matrix(n, n, lambda a, b: sp.Symbol(f"shq_{a}_{b}", real=True))
    w = sp.Matrix(n, 1, lambda a, _b: sp.Symbol(f"shw_{a}", real=True))
    dq = jac * q
    dw = jac * w + fp
    states = (tuple(State(s.symbol) for s in model.states)
              + tuple(State(q[a, b]) for a in range(n) for b in range(n))
              + tuple(State(w[a, 0]) for a in range(n)))
    eqs = (tuple(model.equations) + tuple(dq[a, b] for a in range(n) for b in range(n))
           + tuple(dw[a, 0] for a in range(n)))
    return Model(name=f"sensitivity({model.name}, {param})", kind="ode", states=states,
                 parameters=model.parameters, equations=eqs, time=model.time,
                 description=f"State, state-transition matrix and d/d{param} of {model.name}.")


def sensitivity_model(model: Model, param: str) -> Model:
    r"""The flow :math:`(y, \Phi, w)` of dimension :math:`n + n^2 + n` (see the module text).

    ``Φ`` is stored row-major after ``y``, then ``w = ∂y/∂param``.  Cached per model and
    parameter (its kernels are cached on disk like every model's).
    """
    if param not in model.param_names:
        raise ValueError(f"unknown parameter {param!r}; {model.name} has "
                         f"{', '.join(model.param_names)}")
    return _sensitivity_model(model, param)


# ------------------------------------------------------------- evaluation
def last_few(cache: OrderedDict, u: np.ndarray, evaluate: Callable[[np.ndarray], Any],
             size: int = 8) -> Any:
    """``evaluate(u)``, remembered for the last ``size`` distinct ``u`` in ``cache`` (the
    tracer asks for the residual, the Jacobian and the tests at the same point)."""
    u = np.ascontiguousarray(u, dtype=float)
    key = u.tobytes()
    hit = cache.get(key)
    if hit is not None:
        cache.move_to_end(key)
        return hit
    ev = evaluate(u)
    keep(cache, key, ev, size)
    return ev


def keep(cache: OrderedDict, key: bytes, ev: Any, size: int = 8) -> None:
    """Remember ``ev`` under ``key`` (``u.tobytes()``) in the :func:`last_few` ``cache``."""
    cache[key] = ev
    cache.move_to_end(key)
    if len(cache) > size:
        cache.popitem(last=False)


@dataclass(frozen=True, eq=False)
class Evaluation:
    """Residual, Jacobian and segment blocks of :class:`MultipleShooting` at one ``u``."""

    residual: np.ndarray  #: ``(nm + 1,)``; NaN when an integration failed
    jacobian: np.ndarray  #: ``(nm + 1, nm + 2)``
    blocks: tuple[np.ndarray, ...]  #: the segment state-transition matrices Φ_1..Φ_m
    ends: np.ndarray  #: ``(m, n)`` segment end states φ_τ(x_i)
    status: int  #: the integrator's worst status (``>= 0`` success)
    message: str
    #: max - min of the first state over the cycle (:attr:`MultipleShooting.samples`; NaN
    #: when an integration failed)
    amplitude: float = math.nan


class MultipleShooting:
    r"""The shooting residual :math:`H(u)` and its exact Jacobian (module text).

    Parameters
    ----------
    model
        A flow.
    param
        The continued parameter (the last unknown).
    p
        The full parameter vector (the continued entry is replaced by ``u[-1]``).
    segments
        Number of segments :math:`m` (1: single shooting).
    phase
        Index :math:`k` of the state whose extremum is the phase condition.
    rtol, atol
        DOPRI5 tolerances of the segment integrations.
    max_steps
        Steps allowed per segment.
    """

    def __init__(self, model: Model, param: str, p: np.ndarray, segments: int, phase: int,
                 rtol: float = 1e-10, atol: float = 1e-12, max_steps: int = 10**6) -> None:
        self.model = model
        self.n = model.dim
        self.m = int(segments)
        self.param = param
        self.j = model.param_names.index(param)
        self.p = np.array(p, dtype=float)
        self.phase = int(phase)
        self.rtol = float(rtol)
        self.atol = float(atol)
        self.max_steps = int(max_steps)
        self._cm = model.compiled
        n = self.n
        #: whether the segments run on the run-time kernel (else the generated system)
        self.runtime = n >= SENSITIVITY_RUNTIME_MIN_DIM
        self._y0 = np.zeros((self.m, n + n * n + n))
        if self.runtime:
            self.sens = None
            self._f = self._cm.sensitivity
            self._direction = np.zeros(self.p.size)
            self._direction[self.j] = 1.0
            start = np.hstack([np.eye(n), np.zeros((n, 1))]).ravel()  # [Φ | w] = [I | 0]
        else:
            self.sens = sensitivity_model(model, param)
            self._f = self.sens.compiled.rhs
            start = np.concatenate([np.eye(n).ravel(), np.zeros(n)])
        self._y0[:, n:] = start
        self.periods = np.array([s.period or 0.0 for s in model.states])
        self._cache: OrderedDict[bytes, Evaluation] = OrderedDict()
        self.n_evaluations = 0
        # the compiled evaluation, called by its entry point with the kernels by address (no
        # per-call typing of the cfunc arguments), and its work arrays
        self._shoot = fast_entry(_shoot)
        kernels = (self._f, self._cm.rhs, self._cm.jac, self._cm.dfdp)
        try:
            self._kernels = tuple(Address(int(k.address)) for k in kernels)
        except AttributeError:  # pragma: no cover - kernels that are not numba cfuncs
            self._kernels = kernels
        self._pw = self.p.copy()
        self._kpw = self._kernel_params(self.p)
        self._work = (np.empty(n), np.empty(n), np.empty((n, n)), np.empty((n, self.p.size)))
        #: samples of the first state per segment (:data:`AMPLITUDE_SAMPLES`)
        self.samples = -(-(AMPLITUDE_SAMPLES - 1) // self.m) + 1
        self._t_samp = np.empty(self.samples)
        self._samples = np.empty((self.m, self.samples))

    @property
    def size(self) -> int:
        """Number of unknowns :math:`nm + 2`."""
        return self.n * self.m + 2

    def params_at(self, u: np.ndarray) -> np.ndarray:
        p = self.p.copy()
        p[self.j] = u[-1]
        return p

    def _kernel_params(self, p: np.ndarray) -> np.ndarray:
        """The parameter argument of the segment kernel: ``p``, extended on the run-time
        kernel by the direction :math:`e_j` of the continued parameter."""
        return np.concatenate([p, self._direction]) if self.runtime else p

    def _sensitivities(self, y_end: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(Φ (n, n), w (n,))`` from the end state of a segment (either layout)."""
        n = self.n
        if self.runtime:
            q = y_end[n:].reshape(n, n + 1)
            return q[:, :n], q[:, n]
        return y_end[n:n + n * n].reshape(n, n), y_end[n + n * n:]

    def split(self, u: np.ndarray) -> tuple[np.ndarray, float, float]:
        """``(x (m, n), T, p)`` from ``u``."""
        return u[:self.n * self.m].reshape(self.m, self.n), float(u[-2]), float(u[-1])

    def wrap(self, d: np.ndarray) -> np.ndarray:
        """Differences with angle components reduced to ``[-P/2, P/2)``."""
        if not np.any(self.periods):
            return d
        d = d.copy()
        per = self.periods
        mask = per > 0
        d[..., mask] = (d[..., mask] + per[mask] / 2) % per[mask] - per[mask] / 2
        return d

    def evaluate(self, u: np.ndarray) -> Evaluation:
        """Integrate the segments at ``u`` (cached for the last few ``u``)."""
        return last_few(self._cache, u, self._evaluate)

    def _evaluate(self, u: np.ndarray) -> Evaluation:
        n, m = self.n, self.m
        size = self.size
        if not (np.all(np.isfinite(u)) and u[-2] > 0):
            nan = np.full(size - 1, np.nan)
            return Evaluation(nan, np.full((size - 1, size), np.nan), (), np.full((m, n), np.nan),
                              -1, "non-finite unknowns or period <= 0")
        self.n_evaluations += 1
        y_end = np.empty_like(self._y0)
        status = np.zeros(m, dtype=np.int64)
        res = np.empty(size - 1)
        jac = np.empty((size - 1, size))
        blocks = np.empty((m, n, n))
        extent = np.empty(1)
        finite = self._shoot(*self._kernels, u, self._pw, self._kpw, self.j, self.phase,
                             self.runtime, self.periods, self.rtol, self.atol, self.max_steps,
                             self._y0, y_end, status, res, jac, blocks, *self._work,
                             self._t_samp, self._samples, extent)
        return self._evaluation(finite, status, res, jac, blocks, y_end, float(extent[0]))

    def _evaluation(self, finite: bool, status: np.ndarray, res: np.ndarray, jac: np.ndarray,
                    blocks: np.ndarray, y_end: np.ndarray, amplitude: float) -> Evaluation:
        worst = int(status.min())
        ends = y_end[:, :self.n]
        if worst < 0 or not finite:
            res[:] = np.nan
            msg = STATUS_MESSAGES.get(worst, "non-finite values") if worst < 0 else \
                "non-finite values"
            return Evaluation(res, jac, tuple(blocks), ends, min(worst, -1),
                              f"segment integration failed: {msg}")
        return Evaluation(res, jac, tuple(blocks), ends, SUCCESS, "ok", amplitude)

    def corrector(self, scale: np.ndarray) -> Callable[..., tuple]:
        r"""The compiled corrector step (:func:`_correct`) in the unknowns :math:`w = u /`
        ``scale``: the ``corrector`` hook of
        :func:`~dynsys.analysis.continuation.arclength.trace`,
        ``step(w_k, t_k, ds, tol, max_iter, w_pred) -> (w, iterations, H_w, t)`` with Newton
        started from the tracer's predictor ``w_pred``; the evaluation at the point is kept
        as if :meth:`evaluate` had made it (and counted in :attr:`n_evaluations`)."""
        scale = np.ascontiguousarray(scale, dtype=float)
        size = self.size
        a, r = np.empty((size, size)), np.empty(size)
        entry = fast_entry(_correct)

        def step(wk: np.ndarray, tk: np.ndarray, ds: float, tol: float, max_iter: int,
                 w_pred: np.ndarray) -> tuple:
            w = np.array(w_pred, dtype=float)
            tk = np.ascontiguousarray(tk, dtype=float)
            t, jw = np.empty(size), np.empty((size - 1, size))
            u, y_end = np.empty(size), np.empty_like(self._y0)
            status = np.zeros(self.m, dtype=np.int64)
            res, jac = np.empty(size - 1), np.empty((size - 1, size))
            blocks, extent = np.empty((self.m, self.n, self.n)), np.empty(1)
            count = np.zeros(1, dtype=np.int64)
            its = entry(w, tk, float(tk @ wk + ds), scale, float(tol), int(max_iter), t, jw, a,
                        r, count, *self._kernels, u, self._pw, self._kpw, self.j, self.phase,
                        self.runtime, self.periods, self.rtol, self.atol, self.max_steps,
                        self._y0, y_end, status, res, jac, blocks, *self._work, self._t_samp,
                        self._samples, extent)
            self.n_evaluations += int(count[0])
            if its == -1:
                return None, max_iter, None, None
            ev = self._evaluation(True, status, res, jac, blocks, y_end, float(extent[0]))
            keep(self._cache, u.tobytes(), ev)
            return w, int(its), jw, (t if its >= 0 else None)

        return step

    def residual(self, u: np.ndarray) -> np.ndarray:
        """:math:`H(u)` (NaN when an integration failed)."""
        return self.evaluate(u).residual

    def jacobian(self, u: np.ndarray) -> np.ndarray:
        """:math:`H_u`, ``(nm + 1, nm + 2)``."""
        return self.evaluate(u).jacobian

    @staticmethod
    def blocks_from_jacobian(jac: np.ndarray, n: int, m: int) -> list[np.ndarray]:
        """The segment blocks :math:`\\Phi_i` read back from :math:`H_u`."""
        out = []
        for i in range(m):
            b = jac[i * n:(i + 1) * n, i * n:(i + 1) * n].copy()
            if m == 1:
                b += np.eye(n)
            out.append(b)
        return out

    def initial_unknowns(self, x0: np.ndarray, T: float, p: float) -> np.ndarray:
        """Unknowns from one point ``x0`` of a (near-)cycle of period ``T``: the segment
        starts are the integrated orbit at ``i T / m``."""
        n, m = self.n, self.m
        u = np.empty(self.size)
        pv = self.p.copy()
        pv[self.j] = p
        x = np.array(x0, dtype=float)
        y0 = self._y0[:1].copy()
        for i in range(m):
            u[i * n:(i + 1) * n] = x
            if i == m - 1:
                break
            y0[0, :n] = x
            y0[0, n:] = 0.0
            y_end = np.empty_like(y0)
            status = np.zeros(1, dtype=np.int64)
            _segments(self._f, T / m, self.rtol, self.atol, math.inf, self.max_steps, y0,
                      self._kernel_params(pv), np.empty(0), y_end, status, 0, np.empty((1, 0)))
            if status[0] < 0:
                raise ValueError(f"the initial orbit could not be integrated: "
                                 f"{STATUS_MESSAGES.get(int(status[0]), 'failure')}")
            x = y_end[0, :n]
        u[-2] = T
        u[-1] = p
        return u
