"""README.md's computed tables and figures are what nhfmu.scenarios.readme renders from runs."""

from pathlib import Path

from nhfmu.scenarios import readme

README = (Path(__file__).resolve().parents[2] / "README.md").read_text()


def test_default_loads_table():
    assert readme.default_loads_table() in README


def test_reproduction_table():
    assert readme.reproduction_table() in README


def test_beck_limits():
    assert readme.beck_sentence() in README


def test_cosimulation_table_and_ledger(full_runs):
    """The co-simulation table's rows and the ledger's claim, rendered from the full runs."""
    assert readme.cosim_rows(full_runs) in README
    assert readme.ledger_sentence(full_runs) in README
