"""FMU runs in one process or over many, each process extracting the FMU once.

``fmpy.simulate_fmu(path)`` extracts the FMU again at every call and loads its binary from the new
folder (with pythonfmu's own binary, which cannot be unloaded, a loop of such calls grew by 0.28 MB
a call until it failed at about 10 800 calls). ``simulate`` runs from the folder
``nhfmu.fmu.hosting.host.unzipped`` extracted for the process, with the model description read once,
so a process runs thousands of simulations at constant memory (tests/fmu/test_hosts.py: 2000 runs):
once per worker of a dask.distributed cluster (a LocalCluster on this machine's cores by default, or
an existing one), or of a process pool.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ...analysis.sweep import dask_client, is_address, map_in_processes
from ...errors import ParameterError
from .host import check_fmpy_grid, model_description, unzipped
from .host import memory_budget as memory_budget_of


def simulate(
    fmu, start_values: dict | None = None, memory_budget: float | None = None, **options
) -> dict[str, np.ndarray]:
    """``fmpy.simulate_fmu`` of ``fmu`` (a path) from this process's extracted copy and model
    description; the result as {variable: array} (picklable). A result grid (``stop_time`` /
    ``output_interval`` rows of time and the outputs) over ``memory_budget``
    (``host.memory_budget``: 2 GiB by default) is refused before the run: fmpy itself would fill
    the memory (``OutputGridError``)."""
    import fmpy

    options.setdefault("model_description", model_description(fmu))
    check_fmpy_grid(fmu, options, budget=memory_budget)
    res = fmpy.simulate_fmu(unzipped(fmu), start_values=dict(start_values or {}), **options)
    return {name: np.array(res[name]) for name in res.dtype.names}


def _simulate(job):
    fmu, start_values, budget, options = job
    return simulate(fmu, start_values, budget, **options)


def simulate_fmu_cases(
    fmu,
    start_values: Sequence[dict],
    max_workers: int | None = None,
    scheduler: str = "distributed",
    client=None,
    memory_budget: float | None = None,
    **options,
) -> list[dict[str, np.ndarray]]:
    """``simulate(fmu, s, **options)`` for each s, in order: on a dask.distributed cluster
    ("distributed": a LocalCluster of ``max_workers`` processes, default one per core; a scheduler
    address ``tcp://HOST:PORT``; or ``client``, a Client or an address), or over a process pool
    ("processes"). The FMU file must be readable by the workers at the same path. The results of
    all runs, gathered here, must fit ``memory_budget`` (checked before any run starts)."""
    check_fmpy_grid(fmu, options, runs=len(start_values), budget=memory_budget)
    budget = memory_budget_of(memory_budget)  # the workers' environment may differ
    jobs = [(str(Path(fmu).resolve()), dict(s), budget, options) for s in start_values]
    if client is not None or scheduler == "distributed" or is_address(scheduler):
        cluster = client if client is not None else (scheduler if is_address(scheduler) else None)
        with dask_client(cluster, max_workers) as dask:
            return dask.gather(dask.map(_simulate, jobs, pure=False))
    if scheduler != "processes":
        raise ParameterError(
            "scheduler", scheduler, "distributed, processes or an address tcp://HOST:PORT"
        )
    return map_in_processes(_simulate, jobs, max_workers)


__all__ = ["simulate", "simulate_fmu_cases"]
