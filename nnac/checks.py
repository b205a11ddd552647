"""Checks of user-given numbers that every layer shares, each raising one :class:`ConfigurationError`
(or, for :func:`real_floats`, the error class its caller names)."""

from __future__ import annotations

import math

import numpy as np

from nnac.exceptions import ConfigurationError, ShapeError

#: The dtype kinds read as real numbers: floating point, signed and unsigned integers. Not bool
#: (True is not 1 rad), complex (the imaginary part would be dropped), text, bytes, objects, dates.
REAL_KINDS = frozenset("fiu")


def _number(value, name: str, what: str) -> float:
    """A real number as a float: an int, a float or a NumPy scalar of a :data:`REAL_KINDS` kind;
    not a bool, a string ("3"), a complex or an array."""
    kind = getattr(getattr(value, "dtype", None), "kind", None)
    if isinstance(value, (bool, np.bool_)) or not (
        isinstance(value, (int, float)) or (isinstance(value, np.generic) and kind in REAL_KINDS)
    ):
        raise ConfigurationError(name, f"must be a number{' ' + what if what else ''}, got "
                                       f"{shown(value)}")  # fmt: skip
    return float(value)


def positive(value, name: str, unit: str) -> float:
    """``value`` as a float after checking that it is a real number (not a bool or a string),
    finite and > 0 (``unit`` for the message)."""
    number = _number(value, name, "> 0")
    if not (math.isfinite(number) and number > 0):
        raise ConfigurationError(name, f"must be > 0{' ' + unit if unit else ''}, got {value!r}")
    return number


def non_negative(value, name: str, unit: str = "") -> float:
    """``value`` as a float after checking that it is a real number (not a bool or a string),
    finite and >= 0 (``unit`` for the message)."""
    number = _number(value, name, ">= 0")
    if not (math.isfinite(number) and number >= 0):
        raise ConfigurationError(name, f"must be >= 0{' ' + unit if unit else ''}, got {value!r}")
    return number


def finite_number(value, name: str) -> float:
    """``value`` as a float after checking that it is a real number (not a bool or a string) and
    finite."""
    number = _number(value, name, "")
    if not math.isfinite(number):
        raise ConfigurationError(name, f"must be a finite number, got {value!r}")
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


#: The most characters of a user's value that a message repeats.
SHOWN_CHARS = 200


def shown(value, limit: int = SHOWN_CHARS) -> str:
    """``value`` as a message repeats it: its repr, cut to ``limit`` characters with its length
    said (``'aaaa…' (100000 characters)``) where it is longer."""
    text = repr(value) if isinstance(value, str) else " ".join(repr(value).split())  # one line
    if len(text) <= limit:
        return text
    length = f"{len(value)} characters" if isinstance(value, str) else f"{len(text)} characters"
    return f"{text[:limit]}… ({length})"


def real_floats(value, name: str, error=ConfigurationError) -> np.ndarray:
    """``value`` (an array, a number, or nested lists of them) as a float64 array, where it holds
    real numbers: of a :data:`REAL_KINDS` dtype, or lists of ints and floats. Nothing else is
    converted: text (even ``"0.3"``), bools, complex numbers, objects and ragged lists are refused.
    The shape is the caller's to check. Not for a hot path: a float64 array is still copied
    where it is not C-contiguous, and lists are walked.

    Args:
        error: What to raise, called as ``error(name, reason)``: :class:`ConfigurationError` for
            a setting, :class:`~nnac.exceptions.SignalError` for a signal.
    """
    if isinstance(value, np.ndarray):
        array = value
    elif isinstance(value, (str, bytes)):
        raise error(name, f"is not an array of numbers: {shown(value)}")
    else:
        try:
            array = np.asarray(value)
        except (TypeError, ValueError):  # ragged lists
            raise error(name, f"is not an array of numbers: {shown(value)}") from None
        if array.dtype.kind in REAL_KINDS and isinstance(value, (list, tuple)) and _bools_in(value):
            raise error(name, f"is not an array of numbers: it holds a bool: {shown(value)}")
    if array.dtype.kind not in REAL_KINDS:
        real = "real " if array.dtype.kind == "c" else ""
        raise error(name, f"is not an array of {real}numbers ({_kind(array.dtype)}): "
                          f"{shown(value)}")  # fmt: skip
    return np.asarray(array, dtype=np.float64, order="C")  # (ascontiguousarray makes 0-d 1-d)


def _bools_in(items) -> bool:
    """Whether nested lists hold a bool (NumPy reads [True, 0.5] as [1.0, 0.5])."""
    for item in items:
        if isinstance(item, (bool, np.bool_)) or (
            isinstance(item, np.ndarray) and item.dtype.kind == "b"
        ):
            return True
        if isinstance(item, (list, tuple)) and _bools_in(item):
            return True
    return False


def _kind(dtype: np.dtype) -> str:
    names = {"b": "bools", "c": "complex numbers", "U": "text", "S": "bytes", "O": "objects",
             "V": "records", "M": "dates", "m": "durations"}  # fmt: skip
    return f"{names.get(dtype.kind, 'another kind')}, dtype {dtype}"


def real_vector(value, name: str, size: int | None = None) -> np.ndarray:
    """``value`` as a finite float64 vector (a number counts as one entry), of ``size`` entries
    if given: :func:`real_floats` with its shape and finiteness checked.

    Raises:
        ShapeError: another shape than (size,). ConfigurationError: not real numbers, not a vector,
            or a non-finite entry; each naming ``name``.
    """
    array = np.atleast_1d(real_floats(value, name))
    if size is not None and array.shape != (size,):
        raise ShapeError(name, (size,), array.shape)
    if array.ndim != 1:
        raise ConfigurationError(name, f"expected shape a vector, got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ConfigurationError(name, f"has a non-finite entry: {_entries(array)}")
    return array


def _entries(array: np.ndarray) -> str:
    """An array's entries for a message: all of a short one, the first and last of a long one."""
    return str(array) if array.size <= 20 else f"{array[:10]} … ({array.size} entries)"
