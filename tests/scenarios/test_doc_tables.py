"""The documentation's computed tables and sentences are what nhfmu.scenarios.doc_tables renders
from runs, each on the page that carries it."""

from pathlib import Path

from nhfmu.scenarios import doc_tables

DOCS = Path(__file__).resolve().parents[2] / "docs"


def page(name: str) -> str:
    return (DOCS / name).read_text()


def test_default_loads_table():
    assert doc_tables.default_loads_table() in page("physics.md")


def test_beck_limits():
    assert doc_tables.beck_sentence() in page("reproducing-the-paper.md")


def test_cosimulation_table_and_ledger(full_runs):
    """The co-simulation table's rows and the ledger's claim, rendered from the full runs; the
    integration errors they print as bounds (``doc_tables.BOUNDS``: their digits are one
    machine's) hold for these runs."""
    assert doc_tables.cosim_rows(full_runs) in page("cosimulation.md")
    assert doc_tables.ledger_sentence(full_runs) in page("cosimulation.md")
    beyond = [(what, v, bound) for what, v, bound in doc_tables.bounded(full_runs) if not v < bound]
    assert not beyond, beyond
