"""The driven column of Sec. 7 (nhfmu.driven): its Lagrange rows against the free column's, the
free motion replayed (same reaction, no actuator torque), X from the constraint whatever the
column's masses, the input hold, and the driven FMU's modelDescription."""

import math

import numpy as np
import pytest

from nhfmu.fmu.driven_stepper import DrivenSimulation, InputHold
from nhfmu.physics.driven import DrivenColumn
from nhfmu.physics.dynamics import integrate
from nhfmu.physics.model import Column
from nhfmu.physics.parameters import default_parameters

CASES = {
    "skate": default_parameters(),
    "violin-misaligned-damped": default_parameters(
        constraint="violin", beta0=math.pi / 100, F=80.0, ce=0.3, ctL=0.2, crL=0.1, MX=0.5
    ),
    "spring-skate-misaligned-N3": default_parameters(
        N=3, loading="spring", K=40.0, Delta=0.2, beta0=0.05, ci=0.2
    ),
}


@pytest.mark.parametrize("case", CASES)
def test_lagrange_rhs_closes_the_free_columns_bordered_system(case):
    params = CASES[case]
    column = Column(params)
    rng = np.random.default_rng(1)
    N = params.N
    for _ in range(5):
        q = np.append(rng.uniform(-0.6, 0.6, N), rng.uniform(-0.2, 0.2))
        omega = rng.uniform(-1, 1, N)
        qdot = np.append(omega, column.block_velocity(q, omega))
        F_in = float(rng.uniform(-2, 2))
        qddot, p = column.accelerations(q, qdot, column.generalized_input(F_in))
        R = column.inertia.matrix(q[:N]) @ qddot + p * column.constraint_vector(q)
        rhs = column.lagrange_rhs(q, qdot, column.generalized_input(F_in))
        assert np.max(np.abs(rhs - R)) < 1e-11 * max(1.0, np.abs(R).max())


@pytest.mark.parametrize("case", CASES)
def test_replaying_the_free_motion_gives_its_reaction_and_no_actuator_torque(case):
    params = CASES[case]
    column, driven = Column(params), DrivenColumn(params)
    N = params.N
    tr = integrate(
        params,
        15.0,
        t_eval=np.linspace(0, 15, 7),
        y0=np.concatenate([np.full(N, 0.05), [0.0], np.full(N, 0.3)]),
    )
    for y in tr.y:
        dy = column.state_derivative(y)
        obs = column.observe(y)
        st = driven.evaluate(y[:N], y[N], y[N + 1 :], dy[N + 1 :])
        assert abs(st.p - obs["p"]) < 1e-9 * max(1.0, abs(obs["p"]))
        assert np.max(np.abs(st.torque)) < 1e-9 * max(1.0, abs(obs["p"]))
        assert abs(st.qdot[-1] - obs["qdot"][-1]) < 1e-14
        assert (
            abs(st.E_kin - obs["E_kin"]) < 1e-12
            and abs(st.dissipation - obs["dissipation"]) < 1e-12
        )


def _replay(params_free, params_driven, T=30.0, h=0.01, hold=3, y0=None):
    t = np.arange(0.0, T + h / 2, h)
    tr = integrate(params_free, T, t_eval=t, y0=y0, rtol=1e-11, atol=1e-13)
    sim = DrivenSimulation(params_driven, X0=float(tr.X[0]), hold_samples=hold)
    X, p, led, terms = [], [], [], []
    for k in range(len(t)):
        sim.set_inputs(tr.theta[k], tr.omega[k])
        out = sim.outputs()
        X.append(out["X"])
        p.append(out["p"])
        led.append(out["E_kin"] + out["E_pot"] + out["E_diss"] - out["W_in"])
        terms.append(max(abs(out[k]) for k in ("E_kin", "E_pot", "E_diss", "W_in")))
        if k + 1 < len(t):
            sim.advance(t[k + 1])
    return tr, np.array(X), np.array(p), np.array(led) / max(terms)


@pytest.mark.parametrize("case", ["skate", "violin-misaligned-damped"])
def test_X_follows_from_the_constraint_whatever_the_masses(case):
    params = CASES[case]
    other = params.replace(
        {"m[1]": 3.0, "ML": 1.0, "IrL": 2.0, "k[2]": 7.0, "ci": 0.1, "MX": 2.0, "F": 150.0}
    )
    tr, X_same, p_same, _ = _replay(params, params)
    _, X_other, p_other, led = _replay(params, other)
    # the first two steps use the linear and cubic holds (no earlier samples): an O(h^2) start-up
    # offset where the motion starts with a large acceleration; after it the quintic hold tracks
    error = X_same - tr.X
    assert np.max(np.abs(error[:3])) < 1e-6
    assert np.max(np.abs(error[2:] - error[2])) < 1e-8
    assert np.max(np.abs(X_other - X_same)) < 1e-12  # the masses do not enter X at all
    assert np.max(np.abs(p_other - p_same)) > 10.0  # but the reaction does
    # the ledger of the driven column closes (after the same start-up steps)
    assert np.max(np.abs(led[2:] - led[2])) < 1e-7  # relative to the largest term


def test_lower_hold_orders_are_less_accurate():
    params = CASES["skate"]
    errors = [
        np.max(
            np.abs(
                _replay(params, params, T=20.0, h=0.02, hold=k)[1]
                - _replay(params, params, T=20.0, h=0.02, hold=3)[0].X
            )
        )
        for k in (1, 2, 3)
    ]
    assert errors[0] > errors[1] > errors[2]


def test_input_hold_reproduces_a_quintic_exactly():
    N = 2
    coef = np.array(
        [[0.1, -0.2], [0.3, 0.5], [-0.4, 0.1], [0.2, 0.05], [0.07, -0.3], [-0.02, 0.04]]
    )

    def poly(t, d=0):
        c = coef.copy()
        for _ in range(d):
            c = np.arange(1, len(c))[:, None] * c[1:]
        return sum(c[j] * t**j for j in range(len(c)))

    hold = InputHold(N, 3)
    for t in (0.0, 0.1, 0.2):
        hold.push(t, poly(t), poly(t, 1))
    theta, omega, alpha = hold(0.27)
    assert np.allclose(theta, poly(0.27), atol=1e-12)
    assert np.allclose(omega, poly(0.27, 1), atol=1e-10)
    assert np.allclose(alpha, poly(0.27, 2), atol=1e-8)
