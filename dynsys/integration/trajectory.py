"""The result of an integration: :class:`Trajectory`, with its export and plots.

:func:`~dynsys.integration.drivers.integrate` and :func:`~dynsys.integration.drivers.iterate`
return a :class:`Trajectory`, always batched over initial conditions and parameter points.
It follows the result contract of :class:`~dynsys.core.results.Result`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from dynsys.core.results import Result, flat_attrs
from dynsys.integration.steps import DIVERGED, LEFT_BOUND

if TYPE_CHECKING:
    import xarray

__all__ = ["BatchedResult", "Trajectory"]


@dataclass(frozen=True, eq=False)
class BatchedResult(Result):
    """A :class:`~dynsys.core.results.Result` over a batch of ``b`` trajectories of one system
    (initial conditions × parameter points): the fields and the :meth:`to_xarray` frame that
    :class:`Trajectory` and :class:`~dynsys.analysis.lyapunov.spectrum.LyapunovResult` share.

    Attributes
    ----------
    y_final, params
        Final states ``(b, dim)`` (the last good state on failure) and parameter vectors
        ``(b, n_params)``.
    state_names, param_names
        Labels of the state and parameter axes.
    """

    y_final: np.ndarray = field(kw_only=True)
    params: np.ndarray = field(kw_only=True)
    state_names: tuple[str, ...] = field(kw_only=True)
    param_names: tuple[str, ...] = field(kw_only=True)

    def _dataset(self, data: dict[str, Any], coords: dict[str, Any]) -> xarray.Dataset:
        """An :class:`xarray.Dataset` of ``data`` plus ``status``, ``y_final(ic, state)`` and
        ``params(ic, param)``, with the ``ic``/``state``/``param`` coordinates and ``meta`` as
        attributes (:func:`~dynsys.core.results.flat_attrs`)."""
        import xarray as xr

        return xr.Dataset(
            {**data, "status": ("ic", np.asarray(self.status)),
             "y_final": (("ic", "state"), self.y_final),
             "params": (("ic", "param"), self.params)},
            coords={"ic": np.arange(self.params.shape[0]), "state": list(self.state_names),
                    "param": list(self.param_names), **coords},
            attrs=flat_attrs(self.meta),
        )


@dataclass(frozen=True, eq=False)
class Trajectory(BatchedResult):
    r"""Result of ``integrate`` or ``iterate`` of :mod:`dynsys.integration.drivers` (batched).

    Attributes
    ----------
    t
        Output times ``(n_t,)`` (iteration numbers for a map).
    y
        States ``(k, n_t, dim)``; NaN after a trajectory stopped.
    status, message
        Per-trajectory status code ``(k,)`` (see
        :data:`~dynsys.integration.steps.STATUS_MESSAGES`; ``>= 0`` is success) and messages.
    nfev
        Right-hand side evaluations per trajectory.
    t_final, y_final
        Last time reached and state there (the last good state on failure).  ``y_final``,
        ``params``, ``state_names`` and ``param_names`` come from :class:`BatchedResult`.
    t_events, y_events, n_events
        Event times ``(k, m, cap)`` and states ``(k, m, cap, dim)`` (NaN padded),
        and the number of occurrences ``(k, m)`` (may exceed ``cap``).
    params
        Parameter vectors ``(k, n_params)``.
    state_names, param_names
        Labels.
    meta
        Method, tolerances, step, model name, versions (:func:`~dynsys.core.results.make_meta`).
    """

    t: np.ndarray
    y: np.ndarray
    nfev: np.ndarray
    t_final: np.ndarray
    t_events: np.ndarray = field(default_factory=lambda: np.empty((0, 0, 0)))
    y_events: np.ndarray = field(default_factory=lambda: np.empty((0, 0, 0, 0)))
    n_events: np.ndarray = field(default_factory=lambda: np.empty((0, 0), dtype=np.int64))

    @property
    def diverged(self) -> np.ndarray:
        """Boolean ``(k,)``: non-finite, step-size underflow or out of bound."""
        return (self.status == DIVERGED) | (self.status == LEFT_BOUND)

    def events(self, event: int = 0, ic: int = 0) -> tuple[np.ndarray, np.ndarray]:
        """Stored times ``(c,)`` and states ``(c, dim)`` of event ``event`` in trajectory ``ic``."""
        c = min(int(self.n_events[ic, event]), self.t_events.shape[2])
        return self.t_events[ic, event, :c], self.y_events[ic, event, :c]

    def to_xarray(self) -> xarray.Dataset:
        """An :class:`xarray.Dataset` with ``y(ic, time, state)``, ``nfev``, ``t_final`` and the
        batch fields (status, final states, parameters)."""
        return self._dataset({"y": (("ic", "time", "state"), self.y), "nfev": ("ic", self.nfev),
                              "t_final": ("ic", self.t_final)}, {"time": self.t})

    def plot(self, vars: Sequence[str | int] | None = None, ic: int | Sequence[int] | None = None,
             ax: Any = None) -> Any:
        """Plot time series of the states ``vars`` (default: all) of trajectories ``ic``.

        With exactly two states named, draw the phase portrait (second against
        first) instead.  Returns the matplotlib axes.
        """
        import matplotlib.pyplot as plt

        idx = [self.state_names.index(v) if isinstance(v, str) else int(v)
               for v in (vars if vars is not None else range(len(self.state_names)))]
        ics = range(self.y.shape[0]) if ic is None else np.atleast_1d(ic)
        if ax is None:
            _, ax = plt.subplots()
        for i in ics:
            if len(idx) == 2 and vars is not None:
                ax.plot(self.y[i, :, idx[0]], self.y[i, :, idx[1]], lw=0.8)
            else:
                for j in idx:
                    ax.plot(self.t, self.y[i, :, j], lw=0.8, label=f"{self.state_names[j]} [{i}]")
        if len(idx) == 2 and vars is not None:
            ax.set_xlabel(self.state_names[idx[0]])
            ax.set_ylabel(self.state_names[idx[1]])
        else:
            ax.set_xlabel("t")
            ax.legend(fontsize="small")
        return ax
