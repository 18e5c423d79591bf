"""The side-by-side run: R-MAX without transfer (or `no_subspace`, or any method) beside the
viewer's agent.

The paper's comparison is transfer against learning from nothing on the same target. A `Ghost`
is a second run of the viewer's scenario (the same seeds and scripted events, so both meet the
same start states and slips where they act alike) that steps in lockstep with the agent and
takes the same user edits. An edit that lands where the ghost's own agent stands waits until it
moves on, as a scenario's scripted edits do.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

from seapot.driver import Driver
from seapot.events import EpisodeEnded, EventBus
from voxelhome.errors import WorldEditError
from voxelhome.world import FEET

OWN_SLIDERS = ("active_epsilon",)  # slider values the ghost never takes from the agent's run


@dataclass
class Ghost:
    """One side-by-side run (make it with `Ghost.start`)."""

    method: str
    env: object
    agent: object
    driver: Driver
    schedule: object
    episode_rewards: list[float] = field(default_factory=list)
    pending: deque = field(default_factory=deque)  # user edits it could not take yet

    @classmethod
    def start(cls, scenario, method: str, params: dict, on_episode=None) -> Ghost:
        """A fresh run of `method` on `scenario` (a `web.scenarios.ViewerScenario`), reset.

        `on_episode()`, if given, is called after each of its episodes ends.
        """
        bus = EventBus()
        # The agent's exploration-rate slider is the agent's own: a `no_subspace` ghost given
        # it would extract (active) sub-spaces, which is what it is there to leave out.
        params = {k: v for k, v in params.items() if k not in OWN_SLIDERS}
        env, agent, driver, schedule = scenario.start(method, params, bus, None)
        ghost = cls(method, env, agent, driver, schedule)

        def ended(event) -> None:
            if isinstance(event, EpisodeEnded):
                ghost.episode_rewards.append(float(event.total_reward))
                if on_episode is not None:
                    on_episode()

        bus.subscribe(ended)
        schedule.apply_due(driver)
        driver.reset()
        return ghost

    def queue_edit(self, kind: str, x: int, y: int, block=None) -> None:
        """A user edit ("place" a block, or "remove" the column) for the ghost's world."""
        self.pending.append((kind, x, y, block))

    def step(self) -> None:
        """The edits it can take now, its scripted events, then one step."""
        world = self.env.unwrapped.world
        with world.lock:
            while self.pending:
                kind, x, y, block = self.pending[0]
                try:
                    world.place(x, y, block, FEET) if kind == "place" else world.remove(x, y)
                except WorldEditError:
                    if world.agent_cell == (x, y):
                        break  # its agent stands there: it gets the edit once it moves on
                self.pending.popleft()  # taken, or not applicable to its world
            self.schedule.apply_due(self.driver)
            self.driver.step()

    @property
    def state(self) -> int:
        return int(self.driver.state)

    def close(self) -> None:
        self.env.close()
