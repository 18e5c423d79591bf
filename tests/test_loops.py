"""The default's pi^T turning round in one cell until the step limit (claim 1's Minecraft-like
house, run 0, episode 9: 7,920 steps at cell (34, 9), the goal over 100 steps away) is met by
settling the target model (`SeapotConfig.resolve_loops`)."""

from __future__ import annotations

import dataclasses

from seapot.experiments import claims
from seapot.run.one_run import execute


def _episodes(resolve_loops: int) -> list[int]:
    spec = dataclasses.replace(claims.DEFAULT, params=claims.DEFAULT.params + (("resolve_loops", resolve_loops),))
    arm = claims.Arm("minecraft", claims.TARGETS["minecraft"], spec)
    return execute(arm.jobs(claims.Options(runs=1, episodes=10))[0]).steps


def test_the_agent_that_turned_round_in_one_cell_for_a_whole_episode_now_arrives():
    looping = _episodes(0)
    assert looping[9] == 7920  # the step limit: it never arrived
    settled = _episodes(8)
    assert settled[:9] == looping[:9]  # the same agent until it first came round again
    assert max(settled) < 1000
