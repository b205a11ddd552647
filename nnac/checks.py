"""Checks of user-given numbers that every layer shares, each raising one :class:`ConfigurationError`."""

from __future__ import annotations

import math

import numpy as np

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


def check_keys(table: dict, valid: set[str], where: str) -> None:
    """Refuse a key of ``table`` that is not in ``valid``, naming the table ``where`` and the valid keys.

    Raises:
        ConfigurationError: for the first unknown key (sorted).
    """
    unknown = sorted(set(table) - set(valid))
    if unknown:
        raise ConfigurationError(
            where, f"unknown key {unknown[0]!r}; valid keys: {', '.join(sorted(valid))}"
        )


def boolean(value, name: str) -> bool:
    """``value`` as a bool, where it is one (Python's or NumPy's).

    Raises:
        ConfigurationError: for anything else (1, "true", None).
    """
    if not isinstance(value, (bool, np.bool_)):
        raise ConfigurationError(name, f"must be true or false, got {value!r}")
    return bool(value)
