"""The Meshcat server as a child process of nnac, bound to loopback, stopped with nnac.

The server (``nnac.viewer.meshcat_server``) runs in its own session so that a terminal's Ctrl-C reaches
nnac only; :meth:`MeshcatServer.close` stops it, and the viewer closes it on every exit path.
"""

from __future__ import annotations

import contextlib
import os
import select
import subprocess
import sys
import tempfile
import time
import warnings

from nnac.checks import shown
from nnac.exceptions import ConfigurationError, NnacWarning, ViewerError

LOOPBACK = "127.0.0.1"


def check_port(port) -> None:
    """Refuse a web port outside 1–65535 (None, the default choice, passes).

    Raises:
        ConfigurationError: naming the value.
    """
    if port is None:
        return
    if isinstance(port, bool) or not isinstance(port, int) or not 1 <= port <= 65535:
        raise ConfigurationError(
            "--port", f"must be a whole number from 1 to 65535, got {shown(port)}"
        )


class MeshcatServer:
    """A Meshcat server in a child process, on ``port`` (or the first free port from 7000).

    Args:
        port: The web port, 1–65535 (None: the first free from 7000).
        timeout: How long the server may take to start [s].
        host: The address it listens on (loopback by default; any other is warned about).

    Raises:
        ViewerError: if meshcat is missing or the port cannot be used (the message says which).
        ConfigurationError: a port outside 1–65535.
    """

    def __init__(self, port: int | None = None, timeout: float = 30.0, host: str = LOOPBACK):
        check_port(port)
        if host not in ("127.0.0.1", "localhost", "::1"):
            warnings.warn(
                f"the viewer will listen on {host}: anyone who can reach this machine there can "
                "watch the run (the default, 127.0.0.1, is this machine only)",
                NnacWarning,
                stacklevel=3,
            )
        # --parent: the server exits when nnac does, however nnac ends
        command = [sys.executable, "-u", "-m", "nnac.viewer.meshcat_server", "--host", host,
                   "--parent", str(os.getpid())]  # fmt: skip
        if port is not None:
            command += ["--port", str(int(port))]
        # the server logs every browser connection on stderr: a file, so that no pipe ever fills
        self._stderr = tempfile.TemporaryFile()  # noqa: SIM115 (closed in close())
        # unbuffered, so that select() sees every line that has not been read yet
        self.process = subprocess.Popen(
            command, stdout=subprocess.PIPE, stderr=self._stderr, start_new_session=True, bufsize=0
        )
        self.zmq_url = self.web_url = None
        deadline = time.monotonic() + timeout
        while self.web_url is None:
            remaining = deadline - time.monotonic()
            ready, _, _ = select.select([self.process.stdout], [], [], max(remaining, 0.0))
            if not ready:
                self.close()
                raise ViewerError(f"the Meshcat server did not start within {timeout:g} s")
            line = self.process.stdout.readline().decode("utf-8", "replace").strip()
            if line.startswith("zmq_url="):
                self.zmq_url = line[len("zmq_url=") :]
            elif line.startswith("web_url="):
                self.web_url = line[len("web_url=") :]
            elif line.startswith("error="):
                self.close()
                raise ViewerError(f"the Meshcat server cannot start: {line[len('error=') :]}")
            elif not line and self.process.poll() is not None:
                self._stderr.seek(0)
                error = self._stderr.read().decode("utf-8", "replace").strip()
                self.close()
                raise ViewerError(f"the Meshcat server exited at start: {error[-500:]}")

    @property
    def port(self) -> int:
        """The web port the server listens on."""
        return int(self.web_url.rsplit(":", 1)[1].split("/")[0])

    def close(self) -> None:
        """Stop the server process (safe to call twice)."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        self.process.stdout.close()
        self._stderr.close()


@contextlib.contextmanager
def server_errors():
    """Turn the zmq errors of a gone or stuck Meshcat server into :class:`ViewerError`."""
    try:
        yield
    except (ViewerError, OSError):
        raise
    except Exception as error:
        if type(error).__module__.startswith("zmq"):
            raise ViewerError(f"the Meshcat server does not answer: {error}") from None
        raise
