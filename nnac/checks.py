"""Checks of user-given numbers and paths that every layer shares, each raising one
:class:`ConfigurationError` (or, for :func:`real_floats`, the error class its caller names), and
:func:`shown`, how every message repeats a user's value (cut short)."""

from __future__ import annotations

import math
import os
import unicodedata
from pathlib import Path

import numpy as np

# the rest of nnac takes these from here (one helper each)
from nnac._messages import SHOWN_CHARS as SHOWN_CHARS
from nnac._messages import label as label
from nnac._messages import one_line as one_line
from nnac._messages import shown
from nnac.exceptions import ConfigurationError, ShapeError

#: The longest path nnac takes [characters]: Linux's PATH_MAX.
PATH_CHARS = 4096
#: The longest name of one file or folder in a path [bytes, UTF-8]: NAME_MAX of Linux's file
#: systems (the system refuses a longer one with ENAMETOOLONG, an OSError a check would raise).
NAME_BYTES = 255
#: What a path may not hold, by Unicode category (:data:`nnac._messages.UNPRINTED`'s).
_UNPRINTED = {"Cc": "a control character", "Cs": "a byte that is not UTF-8",
              "Zl": "a line separator", "Zp": "a paragraph separator"}  # fmt: skip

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
    try:
        return float(value)
    except OverflowError:  # an int beyond any float
        raise ConfigurationError(name, f"must be a number{' ' + what if what else ''}, got "
                                       f"{shown(value)}, beyond any float") from None  # fmt: skip


def positive(value, name: str, unit: str) -> float:
    """``value`` as a float after checking that it is a real number (not a bool or a string),
    finite and > 0 (``unit`` for the message)."""
    number = _number(value, name, "> 0")
    if not (math.isfinite(number) and number > 0):
        raise ConfigurationError(
            name, f"must be > 0{' ' + unit if unit else ''}, got {shown(value)}"
        )
    return number


def non_negative(value, name: str, unit: str = "") -> float:
    """``value`` as a float after checking that it is a real number (not a bool or a string),
    finite and >= 0 (``unit`` for the message)."""
    number = _number(value, name, ">= 0")
    if not (math.isfinite(number) and number >= 0):
        raise ConfigurationError(
            name, f"must be >= 0{' ' + unit if unit else ''}, got {shown(value)}"
        )
    return number


def finite_number(value, name: str) -> float:
    """``value`` as a float after checking that it is a real number (not a bool or a string) and
    finite."""
    number = _number(value, name, "")
    if not math.isfinite(number):
        raise ConfigurationError(name, f"must be a finite number, got {shown(value)}")
    return number


def checked_path(value, name: str) -> Path:
    """``value`` as a :class:`~pathlib.Path`, where it can name a file: text or a path-like of
    text, not empty, at most :data:`PATH_CHARS` characters and :data:`NAME_BYTES` per name,
    without NUL (which the system cannot
    take) or another control character, a line separator, or bytes that are not UTF-8. Every door of nnac that takes a path calls it first (the
    command line's options, a scenario file's ``urdf``, a SPEC, :meth:`Robot.load`, the files a log
    or an export is written to), so that each refuses such a path by name, in one line.

    Raises:
        ConfigurationError: naming ``name``, and the character and its position (from 0).
    """
    text = os.fspath(value) if isinstance(value, (str, os.PathLike)) else None
    if not isinstance(text, str):
        raise ConfigurationError(name, f"must be a path, got {shown(value)}")
    if not text:
        raise ConfigurationError(name, "is empty: give a path")
    for index, char in enumerate(text):
        what = _UNPRINTED.get(unicodedata.category(char))
        if what:
            raise ConfigurationError(
                name, f"holds {what} ({char!r}) at position {index}: {shown(text)}"
            )
    if len(text) > PATH_CHARS:
        raise ConfigurationError(
            name, f"is {len(text)} characters long, more than any path ({PATH_CHARS}): "
            f"{shown(text)}",
        )  # fmt: skip
    longest = max(text.split(os.sep), key=lambda part: len(part.encode()))
    if len(longest.encode()) > NAME_BYTES:
        raise ConfigurationError(
            name, f"has a name of {len(longest.encode())} bytes, more than a file's "
            f"({NAME_BYTES}): {shown(Path(text))}",
        )  # fmt: skip
    return Path(text)


def check_keys(table: dict, valid: set[str], where: str) -> None:
    """Refuse a key of ``table`` that is not in ``valid``, naming the table ``where`` and the valid keys.

    Raises:
        ConfigurationError: for the first unknown key (sorted).
    """
    unknown = sorted(set(table) - set(valid))
    if unknown:
        raise ConfigurationError(
            where, f"unknown key {shown(unknown[0])}; valid keys: {', '.join(sorted(valid))}"
        )


def boolean(value, name: str) -> bool:
    """``value`` as a bool, where it is one (Python's or NumPy's).

    Raises:
        ConfigurationError: for anything else (1, "true", None).
    """
    if not isinstance(value, (bool, np.bool_)):
        raise ConfigurationError(name, f"must be true or false, got {shown(value)}")
    return bool(value)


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
