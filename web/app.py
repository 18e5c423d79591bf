"""The live viewer: a viser server that runs an agent in a voxel house and lets people edit it.

`ViewerApp` is thin: it holds the current run (env, agent, driver, bus, scripted edits, ghost;
made by the scenario as `seapot run` makes them, `web.scenarios`; tests may inject an
`agent_factory(env, method, params)`) and composes the parts, each owning its own state:
`web.network` (ports, address, the guarded server), `web.guard` (every client message checked),
`web.runner` (the stepping thread, speed, supervision), `web.restarts` (building a run, the
newest restart asked for winning), `web.edits` (click edits and their checks), `web.keep` (the
visitor's edits kept, undone, saved), `web.camera`, `web.panel` (the widgets and what they do),
`web.display` (status, log, plots) and `web.record` (what the agent has said). docs/viewer.md
has the layout.

GUI callbacks and clicks run on viser's thread pool, the stepping loop on its own thread. Two
locks keep them apart, always taken in this order: `run_lock` (the current run, swapped on a
restart) and then `world.lock` (the voxels). docs/security.md says how the viewer is guarded.
"""

from __future__ import annotations

import functools
import threading

import viser

from seapot import registry
from seapot.driver import Driver
from seapot.events import EventBus
from voxelhome.world import HEADING_DX, HEADING_DY
from web import precompile
from web.camera import Camera
from web.display import Display
from web.edits import RAY_LIMIT, Editor  # noqa: F401 (RAY_LIMIT: as before the split)
from web.gate import AUTO, Gate, is_loopback
from web.ghost import Ghost
from web.keep import DEFAULT_SAVE_DIR, EditKeeper
from web.guard import RATES, RESTART_COST, Guard  # noqa: F401 (RATES, RESTART_COST: as before the split)
from web.methods import AgentFactory
from web.network import (PortInUseError, check_port_free, exposure_markdown, free_port, open_server,  # noqa: F401
                         page_address, page_link, public_address)
from web.panel import COMPARE_METHOD, INTEGER_INCRS, KEYS, Panel, n_max  # noqa: F401
from web.readout import RunReadout
from web.record import HISTORY_CAP, RunRecord, RunStats  # noqa: F401
from web.runner import MAX_STEPS_PER_TICK, PLOT_PERIOD, SPEED_RANGE, STEPPER_FAILURES, Runner, clamp_speed  # noqa: F401
from web.restarts import Restarts
from web.scenarios import ViewerScenario, resolve_scenario
from web.scene import HouseScene


def _delegate(part: str, func, name: str | None = None):
    """A `ViewerApp` method that calls `func`'s namesake on its part `self.<part>` (same signature, doc)."""
    @functools.wraps(func)
    def method(self, *args, **kwargs):
        return getattr(getattr(self, part), func.__name__)(*args, **kwargs)
    method.__name__ = name or func.__name__
    method.__qualname__ = f"ViewerApp.{method.__name__}"
    return method


class ViewerApp:
    """The viewer: serve it with `start()`, stop it with `close()`.

    Args:
        scenario: what to run first (see `web.scenarios`).
        agent_factory: `(env, method, params) -> Agent`; by default the scenario makes the agent
            through the registry, as `seapot run` does.
        shadows: let the lights cast shadows (slow in software WebGL; tests turn them off).
        speed: agent steps per second while playing.
        playing: start playing at once.
        compare: run `compare_with` beside the agent (a ghost on the same edits).
        compare_with: the ghost's method: R-MAX without transfer (the paper's comparison), or
            `no_subspace`, to see what the sub-spaces add (say where an obstacle is removed).
        warm: never wait for numba: kernels run as Python until a second process has
            compiled them (`web.precompile`); False: each compiles on its first call.
        save_dir: where "Save as scenario" and "Export run" write (`web.keep`; the page never
            chooses a path).
    """

    def __init__(self, scenario: ViewerScenario | None = None, agent_factory: AgentFactory | None = None,
                 shadows: bool = True, speed: float = 6.0, playing: bool = True, compare: bool = False,
                 warm: bool = True, save_dir: str | None = None, compare_with: str = COMPARE_METHOD) -> None:
        self.scenario = scenario or resolve_scenario(None)
        self.agent_factory = agent_factory
        self.shadows = shadows
        self.compare = compare
        self.compare_with = registry.get_method(compare_with).name  # unknown: a one-line ConfigError
        self.warm = warm
        self.method = self.scenario.method
        self.params = dict(self.scenario.params)
        self.run_lock = threading.RLock()
        self.server: viser.ViserServer | None = None
        self.scene: HouseScene | None = None
        # The current run (restart swaps it under run_lock).
        self.env = None
        self.agent = None
        self.driver: Driver | None = None
        self.bus: EventBus | None = None
        self.schedule = None  # a scenario file's scripted edits
        self.ghost: Ghost | None = None
        self.readout = RunReadout(1)
        self.warmup_report: dict | None = None
        self.closed = False
        # Served to others (start): where, with which token (web.network, web.gate, web.guard).
        self.host = "127.0.0.1"
        self.token: str | None = None
        self.gate: Gate | None = None
        self.guard: Guard | None = None
        # The parts.
        self.record = RunRecord(self.state_text)
        self.runner = Runner(self, speed, playing)
        self.camera = Camera(self)
        self.editor = Editor(self)
        self.keeper = EditKeeper(self, save_dir or DEFAULT_SAVE_DIR)
        self.restarts = Restarts(self)
        self.panel = Panel(self)
        self.display = Display(self)

    # -- the parts' state, as the app's ----------------------------------------------------
    speed = property(lambda self: self.runner.speed, lambda self, v: setattr(self.runner, "speed", v),
                     doc="Agent steps per second while playing (`web.runner.Runner.speed`: always in range).")
    playing = property(lambda self: self.runner.playing, lambda self, v: setattr(self.runner, "playing", v))
    ready = property(lambda self: self.runner.ready, doc="Set once the first run is built (or failed to be).")
    top_down = property(lambda self: self.camera.top_down, lambda self, v: setattr(self.camera, "top_down", v))
    follow = property(lambda self: self.camera.follow, lambda self, v: setattr(self.camera, "follow", v))
    stats = property(lambda self: self.record.stats, doc="The current run's `RunStats`.")
    events = property(lambda self: self.record.events, doc="Recent non-step events (for tests and the readout).")
    pause_on_change = property(lambda self: self.record.pause_on_change,
                               lambda self, v: setattr(self.record, "pause_on_change", v))

    # -- life cycle ------------------------------------------------------------------------
    def start(self, host: str = "127.0.0.1", port: int = 8080, wait: bool = True, token=AUTO,
              origins: tuple[str, ...] = ()) -> str:
        """Start the server and the stepping thread; returns the page's address.

        The page shows the house at once; the agent is prepared on the stepping thread. With
        `wait`, return only once it is ready (and raise what preparing it raised).

        Args:
            token: required on every request (then in the returned address, `?token=...`).
                `AUTO` (the default): a fresh one unless `host` is loopback; None: none.
            origins: pages allowed to open the websocket besides the server's own addresses
                (`web.gate.default_origins`), e.g. "https://viewer.example.org".

        Raises:
            PortInUseError: `port` cannot be had (checked before viser could move to another).
            ConfigError: the run cannot be built (with `wait`), or an origin is not one.
        """
        if self.warm and self.agent_factory is None:
            precompile.shared().start()  # compiling (if any) overlaps building the page
        server, self.gate, self.token, port = open_server(host, port, token, origins)
        self.host, self.server = host, server
        try:
            self._setup_server(server)
            if wait:
                self.wait_ready()
        except BaseException:
            self.close()
            raise
        return page_link(host, port, self.token)

    exposed = property(lambda self: not is_loopback(self.host),
                       doc="True when other machines can reach the viewer (and so edit the house).")

    def exposure_markdown(self) -> str:
        """The page's line saying who else can edit (empty when only this machine can connect)."""
        return exposure_markdown(self.host, self.token)

    wait_ready = _delegate("runner", Runner.wait_ready)

    def _setup_server(self, server: viser.ViserServer) -> None:
        server.gui.configure_theme(control_width="medium", dark_mode=False, show_logo=False, show_share_button=False)
        server.scene.configure_default_lights(cast_shadow=self.shadows)
        # Everything is drawn unlit (web.glb); an environment map would only stall software
        # WebGL for seconds while it is prefiltered.
        server.scene.configure_environment_map(None)
        server.scene.set_up_direction("+z")
        self.scene = HouseScene(server)
        self.panel.build()
        # The house as the agent will first see it, drawn before the agent exists.
        preview = self.scenario.make_env()
        preview.reset(seed=0)
        self.scene.bind(preview, EventBus(), None)
        self.env = preview
        self.camera.frame()
        self.display.refresh(force=True)
        server.scene.on_click()(lambda ev: self.editor.on_click(ev, remove=self.panel.click_removes()))
        server.scene.on_click(modifier="shift")(lambda ev: self.editor.on_click(ev, remove=True))
        server.on_client_connect(self.camera.watch)
        self.guard = Guard(server, self.note)
        self.guard.install(self.panel.gui)
        self.runner.start()

    port = property(lambda self: self.server.get_port(), doc="The port the server listens on.")

    def close(self) -> None:
        """Stop stepping and shut the server down (idempotent)."""
        if self.closed:
            return
        self.closed = True
        self.runner.join(timeout=5.0)
        # Bounded: whatever holds the run lock (a step, a restart) must not keep the server up.
        if self.run_lock.acquire(timeout=5.0):
            try:
                if self.scene is not None:
                    self.scene.unbind()
            finally:
                self.run_lock.release()
        if self.server is not None:
            self.server.stop()

    def __enter__(self) -> ViewerApp:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- the run ---------------------------------------------------------------------------
    restart = _delegate("restarts", Restarts.restart)

    step = _delegate("runner", Runner.step)
    manual = _delegate("runner", Runner.manual)
    play = _delegate("runner", Runner.play)
    pause = _delegate("runner", Runner.pause)
    place_obstacle = _delegate("editor", Editor.place_obstacle)
    remove_block = _delegate("editor", Editor.remove_block)
    edit_from_ray = _delegate("editor", Editor.edit_from_ray)
    camera_pose = _delegate("camera", Camera.pose, "camera_pose")
    status_markdown = _delegate("display", Display.status_markdown)

    def note(self, text: str) -> None:
        """A line in the event log (and the status's last event)."""
        self.stats.last_event = text
        self.readout.note(self.stats.episode, self.stats.step, text)
        self.display.refresh(force=True)

    def change_undone(self, x: int, y: int) -> None:
        """What stood at (x, y) was taken away: if the detected change faced it, its sub-space
        goes from the scene and the status (`HouseScene.change_undone`)."""
        if self.scene.change_undone(x, y):
            self.readout.forget_subspace()

    # -- what the run shows ----------------------------------------------------------------
    def state_text(self, state: int) -> str:
        x, y, heading = self.env.unwrapped.pose(state)
        return f"({x}, {y}) facing {heading.label}"

    def watched_state(self) -> int:
        """The state whose readings the change plot shows."""
        return self.record.watched_state(self.panel.value("watch", "last change, else current"), self.driver.state)

    def reward_series(self):
        """What the reward plot shows: episodes, then each agent's reward (NaN where not yet)."""
        return self.record.reward_series(self.ghost)

    def cell_ahead(self) -> tuple[int, int]:
        """The cell in front of the agent (may be outside the house or blocked)."""
        x, y, heading = self.env.unwrapped.pose(self.driver.state)
        return x + HEADING_DX[heading], y + HEADING_DY[heading]

    def agent_pose(self) -> tuple[int, int, int]:
        x, y, heading = self.env.unwrapped.pose(self.driver.state)
        return x, y, int(heading)

    def snapshot(self) -> dict:
        """A consistent summary of the run (episode, step, pose, world revision, event counts)."""
        with self.run_lock:
            world = self.env.unwrapped.world
            return {
                "episode": self.stats.episode, "step": self.stats.step, "total_steps": self.stats.total_steps,
                "reward": self.stats.reward, "pose": self.agent_pose(), "revision": world.revision,
                "counts": dict(self.stats.counts), "last_event": self.stats.last_event,
                "playing": self.playing, "method": self.method,
            }
