"""Scenario 1 (paper Fig. 12): limit cycles of the double pendulum under a dead load.

xi^ = [1/2, 15, 15, 50], c_i = 1.5, F = 1.1 F_cr (F_cr = 76.338), theta(0) = 0, thetadot(0) = 0.01,
'skate' and 'violin bow'. Both run through the NonholonomicColumn FMU with fmpy.simulate_fmu.

Checks: the orbit is periodic (Poincare return map on omega_1 = 0 upwards), the block's mean
velocity over each of the last periods is constant, skate and violin bow reach different cycles at
the same critical load, and the energy ledger closes.

    python cosim/limit_cycles.py [--out DIR] [--short]
"""

from __future__ import annotations

import numpy as np

from . import runner
from .fmus import fmu_start_values
from .headline import KICK, STATES, flutter_control, headline_params
from .measurements import LEDGER, ledger, mean_velocities, return_map, velocity_figures
from .output_files import run_columns
from .plotting import COLORS, decorate, ledger_plot
from .report import block
from .scenario import FmuRun, Plot, Scenario, Session

OUTPUTS = [*STATES, "X", "Xdot", "p", "xL", "yL", *LEDGER]
CONSTRAINTS = ("skate", "violin")
LABEL = {"skate": "'skate'", "violin": "'violin bow'"}
#: what the ledger's closure is, under the figures of merit
LEDGER_NOTE = (
    "energy ledger closure: how far E_kin + E_pot + E_diss - W_in, constant for an exact motion "
    "(the energy stored, dissipated and put in), drifts over the run, relative to its largest term"
)


def headline(constraint: str):
    """(parameters at F = 1.1 F_cr, F_cr) of the headline case with the ``constraint``."""
    base = headline_params(constraint=constraint)
    F_cr = flutter_control(base)
    return base.replace(F=1.1 * F_cr), F_cr


def tip_speed_ratio(t, x, y) -> float:
    """min / max of the tip's speed over a cycle: ~0 where its trajectory has cusps (sharp
    corners)."""
    speed = np.hypot(np.gradient(x, t), np.gradient(y, t))
    return float(speed.min() / speed.max())


def fmu_run(constraint: str, stop: float, kind: str = "column") -> FmuRun:
    """The run of one constraint from near rest (``kind``: 'column', the pythonfmu FMU, or
    'native')."""
    start = fmu_start_values(headline(constraint)[0], **KICK)
    return FmuRun(kind, 2, start, OUTPUTS, stop, f"limit cycle, {constraint}")


def measure_case(constraint: str, res: dict, wall_time: float) -> dict:
    """The run of one constraint, its wall time and its measured cycle."""
    params, F_cr = headline(constraint)
    t = res["time"]
    states = np.column_stack([res[n] for n in STATES])
    rm = return_map(t, states, res["omega[1]"], last=5)
    v = mean_velocities(t, res["X"], rm["times"])
    tail = t >= rm["times"][-2]
    return {
        "params": params,
        "F_cr": F_cr,
        "res": res,
        "wall_time": wall_time,
        "return_map": rm,
        "period": rm["period"],
        "return_residual": rm["residual"],
        **velocity_figures(v[-5:]),
        "mean_velocities": v,
        "amplitudes": 0.5 * np.ptp(states[tail], axis=0),
        "ledger": ledger(res),
        "tip_speed_ratio": tip_speed_ratio(t[tail], res["xL"][tail], res["yL"][tail]),
    }


def run_case(
    constraint: str, stop_time: float, fmu_dir=None, progress: bool = True, kind: str = "column"
) -> dict:
    """One constraint through the FMU (``kind``: 'column' or 'native'), measured."""
    session = Session(out=None, fmu_dir=fmu_dir, progress=progress)
    res = runner.simulate_runs({constraint: fmu_run(constraint, stop_time, kind)}, session)
    return measure_case(constraint, res[constraint], session.wall_times[constraint])


def runs(session) -> dict:
    """Each constraint (option ``constraints``, default both) for 300 s (short: 200 s)."""
    stop = 200.0 if session.short else 300.0
    return {c: fmu_run(c, stop) for c in session.options.get("constraints", CONSTRAINTS)}


def measure(runs, session) -> dict:
    """Each cycle's figures of merit; with both constraints, how alike they are."""
    cases = {c: measure_case(c, res, session.wall_times[c]) for c, res in runs.items()}
    summary = {}
    for constraint, c in cases.items():
        summary[constraint] = {
            "F_cr": c["F_cr"],
            "F": c["params"].F,
            "period": c["period"],
            "return_residual": c["return_residual"],
            "mean_velocity": c["mean_velocity"],
            "mean_velocity_spread": c["mean_velocity_spread"],
            "amplitudes": [float(a) for a in c["amplitudes"]],
            "ledger_closure": c["ledger"]["closure"],
            "tip_speed_ratio": c["tip_speed_ratio"],
        }
    if len(cases) == 2:
        s, v = summary["skate"], summary["violin"]
        summary["same_critical_load"] = abs(s["F_cr"] - v["F_cr"]) / s["F_cr"]
        summary["cycle_difference"] = float(
            np.max(np.abs(np.subtract(s["amplitudes"], v["amplitudes"]))) / np.max(s["amplitudes"])
        )
    summary["cases"] = cases
    return summary


def tables(runs, s) -> dict:
    return {f"limit_cycles_{c}.csv": run_columns(res, OUTPUTS) for c, res in runs.items()}


def draw(axes, runs, s) -> None:
    """Per constraint (a row): the block and its mean velocity, both phase portraits, the tip."""
    for row, (constraint, c) in enumerate(s["cases"].items()):
        res, t, rm = c["res"], c["res"]["time"], c["return_map"]
        cycle = t >= rm["times"][-2]
        ax = axes[row, 0]
        ax.plot(t, res["X"], color=COLORS[constraint], lw=1.2, label=r"block $\chi = X/L$")
        t1 = rm["times"][-6]
        X1 = np.interp(t1, t, res["X"])
        ax.plot(
            t,
            X1 + c["mean_velocity"] * (t - t1),
            "k--",
            lw=0.9,
            label=f"mean velocity {c['mean_velocity']:.5f} m/s",
        )
        decorate(
            ax,
            "time t [s]",
            r"block position $X$ [m]",
            f"{LABEL[constraint]}: F = 1.1 F_cr = {c['params'].F:.4f} N",
            dict(fontsize=8),
        )
        for j in (0, 1):
            ax = axes[row, 1 + j]
            theta, omega = res[f"theta[{j + 1}]"], res[f"omega[{j + 1}]"]
            ax.plot(theta, omega, color="0.7", lw=0.5, label="transient")
            ax.plot(
                theta[cycle],
                omega[cycle],
                color="navy",
                lw=2,
                label=f"limit cycle (period {c['period']:.4f} s)",
            )
            ax.plot(
                rm["points"][-1, j],
                rm["points"][-1, 2 + j],
                "o",
                color="tab:orange",
                ms=5,
                label=r"return-map point ($\dot\theta_1 = 0$)",
            )
            decorate(
                ax,
                rf"$\theta_{j + 1}$ [rad]",
                rf"$\dot\theta_{j + 1}$ [rad/s]",
                rf"phase portrait of bar {j + 1}",
                dict(fontsize=7, loc="best", framealpha=0.6),
            )
        window = t >= rm["times"][-4]
        ax = axes[row, 3]
        ax.plot(res["xL"][window], res["yL"][window], color=COLORS[constraint], lw=1.2)
        decorate(ax, r"tip $x_L$ [m]", r"tip $y_L$ [m]", "trajectory of the tip (last 3 periods)")


def report(summary: dict, session=None) -> list[str]:
    lines = []
    for constraint in CONSTRAINTS:
        if constraint not in summary:
            continue
        s = summary[constraint]
        lines.append(
            block(
                f"limit cycle, {LABEL[constraint]} (F = {s['F']:.6f} N = 1.1 x {s['F_cr']:.6f} N)",
                {
                    "period [s]": s["period"],
                    "return-map residual (last 5 returns)": s["return_residual"],
                    "mean block velocity [m/s]": s["mean_velocity"],
                    "its relative spread (last 5 periods)": s["mean_velocity_spread"],
                    "half peak-to-peak theta1, theta2 [rad]": ", ".join(
                        f"{a:.4f}" for a in s["amplitudes"][:2]
                    ),
                    "tip speed ratio min/max (corners: ~0)": s["tip_speed_ratio"],
                    "energy ledger closure": s["ledger_closure"],
                },
                note=LEDGER_NOTE,
            )
        )
    if "cycle_difference" in summary:
        lines.append(
            block(
                "skate vs violin bow",
                {
                    "relative difference of F_cr": summary["same_critical_load"],
                    "relative difference of the cycles' amplitudes": summary["cycle_difference"],
                },
            )
        )
    return lines


PLOTS = (
    Plot(
        "limit_cycles.png",
        draw,
        lambda s: {
            "nrows": len(s["cases"]),
            "ncols": 4,
            "figsize": (17, 3.75 * len(s["cases"])),
            "squeeze": False,
        },
    ),
    ledger_plot(
        "limit_cycles_energy.png",
        lambda s: [
            (c["res"]["time"], c["res"], f"energy ledger, {LABEL[constraint]}")
            for constraint, c in s["cases"].items()
        ],
        figsize=lambda s: (6.5 * len(s["cases"]), 4.5),
    ),
)
SCENARIO = Scenario("limit_cycles", __doc__, measure, report, runs=runs, tables=tables, plots=PLOTS)
run, print_summary, main = runner.entry_points(SCENARIO)


__all__ = [
    "CONSTRAINTS",
    "SCENARIO",
    "headline",
    "main",
    "measure_case",
    "print_summary",
    "run",
    "run_case",
    "tip_speed_ratio",
]
