"""Random sequences of FMI 2.0 or 3.0 calls against the FMUs (hypothesis' stateful testing): a
model of the FMI state machine (FMI 2.0 sec. 4.2.4 for Co-Simulation, 3.2.3 for Model Exchange;
FMI 3.0's, which folds fmi2SetupExperiment into fmi3EnterInitializationMode) drives up to two
interleaved instances of one FMU through every call with valid, invalid and non-finite arguments
and checks each answer:

* the status is one the standard allows for that call in that state (a call the state machine does
  not allow there, an unknown value reference, a value out of its range: fmi2Error), never
  fmi2Fatal, and an fmi2Error or fmi2Discard comes with a log message;
* no NaN or infinity is handed out with fmi2OK (fmi2GetReal, fmi2GetDerivatives, ...);
* a refused call (fmi2Error) changes nothing: at the end, each instance's history of the calls it
  accepted is replayed on a fresh instance, which must answer every call with the same status and
  the very same values, bit for bit.

The calls go to the FMU's binary through ctypes (fmpy's FMU2Slave / FMU2Model, FMU3Slave /
FMU3Model load it and declare the argument types), in this process: ``run`` is meant for a
subprocess (tests/fmu/test_fmi_sequences.py, tests/benchmarks/fuzz_fmi.py), so that a crash fails
a test rather than killing pytest, and every call has a deadline (faulthandler ends the process
with the stack).

    python tests/fmu/fmi_sequences.py <fmu> <CoSimulation|ModelExchange> <examples> <seed>
"""

from __future__ import annotations

import ctypes
import faulthandler
import math
import struct
import sys
from pathlib import Path
from xml.etree import ElementTree

from fmpy import extract, read_model_description
from fmpy.fmi2 import (
    FMU2Model,
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2EventInfo,
)
from fmpy.fmi3 import FMU3Model, FMU3Slave
from hypothesis import HealthCheck, Phase, seed, settings
from hypothesis import strategies as st
from hypothesis.stateful import (
    Bundle,
    RuleBasedStateMachine,
    consumes,
    initialize,
    precondition,
    rule,
    run_state_machine_as_test,
)

OK, WARNING, DISCARD, ERROR, FATAL, PENDING = range(6)
#: seconds a single FMI call may take before the process is ended (a hang)
CALL_DEADLINE = 30.0
#: interleaved instances of the FMU
SLOTS = 2
#: the causalities a variable to set is chosen among
CAUSALITIES = ("input", "parameter", "output", "local", "calculatedParameter")

_libc = ctypes.CDLL(None)
_libc.calloc.restype = ctypes.c_void_p


def same(a, b) -> bool:
    """Bitwise equality of call results (NaN equals NaN of the same bits)."""
    if isinstance(a, float) and isinstance(b, float):
        return struct.pack("<d", a) == struct.pack("<d", b)
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


class Target:
    """An FMU and interface under test: its variables and how to make instances of it."""

    def __init__(self, path: str, interface: str):
        self.md = read_model_description(path)
        self.unzip = extract(path)
        self.fmi3 = self.md.fmiVersion.startswith("3")
        self.me = interface == "ModelExchange"
        info = self.md.modelExchange if self.me else self.md.coSimulation
        if info is None:
            raise SystemExit(f"{path} has no {interface} interface")
        self.model_identifier = info.modelIdentifier
        self.directional = bool(getattr(info, "providesDirectionalDerivative", False))
        if self.fmi3:  # FMI 3.0 names it in the plural, which fmpy does not read
            root = ElementTree.parse(Path(self.unzip) / "modelDescription.xml").getroot()
            element = root.find(interface)
            self.directional = element.get("providesDirectionalDerivatives") == "true"
        # FMI 3.0's independent variable (time) is neither set nor got
        variables = [v for v in self.md.modelVariables if v.causality != "independent"]
        self.variables = {v.valueReference: v for v in variables}
        self.reals = [v.valueReference for v in variables if v.type in ("Real", "Float64")]
        self.integers = [v.valueReference for v in variables if v.type in ("Integer", "Int32")]
        self.nx = len(self.md.derivatives)
        self.state_vrs = [d.variable.derivative.valueReference for d in self.md.derivatives]
        self.derivative_vrs = [d.variable.valueReference for d in self.md.derivatives]
        self.unknown_vr = max(v.valueReference for v in self.md.modelVariables) + 1
        # a variable of the other type (for Real, for Integer calls); None: there is none
        self.other = {False: (self.integers or [None])[0], True: self.reals[0]}

    def bounds(self, vr):
        v = self.variables[vr]
        lo = -math.inf if v.min is None else float(v.min)
        hi = math.inf if v.max is None else float(v.max)
        return lo, hi

    def settable(self, vr, initialized: bool) -> bool:
        """Whether the variable may be set now (FMI 2.0, 4.2.4: inputs and parameters before
        initialization, then inputs and tunable parameters)."""
        v = self.variables[vr]
        if v.causality == "input":
            return True
        if v.causality != "parameter":
            return False
        return not initialized or v.variability == "tunable"


class Fmu:
    """One instance: the raw fmi2 functions on its component and the messages logged during the
    last call (status, text)."""

    def __init__(self, target: Target, name: str):
        self.target = target
        self.fmi3 = target.fmi3
        self.prefix = "fmi3" if target.fmi3 else "fmi2"
        self.messages: list[tuple[int, str]] = []
        if target.fmi3:
            self._instantiate3(name)
            return
        kind = FMU2Model if target.me else FMU2Slave
        self.fmu = kind(
            guid=target.md.guid,
            unzipDirectory=target.unzip,
            modelIdentifier=target.model_identifier,
            instanceName=name,
        )

        def log(env, instance, status, category, message):
            self.messages.append((status, message.decode(errors="replace")))

        self._log = fmi2CallbackLoggerTYPE(log)
        cb = fmi2CallbackFunctions()
        cb.logger = self._log
        cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(_libc.calloc)
        cb.freeMemory = fmi2CallbackFreeMemoryTYPE(_libc.free)
        self._callbacks = cb
        self.dll = self.fmu.dll
        self.fmu.instantiate(callbacks=cb, loggingOn=False)
        self.c = self.fmu.component

    def _instantiate3(self, name: str):
        target = self.target
        kind = FMU3Model if target.me else FMU3Slave
        self.fmu = kind(
            guid=target.md.instantiationToken,
            unzipDirectory=target.unzip,
            modelIdentifier=target.model_identifier,
            instanceName=name,
        )

        def log(env, status, category, message):
            self.messages.append((status, message.decode(errors="replace")))

        self.dll = self.fmu.dll
        self.fmu.instantiate(loggingOn=False, logMessage=log)
        self.c = self.fmu.component

    def call(self, name, *args):
        """(status, messages of that call) of fmi2<name> or fmi3<name>(instance, *args), within
        the deadline."""
        self.messages.clear()
        faulthandler.dump_traceback_later(CALL_DEADLINE, exit=True)
        try:
            status = getattr(self.dll, self.prefix + name)(self.c, *args)
        finally:
            faulthandler.cancel_dump_traceback_later()
        return status, list(self.messages)

    def state_call(self, name, *args):
        """An FMU state function by its FMI 2.0 name (FMI 3.0: fmi3GetFMUState, ...)."""
        if self.fmi3:
            name = name.replace("FMUstate", "FMUState").replace("DeSerialize", "Deserialize")
        return self.call(name, *args)

    def free(self):
        getattr(self.dll, self.prefix + "FreeInstance")(self.c)
        self.c = None


def _reals(n, values=()):
    return (ctypes.c_double * n)(*values)


def _vrs(refs):
    return (ctypes.c_uint * len(refs))(*refs)


# --- the calls: each (status, outputs) on an Fmu; their arguments are plain values, so that a
# --- history of accepted calls can be replayed on another instance ----------------------------
def op_setup(f, start):
    return f.call("SetupExperiment", 0, 0.0, start, 0, 0.0), ()


def op_enter(f, start):
    """FMI 3.0: with the start time (FMI 2.0: fmi2SetupExperiment gave it)."""
    if f.fmi3:
        return f.call("EnterInitializationMode", 0, 0.0, start, 0, 0.0), ()
    return f.call("EnterInitializationMode"), ()


def op_exit(f):
    return f.call("ExitInitializationMode"), ()


def op_terminate(f):
    return f.call("Terminate"), ()


def op_reset(f):
    return f.call("Reset"), ()


def _values(f, n):
    """FMI 3.0's getters and setters take the number of values after them."""
    return (n,) if f.fmi3 else ()


def op_set_real(f, vr, value):
    name = "SetFloat64" if f.fmi3 else "SetReal"
    return f.call(name, _vrs([vr]), 1, _reals(1, [value]), *_values(f, 1)), ()


def op_set_integer(f, vr, value):
    name = "SetInt32" if f.fmi3 else "SetInteger"
    return f.call(name, _vrs([vr]), 1, (ctypes.c_int * 1)(value), *_values(f, 1)), ()


def op_get_real(f, refs):
    out = _reals(len(refs))
    name = "GetFloat64" if f.fmi3 else "GetReal"
    return f.call(name, _vrs(refs), len(refs), out, *_values(f, len(refs))), tuple(out)


def op_get_integer(f, refs):
    out = (ctypes.c_int * len(refs))()
    name = "GetInt32" if f.fmi3 else "GetInteger"
    return f.call(name, _vrs(refs), len(refs), out, *_values(f, len(refs))), tuple(out)


def op_boolean_or_string(f, name, refs):
    boolean = ctypes.c_bool if f.fmi3 else ctypes.c_int
    out = (boolean * max(1, len(refs)))() if "Boolean" in name else (ctypes.c_char_p * 1)()
    return f.call(name, _vrs(refs), len(refs), out, *_values(f, len(refs))), ()


def op_do_step(f, t, h):
    if f.fmi3:  # event handling needed, terminate, early return, last successful time
        flags = [ctypes.c_bool() for _ in range(3)]
        last = ctypes.c_double()
        status = f.call("DoStep", t, h, 1, *map(ctypes.byref, flags), ctypes.byref(last))
        return status, ()
    return f.call("DoStep", t, h, 1), ()


def op_set_time(f, t):
    return f.call("SetTime", t), ()


def op_set_states(f, x):
    return f.call("SetContinuousStates", _reals(len(x), x), len(x)), ()


def op_get_states(f, nx):
    out = _reals(max(nx, 1))
    return f.call("GetContinuousStates", out, nx), tuple(out)[:nx]


def op_derivatives(f, nx):
    out = _reals(max(nx, 1))
    name = "GetContinuousStateDerivatives" if f.fmi3 else "GetDerivatives"
    return f.call(name, out, nx), tuple(out)[:nx]


def op_enter_event(f):
    return f.call("EnterEventMode"), ()


def op_enter_continuous(f):
    return f.call("EnterContinuousTimeMode"), ()


def op_new_discrete_states(f):
    if f.fmi3:  # update needed, terminate, nominals, values changed, next event time defined, it
        flags = [ctypes.c_bool() for _ in range(5)]
        next_time = ctypes.c_double()
        refs = [*map(ctypes.byref, flags), ctypes.byref(next_time)]
        return f.call("UpdateDiscreteStates", *refs), ()
    info = fmi2EventInfo()
    return f.call("NewDiscreteStates", ctypes.byref(info)), ()


def op_completed_step(f):
    flag = ctypes.c_bool if f.fmi3 else ctypes.c_int
    enter, stop = flag(), flag()
    return f.call("CompletedIntegratorStep", 1, ctypes.byref(enter), ctypes.byref(stop)), ()


def op_directional(f, unknown, known, seed_value):
    out = _reals(1)
    status = f.call(
        "GetDirectionalDerivative",
        _vrs([unknown]),
        1,
        _vrs([known]),
        1,
        _reals(1, [seed_value]),
        *_values(f, 1),
        out,
        *_values(f, 1),
    )
    return status, (out[0],)


def op_set_state_bytes(f, data):
    """Deserialize ``data`` and set the state (the replay of fmi2SetFMUstate)."""
    state = ctypes.c_void_p()
    blob = (ctypes.c_ubyte * len(data)).from_buffer_copy(data) if f.fmi3 else data
    status, messages = f.state_call("DeSerializeFMUstate", blob, len(data), ctypes.byref(state))
    if status > WARNING:
        return (status, messages), ()
    result = f.state_call("SetFMUstate", state)
    f.state_call("FreeFMUstate", ctypes.byref(state))
    return result, ()


def serialize(f, state) -> tuple[int, bytes]:
    size = ctypes.c_size_t()
    status, _ = f.state_call("SerializedFMUstateSize", state, ctypes.byref(size))
    if status > WARNING:
        return status, b""
    data = ((ctypes.c_ubyte if f.fmi3 else ctypes.c_char) * size.value)()  # fmi3Byte, fmi2Byte
    status, _ = f.state_call("SerializeFMUstate", state, data, size.value)
    return status, bytes(data)


class Slot:
    """What the model knows of one instance: its FMI state and the calls it accepted."""

    def __init__(self, fmu: Fmu):
        self.fmu = fmu
        self.mode = (
            "instantiated"  # initialization, ready (CS stepping, ME event/continuous), terminated
        )
        self.continuous = False  # ME: Continuous-Time Mode (else Event Mode)
        self.initialized = False  # fmi2ExitInitializationMode succeeded
        self.failed = False  # a step was discarded: the FMU terminated itself
        self.time = 0.0
        self.start = 0.0
        self.history: list[tuple] = []  # (op, args, status, outputs) of every call not refused


class FmiSequences(RuleBasedStateMachine):
    """The state machine; ``target`` is set by ``machine_for``."""

    target: Target
    states = Bundle("states")  # (slot index, FMU state pointer, its serialized bytes)

    def __init__(self):
        super().__init__()
        self.slots: list[Slot | None] = [None] * SLOTS
        self.calls = 0

    # --- checking one call ------------------------------------------------------------------
    def do(self, i, allowed, op, *args, record=None):
        """Run ``op`` on slot i; check its status against ``allowed`` and the rules every call
        obeys; record it in the history unless refused (``record``: whatever the status)."""
        slot = self.slots[i]
        (status, messages), outputs = op(slot.fmu, *args)
        self.calls += 1
        name = f"{op.__name__[3:]}{args!r} in {slot.mode}"
        assert status in allowed, f"{name}: status {status}, allowed {sorted(allowed)}: {messages}"
        assert status != FATAL
        if status in (DISCARD, ERROR):
            assert any(s == status for s, _ in messages), f"{name}: status {status}, no message"
        if status == OK and op in (op_get_real, op_get_states, op_derivatives, op_directional):
            assert all(math.isfinite(v) for v in outputs), f"{name}: OK with {outputs}"
        if status != ERROR or record:
            slot.history.append((op, args, status, outputs))
        return status

    def ready(self, i) -> bool:
        s = self.slots[i]
        return s is not None and s.mode == "ready"

    def value_for(self, vr, data):
        """A value to set: the start value, one inside the bounds, outside them, non-finite."""
        lo, hi = self.target.bounds(vr)
        v = self.target.variables[vr]
        start = float(v.start) if v.start not in (None, "") else 0.0
        choices = [start, start * 1.5 + 0.1, -start - 1.0, math.nan, math.inf, -math.inf, 1e308]
        if math.isfinite(lo) and math.isfinite(hi):
            choices.append(lo + (hi - lo) * data.draw(st.floats(0, 1)))
        return data.draw(st.sampled_from(choices))

    # --- instances --------------------------------------------------------------------------
    @initialize(data=st.data())
    def start(self, data):
        """Both instances, most often initialized (with a few parameters set on the way): the
        random calls then reach every state rather than mostly the first ones."""
        for i in range(SLOTS):
            self.instantiate(i)
            depth = data.draw(st.sampled_from(["instantiated", "initialization", "ready", "ready"]))
            if depth == "instantiated":
                continue
            self.setup_experiment(i, data.draw(st.sampled_from([0.0, 1.5])))
            self.enter_initialization(i)
            for _ in range(data.draw(st.integers(0, 2))):
                self.set_value(i, data)
            if depth == "ready":
                self.exit_initialization(i)
                if self.target.me and data.draw(st.booleans()):
                    self.me_mode(i, "continuous")

    @rule(i=st.integers(0, SLOTS - 1))
    def instantiate(self, i):
        if self.slots[i] is None:
            self.slots[i] = Slot(Fmu(self.target, f"slot{i}"))

    @rule(i=st.integers(0, SLOTS - 1))
    def free(self, i):
        if self.slots[i] is not None:
            self.check_replay(self.slots[i])
            self.slots[i].fmu.free()
            self.slots[i] = None

    # --- the state machine ------------------------------------------------------------------
    @rule(i=st.integers(0, SLOTS - 1), start=st.sampled_from([0.0, 1.5, -2.0, math.nan, math.inf]))
    def setup_experiment(self, i, start):
        s = self.slots[i]
        if s is None:
            return
        if self.target.fmi3:  # no call: fmi3EnterInitializationMode takes the start time
            if s.mode == "instantiated":
                s.start = start
            return
        ok = s.mode == "instantiated" and math.isfinite(start)
        if self.do(i, {OK} if ok else {ERROR}, op_setup, start) == OK:
            s.time = s.start = start

    @rule(i=st.integers(0, SLOTS - 1))
    def enter_initialization(self, i):
        s = self.slots[i]
        if s is None:
            return
        ok = s.mode == "instantiated" and (math.isfinite(s.start) or not self.target.fmi3)
        if self.do(i, {OK} if ok else {ERROR}, op_enter, s.start) == OK:
            s.mode, s.time = "initialization", s.start

    @rule(i=st.integers(0, SLOTS - 1))
    def exit_initialization(self, i):
        s = self.slots[i]
        if s is None:
            return
        if s.mode != "initialization":
            self.do(i, {ERROR}, op_exit)
            return
        # refused (parameters that do not go together): Error, and the instance is not initialized
        status = self.do(i, {OK, ERROR}, op_exit, record=True)
        s.mode, s.continuous, s.initialized = "ready", False, status == OK

    @rule(i=st.integers(0, SLOTS - 1))
    def terminate(self, i):
        s = self.slots[i]
        if s is not None:
            self.do(i, {OK} if s.mode == "ready" else {OK, ERROR}, op_terminate, record=True)
            s.mode = "terminated"

    @rule(i=st.integers(0, SLOTS - 1))
    def reset(self, i):
        s = self.slots[i]
        if s is not None:
            self.do(i, {OK}, op_reset)
            s.mode, s.initialized, s.failed, s.continuous = "instantiated", False, False, False
            s.time = s.start = 0.0

    # --- values -----------------------------------------------------------------------------
    @rule(i=st.integers(0, SLOTS - 1), data=st.data())
    def set_value(self, i, data):
        s = self.slots[i]
        if s is None:
            return
        t = self.target
        integer = bool(t.integers) and data.draw(st.booleans())
        refs = t.integers if integer else t.reals
        # a kind of variable first (the inputs are few among many outputs), then one of them
        kinds = [[r for r in refs if t.variables[r].causality == c] for c in CAUSALITIES]
        wrong = [[t.unknown_vr]] + ([[t.other[integer]]] if t.other[integer] is not None else [])
        vr = data.draw(st.sampled_from(data.draw(st.sampled_from([k for k in kinds if k] + wrong))))
        wrong_type = vr in t.variables and (vr in t.integers) != integer
        value = self.value_for(vr, data) if vr in t.variables else 1.0
        if integer:
            value = int(max(-(2**31), min(2**31 - 1, value))) if math.isfinite(value) else -1
        lo, hi = t.bounds(vr) if vr in t.variables else (0, 0)
        valid = (
            vr in t.variables
            and not wrong_type
            and s.mode != "terminated"
            and t.settable(vr, s.mode == "ready")
            and math.isfinite(value)
            and lo <= value <= hi
        )
        # valid: OK, but for a tunable change a Model Exchange model refuses at once (Error)
        allowed = (
            {OK, ERROR} if valid and t.me and s.mode == "ready" else {OK} if valid else {ERROR}
        )
        self.do(i, allowed, op_set_integer if integer else op_set_real, vr, value)

    @rule(i=st.integers(0, SLOTS - 1), data=st.data())
    def get_values(self, i, data):
        s = self.slots[i]
        if s is None:
            return
        t = self.target
        integer = bool(t.integers) and data.draw(st.booleans())
        refs = t.integers if integer else t.reals
        chosen = data.draw(
            st.one_of(st.just(refs), st.lists(st.sampled_from(refs), max_size=len(refs)))
        )
        bad = data.draw(st.sampled_from([None, None, t.unknown_vr, t.other[integer]]))
        if bad is not None:
            chosen = [*chosen, bad]
        if bad is not None:
            allowed = {ERROR}
        elif s.mode in ("instantiated", "initialization") or not s.initialized:
            allowed = {OK, WARNING}  # provisional outputs of the start values (NaN: a Warning)
        else:  # values that cannot be computed here (a state or inputs too large): a discard
            allowed = {OK, DISCARD}
        self.do(i, allowed, op_get_integer if integer else op_get_real, chosen)

    @rule(
        i=st.integers(0, SLOTS - 1),
        name=st.sampled_from(["GetBoolean", "SetBoolean", "GetString"]),
        n=st.integers(0, 1),
    )
    def boolean_or_string(self, i, name, n):
        if self.slots[i] is not None:  # this FMU has none: only the empty call is fine
            self.do(i, {OK} if n == 0 else {ERROR}, op_boolean_or_string, name, [0] * n)

    # --- Co-Simulation ----------------------------------------------------------------------
    @precondition(lambda self: not self.target.me)
    @rule(
        i=st.integers(0, SLOTS - 1),
        h=st.one_of(
            st.sampled_from([0.01, 0.1, 1.0, 0.0, -0.01, 1e-300, math.nan, math.inf]),
            st.floats(1e-6, 2.0),
        ),
        where=st.sampled_from(["now", "now", "now", "elsewhere", "nan"]),
    )
    def do_step(self, i, h, where):
        s = self.slots[i]
        if s is None:
            return
        t = {"now": s.time, "elsewhere": s.time + 0.5, "nan": math.nan}[where]
        if s.mode != "ready" or where == "nan" or s.failed:
            allowed = {ERROR}
        elif not s.initialized:
            allowed = {DISCARD, ERROR}
        elif not (0 < h < math.inf) or where != "now":
            allowed = {DISCARD, ERROR}  # refused, the instance goes on
        else:
            allowed = {OK, DISCARD}  # Discard: the integrator failed, the FMU terminated
        status = self.do(i, allowed, op_do_step, t, h)
        if status == OK:
            s.time = t + h
        elif status == DISCARD and (not s.initialized or (0 < h < math.inf and where == "now")):
            s.failed = True

    # --- Model Exchange ---------------------------------------------------------------------
    def me_allowed(self, i, when=("event", "continuous")):
        s = self.slots[i]
        mode = "continuous" if s.continuous else "event"
        return {OK} if s.mode == "ready" and s.initialized and mode in when else {ERROR}

    @precondition(lambda self: self.target.me)
    @rule(i=st.integers(0, SLOTS - 1), t=st.sampled_from([0.5, 1.0, 3.0, -1.0, math.nan, math.inf]))
    def set_time(self, i, t):
        if self.slots[i] is not None:
            allowed = self.me_allowed(i)
            self.do(i, allowed if math.isfinite(t) else {ERROR}, op_set_time, t)

    @precondition(lambda self: self.target.me)
    @rule(
        i=st.integers(0, SLOTS - 1),
        x=st.lists(
            st.one_of(st.floats(-3, 3), st.sampled_from([math.nan, math.inf, 1e300])),
            min_size=1,
            max_size=8,
        ),
    )
    def set_states(self, i, x):
        if self.slots[i] is None:
            return
        nx = self.target.nx
        x = (x * nx)[:nx] if len(x) != nx + 1 else x  # now and then a wrong length
        valid = len(x) == nx and all(math.isfinite(v) for v in x)
        allowed = self.me_allowed(i)
        self.do(i, {OK, ERROR} & allowed if valid else {ERROR}, op_set_states, x)

    @precondition(lambda self: self.target.me)
    @rule(i=st.integers(0, SLOTS - 1), which=st.sampled_from(["states", "derivatives"]))
    def get_continuous(self, i, which):
        if self.slots[i] is None:
            return
        allowed = self.me_allowed(i)
        if which == "derivatives" and allowed == {OK}:
            allowed = {OK, DISCARD}  # none at this state (overflow, the skate across its guide)
        self.do(i, allowed, op_get_states if which == "states" else op_derivatives, self.target.nx)

    @precondition(lambda self: self.target.me)
    @rule(
        i=st.integers(0, SLOTS - 1),
        which=st.sampled_from(["event", "continuous", "discrete", "completed"]),
    )
    def me_mode(self, i, which):
        s = self.slots[i]
        if s is None:
            return
        if which == "event":
            if self.do(i, self.me_allowed(i), op_enter_event) == OK:
                s.continuous = False
        elif which == "continuous":
            if self.do(i, self.me_allowed(i, ("event",)), op_enter_continuous) == OK:
                s.continuous = True
        elif which == "discrete":
            self.do(i, self.me_allowed(i, ("event",)), op_new_discrete_states)
        else:
            self.do(i, self.me_allowed(i, ("continuous",)), op_completed_step)

    # --- partial derivatives ----------------------------------------------------------------
    @rule(i=st.integers(0, SLOTS - 1), data=st.data())
    def directional_derivative(self, i, data):
        s = self.slots[i]
        if s is None:
            return
        t = self.target
        unknown = data.draw(st.sampled_from([*t.derivative_vrs, t.unknown_vr] or [t.unknown_vr]))
        known = data.draw(st.sampled_from([*t.state_vrs, t.unknown_vr] or [t.unknown_vr]))
        seed_value = data.draw(st.sampled_from([1.0, -0.5, math.nan]))
        valid = (
            t.directional
            # FMI 2.0, 4.2.4 and 3.2.3: in Initialization Mode, and also terminated
            and (
                s.mode == "initialization" or (s.mode in ("ready", "terminated") and s.initialized)
            )
            and unknown != t.unknown_vr
            and known != t.unknown_vr
            and math.isfinite(seed_value)
        )
        self.do(i, {OK, ERROR} if valid else {ERROR}, op_directional, unknown, known, seed_value)

    # --- FMU states -------------------------------------------------------------------------
    @rule(target=states, i=st.integers(0, SLOTS - 1))
    def get_state(self, i):
        s = self.slots[i]
        if s is None:
            return (None, None, b"")
        state = ctypes.c_void_p()
        (status, messages), _ = s.fmu.state_call("GetFMUstate", ctypes.byref(state)), ()
        assert status == OK, messages
        status, data = serialize(s.fmu, state)
        assert status == OK and data
        # what the model knows of the saved instance goes with the state
        return (i, state, data, (s.mode, s.continuous, s.initialized, s.failed, s.time, s.start))

    @rule(saved=states, i=st.integers(0, SLOTS - 1))
    def set_state(self, saved, i):
        s = self.slots[i]
        if s is None or saved[1] is None or saved[0] != i:
            return  # a state pointer goes back to its own instance; bytes go anywhere
        if self.do(i, {OK}, op_set_state_pointer, saved[1], saved[2]) == OK:
            self.restore_model(s, saved[3])

    @rule(saved=states, i=st.integers(0, SLOTS - 1), data=st.data())
    def deserialize(self, saved, i, data):
        s = self.slots[i]
        if s is None or saved[1] is None:
            return
        blob = saved[2]
        damage = data.draw(st.sampled_from(["none", "flip", "flips", "cut", "empty"]))
        if damage == "flip":
            bit = data.draw(st.integers(0, 8 * len(blob) - 1))
            blob = bytearray(blob)
            blob[bit // 8] ^= 1 << (bit % 8)
            blob = bytes(blob)
        elif damage == "flips":
            blob = bytearray(blob)
            for bit in data.draw(
                st.lists(st.integers(0, 8 * len(blob) - 1), min_size=2, max_size=9, unique=True)
            ):
                blob[bit // 8] ^= 1 << (bit % 8)
            blob = bytes(blob)
        elif damage == "cut":
            blob = blob[: data.draw(st.integers(1, len(blob) - 1))]
        elif damage == "empty":
            blob = b""
        if self.do(i, {OK} if damage == "none" else {ERROR}, op_set_state_bytes, blob) == OK:
            self.restore_model(s, saved[3])

    @rule(saved=consumes(states))
    def free_state(self, saved):
        i, state = saved[0], saved[1]
        if state is not None and self.slots[i] is not None:
            status, messages = self.slots[i].fmu.state_call("FreeFMUstate", ctypes.byref(state))
            assert status == OK, messages

    def restore_model(self, s, model):
        s.mode, s.continuous, s.initialized, s.failed, s.time, s.start = model

    # --- the end: refused calls changed nothing ---------------------------------------------
    def check_replay(self, slot):
        """Replay the calls ``slot`` accepted on a fresh instance: the same statuses and values."""
        fresh = Fmu(self.target, "replay")
        try:
            for op, args, status, outputs in slot.history:
                if op is op_set_state_pointer:
                    op, args = op_set_state_bytes, args[1:]
                (got, messages), values = op(fresh, *args)
                assert got == status, (
                    f"replayed {op.__name__}{args!r}: {got}, not {status}: {messages}"
                )
                assert same(values, outputs), (
                    f"replayed {op.__name__}{args!r}: {values} != {outputs}"
                )
        finally:
            fresh.free()

    def teardown(self):
        for i, slot in enumerate(self.slots):
            if slot is not None:
                self.check_replay(slot)
                slot.fmu.free()
                self.slots[i] = None


def op_set_state_pointer(f, state, data):
    """fmi2SetFMUstate of a state pointer (replayed from the state's bytes, ``data``)."""
    return f.state_call("SetFMUstate", state), ()


def machine_for(path: str, interface: str, examples: int, steps: int = 40, seed_value: int = 0):
    """A state machine class on one FMU, with its hypothesis settings and seed."""
    target = Target(path, interface)
    machine = type("FmiSequencesOf" + target.model_identifier, (FmiSequences,), {"target": target})
    machine = seed(seed_value)(machine)
    machine.TestCase.settings = settings(
        max_examples=examples,
        stateful_step_count=steps,
        deadline=None,
        database=None,
        suppress_health_check=list(HealthCheck),
        phases=[Phase.explicit, Phase.reuse, Phase.generate],  # no shrinking: minutes per failure
    )
    return machine


def run(path: str, interface: str, examples: int, seed_value: int = 0, steps: int = 40) -> int:
    """Run ``examples`` random sequences; the number of FMI calls made (raises on a failure)."""
    machine = machine_for(path, interface, examples, steps, seed_value)
    counted = {"calls": 0, "sequences": 0}
    original = machine.teardown

    def teardown(self):
        counted["calls"] += self.calls
        counted["sequences"] += 1
        original(self)

    machine.teardown = teardown
    run_state_machine_as_test(machine, settings=machine.TestCase.settings, _min_steps=steps // 2)
    return counted["sequences"], counted["calls"]


if __name__ == "__main__":
    fmu, interface, examples, seed_arg = sys.argv[1:5]
    sequences, calls = run(fmu, interface, int(examples), int(seed_arg))
    print(f"{sequences} sequences {calls} FMI calls: no failure")
