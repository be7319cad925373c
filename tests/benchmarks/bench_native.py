"""Speed of the native FMU (issue 10): run ``python tests/benchmarks/bench_native.py``.

Prints, for the headline case 0 -> 1000 s at the communication step 0.01 s (ratios measured in one
run, on a machine that may be busy: compare the ratios, not the seconds):

1. the suite's C host (tests/fmu/c_host/fmu_host.c, a whole process each, recording theta[1] and
   theta[2] at every step in binary): the native FMU against the pythonfmu FMU stepping in Python
   (the FMU issue 10 measured; goal <= 0.05), and against the pythonfmu FMU stepping the compiled
   core (issue 12);
2. fmpy.simulate_fmu: the native FMU against an empty C FMU with the same modelDescription and the
   same FMI plumbing whose model computes nothing (tests/benchmarks/empty_model.c), fmpy's own floor
   (goal <= 1.3);
   The empty FMU in the C host is the host's own floor (loading, recording every output): the share
   of each FMU above it is printed too;
3. the cost of the core (no FMI) per integrator step and per right-hand side evaluation for
   N = 2, 5, 10, 20, 50, 100 bars.
"""

from __future__ import annotations

import argparse
import ctypes
import resource
import shutil
import subprocess
import tempfile
import time
import zipfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
HOST = HERE.parent / "fmu" / "c_host" / "fmu_host.c"
EMPTY_MODEL = HERE / "empty_model.c"
#: the generic plumbing and what it needs, without the column (empty_model.c stands in for it)
PLUMBING_SOURCES = (
    "pyformat.c",
    "value_checks.c",
    "variables.c",
    "model_variables.c",
    "instance.c",
    "fmi2Functions.c",
)


def build_empty_fmu(native_fmu: Path, folder: Path) -> Path:
    """The native FMU with its binary rebuilt from the plumbing and empty_model.c."""
    from nhfmu.fmu.building.compiler import compile_library

    unzip = folder / "empty"
    with zipfile.ZipFile(native_fmu) as z:
        z.extractall(unzip)
    sources = unzip / "sources"
    shutil.copy2(EMPTY_MODEL, sources / EMPTY_MODEL.name)
    (binary,) = (unzip / "binaries" / "linux64").glob("*.so")
    compile_library(sources, PLUMBING_SOURCES + (EMPTY_MODEL.name,), binary)
    target = folder / "EmptyColumn_N2.fmu"
    with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as z:
        for path in sorted(unzip.rglob("*")):
            if path.is_file():
                z.write(path, path.relative_to(unzip).as_posix())
    return target


def c_host_seconds(
    host: Path, fmu: Path, folder: Path, stop: float, dt: float
) -> tuple[float, float]:
    """(wall, CPU) seconds of the C host running the FMU: a whole process, loading included, its
    outputs theta[1], theta[2] recorded every step (raw doubles, to /dev/null)."""
    import fmpy

    unzip = folder / f"host_{fmu.parent.name}_{fmu.stem}"  # two pythonfmu FMUs share a name
    if not unzip.exists():
        with zipfile.ZipFile(fmu) as z:
            z.extractall(unzip)
    md = fmpy.read_model_description(str(fmu))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    cmd = [
        str(host),
        "-b",
        str(unzip),
        md.coSimulation.modelIdentifier,
        md.guid,
        repr(stop),
        repr(dt),
        f"{vr['theta[1]']},{vr['theta[2]']}",
    ]
    env = {"PATH": "/usr/bin:/bin", "HOME": str(folder)}
    cpu = _children_cpu()
    start = time.perf_counter()
    run = subprocess.run(
        cmd,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
        cwd=folder,
        check=False,
    )
    elapsed = time.perf_counter() - start
    if run.returncode != 0:
        raise RuntimeError(f"the C host failed on {fmu.name}: {run.stderr[-2000:]}")
    return elapsed, _children_cpu() - cpu


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def fmpy_seconds(fmu: Path, stop: float, dt: float) -> tuple[float, float]:
    """(wall, CPU) seconds of fmpy.simulate_fmu (in this process: the FMU already loaded once)."""
    import fmpy

    fmpy.simulate_fmu(str(fmu), stop_time=1.0, output_interval=dt, step_size=dt)  # warm up: loading
    cpu, start = time.process_time(), time.perf_counter()
    result = fmpy.simulate_fmu(str(fmu), stop_time=stop, output_interval=dt, step_size=dt)
    elapsed, cpu = time.perf_counter() - start, time.process_time() - cpu
    assert len(result) == round(stop / dt) + 1
    return elapsed, cpu


def core_cost(
    N: int, folder: Path, steps: int = 3000, max_seconds: float = 20.0
) -> tuple[float, float, int, int]:
    """(seconds per accepted integrator step, per right-hand side evaluation, accepted steps,
    rejected steps) of the core library for N bars: the uniform column of the README's Beck limit
    (k_i l_i = 1, no tip device), unloaded and undamped, released with omega = 0.01 rad/s. (With
    the headline case's hinge damping and tip device for every N, the damping of the light bars
    makes the equations so stiff for large N that an explicit step shrinks below 1e-10 s.) The
    time advances in chunks sized to take about a hundred steps each, until `steps` steps are done
    (or `max_seconds` have passed)."""
    from nhfmu.fmu.building.compiler import build_core_library
    from nhfmu.physics.parameters import default_parameters

    lib = ctypes.CDLL(str(build_core_library(N, folder)))
    vp, d = ctypes.c_void_p, ctypes.c_double
    lib.nh_simulation_create.restype = vp
    lib.nh_simulation_create.argtypes = [
        vp,
        vp,
        vp,
        d,
        d,
        d,
        vp,
        vp,
        ctypes.c_char_p,
        ctypes.c_size_t,
    ]
    lib.nh_simulation_advance.argtypes = [vp, d]
    lib.nh_simulation_counters.argtypes = [vp, vp]
    lib.nh_simulation_free.argtypes = [vp]
    flat = default_parameters(N, F=0.0, ML=0.0, IrL=0.0, ci=0.0, k=[float(N)] * N).flat()
    flat.pop("N")
    codes = {"skate": 1, "violin": 2, "dead": 1, "spring": 2}
    params = np.array(
        [codes.get(v, v) if isinstance(v, str) else v for v in flat.values()], dtype=float
    )
    theta0, omega0 = np.zeros(N), np.full(N, 0.01)
    message = ctypes.create_string_buffer(16384)
    sim = lib.nh_simulation_create(
        params.ctypes.data,
        theta0.ctypes.data,
        omega0.ctypes.data,
        0.0,
        1e-8,
        0.0,
        None,
        None,
        message,
        len(message),
    )
    if not sim:
        raise RuntimeError(message.value.decode())
    counts = (ctypes.c_ulong * 3)()
    t, chunk, start, dense = 0.0, 1e-6, time.perf_counter(), 0
    while counts[0] < steps and time.perf_counter() - start < max_seconds:
        before = counts[0]
        t += chunk
        if lib.nh_simulation_advance(sim, t) != 0:
            raise RuntimeError(f"N = {N}: the simulation failed at t = {t:g} s")
        lib.nh_simulation_counters(sim, counts)
        made = counts[0] - before
        dense += made > 0  # the step that reached t computed its dense output
        chunk = chunk * 2.0 if made < steps // 30 else chunk * (0.5 if made > steps // 10 else 1.0)
    elapsed = time.perf_counter() - start
    lib.nh_simulation_free(sim)
    # a step evaluates 11 stages and the end point; the one that reaches the end of an advance 3
    # dense-output stages more; the start 2
    evaluations = 12 * (counts[0] + counts[1]) + 3 * dense + 2
    return elapsed / counts[0], elapsed / evaluations, counts[0], counts[1]


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--stop", type=float, default=1000.0)
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--bars", type=int, nargs="*", default=[2, 5, 10, 20, 50, 100])
    ap.add_argument(
        "--repeat", type=int, default=3, help="alternating runs of each FMU; the fastest counts"
    )
    args = ap.parse_args(argv)
    from nhfmu.fmu.model_description import fmi_headers
    from nhfmu.fmu.native.builder import build_native_fmu
    from nhfmu.fmu.python.fmus import build_fmu

    with tempfile.TemporaryDirectory(prefix="nhfmu_bench_native_") as tmp:
        tmp = Path(tmp)
        native = build_native_fmu(2, tmp)
        python_stepper = tmp / "python_stepper"
        python_fmu = build_fmu(2, python_stepper, compiled_core=False)
        compiled_core_fmu = build_fmu(2, tmp)
        empty = build_empty_fmu(native, tmp)
        host = tmp / "fmu_host"
        gcc = shutil.which("gcc") or shutil.which("cc")
        subprocess.run(
            [gcc, "-O2", f"-I{fmi_headers()}", str(HOST), "-o", str(host), "-ldl"], check=True
        )
        n = round(args.stop / args.dt)
        print(f"headline case, 0 -> {args.stop:g} s, communication step {args.dt:g} s ({n} steps)")
        hosted = {
            "native": native,
            "pythonfmu, reference stepper": python_fmu,
            "pythonfmu, compiled core": compiled_core_fmu,
            "empty": empty,
        }
        runs = {f"C host, {k}": [] for k in hosted} | {"fmpy, native": [], "fmpy, empty": []}
        for _ in range(args.repeat):  # alternating, so that a busy machine slows all alike
            for name, fmu in hosted.items():
                runs[f"C host, {name}"].append(c_host_seconds(host, fmu, tmp, args.stop, args.dt))
            runs["fmpy, native"].append(fmpy_seconds(native, args.stop, args.dt))
            runs["fmpy, empty"].append(fmpy_seconds(empty, args.stop, args.dt))
        best = {
            key: tuple(min(r[i] for r in values) for i in (0, 1)) for key, values in runs.items()
        }
        print(
            f"(the fastest of {args.repeat} alternating runs; CPU time is less sensitive to a busy"
        )
        print(" machine than wall time)")
        print(f"  {'':36s}  {'wall [s]':>8s}  {'CPU [s]':>9s}")
        for key, (wall, cpu) in best.items():
            print(f"  {key:36s}  {wall:8.3f}  {cpu:9.3f}")
        python_stepper, compiled_core = (
            "C host, pythonfmu, reference stepper",
            "C host, pythonfmu, compiled core",
        )
        for label, a, b, goal in (
            ("C host: native / pythonfmu (reference)", "C host, native", python_stepper, 0.05),
            ("C host: native / pythonfmu (compiled core)", "C host, native", compiled_core, None),
            ("fmpy: native / empty C FMU", "fmpy, native", "fmpy, empty", 1.3),
        ):
            wall, cpu = best[a][0] / best[b][0], best[a][1] / best[b][1]
            aim = "" if goal is None else f"   (goal <= {goal:g})"
            print(f"  {label}: {wall:.3f} (wall), {cpu:.3f} (CPU){aim}", flush=True)
        floor = best["C host, empty"][1]  # the host's own work: loading, recording every output
        for reference in (python_stepper, compiled_core):
            share = (best["C host, native"][1] - floor) / (best[reference][1] - floor)
            print(
                f"  C host above its floor (the empty FMU): native / {reference[8:]} = "
                f"{share:.4f} (CPU)"
            )
        print("cost of the core per accepted integrator step and per right-hand side evaluation")
        print("     N    us/step  us/evaluation  accepted  rejected")
        for N in args.bars:
            per_step, per_evaluation, steps, rejected = core_cost(N, tmp)
            print(
                f"  {N:4d}  {1e6 * per_step:9.2f}  {1e6 * per_evaluation:13.3f}  {steps:8d}  "
                f"{rejected:8d}",
                flush=True,
            )


if __name__ == "__main__":
    main()
