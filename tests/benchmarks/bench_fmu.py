"""Speed of the NonholonomicColumn FMU (issues 3, 12): ``python tests/benchmarks/bench_fmu.py``.

The default case tau = 0 -> T (1000 s), output every 0.01 s, through fmpy.simulate_fmu, each time
the fastest of ``--repeat`` runs, the FMUs' runs alternating (the machine is shared):
  1. the FMU (stepping on its compiled core) recording two outputs (theta[1], X) and recording
     all of them, against an empty pythonfmu FMU with the same outputs stepped the same number of
     times, recording the same (the floor of any pythonfmu FMU under fmpy): goal FMU / floor
     <= 1.5 for both;
  2. the same FMU built without its compiled core (the reference stepper, what a build without a C
     compiler gives), for comparison;
  3. the cost per communication step as N grows (N = 2, 5, 10, 20, the default case of each N,
     all outputs recorded, 0 -> ``--n-stop`` s) on both paths, with the floor (the Python
     stepper's once: about a minute for N = 20);
  4. a plain scipy.integrate.solve_ivp script of the same model (Column.state_derivative, the
     default RK45 at the FMU's rtol = 1e-8, the same output grid): what a researcher would write
     instead (issue 3's goal: FMU / plain <= 0.2).
"""

from __future__ import annotations

import argparse
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np

EMPTY_SLAVE = """
from pythonfmu import Fmi2Causality, Fmi2Slave, Real


class EmptyColumn_N{N}(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in {names!r}:
            self.register_variable(
                Real(name, causality=Fmi2Causality.output, getter=lambda: 0.0)
            )

    def do_step(self, current_time, step_size):
        return True
"""
TWO_OUTPUTS = ["theta[1]", "X"]


def output_names(N: int) -> list[str]:
    from nhfmu.fmu.variables import fmu_variables

    return [v.name for v in fmu_variables(N) if v.causality == "output"]


def build_empty_fmu(folder: Path, N: int) -> Path:
    """A pythonfmu FMU with the column's outputs (same names) and no model (a module and a class
    of their own for each N: a process imports a pythonfmu slave module once)."""
    from pythonfmu.builder import FmuBuilder

    folder.mkdir(parents=True, exist_ok=True)
    script = folder / f"empty_column_n{N}.py"
    script.write_text(textwrap.dedent(EMPTY_SLAVE.format(N=N, names=output_names(N))))
    return FmuBuilder.build_FMU(script, dest=folder / f"EmptyColumn_N{N}.fmu")


def plain_script(T: float, dt: float, method: str) -> float:
    """What a researcher would write: solve_ivp on the library's right-hand side."""
    from scipy.integrate import solve_ivp

    from nhfmu.physics.dynamics import initial_state
    from nhfmu.physics.model import Column
    from nhfmu.physics.parameters import default_parameters

    t0 = time.perf_counter()
    params = default_parameters(2)
    column = Column(params)
    t_eval = np.linspace(0.0, T, int(round(T / dt)) + 1)
    sol = solve_ivp(
        lambda t, y: column.state_derivative(y),
        (0.0, T),
        initial_state(params),
        method=method,
        t_eval=t_eval,
        rtol=1e-8,
        atol=1e-10,
    )
    assert sol.status == 0
    return time.perf_counter() - t0


def timed_simulate(fmu: Path, T: float, dt: float, outputs=None) -> float:
    import fmpy

    t0 = time.perf_counter()
    result = fmpy.simulate_fmu(
        str(fmu), stop_time=T, output_interval=dt, step_size=dt, output=outputs
    )
    elapsed = time.perf_counter() - t0
    assert len(result) == int(round(T / dt)) + 1
    assert list(result.dtype.names[1:]) == (outputs or output_names_of(fmu))
    return elapsed


def output_names_of(fmu: Path) -> list[str]:
    import fmpy

    md = fmpy.read_model_description(str(fmu))
    return [v.name for v in md.modelVariables if v.causality == "output"]


def fastest(runs: dict, repeat: int) -> dict:
    """{label: best wall time} of ``runs`` ({label: callable}), called in turn ``repeat`` times."""
    best = dict.fromkeys(runs, float("inf"))
    for _ in range(repeat):
        for label, run in runs.items():
            best[label] = min(best[label], run())
    return best


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--stop", type=float, default=1000.0)
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--n-stop", type=float, default=10.0, help="run length of the N sweep")
    ap.add_argument("--bars", type=int, nargs="*", default=[2, 5, 10, 20])
    ap.add_argument("--skip-plain", action="store_true")
    args = ap.parse_args(argv)
    from nhfmu.fmu.python.fmus import build_fmu

    T, dt = args.stop, args.dt
    n = int(round(T / dt))
    with tempfile.TemporaryDirectory(prefix="nhfmu_bench_") as tmp:
        tmp = Path(tmp)
        fmus = {N: build_fmu(N, tmp / "compiled") for N in sorted({2, *args.bars})}
        python = {N: build_fmu(N, tmp / "python", compiled_core=False) for N in fmus}
        empty = {N: build_empty_fmu(tmp / f"empty_{N}", N) for N in fmus}
        for fmu in (fmus[2], python[2], empty[2]):  # warm up: imports in the process
            timed_simulate(fmu, 1.0, dt)
        headline = fastest(
            {
                ("fmu", "two"): lambda: timed_simulate(fmus[2], T, dt, TWO_OUTPUTS),
                ("empty", "two"): lambda: timed_simulate(empty[2], T, dt, TWO_OUTPUTS),
                ("fmu", "all"): lambda: timed_simulate(fmus[2], T, dt),
                ("empty", "all"): lambda: timed_simulate(empty[2], T, dt),
                ("python", "two"): lambda: timed_simulate(python[2], T, dt, TWO_OUTPUTS),
                ("python", "all"): lambda: timed_simulate(python[2], T, dt),
            },
            args.repeat,
        )
        n_sweep = int(round(args.n_stop / dt))

        def per_step(fmu, repeat):
            """seconds per communication step: a run less one of a single step (the extraction,
            instantiation and initialization)"""
            whole = min(timed_simulate(fmu, args.n_stop, dt) for _ in range(repeat))
            start = min(timed_simulate(fmu, dt, dt) for _ in range(repeat))
            return (whole - start) / (n_sweep - 1)

        sweep = {}
        for N in args.bars:
            sweep[N] = fastest(
                {
                    kind: (lambda f=f: per_step(f, 1))
                    for kind, f in (("fmu", fmus[N]), ("empty", empty[N]))
                },
                args.repeat,
            )
            sweep[N]["python"] = per_step(python[N], 1)
    print(f"default case N = 2, 0 -> {T:g} s, output every {dt:g} s ({n} communication steps),")
    print(f"fastest of {args.repeat} alternating runs through fmpy.simulate_fmu:")
    print("                                        two outputs   all outputs")
    rows = (
        ("FMU (compiled core)", "fmu"),
        ("empty pythonfmu FMU (the floor)", "empty"),
        ("FMU, reference stepper", "python"),
    )
    for label, kind in rows:
        print(f"  {label:36s}  {headline[kind, 'two']:8.2f} s    {headline[kind, 'all']:8.2f} s")
    for label, kind in (("FMU / floor", "fmu"), ("reference stepper / floor", "python")):
        two = headline[kind, "two"] / headline["empty", "two"]
        every = headline[kind, "all"] / headline["empty", "all"]
        print(f"  {label:36s}  {two:8.2f}      {every:8.2f}      (goal for the FMU <= 1.5)")
    print(
        f"cost per communication step, all outputs recorded, 0 -> {args.n_stop:g} s "
        f"({n_sweep} steps), the default case of each N:"
    )
    print("    N   FMU (compiled core)   reference stepper   floor    FMU / floor")
    for N, best in sweep.items():
        us = {k: 1e6 * v for k, v in best.items()}
        print(
            f"  {N:3d}   {us['fmu']:10.1f} us       {us['python']:10.1f} us   "
            f"{us['empty']:6.1f} us   {best['fmu'] / best['empty']:6.2f}"
        )
    if not args.skip_plain:
        t_rk45 = plain_script(T, dt, "RK45")
        print(f"plain solve_ivp script (RK45, rtol 1e-8): {t_rk45:8.2f} s")
        print(f"  FMU (all outputs) / plain RK45 script = {headline['fmu', 'all'] / t_rk45:.3f}")


if __name__ == "__main__":
    main()
