"""Speed of the NonholonomicColumn FMU (issue 3): run ``python tests/benchmarks/bench_fmu.py``.

Prints, for the default case tau = 0 -> T (1000 s), output every 0.01 s:
  1. the FMU through fmpy.simulate_fmu;
  2. a plain scipy.integrate.solve_ivp script of the same model (Column.state_derivative, the
     default RK45 at the FMU's rtol = 1e-8, the same output grid): what a researcher would write
     instead; the same with DOP853 for reference;
  3. an empty pythonfmu FMU with the same outputs stepped the same number of times (the floor of
     any pythonfmu FMU under fmpy);
and the ratios FMU / plain script (goal <= 0.2) and FMU / floor (goal <= 3).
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


class EmptyColumn(Fmi2Slave):
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for name in {names!r}:
            setattr(self, name, 0.0)
            self.register_variable(Real(name, causality=Fmi2Causality.output))

    def do_step(self, current_time, step_size):
        return True
"""


def build_empty_fmu(folder: Path, N: int) -> Path:
    from pythonfmu.builder import FmuBuilder

    from nhfmu.fmu.variables import fmu_variables

    names = [
        v.name.replace("[", "_").replace("]", "")
        for v in fmu_variables(N)
        if v.causality == "output"
    ]
    script = folder / "empty_column.py"
    script.write_text(textwrap.dedent(EMPTY_SLAVE.format(names=names)))
    return FmuBuilder.build_FMU(script, dest=folder / "EmptyColumn.fmu")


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


def timed_simulate(fmu: Path, T: float, dt: float) -> float:
    import fmpy

    t0 = time.perf_counter()
    result = fmpy.simulate_fmu(str(fmu), stop_time=T, output_interval=dt, step_size=dt)
    elapsed = time.perf_counter() - t0
    assert len(result) == int(round(T / dt)) + 1
    return elapsed


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--stop", type=float, default=1000.0)
    ap.add_argument("--dt", type=float, default=0.01)
    ap.add_argument("--skip-dop853", action="store_true")
    args = ap.parse_args(argv)
    from nhfmu.fmu.build import build_fmu

    with tempfile.TemporaryDirectory(prefix="nhfmu_bench_") as tmp:
        tmp = Path(tmp)
        fmu = build_fmu(2, tmp)
        empty = build_empty_fmu(tmp, 2)
        timed_simulate(
            fmu, 1.0, args.dt
        )  # warm up: interpreter start-up and imports in the process
        timed_simulate(empty, 1.0, args.dt)
        t_fmu = timed_simulate(fmu, args.stop, args.dt)
        t_empty = timed_simulate(empty, args.stop, args.dt)
    t_rk45 = plain_script(args.stop, args.dt, "RK45")
    t_dop = None if args.skip_dop853 else plain_script(args.stop, args.dt, "DOP853")
    n = int(round(args.stop / args.dt))
    print(
        f"default case, 0 -> {args.stop:g} s, output every {args.dt:g} s ({n} communication steps)"
    )
    print(f"  FMU via fmpy.simulate_fmu              : {t_fmu:8.2f} s")
    print(f"  plain solve_ivp script (RK45, rtol 1e-8): {t_rk45:8.2f} s")
    if t_dop is not None:
        print(f"  plain solve_ivp script (DOP853)        : {t_dop:8.2f} s")
    print(f"  empty pythonfmu FMU (same outputs)     : {t_empty:8.2f} s")
    print(f"  FMU / plain RK45 script = {t_fmu / t_rk45:.3f}  (goal <= 0.2)")
    if t_dop is not None:
        print(f"  FMU / plain DOP853 script = {t_fmu / t_dop:.3f}")
    print(f"  FMU / empty-FMU floor   = {t_fmu / t_empty:.2f}   (goal <= 3)")


if __name__ == "__main__":
    main()
