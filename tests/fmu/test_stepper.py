"""The column FMU's stepper (nhfmu.fmu.stepping.stepper) and its generated right-hand side
(nhfmu.fmu.stepping.codegen) against the library's model and a tight reference integration."""

import math

import numpy as np
import pytest

from nhfmu.errors import NonFiniteStateError, SimulationError, SingularConstraintError
from nhfmu.fmu.stepping.codegen import FastColumn, compile_core
from nhfmu.fmu.stepping.stepper import Simulation
from nhfmu.fmu.variables import OUTPUTS
from nhfmu.physics.model import Column
from nhfmu.physics.parameters import default_parameters


@pytest.mark.parametrize("N", [1, 2, 3, 4])
@pytest.mark.parametrize("constraint", ["skate", "violin"])
@pytest.mark.parametrize("loading", ["dead", "spring"])
@pytest.mark.parametrize("beta0", [0.0, 0.3])
@pytest.mark.parametrize("inputs", [None, "random"])
@pytest.mark.parametrize("rotary", [False, True], ids=["point-masses", "rotary-inertia"])
def test_generated_core_matches_column(N, constraint, loading, beta0, inputs, rotary):
    """The FMU's right-hand side (generated code) against nhfmu.physics.model.Column:
    derivatives, the dissipated and input powers, p, the tip, the energies, with every damping
    source on; point masses, and bars with rotary inertias J[i] (of the order of a bar's
    m l^2 / 12 = 0.01 and up: the last bar's adds to I_rL)."""
    rng = np.random.default_rng([N, len(constraint), len(loading), int(10 * beta0), inputs is None])
    p = default_parameters(
        N,
        constraint=constraint,
        beta0=beta0,
        ce=0.7,
        ci=1.1,
        ctL=0.4,
        crL=0.2,
        MX=0.5,
        loading=loading,
        K=30.0,
        Delta=0.1,
    )
    if rotary:
        p = p.replace(J=[0.01 * (i + 1) for i in range(N)])
    column = Column(p)
    core = compile_core(FastColumn(column))
    rel = 1e-11
    for _ in range(3):
        y = rng.normal(size=2 * N + 1) * 0.5
        Q = None if inputs is None else column.generalized_input(rng.normal(), rng.normal(size=N))
        Ql = None if Q is None else Q.tolist()
        z = list(y) + [0.0, 0.0]
        ref = column.state_derivative(y, Q)
        obs = column.observe(y, Q)
        scale = np.abs(ref).max()
        d = core(z, Ql, False)
        assert np.abs(np.array(d[: 2 * N + 1]) - ref).max() <= rel * scale
        assert d[-2] == pytest.approx(obs["dissipation"], rel=rel)
        assert obs["dissipation"] > 0.0
        if Q is None:
            assert d[-1] == 0.0
        else:
            assert d[-1] == pytest.approx(Q @ obs["qdot"], rel=rel)
        o = core(z, Ql, True)
        for key in ("p", "xL", "yL", "E_kin", "E_pot"):
            assert o[key] == pytest.approx(obs[key], rel=rel), key
        assert o["Xdot"] == pytest.approx(obs["qdot"][-1], rel=rel)
        assert o["dissipation"] == d[-2] and o["power_in"] == d[-1]
        assert o["constraint_residual"] < 1e-14
        flat = core(z, Ql, 2)
        expected = []
        for base, _, _, per_bar in OUTPUTS:
            expected += list(o[base]) if per_bar else [o[base]]
        assert flat == expected


def test_generated_core_of_a_hundred_bars_compiles_and_matches_column():
    """The sums of thousands of terms (the kinetic energy's N (N + 1) / 2) are flat: Python's
    compiler refused the nested chain a + b + ... at N = 100 (RecursionError)."""
    N = 100
    column = Column(default_parameters(N, ce=0.7, ci=1.1))
    core = compile_core(FastColumn(column))
    y = np.random.default_rng(N).normal(size=2 * N + 1) * 0.1
    z = list(y) + [0.0, 0.0]
    ref = column.state_derivative(y)
    assert (
        np.abs(np.array(core(z, None, False)[: 2 * N + 1]) - ref).max() < 1e-9 * np.abs(ref).max()
    )
    assert core(z, None, True)["E_kin"] == pytest.approx(column.observe(y)["E_kin"], rel=1e-12)


def test_generated_core_tells_overflow_from_a_singular_constraint():
    for constraint in ("skate", "violin"):
        core = compile_core(FastColumn(Column(default_parameters(2, constraint=constraint))))
        if constraint == "skate":  # a_X = cos(theta_N + beta0) (the violin's a_X is constant)
            with pytest.raises(NonFiniteStateError, match=r"non-finite state \(overflow\)"):
                core([0.0, math.nan, 0.0, 0.01, 0.01, 0.0, 0.0], None, False)
        with pytest.raises(NonFiniteStateError, match=r"non-finite state \(overflow\)"):
            core([math.nan, 0.1, 0.0, 0.01, 0.01, 0.0, 0.0], None, True)  # a_X finite, Xdot = nan
    core = compile_core(FastColumn(Column(default_parameters(2))))
    with pytest.raises(SingularConstraintError, match="a_X = "):
        core([0.0, math.pi / 2, 0.0, 0.01, 0.01, 0.0, 0.0], None, False)


@pytest.mark.parametrize("constraint", ["skate", "violin"])
def test_huge_start_raises_simulation_error(constraint):
    p = default_parameters(2, constraint=constraint)
    with pytest.raises(SimulationError, match="non-finite derivative at the start"):
        Simulation(p, omega0=[1e160, 0.0])
    with pytest.raises(SimulationError, match="non-finite derivative at the start"):
        Simulation(p, omega0=[1e300, 0.0])
    with pytest.raises(SimulationError):
        Simulation(p, theta0=[1e300, 1e300])
    sim = Simulation(p)
    sim.advance(0.1)
    with pytest.raises(
        SimulationError
    ):  # a restart at an absurd input: refused, not a Python error
        sim.set_inputs(1e300, [1e300, -1e300])
        sim.advance(0.2)


def test_stepper_accuracy_and_step_independence(reference_100):
    for code, name in ((1, "skate"), (2, "violin")):
        ends = []
        for dt in (0.001, 0.01, 0.1):
            sim = Simulation(default_parameters(2, constraint=name))
            for i in range(1, int(round(100 / dt)) + 1):
                sim.advance(i * dt)
            ends.append(sim.state_vector()[:5])
        for e in ends:
            assert np.abs(e - reference_100[code]).max() < 1e-5
        assert (
            np.abs(ends[0] - ends[2]).max() < 1e-12
        )  # free-running integrator: only sampling differs


def test_stepper_state_restore_is_bit_identical():
    sim = Simulation(default_parameters(2))
    sim.advance(3.0)
    snap = sim.get_state()
    sim.set_inputs(0.5, [0.1, 0.0])
    sim.advance(7.5)
    a = sim.state_vector()
    sim.set_state(snap)
    sim.set_inputs(0.5, [0.1, 0.0])
    sim.advance(7.5)
    assert np.array_equal(a, sim.state_vector())
