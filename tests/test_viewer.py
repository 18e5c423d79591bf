"""The viewer's parts that need no browser: mesh, raycast, scene layers from events, app, CLI."""

from __future__ import annotations

import io
import json
import socket
import struct
from pathlib import Path

import numpy as np
import pytest

import voxelhome
from seapot import cli
from seapot.events import ChangeDetected, EventBus, LocalPolicySolved, PolicyComposed, StepTaken, SubspaceExtracted
from seapot.exceptions import ConfigError
from voxelhome.blocks import COLORS, FLOOR, OBSTACLE, WALL
from voxelhome.errors import WorldEditError
from voxelhome.world import FEET
from web import mesh as vmesh
from web.app import PortInUseError, ViewerApp, check_port_free, free_port
from web.raycast import raycast
from web.scenarios import ViewerScenario, resolve_scenario

# -- mesh -----------------------------------------------------------------------------------


def _grid(shape=(3, 3, 3)) -> np.ndarray:
    return np.zeros(shape, np.uint8)


def test_single_block_has_six_faces_twelve_triangles():
    v = _grid()
    v[1, 1, 1] = WALL
    m = vmesh.build_mesh(v)
    assert m.n_quads == 6 and m.n_triangles == 12
    assert len(m.vertices) == 24  # four unshared corners per face
    assert sorted(m.face_dirs.tolist()) == [0, 1, 2, 3, 4, 5]


def test_floor_underside_is_left_out_unless_asked():
    v = _grid()
    v[1, 1, 0] = FLOOR
    assert vmesh.build_mesh(v).n_quads == 5
    assert vmesh.build_mesh(v, bottom=True).n_quads == 6


def test_adjacent_blocks_share_no_internal_faces():
    v = _grid((4, 3, 3))
    v[1, 1, 1] = v[2, 1, 1] = WALL
    m = vmesh.build_mesh(v)
    assert m.n_quads == 10
    # No face looks into a solid voxel.
    step = np.array([[1, 0, 0], [-1, 0, 0], [0, -1, 0], [0, 1, 0], [0, 0, 1], [0, 0, -1]])
    beyond = m.face_voxels + step[m.face_dirs]
    inside = np.all((beyond >= 0) & (beyond < np.array(v.shape)), axis=1)
    assert not (v[tuple(beyond[inside].T)] != 0).any()


def test_triangles_wind_counter_clockwise_outwards_and_sit_on_their_voxel():
    v = voxelhome.get_house("household").build().voxels
    m = vmesh.build_mesh(v)
    tri = m.vertices[m.faces.astype(np.int64)]
    cross = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    assert np.allclose(cross, m.normals)
    # Every quad's centre lies on the surface of its voxel's cube, on the side of its normal.
    centre = m.vertices.reshape(-1, 4, 3).mean(axis=1)
    x, y, z = m.face_voxels.T
    cube_centre = np.stack([x + 0.5, -y - 0.5, z + 0.5], axis=1)
    normal = m.normals[::2]
    assert np.allclose(centre - cube_centre, 0.5 * normal)


def test_face_colours_are_block_colours_with_fixed_face_shading():
    v = _grid()
    v[1, 1, 1] = OBSTACLE
    m = vmesh.build_mesh(v, jitter=0.0)
    quad_colors = m.colors.reshape(-1, 4, 3)
    assert (quad_colors == quad_colors[:, :1]).all()  # one flat colour per face
    top = quad_colors[m.face_dirs == 4][0, 0]
    assert top.tolist() == COLORS[OBSTACLE].tolist()
    side = quad_colors[m.face_dirs == 0][0, 0]
    expected = (COLORS[OBSTACLE] * vmesh.FACE_SHADE[0]).astype(np.uint8)
    assert side.tolist() == expected.tolist()


def test_jitter_varies_blocks_but_stays_small():
    v = voxelhome.get_house("household").build().voxels
    m = vmesh.build_mesh(v)
    tops = m.colors.reshape(-1, 4, 3)[:, 0][(m.face_dirs == 4) & (v[tuple(m.face_voxels.T)] == FLOOR)]
    assert len(np.unique(tops, axis=0)) > 5
    rel = tops.astype(float) / COLORS[FLOOR]
    assert rel.min() > 1 - 1.5 * vmesh.JITTER and rel.max() < 1 + 1.5 * vmesh.JITTER


def test_glb_is_valid_unlit_and_round_trips_through_trimesh():
    import trimesh

    m = vmesh.build_mesh(voxelhome.get_house("taxi").build().voxels)
    glb = vmesh.to_glb(m)
    magic, version, total = struct.unpack("<4sII", glb[:12])
    assert (magic, version, total) == (b"glTF", 2, len(glb))
    n = struct.unpack("<I", glb[12:16])[0]
    doc = json.loads(glb[20 : 20 + n])
    assert "KHR_materials_unlit" in doc["materials"][0]["extensions"]
    assert doc["materials"][0]["pbrMetallicRoughness"]["metallicFactor"] == 0.0
    scene = trimesh.load(io.BytesIO(glb), file_type="glb", process=False)
    (geom,) = scene.geometry.values()
    assert len(geom.faces) == m.n_triangles
    assert np.allclose(np.sort(geom.vertices, axis=0), np.sort(m.vertices, axis=0))


# -- raycast --------------------------------------------------------------------------------


def _house_voxels():
    return voxelhome.get_house("household").build().voxels


def test_ray_straight_down_hits_the_floor_cell_top_face():
    v = _house_voxels()
    hit = raycast(v, (3.5, -6.5, 20.0), (0.0, 0.0, -1.0))
    assert (hit.x, hit.y, hit.z, hit.normal) == (3, 6, 0, (0, 0, 1))
    assert hit.adjacent() == (3, 6, FEET)


def test_ray_onto_a_wall_top_and_side():
    v = _house_voxels()
    top = raycast(v, (4.5, -0.5, 20.0), (0.0, 0.0, -1.0))  # x = 4 is the wall in row 0
    assert (top.x, top.y, top.z, top.normal) == (4, 0, 2, (0, 0, 1))
    side = raycast(v, (0.5, -1.5, 1.5), (1.0, 0.0, 0.0))  # walking east in row 1 at feet level
    assert (side.x, side.y, side.z, side.normal) == (4, 1, 1, (-1, 0, 0))
    assert side.adjacent() == (3, 1, 1)


def test_ray_that_misses_the_house():
    v = _house_voxels()
    assert raycast(v, (50.0, 50.0, 5.0), (0.0, 0.0, -1.0)) is None
    assert raycast(v, (3.5, -3.5, 20.0), (0.0, 0.0, 1.0)) is None  # pointing away


def test_raycast_agrees_with_dense_sampling_along_random_rays():
    v = _house_voxels()
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(300):
        origin = np.array([rng.uniform(-5, 15), rng.uniform(-15, 5), rng.uniform(4, 15)])
        target = np.array([rng.uniform(0, 10), rng.uniform(-10, 0), rng.uniform(0, 3)])
        d = target - origin
        hit = raycast(v, origin, d)
        # Dense sampling: the first sample inside a solid voxel.
        ts = np.linspace(0, 3, 30001)
        pts = origin + ts[:, None] * d
        vox = np.floor(pts * np.array([1, -1, 1])).astype(int)
        ok = np.all((vox >= 0) & (vox < np.array(v.shape)), axis=1)
        solid = np.zeros(len(ts), bool)
        solid[ok] = v[tuple(vox[ok].T)] != 0
        first = np.flatnonzero(solid)
        if not first.size:
            assert hit is None
            continue
        expected = tuple(vox[first[0]])
        if hit is None or (hit.x, hit.y, hit.z) != expected:
            # Only a ray grazing a voxel edge may disagree with a finite sampling.
            assert hit is not None and np.abs(np.array([hit.x, hit.y, hit.z]) - expected).max() <= 1
            continue
        checked += 1
    assert checked > 250


# -- methods ---------------------------------------------------------------------------------


def test_every_registered_method_starts_in_the_viewer_and_gets_only_its_slider_params():
    from seapot.events import EventBus
    from web.methods import method_names

    scenario = resolve_scenario("voxelhome/TaxiNav-v0")
    assert {"seapot", "source", "rmax"} <= set(method_names())
    sliders = {"n": 4, "active_epsilon": 0.05}
    for name in method_names():
        agent = scenario.start(name, sliders, EventBus()).agent
        assert hasattr(agent, "act") and hasattr(agent, "observe")
    seapot = scenario.start("seapot", sliders, EventBus()).agent
    assert seapot.config.n == 4 and seapot.config.active_epsilon == 0.05
    # The sliders' active_epsilon is SEAPoT's; a baseline keeps its own epsilon-greedy rate.
    assert scenario.start("ppr", {"n": 4, "active_epsilon": 0.0}, EventBus()).agent.config.epsilon == 0.1
    with pytest.raises(ConfigError, match="unknown method"):
        scenario.start("nope", {}, EventBus())
    with pytest.raises(ConfigError):  # a real parameter typo still fails
        scenario.start("seapot", {"nn": 3}, EventBus())


# -- scene layers from events --------------------------------------------------------------------


@pytest.fixture()
def scene_setup():
    import gymnasium as gym
    import viser

    from web.scene import HouseScene

    port = free_port()
    server = viser.ViserServer(host="127.0.0.1", port=port, verbose=False)
    env = gym.make("voxelhome/House-v0", house="household", task={"kind": "navigate", "goal": "bedroom"},
                   start=(1, 8, 0), disable_env_checker=True)
    env.reset(seed=0)
    bus = EventBus()
    scene = HouseScene(server)
    scene.bind(env, bus, None)
    yield scene, env.unwrapped, bus
    scene.unbind()
    server.stop()


def test_subspace_event_draws_closure_and_frontier_cells(scene_setup):
    scene, env, bus = scene_setup
    closure = [env.encode(2 * 10 + 6, h, 0, 0) for h in range(4)] + [env.encode(2 * 10 + 5, 0, 0, 0)]
    frontier = [env.encode(1 * 10 + 6, 3, 0, 0), env.encode(3 * 10 + 6, 1, 0, 0)]
    bus.emit(ChangeDetected(0, 5, closure[0], 0.93, "bocpd"))
    bus.emit(SubspaceExtracted(0, 5, 1, closure[0], 2, tuple(closure), tuple(frontier), tuple(frontier), (1.0, 3.0)))
    names = scene.node_names()
    assert {"/seapot/change", "/seapot/closure", "/seapot/frontier"} <= set(names)
    closure_cells = scene.drawn["/seapot/closure"]["cells"]
    assert sorted(map(tuple, closure_cells.tolist())) == [(5, 2), (6, 2)]  # cells of the closure states, each once
    frontier = scene.drawn["/seapot/frontier"]
    assert sorted(map(tuple, frontier["cells"].tolist())) == [(6, 1), (6, 3)]
    greens = frontier["colors"].astype(int)
    assert (greens[:, 1] > greens[:, 0]).all() and (greens[:, 1] > greens[:, 2]).all()
    # The higher-potential goal, (6, 3) facing east, is the brighter green.
    east = int(np.flatnonzero(frontier["headings"] == 1)[0])
    assert greens[east, 1] > greens[1 - east, 1]
    change = scene._handles["/seapot/change"]
    assert np.allclose(np.asarray(change.position)[:2], (6.5, -2.5))
    assert scene.drawn["/seapot/change"]["headings"].tolist() == [0]
    # Seen over the walls: a red post at the change and the closure's outline, both above the house.
    top = np.flatnonzero((env.world.voxels != 0).any(axis=(0, 1))).max() + 1
    assert scene.drawn["/seapot/change_beacon"]["top"] > top
    assert scene.drawn["/seapot/change_beacon"]["cells"].tolist() == [[6, 2]]
    outline = scene.drawn["/seapot/closure_outline"]["segments"]
    assert (outline[:, :, 2] > top).all() and len(outline) == 6  # the two cells' outer edges


def test_local_policy_arrows_show_only_while_in_use(scene_setup):
    scene, env, bus = scene_setup
    s = env.encode(2 * 10 + 6, 0, 0, 0)
    bus.emit(SubspaceExtracted(0, 5, 1, s, 1, (s,), (), (), ()))
    bus.emit(LocalPolicySolved(0, 9, 1, s, 4, ((s, 0),)))
    assert "/seapot/local_policy" not in scene.node_names()
    bus.emit(PolicyComposed(0, 9, 1, (s,)))
    assert "/seapot/local_policy" in scene.node_names()
    bus.emit(StepTaken(0, 10, s, 0, s, -1.0, "source"))
    assert "/seapot/local_policy" not in scene.node_names()
    bus.emit(StepTaken(0, 11, s, 0, s, -1.0, "local"))
    assert "/seapot/local_policy" in scene.node_names()


def test_step_events_move_the_agent_and_grow_the_trail(scene_setup):
    scene, env, bus = scene_setup
    a, b = env.encode(8 * 10 + 1, 0, 0, 0), env.encode(7 * 10 + 1, 0, 0, 0)
    bus.emit(StepTaken(0, 0, a, 0, a, -1.0))
    bus.emit(StepTaken(0, 1, a, 0, b, -1.0))
    scene.flush()
    assert np.allclose(np.asarray(scene._handles["/agent"].position), (1.5, -7.5, 1.0))
    assert "/trail" in scene.node_names()


def test_world_edit_rebuilds_the_house_mesh(scene_setup):
    scene, env, bus = scene_setup
    before = scene.mesh_builds
    tris = scene.last_mesh_triangles
    env.world.place(6, 6, "obstacle")
    assert scene.mesh_builds == before + 1
    assert scene.last_mesh_triangles > tris


def test_landmarks_on_one_cell_share_one_label():
    import warnings

    import gymnasium as gym
    import viser

    from voxelhome.malmo import MalmoImportWarning
    from web.scene import HouseScene

    server = viser.ViserServer(host="127.0.0.1", port=free_port(), verbose=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", MalmoImportWarning)
        mission = Path(__file__).resolve().parents[1] / "scenarios" / "malmo" / "cliff_walking_1.xml"
        env = gym.make("voxelhome/House-v0", malmo=str(mission),
                       task={"kind": "navigate", "goal": "lapis_block"}, disable_env_checker=True)
    env.reset(seed=0)
    scene = HouseScene(server)
    try:
        scene.bind(env, EventBus(), None)
        labels = [n for n in scene.node_names() if n.startswith("/landmarks/") and n.endswith("/label")]
        assert sorted(labels) == ["/landmarks/lapis_block/label", "/landmarks/start/label"]
        assert scene._handles["/landmarks/start/label"].text == "start / cobblestone"
        assert scene._handles["/landmarks/lapis_block/label"].text == "lapis block / diamond"
    finally:
        scene.unbind()
        server.stop()


def test_unknown_layer_is_refused(scene_setup):
    scene, _, _ = scene_setup
    with pytest.raises(AttributeError):
        scene.set_toggles(nonsense=True)
    scene.set_toggles(source_policy=True, value=True)  # no agent: nothing to draw, no error


# -- the app, without a browser ------------------------------------------------------------------


def test_app_edits_from_a_ray_and_refuses_bad_edits():
    with ViewerApp(resolve_scenario("household-nav"), shadows=False, playing=False) as app:
        app.start(port=0)
        x, y = app.cell_ahead()
        app.edit_from_ray((x + 0.5, -y - 0.5, 30.0), (0.0, 0.0, -1.0))
        world = app.env.unwrapped.world
        assert world.voxels[x, y, FEET] == OBSTACLE and world.is_blocked(x, y)
        with pytest.raises(WorldEditError):  # the top of the new obstacle: already blocked
            app.edit_from_ray((x + 0.5, -y - 0.5, 30.0), (0.0, 0.0, -1.0))
        ax, ay, _ = app.agent_pose()
        with pytest.raises(WorldEditError):  # on the agent
            app.edit_from_ray((ax + 0.5, -ay - 0.5, 30.0), (0.0, 0.0, -1.0))
        app.edit_from_ray((x + 0.5, -y - 0.5, 30.0), (0.0, 0.0, -1.0), remove=True)
        assert not world.is_blocked(x, y)
        app.step(5)
        assert app.snapshot()["total_steps"] == 5


def test_app_restart_keeps_the_edits_clearing_them_gives_a_pristine_world_and_unknown_methods_are_refused():
    with ViewerApp(resolve_scenario("household-nav"), shadows=False, playing=False) as app:
        app.start(port=0)
        app.place_obstacle(6, 6)
        app.restart()
        assert app.env.unwrapped.world.is_blocked(6, 6)  # a new run, the visitor's house
        assert app.readout.log[-1].text == "kept your 1 edit in the new run"
        assert app.keeper.clear().startswith("cleared your 1 edits")
        assert not app.env.unwrapped.world.is_blocked(6, 6)
        app.restart()
        assert not app.env.unwrapped.world.is_blocked(6, 6)
        with pytest.raises(ConfigError, match="unknown method"):
            app.restart(method="no-such-method")


class _ProbeAgent:
    """A fixed-action agent that also reports a change probability per state."""

    name, mode = "probe", "source"

    def __init__(self):
        self.asked = []

    def begin_episode(self, state, features, episode):
        pass

    def act(self, state):
        return 1  # turn left: four headings, forever

    def observe(self, *args):
        pass

    def change_probability(self, state):
        self.asked.append(state)
        return 0.25


def test_an_injected_factory_makes_the_agent_and_its_change_probability_is_plotted():
    made = []

    def factory(env, method, params):
        made.append((method, dict(params)))
        return _ProbeAgent()

    with ViewerApp(resolve_scenario("household-nav", method="probe"), agent_factory=factory, shadows=False,
                   playing=False) as app:
        app.start(port=0)
        app.step(12)  # turning on the spot (a turn slips 20% of the time): the four states come back
        assert made[0][0] == "probe" and made[0][1]["n"] == 3
        state = app.driver.state
        series = list(app.record.history[state])
        assert len(series) >= 2 and [v for v, _, _ in series] == list(range(len(series)))
        assert all(p == 0.25 for _, _, p in series)
        readings = [r for _, r, _ in series[1:]]
        assert all(np.isfinite(readings))  # the distance sensor's readings in that state
        assert app.watched_state() == state


def test_port_taken_is_an_error_not_a_silent_move(capsys):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        with pytest.raises(PortInUseError, match=str(port)):
            check_port_free("127.0.0.1", port)
        assert cli.main(["serve", "--port", str(port), "--paused"]) == 2
        err = capsys.readouterr().err
        assert f"port {port}" in err and "taken" in err and "Traceback" not in err
    check_port_free("127.0.0.1", port)  # free again once the listener is gone


def test_serve_refuses_an_unknown_method_before_starting(capsys):
    assert cli.main(["serve", "--method", "seapt", "--port", "0"]) == 2
    err = capsys.readouterr().err
    assert "unknown method 'seapt'" in err and "seapot" in err and "Traceback" not in err


@pytest.mark.parametrize("port", ["99999", "-1", "http"])
def test_a_port_that_is_not_one_is_a_usage_error(port, capsys):
    with pytest.raises(SystemExit) as exc:
        cli.main(["serve", "--port", port])
    assert exc.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert err == f"seapot serve: error: argument --port: {port!r} is not a port (0..65535; 0 picks a free one)"


def test_server_stops_cleanly_and_frees_its_port():
    app = ViewerApp(resolve_scenario("taxi"), shadows=False, playing=True, speed=200)
    url = app.start(port=0)
    port = app.port
    assert url.endswith(f":{port}")
    app.close()
    check_port_free("127.0.0.1", port)
    assert not app.runner.thread.is_alive()
    app.close()  # idempotent


SCENARIO_TEXT = """
title = "viewer: a target obstacle and a scripted one"
[world]
house = "household"
[task]
goal = "bedroom"
start = [0, 9, "north"]
[target]
add = [0, 6]
[[events]]
episode = 0
step = 3
add = [6, 6]
[agent]
method = "seapot"
n = 2
"""


def test_a_scenario_file_runs_its_target_world_source_and_scripted_edits(tmp_path):
    path = tmp_path / "viewer.toml"
    path.write_text(SCENARIO_TEXT)
    scenario = resolve_scenario(str(path))
    assert scenario.method == "seapot" and scenario.params["n"] == 2
    with ViewerApp(scenario, shadows=False, playing=False) as app:
        app.start(port=0)
        world = app.env.unwrapped.world
        assert world.is_blocked(0, 6)  # the target world, not the source
        assert app.agent.config.n == 2
        # The agent's source task is the file's source world: its policy walks north through (0, 6).
        assert app.agent.source_policy[app.driver.state] == 0 and app.cell_ahead() == (0, 8)
        app.step(3)
        assert not world.is_blocked(6, 6)
        app.step(1)  # the scripted obstacle lands once three actions are taken
        assert world.is_blocked(6, 6)
        scripted = [e for e in app.events if e.kind == "scenario_event"]
        assert len(scripted) == 1 and scripted[0].describe() == "scripted: add obstacle at (6, 6)"
        app.step(30)
        assert any(e.kind == "change_detected" for e in app.events)  # it meets (0, 6)
        assert any(label.endswith("03_household_blocked_doorway.toml") for label in app.panel.choices)


def test_scenario_names_resolve_and_unknown_ones_say_what_is_accepted():
    assert resolve_scenario(None).name == "household"
    nav = resolve_scenario("voxelhome/TaxiNav-v0")
    assert nav.name == "voxelhome/TaxiNav-v0" and nav.file.task == {"kind": "navigate", "goal": "blue"}
    assert resolve_scenario("minecraft", method="source", params={"n": 3}).params["n"] == 3
    with pytest.raises(ConfigError, match="household"):
        resolve_scenario("atlantis")
    with pytest.raises(ConfigError, match="does not exist"):
        resolve_scenario("missing.toml")
    assert isinstance(resolve_scenario("taxi"), ViewerScenario)


# -- the viewer explains itself (issue 15) -----------------------------------------------------


def test_event_log_keeps_the_last_20_events_with_episode_and_step_and_skips_per_step_ones():
    from seapot.events import EpisodeEnded, ExplorationStep
    from web.readout import LOG_LENGTH, RunReadout

    r = RunReadout(100, where=lambda s: f"state {s}")
    r(ChangeDetected(2, 7, 42, 0.9, "bocpd"))
    for t in range(30):
        r(StepTaken(2, 8 + t, 1, 0, 1, -1.0))
        r(ExplorationStep(2, 8 + t, 0, 1, 0, 1))
    assert [(line.episode, line.step) for line in r.log] == [(2, 7)]
    assert "change detected at state 42" in r.log_markdown() and "| 2 | 7 |" in r.log_markdown()
    for k in range(25):
        r(EpisodeEnded(k, 10, -10.0, True))
    assert len(r.log) == LOG_LENGTH == 20
    md = r.log_markdown().splitlines()
    assert md[2].startswith("| 24 | 10 | episode 24 ended")  # newest first
    assert "change detected" not in r.log_markdown()  # 26 events: the oldest fell off


def test_live_numbers_come_from_events():
    from seapot.events import EpisodeEnded, ExplorationStep
    from web.readout import RunReadout

    r = RunReadout(8000)
    assert "no sub-space yet" in r.numbers()
    r(SubspaceExtracted(0, 5, 0, 3, 3, tuple(range(14)), (20, 21), (20,), (1.0,)))
    for t in range(6):
        r(ExplorationStep(0, 6 + t, 0, 3, 0, 4))
    r(PolicyComposed(0, 12, 0, (3, 4, 5)))
    r(PolicyComposed(0, 12, 1, (5, 6)))
    text = r.numbers()
    assert "**14** of 8,000 states (**0.2%**)" in text
    assert "**6** this episode, **6** in all" in text
    assert "source in **4** states" in text  # the union of the composed states
    r(EpisodeEnded(0, 20, -20.0, True))
    r(ExplorationStep(1, 1, 0, 3, 0, 4))
    assert "**1** this episode, **7** in all" in r.numbers()


def test_every_mode_is_explained():
    from web.readout import MODES, explain_mode

    assert set(MODES) == {"source", "local", "explore", "learn", "manual"}
    assert explain_mode("explore").startswith("explore: exploring the sub-space")
    assert explain_mode("something new") == "something new"


def test_the_legend_names_every_colour_the_scene_draws():
    from web import scene as sc
    from web.legend import _hex, legend_entries, legend_html

    names = [name for name, _, _ in legend_entries()]
    for needed in ("agent", "item", "landmark", "obstacle", "detected change", "closure", "frontier / local goals",
                   "value scale"):
        assert needed in names
    html = legend_html()
    for color in (sc.BODY_COLOR, sc.LANDMARK_COLOR, COLORS[OBSTACLE], sc.CHANGE_COLOR, sc.CLOSURE_COLOR,
                  sc.FRONTIER_LOW, sc.FRONTIER_HIGH, sc.SOURCE_POLICY_COLOR):
        assert _hex(color) in html


def test_layers_say_what_they_show_and_none_is_called_seapot():
    from web.scene import LAYER_LABELS, LayerToggles

    assert set(LAYER_LABELS) == set(LayerToggles.__dataclass_fields__)
    assert "seapot" not in LayerToggles.__dataclass_fields__
    assert "closure" in LAYER_LABELS["subspace"] and "frontier" in LAYER_LABELS["subspace"]


def _seapot_meets_an_obstacle(app, limit=80):
    """Step until the agent faces a free cell its source policy walks into; block it."""
    from web.scene import source_arrays

    world = app.env.unwrapped.world
    policy, _ = source_arrays(app.agent)
    for _ in range(limit):
        ahead = app.cell_ahead()
        if policy[app.driver.state] == 0 and world.inside(*ahead) and not world.is_blocked(*ahead):
            try:
                app.place_obstacle(*ahead)
                return ahead
            except WorldEditError:
                pass
        app.step(1)
    raise AssertionError("never found a cell to block")


def test_pause_on_change_detected_stops_the_run_at_the_detection():
    with ViewerApp(resolve_scenario("household"), shadows=False, playing=False) as app:
        app.start(port=0)
        app.panel.gui["pause_on_change"].value = True  # as the checkbox does (its callback)
        app.pause_on_change = True
        _seapot_meets_an_obstacle(app)
        app.play()
        taken = app.step(200)
        assert taken < 200 and not app.playing
        change = [e for e in app.events if e.kind == "change_detected"][-1]
        assert app.driver.t == change.step  # stopped right after the step that detected it
        assert "change detected" in app.panel.gui["log"].content


def test_without_pause_on_change_the_run_goes_on():
    with ViewerApp(resolve_scenario("household"), shadows=False, playing=False) as app:
        app.start(port=0)
        _seapot_meets_an_obstacle(app)
        app.play()
        assert app.step(60) == 60 and app.playing
        assert any(e.kind == "change_detected" for e in app.events)


def test_method_menu_lists_titles_and_apply_restarts_with_the_method_they_name():
    with ViewerApp(resolve_scenario("household-nav"), shadows=False, playing=False) as app:
        app.start(port=0)
        options = app.panel.gui["method"].options
        assert "SEAPoT (selective exploration)" in options and "R-MAX, no transfer" in options
        assert "seapot" not in options and app.panel.gui["method"].value == "SEAPoT (selective exploration)"
        status = app.panel.gui["status"].content
        assert "mode **source: following the source policy" in status  # the mode, explained
        assert "no sub-space yet" in status and "exploration steps" in status  # the live numbers
        app.panel.gui["method"].value = "R-MAX, no transfer"
        app.panel.restart_from_gui(app.scenario, app.panel.method_titles[app.panel.gui["method"].value], {})
        assert app.method == "rmax"
        assert "R-MAX, no transfer" in app.status_markdown()


# -- rough edges --------------------------------------------------------------------------------


def test_reset_clears_the_reward_curve():
    with ViewerApp(resolve_scenario("household-nav"), shadows=False, playing=False) as app:
        app.start(port=0)
        while not app.stats.episode_rewards:
            app.step(20)
        app.display.refresh(force=True)
        assert len(app.panel.gui["reward_plot"].data[0]) >= 1
        app.restart()
        # Only the new run's first episode, just begun.
        assert [a.tolist() for a in app.panel.gui["reward_plot"].data] == [[0.0], [0.0]]


def test_reward_axis_has_room_for_the_minus_sign_and_episode_ticks_are_whole():
    from web.app import INTEGER_INCRS

    with ViewerApp(resolve_scenario("household-nav"), shadows=False, playing=False) as app:
        app.start(port=0)
        x_axis, y_axis = app.panel.gui["reward_plot"].axes
        assert all(float(i).is_integer() and i >= 1 for i in x_axis["incrs"]) and x_axis["incrs"] == INTEGER_INCRS
        assert y_axis["size"] >= 60  # "-1,000" in the axis font needs about 45 px beside the ticks
        assert app.panel.gui["change_plot"].axes[0]["incrs"] == INTEGER_INCRS


def test_unticking_the_trail_while_paused_removes_it_at_once(scene_setup):
    scene, env, bus = scene_setup
    a, b = env.encode(8 * 10 + 1, 0, 0, 0), env.encode(7 * 10 + 1, 0, 0, 0)
    bus.emit(StepTaken(0, 0, a, 0, a, -1.0))
    bus.emit(StepTaken(0, 1, a, 0, b, -1.0))
    scene.flush()
    assert "/trail" in scene.node_names()
    scene.set_toggles(trail=False)  # no flush, no step: the run is paused
    assert "/trail" not in scene.node_names()
    scene.set_toggles(trail=True)
    assert "/trail" in scene.node_names()


def test_obstacles_on_the_items_cell_or_the_goal_tile_are_refused_with_the_reason():
    with ViewerApp(resolve_scenario("household"), shadows=False, playing=False) as app:
        app.start(port=0)
        world = app.env.unwrapped.world
        kx, ky = world.landmarks["kitchen"]  # the cup lies there
        with pytest.raises(WorldEditError, match=r"kitchen, where the item lies: an obstacle there makes the task"):
            app.place_obstacle(kx, ky)
        sx, sy = world.landmarks["study"]  # where it goes
        with pytest.raises(WorldEditError, match="is the study"):
            app.place_obstacle(sx, sy)
        assert not world.is_blocked(kx, ky) and not world.is_blocked(sx, sy)
        with pytest.raises(WorldEditError, match="study"):  # the same through a click
            app.edit_from_ray((sx + 0.5, -sy - 0.5, 30.0), (0.0, 0.0, -1.0))


def test_an_obstacle_that_cuts_the_agent_off_from_the_goal_is_refused():
    with ViewerApp(resolve_scenario("household-nav"), shadows=False, playing=False) as app:
        app.start(port=0)
        world = app.env.unwrapped.world
        x, y, _ = app.agent_pose()
        assert not (x >= 5 and y <= 3), "the agent starts outside the bedroom's room"
        app.place_obstacle(4, 2)  # one of the bedroom room's two doorways: the other still leads in
        with pytest.raises(WorldEditError, match=r"cut the agent off from the bedroom"):
            app.place_obstacle(7, 4)
        assert not world.is_blocked(7, 4)


def test_a_click_on_the_agent_says_so():
    with ViewerApp(resolve_scenario("household-nav"), shadows=False, playing=False) as app:
        app.start(port=0)
        ax, ay, _ = app.agent_pose()
        # From high above, straight down through the agent's head onto its own cell.
        with pytest.raises(WorldEditError, match=rf"that is the agent, at \({ax}, {ay}\)"):
            app.edit_from_ray((ax + 0.5, -ay - 0.5, 30.0), (0.0, 0.0, -1.0))
        # A click on the floor beside it still edits.
        world = app.env.unwrapped.world
        bx, by = next((ax + dx, ay) for dx in (1, -1) if not world.is_blocked(ax + dx, ay))
        assert app.edit_from_ray((bx + 0.5, -by - 0.5, 30.0), (0.0, 0.0, -1.0)) == f"placed obstacle at ({bx}, {by})"


def test_agent_hit_is_where_the_ray_enters_the_body():
    from web.raycast import agent_hit

    assert agent_hit((3.5, -6.5, 20.0), (0.0, 0.0, -1.0), (3, 6)) == pytest.approx(20.0 - 2.6)
    assert agent_hit((4.5, -6.5, 20.0), (0.0, 0.0, -1.0), (3, 6)) is None
    assert agent_hit((3.5, -6.5, 2.0), (0.0, 0.0, 1.0), (3, 6)) == 0.0  # starts inside


# -- the command line ---------------------------------------------------------------------------


@pytest.mark.parametrize("args, says", [
    (["--set", "agent.n=0"], "agent.n"),
    (["--set", "agent.active_epsilon=2"], "active_epsilon"),
    (["--set", "agent.nn=2"], "nn"),
    (["--set", "nonsense"], "nonsense"),
    (["--speed", "0"], "--speed 0 is not a speed the viewer runs at (1..200 steps per second)"),
    (["--speed", "500"], "--speed 500 is not a speed the viewer runs at (1..200 steps per second)"),
    (["--n", "9"], "--n is gone: use --set agent.n=9"),
    (["--epsilon", "0.1"], "--epsilon is gone: use --set agent.active_epsilon=0.1"),
    (["--speed", "nan"], "--speed nan is not a speed the viewer runs at"),
    (["--allow-origin", "evil.example"], "'evil.example' is not an origin"),
    (["--token", "t", "--no-token"], "--token and --no-token contradict each other"),
])
def test_serve_refuses_a_bad_value_in_one_line_with_exit_2(args, says, capsys, monkeypatch):
    def stop(_):  # a viewer that started anyway stops at once (and the test fails on the exit code)
        raise KeyboardInterrupt

    monkeypatch.setattr("time.sleep", stop)
    try:
        code = cli.main(["serve", "--port", "0", "--paused", *args])
    except SystemExit as exc:  # argparse's usage errors
        code = exc.code
    assert code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and says in err[0] and err[0].startswith("seapot serve: error: ")


def test_serve_with_set_starts_the_viewer_with_those_settings(monkeypatch, capsys):
    made = []

    class Stop(Exception):
        pass

    import web.app

    real_start = web.app.ViewerApp.start

    def start(self, host="127.0.0.1", port=8080, wait=True, **kwargs):
        made.append(self)
        return real_start(self, host, port, wait, **kwargs)

    def sleep(_):
        made[0].wait_ready()
        raise KeyboardInterrupt

    monkeypatch.setattr(web.app.ViewerApp, "start", start)
    monkeypatch.setattr("time.sleep", sleep)
    assert cli.main(["serve", "--port", "0", "--paused", "--compare", "--set", "agent.n=9",
                     "--set", "agent.active_epsilon=0.05"]) == 0
    app = made[0]
    assert app.ghost is not None and app.ghost.method == "rmax"
    assert app.agent.config.n == 9 and app.agent.config.active_epsilon == 0.05
    assert app.panel.gui["n"].max >= 9 and app.panel.gui["n"].value == 9 and app.panel.gui["active_epsilon"].max == 1.0
    assert "seapot viewer: http://127.0.0.1:" in capsys.readouterr().out


def test_n_slider_covers_n_up_to_n_max_and_beyond_when_asked():
    from web.app import n_max

    world = voxelhome.get_house("household").build()
    assert n_max(world) == 22
    with ViewerApp(resolve_scenario("household", params={"n": 30}), shadows=False, playing=False) as app:
        app.start(port=0)
        assert app.panel.gui["n"].max == 30 and app.agent.config.n == 30
        app.restart(params={"n": 4})
        assert app.panel.gui["n"].max == 22 and app.panel.gui["n"].value == 4


def test_a_port_refused_for_lack_of_permission_is_not_called_taken(monkeypatch):
    import errno

    def bind(self, address):
        raise PermissionError(errno.EACCES, "Permission denied")

    monkeypatch.setattr(socket.socket, "bind", bind)
    with pytest.raises(PortInUseError) as exc:
        check_port_free("127.0.0.1", 80)
    assert "needs privileges" in str(exc.value) and "taken" not in str(exc.value)


def test_host_0000_gives_this_machines_address_and_the_page_answers_there():
    import urllib.error
    import urllib.request

    from web.app import page_address, public_address

    ip = public_address()
    assert page_address("0.0.0.0", 8080) == f"http://{ip}:8080"
    assert page_address("127.0.0.1", 8080) == "http://127.0.0.1:8080"
    with ViewerApp(resolve_scenario("taxi"), shadows=False, playing=False) as app:
        url = app.start(host="0.0.0.0", port=0)
        # Reachable from other machines: the address holds a token (web.gate), as Jupyter's does.
        assert url == f"http://{ip}:{app.port}/?token={app.token}" and len(app.token) == 32
        with urllib.request.urlopen(url, timeout=10) as reply:
            assert reply.status == 200
        with pytest.raises(urllib.error.HTTPError) as refused:
            urllib.request.urlopen(f"http://{ip}:{app.port}/", timeout=10)
        assert refused.value.code == 403


# -- start-up: the page before the agent, numba kernels never waited for -------------------------


def test_the_page_shows_the_house_while_the_agent_is_still_being_built():
    import threading

    release = threading.Event()

    def slow_factory(env, method, params):
        release.wait(20)
        return _ProbeAgent()

    app = ViewerApp(resolve_scenario("household-nav", method="probe"), agent_factory=slow_factory, shadows=False,
                    playing=False)
    try:
        app.start(port=0, wait=False)
        assert not app.ready.is_set()
        assert "/house/mesh" in app.scene.node_names()
        assert "Preparing the agent" in app.panel.gui["status"].content
        assert app.step(3) == 0  # nothing to step yet
        with pytest.raises(WorldEditError, match="still being prepared"):  # nor to edit: it would be lost
            app.edit_from_ray((6.5, -6.5, 30.0), (0.0, 0.0, -1.0))
        release.set()
        app.wait_ready()
        assert app.agent is not None and app.step(3) == 3
    finally:
        release.set()
        app.close()


def _kernels():
    import sys

    import numba.core.registry

    out = {}
    for name, module in list(sys.modules.items()):
        if name.startswith("seapot"):
            for attr, value in vars(module).items():
                if isinstance(value, numba.core.registry.CPUDispatcher):
                    out[f"{name}.{attr}"] = value
    return out


def test_once_the_kernels_are_in_the_first_detection_compiles_none_nor_does_a_switched_method():
    from web import precompile

    with ViewerApp(resolve_scenario("household"), shadows=False, playing=False) as app:
        app.start(port=0)
        assert app.warmup_report["kernels"] in ("loading", "compiling", "done")
        assert precompile.shared().done.wait(300)  # compiled by the child, or loaded from the cache
        before = {k: len(d.signatures) for k, d in _kernels().items()}
        _seapot_meets_an_obstacle(app)
        for _ in range(80):
            app.step(1)
            if any(e.kind == "local_policy_solved" for e in app.events):
                break
        kinds = [e.kind for e in app.events]
        assert "change_detected" in kinds and "subspace_extracted" in kinds and "local_policy_solved" in kinds
        app.restart(method="dyna-q")
        app.step(40)
        after = {k: len(d.signatures) for k, d in _kernels().items()}
        assert {k: v for k, v in after.items() if v != before.get(k, 0)} == {}


def test_warm_up_runs_each_method_once_per_process():
    from web.warmup import warm_up

    scenario = resolve_scenario("household-nav")
    warm_up(scenario, ["seapot"], scenario.params)
    assert warm_up(scenario, ["seapot"], scenario.params) == {}


# -- side by side, the agent's view, keyboard control ---------------------------------------------


def test_side_by_side_runs_rmax_as_a_ghost_on_the_same_edits_with_both_reward_curves():
    with ViewerApp(resolve_scenario("household-nav"), shadows=False, playing=False, compare=True) as app:
        app.start(port=0)
        ghost = app.ghost
        assert ghost.method == "rmax" and type(ghost.agent).__name__ != type(app.agent).__name__
        assert "/ghost" in app.scene.node_names() and "/ghost/body" in app.scene.node_names()
        gx, gy, _ = ghost.env.unwrapped.pose(ghost.driver.state)
        cell = next((x, y) for x, y in [(6, 6), (6, 7), (5, 6)] if (x, y) != (gx, gy))
        app.place_obstacle(*cell)
        app.step(1)
        assert ghost.env.unwrapped.world.is_blocked(*cell)  # the ghost's world got the edit
        assert ghost.driver.t == app.driver.t or ghost.driver.episode != app.driver.episode  # lockstep
        app.remove_block(*cell)
        app.step(1)
        assert not ghost.env.unwrapped.world.is_blocked(*cell)
        while not (app.stats.episode_rewards and ghost.episode_rewards):
            app.step(50)
        x, mine, theirs = app.reward_series()
        # Each agent's episodes, then the one it is in (its reward so far), then nothing.
        assert len(x) == len(mine) == len(theirs) == max(len(app.stats.episode_rewards), len(ghost.episode_rewards)) + 1
        assert mine[: len(app.stats.episode_rewards)].tolist() == app.stats.episode_rewards
        assert mine[len(app.stats.episode_rewards)] == app.stats.reward
        assert theirs[: len(ghost.episode_rewards)].tolist() == ghost.episode_rewards
        assert theirs[len(ghost.episode_rewards)] == ghost.driver.total_reward
        assert np.isnan(theirs[len(ghost.episode_rewards) + 1:]).all()
        app.display.refresh(force=True)
        plot = app.panel.gui["reward_plot"]
        assert [s["label"] for s in plot.series] == ["episode", "SEAPoT (selective exploration)",
                                                      "R-MAX, no transfer (ghost)"]
        assert len(plot.data) == 3
        app.restart(compare=False)
        assert app.ghost is None and "/ghost" not in app.scene.node_names()
        assert len(app.panel.gui["reward_plot"].series) == 2


def test_the_agents_view_layer_covers_the_cells_of_its_viewpoint_grid():
    with ViewerApp(resolve_scenario("household-nav"), shadows=False, playing=False) as app:
        app.start(port=0)
        env = app.env.unwrapped
        for _ in range(6):
            app.step(1)
            view = env.viewpoint()
            cells = app.scene.view_cells()
            size = env.view_size
            # Every cell drawn shows what the viewpoint says is there; cells outside the house are walls there.
            assert len(cells) <= size * size
            x0, y0, h = app.agent_pose()
            from voxelhome.world import HEADING_DX, HEADING_DY
            for i in range(size):
                for j in range(size):
                    x = x0 + i * HEADING_DX[h] + (j - size // 2) * HEADING_DX[(h + 1) % 4]
                    y = y0 + i * HEADING_DY[h] + (j - size // 2) * HEADING_DY[(h + 1) % 4]
                    inside = env.world.inside(x, y)
                    assert inside == any((cells == (x, y)).all(axis=1))
                    if inside and (x, y) != env.item_cell():
                        assert view[i, j] == env.world.body_block(x, y)
        assert "/agent_view" not in app.scene.node_names()
        app.scene.set_toggles(agent_view=True)
        assert "/agent_view" in app.scene.node_names()
        assert len(app.scene.drawn["/agent_view"]["cells"]) == len(app.scene.view_cells())


def test_keyboard_control_takes_the_persons_action_and_the_agent_learns_from_it():
    with ViewerApp(resolve_scenario("household-nav"), shadows=False, playing=True) as app:
        app.start(port=0)
        app.pause()
        seen = []
        app.bus.subscribe(lambda e: seen.append(e) if e.kind == "step" else None)
        for what, action in (("left", 1), ("right", 2), ("forward", 0), ("use", 3)):
            app.manual(what)
            assert seen[-1].action == action and seen[-1].mode == "manual"
        assert not app.playing and app.snapshot()["total_steps"] == 4
        assert app.driver.agent is app.agent  # steering is only for the step


def _gltf_json(glb: bytes) -> dict:
    n = struct.unpack("<I", glb[12:16])[0]
    return json.loads(glb[20 : 20 + n])


def test_glb_is_trimeshs_export_with_every_primitive_on_one_unlit_material():
    from web.shapes import boxes

    doc = _gltf_json(vmesh.to_glb(vmesh.build_mesh(voxelhome.get_house("household").build().voxels)))
    assert "trimesh" in doc["asset"].get("generator", "")
    assert doc["extensionsUsed"] == ["KHR_materials_unlit"]
    assert len(doc["materials"]) == 1 and "alphaMode" not in doc["materials"][0]
    prims = [p for m in doc["meshes"] for p in m["primitives"]]
    assert prims and all(p["material"] == 0 for p in prims)
    assert set(prims[0]["attributes"]) == {"POSITION", "COLOR_0"}  # no normals: unlit never reads them
    shape = boxes([(0, 0, 0)], (1, 1, 1), (200, 30, 30))
    see_through = _gltf_json(shape.glb(opacity=0.5, double_sided=True))["materials"][0]
    assert see_through["alphaMode"] == "BLEND" and see_through["doubleSided"] is True
    assert see_through["pbrMetallicRoughness"]["baseColorFactor"][3] == 0.5


def test_vertex_colours_are_the_tone_mapping_inverse_of_the_srgb_colours_asked_for():
    from web.glb import aces, colored_mesh, srgb_to_linear

    colors = np.array([[162, 130, 78], [60, 180, 110], [230, 25, 25]], np.uint8)  # within reach of the tone map
    tm = colored_mesh(np.eye(3), [[0, 1, 2]], colors)
    stored = tm.visual.vertex_colors[:, :3].astype(float) / 255.0
    shown = aces(stored) * 255.0  # what the page's tone mapping makes of them (linear)
    assert np.abs(shown - srgb_to_linear(colors)).max() < 3.0


def test_a_failing_warm_up_leaves_the_error_to_the_real_run():
    from web.warmup import warm_up

    scenario = resolve_scenario("household-nav")
    assert warm_up(scenario, ["no-such-method"], scenario.params) == {}
    with ViewerApp(scenario, shadows=False, playing=False) as app:
        app.start(port=0)
        with pytest.raises(ConfigError, match="unknown method 'no-such-method'"):
            app.restart(method="no-such-method")


def test_an_edit_where_the_ghost_stands_waits_until_it_moves_on():
    from web.checks import edit_problem

    with ViewerApp(resolve_scenario("household-nav"), shadows=False, playing=False, compare=True) as app:
        app.start(port=0)
        ghost = app.ghost
        gworld = ghost.env.unwrapped.world
        for _ in range(200):
            app.step(1)
            cell = gworld.agent_cell
            if cell != app.agent_pose()[:2] and edit_problem(app.env, *cell) is None \
                    and not app.env.unwrapped.world.is_blocked(*cell):
                break
        else:
            raise AssertionError("the two agents never stood apart on a free cell")
        app.place_obstacle(*cell)
        assert list(ghost.pending) == [("place", cell[0], cell[1], OBSTACLE)]
        for _ in range(200):
            before = gworld.agent_cell
            app.step(1)
            if before == cell and gworld.agent_cell == cell:
                assert not gworld.is_blocked(*cell)  # still waiting: its agent is there
            if gworld.is_blocked(*cell):
                break
        assert gworld.is_blocked(*cell) and not ghost.pending


def test_no_file_in_web_is_over_350_lines():
    """The viewer is split by concern (docs/viewer.md, "Architecture"); no module grows past this."""
    web_dir = Path(__file__).resolve().parents[1] / "web"
    lengths = {p.name: len(p.read_text().splitlines()) for p in sorted(web_dir.glob("*.py"))}
    long = {name: n for name, n in lengths.items() if n > 350}
    assert not long, f"web/ files over 350 lines (split them by concern): {long}"


def test_the_ghost_can_be_the_same_agent_without_sub_spaces():
    # --compare-with no_subspace: beside SEAPoT, the target model and planning alone, on the
    # same edits, so a visitor sees what the sub-spaces add. The agent's active-exploration
    # slider stays its own (the ghost would extract active sub-spaces with it).
    scenario = resolve_scenario("household-nav", params={"active_epsilon": 0.2})
    with ViewerApp(scenario, shadows=False, playing=False, compare=True, compare_with="no_subspace") as app:
        app.start(port=0)
        assert app.ghost.method == "no_subspace" and app.ghost.agent.config.active_epsilon == 0.0
        assert app.agent.config.active_epsilon == 0.2
        assert not app.ghost.agent.config.signals
        app.display.refresh(force=True)
        labels = [s["label"] for s in app.panel.gui["reward_plot"].series]
        assert labels[-1].endswith("(ghost)") and labels[-1] != "R-MAX, no transfer (ghost)"
        app.step(30)
        assert not app.ghost.agent.regions
    with pytest.raises(ConfigError, match="unknown method"):
        ViewerApp(resolve_scenario("household-nav"), compare_with="nothing")


def test_cell_coordinates_run_along_the_house_edges_and_follow_the_labels_layer():
    # viser reports clicks, not hover: the log's "(4, 6)" is found by the numbers along the
    # north (x) and west (y) edges, one per column and row.
    with ViewerApp(resolve_scenario("household-nav"), shadows=False, playing=False) as app:
        app.start(port=0)
        world = app.env.unwrapped.world
        axes = {n: app.scene._handles[n] for n in app.scene.node_names() if n.startswith("/axes/")}
        assert len(axes) == world.width + world.depth
        assert axes["/axes/x0"].text == "x 0" and axes[f"/axes/x{world.width - 1}"].text == str(world.width - 1)
        assert axes["/axes/y6"].text == "6"
        x4, y6 = axes["/axes/x4"].position, axes["/axes/y6"].position
        assert 4 < x4[0] < 5 and -0.5 < x4[1] <= 0  # column 4, at the north edge (display y = -row)
        assert 0 <= y6[0] < 0.5 and -7 < y6[1] < -6  # row 6, at the west edge
        app.scene.set_toggles(labels=False)
        assert not any(h.visible for h in axes.values())
        app.scene.set_toggles(labels=True)
        assert all(h.visible for h in axes.values())
