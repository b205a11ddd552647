"""`--scheduler`: every address parsed and refused in one line before anything starts, a deadline
on the TCP connect and the handshake together, and a peer that is not a Dask scheduler refused
without reading more than nnac's bound (fake peers in threads of the test)."""

from __future__ import annotations

import asyncio
import contextlib
import socket
import struct
import subprocess
import sys
import threading
import time
import tracemalloc

import psutil
import pytest

from nnac.exceptions import ConfigurationError
from nnac.sweep import scheduler as probing
from nnac.sweep.run import run_sweep
from nnac.sweep.scheduler import PROBE_BYTES, probe, scheduler_address
from nnac.sweep.spec import spec_from_tables

NNAC = [sys.executable, "-m", "nnac.app.cli"]
SPEC = ({"simulation": {"duration": 0.3}}, {"controller.seed": [0]})
#: What a deadline may be exceeded by here: process start-up and a loaded machine, not the wait.
MARGIN = 20.0


class FakePeer:
    """A TCP server on 127.0.0.1 whose every accepted connection gets ``answer(connection)``
    (in the server's thread), then stays open until :meth:`stop`."""

    def __init__(self, answer=None):
        self.answer = answer
        self.listener = socket.create_server(("127.0.0.1", 0))
        self.listener.settimeout(0.05)  # how often the accept loop looks at the stop flag
        self.port = self.listener.getsockname()[1]
        self.address = f"tcp://127.0.0.1:{self.port}"
        self.accepted = threading.Event()
        self.stopping = threading.Event()
        self.connections: list[socket.socket] = []
        self.thread = threading.Thread(target=self._serve, name="fake-peer", daemon=True)

    def __enter__(self):
        self.thread.start()
        return self

    def __exit__(self, *_):
        self.stopping.set()
        self.thread.join(timeout=30)
        assert not self.thread.is_alive()
        for connection in self.connections:
            connection.close()
        self.listener.close()

    def _serve(self):
        while not self.stopping.is_set():
            try:
                connection, _ = self.listener.accept()
            except TimeoutError:
                continue
            self.connections.append(connection)
            self.accepted.set()
            if self.answer is not None:
                with contextlib.suppress(OSError):  # the prober hung up first
                    self.answer(connection)


def _one_line(error: BaseException, limit: int = 600) -> str:
    text = str(error)
    assert "\n" not in text and len(text) <= limit, text[:1000]
    return text


@pytest.mark.parametrize(
    ("address", "expected"),
    [
        ("notaurl", "missing port number"),
        ("tcp://127.0.0.1", "missing port number"),
        ("tcp://[::1]", "missing port number"),
        ("tcp://host:", "the port must be a number"),
        ("tcp://host:0", "the port must be a number"),
        ("tcp://host:65536", "the port must be a number"),
        ("tcp://host:８７８６", "the port must be a number"),  # fullwidth digits: isdigit() is True
        ("tcp://host:8786/path", "the port must be a number"),
        ("http://host:8786", "tcp:// schedulers only, not 'http://'"),
        ("tls://host:8786", "tcp:// schedulers only, not 'tls://'"),
        ("tcp://ho\x00st:8786", r"control character ('\x00' at 8)"),
        ("tcp://host:87\n86", r"control character ('\n' at 13)"),
        ("tcp://bad_host!:8786", "is not a host name or an IP address"),
        ("tcp://:8786", "is not a host name or an IP address"),
        ("tcp://[nonsense]:8786", "is not a host name or an IP address"),
        ("tcp://" + "a" * 100_000 + ":8786", "is not a host name or an IP address"),
        ("tcp://host:" + "9" * 100_000, "the port must be a number"),
        ("x" * 100_000, "missing port number"),
        (8786, "must be an address tcp://HOST:PORT"),
    ],
)
def test_a_bad_address_is_one_bounded_line(address, expected):
    with pytest.raises(ConfigurationError) as caught:
        scheduler_address(address)
    text = _one_line(caught.value)
    assert text.startswith("--scheduler: ") and expected in text
    if isinstance(address, str) and len(address) > 1000:
        assert f"({len(address)} characters)" in text


@pytest.mark.parametrize(
    ("address", "parsed"),
    [
        ("tcp://127.0.0.1:8786", ("tcp://127.0.0.1:8786", "127.0.0.1", 8786)),
        ("127.0.0.1:8786", ("tcp://127.0.0.1:8786", "127.0.0.1", 8786)),
        ("tcp://scheduler.cluster.local:1", ("tcp://scheduler.cluster.local:1",
                                             "scheduler.cluster.local", 1)),
        ("tcp://[::1]:8786", ("tcp://[::1]:8786", "::1", 8786)),
    ],
)  # fmt: skip
def test_a_good_address_is_kept(address, parsed):
    assert scheduler_address(address) == parsed


def _threads_and_children() -> tuple[set[int], set[int]]:
    """The idents of this process's threads and the pids of its children (an earlier test's
    cluster may still be closing its own: only what appears during the test counts)."""
    children = {child.pid for child in psutil.Process().children(recursive=True)}
    return {thread.ident for thread in threading.enumerate()}, children


def _no_thread_or_child_left(before: tuple[set[int], set[int]]) -> None:
    threads, children = _threads_and_children()
    assert threads <= before[0]
    assert children <= before[1]


def test_a_port_that_accepts_and_never_answers_ends_the_sweep_at_the_deadline(tmp_path):
    spec = spec_from_tables(*SPEC)
    outcome = {}

    def sweep():  # in a thread of its own, so that a hang fails the test instead of stalling it
        try:
            run_sweep(spec, tmp_path / "out", scheduler=peer.address, connect_timeout=1.0,
                      progress=False)  # fmt: skip
        except BaseException as error:  # what the test looks at
            outcome["error"] = error

    with FakePeer() as peer:
        before = _threads_and_children()
        start = time.monotonic()
        runner = threading.Thread(target=sweep, name="sweep-under-test", daemon=True)
        runner.start()
        runner.join(timeout=1.0 + MARGIN)
        elapsed = time.monotonic() - start
        assert not runner.is_alive(), "the sweep did not end at its deadline"
        assert peer.accepted.is_set()  # the connect worked: the deadline held the handshake
        _no_thread_or_child_left(before)
    assert isinstance(outcome.get("error"), ConfigurationError), outcome
    text = _one_line(outcome["error"])
    assert f"no Dask scheduler answered at {peer.address} within 1 s" in text
    assert 1.0 <= elapsed < 1.0 + MARGIN
    assert not (tmp_path / "out" / "results.csv").exists()


def test_the_command_ends_at_its_deadline_with_one_line(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text('[simulation]\nduration = 0.3\n\n[sweep]\n"controller.seed" = [0]\n')
    with FakePeer() as peer:
        start = time.monotonic()
        done = subprocess.run([*NNAC, "sweep", str(spec), "--out", str(tmp_path / "out"),
                               "--scheduler", peer.address], capture_output=True, text=True,
                              timeout=probing.CONNECT_TIMEOUT + 2 * MARGIN)  # fmt: skip
        elapsed = time.monotonic() - start
        assert peer.accepted.is_set()
    assert done.returncode == 2
    assert done.stderr == (
        f"nnac: error: --scheduler: no Dask scheduler answered at {peer.address} within "
        f"{probing.CONNECT_TIMEOUT:g} s (the port accepted the connection and sent nothing Dask "
        "would, or not all of it)\n"
    )
    assert probing.CONNECT_TIMEOUT <= elapsed < probing.CONNECT_TIMEOUT + MARGIN


@pytest.mark.parametrize(
    "scheduler", ["notaurl", "tcp://a\x01b:1", "tcp://" + "h" * 100_000 + ":8786"],
    ids=["no-port", "control-character", "100000-characters"],  # (a NUL cannot be in argv)
)  # fmt: skip
def test_the_command_refuses_a_bad_address_before_reading_the_spec(tmp_path, scheduler):
    # the SPEC does not exist: the address is refused first, and nothing is created
    out = tmp_path / "out"
    done = subprocess.run([*NNAC, "sweep", str(tmp_path / "missing.toml"), "--out", str(out),
                           "--scheduler", scheduler], capture_output=True, text=True,
                          timeout=120)  # fmt: skip
    assert done.returncode == 2 and "Traceback" not in done.stderr
    assert done.stderr.count("\n") == 1 and len(done.stderr) < 600
    assert done.stderr.startswith("nnac: error: --scheduler: ")
    assert not out.exists()


def _send(data: bytes):
    return lambda connection: connection.sendall(data)


def _message(*frames: bytes) -> bytes:
    """One message as Dask's TCP comm frames it: the length of what follows, the frames' count
    and lengths, the frames."""
    prelude = struct.pack(f"Q{len(frames)}Q", len(frames), *map(len, frames))
    body = prelude + b"".join(frames)
    return struct.pack("Q", len(body)) + body


@pytest.mark.parametrize(
    ("answer", "expected"),
    [
        (struct.pack("Q", 2**62), f"claims {2**62} bytes"),
        (struct.pack("Q", PROBE_BYTES + 1), f"claims {PROBE_BYTES + 1} bytes"),
        (b"HTTP/1.1 400 Bad Request\r\n\r\n", "claims"),
        (struct.pack("Q", 64) + struct.pack("Q", 2**40) + bytes(56), f"claims {2**40} frames"),
        (_message(b"\xc1 not msgpack"), "is not Dask's handshake"),
        (_message(b"\x81\xa1a\x01"), "is not Dask's handshake"),  # msgpack {"a": 1}
        (struct.pack("Q", 100) + bytes(10), "closed the connection after 10 of 100 bytes"),
        (b"", "closed the connection after 0 of 8 bytes"),
    ],
    ids=["2^62-bytes", "over-the-bound", "http", "2^40-frames", "not-msgpack", "other-keys",
         "cut-short", "closed"],
)  # fmt: skip
def test_a_peer_that_is_not_dask_is_refused_within_the_bound(answer, expected):
    def reply(connection):
        connection.sendall(answer)
        connection.shutdown(socket.SHUT_WR)  # what it says is all it says

    with FakePeer(reply) as peer:
        address, host, port = scheduler_address(peer.address)
        tracemalloc.start()
        try:
            with pytest.raises(ConfigurationError) as caught:
                probe(address, host, port, timeout=60.0)
            _, peak = tracemalloc.get_traced_memory()
        finally:
            tracemalloc.stop()
    text = _one_line(caught.value)
    assert text.startswith(f"--scheduler: the peer at {address} is not a Dask scheduler: ")
    assert expected in text
    assert peak < 4 * PROBE_BYTES  # what was read is bounded, whatever the peer claims


def test_a_sweep_given_a_peer_claiming_2_62_bytes_is_refused(tmp_path):
    spec = spec_from_tables(*SPEC)
    peer = FakePeer(_send(struct.pack("Q", 2**62)))
    with peer, pytest.raises(ConfigurationError, match=r"claims 4611686018427387904 bytes"):
        run_sweep(spec, tmp_path / "out", scheduler=peer.address, progress=False)


def test_nothing_listening_is_one_line():
    with socket.create_server(("127.0.0.1", 0)) as taken:
        port = taken.getsockname()[1]
    address = f"tcp://127.0.0.1:{port}"
    with pytest.raises(ConfigurationError) as caught:
        probe(*scheduler_address(address), timeout=60.0)
    assert (
        _one_line(caught.value)
        == f"--scheduler: no Dask scheduler at {address}: Connection refused"
    )


def test_dask_s_own_listener_passes_the_probe():
    """The probe reads Dask's real handshake: a comm listener of distributed's, in a loop of its
    own in a thread, answers it as a scheduler does."""
    from distributed.comm import listen

    ready, stop, result = threading.Event(), None, {}
    loop = asyncio.new_event_loop()

    async def serve():
        nonlocal stop
        stop = asyncio.Event()

        async def handle(comm):
            await comm.close()

        listener = listen("tcp://127.0.0.1:0", handle)
        await listener.start()
        result["address"] = listener.contact_address
        ready.set()
        await stop.wait()
        listener.stop()

    thread = threading.Thread(target=loop.run_until_complete, args=(serve(),), daemon=True)
    thread.start()
    try:
        assert ready.wait(timeout=60)
        handshake = probe(*scheduler_address(result["address"]), timeout=60.0)
    finally:
        loop.call_soon_threadsafe(stop.set)
        thread.join(timeout=60)
        loop.close()
    assert tuple(handshake["python"]) == tuple(sys.version_info)[:3]
    assert set(probing.HANDSHAKE_KEYS) <= set(handshake)


def test_the_probe_is_what_stands_before_dask_s_client(tmp_path, monkeypatch):
    """The parsed address is probed, then Dask's client is given it, and the client's failure is
    one line too."""
    calls = []
    monkeypatch.setattr("nnac.sweep.run.probe", lambda *a, **k: calls.append(a))
    monkeypatch.setattr("distributed.Client", lambda *a, **k: (_ for _ in ()).throw(OSError("x")))
    spec = spec_from_tables(*SPEC)
    with pytest.raises(
        ConfigurationError, match=r"no Dask scheduler answers at tcp://127\.0\.0\.1:9: x"
    ):
        run_sweep(spec, tmp_path / "out", scheduler="127.0.0.1:9", progress=False)
    assert calls == [("tcp://127.0.0.1:9", "127.0.0.1", 9)]
