"""The viewer as a demo a visitor drives alone, in Chromium: every doorway of every built-in
house clicked from the opening view, edits kept across restarts, the last restart asked for
winning, and the status telling the truth. Helpers are those of tests/test_viewer_browser.py."""

from __future__ import annotations

import time

import numpy as np
import pytest

from test_viewer_browser import browser, open_page, screen_point, wait_until  # noqa: F401 (browser: a fixture)
from voxelhome.blocks import block_id
from web.app import ViewerApp
from web.scenarios import house_scenarios, resolve_scenario

HOUSES_WITH_DOORWAYS = [n for n in sorted(house_scenarios())
                        if (resolve_scenario(n).file.target_world.voxels[:, :, 0] == block_id("door")).any()]


def doorways(world):
    return [tuple(int(v) for v in c) for c in np.argwhere(world.voxels[:, :, 0] == block_id("door"))]


@pytest.mark.parametrize("name", HOUSES_WITH_DOORWAYS)
def test_every_doorway_can_be_clicked_from_the_opening_view(browser, name):  # noqa: F811
    assert {"household", "minecraft"} <= set(HOUSES_WITH_DOORWAYS)
    app = ViewerApp(resolve_scenario(name), shadows=False, playing=False)
    app.start(port=0)
    try:
        page = open_page(browser, f"http://127.0.0.1:{app.port}")
        world = app.env.unwrapped.world
        said = []
        for x, y in doorways(world):
            page.wait_for_timeout(300)  # a person's pace: within web.guard's rate for edits
            before = list(app.readout.log)  # the log keeps its last 20 lines: compare, do not count
            page.mouse.click(*screen_point(page, (x, y), 1.0))
            wait_until(lambda: list(app.readout.log) != before, what=f"the click on ({x}, {y}) to reach the server")
            said.append(app.readout.log[-1].text)
            if world.is_blocked(x, y):
                app.remove_block(x, y)  # each doorway alone: none cuts the agent off with another
        assert said == [f"placed obstacle at ({x}, {y})" for x, y in doorways(world)]
        assert page.errors == []
        page.close()
    finally:
        app.close()


FREE = [(6, 6), (8, 2), (5, 8)]  # free floor cells of the household, none a landmark or the start


def click_cells(page, app, cells):
    for cell in cells:
        page.wait_for_timeout(300)
        before = list(app.readout.log)
        page.mouse.click(*screen_point(page, cell, 1.0))
        wait_until(lambda: list(app.readout.log) != before, what=f"the click on {cell}")
        assert app.readout.log[-1].text.startswith(f"placed obstacle at ({cell[0]}, {cell[1]})")


def choose_method(page, title):
    page.get_by_role("tab", name="Setup").click()
    page.get_by_role("combobox", name="Method").click()
    page.get_by_role("option", name=title, exact=True).click()
    page.get_by_role("button", name="Apply and restart").click()


def current_method(page, timeout: float = 10.0):
    """The method menu's value, as the page shows it (once the Setup tab is drawn)."""
    from web.methods import method_names, method_title
    titles = {method_title(m) for m in method_names()}
    deadline = time.time() + timeout
    while True:
        values = [page.get_by_role("combobox", name="Method").input_value()]
        found = [v for v in values if v in titles]
        if found:
            return found[0]
        assert time.time() < deadline, f"no method menu on the page: {values}"
        page.wait_for_timeout(100)


def test_edits_are_kept_across_a_method_switch_from_the_page(browser, app):  # noqa: F811
    page = open_page(browser, f"http://127.0.0.1:{app.port}")
    click_cells(page, app, FREE)
    choose_method(page, "Dyna-Q, no transfer")
    wait_until(lambda: app.method == "dyna-q" and not app.restarts.busy, timeout=60, what="the restart")
    world = app.env.unwrapped.world
    assert all(world.is_blocked(*c) for c in FREE)
    page.get_by_role("tab", name="Run").click()
    page.get_by_text("kept your 3 edits in the new run").first.wait_for(state="visible", timeout=10_000)
    page.get_by_role("button", name="Undo my last edit").click()
    wait_until(lambda: not world.is_blocked(*FREE[-1]), what="the undo")
    page.get_by_role("button", name="Clear my edits").click()
    wait_until(lambda: not any(world.is_blocked(*c) for c in FREE), what="clearing the edits")
    assert page.errors == []
    page.close()


def test_the_last_restart_asked_for_wins_and_the_page_says_restarting(browser, app):  # noqa: F811
    page = open_page(browser, f"http://127.0.0.1:{app.port}")
    real, asked = app.restart, []

    def slow(*args, **kwargs):  # building BPR's run takes long enough for a second Apply to land
        asked.append((args[1], app.restarts.superseded()))
        if args[1] == "bpr":
            time.sleep(4.0)
        return real(*args, **kwargs)

    app.restart = slow
    choose_method(page, "Bayesian policy reuse (BPR-EI)")
    page.get_by_text("restarting...").first.wait_for(state="visible", timeout=10_000)
    choose_method(page, "Dyna-Q, no transfer")
    wait_until(lambda: not app.restarts.busy, timeout=90, what="the restarts")
    assert [m for m, _ in asked] == ["bpr", "dyna-q"]  # the second Apply came while BPR was being built
    assert app.method == "dyna-q" and app.agent.__class__.__name__.lower().startswith("dyna")
    page.get_by_text("restarting...").first.wait_for(state="hidden", timeout=10_000)
    assert current_method(page) == "Dyna-Q, no transfer"
    assert page.errors == []
    page.close()


def test_save_as_scenario_from_the_page_then_seapot_run_reproduces_the_edits(browser, app, tmp_path):  # noqa: F811
    import json
    import subprocess
    import sys
    from pathlib import Path

    from seapot.scenario import load_scenario

    page = open_page(browser, f"http://127.0.0.1:{app.port}")
    app.step(3)
    click_cells(page, app, FREE[:1])
    app.step(2)
    click_cells(page, app, FREE[1:2])
    made = [(e.episode, e.step, e.x, e.y) for e in app.keeper.edits]
    assert made == [(0, 3, 6, 6), (0, 5, 8, 2)]
    with page.expect_download() as download:
        page.get_by_role("button", name="Save as scenario").click()
    assert download.value.suggested_filename.endswith(".toml")
    saved = list((tmp_path / "saves").glob("*.toml"))
    assert len(saved) == 1 and app.readout.log[-1].text.startswith("saved the scenario with your edits")
    assert [(e.episode, e.step, *e.cells[0]) for e in load_scenario(saved[0]).events] == made
    out = tmp_path / "run"
    root = Path(__file__).resolve().parents[1]
    res = subprocess.run([sys.executable, "-m", "seapot.cli", "run", str(saved[0]), "--out", str(out), "--no-progress"],
                         cwd=root, capture_output=True, text=True, timeout=600,
                         env={"PYTHONPATH": str(root), "PATH": "/usr/bin:/bin", "HOME": str(tmp_path)})
    assert res.returncode == 0, res.stderr[-2000:]
    records = [json.loads(line) for line in (out / "events.jsonl").read_text().splitlines()]
    applied = [(r["scheduled_episode"], r["scheduled_step"], *r["cells"][0]) for r in records
               if r.get("kind") == "scenario_event"]
    assert applied == made
    with page.expect_download() as download:
        page.get_by_role("button", name="Export run").click()
    assert json.loads(Path(download.value.path()).read_text())["edits"][0]["x"] == 6
    assert page.errors == []
    page.close()


def test_the_status_stays_in_view_and_tells_the_truth(browser, app):  # noqa: F811
    page = open_page(browser, f"http://127.0.0.1:{app.port}")
    status = page.get_by_text("Household: fetch the cup").first
    page.evaluate("() => { const v = document.querySelector('.mantine-ScrollArea-viewport'); v.scrollTop = 1e5; }")
    page.wait_for_timeout(300)
    box, panel = status.bounding_box(), page.locator(".mantine-ScrollArea-viewport").first.bounding_box()
    assert page.evaluate("() => document.querySelector('.mantine-ScrollArea-viewport').scrollTop") > 100
    assert panel["y"] - 2 <= box["y"] <= panel["y"] + 40  # pinned at the top of the scrolled panel
    page.keyboard.press("J")  # a keyboard step
    page.get_by_text("mode manual").first.wait_for(state="visible", timeout=10_000)
    # Block the way ahead, pause on the change: the status says the change is here.
    page.get_by_text("Pause on change detected").click()
    wait_until(lambda: app.pause_on_change, what="the toggle")
    page.get_by_role("button", name="Block the way ahead").click()
    wait_until(lambda: app.keeper.edits, what="the block")
    cell = (app.keeper.edits[-1].x, app.keeper.edits[-1].y)
    app.speed = 40
    page.get_by_role("button", name="Play").click()
    wait_until(lambda: not app.playing and app.stats.counts.get("change_detected"), timeout=60, what="the pause")
    page.get_by_text("change detected here").first.wait_for(state="visible", timeout=10_000)
    assert "nothing changed here" not in app.status_markdown()
    # Composed, the sub-space fades; the change undone, it goes.
    app.pause_on_change = False  # more changes are seen on the way round: do not stop at each
    app.speed = 10
    app.play()
    wait_until(lambda: app.scene.drawn.get("/seapot/closure", {}).get("faded"), timeout=60, what="the fade")
    app.pause()
    page.get_by_role("button", name="Undo my last edit").click()
    wait_until(lambda: "/seapot/closure" not in app.scene.drawn, what="the sub-space to go")
    assert not app.env.unwrapped.world.is_blocked(*cell)
    wait_until(lambda: "/seapot/closure" not in page.evaluate("() => Object.keys(window.__viserSceneTree.getState())"),
               what="the page to drop the closure")
    assert "no sub-space yet" in app.status_markdown()
    assert page.errors == []
    page.close()
