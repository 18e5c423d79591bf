"""Every method by name: how the runner, the experiments and the viewer make an agent.

The registry imports no agent: each method is an entry point, "module:attribute" strings for
its parameters dataclass and its builder, loaded on first use (as Gymnasium registers envs).
So no import order can hide a method, and `import seapot.registry` stays cheap.

`make_agent(name, env, source=..., seed=..., **params)` builds a driver-ready agent (see
`seapot.driver.Agent`); an unknown or mistyped parameter is a clear `ConfigError` naming the
accepted ones. Methods that reuse a source task take its `SourceKnowledge`; without one they
take the exact solution of the env's current world, which is what a viewer or a quick run
wants (the world before any edit).

A builder is `build(env, source, rng, config, bus) -> Agent`.
"""

from __future__ import annotations

import dataclasses
import difflib
import importlib
from typing import Any, Callable

import numpy as np

from seapot.exceptions import ConfigError

Builder = Callable[..., Any]  # (env, source, rng, config, bus) -> Agent


def load(entry: str | Any) -> Any:
    """The object an entry point "module:attribute" names (anything else is returned as is)."""
    if not isinstance(entry, str):
        return entry
    module, _, attr = entry.partition(":")
    return getattr(importlib.import_module(module), attr)


@dataclasses.dataclass(frozen=True)
class Method:
    """A method: its title, parameters dataclass and builder (entry points or objects), and what
    running it needs, so that no code tests a method's name.

    Attributes:
        uses_source: it is given the source task's `SourceKnowledge`.
        uses_library: it is given Bayesian policy reuse's `PolicyLibrary` instead (the source
            world and the job's library worlds, solved and cross-scored).
        job_cost: a rough cost per state and episode, relative to acting in a model it is
            given; it only orders jobs (longest first), never changes a result.
    """

    name: str
    title: str
    params: str | type
    build: str | Builder
    uses_source: bool = True
    uses_library: bool = False
    job_cost: float = 8.0  # learning much of the task afresh

    @property
    def params_class(self) -> type:
        return load(self.params)

    @property
    def builder(self) -> Builder:
        return load(self.build)


REGISTRY: dict[str, Method] = {}


def register(method: Method) -> None:
    """Make a method available by name (a later one of the same name replaces it)."""
    REGISTRY[method.name] = method


# job_cost 1: the method acts mostly in what it is given. seapot-paper and no_subspace keep the
# default 8 the job order has always given them.
for _method in (
    Method("seapot", "SEAPoT (selective exploration)", "seapot.transfer:SeapotConfig", "seapot.transfer:build",
           job_cost=1.0),
    Method("seapot-paper", "SEAPoT as the paper describes it", "seapot.transfer:PaperSeapotConfig",
           "seapot.transfer:build"),
    Method("no_subspace", "SEAPoT's target model and planning, no sub-spaces",
           "seapot.transfer:NoSubspaceConfig", "seapot.transfer:build"),
    Method("rmax", "R-MAX, no transfer", "seapot.rmax:RMaxConfig", "seapot.baselines.no_transfer:build",
           uses_source=False),
    Method("source", "source policy, never adapted", "seapot.baselines.source_policy:SourcePolicyConfig",
           "seapot.baselines.source_policy:build", job_cost=1.0),
    Method("ppr", "probabilistic policy reuse (PRQ-learning)", "seapot.baselines.ppr:PPRConfig",
           "seapot.baselines.ppr:build"),
    Method("rs", "policy transfer with reward shaping", "seapot.baselines.reward_shaping:RewardShapingConfig",
           "seapot.baselines.reward_shaping:build"),
    Method("bpr", "Bayesian policy reuse (BPR-EI)", "seapot.baselines.bpr:BPRConfig", "seapot.baselines.bpr:build",
           uses_library=True, job_cost=1.0),
    Method("dyna-q", "Dyna-Q, no transfer", "seapot.baselines.dyna_q:DynaQConfig", "seapot.baselines.dyna_q:build",
           uses_source=False),
    Method("model_transfer", "model transfer: source model patched, global replanning",
           "seapot.baselines.model_transfer:ModelTransferConfig", "seapot.baselines.model_transfer:build",
           job_cost=1.0),
):
    register(_method)


def method_names() -> list[str]:
    return list(REGISTRY)


def get_method(name: str) -> Method:
    """The registered method `name`.

    Raises:
        ConfigError: an unknown name, with the closest one and the list.
    """
    try:
        return REGISTRY[name]
    except KeyError:
        close = difflib.get_close_matches(name, REGISTRY, n=1)
        hint = f" (did you mean {close[0]!r}?)" if close else ""
        raise ConfigError(f"unknown method {name!r}{hint}; methods: {', '.join(REGISTRY)}") from None


def parse_params(name: str, params: dict[str, Any]) -> Any:
    """The method's parameter dataclass from a dict, with clear errors.

    Raises:
        ConfigError: unknown method, unknown parameter (naming the closest), or a bad value.
    """
    cls = get_method(name).params_class
    fields = {f.name: f for f in dataclasses.fields(cls)}
    for key in params:
        if key not in fields:
            close = difflib.get_close_matches(key, fields, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            allowed = ", ".join(fields) or "none"
            raise ConfigError(f"method {name!r} has no parameter {key!r}{hint}; parameters: {allowed}")
    values = {}
    for key, value in params.items():
        default = fields[key].default
        if isinstance(default, tuple) and isinstance(value, list):
            value = tuple(value)
        if value is None and "None" in str(fields[key].type):
            values[key] = value
            continue
        if isinstance(default, bool) != isinstance(value, bool) or (
            isinstance(default, (int, float)) and not isinstance(value, (int, float))
        ):
            raise ConfigError(f"method {name!r}: parameter {key!r} must be like {default!r}, got {value!r}")
        if isinstance(default, float) and isinstance(value, int):
            value = float(value)
        values[key] = value
    try:
        return cls(**values)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"method {name!r}: {exc}") from None


def make_agent(name: str, env, *, source=None, seed: int = 0, bus=None,
               rng: np.random.Generator | None = None, config: Any = None, **params):
    """An agent of method `name` for `env`.

    Args:
        name: a registered method ("seapot", "rmax", "source", the baselines).
        env: the target environment.
        source: the source task's `SourceKnowledge` (default: the exact solution of `env`'s
            world as it is now, for methods that use one).
        seed: seeds the agent's generator when `rng` is not given.
        bus: where the agent reports its decisions (SEAPoT's events).
        rng: the agent's generator.
        config: the method's parameters already parsed (`parse_params`), instead of `params`.
        **params: the method's parameters (see its dataclass).
    """
    method = get_method(name)
    if config is None:
        config = parse_params(name, params)
    elif params:
        raise ConfigError(f"method {name!r}: give its parameters parsed (config) or as keywords, not both")
    elif not isinstance(config, method.params_class):
        raise ConfigError(f"method {name!r}: config is a {type(config).__name__}, not its "
                          f"{method.params_class.__name__}")
    rng = rng if rng is not None else np.random.default_rng(seed)
    if method.uses_source and source is None:
        from seapot.source import SourceKnowledge

        source = SourceKnowledge.from_model(env, np.random.default_rng(seed))
    return method.builder(env, source, rng, config, bus)
