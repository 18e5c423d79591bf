"""Every scenario in scenarios/ validates, explains itself, and meets its expectations with --quick."""

from __future__ import annotations

from pathlib import Path

import pytest

from seapot.cli import main
from seapot.scenario.runner import run_scenario
from seapot.scenario import load_scenario

FILES = sorted((Path(__file__).resolve().parent.parent / "scenarios").glob("*.toml"))


def test_there_are_enough_scenarios_to_learn_from():
    assert len(FILES) >= 10


def test_every_file_validates(capsys):
    assert main(["validate", *map(str, FILES)]) == 0
    assert f"{len(FILES)} of {len(FILES)} file(s) valid" in capsys.readouterr().out


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_file_explains_itself_and_meets_its_expectations_quickly(path):
    text = path.read_text()
    assert text.startswith("#") and "What it shows" in text and "--quick" in text
    scenario = load_scenario(path)
    assert scenario.title != scenario.name and scenario.expect.count() > 0
    result = run_scenario(scenario, quick=True)
    failed = [c.line() for c in result.checks if not c.ok]
    assert not failed, failed
