"""Scenario 4: the Hopf onset, by ramping the tunable dead load F slowly through F_cr.

The headline column ('skate', xi^ = [1/2, 15, 15, 50], c_i = 1.5) starts near rest (thetadot = 0.01)
at F = 0.99 F_cr, and one co-simulation of the NonholonomicColumn FMU (a hand-written fmpy master
loop: the tunable F is set between communication steps, a staircase of 0.05 s ... 0.5 s treads)
ramps F up to 1.1 F_cr. The amplitude of each oscillation is measured against the load of its cycle
and compared with the library's normal form (nhfmu.analysis.hopf:
|z|^2 = -Re(lambda)'(F - F_cr)/(l1 w0)).

Checks: the amplitude grows like (F - F_cr)^(1/2) (log-log slope over the tracked part of the ramp),
its agreement with the normal-form prediction close to F_cr, and the energy ledger closure with
the work of the load change, -integral X dF.

    python cosim/hopf_ramp.py [--out DIR] [--short]
"""

from __future__ import annotations

import numpy as np

from .._text import counted
from . import runner
from .fmus import ensure_fmu, fmu_start_values, instance
from .headline import KICK, STATES, headline_params
from .measurements import LEDGER, cycle_amplitudes, ledger
from .output_files import run_columns
from .plotting import decorate, plot_ledger
from .progress import progress_bar
from .report import block
from .scenario import OUT, Plot, Scenario, short_option

OUTPUTS = [*STATES, "X", *LEDGER]


def ramp_run(fmu, params, F_cr, rate, F_start, F_end, step=0.02, tread=0.5, progress=True) -> dict:
    """F(t) = F_start + rate t (updated every ``tread`` seconds) up to F_end; outputs every step."""
    stop = (F_end - F_start) / rate
    slave = instance(fmu, fmu_start_values(params.replace(F=F_start), **KICK), name="ramp")
    n = int(round(stop / step))
    every = max(1, int(round(tread / step)))
    rows = np.empty((n + 1, len(OUTPUTS)))
    F = np.empty(n + 1)
    rows[0] = slave.get(OUTPUTS)
    F[0] = F_start
    bar = progress_bar(stop, "Hopf ramp", progress)
    try:
        for k in range(n):
            if k % every == 0 and k:
                F_now = F_start + rate * k * step
                slave.set({"F": F_now})
            slave.step(step)
            rows[k + 1] = slave.get(OUTPUTS)
            F[k + 1] = F_start + rate * (k // every) * every * step
            if (k + 1) % 50 == 0:
                bar.update(50 * step)
    finally:
        bar.close()
        slave.close()
    res = {name: rows[:, j] for j, name in enumerate(OUTPUTS)}
    res["time"] = np.arange(n + 1) * step
    res["F"] = F
    return res


def master(session) -> dict:
    """The ramp from 0.99 F_cr to 1.1 F_cr at 0.01 N/s (short: 0.04 N/s), with the Hopf point."""
    from ..analysis.hopf import hopf_point

    params = headline_params()
    hopf = hopf_point(params)
    rate = 0.04 if session.short else 0.01  # N/s
    fmu = ensure_fmu("column", 2, session.fmu_dir)
    res = ramp_run(
        fmu, params, hopf.F, rate, 0.99 * hopf.F, 1.1 * hopf.F, progress=session.progress
    )
    return {"res": res, "hopf": hopf, "rate": rate}


def measure(runs, session) -> dict:
    """The amplitude per cycle against its load: the exponent, the normal form, the ledger."""
    res, hopf, rate = runs["res"], runs["hopf"], runs["rate"]
    F_cr, F_end = hopf.F, 1.1 * hopf.F
    t = res["time"]
    tm, amp = cycle_amplitudes(t, res["theta[1]"], res["omega[1]"])
    Fm = np.interp(tm, t, res["F"])
    dF = Fm - F_cr
    predicted = np.array([hopf.cycle_amplitude(F)[0] if F > F_cr else np.nan for F in Fm])
    # the amplitude tracks the cycle once it has caught up after the delayed growth of a slow
    # passage
    window = (dF > 0.25 * (F_end - F_cr)) & (dF < 0.75 * (F_end - F_cr))
    slope, intercept = np.polyfit(np.log(dF[window]), np.log(amp[window]), 1)
    near = window & (dF < 0.4 * (F_end - F_cr))
    ratio = amp[near] / predicted[near]
    # the change of -F X at fixed X
    load_work = -np.concatenate([[0.0], np.cumsum(res["X"][:-1] * np.diff(res["F"]))])
    return {
        "F_cr": F_cr,
        "lyapunov": hopf.lyapunov,
        "crossing_speed": hopf.crossing_speed,
        "omega0": hopf.omega,
        "rate": rate,
        "exponent": float(slope),
        "fit_range": [float(dF[window].min()), float(dF[window].max())],
        "amplitude_over_prediction_near": [float(ratio.min()), float(ratio.max())],
        "near_range": [float(dF[near].min()), float(dF[near].max())],
        "ledger_closure": ledger(res, extra_work=load_work)["closure"],
        "n_cycles_fitted": int(window.sum()),
        "res": res,
        "cycles": {"time": tm, "F": Fm, "amplitude_theta1": amp, "normal_form_theta1": predicted},
        "fit": {"window": window, "intercept": intercept},
        "load_work": load_work,
    }


def tables(runs, s) -> dict:
    return {
        "hopf_ramp.csv": run_columns(runs["res"], OUTPUTS, lead=("time", "F"), every=5),
        "hopf_ramp_cycles.csv": s["cycles"],
    }


def draw(axes, runs, s) -> None:
    """theta_1 against the load with the amplitudes, their log-log fit, the ledger."""
    res, hopf, F_cr = runs["res"], runs["hopf"], s["F_cr"]
    Fm, amp, predicted = (s["cycles"][k] for k in ("F", "amplitude_theta1", "normal_form_theta1"))
    dF, window, slope = Fm - F_cr, s["fit"]["window"], s["exponent"]
    ax = axes[0]
    ax.plot(
        res["F"], res["theta[1]"], lw=0.4, color="tab:blue", label=r"$\theta_1$ during the ramp"
    )
    ax.plot(Fm, amp, "o", ms=3, color="k", label="measured amplitude per cycle")
    Fg = np.linspace(F_cr, 1.1 * F_cr, 200)
    ax.plot(Fg, [hopf.cycle_amplitude(F)[0] for F in Fg], "r--", label=r"normal form $2|q_1||z|$")
    ax.axvline(F_cr, color="0.5", ls=":", label=f"F_cr = {F_cr:.4f} N")
    decorate(
        ax,
        "dead load F [N]",
        r"$\theta_1$ [rad]",
        f"ramp dF/dt = {s['rate']:g} N/s through the Hopf point",
        dict(fontsize=8, loc="upper left", bbox_to_anchor=(0.16, 1.0)),  # right of F_cr
    )
    ax = axes[1]
    ok = dF > 0
    ax.loglog(dF[ok], amp[ok], "o", ms=3, color="k", label="measured")
    ax.loglog(dF[ok], predicted[ok], "r--", label=f"normal form (l1 = {hopf.lyapunov:.4f})")
    fit = np.exp(s["fit"]["intercept"]) * dF[window] ** slope
    ax.loglog(dF[window], fit, "b-", lw=2, label=f"fit: exponent {slope:.3f}")
    decorate(
        ax,
        r"$F - F_{cr}$ [N]",
        r"amplitude of $\theta_1$ [rad]",
        r"amplitude $\propto (F - F_{cr})^{1/2}$",
        dict(fontsize=8),
    )
    plot_ledger(
        axes[2],
        res["time"],
        res,
        "energy ledger (ramped load)",
        extra_work=s["load_work"],
        extra_label=r"load change $-\int X\,dF$",
    )


def report(s: dict, session=None) -> list[str]:
    fit_range = f"{s['fit_range'][0]:.3f} .. {s['fit_range'][1]:.3f}"
    return [
        block(
            "Hopf onset by a slow ramp of F",
            {
                "F_cr [N], omega0 [rad/s]": f"{s['F_cr']:.6f}, {s['omega0']:.6f}",
                "l1, dRe(lambda)/dF": f"{s['lyapunov']:.6g}, {s['crossing_speed']:.6g}",
                "ramp rate [N/s]": s["rate"],
                "fitted exponent of F - F_cr": s["exponent"],
                "fit range of F - F_cr [N]": (
                    f"{fit_range} ({counted(s['n_cycles_fitted'], 'cycle')})"
                ),
                "measured / normal form (near F_cr)": "{:.4f} .. {:.4f}".format(
                    *s["amplitude_over_prediction_near"]
                ),
                "energy ledger closure (with -int X dF)": s["ledger_closure"],
            },
        )
    ]


SCENARIO = Scenario(
    "hopf_ramp",
    __doc__,
    measure,
    report,
    master=master,
    tables=tables,
    plots=(Plot("hopf_ramp.png", draw, {"ncols": 3, "figsize": (17, 5)}, {"which": "both"}),),
    options=(OUT, short_option("faster ramp (as the tests)")),
)
run, print_summary, main = runner.entry_points(SCENARIO)


__all__ = ["SCENARIO", "main", "print_summary", "ramp_run", "run"]
