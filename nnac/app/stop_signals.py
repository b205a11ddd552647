"""SIGTERM and SIGHUP end a run as Ctrl-C does: what ran is saved, and the exit status says which.

Inside :func:`stopping_on_signals` the first SIGINT, SIGTERM or SIGHUP raises
:class:`KeyboardInterrupt` where the program is (the simulation loop catches it and keeps its log);
further signals are counted but ignored, so that a second Ctrl-C or a closing terminal cannot tear
the save that follows. SIGKILL cannot be caught: the files already written stay whole (they are
written atomically) and the viewer's server stops with nnac (see :mod:`nnac.viewer.meshcat_process`).
"""

from __future__ import annotations

import contextlib
import signal

#: The signals that end a run and keep its log.
STOP_SIGNALS = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP")
                     if hasattr(signal, name))  # fmt: skip


class _State:
    received: int | None = None


def _stop(signum, frame) -> None:
    if _State.received is None:
        _State.received = signum
        raise KeyboardInterrupt
    # a second signal while the run is being saved: the save goes on


def received() -> int | None:
    """The signal that stopped the run, or None."""
    return _State.received


def signal_name() -> str:
    """The name of the signal that stopped the run (SIGINT when none was recorded)."""
    return signal.Signals(_State.received or signal.SIGINT).name


def exit_status() -> int:
    """128 + the stopping signal's number (130 for Ctrl-C, 143 for SIGTERM, 129 for SIGHUP)."""
    return 128 + int(_State.received or signal.SIGINT)


@contextlib.contextmanager
def stopping_on_signals():
    """Install the handlers for the duration of the block (main thread only), then restore them."""
    _State.received = None
    previous = {}
    try:
        for number in STOP_SIGNALS:
            previous[number] = signal.signal(number, _stop)
    except ValueError:  # not the main thread: signals stay as they are
        pass
    try:
        yield
    finally:
        for number, handler in previous.items():
            signal.signal(number, handler)
