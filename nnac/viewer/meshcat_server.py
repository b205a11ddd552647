"""A Meshcat server on a chosen port: ``python -m nnac.viewer.meshcat_server [--port P]``.

Meshcat's own ``meshcat-server`` takes no web port and silently moves to the next free one; nnac
needs the port the user asked for, or a clear error when it is taken. Prints ``zmq_url=…`` and
``web_url=…`` on success, or ``error=…`` and exits with status 3.

With ``--parent PID`` it exits as soon as that process is gone, however it ended (SIGKILL too): the
kernel's parent-death signal on Linux, and a watchdog thread that polls the parent everywhere.
"""

from __future__ import annotations

import argparse
import functools
import os
import signal
import sys
import threading
import time


def die_with(parent: int) -> None:
    """Exit when process ``parent`` is gone: its death signal (Linux), and a polling watchdog."""
    if sys.platform.startswith("linux"):
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG: SIGTERM when the parent thread dies

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.25)
        os._exit(0)  # re-parented: nnac is gone

    if os.getppid() != parent:  # it died before the signal was armed
        os._exit(0)
    threading.Thread(target=watch, daemon=True).start()


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--port", type=int, default=None)
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--parent", type=int, default=None)
    args = parser.parse_args()
    if args.parent is not None:
        die_with(args.parent)
    try:
        from meshcat.servers.zmqserver import ZMQWebSocketBridge
    except ImportError as error:
        print(f"error=meshcat is not installed ({error})", flush=True)
        return 3

    class LoopbackBridge(ZMQWebSocketBridge):
        """Meshcat's bridge with its web server bound to ``host`` (meshcat's binds every interface)."""

        def make_app(self):
            app = super().make_app()
            app.listen = functools.partial(app.listen, address=self.host)
            return app

    try:
        bridge = LoopbackBridge(host=args.host, port=args.port)
    except OSError as error:
        print(f"error=cannot listen on {args.host}:{args.port}: {error}", flush=True)
        return 3
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    bridge.run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
