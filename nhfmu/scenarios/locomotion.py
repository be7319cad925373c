"""Scenario 5 (paper Sec. 7, Eq. (96)): locomotion by imposed rotations, two kinds of FMU coupled.

One fmpy master loop couples the free column (NonholonomicColumn_N2, the headline 'skate' case at
F = 1.1 F_cr, from thetadot = 0.01) to two driven columns (NonholonomicDriven_N2): its outputs
theta[i], omega[i] at each communication point are the driven columns' inputs theta_in[i],
omega_in[i] (FMI semantics: inputs valid at the start of the step; the driven FMU extrapolates them
over the step by a quintic Hermite of the last three samples). Driven column A is a copy of the
free one; driven column B has other masses, stiffnesses, damping and a dead load of -100 N, which
pulls the block back against its motion.

Checks (the paper's claim): both driven columns' X(t) equal the free column's (the constraint is
kinematic), whatever their own mass and stiffness; B drags its opposing dead load with the same
constant mean velocity, its actuators supplying the work; the reaction p differs (B) or
coincides (A, which needs zero actuator torque to replay its own free motion); the energy ledger
of each column closes (for the driven ones the input work is the actuators').

    python cosim/locomotion.py [--out DIR] [--short]
"""

from __future__ import annotations

import numpy as np

from . import runner
from .fmus import ensure_fmu, fmu_start_values, instance
from .headline import KICK, STATES, flutter_control, headline_params
from .measurements import LEDGER, ledger, mean_velocities, return_map, velocity_figures
from .plotting import decorate, ledger_plot
from .progress import progress_bar
from .report import block
from .scenario import Plot, Scenario

FREE_OUT = [*STATES, "X", "Xdot", "p", *LEDGER]
DRIVEN_OUT = ["X", "Xdot", "p", "torque[1]", "torque[2]", *LEDGER]
#: driven column B: other masses, stiffnesses, damping, block mass, and a dead load that opposes
#: the motion
OTHER = {
    "m[1]": 2.0,
    "m[2]": 1.0,
    "ML": 5.0,
    "IrL": 1.0,
    "MX": 3.0,
    "k[1]": 10.0,
    "k[2]": 4.0,
    "ci": 0.3,
    "ce": 0.2,
    "F": -100.0,
}
#: the communication step of the master loop [s]
STEP = 0.02
COLUMN_COLORS = ("tab:orange", "tab:green")


def cases():
    """(the free column, {name: driven column parameters}) of the scenario."""
    base = headline_params()
    free = base.replace(F=1.1 * flutter_control(base))
    return free, {"A (same column)": free, "B (other column)": free.replace(OTHER)}


def couple(stop: float, step: float, fmu_dir=None, progress: bool = True) -> dict:
    """The master loop over ``stop`` seconds at communication step ``step``: {column: outputs}."""
    free_params, driven_params = cases()
    free_fmu = ensure_fmu("column", 2, fmu_dir)
    driven_fmu = ensure_fmu("driven", 2, fmu_dir)
    free = instance(free_fmu, fmu_start_values(free_params, **KICK), name="free")
    driven = {
        name: instance(driven_fmu, fmu_start_values(p), name=name)
        for name, p in driven_params.items()
    }
    in_names = [name.replace("[", "_in[") for name in STATES]
    n = int(round(stop / step))
    rows = {"free": np.empty((n + 1, len(FREE_OUT)))}
    rows.update({name: np.empty((n + 1, len(DRIVEN_OUT))) for name in driven})
    bar = progress_bar(stop, "free + 2 driven FMUs", progress)
    try:
        for k in range(n + 1):
            rows["free"][k] = free.get(FREE_OUT)
            u = free.get(STATES)
            for name, s in driven.items():  # the connection theta -> theta_in, omega -> omega_in
                s.set(dict(zip(in_names, u, strict=False)))
                rows[name][k] = s.get(DRIVEN_OUT)
            if k == n:
                break
            free.step(step)
            for s in driven.values():
                s.step(step)
            if (k + 1) % 100 == 0:
                bar.update(100 * step)
    finally:
        bar.close()
        free.close()
        for s in driven.values():
            s.close()
    t = np.arange(n + 1) * step
    res = {"free": dict({"time": t}, **{c: rows["free"][:, j] for j, c in enumerate(FREE_OUT)})}
    for name in driven:
        res[name] = dict({"time": t}, **{c: rows[name][:, j] for j, c in enumerate(DRIVEN_OUT)})
    return {"res": res, "free_params": free_params, "driven_params": driven_params}


def master(session) -> dict:
    """The coupled run, 300 s (short: 100 s)."""
    stop = 100.0 if session.short else 300.0
    return dict(couple(stop, STEP, session.fmu_dir, session.progress), stop=stop)


def measure(runs, session) -> dict:
    """Each driven column against the free one: X, Xdot, mean velocity, reaction, torques,
    ledger."""
    res = runs["res"]
    free = res["free"]
    t = free["time"]
    states = np.column_stack([free[c] for c in STATES])
    rm = return_map(t, states, free["omega[1]"], last=3)
    cycle = t >= rm["times"][-4]
    summary = {"step": STEP, "stop": runs["stop"], "free_return_residual": rm["residual"]}
    for name in runs["driven_params"]:
        r = res[name]
        summary[name] = {
            "X_error": float(np.max(np.abs(r["X"] - free["X"]))),
            "Xdot_error": float(np.max(np.abs(r["Xdot"] - free["Xdot"]))),
            **velocity_figures(mean_velocities(t, r["X"], rm["times"])[-3:]),
            "p_mean_cycle": float(np.mean(r["p"][cycle])),
            "p_difference": float(np.max(np.abs(r["p"][cycle] - free["p"][cycle]))),
            "torque_max": float(
                np.max(np.abs(np.column_stack([r["torque[1]"], r["torque[2]"]])[cycle]))
            ),
            "ledger_closure": ledger(r)["closure"],
            "actuator_work": float(r["W_in"][-1]),
            "F": float(runs["driven_params"][name].F),
        }
    summary["free"] = {
        "mean_velocity": float(np.mean(mean_velocities(t, free["X"], rm["times"])[-3:])),
        "p_mean_cycle": float(np.mean(free["p"][cycle])),
        "ledger_closure": ledger(free)["closure"],
        "F": float(runs["free_params"].F),
    }
    summary["cycle"] = cycle
    summary["res"] = res
    return summary


def driven_names(s) -> list[str]:
    return [n for n in s["res"] if n != "free"]


def tables(runs, s) -> dict:
    free = s["res"]["free"]
    cols = {"time": free["time"]}
    cols.update({f"free_{c}": free[c] for c in FREE_OUT})
    for name, tag in zip(driven_names(s), ("A", "B"), strict=False):
        cols.update({f"driven{tag}_{c}": s["res"][name][c] for c in DRIVEN_OUT})
    return {"locomotion.csv": cols}


def draw(axes, runs, s) -> None:
    """X of all three, the driven columns' error in X, the reactions and torques on the cycle."""
    res, names, window = s["res"], driven_names(s), s["cycle"]
    free, t = res["free"], res["free"]["time"]
    colors = dict(zip(names, COLUMN_COLORS, strict=False))
    ax = axes[0, 0]
    ax.plot(t, free["X"], "k", lw=2.5, label=f"free column (F = {s['free']['F']:.2f} N)")
    for name in names:
        label = f"driven {name}, F = {s[name]['F']:.0f} N (max |dX| = {s[name]['X_error']:.1e} m)"
        ax.plot(t, res[name]["X"], "--", color=colors[name], lw=1.3, label=label)
    decorate(
        ax,
        "time t [s]",
        "block position X [m]",
        r"$\chi(\tau)$: the driven columns move exactly like the free one",
        dict(fontsize=8),
    )
    ax = axes[0, 1]
    for name in names:
        error = np.abs(res[name]["X"] - free["X"])[1:] + 1e-16
        ax.semilogy(t[1:], error, color=colors[name], lw=0.8, label=f"driven {name}")
    decorate(
        ax,
        "time t [s]",
        r"$|X_{driven} - X_{free}|$ [m]",
        f"agreement of X (communication step {s['step']} s; A and B coincide)",
        dict(fontsize=8),
    )
    ax = axes[1, 0]
    ax.plot(t[window], free["p"][window], "k", lw=2, label="free column")
    for name in names:
        p = res[name]["p"][window]
        ax.plot(t[window], p, "--", color=colors[name], lw=1.3, label=f"driven {name}")
    decorate(
        ax,
        "time t [s]",
        "reaction p [N]",
        "reaction of the constraint on the limit cycle (last 3 periods)",
        dict(fontsize=8),
    )
    ax = axes[1, 1]
    for name in names:
        for j, ls in ((1, "-"), (2, ":")):
            torque = res[name][f"torque[{j}]"][window]
            label = f"driven {name}: torque[{j}]"
            ax.plot(t[window], torque, ls, color=colors[name], lw=1.2, label=label)
    decorate(
        ax,
        "time t [s]",
        "actuator torque [N m]",
        "torques that impose the rotations (A needs none)",
        dict(fontsize=8),
    )


def report(s: dict, session=None) -> list[str]:
    lines = [
        block(
            f"locomotion: free column -> 2 driven FMUs ({s['stop']:g} s, step {s['step']} s)",
            {
                "free: return-map residual": s["free_return_residual"],
                "free: mean velocity [m/s]": s["free"]["mean_velocity"],
                "free: mean reaction p on the cycle [N]": s["free"]["p_mean_cycle"],
                "free: energy ledger closure": s["free"]["ledger_closure"],
            },
        )
    ]
    for name in driven_names(s):
        r = s[name]
        lines.append(
            block(
                f"driven {name}, dead load F = {r['F']:g} N",
                {
                    "max |X - X_free| [m]": r["X_error"],
                    "max |Xdot - Xdot_free| [m/s]": r["Xdot_error"],
                    "mean velocity [m/s]": r["mean_velocity"],
                    "its relative spread (last 3 periods)": r["mean_velocity_spread"],
                    "mean reaction p on the cycle [N]": r["p_mean_cycle"],
                    "max |p - p_free| on the cycle [N]": r["p_difference"],
                    "max actuator torque on the cycle [N m]": r["torque_max"],
                    "work of the actuators [J]": r["actuator_work"],
                    "energy ledger closure": r["ledger_closure"],
                },
            )
        )
    return lines


PLOTS = (
    Plot("locomotion.png", draw, {"nrows": 2, "ncols": 2, "figsize": (14, 8.5)}),
    ledger_plot(
        "locomotion_energy.png",
        lambda s: (
            [(s["res"]["free"]["time"], s["res"]["free"], "energy ledger, free column")]
            + [
                (
                    s["res"][n]["time"],
                    s["res"][n],
                    f"energy ledger, driven {n}\n($W_{{in}}$: actuators)",
                )
                for n in driven_names(s)
            ]
        ),
        figsize=(17, 4.5),
    ),
)
SCENARIO = Scenario(
    "locomotion", __doc__, measure, report, master=master, tables=tables, plots=PLOTS
)
run, print_summary, main = runner.entry_points(SCENARIO)


__all__ = ["SCENARIO", "cases", "couple", "main", "print_summary", "run"]
