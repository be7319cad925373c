"""The FMI 3.0 native FMUs (issue 17) against their FMI 2.0 twins from the same C core: the same
variables, the same trajectories, directional and adjoint derivatives equal to the linearization,
FMU states, and bad input refused with the same statuses and the same words; the FMI 3.0
controller in the closed loop with the FMI 3.0 column; the command line.

The FMI 3.0 FMUs are driven through fmpy's FMU3Slave / FMU3Model behind ``Instance3``, which
speaks the FMI 2.0 calls of ``test_native_fmu.Instance`` (setupExperiment, setReal, doStep, the
status inquiries, ...) so that the FMI 2.0 scenarios run unchanged on both."""

from __future__ import annotations

import ctypes
import math
import re
import zipfile
from ctypes import byref
from xml.etree import ElementTree as ET

import fmpy
import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi3 import (
    FMU3Model,
    FMU3Slave,
    fmi3Boolean,
    fmi3Float64,
    fmi3IntermediateUpdateCallback,
    fmi3LogMessageCallback,
)
from fmpy.validation import validate_fmu

from nhfmu.cli import main
from nhfmu.fmu.building import compiler as native_build
from nhfmu.fmu.hosting.system import connections, master_loop, run_parameters
from nhfmu.fmu.native.builder import build_controller_fmu, build_native_fmu
from nhfmu.fmu.variables import stability_variables, state_names
from nhfmu.linear.control import lqr_design
from nhfmu.linear.statespace import linearization

from .test_native_fmu import (
    EQUILIBRIUM_CASES,
    NAMES,
    SCENARIOS,
    STATE_OUTPUTS,
    Instance,
    _jacobian,
    _start_values,
)


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """The column (N = 2) and the LQR controller of the headline case, FMI 2.0 and FMI 3.0."""
    folder = tmp_path_factory.mktemp("fmi3")
    design = lqr_design()
    return {
        "design": design,
        2: build_native_fmu(2, folder),
        3: build_native_fmu(2, folder, fmi=3),
        "controller 2": build_controller_fmu(design, folder),
        "controller 3": build_controller_fmu(design, folder, fmi=3),
    }


class _Fmi2Calls:
    """An FMI 3.0 instance behind the FMI 2.0 calls of fmpy's FMU2Slave / FMU2Model that the
    scenarios of test_native_fmu make (fmpy raises FMICallException for a status >= Discard)."""

    def __init__(self, fmu):
        self.fmu = fmu
        self.start = 0.0
        self.stop = None
        self.terminated = False
        self.last_successful_time = 0.0

    def __getattr__(self, name):  # calls of the same name in both versions
        return getattr(self.fmu, name)

    def setupExperiment(self, tolerance=None, startTime=0.0, stopTime=None):
        self.start, self.stop = startTime, stopTime  # FMI 3.0: arguments of the next call

    def enterInitializationMode(self):
        self.fmu.enterInitializationMode(startTime=self.start, stopTime=self.stop)

    def getReal(self, vr):
        return self.fmu.getFloat64(vr)

    def setReal(self, vr, values):
        self.fmu.setFloat64(vr, values)

    def setInteger(self, vr, values):
        self.fmu.setInt32(vr, values)

    def doStep(self, currentCommunicationPoint, communicationStepSize):
        flags = [fmi3Boolean(), fmi3Boolean(), fmi3Boolean()]
        last = fmi3Float64()
        try:
            self.fmu.fmi3DoStep(
                self.fmu.component,
                currentCommunicationPoint,
                communicationStepSize,
                fmi3Boolean(True),
                *(byref(f) for f in flags),
                byref(last),
            )
        finally:  # FMI 3.0 hands back what FMI 2.0's status inquiries tell
            self.terminated = bool(flags[1].value)
            self.last_successful_time = last.value

    def getBooleanStatus(self, kind):
        assert kind == 3  # fmi2Terminated
        return self.terminated

    def getRealStatus(self, kind):
        assert kind == 2  # fmi2LastSuccessfulTime
        return self.last_successful_time

    def getDerivatives(self, dx, nx):
        self.fmu.getContinuousStateDerivatives(dx, nx)

    def getFMUstate(self):
        return self.fmu.getFMUState()

    def setFMUstate(self, state):
        self.fmu.setFMUState(state)

    def freeFMUstate(self, state):
        self.fmu.freeFMUState(state)

    def serializeFMUstate(self, state):
        return self.fmu.serializeFMUState(state)

    def deSerializeFMUstate(self, blob):
        return self.fmu.deserializeFMUState(blob)


class Instance3(Instance):
    """``test_native_fmu.Instance`` for an FMI 3.0 FMU."""

    def __init__(self, fmu_path, name="instance", unzip=None, interface="CoSimulation"):
        self.md = read_model_description(str(fmu_path))
        self.unzip = unzip or extract(str(fmu_path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.messages: list[tuple[int, str, str]] = []

        def log(env, status, category, message):
            self.messages.append((status, (category or b"").decode(), message.decode()))

        self.me = interface == "ModelExchange"
        info = self.md.modelExchange if self.me else self.md.coSimulation
        fmu = (FMU3Model if self.me else FMU3Slave)(
            guid=self.md.guid,
            unzipDirectory=self.unzip,
            modelIdentifier=info.modelIdentifier,
            instanceName=name,
        )
        fmu.instantiate(loggingOn=True, logMessage=log)
        self._log = fmu.logMessage
        self.fmu = _Fmi2Calls(fmu)
        self.time = 0.0
        self.statuses: list[int] = []


#: an FMI 2.0 message in FMI 3.0's words: the functions, types and state machine of the version
FMI3_WORDS = {
    "fmi2GetReal": "fmi3GetFloat64",
    "fmi2SetReal": "fmi3SetFloat64",
    "fmi2GetInteger": "fmi3GetInt32",
    "fmi2SetInteger": "fmi3SetInt32",
    "fmi2SetupExperiment": "fmi3EnterInitializationMode",
    "fmi2GetFMUstate": "fmi3GetFMUState",
    "fmi2SetFMUstate": "fmi3SetFMUState",
    "fmi2GetDerivatives": "fmi3GetContinuousStateDerivatives",
    "dvKnown": "seed",
    "of type Real": "of type Float64",
    "of type Integer": "of type Int32",
    "FMI 2.0": "FMI 3.0",
}


def in_fmi3_words(message: str) -> str:
    for old, new in FMI3_WORDS.items():
        message = message.replace(old, new)
    return re.sub(r"\bfmi2", "fmi3", message)


# --- the modelDescription -------------------------------------------------------------------------
@pytest.mark.parametrize("kind", [3, "controller 3"])
def test_validate_fmu_reports_no_problems(fmus, kind):
    """fmpy's validation: the FMI 3.0 schema, unique names and value references, one independent
    variable, the ModelStructure's outputs, derivatives and initial unknowns, start values,
    causality/variability combinations, units."""
    assert validate_fmu(str(fmus[kind])) == []


def _by_name(md):
    return {v.name: v for v in md.modelVariables}


@pytest.mark.parametrize("pair", [(2, 3), ("controller 2", "controller 3")])
def test_same_variables_as_the_fmi2_fmu(fmus, pair):
    """Variable by variable: the same name, value reference, causality, variability, initial,
    unit, min, max, start and description, Real as Float64 and Integer as Int32, the derivative
    of the same state; FMI 3.0 adds only the independent variable time (value reference after
    every other). The ModelStructure names the same outputs, derivatives, initial unknowns and
    dependencies, the interfaces the same flags, adjoint derivatives too; the file name differs by
    its _fmi3 suffix only."""
    paths = fmus[pair[0]], fmus[pair[1]]
    md2, md3 = (read_model_description(str(p)) for p in paths)
    assert paths[1].name == paths[0].name.replace(".fmu", "_fmi3.fmu")
    assert (md3.fmiVersion, md2.fmiVersion) == ("3.0", "2.0") and md3.guid != md2.guid
    v2, v3 = _by_name(md2), _by_name(md3)
    assert set(v3) - set(v2) == {"time"} and set(v2) <= set(v3)
    time = v3["time"]
    assert (time.causality, time.variability, time.type, time.unit) == (
        "independent",
        "continuous",
        "Float64",
        "s",
    )
    assert time.valueReference == len(v2)
    types = {"Real": "Float64", "Integer": "Int32"}
    flags = {v.name for v in stability_variables() if v.type == "Boolean"}  # FMI 2.0: Integer 0/1
    keys = ("valueReference", "causality", "variability", "initial", "unit", "min", "max")
    for name, a in v2.items():
        b = v3[name]
        assert b.type == ("Boolean" if name in flags else types[a.type]), name
        for key in (*keys, "start", "description"):
            assert getattr(b, key) == getattr(a, key), (name, key)
        assert (a.derivative and a.derivative.name) == (b.derivative and b.derivative.name)
    for group in ("outputs", "derivatives", "initialUnknowns"):
        pairs = [
            [
                (u.variable.name, u.dependencies and [d.name for d in u.dependencies])
                for u in getattr(md, group)
            ]
            for md in (md2, md3)
        ]
        assert pairs[0] == pairs[1], group
    assert md3.outputs and len(md3.derivatives) == (len(state_names(2)) if pair[0] == 2 else 0)
    roots = [ET.fromstring(zipfile.ZipFile(p).read("modelDescription.xml")) for p in paths]
    for tag in ("ModelExchange", "CoSimulation"):
        a, b = (root.find(tag) for root in roots)
        if a is None:
            assert b is None
            continue
        assert b.get("modelIdentifier") == a.get("modelIdentifier")
        assert a.get("providesDirectionalDerivative") == a.get("canSerializeFMUstate") == "true"
        for flag in (
            "canGetAndSetFMUState",
            "canSerializeFMUState",
            "providesDirectionalDerivatives",
            "providesAdjointDerivatives",
        ):
            assert b.get(flag) == "true", (tag, flag)
    assert md3.coSimulation.canHandleVariableCommunicationStepSize


def test_ships_its_sources_with_a_build_description(fmus):
    """FMI 3.0 lists the sources in sources/buildDescription.xml: exactly the .c files shipped,
    the FMI 3.0 plumbing and none of FMI 2.0's."""
    md = read_model_description(str(fmus[3]))
    (configuration,) = md.buildConfigurations
    (file_set,) = configuration.sourceFileSets
    with zipfile.ZipFile(fmus[3]) as z:
        shipped = {n[len("sources/") :] for n in z.namelist() if n.startswith("sources/")}
    assert set(file_set.sourceFiles) == {n for n in shipped if n.endswith(".c")}
    assert "fmi3Functions.c" in shipped and "fmi2Functions.c" not in shipped
    assert {"fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"} <= shipped


# --- trajectories ---------------------------------------------------------------------------------
@pytest.mark.parametrize("constraint", [1, 2])
def test_co_simulation_trajectory_matches_fmi2(fmus, constraint):
    """The headline case (and the violin bow) to 100 s at 0.01 s through fmpy.simulate_fmu on both
    FMUs: every output to 1e-9 (the same C core steps both: they agree to the last bit)."""
    runs = [
        fmpy.simulate_fmu(
            str(fmus[v]),
            stop_time=100.0,
            output_interval=0.01,
            start_values={"constraint": constraint},
        )
        for v in (2, 3)
    ]
    assert len(runs[0]) == len(runs[1]) == 10001
    for name in runs[0].dtype.names:
        assert np.abs(runs[0][name] - runs[1][name]).max() <= 1e-9 * max(
            1.0, np.abs(runs[0][name]).max()
        ), name
    assert abs(runs[1]["theta[1]"][-1]) > 0.1  # on the limit cycle, not at rest


def test_model_exchange_through_fmpy(fmus):
    """Model Exchange of the FMI 3.0 FMU through fmpy's CVode: the FMI 2.0 FMU's run to 1e-9 with
    the same solver settings, and the co-simulation at rtol 1e-12 (DOP853) to 1e-7 at 100 s."""
    runs = [
        fmpy.simulate_fmu(
            str(fmus[v]),
            fmi_type="ModelExchange",
            solver="CVode",
            relative_tolerance=1e-12,
            stop_time=100.0,
            output_interval=0.1,
        )
        for v in (2, 3)
    ]
    cs = fmpy.simulate_fmu(
        str(fmus[3]), stop_time=100.0, output_interval=0.1, start_values={"rtol": 1e-12}
    )
    for name in STATE_OUTPUTS:
        assert np.abs(runs[1][name] - runs[0][name]).max() < 1e-9, name
        assert abs(runs[1][name][-1] - cs[name][-1]) < 1e-7, name
    assert np.all(np.abs(runs[1]["constraint_residual"]) < 1e-12)


# --- partial derivatives --------------------------------------------------------------------------
def _adjoint(inst, unknowns, knowns, seed):
    return inst.fmu.getAdjointDerivative(
        [inst.vr[u] for u in unknowns], [inst.vr[k] for k in knowns], seed, len(knowns)
    )


@pytest.mark.parametrize("case", EQUILIBRIUM_CASES)
@pytest.mark.parametrize("interface", ["ModelExchange", "CoSimulation"])
def test_directional_and_adjoint_derivatives_equal_the_linearization(fmus, case, interface):
    """At the equilibrium, fmi3GetDirectionalDerivative gives the linearized state space of
    nhfmu.linear.statespace (A, B, C, D) to 1e-8, and fmi3GetAdjointDerivative its rows: w^T [A B]
    for random w, to 1e-8, with a wrong nSensitivity refused."""
    params = EQUILIBRIUM_CASES[case]
    lin = linearization(params)
    q0 = lin.equilibrium.q
    start = _start_values(
        params,
        X_start=float(q0[2]),
        **{"theta_start[1]": float(q0[0]), "theta_start[2]": float(q0[1])},
        **{"omega_start[1]": 0.0, "omega_start[2]": 0.0},
    )
    integers = {k: start.pop(k) for k in ("constraint", "loading")}
    inst = Instance3(fmus[3], interface=interface).initialize(start=start, integers=integers)
    derivatives = [f"der({s})" for s in lin.states]
    blocks = {
        "A": _jacobian(inst, derivatives, lin.states),
        "B": _jacobian(inst, derivatives, lin.inputs),
        "C": _jacobian(inst, lin.outputs, lin.states),
        "D": _jacobian(inst, lin.outputs, lin.inputs),
    }
    for name, got in blocks.items():
        expected = getattr(lin, name)
        assert np.abs(got - expected).max() < 1e-8 * max(1.0, np.abs(expected).max()), name
    assert np.abs(blocks["A"][-2:, :2]).max() > 1.0  # the stiffness: not a zero Jacobian
    w = np.random.default_rng(3).normal(size=len(derivatives))
    knowns = lin.states + lin.inputs
    adjoint = _adjoint(inst, derivatives, knowns, w.tolist())
    expected = w @ np.hstack([lin.A, lin.B])
    assert np.abs(np.array(adjoint) - expected).max() < 1e-8 * np.abs(expected).max()
    inst.call(
        "fmi3GetAdjointDerivative",
        inst.fmu.component,
        *((ctypes.c_uint32 * 1)(inst.vr[derivatives[0]]), 1),
        *((ctypes.c_uint32 * 1)(inst.vr[knowns[0]]), 1),
        *((ctypes.c_double * 1)(1.0), 1),
        *((ctypes.c_double * 2)(), 2),
    )
    assert inst.statuses == [3] and "nSensitivity" in inst.problems()[-1][1]
    inst.close()


def test_adjoint_seed_and_time_are_checked(fmus):
    """A NaN adjoint seed is refused naming the seed and its unknown (fmi3Error), and the
    independent variable time is no known of any partial derivative."""
    inst = Instance3(fmus[3], interface="ModelExchange").initialize()
    inst.call(
        "getAdjointDerivative", [inst.vr["der(omega[1])"]], [inst.vr["theta[1]"]], [math.nan], 1
    )
    inst.call("getDirectionalDerivative", [inst.vr["der(omega[1])"]], [inst.vr["time"]], [1.0])
    assert inst.statuses == [3, 3]
    assert [m for _, m in inst.problems()] == [
        "fmi3GetAdjointDerivative: the seed seed[0] = nan of der(omega[1]) is invalid: "
        "allowed a finite number",
        "fmi3GetDirectionalDerivative: the known time is not a dependency of any unknown",
    ]
    inst.close()


# --- FMU states -----------------------------------------------------------------------------------
def test_get_set_and_serialized_state_continue_bit_identically(fmus):
    """fmi3GetFMUState / fmi3SetFMUState and the serialized state, restored in another instance
    with other parameters: the same 200 variable steps afterwards, bit for bit."""
    inst = Instance3(fmus[3]).initialize()
    inst.step(0.01, 300)
    state = inst.fmu.getFMUstate()
    t_saved = inst.time
    inst.set(F=80.0, **{"torque[1]": 0.1})  # undone by the restore
    first = inst.step(0.013, 200, record=NAMES)
    inst.fmu.setFMUstate(state)
    inst.time = t_saved
    inst.set(F=80.0, **{"torque[1]": 0.1})
    assert inst.step(0.013, 200, record=NAMES) == first
    blob = inst.fmu.serializeFMUstate(state)
    inst.fmu.freeFMUstate(state)
    other = Instance3(fmus[3], "other", unzip=inst.unzip).initialize(start={"rtol": 1e-10})
    other.step(0.01, 5)
    restored = other.fmu.deSerializeFMUstate(blob)
    other.fmu.setFMUstate(restored)
    other.time = t_saved
    other.set(F=80.0, **{"torque[1]": 0.1})
    assert other.step(0.013, 200, record=NAMES) == first and other.get("F") == [80.0]
    other.fmu.freeFMUstate(restored)
    inst.close()
    other.close()


def test_foreign_and_corrupt_states_are_refused(fmus):
    """fmi3DeserializeFMUState refuses (fmi3Error, a message) zeros, a truncated state, a state
    with a flipped byte in its header, the FMI 2.0 FMU's state of the same model and a Model
    Exchange state in Co-Simulation; fmi3SetFMUState refuses a pointer that is no state of this FMU;
    the instance goes on."""
    inst = Instance3(fmus[3]).initialize()
    inst.step(0.01, 10)
    state = inst.fmu.getFMUstate()
    blob = inst.fmu.serializeFMUstate(state)
    fmi2 = Instance(fmus[2]).initialize()
    fmi2.step(0.01, 10)
    fmi2_blob = fmi2.fmu.serializeFMUstate(fmi2.fmu.getFMUstate())
    fmi2.close()
    me = Instance3(fmus[3], "me", unzip=inst.unzip, interface="ModelExchange").initialize()
    me_blob = me.fmu.serializeFMUstate(me.fmu.getFMUstate())
    me.close()
    assert len(fmi2_blob) == len(blob)  # the same layout: only the interface code tells them apart
    flipped = bytearray(blob)
    flipped[4] ^= 1  # the format version
    for bad in (bytes(len(blob)), blob[:-1], bytes(flipped), fmi2_blob, me_blob):
        inst.call("deSerializeFMUstate", bad)
    inst.call("setFMUstate", ctypes.c_void_p(ctypes.addressof(ctypes.create_string_buffer(64))))
    assert inst.statuses == [3] * 6
    messages = [m for _, m in inst.problems()]
    why = [
        "no NHFS magic word",
        "its CRC-32 does not match: corrupted or truncated",
        "its CRC-32 does not match: corrupted or truncated",  # the flip is caught by the checksum
        "another FMI version or interface",
        "another FMI version or interface",
    ]
    assert messages[:5] == [
        f"fmi3DeserializeFMUState: not a serialized state of this FMU and interface ({w})"
        for w in why
    ]
    assert messages[5] == (
        "fmi3SetFMUState: not an FMU state of this FMU (fmi3GetFMUState makes them)"
    )
    inst.fmu.setFMUstate(state)  # its own state still loads
    inst.fmu.freeFMUstate(state)
    inst.time = 0.1
    inst.step(0.01)
    inst.close()


# --- bad input, side by side with FMI 2.0 ---------------------------------------------------------
@pytest.mark.parametrize("scenario", SCENARIOS)
def test_bad_input_is_refused_as_the_fmi2_fmu_refuses_it(fmus, scenario):
    """The scenarios of test_native_fmu (out-of-range and non-finite values, a fixed parameter
    after initialization, refused initializations, a step in the wrong state or with a wrong
    communication point, a failing step) on both versions: the same statuses and the same
    messages, in FMI 3.0's function and type names; fmi3DoStep's terminateSimulation and
    lastSuccessfulTime tell what fmi2Terminated and fmi2LastSuccessfulTime tell."""
    runs = []
    for kind, version in ((Instance, 2), (Instance3, 3)):
        inst = kind(fmus[version])
        SCENARIOS[scenario](inst)
        ended = (bool(inst.fmu.getBooleanStatus(3)), inst.fmu.getRealStatus(2))
        runs.append((inst.statuses, inst.problems(), ended))
        inst.close()
    (statuses2, problems2, ended2), (statuses3, problems3, ended3) = runs
    assert statuses3 == statuses2 and any(s == 3 for s in statuses3)
    assert problems3 == [(s, in_fmi3_words(m)) for s, m in problems2]
    assert ended3 == ended2
    if scenario == "failing step":
        assert ended3 == (True, pytest.approx(0.1))


def test_wrong_state_and_non_finite_times(fmus):
    """fmi3DoStep before initialization, fmi3EnterInitializationMode twice and a NaN startTime or
    step point: fmi3Error with the FMI 2.0 FMU's words; eventModeUsed is refused at
    instantiation (no event mode), as is a wrong instantiationToken."""
    inst = Instance3(fmus[3])
    inst.call("doStep", 0.0, 0.01)
    inst.fmu.start = math.nan
    inst.call("enterInitializationMode")
    inst.fmu.start = 0.0
    inst.call("enterInitializationMode")
    inst.call("enterInitializationMode")
    inst.call("exitInitializationMode")
    inst.call("doStep", math.inf, 0.01)
    assert inst.statuses == [3, 3, 0, 3, 0, 3]
    assert [m for _, m in inst.problems()] == [
        "fmi3DoStep is not allowed now (see the FMI 3.0 state machine)",
        "fmi3EnterInitializationMode: startTime = nan is invalid: allowed a finite number",
        "fmi3EnterInitializationMode is not allowed now (see the FMI 3.0 state machine)",
        "fmi3DoStep: currentCommunicationPoint = inf is invalid: allowed a finite number",
    ]
    inst.close()
    messages = []
    callback = fmi3LogMessageCallback(lambda env, status, category, text: messages.append(text))
    md = inst.md
    fmu = FMU3Slave(
        guid=md.guid, unzipDirectory=inst.unzip, modelIdentifier=md.coSimulation.modelIdentifier
    )
    for token, event_mode in ((md.guid, True), ("{not-this-one}", False)):
        component = fmu.fmi3InstantiateCoSimulation(
            b"x",
            token.encode(),
            None,
            False,
            True,
            event_mode,
            False,
            None,
            0,
            None,
            callback,
            fmi3IntermediateUpdateCallback(),
        )
        assert not component
    assert [m.decode() for m in messages] == [
        "fmi3InstantiateCoSimulation: eventModeUsed = fmi3True is invalid: this FMU has no event "
        "mode (hasEventMode false)",
        "fmi3InstantiateCoSimulation: the instantiationToken {not-this-one} is not this FMU's "
        f"({md.guid})",
    ]


def test_model_exchange_refuses_non_finite_states_as_fmi2(fmus):
    """A NaN continuous state and an overflowing one: the same refusals as FMI 2.0's."""
    runs = []
    for kind, version in ((Instance, 2), (Instance3, 3)):
        inst = kind(fmus[version], interface="ModelExchange").initialize()
        x = (ctypes.c_double * 7)(0.3, math.nan, 0.0, 0.01, 0.01, 0.0, 0.0)
        inst.call("setContinuousStates", x, 7)
        inst.fmu.setContinuousStates((ctypes.c_double * 7)(0.0, 0.0, 0.0, 1e300, 0.01, 0, 0), 7)
        dx = (ctypes.c_double * 7)(*[7.0] * 7)
        inst.call("getDerivatives", dx, 7)
        runs.append((inst.statuses, inst.problems(), list(dx)))
        inst.close()
    assert runs[1][0] == runs[0][0] == [3, 2] and runs[1][2] == [7.0] * 7
    assert runs[1][1] == [(s, in_fmi3_words(m)) for s, m in runs[0][1]]
    assert runs[1][1][0][1] == (
        "fmi3SetContinuousStates: state theta[2] = nan is invalid: allowed a finite number"
    )


def test_time_and_value_counts(fmus):
    """The independent variable time reads the instance's time (the start time before the first
    step) and cannot be set; a Float64 or Int32 call whose nValues differs from its number of
    value references (every variable is a scalar) is refused."""
    inst = Instance3(fmus[3])
    inst.fmu.setupExperiment(startTime=0.25)
    inst.fmu.enterInitializationMode()
    time_vr = inst.vr["time"]
    assert inst.fmu.getFloat64([time_vr]) == [0.25]
    inst.fmu.exitInitializationMode()
    inst.time = 0.25
    inst.step(0.125, 2)
    assert inst.fmu.getFloat64([time_vr, inst.vr["F"]]) == [0.5, inst.get("F")[0]]
    inst.call("setFloat64", [time_vr], [1.0])
    inst.call("getFloat64", [time_vr, inst.vr["F"]], 1)
    inst.call("getInt32", [inst.vr["constraint"]], 2)
    inst.call("getInt32", [time_vr])
    assert inst.statuses == [3, 3, 3, 3]
    assert [m for _, m in inst.problems()] == [
        "fmi3SetFloat64: time is the independent variable: it cannot be set",
        "fmi3GetFloat64: nValues differs from nValueReferences (every variable is a scalar)",
        "fmi3GetInt32: nValues differs from nValueReferences (every variable is a scalar)",
        "fmi3GetInt32: variable time is of type Float64",
    ]
    assert inst.fmu.getInt32([inst.vr["constraint"], inst.vr["loading"]]) == [1, 1]
    inst.close()


# --- the controller in the closed loop ------------------------------------------------------------
def _fmi3_master_loop(column, controller, links, values, stop, h):
    """fmpy's SSP master scheme of nhfmu.fmu.hosting.system.master_loop over FMI 3.0 FMUs: both
    step with the inputs of the connections, then the connections take the outputs."""
    instances = {"column": Instance3(column, "column"), "controller": Instance3(controller, "c")}
    for element, inst in instances.items():
        start = {k.split(".", 1)[1]: v for k, v in values.items() if k.startswith(element + ".")}
        integers = {k: start.pop(k) for k in ("constraint", "loading") if k in start}
        inst.initialize(start=start, integers=integers)
    wire = {(end, connector): 0.0 for _, _, end, connector in links}
    rows = {(start, c): [] for start, c, _, _ in links}
    for _ in range(int(round(stop / h))):
        for element, inst in instances.items():
            inputs = {c: v for (e, c), v in wire.items() if e == element}
            if inputs:
                inst.set(**inputs)
            inst.step(h)
        for start, connector, end, end_connector in links:
            value = instances[start].get(connector)[0]
            rows[start, connector].append(value)
            wire[end, end_connector] = value
    for inst in instances.values():
        inst.close()
    return {c: np.array(v) for (_, c), v in rows.items()}


def test_fmi3_closed_loop_matches_the_fmi2_loop(fmus):
    """The LQR controller FMU and the column FMU, both FMI 3.0, in fmpy's master scheme over 20 s
    at 1.5 F_cr: the FMI 2.0 loop's signals to 1e-9; the controller switched on and acting."""
    design = fmus["design"]
    values = run_parameters(design.params, 0.015)
    links = connections(fmus["controller 2"])
    fmi2 = master_loop(fmus[2], fmus["controller 2"], values, 20.0, 0.01)
    fmi3 = _fmi3_master_loop(fmus[3], fmus["controller 3"], links, values, 20.0, 0.01)
    assert set(fmi3) == set(fmi2) - {"time"}
    for name, signal in fmi3.items():
        assert np.abs(signal - fmi2[name]).max() <= 1e-9 * max(1.0, np.abs(fmi2[name]).max()), name
    assert np.abs(fmi3["torque[1]"]).max() > 1e-4
    assert abs(fmi3["theta[1]"][-1]) < 0.1 * np.abs(fmi3["theta[1]"]).max()  # held, not flutter


# --- the command line -----------------------------------------------------------------------------
def test_command_line_builds_fmi3(tmp_path, capsys):
    assert main(["build", "--native", "--fmi", "3", "--bars", "1", "--out", str(tmp_path)]) == 0
    path = tmp_path / "NonholonomicColumnNative_N1_fmi3.fmu"
    assert capsys.readouterr().out.strip() == str(path)
    assert read_model_description(str(path)).fmiVersion == "3.0"


@pytest.mark.parametrize(
    "options, words",
    [
        (["--native", "--fmi", "4"], "--fmi 4 is invalid: allowed 2 (FMI 2.0) or 3 (FMI 3.0)"),
        (["--native", "--platforms", "mars"], "--platforms mars is invalid: allowed host, all"),
        (["--native", "--platforms", "aarch64-linux"], "FMI 2.0 names no binaries folder"),
        (["--fmi", "3"], "add --native"),
        (["--native", "--platforms", "all"], 'pip install "nhfmu[cross]"'),
    ],
)
def test_command_line_refuses_bad_options_in_one_line(
    tmp_path, capsys, monkeypatch, options, words
):
    """Bad values of --fmi and --platforms, and --platforms all without the cross-compiler: one
    line naming the option (and the extra that brings the cross-compiler)."""
    monkeypatch.setattr(native_build, "cross_compiler_available", lambda: False)
    assert main(["build", *options, "--out", str(tmp_path)]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], lines
    assert not list(tmp_path.glob("*.fmu"))
