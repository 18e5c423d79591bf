"""Malmo mission import: the shared sample missions, exact geometry, Draw primitives, errors."""

from __future__ import annotations

import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import voxelhome  # noqa: F401  (registers the environments)
from voxelhome import Actions, MalmoError, VoxelHomeEnv
from voxelhome.blocks import AIR, BY_NAME
from voxelhome.malmo import InventoryItem, MalmoImportWarning, line_points, load_mission, read_inventory

MISSIONS = Path(__file__).resolve().parents[1] / "scenarios" / "malmo"  # copies of the Malmo samples (MIT)
DRAWN = ["cliff_walking_1.xml", "roommaze.xml", "tricky_arena_1.xml", "tutorial_6.xml"]
ID = {name: b.id for name, b in BY_NAME.items()}

needs_samples = pytest.mark.skipif(not MISSIONS.is_dir(), reason=f"no sample missions at {MISSIONS}")


def _load(name: str):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        mission = load_mission(MISSIONS / name)
    return mission, caught


def _cell(env) -> tuple[int, int]:
    return env.cell % env.world.width, env.cell // env.world.width


# -- every sample with a DrawingDecorator ------------------------------------------------------------
@needs_samples
@pytest.mark.parametrize("name", DRAWN)
def test_sample_loads_with_its_warnings_issued(name):
    mission, caught = _load(name)
    assert mission.world.width >= 1 and mission.world.depth >= 1 and mission.world.height == 3
    assert [str(w.message) for w in caught if w.category is MalmoImportWarning] == list(mission.warnings)
    assert all(m.startswith(f"{name}: ") for m in mission.warnings)
    assert len(set(mission.warnings)) == len(mission.warnings)  # one warning per kind
    x, y, h = mission.start
    assert not mission.world.is_blocked(x, y) and 0 <= h < 4
    assert mission.world.landmarks["start"] == (x, y)


@needs_samples
@pytest.mark.parametrize("name", DRAWN)
def test_agent_can_move_from_the_start(name):
    mission, _ = _load(name)
    world = mission.world
    free = [tuple(c) for c in world.free_cells().tolist() if tuple(c) != mission.start[:2]]
    world.landmarks["probe"] = free[-1]
    env = VoxelHomeEnv(house=world, task={"kind": "navigate", "goal": "probe"}, start=mission.start, slip=0.0)
    moved = set()
    for turns in range(4):
        env.reset(seed=0)
        assert _cell(env) == mission.start[:2] and env.heading == mission.start[2]
        for _ in range(turns):
            env.step(Actions.TURN_RIGHT)
        env.step(Actions.FORWARD)
        moved.add(_cell(env))
    assert moved - {mission.start[:2]}, "no heading lets the agent leave its start cell"
    assert world.reachable(mission.start[:2]).sum() > 1


# -- exact geometry, checked by hand against the XML ---------------------------------------------------
@needs_samples
def test_tutorial_6_geometry():
    m, _ = _load("tutorial_6.xml")
    w = m.world
    # Drawn at Malmo y 45..47: lava x -2..7 z -2..13, sandstone x 1..3 z 1..17; air carved at 46..50
    # only to z 13, so the sandstone beyond lies in the flat world's stone (y 1..220).
    assert (w.width, w.depth) == (10, 20) and m.origin == (-2, -2) and m.feet_y == 46
    assert m.start == (6, 3, 2)  # Malmo (4.5, 46, 1.5), yaw 0: south
    assert m.to_malmo(6, 3) == (4, 1) and m.from_malmo(4.5, 1.5) == (6, 3)
    floor = w.voxels[:, :, 0]
    assert (floor[3:6, 3:20] == ID["sandstone"]).all()  # Malmo x 1..3, z 1..17
    assert floor[6, 3] == ID["cobblestone"] and floor[6, 9] == ID["lapis_block"]
    lava = np.zeros((10, 16), bool)
    lava[:, :] = True
    lava[3:6, 3:] = False
    lava[6, 3] = lava[6, 9] = False
    assert ((floor[:, :16] == ID["lava"]) == lava).all()
    assert (floor[:, 16:][np.r_[0:3, 6:10]] == ID["stone"]).all()
    assert not w.blocked[:, :16].any() and w.blocked[:, 16:].all()
    assert (w.voxels[:, :16, 1:] == AIR).all() and (w.voxels[:, 16:, 1:] == ID["stone"]).all()
    assert w.landmarks == {"start": (6, 3), "cobblestone": (6, 3), "lapis_block": (6, 9)}
    assert m.summary == "Cliff walking mission based on Sutton and Barto."
    assert m.inventory == ()
    assert m.warnings == ()  # lava is modelled: a hazard, not a warning
    assert (w.hazard[:, :16] == lava).all() and lava.sum() == 119


@needs_samples
def test_cliff_walking_geometry_and_item():
    m, _ = _load("cliff_walking_1.xml")
    w = m.world
    assert (w.width, w.depth) == (10, 21) and m.origin == (-2, -2) and m.start == (6, 3, 2)
    assert not w.blocked.any()  # air carved over the whole lava floor
    assert w.voxels[6, 14, 0] == ID["lapis_block"] and w.voxels[6, 14, 1] == ID["diamond"]
    assert w.landmarks["lapis_block"] == w.landmarks["diamond"] == (6, 14)
    assert (w.voxels[3:6, 3:15, 0] == ID["sandstone"]).all()


@needs_samples
def test_roommaze_geometry():
    m, _ = _load("roommaze.xml")
    w = m.world
    assert (w.width, w.depth) == (7, 8) and m.origin == (-1, -2) and m.feet_y == 4
    assert m.start == (5, 1, 2)  # Malmo (4.5, 4, -0.5): block (4, -1), in a niche opening south
    room = w.reachable(m.start[:2])
    expected = np.zeros_like(room)
    expected[2:6, 2:6] = True  # the 4 x 4 room, Malmo x 1..4, z 0..3
    expected[5, 1] = expected[2, 6] = True  # the start niche and the gold alcove
    assert (room == expected).all()
    assert w.landmarks["gold_block"] == (2, 6) and w.voxels[2, 6, 0] == ID["gold_block"]
    assert w.voxels[0, 1, 1] == ID["diamond_block"] and w.voxels[1, 2, 1] == ID["cobblestone"]
    assert (w.voxels[:, :, 2][w.blocked] != AIR).all()  # walls reach head height (glass roof is above)


@needs_samples
def test_only_south_leaves_the_roommaze_niche():
    m, _ = _load("roommaze.xml")
    env = VoxelHomeEnv(house=m.world, task={"kind": "navigate", "goal": "gold_block"}, start=m.start, slip=0.0)
    for turns, cell in ((0, (5, 2)), (1, (5, 1)), (2, (5, 1)), (3, (5, 1))):  # south, west, north, east
        env.reset(seed=1)
        for _ in range(turns):
            env.step(Actions.TURN_RIGHT)
        env.step(Actions.FORWARD)
        assert _cell(env) == cell


@needs_samples
def test_tricky_arena():
    m, _ = _load("tricky_arena_1.xml")
    w = m.world
    assert (w.width, w.depth) == (43, 43) and m.origin == (-21, -21) and m.start == (21, 21, 2)
    assert not w.blocked.any()
    rim = np.ones((43, 43), bool)
    rim[1:-1, 1:-1] = False
    assert (w.voxels[:, :, 0][rim] == ID["glass"]).all()  # stained_glass (PINK)
    floor = w.voxels[:, :, 0]
    assert floor[m.from_malmo(8, 10)] == ID["lava"] and floor[m.from_malmo(-5, 19)] == ID["water"]
    assert floor[m.from_malmo(-7, 12)] == ID["unknown"]  # redstone_block
    (unknown,) = [x for x in m.warnings if "does not have" in x]
    assert "obsidian" in unknown and "redstone_block" in unknown
    (hazard,) = [x for x in m.warnings if "not modelled" in x]
    assert "water" in hazard and "lava" not in hazard
    assert w.hazard[m.from_malmo(8, 10)] and not w.hazard[m.from_malmo(-5, 19)]
    # lava, water, obsidian, redstone each cover many cells: no markers; the mission's goal is a landmark
    assert list(w.landmarks) == ["start", "found_goal"]


@needs_samples
def test_gymnasium_make_with_malmo_walks_to_the_lapis_marker():
    path = MISSIONS / "cliff_walking_1.xml"
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MalmoImportWarning)
        env = gym.make("voxelhome/House-v0", malmo=path, task={"kind": "navigate", "goal": "lapis_block"}, slip=0.0)
    obs, _ = env.reset(seed=0)
    assert tuple(obs["cell"]) == (6, 3) and obs["heading"] == 2
    # Lava on both sides: west onto the sandstone, south along it, east onto the lapis marker.
    plan = [Actions.TURN_RIGHT, Actions.FORWARD, Actions.TURN_LEFT] + [Actions.FORWARD] * 11 \
        + [Actions.TURN_LEFT, Actions.FORWARD]
    for i, a in enumerate(plan):
        obs, reward, terminated, truncated, info = env.step(a)
        assert terminated == (i == len(plan) - 1)
    assert tuple(obs["cell"]) == (6, 14) and reward > 0 and info["success"]
    # Straight south from the start is the cliff: lava, the episode ends, no success.
    env.reset(seed=0)
    obs, reward, terminated, _, info = env.step(Actions.FORWARD)
    assert terminated and reward == -100.0 and info["hazard"] and "success" not in info


# -- the sample without a DrawingDecorator ------------------------------------------------------------
@needs_samples
def test_inventory_handlers_has_no_drawing_decorator():
    with pytest.raises(MalmoError, match=r"inventory_handlers\.xml: no DrawingDecorator"):
        load_mission(MISSIONS / "inventory_handlers.xml")


@needs_samples
def test_read_inventory_without_a_drawing():
    items = read_inventory(MISSIONS / "inventory_handlers.xml")
    assert items == (
        InventoryItem(0, "crafting_table", 1),
        InventoryItem(1, "furnace", 1),
        InventoryItem(2, "log", 4),
        InventoryItem(3, "coal", 8),
        InventoryItem(4, "iron_ore", 8),
    )


# -- Draw primitives and warnings, on a mission written here -----------------------------------------
SYNTHETIC = """<?xml version="1.0" encoding="UTF-8" ?>
<Mission xmlns="http://ProjectMalmo.microsoft.com">
  <About><Summary> A test arena </Summary></About>
  <ServerSection><ServerHandlers>
    <FlatWorldGenerator/>
    <DrawingDecorator>
      <DrawCuboid x1="6" y1="3" z1="6" x2="0" y2="3" z2="0" type="stone"/>
      <DrawLine x1="0" y1="4" z1="0" x2="3" y2="4" z2="2" type="glass"/>
      <DrawSphere x="5" y="5" z="5" radius="1" type="gold_block"/>
      <DrawBlock x="6" y="4" z="0" type="planks"/>
      <DrawBlock x="6" y="4" z="1" type="torch"/>
      <DrawBlock x="3" y="4" z="4" type="diamond_block"/>
      <DrawItem x="2" y="4" z="5" type="apple"/>
      <DrawItem x="3" y="4" z="5" type="iron_sword"/>
      <DrawEntity x="1.5" y="4" z="1.5" type="Pig"/>
      <DrawEntity x="2.5" y="4" z="1.5" type="Cow"/>
      <DrawRainbow x="1" y="4" z="1"/>
    </DrawingDecorator>
  </ServerHandlers></ServerSection>
  <AgentSection mode="Survival">
    <Name>Test</Name>
    <AgentStart>
      <Placement x="0.5" y="4" z="6.5" yaw="{yaw}"/>
      <Inventory>
        <InventoryObject slot="0" type="diamond_pickaxe"/>
        <InventoryObject slot="3" type="apple" quantity="5"/>
      </Inventory>
    </AgentStart>
    <AgentHandlers><DiscreteMovementCommands/></AgentHandlers>
  </AgentSection>
</Mission>
"""


def _write(tmp_path: Path, text: str, name: str = "mission.xml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_draw_primitives(tmp_path):
    with pytest.warns(MalmoImportWarning):
        m = load_mission(_write(tmp_path, SYNTHETIC.replace("{yaw}", "0")))
    w = m.world
    # The default flat world's grass is at y 3; the stone floor drawn there sets the extent.
    assert (w.width, w.depth) == (7, 7) and m.origin == (0, 0) and m.start == (0, 6, 2)
    assert (w.voxels[:, :, 0] == ID["stone"]).all()
    line = {(0, 0), (1, 1), (1, 0), (2, 1), (3, 2), (3, 1)}
    sphere = {(5, 5), (4, 5), (6, 5), (5, 4), (5, 6)}  # centre at head level: a cross
    assert {c for c in line if w.voxels[c[0], c[1], 1] == ID["glass"]} == line
    assert w.voxels[5, 5, 1] == ID["gold_block"] and all(w.voxels[x, y, 2] == ID["gold_block"] for x, y in sphere)
    assert w.voxels[6, 0, 1] == ID["unknown"]  # a planks block at feet level is a wall in Malmo
    assert w.voxels[6, 1, 1] == AIR  # a torch does not block
    assert w.voxels[2, 5, 1] == ID["apple"] and w.voxels[3, 5, 1] == AIR
    blocked = {tuple(c) for c in np.argwhere(w.blocked).tolist()}
    assert blocked == line | sphere | {(6, 0), (3, 4)}
    assert w.landmarks["apple"] == (2, 5)
    assert w.landmarks["diamond_block"] == (3, 3)  # a blocking marker: its first free neighbour
    assert m.inventory == ((0, "diamond_pickaxe", 1), (3, "apple", 5))
    assert m.summary == "A test arena"


def test_unsupported_parts_warn_once_each(tmp_path):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        m = load_mission(_write(tmp_path, SYNTHETIC.replace("{yaw}", "0")))
    assert len(caught) == len(m.warnings)
    text = "\n".join(m.warnings)
    assert "2 <DrawEntity> element(s) skipped" in text
    assert "1 <DrawRainbow> element(s) skipped" in text
    assert "iron_sword" in text and "torch" in text and "planks" in text
    assert "hazards" not in text  # a stone floor everywhere, nothing to fall from


def test_line_points_follow_malmo():
    pts, steps = line_points((0, 4, 0), (3, 4, 2))
    assert [tuple(p) for p in pts.tolist()] == [(0, 4, 0), (1, 4, 1), (1, 4, 0), (2, 4, 1), (3, 4, 2), (3, 4, 1)]
    assert not steps.any()
    pts, steps = line_points((0, 4, 0), (0, 5, 2))  # rounds half up: the rise comes at the middle
    assert [tuple(p) for p in pts.tolist()] == [(0, 4, 0), (0, 5, 1), (0, 5, 2)]
    assert steps.tolist() == [False, True, False]
    pts, _ = line_points((2, 2, 2), (2, 2, 2))
    assert [tuple(p) for p in pts.tolist()] == [(2, 2, 2), (2, 2, 2)]


@pytest.mark.parametrize(
    "yaw, heading, rounded",
    [("0", 2, False), ("90", 3, False), ("180", 0, False), ("270", 1, False), ("360", 2, False), ("30", 2, True),
     ("300", 1, True)],
)
def test_yaw_to_heading(tmp_path, yaw, heading, rounded):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MalmoImportWarning)
        m = load_mission(_write(tmp_path, SYNTHETIC.replace("{yaw}", yaw)))
    assert m.start[2] == heading
    assert any("yaw" in x for x in m.warnings) == rounded


def test_no_generator_and_no_floor_warn(tmp_path):
    text = SYNTHETIC.replace("<FlatWorldGenerator/>", "").replace('type="stone"', 'type="air"').replace("{yaw}", "0")
    floor = '<DrawBlock x="0" y="3" z="6" type="stone"/>'  # only under the agent: elsewhere it would fall
    text = text.replace("</DrawingDecorator>", floor + "</DrawingDecorator>")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MalmoImportWarning)
        m = load_mission(_write(tmp_path, text))
    joined = "\n".join(m.warnings)
    assert "no world generator: not modelled" in joined
    assert "no floor" in joined
    assert not m.world.is_blocked(*m.start[:2]) and m.feet_y == 4


# -- errors -------------------------------------------------------------------------------------------
def test_missing_file(tmp_path):
    with pytest.raises(MalmoError, match="nope.xml: no such Malmo mission file"):
        load_mission(tmp_path / "nope.xml")


@pytest.mark.parametrize(
    "text, message",
    [
        ("this is not xml <", "not a readable XML file"),
        ("<House/>", "root element is <House>, not a Malmo <Mission>"),
        (SYNTHETIC.replace('<Placement x="0.5" y="4" z="6.5" yaw="{yaw}"/>', ""), "no AgentSection/AgentStart/Plac"),
        (SYNTHETIC.replace('x="0.5" y="4"', 'y="4"'), r"<Placement> has no 'x' attribute"),
        (SYNTHETIC.replace('x2="3" y2="4"', 'x2="three" y2="4"'), r"<DrawLine> #2 of DrawingDecorator 1: x2='three'"),
        (SYNTHETIC.replace('radius="1"', 'radius="1.5"'), r"<DrawSphere> #3 .*radius='1.5' is not an integer"),
        (SYNTHETIC.replace('z="6.5" yaw', 'z="0.5" yaw'), r"starts with its feet inside a solid block \(glass\)"),
        (SYNTHETIC.replace('type="torch"', ""), r"<DrawBlock> #5 of DrawingDecorator 1 has no 'type'"),
    ],
)
def test_broken_files_name_the_file_and_the_problem(tmp_path, text, message):
    path = _write(tmp_path, text.replace("{yaw}", "0"), "broken.xml")
    with pytest.raises(MalmoError, match=message) as info:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", MalmoImportWarning)
            load_mission(path)
    assert "broken.xml" in str(info.value)


def test_no_importer_module_is_over_350_lines():
    """voxelhome/malmo/ stays split by concept (docs/malmo.md, Code layout): no module grows back."""
    import ast

    import voxelhome.malmo

    package = Path(voxelhome.malmo.__file__).parent
    modules = sorted(package.glob("*.py"))
    assert len(modules) >= 10
    for module in modules:
        text = module.read_text()
        assert len(text.splitlines()) <= 350, f"{module.name}: {len(text.splitlines())} lines"
        assert ast.get_docstring(ast.parse(text)), f"{module.name}: no module docstring"


def test_the_package_keeps_the_single_module_names():
    import voxelhome.malmo as malmo

    assert malmo.__all__ == ["BLOCK_NAMES", "ITEM_NAMES", "MAX_SIDE", "InventoryItem", "MalmoImportWarning",
                             "Mission", "MissionEnd", "line_points", "load_mission", "read_inventory"]
    for name in [*malmo.__all__, "MAX_MISSION_BYTES", "MAX_ELEMENTS", "WORLD_LIMIT", "BUILD_HEIGHT",
                 "MAX_MAZE_CELLS", "MARKER_MAX_CELLS", "DEFAULT_FLAT", "UNMODELLED_HAZARDS", "MAX_INT_CHARS",
                 "MAX_DECIMAL_CHARS", "_reachable", "_Canvas", "_Line", "_Sphere"]:
        assert hasattr(malmo, name), name


def test_max_side_set_on_the_package_is_the_limit(monkeypatch):
    import voxelhome.malmo as malmo

    monkeypatch.setattr(malmo, "MAX_SIDE", 5)  # benchmarks/malmo_floor.py raises it this way
    with pytest.raises(MalmoError, match="up to 5 per side"):
        malmo.load_mission(MISSIONS / "cliff_walking_1.xml")
    with pytest.raises(MalmoError, match=r"0\.\.5"):
        malmo.load_mission(MISSIONS / "cliff_walking_1.xml", margin=6)
