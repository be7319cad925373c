"""``nhfmu demo``: the README's first command on a fresh machine.

Builds the FMUs if needed, co-simulates scenario 1 (the headline case: 'skate', dead load
F = 1.1 F_cr, the paper's Fig. 12 limit cycle) through fmpy on the pythonfmu FMU with a progress
bar, prints the stability summary (flutter and divergence loads, the Hopf type, l1), the figures
of merit of the limit cycle and where the figures and data went; then runs the same case on the
native FMU and prints both wall times and the largest difference of the two trajectories.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from . import common, limit_cycles

#: the trajectories compared between the two FMUs: the states
STATES = ("theta[1]", "theta[2]", "omega[1]", "omega[2]", "X")


def compare_fmus(python_case: dict, native_case: dict) -> dict:
    """Wall times of the two runs of ``limit_cycles.run_case`` and the largest difference of their
    state trajectories, absolute and relative to each state's range."""
    a, b = python_case["res"], native_case["res"]
    if not np.array_equal(a["time"], b["time"]):
        raise ValueError("the two runs were not sampled at the same times")
    diff = {n: float(np.max(np.abs(a[n] - b[n]))) for n in STATES}
    worst = max(diff, key=diff.get)
    return {
        "wall_pythonfmu": python_case["wall_time"],
        "wall_native": native_case["wall_time"],
        "largest_difference": diff[worst],
        "largest_difference_of": worst,
        "relative": max(diff[n] / np.ptp(a[n]) for n in STATES),
    }


def run_demo(out: str | Path = common.DEFAULT_OUT, progress: bool = True) -> int:
    """Run the demo; returns the exit code (0 when every check of the limit cycle holds and the
    two FMUs agree)."""
    from ..analysis.summary import analyze, summary_text

    start = time.perf_counter()
    fmu = common.ensure_fmu("column", 2)
    native = common.ensure_fmu("native", 2)
    print(f"FMUs: {fmu}, {native}")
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
    stop = summary["cases"]["skate"]["res"]["time"][-1]
    native_case = limit_cycles.run_case("skate", stop, progress=progress, kind="native")
    both = compare_fmus(summary["cases"]["skate"], native_case)
    agree = both["relative"] < 1e-6
    common.report(
        f"the same case on both FMUs ({stop:g} s, output every 0.01 s)",
        {
            "pythonfmu FMU wall time [s]": both["wall_pythonfmu"],
            "native FMU wall time [s]": both["wall_native"],
            f"largest difference ({both['largest_difference_of']})": both["largest_difference"],
            "relative to that state's range": both["relative"],
        },
    )
    ok = ok and agree
    print(
        f"\nlimit cycle checks {'passed' if ok else 'FAILED'}; "
        f"demo wall time {time.perf_counter() - start:.1f} s"
    )
    return 0 if ok else 1


__all__ = ["compare_fmus", "run_demo"]
