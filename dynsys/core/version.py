"""The version of dynsys (``dynsys.__version__``), recorded in every result's ``meta``.

It lives here, below everything that records it, so that :mod:`dynsys.core.results` and the
sweep stores read it without importing the package root.
"""

__all__ = ["__version__"]

__version__ = "0.1.0"
