"""Large N (issue 18): run ``python tests/benchmarks/bench_large_n.py`` (10 to 15 minutes).

Prints, measured in one run (on a machine that may be busy: compare the ratios, not the seconds):

0. ``identity``: every rotary inertia J[i] = 0 is the paper's model to the last bit: this tree's
   library, reference integration, analysis, state space, both steppers, native FMUs (FMI 2.0 and
   3.0) and pythonfmu FMU through fmpy against those of ``--baseline`` (git main; pass the
   merge base), sha256 of every value's bytes, for N = 2, 3, 5 (about 5 minutes);
1. ``target``: 10 s of the defaults of N = 50 through fmpy on the native FMU built from this tree
   and on the one built from the sources of git ``main`` (``--baseline``): CPU seconds, their ratio
   (goal >= 10) and the difference of the final states (goal <= 1e-7 of the largest);
2. ``rhs``: microseconds per right-hand side evaluation of the baseline's core and of this one for
   N = 10, 20, 50, 100 (tests/benchmarks/eval_timer.c, no ctypes in the loop);
3. ``sweep``: the recursion against the dense nhfmu.physics.model.Column for every N from 1 to 50
   (random columns, both constraints, spring loading, every damping, beta0 = 0.3, inputs): the
   largest relative difference of omega dot and of the other outputs, and the backward error of the
   accelerations in Column's equations (as tests/fmu/test_large_n_core.py, there for three N);
4. ``cost``: the cost per simulated second against N = 2 ... 200 (the defaults of each N on the
   core through ctypes, communication step 0.01 s): steps and rejected steps, evaluations, us per
   step, CPU s per simulated second, the top natural frequency |lambda|_max of the linearization
   and h |lambda|_max for the mean step; the fitted exponents of steps and of the cost per step
   (N >= 20) and a log-log plot (``--plot``);
5. ``builds``: ``nhfmu build --bars N`` (the pythonfmu FMU) and ``--native`` for N = 200 and 1000,
   wall and CPU seconds (goal < 60 s at N = 1000);
6. ``rod``: 10 s of N = 10, 20, 50, 100 through fmpy on the native FMU, the point masses of the
   defaults against the uniform rod (J[i] = m l^2 / 12): steps and rejected steps (the core's),
   the top frequency |lambda|max and h |lambda|max, the fastest decay rate of the spectrum, CPU s
   per simulated second (goal for the rod at N = 100: <= 1); the rod's steps against rtol at
   N = 100 (about 10 minutes, most of it the point masses of N = 100);
7. ``reference``: the pythonfmu FMU's two stepping paths, the compiled core and the reference
   without it (``nhfmu.fmu.stepping.reference_stepper``): CPU seconds per simulated second of the
   stepper advancing and giving every output at each communication point (what the slave asks of
   it), N = 2 and 10, communication steps 0.01 and 0.1 s, the steps each takes and their ratio
   (about a minute).
"""

from __future__ import annotations

import argparse
import importlib.util
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
EVAL_TIMER = HERE / "eval_timer.c"
PARTS = ("identity", "target", "rhs", "sweep", "cost", "builds", "rod", "reference")
#: simulated seconds of each N in the cost table (about 5 to 20 s of CPU each at most)
SPANS = {2: 10.0, 5: 10.0, 10: 10.0, 20: 10.0, 50: 2.0, 100: 0.5, 200: 0.1}
DT = 0.01


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _coded(params) -> list[float]:
    return [float(v) for v in params.coded().values()]


def baseline_package(ref: str, folder: Path) -> Path:
    """The ``nhfmu`` package of the git revision ``ref``, unpacked into ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    archive = subprocess.run(
        ["git", "-C", str(ROOT), "archive", ref, "nhfmu"], capture_output=True, check=True
    )
    subprocess.run(["tar", "-x", "-C", str(folder)], input=archive.stdout, check=True)
    return folder


def run_with(package: Path | None, code: str, *args: str) -> str:
    """The last line ``code`` prints in a fresh interpreter importing nhfmu from ``package`` (this
    tree's where None), with ``args`` on its command line."""
    env, cwd = None, None
    if package is not None:  # run from there: `python -c` puts the working folder first
        import os

        env, cwd = dict(os.environ, PYTHONPATH=str(package)), package
    out = subprocess.run(
        [sys.executable, "-c", code, *args], capture_output=True, text=True, env=env, cwd=cwd,
        check=True,
    )
    return out.stdout.strip().splitlines()[-1]


def build_native(package: Path | None, N: int, out: Path) -> Path:
    """The native FMU of N bars built by the nhfmu of ``package`` (this tree's where None)."""
    code = "from nhfmu.fmu.native.builder import build_native_fmu as build"
    return Path(run_with(package, f"{code}; print(build({N}, {str(out)!r}))"))


def build_core(package: Path | None, N: int, out: Path) -> Path:
    """The core library of N bars built by the nhfmu of ``package`` (this tree's where None)."""
    code = "from nhfmu.fmu.building.compiler import build_core_library as build"
    return Path(run_with(package, f"{code}; print(build({N}, {str(out)!r}))"))


# --- 1. the speed target --------------------------------------------------------------------------
def fmpy_run(fmu: Path, stop: float, start_values: dict | None = None):
    """(CPU seconds, final [theta, X, omega]) of fmpy.simulate_fmu over 0 -> stop at DT."""
    import fmpy

    N = int(fmu.stem.rsplit("_N", 1)[1])
    names = (
        [f"theta[{i}]" for i in range(1, N + 1)] + ["X"] + [f"omega[{i}]" for i in range(1, N + 1)]
    )
    cpu = time.process_time()
    result = fmpy.simulate_fmu(
        str(fmu), stop_time=stop, step_size=DT, output_interval=DT, output=names,
        start_values=start_values or {},
    )
    cpu = time.process_time() - cpu
    return cpu, np.array([result[name][-1] for name in names])


def target(tmp: Path, baseline: Path, repeat: int) -> None:
    N, stop = 50, 10.0
    new = build_native(None, N, tmp / "new")
    old = build_native(baseline, N, tmp / "old")
    runs = {"this tree": [], "baseline": []}
    for k in range(repeat):
        runs["this tree"].append(fmpy_run(new, stop))
        if k == 0:  # about a minute: once
            runs["baseline"].append(fmpy_run(old, stop))
    best = {key: min(values, key=lambda r: r[0]) for key, values in runs.items()}
    print(f"1. 10 s of the defaults of N = {N} through fmpy (native FMU, CPU seconds)")
    for key, (cpu, _) in best.items():
        print(f"   {key:10s} {cpu:8.2f} s")
    ratio = best["baseline"][0] / best["this tree"][0]
    final_new, final_old = best["this tree"][1], best["baseline"][1]
    difference = np.abs(final_new - final_old).max() / np.abs(final_old).max()
    print(f"   speed-up {ratio:.1f} x (goal >= 10); final states differ by {difference:.1e} of the")
    print("   largest (goal <= 1e-7)", flush=True)


# --- 0. J = 0 is the paper's model to the last bit ---------------------------------------------
#: the cases of the identity check: (N, overrides), every damping, both constraints and loadings
IDENTITY_CASES = (
    (2, {}),
    (3, {"constraint": "violin", "beta0": 0.2, "ci": 0.3, "ctL": 0.2, "crL": 0.1, "MX": 0.4}),
    (5, {"loading": "spring", "K": 40.0, "Delta": 0.01, "beta0": -0.1, "ce": 0.4}),
)


def _bits(*values) -> str:
    """sha256 of the values' bytes (float64 arrays; a difference in any last bit shows)."""
    import hashlib

    digest = hashlib.sha256()
    for value in values:
        digest.update(np.ascontiguousarray(np.asarray(value, dtype=float)).tobytes())
    return digest.hexdigest()[:16]


def identity_digests(folder: str) -> str:
    """One digest per computation J = 0 must leave unchanged, as JSON: the library's matrices and
    accelerations, the reference integration, the analysis (eigenvalues, critical loads, Hopf,
    linearization), both steppers, the native FMUs (FMI 2.0 and 3.0) and the pythonfmu FMU through
    fmpy. Runs on any revision's nhfmu (it names no J), so this tree's J = 0 and git main's
    point masses are compared bit for bit."""
    import json

    import fmpy

    from nhfmu.analysis.hopf import hopf_point
    from nhfmu.analysis.stability import critical_loads, eigenvalues
    from nhfmu.fmu.building.compiler import build_core_library
    from nhfmu.fmu.native.builder import build_native_fmu
    from nhfmu.fmu.python.fmus import build_fmu
    from nhfmu.fmu.stepping.compiled_stepper import CompiledSimulation, load_core
    from nhfmu.linear.statespace import linearize
    from nhfmu.physics.dynamics import integrate
    from nhfmu.physics.model import Column
    from nhfmu.physics.parameters import default_parameters

    out, folder = {}, Path(folder)
    for N, overrides in IDENTITY_CASES:
        params = default_parameters(N, **overrides)
        column, rng = Column(params), np.random.default_rng(N)
        library = []
        for _ in range(3):
            q, qdot = rng.uniform(-0.5, 0.5, N + 1), rng.uniform(-1, 1, N + 1)
            Q = column.generalized_input(0.3, rng.normal(size=N))
            qddot, p = column.accelerations(q, qdot, Q)
            y = np.concatenate([q, qdot[:N]])
            library += [column.inertia.matrix(q[:N]), qddot, p, column.state_derivative(y)]
            library += [v for v in column.observe(y).values()]
        out[f"N{N} library"] = _bits(*library)
        run = integrate(params, 1.0, t_eval=[0.5, 1.0])
        out[f"N{N} integrate"] = _bits(run.y, run.E_diss)
        loads = critical_loads(default_parameters(N))
        out[f"N{N} analysis"] = _bits(
            eigenvalues(params).view(float), loads.flutter, loads.divergence or 0.0
        )
        out[f"N{N} statespace"] = _bits(*(getattr(linearize(params), m) for m in "ABCD"))
        if importlib.util.find_spec("nhfmu.fmu.stepping.reference_stepper") is not None:
            from nhfmu.fmu.stepping.reference_stepper import ReferenceSimulation

            reference = ReferenceSimulation(params)
            reference.advance(1.0)
            out[f"N{N} reference stepper"] = _bits(reference.outputs_flat(), reference.counters)
        compiled = CompiledSimulation(load_core(str(build_core_library(N, folder)), N), params)
        compiled.advance(2.0)
        out[f"N{N} compiled core"] = _bits(compiled.outputs_flat(), compiled.counters)
        starts = {k: v for k, v in params.coded().items()}
        for fmi in (2, 3):
            fmu = build_native_fmu(N, folder / f"fmi{fmi}", fmi=fmi)
            result = fmpy.simulate_fmu(str(fmu), stop_time=2.0, output_interval=0.01,
                                       start_values=starts)  # fmt: skip
            out[f"N{N} native FMI {fmi}"] = _bits(*(result[n] for n in result.dtype.names))
    hopf = hopf_point(default_parameters(2))
    out["N2 Hopf"] = _bits(hopf.F, hopf.omega, hopf.lyapunov, hopf.crossing_speed, hopf.condition)
    fmu = build_fmu(2, folder / "pythonfmu")
    result = fmpy.simulate_fmu(str(fmu), stop_time=2.0, output_interval=0.01)
    out["N2 pythonfmu FMU"] = _bits(*(result[n] for n in result.dtype.names))
    return json.dumps(out)


def identity(tmp: Path, baseline: Path) -> None:
    """This tree at J = 0 against the baseline's point masses, bit for bit."""
    import json

    code = (
        f"import sys; sys.path.insert(0, {str(HERE)!r}); import bench_large_n as b; "
        "print(b.identity_digests(sys.argv[-1]))"
    )
    digests = [
        json.loads(run_with(package, code, str(tmp / f"identity_{label}")))
        for package, label in ((baseline, "old"), (None, "new"))
    ]
    print("0. J = 0 against the baseline, bit for bit (sha256 of every value's bytes)")
    for key in {**digests[0], **digests[1]}:
        old, new = digests[0].get(key), digests[1].get(key)
        verdict = "identical" if new == old else "DIFFERENT" if old and new else "in one only"
        print(f"   {key:26s} {verdict} ({new or old})", flush=True)


# --- 2. the right-hand side -----------------------------------------------------------------------
def rhs(tmp: Path, baseline: Path) -> None:
    from nhfmu.physics.parameters import default_parameters

    timer = tmp / "eval_timer"
    gcc = shutil.which("gcc") or shutil.which("cc")
    subprocess.run([gcc, "-O2", str(EVAL_TIMER), "-o", str(timer), "-ldl"], check=True)
    print(
        "2. one right-hand side evaluation (us; the baseline's dense solve against the recursion)"
    )
    print("      N   baseline   this tree   ratio")
    for N in (10, 20, 50, 100):
        values = [str(v) for v in _coded(default_parameters(N))]
        times = []
        for package, folder in ((baseline, tmp / "rhs_old"), (None, tmp / "rhs_new")):
            library = build_core(package, N, folder)
            out = subprocess.run(
                [str(timer), str(library), str(N), "2.0", *values],
                capture_output=True, text=True, check=True,
            )  # fmt: skip
            times.append(float(out.stdout.split()[0]))
        print(
            f"   {N:4d}  {times[0]:9.2f}  {times[1]:10.2f}  {times[0] / times[1]:6.1f}", flush=True
        )


# --- 3. the recursion against the dense formulation ----------------------------------------------
def _test_module():
    path = ROOT / "tests" / "fmu" / "test_large_n_core.py"
    spec = importlib.util.spec_from_file_location("test_large_n_core", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def sweep(tmp: Path) -> None:
    from nhfmu.fmu.building.compiler import build_core_library
    from nhfmu.physics.model import Column

    t = _test_module()
    bars = range(1, 51)
    with ThreadPoolExecutor(2) as pool:
        paths = list(pool.map(lambda N: build_core_library(N, tmp / "sweep"), bars))
    worst = {"omega dot": (0.0, 0), "outputs": (0.0, 0), "backward": (0.0, 0)}
    for N, path in zip(bars, paths, strict=True):
        core = t.ColumnCore(path, N)
        for constraint in ("skate", "violin"):
            params = t.random_column(N, constraint, "spring", [N, len(constraint)])
            column = Column(params)
            rng = np.random.default_rng(N)
            F_in, torque = float(rng.normal()), rng.normal(size=N)
            Q = column.generalized_input(F_in, torque)
            handle = core.column(params, F_in, torque)
            for _ in range(3):
                z = t._state(rng, N)
                dz, out = core.evaluate(handle, z)
                ref = t.dense_field(column, z, Q)
                ref_dz, ref_out = ref[: 2 * N + 3], ref[2 * N + 3 :]
                omega = t._relative(dz[N + 1 : 2 * N + 1], ref_dz[N + 1 : 2 * N + 1])
                others = max(
                    t._relative(out[k], ref_out[k])
                    for k in range(2 * N, 2 * N + 9)
                    if k != 2 * N + 2
                )
                q, qdot = z[: N + 1], np.append(z[N + 1 : 2 * N + 1], dz[N])
                backward = t.backward_error(
                    column, q, qdot, dz[N + 1 : 2 * N + 1], out[2 * N + 2], Q
                )
                for key, value in (
                    ("omega dot", omega),
                    ("outputs", others),
                    ("backward", backward),
                ):
                    if value > worst[key][0]:
                        worst[key] = (value, N)
            core.lib.nh_column_free(handle)
    print("3. the recursion against the dense Column, N = 1 ... 50 (3 random states each)")
    print(f"   omega dot: {worst['omega dot'][0]:.1e} (N = {worst['omega dot'][1]}); the other")
    print(
        f"   outputs but p: {worst['outputs'][0]:.1e} (N = {worst['outputs'][1]}); backward error"
    )
    print(f"   of omega dot and p in Column's equations: {worst['backward'][0]:.1e} "
          f"(N = {worst['backward'][1]})", flush=True)  # fmt: skip


# --- 4. cost against N ----------------------------------------------------------------------------
def cost_row(N: int, folder: Path) -> dict:
    from nhfmu.analysis.stability import eigenvalues
    from nhfmu.fmu.building.compiler import build_core_library
    from nhfmu.fmu.stepping.compiled_stepper import CompiledSimulation, load_core
    from nhfmu.physics.parameters import default_parameters

    params = default_parameters(N)
    core = load_core(str(build_core_library(N, folder)), N)
    span = SPANS[N]
    sim = CompiledSimulation(core, params)
    dense_steps = 0
    cpu = time.process_time()
    for k in range(1, round(span / DT) + 1):
        before = sim.counters[0]
        sim.advance(DT * k)
        dense_steps += sim.counters[0] > before  # the step that reached DT k: its dense output
    cpu = time.process_time() - cpu
    accepted, rejected, _ = sim.counters
    # 12 evaluations a trial (11 stages and the end point), 3 for a dense output, 2 at the start
    evaluations = 12 * (accepted + rejected) + 3 * dense_steps + 2
    top = float(np.abs(eigenvalues(params)).max())
    return {
        "N": N,
        "span": span,
        "steps": accepted / span,
        "rejected": rejected / (accepted + rejected),
        "evaluations": evaluations / span,
        "us_step": 1e6 * cpu / accepted,
        "cpu": cpu / span,
        "top": top,
        "h_top": span / accepted * top,
    }


def _fit(rows, key) -> float:
    big = [r for r in rows if r["N"] >= 20]  # below, the per-step cost is this loop's ctypes calls
    return float(np.polyfit(np.log([r["N"] for r in big]), np.log([r[key] for r in big]), 1)[0])


def cost(tmp: Path, plot: Path | None) -> None:
    print("4. the defaults of each N on the core, per simulated second")
    print(
        "      N    span  steps/s  rejected  evaluations/s  us/step  CPU s/s  |lambda|max", end=""
    )
    print("  h|lambda|")
    rows = []
    for N in SPANS:
        r = cost_row(N, tmp / "cost")
        rows.append(r)
        print(
            f"   {N:4d}  {r['span']:5.1f}  {r['steps']:7.0f}  {100 * r['rejected']:6.1f} %  "
            f"{r['evaluations']:13.0f}  {r['us_step']:7.2f}  {r['cpu']:7.3f}  {r['top']:11.4g}  "
            f"{r['h_top']:8.2f}",
            flush=True,
        )
    steps, per_step, total = _fit(rows, "steps"), _fit(rows, "us_step"), _fit(rows, "cpu")
    print(
        f"   fitted for N >= 20: steps ~ N^{steps:.2f}, cost per step ~ N^{per_step:.2f}, CPU per"
    )
    print(f"   simulated second ~ N^{total:.2f}")
    if plot is not None:
        plot_costs(rows, {"steps": steps, "us_step": per_step, "cpu": total}, plot)
        print(f"   plot: {plot}", flush=True)


def plot_costs(rows, exponents: dict, plot: Path) -> None:
    """The log-log plot of the cost table's rows with their fitted exponents."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    N = np.array([r["N"] for r in rows], dtype=float)
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for key, label, marker in (
        ("steps", "accepted steps per simulated second", "o"),
        ("us_step", "CPU microseconds per step", "s"),
        ("cpu", "CPU seconds per simulated second", "^"),
    ):
        values = np.array([r[key] for r in rows])
        ax.loglog(N, values, marker=marker, label=f"{label} (N >= 20: ~ N^{exponents[key]:.2f})")
    ax.set_xlabel("number of bars N")
    ax.set_title("The defaults of each N on the C core (DOP853, rtol 1e-8)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    plot.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(plot, dpi=120)


# --- 6. point masses against the uniform rod ------------------------------------------------
ROD_BARS = (10, 20, 50, 100)
ROD_STOP = 10.0
#: the tolerances of the rod's step count (rtol of the FMU, default 1e-8)
ROD_RTOLS = (1e-6, 1e-8, 1e-10)


def _core_steps(core, params, span: float, rtol: float = 1e-8):
    """(accepted, rejected) steps of ``span`` s on the core at the FMU's communication step."""
    from nhfmu.fmu.stepping.compiled_stepper import CompiledSimulation

    sim = CompiledSimulation(core, params, rtol=rtol)
    for k in range(1, round(span / DT) + 1):
        sim.advance(DT * k)
    accepted, rejected, _ = sim.counters
    return accepted, rejected


def rod(tmp: Path) -> None:
    """10 s of each N through fmpy on the native FMU, point masses (the defaults) against the
    uniform rod (J[i] = m l^2 / 12, start values of the same FMU), with the steps the core takes
    (the same integrator, run through ctypes), the top natural frequency of the linearization and
    the slowest decay rate of the spectrum (from the generalized eigenproblem of M, C, K)."""
    from nhfmu.analysis.stability import eigenvalues
    from nhfmu.fmu.building.compiler import build_core_library
    from nhfmu.fmu.stepping.compiled_stepper import load_core
    from nhfmu.physics.parameters import default_parameters, uniform_rod

    print(f"6. {ROD_STOP:g} s through fmpy (native FMU, DOP853 at rtol 1e-8): point masses against")
    print("   the uniform rod, per simulated second")
    print("      N  case          steps  rejected  |lambda|max  h|lambda|  fastest decay  CPU s/s")
    for N in ROD_BARS:
        fmu = build_native(None, N, tmp / "rod")
        core = load_core(str(build_core_library(N, tmp / "rod_core")), N)
        for case, params in (("point masses", default_parameters(N)), ("rod", uniform_rod(N))):
            lam = eigenvalues(params)
            accepted, rejected = _core_steps(core, params, ROD_STOP)
            start = {f"J[{i}]": J for i, J in enumerate(params.J, 1)}
            cpu, _ = fmpy_run(fmu, ROD_STOP, start)
            top = float(np.abs(lam).max())
            print(
                f"   {N:4d}  {case:12s} {accepted / ROD_STOP:7.0f}  "
                f"{100 * rejected / (accepted + rejected):6.1f} %  {top:11.4g}  "
                f"{top * ROD_STOP / accepted:8.2f}  {-lam.real.min():12.4g}  "
                f"{cpu / ROD_STOP:7.3f}",
                flush=True,
            )
    N = ROD_BARS[-1]
    core = load_core(str(build_core_library(N, tmp / "rod_core")), N)
    counts = [_core_steps(core, uniform_rod(N), 1.0, rtol)[0] for rtol in ROD_RTOLS]
    print(f"   the rod of N = {N}, steps per simulated second at rtol "
          + ", ".join(f"{r:g}: {c}" for r, c in zip(ROD_RTOLS, counts, strict=True)))  # fmt: skip
    slope = -np.polyfit(np.log(ROD_RTOLS), np.log(counts), 1)[0]
    print(f"   (steps ~ rtol^-{slope:.3f}: accuracy, not stability, sets the step where h|lambda|")
    print("   is well below DOP853's bound)", flush=True)


# --- 5. builds ------------------------------------------------------------------------------------
def builds(tmp: Path) -> None:
    print("5. nhfmu build (wall and CPU seconds; goal < 60 s at N = 1000)")
    nhfmu = shutil.which("nhfmu") or "nhfmu"
    for N in (200, 1000):
        for label, extra in (("pythonfmu", []), ("native", ["--native"])):
            cpu, start = _children_cpu(), time.perf_counter()
            out = tmp / f"build_{label}_{N}"
            command = [nhfmu, "build", "--bars", str(N), "--out", str(out), *extra]
            subprocess.run(command, check=True, capture_output=True)
            wall, cpu = time.perf_counter() - start, _children_cpu() - cpu
            print(f"   N = {N:4d} {label:9s}  {wall:6.1f} s wall  {cpu:6.1f} s CPU", flush=True)


# --- 7. the reference stepper against the compiled core -----------------------------------------
def reference_cost(tmp: Path) -> None:
    from nhfmu.fmu.building.compiler import build_core_library
    from nhfmu.fmu.stepping.compiled_stepper import CompiledSimulation, load_core
    from nhfmu.fmu.stepping.reference_stepper import ReferenceSimulation
    from nhfmu.physics.parameters import default_parameters

    print("7. the pythonfmu FMU's stepping paths: CPU ms per simulated second (advance + outputs)")
    print("    N    dt   span   compiled core (steps)   reference (steps)   reference / compiled")
    for N in (2, 10):
        core = load_core(str(build_core_library(N, tmp / f"reference_core_{N}")), N)
        params = default_parameters(N)
        for dt in (0.01, 0.1):
            span = 10.0
            row = []
            for sim in (CompiledSimulation(core, params), ReferenceSimulation(params)):
                began = time.process_time()
                for k in range(1, int(round(span / dt)) + 1):
                    sim.advance(k * dt)
                    sim.outputs_flat()
                row.append(((time.process_time() - began) / span, sim.counters[0]))
            (c, c_steps), (r, r_steps) = row
            print(
                f"  {N:3d}  {dt:4.2f}  {span:4.0f}   {1e3 * c:9.3g} ({c_steps:6d})      "
                f"{1e3 * r:9.4g} ({r_steps:6d})   {r / c:8.0f}",
                flush=True,
            )


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--parts", nargs="*", choices=PARTS, default=list(PARTS))
    ap.add_argument("--baseline", default="main", help="the git revision to compare with")
    ap.add_argument("--repeat", type=int, default=3, help="runs of this tree's FMU (the fastest)")
    ap.add_argument(
        "--plot", type=Path, default=ROOT / "docs" / "large_n_cost.png",
        help="the log-log plot of part 4 (default: docs/large_n_cost.png)",
    )  # fmt: skip
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="nhfmu_bench_large_n_") as tmp:
        tmp = Path(tmp)
        baseline = None
        if {"identity", "target", "rhs"} & set(args.parts):
            baseline = baseline_package(args.baseline, tmp / "baseline")
        if "identity" in args.parts:
            identity(tmp, baseline)
        if "target" in args.parts:
            target(tmp, baseline, args.repeat)
        if "rhs" in args.parts:
            rhs(tmp, baseline)
        if "sweep" in args.parts:
            sweep(tmp)
        if "cost" in args.parts:
            cost(tmp, args.plot)
        if "builds" in args.parts:
            builds(tmp)
        if "rod" in args.parts:
            rod(tmp)
        if "reference" in args.parts:
            reference_cost(tmp)


if __name__ == "__main__":
    main()
