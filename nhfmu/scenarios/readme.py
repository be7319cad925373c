"""The README's computed tables and figures, rendered from runs (tests/scenarios/test_readme.py
checks that README.md holds each block exactly as rendered here)."""

from __future__ import annotations

from ..analysis.stability import critical_loads
from ..physics.parameters import default_parameters


def _fmt(x, digits: int = 7) -> str:
    return "—" if x is None else f"{x:.{digits}g}"


def default_loads_table(Ns=range(1, 7)) -> str:
    """The default dead load of N bars against the column's critical loads."""
    rows = [
        "| N | c_i, c_e | flutter load | divergence load | default F | F / flutter load |",
        "|---|---|---|---|---|---|",
    ]
    for N in Ns:
        params = default_parameters(N)
        loads = critical_loads(params)
        ratio = "—" if loads.flutter is None else f"{params.F / loads.flutter:.4f}"
        rows.append(
            f"| {N} | {params.ci:g}, {params.ce:g} | {_fmt(loads.flutter)} "
            f"| {_fmt(loads.divergence)} | {params.F:.8g} | {ratio} |"
        )
    return "\n".join(rows) + "\n"


__all__ = ["default_loads_table"]
