"""The one runner of the scenarios: a ``Scenario`` record simulated (its fmpy runs or its own
master), measured, written (CSV, and JSON where it keeps one), drawn and reported, and its
command line. Each scenario module exposes ``run``, ``print_summary`` and ``main`` as this
module's functions bound to its record (``entry_points``)."""

from __future__ import annotations

import argparse
import json
import time
from functools import partial

from . import fmus, plotting
from .output_files import out_dir, write_csv
from .report import figure_lines
from .scenario import FmuRun, Plot, Scenario, Session

#: the keywords of ``run`` itself; the command line's other options are the scenario's own
COMMON = ("out", "short", "fmu_dir", "progress", "plots", "printing")


def find_fmus(runs: dict[str, FmuRun], session: Session) -> None:
    """The FMUs of the fmpy runs {name: FmuRun} not yet in ``session.fmus``, found or built."""
    for name, r in runs.items():
        if name not in session.fmus:
            session.fmus[name] = fmus.ensure_fmu(r.kind, r.N, session.fmu_dir)


def simulate_runs(runs: dict[str, FmuRun], session: Session) -> dict:
    """The fmpy runs {name: FmuRun}, their FMUs found (or built) first: {name: {output: array}};
    the FMUs' paths and the runs' wall times go to ``session``."""
    find_fmus(runs, session)
    results = {}
    for name, r in runs.items():
        start = time.perf_counter()
        results[name] = fmus.fmpy_run(
            session.fmus[name],
            r.stop,
            r.start_values,
            r.outputs,
            step=r.step,
            desc=r.desc,
            progress=session.progress,
        )
        session.wall_times[name] = time.perf_counter() - start
    return results


def draw(plot: Plot, runs, summary: dict, session: Session):
    """One figure of a scenario, written to the output folder."""
    layout = plot.layout(summary) if callable(plot.layout) else plot.layout
    fig, axes = plotting.figure(**layout)
    plot.draw(axes, runs, summary)
    for ax in axes.flat if hasattr(axes, "flat") else [axes]:
        ax.grid(alpha=0.3, **plot.grid)
    return plotting.save(fig, session.out / plot.file)


def run_session(
    scenario: Scenario,
    out=None,
    short: bool = False,
    fmu_dir=None,
    progress: bool = True,
    plots: bool = True,
    printing: bool = False,
    **options,
):
    """Run ``scenario`` through its FMU(s) (built into ``fmu_dir``, default fmus/, when missing
    or stale); write its CSV (and with ``plots`` PNG) files to ``out`` (default cosim/output);
    ``short``: the tests' shorter run; ``printing``: print its preface once its FMUs are found;
    ``options``: the scenario's own (their defaults: its command line's). Returns (the summary,
    its figures of merit with 'figures', the PNGs' paths; the Session it ran in)."""
    started = time.perf_counter()
    own = {k: v for k, v in vars(parser(scenario).parse_args([])).items() if k not in COMMON}
    session = Session(
        out_dir(out), short, fmu_dir, progress, plots, {**own, **options}, started=started
    )
    planned = scenario.runs(session) if scenario.runs is not None else None
    find_fmus(planned or {}, session)
    for line in scenario.preface(session) if printing and scenario.preface else ():
        print(line)
    runs = simulate_runs(planned, session) if planned is not None else scenario.master(session)
    summary = scenario.measure(runs, session)
    for file, columns in scenario.tables(runs, summary).items():
        write_csv(session.out / file, columns)
    figures = [draw(p, runs, summary, session) for p in scenario.plots] if plots else []
    if scenario.summary_file is not None:
        kept = dict(summary, wall_time_s=time.perf_counter() - session.started)
        (session.out / scenario.summary_file).write_text(json.dumps(kept, indent=1) + "\n")
    summary["figures"] = [str(f) for f in figures]
    return summary, session


def run(scenario: Scenario, out=None, **keywords) -> dict:
    """The summary of ``run_session(scenario, out, **keywords)``."""
    return run_session(scenario, out, **keywords)[0]


def summary_lines(scenario: Scenario, summary: dict, session: Session | None = None) -> list[str]:
    """What ``print_summary`` prints: the scenario's report, then where its figures went."""
    lines = scenario.report(summary, session)
    return [*lines, *figure_lines(summary)] if scenario.lists_figures else lines


def print_summary(scenario: Scenario, summary: dict, session: Session | None = None) -> None:
    """Print the summary of ``run``'s result (``session``: the run's, for a report that names
    its output folder)."""
    for line in summary_lines(scenario, summary, session):
        print(line)


def parser(scenario: Scenario) -> argparse.ArgumentParser:
    """The command line of a scenario: its options, the exclusive ones in one group."""
    parser = argparse.ArgumentParser(description=scenario.doc.split("\n\n")[0])
    group = None
    for option in scenario.options:
        if option.exclusive:
            group = group or parser.add_mutually_exclusive_group()
            group.add_argument(option.flag, **option.kwargs)
        else:
            parser.add_argument(option.flag, **option.kwargs)
    return parser


def run_and_report(scenario: Scenario, out=None, **keywords) -> int:
    """``run_session``, then print the summary; returns the scenario's exit code."""
    summary, session = run_session(scenario, out, printing=True, **keywords)
    print_summary(scenario, summary, session)
    return scenario.exit_code(summary)


def main(scenario: Scenario, argv=None) -> int:
    """``python cosim/<name>.py ...``: ``run_and_report`` with the command line's options."""
    return run_and_report(scenario, **vars(parser(scenario).parse_args(argv)))


def entry_points(scenario: Scenario):
    """(run, print_summary, main) of a scenario module: the runner's, bound to its record."""
    return partial(run, scenario), partial(print_summary, scenario), partial(main, scenario)


__all__ = [
    "COMMON",
    "draw",
    "entry_points",
    "find_fmus",
    "main",
    "parser",
    "print_summary",
    "run",
    "run_and_report",
    "run_session",
    "simulate_runs",
    "summary_lines",
]
