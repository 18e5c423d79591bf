"""Serving the viewer: ports, the page's address, and opening the guarded viser server.

Split out of `web.app` so that where and how the viewer listens (and who else can reach it)
is read in one place, apart from what the page does. The guard itself is `web.gate` (the
handshake) and `web.guard` (every message); this module only wires the handshake's `Gate`
and says, in words for the page, who can edit.
"""

from __future__ import annotations

import errno
import socket

import viser

from seapot.exceptions import ConfigError
from web.gate import Gate, default_origins, guarded_server, is_loopback, normalize_origin, resolve_token
from web.safety import md_escape


class PortInUseError(ConfigError):
    """The requested port cannot be had: taken, or refused for lack of permission."""


def check_port_free(host: str, port: int) -> None:
    """Raise `PortInUseError` when `host:port` cannot be listened on, saying why.

    Probed with SO_REUSEADDR, as a server binds, so a port left in TIME_WAIT by a server that
    just stopped counts as free.
    """
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError as exc:
            if exc.errno in (errno.EACCES, errno.EPERM):
                raise PortInUseError(
                    f"port {port} on {host} needs privileges this user lacks ({exc.strerror}; ports below 1024 "
                    f"are reserved); choose another with --port (--port 0 picks a free one)"
                ) from None
            if exc.errno == errno.EADDRNOTAVAIL:
                raise PortInUseError(f"cannot listen on {host}: no such address on this machine "
                                     f"({exc.strerror}); try --host 127.0.0.1 or 0.0.0.0") from None
            raise PortInUseError(
                f"port {port} on {host} is taken ({exc.strerror}); stop whatever uses it or choose "
                f"another with --port (--port 0 picks a free one)"
            ) from None


def free_port(host: str = "127.0.0.1") -> int:
    """A port nothing listens on right now."""
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def public_address() -> str:
    """This machine's address on its network (the one other machines reach), else 127.0.0.1.

    A UDP socket "connected" to an outside address picks the interface a packet would leave
    by; nothing is sent.
    """
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("192.0.2.1", 9))  # TEST-NET-1: never routed anywhere real
            return str(s.getsockname()[0])
        except OSError:
            return "127.0.0.1"


def page_address(host: str, port: int) -> str:
    """The address to open for a server listening on `host`: a wildcard becomes this machine's."""
    if host in ("0.0.0.0", ""):
        host = public_address()
    elif host == "::":
        host = "[::1]"
    elif ":" in host:
        host = f"[{host}]"
    return f"http://{host}:{port}"


def open_server(host: str, port: int, token, origins: tuple[str, ...]) -> tuple[viser.ViserServer, Gate, str | None, int]:
    """Listen on `host:port` behind the handshake's guard; returns (server, gate, token, port).

    `token` as `ViewerApp.start` takes it (`web.gate.AUTO`, None, or one); `origins` are
    allowed besides the server's own addresses.

    Raises:
        PortInUseError: `port` cannot be had (checked before viser could move to another).
        ConfigError: an origin is not one.
    """
    try:
        extra = {normalize_origin(o) for o in origins}
    except ValueError as exc:
        raise ConfigError(f"--allow-origin: {exc}") from None
    if port == 0:
        port = free_port(host if host not in ("", "0.0.0.0") else "127.0.0.1")
    check_port_free(host, port)
    token = resolve_token(host, token)
    gate = Gate(port, default_origins(host, port) | extra, token)
    return guarded_server(host, port, gate, label="seapot", verbose=False), gate, token, port


def page_link(host: str, port: int, token: str | None) -> str:
    """The address to share: the page's, with the token when there is one."""
    return page_address(host, port) + (f"/?token={token}" if token else "")


def exposure_markdown(host: str, token: str | None) -> str:
    """The page's line saying who else can edit (empty when only this machine can connect)."""
    if is_loopback(host):
        return ""
    where = md_escape(host or "all interfaces")
    if token:
        return f"**Served on {where}: anyone with the link can edit** (the link holds the token)."
    return f"**Served on {where} without a token: anyone who can reach it can edit.**"
