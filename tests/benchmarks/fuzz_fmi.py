"""The long run of the random FMI call sequences (tests/fmu/fmi_sequences.py): SEQUENCES
sequences over the native column FMU (FMI 2.0 and 3.0, Co-Simulation and Model Exchange), the LQR
controller and the pythonfmu FMU, each FMU in a subprocess of its own (a crash is a failure, not
the end of the run); prints the sequences and FMI calls made per FMU and any failure.

    python tests/benchmarks/fuzz_fmi.py [sequences, default 10000] [seed, default 1]
"""

from __future__ import annotations

import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from nhfmu.fmu.native.builder import build_controller_fmu, build_native_fmu
from nhfmu.fmu.python.fmus import build_fmu
from nhfmu.linear.control import lqr_design

SEQUENCES = Path(__file__).resolve().parents[1] / "fmu" / "fmi_sequences.py"


def main(total: int = 10_000, seed: int = 1) -> int:
    folder = Path(tempfile.mkdtemp(prefix="fuzz_fmi_"))
    native, native3 = build_native_fmu(2, folder), build_native_fmu(2, folder, fmi=3)
    targets = [
        ("native", native, "CoSimulation"),
        ("native", native, "ModelExchange"),
        ("native FMI 3.0", native3, "CoSimulation"),
        ("native FMI 3.0", native3, "ModelExchange"),
        ("controller", build_controller_fmu(lqr_design(), folder), "CoSimulation"),
        ("pythonfmu", build_fmu(N=2, out=folder), "CoSimulation"),
    ]
    each = -(-total // len(targets))
    sequences = calls = failures = 0
    for name, fmu, interface in targets:
        start = time.perf_counter()
        run = subprocess.run(
            [sys.executable, str(SEQUENCES), str(fmu), interface, str(each), str(seed)],
            cwd=folder,
            capture_output=True,
            text=True,
            check=False,
        )
        found = re.search(r"(\d+) sequences (\d+) FMI calls", run.stdout)
        took = time.perf_counter() - start
        if run.returncode != 0 or found is None:
            failures += 1
            print(f"{name} {interface}: FAILED (exit {run.returncode}, {took:.0f} s)")
            print((run.stdout + run.stderr)[-8000:])
            continue
        n, c = map(int, found.groups())
        sequences, calls = sequences + n, calls + c
        print(f"{name} {interface}: {n} sequences, {c} FMI calls, no failure ({took:.0f} s)")
    print(f"total: {sequences} sequences, {calls} FMI calls, {failures} failing FMUs (seed {seed})")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main(*(int(a) for a in sys.argv[1:3])))
