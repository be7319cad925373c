"""What an FMU answers where its values cannot be computed (FMI 2.0, 2.1.3: fmi2Discard, "the
values cannot be computed", e.g. a function outside its domain; fmi2Error would mean the instance
is in error and must be reset). The FMU Compliance Checker drives Model Exchange with explicit
Euler steps of 0.4 s, the state blows up, fmi2GetDerivatives was fmi2Discard and every fmi2GetReal
after it fmi2Error. Now both are fmi2Discard with a message, in FMI 2.0 and 3.0, in the LQR
controller (an output that overflows) as in the pythonfmu FMU (tests/fmu/test_fmi_robustness.py),
and the instance answers again once its state can be evaluated."""

from __future__ import annotations

import ctypes
import math

import numpy as np
import pytest

from nhfmu.fmu.hosting.host import FmuError, FmuInstance

from .test_fmi3 import Instance3
from .test_native_fmu import Instance

OK, DISCARD = 0, 2
NX = 7


@pytest.fixture(scope="module")
def fmus(native_builds):
    return native_builds


def euler_until_discarded(inst, h=0.4, steps=400):
    """Explicit Euler steps of ``h`` as the Compliance Checker takes them, until a call is not
    fmi2OK: the number of steps taken."""
    x, dx = (ctypes.c_double * NX)(), (ctypes.c_double * NX)()
    t = 0.0
    for k in range(steps):
        inst.call("getDerivatives", dx, NX)
        if inst.statuses[-1] != OK:
            return k
        inst.fmu.getContinuousStates(x, NX)
        t += h
        inst.fmu.setTime(t)
        inst.call("setContinuousStates", (ctypes.c_double * NX)(*np.add(x, h * np.array(dx))), NX)
        if inst.statuses[-1] != OK:
            return k
    return steps


@pytest.mark.parametrize("fmi", [2, 3])
def test_a_blown_up_euler_state_is_a_discard_for_every_value_and_the_instance_recovers(fmus, fmi):
    inst = (Instance if fmi == 2 else Instance3)(fmus[fmi], interface="ModelExchange")
    inst.initialize(start={"omega_start[1]": 0.5})
    start = (ctypes.c_double * NX)()
    inst.fmu.getContinuousStates(start, NX)
    taken = euler_until_discarded(inst)
    assert 0 < taken < 400 and inst.statuses[-1] == DISCARD, (taken, inst.problems())
    assert "non-finite" in inst.problems()[-1][1]
    real = ("Real", "Float64")  # the stability flags are Integer (FMI 3.0: Boolean)
    outputs = [v.name for v in inst.md.modelVariables if v.causality == "output" and v.type in real]
    inst.call("getReal", [inst.vr[n] for n in outputs])
    assert inst.statuses[-1] == DISCARD  # it was fmi2Error: the instance seemed broken
    assert inst.problems()[-1][1].startswith("outputs not available: non-finite values")
    x = (ctypes.c_double * NX)()
    inst.fmu.getContinuousStates(x, NX)  # the state the host set, as it set it
    assert all(math.isfinite(v) for v in x) and list(x) != list(start)
    # back at a state it can evaluate, the instance answers as a fresh one does
    inst.fmu.setTime(0.0)
    inst.fmu.setContinuousStates(start, NX)
    fresh = (Instance if fmi == 2 else Instance3)(fmus[fmi], "fresh", interface="ModelExchange")
    fresh.initialize(start={"omega_start[1]": 0.5})
    assert inst.get(*outputs) == fresh.get(*outputs)
    assert all(math.isfinite(v) for v in inst.get(*outputs))
    inst.close()
    fresh.close()


def test_the_controller_discards_an_output_it_cannot_compute_and_goes_on(fmus):
    with FmuInstance(fmus["controller"], logging=True) as ctl:
        ctl.initialize({"K[1,1]": 1e308})
        ctl.set({"theta[1]": 20.0})
        status = ctl.fmu.dll.fmi2GetReal(
            ctl.fmu.component,
            (ctypes.c_uint * 1)(ctl.vr["torque[1]"]),
            1,
            (ctypes.c_double * 1)(),
        )
        assert status == DISCARD
        assert "torque[1] = -K (x - x_eq) is not finite" in ctl.messages[-1][2]
        ctl.set({"theta[1]": 0.5})
        assert ctl.get(["torque[1]"])[0] == -1e308 * 0.5
        ctl.step(0.01)  # and steps on
        ctl.set({"theta[1]": 20.0})
        with pytest.raises(FmuError, match="not finite"):
            ctl.get(["torque[1]"])
