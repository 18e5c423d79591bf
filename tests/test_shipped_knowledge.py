"""The source knowledge shipped with the install (seapot/knowledge/) is what the code builds,
and the viewer's default house takes it instead of building it."""

from __future__ import annotations

import numpy as np
import pytest

from seapot.run import cache, shipped
from seapot.run.knowledge import source_parts
from seapot.scenario import load_scenario
from seapot.source import _ARRAYS


@pytest.mark.parametrize("name", shipped.SHIPPED)
def test_the_shipped_knowledge_is_what_the_code_builds(name):
    from seapot.run.knowledge import build_source_knowledge

    scenario = load_scenario(shipped.ROOT / name)
    path = shipped.shipped_path(source_parts(scenario))
    assert path.is_file(), f"{path} is missing: run python -m seapot.run.shipped"
    have = shipped.load_shipped(source_parts(scenario))
    fresh = build_source_knowledge(scenario)
    for member in _ARRAYS:
        a, b = np.asarray(getattr(have, member)), np.asarray(getattr(fresh, member))
        assert a.dtype == b.dtype and a.shape == b.shape and np.array_equal(a, b, equal_nan=True), \
            f"{member} differs: the code now builds other knowledge; run python -m seapot.run.shipped"


def test_nothing_is_shipped_that_no_scenario_names():
    named = {shipped.shipped_path(source_parts(load_scenario(shipped.ROOT / n))).name for n in shipped.SHIPPED}
    assert {p.name for p in shipped.FOLDER.glob("*.npz")} == named


def test_the_default_house_takes_the_shipped_knowledge_instead_of_building_it(monkeypatch):
    scenario = load_scenario(shipped.ROOT / shipped.SHIPPED[0])
    monkeypatch.setattr(cache, "_memo", {})

    def refuse(*args, **kwargs):
        raise AssertionError("built, though shipped")

    monkeypatch.setattr(cache, "build_source_knowledge", refuse)
    knowledge = cache.source_knowledge(scenario)
    knowledge.fits(scenario.make_source_env())  # raises unless sized for the house
    other = load_scenario(shipped.ROOT / "scenarios/houses/household-nav.toml")
    with pytest.raises(AssertionError, match="built, though shipped"):
        cache.source_knowledge(other)  # not shipped: built
