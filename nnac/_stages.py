"""Saying what a long preparation is doing: the stages a run goes through before it starts.

Preparing an arm nnac has not seen (reading its URDF, searching a start posture, a start for the
path, placing the path, checking it, deriving the gains) can take tens of seconds of silence. The
steps that may take long are marked :func:`staged` (or run inside :func:`stage`); they cost nothing
unless a caller, ``nnac run`` by default, wraps the preparation in :func:`announcing`. Then, once
the preparation has taken ``after`` seconds (2 by default; 0 in tests: no sleeping), each stage
under way says so on stderr in a whole line, ``nnac: preparing: start posture search (2.0 s so
far)``, each name once, and the end of a preparation that said anything says how long it took.
"""

from __future__ import annotations

import contextlib
import functools
import sys
import threading
import time

#: The preparation time after which :func:`announcing` says what it is doing [s].
AFTER = 2.0

_active: _Announcer | None = None


class _Announcer:
    """The stages under way (innermost last) and the names already said, behind one lock: a timer
    thread says the current stage at ``after`` seconds, :meth:`enter` any later one at once."""

    def __init__(self, after: float, stream, clock):
        self.after, self.stream, self.clock = after, stream, clock
        self.start = clock()
        self.stack: list[str] = []
        self.said: set[str] = set()
        self.late = False
        self.lock = threading.Lock()
        self.timer = None
        if after > 0:
            self.timer = threading.Timer(after, self._due)
            self.timer.daemon = True  # never keeps a process alive
            self.timer.start()

    def _due(self) -> None:
        with self.lock:
            self.late = True
            if self.stack:
                self._say(self.stack[-1])

    def enter(self, what: str) -> None:
        with self.lock:
            self.stack.append(what)
            if self.late or self.clock() - self.start >= self.after:
                self.late = True
                self._say(what)

    def leave(self) -> None:
        with self.lock:
            self.stack.pop()

    def _say(self, what: str) -> None:
        if what in self.said:
            return
        self.said.add(what)
        self.stream.write(f"nnac: preparing: {what} ({self.clock() - self.start:.1f} s so far)\n")
        self.stream.flush()

    def close(self, finished: bool) -> None:
        """Stop saying stages; one line with the time taken if any was said and the preparation
        ``finished`` (one that raised says nothing of being prepared: its error follows)."""
        if self.timer is not None:
            self.timer.cancel()
        with self.lock:
            if self.said and finished:
                self.stream.write(f"nnac: prepared in {self.clock() - self.start:.1f} s\n")
                self.stream.flush()
            self.said = set()


@contextlib.contextmanager
def announcing(after: float | None = None, stream=None, clock=time.monotonic, enabled=True):
    """Within this block, say each :func:`stage` under way once the block has taken ``after``
    seconds [s] (:data:`AFTER` if None), in whole lines on ``stream`` (stderr); ``clock`` gives
    seconds. Disabled (``nnac run --quiet``), or inside another such block, it says nothing more."""
    global _active
    if not enabled or _active is not None:
        yield
        return
    announcer = _Announcer(AFTER if after is None else after, stream or sys.stderr, clock)
    _active = announcer
    finished = False
    try:
        yield
        finished = True
    finally:
        _active = None
        announcer.close(finished)


@contextlib.contextmanager
def stage(what: str):
    """Mark the block as the preparation's stage ``what`` ("posture search"): said when it runs
    late inside :func:`announcing`, nothing otherwise."""
    announcer = _active
    if announcer is None:
        yield
        return
    announcer.enter(what)
    try:
        yield
    finally:
        announcer.leave()


def staged(what: str):
    """Decorator: every call of the function is the stage ``what`` (see :func:`stage`)."""

    def decorate(function):
        @functools.wraps(function)
        def wrapper(*args, **kwargs):
            with stage(what):
                return function(*args, **kwargs)

        return wrapper

    return decorate


__all__ = ["AFTER", "announcing", "stage", "staged"]
