"""The FMI plumbing of the project's pythonfmu slaves, once and generic (as the Reference FMUs keep
it in fmi2Functions.c): variable registration from a variable list, setters with validation and
logging, initialization, ``do_step`` with its refusals and pending tunables, FMU state, the C status
layer's config. A slave script (``nhfmu/fmu/python/resources/*.py``) is a thin adapter over
``ModelSlave`` naming its model: its variable list, how to build its stepper from the parameters and
how the stepper takes the inputs.

A stepper has ``time``, ``params``, ``engine`` (what steps it, for the log),
``set_parameters(changes)``, ``advance(t_end)``,
``outputs_flat()`` (the outputs in the variable list's order), ``get_state()`` / ``set_state()``;
it raises an ``nhfmu.errors.NhfmuError`` (``REFUSALS``) when it cannot continue, which the slave
turns into a refusal instead of fmi2Fatal.
"""

from __future__ import annotations

import io
import json
import math
import os
import pickle
import sys
import weakref
import zlib

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real
from pythonfmu.default_experiment import DefaultExperiment
from pythonfmu.enums import Fmi2Status

from ...errors import NhfmuError, ParameterError
from ...physics.parameters import TUNABLE, Parameters, default_parameters

#: what a stepper may raise for values it cannot simulate: refused with fmi2Error at initialization,
#: fmi2Discard during a step, a warning (NaN outputs) on getReal; never a Python exception
#: (fmi2Fatal)
REFUSALS = NhfmuError

_CAUSALITY = {
    "parameter": Fmi2Causality.parameter,
    "input": Fmi2Causality.input,
    "output": Fmi2Causality.output,
    "local": Fmi2Causality.local,
}
_VARIABILITY = {
    "fixed": Fmi2Variability.fixed,
    "tunable": Fmi2Variability.tunable,
    "continuous": Fmi2Variability.continuous,
    "constant": Fmi2Variability.constant,
}
#: the start of a serialized FMU state (fmi2SerializeFMUstate): the format's name and version
#: (2: the CRC-32 trailer; 3: the C layer's terminated flag and last successful time)
STATE_MAGIC = b"NHFMU-STATE\x00\x03"
#: the bytes of the trailer of a serialized state: zlib's CRC-32 of all bytes before it
CHECKSUM_SIZE = 4
#: the numpy globals a pickled ndarray or dtype names (numpy 2 and 1)
_NUMPY_GLOBALS = frozenset(
    {
        ("numpy", "dtype"),
        ("numpy", "ndarray"),
        ("numpy._core.numeric", "_frombuffer"),
        ("numpy.core.numeric", "_frombuffer"),
        ("numpy._core.multiarray", "_reconstruct"),
        ("numpy.core.multiarray", "_reconstruct"),
    }
)


def _state_classes() -> dict:
    """(module, qualified name) -> class of what a state contains, from the classes' own modules:
    under the private package name the FMU imports its copy of nhfmu as."""
    from ..stepping import compiled_stepper, driven_stepper, stepper

    classes = (
        stepper.StepperState,
        compiled_stepper.CompiledState,
        driven_stepper.InputHold,
        Parameters,
    )
    return {(c.__module__, c.__qualname__): c for c in classes}


class _StateUnpickler(pickle.Unpickler):
    """Unpickles only the classes an FMU state holds (the Python docs' "Restricting Globals"): a
    crafted state cannot run code in the host."""

    classes: dict = {}

    def find_class(self, module, name):
        cls = self.classes.get((module, name))
        if cls is not None:
            return cls
        if (module, name) in _NUMPY_GLOBALS:
            return super().find_class(module, name)
        raise pickle.UnpicklingError(f"{module}.{name} is not part of an FMU state")


#: the keys of the slave's part of a state
_STATE_KEYS = frozenset({"model", "values", "pending", "mode", "failed", "dirty", "sim"})

#: the folder holding the nhfmu package this module belongs to (the FMU's resources in an FMU)
NHFMU_HOME = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def read_build_config(*folders) -> dict:
    """``nhfmu_build.json`` (N, the building machine's environment, the status layer) from the first
    folder holding one; ``{"N": 2}`` without."""
    for folder in folders:
        if folder:
            path = os.path.join(folder, "nhfmu_build.json")
            if os.path.isfile(path):
                with open(path) as fh:
                    return json.load(fh)
    return {"N": 2}


class ModelSlave(Fmi2Slave):
    """A co-simulation slave over one stepper. An adapter sets ``model``, ``description``,
    ``stop_time``, ``start_specs``, ``variables`` and implements ``make_stepper``,
    ``restore_stepper`` and ``feed_inputs``."""

    author = "nhfmu developers"
    license = "MIT"
    version = "0.1.0"
    log_categories = dict(
        Fmi2Slave.log_categories,
        logTerminate=(
            "the FMU cannot continue (a failed step): fmi2Terminated becomes true; "
            "reset or restore a state"
        ),
    )

    # --- what an adapter names ---------------------------------------------------------------
    model = ""  #: the model identifier is f"{model}_N{N}"
    stop_time = 100.0  #: of the DefaultExperiment (step 0.01 s)
    #: the FMU-only parameters (initial state, solver) by name: not in Parameters
    start_specs: dict = {}
    #: False: the inputs take effect at the next do_step, fed when changed. True: the stepper
    #: records them as a sample at every communication point, and the outputs there follow them at
    #: once.
    inputs_are_samples = False
    #: before initialization, outputs from a provisional stepper of the current values (else NaN)
    outputs_before_initialization = False

    @staticmethod
    def variables(N: int) -> list:
        """The FMU's variables for N bars in value-reference order
        (``nhfmu.fmu.variables.FmuVariable``)."""
        raise NotImplementedError

    def make_stepper(self, params: Parameters, t0: float):
        """The stepper of ``params`` starting at t0 (start values from ``self.current``)."""
        raise NotImplementedError

    def restore_stepper(self, state):
        """A stepper that ``set_state(state)`` can bring to a saved state."""
        raise NotImplementedError

    def feed_inputs(self, sim) -> None:
        """Pass the current input values (``self.current``) to the stepper."""
        raise NotImplementedError

    # --- set-up ------------------------------------------------------------------------------
    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        script = getattr(sys.modules.get(type(self).__module__), "__file__", None)
        config = self.build_config = read_build_config(
            self.resources, script and os.path.dirname(os.path.abspath(script))
        )
        N = self.N = int(config["N"])
        self.modelName = f"{self.model}_N{N}"
        self.default_experiment = DefaultExperiment(
            start_time=0.0, stop_time=self.stop_time, step_size=0.01
        )
        # with the C status layer of the build, a logged Error turns the call's status into
        # fmi2Error; without it the only non-OK status of a setter is the fmi2Fatal of a Python
        # exception
        self._raise_on_error = not config.get("status_layer", False)
        # the variables' getters and setters and the stepper's log reach the slave through a weak
        # reference: no reference cycle, so fmi2FreeInstance frees the instance at once rather
        # than at the interpreter's next full garbage collection
        me = weakref.proxy(self)
        self.stepper_log = lambda msg: me.log(msg)
        self._info = self.variables(N)
        self._val = [v.start for v in self._info]
        self._vr = {v.name: vr for vr, v in enumerate(self._info)}
        # base name -> value reference, or the list of them for per-bar variables
        self._by_base = {}
        for vr, v in enumerate(self._info):
            if v.index is None:
                self._by_base[v.base or v.name] = vr
            else:
                self._by_base.setdefault(v.base, []).append(vr)
            cls = Real if v.type == "Real" else Integer
            self.register_variable(
                cls(
                    v.name,
                    causality=_CAUSALITY[v.causality],
                    variability=_VARIABILITY[v.variability],
                    description=v.description,
                    getter=(lambda vr=vr: me._value(vr)),
                    setter=(lambda value, vr=vr: me._set(vr, value)),
                )
            )
        self._outputs = [vr for vr, v in enumerate(self._info) if v.causality == "output"]
        self._o0, self._o1 = self._outputs[0], self._outputs[-1] + 1
        self._real_vrs = frozenset(vr for vr, v in enumerate(self._info) if v.type == "Real")
        self._integer_vrs = frozenset(vr for vr, v in enumerate(self._info) if v.type == "Integer")
        self._nonfinite = None  # the output value references whose values are not finite
        assert self._outputs == list(range(self._o0, self._o1))  # the outputs are contiguous
        self._pending = {}  # tunable changes waiting for the next do_step
        self._mode = "instantiated"  # -> "initialization" -> "step"
        self._sim = None
        self._stale = True  # the output values are not those of the stepper's communication point
        self._inputs_dirty = True  # input values not yet fed to the stepper
        self._failed = None  # why the instance cannot step (bad parameters at initialization)
        self._t0 = 0.0

    def current(self, base: str):
        """The current value of a variable by name (a list for a per-bar one, by its base name)."""
        vr = self._by_base[base]
        return [self._val[i] for i in vr] if isinstance(vr, list) else self._val[vr]

    # --- messages ----------------------------------------------------------------------------
    def _reject(self, msg, status=Fmi2Status.error):
        self.log(msg, status)
        if self._raise_on_error and status >= Fmi2Status.error:
            raise ParameterError("value", msg, "see the FMU log")

    # --- values --------------------------------------------------------------------------------
    def _outdated(self) -> bool:
        return self._stale or (self.inputs_are_samples and self._inputs_dirty)

    def _apply_inputs(self, always=False):
        if self._sim is not None and (always or self._inputs_dirty):
            self.feed_inputs(self._sim)
            self._inputs_dirty = False
            self._stale = True

    def _value(self, vr):
        if self._info[vr].causality == "output" and self._outdated():
            self._refresh()
        return self._val[vr]

    def _refresh(self):
        sim = self._sim
        if sim is None:
            if not self.outputs_before_initialization:
                self._val[self._o0 : self._o1] = [float("nan")] * (self._o1 - self._o0)
                self._nonfinite = None  # NaN: not available (a warning), not an overflow
                return
            try:
                sim = self._build_stepper()
            except REFUSALS as exc:
                self.log(f"outputs not available: {exc}", Fmi2Status.warning)
                self._val[self._o0 : self._o1] = [float("nan")] * (self._o1 - self._o0)
                self._nonfinite = None  # NaN: not available (a warning), not an overflow
                return
        elif self.inputs_are_samples:
            self._apply_inputs()
        try:
            flat = sim.outputs_flat()
        except REFUSALS as exc:
            self.log(f"outputs not available: {exc}", Fmi2Status.warning)
            return
        self._val[self._o0 : self._o1] = flat
        total = sum(flat)  # finite unless a value is not (or the sum overflows: then look closer)
        if total - total == 0.0:
            self._nonfinite = None
        else:
            self._nonfinite = frozenset(
                self._o0 + i for i, v in enumerate(flat) if not math.isfinite(v)
            )
        # fresh until a value changes (_set): before initialization too, where each output's getter
        # would otherwise build a stepper of its own (pythonfmu's build reads every output's start
        # value: thousands of steppers for N = 1000, minutes)
        self._stale = False

    def _bad_references(self, vrs, function, type_name):
        """The refusal of a call naming a value reference that is no variable of ``type_name``
        (the native FMU's wording)."""
        for vr in vrs:
            if not 0 <= vr < len(self._info):
                return self._reject(f"{function}: no variable has the value reference {vr}")
            if self._info[vr].type != type_name:
                return self._reject(
                    f"{function}: variable {self._info[vr].name} is of type {self._info[vr].type}"
                )

    def _non_finite_outputs(self, vrs):
        """The refusal of getReal of an output that is not a finite number: fmi2Discard, the values
        cannot be computed there (FMI 2.0, 2.1.3), as the native FMUs say."""
        bad = [vr for vr in vrs if vr in self._nonfinite]
        names = ", ".join(f"{self._info[vr].name} = {self._val[vr]!r}" for vr in bad)
        self._reject(
            f"fmi2GetReal: output {names} is not a finite number (the values overflow at time "
            f"{self._sim.time if self._sim is not None else self._t0!r})",
            Fmi2Status.discard,
        )

    def get_real(self, vrs):
        if not self._real_vrs.issuperset(vrs):
            self._bad_references(vrs, "fmi2GetReal", "Real")
            return [float("nan")] * len(vrs)
        if self._outdated():
            self._refresh()
        if self._nonfinite and not self._nonfinite.isdisjoint(vrs):
            self._non_finite_outputs(vrs)
        val = self._val
        return [val[vr] for vr in vrs]

    def get_integer(self, vrs):
        if not self._integer_vrs.issuperset(vrs):
            self._bad_references(vrs, "fmi2GetInteger", "Integer")
            return [0] * len(vrs)
        val = self._val
        return [int(val[vr]) for vr in vrs]

    def set_real(self, vrs, values):
        if not self._real_vrs.issuperset(vrs):
            return self._bad_references(vrs, "fmi2SetReal", "Real")
        for vr, value in zip(vrs, values, strict=False):
            self._set(vr, value)

    def set_integer(self, vrs, values):
        if not self._integer_vrs.issuperset(vrs):
            return self._bad_references(vrs, "fmi2SetInteger", "Integer")
        for vr, value in zip(vrs, values, strict=False):
            self._set(vr, value)

    def get_boolean(self, vrs):
        if vrs:
            self._reject("fmi2GetBoolean: this FMU has no Boolean variables")
        return [False] * len(vrs)

    def get_string(self, vrs):
        if vrs:
            self._reject("fmi2GetString: this FMU has no String variables")
        return [""] * len(vrs)

    def set_boolean(self, vrs, values):
        if vrs:
            self._reject("fmi2SetBoolean: this FMU has no Boolean variables")

    def set_string(self, vrs, values):
        if vrs:
            self._reject("fmi2SetString: this FMU has no String variables")

    def _set(self, vr, value):
        info = self._info[vr]
        if self._mode == "terminated":
            return self._reject(f"{info.name} cannot be set: the FMU is terminated (fmi2Terminate)")
        if info.causality == "input":
            if value != value or value in (float("inf"), float("-inf")):
                return self._reject(
                    f"input {info.name} = {value!r} refused: allowed a finite number"
                )
            self._val[vr] = float(value)
            self._inputs_dirty = True
            return
        if info.causality != "parameter":
            return self._reject(
                f"variable {info.name} is not settable (causality {info.causality})"
            )
        if self._mode == "step" and info.variability != "tunable":
            return self._reject(
                f"parameter {info.name} is fixed: it cannot change after initialization "
                f"(tunable: {', '.join(TUNABLE)})"
            )
        try:
            checked = info.spec.check(value, info.name)
        except ParameterError as exc:
            return self._reject(str(exc))
        self._val[vr] = int(value) if info.type == "Integer" else float(value)
        if self._mode == "step":
            self._pending[info.name] = checked
        else:
            self._sim = None
        self._stale = True

    # --- the stepper of the parameter values ---------------------------------------------------
    def _parameters(self) -> Parameters:
        changes = {
            v.name: self._val[vr]
            for vr, v in enumerate(self._info)
            if v.causality == "parameter" and v.spec is not None and v.base not in self.start_specs
        }
        return default_parameters(self.N).replace(changes)

    def _build_stepper(self):
        return self.make_stepper(self._parameters(), self._t0)

    # --- FMI calls -------------------------------------------------------------------------------
    def _wrong_mode(self, function):
        """The refusal of an FMI call the FMI 2.0 state machine does not allow now."""
        return self._reject(f"{function} is not allowed now (see the FMI 2.0 state machine)")

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        if self._mode != "instantiated":
            return self._wrong_mode("fmi2SetupExperiment")
        for name, value in (("startTime", start_time), ("stopTime", stop_time)):
            if value is not None and not math.isfinite(value):
                return self._reject(
                    f"fmi2SetupExperiment: {name} = {value!r} is invalid: allowed a finite number"
                )
        self._t0 = float(start_time)

    def enter_initialization_mode(self):
        if self._mode != "instantiated":
            return self._wrong_mode("fmi2EnterInitializationMode")
        self._mode = "initialization"

    def exit_initialization_mode(self):
        if self._mode != "initialization":
            return self._wrong_mode("fmi2ExitInitializationMode")
        self._mode = "step"
        try:
            self._sim = self._build_stepper()
        except REFUSALS as exc:
            self._failed = str(exc)
            self._sim = None
            return self._reject(f"initialization refused: {exc}")
        self._inputs_dirty = True
        self._stale = True
        flat = ", ".join(f"{k} = {v}" for k, v in self._sim.params.flat().items())
        starts = ", ".join(
            f"{v.name} = {self._val[vr]}"
            for vr, v in enumerate(self._info)
            if v.causality == "parameter" and v.base in self.start_specs
        )
        self.log(
            f"initialized {self.modelName}: {flat}; {starts} (nhfmu from {NHFMU_HOME}, stepping "
            f"with {self._sim.engine})"
        )

    def terminate(self):
        self._mode = "terminated"

    def do_step(self, current_time, step_size):
        # a refusal with fmi2Error returns True: the C status layer turns the logged Error into
        # the call's status (False is fmi2Discard)
        if self._mode != "step":
            self._wrong_mode("fmi2DoStep")
            return True
        if not math.isfinite(current_time):
            self._reject(
                f"fmi2DoStep: currentCommunicationPoint = {current_time!r} is invalid: allowed a "
                "finite number"
            )
            return True
        sim = self._sim
        if sim is None:
            self.log(
                "do_step refused: the instance is not initialized "
                f"({self._failed or 'no valid parameters'})",
                Fmi2Status.discard,
                "logTerminate",
            )
            return False
        if not (step_size > 0.0 and step_size < float("inf")):
            self.log(
                f"do_step refused: communication step size {step_size!r} "
                "(allowed a finite number > 0)",
                Fmi2Status.discard,
            )
            return False
        if abs(current_time - sim.time) > 1e-9 * max(1.0, abs(sim.time)):
            self.log(
                f"do_step refused: current communication point {current_time!r} differs from the "
                f"FMU's time {sim.time!r}",
                Fmi2Status.discard,
            )
            return False
        try:
            if self._pending:
                pending, self._pending = self._pending, {}
                try:
                    sim.set_parameters(pending)
                except ParameterError as exc:
                    for name in pending:  # back to the values in effect
                        self._val[self._vr[name]] = sim.params.value(name)
                    self.log(
                        f"do_step refused (fmi2Discard), the previous values stay in effect: {exc}",
                        Fmi2Status.discard,
                    )
                    return False
            self._apply_inputs(
                always=self.inputs_are_samples
            )  # a sample at every communication point
            sim.advance(current_time + step_size)
        except REFUSALS as exc:
            self.log(
                f"do_step failed (fmi2Discard, terminated): {exc}",
                Fmi2Status.discard,
                "logTerminate",
            )
            return False
        self._stale = True
        return True

    # --- FMU state: the whole stepper, integrator included ----------------------------------------
    def _get_fmu_state(self):
        return {
            "model": self.modelName,
            "values": list(self._val),
            "pending": dict(self._pending),
            "mode": self._mode,
            "failed": self._failed,
            "dirty": self._inputs_dirty,
            "sim": None if self._sim is None else self._sim.get_state(),
        }

    def _set_fmu_state(self, state):
        if not self._is_state(state):
            return self._reject("fmi2SetFMUstate: not a state of this FMU and interface")
        saved = state["sim"]
        sim = None
        if saved is not None:
            try:
                sim = self._sim if self._sim is not None else self.restore_stepper(saved)
                sim.set_state(saved)
            except REFUSALS as exc:  # nothing changed
                return self._reject(f"fmi2SetFMUstate refused: {exc}")
        self._sim = sim
        self._val = list(state["values"])
        self._pending = dict(state["pending"])
        self._mode = state["mode"]
        self._failed = state["failed"]
        self._inputs_dirty = state["dirty"]
        self._stale = True

    def _is_state(self, state) -> bool:
        """Whether ``state`` is the slave part of a state of this model (any stepping path)."""
        return (
            isinstance(state, dict)
            and state.keys() == _STATE_KEYS
            and state["model"] == self.modelName
            and isinstance(state["values"], list)
            and len(state["values"]) == len(self._info)
            and isinstance(state["pending"], dict)
            and state["mode"] in ("instantiated", "initialization", "step", "terminated")
        )

    @staticmethod
    def _fmu_state_to_bytes(state, terminated: bool, last_successful_time: float) -> bytes:
        """The bytes of fmi2SerializeFMUstate: the slave's ``state`` with the C layer's flags (the
        FMU terminated, its last successful time; resources/fmu_shim.c), which it restores from
        them as from a state in memory."""
        payload = {
            "slave": state,
            "terminated": bool(terminated),
            "last_successful_time": float(last_successful_time),
        }
        data = STATE_MAGIC + pickle.dumps(payload, protocol=pickle.HIGHEST_PROTOCOL)
        return data + zlib.crc32(data).to_bytes(CHECKSUM_SIZE, "little")

    def _fmu_state_from_bytes(self, data):
        """[the slave's state, terminated, last successful time] of ``_fmu_state_to_bytes``'s
        bytes: a header, a pickle of only the classes a state holds (``_StateUnpickler``), the
        CRC-32 of both; anything else (a flipped bit, a cut) is refused with fmi2Error (None)."""
        why = None
        if not isinstance(data, bytes) or not data.startswith(STATE_MAGIC):
            why = f"no {STATE_MAGIC[:-2].decode()} header of version {STATE_MAGIC[-1]}"
        elif len(data) < len(STATE_MAGIC) + CHECKSUM_SIZE or zlib.crc32(
            data[:-CHECKSUM_SIZE]
        ) != int.from_bytes(data[-CHECKSUM_SIZE:], "little"):
            why = "its CRC-32 does not match: corrupted or truncated"
        else:
            if not _StateUnpickler.classes:
                _StateUnpickler.classes = _state_classes()
            try:
                pickled = io.BytesIO(data[len(STATE_MAGIC) : -CHECKSUM_SIZE])
                payload = _StateUnpickler(pickled).load()
            except Exception as exc:  # noqa: BLE001 - any malformed pickle is a refusal
                why = f"{type(exc).__name__}: {exc}"
            else:
                if (
                    isinstance(payload, dict)
                    and payload.keys() == {"slave", "terminated", "last_successful_time"}
                    and isinstance(payload["terminated"], bool)
                    and isinstance(payload["last_successful_time"], float)
                    and self._is_state(payload["slave"])
                ):
                    return [payload[k] for k in ("slave", "terminated", "last_successful_time")]
                why = f"not a state of {self.modelName}"
        self._reject(
            f"fmi2DeSerializeFMUstate: not a serialized state of this FMU and interface ({why})"
        )
        return None


__all__ = ["ModelSlave", "read_build_config", "NHFMU_HOME", "REFUSALS"]
