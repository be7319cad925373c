"""Shared helpers of the co-simulation scripts: the headline case, FMUs built when needed, fmpy runs
with a progress bar, a small two-FMU master, cycle measurements, the energy ledger, CSV and PNG
output, the printed report and the command line (--out, --short).

Every script in cosim/ has ``run(out=..., short=False) -> dict`` (the figures of merit it checks),
``print_summary(summary)`` and ``main()`` (made by ``script`` below); the tests call ``run`` with
``short=True`` and their own FMU folder.
"""

from __future__ import annotations

import argparse
import csv
import os
import textwrap
from pathlib import Path

import numpy as np

#: where the scenarios write their CSV and PNG files (relative to the working folder)
DEFAULT_OUT = Path("cosim") / "output"
#: where the scenarios find (or build) their FMUs: $NHFMU_FMU_DIR, else fmus/ in the working folder
FMU_DIR = Path(os.environ.get("NHFMU_FMU_DIR", "fmus"))

COLORS = {
    "skate": "tab:blue",
    "violin": "tab:red",
    "free": "k",
    "driven": "tab:orange",
    "other": "tab:green",
}
#: the initial state of the scenarios that start near rest: straight, thetadot_i(0) = 0.01
KICK = {"theta_start": [0, 0], "omega_start": [0.01, 0.01]}


# --- the headline case -------------------------------------------------------------------------
def headline_params(**kw):
    """The paper's headline double pendulum, xi^ = [1/2, 15, 15, 50], c_i = 1.5 (``kw``: constraint,
    F, ... as ``from_dimensionless`` takes them)."""
    from ..physics.parameters import from_dimensionless

    return from_dimensionless([0.5, 15, 15, 50], c=[0, 0, 1.5, 0], N=2, **kw)


def flutter_control(params) -> float:
    """The flutter load that controls the onset (``critical_loads(..., divergence=False)``)."""
    from ..analysis.stability import critical_loads

    return critical_loads(params, divergence=False).flutter_control


# --- FMUs -------------------------------------------------------------------------------------
def _sources_mtime() -> float:
    """The newest modification time of the package's sources (an FMU built before it is stale)."""
    package = Path(__file__).resolve().parent.parent
    files = [f for pattern in ("*.py", "*.c", "*.h") for f in package.rglob(pattern)]
    return max(f.stat().st_mtime for f in files)


def ensure_fmu(
    kind: str = "column", N: int = 2, folder: str | Path | None = None, quiet: bool = False
) -> Path:
    """The path of ``NonholonomicColumn_N{N}.fmu`` (kind 'column', the pythonfmu FMU),
    ``NonholonomicColumnNative_N{N}.fmu`` ('native') or ``NonholonomicDriven_N{N}.fmu`` ('driven')
    in ``folder`` (default ``FMU_DIR``), built when missing, older than the sources, built with
    other compiler flags (``host_flags``) or not a valid FMU that runs here (truncated, corrupt, no
    binary for this platform)."""
    from ..errors import InvalidFmuError
    from ..fmu.building.compiler import host_flags
    from ..fmu.building.pipeline import build_model
    from ..fmu.core.sources import MODEL_NAME as NATIVE_NAME
    from ..fmu.hosting.host import check_runnable_fmu
    from ..fmu.native.builder import build_native_fmu
    from ..fmu.python import fmus

    folder = Path(folder) if folder is not None else FMU_DIR
    builders = {
        "column": (fmus.COLUMN.name, lambda: build_model(fmus.COLUMN, N=N, out=folder)),
        "driven": (fmus.DRIVEN.name, lambda: build_model(fmus.DRIVEN, N=N, out=folder)),
        "native": (NATIVE_NAME, lambda: build_native_fmu(N=N, out=folder)),
    }
    name, make = builders[kind]
    path = folder / f"{name}_N{N}.fmu"
    # the host compiler's extra flags (NHFMU_SANITIZE, NHFMU_EXTRA_CFLAGS) it was built with, beside
    # it: an FMU built with other flags is rebuilt (no file: none)
    stamp = path.with_name(path.name + ".flags")
    flags = " ".join(host_flags())
    built_with = stamp.read_text() if stamp.exists() else ""
    note = ""
    if path.exists() and path.stat().st_mtime >= _sources_mtime() and built_with == flags:
        try:
            check_runnable_fmu(path)
            return path
        except InvalidFmuError as exc:
            note = f" (not a valid FMU: {exc.reason})"
    if not quiet:
        print(f"building {path}{note} ...", flush=True)
    built = Path(make())
    if flags:
        stamp.write_text(flags)
    else:
        stamp.unlink(missing_ok=True)
    # the path as the folder was given (relative stays relative), as where the FMU existed
    return path if built.resolve() == path.resolve() else built


def fmu_start_values(params, **extra) -> dict:
    """The FMU start values of a parameter set (``Parameters.coded``) plus ``extra``
    (``theta_start=[...]`` per-bar lists are expanded)."""
    values = params.coded()
    for key, value in extra.items():
        if isinstance(value, (list, tuple, np.ndarray)):
            values.update({f"{key}[{i}]": float(v) for i, v in enumerate(value, 1)})
        else:
            values[key] = value
    return values


def instance(fmu_path, start_values: dict, name: str = "fmu"):
    """An initialized ``nhfmu.fmu.hosting.host.FmuInstance`` of ``fmu_path`` with ``start_values``,
    for a hand-written master loop."""
    from ..fmu.hosting.host import FmuInstance

    return FmuInstance(fmu_path, name=name).initialize(start_values)


def terminal_bar(total, desc: str, unit: str, enabled: bool = True, **options):
    """A tqdm bar drawn only where stderr is a terminal: its carriage returns would fill a piped
    log (a no-op object when disabled or piped). Every progress bar of nhfmu is one of these."""
    from tqdm import tqdm

    # disable=None: tqdm's own test, off where stderr is not a terminal
    return tqdm(total=total, desc=desc, unit=unit, disable=None if enabled else True, **options)


def progress_bar(total: float, desc: str, enabled: bool = True):
    """A terminal_bar over simulated seconds."""
    return terminal_bar(
        round(total, 6),
        desc,
        "s",
        enabled,
        leave=True,
        bar_format=(
            "{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total:.0f} s [{elapsed}<{remaining}]"
        ),
    )


def simulate(
    fmu_path,
    stop_time: float,
    start_values: dict,
    outputs,
    step: float = 0.01,
    desc: str = "co-simulation",
    progress: bool = True,
) -> dict:
    """One FMU through ``fmpy.simulate_fmu`` with a progress bar; returns {name: array} with
    'time'."""
    import fmpy

    from ..fmu.hosting.host import check_fmpy_grid, unzipped

    check_fmpy_grid(
        fmu_path, {"stop_time": stop_time, "output_interval": step, "output": list(outputs)}
    )
    bar = progress_bar(stop_time, desc, progress)
    last = [0.0]

    def step_finished(time, recorder):
        if time - last[0] >= 1.0 or time >= stop_time - 1e-9:
            bar.update(time - last[0])
            last[0] = time
        return True

    try:
        res = fmpy.simulate_fmu(
            unzipped(fmu_path),
            start_time=0.0,
            stop_time=stop_time,
            step_size=step,
            output_interval=step,
            start_values=start_values,
            output=list(outputs),
            step_finished=step_finished,
        )
    finally:
        bar.close()
    return {name: np.asarray(res[name]) for name in res.dtype.names}


# --- measurements ------------------------------------------------------------------------------
def upward_crossings(t, x, level: float = 0.0) -> np.ndarray:
    """Times where x crosses ``level`` upwards (linear interpolation)."""
    x = np.asarray(x) - level
    i = np.nonzero((x[:-1] < 0) & (x[1:] >= 0))[0]
    return t[i] - x[i] * (t[i + 1] - t[i]) / (x[i + 1] - x[i])


def section_points(t, states: np.ndarray, trigger) -> tuple[np.ndarray, np.ndarray]:
    """Poincare section {trigger = 0, upwards}: crossing times and the states there (rows)."""
    trigger = np.asarray(trigger)
    i = np.nonzero((trigger[:-1] < 0) & (trigger[1:] >= 0))[0]
    w = -trigger[i] / (trigger[i + 1] - trigger[i])
    times = t[i] + w * (t[i + 1] - t[i])
    pts = states[i] + w[:, None] * (states[i + 1] - states[i])
    return times, pts


def return_map(t, states: np.ndarray, trigger, last: int = 5) -> dict:
    """Periodicity of the orbit from its Poincare section: residual = max over the last ``last``
    returns of |P_{k+1} - P_k| / (the size of the orbit); the periods between returns."""
    times, pts = section_points(t, states, trigger)
    if len(times) < last + 1:
        return {"residual": np.inf, "periods": np.diff(times), "points": pts, "times": times}
    size = np.max(np.ptp(states[len(states) // 2 :], axis=0))
    steps = np.abs(np.diff(pts[-(last + 1) :], axis=0)).max(axis=1)
    return {
        "residual": float(steps.max() / size),
        "periods": np.diff(times),
        "points": pts,
        "times": times,
        "period": float(np.mean(np.diff(times[-(last + 1) :]))),
    }


def mean_velocities(t, X, times) -> np.ndarray:
    """Mean block velocity over each interval between successive section times."""
    Xs = np.interp(times, t, X)
    return np.diff(Xs) / np.diff(times)


def velocity_figures(v) -> dict:
    """The mean of per-period mean velocities ``v`` and their spread relative to it."""
    return {
        "mean_velocity": float(np.mean(v)),
        "mean_velocity_spread": float(np.ptp(v) / abs(np.mean(v))),
    }


def cycle_amplitudes(t, x, trigger) -> tuple[np.ndarray, np.ndarray]:
    """Half the peak-to-peak of x over each cycle between upward crossings of ``trigger``:
    (mid times, amplitudes)."""
    times = upward_crossings(t, trigger)
    mids, amps = [], []
    for a, b in zip(times[:-1], times[1:], strict=False):
        m = (t >= a) & (t <= b)
        if m.sum() > 3:
            mids.append(0.5 * (a + b))
            amps.append(0.5 * np.ptp(x[m]))
    return np.array(mids), np.array(amps)


def ledger(res: dict, extra_work=None) -> dict:
    """The energy ledger E_kin + E_pot + E_diss - W_in (- extra work) = const: its drift relative to
    the largest term."""
    balance = res["E_kin"] + res["E_pot"] + res["E_diss"] - res["W_in"]
    if extra_work is not None:
        balance = balance - extra_work
    scale = max(np.max(np.abs(res[k])) for k in ("E_kin", "E_pot", "E_diss", "W_in"))
    drift = balance - balance[0]
    return {
        "balance": balance,
        "drift": drift,
        "closure": float(np.max(np.abs(drift)) / scale),
        "scale": scale,
    }


# --- files ---------------------------------------------------------------------------------------
def out_dir(out) -> Path:
    """The output folder ``out`` (default DEFAULT_OUT), created if needed."""
    path = Path(out) if out is not None else DEFAULT_OUT
    path.mkdir(parents=True, exist_ok=True)
    return path


def write_csv(path: Path, columns: dict, every: int = 1) -> Path:
    """Columns {name: array} of equal length, every ``every``-th row (a negative zero written
    0)."""
    names = list(columns)
    rows = np.column_stack([np.asarray(columns[n], float) for n in names])[::every] + 0.0
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        w.writerows([f"{v:.10g}" for v in row] for row in rows)
    return path


def write_outputs(path: Path, res: dict, outputs, lead=("time",), every: int = 1, **extra) -> Path:
    """The columns ``lead`` + ``outputs`` of a run {name: array}, then ``extra`` columns."""
    return write_csv(path, dict({k: res[k] for k in [*lead, *outputs]}, **extra), every=every)


def figure(nrows=1, ncols=1, **kw):
    """A matplotlib figure and axes (``plt.subplots``) on the non-interactive Agg backend."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(nrows, ncols, **kw)
    return fig, axes


def decorate(ax, xlabel=None, ylabel=None, title=None, legend=None):
    """Axis labels, title and a legend (``legend``: the keyword arguments of ``ax.legend``; None: no
    legend)."""
    if xlabel is not None:
        ax.set_xlabel(xlabel)
    if ylabel is not None:
        ax.set_ylabel(ylabel)
    if title is not None:
        ax.set_title(title)
    if legend is not None:
        ax.legend(**legend)


def twin_legend(ax, twin, **kw):
    """One legend on ``ax`` for the lines of ``ax`` and of its twin axis."""
    h1, l1 = ax.get_legend_handles_labels()
    h2, l2 = twin.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, **kw)


def save(fig, path: Path, grid=None, **grid_kw) -> Path:
    """Write the figure (``grid``: axes to draw a grid on first, alpha 0.3 and ``grid_kw``)."""
    import matplotlib.pyplot as plt

    for ax in grid if grid is not None else ():
        ax.grid(alpha=0.3, **grid_kw)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_ledger(ax, t, res: dict, title: str, extra_work=None, extra_label: str | None = None):
    """The energy ledger on one axis: E_kin, E_pot, E_diss, W_in (and ``extra_work``) on a
    symmetric log scale, linear below the decade under a tenth of the smallest term that is not
    zero throughout,
    so that a small term (E_kin beside a growing E_diss) is not drawn flat on zero; the balance's
    drift on a second axis of its own scale."""
    led = ledger(res, extra_work)
    terms = [
        (res["E_kin"], "kinetic $E_{kin}$"),
        (res["E_pot"], "potential $E_{pot}$ (springs + load)"),
        (res["E_diss"], "dissipated $E_{diss}$"),
        (res["W_in"], "input work $W_{in}$"),
    ]
    if extra_work is not None:
        terms.append((extra_work, extra_label or "extra work"))
    sizes = [float(np.max(np.abs(v))) for v, _ in terms]
    for (values, label), size in zip(terms, sizes, strict=True):
        ax.plot(t, values, label=label if size > 0 else f"{label} = 0 throughout", lw=1)
    smallest = max(min((s for s in sizes if s > 0), default=1.0), 1e-12 * max(sizes))
    ax.set_yscale("symlog", linthresh=10.0 ** np.floor(np.log10(0.1 * smallest)))
    twin = ax.twinx()
    twin.plot(
        t,
        led["drift"],
        color="0.6",
        lw=0.5,
        label=f"balance drift, right (max {led['closure']:.1e} of the largest term)",
    )
    ax.set_zorder(twin.get_zorder() + 1)  # the energies over the drift
    ax.patch.set_visible(False)
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("energy [J] (symmetric log scale)")
    twin.set_ylabel("balance drift [J]")
    ax.set_title(title)
    twin_legend(ax, twin, fontsize=7, loc="best")
    ax.grid(alpha=0.3)
    return led


def ledger_figure(path: Path, panels, figsize, ncols: int | None = None) -> Path:
    """A row of ``ncols`` (default: one per panel) energy ledgers, the panels (t, res, title) from
    the left, written to ``path``."""
    fig, axes = figure(1, ncols or len(panels), figsize=figsize, squeeze=False)
    for ax, (t, res, title) in zip(axes.flat, panels, strict=False):
        plot_ledger(ax, t, res, title)
    return save(fig, path)


def report(title: str, items: dict, note: str = "") -> None:
    """Print a titled block of ``items`` ({label: value}), floats to 6 significant digits, with
    ``note`` (what the block is) under the title."""
    print(f"\n== {title}")
    if note:
        print(textwrap.fill(note, width=98, initial_indent="   ", subsequent_indent="   "))
    for key, value in items.items():
        if isinstance(value, float):
            print(f"  {key:38s} {value:.6g}")
        else:
            print(f"  {key:38s} {value}")


def report_figures(summary: dict) -> None:
    """Print where a scenario's figures went (``summary['figures']``)."""
    for f in summary["figures"]:
        print(f"  figure: {f}")


# --- the command line ----------------------------------------------------------------------------
def script(
    run,
    print_summary,
    doc: str,
    short_help: str = "shorter run (as the tests)",
    long_help: str | None = None,
):
    """The command line of a scenario, ``python cosim/<name>.py [--out DIR] [--short]`` (and
    ``--long`` when ``long_help`` is given, exclusive with --short): returns its
    ``main(argv=None)``, ``print_summary(run(out, short[, long]))``."""

    def main(argv=None) -> None:
        parser = argparse.ArgumentParser(description=doc.splitlines()[0])
        parser.add_argument("--out", default=None, help="output folder (default cosim/output)")
        group = parser.add_mutually_exclusive_group()
        group.add_argument("--short", action="store_true", help=short_help)
        if long_help is not None:
            group.add_argument("--long", action="store_true", help=long_help)
        args = parser.parse_args(argv)
        extra = {"long": args.long} if long_help is not None else {}
        print_summary(run(args.out, args.short, **extra))

    return main


__all__ = [
    "COLORS",
    "DEFAULT_OUT",
    "FMU_DIR",
    "KICK",
    "headline_params",
    "flutter_control",
    "ensure_fmu",
    "fmu_start_values",
    "instance",
    "progress_bar",
    "simulate",
    "upward_crossings",
    "section_points",
    "return_map",
    "mean_velocities",
    "velocity_figures",
    "cycle_amplitudes",
    "ledger",
    "out_dir",
    "write_csv",
    "write_outputs",
    "figure",
    "decorate",
    "twin_legend",
    "save",
    "plot_ledger",
    "ledger_figure",
    "report",
    "report_figures",
    "script",
]
