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

__all__ = ["Trajectory"]


@dataclass(frozen=True, eq=False)
class Trajectory(Result):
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
        Last time reached and state there (the last good state on failure).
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
    y_final: np.ndarray
    params: np.ndarray
    state_names: tuple[str, ...]
    param_names: tuple[str, ...]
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
        """An :class:`xarray.Dataset` with ``y(ic, time, state)``, status and parameters."""
        import xarray as xr

        return xr.Dataset(
            {
                "y": (("ic", "time", "state"), self.y),
                "status": ("ic", self.status),
                "nfev": ("ic", self.nfev),
                "t_final": ("ic", self.t_final),
                "params": (("ic", "param"), self.params),
            },
            coords={"time": self.t, "state": list(self.state_names),
                    "param": list(self.param_names), "ic": np.arange(self.y.shape[0])},
            attrs=flat_attrs(self.meta),
        )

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
