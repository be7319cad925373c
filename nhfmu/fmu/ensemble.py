"""FMU runs over many processes (ensembles of start values), each process extracting the FMU once.

``fmpy.simulate_fmu(path)`` extracts the FMU anew on every call, and a pythonfmu binary loaded
from a new folder can never be unloaded: a loop of calls grows without bound. Here every run of a
process goes through the folder ``nhfmu.fmu.host.unzipped`` extracted for it, so the binary is
loaded once per process.
"""

from __future__ import annotations

from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor

import numpy as np

from .host import unzipped


def simulate(fmu, start_values: dict | None = None, **options) -> dict[str, np.ndarray]:
    """``fmpy.simulate_fmu`` of ``fmu`` (a path) from this process's extracted copy; the result as
    {variable: array} (picklable)."""
    import fmpy

    res = fmpy.simulate_fmu(unzipped(fmu), start_values=dict(start_values or {}), **options)
    return {name: np.array(res[name]) for name in res.dtype.names}


def _simulate(job):
    fmu, start_values, options = job
    return simulate(fmu, start_values, **options)


def simulate_fmu_cases(
    fmu, start_values: Sequence[dict], max_workers: int | None = None, **options
) -> list[dict[str, np.ndarray]]:
    """``simulate(fmu, s, **options)`` for each s, over a process pool, in order."""
    jobs = [(str(fmu), dict(s), options) for s in start_values]
    with ProcessPoolExecutor(max_workers=max_workers) as pool:
        return list(pool.map(_simulate, jobs))


__all__ = ["simulate", "simulate_fmu_cases"]
