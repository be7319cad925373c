"""Random sequences of FMI calls (tests/fmu/fmi_sequences.py: hypothesis' stateful testing, fixed
seed) against the native column FMU (FMI 2.0 and 3.0, Co-Simulation and Model Exchange), the LQR
controller FMU and the pythonfmu FMU: every status the one the FMI state machine allows, a message
with every error, no NaN handed out as OK, no crash, no hang, and refused calls change nothing.
Each run is a subprocess: a crash fails the test instead of ending pytest. About 75 sequences
(some 2000 calls) an FMU and interface, a few seconds each; tests/benchmarks/fuzz_fmi.py runs
10 000 and more."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

SEQUENCES = Path(__file__).resolve().parent / "fmi_sequences.py"
EXAMPLES = 75


@pytest.fixture(scope="module")
def fmus(native_builds, fmu_path):
    return {
        "native": native_builds[2],
        "native FMI 3.0": native_builds[3],
        "controller": native_builds["controller"],
        "pythonfmu": fmu_path,
    }


def run_sequences(fmu, interface, folder, examples=EXAMPLES, seed=20):
    """Run the state machine in a subprocess in ``folder`` (hypothesis keeps its files there):
    (return code, its output)."""
    run = subprocess.run(
        [sys.executable, str(SEQUENCES), str(fmu), interface, str(examples), str(seed)],
        cwd=folder,
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    return run.returncode, run.stdout + run.stderr


@pytest.mark.parametrize(
    "fmu, interface",
    [
        ("native", "CoSimulation"),
        ("native", "ModelExchange"),
        ("native FMI 3.0", "CoSimulation"),
        ("native FMI 3.0", "ModelExchange"),
        ("controller", "CoSimulation"),
        ("pythonfmu", "CoSimulation"),
    ],
)
def test_random_call_sequences_get_the_answers_the_standard_allows(fmus, fmu, interface, tmp_path):
    code, output = run_sequences(fmus[fmu], interface, tmp_path)
    assert code == 0, output[-6000:]
    sequences, calls = map(int, re.search(r"(\d+) sequences (\d+) FMI calls", output).groups())
    assert sequences >= EXAMPLES and calls > 10 * EXAMPLES, output
