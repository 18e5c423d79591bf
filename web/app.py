"""The live viewer: a viser server that runs an agent in a voxel house and lets people edit it.

`ViewerApp` owns the server, the env, a `Driver` and an agent, all made by the scenario's run
(`web.scenarios`: as `seapot run` makes them), so new methods plug in without touching this
file; tests may inject an `agent_factory(env, method, params)`. A
background thread steps the driver while playing; GUI callbacks and clicks run on viser's
thread pool. Two locks keep them apart, always taken in this order: `run_lock` (the current
env / agent / driver, swapped on a restart) and then `world.lock` (the voxels). A click is
turned into a world edit on the server: the click's ray is walked through the voxel grid
(`web.raycast`), and the edit reaches every connected browser because the scene is the
server's, not a client's.

Controls: play / pause / step / reset, speed, scenario, method, n and active_epsilon; layers; a
readout of episode, step, reward and the last event; plots of reward per episode and of the
watched state's sensor readings and change probability (the paper's Figure 1).

The change-probability plot uses, when the agent has one, `agent.change_probability(state)`
(the detector's current probability for a state); otherwise it shows the probabilities of the
`ChangeDetected` events, which are all an agent without that method reports.
"""

from __future__ import annotations

import contextlib
import io
import socket
import threading
import time
from pathlib import Path
from collections import deque
from dataclasses import dataclass, field

import numpy as np
import viser

from seapot.driver import Driver
from seapot.events import (
    ChangeDetected,
    EpisodeEnded,
    Event,
    EventBus,
    ExplorationStep,
    StepTaken,
)
from seapot.exceptions import ConfigError
from voxelhome.blocks import AIR, BLOCKS, OBSTACLE
from voxelhome.errors import WorldEditError
from voxelhome.world import FEET
from web.methods import AgentFactory, method_names
from web.raycast import raycast
from web.scenarios import ViewerScenario, house_scenarios, resolve_scenario, scenario_files
from web.scene import HouseScene, LayerToggles

HISTORY_CAP = 400  # readings kept per state for the change plot
PLOT_PERIOD = 0.25  # seconds between plot refreshes while playing


class PortInUseError(ConfigError):
    """The requested port is taken; viser would silently move to the next one."""


def check_port_free(host: str, port: int) -> None:
    """Raise `PortInUseError` when something already listens on `host:port`.

    Probed with SO_REUSEADDR, as a server binds, so a port left in TIME_WAIT by a server that
    just stopped counts as free.
    """
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError as exc:
            raise PortInUseError(
                f"port {port} on {host} is taken ({exc.strerror}); stop whatever uses it or choose "
                f"another with --port (--port 0 picks a free one)"
            ) from None


def free_port(host: str = "127.0.0.1") -> int:
    """A port nothing listens on right now."""
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


@dataclass
class RunStats:
    """What the readout and the reward plot show."""

    episode: int = 0
    step: int = 0
    reward: float = 0.0
    total_steps: int = 0
    episode_rewards: list[float] = field(default_factory=list)
    last_event: str = "-"
    counts: dict[str, int] = field(default_factory=dict)


class ViewerApp:
    """The viewer: serve it with `start()`, stop it with `close()`.

    Args:
        scenario: what to run first (see `web.scenarios`).
        agent_factory: `(env, method, params) -> Agent`; by default the scenario makes the agent
            through the registry, as `seapot run` does.
        shadows: let the lights cast shadows (slow in software WebGL; tests turn them off).
        speed: agent steps per second while playing.
        playing: start playing at once.
    """

    def __init__(
        self,
        scenario: ViewerScenario | None = None,
        agent_factory: AgentFactory | None = None,
        shadows: bool = True,
        speed: float = 6.0,
        playing: bool = True,
    ) -> None:
        self.scenario = scenario or resolve_scenario(None)
        self.agent_factory = agent_factory
        self.shadows = shadows
        self.speed = float(speed)
        self.playing = playing
        self.method = self.scenario.method
        self.params = dict(self.scenario.params)
        self.run_lock = threading.RLock()
        self.server: viser.ViserServer | None = None
        self.scene: HouseScene | None = None
        self.env = None
        self.agent = None
        self.driver: Driver | None = None
        self.bus: EventBus | None = None
        self.schedule = None  # a scenario file's scripted edits
        self.stats = RunStats()
        self.events: deque[Event] = deque(maxlen=2000)  # recent non-step events, for tests and the readout
        self._history: dict[int, deque] = {}
        self._watched_change: int | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._gui: dict[str, object] = {}
        self._plots_dirty = True
        self._last_plot = 0.0
        self._gui_stale = False
        self._closed = False

    # -- life cycle ------------------------------------------------------------------------
    def start(self, host: str = "127.0.0.1", port: int = 8080) -> str:
        """Start the server and the stepping thread; returns the page's address.

        Raises:
            PortInUseError: `port` is taken (checked before viser could move to another).
        """
        if port == 0:
            port = free_port(host)
        check_port_free(host, port)
        with contextlib.redirect_stdout(io.StringIO()):  # viser's banner; we print the address ourselves
            server = viser.ViserServer(host=host, port=port, label="seapot", verbose=False)
        if server.get_port() != port:  # lost a race for the port: viser moved on silently
            server.stop()
            raise PortInUseError(f"port {port} on {host} was taken while starting; choose another with --port")
        self.server = server
        try:
            self._setup_server(server)
        except BaseException:
            self.close()
            raise
        shown = "127.0.0.1" if host in ("0.0.0.0", "::") else host
        return f"http://{shown}:{port}"

    def _setup_server(self, server: viser.ViserServer) -> None:
        server.gui.configure_theme(control_width="medium", dark_mode=False, show_logo=False, show_share_button=False)
        server.scene.configure_default_lights(cast_shadow=self.shadows)
        # Everything is drawn unlit (web.glb); an environment map would only stall software
        # WebGL for seconds while it is prefiltered.
        server.scene.configure_environment_map(None)
        server.scene.set_up_direction("+z")
        self.scene = HouseScene(server)
        self._build_gui()
        self.restart()
        server.scene.on_click()(lambda ev: self._on_click(ev, remove=self._click_removes()))
        server.scene.on_click(modifier="shift")(lambda ev: self._on_click(ev, remove=True))
        self._thread = threading.Thread(target=self._loop, name="seapot-viewer-stepper", daemon=True)
        self._thread.start()

    @property
    def port(self) -> int:
        return self.server.get_port()

    def close(self) -> None:
        """Stop stepping and shut the server down (idempotent)."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        with self.run_lock:
            if self.scene is not None:
                self.scene.unbind()
        if self.server is not None:
            self.server.stop()

    def __enter__(self) -> ViewerApp:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- the run ---------------------------------------------------------------------------
    def restart(self, scenario: ViewerScenario | None = None, method: str | None = None,
                params: dict | None = None) -> None:
        """Start over in a pristine source world, with a new agent of `method`.

        Raises:
            ConfigError: from the factory, for an unknown method or bad parameters.
        """
        with self.run_lock:
            scenario = scenario or self.scenario
            method = method or self.method
            params = {**self.params, **(params or {})}
            bus = EventBus()
            env, agent, driver, schedule = scenario.start(method, params, bus, self.agent_factory)
            if self.env is not None:
                self.env.close()
            self.scenario, self.method, self.params = scenario, method, params
            self.env, self.agent, self.bus, self.driver, self.schedule = env, agent, bus, driver, schedule
            self.stats = RunStats()
            self.events.clear()
            self._history.clear()
            self._watched_change = None
            bus.subscribe(self._on_event)
            self.scene.bind(env, bus, agent)
            self._frame_camera()
            if schedule is not None:
                with env.unwrapped.world.lock:
                    schedule.apply_due(driver)  # what the file scripts for before the first step
            driver.reset()
            self.scene.show_state(driver.state)
            self.scene.flush()
            self._record_reading(driver.state, None)
            self._plots_dirty = True
            self._refresh_gui(force=True)

    def _frame_camera(self) -> None:
        world = self.env.unwrapped.world
        W, D = world.width, world.depth
        cx, cy = W / 2, -D / 2
        size = max(W, D)
        cam = self.server.initial_camera
        cam.look_at = (cx + 0.2 * size, cy, 0.5)  # the control panel covers the right of the page
        cam.position = (cx, cy - 0.95 * size - 1, 1.25 * size + 3)
        cam.up = (0.0, 0.0, 1.0)
        cam.fov = 55.0 * np.pi / 180.0

    def step(self, n: int = 1) -> None:
        """Advance the agent by `n` steps (whether playing or not)."""
        with self.run_lock:
            world = self.env.unwrapped.world
            for _ in range(n):
                with world.lock:
                    if self.schedule is not None:
                        self.schedule.apply_due(self.driver)  # scripted edits, as the headless runner does
                    res = self.driver.step()  # after an episode's end, this starts the next one
                    self._record_reading(res.next_state, res.info.get("distance"))
                self.stats.step = self.driver.t
                self.stats.reward = self.driver.total_reward
                self.stats.total_steps += 1
            self.scene.flush()
        self._refresh_gui()

    def play(self) -> None:
        self.playing = True
        self._sync_play_button()

    def pause(self) -> None:
        self.playing = False
        self._sync_play_button()

    def _loop(self) -> None:
        last = time.perf_counter()
        budget = 0.0
        while not self._stop.is_set():
            now = time.perf_counter()
            dt, last = now - last, now
            if self.playing:
                budget = min(budget + dt * self.speed, max(1.0, self.speed * 0.25))
                n = int(budget)
                if n:
                    budget -= n
                    try:
                        self.step(n)
                    except Exception as exc:  # keep the page alive; say what broke
                        self.playing = False
                        self.stats.last_event = f"stepping stopped: {type(exc).__name__}: {exc}"
                        self._sync_play_button()
                        self._refresh_gui(force=True)
            else:
                budget = 0.0
            if self._gui_stale and time.perf_counter() - self._last_plot >= PLOT_PERIOD:
                self._refresh_gui()  # what a throttled refresh left out
            self._stop.wait(1 / 60)

    # -- what the agent says ---------------------------------------------------------------
    def _on_event(self, event: Event) -> None:
        self.stats.counts[event.kind] = self.stats.counts.get(event.kind, 0) + 1
        if isinstance(event, (StepTaken, ExplorationStep)):  # one per step: counted, not narrated
            return
        self.events.append(event)
        self.stats.last_event = event.describe(self._state_text)
        if isinstance(event, EpisodeEnded):
            self.stats.episode_rewards.append(float(event.total_reward))
            self.stats.episode = event.episode + 1
        elif isinstance(event, ChangeDetected):
            self._watched_change = int(event.state)
            series = self._history.get(int(event.state))
            if series:
                visit, reading, _ = series[-1]
                series[-1] = (visit, reading, max(float(event.probability), series[-1][2]))
        self._plots_dirty = True

    def _state_text(self, state: int) -> str:
        x, y, heading = self.env.unwrapped.pose(state)
        return f"({x}, {y}) facing {heading.label}"

    def _record_reading(self, state: int, reading: float | None) -> None:
        probe = getattr(self.agent, "change_probability", None)
        prob = float(probe(int(state))) if callable(probe) else 0.0
        series = self._history.setdefault(int(state), deque(maxlen=HISTORY_CAP))
        visit = series[-1][0] + 1 if series else 0
        series.append((visit, float("nan") if reading is None else float(reading), prob))
        self._plots_dirty = True

    def watched_state(self) -> int:
        """The state whose readings the change plot shows."""
        mode = self._gui_value("watch", "last change, else current")
        if mode.startswith("last change") and self._watched_change is not None:
            return self._watched_change
        return int(self.driver.state)

    # -- edits -----------------------------------------------------------------------------
    def place_obstacle(self, x: int, y: int, block: str | int = OBSTACLE) -> str:
        """Drop a block at feet level on floor cell (x, y); returns what happened.

        Raises:
            WorldEditError: outside the house, on the agent, or the cell is taken.
        """
        with self.run_lock:
            world = self.env.unwrapped.world
            with world.lock:
                edit = world.place(x, y, block, FEET)
        text = f"placed {BLOCKS[edit.block].name} at ({x}, {y})"
        self._note(text)
        return text

    def remove_block(self, x: int, y: int) -> str:
        """Clear everything above the floor at (x, y); returns what happened.

        Raises:
            WorldEditError: outside the house or nothing there.
        """
        with self.run_lock:
            world = self.env.unwrapped.world
            with world.lock:
                edits = world.remove(x, y)
        names = sorted({BLOCKS[e.block].name for e in edits})
        text = f"removed {', '.join(names)} at ({x}, {y})"
        self._note(text)
        return text

    def edit_from_ray(self, origin, direction, remove: bool = False) -> str:
        """Apply the edit a click along this ray asks for; returns what happened.

        Dropping puts an obstacle on the face that was hit (on the floor, or against a wall's
        side); removing clears the column that was hit. The floor itself is never removed.

        Raises:
            WorldEditError: the click cannot be turned into an edit (and why).
        """
        with self.run_lock:
            world = self.env.unwrapped.world
            with world.lock:
                hit = raycast(world.voxels, origin, direction)
                if hit is None:
                    raise WorldEditError("the click hit nothing in the house")
                if remove:
                    if hit.z == 0:
                        raise WorldEditError(f"({hit.x}, {hit.y}) has only floor; nothing to remove")
                    return self.remove_block(hit.x, hit.y)
                x, y, z = hit.adjacent()
                if z != FEET or not world.inside(x, y):
                    raise WorldEditError(f"({hit.x}, {hit.y}) is already blocked; click a floor cell")
                if world.voxels[x, y, z] != AIR:
                    raise WorldEditError(f"({x}, {y}) is already taken")
                return self.place_obstacle(x, y)

    def _on_click(self, event, remove: bool) -> None:
        try:
            self.edit_from_ray(event.ray_origin, event.ray_direction, remove=remove)
        except WorldEditError as exc:
            try:
                event.client.add_notification("Cannot edit there", str(exc), auto_close_seconds=3.0, color="red")
            except Exception:
                pass
            self._note(f"edit refused: {exc}")

    def _click_removes(self) -> bool:
        return self._gui_value("click", "drop obstacle") == "remove block"

    def _note(self, text: str) -> None:
        self.stats.last_event = text
        self._refresh_gui(force=True)

    def cell_ahead(self) -> tuple[int, int]:
        """The cell in front of the agent (may be outside the house or blocked)."""
        from voxelhome.world import HEADING_DX, HEADING_DY

        x, y, heading = self.env.unwrapped.pose(self.driver.state)
        return x + HEADING_DX[heading], y + HEADING_DY[heading]

    def agent_pose(self) -> tuple[int, int, int]:
        x, y, heading = self.env.unwrapped.pose(self.driver.state)
        return x, y, int(heading)

    # -- GUI -------------------------------------------------------------------------------
    def _build_gui(self) -> None:
        gui = self.server.gui
        g = self._gui
        g["status"] = gui.add_markdown("")
        with gui.add_folder("Run"):
            g["play"] = gui.add_button("Pause" if self.playing else "Play", icon=None)
            g["step"] = gui.add_button("Step")
            g["reset"] = gui.add_button("Reset (source world, new agent)")
            g["speed"] = gui.add_slider("Steps / s", min=1, max=200, step=1, initial_value=self.speed)
        with gui.add_folder("Setup"):
            self._choices = self._scenario_choices()
            g["scenario"] = gui.add_dropdown("Scenario", tuple(self._choices), initial_value=self._label(self.scenario))
            methods = method_names()
            if self.method not in methods:
                methods = [self.method, *methods]
            g["method"] = gui.add_dropdown("Method", tuple(methods), initial_value=self.method)
            g["n"] = gui.add_slider("SEAPoT n (closure steps)", min=1, max=8, step=1,
                                    initial_value=int(self.params.get("n", 2)))
            g["active_epsilon"] = gui.add_slider("SEAPoT active exploration (epsilon)", min=0.0, max=0.5, step=0.01,
                                          initial_value=float(self.params.get("active_epsilon", 0.0)))
            g["apply"] = gui.add_button("Apply and restart")
        with gui.add_folder("Edit"):
            g["click"] = gui.add_dropdown("Click does", ("drop obstacle", "remove block"), initial_value="drop obstacle")
            gui.add_markdown("Click a floor cell to drop an obstacle; **shift-click** a block to remove it.")
        with gui.add_folder("Layers"):
            for key in LayerToggles.__dataclass_fields__:
                g[f"layer_{key}"] = gui.add_checkbox(key.replace("_", " "), initial_value=getattr(LayerToggles(), key))
        with gui.add_folder("Plots"):
            g["watch"] = gui.add_dropdown("Change plot shows", ("last change, else current", "current state"),
                                          initial_value="last change, else current")
            g["reward_plot"] = gui.add_uplot(
                (np.zeros(1), np.zeros(1)),
                ({"label": "episode"}, {"label": "reward", "stroke": "#2a6", "width": 2}),
                title="Reward per episode", scales={"x": {"time": False}}, aspect=1.6)
            g["change_plot"] = gui.add_uplot(
                (np.zeros(1), np.zeros(1), np.zeros(1)),
                ({"label": "visit"}, {"label": "sensor", "stroke": "#d22", "width": 2, "scale": "d"},
                 {"label": "P(change)", "stroke": "#23d", "width": 2, "scale": "p"}),
                title="Watched state", scales={"x": {"time": False}, "p": {"range": [0, 1], "auto": False},
                                               "d": {"auto": True}},
                axes=({}, {"scale": "d", "label": "sensor"}, {"scale": "p", "side": 1, "label": "P(change)"}),
                aspect=1.6)
        self._wire_gui()

    def _wire_gui(self) -> None:
        g = self._gui

        @g["play"].on_click
        def _(_) -> None:
            self.pause() if self.playing else self.play()

        @g["step"].on_click
        def _(_) -> None:
            self.pause()
            self.step(1)

        @g["reset"].on_click
        def _(_) -> None:
            self._restart_from_gui(self.scenario, self.method, self.params)

        @g["speed"].on_update
        def _(_) -> None:
            self.speed = float(g["speed"].value)

        @g["apply"].on_click
        def _(_) -> None:
            params = {"n": int(g["n"].value), "active_epsilon": float(g["active_epsilon"].value)}
            try:
                scenario = resolve_scenario(self._choices[g["scenario"].value])
            except ConfigError as exc:
                self._note(f"cannot load the scenario: {exc}")
                return
            self._restart_from_gui(scenario, g["method"].value, params)

        for key in LayerToggles.__dataclass_fields__:
            handle = g[f"layer_{key}"]
            handle.on_update(lambda _, key=key, handle=handle: self.scene.set_toggles(**{key: handle.value}))

        g["watch"].on_update(lambda _: self._mark_plots())

    def _scenario_choices(self) -> dict[str, str]:
        """Menu label -> what `resolve_scenario` takes: the houses as built, then scenarios/*.toml."""
        choices = {name: name for name in house_scenarios()}
        for path in scenario_files():
            choices[f"file: {Path(path).name}"] = path
        label = self._label(self.scenario)
        if label not in choices:
            choices[label] = self.scenario.name
        return choices

    @staticmethod
    def _label(scenario: ViewerScenario) -> str:
        return f"file: {Path(scenario.name).name}" if scenario.name.endswith(".toml") else scenario.name

    def _restart_from_gui(self, scenario, method, params) -> None:
        try:
            self.restart(scenario, method, params)
        except ConfigError as exc:
            self._note(f"cannot restart: {exc}")

    def _mark_plots(self) -> None:
        self._plots_dirty = True
        self._refresh_gui(force=True)

    def _sync_play_button(self) -> None:
        b = self._gui.get("play")
        if b is not None:
            b.label = "Pause" if self.playing else "Play"

    def _gui_value(self, key: str, default):
        h = self._gui.get(key)
        return h.value if h is not None else default

    def _refresh_gui(self, force: bool = False) -> None:
        """Update the readout and plots; throttled unless forced (the loop catches up later)."""
        now = time.perf_counter()
        if not force and now - self._last_plot < PLOT_PERIOD:
            self._gui_stale = True
            return
        self._last_plot = now
        self._gui_stale = False
        with self.run_lock:
            if self.driver is None or "status" not in self._gui:
                return
            s = self.stats
            mode = getattr(self.agent, "mode", "-")
            self._gui["status"].content = (
                f"**{self.scenario.title}**  \n"
                f"method **{self.method}** · episode **{s.episode}** · step **{s.step}** · "
                f"reward **{s.reward:.0f}** · mode {mode}  \n"
                f"last event: {s.last_event}"
            )
            if self._plots_dirty:
                self._plots_dirty = False
                self._update_plots()

    def _update_plots(self) -> None:
        r = np.asarray(self.stats.episode_rewards, np.float64)
        if len(r):
            self._gui["reward_plot"].data = (np.arange(len(r), dtype=np.float64), r)
        series = self._history.get(self.watched_state())
        if series:
            arr = np.asarray(series, np.float64)
            reading = np.nan_to_num(arr[:, 1], nan=0.0)
            self._gui["change_plot"].data = (arr[:, 0], reading, arr[:, 2])
            self._gui["change_plot"].title = f"State {self._state_text(self.watched_state())}"

    # -- for tests and benchmarks -------------------------------------------------------------
    def snapshot(self) -> dict:
        """A consistent summary of the run (episode, step, pose, world revision, event counts)."""
        with self.run_lock:
            world = self.env.unwrapped.world
            return {
                "episode": self.stats.episode,
                "step": self.stats.step,
                "total_steps": self.stats.total_steps,
                "reward": self.stats.reward,
                "pose": self.agent_pose(),
                "revision": world.revision,
                "counts": dict(self.stats.counts),
                "last_event": self.stats.last_event,
                "playing": self.playing,
                "method": self.method,
            }
