"""Directional (and FMI 3.0 adjoint) derivatives in Initialization Mode (issue 25): the native
column and the controller answer them there (FMI 2.0, 3.2.3 and 4.2.4; FMI 3.0's state
machine), equal to those after exitInitializationMode at the same values, and the declared
``dependencies`` of the InitialUnknowns are checked against them: every non-zero partial
derivative with respect to an input is declared (equivalently: every undeclared one is zero) and
every declared input dependency is non-zero somewhere; a parameter whose change in
Initialization Mode changes an InitialUnknown is declared. The Outputs' declared dependencies of
the controller are checked the same way (the column's: test_native_fmu)."""

from __future__ import annotations

import math

import fmpy
import numpy as np
import pytest
from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.fmi3 import FMU3Model, FMU3Slave

from nhfmu.fmu.native.builder import build_controller_fmu
from nhfmu.linear.control import lqr_design

#: a point away from every symmetry (states, inputs) and a second parameter set
POINTS = {
    "headline": {
        "theta_start[1]": 0.03,
        "theta_start[2]": -0.02,
        "omega_start[1]": 0.05,
        "omega_start[2]": -0.04,
        "X_start": 0.01,
        "F_in": 1.5,
        "torque[1]": 0.2,
        "torque[2]": -0.1,
    },
    "violin-misaligned-spring": {
        "theta_start[1]": -0.04,
        "theta_start[2]": 0.06,
        "omega_start[1]": 0.02,
        "omega_start[2]": 0.07,
        "X_start": 0.02,
        "F_in": -0.5,
        "torque[1]": 0.1,
        "torque[2]": 0.3,
        "beta0": 0.1,
        "Delta": 0.5,
        "ce": 0.3,
        "ctL": 0.2,
        "crL": 0.1,
        "constraint": 2,
        "loading": 2,
    },
}


class Opened:
    """An instance of ``fmu`` (``interface``: "CoSimulation" or "ModelExchange") with the values
    ``settings`` set, in Initialization Mode."""

    def __init__(self, fmu, interface, settings, name="init"):
        self.md = fmpy.read_model_description(str(fmu))
        self.fmi3 = self.md.fmiVersion.startswith("3")
        self.var = {v.name: v for v in self.md.modelVariables}
        self.vr = {n: v.valueReference for n, v in self.var.items()}
        me = interface == "ModelExchange"
        info = self.md.modelExchange if me else self.md.coSimulation
        kind = {(False, False): FMU2Slave, (False, True): FMU2Model}
        kind.update({(True, False): FMU3Slave, (True, True): FMU3Model})
        self.fmu = kind[self.fmi3, me](
            guid=self.md.guid,
            unzipDirectory=fmpy.extract(str(fmu)),
            modelIdentifier=info.modelIdentifier,
            instanceName=name,
        )
        self.fmu.instantiate()
        if not self.fmi3:
            self.fmu.setupExperiment(startTime=0.0)
        for key, value in settings.items():
            if self.var[key].type in ("Integer", "Int32"):
                setter = self.fmu.setInt32 if self.fmi3 else self.fmu.setInteger
                setter([self.vr[key]], [int(value)])
            else:
                setter = self.fmu.setFloat64 if self.fmi3 else self.fmu.setReal
                setter([self.vr[key]], [float(value)])
        self.fmu.enterInitializationMode()

    def get(self, names):
        """The values of ``names``, each read by its type (the stability flags are Integer in
        FMI 2.0, Boolean in FMI 3.0)."""
        if self.fmi3:
            getters = {"Float64": self.fmu.getFloat64, "Boolean": self.fmu.getBoolean}
        else:
            getters = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger}
        return np.array([float(getters[self.var[n].type]([self.vr[n]])[0]) for n in names])

    def jacobian(self, unknowns, knowns):
        rows = [self.vr[u] for u in unknowns]
        return np.array(
            [self.fmu.getDirectionalDerivative(rows, [self.vr[k]], [1.0]) for k in knowns]
        ).T

    def adjoint(self, unknowns, knowns):
        """The Jacobian's rows from fmi3GetAdjointDerivative, one seeded unknown at a time."""
        cols = [self.vr[k] for k in knowns]
        return np.array(
            [self.fmu.getAdjointDerivative([self.vr[u]], cols, [1.0], len(cols)) for u in unknowns]
        )

    def close(self):
        self.fmu.terminate()
        self.fmu.freeInstance()


def _initial_unknowns(md):
    """{InitialUnknown name: the names it is declared to depend on} (FMI 2.0 indices or FMI 3.0
    value references, as fmpy reads them)."""
    return {u.variable.name: [v.name for v in u.dependencies] for u in md.initialUnknowns}


def _column_knowns(md):
    states = [d.variable.derivative.name for d in md.derivatives]
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    return states, inputs


@pytest.fixture(scope="module")
def fmus(native_builds, tmp_path_factory):
    folder = tmp_path_factory.mktemp("controller_fmi3")
    return {
        "column": native_builds[2],
        "column-fmi3": native_builds[3],
        "controller": native_builds["controller"],
        "controller-fmi3": build_controller_fmu(lqr_design(), folder, fmi=3),
    }


def _settings(fmu_name, point):
    if fmu_name.startswith("controller"):
        # the column's state at a point off the equilibrium, with the loop switched on at once
        return {"theta[1]": 0.03, "theta[2]": -0.02, "omega[1]": 0.05, "omega[2]": -0.04}
    return POINTS[point]


def _real_outputs(md):
    """The outputs a directional derivative has (FMI 2.0, 3.2.3: of Real variables; the discrete
    flags have none)."""
    return [u.variable.name for u in md.outputs if u.variable.type in ("Real", "Float64")]


def _unknowns_and_knowns(inst):
    if inst.md.derivatives:
        states, inputs = _column_knowns(inst.md)
        unknowns = _real_outputs(inst.md) + [d.variable.name for d in inst.md.derivatives]
        return unknowns, states + inputs
    inputs = [v.name for v in inst.md.modelVariables if v.causality == "input"]
    return _real_outputs(inst.md), inputs


@pytest.mark.parametrize("point", POINTS)
@pytest.mark.parametrize("interface", ["CoSimulation", "ModelExchange"])
@pytest.mark.parametrize("fmu_name", ["column", "column-fmi3", "controller", "controller-fmi3"])
def test_initialization_jacobian_equals_the_one_after_initialization(
    fmus, fmu_name, interface, point
):
    """In Initialization Mode fmiXGetDirectionalDerivative (and fmi3GetAdjointDerivative) give
    bit for bit the Jacobian of every output and state derivative with respect to every state
    and input that they give right after exitInitializationMode at the same values (the same
    runtime is made from the same values: no rounding may differ); it is not trivially zero."""
    if fmu_name.startswith("controller") and (interface == "ModelExchange" or point != "headline"):
        pytest.skip("the controller is Co-Simulation only, with one design")
    inst = Opened(fmus[fmu_name], interface, _settings(fmu_name, point))
    unknowns, knowns = _unknowns_and_knowns(inst)
    during = inst.jacobian(unknowns, knowns)
    adjoint_during = inst.adjoint(unknowns, knowns) if inst.fmi3 else during
    inst.fmu.exitInitializationMode()
    after = inst.jacobian(unknowns, knowns)
    adjoint_after = inst.adjoint(unknowns, knowns) if inst.fmi3 else after
    inst.close()
    assert np.all(np.isfinite(during)) and np.abs(during).max() > 0.1
    np.testing.assert_array_equal(during, after)
    np.testing.assert_array_equal(adjoint_during, adjoint_after)
    # the adjoint is the transpose of the directional derivatives (sums of one product: exact)
    np.testing.assert_array_equal(adjoint_during, during)


@pytest.mark.parametrize("fmu_name", ["column", "column-fmi3", "controller", "controller-fmi3"])
def test_initial_unknowns_declare_their_true_dependencies(fmus, fmu_name):
    """The InitialUnknowns' dependencies, against the FMU itself in Initialization Mode: the
    inputs' partial derivatives (directional derivatives) are non-zero exactly where declared,
    over the points; a small change of any parameter that changes an InitialUnknown is declared
    (a change of an undeclared one leaves it bit for bit as it was)."""
    points = ["headline"] if fmu_name.startswith("controller") else list(POINTS)
    md = fmpy.read_model_description(str(fmus[fmu_name]))
    declared = _initial_unknowns(md)
    unknowns = list(declared)
    assert unknowns and all(u.dependencies is not None for u in md.initialUnknowns)
    inputs = [v.name for v in md.modelVariables if v.causality == "input"]
    parameters = [v.name for v in md.modelVariables if v.causality == "parameter"]
    nonzero = np.zeros((len(unknowns), len(inputs)), dtype=bool)
    for point in points:
        settings = _settings(fmu_name, point)
        inst = Opened(fmus[fmu_name], "CoSimulation", settings)
        real = [u for u in unknowns if inst.var[u].type in ("Real", "Float64")]
        J = np.zeros((len(unknowns), len(inputs)))  # the discrete flags: no derivative, no input
        J[[unknowns.index(u) for u in real]] = inst.jacobian(real, inputs)
        base = inst.get(unknowns)
        inst.close()
        nonzero |= J != 0.0
        for i, u in enumerate(unknowns):
            for k, x in enumerate(inputs):
                assert J[i, k] == 0.0 or x in declared[u], (point, u, x, J[i, k])
        for name in parameters:
            v = inst.var[name]
            if v.type in ("Integer", "Int32"):
                continue  # the choices: checked by the points' other constraint and loading
            value = settings.get(name, float(v.start))
            changed = value * (1 + 1e-3) + 1e-3
            if v.max is not None and changed > float(v.max):
                changed = value * (1 - 1e-3) - 1e-3
            probe = Opened(fmus[fmu_name], "CoSimulation", {**settings, name: changed})
            moved = probe.get(unknowns)
            probe.close()
            for i, u in enumerate(unknowns):
                same = moved[i] == base[i] or (math.isnan(moved[i]) and math.isnan(base[i]))
                assert same or name in declared[u], (point, name, u, base[i], moved[i])
    for i, u in enumerate(unknowns):
        for k, x in enumerate(inputs):
            assert nonzero[i, k] == (x in declared[u]), (u, x)


@pytest.mark.parametrize("fmu_name", ["controller", "controller-fmi3"])
def test_controller_outputs_declare_their_jacobian_pattern(fmus, fmu_name):
    """The controller's Outputs: d u / d x is non-zero exactly on the declared inputs."""
    inst = Opened(fmus[fmu_name], "CoSimulation", _settings(fmu_name, "headline"))
    inst.fmu.exitInitializationMode()
    outputs = [u.variable.name for u in inst.md.outputs]
    inputs = [v.name for v in inst.md.modelVariables if v.causality == "input"]
    J = inst.jacobian(outputs, inputs)
    declared = {u.variable.name: [v.name for v in u.dependencies] for u in inst.md.outputs}
    inst.close()
    for i, u in enumerate(outputs):
        assert [x for k, x in enumerate(inputs) if J[i, k] != 0.0] == declared[u]


@pytest.mark.parametrize("fmu_name", ["column", "column-fmi3"])
def test_values_the_initialization_would_refuse_are_refused_with_the_reason(fmus, fmu_name, capsys):
    """In Initialization Mode a combination exitInitializationMode would refuse (d[1] > l[1]) is
    refused by the derivatives too, with an error naming why (no derivative of an invalid
    column); the instance lives on, and a valid value set next gives them."""
    inst = Opened(fmus[fmu_name], "CoSimulation", {**POINTS["headline"], "d[1]": 0.75})
    unknowns, knowns = _unknowns_and_knowns(inst)
    with pytest.raises(Exception, match="failed with status 3"):
        inst.jacobian(unknowns[:1], knowns[:1])
    log = capsys.readouterr().out
    assert "GetDirectionalDerivative: the values set are refused: " in log and "d[1]" in log
    (inst.fmu.setFloat64 if inst.fmi3 else inst.fmu.setReal)([inst.vr["d[1]"]], [0.25])
    assert np.isfinite(inst.jacobian(unknowns, knowns)).all()
    inst.close()
