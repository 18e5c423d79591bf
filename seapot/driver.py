"""The loop that joins an agent to an environment, one step at a time.

Every method (SEAPoT, R-MAX, the baselines) implements the small `Agent` protocol; the
`Driver` owns the Gymnasium loop, turns observations into state indices and sensor features
through the adapter, and emits `StepTaken` / `EpisodeEnded` on the event bus. The headless
runner calls `run_episode`; the viewer calls `step` from its timer, so both see the same run.
"""

from __future__ import annotations

from typing import Any, NamedTuple, Protocol

import numpy as np

from seapot.events import EpisodeEnded, EventBus, StepTaken


class Agent(Protocol):
    """What the driver needs of a learning agent."""

    name: str

    def begin_episode(self, state: int, features: np.ndarray, episode: int) -> None:
        """A new episode starts in `state` with sensor `features`."""

    def act(self, state: int) -> int:
        """The action to take in `state`."""

    def observe(
        self, state: int, action: int, reward: float, next_state: int, features: np.ndarray, done: bool
    ) -> None:
        """The outcome of the last action; `features` are the sensor readings in `next_state`."""

    @property
    def mode(self) -> str:
        """Which policy chose the last action: "source", "local", "explore" or "learn"."""


class StepResult(NamedTuple):
    """One step: what the agent did where, and what the env said (a tuple: one is made every step)."""

    state: int
    action: int
    reward: float
    next_state: int
    terminated: bool
    truncated: bool
    info: dict[str, Any]


class Driver:
    """Runs `agent` in `env` and reports each step and episode on `bus`.

    Args:
        env: a Gymnasium environment (voxelhome or any discrete one).
        agent: anything with the `Agent` methods.
        adapter: gives `state(obs, info)` and `features(obs, info)` (default:
            `seapot.envs.contract.make_adapter(env)`).
        bus: where events go (a fresh one if None).
        seed: the seed of the first reset; later resets continue the env's generator.
    """

    def __init__(self, env, agent: Agent, adapter=None, bus: EventBus | None = None,
                 seed: int | None = None) -> None:
        from seapot.envs.contract import contract

        terms = contract(env)
        if adapter is None:
            adapter = terms.adapter()
        self.env, self.agent, self.adapter = env, agent, adapter
        self._success_rule = terms.outcome()  # success against failure (lava is a failure)
        self._fails = terms.failure_step()  # a step that fails without ending (a cliff)
        self._failed = False
        self.bus = bus if bus is not None else EventBus()
        agent_bus = getattr(agent, "bus", None)
        if isinstance(agent_bus, EventBus) and agent_bus is not self.bus:
            agent_bus.subscribe(self.bus.emit)  # the agent's decisions join the step stream
        self.seed = seed
        self.episode = -1
        self.t = 0
        self.total_reward = 0.0
        self.state: int | None = None
        self.done = True

    def reset(self) -> int:
        """Start the next episode; returns its first state."""
        seed, self.seed = self.seed, None
        obs, info = self.env.reset(seed=seed)
        self.episode += 1
        self.t, self.total_reward, self.done = 0, 0.0, False
        self._failed = False
        self.state = self.adapter.state(obs, info)
        self.agent.begin_episode(self.state, self.adapter.features(obs, info), self.episode)
        return self.state

    def step(self) -> StepResult:
        """One action of the agent (starting an episode first if none is running)."""
        if self.done:
            self.reset()
        s = self.state
        a = int(self.agent.act(s))
        obs, r, terminated, truncated, info = self.env.step(a)
        s2 = self.adapter.state(obs, info)
        self.agent.observe(s, a, float(r), s2, self.adapter.features(obs, info), bool(terminated))
        self.total_reward += float(r)
        if self._fails is not None and self._fails(float(r), info):
            self._failed = True
        if self.bus.active:
            self.bus.emit(StepTaken(self.episode, self.t, s, a, s2, float(r), self.agent.mode))
        self.t += 1
        self.state = s2
        self.done = bool(terminated or truncated)
        if self.done:
            self.bus.emit(EpisodeEnded(self.episode, self.t, self.total_reward, self._success(terminated, info)))
        return StepResult(s, a, float(r), s2, bool(terminated), bool(truncated), info)

    def run_episode(self) -> tuple[float, int, bool]:
        """Run one whole episode; returns (total reward, steps, reached the goal)."""
        self.reset()
        while True:
            res = self.step()
            if self.done:
                return self.total_reward, self.t, self._success(res.terminated, res.info)

    def _success(self, terminated: bool, info: dict[str, Any]) -> bool:
        """Whether the episode that ended reached its goal, as the env's contract says: its
        `info["success"]` / `info["hazard"]`, else ending in a goal state, and no failing step
        on the way (lava, a hole and CliffWalking's cliff are failures)."""
        return not self._failed and self._success_rule(terminated, info, self.state)
