"""The viewer served to others (issue 21): what a hostile page or script can send, and who may connect.

Most tests speak viser's websocket protocol directly (`Hostile`), as a script would: a browser
tab can only send what its widgets offer, a script can send anything, so the checks are on the
server. The browser side (an injected script does not run, the token in a real page) is in
tests/test_viewer_browser.py.
"""

from __future__ import annotations

import math
import threading
import time
import urllib.error
import urllib.request

import msgspec
import numpy as np
import pytest
import viser
from viser import _messages as vm
from websockets.exceptions import InvalidStatus
from websockets.sync.client import connect

from seapot import cli
from voxelhome.errors import WorldEditError
from web.app import SPEED_RANGE, ViewerApp
from web.scenarios import resolve_scenario

# The audit's stored script: an iframe whose srcdoc script reaches into the page (no single
# quotes: error messages quote the value with repr, which would escape them).
PAYLOAD = '<iframe srcdoc="<script>parent.window.__pwned=1;parent.document.title=`pwned`</script>"></iframe>'


class Hostile:
    """A websocket client speaking viser's protocol without a browser."""

    def __init__(self, port: int, origin: str | None = None, token: str | None = None, headers=None) -> None:
        url = f"ws://127.0.0.1:{port}/" + (f"?token={token}" if token else "")
        self.ws = connect(url, origin=origin, subprotocols=[f"viser-v{viser.__version__}"],
                          additional_headers=headers, max_size=None, open_timeout=10)
        self.received = 0
        self.messages: list[dict] = []  # what the server sent, decoded (without binary buffers)
        threading.Thread(target=self._drain, daemon=True).start()
        # viser counts a client as connected once it has reported its camera.
        self.send(vm.ViewerCameraMessage(wxyz=(1.0, 0.0, 0.0, 0.0), position=(5.0, -20.0, 20.0), fov=1.0,
                                         near=0.01, far=1000.0, image_height=600, image_width=900,
                                         look_at=(5.0, -5.0, 0.0), up_direction=(0.0, 0.0, 1.0)))

    def _drain(self) -> None:
        import zstandard

        try:
            for raw in self.ws:
                self.received += 1
                # viser's frame: decompressed and compressed sizes, zstd'd msgpack, then buffers.
                size, compressed = int.from_bytes(raw[:8], "little"), int.from_bytes(raw[8:16], "little")
                inner = zstandard.ZstdDecompressor().decompress(raw[16 : 16 + compressed], max_output_size=size)
                self.messages.extend(msgspec.msgpack.decode(inner)["messages"])
        except Exception:
            pass

    def uuid_of(self, label: str, timeout: float = 30.0) -> str:
        """The uuid of the GUI element labelled `label`, from what the server sent."""
        deadline = time.time() + timeout
        while time.time() < deadline:
            for m in list(self.messages):
                if isinstance(m.get("props"), dict) and m["props"].get("label") == label and "uuid" in m:
                    return m["uuid"]
            time.sleep(0.05)
        raise AssertionError(f"the server sent no GUI element labelled {label!r}")

    def wait_for(self, pattern: str, timeout: float = 30.0) -> None:
        """Until something the server sent matches the regular expression `pattern`."""
        import re

        deadline = time.time() + timeout
        while time.time() < deadline:
            if any(re.search(pattern, str(m)) for m in list(self.messages)):
                return
            time.sleep(0.05)
        raise AssertionError(f"the server sent nothing matching {pattern!r}")

    def send(self, message) -> None:
        self.ws.send(msgspec.msgpack.encode(message.as_serializable_dict()))

    def update(self, handle, updates: dict) -> None:
        self.send(vm.GuiUpdateMessage(handle._impl.uuid, updates))

    def set(self, handle, value) -> None:
        self.update(handle, {"value": value})

    def press(self, handle) -> None:
        self.set(handle, True)

    def click(self, origin, direction, modifier=None) -> None:
        self.send(vm.ScenePointerMessage(event_type="click", ray_origin=tuple(origin),
                                         ray_direction=tuple(direction), screen_pos=((0.5, 0.5),), modifier=modifier))

    def close(self) -> None:
        self.ws.close()


def wait_until(predicate, timeout: float = 10.0, what: str = "condition") -> None:
    deadline = time.time() + timeout
    while time.time() < deadline:
        if predicate():
            return
        time.sleep(0.02)
    raise AssertionError(f"timed out waiting for {what}")


def connected(app, n: int = 1) -> None:
    wait_until(lambda: len(app.server.get_clients()) >= n, what=f"{n} client(s) to connect")


def settle(hostile: Hostile) -> None:
    """Let the server handle what was sent (a round trip: messages are handled in order)."""
    time.sleep(0.3)


@pytest.fixture(scope="module")
def app():
    a = ViewerApp(resolve_scenario("household-nav"), shadows=False, playing=False)
    a.start(port=0)
    yield a
    a.close()


@pytest.fixture()
def hostile(app):
    h = Hostile(app.port)
    connected(app)
    yield h
    h.close()


# -- who may connect ------------------------------------------------------------------------------


def test_a_foreign_origin_is_refused_and_the_servers_own_is_accepted(app):
    with pytest.raises(InvalidStatus) as refused:
        Hostile(app.port, origin="http://evil.example")
    assert refused.value.response.status_code == 403
    with pytest.raises(InvalidStatus):  # DNS rebinding: another name for this very address and port
        Hostile(app.port, origin=f"http://rebound.example:{app.port}")
    for origin in (f"http://127.0.0.1:{app.port}", f"http://localhost:{app.port}"):
        h = Hostile(app.port, origin=origin)
        wait_until(lambda: h.received > 0, what=f"the scene to reach a page of {origin}")
        h.close()


def test_an_allowed_origin_can_be_added():
    with ViewerApp(resolve_scenario("taxi"), shadows=False, playing=False, warm=False) as a:
        a.start(port=0, origins=("https://viewer.example.org",))
        Hostile(a.port, origin="https://viewer.example.org").close()
        with pytest.raises(InvalidStatus):
            Hostile(a.port, origin="https://other.example.org")


def test_with_a_token_every_request_must_carry_it_in_the_address_or_the_pages_cookie():
    with ViewerApp(resolve_scenario("taxi"), shadows=False, playing=False, warm=False) as a:
        url = a.start(port=0, token="s3cret-token")
        base = f"http://127.0.0.1:{a.port}"
        assert url == f"{base}/?token=s3cret-token"
        for bad in (None, "wrong"):
            with pytest.raises(InvalidStatus) as refused:
                Hostile(a.port, token=bad)
            assert refused.value.response.status_code == 403
            with pytest.raises(urllib.error.HTTPError) as page:
                urllib.request.urlopen(base + (f"/?token={bad}" if bad else "/"), timeout=10)
            assert page.value.code == 403 and b"needs its token" in page.value.read()
        Hostile(a.port, token="s3cret-token").close()
        # The page opened with the token sets a cookie; the page's websocket (opened without the
        # address's query) carries it.
        with urllib.request.urlopen(url, timeout=10) as reply:
            assert reply.status == 200
            cookie = reply.headers["Set-Cookie"]
        assert cookie.startswith(f"seapot_token_{a.port}=s3cret-token;") and "HttpOnly" in cookie
        Hostile(a.port, headers={"Cookie": cookie.split(";")[0]}).close()
        with pytest.raises(InvalidStatus):
            Hostile(a.port, headers={"Cookie": f"seapot_token_{a.port}=guess"})


def test_off_loopback_a_token_is_made_and_the_page_says_anyone_with_the_link_can_edit():
    with ViewerApp(resolve_scenario("taxi"), shadows=False, playing=False, warm=False) as a:
        url = a.start(host="0.0.0.0", port=0)
        assert a.token and url.endswith(f"/?token={a.token}")
        with pytest.raises(InvalidStatus):
            Hostile(a.port)
        Hostile(a.port, token=a.token).close()
        assert "Served on 0.0.0.0: anyone with the link can edit" in a.panel.gui["exposure"].content
    with ViewerApp(resolve_scenario("taxi"), shadows=False, playing=False, warm=False) as a:
        url = a.start(host="0.0.0.0", port=0, token=None)
        assert "token" not in url and "without a token: anyone who can reach it can edit" in a.panel.gui["exposure"].content
        Hostile(a.port).close()
    with ViewerApp(resolve_scenario("taxi"), shadows=False, playing=False, warm=False) as a:
        a.start(port=0)
        assert a.token is None and "exposure" not in a.panel.gui  # this machine only: nothing to say


def test_serve_on_all_interfaces_prints_a_token_and_a_warning(monkeypatch, capsys):
    import web.app

    made = []
    real_start = web.app.ViewerApp.start

    def start(self, *a, **kw):
        made.append(self)
        return real_start(self, *a, **kw)

    def sleep(_):  # `seapot serve` waits for the agent, then sleeps until Ctrl-C: here at once
        raise KeyboardInterrupt

    monkeypatch.setattr(web.app.ViewerApp, "start", start)
    monkeypatch.setattr("time.sleep", sleep)

    def _serve(monkeypatch, capsys, *args):
        assert cli.main(["serve", "taxi", "--port", "0", "--paused", *args]) == 0
        out = capsys.readouterr()
        return out.out, out.err, made[-1]

    out, err, app = _serve(monkeypatch, capsys, "--host", "0.0.0.0")
    assert f"/?token={app.token}" in out and len(app.token) == 32
    assert "warning: --host 0.0.0.0: other machines can reach this viewer" in err
    out, err, app = _serve(monkeypatch, capsys, "--host", "0.0.0.0", "--no-token")
    assert app.token is None and "token" not in out
    assert "warning: --host 0.0.0.0 --no-token: anyone who can reach port" in err
    out, err, app = _serve(monkeypatch, capsys, "--token", "mine")
    assert "/?token=mine" in out and err == ""
    out, err, app = _serve(monkeypatch, capsys)
    assert app.token is None and "token" not in out and err == ""


# -- what a connected client may send ---------------------------------------------------------------


@pytest.mark.parametrize("speed", [math.nan, math.inf, -math.inf, 1e300, -5.0, 0.0, "fast", [1]])
def test_a_speed_that_is_not_one_is_refused_or_clamped_and_the_agent_keeps_walking(app, hostile, speed):
    app.speed = 50
    app.panel.gui["speed"].value = 50.0
    app.play()
    try:
        hostile.set(app.panel.gui["speed"], speed)
        settle(hostile)
        lo, hi = SPEED_RANGE
        assert math.isfinite(app.speed) and lo <= app.speed <= hi
        assert math.isfinite(app.panel.gui["speed"].value) and lo <= app.panel.gui["speed"].value <= hi
        steps = app.stats.total_steps  # not snapshot(): it would wait for a wedged stepping thread
        wait_until(lambda: app.stats.total_steps > steps, what="the agent to keep stepping")
        assert app.runner.thread.is_alive()
    finally:
        app.pause()
    said = f"Steps / s = {speed!r} refused"
    wait_until(lambda: any(line.text.startswith(said) for line in app.readout.log), what="the refusal in the log")


def test_a_menu_value_not_among_its_options_is_refused_escaped_and_apply_ignores_it(app, hostile):
    method = app.method
    before = app.panel.gui["method"].value
    hostile.set(app.panel.gui["method"], PAYLOAD)
    settle(hostile)
    assert app.panel.gui["method"].value == before and app.panel.gui["method"].value in app.panel.gui["method"].options
    wait_until(lambda: "refused: not one of its options" in app.readout.log_markdown(), what="the refusal")
    log = app.readout.log_markdown()
    assert "<" not in log and "Method = &#39;&lt;iframe srcdoc=" in log  # quoted as text, never as HTML
    driver = app.driver
    hostile.press(app.panel.gui["apply"])  # restarts with the menu's own value
    wait_until(lambda: app.driver is not driver, timeout=60, what="the restart")
    assert app.method == method


def test_a_client_may_set_only_values_never_a_handles_callbacks(app, hostile):
    play = app.panel.gui["play"]
    callbacks = list(play._impl.update_cb)
    hostile.update(play, {"update_cb": []})
    hostile.update(play, {"label": PAYLOAD})
    hostile.update(play, {"value": True, "disabled": True})
    settle(hostile)
    assert play._impl.update_cb == callbacks and play.label in ("Play", "Pause") and not play.disabled
    other = Hostile(app.port)
    try:
        connected(app, 2)
        playing = app.playing
        other.press(play)  # Pause still works for every page
        wait_until(lambda: app.playing != playing, what="the button to work")
    finally:
        other.close()
        app.pause()


def test_a_checkbox_wants_a_bool_and_a_slider_a_number_in_its_range(app, hostile):
    hostile.set(app.panel.gui["pause_on_change"], "yes")
    hostile.set(app.panel.gui["n"], 10 ** 9)
    settle(hostile)
    assert app.panel.gui["pause_on_change"].value is False and app.pause_on_change is False
    assert app.panel.gui["n"].value == app.panel.gui["n"].max


def test_messages_the_viewer_does_not_use_are_dropped(app, hostile, monkeypatch):
    asked = []
    monkeypatch.setattr(app.server, "request_share_url", lambda *a, **k: asked.append("share"))
    hostile.send(vm.ShareUrlRequest())  # would open a public tunnel to the viewer
    settle(hostile)
    assert asked == []


def test_cells_outside_the_house_or_not_whole_numbers_are_refused(app):
    world = app.env.unwrapped.world
    revision = world.revision
    for cell in [(-1, 5), (world.width, 0), (0, world.depth), (1.5, 2), (True, 3), ("3", 4), (math.nan, 1)]:
        for edit in (app.place_obstacle, app.remove_block):
            with pytest.raises(WorldEditError):
                edit(*cell)
    for origin, direction in [((math.nan, 0, 30), (0, 0, -1)), ((5, -5, 30), (math.nan, 0, -1)),
                              ((5, -5, 30), (math.inf, 0, -1)), ((5, -5, 30), (0, 0, 0)), ((1, 2), (0, 0, -1))]:
        with pytest.raises(WorldEditError, match="not a ray"):
            app.edit_from_ray(origin, direction)
    assert world.revision == revision


def test_a_flood_of_clicks_from_one_page_is_cut_to_its_rate_with_one_notice(app, hostile, monkeypatch):
    calls = []
    monkeypatch.setattr(app, "edit_from_ray", lambda *a, **k: calls.append(a))
    t0 = time.time()
    for _ in range(60):
        hostile.click((5.5, -5.5, 30.0), (0.0, 0.0, -1.0))
    settle(hostile)
    import web.app

    rate, burst = getattr(web.app, "RATES", {}).get("edit", (4, 8))
    assert 1 <= len(calls) <= burst + rate * (time.time() - t0) + 1
    wait_until(lambda: "too many edits from one page" in app.readout.log_markdown(), what="the notice")
    assert app.readout.log_markdown().count("too many edits") == 1
    other = Hostile(app.port)  # another page is not held back by the first one's flood
    try:
        connected(app, 2)
        n = len(calls)
        other.click((5.5, -5.5, 30.0), (0.0, 0.0, -1.0))
        wait_until(lambda: len(calls) > n, what="the other page's click")
    finally:
        other.close()


# -- the rate limiter and the escaping helper ---------------------------------------------------


class FakeClock:
    def __init__(self) -> None:
        self.t = 0.0

    def __call__(self) -> float:
        return self.t


def test_the_token_bucket_allows_its_burst_then_its_rate():
    from web.safety import TokenBucket

    clock = FakeClock()
    bucket = TokenBucket(rate=2.0, burst=3, clock=clock)
    assert [bucket.take() for _ in range(4)] == [True, True, True, False]
    clock.t = 0.5  # one token back
    assert [bucket.take() for _ in range(2)] == [True, False]
    clock.t = 100.0  # never more than the burst
    assert sum(bucket.take() for _ in range(10)) == 3
    with pytest.raises(ValueError):
        TokenBucket(rate=0.0, burst=3)


def test_the_rate_limiter_keeps_a_bucket_per_client_and_gives_one_notice_per_interval():
    from web.safety import RateLimiter

    clock = FakeClock()
    limiter = RateLimiter(rate=1.0, burst=2, notice_interval=5.0, clock=clock)
    assert [limiter.allow("a") for _ in range(5)] == [True, True, False, False, False]
    assert limiter.allow("b")  # another client has its own bucket
    assert limiter.notice("a") == 3 and limiter.notice("a") is None  # once, with the count
    assert limiter.notice("b") is None  # nothing dropped
    clock.t = 1.0
    assert limiter.allow("a") and not limiter.allow("a")
    assert limiter.notice("a") is None and limiter.due() == []  # the interval has not passed
    clock.t = 6.0
    assert limiter.due() == [("a", 1)] and limiter.due() == []
    limiter.forget("a")
    assert limiter.allow("a") and limiter.allow("a")  # a new bucket, full


def test_md_escape_leaves_no_html_or_markdown():
    from web.safety import md_escape

    text = md_escape(PAYLOAD)
    assert "<" not in text and ">" not in text and '"' not in text
    assert md_escape("a | b *c* [x](javascript:alert(1)) `d`") == r"a \| b \*c\* \[x\](javascript:alert(1)) \`d\`"
    assert md_escape("line\nbreak\r") == "line break "
    assert md_escape("# title") == r"\# title" and md_escape("- item") == r"\- item" and md_escape("1. x") == r"1\. x"
    assert md_escape("x" * 1000).endswith("…") and len(md_escape("x" * 1000)) == 500


# -- the stepping thread ------------------------------------------------------------------------


class _FlakyAgent:
    """Turns left for ever; `act` raises when `fail` says so."""

    name, mode = "flaky", "source"

    def __init__(self, fail) -> None:
        self.fail, self.calls = fail, 0

    def begin_episode(self, state, features, episode):
        pass

    def act(self, state):
        self.calls += 1
        if self.fail(self.calls):
            raise RuntimeError(f"agent broke at call {self.calls}")
        return 1

    def observe(self, *args):
        pass


def _flaky_app(fail):
    return ViewerApp(resolve_scenario("household-nav", method="flaky"), shadows=False, playing=True, speed=100,
                     agent_factory=lambda env, method, params: _FlakyAgent(fail), warm=False)


def test_a_stepping_thread_that_fails_is_reported_and_restarted(capfd):
    with _flaky_app(lambda calls: calls == 5) as app:
        app.start(port=0)
        wait_until(lambda: app.snapshot()["total_steps"] > 30, what="steps after the failure")
        assert app.playing and app.runner.thread.is_alive()
        assert "stepping failed (RuntimeError: agent broke at call 5); restarted" in app.readout.log_markdown()
    err = capfd.readouterr().err
    assert "the stepping thread failed; restarting it" in err and "agent broke at call 5" in err


def test_a_failure_outside_a_step_does_not_kill_the_stepping_thread(capfd):
    with _flaky_app(lambda calls: False) as app:
        app.start(port=0)
        real, broken = app.display.refresh, []

        def refresh(force=False):
            if threading.current_thread() is app.runner.thread and not broken:
                broken.append(1)
                raise ValueError("the page could not be refreshed")
            return real(force)

        app.display.refresh = refresh
        wait_until(lambda: broken, what="the failure")
        steps = app.snapshot()["total_steps"]
        wait_until(lambda: app.snapshot()["total_steps"] > steps + 10, what="steps after the failure")
        assert app.runner.thread.is_alive()
    assert "the page could not be refreshed" in capfd.readouterr().err


def test_a_run_that_keeps_failing_is_paused_and_play_tries_again(capfd):
    with _flaky_app(lambda calls: 5 <= calls <= 7) as app:
        app.start(port=0)
        wait_until(lambda: not app.playing, what="the pause after three failures")
        # the runner pauses first and writes its note next: wait for the note, do not race it
        wait_until(lambda: "3 times in 10 s: paused; press Play to try again" in app.readout.log_markdown(),
                   what="the note of the pause")
        assert app.runner.thread.is_alive()
        app.play()
        steps = app.snapshot()["total_steps"]
        wait_until(lambda: app.snapshot()["total_steps"] > steps + 10, what="steps after Play")


def test_play_starts_a_stepping_thread_that_is_gone():
    with _flaky_app(lambda calls: False) as app:
        app.start(port=0)
        app.pause()
        dead = threading.Thread(target=lambda: None)
        dead.start()
        dead.join()
        app.runner.thread = dead  # as if it had died
        app.play()
        assert app.runner.thread is not dead and app.runner.thread.is_alive()
        steps = app.snapshot()["total_steps"]
        wait_until(lambda: app.snapshot()["total_steps"] > steps + 10, what="steps after Play")


def test_close_returns_promptly_even_at_an_absurd_speed():
    with _flaky_app(lambda calls: False) as app:
        app.start(port=0)
        app.speed = 1e300  # clamped; before, one tick tried to take 2.5e299 steps holding the run lock
        wait_until(lambda: app.stats.total_steps > 10, what="steps")
        closer = threading.Thread(target=app.close, daemon=True)
        t0 = time.time()
        closer.start()
        closer.join(10.0)
        assert not closer.is_alive() and time.time() - t0 < 8.0
        assert not app.runner.thread.is_alive()
    assert np.isfinite(app.speed) and app.speed == SPEED_RANGE[1]


def test_ctrl_c_stops_seapot_serve_after_a_client_asked_for_an_absurd_speed():
    import os
    import re
    import signal
    import subprocess
    import sys

    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env = {**os.environ, "PYTHONPATH": root + os.pathsep + os.environ.get("PYTHONPATH", "")}
    code = "import sys; from seapot import cli; sys.exit(cli.main(sys.argv[1:]))"
    proc = subprocess.Popen([sys.executable, "-c", code, "serve", "taxi", "--port", "0", "--speed", "200"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, cwd=root)
    try:
        line = proc.stdout.readline()
        port = int(re.search(r"http://127\.0\.0\.1:(\d+)", line).group(1))
        hostile = Hostile(port)
        hostile.send(vm.GuiUpdateMessage(hostile.uuid_of("Steps / s"), {"value": 1e300}))
        try:
            hostile.wait_for(r"step \*\*[1-9]", timeout=20)  # the status line: the agent is stepping
            stepping = True
        except AssertionError:  # (a stepping thread stuck in one endless tick never says so)
            stepping = False
        time.sleep(0.5)
        hostile.close()
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=20) == 0
        assert stepping
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_the_viewer_refuses_to_start_unguarded_when_viser_starts_its_server_otherwise(monkeypatch):
    import websockets.asyncio.server

    import web.gate

    monkeypatch.setattr(web.gate, "_GuardedServe", websockets.asyncio.server.serve)  # as if viser bypassed it
    a = ViewerApp(resolve_scenario("taxi"), shadows=False, playing=False, warm=False)
    with pytest.raises(RuntimeError, match="cannot check origins and tokens"):
        a.start(port=0)
    assert a.server is None
