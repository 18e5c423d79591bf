"""Which agents the viewer can run, by method name, and how to make one for an env.

The viewer never builds an agent itself: it calls an `AgentFactory(env, method, params)`. The
default factory asks the library's registry (`seapot.methods`: SEAPoT, R-MAX without transfer,
the source policy, and whatever registers there later), so a new method needs no change here.
Viewer-only agents can be added with `register_method`, or a caller passes its own factory to
`ViewerApp`.

The viewer's sliders set SEAPoT's `n` (closure steps) and `active_epsilon` (active
exploration); a method without such a parameter does not get it, and keeps its documented
defaults, or what a scenario file sets.
Any other parameter goes through as given, so a mistyped one is the registry's clear error.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable

from seapot import methods as library
from seapot.exceptions import ConfigError

AgentFactory = Callable[[Any, str, dict], Any]  # (env, method, params) -> Agent
MethodBuilder = Callable[[Any, dict], Any]  # (env, params) -> Agent
SLIDER_PARAMS = ("n", "active_epsilon")  # set by the viewer's sliders (SEAPoT's parameters)

_EXTRA: dict[str, tuple[MethodBuilder, str]] = {}


def register_method(name: str, builder: MethodBuilder, title: str | None = None) -> None:
    """Offer `name` in the viewer; `builder(env, params)` makes the agent."""
    _EXTRA[name] = (builder, title or name)


def method_names() -> list[str]:
    """The methods the default factory can make: the library's, then the viewer's own."""
    names = list(library.method_names())
    return names + [n for n in _EXTRA if n not in names]


def method_title(name: str) -> str:
    if name in _EXTRA:
        return _EXTRA[name][1]
    try:
        return library.get_method(name).title
    except ConfigError:
        return name


def method_params(method: str, params: dict) -> dict:
    """`params` without `seed`, and without the slider parameters `method` does not have."""
    if method in _EXTRA:
        return {k: v for k, v in params.items() if k != "seed"}
    fields = {f.name for f in dataclasses.fields(library.get_method(method).params)}
    return {k: v for k, v in params.items() if k != "seed" and (k not in SLIDER_PARAMS or k in fields)}


def default_agent_factory(env, method: str, params: dict):
    """Make the agent of `method` for `env` with `params` (n, active_epsilon, seed, ...).

    Raises:
        ConfigError: an unknown method or parameter, naming the known ones.
    """
    if method in _EXTRA:
        return _EXTRA[method][0](env, dict(params))
    return library.make_agent(method, env, seed=int(params.get("seed", 0)), **method_params(method, params))
