"""Small things a visitor met: the obstacle's colour, `--set agent.method=...`, a Malmo mission
given to `seapot serve` directly."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from seapot.exceptions import ConfigError
from voxelhome.blocks import BLOCKS, COLORS, OBSTACLE
from web import palette
from web.scenarios import resolve_scenario

ROOT = Path(__file__).resolve().parents[1]


def test_the_obstacle_looks_like_no_block_of_the_house_and_no_overlay():
    others = [np.asarray(b.color, np.float64) for b in BLOCKS if b.id != OBSTACLE and b.name != "air"]
    others += [np.asarray(c, np.float64) for c in (palette.CHANGE_COLOR, palette.CLOSURE_COLOR, palette.FRONTIER_LOW,
                                                   palette.FRONTIER_HIGH, palette.LANDMARK_COLOR, palette.BODY_COLOR,
                                                   palette.GHOST_COLOR)]
    mine = np.asarray(COLORS[OBSTACLE], np.float64)
    nearest = min(float(np.linalg.norm(mine - c)) for c in others)
    assert nearest > 80, f"the obstacle's colour is {nearest:.0f} from another colour of the scene"


def test_switching_the_method_with_set_drops_the_old_methods_parameters():
    sc = resolve_scenario(None, overrides=["agent.method=rmax"])
    assert sc.method == "rmax" and "n" not in sc.file.params
    with pytest.raises(ConfigError, match="agent.n"):  # asked for explicitly, it is still refused
        resolve_scenario(None, overrides=["agent.method=rmax", "agent.n=3"])
    assert resolve_scenario(None, overrides=["agent.n=4"]).params["n"] == 4


def test_a_malmo_mission_file_is_served_as_its_own_task(tmp_path):
    sc = resolve_scenario(str(ROOT / "scenarios" / "malmo" / "cliff_walking_1.xml"))
    assert sc.file.world_source == "malmo" and sc.file.task["goal"] == "lapis_block"
    bad = tmp_path / "mission.xml"
    bad.write_text("<Mission")
    res = subprocess.run([sys.executable, "-m", "seapot.cli", "serve", str(bad), "--port", "0"], cwd=ROOT,
                         capture_output=True, text=True, timeout=120, env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"})
    assert res.returncode == 2 and "TOML" not in res.stderr and "[world] malmo" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1


def test_the_reward_plot_draws_from_episode_0_for_both_agents():
    from types import SimpleNamespace

    from web.record import RunRecord

    record = RunRecord(str)
    record.stats.reward = -7.0
    ghost = SimpleNamespace(episode_rewards=[], driver=SimpleNamespace(total_reward=-12.0))
    x, mine, theirs = record.reward_series(ghost)
    assert x.tolist() == [0.0] and mine.tolist() == [-7.0] and theirs.tolist() == [-12.0]  # no episode has ended
    record.stats.episode_rewards = [10.0]
    x, mine, theirs = record.reward_series(ghost)
    assert x.tolist() == [0.0, 1.0] and mine.tolist() == [10.0, -7.0] and theirs[0] == -12.0 and np.isnan(theirs[1])
