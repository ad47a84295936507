"""The optional packages a benchmark needs, checked before any work starts.

Each is in the ``bench`` extra (``pip install -e ".[bench]"``); a benchmark calls
:func:`require` first thing, so a missing one is one line and exit status 2, not a failure
after minutes of work.
"""

from __future__ import annotations

import importlib.util
import sys


def require(*modules: str) -> None:
    """Exit with status 2 and one line if any of ``modules`` (dotted names) is not installed."""
    missing = []
    for name in modules:
        try:
            found = importlib.util.find_spec(name) is not None
        except ModuleNotFoundError:  # a missing parent package of a dotted name
            found = False
        if not found:
            missing.append(name)
    if missing:
        print(f"{sys.argv[0]}: needs {', '.join(missing)}: pip install -e \".[bench]\"",
              file=sys.stderr)
        sys.exit(2)
