"""The FMI calls that move a pythonfmu slave through its modes: fmi2SetupExperiment,
fmi2EnterInitializationMode, fmi2ExitInitializationMode (the stepper built from the values set),
fmi2DoStep (its refusals, the pending tunables, the inputs, the stepper's advance) and
fmi2Terminate. A part of ``nhfmu.fmu.python.slave.ModelSlave``."""

from __future__ import annotations

import math
import os

from pythonfmu.enums import Fmi2Status

from ...errors import NhfmuError, ParameterError

#: what a stepper may raise for values it cannot simulate: refused with fmi2Error at initialization,
#: fmi2Discard during a step, a warning (NaN outputs) on getReal; never a Python exception
#: (fmi2Fatal)
REFUSALS = NhfmuError

#: the folder holding the nhfmu package this module belongs to (the FMU's resources in an FMU)
NHFMU_HOME = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


class Lifecycle:
    """The mode changes and steps of a slave (see the module docstring)."""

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


__all__ = ["NHFMU_HOME", "REFUSALS", "Lifecycle"]
