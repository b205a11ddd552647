"""How a message repeats what a user gave: cut short, and on one line.

Below :mod:`nnac.exceptions` (whose classes cut the names they echo) and :mod:`nnac.checks` (which
gives :func:`shown` to the rest of nnac), so that one helper serves both.
"""

from __future__ import annotations

import unicodedata
from pathlib import PurePath

#: The most characters of a user's value that a message repeats.
SHOWN_CHARS = 200
#: The most characters of an error or warning line that ``nnac`` prints.
LINE_CHARS = 1000
#: The Unicode categories a line never carries as they are: control characters (C0, DEL, C1: NUL
#: ends a C string, a newline breaks the line, ESC steers a terminal), lone surrogates (bytes of a
#: file name that are not UTF-8), and the line and paragraph separators.
UNPRINTED = frozenset(("Cc", "Cs", "Zl", "Zp"))


def shown(value, limit: int = SHOWN_CHARS) -> str:
    """``value`` as a message repeats it: cut to ``limit`` characters with its length said
    (``'aaaa…' (100000 characters)``) where it is longer.

    A string is shown as its repr (quoted, a control character escaped), anything else as its repr
    on one line, a path as it is written (its repr where it holds a character that does not print),
    cut in the middle so that its file name stays (``/home/…/log.npz (5000 characters)``).
    """
    if isinstance(value, PurePath):
        text = str(value)
        text = text if text.isprintable() else repr(text)
        if len(text) <= limit:
            return text
        return f"{text[: limit // 2]}…{text[-(limit // 2) :]} ({len(str(value))} characters)"
    try:
        text = repr(value) if isinstance(value, str) else " ".join(repr(value).split())
    except ValueError:  # Python refuses to print an int of more than 4300 digits
        return f"an integer of {value.bit_length()} bits"
    if len(text) <= limit:
        return text
    length = len(value) if isinstance(value, str) else len(text)
    return f"{text[:limit]}… ({length} characters)"


def one_line(text: str, limit: int = LINE_CHARS) -> str:
    """``text`` as one printed line: each character of :data:`UNPRINTED` escaped (``\\n``,
    ``\\x1b``), then cut to ``limit`` characters with its length said. The last guard of what
    ``nnac`` prints; each message cuts what it echoes (:func:`shown`) well before this."""
    text = "".join(
        repr(char)[1:-1] if unicodedata.category(char) in UNPRINTED else char for char in text
    )
    return text if len(text) <= limit else f"{text[:limit]}… ({len(text)} characters)"


def label(name: str) -> str:
    """A user's name at the head of a message (``sweep.controller.seed``, ``file.py:Class``): as
    it is where it is short and prints, else :func:`shown` (quoted, cut)."""
    if isinstance(name, str) and len(name) <= SHOWN_CHARS and name.isprintable():
        return name
    return shown(name)
