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

from . import common

FREE_OUT = [
    "theta[1]",
    "theta[2]",
    "omega[1]",
    "omega[2]",
    "X",
    "Xdot",
    "p",
    "E_kin",
    "E_pot",
    "E_diss",
    "W_in",
]
DRIVEN_OUT = ["X", "Xdot", "p", "torque[1]", "torque[2]", "E_kin", "E_pot", "E_diss", "W_in"]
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


def cases():
    """(the free column, {name: driven column parameters}) of the scenario."""
    base = common.headline_params()
    free = base.replace(F=1.1 * common.flutter_control(base))
    return free, {"A (same column)": free, "B (other column)": free.replace(OTHER)}


def couple(stop: float, step: float, fmu_dir=None, progress: bool = True) -> dict:
    """The master loop over ``stop`` seconds at communication step ``step``: {column: outputs}."""
    free_params, driven_params = cases()
    free_fmu = common.ensure_fmu("column", 2, fmu_dir)
    driven_fmu = common.ensure_fmu("driven", 2, fmu_dir)
    free = common.instance(
        free_fmu, common.fmu_start_values(free_params, **common.KICK), name="free"
    )
    driven = {
        name: common.instance(driven_fmu, common.fmu_start_values(p), name=name)
        for name, p in driven_params.items()
    }
    couple_out = ["theta[1]", "theta[2]", "omega[1]", "omega[2]"]
    in_names = ["theta_in[1]", "theta_in[2]", "omega_in[1]", "omega_in[2]"]
    n = int(round(stop / step))
    rows = {"free": np.empty((n + 1, len(FREE_OUT)))}
    rows.update({name: np.empty((n + 1, len(DRIVEN_OUT))) for name in driven})
    bar = common.progress_bar(stop, "free + 2 driven FMUs", progress)
    try:
        for k in range(n + 1):
            y = free.get(FREE_OUT)
            rows["free"][k] = y
            u = free.get(couple_out)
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


def run(
    out=None, short: bool = False, fmu_dir=None, progress: bool = True, plots: bool = True
) -> dict:
    """Run the scenario through its FMU(s) (built into ``fmu_dir``, default fmus/, when missing or
    stale); write CSV (and with ``plots`` PNG) files to ``out`` (default cosim/output);
    ``short``: the tests' shorter run. Returns the figures of merit (see print_summary)."""
    out = common.out_dir(out)
    stop = 100.0 if short else 300.0
    step = 0.02
    run_ = couple(stop, step, fmu_dir, progress)
    res = run_["res"]
    free = res["free"]
    t = free["time"]
    states = np.column_stack([free[c] for c in FREE_OUT[:4]])
    rm = common.return_map(t, states, free["omega[1]"], last=3)
    summary = {"step": step, "stop": stop, "free_return_residual": rm["residual"]}
    names = [n for n in res if n != "free"]
    for name in names:
        r = res[name]
        v = common.mean_velocities(t, r["X"], rm["times"])[-3:]
        cyc = t >= rm["times"][-4]
        summary[name] = {
            "X_error": float(np.max(np.abs(r["X"] - free["X"]))),
            "Xdot_error": float(np.max(np.abs(r["Xdot"] - free["Xdot"]))),
            **common.velocity_figures(v),
            "p_mean_cycle": float(np.mean(r["p"][cyc])),
            "p_difference": float(np.max(np.abs(r["p"][cyc] - free["p"][cyc]))),
            "torque_max": float(
                np.max(np.abs(np.column_stack([r["torque[1]"], r["torque[2]"]])[cyc]))
            ),
            "ledger_closure": common.ledger(r)["closure"],
            "actuator_work": float(r["W_in"][-1]),
            "F": float(run_["driven_params"][name].F),
        }
    v_free = common.mean_velocities(t, free["X"], rm["times"])[-3:]
    summary["free"] = {
        "mean_velocity": float(np.mean(v_free)),
        "p_mean_cycle": float(np.mean(free["p"][t >= rm["times"][-4]])),
        "ledger_closure": common.ledger(free)["closure"],
        "F": float(run_["free_params"].F),
    }
    cols = {"time": t}
    cols.update({f"free_{c}": free[c] for c in FREE_OUT})
    for name, tag in zip(names, ("A", "B"), strict=False):
        cols.update({f"driven{tag}_{c}": res[name][c] for c in DRIVEN_OUT})
    common.write_csv(out / "locomotion.csv", cols)
    figures = []
    if plots:
        colors = {names[0]: "tab:orange", names[1]: "tab:green"}
        fig, axes = common.figure(2, 2, figsize=(14, 8.5))
        ax = axes[0, 0]
        ax.plot(t, free["X"], "k", lw=2.5, label=f"free column (F = {summary['free']['F']:.2f} N)")
        for name in names:
            ax.plot(
                t,
                res[name]["X"],
                "--",
                color=colors[name],
                lw=1.3,
                label=f"driven {name}, F = {summary[name]['F']:.0f} N "
                f"(max |dX| = {summary[name]['X_error']:.1e} m)",
            )
        common.decorate(
            ax,
            "time t [s]",
            "block position X [m]",
            r"$\chi(\tau)$: the driven columns move exactly like the free one",
            dict(fontsize=8),
        )
        ax = axes[0, 1]
        for name in names:
            ax.semilogy(
                t[1:],
                np.abs(res[name]["X"] - free["X"])[1:] + 1e-16,
                color=colors[name],
                lw=0.8,
                label=f"driven {name}",
            )
        common.decorate(
            ax,
            "time t [s]",
            r"$|X_{driven} - X_{free}|$ [m]",
            f"agreement of X (communication step {step} s; A and B coincide)",
            dict(fontsize=8),
        )
        window = t >= rm["times"][-4]
        ax = axes[1, 0]
        ax.plot(t[window], free["p"][window], "k", lw=2, label="free column")
        for name in names:
            ax.plot(
                t[window],
                res[name]["p"][window],
                "--",
                color=colors[name],
                lw=1.3,
                label=f"driven {name}",
            )
        common.decorate(
            ax,
            "time t [s]",
            "reaction p [N]",
            "reaction of the constraint on the limit cycle (last 3 periods)",
            dict(fontsize=8),
        )
        ax = axes[1, 1]
        for name in names:
            for j, ls in ((1, "-"), (2, ":")):
                ax.plot(
                    t[window],
                    res[name][f"torque[{j}]"][window],
                    ls,
                    color=colors[name],
                    lw=1.2,
                    label=f"driven {name}: torque[{j}]",
                )
        common.decorate(
            ax,
            "time t [s]",
            "actuator torque [N m]",
            "torques that impose the rotations (A needs none)",
            dict(fontsize=8),
        )
        figures.append(common.save(fig, out / "locomotion.png", grid=axes.flat))
        figures.append(
            common.ledger_figure(
                out / "locomotion_energy.png",
                [(t, free, "energy ledger, free column")]
                + [
                    (t, res[name], f"energy ledger, driven {name}\n($W_{{in}}$: actuators)")
                    for name in names
                ],
                figsize=(17, 4.5),
            )
        )
    summary["figures"] = [str(f) for f in figures]
    summary["res"] = res
    return summary


def print_summary(s: dict) -> None:
    """Print the figures of merit of ``run``'s result."""
    common.report(
        f"locomotion: free column -> 2 driven FMUs ({s['stop']:g} s, step {s['step']} s)",
        {
            "free: return-map residual": s["free_return_residual"],
            "free: mean velocity [m/s]": s["free"]["mean_velocity"],
            "free: mean reaction p on the cycle [N]": s["free"]["p_mean_cycle"],
            "free: energy ledger closure": s["free"]["ledger_closure"],
        },
    )
    for name in s:
        if not name.startswith(("A ", "B ")):
            continue
        r = s[name]
        common.report(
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
    common.report_figures(s)


main = common.script(run, print_summary, __doc__)


__all__ = ["cases", "couple", "main", "print_summary", "run"]
