"""The FMUs the scenarios run: found in (or built into) a folder, their start values, an instance
for a hand-written master loop, and one fmpy run with a progress bar."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from .progress import progress_bar

#: where the scenarios find (or build) their FMUs: $NHFMU_FMU_DIR, else fmus/ in the working folder
FMU_DIR = Path(os.environ.get("NHFMU_FMU_DIR", "fmus"))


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


def fmpy_run(
    fmu_path,
    stop_time: float,
    start_values: dict,
    outputs,
    step: float = 0.01,
    desc: str = "co-simulation",
    progress: bool = True,
) -> dict:
    """One FMU through ``fmpy.simulate_fmu`` (``nhfmu.fmu.hosting.ensemble.simulate``: the grid
    checked first) with a progress bar; returns {name: array} with 'time'."""
    from ..fmu.hosting.ensemble import simulate
    from ..fmu.hosting.host import check_fmpy_grid

    # refused before a bar is drawn
    check_fmpy_grid(fmu_path, {"stop_time": stop_time, "output_interval": step, "output": outputs})
    bar = progress_bar(stop_time, desc, progress)
    last = [0.0]

    def step_finished(time, recorder):
        if time - last[0] >= 1.0 or time >= stop_time - 1e-9:
            bar.update(time - last[0])
            last[0] = time
        return True

    try:
        return simulate(
            fmu_path,
            start_values,
            start_time=0.0,
            stop_time=stop_time,
            step_size=step,
            output_interval=step,
            output=list(outputs),
            step_finished=step_finished,
        )
    finally:
        bar.close()


__all__ = ["FMU_DIR", "ensure_fmu", "fmpy_run", "fmu_start_values", "instance"]
