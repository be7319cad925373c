"""Parameter sweeps: pure analysis functions mapped over grids of cases, in parallel.

Every analysis function of the library takes a ``Parameters`` (picklable) and returns plain data,
so a sweep is a map. ``map_cases`` runs one serially, over a process pool, or over dask (a
``dask.distributed.Client`` if given, else dask's process scheduler). FMU runs over many
processes are ``nhfmu.fmu.ensemble``.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import Any

import numpy as np

from ..errors import ParameterError
from ..physics.parameters import Parameters
from .stability import critical_loads

SCHEDULERS = ("serial", "processes", "dask")


def parameter_grid(base: Parameters, **axes: Sequence[Any]) -> list[Parameters]:
    """The cartesian product of ``axes`` (names as in ``Parameters.replace``, e.g. ci=[...],
    ce=[...]) applied to ``base``, the last axis varying fastest."""
    names = list(axes)
    return [
        base.replace(dict(zip(names, values, strict=False)))
        for values in itertools.product(*axes.values())
    ]


def map_cases(
    function: Callable[[Parameters], Any],
    cases: Iterable[Parameters],
    scheduler: str = "processes",
    max_workers: int | None = None,
    client=None,
) -> list[Any]:
    """[function(case) for case in cases], in order, on the chosen scheduler."""
    cases = list(cases)
    if client is not None:
        return client.gather(client.map(function, cases))
    if scheduler == "serial":
        return [function(case) for case in cases]
    if scheduler == "processes":
        with ProcessPoolExecutor(max_workers=max_workers) as pool:
            return list(
                pool.map(function, cases, chunksize=max(1, len(cases) // (4 * (max_workers or 2))))
            )
    if scheduler == "dask":
        import dask

        return list(
            dask.compute(
                *[dask.delayed(function)(case) for case in cases],
                scheduler="processes",
                num_workers=max_workers,
            )
        )
    raise ParameterError("scheduler", scheduler, f"one of {', '.join(SCHEDULERS)}")


def loads_of(params: Parameters) -> tuple[float, float]:
    """(flutter, divergence) critical reactions of a case, NaN where none: a pure sweep kernel."""
    loads = critical_loads(params)
    return (
        np.nan if loads.flutter is None else loads.flutter,
        np.nan if loads.divergence is None else loads.divergence,
    )


def stability_map(
    base: Parameters, x: tuple[str, Sequence[float]], y: tuple[str, Sequence[float]], **options
) -> dict[str, Any]:
    """Flutter and divergence loads on the grid of two parameters, e.g.
    ``stability_map(params, ("ci", np.linspace(0, 3, 31)), ("ce", np.linspace(0, 3, 31)))``;
    ``options`` go to ``map_cases``. Arrays are indexed [i_x, i_y]."""
    (xname, xs), (yname, ys) = x, y
    results = map_cases(
        loads_of, parameter_grid(base, **{xname: list(xs), yname: list(ys)}), **options
    )
    table = np.array(results, dtype=float).reshape(len(xs), len(ys), 2)
    return {
        xname: np.asarray(xs, float),
        yname: np.asarray(ys, float),
        "flutter": table[..., 0],
        "divergence": table[..., 1],
    }


__all__ = ["SCHEDULERS", "loads_of", "map_cases", "parameter_grid", "stability_map"]
