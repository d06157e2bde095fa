"""Exceptions of the plant simulator."""

from __future__ import annotations


class AlvapError(Exception):
    """Base of every error alvap raises for a user-facing problem."""


class VehicleFileError(AlvapError):
    """A vehicle data file is missing, malformed or physically invalid.

    The message names the file and, where it applies, the row and column.
    """


class ConfigError(AlvapError):
    """A run configuration is malformed (unknown key, wrong type, bad value)."""
