"""The address of a Dask scheduler that a sweep is given: checked before anything starts, then probed.

:func:`scheduler_address` parses ``--scheduler`` (``tcp://HOST:PORT``, or ``HOST:PORT``) and
refuses anything else in one line: another scheme, a missing or bad port, a control character, a
host that is no host name or IP address. :func:`probe` then connects with a plain socket and reads
the scheduler's handshake, the first message Dask sends on every connection it accepts (without
waiting for the client's), within :data:`CONNECT_TIMEOUT` for the TCP connect and that message
together. Only a peer that answered with Dask's handshake is handed to Dask's ``Client``.

Why a probe: Dask's own client waits for the handshake without a deadline of its own (a port that
accepts and never answers hangs it), and reads a message's length from its first 8 bytes and
allocates that much before reading it (a peer that answers "2^62 bytes" makes it ask for 4 EiB).
The probe reads at most :data:`PROBE_BYTES` before the peer has shown that it speaks Dask's protocol,
and decodes what it read as plain msgpack (never pickle). Past the handshake, the connection
is Dask's: a scheduler that answers its handshake correctly and then lies is not guarded against.
"""

from __future__ import annotations

import ipaddress
import re
import socket
import struct
import time

import msgpack  # Dask's own wire format (a dependency of distributed)

from nnac.checks import shown
from nnac.exceptions import ConfigurationError

#: Seconds for a given scheduler to accept the connection and send its handshake, together.
CONNECT_TIMEOUT = 10.0
#: The most a peer's first message may claim, and the most read of it, before it is known to be a
#: Dask scheduler [bytes]. Dask's handshake is about 100 bytes.
PROBE_BYTES = 64 * 1024
#: The keys of Dask's handshake (``distributed.comm.core.Comm.handshake_info``).
HANDSHAKE_KEYS = ("compression", "python", "pickle-protocol")

_NAME = "--scheduler"
_HOST_LABEL = re.compile(r"[A-Za-z0-9]([A-Za-z0-9-]{0,61}[A-Za-z0-9])?")
_LENGTH = struct.Struct("Q")  # Dask's frame lengths: native 8-byte unsigned integers


def scheduler_address(address) -> tuple[str, str, int]:
    """``address`` as ``(tcp://HOST:PORT, HOST, PORT)``, or one ConfigurationError saying why not.

    Raises:
        ConfigurationError: naming ``--scheduler``: not a string, a control character (a NUL
            included), a scheme other than ``tcp://``, a missing or bad port (1–65535), or a host
            that is neither a host name nor an IP address (``[…]`` for IPv6). The address is
            echoed cut to 200 characters, with its length.
    """
    if not isinstance(address, str):
        raise ConfigurationError(_NAME, f"must be an address tcp://HOST:PORT, got {shown(address)}")
    bad = next((c for c in address if ord(c) < 32 or ord(c) == 127), None)
    if bad is not None:
        raise ConfigurationError(
            _NAME, f"has a control character ({bad!r} at {address.index(bad)}): {shown(address)}"
        )
    scheme, separator, rest = address.partition("://")
    if not separator:
        scheme, rest = "tcp", address
    if scheme != "tcp":
        raise ConfigurationError(
            _NAME, f"nnac connects to tcp:// schedulers only, not {shown(scheme + '://')}: "
            f"{shown(address)}",
        )  # fmt: skip
    host, colon, port = rest.rpartition(":")
    if not colon or (rest.startswith("[") and not host.endswith("]")):  # "[::1]" has no port
        raise ConfigurationError(
            _NAME, f"missing port number: give tcp://HOST:PORT, got {shown(address)}"
        )
    if not (port.isascii() and port.isdigit() and len(port) <= 5 and 1 <= int(port) <= 65535):
        raise ConfigurationError(
            _NAME, f"the port must be a number 1–65535, got {shown(port)} in {shown(address)}"
        )
    host = _checked_host(host, address)
    return f"tcp://{_bracketed(host)}:{int(port)}", host, int(port)


def _checked_host(host: str, address: str) -> str:
    if host.startswith("[") and host.endswith("]"):
        try:
            return str(ipaddress.IPv6Address(host[1:-1]))
        except ValueError:
            pass
    else:
        labels = host.rstrip(".").split(".")
        if 0 < len(host) <= 253 and all(_HOST_LABEL.fullmatch(label) for label in labels):
            return host
    raise ConfigurationError(
        _NAME, f"{shown(host)} is not a host name or an IP address ([…] for IPv6) in "
        f"{shown(address)}",
    )  # fmt: skip


def _bracketed(host: str) -> str:
    return f"[{host}]" if ":" in host else host


def probe(address: str, host: str, port: int, timeout: float = CONNECT_TIMEOUT) -> dict:
    """Connect to ``host:port`` and read the peer's first message within ``timeout`` seconds in
    all; return it if it is Dask's handshake (a dict with :data:`HANDSHAKE_KEYS`).

    At most :data:`PROBE_BYTES` are read. A host name is resolved first, by the system, in its own
    time; the deadline counts from then.

    Raises:
        ConfigurationError: naming ``--scheduler``: no TCP connection, no handshake within
            ``timeout`` ("no Dask scheduler answered at ADDRESS within N s"), or a peer whose first
            message is not Dask's handshake (too long, not msgpack, not the handshake's keys).
    """
    try:
        places = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except (OSError, UnicodeError) as error:
        raise ConfigurationError(_NAME, f"cannot resolve {shown(host)}: {error}") from None
    deadline = time.monotonic() + timeout
    late = f"no Dask scheduler answered at {address} within {timeout:g} s"
    error: OSError | None = None
    for family, kind, protocol, _, place in places:
        connection = socket.socket(family, kind, protocol)
        try:
            connection.settimeout(max(deadline - time.monotonic(), 1e-3))
            connection.connect(place)
        except TimeoutError:
            connection.close()
            raise ConfigurationError(_NAME, late) from None
        except OSError as failure:
            connection.close()
            error = failure
            continue
        with connection:
            try:
                return _handshake(connection, address, deadline)
            except TimeoutError:
                raise ConfigurationError(
                    _NAME, f"{late} (the port accepted the connection and sent nothing Dask "
                    "would, or not all of it)",
                ) from None  # fmt: skip
            except OSError as failure:
                raise ConfigurationError(
                    _NAME, f"the peer at {address} broke the connection before its handshake "
                    f"({failure}): not a Dask scheduler",
                ) from None  # fmt: skip
    reason = (error.strerror or str(error)) if error is not None else "no address to connect to"
    raise ConfigurationError(_NAME, f"no Dask scheduler at {address}: {reason}")


def _handshake(connection: socket.socket, address: str, deadline: float) -> dict:
    """Read and decode one Dask message of at most PROBE_BYTES: its length (8 bytes), then the
    frames' count and lengths, then the frames (``distributed.comm.tcp.TCP.read``)."""

    def refuse(why: str) -> ConfigurationError:
        return ConfigurationError(_NAME, f"the peer at {address} is not a Dask scheduler: {why}")

    (size,) = _LENGTH.unpack(_read(connection, _LENGTH.size, deadline, refuse))
    if not 2 * _LENGTH.size <= size <= PROBE_BYTES:
        raise refuse(
            f"its first message claims {size} bytes, where Dask's handshake takes about 100 "
            f"(nnac reads at most {PROBE_BYTES} before the handshake)"
        )
    message = _read(connection, size, deadline, refuse)
    (count,) = _LENGTH.unpack_from(message)
    if not 1 <= count <= size // _LENGTH.size - 1:
        raise refuse(f"its first message claims {count} frames in {size} bytes")
    lengths = struct.unpack_from(f"{count}Q", message, _LENGTH.size)
    start = _LENGTH.size * (count + 1)
    if sum(lengths) != size - start:
        raise refuse("its first message's frames do not add up to its length")
    return _decoded(message[start : start + lengths[0]], refuse)


def _decoded(frame: bytes, refuse) -> dict:
    try:
        handshake = msgpack.unpackb(frame, raw=False, use_list=False)
    except Exception:  # msgpack's errors share no base class but Exception
        handshake = None
    if not (isinstance(handshake, dict) and all(key in handshake for key in HANDSHAKE_KEYS)):
        raise refuse(f"its first message is not Dask's handshake ({', '.join(HANDSHAKE_KEYS)})")
    return handshake


def _read(connection: socket.socket, size: int, deadline: float, refuse) -> bytes:
    """Exactly ``size`` bytes, each wait bounded by what is left of the deadline."""
    buffer = bytearray(size)
    view, done = memoryview(buffer), 0
    while done < size:
        left = deadline - time.monotonic()
        if left <= 0:
            raise TimeoutError
        connection.settimeout(left)
        got = connection.recv_into(view[done:])
        if not got:
            raise refuse(f"it closed the connection after {done} of {size} bytes")
        done += got
    return bytes(buffer)
