"""Cost of one update of the native FMU's stability outputs (run on demand:
python tests/benchmarks/bench_stability_outputs.py).

Prints, for N = 2, 10, 50 (the default columns, every damping on): the cost of one analysis of
the C core (nh_column_stability: the equilibrium, the exact pencil, the eigenvalue problem of
size 2N (and of the reversed pencil where the dense values of the smallest eigenvalues lose
digits) and the condition number; what a parameter change or, for the spring, a moved X costs
when the outputs are read), for beta0 = 0 and beta0 = 0.05 (the branch of equilibria followed);
the search of the critical loads (when they are read; beta0 = 0 and 0.05); the cost of one
communication step of 0.01 s of the FMU (FMI 2.0 Co-Simulation) without reading them, and with a
read of every Real stability output after each step: cached under the dead load, an update per
step under a spring loading (X moves). Goals: an update below one step at N = 2, below 50 ms at
N = 50; reading the cached outputs costs the step nothing.
"""

import ctypes
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))

import numpy as np  # noqa: E402
from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi2 import FMU2Slave  # noqa: E402

from nhfmu.fmu.building.compiler import build_core_library  # noqa: E402
from nhfmu.fmu.native.builder import build_native_fmu  # noqa: E402
from nhfmu.fmu.variables import stability_variables  # noqa: E402
from nhfmu.physics.parameters import default_parameters  # noqa: E402
from tests.fmu.test_stability_outputs import CriticalLoads, StabilityCore  # noqa: E402


def per_call(fn, seconds=1.0):
    """Mean time of fn over about ``seconds`` (at least 3 calls)."""
    fn()
    n, t0 = 0, time.perf_counter()
    while n < 3 or time.perf_counter() - t0 < seconds:
        fn()
        n += 1
    return (time.perf_counter() - t0) / n


def analysis_cost(core, params, X=0.0):
    """One nh_column_stability of a column created once (no Python in the loop but the call)."""
    values = np.array(list(params.coded().values()), dtype=float)
    message = ctypes.create_string_buffer(16384)
    handle = core.lib.nh_column_create(values.ctypes.data_as(ctypes.c_void_p), message, 16384)
    result = core.type()
    cost = per_call(lambda: core.lib.nh_column_stability(handle, X, ctypes.byref(result)))
    core.lib.nh_column_free(handle)
    return cost, result


def critical_cost(core, params):
    """One nh_column_critical_loads (the search along the load) of a column created once."""
    values = np.array(list(params.coded().values()), dtype=float)
    message = ctypes.create_string_buffer(16384)
    handle = core.lib.nh_column_create(values.ctypes.data_as(ctypes.c_void_p), message, 16384)
    result = CriticalLoads()
    cost = per_call(lambda: core.lib.nh_column_critical_loads(handle, ctypes.byref(result)))
    core.lib.nh_column_free(handle)
    return cost, result


def column(N):
    return default_parameters(N).replace(ce=0.1, ctL=0.1, crL=0.1)


def step_costs(path, N, params, steps=300):
    """The cost of a 0.01 s step without a read, and with a read of every Real stability output
    after it (cached where nothing they depend on moved; a spring loading moves X: an update)."""
    md = read_model_description(str(path))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(
        guid=md.guid,
        unzipDirectory=extract(str(path)),
        modelIdentifier=md.coSimulation.modelIdentifier,
        instanceName="bench",
    )
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.setReal([vr["theta_start[1]"]], [0.05])  # the block moves
    for name, value in params.coded().items():
        if isinstance(value, float):
            fmu.setReal([vr[name]], [value])
        else:
            fmu.setInteger([vr[name]], [value])
    fmu.exitInitializationMode()
    stability = [
        vr[v.name] for v in stability_variables() if v.type == "Real"
    ]
    t = 0.0
    costs = []
    for read in (False, True):
        t0 = time.perf_counter()
        for _ in range(steps):
            fmu.doStep(t, 0.01)
            t += 0.01
            if read:
                fmu.getReal(stability)
        costs.append((time.perf_counter() - t0) / steps)
    fmu.terminate()
    fmu.freeInstance()
    return costs


def main():
    with tempfile.TemporaryDirectory() as folder:
        print("one update of the stability outputs (the core's analysis), one step of 0.01 s:")
        for N in (2, 10, 50):
            core = StabilityCore(build_core_library(N, folder), N)
            straight, _ = analysis_cost(core, column(N))
            # the branch followed to 0.3 of the straight column's load: below its fold
            bent = column(N).replace(beta0=0.05, F=0.3 * column(N).F)
            branch, result = analysis_cost(core, bent)
            assert result.has_equilibrium
            search, loads = critical_cost(core, column(N))
            bent_search, bent_loads = critical_cost(core, bent)
            assert loads.computed and bent_loads.computed
            fmu = build_native_fmu(N, folder)
            step, step_read = step_costs(fmu, N, column(N))
            spring = column(N).replace(loading="spring", K=100.0, Delta=0.4 * column(N).F / 100.0)
            spring_step, spring_read = step_costs(fmu, N, spring)
            print(
                f"  N = {N:>2}: update {straight * 1e3:8.3f} ms (beta0 = 0), "
                f"{branch * 1e3:8.3f} ms (beta0 = 0.05)   critical loads "
                f"{search * 1e3:8.1f} ms ({loads.evaluations} spectra), "
                f"{bent_search * 1e3:8.1f} ms ({bent_loads.evaluations}, beta0 = 0.05)"
                f"   step {step * 1e3:7.3f} ms, with a cached read {step_read * 1e3:7.3f} ms"
                f"   spring: step {spring_step * 1e3:7.3f} ms, with a read (an update) "
                f"{spring_read * 1e3:7.3f} ms"
            )


if __name__ == "__main__":
    main()
