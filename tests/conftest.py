"""Fixtures more than one test module uses."""

from __future__ import annotations

import pytest


@pytest.fixture()
def app(tmp_path):
    """The household viewer (tests that define their own `app` use theirs), started on a free port, paused, saving under tmp_path/saves."""
    from web.app import ViewerApp
    from web.scenarios import resolve_scenario

    a = ViewerApp(resolve_scenario("household"), shadows=False, playing=False, save_dir=str(tmp_path / "saves"))
    a.start(port=0)
    yield a
    a.close()
