"""Looking through a Gymnasium wrapper chain: which layer defines a name.

The env contract (`seapot.envs.contract`) reads every piece through these, and so does
`seapot.mdp` for a toy-text `P`; they know nothing of seapot, so both can use them.
"""

from __future__ import annotations

import inspect
from typing import Any

_MISSING = object()


def wrapper_chain(env: Any) -> list[Any]:
    """The env and every env it wraps, outermost first."""
    chain, seen = [], set()
    while env is not None and id(env) not in seen:
        chain.append(env)
        seen.add(id(env))
        env = getattr(env, "env", None) if _has(env, "env") else None
    return chain


def _has(obj: Any, name: str) -> bool:
    """Whether `obj` itself defines `name` (no `__getattr__` forwarding, no lookup down a chain)."""
    return inspect.getattr_static(obj, name, _MISSING) is not _MISSING


def find(env: Any, name: str, default: Any = None) -> Any:
    """`name` from the first layer of the wrapper chain that defines it, else `default`."""
    for layer in wrapper_chain(env):
        if _has(layer, name):
            return getattr(layer, name)
    return default
