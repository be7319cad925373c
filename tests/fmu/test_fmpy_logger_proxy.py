"""fmpy's logger proxy outlives the logger a simulate_fmu call gave it (tests/conftest.py,
restore_fmpy_logger_proxy): without the suite's restoring, a later FMU's message through fmpy's
default callbacks calls freed memory and the process dies (the worker crash of the suite)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parents[1]

SCRIPT = """
import gc, sys
sys.path.insert(0, {tests!r})
import fmpy
from fmpy.fmi2 import FMU2Slave
from conftest import restore_fmpy_logger_proxy

fmu = {fmu!r}
fmpy.simulate_fmu(fmu, stop_time=0.05, logger=lambda *a: None)
gc.collect()  # the logger above is freed; fmpy's proxy still points at it
restore_fmpy_logger_proxy()
md = fmpy.read_model_description(fmu)
vr = {{v.name: v.valueReference for v in md.modelVariables}}
slave = FMU2Slave(guid=md.guid, unzipDirectory=fmpy.extract(fmu),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="after")
slave.instantiate()
try:
    slave.setReal([vr["m[1]"]], [-1.0])  # refused: the FMU logs an error
except Exception as exc:
    print("refused:", exc)
"""


def test_a_message_after_a_simulation_with_its_own_logger(native_builds):
    """After the restoring, the refusal's message reaches fmpy's own printer (stdout) and the
    process lives. Without it, what the freed callback does is undefined: here the same steps
    without nhfmu's imports died of SIGSEGV, with them they happened to survive, so a no-op
    restoring is not reliably caught; a restoring that points the slot anywhere but at a living
    printLogMessage is (the message is missing)."""
    script = SCRIPT.format(tests=str(TESTS), fmu=str(native_builds[2]))
    run = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0, (run.returncode, run.stderr[-2000:])
    assert "refused: fmi2SetReal failed with status 3" in run.stdout
    assert "m[1] = -1.0 is invalid" in run.stdout
