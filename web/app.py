"""The live viewer: a viser server that runs an agent in a voxel house and lets people edit it.

`ViewerApp` owns the server, the env, a `Driver` and an agent, all made by the scenario's run
(`web.scenarios`: as `seapot run` makes them), so new methods plug in without touching this
file; tests may inject an `agent_factory(env, method, params)`. A background thread prepares
the run (numba kernels warmed off the page's path, `web.warmup`, then the agent built) and then
steps the driver while playing; the page shows the house before the agent is ready. GUI
callbacks and clicks run on viser's thread pool. Two locks keep them apart, always taken in
this order: `run_lock` (the current env / agent / driver, swapped on a restart) and then
`world.lock` (the voxels). A click is turned into a world edit on the server: the click's ray
is walked through the voxel grid (`web.raycast`), and the edit reaches every connected browser
because the scene is the server's, not a client's. Edits that would make the task impossible
are refused with the reason (`web.checks`).

Served to others (docs/security.md): connections are checked at the handshake (an Origin
allow-list; a token off loopback, `web.gate`), and every message a client sends is checked on
viser's event loop before viser acts on it (`_accept_message`): only values, each fitting its
widget, within per-client rate limits (`web.safety`); what is refused is said in the event
log, where every string is escaped. The stepping thread runs under `_supervise`: a failure is
printed, logged and the loop runs again; one tick takes at most `MAX_STEPS_PER_TICK` steps.

The control panel has a status (episode, step, reward, the agent's mode explained, and the
numbers behind selective exploration, `web.readout`) above three tabs:

- Run: play / pause / step / reset, speed, "pause on change detected", the event log (the
  last 20 events with episode and step), keyboard control, the legend (`web.legend`), layers
  and camera (top-down, follow the agent).
- Setup: scenario, method (by title), n and active_epsilon, the side-by-side comparison (R-MAX
  without transfer as a ghost agent on the same edits), what a click does.
- Plots: reward per episode (both agents when comparing), and the watched state's sensor
  readings and change probability (the paper's Figure 1).

The change-probability plot uses, when the agent has one, `agent.change_probability(state)`
(the detector's current probability for a state); otherwise it shows the probabilities of the
`ChangeDetected` events, which are all an agent without that method reports.
"""

from __future__ import annotations

import contextlib
import errno
import socket
import sys
import threading
import time
import traceback
from collections import deque
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import viser

from seapot.driver import Driver
from seapot.events import ChangeDetected, EpisodeEnded, Event, EventBus, ExplorationStep, StepTaken
from seapot.exceptions import ConfigError
from voxelhome.blocks import AIR, BLOCKS, OBSTACLE
from voxelhome.errors import WorldEditError
from voxelhome.world import FEET, HEADING_DX, HEADING_DY
from web.checks import edit_problem
from web.gate import AUTO, Gate, Inbox, default_origins, guarded_server, is_loopback, normalize_origin, resolve_token
from web.ghost import Ghost
from web.legend import legend_html
from web.methods import AgentFactory, method_names, method_title
from web.raycast import agent_hit, raycast
from web.readout import RunReadout, explain_mode
from web.safety import RateLimiter, TokenBucket, finite_number, md_escape
from web.scenarios import ViewerScenario, house_scenarios, resolve_scenario, scenario_files
from web.scene import LAYER_LABELS, HouseScene, LayerToggles, cell_center
from web.warmup import warm_up

HISTORY_CAP = 400  # readings kept per state for the change plot
PLOT_PERIOD = 0.25  # seconds between plot refreshes while playing
SPEED_RANGE = (1, 200)  # agent steps per second (the slider's range; `seapot serve --speed`)
MAX_STEPS_PER_TICK = SPEED_RANGE[1] // 4  # the stepping loop never takes more at once (it holds the run lock)
# What one client may do, per second and in a burst (web.safety.RateLimiter): clicks that edit
# the house; other actions (buttons, hotkeys, checkboxes, menus); slider values while dragging.
# The whole server takes at most SERVER_RATE_FACTOR times that from all clients together.
RATES = {"edit": (4.0, 8), "action": (10.0, 20), "value": (30.0, 60)}
SERVER_RATE_FACTOR = 4
RESTART_COST = 10  # a restart (Reset, Apply) costs this many actions: at most one a second, sustained
NOTICE_INTERVAL = 3.0  # seconds between notices to one client about what it sent
STEPPER_FAILURES = (3, 10.0)  # this many failures of the stepping thread within this many seconds pause the run
RAY_LIMIT = 1e6  # a click's ray: coordinates beyond this are not the house's space
COMPARE_METHOD = "rmax"  # the side-by-side ghost: learning from nothing, on the same edits
PICK_UP, PUT_DOWN = 3, 4  # voxelhome.Actions
# Keyboard control, MiniGrid's manual control: (what, the button's label, hotkeys). viser's own
# keyboard camera controls also take the arrows (the camera turns a little with each press; viser
# has no server-side switch for them), so I / J / L do the same without touching the camera.
KEYS = (("forward", "forward (up / I)", ("arrowup", "I")), ("left", "turn left (left / J)", ("arrowleft", "J")),
        ("right", "turn right (right / L)", ("arrowright", "L")), ("use", "pick up / put down (space)", ("space",)))


class PortInUseError(ConfigError):
    """The requested port cannot be had: taken, or refused for lack of permission."""


def check_port_free(host: str, port: int) -> None:
    """Raise `PortInUseError` when `host:port` cannot be listened on, saying why.

    Probed with SO_REUSEADDR, as a server binds, so a port left in TIME_WAIT by a server that
    just stopped counts as free.
    """
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind((host, port))
        except OSError as exc:
            if exc.errno in (errno.EACCES, errno.EPERM):
                raise PortInUseError(
                    f"port {port} on {host} needs privileges this user lacks ({exc.strerror}; ports below 1024 "
                    f"are reserved); choose another with --port (--port 0 picks a free one)"
                ) from None
            if exc.errno == errno.EADDRNOTAVAIL:
                raise PortInUseError(f"cannot listen on {host}: no such address on this machine "
                                     f"({exc.strerror}); try --host 127.0.0.1 or 0.0.0.0") from None
            raise PortInUseError(
                f"port {port} on {host} is taken ({exc.strerror}); stop whatever uses it or choose "
                f"another with --port (--port 0 picks a free one)"
            ) from None


def free_port(host: str = "127.0.0.1") -> int:
    """A port nothing listens on right now."""
    with socket.socket(socket.AF_INET6 if ":" in host else socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind((host, 0))
        return int(s.getsockname()[1])


def public_address() -> str:
    """This machine's address on its network (the one other machines reach), else 127.0.0.1.

    A UDP socket "connected" to an outside address picks the interface a packet would leave
    by; nothing is sent.
    """
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect(("192.0.2.1", 9))  # TEST-NET-1: never routed anywhere real
            return str(s.getsockname()[0])
        except OSError:
            return "127.0.0.1"


def page_address(host: str, port: int) -> str:
    """The address to open for a server listening on `host`: a wildcard becomes this machine's."""
    if host in ("0.0.0.0", ""):
        host = public_address()
    elif host == "::":
        host = "[::1]"
    elif ":" in host:
        host = f"[{host}]"
    return f"http://{host}:{port}"


def n_max(world) -> int:
    """The largest closure size n worth offering: enough steps to reach any cell of the house
    from any other (moves plus the turns on the way), beyond which the closure stops growing."""
    return int(world.width + world.depth + 2)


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


class _Steered:
    """The agent, with its next action chosen by a person (keyboard control).

    The agent still acts (so its own bookkeeping stays as it expects) and observes the outcome
    (so it learns from what the person did); only the action taken is the person's.
    """

    def __init__(self, agent, action: int) -> None:
        self._agent, self._action = agent, int(action)

    def act(self, state: int) -> int:
        self._agent.act(state)
        return self._action

    @property
    def mode(self) -> str:
        return "manual"

    def __getattr__(self, name):
        return getattr(self._agent, name)


def clamp_speed(value, fallback: float = 6.0) -> float:
    """A speed the stepping loop can run at: finite, within `SPEED_RANGE`; `fallback` when
    `value` is not a finite number (NaN, infinity, a string)."""
    f = finite_number(value)
    if f is None:
        f = fallback
    lo, hi = SPEED_RANGE
    return float(min(max(f, lo), hi))


class ViewerApp:
    """The viewer: serve it with `start()`, stop it with `close()`.

    Args:
        scenario: what to run first (see `web.scenarios`).
        agent_factory: `(env, method, params) -> Agent`; by default the scenario makes the agent
            through the registry, as `seapot run` does.
        shadows: let the lights cast shadows (slow in software WebGL; tests turn them off).
        speed: agent steps per second while playing.
        playing: start playing at once.
        compare: run R-MAX without transfer beside the agent (a ghost on the same edits).
        warm: warm the numba kernels before the first step (`web.warmup`).
    """

    def __init__(
        self,
        scenario: ViewerScenario | None = None,
        agent_factory: AgentFactory | None = None,
        shadows: bool = True,
        speed: float = 6.0,
        playing: bool = True,
        compare: bool = False,
        warm: bool = True,
    ) -> None:
        self.scenario = scenario or resolve_scenario(None)
        self.agent_factory = agent_factory
        self.shadows = shadows
        self._speed = clamp_speed(speed)
        self.playing = playing
        self.compare = compare
        self.warm = warm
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
        self.ghost: Ghost | None = None
        self.stats = RunStats()
        self.readout = RunReadout(1)
        self.events: deque[Event] = deque(maxlen=2000)  # recent non-step events, for tests and the readout
        self.ready = threading.Event()  # set once the first run is built (or failed to be)
        self.warmup_report: dict | None = None
        self.pause_on_change = False
        self.top_down = False
        self.follow = False
        self._start_error: BaseException | None = None
        self._pause_now = False
        self._history: dict[int, deque] = {}
        self._watched_change: int | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._gui: dict[str, object] = {}
        self._choices: dict[str, str] = {}
        self._method_titles: dict[str, str] = {}
        self._plots_dirty = True
        self._last_plot = 0.0
        self._gui_stale = False
        self._closed = False
        self._followed: tuple[float, float] | None = None
        self._in_plots_tab = False
        # Serving others (start): where, with which token; what clients may send (web.gate, web.safety).
        self.host = "127.0.0.1"
        self.token: str | None = None
        self.gate: Gate | None = None
        self.inbox: Inbox | None = None
        self._inputs: dict[str, tuple[str, object]] = {}  # GUI handle uuid -> (key in _gui, handle)
        self._commands: dict[str, object] = {}  # command uuid -> handle
        self._limits = {kind: RateLimiter(rate, burst, NOTICE_INTERVAL) for kind, (rate, burst) in RATES.items()}
        self._server_limits = {kind: TokenBucket(rate * SERVER_RATE_FACTOR, burst * SERVER_RATE_FACTOR)
                               for kind, (rate, burst) in RATES.items()}
        self._complaints = RateLimiter(1.0 / NOTICE_INTERVAL, 2)  # refusals of bad values reported per client
        self._notices: deque[tuple[int | None, str]] = deque(maxlen=200)  # (client, text), shown by the loop
        self._restarting = threading.Lock()  # one restart from the page at a time
        self._stepper_lock = threading.Lock()
        self._failures: deque[float] = deque(maxlen=STEPPER_FAILURES[0])

    @property
    def speed(self) -> float:
        """Agent steps per second while playing; always finite and within `SPEED_RANGE`
        (a value outside is clamped, one that is not a number leaves the speed as it was)."""
        return self._speed

    @speed.setter
    def speed(self, value) -> None:
        self._speed = clamp_speed(value, self._speed)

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
        try:
            extra = {normalize_origin(o) for o in origins}
        except ValueError as exc:
            raise ConfigError(f"--allow-origin: {exc}") from None
        if port == 0:
            port = free_port(host if host not in ("", "0.0.0.0") else "127.0.0.1")
        check_port_free(host, port)
        self.host, self.token = host, resolve_token(host, token)
        self.gate = Gate(port, default_origins(host, port) | extra, self.token)
        server = guarded_server(host, port, self.gate, label="seapot", verbose=False)
        self.server = server
        try:
            self._setup_server(server)
            if wait:
                self.wait_ready()
        except BaseException:
            self.close()
            raise
        return page_address(host, port) + (f"/?token={self.token}" if self.token else "")

    @property
    def exposed(self) -> bool:
        """True when other machines can reach the viewer (and so edit the house)."""
        return not is_loopback(self.host)

    def exposure_markdown(self) -> str:
        """The page's line saying who else can edit (empty when only this machine can connect)."""
        if not self.exposed:
            return ""
        where = md_escape(self.host or "all interfaces")
        if self.token:
            return f"**Served on {where}: anyone with the link can edit** (the link holds the token)."
        return f"**Served on {where} without a token: anyone who can reach it can edit.**"

    def wait_ready(self, timeout: float = 300.0) -> None:
        """Block until the first run is built; raise what building it raised."""
        if not self.ready.wait(timeout):
            raise TimeoutError("the viewer's agent was not ready in time")
        if self._start_error is not None:
            raise self._start_error

    def _setup_server(self, server: viser.ViserServer) -> None:
        server.gui.configure_theme(control_width="medium", dark_mode=False, show_logo=False, show_share_button=False)
        server.scene.configure_default_lights(cast_shadow=self.shadows)
        # Everything is drawn unlit (web.glb); an environment map would only stall software
        # WebGL for seconds while it is prefiltered.
        server.scene.configure_environment_map(None)
        server.scene.set_up_direction("+z")
        self.scene = HouseScene(server)
        self._build_gui()
        # The house as the agent will first see it, drawn before the agent exists.
        preview = self.scenario.make_env()
        preview.reset(seed=0)
        self.scene.bind(preview, EventBus(), None)
        self.env = preview
        self._frame_camera()
        self._refresh_gui(force=True)
        server.scene.on_click()(lambda ev: self._on_click(ev, remove=self._click_removes()))
        server.scene.on_click(modifier="shift")(lambda ev: self._on_click(ev, remove=True))
        self._guard_inbox(server)
        self._thread = threading.Thread(target=self._prepare_and_loop, name="seapot-viewer-stepper", daemon=True)
        self._thread.start()

    def _prepare_and_loop(self) -> None:
        try:
            if not self._stop.is_set():
                self.restart()  # warms the kernels first (web.warmup)
        except BaseException as exc:  # shown on the page; start(wait=True) raises it
            self._start_error = exc
            self.stats.last_event = f"cannot start the run: {exc}"
            self.playing = False
            self._refresh_gui(force=True)
        finally:
            self.ready.set()
        self._supervise()

    def _supervise(self) -> None:
        """Run the stepping loop; when it fails, say so (page and stderr) and run it again.

        A run that keeps failing (`STEPPER_FAILURES`) is paused rather than retried for ever;
        Play tries again.
        """
        while not self._stop.is_set():
            try:
                self._loop()
            except BaseException as exc:  # never silently dead
                self._stepper_failed(exc)
                self._stop.wait(0.05)

    def _stepper_failed(self, exc: BaseException) -> None:
        now = time.monotonic()
        self._failures.append(now)
        limit, window = STEPPER_FAILURES
        paused = len(self._failures) == limit and now - self._failures[0] <= window
        what = f"{type(exc).__name__}: {exc}"
        print("seapot viewer: the stepping thread failed; restarting it\n"
              + "".join(traceback.format_exception(type(exc), exc, exc.__traceback__)), file=sys.stderr, flush=True)
        try:
            if paused:
                self._failures.clear()
                self.playing = False
                self._sync_play_button()
                self._note(f"stepping failed ({what}) {limit} times in {window:g} s: paused; press Play to try again")
            else:
                self._note(f"stepping failed ({what}); restarted")
        except Exception as again:  # the page could not be told: stderr has it
            print(f"seapot viewer: could not show the failure on the page: {type(again).__name__}: {again}",
                  file=sys.stderr, flush=True)

    def _ensure_stepper(self) -> None:
        """Start the stepping thread again if it is not running (it should always be)."""
        with self._stepper_lock:
            if self._closed or self.server is None or self._stop.is_set():
                return
            if self._thread is not None and self._thread.is_alive():
                return
            self._thread = threading.Thread(target=self._supervise, name="seapot-viewer-stepper", daemon=True)
            self._thread.start()
        print("seapot viewer: the stepping thread had stopped; started it again", file=sys.stderr, flush=True)
        self._note("the stepping thread had stopped; started it again")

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
    def restart(self, scenario: ViewerScenario | None = None, method: str | None = None,
                params: dict | None = None, compare: bool | None = None) -> None:
        """Start over in a pristine source world, with a new agent of `method`.

        Raises:
            ConfigError: from the factory, for an unknown method or bad parameters.
        """
        scenario = scenario or self.scenario
        method = method or self.method
        params = {**self.params, **(params or {})}
        compare = self.compare if compare is None else compare
        # Built before taking the run lock: the page and the current run stay live meanwhile.
        if self.warm and self.agent_factory is None:  # a method's first run compiles its kernels here
            spent = warm_up(scenario, [method] + ([COMPARE_METHOD] if compare else []), params)
            if spent:
                self.warmup_report = spent
        bus = EventBus()
        env, agent, driver, schedule = scenario.start(method, params, bus, self.agent_factory)
        ghost = Ghost.start(scenario, COMPARE_METHOD, params, on_episode=self._mark_dirty) if compare else None
        with self.run_lock:
            reframe = self.driver is None or scenario is not self.scenario
            if self.env is not None:
                self.env.close()
            if self.ghost is not None:
                self.ghost.close()
            self.scenario, self.method, self.params, self.compare = scenario, method, params, compare
            self.env, self.agent, self.bus, self.driver, self.schedule = env, agent, bus, driver, schedule
            self.ghost = ghost
            self.stats = RunStats()
            self.readout = RunReadout(_n_states(env), self._state_text)
            self.events.clear()
            self._history.clear()
            self._watched_change = None
            self._pause_now = False
            bus.subscribe(self._on_event)
            bus.subscribe(self.readout)
            self.scene.bind(env, bus, agent)
            if reframe:
                self._frame_camera()
            if schedule is not None:
                with env.unwrapped.world.lock:
                    schedule.apply_due(driver)  # what the file scripts for before the first step
            driver.reset()
            self.scene.show_ghost(*((ghost.env.unwrapped, ghost.state) if ghost is not None else (None, None)))
            self.scene.show_state(driver.state)
            self.scene.flush()
            self._record_reading(driver.state, None)
            self._sync_setup_gui()
            self._plots_dirty = True
            self._refresh_gui(force=True)

    def _mark_dirty(self) -> None:
        self._plots_dirty = True

    def camera_pose(self, top_down: bool | None = None) -> dict:
        """Where the camera goes to frame the house: position, look_at, up, fov (radians)."""
        top_down = self.top_down if top_down is None else top_down
        world = self.env.unwrapped.world
        W, D = world.width, world.depth
        cx, cy = W / 2, -D / 2
        size = max(W, D)
        if top_down:  # straight down, north up (a hair south of vertical keeps the orbit defined)
            return {"position": (cx + 0.2 * size, cy - 0.02 * size, 1.45 * size + 4),
                    "look_at": (cx + 0.2 * size, cy, 0.5),
                    "up": (0.0, 0.0, 1.0), "fov": 55.0 * np.pi / 180.0}
        # The control panel covers the right of the page: look a little right of the centre.
        return {"position": (cx, cy - 0.95 * size - 1, 1.25 * size + 3), "look_at": (cx + 0.2 * size, cy, 0.5),
                "up": (0.0, 0.0, 1.0), "fov": 55.0 * np.pi / 180.0}

    def _frame_camera(self) -> None:
        """Frame the house for pages that open from now on and for every open page."""
        pose = self.camera_pose()
        cam = self.server.initial_camera
        cam.look_at = pose["look_at"]
        cam.position = pose["position"]
        cam.up = pose["up"]
        cam.fov = pose["fov"]
        for client in list(self.server.get_clients().values()):
            _place_camera(client, pose)
        self._followed = None

    def step(self, n: int = 1, action: int | None = None) -> int:
        """Advance the agent by `n` steps (whether playing or not); returns the steps taken.

        `action`: take this action instead of the agent's (keyboard control; the agent still
        observes what happened). Stops early when "pause on change detected" pauses the run.
        """
        taken = 0
        with self.run_lock:
            if self.driver is None:
                return 0
            world = self.env.unwrapped.world
            for _ in range(n):
                if self._stop.is_set():
                    break
                with world.lock:
                    if self.schedule is not None:
                        self.schedule.apply_due(self.driver)  # scripted edits, as the headless runner does
                    agent = self.driver.agent
                    if action is not None:
                        self.driver.agent = _Steered(agent, action)
                    try:
                        res = self.driver.step()  # after an episode's end, this starts the next one
                    finally:
                        self.driver.agent = agent
                    self._record_reading(res.next_state, res.info.get("distance"))
                if self.ghost is not None:
                    self.ghost.step()
                    self.scene.show_ghost(self.ghost.env.unwrapped, self.ghost.state)
                self.stats.step = self.driver.t
                self.stats.reward = self.driver.total_reward
                self.stats.total_steps += 1
                taken += 1
                if self._pause_now:
                    self._pause_now = False
                    self.playing = False
                    self._sync_play_button()
                    break
            self.scene.flush()
        self._refresh_gui(force=not self.playing)
        return taken

    def manual(self, what: str) -> str:
        """Keyboard control: "forward", "left", "right" or "use" (pick up or put down)."""
        with self.run_lock:
            if self.driver is None:
                return "the agent is not ready yet"
            self.pause()
            if what == "use":
                action = PUT_DOWN if self.scene.carrying() else PICK_UP
            else:
                action = {"forward": 0, "left": 1, "right": 2}[what]
            self.step(1, action=action)
            return f"you: {what}"

    def play(self) -> None:
        self._failures.clear()
        self.playing = True
        self._sync_play_button()
        self._ensure_stepper()

    def pause(self) -> None:
        self.playing = False
        self._sync_play_button()

    def _loop(self) -> None:
        """Step while playing, at `speed`; at most `MAX_STEPS_PER_TICK` steps at once, so the
        run lock is never held for long (a page's action, or Ctrl-C, waits a tick at most).
        A failure propagates to `_supervise`, which reports it and runs this again."""
        last = time.perf_counter()
        budget = 0.0
        while not self._stop.is_set():
            now = time.perf_counter()
            dt, last = min(now - last, 0.25), now
            speed = clamp_speed(self.speed)
            if self.playing and self.driver is not None:
                budget = min(budget + dt * speed, max(1.0, speed * 0.25))
                n = min(int(budget), MAX_STEPS_PER_TICK)
                if n:
                    budget -= n
                    self.step(n)
            else:
                budget = 0.0
            self._show_notices()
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
            if self.pause_on_change:
                self._pause_now = True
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
            WorldEditError: outside the house, on the agent, the cell is taken, or the block
                would make the task impossible (on a task landmark, or cutting one off).
        """
        with self.run_lock:
            if self.driver is None:
                raise WorldEditError("the agent is still being prepared; edit the house in a moment")
            world = self.env.unwrapped.world
            x, y = _cell(world, x, y)
            with world.lock:
                if world.inside(x, y) and not world.is_blocked(x, y):
                    problem = edit_problem(self.env, x, y, block)
                    if problem is not None:
                        raise WorldEditError(problem)
                edit = world.place(x, y, block, FEET)
            if self.ghost is not None:
                self.ghost.queue_edit("place", x, y, block)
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
            x, y = _cell(world, x, y)
            with world.lock:
                edits = world.remove(x, y)
            if self.ghost is not None:
                self.ghost.queue_edit("remove", x, y)
        names = sorted({BLOCKS[e.block].name for e in edits})
        text = f"removed {', '.join(names)} at ({x}, {y})"
        self._note(text)
        return text

    def edit_from_ray(self, origin, direction, remove: bool = False) -> str:
        """Apply the edit a click along this ray asks for; returns what happened.

        Dropping puts an obstacle on the face that was hit (on the floor, or against a wall's
        side); removing clears the column that was hit. The floor itself is never removed.

        Raises:
            WorldEditError: the click cannot be turned into an edit (and why), also when the
                ray is not one (not three finite numbers each, or no direction).
        """
        origin, direction = _ray(origin), _ray(direction)
        if origin is None or direction is None or not np.any(direction):
            raise WorldEditError("that click's ray is not a ray through the house; nothing was edited")
        with self.run_lock:
            if self.driver is None:
                raise WorldEditError("the agent is still being prepared; edit the house in a moment")
            world = self.env.unwrapped.world
            with world.lock:
                hit = raycast(world.voxels, origin, direction)
                ax, ay, _ = self.agent_pose()
                t_agent = agent_hit(origin, direction, (ax, ay))
                if t_agent is not None and (hit is None or t_agent < hit.distance):
                    raise WorldEditError(f"that is the agent, at ({ax}, {ay}); click a floor cell beside it")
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
        except (WorldEditError, ValueError, TypeError) as exc:
            try:
                event.client.add_notification("Cannot edit there", str(exc), auto_close_seconds=4.0, color="red")
            except Exception:
                pass
            self._note(f"edit refused: {exc}")

    # -- what clients send (on viser's event loop: nothing here may block) ---------------------
    def _guard_inbox(self, server: viser.ViserServer) -> None:
        """Check every message a client sends before viser acts on it (`web.gate.Inbox`)."""
        from viser import _messages as vm

        for key, handle in self._gui.items():
            if isinstance(handle, (viser.GuiButtonHandle, viser.GuiCheckboxHandle, viser.GuiDropdownHandle,
                                   viser.GuiSliderHandle)):
                self._inputs[handle._impl.uuid] = (key, handle)
            elif isinstance(handle, viser.CommandHandle):
                self._commands[handle._impl.uuid] = handle
        self._vm = vm
        self.inbox = Inbox(server, self._accept_message,
                           (vm.GuiUpdateMessage, vm.CommandTriggerMessage, vm.ScenePointerMessage,
                            vm.ViewerCameraMessage))

        @server.on_client_disconnect
        def _(client) -> None:
            for limiter in (*self._limits.values(), self._complaints):
                limiter.forget(client.client_id)

    def _accept_message(self, client_id: int, message) -> bool:
        """Whether viser may act on `message` from `client_id`: a known input with a valid
        value, a known command, a click with a real ray; and within the client's rate."""
        vm = self._vm
        if isinstance(message, vm.ViewerCameraMessage):
            return True  # the client's own camera (viser keeps it per client)
        if isinstance(message, vm.ScenePointerMessage):
            if message.event_type != "click":
                return False
            if _ray(message.ray_origin or ()) is None or _ray(message.ray_direction or ()) is None:
                self._complain(client_id, "refused a click whose ray is not three finite numbers")
                return False
            return self._within_rate(client_id, "edit")
        if isinstance(message, vm.CommandTriggerMessage):
            return message.uuid in self._commands and self._within_rate(client_id, "action")
        # A GUI update that sets a value (web.gate.Inbox has let nothing else through).
        entry = self._inputs.get(message.uuid)
        if entry is None:
            return False
        key, handle = entry
        kind = "value" if isinstance(handle, viser.GuiSliderHandle) else "action"
        if not self._within_rate(client_id, kind, RESTART_COST if key in ("reset", "apply") else 1):
            self._resync(client_id, handle)
            return False
        sent = message.updates["value"]
        value, problem = self._check_value(handle, sent)
        if problem is not None:
            label = handle.label if hasattr(handle, "label") else key
            self._complain(client_id, f"{label} = {repr(sent)[:200]} refused: {problem}")
        if value is None:
            self._resync(client_id, handle)
            return False
        if value != sent or type(value) is not type(sent):
            message.updates["value"] = value
            self._resync(client_id, handle, value)
        return True

    @staticmethod
    def _check_value(handle, value) -> tuple[object | None, str | None]:
        """(the value to take, what was wrong with the one sent): None to take nothing."""
        if isinstance(handle, viser.GuiButtonHandle):
            return (True, None) if value is True else (None, "a button sends only a press")
        if isinstance(handle, viser.GuiCheckboxHandle):
            return (value, None) if isinstance(value, bool) else (None, "not true or false")
        if isinstance(handle, viser.GuiDropdownHandle):
            if isinstance(value, str) and value in handle.options:
                return value, None
            return None, "not one of its options"
        if isinstance(handle, viser.GuiSliderHandle):
            f = finite_number(value)
            if f is None:
                return None, "not a finite number"
            lo, hi = float(handle.min), float(handle.max)
            clamped = min(max(f, lo), hi)
            clamped = int(round(clamped)) if isinstance(handle.value, int) else clamped
            return clamped, (None if lo <= f <= hi else f"outside {lo:g}..{hi:g}; set to {clamped:g}")
        return None, "not an input of this viewer"

    def _within_rate(self, client_id: int, kind: str, cost: float = 1.0) -> bool:
        """The client's bucket and the server's both have `cost` tokens for this kind of message."""
        limiter = self._limits[kind]
        if limiter.allow(client_id, cost):
            if self._server_limits[kind].take(cost):
                return True
            limiter.drop(client_id)
        return False

    def _complain(self, client_id: int, text: str) -> None:
        """Say what was refused, at most one complaint per interval per client."""
        if self._complaints.allow(client_id):
            self._notices.append((client_id, text))

    def _resync(self, client_id: int, handle, value=None) -> None:
        """Show the sending page the value the server holds (its own widget shows what it sent)."""
        client = self.server.get_clients().get(client_id) if self.server is not None else None
        if client is None:
            return
        value = handle.value if value is None else value
        if isinstance(handle, viser.GuiButtonHandle):
            return
        with contextlib.suppress(Exception):
            client._websock_connection.queue_message(self._vm.GuiUpdateMessage(handle._impl.uuid, {"value": value}))

    def _show_notices(self) -> None:
        """The notices the message checks left (they run where nothing may block): in the event
        log, and to the page concerned. Drops for rate are told at most once per interval."""
        for kind, limiter in self._limits.items():
            what = "edits" if kind == "edit" else "actions"
            for client_id, dropped in limiter.due():
                self._notices.append((client_id, f"too many {what} from one page: {dropped} dropped "
                                                 f"(at most {RATES[kind][0]:g} a second)"))
        while self._notices:
            client_id, text = self._notices.popleft()
            self._note(text)
            client = self.server.get_clients().get(client_id) if self.server is not None else None
            if client is not None:
                with contextlib.suppress(Exception):
                    client.add_notification("Refused", text, auto_close_seconds=5.0, color="orange")

    def _click_removes(self) -> bool:
        return self._gui_value("click", "drop obstacle") == "remove block"

    def _note(self, text: str) -> None:
        self.stats.last_event = text
        self.readout.note(self.stats.episode, self.stats.step, text)
        self._refresh_gui(force=True)

    def cell_ahead(self) -> tuple[int, int]:
        """The cell in front of the agent (may be outside the house or blocked)."""
        x, y, heading = self.env.unwrapped.pose(self.driver.state)
        return x + HEADING_DX[heading], y + HEADING_DY[heading]

    def agent_pose(self) -> tuple[int, int, int]:
        x, y, heading = self.env.unwrapped.pose(self.driver.state)
        return x, y, int(heading)

    # -- GUI -------------------------------------------------------------------------------
    def _build_gui(self) -> None:
        gui = self.server.gui
        g = self._gui
        if self.exposed:
            g["exposure"] = gui.add_markdown(self.exposure_markdown())
        g["status"] = gui.add_markdown("*Preparing the agent...*")
        tabs = gui.add_tab_group()
        g["tabs"] = tabs
        with tabs.add_tab("Run"):
            g["play"] = gui.add_button("Pause" if self.playing else "Play")
            g["step"] = gui.add_button("Step")
            g["reset"] = gui.add_button("Reset (source world, new agent)")
            g["speed"] = gui.add_slider("Steps / s", min=SPEED_RANGE[0], max=SPEED_RANGE[1], step=1,
                                        initial_value=min(max(self.speed, SPEED_RANGE[0]), SPEED_RANGE[1]))
            g["pause_on_change"] = gui.add_checkbox("Pause on change detected", initial_value=self.pause_on_change)
            with gui.add_folder("Event log (newest first)"):
                g["log"] = gui.add_markdown(self.readout.log_markdown())
            with gui.add_folder("Keyboard: take over the agent", expand_by_default=False):
                gui.add_markdown("**Up** (or **I**) forward, **left / right** (or **J / L**) turn, **space** pick up "
                                 "or put down: each key pauses the run and takes that step; the agent learns "
                                 "from what you do. The arrows also turn the camera a little (viser's own keys).")
                for what, label, _ in KEYS:
                    g[f"key_{what}"] = gui.add_button(label)
            with gui.add_folder("Legend"):
                g["legend"] = gui.add_html(legend_html())
            with gui.add_folder("View"):
                for key in LayerToggles.__dataclass_fields__:
                    g[f"layer_{key}"] = gui.add_checkbox(LAYER_LABELS[key], initial_value=getattr(LayerToggles(), key))
                g["top_down"] = gui.add_checkbox("Top-down view", initial_value=self.top_down)
                g["follow"] = gui.add_checkbox("Camera follows the agent", initial_value=self.follow)
                g["frame"] = gui.add_button("Frame the house")
        with tabs.add_tab("Setup"):
            self._choices = self._scenario_choices()
            g["scenario"] = gui.add_dropdown("Scenario", tuple(self._choices), initial_value=self._label(self.scenario))
            self._method_titles = self._method_choices()
            g["method"] = gui.add_dropdown("Method", tuple(self._method_titles),
                                           initial_value=self._title_of(self.method))
            n = int(self.params.get("n", 3))
            g["n"] = gui.add_slider("SEAPoT n (closure steps)", min=1, max=max(n_max(self.scenario.file.target_world), n),
                                    step=1, initial_value=n)
            g["active_epsilon"] = gui.add_slider("SEAPoT active exploration (epsilon)", min=0.0, max=1.0, step=0.01,
                                                 initial_value=float(self.params.get("active_epsilon", 0.0)))
            g["compare"] = gui.add_checkbox(f"Side by side: {method_title(COMPARE_METHOD)} as a ghost",
                                            initial_value=self.compare)
            g["apply"] = gui.add_button("Apply and restart")
            gui.add_markdown("*Mode* is which policy chose the agent's last action: **source** (the source "
                             "policy), **explore** (exploring a sub-space), **local** (a solved local policy), "
                             "**learn** (no transfer), **manual** (you).")
            with gui.add_folder("Edit"):
                g["click"] = gui.add_dropdown("Click does", ("drop obstacle", "remove block"),
                                              initial_value="drop obstacle")
                gui.add_markdown("Click a floor cell to drop an obstacle; **shift-click** a block to remove it. "
                                 "Obstacles on the task's landmarks, or that cut the agent off from them, are "
                                 "refused.")
        with tabs.add_tab("Plots") as plots_tab:
            g["plots_tab"] = plots_tab
            self._in_plots_tab = True
            g["watch"] = gui.add_dropdown("Change plot shows", ("last change, else current", "current state"),
                                          initial_value="last change, else current")
            self._add_reward_plot()
            g["change_plot"] = gui.add_uplot(
                (np.zeros(1), np.zeros(1), np.zeros(1)),
                ({"label": "visit"}, {"label": "sensor", "stroke": "#d22", "width": 2, "scale": "d"},
                 {"label": "P(change)", "stroke": "#23d", "width": 2, "scale": "p"}),
                title="Watched state", scales={"x": {"time": False}, "p": {"range": [0, 1], "auto": False},
                                               "d": {"auto": True}},
                axes=({"incrs": INTEGER_INCRS}, {"scale": "d", "label": "sensor", "size": 56},
                      {"scale": "p", "side": 1, "label": "P(change)"}),
                aspect=1.6)
            self._in_plots_tab = False
        self._wire_gui()

    def _add_reward_plot(self) -> None:
        """The reward plot: one series per agent (two when comparing side by side)."""
        series = [{"label": "episode"}, {"label": self._title_of(self.method), "stroke": "#2a6", "width": 2}]
        if self.compare:
            series.append({"label": method_title(COMPARE_METHOD), "stroke": "#999", "width": 2, "dash": [6, 4]})
        old = self._gui.get("reward_plot")
        if old is not None and [s.get("label") for s in old.series] == [s["label"] for s in series]:
            return
        outer = contextlib.nullcontext() if self._in_plots_tab else self._gui["plots_tab"]
        with outer:
            handle = self.server.gui.add_uplot(
                tuple(np.zeros(0) for _ in series), tuple(series),
                title="Reward per episode", scales={"x": {"time": False}}, aspect=1.6,
                # Integer ticks for episodes; room for "-1,000" on the reward axis.
                axes=({"incrs": INTEGER_INCRS, "label": "episode"}, {"size": 64, "label": "reward"}),
                padding=(14, 12, 0, 0),  # the top tick's label is not cut off
                order=old.order if old is not None else None)
        if old is not None:
            old.remove()
        self._gui["reward_plot"] = handle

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
            self._restart_from_gui(self.scenario, self.method, self.params, self.compare)

        @g["speed"].on_update
        def _(_) -> None:
            self.speed = g["speed"].value  # clamped (and checked before: _check_value)

        @g["pause_on_change"].on_update
        def _(_) -> None:
            self.pause_on_change = bool(g["pause_on_change"].value)

        @g["apply"].on_click
        def _(_) -> None:
            label, title = g["scenario"].value, g["method"].value
            if label not in self._choices or title not in self._method_titles:  # the menus' own options only
                self._note(f"refused: scenario {label!r} / method {title!r} is not on the menu")
                return
            params = {"n": int(g["n"].value), "active_epsilon": float(g["active_epsilon"].value)}
            try:
                scenario = self.scenario if self._label(self.scenario) == label else \
                    resolve_scenario(self._choices[label])
            except ConfigError as exc:
                self._note(f"cannot load the scenario: {exc}")
                return
            self._restart_from_gui(scenario, self._method_titles[title], params, bool(g["compare"].value))

        for key in LayerToggles.__dataclass_fields__:
            handle = g[f"layer_{key}"]
            handle.on_update(lambda _, key=key, handle=handle: self.scene.set_toggles(**{key: handle.value}))

        @g["top_down"].on_update
        def _(_) -> None:
            self.top_down = bool(g["top_down"].value)
            self._frame_camera()

        @g["follow"].on_update
        def _(_) -> None:
            self.follow = bool(g["follow"].value)
            self._followed = None
            self._follow_agent()

        @g["frame"].on_click
        def _(_) -> None:
            self._frame_camera()

        for what, _, hotkeys in KEYS:
            g[f"key_{what}"].on_click(lambda _, what=what: self.manual(what))
            for key in hotkeys:
                command = self.server.gui.add_command(f"Agent: {what}", hotkey=key)
                command.on_trigger(lambda _, what=what: self.manual(what))
                g[f"command_{key}"] = command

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

    def _method_choices(self) -> dict[str, str]:
        """Menu entry (the method's title) -> method name."""
        names = method_names()
        if self.method not in names:
            names = [self.method, *names]
        return {method_title(name): name for name in names}

    def _title_of(self, method: str) -> str:
        return next((t for t, n in self._method_titles.items() if n == method), method_title(method))

    @staticmethod
    def _label(scenario: ViewerScenario) -> str:
        return f"file: {Path(scenario.name).name}" if scenario.name.endswith(".toml") else scenario.name

    def _restart_from_gui(self, scenario, method, params, compare=None) -> None:
        if not self._restarting.acquire(blocking=False):  # pages asking again meanwhile are told so
            self._note("a restart is already under way; wait for it")
            return
        try:
            self.restart(scenario, method, params, compare)
        except ConfigError as exc:
            self._note(f"cannot restart: {exc}")
        finally:
            self._restarting.release()
        self._ensure_stepper()

    def _sync_setup_gui(self) -> None:
        """After a restart: the reward plot's series and the n slider's range fit the new run."""
        g = self._gui
        if "n" in g:
            n = int(self.params.get("n", g["n"].value))
            g["n"].max = max(n_max(self.env.unwrapped.world), n)
            g["n"].value = n
        if "reward_plot" in g:
            self._add_reward_plot()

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

    def status_markdown(self) -> str:
        """The status above the tabs."""
        s = self.stats
        title = md_escape(self.scenario.title)  # a scenario file's words, a method's name: text, not Markdown
        if self.driver is None:
            return (f"**{title}**  \n*Preparing the agent (the first start compiles numba kernels)...*"
                    + (f"  \n{md_escape(s.last_event)}" if s.last_event != "-" else ""))
        mode = getattr(self.agent, "mode", "-")
        ghost = ""
        if self.ghost is not None:
            ghost = (f"  \nghost: {md_escape(method_title(self.ghost.method))} · episode {self.ghost.driver.episode} · "
                     f"reward {self.ghost.driver.total_reward:.0f}")
        return (
            f"**{title}**  \n"
            f"{md_escape(self._title_of(self.method))} · episode **{s.episode}** · step **{s.step}** · "
            f"reward **{s.reward:.0f}**  \n"
            f"mode **{md_escape(explain_mode(mode))}**  \n"
            f"{self.readout.numbers()}{ghost}"
        )

    def _refresh_gui(self, force: bool = False) -> None:
        """Update the readout and plots; throttled unless forced (the loop catches up later)."""
        now = time.perf_counter()
        if not force and now - self._last_plot < PLOT_PERIOD:
            self._gui_stale = True
            return
        self._last_plot = now
        self._gui_stale = False
        with self.run_lock:
            if "status" not in self._gui:
                return
            self._gui["status"].content = self.status_markdown()
            if self.driver is None:
                return
            log = self.readout.log_markdown()
            if log != self._gui["log"].content:  # most refreshes bring no new event
                self._gui["log"].content = log
            self._follow_agent()
            if self._plots_dirty:
                self._plots_dirty = False
                self._update_plots()

    def _follow_agent(self) -> None:
        """Camera follow: shift every page's camera by the agent's move since the last time."""
        if not self.follow or self.driver is None:
            return
        x, y, _ = self.agent_pose()
        (cx, cy), = cell_center([(x, y)])
        if self._followed is None:
            pose = self.camera_pose()
            look = np.array(pose["look_at"], np.float64)
            offset = np.array(pose["position"]) - look
            pose = {**pose, "look_at": (cx, cy, 1.0), "position": tuple(np.array((cx, cy, 1.0)) + offset * 0.6)}
            for client in list(self.server.get_clients().values()):
                _place_camera(client, pose)
        elif self._followed != (cx, cy):
            dx, dy = cx - self._followed[0], cy - self._followed[1]
            for client in list(self.server.get_clients().values()):
                with contextlib.suppress(Exception):
                    cam = client.camera
                    look = np.asarray(cam.look_at) + (dx, dy, 0.0)
                    cam.position = np.asarray(cam.position) + (dx, dy, 0.0)  # moves look_at along
                    cam.look_at = look
        self._followed = (cx, cy)

    def reward_series(self) -> tuple[np.ndarray, ...]:
        """What the reward plot shows: episodes, then each agent's reward (NaN where not yet)."""
        runs = [self.stats.episode_rewards] + ([self.ghost.episode_rewards] if self.ghost is not None else [])
        n = max(len(r) for r in runs)
        out = [np.arange(n, dtype=np.float64)]
        for r in runs:
            col = np.full(n, np.nan)
            col[: len(r)] = r
            out.append(col)
        return tuple(out)

    def _update_plots(self) -> None:
        data = self.reward_series()
        plot = self._gui["reward_plot"]
        if len(plot.series) == len(data):
            plot.data = data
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


# uPlot tick increments: whole numbers only (episodes and visits are counted, not measured).
INTEGER_INCRS = tuple(float(m * 10 ** e) for e in range(7) for m in (1, 2, 5))


def _cell(world, x, y) -> tuple[int, int]:
    """(x, y) as a floor cell of `world`: whole numbers inside the house.

    Raises:
        WorldEditError: not whole numbers (a float, a bool, a string), or outside the house.
    """
    if not all(isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_)) for v in (x, y)):
        raise WorldEditError(f"({repr(x)[:40]}, {repr(y)[:40]}) is not a cell of the house (cells are whole numbers)")
    x, y = int(x), int(y)
    if not world.inside(x, y):
        raise WorldEditError(f"({x}, {y}) is outside the house (x 0..{world.width - 1}, y 0..{world.depth - 1})")
    return x, y


def _ray(vector) -> np.ndarray | None:
    """A click's ray origin or direction as three floats, or None when it is not three
    finite numbers within `RAY_LIMIT`."""
    try:
        values = list(vector)
    except TypeError:
        return None
    if len(values) != 3:
        return None
    numbers = [finite_number(v) for v in values]
    if any(v is None or abs(v) > RAY_LIMIT for v in numbers):
        return None
    return np.array(numbers, np.float64)


def _n_states(env) -> int:
    from seapot.envs.contract import contract

    return contract(env).n_states


def _place_camera(client, pose: dict) -> None:
    """Move one page's camera to `pose` (a page that has not reported its camera yet is skipped)."""
    with contextlib.suppress(Exception):
        with client.atomic():
            cam = client.camera
            cam.up_direction = pose["up"]
            cam.position = pose["position"]
            cam.look_at = pose["look_at"]
            cam.fov = pose["fov"]
