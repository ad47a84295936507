"""Validated, immutable parameter sets shared by the collective models.

Every model of :mod:`dynsys.collective` is a frozen dataclass whose fields are
its parameters, with the defaults of Tarama, Itino, Menzel & Ohta (2014).
This module provides the common base: validation of values on construction
(finite numbers, positivity where required, known choice strings) and
``replace``/``from_mapping`` that reject unknown parameter names with a
:class:`ValueError` naming the offending parameter.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from typing import Any, ClassVar, Self


@dataclasses.dataclass(frozen=True)
class Parameters:
    """Base class of the model parameter dataclasses.

    Subclasses declare their parameters as dataclass fields and may list, in
    the class attributes ``_positive`` and ``_choices``, the fields that must be
    strictly positive and the allowed values of string-valued fields.
    """

    _positive: ClassVar[tuple[str, ...]] = ()
    _nonnegative: ClassVar[tuple[str, ...]] = ()
    _choices: ClassVar[dict[str, tuple[str, ...]]] = {}

    def __post_init__(self) -> None:
        for field in dataclasses.fields(self):
            value = getattr(self, field.name)
            if field.name in self._choices:
                if value not in self._choices[field.name]:
                    raise ValueError(
                        f"parameter {field.name!r} must be one of "
                        f"{', '.join(self._choices[field.name])}; got {value!r}"
                    )
                continue
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise ValueError(f"parameter {field.name!r} must be a number; got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"parameter {field.name!r} must be finite; got {value!r}")
            if field.name in self._positive and value <= 0:
                raise ValueError(f"parameter {field.name!r} must be > 0; got {value!r}")
            if field.name in self._nonnegative and value < 0:
                raise ValueError(f"parameter {field.name!r} must be >= 0; got {value!r}")
            object.__setattr__(self, field.name, float(value))

    @classmethod
    def names(cls) -> tuple[str, ...]:
        """Names of the parameters, in declaration order."""
        return tuple(f.name for f in dataclasses.fields(cls))

    @classmethod
    def choice_names(cls) -> tuple[str, ...]:
        """Names of the string-valued parameters (one of a list of choices, e.g. ``noise``)."""
        return tuple(cls._choices)

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> Self:
        """Build from a mapping, rejecting unknown names.

        Raises
        ------
        ValueError
            If a key is not a parameter of this model, or a value is invalid.
        """
        unknown = sorted(set(values) - set(cls.names()))
        if unknown:
            raise ValueError(
                f"unknown parameter {unknown[0]!r} for {cls.__name__}; "
                f"known parameters: {', '.join(cls.names())}"
            )
        return cls(**dict(values))

    def replace(self, **changes: Any) -> Self:
        """Return a copy with some parameters changed (validated like the constructor)."""
        return type(self).from_mapping({**self.to_dict(), **changes})

    def to_dict(self) -> dict[str, Any]:
        """Parameters as a plain ``dict`` (JSON-serialisable)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
