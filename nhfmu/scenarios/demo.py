"""``nhfmu demo``: the README's first command on a fresh machine.

Builds the FMUs if needed, co-simulates scenario 1 (the headline case: 'skate', dead load
F = 1.1 F_cr, the paper's Fig. 12 limit cycle) through fmpy on the pythonfmu FMU with a progress
bar, prints the stability summary (flutter and divergence loads, the Hopf type, l1), the figures
of merit of the limit cycle and where the figures and data went. Then it checks the FMU against an
independent implementation: the library's own integration of the equations of motion
(``nhfmu.physics.dynamics.integrate``: the equations in Python from the energies, scipy's DOP853),
over the first ``COMPARED_SECONDS`` (the library is slower than the FMU's compiled core). Last,
the same case on the native FMU: its wall time, and its difference from the pythonfmu FMU, which
is zero by construction (both step the same compiled C core: a check of the two FMU wrappers,
not of the physics).
"""

from __future__ import annotations

import time

import numpy as np

from . import limit_cycles, runner
from .output_files import DEFAULT_OUT
from .report import block
from .scenario import Scenario

#: the trajectories compared: the states
STATES = ("theta[1]", "theta[2]", "omega[1]", "omega[2]", "X")
#: the simulated seconds compared with the library's integration (the transient and ~6 periods)
COMPARED_SECONDS = 60.0
#: the largest difference allowed, relative to each state's range
AGREEMENT = 1e-6
UNITS = {"theta": "rad", "omega": "rad/s", "X": "m"}


def largest_difference(a: dict, b: dict) -> dict:
    """The largest difference of the state trajectories of two runs ({name: array} with 'time',
    sampled at the same times): absolute, of which state, and relative to each state's range."""
    if not np.array_equal(a["time"], b["time"]):
        raise ValueError("the two runs were not sampled at the same times")
    diff = {n: float(np.max(np.abs(a[n] - b[n]))) for n in STATES}
    worst = max(diff, key=diff.get)
    return {
        "largest_difference": diff[worst],
        "largest_difference_of": worst,
        "relative": max(diff[n] / np.ptp(a[n]) for n in STATES),
    }


def library_run(params, times) -> dict:
    """The library's integration of the equations of motion (DOP853 at rtol 1e-10) from the
    scenario's start (theta = 0, thetadot = 0.01) at ``times``, as {name: array} with 'time'."""
    from ..physics.dynamics import integrate

    run = integrate(params, float(times[-1]), t_eval=times)
    states = {f"theta[{i + 1}]": run.theta[:, i] for i in range(params.N)}
    states.update({f"omega[{i + 1}]": run.omega[:, i] for i in range(params.N)})
    return {"time": np.asarray(times), "X": run.X, **states}


def window(res: dict, stop: float) -> dict:
    keep = res["time"] <= stop + 1e-9
    return {n: np.asarray(res[n])[keep] for n in ("time", *STATES)}


def runs(session) -> dict:
    """The headline case ('skate', 300 s) on the pythonfmu FMU and on the native FMU."""
    stop = 300.0
    return {
        "skate": limit_cycles.fmu_run("skate", stop),
        "native": limit_cycles.fmu_run("skate", stop, kind="native"),
    }


def preface(session) -> list[str]:
    """The FMUs, and the stability summary of the case."""
    from ..analysis.summary import analyze, summary_text

    return [
        f"FMUs: {session.fmus['skate']}, {session.fmus['native']}",
        summary_text(analyze(limit_cycles.headline("skate")[0]), explain=True),
    ]


def measure(runs, session) -> dict:
    """The limit cycle's figures of merit (as ``limit_cycles``), the pythonfmu FMU against the
    library's integration and against the native FMU."""
    params, _ = limit_cycles.headline("skate")
    summary = limit_cycles.measure({"skate": runs["skate"]}, session)
    s = summary["skate"]
    cycle_ok = (
        s["return_residual"] < 1e-4
        and s["mean_velocity_spread"] < 1e-4
        and s["ledger_closure"] < 1e-6
    )
    fmu_run = window(runs["skate"], COMPARED_SECONDS)
    clock = time.perf_counter()
    library = library_run(params, fmu_run["time"])
    library_wall = time.perf_counter() - clock
    against_library = largest_difference(fmu_run, library)
    wrappers = largest_difference(runs["skate"], runs["native"])
    return dict(
        summary,
        against_library=against_library,
        library_wall_time=library_wall,
        wrappers=wrappers,
        ok=cycle_ok
        and against_library["relative"] < AGREEMENT
        and wrappers["relative"] < AGREEMENT,
    )


def report(s: dict, session) -> list[str]:
    """The limit cycle, the two comparisons, the verdict."""
    against_library, worst = s["against_library"], s["against_library"]["largest_difference_of"]
    stop = s["cases"]["skate"]["res"]["time"][-1]
    return [
        *runner.summary_lines(limit_cycles.SCENARIO, s),
        f"  data: {session.out / 'limit_cycles_skate.csv'}",
        block(
            f"the pythonfmu FMU against an independent implementation, 0 to {COMPARED_SECONDS:g} s",
            {
                f"largest difference ({worst}) [{UNITS[worst.split('[')[0]]}]": against_library[
                    "largest_difference"
                ],
                "relative to that state's range": against_library["relative"],
                "library wall time [s]": s["library_wall_time"],
            },
            note="theta, omega and X every 0.01 s of the FMU (its compiled C core, DOP853 in C) "
            "against the library's integration of the equations of motion (nhfmu.physics.dynamics: "
            "the equations in Python from the energies, scipy's DOP853 at rtol 1e-10)",
        ),
        block(
            f"the same case on the native FMU ({stop:g} s)",
            {
                "pythonfmu FMU wall time [s]": session.wall_times["skate"],
                "native FMU wall time [s]": session.wall_times["native"],
                "largest difference of the two FMUs": s["wrappers"]["largest_difference"],
            },
            note="both FMUs step the same compiled C core, so they agree by construction: this "
            "checks the two FMU wrappers, not the physics",
        ),
        f"\nlimit cycle checks {'passed' if s['ok'] else 'FAILED'}; "
        f"demo wall time {time.perf_counter() - session.started:.1f} s",
    ]


SCENARIO = Scenario(
    "demo",
    __doc__,
    measure,
    report,
    runs=runs,
    tables=lambda runs, s: limit_cycles.tables({"skate": runs["skate"]}, s),
    plots=limit_cycles.PLOTS,
    options=(),
    lists_figures=False,
    preface=preface,
    exit_code=lambda s: 0 if s["ok"] else 1,
)


def run_demo(out=DEFAULT_OUT, progress: bool = True) -> int:
    """Run the demo; returns the exit code (0 when every check of the limit cycle holds and the
    FMU agrees with the library's integration and with the native FMU)."""
    return runner.run_and_report(SCENARIO, out=out, progress=progress)


__all__ = [
    "AGREEMENT",
    "COMPARED_SECONDS",
    "SCENARIO",
    "STATES",
    "largest_difference",
    "library_run",
    "run_demo",
]
