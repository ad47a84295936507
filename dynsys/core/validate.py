r"""Checks of the pieces a model is made of: names, texts, numbers and initial-condition boxes.

Every name (state, parameter, observable, symbol) passes one rule, :func:`_check_name`: a
short Python identifier, not a keyword, in Unicode NFKC form (so that no two accepted names
can look alike and be read as one by Python); texts are bounded
(:data:`dynsys.core.limits.MAX_TEXT_LENGTH`); numbers must be finite; an initial-condition box
(:func:`check_box`) is one finite range ``lo < hi`` per state.  A failure is a
:class:`ModelError` naming what was wrong.
"""

from __future__ import annotations

import keyword
import math
import numbers
import unicodedata
from typing import Any

import numpy as np

from dynsys.core.limits import check_limit

__all__ = ["ModelError", "check_box"]


class ModelError(ValueError):
    """Raised for an ill-formed model or invalid parameter/state values."""


def _check_name(name: Any, what: str) -> str:
    """``name`` if it is a valid symbol name: a short identifier that is not a keyword."""
    if not isinstance(name, str):
        raise ModelError(f"{what} name must be a string, got {name!r:.80}")
    check_limit(f"length of {what} name {name[:20]!r}...", len(name), "MAX_NAME_LENGTH")
    if not name.isidentifier() or keyword.iskeyword(name):
        raise ModelError(f"{what} name {name!r} is not a valid identifier")
    normal = unicodedata.normalize("NFKC", name)
    if normal != name:
        # Python reads identifiers in NFKC form: "ａ" and "ﬁ" in an expression are "a" and
        # "fi", so a name that is not already in that form could never be told apart
        raise ModelError(f"{what} name {name!r} is not in Unicode NFKC form; Python reads it "
                         f"as {normal!r}: use {normal!r}")
    return name


def _check_text(text: Any, what: str, limit: str = "MAX_TEXT_LENGTH") -> None:
    """Free text (names of models, descriptions, LaTeX) must be a bounded string."""
    if not isinstance(text, str):
        raise ModelError(f"{what} must be a string, got {text!r:.80}")
    check_limit(f"length of {what}", len(text), limit)


def _finite(value: Any, what: str) -> float:
    """``value`` as a finite float; booleans and non-numbers are refused."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ModelError(f"{what} must be a finite number, got {value!r:.80}")
    x = float(value)
    if not math.isfinite(x):
        raise ModelError(f"{what} must be a finite number, got {x}")
    return x


def check_box(box: Any, dim: int, what: str = "ic_box") -> np.ndarray:
    """``box`` as a ``(dim, 2)`` array of finite ``(low, high)`` pairs, ``low <= high``.

    The width ``high - low`` must be finite too: ``[-1e308, 1e308]`` has finite ends but
    an infinite width, and sampling it uniformly overflows.

    Raises
    ------
    ModelError
        For a box of another shape, non-numbers, non-finite ends or widths, or ``low > high``.
    """
    try:
        b = np.array(box, dtype=float)
    except (TypeError, ValueError):
        raise ModelError(f"{what} must be {dim} (low, high) pairs of numbers, "
                         f"got {box!r:.80}") from None
    if b.shape != (dim, 2):
        raise ModelError(f"{what} must have {dim} (low, high) pairs, got shape {b.shape}")
    with np.errstate(over="ignore", invalid="ignore"):
        width = b[:, 1] - b[:, 0]
    if not (np.isfinite(b).all() and np.isfinite(width).all() and (width >= 0).all()):
        raise ModelError(f"{what} must be finite (low, high) pairs with low <= high and a "
                         f"finite width high - low, got {b.tolist()}")
    return b
