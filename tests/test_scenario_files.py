"""Every scenario in scenarios/ validates, explains itself, and meets its expectations with --quick."""

from __future__ import annotations

from pathlib import Path

import pytest

from seapot.cli import main
from seapot.run.headless import run_scenario
from seapot.run.session import start_run
from seapot.scenario import load_scenario

FILES = sorted((Path(__file__).resolve().parent.parent / "scenarios").glob("*.toml"))
HOUSES = sorted((Path(__file__).resolve().parent.parent / "scenarios" / "houses").glob("*.toml"))


def test_there_are_enough_scenarios_to_learn_from():
    assert len(FILES) >= 10


def test_every_file_validates(capsys):
    files = FILES + HOUSES
    assert main(["validate", *map(str, files)]) == 0
    assert f"{len(files)} of {len(files)} file(s) valid" in capsys.readouterr().out


@pytest.mark.parametrize("path", HOUSES, ids=[p.stem for p in HOUSES])
def test_house_scenarios_are_the_house_as_built_and_run(path):
    """The viewer's menu: each house unchanged (source = target), so the source policy just works."""
    scenario = load_scenario(path)
    assert scenario.name == path.stem and not scenario.source.edits and not scenario.target.edits
    session = start_run(scenario, run=0)
    reward, steps, success = session.run_episode()
    assert success and steps < session.env.unwrapped.max_steps


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_file_explains_itself_and_meets_its_expectations_quickly(path):
    text = path.read_text()
    assert text.startswith("#") and "What it shows" in text and "--quick" in text
    scenario = load_scenario(path)
    assert scenario.title != scenario.name and scenario.expect.count() > 0
    result = run_scenario(scenario, quick=True)
    failed = [c.line() for c in result.checks if not c.ok]
    assert not failed, failed
