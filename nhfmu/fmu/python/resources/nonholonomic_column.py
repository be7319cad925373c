"""pythonfmu slave of the NonholonomicColumn FMU: a thin adapter over
``nhfmu.fmu.python.slave.ModelSlave`` (the FMI plumbing), no physics.

The variables come from ``nhfmu.fmu.variables.fmu_variables`` (itself built on
``nhfmu.physics.parameters.PARAMETER_SPECS``). Stepping is the compiled core
(``nhfmu.fmu.stepping.compiled_stepper.CompiledSimulation``) when the build put one into the
resources and it loads, else the reference ``nhfmu.physics`` through scipy
(``nhfmu.fmu.stepping.reference_stepper.ReferenceSimulation``). The stability outputs come from
the compiled core (``CompiledSimulation.stability_outputs``); with the reference they are 0. The
number of bars N, the core's file and the environment of the building machine are read from
``nhfmu_build.json``, which ``nhfmu.fmu.python.fmus.build_fmu`` puts into the FMU's resources
next to this file, ``nhfmu_bootstrap.py`` and a copy of the ``nhfmu`` package's runtime part.
"""

import os

import nhfmu_bootstrap  # before numpy/scipy: their paths for an embedded Python
from pythonfmu.enums import Fmi2Status

# the FMU's own copy of nhfmu, under the private name the build gave it (never the host's nhfmu)
_compiled = nhfmu_bootstrap.runtime_module(__file__, "fmu.stepping.compiled_stepper")
_reference = nhfmu_bootstrap.runtime_module(__file__, "fmu.stepping.reference_stepper")
_var = nhfmu_bootstrap.runtime_module(__file__, "fmu.variables")
ModelSlave = nhfmu_bootstrap.runtime_module(__file__, "fmu.python.slave").ModelSlave


class NonholonomicColumn(ModelSlave):
    model = "NonholonomicColumn"
    description, stop_time = nhfmu_bootstrap.runtime_module(__file__, "fmu.descriptions").COLUMN
    start_specs = _var.START
    outputs_before_initialization = True
    variables = staticmethod(_var.fmu_variables)
    derived_outputs = tuple(v.name for v in _var.stability_variables())

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.core = None  # the compiled core, None: the reference through scipy
        self._said_no_stability = False
        name = self.build_config.get("core_library")
        if name:
            path = os.path.join(self.resources or "", name)
            try:
                self.core = _compiled.load_core(path, self.N)
            except OSError as exc:
                self.log(
                    f"the compiled core {path} cannot be loaded ({exc}): stepping with "
                    f"{_reference.ENGINE}",
                    Fmi2Status.warning,
                )

    def _stepper(self, params, **kwargs):
        if self.core is None:
            return _reference.ReferenceSimulation(params, log=self.stepper_log, **kwargs)
        return _compiled.CompiledSimulation(self.core, params, log=self.stepper_log, **kwargs)

    def make_stepper(self, params, t0):
        sim = self._stepper(
            params,
            theta0=self.current("theta_start"),
            omega0=self.current("omega_start"),
            X0=self.current("X_start"),
            rtol=self.current("rtol"),
            t0=t0,
        )
        self.feed_inputs(sim)
        return sim

    def restore_stepper(self, state):
        return self._stepper(state.params, rtol=self.current("rtol"))

    def feed_inputs(self, sim):
        sim.set_inputs(self.current("F_in"), self.current("torque"))

    def derived_output_values(self, sim):
        """The stability outputs from the compiled core (cached there); the reference stepper
        has none: 0, said once."""
        if self.core is not None:
            return sim.stability_outputs()
        if not self._said_no_stability:
            self._said_no_stability = True
            self.log(
                f"the stability outputs are not computed: this FMU steps {_reference.ENGINE} "
                "(built without a C compiler) and gives them as 0",
                Fmi2Status.warning,
            )
        return [0.0] * len(self.derived_outputs)
