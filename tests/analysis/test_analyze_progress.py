"""``nhfmu analyze`` reports a long search on stderr, never on stdout (issue 30)."""

import json

import nhfmu.analysis.summary as summary
from nhfmu.cli import main


def test_progress_goes_to_stderr_only(monkeypatch, capsys):
    """With the quiet time and the heartbeat at zero (a search "longer than a few seconds"), the
    case and the search's load reached appear on stderr, and --json's stdout stays one JSON
    object; with the real quiet time a fast case prints nothing on stderr."""
    monkeypatch.setattr(summary, "QUIET_SECONDS", 0.0)
    monkeypatch.setattr(summary, "HEARTBEAT_SECONDS", 0.0)
    args = ["analyze", "--json", "--set", "loading=spring", "--set", "beta0=0.1"]
    assert main(args) == 0
    out, err = capsys.readouterr()
    data = json.loads(out)
    assert data["critical_control"]["buckling"] > 0.148
    lines = err.splitlines()
    assert lines[0].endswith("analyzing N = 2, skate, spring loading, beta0 = 0.1")
    searching = [line for line in lines if "searching the critical loads: Delta = " in line]
    assert len(searching) == data["search"]["evaluations"]  # every evaluation, at zero heartbeat
    assert any("critical loads: flutter None" in line for line in lines)
    monkeypatch.setattr(summary, "QUIET_SECONDS", 3.0)
    monkeypatch.setattr(summary, "HEARTBEAT_SECONDS", 2.0)
    assert main(["analyze", "--json"]) == 0
    out, err = capsys.readouterr()
    assert json.loads(out)["N"] == 2 and err == ""
