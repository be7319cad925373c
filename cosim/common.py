"""Shared helpers of the co-simulation scripts: FMUs built when needed, fmpy runs with a progress bar,
a small two-FMU master, cycle measurements, the energy ledger, CSV and PNG output.

Every script in cosim/ has ``run(out=..., short=False) -> dict`` (the figures of merit it checks)
and ``main()``; the tests call ``run`` with ``short=True`` and their own FMU folder.
"""
from __future__ import annotations

import csv
import os
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parent.parent
if str(REPO) not in sys.path:  # run as a script from a fresh checkout: find the nhfmu package
    sys.path.insert(0, str(REPO))

DEFAULT_OUT = REPO / "cosim" / "output"
FMU_DIR = Path(os.environ.get("NHFMU_FMU_DIR", REPO / "fmus"))

COLORS = {"skate": "tab:blue", "violin": "tab:red", "free": "k", "driven": "tab:orange", "other": "tab:green"}


# --- FMUs -------------------------------------------------------------------------------------
def _sources_mtime() -> float:
    files = list((REPO / "nhfmu").glob("*.py")) + list((REPO / "fmus").glob("*.py")) + list((REPO / "fmus").glob("*.c"))
    return max(f.stat().st_mtime for f in files)


def ensure_fmu(kind: str = "column", N: int = 2, folder: str | Path | None = None, quiet: bool = False) -> Path:
    """The path of ``NonholonomicColumn_N{N}.fmu`` (kind 'column') or ``NonholonomicDriven_N{N}.fmu``
    (kind 'driven') in ``folder`` (default fmus/), built when missing or older than the sources."""
    folder = Path(folder) if folder is not None else FMU_DIR
    name = {"column": "NonholonomicColumn", "driven": "NonholonomicDriven"}[kind]
    path = folder / f"{name}_N{N}.fmu"
    if not path.exists() or path.stat().st_mtime < _sources_mtime():
        if not quiet:
            print(f"building {path} ...", flush=True)
        if kind == "column":
            from nhfmu.fmu_build import build_fmu

            path = build_fmu(N=N, out=folder)
        else:
            from nhfmu.fmu_driven_build import build_driven_fmu

            path = build_driven_fmu(N=N, out=folder)
    return path


def fmu_start_values(params, **extra) -> dict:
    """The FMU start values of a parameter set (choices as their integer codes) plus ``extra``
    (``theta_start=[...]`` per-bar lists are expanded)."""
    from nhfmu.parameters import SPECS

    values = {}
    for key, value in params.flat().items():
        if key == "N":
            continue
        spec = SPECS[key.split("[")[0]]
        values[key] = spec.choices.index(value) + 1 if spec.kind == "choice" else value
    for key, value in extra.items():
        if isinstance(value, (list, tuple, np.ndarray)):
            values.update({f"{key}[{i}]": float(v) for i, v in enumerate(value, 1)})
        else:
            values[key] = value
    return values


def progress_bar(total: float, desc: str, enabled: bool = True):
    """A tqdm bar over simulated seconds (a no-op object when disabled)."""
    from tqdm import tqdm

    return tqdm(total=round(total, 6), desc=desc, unit="s", disable=not enabled, leave=True,
                bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.0f}/{total:.0f} s [{elapsed}<{remaining}]")


def simulate(fmu_path, stop_time: float, start_values: dict, outputs, step: float = 0.01,
             desc: str = "co-simulation", progress: bool = True) -> dict:
    """One FMU through ``fmpy.simulate_fmu`` with a progress bar; returns {name: array} with 'time'."""
    import fmpy

    bar = progress_bar(stop_time, desc, progress)
    last = [0.0]

    def step_finished(time, recorder):
        if time - last[0] >= 1.0 or time >= stop_time - 1e-9:
            bar.update(time - last[0])
            last[0] = time
        return True

    try:
        res = fmpy.simulate_fmu(str(fmu_path), start_time=0.0, stop_time=stop_time, step_size=step,
                                output_interval=step, start_values=start_values, output=list(outputs),
                                step_finished=step_finished)
    finally:
        bar.close()
    return {name: np.asarray(res[name]) for name in res.dtype.names}


class Slave:
    """One FMU instance for a hand-written master loop: set/get by name, step, terminate."""

    def __init__(self, fmu_path, start_values: dict, name: str = "fmu", t0: float = 0.0):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.md = read_model_description(str(fmu_path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.unzipdir = extract(str(fmu_path))
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        self.fmu.instantiate()
        self.fmu.setupExperiment(startTime=t0)
        self.fmu.enterInitializationMode()
        self.set(start_values)
        self.fmu.exitInitializationMode()
        self.time = t0

    def set(self, values: dict):
        reals = [(self.vr[k], float(v)) for k, v in values.items() if self.types[k] == "Real"]
        ints = [(self.vr[k], int(v)) for k, v in values.items() if self.types[k] == "Integer"]
        if reals:
            self.fmu.setReal([r for r, _ in reals], [v for _, v in reals])
        if ints:
            self.fmu.setInteger([r for r, _ in ints], [v for _, v in ints])

    def vrs(self, names):
        return [self.vr[n] for n in names]

    def get(self, vrs) -> list:
        return self.fmu.getReal(vrs)

    def step(self, h: float):
        self.fmu.doStep(currentCommunicationPoint=self.time, communicationStepSize=h)
        self.time += h

    def close(self):
        import shutil

        self.fmu.terminate()
        self.fmu.freeInstance()
        shutil.rmtree(self.unzipdir, ignore_errors=True)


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
    size = np.max(np.ptp(states[len(states) // 2:], axis=0))
    steps = np.abs(np.diff(pts[-(last + 1):], axis=0)).max(axis=1)
    return {"residual": float(steps.max() / size), "periods": np.diff(times), "points": pts, "times": times,
            "period": float(np.mean(np.diff(times[-(last + 1):])))}


def mean_velocities(t, X, times) -> np.ndarray:
    """Mean block velocity over each interval between successive section times."""
    Xs = np.interp(times, t, X)
    return np.diff(Xs) / np.diff(times)


def cycle_amplitudes(t, x, trigger) -> tuple[np.ndarray, np.ndarray]:
    """Half the peak-to-peak of x over each cycle between upward crossings of ``trigger``:
    (mid times, amplitudes)."""
    times = upward_crossings(t, trigger)
    mids, amps = [], []
    for a, b in zip(times[:-1], times[1:]):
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
    return {"balance": balance, "drift": drift, "closure": float(np.max(np.abs(drift)) / scale), "scale": scale}


# --- files ---------------------------------------------------------------------------------------
def out_dir(out) -> Path:
    path = Path(out) if out is not None else DEFAULT_OUT
    path.mkdir(parents=True, exist_ok=True)
    return path


def write_csv(path: Path, columns: dict, every: int = 1) -> Path:
    """Columns {name: array} of equal length, every ``every``-th row."""
    names = list(columns)
    rows = np.column_stack([np.asarray(columns[n], float) for n in names])[::every]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(names)
        w.writerows([f"{v:.10g}" for v in row] for row in rows)
    return path


def figure(nrows=1, ncols=1, **kw):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(nrows, ncols, **kw)
    return fig, axes


def save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_ledger(ax, t, res: dict, title: str, extra_work=None, extra_label: str | None = None):
    """The energy ledger on one axis: E_kin, E_pot, E_diss, W_in and the balance's drift."""
    led = ledger(res, extra_work)
    for key, label in (("E_kin", "kinetic $E_{kin}$"), ("E_pot", "potential $E_{pot}$ (springs + load)"),
                       ("E_diss", "dissipated $E_{diss}$"), ("W_in", "input work $W_{in}$")):
        ax.plot(t, res[key], label=label, lw=1)
    if extra_work is not None:
        ax.plot(t, extra_work, label=extra_label or "extra work", lw=1)
    ax.plot(t, led["drift"], "k--", lw=1.2, label=f"balance drift (max {led['closure']:.1e} of the largest term)")
    ax.set_xlabel("time t [s]")
    ax.set_ylabel("energy [J]")
    ax.set_title(title)
    ax.legend(fontsize=7, loc="best")
    ax.grid(alpha=0.3)
    return led


def report(title: str, items: dict) -> None:
    print(f"\n== {title}")
    for key, value in items.items():
        if isinstance(value, float):
            print(f"  {key:38s} {value:.6g}")
        else:
            print(f"  {key:38s} {value}")
