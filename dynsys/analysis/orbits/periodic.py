r"""Periodic orbits of flows (shooting) and period-:math:`k` points of maps (Newton).

Flows
-----
A periodic orbit of :math:`\dot y = f(y)` is a zero of the shooting function
with a phase condition,

.. math::

    G(x, T) = \begin{pmatrix} \varphi_T(x) - x \\ n\cdot x - c \end{pmatrix} = 0,
    \qquad
    DG = \begin{pmatrix} \Phi(T) - I & f(\varphi_T(x)) \\ n^{\mathsf T} & 0 \end{pmatrix},

where :math:`\Phi(T) = \partial\varphi_T/\partial x` is the monodromy matrix
obtained by integrating the variational equations :math:`\dot\Phi = J(y)\Phi`,
:math:`\Phi(0) = I` together with the orbit: below
:data:`~dynsys.core.compile.RUNTIME_TANGENT_MIN_DIM` states by the model's generated
:meth:`~dynsys.core.model.Model.tangent` system of :math:`n + n^2` equations, from there on
by the run-time tangent kernel :attr:`~dynsys.core.compile.CompiledModel.tangent` with
:math:`k = n` vectors (:math:`J\Phi` from the structural non-zeros of :math:`J`; nothing of
size :math:`n^2` is derived or compiled), driven by the same compiled DOPRI5 core.  The
hyperplane :math:`n\cdot x = c` is the Poincaré section; Newton's method on :math:`G` is
shooting on the section with the return time as an unknown [1]_ [2]_.  The Floquet
multipliers are the eigenvalues of :math:`\Phi(T)`; one of them is the trivial multiplier 1
(the direction :math:`f`), the others decide stability: a multiplier leaving the unit circle
through :math:`-1` is a period-doubling (flip) bifurcation.

Maps
----
A period-:math:`k` point solves :math:`f^k(x) - x = 0`; Newton uses
:math:`D f^k = J(x_{k-1})\cdots J(x_0)` from the tangent map :math:`(y, Q) \mapsto (f(y),
J(y)\,Q)` (generated, or the run-time kernel from
:data:`~dynsys.core.compile.RUNTIME_TANGENT_MIN_DIM` states on, as for flows).  Its
multipliers are the eigenvalues of that product.

References
----------
.. [1] R. Seydel, *Practical Bifurcation and Stability Analysis*, 3rd ed. (Springer, 2010),
   ch. 7 (shooting, monodromy matrix).
.. [2] T. S. Parker and L. O. Chua, *Practical Numerical Algorithms for Chaotic Systems*
   (Springer, 1989), ch. 4.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from dynsys.analysis.orbits.poincare import PoincareMap
from dynsys.analysis.orbits.shooting import INTEGRATION_FAILED, NOT_CONVERGED, _segments
from dynsys.core import limits
from dynsys.core.compile import RUNTIME_TANGENT_MIN_DIM
from dynsys.core.iteration import _iterate_core
from dynsys.core.model import Model
from dynsys.core.results import Result, flat_attrs, jsonable, make_meta, new_axis
from dynsys.core.system import Params
from dynsys.core.validate import ModelError
from dynsys.integration.drivers import integrate, iterate
from dynsys.integration.events import Hyperplane
from dynsys.integration.inputs import (
    check_backend,
    check_iterations,
    check_span,
    non_negative,
    positive,
)
from dynsys.integration.steps import STATUS_MESSAGES, SUCCESS

if TYPE_CHECKING:
    import xarray

__all__ = ["INTEGRATION_FAILED", "NOT_CONVERGED", "PeriodicOrbit", "find_periodic_orbit",
           "floquet_stability"]




def floquet_stability(multipliers: np.ndarray, trivial: int | None, tol: float = 1e-6) -> str:
    r"""``"stable"``, ``"unstable"`` or ``"non_hyperbolic"`` from the non-trivial multipliers.

    Stable when all :math:`|\mu| < 1 - \text{tol}`, unstable when any
    :math:`|\mu| > 1 + \text{tol}`, otherwise non-hyperbolic.
    """
    mu = np.abs(np.delete(multipliers, trivial) if trivial is not None else multipliers)
    if np.any(mu > 1 + tol):
        return "unstable"
    if np.all(mu < 1 - tol):
        return "stable"
    return "non_hyperbolic"


@dataclass(frozen=True)
class PeriodicOrbit(Result):
    r"""A periodic orbit of a flow or a period-:math:`k` orbit of a map.

    Attributes
    ----------
    point
        A point of the orbit (on the section for flows).
    period
        Period :math:`T` (flows) or :math:`k` (maps).
    multipliers
        Floquet multipliers (eigenvalues of the monodromy matrix / of
        :math:`Df^k`), by decreasing modulus.
    trivial
        Index in ``multipliers`` of the trivial multiplier (the one nearest 1;
        flows only, else ``None``).
    stability
        See :func:`floquet_stability`.
    status
        0 converged; :data:`NOT_CONVERGED` Newton did not converge (then the numbers are the
        last iterate and must not be trusted); :data:`INTEGRATION_FAILED` integration failed.
    message, n_iter, residual
        Diagnostics: :math:`\lVert G\rVert_\infty` at the end.
    kind
        ``"ode"`` or ``"map"``.
    """

    point: np.ndarray = None  # type: ignore[assignment]
    period: float = float("nan")
    multipliers: np.ndarray = None  # type: ignore[assignment]
    trivial: int | None = None
    stability: str = "unknown"
    n_iter: int = 0
    residual: float = float("nan")
    kind: str = "ode"

    @property
    def lyapunov(self) -> np.ndarray:
        r"""Exponents :math:`\ln|\mu_i| / T` (the trivial one is set to exactly 0), decreasing."""
        with np.errstate(divide="ignore"):
            lam = np.log(np.abs(self.multipliers)) / self.period
        if self.trivial is not None:
            lam[self.trivial] = 0.0
        return np.sort(lam)[::-1]

    @property
    def flip(self) -> bool:
        """A real multiplier below -1: the orbit has lost stability by period doubling."""
        mu = self.multipliers
        return bool(np.any((np.abs(mu.imag) < 1e-9) & (mu.real < -1.0)))

    def to_dict(self) -> dict[str, Any]:
        d = super().to_dict()
        d["lyapunov"] = jsonable(self.lyapunov)
        return d

    def to_xarray(self) -> xarray.Dataset:
        """An :class:`xarray.Dataset`: ``point(state)``, complex ``multipliers(multiplier)``,
        ``lyapunov(exponent)`` and the scalars ``period``, ``residual``, ``n_iter``,
        ``status``, ``stability``; ``meta`` as attributes.  The ``state`` coordinate holds the
        state names when ``meta`` records them (orbits from :func:`find_periodic_orbit`),
        else the indices."""
        import xarray as xr

        dim = np.size(self.point)
        return xr.Dataset(
            {"point": ("state", np.asarray(self.point, dtype=float)),
             "multipliers": ("multiplier", np.asarray(self.multipliers, dtype=complex)),
             "lyapunov": ("exponent", self.lyapunov),
             "period": self.period, "residual": self.residual, "n_iter": self.n_iter,
             "status": int(self.status), "stability": self.stability},
            coords={"state": list(self.meta.get("state_names", range(dim))),
                    "multiplier": np.arange(1, np.size(self.multipliers) + 1),
                    "exponent": np.arange(1, np.size(self.multipliers) + 1)},
            attrs=flat_attrs({"kind": self.kind, **self.meta}),
        )

    def plot(self, ax: Any = None) -> Any:
        """Multipliers in the complex plane with the unit circle."""
        ax = new_axis(ax)
        th = np.linspace(0, 2 * np.pi, 200)
        ax.plot(np.cos(th), np.sin(th), "k:", lw=0.8)
        ax.plot(self.multipliers.real, self.multipliers.imag, "o")
        ax.set_aspect("equal")
        ax.set_xlabel(r"Re $\mu$")
        ax.set_ylabel(r"Im $\mu$")
        return ax


def _sort_multipliers(mu: np.ndarray) -> np.ndarray:
    return mu[np.lexsort((-mu.imag, -np.abs(mu)))]


def _variational_step(model: Model, Y: np.ndarray, span: float, p: np.ndarray,
                      integ: dict) -> tuple[np.ndarray, int, str]:
    r"""``Y = [y, Q]`` (``Q`` ``n × n`` row-major) advanced by the tangent dynamics: flows over
    the time ``span`` (DOPRI5 at ``integ``'s tolerances), maps by ``span`` iterations.

    Below :data:`~dynsys.core.compile.RUNTIME_TANGENT_MIN_DIM` states the generated system
    :meth:`~dynsys.core.model.Model.tangent` runs through :func:`integrate` / :func:`iterate`;
    from there on the run-time kernel :attr:`~dynsys.core.compile.CompiledModel.tangent`
    (:math:`\dot Q = J(y)\,Q`, resp. :math:`Q \mapsto J(y)\,Q`) runs through the same
    compiled cores (:func:`~dynsys.analysis.orbits.shooting._segments`, which calls
    :func:`~dynsys.integration.drivers._integrate_core`, and
    :func:`~dynsys.core.iteration._iterate_core`), with the settings :func:`integrate`
    and :func:`iterate` would use.

    Returns
    -------
    Y_end, status, message
        The final state, the integrator's status (``< 0`` failure) and its message.
    """
    if model.dim < RUNTIME_TANGENT_MIN_DIM:
        tangent = model.tangent()
        if model.kind == "map":
            tr = iterate(tangent, Y, int(span), p)
        else:
            tr = integrate(tangent, Y, (0.0, span), p, t_eval=np.empty(0), **integ)
        return tr.y_final[0], int(tr.status[0]), tr.message[0]
    kernel = model.compiled.tangent
    status = np.zeros(3, dtype=np.int64)  # maps: [status, evaluations, iterations]
    if model.kind == "map":
        y_end = np.empty(Y.size)
        _iterate_core(kernel, int(span), 0, int(span), Y, p, math.inf, np.empty((2, Y.size)),
                      y_end, status)
    else:
        if integ.get("backend", "numba") != "numba":
            raise ValueError("the compiled variational equations run on backend='numba' only")
        y_end = np.empty((1, Y.size))
        _segments(kernel, float(span), integ["rtol"], integ["atol"], math.inf,
                  limits.DEFAULT_MAX_STEPS, Y[None, :], p, np.empty(0), y_end, status, 0,
                  np.empty((1, 0)))
        y_end = y_end[0]
    return y_end, int(status[0]), STATUS_MESSAGES.get(int(status[0]), "failure")


def _flow_orbit(model: Model, x: np.ndarray, T: float, normal: np.ndarray, c: float,
                p: np.ndarray, tol: float, max_iter: int, integ: dict) -> tuple:
    n = model.dim
    eye = np.eye(n).ravel()
    res = np.inf
    phi = np.eye(n)
    t_max = 100.0 * T   # a Newton step that grows the period a hundredfold has left the orbit
    for it in range(1, max_iter + 1):
        y_end, status, message = _variational_step(model, np.concatenate([x, eye]), T, p, integ)
        if status < 0:
            return x, T, phi, INTEGRATION_FAILED, f"integration failed: {message}", it, res
        yT = y_end[:n]
        phi = y_end[n:].reshape(n, n)
        r = np.concatenate([model.wrap_difference(yT - x), [normal @ x - c]])
        res = float(np.max(np.abs(r)))
        if res <= tol:
            return x, T, phi, SUCCESS, "converged", it, res
        jac = np.zeros((n + 1, n + 1))
        jac[:n, :n] = phi - np.eye(n)
        jac[:n, n] = model.compiled.eval_rhs(T, yT, p)
        jac[n, :n] = normal
        step = np.linalg.lstsq(jac, -r, rcond=None)[0]
        x = x + step[:n]
        T = T + step[n]
        if not (np.all(np.isfinite(x)) and np.isfinite(T) and 0 < T <= t_max):
            return (x, T, phi, NOT_CONVERGED,
                    "Newton left the domain (non-finite state, or a period <= 0 or over 100 "
                    "times the guess)", it, res)
    return x, T, phi, NOT_CONVERGED, f"no convergence in {max_iter} Newton steps", max_iter, res


def _map_orbit(model: Model, x: np.ndarray, k: int, p: np.ndarray, tol: float,
               max_iter: int) -> tuple:
    n = model.dim
    eye = np.eye(n).ravel()
    res = np.inf
    dfk = np.eye(n)
    for it in range(1, max_iter + 1):
        y_end, status, message = _variational_step(model, np.concatenate([x, eye]), k, p, {})
        if status < 0:
            return x, dfk, INTEGRATION_FAILED, f"iteration failed: {message}", it, res
        yk = y_end[:n]
        dfk = y_end[n:].reshape(n, n)
        r = model.wrap_difference(yk - x)
        res = float(np.max(np.abs(r)))
        if res <= tol:
            return x, dfk, SUCCESS, "converged", it, res
        try:
            x = x + np.linalg.solve(dfk - np.eye(n), -r)
        except np.linalg.LinAlgError:
            return x, dfk, NOT_CONVERGED, "singular Jacobian Df^k - I", it, res
    return x, dfk, NOT_CONVERGED, f"no convergence in {max_iter} Newton steps", max_iter, res


def find_periodic_orbit(
    model: Model,
    y0: np.ndarray,
    params: Params = None,
    *,
    period: float | None = None,
    section: Hyperplane | None = None,
    n_returns: int = 1,
    tol: float = 1e-9,
    max_iter: int = 25,
    rtol: float = 1e-11,
    atol: float = 1e-12,
    max_return_time: float = 1e3,
    stability_tol: float = 1e-6,
    backend: str = "numba",
) -> PeriodicOrbit:
    r"""Locate a periodic orbit near ``y0`` and compute its Floquet multipliers.

    Parameters
    ----------
    model
        A flow or a map.
    y0
        Initial guess (for flows: any point near the orbit).
    params
        Parameter overrides or vector.
    period
        Flows: initial guess of :math:`T` (positive, at most
        :data:`~dynsys.core.limits.MAX_SPAN`); if ``None`` it is measured as the time
        of ``n_returns`` returns to ``section``.  Maps: the period :math:`k`, a
        positive integer (default ``n_returns``).
    section
        Flows: the hyperplane of the phase condition (default: through ``y0``,
        normal to :math:`f(y_0)`).  Its ``direction`` selects the crossings used
        to measure the return time.
    n_returns
        Number of section returns per period (a period-:math:`k` cycle on the
        section has ``n_returns = k``).
    tol
        Newton stops when :math:`\lVert G\rVert_\infty \le` ``tol``.
    rtol, atol
        DOPRI5 tolerances of the orbit and monodromy integration; they bound
        the attainable ``tol`` (about ``10 * rtol * max|y|``).
    max_return_time
        Longest admissible return time when measuring the period.
    stability_tol
        Tolerance of :func:`floquet_stability`.
    backend
        ``"numba"``, or for flows ``"scipy"``: the return time measured and the shooting
        system solved on SciPy (``solve_ivp`` and :func:`scipy.optimize.root`,
        :mod:`dynsys.analysis.orbits.scipy_periodic`); ``max_iter`` then bounds the evaluations of
        :math:`G`.

    Returns
    -------
    PeriodicOrbit
        ``status < 0`` when Newton failed; never a silently wrong orbit.
    """
    if not isinstance(model, Model):
        raise TypeError(f"expected a dynsys Model, got {type(model).__name__}")
    p = model.param_vector(params)
    x = model.state_vector(np.asarray(y0, dtype=float))
    if x.shape != (model.dim,):
        raise ModelError(f"y0 must be one state of shape ({model.dim},), got {x.shape}")
    tol = positive("tol", tol)
    rtol, atol = positive("rtol", rtol), non_negative("atol", atol)
    stability_tol = non_negative("stability_tol", stability_tol)
    backend = check_backend(backend, model)
    max_iter = limits.check_count("max_iter", max_iter, 10**4, minimum=1)
    n_returns = limits.check_count("n_returns", n_returns, 10**6, minimum=1)
    method = {"ode": "shooting with Newton and the variational equations",
              "map": "Newton on f^k(x) - x"}[model.kind]
    if backend == "scipy":
        method = "shooting with scipy.optimize.root (hybr) and solve_ivp (DOP853)"
    meta = make_meta(method, model.param_dict(p), tol=tol, rtol=rtol, atol=atol,
                     n_returns=n_returns, backend=backend, model=model.name,
                     state_names=model.state_names)
    if model.kind == "map":
        k, _ = check_iterations(period if period is not None else n_returns)
        x, dfk, status, msg, it, res = _map_orbit(model, x, k, p, tol, max_iter)
        mu = _sort_multipliers(np.linalg.eigvals(dfk))
        return PeriodicOrbit(meta=meta, point=x, period=float(k), multipliers=mu, trivial=None,
                             stability=floquet_stability(mu, None, stability_tol), status=status,
                             message=msg, n_iter=it, residual=res, kind="map")
    integ = {"rtol": rtol, "atol": atol, "backend": backend}
    if period is not None:
        period = positive("period", period)
        check_span(period, None, "find_periodic_orbit")
    if section is None:
        f0 = model.compiled.eval_rhs(0.0, x, p)
        section = Hyperplane(tuple(f0), float(f0 @ x), direction=1)
    normal = section.normal_vector(model)
    c = section.offset
    if period is None:
        pm = PoincareMap(model, section, p, max_return_time=max_return_time, **integ)
        ret = pm.crossings(x[None, :], n_returns + 1, transient=0)
        if ret.count[0] < n_returns + 1:
            return PeriodicOrbit(meta=meta, point=x, multipliers=np.full(model.dim, np.nan + 0j),
                                 status=INTEGRATION_FAILED,
                                 message="the orbit does not return to the section",
                                 kind="ode")
        x = ret.y[0, 0]
        period = float(ret.t[0, n_returns] - ret.t[0, 0])
    shooting = _flow_orbit
    if backend == "scipy":
        from dynsys.analysis.orbits.scipy_periodic import shoot as shooting
    x, T, phi, status, msg, it, res = shooting(model, x, float(period), normal, c, p, tol,
                                               max_iter, integ)
    mu = _sort_multipliers(np.linalg.eigvals(phi))
    trivial = int(np.argmin(np.abs(mu - 1.0)))
    return PeriodicOrbit(meta=meta, point=x, period=float(T), multipliers=mu, trivial=trivial,
                         stability=floquet_stability(mu, trivial, stability_tol), status=status,
                         message=msg, n_iter=it, residual=res, kind="ode")
