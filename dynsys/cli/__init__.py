"""Command-line interface: ``dynsys <command> ...`` (see :mod:`dynsys.cli.main`)."""

from dynsys.cli.main import main

__all__ = ["main"]
