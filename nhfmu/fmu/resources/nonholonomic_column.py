"""pythonfmu slave of the NonholonomicColumn FMU: a thin adapter over ``nhfmu.fmu.slave.ModelSlave``
(the FMI plumbing), no physics.

The variables come from ``nhfmu.fmu.variables.fmu_variables`` (itself built on
``nhfmu.physics.parameters.PARAMETER_SPECS``); stepping is ``nhfmu.fmu.stepper.Simulation``. The
number of bars N and the environment of the building machine are read from ``nhfmu_build.json``,
which ``nhfmu.fmu.build.build_fmu`` puts into the FMU's resources next to this file,
``nhfmu_bootstrap.py`` and a copy of the ``nhfmu`` package's runtime part.
"""

import nhfmu_bootstrap  # noqa: F401  (first: numpy/scipy for an embedded Python)

from nhfmu.fmu import stepper as _sim  # noqa: E402
from nhfmu.fmu import variables as _var
from nhfmu.fmu.slave import ModelSlave  # noqa: E402


class NonholonomicColumn(ModelSlave):
    model = "NonholonomicColumn"
    description = (
        "Column of N rigid bars with a non-holonomic end constraint (skate or violin bow) "
        "under a dead or spring load: Cazzolli, Dal Corso & Bigoni, flutter from conservative loads"
    )
    stop_time = 200.0
    start_specs = _var.START
    outputs_before_initialization = True
    variables = staticmethod(_var.fmu_variables)

    def make_stepper(self, params, t0):
        sim = _sim.Simulation(
            params,
            theta0=self.current("theta_start"),
            omega0=self.current("omega_start"),
            X0=self.current("X_start"),
            rtol=self.current("rtol"),
            t0=t0,
            log=self.log,
        )
        self.feed_inputs(sim)
        return sim

    def restore_stepper(self, state):
        return _sim.Simulation(state.params, rtol=self.current("rtol"), log=self.log)

    def feed_inputs(self, sim):
        sim.set_inputs(self.current("F_in"), self.current("torque"))
