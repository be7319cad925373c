"""pythonfmu slave of the NonholonomicColumn FMU: a thin adapter, no physics.

The variables come from ``nhfmu.simulation.fmu_variables`` (itself built on
``nhfmu.parameters.PARAMETER_SPECS``); stepping is ``nhfmu.simulation.Simulation``. The number of
bars N and the environment of the building machine are read from ``nhfmu_build.json``, which
``nhfmu.fmu_build.build_fmu`` puts into the FMU's resources next to this file and a copy of
the ``nhfmu`` package.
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
    """Make numpy/scipy importable in a host whose Python lacks them (an embedded interpreter of a
    C tool uses the base installation): fall back to the building machine's site-packages."""
    if tuple(sys.version_info[:2]) != tuple(config.get("python", sys.version_info[:2])):
        return
    try:
        import numpy  # noqa: F401
        import scipy  # noqa: F401
    except ImportError:
        for path in config.get("site_packages", []):
            if path not in sys.path and os.path.isdir(path):
                sys.path.append(path)


_CONFIG = _read_config(None)
_prepare_imports(_CONFIG)

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real  # noqa: E402
from pythonfmu.enums import Fmi2Status  # noqa: E402
from pythonfmu.default_experiment import DefaultExperiment  # noqa: E402

from nhfmu import simulation as _sim  # noqa: E402
from nhfmu.parameters import TUNABLE, ParameterError, Parameters, default_parameters  # noqa: E402

_CAUSALITY = {"parameter": Fmi2Causality.parameter, "input": Fmi2Causality.input,
              "output": Fmi2Causality.output, "local": Fmi2Causality.local}
_VARIABILITY = {"fixed": Fmi2Variability.fixed, "tunable": Fmi2Variability.tunable,
                "continuous": Fmi2Variability.continuous, "constant": Fmi2Variability.constant}


class NonholonomicColumn(Fmi2Slave):
    author = "nhfmu developers"
    license = "MIT"
    version = "0.1.0"
    description = ("Column of N rigid bars with a non-holonomic end constraint (skate or violin bow) "
                   "under a dead or spring load: Cazzolli, Dal Corso & Bigoni, flutter from conservative loads")

    log_categories = dict(Fmi2Slave.log_categories, logTerminate=(
        "the FMU cannot continue (a failed step): fmi2Terminated becomes true; reset or restore a state"))

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        config = _read_config(self.resources)
        N = self.N = int(config["N"])
        self.modelName = f"NonholonomicColumn_N{N}"
        self.default_experiment = DefaultExperiment(start_time=0.0, stop_time=200.0, step_size=0.01)
        # with the C status layer of the build, a logged Error turns the call's status into fmi2Error;
        # without it the only non-OK status of a setter is the fmi2Fatal of a Python exception
        self._raise_on_error = not config.get("status_layer", False)
        self._info = _sim.fmu_variables(N)
        self._val = [v.start for v in self._info]
        self._vr = {v.name: vr for vr, v in enumerate(self._info)}
        for vr, v in enumerate(self._info):
            cls = Real if v.type == "Real" else Integer
            var = cls(v.name, causality=_CAUSALITY[v.causality], variability=_VARIABILITY[v.variability],
                      description=v.description, getter=(lambda vr=vr: self._value(vr)),
                      setter=(lambda value, vr=vr: self._set(vr, value)))
            self.register_variable(var)
        self._inputs = [vr for vr, v in enumerate(self._info) if v.causality == "input"]
        self._outputs = [vr for vr, v in enumerate(self._info) if v.causality == "output"]
        self._o0, self._o1 = self._outputs[0], self._outputs[-1] + 1  # outputs are contiguous
        self._i0, self._i1 = self._inputs[0], self._inputs[-1] + 1  # and so are the inputs
        assert self._outputs == list(range(self._o0, self._o1)) and self._inputs == list(range(self._i0, self._i1))
        self._applied_inputs = [0.0] * len(self._inputs)
        self._pending = {}  # tunable changes waiting for the next do_step
        self._mode = "instantiated"  # -> "initialization" -> "step"
        self._sim = None
        self._stale = True
        self._failed = None  # why the instance cannot step (bad parameters at initialization)

    # --- messages ----------------------------------------------------------------------
    def _reject(self, msg, status=Fmi2Status.error):
        self.log(msg, status)
        if self._raise_on_error and status >= Fmi2Status.error:
            raise ParameterError("value", msg, "see the FMU log")

    # --- values --------------------------------------------------------------------------
    def _value(self, vr):
        if self._stale and self._info[vr].causality == "output":
            self._refresh()
        return self._val[vr]

    def _refresh(self):
        sim = self._sim
        if sim is None:
            try:
                sim = self._build_simulation()
            except (ParameterError, _sim.SimulationError) as exc:
                self.log(f"outputs not available: {exc}", Fmi2Status.warning)
                for vr in self._outputs:
                    self._val[vr] = float("nan")
                return
        try:
            flat = sim.outputs_flat()
        except _sim.SimulationError as exc:
            self.log(f"outputs not available: {exc}", Fmi2Status.warning)
            return
        self._val[self._o0:self._o1] = flat
        if self._sim is not None:
            self._stale = False

    def get_real(self, vrs):
        if self._stale:
            self._refresh()
        val = self._val
        return [val[vr] for vr in vrs]

    def get_integer(self, vrs):
        val = self._val
        return [int(val[vr]) for vr in vrs]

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
        else:
            self._sim = None
        self._stale = True

    # --- building the simulation from the parameter values ------------------------------
    def _parameters(self) -> Parameters:
        changes = {}
        for vr, v in enumerate(self._info):
            if v.causality == "parameter" and v.spec is not None and v.base not in _sim.START:
                changes[v.name] = self._val[vr]
        return default_parameters(self.N).replace(changes)

    def _start(self, base):
        N = self.N
        if base == "X_start" or base == "rtol":
            return self._val[self._vr[base]]
        return [self._val[self._vr[f"{base}[{i}]"]] for i in range(1, N + 1)]

    def _build_simulation(self):
        params = self._parameters()
        sim = _sim.Simulation(params, theta0=self._start("theta_start"), omega0=self._start("omega_start"),
                              X0=self._start("X_start"), rtol=self._start("rtol"), t0=getattr(self, "_t0", 0.0),
                              log=lambda msg: self.log(msg))
        torque = [self._val[vr] for vr in self._inputs[1:]]
        sim.set_inputs(self._val[self._inputs[0]], torque)
        return sim

    # --- FMI calls ---------------------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self._t0 = float(start_time)

    def enter_initialization_mode(self):
        self._mode = "initialization"

    def exit_initialization_mode(self):
        self._mode = "step"
        try:
            self._sim = self._build_simulation()
        except (ParameterError, _sim.SimulationError) as exc:
            self._failed = str(exc)
            self._sim = None
            return self._reject(f"initialization refused: {exc}")
        self._applied_inputs = self._val[self._i0:self._i1]
        self._stale = True
        p = self._sim.params
        flat = ", ".join(f"{k} = {v}" for k, v in p.flat().items())
        starts = ", ".join(f"{v.name} = {self._val[vr]}" for vr, v in enumerate(self._info)
                           if v.base in _sim.START)
        here = os.path.dirname(os.path.dirname(os.path.abspath(_sim.__file__)))
        self.log(f"initialized {self.modelName}: {flat}; {starts} (nhfmu from {here})")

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
                    for name in pending:  # back to the values in effect
                        self._val[self._vr[name]] = sim.params.value(name)
                    self.log(f"do_step refused (fmi2Discard), the previous values stay in effect: {exc}",
                             Fmi2Status.discard)
                    return False
            inputs = self._val[self._i0:self._i1]
            if inputs != self._applied_inputs:
                sim.set_inputs(inputs[0], inputs[1:])
                self._applied_inputs = inputs
            sim.advance(current_time + step_size)
        except _sim.SimulationError as exc:
            self.log(f"do_step failed (fmi2Discard, terminated): {exc}", Fmi2Status.discard, "logTerminate")
            return False
        self._stale = True
        return True

    # --- FMU state: the whole simulation, integrator included --------------------------------
    def _get_fmu_state(self):
        return {"values": list(self._val), "pending": dict(self._pending), "mode": self._mode,
                "applied": list(self._applied_inputs), "failed": self._failed,
                "sim": None if self._sim is None else self._sim.get_state(),
                "sim_params": None if self._sim is None else self._sim.params}

    def _set_fmu_state(self, state):
        self._val = list(state["values"])
        self._pending = dict(state["pending"])
        self._mode = state["mode"]
        self._applied_inputs = list(state["applied"])
        self._failed = state["failed"]
        if state["sim"] is None:
            self._sim = None
        else:
            if self._sim is None:
                self._sim = self._build_simulation_from(state["sim_params"])
            self._sim.set_state(state["sim"])
        self._stale = True

    def _build_simulation_from(self, params):
        return _sim.Simulation(params, rtol=self._start("rtol"), log=lambda msg: self.log(msg))

    @staticmethod
    def _fmu_state_to_bytes(state):
        return pickle.dumps(state, protocol=pickle.HIGHEST_PROTOCOL)

    @staticmethod
    def _fmu_state_from_bytes(state):
        return pickle.loads(state)
