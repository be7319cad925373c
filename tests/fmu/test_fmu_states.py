"""Serialized FMU states are checked (issue 21): every FMU's serialized state ends in the CRC-32 of
all its bytes before, so a state with flipped bits or cut short is refused (fmi2Error / fmi3Error
and a message naming the checksum) instead of being restored as a state nobody saved. Before the
checksum the native FMU accepted 338 of 425 single bit flips.

Each FMU (the native column in FMI 2.0 Co-Simulation and Model Exchange and in FMI 3.0, the LQR
controller, the pythonfmu FMU) gets random single and multiple bit flips and truncations of one
of its states: all refused, and the instance that refused them then runs exactly as an untouched
twin driven by the same calls."""

from __future__ import annotations

import ctypes
import zlib

import numpy as np
import pytest

from .test_fmi3 import Instance3
from .test_native_fmu import Instance

ERROR = 3
H = 0.01
#: the recorded outputs of each model
COLUMN = ("theta[1]", "theta[2]", "omega[1]", "X", "p", "E_diss")
CONTROLLER = ("torque[1]",)
#: why a state is refused: the checksum, or (a flip in the magic word, a cut into the header)
#: the header before it
CRC_MISMATCH = "its CRC-32 does not match: corrupted or truncated)"
REASONS = {
    CRC_MISMATCH,
    "no NHFS magic word)",
    "too short)",
    "no NHFMU-STATE header of version 3)",
}


@pytest.fixture(scope="module")
def fmus(native_builds, fmu_path):
    return {
        "native 2": native_builds[2],
        "native 3": native_builds[3],
        "controller": native_builds["controller"],
        "pythonfmu": fmu_path,
    }


#: (FMU, instance class, interface, outputs)
CASES = {
    "FMI 2.0 CS": ("native 2", Instance, "CoSimulation", COLUMN),
    "FMI 2.0 ME": ("native 2", Instance, "ModelExchange", COLUMN),
    "FMI 3.0 CS": ("native 3", Instance3, "CoSimulation", COLUMN),
    "FMI 3.0 ME": ("native 3", Instance3, "ModelExchange", COLUMN),
    "controller": ("controller", Instance, "CoSimulation", CONTROLLER),
    "pythonfmu": ("pythonfmu", Instance, "CoSimulation", COLUMN),
}


def advance(inst, outputs, n):
    """``n`` steps of H (Co-Simulation: doStep; Model Exchange: explicit Euler through the FMU's
    derivatives), recording ``outputs`` after each."""
    rows = []
    nx = 7  # N = 2: theta, omega (2 each), X, E_diss, W_in
    for _ in range(n):
        if inst.me:
            x, dx = (ctypes.c_double * nx)(), (ctypes.c_double * nx)()
            inst.fmu.getContinuousStates(x, nx)
            inst.fmu.getDerivatives(dx, nx)
            inst.time += H
            inst.fmu.setTime(inst.time)
            inst.fmu.setContinuousStates((ctypes.c_double * nx)(*np.add(x, H * np.array(dx))), nx)
        else:
            inst.step(H)
        rows.append(inst.get(*outputs))
    return rows


def started(case, fmus, name, unzip=None):
    """An instance of ``case`` initialized with a torque and a larger kick, after 20 steps."""
    fmu, kind, interface, outputs = CASES[case]
    inst = kind(fmus[fmu], name, unzip=unzip, interface=interface)
    if fmu == "controller":
        inst.initialize(start={"theta[1]": 0.1, "omega[2]": -0.2})
    else:
        inst.initialize(start={"omega_start[1]": 0.05, "torque[1]": 0.01})
    advance(inst, outputs, 20)
    return inst


def corruptions(blob: bytes, rng) -> list[bytes]:
    """Single bit flips (every bit of the first and last 16 bytes, 150 elsewhere at random), 100
    of 2 to 16 bits, 60 truncations (to nothing, all but one byte, and at random)."""
    n_bits = 8 * len(blob)
    edges = [*range(128), *range(n_bits - 128, n_bits)]
    flips = [[b] for b in edges] + [[b] for b in rng.integers(0, n_bits, 150)]
    flips += [rng.choice(n_bits, rng.integers(2, 17), replace=False) for _ in range(100)]
    bad = []
    for bits in flips:
        data = bytearray(blob)
        for b in bits:
            data[b // 8] ^= 1 << (b % 8)
        bad.append(bytes(data))
    cuts = [0, len(blob) - 1, *rng.integers(1, len(blob) - 1, 58)]
    return bad + [blob[:c] for c in cuts]


@pytest.mark.parametrize("case", list(CASES))
def test_corrupted_serialized_states_are_all_refused_and_change_nothing(fmus, case):
    outputs = CASES[case][3]
    inst = started(case, fmus, "inst")
    twin = started(case, fmus, "twin", unzip=inst.unzip)
    state, saved_time = inst.fmu.getFMUstate(), inst.time
    blob = bytes(inst.fmu.serializeFMUstate(state))
    assert zlib.crc32(blob[:-4]) == int.from_bytes(blob[-4:], "little")  # zlib's CRC-32
    bad = corruptions(blob, np.random.default_rng(21))
    mark = len(inst.messages)
    for data in bad:
        inst.call("deSerializeFMUstate", data)
    assert inst.statuses == [ERROR] * len(bad)
    refusals = [m for s, _, m in inst.messages[mark:] if s == ERROR]
    assert len(refusals) == len(bad)
    reasons = {m.split("interface (", 1)[-1] for m in refusals}
    assert all("not a serialized state of this FMU and interface (" in m for m in refusals)
    assert reasons <= REASONS and CRC_MISMATCH in reasons, reasons
    # the refusals changed nothing: the same steps as the twin's, bit for bit
    assert advance(inst, outputs, 30) == advance(twin, outputs, 30)
    # and the intact state still restores, in the twin too
    inst.fmu.setFMUstate(state)
    restored = twin.fmu.deSerializeFMUstate(blob)
    twin.fmu.setFMUstate(restored)
    inst.time = twin.time = saved_time
    assert advance(inst, outputs, 10) == advance(twin, outputs, 10)
    inst.fmu.freeFMUstate(state)
    twin.fmu.freeFMUstate(restored)
    inst.close()
    twin.close()


@pytest.mark.parametrize("case", ["FMI 2.0 CS", "FMI 3.0 ME", "controller"])
def test_a_state_corrupted_in_memory_is_refused_by_set_state(fmus, case):
    """The native FMUs check the checksum of an FMU state in memory as well (fmiXSetFMUState):
    one flipped bit in the host's copy is refused, flipped back it restores."""
    outputs = CASES[case][3]
    inst = started(case, fmus, "inst")
    state, saved_time = inst.fmu.getFMUstate(), inst.time
    size = len(inst.fmu.serializeFMUstate(state))
    address = state.value if hasattr(state, "value") else ctypes.cast(state, ctypes.c_void_p).value
    header = 16  # the block's magic word, a reserved word and its size, then the serialized bytes
    for offset in (40, 100, size // 2, size - 1):
        byte = ctypes.c_ubyte.from_address(address + header + offset)
        byte.value ^= 0x10
        inst.call("setFMUstate", state)
        assert inst.statuses[-1] == ERROR
        assert "CRC-32 does not match" in inst.messages[-1][2]
        byte.value ^= 0x10
    first = advance(inst, outputs, 5)
    inst.fmu.setFMUstate(state)
    inst.time = saved_time
    assert advance(inst, outputs, 5) == first
    inst.fmu.freeFMUstate(state)
    inst.close()


@pytest.mark.parametrize("fmu", ["native 2", "pythonfmu"])
@pytest.mark.parametrize("how", ["in memory", "serialized"])
def test_a_restored_state_keeps_terminated_and_the_last_successful_time(fmus, fmu, how):
    """A state saved after a failing step (the FMU terminated itself at 0.1 s), restored into an
    instance at 0.3 s, in memory or through its bytes: the instance is terminated with its last
    successful time 0.1 s, and the next doStep is refused with fmi2Error, as the native FMU does
    (the pythonfmu FMU's deserialized state lost both flags: fmi2Discard, 0.3 s); a state saved
    before the failure restores a running instance."""
    fmu_path = fmus[fmu]

    def running(steps):
        inst = Instance(fmu_path, f"{fmu} {steps}").initialize(integers={"loading": 2})
        inst.step(H, steps)
        return inst

    def restored_into(inst, state_of, at):
        if how == "serialized":
            state = inst.fmu.deSerializeFMUstate(bytes(at.fmu.serializeFMUstate(state_of)))
        else:
            state = state_of
        inst.fmu.setFMUstate(state)

    failed = running(10)
    healthy = failed.fmu.getFMUstate()
    failed.set(K=1e300)
    failed.call("doStep", failed.time, H)
    assert failed.statuses[-1] == 2 and failed.fmu.getBooleanStatus(3)  # Discard, fmi2Terminated
    broken = failed.fmu.getFMUstate()
    later = running(30)
    restored_into(later, broken, failed)
    assert later.fmu.getBooleanStatus(3)
    assert later.fmu.getRealStatus(2) == pytest.approx(0.1, abs=1e-12)  # fmi2LastSuccessfulTime
    later.call("doStep", 0.1, H)
    assert later.statuses[-1] == ERROR
    restored_into(later, healthy, failed)
    assert not later.fmu.getBooleanStatus(3)
    assert later.fmu.getRealStatus(2) == pytest.approx(0.1, abs=1e-12)
    later.time = 0.1
    later.step(H)
    assert later.fmu.getRealStatus(2) == pytest.approx(0.11, abs=1e-12)
    for inst in (failed, later):
        inst.close()
