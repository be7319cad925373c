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

from . import common

OUTPUTS = [
    "theta[1]",
    "theta[2]",
    "omega[1]",
    "omega[2]",
    "X",
    "xL",
    "yL",
    "E_kin",
    "E_pot",
    "E_diss",
    "W_in",
]
PAPER_EQUILIBRIUM = (-0.050282, 0.701512)
PAPER_FLUTTER = 78.276
BETA0 = math.pi / 100
F = 80.0


def cases():
    """(the misaligned case beta0 = pi/100, the perfect one), violin bow at F = 80 N."""
    base = common.headline_params(constraint="violin", F=F)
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


def measure(res, t_settle: float) -> dict:
    """The cycle's figures (return map, centre, amplitudes) of a run ``res`` after ``t_settle``."""
    t = res["time"]
    states = np.column_stack([res[n] for n in OUTPUTS[:4]])
    times, pts = common.section_points(t, states, res["omega[1]"])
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
        "ledger": common.ledger(res),
    }


def run(
    out=None,
    short: bool = False,
    long: bool = False,
    fmu_dir=None,
    progress: bool = True,
    plots: bool = True,
) -> dict:
    """Run the scenario through its FMU(s) (built into ``fmu_dir``, default fmus/, when missing or
    stale); write CSV (and with ``plots`` PNG) files to ``out`` (default cosim/output);
    ``short``: the tests' shorter run. Returns the figures of merit (see print_summary).
    ``long``: 1500 s, until the cycle dies."""
    from ..analysis.equilibria import equilibrium

    out = common.out_dir(out)
    imperfect, perfect = cases()
    eq = equilibrium(imperfect)
    flutter = common.flutter_control(imperfect)
    stop = 120.0 if short else (1500.0 if long else 300.0)
    fmu = common.ensure_fmu("column", 2, fmu_dir)
    runs = {}
    for name, params, theta0 in (
        ("imperfect", imperfect, eq.q[:2]),
        ("perfect", perfect, [0.0, 0.0]),
    ):
        start = common.fmu_start_values(params, **dict(common.KICK, theta_start=theta0))
        runs[name] = common.simulate(
            fmu, stop, start, OUTPUTS, desc=f"violin bow, {name}", progress=progress
        )
    t_settle = 60.0
    m = {name: measure(res, t_settle) for name, res in runs.items()}
    X_grid = np.linspace(0.0, 0.45, 19)
    growth = frozen_growth(imperfect, X_grid)
    k = int(np.nonzero(np.diff(np.sign(growth)))[0][0])
    X_star = float(
        X_grid[k] - growth[k] * (X_grid[k + 1] - X_grid[k]) / (growth[k + 1] - growth[k])
    )
    tm, amp = common.cycle_amplitudes(
        runs["imperfect"]["time"], runs["imperfect"]["theta[2]"], runs["imperfect"]["omega[1]"]
    )
    tp, ampp = common.cycle_amplitudes(
        runs["perfect"]["time"], runs["perfect"]["theta[2]"], runs["perfect"]["omega[1]"]
    )
    settled = tm >= t_settle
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
    for name, res in runs.items():
        common.write_outputs(out / f"misaligned_violin_{name}.csv", res, OUTPUTS)
    figures = []
    if plots:
        fig, axes = common.figure(2, 3, figsize=(16, 9))
        ax = axes[0, 0]
        from ..physics.model import Column

        col = Column(imperfect)
        th = eq.q[:2]
        xs = np.concatenate([[0.0], np.cumsum(col.l * np.cos(th))])
        ys = np.concatenate([[0.0], np.cumsum(col.l * np.sin(th))])
        ax.plot(xs, ys, "-o", color="tab:green", lw=3, label="equilibrium, $\\beta_0 = \\pi/100$")
        ax.plot([0, 1], [0, 0], "--o", color="tab:blue", lw=1.5, label="perfect, $\\beta_0 = 0$")
        ax.set_aspect("equal")
        ax.set_ylim(-0.35, 0.6)
        common.decorate(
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
                res, mm = runs[name], m[name]
                window = res["time"] <= t_settle + 120.0
                ax.plot(
                    res[f"theta[{j + 1}]"][window],
                    res[f"omega[{j + 1}]"][window],
                    color=color,
                    lw=0.5,
                    alpha=0.5,
                )
                first_cycle = (res["time"] >= mm["times"][0]) & (res["time"] <= mm["times"][1])
                ax.plot(
                    res[f"theta[{j + 1}]"][first_cycle],
                    res[f"omega[{j + 1}]"][first_cycle],
                    color=color,
                    lw=2,
                    label=f"{name}: cycle at t = {mm['times'][0]:.0f} s",
                )
            common.decorate(
                ax,
                rf"$\theta_{j + 1}$ [rad]",
                rf"$\dot\theta_{j + 1}$ [rad/s]",
                rf"phase portrait of bar {j + 1} (first {t_settle + 120:.0f} s)",
                dict(fontsize=8),
            )
        ax = axes[1, 0]
        ax.plot(tp, ampp, color="tab:blue", label=r"perfect: half peak-to-peak of $\theta_2$")
        ax.plot(tm, amp, color="tab:green", label=r"imperfect: half peak-to-peak of $\theta_2$")
        common.decorate(ax, "time t [s]", "amplitude [rad]", "cycle amplitude per period")
        ax2 = ax.twinx()
        ax2.plot(
            runs["imperfect"]["time"],
            runs["imperfect"]["X"],
            "k:",
            lw=1,
            label="imperfect: block X",
        )
        ax2.axhline(
            X_star, color="k", lw=0.8, ls="--", label=f"X* = {X_star:.3f} m (frozen-X growth = 0)"
        )
        ax2.set_ylabel("block X [m]")
        common.twin_legend(ax, ax2, fontsize=7, loc="lower right")
        ax = axes[1, 1]
        ax.plot(X_grid, growth, "o-", color="tab:green")
        ax.axhline(0.0, color="k", lw=0.8)
        ax.axvline(X_star, color="k", lw=0.8, ls="--")
        common.decorate(
            ax,
            "block position X (frozen) [m]",
            r"max Re $\lambda$ at the equilibrium [1/s]",
            "the fixed bow: growth rate of the equilibrium vs X",
        )
        common.plot_ledger(
            axes[1, 2],
            runs["imperfect"]["time"],
            runs["imperfect"],
            "energy ledger, misaligned violin bow",
        )
        figures.append(common.save(fig, out / "misaligned_violin.png", grid=axes.flat))
    summary["figures"] = [str(f) for f in figures]
    summary["runs"] = runs
    return summary


def print_summary(s: dict) -> None:
    """Print the figures of merit of ``run``'s result."""
    common.report(
        f"misaligned violin bow, beta0 = pi/100, F = {F:g} N (Fig. 14)",
        {
            "equilibrium theta1, theta2 [rad]": ", ".join(f"{v:.6f}" for v in s["equilibrium"]),
            "  max deviation from the paper's": s["equilibrium_error"],
            "flutter load of this solution [N]": s["flutter_load"],
            "  relative to the paper's 78.276": s["flutter_vs_paper"],
        },
    )
    for name in ("perfect", "imperfect"):
        r = s[name]
        common.report(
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
    common.report(
        "slow drift of the imperfect cycle (the bow is fixed in space)",
        {
            "d ln(amplitude) per period": s["amplitude_drift_per_period"],
            "X at the end [m]": s["X_end"],
            "X* where the frozen-X growth rate vanishes [m]": s["X_star"],
        },
    )
    common.report_figures(s)


main = common.script(
    run, print_summary, __doc__, long_help="1500 s: the cycle dies as X approaches X*"
)


__all__ = [
    "cases",
    "frozen_growth",
    "main",
    "measure",
    "print_summary",
    "reflection_distance",
    "run",
]
