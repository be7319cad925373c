"""pythonfmu slave of the NonholonomicDriven FMU: a thin adapter, no physics.

The column of Sec. 6 of the paper with its bar rotations imposed (inputs ``theta_in[i]`` and their
rates ``omega_in[i]``, plus ``F_in``); its free coordinate is the block's X. The variables come
from ``nhfmu.driven.driven_fmu_variables`` (built on ``nhfmu.parameters.PARAMETER_SPECS``), the
stepping is ``nhfmu.driven.DrivenSimulation``. N and the building machine's environment are read
from ``nhfmu_build.json`` in the resources (written by ``nhfmu.fmu_driven_build``).

Inputs follow FMI 2.0 co-simulation: the values set before ``doStep(t, h)`` are those at t; within
the step the motion is the Hermite polynomial through the last ``hold_samples`` input samples.
"""
import json
import os
import pickle
import sys

_HERE = os.path.dirname(os.path.abspath(__file__))


def _read_config(resources):
    for folder in (resources, _HERE):
        if folder:
            path = os.path.join(folder, "nhfmu_build.json")
            if os.path.isfile(path):
                with open(path) as fh:
                    return json.load(fh)
    return {"N": 2}


def _prepare_imports(config):
    """numpy/scipy from the building machine's site-packages in a host Python that lacks them."""
    if tuple(sys.version_info[:2]) != tuple(config.get("python", sys.version_info[:2])):
        return
    try:
        import numpy  # noqa: F401
        import scipy  # noqa: F401
    except ImportError:
        for path in config.get("site_packages", []):
            if path not in sys.path and os.path.isdir(path):
                sys.path.append(path)


_prepare_imports(_read_config(None))

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real  # noqa: E402
from pythonfmu.default_experiment import DefaultExperiment  # noqa: E402
from pythonfmu.enums import Fmi2Status  # noqa: E402

from nhfmu import driven as _drv  # noqa: E402
from nhfmu.parameters import TUNABLE, ParameterError, default_parameters  # noqa: E402
from nhfmu.simulation import SimulationError  # noqa: E402

_CAUSALITY = {"parameter": Fmi2Causality.parameter, "input": Fmi2Causality.input,
              "output": Fmi2Causality.output, "local": Fmi2Causality.local}
_VARIABILITY = {"fixed": Fmi2Variability.fixed, "tunable": Fmi2Variability.tunable,
                "continuous": Fmi2Variability.continuous, "constant": Fmi2Variability.constant}


class NonholonomicDriven(Fmi2Slave):
    author = "nhfmu developers"
    license = "MIT"
    version = "0.1.0"
    description = ("Column of N rigid bars with a non-holonomic end constraint whose bar rotations are "
                   "imposed (inputs): the block X moves by the constraint alone (locomotion, Sec. 6 of "
                   "Cazzolli, Dal Corso & Bigoni); outputs X, Xdot, the reaction p and the actuator torques")

    log_categories = dict(Fmi2Slave.log_categories, logTerminate=(
        "the FMU cannot continue (a failed step): fmi2Terminated becomes true; reset or restore a state"))

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        config = _read_config(self.resources)
        N = self.N = int(config["N"])
        self.modelName = f"NonholonomicDriven_N{N}"
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=100.0, step_size=0.01)
        self._raise_on_error = not config.get("status_layer", False)
        self._info = _drv.driven_fmu_variables(N)
        self._val = [v.start for v in self._info]
        self._vr = {v.name: vr for vr, v in enumerate(self._info)}
        for vr, v in enumerate(self._info):
            cls = Real if v.type == "Real" else Integer
            self.register_variable(cls(v.name, causality=_CAUSALITY[v.causality],
                                       variability=_VARIABILITY[v.variability], description=v.description,
                                       getter=(lambda vr=vr: self._value(vr)),
                                       setter=(lambda value, vr=vr: self._set(vr, value))))
        self._outputs = [vr for vr, v in enumerate(self._info) if v.causality == "output"]
        self._theta_vr = [self._vr[f"theta_in[{i}]"] for i in range(1, N + 1)]
        self._omega_vr = [self._vr[f"omega_in[{i}]"] for i in range(1, N + 1)]
        self._F_vr = self._vr["F_in"]
        self._pending = {}
        self._mode = "instantiated"
        self._sim = None
        self._stale = True
        self._inputs_dirty = True
        self._failed = None
        self._t0 = 0.0

    def _reject(self, msg, status=Fmi2Status.error):
        self.log(msg, status)
        if self._raise_on_error and status >= Fmi2Status.error:
            raise ParameterError("value", msg, "see the FMU log")

    # --- values ------------------------------------------------------------------------------
    def _apply_inputs(self):
        if self._inputs_dirty and self._sim is not None:
            val = self._val
            self._sim.set_inputs([val[vr] for vr in self._theta_vr], [val[vr] for vr in self._omega_vr],
                                 val[self._F_vr])
            self._inputs_dirty = False
            self._stale = True

    def _refresh(self):
        if self._sim is None:
            for vr in self._outputs:
                self._val[vr] = float("nan")
            return
        self._apply_inputs()
        try:
            flat = self._sim.outputs_flat()
        except SimulationError as exc:
            self.log(f"outputs not available: {exc}", Fmi2Status.warning)
            return
        for vr, value in zip(self._outputs, flat):
            self._val[vr] = value
        self._stale = False

    def _value(self, vr):
        if self._info[vr].causality == "output" and (self._stale or self._inputs_dirty):
            self._refresh()
        return self._val[vr]

    def get_real(self, vrs):
        if self._stale or self._inputs_dirty:
            self._refresh()
        return [self._val[vr] for vr in vrs]

    def get_integer(self, vrs):
        return [int(self._val[vr]) for vr in vrs]

    def set_real(self, vrs, values):
        for vr, value in zip(vrs, values):
            self._set(vr, value)

    def set_integer(self, vrs, values):
        for vr, value in zip(vrs, values):
            self._set(vr, value)

    def _set(self, vr, value):
        info = self._info[vr]
        if info.causality == "input":
            if value != value or value in (float("inf"), float("-inf")):
                return self._reject(f"input {info.name} = {value!r} refused: allowed a finite number")
            self._val[vr] = float(value)
            self._inputs_dirty = True
            return
        if info.causality != "parameter":
            return self._reject(f"variable {info.name} is not settable (causality {info.causality})")
        if self._mode == "step" and info.variability != "tunable":
            return self._reject(f"parameter {info.name} is fixed: it cannot change after initialization "
                                f"(tunable: {', '.join(TUNABLE)})")
        try:
            checked = info.spec.check(value, info.name)
        except ParameterError as exc:
            return self._reject(str(exc))
        self._val[vr] = int(value) if info.type == "Integer" else float(value)
        if self._mode == "step":
            self._pending[info.name] = checked
        self._stale = True

    # --- FMI calls ---------------------------------------------------------------------------
    def _build_simulation(self):
        changes = {v.name: self._val[vr] for vr, v in enumerate(self._info)
                   if v.causality == "parameter" and v.base not in _drv.DRIVEN_START}
        params = default_parameters(self.N).replace(changes)
        start = {name: self._val[self._vr[name]] for name in _drv.DRIVEN_START}
        return _drv.DrivenSimulation(params, X0=start["X_start"], t0=self._t0,
                                     hold_samples=start["hold_samples"], substeps=start["substeps"])

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._t0 = float(start_time)

    def enter_initialization_mode(self):
        self._mode = "initialization"

    def exit_initialization_mode(self):
        self._mode = "step"
        try:
            self._sim = self._build_simulation()
        except (ParameterError, SimulationError) as exc:
            self._failed = str(exc)
            self._sim = None
            return self._reject(f"initialization refused: {exc}")
        self._inputs_dirty = True
        self._stale = True
        flat = ", ".join(f"{k} = {v}" for k, v in self._sim.params.flat().items())
        self.log(f"initialized {self.modelName}: {flat}")

    def do_step(self, current_time, step_size):
        sim = self._sim
        if sim is None:
            self.log(f"do_step refused: the instance is not initialized ({self._failed or 'no valid parameters'})",
                     Fmi2Status.discard, "logTerminate")
            return False
        if not (step_size > 0.0 and step_size < float("inf")):
            self.log(f"do_step refused: communication step size {step_size!r} (allowed a finite number > 0)",
                     Fmi2Status.discard)
            return False
        if abs(current_time - sim.time) > 1e-9 * max(1.0, abs(sim.time)):
            self.log(f"do_step refused: current communication point {current_time!r} differs from the "
                     f"FMU's time {sim.time!r}", Fmi2Status.discard)
            return False
        try:
            if self._pending:
                pending, self._pending = self._pending, {}
                try:
                    sim.set_parameters(pending)
                except ParameterError as exc:
                    for name in pending:
                        self._val[self._vr[name]] = sim.params.value(name)
                    self.log(f"do_step refused (fmi2Discard), the previous values stay in effect: {exc}",
                             Fmi2Status.discard)
                    return False
            self._inputs_dirty = True  # record this communication point's inputs as a hold sample
            self._apply_inputs()
            sim.advance(current_time + step_size)
        except (SimulationError, ParameterError) as exc:
            self.log(f"do_step failed (fmi2Discard, terminated): {exc}", Fmi2Status.discard, "logTerminate")
            return False
        self._stale = True
        return True

    # --- FMU state ---------------------------------------------------------------------------
    def _get_fmu_state(self):
        return {"values": list(self._val), "pending": dict(self._pending), "mode": self._mode,
                "failed": self._failed, "dirty": self._inputs_dirty,
                "sim": None if self._sim is None else self._sim.get_state()}

    def _set_fmu_state(self, state):
        self._val = list(state["values"])
        self._pending = dict(state["pending"])
        self._mode = state["mode"]
        self._failed = state["failed"]
        self._inputs_dirty = state["dirty"]
        if state["sim"] is None:
            self._sim = None
        else:
            if self._sim is None:
                self._sim = _drv.DrivenSimulation(state["sim"]["params"])
            self._sim.set_state(state["sim"])
        self._stale = True

    @staticmethod
    def _fmu_state_to_bytes(state):
        return pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)

    @staticmethod
    def _fmu_state_from_bytes(state):
        return pickle.loads(state)
