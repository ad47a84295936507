r"""The SciPy backend of :func:`~dynsys.analysis.orbits.periodic.find_periodic_orbit`: shooting with
``solve_ivp`` and :func:`scipy.optimize.root`.

``find_periodic_orbit(..., backend="scipy")`` measures the first return time on the SciPy
integrator (:class:`~dynsys.analysis.orbits.poincare.PoincareMap` with ``backend="scipy"``) and then
calls :func:`shoot` in place of the compiled engine's Newton iteration.  It solves the same
shooting system with phase condition,

.. math::

    G(x, T) = \begin{pmatrix} \varphi_T(x) - x \\ n\cdot x - c \end{pmatrix} = 0,
    \qquad
    DG = \begin{pmatrix} \Phi(T) - I & f(\varphi_T(x)) \\ n^{\mathsf T} & 0 \end{pmatrix},

by MINPACK's ``hybrj`` (``method="hybr"`` of :func:`scipy.optimize.root`, Powell's hybrid
method) with :math:`DG` as the Jacobian; :math:`\varphi_T(x)` and the monodromy matrix
:math:`\Phi(T)` come from ``solve_ivp`` on the variational equations
(:meth:`~dynsys.core.model.Model.tangent`, :func:`~dynsys.integration.drivers.integrate` with
``backend="scipy"``) [Seydel10]_.  The orbit is accepted only when
:math:`\lVert G\rVert_\infty \le` ``tol`` at the returned point, as on the compiled engine, and
the result is built by the same code.  The layout of the SciPy backend is described in
:mod:`dynsys.integration.scipy_drivers`.

References
----------
.. [Seydel10] R. Seydel, *Practical Bifurcation and Stability Analysis*, 3rd ed. (Springer,
   2010), ch. 7 (shooting, monodromy matrix).
.. [Powell70] M. J. D. Powell, "A hybrid method for nonlinear equations", in *Numerical Methods
   for Nonlinear Algebraic Equations*, P. Rabinowitz (ed.), Gordon and Breach (1970), 87-114.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from scipy.optimize import root

from dynsys.analysis.orbits.shooting import INTEGRATION_FAILED, NOT_CONVERGED
from dynsys.core.model import Model
from dynsys.integration.drivers import integrate
from dynsys.integration.steps import SUCCESS

__all__ = ["shoot"]


class _Stop(Exception):
    """Raised inside the residual to abandon the solve: ``(status, message)`` of the orbit."""


def shoot(model: Model, x: np.ndarray, T: float, normal: np.ndarray, c: float, p: np.ndarray,
          tol: float, max_iter: int, integ: dict[str, Any]) -> tuple:
    r"""Shooting for a periodic orbit from ``(x, T)`` with :func:`scipy.optimize.root`.

    Parameters
    ----------
    model
        The flow.
    x, T
        Initial guess of a point on the section and of the period.
    normal, c
        The phase condition :math:`n\cdot x = c`.
    p
        Parameter vector.
    tol
        Acceptance: :math:`\lVert G\rVert_\infty \le` ``tol``.
    max_iter
        At most ``max_iter`` evaluations of :math:`G` (each one integration), MINPACK's
        ``maxfev``.
    integ
        Keyword arguments of :func:`~dynsys.integration.drivers.integrate` (tolerances and
        ``backend="scipy"``).

    Returns
    -------
    x, T, phi, status, message, n_iter, residual
        As for the compiled shooting of :mod:`dynsys.analysis.orbits.periodic`: status 0 converged,
        ``NOT_CONVERGED`` (or the period left ``T > 0``), ``INTEGRATION_FAILED``; ``phi`` is the
        monodromy matrix at the returned point, ``n_iter`` the evaluations of :math:`G`.
    """
    tangent = model.tangent()
    n = model.dim
    eye = np.eye(n)
    last: dict[str, Any] = {"z": np.append(x, T), "phi": eye, "res": np.inf, "calls": 0}

    def residual(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        xz, Tz = z[:n], float(z[n])
        if not (np.all(np.isfinite(z)) and Tz > 0):
            raise _Stop(NOT_CONVERGED,
                        "the solver left the domain (non-finite state or period <= 0)")
        tr = integrate(tangent, np.concatenate([xz, eye.ravel()]), (0.0, Tz), p,
                       t_eval=np.empty(0), **integ)
        if tr.status[0] < 0:
            raise _Stop(INTEGRATION_FAILED, f"integration failed: {tr.message[0]}")
        yT, phi = tr.y_final[0, :n], tr.y_final[0, n:].reshape(n, n)
        g = np.concatenate([model.wrap_difference(yT - xz), [normal @ xz - c]])
        dg = np.zeros((n + 1, n + 1))
        dg[:n, :n] = phi - eye
        dg[:n, n] = model.numpy_rhs(p)(Tz, yT)
        dg[n, :n] = normal
        last.update(z=z.copy(), phi=phi, res=float(np.max(np.abs(g))), calls=last["calls"] + 1)
        return g, dg

    try:
        # xtol far below the integration tolerance: the residual, not the step, decides
        sol = root(residual, last["z"], jac=True, method="hybr",
                   options={"maxfev": max_iter, "xtol": 1e-13})
        residual(sol.x)  # G and phi at the returned point (the last evaluation may be elsewhere)
    except _Stop as stop:
        status, message = stop.args
    else:
        status = SUCCESS if last["res"] <= tol else NOT_CONVERGED
        message = "converged" if status == SUCCESS else f"no convergence: {sol.message}"
    z = last["z"]
    return z[:n], float(z[n]), last["phi"], status, message, last["calls"], last["res"]
