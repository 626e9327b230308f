"""Errors a user can cause. The CLI turns each into one message and exit code 2."""

from __future__ import annotations

__all__ = ["BackendError", "ConfigError", "DataError", "DeaError", "SafetyStop"]


class DeaError(Exception):
    """Base class: bad input or a refused operation, reported without a traceback."""

    exit_code = 2


class ConfigError(DeaError):
    """A config file (or a --set override) that does not validate."""


class DataError(DeaError):
    """A run file or data file that cannot be used."""


class BackendError(DeaError):
    """A rig backend that is unknown or fails to load."""


class SafetyStop(DeaError):
    """The hardware-abstraction layer stopped the run (voltage set to zero); the reason is the message."""
