"""What every hostile case shares (tests/test_hostile_doors.py, test_hostile_api.py): the bound
on a line, the alarm that fails a hang, and the checks of one refusal at the command line and at
the API."""

from __future__ import annotations

import signal
from pathlib import Path

import pytest

from nnac.app.cli import main

#: The most characters an error line may have (the issue's bound; messages cut far earlier).
LINE = 1000
LONG = "a" * 100_000
#: The characters no path may hold, each by its kind.
CONTROL = {"NUL": "\x00", "newline": "\n", "escape": "\x1b", "DEL": "\x7f", "C1": "\x85",
           "line separator": "\u2028", "undecodable byte": "\udcff"}  # fmt: skip
SPEC = '[simulation]\nduration = 0.2\n\n[sweep]\n"controller.seed" = [0, 1]\n'


@pytest.fixture(autouse=True)
def alarm(request):
    """Fail a case that takes more than its module's ``ALARM_SECONDS`` (60 s unless it says) instead
    of hanging the suite (autouse where it is imported)."""
    seconds = getattr(request.module, "ALARM_SECONDS", 60)

    def expired(signum, frame):
        raise TimeoutError(f"a hostile case took more than {seconds} s")

    previous = signal.signal(signal.SIGALRM, expired)
    signal.alarm(seconds)
    yield
    signal.alarm(0)
    signal.signal(signal.SIGALRM, previous)


def refused(capsys, arguments: list[str], status: int = 2) -> str:
    """Run ``nnac ARGUMENTS``; check the status, one stderr line, no traceback, the bound (an
    option argparse refuses exits as ``nnac`` does: SystemExit(2))."""
    try:
        code = main(arguments)
    except SystemExit as stop:
        code = stop.code
    err = capsys.readouterr().err
    assert code == status, err
    assert err.count("\n") == 1 and err.startswith("nnac: error: "), err
    assert "Traceback" not in err and len(err) < LINE, err[:2000]
    return err


def one_error(kind, call) -> str:
    """``call()`` raises ``kind``, in one line under the bound; returns its message."""
    with pytest.raises(kind) as caught:
        call()
    text = str(caught.value)
    assert "\n" not in text and len(text) < LINE, text[:2000]
    return text


def spec_file(folder: Path) -> Path:
    """A SPEC of two short cases, written into ``folder``."""
    (folder / "spec.toml").write_text(SPEC)
    return folder / "spec.toml"
