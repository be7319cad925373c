"""Flutter suppression of the non-holonomic column by LQR, verified on the nonlinear FMU with fmpy.

1. Linearize the headline column (N = 2, skate, xi = [1/2, 15, 15, 50], c_i = 1.5) at the dead load
   F = 1.5 F_cr with ``nhfmu.linearize`` and design an LQR state feedback through the base hinge
   torque ``torque[1]`` (python-control ``lqr``, Q = I, R = 1; ``--alpha`` designs on A + alpha I).
2. Build the FMU and co-simulate it with fmpy from theta(0) = 0, thetadot_i(0) = 0.01: in the closed
   loop the controller reads theta[i], omega[i] at every communication point and writes torque[1];
   the open loop at the same load runs for comparison and is checked to settle on a limit cycle
   (a Poincare section theta[2] = 0 upwards repeats).
3. Report the largest torque, the observed decay rate against the closed-loop poles (continuous and
   as sampled by the communication step), and draw the pole paths in the load (undamped and
   c_i = 1.5, the paper's eigenvalue-vs-load figures) with the library's critical loads.

Run:  ``python cosim/lqr_flutter_suppression.py [--out cosim/output] [--fmu PATH] [--alpha 0]``
(the FMU is built into fmus/ when missing or older than the sources)
Writes summary JSON and figures to the output folder (git-ignored).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..analysis.stability import critical_loads, flutter_load
from ..fmu.hosting.experiments import cosimulate, decay_rate
from ..fmu.hosting.host import ColumnInstance
from ..linear.control import (
    load_crossings,
    lqr_design,
    modal_table,
    pair_controllability,
    pole_paths,
)
from ..linear.statespace import linearize
from ..physics.parameters import default_parameters, from_dimensionless
from . import runner
from .fmus import ensure_fmu
from .scenario import Option, Plot, Scenario

XI_HAT = (0.5, 15.0, 15.0, 50.0)
#: the loads the pole paths are drawn over [N], and how many
LOAD_MAX, LOADS = 130.0, 261


def poincare(t, x, X=None, j=1):
    """Upward zero crossings of x[:, j] (theta[2]), linearly interpolated: times and states."""
    s = x[:, j]
    k = np.where((s[:-1] < 0) & (s[1:] >= 0))[0]
    frac = -s[k] / (s[k + 1] - s[k])
    times = t[k] + frac * (t[k + 1] - t[k])
    states = x[k] + frac[:, None] * (x[k + 1] - x[k])
    return times, states


def limit_cycle(t, x, t_from):
    """Period and return-map spread of the open-loop motion after t_from (None if no crossings)."""
    times, states = poincare(t, x)
    sel = times >= t_from
    times, states = times[sel], states[sel]
    if len(times) < 4:
        return None
    # the motion may cross theta[2] = 0 upwards more than once per period: find the smallest
    # return index m whose section points repeat
    best = None
    for m in range(1, min(6, len(times) // 2) + 1):
        spread = float(np.max(np.abs(states[m:] - states[:-m])))
        if best is None or spread < best[1] - 1e-9:
            best = (m, spread)
        if spread < 1e-3:
            break
    m, spread = best
    period = float(np.mean(times[m:] - times[:-m]))
    amplitude = (np.abs(x[t >= t_from]).max(axis=0)).tolist()
    return {
        "period": period,
        "crossings_per_period": m,
        "section_return_spread": spread,
        "max_abs_state_on_cycle": amplitude,
    }


def pole_path_runs() -> dict:
    """The pole paths (undamped and c_i = 1.5) and their crossings against the library's critical
    loads: {label: (PolePaths, [(name, p), ...])} and the numbers."""
    paths, numbers = {}, {}
    for label, ci in (("undamped ($c_i$ = 0)", 0.0), ("$c_i$ = 1.5", 1.5)):
        params = from_dimensionless(XI_HAT, (0.0, 0.0, ci, 0.0), N=2)
        ref = critical_loads(params)
        cross = load_crossings(params, LOAD_MAX)
        pp = pole_paths(params, np.linspace(0.0, LOAD_MAX, LOADS))
        paths[label] = (pp, [("flutter", ref.flutter), ("divergence", ref.divergence)])
        numbers[f"ci={ci}"] = {
            "flutter_library": ref.flutter,
            "flutter_statespace": cross.flutter_p,
            "divergence_library": ref.divergence,
            "divergence_statespace": cross.divergence_p,
        }
    return {"paths": paths, "numbers": numbers}


def master(session) -> dict:
    """The design at 1.5 F_cr, the closed and the open loop on the FMU (and, with the figures,
    the pole paths)."""
    o = session.options
    fmu_path = Path(o["fmu"]) if o.get("fmu") else ensure_fmu("column", 2)
    design = lqr_design(default_parameters(), load_factor=1.5, alpha=o["alpha"])
    with ColumnInstance(fmu_path, design.params, rtol=1e-10) as column:
        closed = cosimulate(column, design.params, o["t_closed"], o["h"], K=design.K)
        opened = cosimulate(column, design.params, o["t_open"], o["h"])
    runs = {"design": design, "closed": closed, "open": opened}
    return dict(runs, pole_paths=pole_path_runs()) if session.plots else runs


def measure(runs, session) -> dict:
    """The case, the design, the decay on the FMU against the poles, the open-loop cycle."""
    o, design, closed, opened = session.options, runs["design"], runs["closed"], runs["open"]
    params, h, t_closed, t_open = design.params, o["h"], o["t_closed"], o["t_open"]
    F_cr = flutter_load(default_parameters())
    # decay: the slowest closed-loop mode dominates once the others have died out
    sampled = design.sampled_poles(h)
    slow, second = sorted(-sampled.real)[:2]
    t_from = min(t_closed / 2, 8.0 / (second - slow))
    floor = 1e-9 * closed.norm[0] * 1e2
    usable = closed.t[closed.norm > floor]
    t_to = float(min(t_closed, usable[-1] if len(usable) else t_closed))
    rate = decay_rate(closed.t, closed.norm, t_from, t_to)
    summary = {
        "case": {
            "F": params.F,
            "F_over_F_cr": params.F / F_cr,
            "F_cr": F_cr,
            "ci": params.ci,
            "constraint": params.constraint,
            "h": h,
            "omega0": 0.01,
        },
        "open_loop_poles": [str(complex(p)) for p in design.open_poles],
        "lqr": {
            "Q": design.Q.tolist(),
            "R": design.R.tolist(),
            "alpha": design.alpha,
            "gains": design.gains,
            "closed_loop_poles": [str(complex(p)) for p in design.closed_poles],
            "closed_loop_poles_sampled_h": [str(complex(p)) for p in sampled],
            "damping": [
                {"pole": str(m.pole), "wn": m.natural_frequency, "zeta": m.damping_ratio}
                for m in modal_table(design.closed_loop())
            ],
        },
        "controllability_torque1": {
            y: {"controllable": t.controllable, "observable": t.observable}
            for (u, y), t in pair_controllability(linearize(params)).items()
            if u == "torque[1]"
        },
        "closed_loop": {
            "t_end": t_closed,
            "max_abs_torque": float(np.abs(closed.u).max()),
            "t_of_max_torque": float(closed.t[np.argmax(np.abs(closed.u))]),
            "norm_start": float(closed.norm[0]),
            "norm_end": float(closed.norm[-1]),
            "max_abs_theta": np.abs(closed.x[:, :2]).max(axis=0).tolist(),
            "decay_rate_observed": rate,
            "decay_window": [t_from, t_to],
            "slowest_pole_real_continuous": float(design.closed_poles.real.max()),
            "slowest_pole_real_sampled": float(sampled.real.max()),
            "decay_rate_relative_error_vs_sampled": abs(rate / sampled.real.max() - 1),
        },
        "open_loop": {
            "t_end": t_open,
            "max_abs_state": np.abs(opened.x).max(axis=0).tolist(),
            "limit_cycle": limit_cycle(opened.t, opened.x, t_from=t_open / 2),
            "mean_block_speed_second_half": float(
                (opened.X[-1] - opened.X[len(opened.X) // 2]) / (t_open / 2)
            ),
        },
    }
    if "pole_paths" in runs:
        summary["pole_paths"] = runs["pole_paths"]["numbers"]
    return summary


def draw_pole_paths(axes, runs, s) -> None:
    """Real and imaginary parts of the poles against the reaction p (the paper's eigenvalue-vs-load
    figures), one column per case, the library's critical loads as vertical lines."""
    for col, (label, (pp, critical)) in enumerate(runs["pole_paths"]["paths"].items()):
        ax_re, ax_im = axes[0, col], axes[1, col]
        for j in range(pp.poles.shape[1]):
            ax_re.plot(pp.reactions, pp.poles[:, j].real, lw=1.4)
            ax_im.plot(pp.reactions, pp.poles[:, j].imag, lw=1.4)
        for ax in (ax_re, ax_im):
            ax.axhline(0.0, color="k", lw=0.6)
            for name, p in critical:
                if p is not None:
                    ax.axvline(p, color="grey", ls="--", lw=0.8)
                    if ax is ax_re:
                        ax.annotate(
                            f"{name}\n{p:.4f}",
                            (p, ax_re.get_ylim()[1]),
                            fontsize=7,
                            ha="right",
                            va="top",
                            rotation=90,
                        )
        ax_re.set_title(label)
        ax_re.set_ylabel("Re $\\lambda$ [1/s]")
        ax_im.set_ylabel("Im $\\lambda$ [rad/s]")
        ax_im.set_xlabel("reaction $p$ [N]")


def draw_time_histories(axes, runs, s) -> None:
    """The closed- and open-loop rotations and the torque."""
    closed, opened, design = runs["closed"], runs["open"], runs["design"]
    for i, ax in enumerate(axes[:2]):
        ax.plot(opened.t, opened.x[:, i], color="tab:red", lw=0.9, label="open loop")
        ax.plot(closed.t, closed.x[:, i], color="tab:blue", lw=1.2, label="LQR closed loop")
        ax.set_ylabel(f"$\\theta_{i + 1}$ [rad]")
    axes[0].legend(loc="upper right")
    h = s["case"]["h"]
    axes[0].set_title(f"F = 1.5 F_cr = {design.params.F:.4f} N, skate, $c_i$ = 1.5, h = {h} s")
    axes[2].plot(closed.t, closed.u, color="tab:blue")
    axes[2].set_ylabel("torque[1] [N m]")
    axes[2].set_xlabel("t [s]")
    axes[0].set_xlim(0, closed.t[-1])


def draw_phase_and_decay(axes, runs, s) -> None:
    """Both phase portraits, and the decay of |x| against the slowest sampled pole."""
    closed, opened, design = runs["closed"], runs["open"], runs["design"]
    for i in range(2):
        axes[i].plot(opened.x[:, i], opened.x[:, i + 2], color="tab:red", lw=0.5, label="open loop")
        axes[i].plot(
            closed.x[:, i], closed.x[:, i + 2], color="tab:blue", lw=1.2, label="closed loop"
        )
        axes[i].set_xlabel(f"$\\theta_{i + 1}$")
        axes[i].set_ylabel(f"$\\dot\\theta_{i + 1}$")
    axes[0].legend()
    axes[2].semilogy(closed.t, closed.norm, color="tab:blue", label="|x| closed loop (FMU)")
    sigma = design.sampled_poles(s["case"]["h"]).real.max()
    anchor = closed.norm[-1] * np.exp(sigma * (closed.t - closed.t[-1]))
    axes[2].semilogy(
        closed.t, anchor, "k--", lw=0.8, label=f"slowest closed-loop pole: exp({sigma:.4f} t)"
    )
    axes[2].set_xlabel("t [s]")
    axes[2].legend()


def report(s: dict, session) -> list[str]:
    """The lines the script prints."""
    c, lqr, case = s["closed_loop"], s["lqr"], s["case"]
    open_poles = np.array([complex(p) for p in s["open_loop_poles"]])
    poles = np.array([complex(p) for p in lqr["closed_loop_poles"]])
    sampled = np.array([complex(p) for p in lqr["closed_loop_poles_sampled_h"]])
    t_from, t_to = c["decay_window"]
    lines = [
        f"F = {case['F']:.6f} N = 1.5 F_cr (F_cr = {case['F_cr']:.6f}); "
        f"open-loop poles {np.round(open_poles, 5)}",
        f"LQR gains { ({k: round(v, 4) for k, v in lqr['gains'].items()}) }",
        f"closed-loop poles {np.round(poles, 5)} "
        f"(sampled at h = {case['h']}: {np.round(sampled, 5)})",
        f"closed loop on the FMU: |x| {c['norm_start']:.3g} -> {c['norm_end']:.3g} "
        f"in {c['t_end']:g} s, "
        f"largest torque {c['max_abs_torque']:.4f} N m at t = {c['t_of_max_torque']:.2f} s",
        f"decay rate observed {c['decay_rate_observed']:.6f} 1/s over [{t_from:.1f}, {t_to:.1f}] s "
        "vs slowest closed-loop pole "
        f"{c['slowest_pole_real_continuous']:.6f} (sampled {c['slowest_pole_real_sampled']:.6f}; "
        f"relative difference {c['decay_rate_relative_error_vs_sampled']:.2e})",
    ]
    cycle = s["open_loop"]["limit_cycle"]
    if cycle:
        lines.append(
            f"open loop: limit cycle, period {cycle['period']:.4f} s, section spread "
            f"{cycle['section_return_spread']:.2e}, "
            f"max |theta| {np.round(cycle['max_abs_state_on_cycle'][:2], 4)}"
        )
    else:
        lines.append("open loop: no limit cycle detected")
    for key, v in s.get("pole_paths", {}).items():
        lines.append(
            f"pole paths {key}: flutter {v['flutter_statespace']:.8f} "
            f"(library {v['flutter_library']:.8f}), "
            f"divergence {v['divergence_statespace']:.8f} "
            f"(library {v['divergence_library']:.8f})"
        )
    figures = ", pole_paths.png, lqr_*.png" if session is None or session.plots else ""
    out = session.out if session is not None else "cosim/output"
    lines.append(f"written to {out}/ (lqr_summary.json{figures})")
    return lines


SCENARIO = Scenario(
    "lqr_flutter_suppression",
    __doc__,
    measure,
    report,
    master=master,
    plots=(
        Plot(
            "pole_paths.png",
            draw_pole_paths,
            {"nrows": 2, "ncols": 2, "figsize": (10.4, 6.4), "sharex": "col", "squeeze": False},
        ),
        Plot(
            "lqr_time_histories.png",
            draw_time_histories,
            {"nrows": 3, "figsize": (8, 8.5), "sharex": True},
        ),
        Plot("lqr_phase_and_decay.png", draw_phase_and_decay, {"ncols": 3, "figsize": (14, 4.2)}),
    ),
    options=(
        Option("--out", {"default": "cosim/output"}),
        Option(
            "--fmu",
            {"default": None, "help": "an existing NonholonomicColumn_N2.fmu (default: build one)"},
        ),
        Option("--h", {"type": float, "default": 0.01, "help": "communication step [s]"}),
        Option("--t-closed", {"type": float, "default": 60.0}),
        Option("--t-open", {"type": float, "default": 300.0}),
        Option(
            "--alpha",
            {"type": float, "default": 0.0, "help": "prescribed degree of stability of the LQR"},
        ),
        Option("--no-figures", {"action": "store_false", "dest": "plots"}),
    ),
    lists_figures=False,
    summary_file="lqr_summary.json",
)
run, print_summary, main = runner.entry_points(SCENARIO)


__all__ = ["SCENARIO", "limit_cycle", "main", "poincare", "pole_path_runs", "run"]
