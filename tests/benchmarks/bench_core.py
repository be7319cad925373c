"""Speed of the physics core (run on demand: python tests/benchmarks/bench_core.py).

Prints: the flutter load of a uniform N = 100 column (goal < 0.5 s), the N = 2 closed forms over
10^6 parameter points (goal >= 10^6 points/s), and the cost of one right-hand-side evaluation for
N = 2, 10, 50, 200 (goal: growth no worse than N^2).
"""

import math
import time

import numpy as np

from nhfmu.analysis import closed_forms
from nhfmu.analysis.stability import flutter_load
from nhfmu.physics.model import Column
from nhfmu.physics.parameters import default_parameters


def best_of(fn, repeat=3):
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        value = fn()
        times.append(time.perf_counter() - t0)
    return min(times), value


def uniform_column(N, ci):
    """A uniform chain (EI = k_i l_i = 1, no tip device): the skate column tends to Beck's
    column."""
    return default_parameters(N).replace(k=[float(N)] * N, ML=0.0, IrL=0.0, ci=ci)


def main():
    print("flutter load of a uniform N = 100 column (goal < 0.5 s):")
    for ci in (0.01, 0.0):
        seconds, load = best_of(lambda ci=ci: flutter_load(uniform_column(100, ci)), repeat=2)
        print(f"  c_i = {ci:<5}  p_cr = {load:.6f} N   {seconds:.3f} s")

    n = 10**6
    rng = np.random.default_rng(0)
    xi = [
        rng.uniform(0.1, 1, n),
        rng.uniform(0, 20, n),
        rng.uniform(0, 20, n),
        rng.uniform(1, 60, n),
    ]
    c = [rng.uniform(0, 1, n) for _ in range(4)]
    seconds, loads = best_of(lambda: closed_forms.flutter_load(xi, c))
    print(
        f"N = 2 closed-form flutter loads: {n:.0e} points in {seconds:.3f} s "
        f"= {n / seconds:.3g} points/s "
        f"(goal >= 1e6); {np.isnan(loads).sum()} points without flutter"
    )

    print("one right-hand-side evaluation, Column.state_derivative (goal: growth <= N^2):")
    previous = None
    for N in (2, 10, 50, 200):
        column = Column(default_parameters(N))
        y = np.concatenate([0.01 * np.sin(np.arange(N)), [0.0], 0.01 * np.ones(N)])
        reps = max(20, 20000 // N)
        t0 = time.perf_counter()
        for _ in range(reps):
            column.state_derivative(y)
        per_call = (time.perf_counter() - t0) / reps
        growth = (
            ""
            if previous is None
            else (
                f"   exponent vs N = {previous[0]}: "
                f"{math.log(per_call / previous[1]) / math.log(N / previous[0]):.2f}"
            )
        )
        print(f"  N = {N:<4} {per_call * 1e6:9.1f} us{growth}")
        previous = (N, per_call)


if __name__ == "__main__":
    main()
