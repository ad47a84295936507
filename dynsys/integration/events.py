r"""Events and sections: surfaces in state space whose crossings are located during integration.

An event is a scalar function :math:`g(t, y)` whose sign changes are detected
on every accepted step and located by root finding on the step's interpolant
(by the compiled kernels of :mod:`dynsys.integration.location`).  Two kinds are supported:

* :class:`Hyperplane` — :math:`g = n\cdot y - c`, any hyperplane in state space
  (a Poincaré section);
* :class:`ObservableCrossing` — :math:`g = \mathrm{obs}_k(t, y) - c` for one of
  the model's compiled observables (e.g. a coordinate in real space that is
  not a state variable).

``direction = +1`` selects crossings with :math:`g` increasing (from negative
to non-negative), ``-1`` decreasing, ``0`` both.  ``terminal = n > 0`` stops
the integration at the ``n``-th occurrence (``True`` is 1), as in
:func:`scipy.integrate.solve_ivp`.

Both compile to the same flat arrays (:class:`EventArrays`), so the compiled
integrator has one signature for any set of events.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from dynsys.core.model import Model
from dynsys.core.validate import ModelError

__all__ = ["Event", "EventArrays", "Hyperplane", "ObservableCrossing", "event_arrays"]


def _normalise(event: Hyperplane | ObservableCrossing, level: str) -> None:
    """Check and normalise in place the fields every event has: ``direction`` (-1, 0, +1),
    ``terminal`` (a non-negative count; ``True`` is 1) and the float ``level`` field."""
    d, t = event.direction, event.terminal
    if d not in (-1, 0, 1):
        raise ValueError(f"event direction must be -1, 0 or +1, got {d!r}")
    if int(t) < 0:
        raise ValueError(f"event terminal must be a bool or a non-negative count, got {t!r}")
    object.__setattr__(event, "direction", int(d))
    object.__setattr__(event, "terminal", int(t))
    object.__setattr__(event, level, float(getattr(event, level)))


@dataclass(frozen=True)
class Hyperplane:
    r"""The hyperplane :math:`n\cdot y = c`.

    Parameters
    ----------
    normal
        A state name (unit normal along that state), a mapping
        ``state name -> coefficient``, or a full vector of length ``dim``.
    offset
        :math:`c`.
    direction
        +1, -1 or 0 (see :mod:`dynsys.integration.events`).
    terminal
        ``False``/0: record only; ``n > 0``: stop at the ``n``-th crossing.
    name
        Label for results.

    Examples
    --------
    >>> Hyperplane("z", 27.0, direction=-1)     # z = 27 crossed downwards
    Hyperplane(normal='z', offset=27.0, direction=-1, terminal=0, name='')
    """

    normal: str | Mapping[str, float] | Sequence[float] | np.ndarray
    offset: float = 0.0
    direction: int = 0
    terminal: bool | int = 0
    name: str = ""

    def __post_init__(self) -> None:
        _normalise(self, "offset")
        if not isinstance(self.normal, str | Mapping):
            object.__setattr__(self, "normal", tuple(float(v) for v in np.ravel(self.normal)))

    def normal_vector(self, model: Model) -> np.ndarray:
        """The normal as a float64 vector in the model's state order."""
        names = model.state_names
        if isinstance(self.normal, str | Mapping):
            coeffs = {self.normal: 1.0} if isinstance(self.normal, str) else dict(self.normal)
            unknown = sorted(set(coeffs) - set(names))
            if unknown:
                raise ModelError(f"event normal names unknown state(s) {unknown}; "
                                 f"states of {model.name!r}: {', '.join(names)}")
            vec = np.array([float(coeffs.get(s, 0.0)) for s in names])
        else:
            vec = np.asarray(self.normal, dtype=float)
            if vec.shape != (model.dim,):
                raise ModelError(f"event normal must have {model.dim} components, "
                                 f"got {vec.size}")
        if not np.all(np.isfinite(vec)) or not np.any(vec):
            raise ModelError(f"event normal must be finite and non-zero, got {vec}")
        return vec


@dataclass(frozen=True)
class ObservableCrossing:
    r"""The level set :math:`\mathrm{obs}_k(t, y) = c` of a compiled observable.

    Parameters
    ----------
    observable
        Name (or index) of one of ``model.observables``.
    value
        :math:`c`.
    direction, terminal, name
        As for :class:`Hyperplane`.
    """

    observable: str | int
    value: float = 0.0
    direction: int = 0
    terminal: bool | int = 0
    name: str = ""

    def __post_init__(self) -> None:
        _normalise(self, "value")

    def index(self, model: Model) -> int:
        """Index of the observable in the model's observable vector."""
        names = model.observable_names
        if isinstance(self.observable, str):
            if self.observable not in names:
                raise ModelError(f"unknown observable {self.observable!r} for {model.name!r}; "
                                 f"available: {', '.join(names) or '(none)'}")
            return names.index(self.observable)
        if not 0 <= int(self.observable) < len(names):
            raise ModelError(f"observable index {self.observable} out of range for "
                             f"{model.name!r} ({len(names)} observables)")
        return int(self.observable)


Event = Hyperplane | ObservableCrossing


class EventArrays(NamedTuple):
    """Events flattened for the compiled integrator (``m`` events, state dimension ``n``).

    ``g_e(t, y) = normal[e] @ y + (obs_k(t, y) if obs[e] >= 0) - c[e]``.
    """

    normal: np.ndarray  #: (m, n) float64
    obs: np.ndarray  #: (m,) int64, observable index or -1
    c: np.ndarray  #: (m,) float64
    direction: np.ndarray  #: (m,) int64
    terminal: np.ndarray  #: (m,) int64, 0 or the occurrence count that stops
    events: tuple[Event, ...]  #: the original objects


def event_arrays(model: Model, events: Event | Sequence[Event] | None) -> EventArrays:
    """Validate ``events`` against ``model`` and flatten them into :class:`EventArrays`."""
    if events is None:
        events = ()
    elif isinstance(events, Hyperplane | ObservableCrossing):
        events = (events,)
    events = tuple(events)
    m, n = len(events), model.dim
    normal = np.zeros((m, n))
    obs = np.full(m, -1, dtype=np.int64)
    c = np.zeros(m)
    for e, ev in enumerate(events):
        if isinstance(ev, Hyperplane):
            normal[e] = ev.normal_vector(model)
            c[e] = ev.offset
        elif isinstance(ev, ObservableCrossing):
            obs[e] = ev.index(model)
            c[e] = ev.value
        else:
            raise TypeError(f"events must be Hyperplane or ObservableCrossing objects, "
                            f"got {type(ev).__name__}")
    if not np.all(np.isfinite(c)):
        raise ModelError("event offsets must be finite")
    direction = np.array([ev.direction for ev in events], dtype=np.int64)
    terminal = np.array([ev.terminal for ev in events], dtype=np.int64)
    return EventArrays(normal, obs, c, direction, terminal, events)
