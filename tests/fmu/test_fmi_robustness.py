"""The pythonfmu FMU against a careless or hostile host: crafted serialized states, pointers of
other FMUs, non-finite times, calls the FMI 2.0 state machine does not allow, bad value
references. Every one is refused with fmi2Error and a message (never fmi2Fatal, a crash or code
run for the host's bytes), and the instance lives on; an output that overflows is fmi2Discard
(FMI 2.0, 2.1.3: a value that cannot be computed), naming it.

The FMI functions are called raw (``inst.fmu.dll``, whose argument types fmpy has set) to see the
status they return."""

from __future__ import annotations

import ctypes
import math
import os
import pickle
import subprocess
import sys
import textwrap
import zlib

import pytest

from nhfmu.fmu.hosting.host import FmuInstance

OK, WARNING, DISCARD, ERROR, FATAL = range(5)


def raw(inst, name, *args):
    """The status of the FMI function ``name`` (fmpy's wrapper declares its argument types)."""
    getattr(inst.fmu, name)  # fmpy sets the ctypes signature of the functions it wraps
    return getattr(inst.fmu.dll, name)(inst.fmu.component, *args)


def last(inst) -> str:
    return inst.messages[-1][2] if inst.messages else ""


def vrs(*values):
    return (ctypes.c_uint * len(values))(*values)


def get_real(inst, *refs):
    out = (ctypes.c_double * len(refs))()
    return raw(inst, "fmi2GetReal", vrs(*refs), len(refs), out), list(out)


def get_integer(inst, *refs):
    out = (ctypes.c_int * len(refs))()
    return raw(inst, "fmi2GetInteger", vrs(*refs), len(refs), out), list(out)


def set_real(inst, ref, value):
    return raw(inst, "fmi2SetReal", vrs(ref), 1, (ctypes.c_double * 1)(value))


def deserialize(inst, data: bytes):
    state = ctypes.c_void_p()
    status = raw(inst, "fmi2DeSerializeFMUstate", data, len(data), ctypes.byref(state))
    return status, state


def terminated(inst) -> bool:
    value = ctypes.c_int()
    raw(inst, "fmi2GetBooleanStatus", 3, ctypes.byref(value))  # fmi2Terminated
    return bool(value.value)


def no_fatal(inst):
    assert not any(status == FATAL for status, _, _ in inst.messages), inst.text()


@pytest.fixture(params=["compiled core", "reference stepper"])
def column(request, fmu_path, fmu_reference_stepper):
    """An initialized instance of the column FMU on either stepping path."""
    path = fmu_path if request.param == "compiled core" else fmu_reference_stepper
    inst = FmuInstance(path, logging=True).initialize()
    yield inst
    inst.close()


# --- 1. serialized states: no pickle of the host's bytes ---------------------------------------
class _RunsCode:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))


def test_crafted_serialized_state_runs_no_code_and_is_an_error(column, tmp_path):
    marker = tmp_path / "ran"
    evil = pickle.dumps(_RunsCode(str(marker)))
    blob = bytes(column.fmu.serializeFMUstate(column.fmu.getFMUstate()))
    header = blob[: blob.index(b"\x80")]  # the format's header, then a pickle, then its CRC-32

    def sealed(data):  # a crafted state with the right checksum: the unpickler must refuse it
        return data + zlib.crc32(data).to_bytes(4, "little")

    for data in (evil, sealed(header + evil), sealed(header + pickle.dumps(os.system))):
        status, _ = deserialize(column, data)
        assert status == ERROR and not marker.exists(), (data, column.text())
        assert "fmi2DeSerializeFMUstate: not a serialized state of this FMU" in last(column)
    assert "is not part of an FMU state" in last(column)
    for data in (b"", b"\x00" * 16, b"garbage", blob[: len(blob) // 2], header, blob[:-1]):
        status, _ = deserialize(column, data)
        assert status == ERROR, (data[:40], column.text())
    no_fatal(column)
    column.step(0.01)  # the instance lives on


def test_serialized_state_round_trip_under_the_private_package_name(column):
    """The classes of a state are those of the FMU's own copy of nhfmu (``_nhfmu_<digest>``)."""
    column.step(0.05)
    blob = column.fmu.serializeFMUstate(column.fmu.getFMUstate())
    assert b"_nhfmu_" in blob and (b"ReferenceState" in blob or b"CompiledState" in blob)
    column.step(0.05)
    first = column.get(["theta[1]", "X"]).tolist()
    state = column.fmu.deSerializeFMUstate(blob)
    column.fmu.setFMUstate(state)
    column.time = 0.05
    column.step(0.05)
    assert column.get(["theta[1]", "X"]).tolist() == first


def test_state_of_the_driven_fmu_is_refused_by_the_column(fmu_path, fmu_driven):
    driven = FmuInstance(fmu_driven).initialize()
    blob = driven.fmu.serializeFMUstate(driven.fmu.getFMUstate())
    inst = FmuInstance(fmu_path).initialize()
    status, _ = deserialize(inst, bytes(blob))
    assert status == ERROR and "not a state of NonholonomicColumn_N2" in last(inst)
    driven.close()
    inst.close()


# --- 2. pointers of another FMU: refused, not dereferenced ---------------------------------------
def test_foreign_state_pointer_is_refused_not_dereferenced(fmu_path, tmp_path):
    """A state pointer of another FMU (here memory that is no state of this one): fmi2Error and a
    message, no crash (in a subprocess: before, a segmentation fault)."""
    script = textwrap.dedent(
        f"""
        import ctypes
        from nhfmu.fmu.hosting.host import FmuInstance
        inst = FmuInstance({str(fmu_path)!r}).initialize()
        foreign = ctypes.create_string_buffer(b"\\x41" * 256)  # another FMU's state block
        p = ctypes.c_void_p(ctypes.addressof(foreign))
        fmu = inst.fmu
        statuses = [
            fmu.dll.fmi2SetFMUstate(fmu.component, p),
            fmu.dll.fmi2FreeFMUstate(fmu.component, ctypes.byref(p)),
        ]
        size = ctypes.c_size_t()
        statuses.append(fmu.dll.fmi2SerializedFMUstateSize(fmu.component, p, ctypes.byref(size)))
        statuses.append(fmu.dll.fmi2DoStep(ctypes.c_void_p(ctypes.addressof(foreign)), 0.0, 0.1, 1))
        print(statuses, inst.messages[-1][2])
        inst.step(0.01)
        print("alive")
        """
    )
    run = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, (run.returncode, run.stderr[-2000:])
    assert "[3, 3, 3, 3]" in run.stdout and "not a state of this FMU and interface" in run.stdout
    assert "alive" in run.stdout


# --- 3. non-finite times -------------------------------------------------------------------------
@pytest.mark.parametrize("t", [math.nan, math.inf])
def test_non_finite_communication_point_is_an_error_and_the_instance_lives(column, t):
    column.step(0.5)
    assert raw(column, "fmi2DoStep", t, 0.01, 1) == ERROR
    assert last(column) == (
        f"fmi2DoStep: currentCommunicationPoint = {t!r} is invalid: allowed a finite number"
    )
    assert not terminated(column)
    column.step(0.01)
    no_fatal(column)


@pytest.mark.parametrize("which", ["startTime", "stopTime"])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_experiment_times_are_refused(fmu_path, which, value):
    inst = FmuInstance(fmu_path)
    start, stop = (value, 1.0) if which == "startTime" else (0.0, value)
    assert raw(inst, "fmi2SetupExperiment", 0, 0.0, start, 1, stop) == ERROR
    assert last(inst) == (
        f"fmi2SetupExperiment: {which} = {value!r} is invalid: allowed a finite number"
    )
    inst.initialize()  # then a valid set-up works
    inst.step(0.01)
    inst.close()


# --- 4. non-finite outputs -----------------------------------------------------------------------
def test_overflowing_output_is_a_discard_naming_it(fmu_path, fmu_reference_stepper):
    for path in (fmu_path, fmu_reference_stepper):
        inst = FmuInstance(path, logging=True).initialize({"X_start": 1e308})
        inst.step(0.01)
        outputs = [
            v.valueReference
            for v in inst.md.modelVariables
            if v.causality == "output" and v.type == "Real"  # not the stability flags
        ]
        status, values = get_real(inst, *outputs)
        assert not all(math.isfinite(v) for v in values)
        assert status == DISCARD and "output E_pot = -inf is not a finite number" in last(inst)
        # asked again, still a discard; finite outputs alone are fine
        assert get_real(inst, inst.vr["E_pot"])[0] == DISCARD
        status, values = get_real(inst, inst.vr["theta[1]"], inst.vr["X"])
        assert status == OK and all(math.isfinite(v) for v in values)
        no_fatal(inst)
        inst.close()


# --- 5. the FMI 2.0 state machine ----------------------------------------------------------------
def test_state_machine_is_enforced_with_the_native_wording(column):
    column.step(0.5)
    theta = column.get(["theta[1]"]).tolist()
    assert raw(column, "fmi2EnterInitializationMode") == ERROR
    assert last(column) == (
        "fmi2EnterInitializationMode is not allowed now (see the FMI 2.0 state machine)"
    )
    assert set_real(column, column.vr["l[1]"], 0.7) == ERROR  # still fixed
    assert raw(column, "fmi2ExitInitializationMode") == ERROR
    assert "fmi2ExitInitializationMode is not allowed now" in last(column)
    assert raw(column, "fmi2SetupExperiment", 0, 0.0, 0.0, 0, 0.0) == ERROR
    assert "fmi2SetupExperiment is not allowed now" in last(column)
    assert column.get(["theta[1]"]).tolist() == theta  # nothing lost
    column.step(0.01)
    assert not terminated(column)
    assert raw(column, "fmi2Terminate") == OK
    column.initialized = False
    assert set_real(column, column.vr["F_in"], 1.0) == ERROR
    assert last(column) == "F_in cannot be set: the FMU is terminated (fmi2Terminate)"
    assert raw(column, "fmi2DoStep", column.time, 0.01, 1) == ERROR
    assert last(column) == "fmi2DoStep is not allowed now (see the FMI 2.0 state machine)"
    column.get(["theta[1]"])  # values can still be read
    no_fatal(column)
    column.reset()  # back to work
    column.initialize()
    column.step(0.01)


def test_do_step_before_initialization_is_an_error(fmu_path):
    inst = FmuInstance(fmu_path)
    assert raw(inst, "fmi2DoStep", 0.0, 0.01, 1) == ERROR
    assert last(inst) == "fmi2DoStep is not allowed now (see the FMI 2.0 state machine)"
    inst.close()


# --- 6. bad value references and types -----------------------------------------------------------
def test_bad_value_references_and_types_are_errors(column):
    unused = max(column.vr.values()) + 1  # the first value reference no variable has
    assert get_real(column, unused)[0] == ERROR
    assert last(column) == f"fmi2GetReal: no variable has the value reference {unused}"
    assert set_real(column, 2**32 - 1, 1.0) == ERROR
    assert last(column) == "fmi2SetReal: no variable has the value reference 4294967295"
    assert get_real(column, column.vr["constraint"])[0] == ERROR
    assert last(column) == "fmi2GetReal: variable constraint is of type Integer"
    assert get_integer(column, column.vr["l[1]"])[0] == ERROR
    assert last(column) == "fmi2GetInteger: variable l[1] is of type Real"
    ints = (ctypes.c_int * 1)(1)
    assert raw(column, "fmi2SetInteger", vrs(column.vr["l[1]"]), 1, ints) == ERROR
    assert raw(column, "fmi2GetBoolean", vrs(0), 1, (ctypes.c_int * 1)()) == ERROR
    assert last(column) == "fmi2GetBoolean: this FMU has no Boolean variables"
    assert get_integer(column, column.vr["constraint"])[0] == OK
    no_fatal(column)
    column.step(0.01)
