"""The package's own exception classes.

Every error says what was wrong and where (file and key, parameter name,
command field), so that a person can fix the input without reading code.
"""

from __future__ import annotations


class HgaError(Exception):
    """Base class of every error raised by hga_pointing."""


class ConfigError(HgaError):
    """A configuration or parameter file is malformed or holds a bad value.

    The message names the file and the key.
    """


class CommandError(HgaError):
    """An actuator command was refused (out of range, too many steps, NaN...).

    A refused command never moves the antenna.
    """


class MeasurementError(HgaError):
    """A measurement cannot be used (NaN, infinite, physically impossible)."""


class BagError(HgaError):
    """A bag is truncated, not closed, or holds an unknown or wrong schema."""
