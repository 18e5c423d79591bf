"""seapot: policy transfer in reinforcement learning by selective exploration (SEAPoT).

The agent library: tabular models and planning, R-MAX, change detection, sub-space
extraction, selective exploration, policy composition, task difference, baselines and
experiments. It talks to environments through Gymnasium plus a small adapter
(`seapot.adapter`) and knows nothing about voxels or browsers.

What most programs need is here:

    import seapot
    source = seapot.SourceKnowledge.from_model(source_env, rng)
    agent = seapot.make_agent("seapot", target_env, source=source, seed=0)
    rewards = [seapot.Driver(target_env, agent, seed=0).run_episode()[0] for _ in range(5)]
"""

from seapot import numba_cache

numba_cache.configure()  # before any kernel is decorated: a read-only install must import

from seapot.driver import Driver  # noqa: E402
from seapot.registry import make_agent, method_names  # noqa: E402
from seapot.scenario import load_scenario  # noqa: E402
from seapot.source import SourceKnowledge  # noqa: E402
from seapot.transfer import SeapotConfig  # noqa: E402

__version__ = "0.1.0"

__all__ = ["Driver", "SeapotConfig", "SourceKnowledge", "load_scenario", "make_agent", "method_names"]
