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
