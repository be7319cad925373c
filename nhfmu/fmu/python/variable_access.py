"""The variables of the project's pythonfmu slaves: their registration with pythonfmu from a
variable list, getters and setters with the native FMUs' refusals (a value reference of another
type, a non-finite input, a fixed parameter after initialization), the outputs taken from the
stepper once per communication point. A part of ``nhfmu.fmu.python.slave.ModelSlave``, which
holds the stepper (``_sim``), the mode and the adapter's names this part reads."""

from __future__ import annotations

import math
import weakref

from pythonfmu import Fmi2Causality, Fmi2Variability, Integer, Real
from pythonfmu.enums import Fmi2Status

from ...errors import ParameterError
from ...physics.parameters import TUNABLE
from .lifecycle import REFUSALS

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
    "discrete": Fmi2Variability.discrete,
    "constant": Fmi2Variability.constant,
}


def _fmi2_type(v) -> str:
    """The FMI 2.0 type of ``v``: a Boolean flag is an Integer 0/1 there."""
    return "Integer" if v.type == "Boolean" else v.type


class VariableAccess:
    """The variables of a slave (see the module docstring): ``_register_variables`` in the
    slave's ``__init__``, then pythonfmu's and the C layer's get/set calls."""

    def _register_variables(self, N: int) -> None:
        """The variables of ``self.variables(N)`` registered with pythonfmu, their values at their
        start values; the getters and setters reach the slave through a weak reference (no
        reference cycle: fmi2FreeInstance frees the instance at once)."""
        me = weakref.proxy(self)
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
        derived = set(self.derived_outputs)
        self._outputs = [
            vr
            for vr, v in enumerate(self._info)
            if v.causality == "output" and v.name not in derived
        ]
        self._o0, self._o1 = self._outputs[0], self._outputs[-1] + 1
        self._derived = frozenset(vr for vr, v in enumerate(self._info) if v.name in derived)
        if self._derived:
            self._d0, self._d1 = min(self._derived), max(self._derived) + 1
            assert len(self._derived) == self._d1 - self._d0  # contiguous
            self._val[self._d0 : self._d1] = [0.0] * len(self._derived)  # until initialized
        self._real_vrs = frozenset(vr for vr, v in enumerate(self._info) if v.type == "Real")
        self._integer_vrs = frozenset(
            vr for vr, v in enumerate(self._info) if _fmi2_type(v) == "Integer"
        )
        self._nonfinite = None  # the output value references whose values are not finite
        assert self._outputs == list(range(self._o0, self._o1))  # the outputs are contiguous
        self._stale = True  # the output values are not those of the stepper's communication point
        self._inputs_dirty = True  # input values not yet fed to the stepper

    def _reject(self, msg, status=Fmi2Status.error):
        self.log(msg, status)
        if self._raise_on_error and status >= Fmi2Status.error:
            raise ParameterError("value", msg, "see the FMU log")

    def current(self, base: str):
        """The current value of a variable by name (a list for a per-bar one, by its base name)."""
        vr = self._by_base[base]
        return [self._val[i] for i in vr] if isinstance(vr, list) else self._val[vr]

    # --- values --------------------------------------------------------------------------------
    def _outdated(self) -> bool:
        return self._stale or (self.inputs_are_samples and self._inputs_dirty)

    def _apply_inputs(self, always=False):
        if self._sim is not None and (always or self._inputs_dirty):
            self.feed_inputs(self._sim)
            self._inputs_dirty = False
            self._stale = True

    def _value(self, vr):
        if vr in self._derived:
            self._refresh_derived()
        elif self._info[vr].causality == "output" and self._outdated():
            self._refresh()
        return self._val[vr]

    def _refresh_derived(self):
        """The derived outputs of the stepper in effect (before initialization: their start, 0)."""
        if self._sim is None:
            return
        try:
            self._val[self._d0 : self._d1] = self.derived_output_values(self._sim)
        except REFUSALS as exc:
            self.log(f"outputs not available: {exc}", Fmi2Status.warning)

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
            if _fmi2_type(self._info[vr]) != type_name:
                return self._reject(
                    f"{function}: variable {self._info[vr].name} is of type "
                    f"{_fmi2_type(self._info[vr])}"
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
        if not self._derived.isdisjoint(vrs):
            self._refresh_derived()
        if self._nonfinite and not self._nonfinite.isdisjoint(vrs):
            self._non_finite_outputs(vrs)
        val = self._val
        return [val[vr] for vr in vrs]

    def get_integer(self, vrs):
        if not self._integer_vrs.issuperset(vrs):
            self._bad_references(vrs, "fmi2GetInteger", "Integer")
            return [0] * len(vrs)
        if not self._derived.isdisjoint(vrs):
            self._refresh_derived()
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


__all__ = ["VariableAccess"]
