"""Scenario 2 (paper Fig. 11): spring loading makes the flutter oscillation decay.

N = 3, xi- = [1/2, 1, 0, 10], K~ = 40, Delta~ = 0.2, c~_i = 0.2, 'skate', theta_i(0) = 1e-7,
thetadot_i(0) = 0, through the NonholonomicColumn_N3 FMU with fmpy.simulate_fmu. The spring,
compressed beyond the flutter load (K Delta = 8 N against p_cr = 3.676 N), starts an oscillation
that grows, moves the block and so relieves the spring, then decays by dissipation.

Checks: the oscillation first grows by orders of magnitude, the spring force K (Delta - X) falls
below the flutter threshold and stays there, the motion decays (late amplitude / peak), and the
energy ledger closes.

    python cosim/spring_decay.py [--out DIR] [--short]
"""

from __future__ import annotations

import numpy as np

from . import runner
from .fmus import fmu_start_values
from .measurements import LEDGER, ledger
from .output_files import run_columns
from .plotting import decorate, plot_ledger, twin_legend
from .report import block
from .scenario import FmuRun, Plot, Scenario

N = 3
OUTPUTS = (
    [f"theta[{i}]" for i in range(1, N + 1)]
    + [f"omega[{i}]" for i in range(1, N + 1)]
    + ["X", "p", "xL", "yL", *LEDGER]
)


def case():
    """The parameters of the scenario (N = 3, spring loading, the paper's Fig. 11 case)."""
    from ..physics.parameters import from_dimensionless

    return from_dimensionless(
        [0.5, 1, 0, 10], c=[0, 0, 0.2, 0], N=N, loading="spring", K=40, Delta=0.2
    )


def runs(session) -> dict:
    """One run of the column from theta_i(0) = 1e-7 at rest, 120 s (short: 90 s)."""
    start = fmu_start_values(case(), theta_start=[1e-7] * N, omega_start=[0.0] * N)
    stop = 90.0 if session.short else 120.0
    return {"res": FmuRun("column", N, start, OUTPUTS, stop, "spring loading, N = 3")}


def measure(runs, session) -> dict:
    """Growth, relief of the spring below the flutter load, decay, the ledger."""
    from ..analysis.stability import critical_loads

    params, res = case(), runs["res"]
    loads = critical_loads(params, divergence=False)
    t = res["time"]
    spring = params.K * (params.Delta - res["X"])
    size = np.abs(np.column_stack([res[f"theta[{i}]"] for i in range(1, N + 1)])).max(axis=1)
    i_peak = int(np.argmax(size))
    below = np.nonzero(spring >= loads.flutter)[0]
    t_relieved = float(t[below[-1] + 1]) if len(below) and below[-1] + 1 < len(t) else float("nan")
    late = t >= t[-1] - 10.0
    return {
        "flutter_load": float(loads.flutter),
        "initial_spring_force": float(spring[0]),
        "final_spring_force": float(spring[-1]),
        "time_spring_below_flutter": t_relieved,
        "spring_above_after_peak": float(np.max(spring[i_peak:]) / loads.flutter),
        "growth": float(size[i_peak] / 1e-7),
        "peak_rotation": float(size[i_peak]),
        "t_peak": float(t[i_peak]),
        "late_rotation": float(size[late].max()),
        "decay": float(size[late].max() / size[i_peak]),
        "ledger_closure": ledger(res)["closure"],
        "res": res,
        "spring_force": spring,
        "size": size,
    }


def tables(runs, s) -> dict:
    return {"spring_decay.csv": run_columns(runs["res"], OUTPUTS, spring_force=s["spring_force"])}


def draw(axes, runs, s) -> None:
    """Rotations, the block and the spring force, the tip's path, the ledger."""
    res, spring, flutter = runs["res"], s["spring_force"], s["flutter_load"]
    t = res["time"]
    ax = axes[0, 0]
    for i in range(1, N + 1):
        ax.plot(t, res[f"theta[{i}]"], lw=1, label=rf"$\theta_{i}$")
    decorate(
        ax,
        "time t [s]",
        r"rotation $\theta_i$ [rad]",
        r"bar rotations ($\theta_i(0) = 10^{-7}$): growth, then decay",
        {},
    )
    ax = axes[0, 1]
    ax.plot(t, res["X"], "k", lw=1.2, label=r"block $\chi = X/L$")
    decorate(ax, "time t [s]", "block position X [m]")
    ax2 = ax.twinx()
    ax2.plot(t, spring, color="tab:red", lw=1, label=r"spring force $K(\Delta - X)$")
    ax2.axhline(flutter, color="tab:red", ls="--", lw=1, label=f"flutter load {flutter:.4f} N")
    ax2.set_ylabel("spring force [N]", color="tab:red")
    # below the flutter-load line, above the relieved spring
    twin_legend(ax, ax2, loc="lower right", bbox_to_anchor=(1.0, 0.06), fontsize=8)
    ax.set_title("the block moves and relieves the spring")
    active = s["size"] > 1e-3 * s["peak_rotation"]
    axes[1, 0].plot(res["xL"][active], res["yL"][active], color="tab:blue", lw=0.8)
    decorate(
        axes[1, 0],
        r"tip $x_L$ [m]",
        r"tip $y_L$ [m]",
        "trajectory of the skate (tip): sharp corners",
    )
    plot_ledger(axes[1, 1], t, res, "energy ledger (spring loading)")


def report(s: dict, session=None) -> list[str]:
    return [
        block(
            "spring loading, N = 3 (Fig. 11)",
            {
                "flutter load p_cr [N]": s["flutter_load"],
                "spring force at start K Delta [N]": s["initial_spring_force"],
                "spring force at the end [N]": s["final_spring_force"],
                "below p_cr from t [s]": s["time_spring_below_flutter"],
                "growth of the rotations (peak / 1e-7)": s["growth"],
                "peak rotation [rad] at t [s]": f"{s['peak_rotation']:.4f} at {s['t_peak']:.2f}",
                "decay (last 10 s / peak)": s["decay"],
                "energy ledger closure": s["ledger_closure"],
            },
        )
    ]


SCENARIO = Scenario(
    "spring_decay",
    __doc__,
    measure,
    report,
    runs=runs,
    tables=tables,
    plots=(Plot("spring_decay.png", draw, {"nrows": 2, "ncols": 2, "figsize": (13, 8)}),),
)
run, print_summary, main = runner.entry_points(SCENARIO)


__all__ = ["SCENARIO", "case", "main", "print_summary", "run"]
