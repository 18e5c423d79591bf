"""Registers the baselines in the method registry (`seapot.methods` imports this last)."""

from __future__ import annotations

from seapot.baselines.bpr import BPRAgent, BPRConfig
from seapot.baselines.dyna_q import DynaQAgent, DynaQConfig
from seapot.baselines.library import PolicyLibrary, library_around
from seapot.baselines.model_transfer import ModelTransferAgent, ModelTransferConfig
from seapot.baselines.ppr import PPRAgent, PPRConfig
from seapot.baselines.reward_shaping import RewardShapingAgent, RewardShapingConfig
from seapot.methods import Method, _n_actions, _n_states, register


def _bpr(env, source, rng, cfg, bus):
    """BPR over `source` if it is a `PolicyLibrary`; otherwise over a library built around
    the env's current world (it plus `library_size - 1` worlds with one busy cell blocked)."""
    library = source if isinstance(source, PolicyLibrary) else library_around(env, cfg.library_size)
    return BPRAgent(library, cfg, rng)


register(Method("ppr", "probabilistic policy reuse (PRQ-learning)", PPRConfig,
                lambda env, source, rng, cfg, bus: PPRAgent(
                    _n_states(env), _n_actions(env), source.source_policy[None, :], cfg, rng)))
register(Method("rs", "policy transfer with reward shaping", RewardShapingConfig,
                lambda env, source, rng, cfg, bus: RewardShapingAgent(
                    _n_states(env), _n_actions(env), source.source_policy, cfg, rng)))
register(Method("bpr", "Bayesian policy reuse (BPR-EI)", BPRConfig, _bpr))
register(Method("dyna-q", "Dyna-Q, no transfer", DynaQConfig,
                lambda env, source, rng, cfg, bus: DynaQAgent(_n_states(env), _n_actions(env), cfg, rng),
                uses_source=False))
register(Method("model_transfer", "model transfer: source model patched, global replanning",
                ModelTransferConfig, lambda env, source, rng, cfg, bus: ModelTransferAgent(source, cfg)))
