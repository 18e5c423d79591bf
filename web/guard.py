"""What clients send, checked before viser acts on it: the viewer's side of `web.gate.Inbox`.

Split out of `web.app` so the per-message rules (only the viewer's own inputs, each value
fitting its widget, clicks with a real ray, per-client and server-wide rate limits) sit in one
place, apart from what the inputs do. `Guard.accept` runs on viser's event loop, where nothing
may block: what it refuses is queued and told later by `show_notices` (the stepping loop calls
it), in the event log and to the page concerned. docs/security.md says why.
"""

from __future__ import annotations

import contextlib
from collections import deque
from collections.abc import Callable

import viser

from web.edits import ray_of
from web.gate import Inbox
from web.safety import RateLimiter, TokenBucket, finite_number

# What one client may do, per second and in a burst (web.safety.RateLimiter): clicks that edit
# the house; other actions (buttons, hotkeys, checkboxes, menus); slider values while dragging.
# The whole server takes at most SERVER_RATE_FACTOR times that from all clients together.
RATES = {"edit": (4.0, 8), "action": (10.0, 20), "value": (30.0, 60)}
SERVER_RATE_FACTOR = 4
RESTART_COST = 10  # a restart (Reset, Apply) costs this many actions: at most one a second, sustained
RESTART_KEYS = ("reset", "apply")  # the panel's inputs that restart the run
NOTICE_INTERVAL = 3.0  # seconds between notices to one client about what it sent


class Guard:
    """The message checks of one server; `note(text)` puts a line in the event log."""

    def __init__(self, server: viser.ViserServer, note: Callable[[str], None]) -> None:
        self.server = server
        self.note = note
        self.inbox: Inbox | None = None
        self._inputs: dict[str, tuple[str, object]] = {}  # GUI handle uuid -> (key in the panel, handle)
        self._commands: dict[str, object] = {}  # command uuid -> handle
        self._limits = {kind: RateLimiter(rate, burst, NOTICE_INTERVAL) for kind, (rate, burst) in RATES.items()}
        self._server_limits = {kind: TokenBucket(rate * SERVER_RATE_FACTOR, burst * SERVER_RATE_FACTOR)
                               for kind, (rate, burst) in RATES.items()}
        self._complaints = RateLimiter(1.0 / NOTICE_INTERVAL, 2)  # refusals of bad values reported per client
        self._notices: deque[tuple[int | None, str]] = deque(maxlen=200)  # (client, text), shown by the loop

    def install(self, handles: dict[str, object]) -> None:
        """Check every message a client sends to `server` before viser acts on it; `handles`
        are the panel's inputs and commands (key -> handle), the only ones a client may use."""
        from viser import _messages as vm

        server = self.server
        for key, handle in handles.items():
            if isinstance(handle, (viser.GuiButtonHandle, viser.GuiCheckboxHandle, viser.GuiDropdownHandle,
                                   viser.GuiSliderHandle)):
                self._inputs[handle._impl.uuid] = (key, handle)
            elif isinstance(handle, viser.CommandHandle):
                self._commands[handle._impl.uuid] = handle
        self._vm = vm
        self.inbox = Inbox(server, self.accept,
                           (vm.GuiUpdateMessage, vm.CommandTriggerMessage, vm.ScenePointerMessage,
                            vm.ViewerCameraMessage))

        @server.on_client_disconnect
        def _(client) -> None:
            for limiter in (*self._limits.values(), self._complaints):
                limiter.forget(client.client_id)

    def accept(self, client_id: int, message) -> bool:
        """Whether viser may act on `message` from `client_id`: a known input with a valid
        value, a known command, a click with a real ray; and within the client's rate."""
        vm = self._vm
        if isinstance(message, vm.ViewerCameraMessage):
            return True  # the client's own camera (viser keeps it per client)
        if isinstance(message, vm.ScenePointerMessage):
            if message.event_type != "click":
                return False
            if ray_of(message.ray_origin or ()) is None or ray_of(message.ray_direction or ()) is None:
                self.complain(client_id, "refused a click whose ray is not three finite numbers")
                return False
            return self.within_rate(client_id, "edit")
        if isinstance(message, vm.CommandTriggerMessage):
            return message.uuid in self._commands and self.within_rate(client_id, "action")
        # A GUI update that sets a value (web.gate.Inbox has let nothing else through).
        entry = self._inputs.get(message.uuid)
        if entry is None:
            return False
        key, handle = entry
        kind = "value" if isinstance(handle, viser.GuiSliderHandle) else "action"
        if not self.within_rate(client_id, kind, RESTART_COST if key in RESTART_KEYS else 1):
            self.resync(client_id, handle)
            return False
        sent = message.updates["value"]
        value, problem = check_value(handle, sent)
        if problem is not None:
            label = handle.label if hasattr(handle, "label") else key
            self.complain(client_id, f"{label} = {repr(sent)[:200]} refused: {problem}")
        if value is None:
            self.resync(client_id, handle)
            return False
        if value != sent or type(value) is not type(sent):
            message.updates["value"] = value
            self.resync(client_id, handle, value)
        return True

    def within_rate(self, client_id: int, kind: str, cost: float = 1.0) -> bool:
        """The client's bucket and the server's both have `cost` tokens for this kind of message."""
        limiter = self._limits[kind]
        if limiter.allow(client_id, cost):
            if self._server_limits[kind].take(cost):
                return True
            limiter.drop(client_id)
        return False

    def complain(self, client_id: int, text: str) -> None:
        """Say what was refused, at most one complaint per interval per client."""
        if self._complaints.allow(client_id):
            self._notices.append((client_id, text))

    def resync(self, client_id: int, handle, value=None) -> None:
        """Show the sending page the value the server holds (its own widget shows what it sent)."""
        client = self.server.get_clients().get(client_id) if self.server is not None else None
        if client is None:
            return
        value = handle.value if value is None else value
        if isinstance(handle, viser.GuiButtonHandle):
            return
        with contextlib.suppress(Exception):
            client._websock_connection.queue_message(self._vm.GuiUpdateMessage(handle._impl.uuid, {"value": value}))

    def show_notices(self) -> None:
        """The notices the message checks left (they run where nothing may block): in the event
        log, and to the page concerned. Drops for rate are told at most once per interval."""
        for kind, limiter in self._limits.items():
            what = "edits" if kind == "edit" else "actions"
            for client_id, dropped in limiter.due():
                self._notices.append((client_id, f"too many {what} from one page: {dropped} dropped "
                                                 f"(at most {RATES[kind][0]:g} a second)"))
        while self._notices:
            client_id, text = self._notices.popleft()
            self.note(text)
            client = self.server.get_clients().get(client_id) if self.server is not None else None
            if client is not None:
                with contextlib.suppress(Exception):
                    client.add_notification("Refused", text, auto_close_seconds=5.0, color="orange")


def check_value(handle, value) -> tuple[object | None, str | None]:
    """(the value to take, what was wrong with the one sent): None to take nothing."""
    if isinstance(handle, viser.GuiButtonHandle):
        return (True, None) if value is True else (None, "a button sends only a press")
    if isinstance(handle, viser.GuiCheckboxHandle):
        return (value, None) if isinstance(value, bool) else (None, "not true or false")
    if isinstance(handle, viser.GuiDropdownHandle):
        if isinstance(value, str) and value in handle.options:
            return value, None
        return None, "not one of its options"
    if isinstance(handle, viser.GuiSliderHandle):
        f = finite_number(value)
        if f is None:
            return None, "not a finite number"
        lo, hi = float(handle.min), float(handle.max)
        clamped = min(max(f, lo), hi)
        clamped = int(round(clamped)) if isinstance(handle.value, int) else clamped
        return clamped, (None if lo <= f <= hi else f"outside {lo:g}..{hi:g}; set to {clamped:g}")
    return None, "not an input of this viewer"
