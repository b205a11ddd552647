"""A Meshcat server on a chosen port: ``python -m nnac._meshcat_server [--port P]``.

Meshcat's own ``meshcat-server`` takes no web port and silently moves to the next free one; nnac
needs the port the user asked for, or a clear error when it is taken. Prints ``zmq_url=…`` and
``web_url=…`` on success, or ``error=…`` and exits with status 3.
"""

from __future__ import annotations

import argparse
import functools
import sys


def main() -> int:
    parser = argparse.ArgumentParser()
    parser.add_argument("--port", type=int, default=None)
    parser.add_argument("--host", default="127.0.0.1")
    args = parser.parse_args()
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
