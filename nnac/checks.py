"""Checks of user-given numbers that every layer shares, each raising one :class:`ConfigurationError`."""

from __future__ import annotations

import math

from nnac.exceptions import ConfigurationError


def positive(value, name: str, unit: str) -> float:
    """``value`` as a float after checking that it is finite and > 0 (``unit`` for the message)."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ConfigurationError(name, f"must be a number > 0, got {value!r}") from None
    if not (math.isfinite(number) and number > 0):
        raise ConfigurationError(name, f"must be > 0{' ' + unit if unit else ''}, got {value!r}")
    return number


def non_negative(value, name: str, unit: str = "") -> float:
    """``value`` as a float after checking that it is finite and >= 0 (``unit`` for the message)."""
    try:
        number = float(value)
    except (TypeError, ValueError):
        raise ConfigurationError(name, f"must be a number >= 0, got {value!r}") from None
    if not (math.isfinite(number) and number >= 0):
        raise ConfigurationError(name, f"must be >= 0{' ' + unit if unit else ''}, got {value!r}")
    return number
