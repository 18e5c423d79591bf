"""Which agents the viewer can run, by method name, and how to make one for an env.

The viewer never builds an agent itself: a scenario's run makes it through the library's
registry (`seapot.registry`: SEAPoT, R-MAX without transfer, the source policy, the baselines,
and whatever registers there later), so a new method needs no change here; a caller may also
pass its own `AgentFactory(env, method, params)` to `ViewerApp`.

The viewer's sliders set SEAPoT's `n` (closure steps) and `active_epsilon` (active
exploration); a method without such a parameter does not get it, and keeps its documented
defaults, or what a scenario file sets. Any other parameter goes through as given, so a
mistyped one is the registry's clear error.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable

from seapot import registry
from seapot.exceptions import ConfigError

AgentFactory = Callable[[Any, str, dict], Any]  # (env, method, params) -> Agent
SLIDER_PARAMS = ("n", "active_epsilon")  # set by the viewer's sliders (SEAPoT's parameters)


def method_names() -> list[str]:
    return registry.method_names()


def method_title(name: str) -> str:
    try:
        return registry.get_method(name).title
    except ConfigError:
        return name


def method_params(method: str, params: dict) -> dict:
    """`params` without `seed`, and without the slider parameters `method` does not have."""
    fields = {f.name for f in dataclasses.fields(registry.get_method(method).params_class)}
    return {k: v for k, v in params.items() if k != "seed" and (k not in SLIDER_PARAMS or k in fields)}
