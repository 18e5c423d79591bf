"""Run control: the stepping thread, its speed, play / pause / step, keyboard steps, and the
supervision that keeps the thread alive.

Split out of `web.app` so everything that decides when the agent steps is one object. The
`Runner` owns the thread and its state (playing, speed, failures) and is given the app, whose
current run it steps under the run lock (then the world's lock). The thread first prepares the
run (`ViewerApp.restart`, which warms the numba kernels), then loops under `supervise`: a
failure is printed, logged and the loop runs again; one that keeps failing pauses the run. One
tick takes at most `MAX_STEPS_PER_TICK` steps, so the run lock is never held for long.
"""

from __future__ import annotations

import sys
import threading
import time
import traceback
from collections import deque

from web.safety import finite_number

PLOT_PERIOD = 0.25  # seconds between plot refreshes while playing
SPEED_RANGE = (1, 200)  # agent steps per second (the slider's range; `seapot serve --speed`)
MAX_STEPS_PER_TICK = SPEED_RANGE[1] // 4  # the stepping loop never takes more at once (it holds the run lock)
STEPPER_FAILURES = (3, 10.0)  # this many failures of the stepping thread within this many seconds pause the run
PICK_UP, PUT_DOWN = 3, 4  # voxelhome.Actions


def clamp_speed(value, fallback: float = 6.0) -> float:
    """A speed the stepping loop can run at: finite, within `SPEED_RANGE`; `fallback` when
    `value` is not a finite number (NaN, infinity, a string)."""
    f = finite_number(value)
    if f is None:
        f = fallback
    lo, hi = SPEED_RANGE
    return float(min(max(f, lo), hi))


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


class Runner:
    """Steps `app`'s current run: on its own thread while playing, or when asked."""

    def __init__(self, app, speed: float = 6.0, playing: bool = True) -> None:
        self.app = app
        self._speed = clamp_speed(speed)
        self.playing = playing
        self.thread: threading.Thread | None = None
        self.stop = threading.Event()
        self.ready = threading.Event()  # set once the first run is built (or failed to be)
        self.start_error: BaseException | None = None
        self._lock = threading.Lock()  # one thread (re)start at a time
        self._failures: deque[float] = deque(maxlen=STEPPER_FAILURES[0])
        self.owed = 0  # steps asked for while the first run was being prepared

    @property
    def speed(self) -> float:
        """Agent steps per second while playing; always finite and within `SPEED_RANGE`
        (a value outside is clamped, one that is not a number leaves the speed as it was)."""
        return self._speed

    @speed.setter
    def speed(self, value) -> None:
        self._speed = clamp_speed(value, self._speed)

    # -- the thread ------------------------------------------------------------------------
    def start(self) -> None:
        """Start the thread: prepare the first run, then step while playing."""
        self.thread = threading.Thread(target=self._prepare_and_loop, name="seapot-viewer-stepper", daemon=True)
        self.thread.start()

    def wait_ready(self, timeout: float = 300.0) -> None:
        """Block until the first run is built; raise what building it raised."""
        if not self.ready.wait(timeout):
            raise TimeoutError("the viewer's agent was not ready in time")
        if self.start_error is not None:
            raise self.start_error

    def join(self, timeout: float) -> None:
        """Stop stepping and wait (at most `timeout`) for the thread to end."""
        self.stop.set()
        if self.thread is not None:
            self.thread.join(timeout=timeout)

    def _prepare_and_loop(self) -> None:
        app = self.app
        try:
            if not self.stop.is_set():
                app.restart()  # warms the kernels first (web.warmup)
        except BaseException as exc:  # shown on the page; start(wait=True) raises it
            self.start_error = exc
            app.stats.last_event = f"cannot start the run: {exc}"
            self.playing = False
            app.display.refresh(force=True)
        finally:
            self.ready.set()
        if self.owed and self.app.driver is not None:
            owed, self.owed = self.owed, 0
            self.step(owed)
        self.supervise()

    def supervise(self) -> None:
        """Run the stepping loop; when it fails, say so (page and stderr) and run it again.

        A run that keeps failing (`STEPPER_FAILURES`) is paused rather than retried for ever;
        Play tries again.
        """
        while not self.stop.is_set():
            try:
                self._loop()
            except BaseException as exc:  # never silently dead
                self._failed(exc)
                self.stop.wait(0.05)

    def _failed(self, exc: BaseException) -> None:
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
                self.app.panel.sync_play_button()
                self.app.note(f"stepping failed ({what}) {limit} times in {window:g} s: paused; press Play to try again")
            else:
                self.app.note(f"stepping failed ({what}); restarted")
        except Exception as again:  # the page could not be told: stderr has it
            print(f"seapot viewer: could not show the failure on the page: {type(again).__name__}: {again}",
                  file=sys.stderr, flush=True)

    def ensure(self) -> None:
        """Start the stepping thread again if it is not running (it should always be)."""
        with self._lock:
            if self.app.closed or self.app.server is None or self.stop.is_set():
                return
            if self.thread is not None and self.thread.is_alive():
                return
            self.thread = threading.Thread(target=self.supervise, name="seapot-viewer-stepper", daemon=True)
            self.thread.start()
        print("seapot viewer: the stepping thread had stopped; started it again", file=sys.stderr, flush=True)
        self.app.note("the stepping thread had stopped; started it again")

    def _loop(self) -> None:
        """Step while playing, at `speed`; at most `MAX_STEPS_PER_TICK` steps at once, so the
        run lock is never held for long (a page's action, or Ctrl-C, waits a tick at most).
        A failure propagates to `supervise`, which reports it and runs this again."""
        app = self.app
        last = time.perf_counter()
        budget = 0.0
        while not self.stop.is_set():
            now = time.perf_counter()
            dt, last = min(now - last, 0.25), now
            speed = clamp_speed(self.speed)
            if self.playing and app.driver is not None:
                budget = min(budget + dt * speed, max(1.0, speed * 0.25))
                n = min(int(budget), MAX_STEPS_PER_TICK)
                if n:
                    budget -= n
                    self.step(n)
            else:
                budget = 0.0
            app.guard.show_notices()
            if app.display.stale and time.perf_counter() - app.display.last_refresh >= PLOT_PERIOD:
                app.display.refresh()  # what a throttled refresh left out
            self.stop.wait(1 / 60)

    # -- stepping --------------------------------------------------------------------------
    def step(self, n: int = 1, action: int | None = None) -> int:
        """Advance the agent by `n` steps (whether playing or not); returns the steps taken.

        `action`: take this action instead of the agent's (keyboard control; the agent still
        observes what happened). Stops early when "pause on change detected" pauses the run.
        """
        app = self.app
        taken = 0
        with app.run_lock:
            if app.driver is None:  # still preparing: taken once the agent is ready
                if action is None:
                    self.owed += n
                    app.stats.last_event = f"Step: {self.owed} step(s) will be taken once the agent is ready"
                return 0
            driver, record = app.driver, app.record
            world = app.env.unwrapped.world
            for _ in range(n):
                if self.stop.is_set():
                    break
                record.stats.changed_here = False
                with world.lock:
                    if app.schedule is not None:
                        app.schedule.apply_due(driver)  # scripted edits, as the headless runner does
                    agent = driver.agent
                    if action is not None:
                        driver.agent = _Steered(agent, action)
                    try:
                        res = driver.step()  # after an episode's end, this starts the next one
                        record.stats.mode = "manual" if action is not None else str(getattr(agent, "mode", "-"))
                    finally:
                        driver.agent = agent
                    record.record_reading(app.agent, res.next_state, res.info.get("distance"))
                if app.ghost is not None:
                    app.ghost.step()
                    app.scene.show_ghost(app.ghost.env.unwrapped, app.ghost.state)
                # At an episode's end the status shows the new episode (its number came with
                # EpisodeEnded): its step and reward are its own, not the old one's.
                record.stats.step = 0 if driver.done else driver.t
                record.stats.reward = 0.0 if driver.done else driver.total_reward
                record.stats.total_steps += 1
                taken += 1
                if record.pause_now:
                    record.pause_now = False
                    self.playing = False
                    app.panel.sync_play_button()
                    break
            app.scene.flush()
        app.display.refresh(force=not self.playing)
        return taken

    def manual(self, what: str) -> str:
        """Keyboard control: "forward", "left", "right" or "use" (pick up or put down)."""
        app = self.app
        with app.run_lock:
            if app.driver is None:
                return "the agent is not ready yet"
            self.pause()
            if what == "use":
                action = PUT_DOWN if app.scene.carrying() else PICK_UP
            else:
                action = {"forward": 0, "left": 1, "right": 2}[what]
            app.step(1, action=action)
            return f"you: {what}"

    def play(self) -> None:
        self._failures.clear()
        self.playing = True
        self.app.panel.sync_play_button()
        self.ensure()

    def pause(self) -> None:
        self.playing = False
        self.app.panel.sync_play_button()
