r"""Continuation of periodic orbits (cycles) of flows in one parameter.

:func:`continue_cycle` follows a branch of cycles of :math:`\dot y = f(y; p)` by
pseudo-arclength continuation (:func:`dynsys.analysis.continuation.arclength.trace`) of the multiple
shooting system of :mod:`dynsys.analysis.orbits.shooting`: unknowns
:math:`u = (x_0, \dots, x_{m-1}, T, p)`, equations
:math:`\varphi_{T/m}(x_i) = x_{i+1}` (cyclically) and the phase condition
:math:`f_k(x_0) = 0`, with the exact Jacobian from the compiled variational and
parameter-sensitivity equations.  At every point the Floquet multipliers are computed from
the segment blocks by the periodic QR algorithm (:mod:`dynsys.analysis.orbits.floquet`), so that
multipliers of size :math:`10^{-8}` and :math:`10^{8}` are both accurate.

Starts
------
``source`` is one of

* a ``"hopf"`` :class:`~dynsys.analysis.continuation.branch.SpecialPoint` (of
  :func:`~dynsys.analysis.continuation.equilibria.continue_equilibrium`): the cycle of small
  amplitude
  :math:`r` is predicted by the Hopf normal form [1]_ (sec. 3.5),

  .. math::

      x(t) \approx x_e + 2r\,\Re\bigl(q\,e^{i\omega t}\bigr),\qquad
      p - p_H \approx -\frac{\omega\,\ell_1}{d}\,r^2,\qquad T \approx 2\pi/\omega,

  with the critical eigenvector :math:`Aq = i\omega q`, :math:`\lVert q\rVert = 1`, the
  first Lyapunov coefficient :math:`\ell_1` of ``sp.data`` (MatCont's normalisation) and the
  transversality :math:`d = \mathrm d\,\Re\lambda/\mathrm dp` (by differences of the
  equilibrium's eigenvalue); the prediction is corrected with the amplitude
  :math:`\langle x_0 - x_e, \Re q\rangle` fixed and :math:`p` free, so a wrong sign of
  :math:`\ell_1` cannot send Newton back to the equilibrium;
* a :class:`~dynsys.analysis.orbits.periodic.PeriodicOrbit` (:func:`find_periodic_orbit`);
* a ``"period_doubling"`` special point of a periodic :class:`Branch` (branch switching):
  the doubled cycle starts from :math:`x_{PD} + h v` with period :math:`2T`, :math:`v` the
  eigenvector of the multiplier :math:`-1` (``sp.data["eigenvector"]``), corrected with
  :math:`\langle x_0 - x_{PD}, v\rangle = h` fixed; the first tangent points away from the
  primary cycle.

Test functions and special points (``data``: ``period``, ``multiplier``):

====================  ======================================================  ================
type                  test function (non-trivial multipliers :math:`\mu_i`)   data
====================  ======================================================  ================
``fold_of_cycles``    :math:`\dot p` (last tangent component)                 multiplier ≈ 1
``period_doubling``   :math:`\Re\prod_i (1+\mu_i)`                            multiplier ≈ −1,
                                                                              eigenvector
``neimark_sacker``    :math:`\Re\prod_{i<j}(\mu_i\mu_j-1)`, kept only if a    multiplier
                      complex pair lies on the unit circle                    ``[re, im]``,
                                                                              angle
====================  ======================================================  ================

The trivial multiplier (the one nearest 1) is left out of the tests and of the stability.

References
----------
.. [1] Yu. A. Kuznetsov, *Elements of Applied Bifurcation Theory*, 3rd ed. (Springer, 2004),
   sec. 3.5 (Hopf normal form), 10.3 (continuation of cycles), 10.3.3 (branch switching at
   period doubling).
.. [2] E. J. Doedel et al., *AUTO-07P* (Concordia University, 2007), ch. 6.
.. [3] R. Seydel, *Practical Bifurcation and Stability Analysis*, 3rd ed. (Springer, 2010),
   ch. 7.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from dynsys import _moved
from dynsys.analysis.continuation.arclength import trace
from dynsys.analysis.continuation.branch import Branch, SpecialPoint, branch_from_curve
from dynsys.analysis.continuation.collocation_legs import Legs, trace_legs
from dynsys.analysis.continuation.curve import (
    REACHED_BOUND,
    ArclengthOptions,
    Curve,
    Event,
)
from dynsys.analysis.continuation.cycle_tests import (
    CyclePoint,
    _nontrivial,
    cycle_multipliers,
    multiplier_tests,
)
from dynsys.analysis.continuation.equilibria import _number
from dynsys.analysis.continuation.problem import ContinuationProblem, null_vector
from dynsys.analysis.orbits.collocation import (
    DEFAULT_DEGREE,
    DEFAULT_INTERVALS,
    MAX_DEGREE,
    Collocation,
)
from dynsys.analysis.orbits.periodic import PeriodicOrbit
from dynsys.analysis.orbits.shooting import MAX_SEGMENTS, MultipleShooting
from dynsys.core import limits
from dynsys.core.model import Model
from dynsys.core.results import make_meta
from dynsys.core.system import Params

__all__ = ["DEFAULT_SEGMENTS", "MAX_INTERVALS", "METHODS", "continue_cycle",
           "cycle_multipliers"]

#: Default number of shooting segments (measured in ``notes/issue-9-cycles.md``).
DEFAULT_SEGMENTS = 4

_TEST_TYPES = ("fold_of_cycles", "period_doubling", "neimark_sacker")

#: The discretisations of the cycles: multiple shooting and orthogonal collocation.
METHODS = ("shooting", "collocation")
#: Upper limit of the number of collocation intervals.
MAX_INTERVALS = 5000

#: A discretisation of the cycles: the shooting problem or the collocation problem.
Discretisation = MultipleShooting | Collocation


@dataclasses.dataclass(frozen=True)
class _Method:
    """The discretisation chosen and its sizes."""

    name: str
    segments: int
    intervals: int
    degree: int

    def make(self, model: Model, param: str, pvec: np.ndarray, phase: int,
             integ: dict) -> Discretisation:
        if self.name == "collocation":
            return Collocation(model, param, pvec, self.intervals, self.degree, phase)
        return MultipleShooting(model, param, pvec, self.segments, phase, **integ)



# ------------------------------------------------------------------------ checks
def _positive(value: Any, what: str) -> float:
    v = _number(value, what)
    if v <= 0:
        raise ValueError(f"{what} must be > 0, got {value!r}")
    return v


def _param_vector(model: Model, base: Mapping[str, float] | None, params: Params) -> np.ndarray:
    merged: dict[str, float] = {}
    if base:
        merged.update({k: float(v) for k, v in base.items() if k in model.param_names})
    if params is not None:
        if not isinstance(params, Mapping):
            raise TypeError(f"params must be a mapping name -> value, got "
                            f"{type(params).__name__}")
        for k, v in params.items():
            if k not in model.param_names:
                raise ValueError(f"unknown parameter {k!r} for model {model.name!r}; valid: "
                                 f"{', '.join(model.param_names)}")
            merged[k] = _number(v, f"parameter {k!r}")
    return model.param_vector(merged)


# ---------------------------------------------------------------- Newton helper
def _bordered_newton(sh: Discretisation, u: np.ndarray, row: np.ndarray, target: float,
                     tol: float, max_iter: int = 40) -> np.ndarray | None:
    """Newton on ``H(u) = 0, row . u = target`` (square; a sparse LU for collocation);
    ``None`` if it fails."""
    u = u.copy()
    for _ in range(max_iter):
        ev = sh.evaluate(u)
        if ev.status < 0:
            return None
        r = np.append(ev.residual, row @ u - target)
        if np.max(np.abs(r)) <= tol:
            return u
        if isinstance(sh, Collocation):
            du = sh.solve_bordered(ev.jacobian, row, r)
            if du is None:
                return None
        else:
            a = np.vstack([ev.jacobian, row])
            try:
                du = np.linalg.solve(a, r)
            except np.linalg.LinAlgError:
                return None
        if not np.all(np.isfinite(du)):
            return None
        # damp huge steps (the start guesses are close; a big step means divergence)
        scale = np.max(np.abs(du)) / (0.5 * (1.0 + np.max(np.abs(u))))
        u -= du / max(1.0, scale)
    ev = sh.evaluate(u)
    r = np.append(ev.residual, row @ u - target)
    return u if ev.status >= 0 and np.max(np.abs(r)) <= 10 * tol else None


def _tangent_along(sh: Discretisation, u: np.ndarray, row: np.ndarray) -> np.ndarray:
    """Unit null vector of ``H_u`` at ``u`` with ``row . t > 0``."""
    t = null_vector(sh.evaluate(u).jacobian)
    return -t if row @ t < 0 else t


# ---------------------------------------------------------------- starts
def _hopf_start(model: Model, sp: SpecialPoint, param: str, pvec: np.ndarray,
                amplitude: float | None, method: _Method, integ: dict, tol: float
                ) -> tuple[Discretisation, np.ndarray, np.ndarray, dict]:
    cm = model.compiled
    j = model.param_names.index(param)
    xe = np.asarray(sp.state, dtype=float)
    if xe.shape != (model.dim,) or not np.all(np.isfinite(xe)):
        raise ValueError(f"the hopf point's state must be {model.dim} finite numbers")
    a = cm.eval_jac(0.0, xe, pvec)
    ev, vr = np.linalg.eig(a)
    cand = [k for k in range(ev.size) if ev[k].imag > 1e-12]
    if not cand:
        raise ValueError("the Jacobian at the hopf point has no complex pair: not a Hopf point")
    freq = sp.data.get("frequency") if isinstance(sp.data, Mapping) else None
    if freq is not None and math.isfinite(float(freq)) and float(freq) > 0:
        k = min(cand, key=lambda k: abs(ev[k] - 1j * float(freq)))
    else:
        k = min(cand, key=lambda k: abs(ev[k].real) / (1.0 + abs(ev[k])))
    omega = float(ev[k].imag)
    q = vr[:, k] / np.linalg.norm(vr[:, k])
    phase = int(np.argmax(np.abs(q)))
    q = q * np.exp(-1j * np.angle(q[phase]))  # q_k real > 0: x_k is maximal at t = 0
    r = amplitude if amplitude is not None else 1e-2 * (1.0 + float(np.max(np.abs(xe))))
    # transversality d = d Re(lambda)/dp by central differences along the equilibria
    p0 = float(pvec[j])
    dpar = 1e-6 * max(1.0, abs(p0))
    re = []
    for s in (-1.0, 1.0):
        pv = pvec.copy()
        pv[j] = p0 + s * dpar
        x = xe.copy()
        for _ in range(20):
            fx = cm.eval_rhs(0.0, x, pv)
            try:
                dx = np.linalg.solve(cm.eval_jac(0.0, x, pv), fx)
            except np.linalg.LinAlgError:
                break
            x = x - dx
            if np.max(np.abs(dx)) <= 1e-15 * (1.0 + np.max(np.abs(x))):
                break  # converged to rounding: further steps change nothing
        evs = np.linalg.eigvals(cm.eval_jac(0.0, x, pv))
        re.append(float(evs[np.argmin(np.abs(evs - ev[k]))].real))
    d = (re[1] - re[0]) / (2 * dpar)
    l1 = sp.data.get("first_lyapunov") if isinstance(sp.data, Mapping) else None
    dp = 0.0
    if l1 is not None and math.isfinite(float(l1)) and d != 0 and math.isfinite(d):
        dp = -omega * float(l1) * r * r / d
    T = 2 * math.pi / omega
    sh = method.make(model, param, pvec, phase, integ)
    n = model.dim
    u = np.empty(sh.size)
    if isinstance(sh, Collocation):
        u[:-2] = (xe[None, :] + 2 * r * (q[None, :] * np.exp(2j * math.pi * sh.nodes)[:, None]
                                         ).real).ravel()
    else:
        segments = sh.m
        for i in range(segments):
            u[i * n:(i + 1) * n] = xe + 2 * r * (q * np.exp(2j * math.pi * i / segments)).real
    u[-2] = T
    u[-1] = p0 + dp
    row = np.zeros(sh.size)
    row[:n] = q.real / np.linalg.norm(q.real)
    target = float(row[:n] @ xe + 2 * r * (row[:n] @ q.real))
    uc = _bordered_newton(sh, u, row, target, tol)
    if uc is None:
        raise ValueError(f"the cycle start at the hopf point ({param} = {p0:.10g}) does not "
                         f"converge for amplitude {r:g}; try a smaller or larger amplitude")
    t = _tangent_along(sh, uc, row)
    info = {"start": "hopf", "hopf_param": p0, "frequency": omega, "amplitude": r,
            "transversality": d, "first_lyapunov": None if l1 is None else float(l1),
            "predicted_param": p0 + dp}
    return sh, uc, t, info


def _phase_of_orbit(model: Model, x0: np.ndarray, T: float, pvec: np.ndarray,
                    integ: dict) -> tuple[int, np.ndarray]:
    """Component of largest amplitude and the orbit point where it is maximal."""
    from dynsys.integration.drivers import integrate

    tr = integrate(model, x0, (0.0, T), pvec, t_eval=np.linspace(0.0, T, 401),
                   rtol=integ["rtol"], atol=integ["atol"])
    if tr.status[0] < 0:
        raise ValueError(f"the orbit could not be integrated: {tr.message[0]}")
    y = tr.y[0]
    periods = np.array([s.period or 0.0 for s in model.states])
    amp = np.where(periods > 0, -1.0, y.max(axis=0) - y.min(axis=0))
    k = int(np.argmax(amp))
    return k, y[int(np.argmax(y[:, k]))]


def _orbit_start(model: Model, orbit: PeriodicOrbit, param: str, pvec: np.ndarray,
                 method: _Method, integ: dict) -> tuple[Discretisation, np.ndarray, dict]:
    if orbit.kind != "ode":
        raise ValueError("continue_cycle follows cycles of flows; the PeriodicOrbit is of a map")
    if not orbit.success:
        raise ValueError(f"the PeriodicOrbit did not converge ({orbit.message}); find the "
                         "orbit first")
    x0 = np.asarray(orbit.point, dtype=float)
    T = float(orbit.period)
    if x0.shape != (model.dim,) or not np.all(np.isfinite(x0)) or not (math.isfinite(T)
                                                                        and T > 0):
        raise ValueError("the PeriodicOrbit's point/period do not fit the model")
    phase, xk = _phase_of_orbit(model, x0, T, pvec, integ)
    j = model.param_names.index(param)
    sh = method.make(model, param, pvec, phase, integ)
    u = sh.initial_unknowns(xk, T, float(pvec[j]))
    return sh, u, {"start": "periodic_orbit", "period": T}


def _pd_start(model: Model, sp: SpecialPoint, param: str, pvec: np.ndarray,
              amplitude: float | None, method: _Method, integ: dict, tol: float
              ) -> tuple[Discretisation, np.ndarray, np.ndarray, dict]:
    data = sp.data if isinstance(sp.data, Mapping) else {}
    try:
        T = float(data["period"])
        v = np.asarray(data["eigenvector"], dtype=float).reshape(-1)
    except (KeyError, TypeError, ValueError):
        raise ValueError("the period_doubling point needs data 'period' and a real "
                         "'eigenvector' (points of continue_cycle have them)") from None
    x = np.asarray(sp.state, dtype=float)
    if x.shape != (model.dim,) or v.shape != (model.dim,) or not (
            np.all(np.isfinite(x)) and np.all(np.isfinite(v)) and math.isfinite(T) and T > 0):
        raise ValueError("the period_doubling point's state/eigenvector/period do not fit "
                         "the model")
    v = v / np.linalg.norm(v)
    h = amplitude if amplitude is not None else 1e-2 * (1.0 + float(np.max(np.abs(x))))
    phase = int(data.get("phase", int(np.argmax(np.abs(v)))))
    j = model.param_names.index(param)
    sh = method.make(model, param, pvec, phase, integ)
    p0 = float(pvec[j])
    n = model.dim
    row = np.zeros(sh.size)
    row[:n] = v
    uc = None
    tried = []
    # the given (or default) offset first, then smaller ones if Newton fails
    for hh in ((h,) if amplitude is not None else (h, h / 4, h / 16)):
        tried.append(hh)
        try:
            u = sh.initial_unknowns(x + hh * v, 2 * T, p0)
        except ValueError:
            continue
        uc = _bordered_newton(sh, u, row, float(v @ x + hh), tol)
        if uc is None:
            continue
        # not the primary cycle traversed twice: its two halves must differ
        halves = _halves(sh, uc)
        if halves is not None and np.max(np.abs(halves[0] - halves[1])) < 0.1 * hh:
            uc = None
            continue
        h = hh
        break
    if uc is None:
        raise ValueError(f"the doubled cycle at the period doubling ({param} = {p0:.10g}) "
                         f"does not converge for the offsets {', '.join(f'{a:.3g}' for a in tried)}"
                         "; try another amplitude")
    t = _tangent_along(sh, uc, row)
    return sh, uc, t, {"start": "period_doubling", "pd_param": p0, "primary_period": T,
                       "amplitude": h}


def _halves(sh: Discretisation, u: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The two halves of a cycle's samples (segment starts, or nodes of a uniform mesh),
    ``None`` when the discretisation does not split into two equal halves."""
    n = sh.n
    if isinstance(sh, Collocation):
        xs = u[:sh.size - 2].reshape(-1, n)[:-1]
        k = xs.shape[0]
        if k % 2 or not np.allclose(sh.nodes[k // 2:-1] - sh.nodes[:k // 2], 0.5):
            return None
        return xs[:k // 2], xs[k // 2:]
    segments = sh.m
    if segments % 2:
        return None
    xs = u[:n * segments].reshape(segments, n)
    return xs[: segments // 2], xs[segments // 2:]


# ---------------------------------------------------------------- post-processing
def _amplitude(sh: Discretisation | Legs, memo: dict[bytes, CyclePoint], u: np.ndarray
               ) -> float:
    """Max - min of the first state over a period (201 samples) of the cycle at ``u``: kept
    in ``memo`` when the tests were evaluated there, else evaluated."""
    kept = memo.get(np.ascontiguousarray(u).tobytes())
    if kept is not None:
        return kept.amplitude
    if isinstance(sh, Legs):
        return sh.at(u).amplitude(u)
    return sh.evaluate(u).amplitude


def _special_point(sh: MultipleShooting | Legs, typ: str, index: int, u: np.ndarray,
                   converged: bool, pvec: np.ndarray, param: str) -> SpecialPoint | None:
    n = sh.n
    ev = sh.evaluate(u)
    x, T, p = sh.split(u)
    mu = cycle_multipliers(list(ev.blocks)) if ev.blocks else np.full(n, np.nan + 0j)
    nt, _ = _nontrivial(mu)
    data: dict[str, Any] = {"period": T, "phase": sh.phase}
    if isinstance(sh, Legs):
        data.update(intervals=sh.intervals, degree=sh.degree)
    else:
        data["segments"] = sh.m
    if typ == "fold_of_cycles":
        c = nt[np.argmin(np.abs(nt - 1.0))] if nt.size else np.nan
        data["multiplier"] = float(np.real(c))
    elif typ == "period_doubling":
        c = nt[np.argmin(np.abs(nt + 1.0))] if nt.size else np.nan
        data["multiplier"] = float(np.real(c))
        mono = np.eye(n)
        for b in ev.blocks:
            mono = b @ mono
        _, _, vt = np.linalg.svd(mono + np.eye(n))
        vec = vt[-1]
        data["eigenvector"] = (vec / np.linalg.norm(vec)).tolist()
    else:
        pair = [z for z in nt if abs(z.imag) > 1e-6]
        if not pair:
            return None  # a real pair with mu_i mu_j = 1: not a torus bifurcation
        c = min(pair, key=lambda z: abs(abs(z) - 1.0))
        if abs(abs(c) - 1.0) > 1e-3:
            return None
        c = complex(c.real, abs(c.imag))
        data["multiplier"] = [c.real, c.imag]
        data["angle"] = float(np.angle(c))
    params = {name: float(v) for name, v in zip(sh.model.param_names, sh.params_at(u))}
    return SpecialPoint(typ, int(index), float(p), x[0].copy(), params, data,
                        status=0 if converged else -1,
                        message=f"{typ} located" if converged else
                        f"{typ} detected; location did not converge",
                        meta=make_meta("test-function zero on a cycle branch", params,
                                       parameter=param, model=sh.model.name))


# ---------------------------------------------------------------- main entry
@_moved.renamed(system="model")
def continue_cycle(
    model: Model,
    source: SpecialPoint | PeriodicOrbit,
    param: str,
    stop: float,
    *,
    params: Params = None,
    amplitude: float | None = None,
    segments: int | None = None,
    options: ArclengthOptions | None = None,
    tests: bool = True,
    rtol: float = 1e-10,
    atol: float = 1e-12,
    max_period: float | None = None,
    method: str = "shooting",
    intervals: int | None = None,
    degree: int = DEFAULT_DEGREE,
) -> Branch:
    r"""Follow a branch of periodic orbits of a flow in ``param`` (module text).

    Parameters
    ----------
    model
        A flow (:class:`~dynsys.core.model.Model` with ``kind == "ode"``), autonomous.
    source
        A ``"hopf"`` or ``"period_doubling"``
        :class:`~dynsys.analysis.continuation.branch.SpecialPoint`,
        or a converged :class:`~dynsys.analysis.orbits.periodic.PeriodicOrbit`.
    param
        The continued parameter.
    stop
        The run stops when ``param`` reaches ``stop``, or the same distance on the other side
        of the start (so that a branch folding back is followed), the period exceeds
        ``max_period``, or after ``options.max_points`` points.
    params
        Parameter values (mapping) overriding those of the source: ``sp.params`` (special
        points: the full parameter point, so ``param`` starts at its value there, ``sp.param``
        if it is missing), the orbit's ``meta["params"]`` (periodic orbits), else the model
        defaults.  Overriding a parameter of a special point moves away from it: the start
        is then only a guess.
    amplitude
        Start amplitude: the normal-form radius :math:`r` at a Hopf point
        (:math:`x\approx x_e + 2r\Re(q e^{i\omega t})`, :math:`\lVert q\rVert = 1`), the
        offset :math:`h` along the eigenvector at a period doubling; default
        :math:`10^{-2}(1 + \max|x|)`.
    segments
        Number of shooting segments :math:`m` (1: single shooting; default
        :data:`DEFAULT_SEGMENTS`, and at a period doubling twice the primary branch's, at
        most 64, so that the segments keep their length).  At most
        :data:`~dynsys.analysis.orbits.shooting.MAX_SEGMENTS`.
    options
        :class:`~dynsys.analysis.continuation.curve.ArclengthOptions`; default ``ds = 0.01``,
        ``ds_max = 0.2``, ``newton_tol = 1e-9`` (the integration tolerances bound the
        attainable residual), ``max_points = 500``.
    tests
        Detect and locate the special points (the end of the branch at a Hopf point, where the
        cycles shrink to an equilibrium, is found either way).
    rtol, atol
        DOPRI5 tolerances of the segment integrations.
    max_period
        Stop when the period exceeds this (default 50 times the start period): a branch
        approaching a homoclinic orbit.
    method
        ``"shooting"`` (multiple shooting, :mod:`dynsys.analysis.orbits.shooting`) or
        ``"collocation"`` (orthogonal collocation, :mod:`dynsys.analysis.orbits.collocation`:
        a sparse Jacobian, no state-transition matrices, for large models and long or very
        unstable cycles).  Collocation runs in legs of a few points and adapts the mesh to the
        last point of each leg (the step size is kept from leg to leg); ``segments``, ``rtol``
        and ``atol`` do not apply to it.
    intervals
        Number of collocation mesh intervals :math:`N` (default
        :data:`~dynsys.analysis.orbits.collocation.DEFAULT_INTERVALS`, and at a period
        doubling twice the primary branch's); at most :data:`MAX_INTERVALS`.
    degree
        Degree :math:`m` of the collocation polynomials (Gauss points per interval), 1 to
        :data:`~dynsys.analysis.orbits.collocation.MAX_DEGREE`.

    Returns
    -------
    Branch
        ``kind = "periodic"``; ``states`` are :math:`x_0` (an extremum of the phase component
        along the cycle), ``eigenvalues`` the Floquet multipliers (incl. the trivial one),
        ``stable`` whether all non-trivial ones satisfy :math:`|\mu| < 1`, ``period`` and
        ``amplitude`` (max − min of the first state over a period).  ``status`` is the
        :mod:`~dynsys.analysis.continuation.arclength` code; a Newton failure or a step underflow is
        reported there, never a jump to another branch.  ``meta`` holds the start
        (``meta["start"]``), segments (collocation: ``discretisation``, ``intervals``, ``degree``
        and the last ``mesh``) and phase component.

    Raises
    ------
    TypeError
        ``system`` is not a Model, ``source`` not a SpecialPoint/PeriodicOrbit, a number of
        the wrong type.
    ValueError
        A map or non-autonomous model, an unknown parameter, a special point of another
        type, non-finite values, a start that does not converge.
    """
    if not isinstance(model, Model):
        raise TypeError(f"continue_cycle takes a dynsys Model, got {type(model).__name__}")
    if model.kind != "ode":
        raise ValueError(f"model {model.name!r} is a map: continue its period-k points with "
                         "continue_equilibrium on the iterated map instead")
    if not model.is_autonomous:
        raise ValueError(f"model {model.name!r} is not autonomous")
    if not isinstance(param, str) or param not in model.param_names:
        raise ValueError(f"unknown parameter {param!r} for model {model.name!r}; valid: "
                         f"{', '.join(model.param_names) or '(none)'}")
    used = set().union(*(e.free_symbols for e in model.equations))
    cyclic = [s.name for s in model.states if s.period and s.symbol not in used]
    if cyclic:
        raise ValueError(f"the angle state(s) {', '.join(cyclic)} appear in no equation: every "
                         "shift of them is another cycle (a continuous symmetry), so the cycles "
                         "are not isolated; continue the model without them (they can be "
                         "integrated afterwards)")
    if not isinstance(source, SpecialPoint | PeriodicOrbit):
        raise TypeError("source must be a 'hopf' or 'period_doubling' SpecialPoint or a "
                        f"PeriodicOrbit, got {type(source).__name__}")
    stop_v = _number(stop, "stop")
    if amplitude is not None:
        amplitude = _positive(amplitude, "amplitude")
    if segments is None:
        segments = DEFAULT_SEGMENTS
        if isinstance(source, SpecialPoint) and source.type == "period_doubling":
            m_src = source.data.get("segments") if isinstance(source.data, Mapping) else None
            if isinstance(m_src, int | np.integer) and not isinstance(m_src, bool):
                segments = min(2 * int(m_src), 64)
    segments = limits.check_count("segments", segments, MAX_SEGMENTS, minimum=1)
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if intervals is None:
        intervals = DEFAULT_INTERVALS
        if isinstance(source, SpecialPoint) and source.type == "period_doubling":
            n_src = source.data.get("intervals") if isinstance(source.data, Mapping) else None
            if isinstance(n_src, int | np.integer) and not isinstance(n_src, bool):
                intervals = min(2 * int(n_src), 8 * DEFAULT_INTERVALS)
    intervals = limits.check_count("intervals", intervals, MAX_INTERVALS, minimum=1)
    degree = limits.check_count("degree", degree, MAX_DEGREE, minimum=1)
    disc = _Method(method, segments, intervals, degree)
    rtol = _positive(rtol, "rtol")
    atol = _positive(atol, "atol")
    if options is None:
        options = ArclengthOptions(ds=1e-2, ds_max=0.2, newton_tol=1e-9, max_points=500)
    elif not isinstance(options, ArclengthOptions):
        raise TypeError(f"options must be ArclengthOptions, got {type(options).__name__}")
    with _small_blas():
        return _continue(model, source, param, stop_v, params, amplitude, disc, options,
                         tests, {"rtol": rtol, "atol": atol}, max_period)


def _small_blas() -> Any:
    """One BLAS thread while continuing: the dense systems are small (``nm + 2`` unknowns) and
    a multi-threaded OpenBLAS on a loaded machine makes a 130x130 solve 15-400 times slower
    (measured: 0.3 ms single-threaded, 5-130 ms with 2 threads and other jobs running)."""
    from threadpoolctl import threadpool_limits

    return threadpool_limits(1, user_api="blas")


def _continue(system: Model, source: SpecialPoint | PeriodicOrbit, param: str, stop_v: float,
              params: Params, amplitude: float | None, method: _Method,
              options: ArclengthOptions, tests: bool, integ: dict,
              max_period: float | None) -> Branch:
    j = system.param_names.index(param)
    tol = float(options.newton_tol)

    if isinstance(source, SpecialPoint):
        if source.type not in ("hopf", "period_doubling"):
            raise ValueError(f"a cycle branch starts at a 'hopf' or 'period_doubling' point, "
                             f"not at a {source.type!r} point")
        base = dict(source.params)
        if param not in base:  # sp.params is the full point; else sp.param is the value
            base[param] = _number(source.param, "the special point's param")
        pvec = _param_vector(system, base, params)
        if source.type == "hopf":
            sh, u0, t0, info = _hopf_start(system, source, param, pvec, amplitude, method,
                                           integ, tol)
            p_h = float(source.param)
            # a stop on the cycles' side must lie beyond the first cycle: shrink the start
            # amplitude (the offset from the Hopf point scales with its square) until it does
            # (a stop on the other side is reached only if the branch folds back)
            r = float(info.get("amplitude", 0.0)) if amplitude is None else float(amplitude)
            for _ in range(8):
                if (u0[-1] - p_h) * (stop_v - p_h) <= 0 or \
                        abs(u0[-1] - p_h) < abs(stop_v - p_h) or not r > 0:
                    break
                r /= 4.0
                sh, u0, t0, info = _hopf_start(system, source, param, pvec, r, method,
                                               integ, tol)
            if (u0[-1] - p_h) * (stop_v - p_h) > 0 and abs(u0[-1] - p_h) >= abs(stop_v - p_h):
                raise ValueError(f"stop = {stop_v:g} is too close to the Hopf point "
                                 f"{param} = {p_h:.10g} for a first cycle before it")
        else:
            sh, u0, t0, info = _pd_start(system, source, param, pvec, amplitude, method,
                                         integ, tol)
        direction, tangent = 1, t0
    else:
        base = source.meta.get("params") if isinstance(source.meta, Mapping) else None
        pvec = _param_vector(system, base, params)
        sh, u0, info = _orbit_start(system, source, param, pvec, method, integ)
        direction, tangent = (1 if stop_v >= pvec[j] else -1), None
    p_start = float(u0[-1])
    if stop_v == p_start:
        raise ValueError(f"stop equals the start value {p_start:g} of {param!r}")
    span = abs(stop_v - p_start)
    lo, hi = min(p_start, stop_v), max(p_start, stop_v)
    lo, hi = (lo - span, hi) if stop_v > p_start else (lo, hi + span)
    T0 = float(u0[-2])
    maxT = _positive(max_period, "max_period") if max_period is not None else 50.0 * T0
    bounds = [(sh.size - 1, lo, hi), (sh.size - 2, 0.0, maxT)]
    if isinstance(sh, Collocation):
        legs = trace_legs(sh, u0, direction, tangent, bounds, options, tests)
        return _branch(system, legs, legs.curve, param, legs.memo, info, options, tests)

    # The arclength norm would count the cycle m times (once per segment start): continue in
    # w = u / scale with the segment starts divided by sqrt(m), so that the step sizes mean the
    # same for any number of segments.
    scale = np.ones(sh.size)
    scale[:sh.n * sh.m] = math.sqrt(sh.m)
    memo: dict[bytes, CyclePoint] = {}

    def res_w(w: np.ndarray) -> np.ndarray:
        return sh.residual(w * scale)

    def jac_w(w: np.ndarray) -> np.ndarray:
        return sh.jacobian(w * scale) * scale

    at_u = multiplier_tests(sh.evaluate, memo, tests)

    def test_fn(w: np.ndarray, jac: np.ndarray, t: np.ndarray) -> np.ndarray:
        return at_u(np.ascontiguousarray(w * scale), t)

    def unit(t: np.ndarray) -> np.ndarray:
        t = t * scale
        return t / np.linalg.norm(t, axis=-1, keepdims=True)

    problem = ContinuationProblem(res_w, jac_w, tests=test_fn, corrector=sh.corrector(scale))
    curve_w: Curve = trace(problem, u0 / scale,
                           direction=direction,
                           tangent=None if tangent is None else tangent / scale, bounds=bounds,
                           locate=True, options=options)
    curve = Curve(curve_w.u * scale, unit(curve_w.tangent), curve_w.tests,
                  tuple(Event(e.test, e.index, e.u * scale, unit(e.tangent), e.converged)
                        for e in curve_w.events), curve_w.status, curve_w.message)
    return _branch(system, sh, curve, param, memo, info, options, tests)


def _truncate_at_hopf(sh: MultipleShooting | Legs, curve: Curve,
                      memo: dict[bytes, CyclePoint]) -> tuple[Curve, Any]:
    """Cut the curve where the cycles shrink to an equilibrium (another Hopf point).

    There the branch passes through zero amplitude and retraces itself (phase-shifted): the
    fold test changes sign at a cycle of vanishing amplitude.  The curve is cut at that event
    (its located point becomes the last point)."""
    amp_max = 0.0
    folds = [e for e in curve.events if e.test == 0]
    if not folds:
        return curve, None
    amps = {}
    for e in folds:
        upto = curve.u[: e.index + 1]
        for i, u in enumerate(upto):
            if i not in amps:
                amps[i] = _amplitude(sh, memo, u)
        amp_max = max(amps[i] for i in range(e.index + 1))
        a = _amplitude(sh, memo, e.u)
        if amp_max > 0 and a < 1e-3 * amp_max:
            k = e.index + 1
            u = np.vstack([curve.u[:k], e.u])
            t = np.vstack([curve.tangent[:k], e.tangent])
            g = curve.tests[:k + 1].copy()
            events = tuple(x for x in curve.events if x.index < e.index
                           or (x.index == e.index and x is not e and x.test != 0
                               and np.linalg.norm(x.u - curve.u[e.index])
                               < np.linalg.norm(e.u - curve.u[e.index])))
            return Curve(u, t, g, events, 0, curve.message), e
    return curve, None


def _branch(model: Model, sh: MultipleShooting | Legs, curve: Curve, param: str,
            memo: dict[bytes, CyclePoint], info: dict, options: ArclengthOptions,
            tests: bool) -> Branch:
    n = sh.n
    curve, hopf_end = _truncate_at_hopf(sh, curve, memo)
    N = curve.u.shape[0]
    states = curve.u[:, :n].copy()
    periods = curve.u[:, -2].copy()
    pvals = curve.u[:, -1].copy()
    eig = np.empty((N, n), dtype=complex)
    stable = np.empty(N, dtype=bool)
    amp = np.empty(N)
    for i, u in enumerate(curve.u):
        kept = memo.get(np.ascontiguousarray(u).tobytes())
        if kept is None:
            ev = sh.evaluate(u)
            mu = cycle_multipliers(list(ev.blocks)) if ev.blocks else np.full(n, np.nan + 0j)
            kept = CyclePoint(mu, float(ev.amplitude))
        eig[i] = kept.multipliers
        nt, _ = _nontrivial(kept.multipliers)
        stable[i] = bool(np.all(np.abs(nt) < 1.0))
        amp[i] = kept.amplitude
    sps: list[SpecialPoint] = []
    if tests:
        for e in curve.events:
            sp = _special_point(sh, _TEST_TYPES[e.test], e.index, e.u, e.converged, sh.p, param)
            if sp is not None:
                sps.append(sp)
    message = curve.message
    if hopf_end is not None:
        e = hopf_end
        params = {k: float(v) for k, v in zip(model.param_names, sh.params_at(e.u))}
        sps.append(SpecialPoint(
            "hopf", max(N - 2, 0), float(e.u[-1]), e.u[:n].copy(), params,
            {"period": float(e.u[-2]), "frequency": 2 * math.pi / float(e.u[-2]),
             "multiplier": 1.0},
            message="the cycles shrink to an equilibrium: the branch ends at a Hopf point",
            meta=make_meta("end of a cycle branch at a Hopf point", params, parameter=param,
                           model=model.name)))
        message = (f"the cycles shrank to an equilibrium at a Hopf point ({param} = "
                   f"{float(e.u[-1]):.10g}) after {N} points")
    if curve.status == REACHED_BOUND and f"component {sh.size - 2}" in message:
        message = f"the period exceeded max_period ({message}): a homoclinic orbit nearby?"
    if isinstance(sh, Legs):
        method = (f"pseudo-arclength continuation of cycles, orthogonal collocation, "
                  f"{sh.intervals} intervals, degree {sh.degree}, Floquet multipliers by "
                  "condensation and periodic QR")
        extra = {"discretisation": "collocation", "intervals": sh.intervals,
                 "degree": sh.degree, "mesh": sh.last.mesh.tolist(),
                 "mesh_adaptations": sh.adaptations}
    else:
        method = (f"pseudo-arclength continuation of cycles, multiple shooting ({sh.m} "
                  "segments), periodic QR Floquet multipliers")
        extra = {"segments": sh.m, "rtol": sh.rtol, "atol": sh.atol}
    return branch_from_curve(
        "periodic", model, param, None, sh.p, param_values=pvals, states=states,
        stable=stable, eigenvalues=eig, period=periods, amplitude=amp, special_points=sps,
        status=curve.status, message=message, method=method, options=options,
        provenance={"phase_component": sh.phase, "n_evaluations": sh.n_evaluations, **extra,
                    **info})
