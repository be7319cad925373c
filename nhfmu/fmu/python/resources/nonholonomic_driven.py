"""pythonfmu slave of the NonholonomicDriven FMU: a thin adapter over
``nhfmu.fmu.python.slave.ModelSlave`` (the FMI plumbing), no physics.

The column of Sec. 7 of the paper with its bar rotations imposed (inputs ``theta_in[i]`` and their
rates ``omega_in[i]``, plus ``F_in``); its free coordinate is the block's X. The variables come
from ``nhfmu.fmu.variables.driven_fmu_variables`` (built on
``nhfmu.physics.parameters.PARAMETER_SPECS``), the stepping is
``nhfmu.fmu.stepping.driven_stepper.DrivenSimulation``. N and the building machine's environment are
read from ``nhfmu_build.json`` in the resources (written by ``nhfmu.fmu.python.fmus``).

Inputs follow FMI 2.0 co-simulation: the values set before ``doStep(t, h)`` are those at t; within
the step the motion is the Hermite polynomial through the last ``hold_samples`` input samples.
"""

import nhfmu_bootstrap  # first: numpy/scipy for an embedded Python

# the FMU's own copy of nhfmu, under the private name the build gave it (never the host's nhfmu)
_drv = nhfmu_bootstrap.runtime_module(__file__, "fmu.stepping.driven_stepper")
_var = nhfmu_bootstrap.runtime_module(__file__, "fmu.variables")
ModelSlave = nhfmu_bootstrap.runtime_module(__file__, "fmu.python.slave").ModelSlave


class NonholonomicDriven(ModelSlave):
    model = "NonholonomicDriven"
    description, stop_time = nhfmu_bootstrap.runtime_module(__file__, "fmu.descriptions").DRIVEN
    start_specs = _var.DRIVEN_START
    inputs_are_samples = True  # the imposed motion: one hold sample per communication point
    variables = staticmethod(_var.driven_fmu_variables)

    def make_stepper(self, params, t0):
        return _drv.DrivenSimulation(
            params,
            X0=self.current("X_start"),
            t0=t0,
            hold_samples=self.current("hold_samples"),
            substeps=self.current("substeps"),
        )

    def restore_stepper(self, state):
        return _drv.DrivenSimulation(state["params"])

    def feed_inputs(self, sim):
        sim.set_inputs(self.current("theta_in"), self.current("omega_in"), self.current("F_in"))
