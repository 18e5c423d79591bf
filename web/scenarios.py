"""What the viewer runs: a scenario file (`seapot.scenario`), with the method and parameters
its controls chose.

Every scenario is a TOML file: the houses as built live in `scenarios/houses/` (the menu's
first entries, by name), the worked examples with their checks in `scenarios/`. A run starts
the way `seapot run` starts one (`seapot.run.start_run`: its own source task, target world,
scripted events and seeds), so what the viewer shows is what the headless runner measures.
`resolve_scenario` also accepts a voxelhome env id or a house name, which it turns into the
same kind of scenario (the house as built, the env's task).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import voxelhome
from seapot.driver import Driver
from seapot.exceptions import ConfigError
from seapot.run import start_run
from seapot.scenario import Scenario, load_scenario, load_scenario_dict
from seapot.scenario.reader import apply_override
from web.methods import method_params

SCENARIO_DIR = Path(__file__).resolve().parents[1] / "scenarios"
HOUSES_DIR = SCENARIO_DIR / "houses"
DEFAULT = "household"
VIEWER_PARAMS = {"n": 3, "active_epsilon": 0.0}  # the default method's sliders at start, unless the file says otherwise


class RunParts(NamedTuple):
    """What one run of the viewer steps."""

    env: Any
    agent: Any
    driver: Driver
    schedule: Any  # seapot.scenario.EventSchedule


@dataclass(frozen=True)
class ViewerScenario:
    """A scenario as the viewer runs it.

    Attributes:
        file: the loaded scenario.
        name: its key in the scenario menu (a house's name, or the file's path).
        method: the method to start with.
        params: the method's parameters (n, active_epsilon, ...).
    """

    file: Scenario
    name: str
    method: str
    params: dict[str, Any] = field(default_factory=dict)

    @property
    def title(self) -> str:
        return self.file.title or self.file.name

    def make_env(self):
        """A fresh env of the target world the agent starts in."""
        return self.file.make_env()

    def start(self, method: str, params: dict, bus, agent_factory=None) -> RunParts:
        """Fresh env, agent and driver (events on `bus`), as `seapot run` makes them.

        `agent_factory(env, method, params)`, if given, makes the agent instead of the registry
        (tests inject probes that way).
        """
        file_params = dict(self.file.params) if method == self.file.method else {}
        if agent_factory is None:
            # The sliders' n and active_epsilon win for SEAPoT; a baseline keeps what the file gives it.
            session = start_run(self.file, method, {**file_params, **method_params(method, params)}, bus=bus)
        else:
            session = start_run(self.file, method, bus=bus,
                                make_agent=lambda env: agent_factory(env, method, {**file_params, **params}))
        return RunParts(session.env, session.agent, session.driver, session.schedule)


def house_scenarios(folder: Path = HOUSES_DIR) -> dict[str, str]:
    """The houses as built that the menu offers first: name -> file."""
    return {p.stem: str(p) for p in sorted(folder.glob("*.toml"))} if folder.is_dir() else {}


def resolve_scenario(spec: str | None, method: str | None = None, params: dict | None = None,
                     overrides: list[str] | tuple[str, ...] = ()) -> ViewerScenario:
    """The scenario `spec` names: a house scenario's name, a scenario file, an env id or a house.

    `overrides`: `key.path=value` strings applied to the file before it is checked, as
    `seapot run --set` applies them (e.g. "agent.n=4").

    Raises:
        ConfigError: nothing of that name, naming what would be accepted (a bad file's
            `ScenarioError` names the key).
    """
    spec = spec or DEFAULT
    houses = house_scenarios()
    if spec in houses:
        sc, name = _load_file(houses[spec], overrides), spec
    elif spec.lower().endswith(".xml"):
        sc, name = _malmo_mission(spec, overrides), str(spec)
    elif spec.endswith(".toml") or Path(spec).is_file():
        if not Path(spec).is_file():
            raise ConfigError(f"scenario file {spec!r} does not exist")
        sc, name = _load_file(spec, overrides), str(spec)
    elif spec in voxelhome.REGISTERED and voxelhome.REGISTERED[spec]:
        sc, name = _as_scenario(spec, voxelhome.REGISTERED[spec], overrides), spec
    elif spec in voxelhome.HOUSES:
        sc, name = _as_scenario(spec, {"house": spec, "task": "pick_and_place"}, overrides), spec
    else:
        raise ConfigError(
            f"unknown scenario {spec!r}; use a scenario file (.toml), a house scenario "
            f"({', '.join(houses)}), an env id ({', '.join(k for k, v in voxelhome.REGISTERED.items() if v)}) "
            f"or a house ({', '.join(voxelhome.HOUSES)})"
        )
    base = VIEWER_PARAMS if sc.method == "seapot" else {}
    return ViewerScenario(sc, name, method or sc.method, {**base, **dict(sc.params), **(params or {})})


def _load_file(path, overrides=()) -> Scenario:
    """A scenario file with `overrides`; one that switches the method (`agent.method=rmax`)
    leaves out the file's parameters of its old method that the new one does not have
    (`agent.n` of SEAPoT), as choosing the method in the viewer's menu does."""
    if not any(o.split("=", 1)[0].strip() == "agent.method" for o in overrides):
        return load_scenario(path, overrides)
    import dataclasses

    from seapot import registry
    from seapot.scenario.reader import parse_toml, read_text

    data = parse_toml(read_text(path), str(path))
    for assignment in overrides:
        apply_override(data, assignment)
    agent = data.get("agent")
    if isinstance(agent, dict) and isinstance(agent.get("method"), str):
        try:
            fields = dataclasses.fields(registry.get_method(agent["method"]).params_class)
            allowed = {f.name for f in fields} | {"method", "seed"}
        except ConfigError:
            allowed = set(agent)  # an unknown method: the loader says so, naming the methods
        stale = [k for k in agent if k not in allowed and not any(o.startswith(f"agent.{k}=") for o in overrides)]
        for key in stale:
            agent.pop(key)
    return load_scenario_dict(data, str(path), Path(path).resolve().parent)


def _malmo_mission(path: str, overrides=()) -> Scenario:
    """A Project Malmo mission file as a scenario: its world, its own task (`goal = "mission"`)."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"Malmo mission {path!r} does not exist")
    data = {"name": p.stem, "title": f"Malmo mission {p.name}", "world": {"malmo": str(p.resolve())},
            "task": {"goal": "mission", "start": "mission"}}
    for assignment in overrides:
        apply_override(data, assignment)
    try:
        return load_scenario_dict(data, str(path), p.resolve().parent)
    except ConfigError as exc:
        raise ConfigError(f"{exc} (to choose the task yourself, write a scenario file with [world] malmo = "
                          f"{p.name!r}; docs/malmo.md)") from None


def _as_scenario(name: str, kwargs: dict[str, Any], overrides=()) -> Scenario:
    """A registered env's house and task as a scenario (the house as built, a random start)."""
    task = kwargs.get("task", "pick_and_place")
    task = {"kind": task} if isinstance(task, str) else dict(task)
    data = {"name": name.split("/")[-1], "title": name, "world": {"house": kwargs["house"]}, "task": task}
    for assignment in overrides:
        apply_override(data, assignment)
    return load_scenario_dict(data, name)


def scenario_files(folder: Path = SCENARIO_DIR) -> list[str]:
    """The worked scenario files the viewer offers in its menu (paths, sorted)."""
    return sorted(str(p) for p in folder.glob("*.toml")) if folder.is_dir() else []
