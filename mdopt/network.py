"""Reaching a server the config names, under a deadline, before a run starts.

Ray and MLflow both retry an unreachable address for minutes and then raise a chain of
tracebacks; probing the address first turns a typo or a stopped server into one line
within seconds. Name resolution runs in a daemon thread, as ``getaddrinfo`` has no
timeout of its own and can wait on an unreachable DNS server.
"""

from __future__ import annotations

import socket
import threading
import time
import urllib.error
import urllib.request


def split_host_port(address: str, default_port: int | None = None) -> tuple[str, int]:
    """``host:port`` (or ``[v6]:port``) as a pair; raises ValueError if the port is missing or bad."""
    host, colon, port = address.rpartition(":")
    if not colon or "]" in port:
        host, port = address, ""
    host = host.strip("[]")
    if not port:
        if default_port is None or not host:
            raise ValueError(f"{address!r} is not HOST:PORT")
        return host, default_port
    if not port.isdigit() or not 0 < int(port) < 65536 or not host:
        raise ValueError(f"{address!r} is not HOST:PORT")
    return host, int(port)


# An HTTP/2 client's opening: the preface, then an empty SETTINGS frame. A gRPC server answers
# with a SETTINGS frame of its own (frame type 4, the fourth byte of its 9-byte header).
_HTTP2_HELLO = b"PRI * HTTP/2.0\r\n\r\nSM\r\n\r\n" + b"\x00\x00\x00\x04\x00\x00\x00\x00\x00"
_SETTINGS = 4
_GREETING = 5.0  # seconds for that answer: a gRPC server sends it at once


def unreachable(host: str, port: int, timeout: float, grpc: bool = False) -> str | None:
    """Why a TCP connection to ``host:port`` cannot be opened within ``timeout`` s, or None if it can.

    With ``grpc``, the server must also answer an HTTP/2 greeting as gRPC servers do: a port
    that accepts connections but speaks something else would make a gRPC client wait forever.
    """
    deadline = time.monotonic() + timeout
    found = _resolve(host, port, timeout)
    if isinstance(found, str):
        return found
    reason = f"no answer within {timeout:g} s"
    for family, kind, protocol, _, address in found:
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            break
        try:
            with socket.socket(family, kind, protocol) as connection:
                connection.settimeout(remaining)
                connection.connect(address)
                return _not_grpc(connection) if grpc else None
        except TimeoutError:
            reason = f"no answer within {timeout:g} s"
        except OSError as error:
            reason = (error.strerror or str(error)).lower()
    return reason


def _not_grpc(connection: socket.socket) -> str | None:
    connection.settimeout(min(connection.gettimeout() or _GREETING, _GREETING))
    connection.sendall(_HTTP2_HELLO)
    header = b""
    try:
        while len(header) < 9:
            chunk = connection.recv(9 - len(header))
            if not chunk:
                break
            header += chunk
    except TimeoutError:
        return "a server accepts connections there but does not answer as a gRPC (Ray) server"
    if len(header) == 9 and header[3] == _SETTINGS:
        return None
    return "a server answers there, but not as a gRPC (Ray) server"


def http_unreachable(url: str, timeout: float) -> str | None:
    """Why ``url`` gives no HTTP answer within ``timeout`` s, or None if it gives one (any status)."""
    try:
        with urllib.request.urlopen(url, timeout=timeout):  # noqa: S310  # the user's own tracking URI
            return None
    except urllib.error.HTTPError:  # an answer: a server is there
        return None
    except urllib.error.URLError as error:
        reason = error.reason
        text = reason.strerror if isinstance(reason, OSError) and reason.strerror else str(reason)
        return text.lower()
    except TimeoutError:
        return f"no answer within {timeout:g} s"
    except (OSError, ValueError) as error:
        return str(error).lower()


def _resolve(host: str, port: int, timeout: float) -> list[tuple] | str:
    """``getaddrinfo``'s answer, or why there is none."""
    found: list[list[tuple] | str] = []

    def look_up() -> None:
        try:
            found.append(socket.getaddrinfo(host, port, type=socket.SOCK_STREAM))
        except (OSError, UnicodeError):
            found.append(f"cannot resolve host {host!r}")

    thread = threading.Thread(target=look_up, name="mdopt-resolve", daemon=True)
    thread.start()
    thread.join(timeout)
    return found[0] if found else f"cannot resolve host {host!r} within {timeout:g} s"
