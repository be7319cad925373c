"""The column FMU's stepper without a compiled core (``nhfmu.fmu.stepping.reference_stepper``):
the library's reference integration itself, stepped over communication points.

One advance over a span is ``nhfmu.physics.dynamics.integrate`` over it (the same scipy DOP853 on
the same right-hand side at the same tolerances): bit for bit, with the same accepted and rejected
steps. Landing on communication points keeps it within the integration bound of the tight
reference; its states continue bit for bit; a start too large is refused in the words of the
compiled core. (Against the compiled core: tests/fmu/test_compiled_stepper.py.)"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from nhfmu.errors import SimulationError
from nhfmu.fmu.core.integrator import ATOL_RATIO
from nhfmu.fmu.stepping.reference_stepper import EVALUATIONS_PER_STEP, ReferenceSimulation
from nhfmu.physics.dynamics import initial_state, integrate, ledger_derivative
from nhfmu.physics.model import Column
from nhfmu.physics.parameters import default_parameters

from .. import tolerances

RTOL = 1e-8


@pytest.mark.parametrize("constraint", ["skate", "violin"])
def test_one_advance_is_the_reference_integration_bit_for_bit(constraint):
    """From a fast start to 10 s in one advance: the state of ``integrate`` at the same rtol and
    atol, and the steps of scipy's solve_ivp, rejected ones too (its evaluations: 2 to start, 12
    per attempt)."""
    params = default_parameters(2, constraint=constraint, ce=0.4, F=80.0)
    omega0 = [2.0, -2.0]
    sim = ReferenceSimulation(params, omega0=omega0, rtol=RTOL)
    sim.advance(10.0)
    y0 = initial_state(params, omega0=omega0)
    reference = integrate(params, 10.0, y0, rtol=RTOL, atol=ATOL_RATIO * RTOL, t_eval=[10.0])
    expected = np.concatenate([reference.y[-1], [reference.E_diss[-1], reference.W_in[-1]]])
    assert sim.state_vector() == expected.tolist()
    column = Column(params)
    sol = solve_ivp(
        lambda t, z: ledger_derivative(column, z),
        (0.0, 10.0),
        np.concatenate([y0, [0.0, 0.0]]),
        method="DOP853",
        rtol=RTOL,
        atol=ATOL_RATIO * RTOL,
    )
    accepted = len(sol.t) - 1
    rejected = (sol.nfev - 2) // EVALUATIONS_PER_STEP - accepted
    assert sim.counters == (accepted, rejected, 0) and accepted > 50 and rejected > 10


def test_communication_points_keep_it_within_the_integration_bound(reference_100):
    """100 s of the headline case at steps of 0.1 and 1 s (the integrator lands on each): within
    the error model's bound at 100 s of the limit cycle (period ~3.6 s) of the tight reference."""
    for code, name in ((1, "skate"), (2, "violin")):
        for dt in (0.1, 1.0):
            sim = ReferenceSimulation(default_parameters(2, constraint=name), rtol=RTOL)
            for i in range(1, int(round(100 / dt)) + 1):
                sim.advance(i * dt)
            end = np.array(sim.state_vector()[:5])
            bound = tolerances.integration(np.abs(reference_100[code]).max(), RTOL, 100.0, 3.6)
            assert np.abs(end - reference_100[code]).max() <= bound, (name, dt)


@pytest.mark.parametrize("constraint", ["skate", "violin"])
def test_huge_start_raises_simulation_error(constraint):
    p = default_parameters(2, constraint=constraint)
    with pytest.raises(SimulationError, match="non-finite derivative at the start"):
        ReferenceSimulation(p, omega0=[1e160, 0.0])
    with pytest.raises(SimulationError, match="non-finite derivative at the start"):
        ReferenceSimulation(p, omega0=[1e300, 0.0])
    with pytest.raises(SimulationError, match="non-finite initial state"):
        ReferenceSimulation(p, theta0=[float("inf"), 0.0])
    sim = ReferenceSimulation(p)
    sim.advance(0.1)
    with pytest.raises(SimulationError):  # a restart at an absurd input: refused, no Python error
        sim.set_inputs(1e300, [1e300, -1e300])
        sim.advance(0.2)


def test_state_restore_is_bit_identical_and_carries_rtol():
    sim = ReferenceSimulation(default_parameters(2), rtol=1e-6)
    sim.advance(3.0)
    snap = sim.get_state()
    sim.set_inputs(0.5, [0.1, 0.0])
    for k in range(1, 46):
        sim.advance(3.0 + 0.1 * k)
    a = sim.state_vector(), sim.counters
    other = ReferenceSimulation(default_parameters(2), rtol=1e-10)
    for restored in (sim, other):
        restored.set_state(snap)
        restored.set_inputs(0.5, [0.1, 0.0])
        for k in range(1, 46):
            restored.advance(3.0 + 0.1 * k)
        assert (restored.state_vector(), restored.counters) == a
    assert (other.rtol, other.atol) == (1e-6, 1e-8)


def test_restarts_are_logged_and_counted():
    lines = []
    params = default_parameters(2)
    sim = ReferenceSimulation(params, log=lines.append)
    sim.advance(1.0)
    sim.set_inputs(0.0, [0.0, 0.0])  # no change: no restart
    sim.set_parameters({"F": 75.0})
    sim.set_inputs(0.5, [0.0, 0.1])
    assert sim.counters[2] == 2
    assert lines == [
        f"integrator restarted at t = 1 s (tunable parameters changed: F = {params.F:g} -> 75)",
        "integrator restarted at t = 1 s (inputs changed from F_in = 0, torque = [0.0, 0.0] to "
        "F_in = 0.5, torque = [0.0, 0.1])",
    ]
