"""Who may connect to the viewer, and what a connected client may send.

viser serves the page and its websocket on one port, and trusts both: any page on any site
can open a websocket to it (browsers do not apply the same-origin policy to websockets), and
a client may set any property of any GUI handle, including its list of callbacks. This module
puts two checks in front of it.

**At the handshake** (`Gate`), before viser sees the connection:

- a websocket whose `Origin` header is not on the allow-list is refused (403): that stops
  another site's page, opened in a browser on a machine that can reach the viewer, from
  driving it (cross-site websocket hijacking, also through DNS rebinding, since the rebound
  name is not on the list). Clients that send no `Origin` (not browsers) pass this check;
- with a token, every request (the page and the websocket) must carry it: `?token=...` in
  the address, as Jupyter does, or the cookie the page's first load sets (viser's page opens
  its websocket without the address's query, so the cookie carries the token there).

viser has no hook for either, so `guarded_server` makes the `ViserServer` while a subclass of
`websockets.asyncio.server.serve` stands in for the real one; the subclass wraps viser's own
`process_request` for the one port being started, and everything else is passed on unchanged.
If viser stops starting its server that way, `guarded_server` raises instead of serving
unguarded.

**On every message** (`Inbox`), on viser's event loop before viser's own dispatch: only the
message types the viewer uses pass, a GUI update may only set `value`, and the `accept`
function the viewer gives decides the rest (validation, rate limits).
"""

from __future__ import annotations

import contextlib
import hmac
import http
import io
import secrets
import socket
import sys
import threading
from collections.abc import Callable, Iterable
from http.cookies import CookieError, SimpleCookie
from urllib.parse import parse_qs, urlsplit

import websockets.asyncio.server as ws_server

LOOPBACK_HOSTS = ("127.0.0.1", "localhost", "::1")


def is_loopback(host: str) -> bool:
    """True when a server listening on `host` can be reached from this machine only."""
    return host in LOOPBACK_HOSTS or host.startswith("127.")


def is_wildcard(host: str) -> bool:
    return host in ("0.0.0.0", "::", "")


def new_token() -> str:
    """A fresh token: 32 hex digits (128 random bits)."""
    return secrets.token_hex(16)


class _Auto:
    def __repr__(self) -> str:
        return "AUTO"


AUTO = _Auto()  # "a token unless the server is reachable from this machine only"


def resolve_token(host: str, token) -> str | None:
    """The token a server on `host` requires: `AUTO` makes one unless `host` is loopback;
    None or "" means none."""
    if token is AUTO:
        return None if is_loopback(host) else new_token()
    return str(token) if token else None


def _host_for_url(host: str) -> str:
    return f"[{host}]" if ":" in host and not host.startswith("[") else host


def normalize_origin(origin: str) -> str:
    """An origin as browsers send it: scheme://host[:port], lower case, no trailing slash."""
    o = origin.strip().rstrip("/").lower()
    parts = urlsplit(o)
    if parts.scheme not in ("http", "https") or not parts.netloc or parts.path or parts.query:
        raise ValueError(f"{origin!r} is not an origin (scheme://host:port, e.g. http://example.org:8080)")
    return o


def default_origins(host: str, port: int) -> set[str]:
    """The pages allowed to open the websocket: this server's own addresses on `port`.

    Always the loopback names; the listening address when it is a specific one; for a
    wildcard, this machine's name and addresses as far as it knows them.
    """
    names = {"127.0.0.1", "localhost", "[::1]"}
    if is_wildcard(host):
        from web.network import public_address  # lazy: web.network imports this module

        names.add(public_address())
        for name in {socket.gethostname(), socket.getfqdn()}:
            names.add(name)
            with contextlib.suppress(OSError):
                for *_, addr in socket.getaddrinfo(name, None):
                    names.add(_host_for_url(str(addr[0])))
    else:
        names.add(_host_for_url(host))
    out = set()
    for name in names:
        name = name.lower()
        out.add(f"http://{name}:{port}")
        out.add(f"https://{name}:{port}")
        if port == 80:
            out.add(f"http://{name}")
        if port == 443:
            out.add(f"https://{name}")
    return out


class Gate:
    """The handshake check: the Origin allow-list and, when set, the token.

    Args:
        port: the server's port (names the cookie, so two viewers on one machine keep theirs).
        origins: allowed values of the Origin header (see `normalize_origin`).
        token: required on every request when set.
    """

    def __init__(self, port: int, origins: Iterable[str], token: str | None = None) -> None:
        self.port = int(port)
        self.origins = {normalize_origin(o) for o in origins}
        self.token = token or None
        self.cookie = f"seapot_token_{self.port}"
        self.refused = 0  # requests refused so far (for tests and the log)

    def refusal(self, request) -> tuple[int, str] | None:
        """Why `request` (a websockets `Request`) is refused, as (HTTP status, text), or None."""
        headers = request.headers
        upgrade = "websocket" in headers.get("Upgrade", "").lower()
        if upgrade:
            origin = headers.get("Origin")
            if origin is not None and origin.strip().rstrip("/").lower() not in self.origins:
                return (http.HTTPStatus.FORBIDDEN,
                        f"seapot viewer: pages from {origin[:200]} may not connect here "
                        f"(start seapot serve with --allow-origin {origin[:200]} to allow them)\n")
        if self.token is not None and not self.has_token(request):
            return (http.HTTPStatus.FORBIDDEN,
                    "seapot viewer: this viewer needs its token; open the address seapot serve printed, "
                    "which ends in ?token=...\n")
        return None

    def query_token(self, request) -> str | None:
        values = parse_qs(urlsplit(request.path).query).get("token")
        return values[0] if values else None

    def has_token(self, request) -> bool:
        expected = self.token.encode()
        given = self.query_token(request)
        if given is not None and hmac.compare_digest(given.encode(), expected):
            return True
        for header in request.headers.get_all("Cookie"):
            try:
                cookie = SimpleCookie(header)
            except CookieError:
                continue
            if self.cookie in cookie and hmac.compare_digest(cookie[self.cookie].value.encode(), expected):
                return True
        return False

    def wrap(self, inner: Callable | None) -> Callable:
        """A `process_request` that checks first, then hands over to `inner` (viser's)."""

        def process_request(connection, request):
            refused = self.refusal(request)
            if refused is not None:
                self.refused += 1
                return connection.respond(*refused)
            response = inner(connection, request) if inner is not None else None
            if response is not None and self.token is not None and self.query_token(request) is not None:
                # The page was opened with the token: remember it for the page's websocket.
                response.headers["Set-Cookie"] = (f"{self.cookie}={self.token}; Path=/; HttpOnly; "
                                                  f"SameSite=Strict")
            return response

        return process_request


_gates: dict[int, Gate] = {}
_gates_lock = threading.Lock()
_applied: set[int] = set()


class _GuardedServe(ws_server.serve):
    """`websockets.asyncio.server.serve`, with the `Gate` registered for its port in front."""

    def __init__(self, handler, host=None, port=None, **kwargs):
        gate = _gates.get(port) if isinstance(port, int) else None
        if gate is not None:
            kwargs["process_request"] = gate.wrap(kwargs.get("process_request"))
            _applied.add(port)
        super().__init__(handler, host, port, **kwargs)


def guarded_server(host: str, port: int, gate: Gate, **kwargs):
    """A started `viser.ViserServer` on `host:port` with `gate` checking every request.

    Raises:
        RuntimeError: viser did not start its server through websockets' `serve` on `port`
            (an incompatible viser): the viewer refuses to run unguarded.
    """
    import viser

    if port != gate.port:
        raise ValueError(f"the gate is for port {gate.port}, not {port}")
    with _gates_lock:
        _gates[port] = gate
        _applied.discard(port)
        real = ws_server.serve
        ws_server.serve = _GuardedServe
        try:
            with contextlib.redirect_stdout(io.StringIO()):  # viser's banner; the caller prints the address
                server = viser.ViserServer(host=host, port=port, **kwargs)
        finally:
            ws_server.serve = real
            _gates.pop(port, None)
        applied = port in _applied
    if not applied:
        bound = server.get_port()
        server.stop()
        if bound != port:
            from web.network import PortInUseError  # lazy: web.network imports this module

            raise PortInUseError(f"port {port} on {host} was taken while starting; choose another with --port")
        raise RuntimeError(f"viser {viser.__version__} did not start its server through websockets' serve(); "
                           f"the viewer cannot check origins and tokens with it, so it does not start")
    return server


# -- what a connected client may send ------------------------------------------------------------


class Inbox:
    """Filters the messages clients send, before viser dispatches them.

    Args:
        server: the `viser.ViserServer`.
        accept: `(client_id, message) -> bool`, called on viser's event loop for every message
            of a type in `allowed` (a GUI update only when it sets `value` alone); it must not
            block. False drops the message.
        allowed: the message classes the viewer uses; everything else (share-URL requests,
            file uploads, form messages, ...) is dropped.
    """

    def __init__(self, server, accept: Callable[[int, object], bool], allowed: Iterable[type]) -> None:
        from viser import _messages as vm

        self.accept = accept
        self.allowed = tuple(allowed)
        self.dropped = 0
        self._update_cls = vm.GuiUpdateMessage
        ws = server._websock_server
        original = getattr(ws, "_handle_incoming_message", None)
        if original is None:
            raise RuntimeError("viser's websocket server has no _handle_incoming_message; cannot filter messages")
        self._original = original

        async def handle(client_id, message) -> None:
            if self.admit(client_id, message):
                await self._original(client_id, message)
            else:
                self.dropped += 1

        ws._handle_incoming_message = handle

    def admit(self, client_id: int, message) -> bool:
        if not isinstance(message, self.allowed):
            return False
        if isinstance(message, self._update_cls):
            updates = getattr(message, "updates", None)
            if not isinstance(updates, dict) or set(updates) != {"value"}:
                return False  # a client may only set a value: never callbacks, labels, options, ...
        try:
            return bool(self.accept(client_id, message))
        except Exception as exc:  # a bug in a check drops the message, it never lets it through
            print(f"seapot viewer: a message check failed: {type(exc).__name__}: {exc}", file=sys.stderr)
            return False
