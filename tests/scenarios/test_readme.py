"""README.md's computed tables and figures are what nhfmu.scenarios.readme renders from runs."""

from pathlib import Path

from nhfmu.scenarios import readme

README = (Path(__file__).resolve().parents[2] / "README.md").read_text()


def test_default_loads_table():
    assert readme.default_loads_table() in README
