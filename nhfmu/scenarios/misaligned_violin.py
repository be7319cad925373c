"""Scenario 3 (paper Fig. 14): the misaligned violin bow, beta0 = pi/100, F = 80 N.

The imperfect column starts from its non-trivial equilibrium (paper: theta1 ~ -0.050282,
theta2 ~ 0.701512) with thetadot = 0.01 and is compared with the perfect one (beta0 = 0, from
theta = 0), both through the NonholonomicColumn FMU with fmpy.simulate_fmu.

Checks: the equilibrium and the flutter load of the non-trivial solution (paper ~ 78.276) from the
library; the perfect system's orbit is periodic (return map); the imperfect one settles onto a
cycle that is periodic up to a slow drift (second differences of the return map), with smaller
amplitudes and without the perfect cycle's symmetry theta -> -theta; the energy ledger closes.

A finding beyond the paper: with the bow fixed in space (the exact coefficient (L - X) sin beta0 of
the model), X is not cyclic for beta0 != 0. The block creeps forward, the equilibrium at the
current X becomes less unstable, and the cycle shrinks and dies where the growth rate of the
frozen-X equilibrium crosses zero (X* ~ 0.358 m): the paper's periodic orbit is a long transient
here. The full run (--long) shows it.

    python cosim/misaligned_violin.py [--out DIR] [--short | --long]
"""

from __future__ import annotations

import math

import numpy as np

from . import runner
from .fmus import fmu_start_values
from .headline import KICK, STATES, flutter_control, headline_params
from .measurements import LEDGER, cycle_amplitudes, ledger, section_points
from .output_files import run_columns
from .plotting import decorate, plot_ledger, twin_legend
from .report import block
from .scenario import OUT, FmuRun, Option, Plot, Scenario, short_option

OUTPUTS = [*STATES, "X", "xL", "yL", *LEDGER]
PAPER_EQUILIBRIUM = (-0.050282, 0.701512)
PAPER_FLUTTER = 78.276
BETA0 = math.pi / 100
F = 80.0
#: when the cycles are measured from [s]
T_SETTLE = 60.0
#: the block positions where the frozen-X growth rate is computed [m]
X_GRID = np.linspace(0.0, 0.45, 19)


def cases():
    """(the misaligned case beta0 = pi/100, the perfect one), violin bow at F = 80 N."""
    base = headline_params(constraint="violin", F=F)
    return base.replace(beta0=BETA0), base


def frozen_growth(params, X_values):
    """Largest real part of the eigenvalues at the equilibrium with the block frozen at X."""
    from ..analysis.equilibria import equilibrium
    from ..analysis.stability import linear_model

    out, guess = [], None
    for X in X_values:
        eq = equilibrium(params, X=float(X), guess=guess)
        guess = eq.q[:2]
        out.append(float(np.max(linear_model(params, eq).eigenvalues().real)))
    return np.array(out)


def reflection_distance(cycle: np.ndarray, centre: np.ndarray) -> float:
    """How far the cycle is from its point reflection x -> 2 centre - x (0 for the perfect system's
    symmetric cycle): max over the reflected points of the distance to the cycle, relative to its
    size."""
    mirrored = 2.0 * centre - cycle
    d = np.sqrt(((mirrored[:, None, :] - cycle[None, :, :]) ** 2).sum(axis=2)).min(axis=1)
    return float(d.max() / np.max(np.ptp(cycle, axis=0)))


def measure_cycle(res, t_settle: float) -> dict:
    """The cycle's figures (return map, centre, amplitudes) of a run ``res`` after ``t_settle``."""
    t = res["time"]
    states = np.column_stack([res[n] for n in STATES])
    times, pts = section_points(t, states, res["omega[1]"])
    keep = times >= t_settle
    times, pts = times[keep], pts[keep]
    size = float(np.max(np.ptp(states[t >= t_settle], axis=0)))
    first = np.abs(np.diff(pts, axis=0)).max(axis=1) / size
    second = np.abs(np.diff(pts, 2, axis=0)).max(axis=1) / size
    tail = t >= times[-2]
    hi, lo = states[tail].max(axis=0), states[tail].min(axis=0)
    return {
        "times": times,
        "points": pts,
        "return_residual": float(first[-5:].max()),
        "detrended_residual": float(second.max()),
        "period": float(np.mean(np.diff(times[-6:]))),
        "amplitudes": 0.5 * (hi - lo),
        "centers": 0.5 * (hi + lo),
        "symmetry": reflection_distance(states[tail], 0.5 * (hi + lo)),
        "cycle": tail,
        "ledger": ledger(res),
    }


def runs(session) -> dict:
    """The imperfect column from its equilibrium, the perfect one from straight: 300 s (short:
    120 s, long: 1500 s)."""
    from ..analysis.equilibria import equilibrium

    imperfect, perfect = cases()
    stop = 120.0 if session.short else (1500.0 if session.options.get("long") else 300.0)
    return {
        name: FmuRun(
            "column",
            2,
            fmu_start_values(params, **dict(KICK, theta_start=theta0)),
            OUTPUTS,
            stop,
            f"violin bow, {name}",
        )
        for name, params, theta0 in (
            ("imperfect", imperfect, equilibrium(imperfect).q[:2]),
            ("perfect", perfect, [0.0, 0.0]),
        )
    }


def measure(runs, session) -> dict:
    """The equilibrium and its flutter load, both cycles, the slow drift and X*."""
    from ..analysis.equilibria import equilibrium

    imperfect = cases()[0]
    eq = equilibrium(imperfect)
    flutter = flutter_control(imperfect)
    m = {name: measure_cycle(res, T_SETTLE) for name, res in runs.items()}
    growth = frozen_growth(imperfect, X_GRID)
    k = int(np.nonzero(np.diff(np.sign(growth)))[0][0])
    X_star = float(
        X_GRID[k] - growth[k] * (X_GRID[k + 1] - X_GRID[k]) / (growth[k + 1] - growth[k])
    )
    amplitudes = {
        name: cycle_amplitudes(res["time"], res["theta[2]"], res["omega[1]"])
        for name, res in runs.items()
    }
    tm, amp = amplitudes["imperfect"]
    settled = tm >= T_SETTLE
    drift = float(np.mean(np.diff(np.log(amp[settled])))) if settled.sum() > 2 else float("nan")
    summary = {
        "equilibrium": [float(v) for v in eq.q[:2]],
        "equilibrium_error": float(np.max(np.abs(eq.q[:2] - np.array(PAPER_EQUILIBRIUM)))),
        "flutter_load": float(flutter),
        "flutter_vs_paper": float(flutter / PAPER_FLUTTER - 1.0),
        "X_star": X_star,
        "X_end": float(runs["imperfect"]["X"][-1]),
        "amplitude_drift_per_period": drift,
    }
    for name in runs:
        mm = m[name]
        summary[name] = {
            "return_residual": mm["return_residual"],
            "detrended_residual": mm["detrended_residual"],
            "period": mm["period"],
            "amplitudes": [float(a) for a in mm["amplitudes"]],
            "centers": [float(c) for c in mm["centers"]],
            "symmetry": mm["symmetry"],
            "ledger_closure": mm["ledger"]["closure"],
        }
    summary.update(cycles=m, growth=growth, cycle_amplitudes=amplitudes, runs=runs)
    return summary


def tables(runs, s) -> dict:
    return {
        f"misaligned_violin_{name}.csv": run_columns(res, OUTPUTS) for name, res in runs.items()
    }


def draw(axes, runs, s) -> None:
    """The equilibrium, both phase portraits, the amplitude and the block, the frozen-X growth
    rate, the ledger."""
    from ..physics.model import Column

    imperfect = cases()[0]
    col = Column(imperfect)
    th = s["equilibrium"]
    xs = np.concatenate([[0.0], np.cumsum(col.l * np.cos(th))])
    ys = np.concatenate([[0.0], np.cumsum(col.l * np.sin(th))])
    ax = axes[0, 0]
    ax.plot(xs, ys, "-o", color="tab:green", lw=3, label="equilibrium, $\\beta_0 = \\pi/100$")
    ax.plot([0, 1], [0, 0], "--o", color="tab:blue", lw=1.5, label="perfect, $\\beta_0 = 0$")
    ax.set_aspect("equal")
    ax.set_ylim(-0.35, 0.6)
    decorate(
        ax,
        "x [m]",
        "y [m]",
        f"non-trivial equilibrium at F = {F:g} N:\n"
        f"$\\theta_1$ = {th[0]:.6f}, $\\theta_2$ = {th[1]:.6f} rad",
        dict(fontsize=8, loc="lower left"),
    )
    for j in (0, 1):
        ax = axes[0, 1 + j]
        for name, color in (("perfect", "tab:blue"), ("imperfect", "tab:green")):
            res, times = runs[name], s["cycles"][name]["times"]
            theta, omega = res[f"theta[{j + 1}]"], res[f"omega[{j + 1}]"]
            window = res["time"] <= T_SETTLE + 120.0
            ax.plot(theta[window], omega[window], color=color, lw=0.5, alpha=0.5)
            first_cycle = (res["time"] >= times[0]) & (res["time"] <= times[1])
            label = f"{name}: cycle at t = {times[0]:.0f} s"
            ax.plot(theta[first_cycle], omega[first_cycle], color=color, lw=2, label=label)
        decorate(
            ax,
            rf"$\theta_{j + 1}$ [rad]",
            rf"$\dot\theta_{j + 1}$ [rad/s]",
            rf"phase portrait of bar {j + 1} (first {T_SETTLE + 120:.0f} s)",
            dict(fontsize=8),
        )
    ax = axes[1, 0]
    (tp, ampp), (tm, amp) = s["cycle_amplitudes"]["perfect"], s["cycle_amplitudes"]["imperfect"]
    ax.plot(tp, ampp, color="tab:blue", label=r"perfect: half peak-to-peak of $\theta_2$")
    ax.plot(tm, amp, color="tab:green", label=r"imperfect: half peak-to-peak of $\theta_2$")
    decorate(ax, "time t [s]", "amplitude [rad]", "cycle amplitude per period")
    ax2 = ax.twinx()
    bent = runs["imperfect"]
    ax2.plot(bent["time"], bent["X"], "k:", lw=1, label="imperfect: block X")
    X_star = s["X_star"]
    label = f"X* = {X_star:.3f} m (frozen-X growth = 0)"
    ax2.axhline(X_star, color="k", lw=0.8, ls="--", label=label)
    ax2.set_ylabel("block X [m]")
    twin_legend(ax, ax2, fontsize=7, loc="lower right")
    ax = axes[1, 1]
    ax.plot(X_GRID, s["growth"], "o-", color="tab:green")
    ax.axhline(0.0, color="k", lw=0.8)
    ax.axvline(X_star, color="k", lw=0.8, ls="--")
    decorate(
        ax,
        "block position X (frozen) [m]",
        r"max Re $\lambda$ at the equilibrium [1/s]",
        "the fixed bow: growth rate of the equilibrium vs X",
    )
    plot_ledger(axes[1, 2], bent["time"], bent, "energy ledger, misaligned violin bow")


def report(s: dict, session=None) -> list[str]:
    lines = [
        block(
            f"misaligned violin bow, beta0 = pi/100, F = {F:g} N (Fig. 14)",
            {
                "equilibrium theta1, theta2 [rad]": ", ".join(f"{v:.6f}" for v in s["equilibrium"]),
                "  max deviation from the paper's": s["equilibrium_error"],
                "flutter load of this solution [N]": s["flutter_load"],
                "  relative to the paper's 78.276": s["flutter_vs_paper"],
            },
        )
    ]
    for name in ("perfect", "imperfect"):
        r = s[name]
        lines.append(
            block(
                f"{name} system",
                {
                    "period [s]": r["period"],
                    "return-map residual (last 5)": r["return_residual"],
                    "second-difference residual (drift removed)": r["detrended_residual"],
                    "half peak-to-peak theta1, theta2 [rad]": ", ".join(
                        f"{a:.4f}" for a in r["amplitudes"][:2]
                    ),
                    "cycle centre theta1, theta2 [rad]": ", ".join(
                        f"{a:.4f}" for a in r["centers"][:2]
                    ),
                    "asymmetry (distance to its point reflection)": r["symmetry"],
                    "energy ledger closure": r["ledger_closure"],
                },
            )
        )
    lines.append(
        block(
            "slow drift of the imperfect cycle (the bow is fixed in space)",
            {
                "d ln(amplitude) per period": s["amplitude_drift_per_period"],
                "X at the end [m]": s["X_end"],
                "X* where the frozen-X growth rate vanishes [m]": s["X_star"],
            },
        )
    )
    return lines


LONG = Option(
    "--long",
    {"action": "store_true", "help": "1500 s: the cycle dies as X approaches X*"},
    exclusive=True,
)
SCENARIO = Scenario(
    "misaligned_violin",
    __doc__,
    measure,
    report,
    runs=runs,
    tables=tables,
    plots=(Plot("misaligned_violin.png", draw, {"nrows": 2, "ncols": 3, "figsize": (16, 9)}),),
    options=(OUT, short_option(), LONG),
)
run, print_summary, main = runner.entry_points(SCENARIO)


__all__ = [
    "SCENARIO",
    "cases",
    "frozen_growth",
    "main",
    "measure_cycle",
    "print_summary",
    "reflection_distance",
    "run",
]
