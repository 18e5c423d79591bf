"""Malmo missions as Minecraft plays them (issue 13): gravity, falling items, mazes, mission goals,
open ground, the start inventory, and one MalmoError line for any file.

The shared sample missions are checked against the hand-worked counts of
tests/data/malmo/README.md (a copy of ../shared/malmo-missions/README.md).
"""

from __future__ import annotations

import contextlib
import tracemalloc
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import voxelhome  # registers the environments
from voxelhome import Actions, MalmoError, TaskError, VoxelHomeEnv
from voxelhome.blocks import BY_NAME
from voxelhome.malmo import MAX_SIDE, MalmoImportWarning, _reachable, load_mission

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data" / "malmo"  # buildbattle, eating_1, maze_1, mobchase, treasurehunt (MIT)
SAMPLES = ROOT / "scenarios" / "malmo"  # cliff_walking_1, roommaze, tricky_arena_1, tutorial_6, ...
ID = {name: b.id for name, b in BY_NAME.items()}


def _load(path: Path, **kwargs):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mission = load_mission(path, **kwargs)
    assert [str(w.message) for w in caught if w.category is MalmoImportWarning] == list(mission.warnings)
    return mission


def _reach(m) -> np.ndarray:
    return _reachable(m.world, m.start[:2])


def _joined(m) -> str:
    return "\n".join(m.warnings)


def _mission(draw: str, placement: str = 'x="0.5" y="4" z="0.5"', handlers: str = "", agent: str = "",
             server: str = "<FlatWorldGenerator/>") -> str:
    """A mission on Malmo's default flat world (grass at y=3) with `draw` in its DrawingDecorator."""
    return f"""<?xml version="1.0" encoding="UTF-8" ?>
<Mission xmlns="http://ProjectMalmo.microsoft.com">
  <ServerSection><ServerHandlers>
    {server}
    <DrawingDecorator>{draw}</DrawingDecorator>
  </ServerHandlers></ServerSection>
  <AgentSection mode="Survival"><Name>A</Name>
    <AgentStart><Placement {placement}/>{agent}</AgentStart>
    <AgentHandlers><DiscreteMovementCommands/>{handlers}</AgentHandlers>
  </AgentSection>
</Mission>
"""


def _write(tmp_path: Path, text: str, name: str = "mission.xml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


# -- the shared missions, against their hand-worked expectations ------------------------------------
def test_treasurehunt_agent_falls_to_y11():
    m = _load(DATA / "treasurehunt.xml")
    assert m.feet_y == 11  # Placement y=14: only the head is in the glowstone ceiling (y=15)
    assert "treasurehunt.xml: the agent is placed 3 block(s) above the floor; dropped to y=11" in m.warnings
    assert m.to_malmo(*m.start[:2]) == (2, 8) and m.start[2] == 2  # facing south
    reach = _reach(m)
    assert reach.sum() == 71  # interior x 1..9, z 1..8 less the stone block at (6, 11, 8)
    lava = reach & m.world.hazard
    assert lava.sum() == 8 and {m.to_malmo(x, y) for x, y in zip(*np.nonzero(lava))} == {
        (x, 6) for x in range(1, 10) if x != 4}
    assert m.world.is_blocked(*m.from_malmo(6, 8))  # the stone block at feet level
    assert m.world.voxels[m.from_malmo(4, 8) + (0,)] == ID["dirt"]  # the goal block, in the floor
    # The iron ingot falls to the agent's feet; only voxelhome's lack of iron skips it.
    assert "iron_ingot" in _joined(m) and "another level" not in _joined(m)


def test_buildbattle_agent_falls_one_block():
    m = _load(DATA / "buildbattle.xml")
    assert m.feet_y == 5 and "dropped to y=5" in _joined(m)
    assert _reach(m).sum() == 57  # inside the glowstone box, the lapis blocks at feet level block
    for x, z in ((0, 0), (1, 0), (4, 1)):
        assert m.world.is_blocked(*m.from_malmo(x, z))


def test_eating_1_items_fall_onto_the_carpet():
    m = _load(DATA / "eating_1.xml")
    w = m.world
    assert m.feet_y == 227 and (w.width, w.depth) == (101, 101)
    assert int((w.voxels[:, :, 1] == ID["apple"]).sum()) == 22  # drawn at y=250, fallen to y=227
    assert _reach(m).sum() == 10_201
    assert "floor continues past the drawing" in _joined(m)  # the grass goes on beyond the carpet


def test_open_ground_margin_keeps_the_ground_around_the_drawing():
    m = _load(DATA / "eating_1.xml", margin=3)
    assert (m.world.width, m.world.depth) == (107, 107) and m.origin == (-53, -53)
    assert _reach(m).sum() == 107 * 107 and m.start[:2] == (53, 53)
    assert "margin=3 keeps 3 cell(s) of it" in _joined(m)
    with pytest.raises(MalmoError, match="margin must be"):
        load_mission(DATA / "eating_1.xml", margin=-1)


def test_closed_arenas_do_not_warn_about_open_ground():
    assert "continues past" not in _joined(_load(SAMPLES / "roommaze.xml"))
    assert "continues past" not in _joined(_load(DATA / "treasurehunt.xml"))


def test_mobchase_start_and_bone_blocks():
    m = _load(DATA / "mobchase.xml")
    assert m.origin == (0, 0) and m.start == (5, 5, 3)  # (5.5, 4, 5.5) yaw 90: west
    assert _reach(m).sum() == 44
    bones = {c for e in m.ends for c in e.cells}
    assert bones == {(1, 3), (5, 1)}  # AgentQuitFromTouchingBlockType bone_block, in the floor
    (end,) = m.ends
    assert end.name == "Agent0_defaulted" and end.reward == pytest.approx(-0.02 + 0.2) and end.success


def test_maze_1_is_generated_and_the_agent_placed_on_its_start_block():
    m = _load(DATA / "maze_1.xml")
    w = m.world
    joined = _joined(m)
    assert "not Malmo's exact draw" in joined and "Seed is random" in joined
    assert m.feet_y == 217  # yOrigin 215 + the start block's height 1 + 1
    assert w.voxels[m.start[0], m.start[1], 0] == ID["emerald_block"]
    assert m.to_malmo(*m.start[:2])[1] == 410  # fixedToEdge: the maze's first row
    assert (w.width, w.depth) == (20, 20) and m.origin == (0, 410)
    goal = w.landmarks[m.goal]
    assert m.goal == "found_goal" and _reach(m)[goal]  # the exit is reachable
    x, y = goal  # next to the redstone pillar (continuous movement touches it)
    assert any(m.world.voxels[x + dx, y + dy, 1] == ID["unknown"] and m.to_malmo(x + dx, y + dy)[1] == 429
               for dx, dy in ((0, 1), (1, 0), (-1, 0)) if m.world.inside(x + dx, y + dy))
    again = _load(DATA / "maze_1.xml")
    assert np.array_equal(again.world.voxels, w.voxels)  # seeded: the same maze every time


def test_maze_seed_and_gaps_come_from_the_decorator(tmp_path):
    text = (DATA / "maze_1.xml").read_text()
    walls = {}
    for seed in ("5", "6"):
        m = _load(_write(tmp_path, text.replace("<Seed>random</Seed>", f"<Seed>{seed}</Seed>")))
        assert "Seed is random" not in _joined(m) and f"(seed {seed})" in _joined(m)
        walls[seed] = m.world.blocked
    assert not np.array_equal(walls["5"], walls["6"])
    open_maze = _load(_write(tmp_path, text.replace(">0.9</GapProbability>", ">0</GapProbability>")
                             .replace('variance="0.1"', 'variance="0"')))
    assert _reach(open_maze).sum() == 20 * 20 - 1  # no gaps: all but the end pillar are path


def test_every_error_carries_the_notes_before_it(tmp_path):
    text = (DATA / "maze_1.xml").read_text().replace(
        "</MazeDecorator>", '</MazeDecorator><DrawingDecorator><DrawBlock x="oops" y="1" z="1" type="stone"/>'
                            "</DrawingDecorator>")
    with pytest.raises(MalmoError) as info:
        load_mission(_write(tmp_path, text))
    message = str(info.value)
    assert "x='oops' is not an integer" in message and "noted before:" in message
    assert "not Malmo's exact draw" in message and "\n" not in message


# -- AnimationDecorator --------------------------------------------------------------------------------
def test_animation_drawing_is_not_read_as_the_arena(tmp_path):
    animation = """<AnimationDecorator ticksPerUpdate="10"><Linear><CanvasBounds><min x="-5" y="0" z="-5"/>
      <max x="5" y="10" z="5"/></CanvasBounds><InitialPos x="0" y="4" z="0"/><InitialVelocity x="0" y="0" z="1"/>
      </Linear><DrawingDecorator><DrawCuboid x1="-3" y1="4" z1="2" x2="3" y2="5" z2="2" type="stone"/>
      </DrawingDecorator></AnimationDecorator>"""
    floor = '<DrawCuboid x1="-3" y1="3" z1="0" x2="3" y2="3" z2="4" type="planks"/>'
    m = _load(_write(tmp_path, _mission(floor, server="<FlatWorldGenerator/>" + animation)))
    assert not m.world.blocked.any()  # the animation's wall across z=2 is not in the arena
    assert "<AnimationDecorator> is not modelled" in _joined(m)


# -- gravity: refusals name the block ------------------------------------------------------------------
def test_a_start_with_the_head_in_a_block_names_the_head(tmp_path):
    path = _write(tmp_path, _mission('<DrawBlock x="0" y="5" z="0" type="stone"/>'))
    with pytest.raises(MalmoError, match=r"head inside a solid block \(stone\) at Malmo \(0, 5, 0\)"):
        load_mission(path)


@pytest.mark.parametrize("server, y", [("", "4"), ("<FlatWorldGenerator/>", "-5")])
def test_a_start_above_nothing_falls_out_of_the_world(tmp_path, server, y):
    path = _write(tmp_path, _mission('<DrawBlock x="3" y="3" z="3" type="stone"/>', server=server,
                                     placement=f'x="0.5" y="{y}" z="0.5"'))
    with pytest.raises(MalmoError, match="fall out of the world"):
        load_mission(path)


def test_the_agent_falls_through_passable_blocks(tmp_path):
    draw = '<DrawCuboid x1="0" y1="4" z1="0" x2="0" y2="9" z2="0" type="air"/><DrawBlock x="0" y="6" z="0" type="torch"/>'
    m = _load(_write(tmp_path, _mission(draw, placement='x="0.5" y="9.5" z="0.5"')))
    assert m.feet_y == 4 and "placed 5 block(s) above the floor; dropped to y=4" in _joined(m)


# -- mission goals and ends ----------------------------------------------------------------------------
def test_gym_make_with_malmo_is_the_missions_task_with_its_rewards():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MalmoImportWarning)
        env = gym.make("voxelhome/House-v0", malmo=SAMPLES / "cliff_walking_1.xml", slip=0.0)
    u = env.unwrapped
    assert u.task.goal == "lapis_block" and u.step_reward == -1.0  # RewardForSendingCommand
    env.reset(seed=0)
    _, reward, terminated, _, info = env.step(Actions.FORWARD)  # the cliff: lava, -1 - 100
    assert terminated and reward == -101.0 and info["end"] == "lava" and info["hazard"] and "success" not in info
    env.reset(seed=0)
    plan = [Actions.TURN_RIGHT, Actions.FORWARD, Actions.TURN_LEFT] + [Actions.FORWARD] * 11 \
        + [Actions.TURN_LEFT, Actions.FORWARD]
    rewards = [env.step(a)[1] for a in plan]
    assert rewards[:-1] == [-1.0] * (len(plan) - 1) and rewards[-1] == 99.0  # -1 + 100 on the lapis block
    table = u.transition_table()
    moves = table.reward[:, :3][table.prob[:, :3] > 0]  # forward and turns; 0 once an end is reached
    assert set(np.unique(moves).tolist()) == {-101.0, -1.0, 0.0, 99.0}


def test_tricky_arena_ends_and_rewards():
    m = _load(SAMPLES / "tricky_arena_1.xml")
    ends = {e.name: e for e in m.ends}
    assert set(ends) == {"out_of_arena", "drowned", "found_goal", "death"}
    assert ends["drowned"].reward == -800 and len(ends["drowned"].cells) == 29  # the water blocks
    assert ends["out_of_arena"].reward == 100 and len(ends["out_of_arena"].cells) == 4 * 42  # the glass rim
    assert ends["found_goal"].reward == 400 and ends["found_goal"].success
    assert ends["death"].reward == -1000  # lava is not a quit block: the agent dies (rewardForDeath)
    assert [e.name for e in m.ends if e.success] == ["found_goal"]
    assert m.from_malmo(-5, 19) in ends["drowned"].cells and m.from_malmo(-21, 0) in ends["out_of_arena"].cells
    assert "obsidian (+100, oncePerBlock) is not imported" in _joined(m)
    env = VoxelHomeEnv(malmo=SAMPLES / "tricky_arena_1.xml", slip=0.0)
    assert env.step_reward == 0.0 and env.goals == ["found_goal"]


def test_reaching_a_position_ends_the_mission_with_its_rewards(tmp_path):
    floor = '<DrawCuboid x1="0" y1="3" z1="0" x2="4" y2="3" z2="0" type="planks"/>'
    handlers = """<RewardForSendingCommand reward="-2"/>
      <RewardForReachingPosition><Marker x="3.5" y="4" z="0.5" reward="7" tolerance="0.5"/></RewardForReachingPosition>
      <AgentQuitFromReachingPosition><Marker x="3.5" y="4" z="0.5" tolerance="0.5" description="there"/>
      </AgentQuitFromReachingPosition>
      <RewardForMissionEnd><Reward description="there" reward="30"/></RewardForMissionEnd>"""
    path = _write(tmp_path, _mission(floor, placement='x="0.5" y="4" z="0.5" yaw="270"', handlers=handlers))
    m = _load(path)
    (end,) = m.ends
    assert end.name == "there" and end.cells == ((3, 0),) and end.reward == -2 + 7 + 30 and end.success
    assert m.goal == "there" and m.world.landmarks["there"] == (3, 0)
    env = VoxelHomeEnv(malmo=path, task={"kind": "navigate", "goal": "mission"}, slip=0.0)
    env.reset(seed=0)
    assert [env.step(Actions.FORWARD)[1] for _ in range(3)] == [-2.0, -2.0, 35.0]


def test_goal_mission_needs_a_mission():
    with pytest.raises(TaskError, match='goal "mission" is a Malmo mission'):
        VoxelHomeEnv(house="household", task={"kind": "navigate", "goal": "mission"})


def test_a_mission_without_a_goal_says_so():
    with pytest.raises(MalmoError, match="no goal voxelhome can model"):
        VoxelHomeEnv(malmo=DATA / "eating_1.xml")


# -- start inventory -----------------------------------------------------------------------------------
def test_the_start_inventory_is_applied_where_voxelhome_has_it(tmp_path):
    draw = ('<DrawCuboid x1="0" y1="3" z1="0" x2="4" y2="3" z2="2" type="planks"/>'
            '<DrawBlock x="4" y="3" z="2" type="gold_block"/><DrawBlock x="0" y="3" z="2" type="lapis_block"/>')
    inventory = ('<Inventory><InventoryObject slot="0" type="apple"/>'
                 '<InventoryObject slot="1" type="diamond_pickaxe"/></Inventory>')
    path = _write(tmp_path, _mission(draw, agent=inventory))
    m = _load(path)
    assert m.held == ("apple",) and "start inventory not applied: voxelhome has no diamond_pickaxe" in _joined(m)
    task = {"kind": "pick_and_place", "item": "apple", "places": ["gold_block", "lapis_block"],
            "destination": "gold_block"}
    env = VoxelHomeEnv(malmo=path, task=task, slip=0.0)
    obs, _ = env.reset(seed=0)
    assert env.p == env.held and obs["inventory"][list(voxelhome.blocks.ITEM_IDS).index(ID["apple"])] == 1
    cup = VoxelHomeEnv(malmo=path, task=dict(task, item="cup"), slip=0.0)
    cup.reset(seed=0)
    assert cup.p != cup.held  # a cup is not in the inventory


# -- robustness: one MalmoError line each, exit 2 through the CLI --------------------------------------
ROBUSTNESS = {
    "sphere_300_far": (_mission('<DrawSphere x="5000" y="4" z="0" radius="300" type="stone"/>'), "spans 5,301 x 601"),
    "sphere_1e4": (_mission('<DrawSphere x="0" y="4" z="10001" radius="10000" type="stone"/>'), "spans 20,001 x 20,002"),
    "line_2e8": (_mission('<DrawLine x1="-100000000" y1="4" z1="0" x2="100000000" y2="4" z2="3" type="stone"/>'),
                 "x1='-100000000' is outside Minecraft's world"),
    "line_5e7_at_the_levels": (_mission('<DrawLine x1="-29000000" y1="4" z1="0" x2="29000000" y2="4" z2="3" '
                                        'type="stone"/>'), "spans 58,000,001 x 4"),
    "nan_x": (_mission("", placement='x="nan" y="4" z="0.5"'), "x='nan' is not a number"),
    "inf_y": (_mission("", placement='x="0.5" y="inf" z="0.5"'), "y='inf' is not a number"),
    "nan_yaw": (_mission("", placement='x="0.5" y="4" z="0.5" yaw="NaN"'), "yaw='NaN' is not a number"),
    "exponent": (_mission("", placement='x="1e3" y="4" z="0.5"'), "x='1e3' is not a number"),
    "huge_decimal": (_mission("", placement=f'x="1{"0" * 400}" y="4" z="0.5"'), "has 401 characters"),
    "int64_wrap": (_mission(f'<DrawCuboid x1="{-2**62}" y1="3" z1="0" x2="{2**62}" y2="3" z2="0" type="stone"/>'),
                   "has 20 characters; an integer here has at most 12"),
    "1e300_int": (_mission('<DrawBlock x="1e300" y="3" z="0" type="stone"/>'), "x='1e300' is not an integer"),
    "huge_reward": (_mission('<DrawBlock x="0" y="3" z="1" type="planks"/>',
                             handlers=f'<RewardForSendingCommand reward="-1{"0" * 20}"/>'), "is too large"),
    "too_wide": (_mission(f'<DrawCuboid x1="0" y1="3" z1="0" x2="{MAX_SIDE}" y2="3" z2="0" type="planks"/>'),
                 f"up to {MAX_SIDE} per side"),
    "billion_laughs": ('<?xml version="1.0"?><!DOCTYPE lolz [<!ENTITY lol "lol">'
                       + "".join(f'<!ENTITY lol{i} "{("&lol" + str(i - 1) + ";") * 10 if i > 1 else "&lol;" * 10}">'
                                 for i in range(1, 10))
                       + ']><Mission xmlns="http://ProjectMalmo.microsoft.com">&lol9;</Mission>', "document type declaration"),
    "xxe": (('<?xml version="1.0"?><!DOCTYPE m [<!ENTITY xxe SYSTEM "file:///etc/passwd">]>'
             '<Mission xmlns="http://ProjectMalmo.microsoft.com"><About><Summary>&xxe;</Summary></About></Mission>'),
            "document type declaration"),
}


@contextlib.contextmanager
def _at_most_mb(limit: float):
    """Peak memory allocated inside the block (numpy reports to tracemalloc) stays under `limit`
    MB: a shape listed block by block before clipping would take gigabytes."""
    tracemalloc.start()
    try:
        yield
        peak = tracemalloc.get_traced_memory()[1] / 2**20
    finally:
        tracemalloc.stop()
    assert peak < limit, f"{peak:.0f} MB allocated"


@pytest.mark.parametrize("case", list(ROBUSTNESS))
def test_robustness_one_malmo_error_line_exit_2(tmp_path, case, capsys):
    from seapot.cli import main

    text, fragment = ROBUSTNESS[case]
    xml = _write(tmp_path, text, f"{case}.xml")
    with _at_most_mb(64):  # what is refused is never materialised (no time asserts: see benchmarks/)
        with pytest.raises(MalmoError) as info:
            load_mission(xml)
    assert fragment in str(info.value) and "\n" not in str(info.value) and f"{case}.xml" in str(info.value)
    toml = tmp_path / f"{case}.toml"
    toml.write_text(f'[world]\nmalmo = "{xml.name}"\n[task]\ngoal = "start"\n')
    assert main(["validate", str(toml)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and fragment in err and "Traceback" not in err


def test_shapes_are_clipped_before_they_are_listed(tmp_path):
    """Huge shapes away from the agent's levels cost nothing: nothing is listed voxel by voxel."""
    draw = ('<DrawCuboid x1="0" y1="3" z1="0" x2="3" y2="3" z2="3" type="planks"/>'
            '<DrawSphere x="0" y="20000" z="0" radius="10000" type="stone"/>'  # entirely above the build height
            '<DrawLine x1="-29000000" y1="200" z1="0" x2="29000000" y2="201" z2="3" type="stone"/>'  # 5.8e7 blocks
            '<DrawSphere x="2" y="4000" z="2" radius="3990" type="glass"/>')  # reaches down to y=10
    with _at_most_mb(64):
        m = _load(_write(tmp_path, _mission(draw)))
    assert (m.world.width, m.world.depth) == (4, 4) and not m.world.blocked.any()


def test_a_line_crossing_the_levels_keeps_only_its_blocks_there(tmp_path):
    # 2,000,001 steps, rising 2,000 blocks: about 1,000 steps per level, only those are listed.
    draw = '<DrawLine x1="-1000000" y1="-996" z1="2" x2="1000000" y2="1004" z2="2" type="glass"/>'
    with _at_most_mb(64), pytest.raises(MalmoError, match=r"spans 3,00\d x 3 "):  # y 3..5 at x around 0, z 0..2
        load_mission(_write(tmp_path, _mission(draw)))


def test_the_largest_floor_loads_and_builds_the_env_quickly(tmp_path):
    n = MAX_SIDE
    draw = (f'<DrawCuboid x1="0" y1="3" z1="0" x2="{n - 1}" y2="3" z2="{n - 1}" type="planks"/>'
            f'<DrawBlock x="{n - 1}" y="3" z="{n - 1}" type="gold_block"/>')
    m = _load(_write(tmp_path, _mission(draw)))  # its time: benchmarks/malmo_floor.py (target 2 s)
    env = VoxelHomeEnv(house=m.world, task={"kind": "navigate", "goal": "gold_block"}, start=m.start)
    env.reset(seed=0)
    assert (m.world.width, m.world.depth) == (n, n)
    assert env.true_distance(np.array([env.state]))[0] == n - 0.5  # facing south: n - 1 free cells ahead


# -- the scenario keys: task.goal = "mission" and world.margin -----------------------------------------
def _scenario(tmp_path: Path, body: str):
    from seapot.scenario import load_scenario

    path = tmp_path / "s.toml"
    path.write_text(body)
    return load_scenario(path)


def test_scenario_goal_mission_is_the_missions_task(tmp_path):
    sc = _scenario(tmp_path, f'[world]\nmalmo = "{SAMPLES / "tricky_arena_1.xml"}"\n[task]\ngoal = "mission"\n')
    assert sc.task["goal"] == "found_goal" and sc.task["step_reward"] == 0.0
    assert {e["name"] for e in sc.task["ends"]} == {"out_of_arena", "drowned", "found_goal", "death"}
    env = sc.make_env()
    assert env.unwrapped.goals == ["found_goal"] and len(env.unwrapped._end_at) == 168 + 29 + 17 + 27
    import json

    json.dumps(sc.describe())  # results files hold the task


def test_scenario_margin_keeps_open_ground(tmp_path):
    sc = _scenario(tmp_path, f'[world]\nmalmo = "{SAMPLES / "tricky_arena_1.xml"}"\nmargin = 2\n'
                             f'[task]\ngoal = "found_goal"\n')
    assert (sc.base_world.width, sc.base_world.depth) == (47, 47) and sc.start == (23, 23, 2)
    assert any("margin=2 keeps 2 cell(s)" in w for w in sc.warnings)


@pytest.mark.parametrize("body, key, fragment", [
    ('[world]\nhouse = "household"\nmargin = 2\n[task]\ngoal = "study"\n', "world.margin", "only goes with world.malmo"),
    ('[world]\nhouse = "household"\n[task]\ngoal = "mission"\n', "task.goal", "it needs world.malmo"),
    (f'[world]\nmalmo = "{DATA / "eating_1.xml"}"\n[task]\ngoal = "mission"\n', "task.goal", "no goal voxelhome"),
    (f'[world]\nmalmo = "{DATA / "eating_1.xml"}"\nmargin = -1\n[task]\ngoal = "start"\n', "world.margin", ""),
])
def test_scenario_mission_keys_refuse_what_does_not_fit(tmp_path, body, key, fragment):
    from seapot.scenario import ScenarioError

    with pytest.raises(ScenarioError) as info:
        _scenario(tmp_path, body)
    assert info.value.key == key and fragment in str(info.value)


# -- analytic clipping agrees with listing every block -------------------------------------------------
def _brute_line(a, b):
    """Malmo's DrawLine loop, one step at a time (float32, as Java)."""
    d = np.array([b[k] - a[k] for k in range(3)], dtype=np.float32)
    steps = max(int(np.abs(d).max()), 1)
    d = d / np.float32(steps)
    out, prev = [], tuple(a)
    for i in range(steps + 1):
        p = tuple(int(np.floor(np.float32(a[k]) + np.float32(i) * d[k] + np.float32(0.5))) for k in range(3))
        out.append((p, p[1] != prev[1]))
        if p[0] != prev[0] and p[2] != prev[2]:
            out.append(((p[0], p[1], prev[2]), p[1] != prev[1]))
        prev = p
    return out


def test_clipped_lines_and_spheres_match_every_block_listed():
    from voxelhome.malmo import _Canvas, _Line, _Sphere

    rng = np.random.default_rng(13)
    for _ in range(300):
        a, b = tuple(rng.integers(-12, 13, 3).tolist()), tuple(rng.integers(-12, 13, 3).tolist())
        lo = tuple(rng.integers(-10, 4, 3).tolist())
        hi = tuple(int(v) + int(rng.integers(0, 8)) for v in lo)
        line = _Line("m", "s", a, b)
        every = _brute_line(a, b)
        inside = [(p, s) for p, s in every if all(lo[k] <= p[k] <= hi[k] for k in range(3))]
        pts, steps = line.points(lo, hi)
        assert [(tuple(p), bool(s)) for p, s in zip(pts.tolist(), steps.tolist())] == inside
        at_levels = [p for p, _ in every if lo[1] <= p[1] <= hi[1]]
        box = line.bounds(lo[1], hi[1])
        if not at_levels:
            assert box is None
        else:
            xs, zs = [p[0] for p in at_levels], [p[2] for p in at_levels]
            assert box[0] <= min(xs) and box[1] >= max(xs) and box[2] <= min(zs) and box[3] >= max(zs)
            assert box[1] - box[0] <= max(xs) - min(xs) + 1 and box[3] - box[2] <= max(zs) - min(zs) + 1
    for _ in range(100):
        y0 = int(rng.choice([0, 1, 2, 3, 100, 254]))  # the floor's y: at least 0 (something holds the agent)
        c, r = tuple((rng.integers(-6, 7, 3) + [0, y0, 0]).tolist()), int(rng.integers(0, 7))
        canvas = _Canvas(np.zeros((9, 7, 3), np.int32), -4, -3, y0)
        _Sphere("s", c, r).paint(canvas, {"s": 1})
        want = np.zeros_like(canvas.codes)
        for x, z, k in np.ndindex(*want.shape):
            X, Y, Z = x - 4, y0 + k, z - 3
            want[x, z, k] = (X - c[0]) ** 2 + (Y - c[1]) ** 2 + (Z - c[2]) ** 2 <= r * r and 0 <= Y < 256
        assert np.array_equal(canvas.codes, want)
        column = ["air"] * 256
        _Sphere("s", (c[0], c[1] + 10, c[2]), r).paint_column(column, 1, 2)
        assert column == ["s" if (1 - c[0]) ** 2 + (y - c[1] - 10) ** 2 + (2 - c[2]) ** 2 <= r * r else "air"
                          for y in range(256)]


def test_items_of_a_mob_fun_arena_fall_to_the_floor(tmp_path):
    """Malmo's mob_fun.py builds such an arena: a stone box at y 206..226 hollowed above 207, mob
    spawners along its floor's edges and centre, and 20 apples drawn at y=210."""
    spawner = 'type="mob_spawner" variant="Endermite"'
    apples = "".join(f'<DrawItem x="{x}" y="210" z="{z}" type="apple"/>'
                     for x, z in zip(range(-28, 30, 3), range(-20, 20, 2)))
    draw = (f'<DrawCuboid x1="-31" y1="206" z1="-31" x2="31" y2="226" z2="31" type="stone"/>'
            f'<DrawCuboid x1="-30" y1="207" z1="-30" x2="30" y2="226" z2="30" type="air"/>'
            f'<DrawLine x1="-30" y1="206" z1="-30" x2="30" y2="206" z2="-30" {spawner}/>'
            f'<DrawLine x1="-30" y1="206" z1="-30" x2="-30" y2="206" z2="30" {spawner}/>'
            f'<DrawCuboid x1="-1" y1="206" z1="-1" x2="1" y2="206" z2="1" {spawner}/>' + apples)
    m = _load(_write(tmp_path, _mission(draw, placement='x="0.5" y="207.0" z="0.5"',
                                        server='<FlatWorldGenerator generatorString="3;7,220*1,5*3,2;3;,biome_1"/>')))
    assert m.feet_y == 207 and int((m.world.voxels[:, :, 1] == ID["apple"]).sum()) == 20
    assert "another level" not in _joined(m)
