"""What the viewer runs: a house, a task and an agent's settings, by name or from a file.

A `ViewerScenario` says how to make the env and which method to run with which parameters,
and `start()` makes the pieces of a run: env, agent, driver and, for a scenario file, its
schedule of scripted edits. The built-in ones below cover the three houses, their source
world being the world the agent starts in; `resolve_scenario` also accepts a voxelhome env id,
a built-in house name, or a scenario file (TOML, `seapot.scenario`), whose run is made the way
the headless runner makes it (`Scenario.start_run`): its own source task, target world and
scripted events.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import gymnasium as gym

import voxelhome
from seapot.adapter import make_adapter
from seapot.driver import Driver
from seapot.exceptions import ConfigError
from web.methods import method_params

SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"


class RunParts(NamedTuple):
    """What one run of the viewer steps."""

    env: Any
    agent: Any
    driver: Driver
    schedule: Any  # seapot.scenario.EventSchedule, or None: nothing scripted


@dataclass(frozen=True)
class ViewerScenario:
    """One thing the viewer can show.

    Attributes:
        name: its key in the scenario menu.
        title: a line for people.
        env_id: a registered Gymnasium id (voxelhome's).
        env_kwargs: keyword arguments of `gymnasium.make`.
        method: the method to start with.
        params: the method's parameters (n, active_epsilon, ...).
        seed: the first reset's seed.
        file: the loaded scenario file (`seapot.scenario.Scenario`), or None for a built-in.
    """

    name: str
    title: str
    env_id: str = "voxelhome/House-v0"
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    method: str = "seapot"
    params: dict[str, Any] = field(default_factory=lambda: {"n": 3, "active_epsilon": 0.0})
    seed: int = 0
    file: Any = None

    def make_env(self):
        """A fresh env with a pristine (source) world."""
        if self.file is not None:
            return self.file.make_env()
        return gym.make(self.env_id, disable_env_checker=True, **self.env_kwargs)

    def start(self, method: str, params: dict, bus, agent_factory) -> RunParts:
        """Fresh env, agent and driver (events on `bus`); nothing has been reset yet.

        Built-in scenarios make the agent with `agent_factory(env, method, params)` on the
        pristine world; a scenario file makes it through the scenario, with its own source
        knowledge (its source world may differ from the target the agent starts in).
        """
        if self.file is not None:
            file_params = dict(self.file.params) if method == self.file.method else {}
            # The sliders' n and active_epsilon win for SEAPoT; a baseline keeps what the file gives it.
            session = self.file.start_run(method, {**file_params, **method_params(method, params)}, bus=bus)
            return RunParts(session.env, session.agent, session.driver, session.schedule)
        env = self.make_env()
        agent = agent_factory(env, method, {**params, "seed": self.seed})
        obs, info = env.reset(seed=self.seed)
        return RunParts(env, agent, Driver(env, agent, make_adapter(env, info), bus, seed=self.seed), None)


BUILTIN: dict[str, ViewerScenario] = {
    s.name: s
    for s in (
        ViewerScenario(
            "household",
            "Household: fetch the cup from the kitchen and bring it to the study",
            "voxelhome/House-v0",
            {"house": "household", "task": {"kind": "pick_and_place", "source": "kitchen", "destination": "study"},
             "start": (2, 7, 0)},
        ),
        ViewerScenario(
            "household-nav",
            "Household: walk from the living room to the bedroom",
            "voxelhome/House-v0",
            {"house": "household", "task": {"kind": "navigate", "goal": "bedroom"}, "start": (1, 8, 0)},
        ),
        ViewerScenario(
            "taxi",
            "Taxi: the 5x5 taxi grid, pick up and deliver",
            "voxelhome/Taxi-v0",
        ),
        ViewerScenario(
            "minecraft",
            "Minecraft-like home: walk from the kitchen to the bathroom",
            "voxelhome/House-v0",
            {"house": "minecraft", "task": {"kind": "navigate", "goal": "bathroom"}, "start": (2, 2, 1)},
        ),
    )
}
DEFAULT = "household"


def resolve_scenario(spec: str | None, method: str | None = None, params: dict | None = None) -> ViewerScenario:
    """The scenario `spec` names: built-in name, env id, house name, or a scenario file path.

    Raises:
        ConfigError: nothing of that name, naming what would be accepted.
    """
    spec = spec or DEFAULT
    if spec in BUILTIN:
        sc = BUILTIN[spec]
    elif spec.endswith(".toml") or Path(spec).is_file():
        sc = load_scenario_file(spec)
    elif spec in voxelhome.REGISTERED:
        sc = ViewerScenario(spec, spec, spec)
    elif spec in voxelhome.HOUSES:
        sc = ViewerScenario(spec, f"{spec}: pick and place", "voxelhome/House-v0", {"house": spec})
    else:
        raise ConfigError(
            f"unknown scenario {spec!r}; use a scenario file (.toml), a built-in scenario "
            f"({', '.join(BUILTIN)}), an env id ({', '.join(k for k in voxelhome.REGISTERED if k != 'voxelhome/House-v0')}) "
            f"or a house ({', '.join(voxelhome.HOUSES)})"
        )
    if method is not None or params:
        sc = ViewerScenario(sc.name, sc.title, sc.env_id, sc.env_kwargs, method or sc.method,
                            {**sc.params, **(params or {})}, sc.seed, sc.file)
    return sc


def load_scenario_file(path: str) -> ViewerScenario:
    """A scenario file, read and checked by the library's loader (`seapot.scenario`).

    Raises:
        ConfigError: the file is missing or invalid (the loader's message names the key).
    """
    if not Path(path).is_file():
        raise ConfigError(f"scenario file {path!r} does not exist")
    try:
        loader = importlib.import_module("seapot.scenario")
    except ModuleNotFoundError:
        raise ConfigError(
            f"cannot read {path!r}: scenario files need seapot.scenario (not installed yet); "
            f"use a built-in scenario instead ({', '.join(BUILTIN)})"
        ) from None
    spec = loader.load_scenario(path)
    params = {"n": 3, "active_epsilon": 0.0, **dict(spec.params)}
    return ViewerScenario(str(path), spec.title or spec.name, "voxelhome/House-v0", {}, spec.method, params,
                          int(spec.seed), file=spec)


def scenario_files(folder: Path = SCENARIO_DIR) -> list[str]:
    """The scenario files the viewer offers in its menu (paths, sorted)."""
    return sorted(str(p) for p in folder.glob("*.toml")) if folder.is_dir() else []
