"""``nhfmu demo``: the README's first command on a fresh machine.

Builds the NonholonomicColumn FMU if needed, co-simulates scenario 1 (the headline case: 'skate',
dead load F = 1.1 F_cr, the paper's Fig. 3 limit cycle) through fmpy with a progress bar, prints
the stability summary (flutter and divergence loads, the Hopf type, l1), the figures of merit of
the limit cycle and where the figures and data went.
"""

from __future__ import annotations

import time
from pathlib import Path

from . import common, limit_cycles


def run_demo(out: str | Path = common.DEFAULT_OUT, progress: bool = True) -> int:
    """Run the demo; returns the exit code (0 when every check of the limit cycle holds)."""
    from ..analysis.summary import analyze, summary_text

    start = time.perf_counter()
    fmu = common.ensure_fmu("column", 2)
    print(f"FMU: {fmu}")
    params, _ = limit_cycles.headline("skate")
    print(summary_text(analyze(params)))
    summary = limit_cycles.run(out, constraints=("skate",), progress=progress)
    limit_cycles.print_summary(summary)
    s = summary["skate"]
    ok = (
        s["return_residual"] < 1e-4
        and s["mean_velocity_spread"] < 1e-4
        and s["ledger_closure"] < 1e-6
    )
    print(f"  data: {Path(out) / 'limit_cycles_skate.csv'}")
    print(
        f"\nlimit cycle checks {'passed' if ok else 'FAILED'}; "
        f"demo wall time {time.perf_counter() - start:.1f} s"
    )
    return 0 if ok else 1


__all__ = ["run_demo"]
