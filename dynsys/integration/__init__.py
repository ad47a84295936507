"""Compiled integrators of flows and maps, with events."""
