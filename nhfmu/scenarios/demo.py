"""``nhfmu demo``: the README's first command on a fresh machine.

Builds the NonholonomicColumn FMU if needed, co-simulates scenario 1 (the headline case: 'skate',
dead load F = 1.1 F_cr, Fig. RZcycles of the paper) through fmpy with a progress bar, prints the
stability summary (flutter and divergence loads, the Hopf type, l1), the figures of merit of the
limit cycle and where the figures and data went.
"""
from __future__ import annotations

import importlib
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent


def _limit_cycles():
    """cosim/limit_cycles.py of this checkout (the scenario scripts live next to the package)."""
    if not (REPO / "cosim" / "limit_cycles.py").exists():
        raise FileNotFoundError(f"{REPO / 'cosim' / 'limit_cycles.py'} not found: the demo runs the "
                                "co-simulation scripts of a source checkout (pip install -e .)")
    if str(REPO) not in sys.path:
        sys.path.insert(0, str(REPO))
    return importlib.import_module("cosim.limit_cycles")


def run_demo(out: str | Path = "cosim/output", progress: bool = True) -> int:
    """Run the demo; returns the exit code (0 when every check of the limit cycle holds)."""
    from .analysis import analyze, summary_text

    start = time.perf_counter()
    try:
        scenario = _limit_cycles()
    except FileNotFoundError as exc:
        print(f"nhfmu demo: {exc}", file=sys.stderr)
        return 1
    common = scenario.common
    fmu = common.ensure_fmu("column", 2)
    print(f"FMU: {fmu}")
    params, _ = scenario.headline("skate")
    print(summary_text(analyze(params)))
    summary = scenario.run(out, constraints=("skate",), progress=progress)
    scenario.print_summary(summary)
    s = summary["skate"]
    ok = s["return_residual"] < 1e-4 and s["mean_velocity_spread"] < 1e-4 and s["ledger_closure"] < 1e-6
    print(f"  data: {Path(out) / 'limit_cycles_skate.csv'}")
    print(f"\nlimit cycle checks {'passed' if ok else 'FAILED'}; demo wall time {time.perf_counter() - start:.1f} s")
    return 0 if ok else 1


__all__ = ["run_demo"]
