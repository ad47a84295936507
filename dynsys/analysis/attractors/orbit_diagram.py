r"""Orbit diagrams of maps and flows, with the largest Lyapunov exponent and the bifurcations.

:func:`orbit_diagram` iterates a map :class:`~dynsys.core.system.System` (a map
:class:`~dynsys.core.model.Model`, or a flow through its
:class:`~dynsys.analysis.orbits.poincare.PoincareMap`) at every value of one parameter, all values
in one batch, and keeps the iterates after a transient.  Alongside it measures, per value,

* the largest Lyapunov exponent :math:`\lambda_1 = \frac1N\sum_n \ln\lVert DF(x_n)v_n\rVert`
  over the kept iterates (Benettin/QR, renormalised every iterate [1]_; per iterate, i.e. per
  return for a Poincaré map), by :func:`dynsys.analysis.lyapunov.spectrum.lyapunov_spectrum`;
* the period :math:`k`: the smallest :math:`k` with
  :math:`\max_n\lVert x_{n+k}-x_n\rVert_\infty \le` ``period_tol`` :math:`(1 + \max|x|)`
  (:func:`~dynsys.analysis.attractors.periods.repetition_period`), 0 when none up to
  ``max_period``.

From the scan it finds the bifurcations between neighbouring values and refines them:

``period_doubling``
    period :math:`m` at one value, :math:`2m` at the next.  Refined first by bisection on the
    detected period (``n_bisect`` halvings), then by Newton's method on the augmented system
    for the flip point of the period-:math:`m` orbit,

    .. math:: F^m(x; r) - x = 0, \qquad \det\bigl(DF^m(x; r) + I\bigr) = 0,

    (a regular system at a generic flip; the derivatives by finite differences), the
    "multiplier" location — the same condition a continuation's period-doubling test uses.
``window``
    chaos (:math:`k = 0`, :math:`\lambda_1 > 0`) at one value, a period-:math:`k` orbit at
    the next: a periodic window opens by a saddle-node of :math:`F^k`, located from
    :math:`F^k(x) = x,\ \det(DF^k - I) = 0`.  The window is named by its own period
    :math:`k` (:func:`~dynsys.analysis.attractors.periods.least_period` of the orbit found there,
    for a flow's cycle its :func:`~dynsys.analysis.attractors.periods.period_label`: the rule by
    which
    :func:`~dynsys.analysis.attractors.detection.detect` names orbits), not as a period doubling.
``chaos``
    a periodic orbit at one value, chaos at the next (the end of a cascade or of a window,
    e.g. by a crisis); located by bisection on the detected period only.

The periods a :class:`Bifurcation` records are the labels of the orbits either side, by the
rule of :func:`~dynsys.analysis.attractors.detection.detect`: for a map the period; for the Poincaré
map of a flow the :func:`~dynsys.analysis.attractors.periods.period_label` of the flow's cycle (its
loops, never fewer than its returns to the section; the scan's ``period`` counts returns).

Each :class:`Bifurcation` records the method that gave its value (``"multiplier"`` when
Newton converged inside the bracket, else ``"bisection"``).  For the logistic map the period
doublings are at :math:`r_1 = 3`, :math:`r_2 = 1+\sqrt6`, :math:`r_3 \approx 3.544090`,
:math:`r_4 \approx 3.564407`, and the period-3 window opens at :math:`1+\sqrt8` [2]_.

References
----------
.. [1] G. Benettin, L. Galgani, A. Giorgilli, J.-M. Strelcyn, Meccanica 15, 9-20 (1980).
.. [2] S. H. Strogatz, *Nonlinear Dynamics and Chaos* (Westview, 1994), sec. 10.2 and
   10.4 (Table 10.2.1; period-3 window at :math:`r = 1+\sqrt8`).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from dynsys import _moved
from dynsys.analysis.attractors.periods import least_period, period_label, repetition_period
from dynsys.analysis.lyapunov.spectrum import lyapunov_spectrum
from dynsys.analysis.orbits.poincare import PoincareMap
from dynsys.core import limits
from dynsys.core.model import Model
from dynsys.core.results import Result, flat_attrs, jsonable, make_meta, new_axis
from dynsys.core.system import System, as_map, exponent_unit
from dynsys.core.validate import ModelError
from dynsys.integration.inputs import check_iterations

if TYPE_CHECKING:
    import xarray

    from dynsys.integration.events import Hyperplane

__all__ = ["BIFURCATION_KINDS", "Bifurcation", "OrbitDiagram", "orbit_diagram"]

BIFURCATION_KINDS = ("period_doubling", "window", "chaos")

#: A multiplier root is accepted up to this many scan steps outside its bracket.
_REACH = 4
#: Chaos in the scan needs lambda_1 above this (per iterate).
_LAMBDA_MIN = 1e-3


@dataclass(frozen=True)
class Bifurcation:
    """A bifurcation found between two values of an orbit diagram.

    Attributes
    ----------
    kind
        One of :data:`BIFURCATION_KINDS`.
    value
        The refined parameter value.
    bracket
        The scan's ``(before, after)`` values.
    period_before, period_after
        Labels of the orbits either side (0: no period, chaos): the detected periods; for a
        flow's Poincaré map the loops of the cycles
        (:func:`~dynsys.analysis.attractors.periods.period_label`); for a ``window``
        ``period_after``
        is the window's own period.
    method
        ``"multiplier"`` (Newton on the augmented system) or ``"bisection"``.
    state
        A point of the orbit at ``value`` (``multiplier`` only, else ``None``).
    """

    kind: str
    value: float
    bracket: tuple[float, float]
    period_before: int
    period_after: int
    method: str
    state: tuple[float, ...] | None = None


@dataclass(frozen=True)
class OrbitDiagram(Result):
    """Result of :func:`orbit_diagram`.

    ``points[i, j]`` is kept iterate ``j`` of the recorded coordinate at ``values[i]``,
    ``orbits[i, j]`` the full state; ``lyapunov[i]`` is :math:`\\lambda_1` per iterate (NaN if
    not computed), ``period[i]`` the detected period (0: none); ``bifurcations`` as found.
    ``lyapunov_unit`` is the unit of ``lyapunov``: ``"per iterate"`` (a map) or
    ``"per return"`` (a Poincaré map of a flow, not per unit time;
    :func:`~dynsys.core.system.exponent_unit`).
    """

    parameter: str = ""
    values: np.ndarray = None  # type: ignore[assignment]
    points: np.ndarray = None  # type: ignore[assignment]
    coordinate: str = ""
    orbits: np.ndarray | None = None
    lyapunov: np.ndarray | None = None
    period: np.ndarray | None = None
    bifurcations: tuple[Bifurcation, ...] = ()
    state_names: tuple[str, ...] = ()
    lyapunov_unit: str = "per iterate"

    def windows(self) -> list[Bifurcation]:
        """The periodic windows found (their onsets), each with its own period."""
        return [b for b in self.bifurcations if b.kind == "window"]

    def period_doublings(self) -> list[Bifurcation]:
        """The period-doubling points, in order of the values."""
        return [b for b in self.bifurcations if b.kind == "period_doubling"]

    def to_dict(self) -> dict[str, Any]:
        d = super().to_dict()
        d.pop("orbits", None)
        return d

    def to_xarray(self) -> xarray.Dataset:
        """``points(param, iterate)``, ``orbit(param, iterate, state)``, ``lambda1(param)``,
        ``period(param)``; the bifurcations as JSON in ``attrs["bifurcations"]``."""
        import json

        import xarray as xr

        n = self.values.size
        data: dict[str, Any] = {"points": ((self.parameter, "iterate"), self.points)}
        if self.orbits is not None:
            data["orbit"] = ((self.parameter, "iterate", "state"), self.orbits)
        data["lambda1"] = (self.parameter, self.lyapunov if self.lyapunov is not None
                           else np.full(n, np.nan),
                           {"long_name": "largest Lyapunov exponent",
                            "units": self.lyapunov_unit})
        data["period"] = (self.parameter, self.period if self.period is not None
                          else np.zeros(n, dtype=np.int64))
        coords: dict[str, Any] = {self.parameter: self.values,
                                  "iterate": np.arange(self.points.shape[1])}
        if self.orbits is not None:
            coords["state"] = list(self.state_names)
        attrs = flat_attrs(self.meta)
        attrs["bifurcations"] = json.dumps(jsonable(list(self.bifurcations)))
        attrs["coordinate"] = self.coordinate
        return xr.Dataset(data, coords=coords, attrs=attrs)

    def plot(self, ax: Any = None, *, lyapunov: bool | None = None) -> Any:
        """The orbit diagram, and :math:`\\lambda_1` in a panel beside it (below, sharing the
        parameter axis) when computed and no single ``ax`` is given; bifurcations as dotted
        lines.  Returns the axis, or the two axes."""
        show_lyap = (self.lyapunov is not None and np.any(np.isfinite(self.lyapunov))
                     if lyapunov is None else lyapunov) and ax is None
        if show_lyap:
            import matplotlib.pyplot as plt

            _, (ax, ax2) = plt.subplots(2, 1, sharex=True, figsize=(7, 6),
                                        gridspec_kw={"height_ratios": (3, 1)})
        else:
            ax, ax2 = new_axis(ax), None
        x = np.repeat(self.values, self.points.shape[1])
        ax.plot(x, self.points.ravel(), ",k")
        ax.set_ylabel(self.coordinate)
        if ax2 is not None:
            assert self.lyapunov is not None
            ax2.plot(self.values, self.lyapunov, "-", lw=0.8)
            ax2.axhline(0.0, color="k", lw=0.5)
            ax2.set_ylabel(rf"$\lambda_1$ {self.lyapunov_unit}")
        for b in self.bifurcations:
            style = {"period_doubling": "C0", "window": "C3", "chaos": "C2"}[b.kind]
            for a in (ax, ax2):
                if a is not None:
                    a.axvline(b.value, color=style, ls=":", lw=0.8)
        if ax2 is None:
            ax.set_xlabel(self.parameter)
            return ax
        ax2.set_xlabel(self.parameter)
        return np.array([ax, ax2])


def _param_rows(system: System, parameter: str, vals: np.ndarray,
                params: Mapping[str, float] | None) -> np.ndarray:
    if parameter not in system.param_names:
        raise ModelError(f"unknown parameter {parameter!r}; parameters: "
                         f"{', '.join(system.param_names)}")
    fixed = dict(params or {})
    return np.array([system.param_vector({**fixed, parameter: v}) for v in vals])


def _run(system: System, y: np.ndarray, P: np.ndarray, n_transient: int, n_keep: int,
         lyap: bool) -> tuple[np.ndarray, np.ndarray]:
    r"""Kept orbits ``(k, n_keep, dim)`` and :math:`\lambda_1` ``(k,)`` over the same iterates
    (NaN if not ``lyap``), from :func:`dynsys.analysis.lyapunov.spectrum.lyapunov_spectrum`
    (compiled,
    batched; per return for a Poincaré map)."""
    k, _ = y.shape
    if n_transient:
        y = system.iterate(y, 1, P, transient=n_transient)[:, 0]
    orbit = system.iterate(y, n_keep - 1, P)[:, :n_keep]
    lam = np.full(k, np.nan)
    if lyap and n_keep >= 2:

        ok = np.all(np.isfinite(y), axis=1)
        if np.any(ok):
            with np.errstate(divide="ignore", invalid="ignore"):
                res = lyapunov_spectrum(system, y[ok], P[ok], T=n_keep, k=1,
                                        blocks=max(2, min(10, n_keep)))
            lam[ok] = np.asarray(res.exponents, dtype=float).reshape(-1, 1)[:, 0]
    return orbit, lam


def _periods(orbits: np.ndarray, tol: float, max_period: int) -> np.ndarray:

    out = np.zeros(orbits.shape[0], dtype=np.int64)
    for i, o in enumerate(orbits):
        if not np.all(np.isfinite(o)):
            continue
        out[i] = repetition_period(o, tol * (1.0 + float(np.max(np.abs(o)))), max_period) or 0
    return out


def _power(system: System, x: np.ndarray, P: np.ndarray, k: int) -> tuple[np.ndarray,
                                                                         np.ndarray]:
    """:math:`F^k(x)` and :math:`DF^k(x)` for each row: for a map Model ``k`` steps of its
    tangent map from :math:`Q = I` in one compiled call; else ``k`` steps with the Jacobian."""

    n = x.shape[1]
    if isinstance(system, Model):
        q = np.broadcast_to(np.eye(n).ravel(), (x.shape[0], n * n))
        out = system._tangent.iterate(np.concatenate([x, q], axis=1), k, P)[:, -1]
        return out[:, :n], out[:, n:].reshape(-1, n, n)
    J = np.broadcast_to(np.eye(n), (x.shape[0], n, n)).copy()
    for _ in range(k):
        x, Jk = system.step_with_jacobian(x, P)
        J = np.einsum("kij,kjl->kil", Jk, J)
    return x, J


def _locate(system: System, j: int, base: np.ndarray, x0: np.ndarray, r0: float, k: int,
            sigma: float, h: float, max_iter: int = 30) -> tuple[float, np.ndarray] | None:
    r"""Newton on :math:`G(x, r) = (F^k(x) - x, \det(DF^k - \sigma I))` from ``(x0, r0)``.

    ``j`` is the index of the parameter in ``base``; finite differences of step ``h``
    (relative).  ``None`` if it does not converge."""
    dim = x0.size
    z = np.append(np.asarray(x0, dtype=float), r0)

    def residuals(Z: np.ndarray) -> np.ndarray:
        P = np.tile(base, (Z.shape[0], 1))
        P[:, j] = Z[:, -1]
        fx, J = _power(system, Z[:, :dim], P, k)
        det = np.linalg.det(J - sigma * np.eye(dim))
        return np.concatenate([fx - Z[:, :dim], det[:, None]], axis=1)

    for _ in range(max_iter):
        steps = h * (1.0 + np.abs(z))
        Z = np.vstack([z, z + np.diag(steps)])
        G = residuals(Z)
        if not np.all(np.isfinite(G)):
            return None
        D = ((G[1:] - G[0]) / steps[:, None]).T
        try:
            dz = np.linalg.solve(D, -G[0])
        except np.linalg.LinAlgError:
            return None
        z = z + dz
        if np.max(np.abs(dz) / (1.0 + np.abs(z))) < 1e-11:
            return float(z[-1]), z[:dim]
    return None


@_moved.renamed(system="model", parameter="param")
def orbit_diagram(
    model: Any,
    param: str,
    values: Sequence[float] | np.ndarray,
    y0: np.ndarray,
    *,
    params: Mapping[str, float] | None = None,
    n_transient: int = 500,
    n_keep: int = 200,
    coordinate: int | str = 0,
    section: Hyperplane | None = None,
    lyapunov: bool = True,
    bifurcations: bool | None = None,
    period_tol: float = 1e-6,
    max_period: int = 32,
    n_bisect: int = 12,
    max_return_time: float = 1e3,
) -> OrbitDiagram:
    r"""Orbit (bifurcation) diagram over one parameter, with :math:`\lambda_1` and bifurcations.

    Parameters
    ----------
    model
        A map :class:`~dynsys.core.system.System` (a map Model or a
        :class:`~dynsys.analysis.orbits.poincare.PoincareMap`), or a flow Model with ``section``.
    param, values
        The swept parameter and its values (increasing for the bifurcation search); all
        values run as one batch.
    y0
        Initial state (the same for every value).
    params
        Other parameter overrides.
    n_transient, n_keep
        Iterates (returns) discarded, then kept.
    coordinate
        State index or name recorded in ``points``.
    section
        For a flow: the Poincaré section (a :class:`~dynsys.integration.events.Hyperplane`).
    lyapunov
        Measure :math:`\lambda_1` over the kept iterates.
    bifurcations
        Find and refine the bifurcations (default: when ``lyapunov`` and ``n_keep`` allow
        the period test, ``n_keep > 2 max_period``).
    period_tol, max_period
        The period test (relative tolerance, largest period).
    n_bisect
        Halvings of a bracket in the bisection on the detected period.
    max_return_time
        For a flow: the Poincaré map's give-up time.

    Returns
    -------
    OrbitDiagram
    """

    if isinstance(model, Model) and model.kind == "ode":

        if section is None:
            raise ValueError(f"{model.name!r} is a flow: give section= (a Hyperplane) for "
                             "its Poincaré map")
        model = PoincareMap(model, section, max_return_time=max_return_time)
    elif section is not None:
        raise ValueError("section= applies to flows only")
    model = as_map(model)
    vals = np.asarray(values, dtype=float).ravel()
    if vals.size == 0 or not np.all(np.isfinite(vals)):
        raise ValueError(f"values of {param!r} must be finite and not empty")
    limits.check_count("parameter values", vals.size, limits.MAX_GRID_POINTS)
    n_keep, n_transient = check_iterations(n_keep, n_transient)
    limits.check_work("orbit diagram", vals.size, n_transient + n_keep)
    limits.check_limit("orbit diagram (bytes)", 8 * vals.size * n_keep * model.dim,
                       "MAX_RESULT_BYTES")
    max_period = limits.check_count("max_period", max_period, 10_000, minimum=1)
    n_bisect = limits.check_count("n_bisect", n_bisect, 60)
    if not (np.isfinite(period_tol) and period_tol > 0):
        raise ValueError(f"period_tol must be a positive finite number, got {period_tol}")
    names = model.state_names
    if isinstance(coordinate, str):
        if coordinate not in names:
            raise ModelError(f"unknown state {coordinate!r}; states: {', '.join(names)}")
        jc = names.index(coordinate)
    else:
        jc = limits.check_count("coordinate", coordinate, model.dim - 1)
    P = _param_rows(model, param, vals, params)
    y = np.array(np.broadcast_to(np.asarray(y0, dtype=float), (vals.size, model.dim)))
    orbits, lam = _run(model, y, P, n_transient, n_keep, lyapunov)
    per = _periods(orbits, period_tol, max_period)
    find = bifurcations if bifurcations is not None else (lyapunov and n_keep > 2 * max_period)
    found: list[Bifurcation] = []
    if find:
        jp = list(model.param_names).index(param)
        h = 1e-7 if getattr(model, "kind", "map") == "map" and not hasattr(model, "section") \
            else 1e-6
        found = _bifurcations(model, vals, P, orbits, per, lam, jp, n_transient, n_keep,
                              period_tol, max_period, n_bisect, h)
    return OrbitDiagram(
        meta=make_meta("orbit diagram; lambda_1 from the tangent map; bifurcations by "
                       "bisection on the period and Newton on the multiplier condition",
                       dict(zip(model.param_names, P[0].tolist())),
                       n_transient=n_transient, n_keep=n_keep, system=repr(model),
                       period_tol=period_tol, max_period=max_period, n_bisect=n_bisect),
        parameter=param, values=vals, points=orbits[:, :, jc], coordinate=names[jc],
        orbits=orbits, lyapunov=lam if lyapunov else None, period=per,
        bifurcations=tuple(found), state_names=tuple(names),
        lyapunov_unit=exponent_unit(model),
        message=f"{len(found)} bifurcation(s) found" if find else "no bifurcation search")


def _bifurcations(system: System, vals: np.ndarray, P: np.ndarray, orbits: np.ndarray,
                  per: np.ndarray, lam: np.ndarray, jp: int, n_transient: int, n_keep: int,
                  tol: float, max_period: int, n_bisect: int, h: float) -> list[Bifurcation]:
    """Scan neighbouring values for period changes; refine each bracket."""

    def period_at(r: float, start: np.ndarray) -> int:
        p = P[0].copy()
        p[jp] = r
        o, _ = _run(system, start[None, :], p[None, :], n_transient, n_keep, False)
        return int(_periods(o, tol, max_period)[0])

    out: list[Bifurcation] = []
    # values with no period and no positive exponent are unresolved (slow convergence near
    # a bifurcation): the scan steps over them
    chaotic = ~(lam <= _LAMBDA_MIN)  # NaN (not measured) counts as chaotic
    resolved = np.flatnonzero((per > 0) | chaotic)
    for i, i2 in zip(resolved[:-1], resolved[1:]):
        pa, pb = int(per[i]), int(per[i2])
        a, b = float(vals[i]), float(vals[i2])
        if pa > 0 and pb == 2 * pa:
            kind, k, sigma = "period_doubling", pa, -1.0

            def is_after(q: int, pa: int = pa) -> bool:
                return q != pa
        elif pa == 0 and pb > 0:
            kind, k, sigma = "window", pb, 1.0

            def is_after(q: int, pb: int = pb) -> bool:
                return q > 0 and q % pb == 0
        elif pa > 0 and pb == 0:
            kind, k, sigma = "chaos", pa, 0.0

            def is_after(q: int, pa: int = pa) -> bool:
                return q == 0
        else:
            continue
        start = orbits[i, -1] if kind != "window" else orbits[i2, -1]
        lo, hi = a, b
        for _ in range(n_bisect):
            mid = 0.5 * (lo + hi)
            if is_after(period_at(mid, start)):
                hi = mid
            else:
                lo = mid
        value, method, state = 0.5 * (lo + hi), "bisection", None
        if kind != "chaos":
            x0 = orbits[i, -1] if kind == "period_doubling" else orbits[i2, -1]
            r0 = lo if kind == "period_doubling" else hi
            got = _locate(system, jp, P[i].copy(), x0, r0, k, sigma, h)
            # near a flip or fold the convergence is slow, so the detected period changes a
            # little before the true point: accept a root within a few scan steps
            near = (float(vals[max(i - _REACH, 0)]), float(vals[min(i2 + _REACH,
                                                                    vals.size - 1)]))
            if got is not None and near[0] <= got[0] <= near[1]:
                value, method, state = got[0], "multiplier", tuple(float(v) for v in got[1])
                if kind == "window":  # named by its least period, as detect names orbits
                    p = P[i].copy()
                    p[jp] = value
                    k = least_period(system.iterate(got[1][None, :], k, p[None, :])[0], k)
                    pb = _label(system, got[1], p, k)
        if kind != "window" or method == "bisection":
            pb = _label(system, orbits[i2, -1], P[i2], pb)
        out.append(Bifurcation(kind, value, (a, b), _label(system, orbits[i, -1], P[i], pa),
                               pb, method, state))
    return out


def _label(system: System, x: np.ndarray, p: np.ndarray, k: int) -> int:
    """The label of the period-``k`` orbit through ``x`` at the parameters ``p``: ``k`` for a
    map (0: none); for the Poincaré map of a flow the
    :func:`~dynsys.analysis.attractors.periods.period_label` of the flow's cycle of ``k``
    returns."""

    if k <= 0 or not isinstance(system, PoincareMap):
        return k
    ret = system.crossings(np.asarray(x, dtype=float)[None, :], k, p[None, :])
    if int(ret.count[0]) < k:
        return k
    opts = system.integrator
    return period_label(system.model, x, float(ret.t[0, k - 1]), p, k,
                        rtol=opts.get("rtol", 1e-10), atol=opts.get("atol", 1e-12),
                        backend=opts.get("backend", "numba"))
