"""MiniGrid layouts in scenario files: `[world] minigrid = ...` reads the layout into a voxelhome
world with the same optimum as the MiniGrid adapter, and bad values are one clear line."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("minigrid")

from seapot.envs.contract import contract  # noqa: E402
from seapot.envs.minigrid_cases import build_case, optimum  # noqa: E402
from seapot.mdp import solve  # noqa: E402
from seapot.scenario import load_scenario  # noqa: E402
from seapot.scenario.loader import load_scenario_text  # noqa: E402
from seapot.scenario.schema import ScenarioError  # noqa: E402


def _voxelhome_optimum(env) -> float:
    mdp = contract(env).model()
    policy = solve(mdp).policy
    _, info = env.reset(seed=0)
    s, total = int(info["state"]), 0.0
    for _ in range(contract(env).max_steps):
        a, k = policy[s], int(np.argmax(mdp.prob[s, policy[s]]))
        total += float(mdp.reward[s, a, k])
        if mdp.done[s, a, k]:
            break
        s = int(mdp.next_state[s, a, k])
    return total


def test_the_scenario_is_the_minigrid_case_on_voxelhomes_engine():
    scenario = load_scenario("scenarios/15_minigrid_shut_doorway.toml")
    source_case, target_case = build_case("shut_doorway")
    assert scenario.start == (3, 15, 3)  # MiniGrid's west is voxelhome's heading 3
    assert _voxelhome_optimum(scenario.make_env()) == optimum(target_case) == -10.0
    assert _voxelhome_optimum(scenario.make_source_env()) == optimum(source_case) == 6.0
    assert scenario.make_env().unwrapped.max_steps == source_case.base.max_steps == 100
    assert scenario.make_env().unwrapped.slip == 0.0


def test_lava_reads_as_a_hazard():
    text = '[world]\nminigrid = "MiniGrid-DistShift1-v0"\n[task]\ngoal = "goal"\n[expect]\nsuccess_rate_at_least = 0\n'
    scenario = load_scenario_text(text)
    assert scenario.base_world.is_hazard(3, 1) and not scenario.base_world.is_blocked(3, 1)
    assert _voxelhome_optimum(scenario.make_env()) == optimum(build_case("distshift")[0]) == 8.0


@pytest.mark.parametrize("world, key", [
    ('minigrid = "MiniGrid-Nowhere-v0"', "world.minigrid"),
    ('minigrid = "FrozenLake-v1"', "world.minigrid"),
    ('house = "household"\nlayout_seed = 3', "world.layout_seed"),
])
def test_a_bad_minigrid_world_is_one_line(world, key):
    with pytest.raises(ScenarioError, match=key.replace(".", r"\.")) as err:
        load_scenario_text(f'[world]\n{world}\n[task]\ngoal = "goal"\n')
    assert "\n" not in str(err.value)
