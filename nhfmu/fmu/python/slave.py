"""The FMI plumbing of the project's pythonfmu slaves, once and generic (as the Reference FMUs keep
it in fmi2Functions.c): ``ModelSlave``, the class a slave script
(``nhfmu/fmu/python/resources/*.py``) adapts by naming its model: its variable list, how to build
its stepper from the parameters and how the stepper takes the inputs. Its parts: the variables
(registration from the variable list, getters and setters with validation and logging:
``nhfmu.fmu.python.variable_access``), the FMI calls through the modes (initialization,
``do_step`` with its refusals and pending tunables: ``nhfmu.fmu.python.lifecycle``), the FMU
state and its bytes (``nhfmu.fmu.python.fmu_state``), the C status layer's config
(``read_build_config``).

A stepper has ``time``, ``params``, ``engine`` (what steps it, for the log),
``set_parameters(changes)``, ``advance(t_end)``,
``outputs_flat()`` (the outputs in the variable list's order), ``get_state()`` / ``set_state()``;
it raises an ``nhfmu.errors.NhfmuError`` (``nhfmu.fmu.python.lifecycle.REFUSALS``) when it cannot
continue, which the slave turns into a refusal instead of fmi2Fatal.
"""

from __future__ import annotations

import json
import os
import sys
import weakref

from pythonfmu import Fmi2Slave
from pythonfmu.default_experiment import DefaultExperiment

from ...physics.parameters import Parameters, default_parameters
from .fmu_state import is_slave_state, state_from_bytes, state_to_bytes
from .lifecycle import REFUSALS, Lifecycle
from .variable_access import VariableAccess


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


class ModelSlave(VariableAccess, Lifecycle, Fmi2Slave):
    """A co-simulation slave over one stepper. An adapter sets ``model``, ``description``,
    ``stop_time``, ``start_specs``, ``variables`` and implements ``make_stepper``,
    ``restore_stepper`` and ``feed_inputs``. Its variables: ``VariableAccess``; its FMI calls:
    ``Lifecycle``; its state's bytes: ``nhfmu.fmu.python.fmu_state``."""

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
    #: the outputs (names, contiguous) not among the stepper's ``outputs_flat()``: computed from
    #: the stepper in effect by ``derived_output_values`` when one is read (0 before
    #: initialization)
    derived_outputs: tuple[str, ...] = ()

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

    def derived_output_values(self, sim) -> list:
        """The values of ``derived_outputs`` from the stepper ``sim``."""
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
        # the stepper's log reaches the slave through a weak reference (as the variables'
        # getters and setters do): no reference cycle, so fmi2FreeInstance frees the instance at
        # once rather than at the interpreter's next full garbage collection
        me = weakref.proxy(self)
        self.stepper_log = lambda msg: me.log(msg)
        self._register_variables(N)
        self._pending = {}  # tunable changes waiting for the next do_step
        self._mode = "instantiated"  # -> "initialization" -> "step"
        self._sim = None
        self._failed = None  # why the instance cannot step (bad parameters at initialization)
        self._t0 = 0.0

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
        return is_slave_state(state, self.modelName, len(self._info))

    @staticmethod
    def _fmu_state_to_bytes(state, terminated: bool, last_successful_time: float) -> bytes:
        """The bytes of fmi2SerializeFMUstate: the slave's ``state`` with the C layer's flags (the
        FMU terminated, its last successful time; resources/fmu_shim.c), which it restores from
        them as from a state in memory."""
        return state_to_bytes(state, terminated, last_successful_time)

    def _fmu_state_from_bytes(self, data):
        """[the slave's state, terminated, last successful time] of ``_fmu_state_to_bytes``'s
        bytes; anything else (a flipped bit, a cut, a crafted pickle) is refused with fmi2Error
        (None)."""
        restored, why = state_from_bytes(data, self.modelName, len(self._info))
        if restored is None:
            self._reject(
                "fmi2DeSerializeFMUstate: not a serialized state of this FMU and interface "
                f"({why})"
            )
        return restored


__all__ = ["ModelSlave", "read_build_config"]
