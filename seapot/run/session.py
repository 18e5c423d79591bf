"""One run of a scenario, step by step: its seeds, its source knowledge, its agent, and the
scripted events applied between driver steps.

Seeds: every random choice of run r comes from `SeedSequence([seed, r, crc32(stream)])`, the
same for every method, so methods are compared on the same start states and slips where they
act alike (common random numbers), and the same seed gives byte-identical results. The headless
runner, the experiments and the viewer all start runs here (`start_run`), so they see the same
run.

`EventSchedule.apply_due(driver)` is called before every `driver.step()`. An event at
(episode e, step k) applies once episode e has taken k actions, before the next one; step 0
applies before episode e starts, so its start pose already sees the change. An event whose step
is never reached (the episode ended sooner) applies when that episode ends, so from episode
e + 1 on the world is the same in every run.

Adding a blocking block on the agent's cell cannot be known in advance for k > 0 (the loader
rejects it for step 0 with a fixed start). Such an event waits until the agent has left the
cell, and every later event waits behind it, so the world always changes in the order the
loader checked; each applied event reports how long it waited (`ScenarioEventApplied.waited`).
Any other edit the world refuses at run time (possible only when someone else, e.g. a viewer
user, edited the world in between) is skipped with a warning. Moving the item while the agent
carries it changes only where later episodes start it.
"""

from __future__ import annotations

import warnings
import zlib
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from seapot.driver import Driver
from seapot.events import Event, EventBus
from seapot.run.cache import source_knowledge
from seapot.run import compiled as compiled_steps
from voxelhome.blocks import BLOCKS_MOVEMENT, block_id
from voxelhome.errors import WorldEditError

if TYPE_CHECKING:
    from seapot.scenario.spec import Scenario, ScriptedEvent


# ---- seeds: the one scheme of every run, headless, in the viewer and in experiments ---------

def seeds(scenario: Scenario, run: int, stream: str | None = None) -> tuple[int, int]:
    """(env seed, agent seed) of run `run`: `SeedSequence([seed, run, crc32(stream)])`.

    `stream` (default: the scenario's name) names the random stream; every method run on it
    gets the same seeds, so methods meet the same start states and slips where they act alike
    (common random numbers).
    """
    tag = zlib.crc32((stream or scenario.name).encode())
    env_ss, agent_ss = np.random.SeedSequence([scenario.seed, run, tag]).spawn(2)
    return int(env_ss.generate_state(1)[0]), int(agent_ss.generate_state(1)[0])


# ---- agents ----------------------------------------------------------------------------------

def agent_for(scenario: Scenario, env, method: str | None = None, params: dict[str, Any] | None = None,
              run: int = 0, bus=None, source=None, stream: str | None = None):
    """An agent of `method` (default: the scenario's, with its parameters) for `env`.

    `source`: the source knowledge to give it (default: the scenario's, if it uses one).
    """
    from seapot.registry import get_method
    from seapot.registry import make_agent as registry_agent

    method = method or scenario.method
    config = None
    if params is None and method == scenario.method and scenario.config is not None:
        config, params = scenario.config, {}  # [agent] as the loader parsed it, once
    elif params is None:
        params = scenario.params if method == scenario.method else {}
    if source is None and get_method(method).uses_source:
        source = source_knowledge(scenario)
    if source is not None and hasattr(source, "fits"):
        source.fits(env)  # knowledge of another env would run silently wrong
    rng = np.random.default_rng(seeds(scenario, run, stream)[1])
    return registry_agent(method, env, source=source, rng=rng, bus=bus, config=config, **params)


def start_run(scenario: Scenario, method: str | None = None, params: dict[str, Any] | None = None,
              run: int = 0, bus=None, source=None, stream: str | None = None, make_agent=None) -> RunSession:
    """A `RunSession`: target env, agent, driver and the scripted events, ready to step.

    `make_agent(env)`, if given, makes the agent instead (an agent the registry does not know).
    """
    return RunSession(scenario, method or scenario.method, params, run, bus, source=source, stream=stream,
                      make_agent=make_agent)


class ScenarioEventWarning(UserWarning):
    """A scripted event the world refused at run time; the run goes on without it."""


@dataclass(frozen=True)
class ScenarioEventApplied(Event):
    """A scripted event took effect (`episode`, `step`: when; `waited`: steps it was held back)."""

    kind: ClassVar[str] = "scenario_event"
    index: int
    action: str
    cells: tuple[tuple[int, int], ...]
    block: str
    place: str
    scheduled_episode: int
    scheduled_step: int
    waited: int
    skipped: str = ""  # why the world refused it, if it did

    def describe(self, where=str) -> str:
        cells = ", ".join(f"({x}, {y})" for x, y in self.cells) or self.place
        text = f"scripted: {self.action} {self.block if self.action != 'move_item' else 'item'} at {cells}"
        return text + (f" (skipped: {self.skipped})" if self.skipped else "")


class EventSchedule:
    """The scripted events of one run, applied to a driver's env in order.

    Args:
        events: the scenario's events (any order; applied by (episode, step), ties in file order).
        bus: where `ScenarioEventApplied` is reported (the driver's bus by default).
    """

    def __init__(self, events, bus: EventBus | None = None) -> None:
        self.pending: list[ScriptedEvent] = sorted(events, key=lambda e: (e.episode, e.step, e.index))
        self.bus = bus
        self.applied: list[ScenarioEventApplied] = []
        self._due: dict[int, int] = {}  # event index -> step of the run at which it fell due
        self._episode, self._before, self._last_t = -1, 0, 0  # for _clock

    def apply_due(self, driver: Driver) -> list[ScenarioEventApplied]:
        """Apply every event due before the driver's next step; returns those applied."""
        bus = self.bus if self.bus is not None else driver.bus
        now = self._clock(driver)
        between = driver.done  # the next step starts episode driver.episode + 1
        episode = driver.episode + 1 if between else driver.episode
        t_in_episode = 0 if between else driver.t
        done: list[ScenarioEventApplied] = []
        env = driver.env.unwrapped
        world = env.world
        for ev in self.pending:
            if ev.episode > episode or (ev.episode == episode and ev.step > t_in_episode):
                break
            self._due.setdefault(ev.index, now)
        while self.pending and self.pending[0].index in self._due:
            ev = self.pending[0]
            if not between and self._on_agent(ev, world):
                break  # wait until the agent steps off the cell; later events wait behind it
            skipped = self._apply(ev, env, driver, between)
            record = ScenarioEventApplied(
                episode, t_in_episode, ev.index, ev.action, ev.cells, ev.block, ev.place or "",
                ev.episode, ev.step, now - self._due.pop(ev.index), skipped)
            self.pending.pop(0)
            self.applied.append(record)
            done.append(record)
            bus.emit(record)
        return done

    def _clock(self, driver: Driver) -> int:
        """Steps taken in this run so far, read off the driver (so calling twice is harmless)."""
        if driver.episode != self._episode:
            if self._episode >= 0:
                self._before += self._last_t
            self._episode = driver.episode
        self._last_t = driver.t
        return self._before + driver.t

    @staticmethod
    def _on_agent(ev: ScriptedEvent, world) -> bool:
        return (ev.action == "add" and bool(BLOCKS_MOVEMENT[block_id(ev.block)])
                and world.agent_cell in ev.cells)

    def _apply(self, ev: ScriptedEvent, env, driver: Driver, between: bool) -> str:
        """Carry out one event; returns why it was refused, or ''."""
        world = env.world
        if ev.action == "move_item":
            return _move_item(env, driver, ev.place, between)
        with world.lock:  # the viewer edits from other threads
            agent_cell = world.agent_cell
            if between:
                world.agent_cell = None  # no agent in the house between episodes
            done: list = []
            try:
                for x, y in ev.cells:
                    if ev.action == "add":
                        done.append(world.place(x, y, ev.block))
                    else:
                        done.extend(world.remove(x, y))
            except WorldEditError as exc:
                for edit in reversed(done):  # all of the event or none of it
                    world.set_block(edit.x, edit.y, edit.z, edit.previous)
                warnings.warn(f"{ev.describe()} skipped: {exc}", ScenarioEventWarning, stacklevel=3)
                return str(exc)
            finally:
                world.agent_cell = agent_cell
        return ""


def _move_item(env, driver: Driver, place: str, between: bool) -> str:
    """The item lies at `place` from now on: now (unless carried) and at later episode starts."""
    if env.move_item(place, now=not between):
        driver.state = env.state  # the agent acts next from where the item now is
    return ""


class RunSession:
    """One run of one method on a scenario's target: what the runner and the viewer step.

    Attributes:
        env, agent, driver, schedule, bus: the pieces, all fresh for this run.
    """

    def __init__(self, scenario: Scenario, method: str, params: dict[str, Any] | None, run: int,
                 bus: EventBus | None, source=None, stream: str | None = None, make_agent=None) -> None:
        self.scenario, self.method, self.run = scenario, method, run
        self.bus = bus if bus is not None else EventBus()
        self.env = scenario.make_env()
        if make_agent is not None:  # someone else's agent (the viewer's injected factory)
            self.agent = make_agent(self.env)
        else:
            self.agent = agent_for(scenario, self.env, method, params, run=run, bus=self.bus,
                                   source=source, stream=stream)
        self.driver = Driver(self.env, self.agent, bus=self.bus, seed=seeds(scenario, run, stream)[0])
        self.schedule = EventSchedule(scenario.events, self.bus)
        self.compiled = True  # False: every step in Python (the reference the compiled steps match)

    def step(self):
        """Apply the events now due, then one driver step (a `seapot.driver.StepResult`)."""
        self.schedule.apply_due(self.driver)
        return self.driver.step()

    def run_episode(self) -> tuple[float, int, bool]:
        """One whole episode; returns (total reward, steps, reached the goal).

        R-MAX learning from nothing takes the steps it can in compiled code (`compiled`: the
        same episodes, events and agent, `seapot.run.compiled`)."""
        if self.compiled and compiled_steps.applies(self):
            return compiled_steps.run_episode(self)
        while True:
            result = self.step()
            if self.driver.done:
                return self.driver.total_reward, self.driver.t, result.terminated
