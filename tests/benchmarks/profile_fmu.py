"""Where the time of one communication step of the NonholonomicColumn FMU goes (issue 12):
``python tests/benchmarks/profile_fmu.py``.

The default case N = 2, 0 -> ``--stop`` s at 0.01 s, each layer timed on its own in this process
(the fastest of ``--repeat`` runs) and the cost of a layer taken as the difference to the one
below it, in microseconds per communication step, for the FMU on its compiled core, the same FMU
built without it (the reference ``nhfmu.physics`` through scipy, over ``--reference-stop`` s: it
is some hundred times slower) and the empty pythonfmu FMU (the floor):

  stepper      the stepper alone: advance (its integrator steps), the outputs at the point;
               for the reference split into the right-hand sides of the integrator's stages and
               the rest of scipy's DOP853
  slave        + the slave's do_step and get_real (ModelSlave, the FMI plumbing in Python)
  FMI calls    + nhfmu's C layer (fmu_shim.c) and fmpy's ctypes wrappers (FMU2Slave.doStep,
               getReal)
  fmpy         + fmpy.simulate_fmu's loop and recorder
recording the two outputs theta[1], X or all of them.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_fmu import TWO_OUTPUTS, build_empty_fmu, output_names  # noqa: E402


def best(run, repeat):
    return min(run() for _ in range(repeat))


def stepper_costs(kind: str, core, T: float, dt: float, repeat: int) -> dict[str, float]:
    """Seconds of the stepper's parts over the run."""
    from nhfmu.fmu.stepping.compiled_stepper import CompiledSimulation
    from nhfmu.fmu.stepping.reference_stepper import ReferenceSimulation
    from nhfmu.physics.dynamics import ledger_derivative
    from nhfmu.physics.parameters import default_parameters

    params = default_parameters(2)
    n = int(round(T / dt))
    make = (
        (lambda: ReferenceSimulation(params))
        if kind == "reference"
        else (lambda: CompiledSimulation(core, params))
    )

    def advance_only():
        sim = make()
        t0 = time.perf_counter()
        for k in range(1, n + 1):
            sim.advance(k * dt)
        return time.perf_counter() - t0

    def outputs_only():
        sim = make()
        sim.advance(0.5 * dt)
        t0 = time.perf_counter()
        for _ in range(n):
            sim.outputs_flat()
        return time.perf_counter() - t0

    costs = {"advance": best(advance_only, repeat), "outputs": best(outputs_only, repeat)}
    if kind == "reference":
        sim = make()
        for k in range(1, n + 1):
            sim.advance(k * dt)
        calls = sim._solver.nfev
        z = sim.z

        def evaluations():
            t0 = time.perf_counter()
            for _ in range(calls):
                ledger_derivative(sim.column, z)
            return time.perf_counter() - t0

        costs["  stage right-hand sides"] = best(evaluations, repeat)
        costs["  integrator rest (scipy)"] = costs["advance"] - costs["  stage right-hand sides"]
        costs["right-hand sides per point"] = calls
    return costs


def slave_run(folder: Path, n: int, dt: float, vrs) -> float:
    """The slave's do_step + get_real called from Python (no C layer, no fmpy)."""
    import importlib

    from pythonfmu import Fmi2Slave

    sys.path.insert(0, str(folder))
    try:
        module = importlib.import_module((folder / "slavemodule.txt").read_text().strip())
    finally:
        sys.path.remove(str(folder))
    (cls,) = [
        c
        for c in vars(module).values()
        if isinstance(c, type) and issubclass(c, Fmi2Slave) and c.__module__ == module.__name__
    ]
    slave = cls(instance_name="profile", resources=str(folder))
    slave.setup_experiment(0.0, None, None)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    t0 = time.perf_counter()
    for k in range(n):
        slave.do_step(k * dt, dt)
        slave.get_real(vrs)
    return time.perf_counter() - t0


def fmi_run(fmu: Path, n: int, dt: float, vrs) -> float:
    """fmpy's FMU2Slave doStep + getReal (its ctypes wrappers, the FMU's binary, the slave)."""
    from nhfmu.fmu.hosting.host import FmuInstance

    with FmuInstance(fmu) as inst:
        inst.initialize()
        do_step, get_real = inst.fmu.doStep, inst.fmu.getReal
        t0 = time.perf_counter()
        for k in range(n):
            do_step(k * dt, dt)
            get_real(vrs)
        return time.perf_counter() - t0


def fmpy_run(fmu: Path, T: float, dt: float, names) -> float:
    import fmpy

    t0 = time.perf_counter()
    fmpy.simulate_fmu(str(fmu), stop_time=T, output_interval=dt, step_size=dt, output=names)
    return time.perf_counter() - t0


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--stop", type=float, default=1000.0)
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--reference-stop", type=float, default=10.0, help="the reference's span")
    args = ap.parse_args(argv)
    import fmpy

    from nhfmu.fmu.hosting.host import unzipped
    from nhfmu.fmu.python.fmus import build_fmu
    from nhfmu.fmu.stepping.compiled_stepper import load_core

    dt = args.dt
    spans = {"compiled": args.stop, "reference": args.reference_stop, "empty": args.stop}
    with tempfile.TemporaryDirectory(prefix="nhfmu_profile_") as tmp:
        tmp = Path(tmp)
        fmus = {
            "compiled": build_fmu(2, tmp / "compiled"),
            "reference": build_fmu(2, tmp / "reference", compiled_core=False),
            "empty": build_empty_fmu(tmp / "empty", 2),
        }
        folders = {k: Path(unzipped(f)) / "resources" for k, f in fmus.items()}
        core = load_core(str(folders["compiled"] / "libnhfmu_core_N2.so"), 2)
        recorded = {"two": TWO_OUTPUTS, "all": output_names(2)}
        stepper = {}
        for kind in ("compiled", "reference"):
            T = spans[kind]
            n = int(round(T / dt))
            us = 1e6 / n
            costs = stepper_costs(kind, core, T, dt, args.repeat)
            stepper[kind] = costs["advance"] + costs["outputs"]
            print(f"{kind} stepper alone, us per communication step:")
            for part, value in costs.items():
                print(f"  {part:28s} {value / n if 'per' in part else value * us:8.2f}")
        for names in recorded.values():
            print(f"recording {len(names)} outputs, us per communication step (each layer's own)")
            for kind in ("compiled", "reference", "empty"):
                T = spans[kind]
                n = int(round(T / dt))
                us = 1e6 / n
                md = fmpy.read_model_description(str(fmus[kind]))
                vr = {v.name: v.valueReference for v in md.modelVariables}
                vrs = [vr[name] for name in names]
                fmpy_run(fmus[kind], 1.0, dt, names)  # warm up
                layers = {
                    "slave": best(partial(slave_run, folders[kind], n, dt, vrs), args.repeat),
                    "FMI calls": best(partial(fmi_run, fmus[kind], n, dt, vrs), args.repeat),
                    "fmpy": best(partial(fmpy_run, fmus[kind], T, dt, names), args.repeat),
                }
                below = stepper.get(kind, 0.0)
                parts = [f"stepper {below * us:5.2f}"] if kind in stepper else []
                for layer, seconds in layers.items():
                    parts.append(f"{layer} {(seconds - below) * us:5.2f}")
                    below = seconds
                print(f"  {kind:9s} total {below * us:6.2f}: " + ", ".join(parts))


if __name__ == "__main__":
    main()
