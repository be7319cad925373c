"""The scenario record: what a scenario is, as data. ``nhfmu.scenarios.runner`` runs any of them
the same way (simulate, measure, write the CSV files, draw, print the summary); a scenario module
declares its record and the functions particular to it (its parameters, its measurements, the
panels of its figures, the lines of its summary)."""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any


@dataclass(frozen=True)
class FmuRun:
    """One fmpy run of a scenario: the FMU (``ensure_fmu``'s kind and N), its start values, the
    outputs recorded every ``step`` seconds up to ``stop``, and the words of its progress bar."""

    kind: str
    N: int
    start_values: Mapping
    outputs: Sequence[str]
    stop: float
    desc: str
    step: float = 0.01


@dataclass(frozen=True)
class Session:
    """One run of a scenario: what it was asked (``short``, ``options``: the scenario's own
    keywords, ``plots``), where it writes (``out``) and finds its FMUs (``fmu_dir``), and what the
    runner filled in on the way: the FMUs' paths and the wall times of the fmpy runs (by run)."""

    out: Path
    short: bool = False
    fmu_dir: str | Path | None = None
    progress: bool = True
    plots: bool = True
    options: Mapping = field(default_factory=dict)
    started: float = 0.0
    fmus: dict = field(default_factory=dict)
    wall_times: dict = field(default_factory=dict)


@dataclass(frozen=True)
class Plot:
    """A figure of a scenario: its file in the output folder, ``draw(axes, runs, summary)`` that
    fills the panels, and ``layout`` (``plotting.figure``'s keywords, or a function of the summary
    that returns them). Every panel gets a light grid (``grid``: more keywords of ``ax.grid``)."""

    file: str
    draw: Callable[[Any, Mapping, dict], None]
    layout: Mapping | Callable[[dict], Mapping] = field(default_factory=dict)
    grid: Mapping = field(default_factory=dict)


@dataclass(frozen=True)
class Option:
    """A command-line option: ``argparse``'s flag and keywords; the options marked ``exclusive``
    form one mutually exclusive group (--short | --long). Its destination is the keyword the
    runner's ``run`` gets."""

    flag: str
    kwargs: Mapping = field(default_factory=dict)
    exclusive: bool = False


#: the command line of most scenarios: ``[--out DIR] [--short]``
OUT = Option("--out", {"default": None, "help": "output folder (default cosim/output)"})


def short_option(help: str = "shorter run (as the tests)") -> Option:
    """``--short`` (exclusive with a ``--long``), with its ``help``."""
    return Option("--short", {"action": "store_true", "help": help}, exclusive=True)


def _nothing(*args) -> dict:
    return {}


@dataclass(frozen=True)
class Scenario:
    """A scenario as data.

    ``doc``: its description (the command line prints the first paragraph). Its runs: ``runs``
    (the fmpy runs the runner makes, {name: FmuRun}) or ``master`` (its own master: a loop over
    FMU instances, fmpy's SSP master; {name: result}), both functions of the ``Session``.
    ``measure(runs, session)``: the summary, the figures of merit. ``tables(runs, summary)``:
    {CSV file: {column: values}}. ``plots``: its figures. ``report(summary, session)``: the lines
    it prints (the figures' paths follow when ``lists_figures``); ``preface(session)``: the lines
    it prints before its runs, once their FMUs are found. ``options``: its command line.
    ``summary_file``: a JSON file of the summary (with the wall time). ``exit_code(summary)``: what
    ``main`` returns."""

    name: str
    doc: str
    measure: Callable[[Mapping, Session], dict]
    report: Callable[[dict, Session], list[str]]
    runs: Callable[[Session], Mapping[str, FmuRun]] | None = None
    master: Callable[[Session], Mapping] | None = None
    tables: Callable[[Mapping, dict], Mapping[str, Mapping]] = _nothing
    plots: tuple[Plot, ...] = ()
    options: tuple[Option, ...] = (OUT, short_option())
    lists_figures: bool = True
    preface: Callable[[Session], list[str]] | None = None
    summary_file: str | None = None
    exit_code: Callable[[dict], int] = lambda summary: 0


__all__ = ["OUT", "FmuRun", "Option", "Plot", "Scenario", "Session", "short_option"]
