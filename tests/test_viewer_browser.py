"""The viewer in a real browser: Debian's Chromium driven by Playwright (software WebGL).

Each test starts a `ViewerApp` on a free local port with shadows off and the agent paused, so
what the page shows is decided by the test. Screens are checked by pixel colour; clicks land
on screen points computed from the page's own camera (`window.__viserMutable`), so the test
clicks exactly where a person would to hit a given floor cell.
"""

from __future__ import annotations

import io
import os
import socket
import time

import numpy as np
import pytest

CHROMIUM = "/usr/bin/chromium"
if not os.path.exists(CHROMIUM):
    pytest.skip(f"{CHROMIUM} is missing (apt-get install chromium); browser tests need it", allow_module_level=True)
playwright_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed (pip install playwright)")

from PIL import Image  # noqa: E402  (a viser dependency, through imageio)

from voxelhome.blocks import COLORS, FLOOR, OBSTACLE, WALL  # noqa: E402
from voxelhome.world import FEET  # noqa: E402
from web.app import ViewerApp, check_port_free  # noqa: E402
from web.scenarios import resolve_scenario  # noqa: E402
from web.scene import CHANGE_COLOR, source_arrays  # noqa: E402

FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-background-networking", "--disable-component-update",
         "--disable-sync", "--no-first-run", "--disable-quic"]
VIEWPORT = {"width": 900, "height": 600}
PAGE = (VIEWPORT["width"], VIEWPORT["height"])  # the canvas fills the page
READY = """() => {
  const m = window.__viserMutable, p = window.__viserPointer, t = window.__viserSceneTree;
  return !!(m && p && t && m.camera && m.nodeRefFromName['/house/mesh'] && p.hasSceneClickFilter());
}"""
PROJECT = """([x, y, z]) => {
  const m = window.__viserMutable, mesh = m.nodeRefFromName['/house/mesh'];
  if (!mesh) return null;  // between an edit's new GLB arriving and its node mounting
  const v = m.camera.position.clone().set(x, y, z);
  mesh.localToWorld(v);
  v.project(m.camera);
  const r = m.canvas.getBoundingClientRect();
  return [r.left + (v.x + 1) / 2 * r.width, r.top + (1 - v.y) / 2 * r.height];
}"""
NODES = "() => Object.keys(window.__viserSceneTree.getState())"


@pytest.fixture(scope="module")
def browser():
    with playwright_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        yield b
        b.close()


@pytest.fixture()
def app():
    a = ViewerApp(resolve_scenario("household"), shadows=False, playing=False)
    a.start(port=0)
    yield a
    a.close()


def open_page(browser, url):
    """A page showing the viewer, its errors collected in `page.errors`."""
    page = browser.new_page(viewport=VIEWPORT)
    page.errors = []
    page.on("pageerror", lambda e: page.errors.append(f"page error: {e}"))
    page.on("console", lambda m: page.errors.append(f"console: {m.text}") if m.type == "error" else None)
    page.goto(url)
    page.wait_for_function(READY, timeout=30_000)
    dismiss_webgl_notice(page)
    settle_camera(page)
    return page


def dismiss_webgl_notice(page, timeout: float = 5_000):
    """Close viser's "Software WebGL rendering detected" notice: in headless Chromium it covers
    the top left of the house, where a person with a GPU sees floor."""
    notice = page.get_by_text("Software WebGL rendering detected")
    try:
        notice.wait_for(state="visible", timeout=timeout)
    except playwright_api.TimeoutError:
        return
    page.locator("[class*=Notification-closeButton]").first.click()
    notice.wait_for(state="hidden", timeout=timeout)


def settle_camera(page, timeout: float = 20.0):
    """Wait until the camera stops moving (the client eases to its initial pose)."""
    last, t0 = None, time.time()
    while time.time() - t0 < timeout:
        now = project(page, [0.0, 0.0, 0.0])
        if last is not None and abs(now[0] - last[0]) < 0.5 and abs(now[1] - last[1]) < 0.5:
            return
        last = now
        page.wait_for_timeout(250)


def project(page, point, timeout: float = 20.0):
    """The screen point of a house-frame point, waiting out a mesh that is being replaced.

    Every edit re-sends the house GLB; until the page mounts the new node there is no
    `/house/mesh` to take the house's transform from, so we ask again.
    """
    deadline = time.time() + timeout
    while (xy := page.evaluate(PROJECT, point)) is None:
        assert time.time() < deadline, "the page has had no /house/mesh node for 20 s"
        page.wait_for_timeout(50)
    return xy


def screen_point(page, cell, z):
    x, y = cell
    return project(page, [x + 0.5, -y - 0.5, float(z)])


def screenshot(page) -> np.ndarray:
    page.wait_for_timeout(400)  # a few frames after the last scene update
    return np.asarray(Image.open(io.BytesIO(page.screenshot())).convert("RGB")).astype(np.int64)


def near(img: np.ndarray, rgb, tol: int = 14) -> np.ndarray:
    return (np.abs(img - np.asarray(rgb, np.int64)) <= tol).all(axis=-1)


def pixel_near(img, point, rgb, tol=24, radius=3) -> bool:
    """True when most pixels in a small square around `point` have colour `rgb`."""
    x, y = int(round(point[0])), int(round(point[1]))
    patch = img[y - radius : y + radius + 1, x - radius : x + radius + 1]
    return near(patch, rgb, tol).mean() > 0.6


def wait_until(predicate, timeout: float = 20.0, what: str = "condition"):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if predicate():
            return
        time.sleep(0.03)
    raise AssertionError(f"timed out waiting for {what}")


def face_sideways(app, limit: int = 80):
    """Step the paused agent until it faces east or west, about to walk into a free cell.

    The camera looks from the south, so a cell in front of an agent facing north hides
    behind the agent's body, and a cell with furniture south of it hides behind that;
    sideways with free floor to the south, the cell is in plain view.
    """
    world = app.env.unwrapped.world
    policy, _ = source_arrays(app.agent)
    for _ in range(limit):
        x, y, heading = app.agent_pose()
        ahead = app.cell_ahead()
        if heading in (1, 3) and policy[app.driver.state] == 0 and world.inside(*ahead) \
                and not world.is_blocked(*ahead) and not world.is_blocked(ahead[0], ahead[1] + 1) \
                and ahead not in world.landmarks.values():
            return ahead
        app.step(1)
    raise AssertionError("the agent never faced sideways")


def test_page_loads_without_errors_and_shows_the_house(browser, app):
    page = open_page(browser, f"http://127.0.0.1:{app.port}")
    img = screenshot(page)
    floor = near(img, COLORS[FLOOR], tol=16).sum()  # planks' tops (with the mesh's per-block jitter)
    wall = near(img, COLORS[WALL], tol=10).sum()  # stone tops
    assert floor > 5000, f"only {floor} floor-coloured pixels"
    assert wall > 800, f"only {wall} wall-coloured pixels"
    # A floor cell and a wall cell, where the camera says they are.
    assert pixel_near(img, screen_point(page, (6, 7), 1.0), COLORS[FLOOR])
    assert pixel_near(img, screen_point(page, (4, 7), 3.0), COLORS[WALL], tol=12)
    nodes = page.evaluate(NODES)
    for name in ("/house/mesh", "/agent", "/agent/body", "/agent/heading", "/landmarks/kitchen/label", "/item"):
        assert name in nodes
    assert page.errors == []
    page.close()


def test_click_in_front_of_the_agent_places_a_block_every_page_sees(browser, app):
    url = f"http://127.0.0.1:{app.port}"
    cell = face_sideways(app)
    first, second = open_page(browser, url), open_page(browser, url)
    world = app.env.unwrapped.world
    assert not world.is_blocked(*cell)
    before = screenshot(second)
    assert pixel_near(before, screen_point(second, cell, 1.0), COLORS[FLOOR])

    first.mouse.click(*screen_point(first, cell, 1.0))
    wait_until(lambda: world.revision > 0, what="the server to place the block")
    assert world.voxels[cell[0], cell[1], FEET] == OBSTACLE and world.is_blocked(*cell)
    assert app.snapshot()["last_event"] == f"placed obstacle at ({cell[0]}, {cell[1]})"

    # The other page draws the obstacle's top where the floor was.
    for page in (second, first):
        top = screen_point(page, cell, 2.0)
        deadline = time.time() + 20
        while not pixel_near(screenshot(page), top, COLORS[OBSTACLE]):
            assert time.time() < deadline, "the obstacle never appeared on the page"
    assert first.errors == [] and second.errors == []
    first.close()
    second.close()


def test_seapot_detects_a_dropped_obstacle_and_the_page_lights_up_its_subspace(browser, app):
    assert app.method == "seapot"
    cell = face_sideways(app)
    page = open_page(browser, f"http://127.0.0.1:{app.port}")
    before = screenshot(page)
    assert "/seapot/closure" not in page.evaluate(NODES)

    page.mouse.click(*screen_point(page, cell, 1.0))
    world = app.env.unwrapped.world
    wait_until(lambda: world.is_blocked(*cell), what="the obstacle")
    for _ in range(40):  # the agent walks on, meets the new dynamics and says so
        app.step(1)
        if any(e.kind == "subspace_extracted" for e in app.events):
            break
    kinds = [e.kind for e in app.events]
    assert "change_detected" in kinds and "subspace_extracted" in kinds, kinds

    page.wait_for_function("""() => ['/seapot/change', '/seapot/closure', '/seapot/frontier']
        .every(k => k in window.__viserSceneTree.getState())""", timeout=20_000)
    after = screenshot(page)
    red = near(after, CHANGE_COLOR, tol=12).sum() - near(before, CHANGE_COLOR, tol=12).sum()
    blue = _blueish(after).sum() - _blueish(before).sum()
    green = _greenish(after).sum() - _greenish(before).sum()
    assert red > 40, f"change marker: {red} new red pixels"
    assert blue > 300, f"closure: {blue} new blue pixels"
    assert green > 30, f"frontier: {green} new green pixels"
    assert page.errors == []
    page.close()


def _blueish(img):
    return (img[..., 2] > img[..., 0] + 40) & (img[..., 2] > img[..., 1] + 15)


def _greenish(img):
    return (img[..., 1] > img[..., 0] + 60) & (img[..., 1] > img[..., 2] + 40)


def test_shift_click_removes_a_block(browser, app):
    page = open_page(browser, f"http://127.0.0.1:{app.port}")
    app.place_obstacle(6, 7)
    world = app.env.unwrapped.world
    page.keyboard.down("Shift")
    page.mouse.click(*screen_point(page, (6, 7), 2.0))
    page.keyboard.up("Shift")
    wait_until(lambda: not world.is_blocked(6, 7), what="the block to be removed")
    assert page.errors == []
    page.close()


def test_the_agent_walks_when_played_from_the_page(browser, app):
    page = open_page(browser, f"http://127.0.0.1:{app.port}")
    start = app.snapshot()["total_steps"]
    page.get_by_role("button", name="Step").click()
    wait_until(lambda: app.snapshot()["total_steps"] == start + 1, what="one step")
    page.get_by_role("button", name="Play").click()
    wait_until(lambda: app.snapshot()["total_steps"] >= start + 4, what="steps while playing")
    page.get_by_role("button", name="Pause").click()
    wait_until(lambda: not app.playing, what="pause")
    assert page.errors == []
    page.close()


def test_server_shuts_down_cleanly_with_a_page_open(browser):
    a = ViewerApp(resolve_scenario("taxi"), shadows=False, playing=True, speed=50)
    a.start(port=0)
    port = a.port
    page = open_page(browser, f"http://127.0.0.1:{port}")
    a.close()
    assert not a.runner.thread.is_alive()
    check_port_free("127.0.0.1", port)
    with socket.socket() as s:  # nothing answers there any more
        assert s.connect_ex(("127.0.0.1", port)) != 0
    page.close()


# -- issue 15: the viewer explains itself --------------------------------------------------------

CAMERA = """() => {
  const m = window.__viserMutable, mesh = m.nodeRefFromName['/house/mesh'];
  if (!mesh) return null;
  const p = mesh.worldToLocal(m.camera.position.clone());
  const d = m.camera.getWorldDirection(m.camera.position.clone());
  const o = mesh.worldToLocal(m.camera.position.clone().add(d));
  return [p.x, p.y, p.z, o.x - p.x, o.y - p.y, o.z - p.z];
}"""


def camera(page, timeout: float = 20.0):
    """The page's camera in house coordinates: position and unit view direction."""
    deadline = time.time() + timeout
    while (cam := page.evaluate(CAMERA)) is None:
        assert time.time() < deadline, "no /house/mesh node"
        page.wait_for_timeout(50)
    return np.array(cam[:3]), np.array(cam[3:])


def wait_camera(page, predicate, what, timeout: float = 20.0):
    deadline = time.time() + timeout
    while not predicate(*camera(page)):
        assert time.time() < deadline, f"the camera never {what}: {camera(page)}"
        page.wait_for_timeout(200)


def test_tabs_method_titles_and_legend_swatches(browser, app):
    from web.scene import CLOSURE_COLOR

    page = open_page(browser, f"http://127.0.0.1:{app.port}")
    for tab in ("Run", "Setup", "Plots"):
        assert page.get_by_role("tab", name=tab).is_visible()
    # The legend (Run tab) shows the closure's colour as a swatch.
    swatch = page.locator('[data-legend="closure"]')
    assert swatch.is_visible()
    assert swatch.evaluate("e => getComputedStyle(e).backgroundColor") == "rgb({}, {}, {})".format(*CLOSURE_COLOR)
    page.get_by_role("tab", name="Setup").click()
    assert page.get_by_text("SEAPoT (selective exploration)").first.is_visible()
    page.get_by_role("tab", name="Plots").click()
    page.get_by_text("Reward per episode").first.wait_for(state="visible", timeout=10_000)
    assert not page.get_by_role("button", name="Step").is_visible()  # the Run tab's controls are hidden
    page.get_by_role("tab", name="Run").click()
    page.get_by_role("button", name="Reset (new agent; your edits stay)").click()  # an empty reward plot is fine
    page.wait_for_timeout(500)
    assert page.errors == []
    page.close()


def test_the_event_log_shows_the_change_and_pause_on_change_stops_there(browser, app):
    page = open_page(browser, f"http://127.0.0.1:{app.port}")
    page.get_by_text("Pause on change detected").click()
    wait_until(lambda: app.pause_on_change, what="the toggle to reach the server")
    cell = face_sideways(app)
    app.place_obstacle(*cell)
    app.speed = 40
    page.get_by_role("button", name="Play").click()
    wait_until(lambda: any(e.kind == "change_detected" for e in app.events), what="a detected change")
    wait_until(lambda: not app.playing, what="the pause on the change")
    steps = app.snapshot()["total_steps"]
    time.sleep(0.5)
    assert app.snapshot()["total_steps"] == steps  # it stays paused
    page.get_by_text("change detected at").first.wait_for(state="visible", timeout=10_000)
    page.get_by_role("button", name="Play").wait_for(timeout=10_000)  # the button says Play again
    assert page.errors == []
    page.close()


def test_switching_scenario_reframes_every_open_page(browser, app):
    page = open_page(browser, f"http://127.0.0.1:{app.port}")
    # The page eases to the server's pose; on a loaded machine (a cold numba cache compiling
    # beside it) the easing can outlast settle_camera's stillness check, so wait for the pose.
    wait_camera(page, lambda pos, _: np.allclose(pos, app.camera.pose(page=PAGE)["position"], atol=0.5),
                "reached the server's pose")
    before, _ = camera(page)
    app.restart(resolve_scenario("minecraft"))
    want = np.array(app.camera.pose(page=PAGE)["position"])
    assert np.linalg.norm(want - before) > 5
    wait_camera(page, lambda p, d: np.allclose(p, want, atol=0.5), "framed the new house")
    assert page.errors == []
    page.close()


def test_top_down_view_and_camera_follow(browser, app):
    page = open_page(browser, f"http://127.0.0.1:{app.port}")
    wait_camera(page, lambda p, d: d[2] < -0.99, "looked straight down")  # the opening view
    page.get_by_text("Top-down view").click()
    wait_camera(page, lambda p, d: -0.95 < d[2] < -0.5, "went to the slanted view")
    page.get_by_text("Top-down view").click()
    wait_camera(page, lambda p, d: d[2] < -0.99, "looked straight down again")
    page.get_by_text("Camera follows the agent").click()
    wait_until(lambda: app.follow, what="follow to reach the server")

    def looks_at_agent(p, d):
        x, y, _ = app.agent_pose()
        t = (1.0 - p[2]) / d[2]  # where the view ray meets the agent's height
        at = p + t * d
        return abs(at[0] - (x + 0.5)) < 0.3 and abs(at[1] - (-y - 0.5)) < 0.3

    wait_camera(page, looks_at_agent, "looked at the agent")
    for _ in range(3):
        app.step(4)
        wait_camera(page, looks_at_agent, "followed the agent")
    assert page.errors == []
    page.close()


def test_arrow_keys_and_space_drive_the_agent(browser, app):
    page = open_page(browser, f"http://127.0.0.1:{app.port}")
    page.mouse.click(20, VIEWPORT["height"] - 20)  # focus the page (an empty corner: no edit)
    seen = []
    app.bus.subscribe(lambda e: seen.append(e) if e.kind == "step" else None)
    for key, action in (("ArrowLeft", 1), ("ArrowRight", 2), ("ArrowUp", 0), ("Space", 3)):
        n = len(seen)
        page.keyboard.press(key)
        wait_until(lambda: len(seen) > n, what=f"{key} to take a step")
        assert seen[-1].action == action and seen[-1].mode == "manual"
    settle_camera(page)
    still, _ = camera(page)
    for key, action in (("j", 1), ("l", 2), ("i", 0)):  # the same without turning viser's camera
        n = len(seen)
        page.keyboard.press(key)
        wait_until(lambda: len(seen) > n, what=f"{key} to take a step")
        assert seen[-1].action == action and seen[-1].mode == "manual"
    assert np.allclose(camera(page)[0], still, atol=1e-3)
    page.get_by_text("Keyboard: take over the agent").click()  # the same as buttons
    n = len(seen)
    page.get_by_role("button", name="turn left (left / J)").click()
    wait_until(lambda: len(seen) > n, what="the button to take a step")
    assert seen[-1].action == 1
    assert page.errors == []
    page.close()


def test_the_closure_outline_shows_above_the_walls(browser, app):
    cell = face_sideways(app)
    app.place_obstacle(*cell)
    for _ in range(40):
        app.step(1)
        if any(e.kind == "subspace_extracted" for e in app.events):
            break
    page = open_page(browser, f"http://127.0.0.1:{app.port}")
    page.wait_for_function("() => '/seapot/closure_outline' in window.__viserSceneTree.getState()", timeout=20_000)
    segs = app.scene.drawn["/seapot/closure_outline"]["segments"]
    world = app.env.unwrapped.world
    assert segs[:, :, 2].min() > world.height - 0.5  # drawn above the tallest wall
    img = screenshot(page)
    mids = [project(page, list(m)) for m in segs.mean(axis=1)]
    shown = [bool(_blueish(img[int(y) - 2:int(y) + 3, int(x) - 2:int(x) + 3]).any()) for x, y in mids]
    assert np.mean(shown) > 0.8, f"{sum(shown)} of {len(shown)} outline edges show"
    assert page.errors == []
    page.close()


def test_side_by_side_ghost_is_drawn(browser):
    a = ViewerApp(resolve_scenario("household-nav"), shadows=False, playing=False, compare=True)
    a.start(port=0)
    try:
        page = open_page(browser, f"http://127.0.0.1:{a.port}")
        page.wait_for_function("() => '/ghost/body' in window.__viserSceneTree.getState()", timeout=20_000)
        page.get_by_role("tab", name="Plots").click()
        page.get_by_text("R-MAX, no transfer").first.wait_for(state="visible", timeout=10_000)
        assert page.errors == []
        page.close()
    finally:
        a.close()


def test_agent_view_layer_from_the_page_and_a_click_on_the_agent_is_refused(browser, app):
    page = open_page(browser, f"http://127.0.0.1:{app.port}")
    page.get_by_text("Agent's view").click()
    page.wait_for_function("() => '/agent_view' in window.__viserSceneTree.getState()", timeout=20_000)
    x, y, _ = app.agent_pose()
    revision = app.env.unwrapped.world.revision
    page.mouse.click(*project(page, [x + 0.5, -y - 0.5, 2.3]))  # the agent's head
    page.get_by_text("that is the agent").first.wait_for(state="visible", timeout=10_000)
    assert app.env.unwrapped.world.revision == revision  # nothing was edited
    assert page.errors == []
    page.close()


# -- issue 21: safe to serve -------------------------------------------------------------------------


def test_a_script_sent_as_a_menu_value_does_not_run_and_shows_as_text(browser, app):
    """A script speaking the websocket sets the Method menu to HTML and presses Apply (the
    audit's injection): the value is refused and quoted into every page's event log as text,
    and Apply restarts with the menu's own value."""
    from test_viewer_security import PAYLOAD, Hostile

    page = open_page(browser, f"http://127.0.0.1:{app.port}")
    title = page.title()
    hostile = Hostile(app.port)
    try:
        wait_until(lambda: len(app.server.get_clients()) >= 2, what="the script to connect")
        hostile.set(app.panel.gui["method"], PAYLOAD)
        try:
            page.get_by_text("refused: not one of its options").first.wait_for(state="visible", timeout=5_000)
            shown = page.get_by_text('<iframe srcdoc="<script>parent.window.__pwned=1').first.is_visible()
        except playwright_api.TimeoutError:
            shown = False
        driver = app.driver
        hostile.press(app.panel.gui["apply"])
        wait_until(lambda: app.driver is not driver or "cannot restart" in app.stats.last_event, timeout=60,
                   what="the restart, or its refusal")
        page.wait_for_timeout(1500)  # time for an injected iframe's script to run
        assert page.evaluate("() => window.__pwned") is None and page.title() == title
        assert page.locator("iframe").count() == 0
        assert shown, "the refused value was not shown as text in the event log"
        assert page.errors == []
    finally:
        hostile.close()
        page.close()


def test_a_page_needs_the_token_and_says_others_can_edit(browser):
    a = ViewerApp(resolve_scenario("taxi"), shadows=False, playing=False)
    url = a.start(host="0.0.0.0", port=0)
    try:
        page = browser.new_page(viewport=VIEWPORT)
        reply = page.goto(f"http://127.0.0.1:{a.port}/")
        assert reply.status == 403 and "needs its token" in page.content()
        page.close()
        page = open_page(browser, f"http://127.0.0.1:{a.port}/?token={a.token}")  # the websocket gets in too
        assert url.endswith(f"/?token={a.token}")
        assert page.get_by_text("anyone with the link can edit").first.is_visible()
        assert page.errors == []
        page.close()
    finally:
        a.close()
