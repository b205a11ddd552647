"""Plain ASCII where the terminal needs it: what nnac prints, transliterated on a stream whose
encoding cannot carry its symbols (τ, ᵀ, Ω, ·, ²: a C locale, ``PYTHONIOENCODING=ascii``, a
Windows code page), instead of a UnicodeEncodeError's traceback or ``?`` marks.

The table below names the symbols nnac's messages use; an accent it does not name is dropped
(é → e), and any other character the encoding lacks is written as its backslash escape
(``\\u2207``): readable, and never a traceback.
"""

from __future__ import annotations

import sys
import unicodedata

#: Each symbol nnac prints and its ASCII spelling ("q̇" → "qdot", "θ̂" → "theta_hat": the
#: combining marks follow their letter).
TRANSLITERATION = {
    "τ": "tau", "ᵀ": "^T", "Ω": "Omega", "ω": "omega", "·": "*", "²": "^2", "³": "^3",
    "⁻": "^-", "¹": "^1", "θ": "theta", "Θ": "Theta", "λ": "lambda", "Λ": "Lambda",
    "Γ": "Gamma", "γ": "gamma", "κ": "kappa", "ζ": "zeta", "σ": "sigma", "Σ": "Sigma",
    "μ": "u", "µ": "u", "π": "pi", "Δ": "Delta", "δ": "delta", "ε": "eps", "η": "eta",
    "ρ": "rho", "φ": "phi", "ψ": "psi", "α": "alpha", "β": "beta", "ν": "nu", "ξ": "xi",
    "∇": "grad", "∂": "d", "‖": "||", "→": "->", "←": "<-", "↔": "<->", "×": "x",
    "≈": "~", "≤": "<=", "≥": ">=", "≠": "!=", "±": "+/-", "−": "-", "–": "-", "—": "--",
    "…": "...", "°": " deg", "½": "1/2", "√": "sqrt", "∞": "inf", "∈": " in ",
    "‘": "'", "’": "'", "“": '"', "”": '"', "•": "*", "₀": "0", "₁": "1", "₂": "2",
    "₃": "3", "ₓ": "x", "ₕ": "h", "\u0307": "dot", "\u0302": "_hat", "\u0303": "_tilde",
}  # fmt: skip
_TABLE = str.maketrans(TRANSLITERATION)
#: The symbols whose absence from an encoding makes nnac transliterate what it prints.
PROBE = "τᵀΩ·²"


def plain(text: str, encoding: str = "ascii") -> str:
    """``text`` in what ``encoding`` can write: :data:`TRANSLITERATION` first (on the text
    decomposed, so that a letter's dot or hat is a mark of its own), other accents dropped, then
    each remaining character the encoding lacks as a backslash escape."""
    text = unicodedata.normalize("NFD", text).translate(_TABLE)
    text = "".join(c for c in text if not unicodedata.combining(c))
    return text.encode(encoding, "backslashreplace").decode(encoding)


def needs_plain(stream) -> bool:
    """Whether ``stream``'s encoding cannot write :data:`PROBE` (a stream that names none is
    taken as able)."""
    encoding = getattr(stream, "encoding", None)
    if not encoding:
        return False
    try:
        PROBE.encode(encoding)
    except (UnicodeEncodeError, LookupError):
        return True
    return False


class PlainStream:
    """A text stream that writes :func:`plain` text to ``stream`` (everything else, ``flush``,
    ``isatty``, ``fileno``, ``encoding``, is the stream's own)."""

    def __init__(self, stream):
        self.stream = stream

    def write(self, text: str) -> int:
        """Write ``text`` transliterated; returns the characters given (as a text stream does)."""
        self.stream.write(plain(text, self.stream.encoding))
        return len(text)

    def writelines(self, lines) -> None:
        """Write each line transliterated."""
        for line in lines:
            self.write(line)

    def __getattr__(self, name):
        return getattr(self.stream, name)


def install():
    """Put a :class:`PlainStream` in place of ``sys.stdout`` and ``sys.stderr`` where their
    encoding needs it (:func:`needs_plain`); returns what puts the streams back."""
    before = sys.stdout, sys.stderr
    if needs_plain(sys.stdout):
        sys.stdout = PlainStream(sys.stdout)
    if needs_plain(sys.stderr):
        sys.stderr = PlainStream(sys.stderr)

    def restore() -> None:
        sys.stdout, sys.stderr = before

    return restore


__all__ = ["PROBE", "TRANSLITERATION", "PlainStream", "install", "needs_plain", "plain"]
