"""The full grid of issue 30 (tests/analysis/test_search_budget.py runs a subset of it): every
constraint, loading, beta0 in {0, +-0.05, +-0.1, +-0.3, +-1}, N = 2, 3, 5 and, for the spring,
K in {1, 100, 1000} x Delta in {0, 0.005, 0.5}; prints the CPU time and the evaluations of each
``analyze`` and the worst of them.

    python tests/benchmarks/bench_search_budget.py
"""

import itertools
import time

from nhfmu.analysis.summary import analyze
from nhfmu.physics.parameters import default_parameters

BETAS = (0.0, 0.05, -0.05, 0.1, -0.1, 0.3, -0.3, 1.0, -1.0)


def cases():
    for N, constraint, beta0 in itertools.product((2, 3, 5), ("skate", "violin"), BETAS):
        yield dict(N=N, constraint=constraint, loading="dead", beta0=beta0)
        for K, Delta in itertools.product((1.0, 100.0, 1000.0), (0.0, 0.005, 0.5)):
            yield dict(N=N, constraint=constraint, loading="spring", beta0=beta0, K=K, Delta=Delta)


def main():
    worst = (0.0, None)
    total = 0.0
    for case in cases():
        N = case.pop("N")
        start = time.process_time()
        result = analyze(default_parameters(N, **case))
        cpu = time.process_time() - start
        total += cpu
        worst = max(worst, (cpu, (N, case)), key=lambda item: item[0])
        print(
            f"N = {N} {case}: {cpu:6.2f} s CPU, {result['search']['evaluations']} evaluations, "
            f"flutter {result['flutter_load']}, buckling {result['buckling_load']}",
            flush=True,
        )
    print(f"total {total:.1f} s CPU; worst {worst[0]:.2f} s: {worst[1]}")


if __name__ == "__main__":
    main()
