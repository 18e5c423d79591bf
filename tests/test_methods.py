"""The method registry: building agents by name, and parameter errors."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import voxelhome  # noqa: F401
from seapot.driver import Driver
from seapot.events import EventBus, EventRecorder
from seapot.exceptions import ConfigError
from seapot.registry import make_agent, method_names, parse_params


@pytest.mark.parametrize("name", method_names())
def test_every_method_runs_an_episode(name):
    env = gym.make("voxelhome/TaxiNav-v0")
    agent = make_agent(name, env, seed=0)
    total, steps, _ = Driver(env, agent, seed=0).run_episode()
    assert steps > 0 and np.isfinite(total)


def test_agent_events_reach_the_driver_bus():
    env = gym.make("voxelhome/HouseholdNav-v0")
    agent = make_agent("seapot", env, seed=0)  # source: the world before the edit
    env.unwrapped.world.place(7, 8)
    env.unwrapped.world.place(6, 8)
    env.unwrapped.world.place(8, 8)
    bus, rec = EventBus(), EventRecorder()
    bus.subscribe(rec)
    driver = Driver(env, agent, bus=bus, seed=1)
    for _ in range(10):
        driver.run_episode()
    assert rec.of("change_detected") and rec.of("subspace_extracted")


def test_parameter_errors_name_the_accepted_ones():
    with pytest.raises(ConfigError, match="unknown method 'seapott'.*did you mean 'seapot'"):
        parse_params("seapott", {})
    with pytest.raises(ConfigError, match="no parameter 'active_epsilom'.*did you mean 'active_epsilon'"):
        parse_params("seapot", {"active_epsilom": 0.1})
    with pytest.raises(ConfigError, match="'n' must be like 3"):
        parse_params("seapot", {"n": "three"})
    with pytest.raises(ConfigError, match="active_epsilon must be in"):
        parse_params("seapot", {"active_epsilon": 2.0})
    assert parse_params("seapot", {"n": 4, "active_epsilon": 0}).active_epsilon == 0.0
    assert parse_params("seapot", {"detector": {"threshold": 0.8}}).detector == {"threshold": 0.8}


@pytest.mark.parametrize("first", ["seapot.baselines.ppr", "seapot.transfer", "seapot.registry", "seapot"])
def test_no_import_order_hides_a_method(first):
    # Once, the baselines registered themselves when seapot.methods was imported; importing
    # a baseline module first left 3 of the 7 methods.
    import subprocess
    import sys

    code = f"import {first}\nfrom seapot.registry import method_names\nprint(','.join(method_names()))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert set(out.strip().split(",")) == {"seapot", "seapot-paper", "no_subspace", "rmax", "source", "ppr", "rs", "bpr", "dyna-q",
                                           "model_transfer"}



def _renamed(monkeypatch, name: str, new: str, given: list | None = None):
    """`name` registered again as `new`; its builder notes the source each agent is given."""
    import dataclasses

    from seapot import registry

    method = registry.get_method(name)
    build = method.builder
    if given is not None:
        def build(env, source, *rest):
            given.append(source)
            return method.builder(env, source, *rest)
    monkeypatch.setitem(registry.REGISTRY, new, dataclasses.replace(method, name=new, build=build))


def test_what_running_gives_a_method_is_the_registrys_word_not_its_name(monkeypatch, tmp_path):
    """A method is given BPR's library or the source knowledge because the registry says it
    uses one, whatever its name."""
    from seapot.baselines.library import PolicyLibrary
    from seapot.experiments.claims import LIBRARY, TASKS, Arm, MethodSpec, Options
    from seapot.run import cache
    from seapot.run.cache import prepare
    from seapot.run.one_run import execute
    from seapot.source import SourceKnowledge

    monkeypatch.setattr(cache, "_memo", {})  # built here, not by an earlier test of this process
    given: list = []
    _renamed(monkeypatch, "bpr", "bpr-again", given)
    _renamed(monkeypatch, "ppr", "ppr-again", given)
    opt = Options(runs=1, episodes=1)
    job = Arm("taxi", TASKS[0], MethodSpec("again", "bpr-again"), library=LIBRARY["taxi"]).jobs(opt)[0]
    prepare([job], str(tmp_path))
    assert [p.name.split("-")[0] for p in tmp_path.iterdir()] == ["library"]
    execute(job, str(tmp_path))
    assert isinstance(given[0], PolicyLibrary) and given[0].size == 1 + len(job.library)
    execute(Arm("taxi", TASKS[0], MethodSpec("again", "ppr-again")).jobs(opt)[0])
    assert isinstance(given[1], SourceKnowledge)


def test_job_order_follows_each_methods_cost(monkeypatch):
    from seapot.experiments.claims import TASKS, Arm, MethodSpec, Options

    _renamed(monkeypatch, "seapot", "seapot-again")
    opt = Options(runs=1, episodes=2)
    cost = {m: Arm("taxi-nav", TASKS[0], MethodSpec(m, m)).jobs(opt)[0].cost()
            for m in ("seapot", "seapot-again", "rmax", "bpr", "seapot-paper")}
    assert cost["seapot-again"] == cost["seapot"] == cost["bpr"] == 100 * 2
    assert cost["rmax"] == cost["seapot-paper"] == 8 * 100 * 2
