"""The nonlinear model against an independent symbolic Lagrangian derivation, and its invariants."""

import math

import numpy as np
import pytest

from nhfmu.physics.dynamics import initial_state, integrate
from nhfmu.physics.model import Column, SingularConstraintError
from nhfmu.physics.parameters import default_parameters, from_dimensionless

from .symbolic import symbolic_lagrangian

CASES = [
    dict(N=2, constraint="skate", beta0=0.3, loading="dead"),
    dict(N=2, constraint="violin", beta0=-0.4, loading="spring"),
    dict(N=3, constraint="skate", beta0=-0.2, loading="spring"),
    dict(N=3, constraint="violin", beta0=0.25, loading="dead"),
]


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"N{c['N']}-{c['constraint']}-{c['loading']}")
def test_equations_of_motion_match_symbolic_lagrangian(case):
    rng = np.random.default_rng(7)
    N = case["N"]
    params = default_parameters(N).replace(
        {
            "constraint": case["constraint"],
            "beta0": case["beta0"],
            "loading": case["loading"],
            "ce": 0.7,
            "ci": 0.4,
            "ctL": 0.3,
            "crL": 0.2,
            "K": 30.0,
            "Delta": 0.05,
            "MX": 0.8,
            "F": 12.0,
            "m": rng.uniform(0.2, 1.0, N).tolist(),
            "l": rng.uniform(0.3, 0.8, N).tolist(),
        }
    )
    params = params.replace(
        d=[0.3 * li for li in params.l],
        k=rng.uniform(1.0, 5.0, N).tolist(),
        J=rng.uniform(0.01, 0.1, N).tolist(),  # rotary inertias of the order of m l^2 / 12
    )
    fn = symbolic_lagrangian(params)
    column = Column(params)
    for _ in range(3):
        q = rng.uniform(-0.6, 0.6, N + 1)
        qdot = rng.uniform(-1.0, 1.0, N + 1)
        torque, F_in = rng.uniform(-2.0, 2.0, N), float(rng.uniform(-5.0, 5.0))
        Mm, rest, a, adot, Q = (np.array(x, dtype=float) for x in fn(q, qdot, torque, F_in))
        a = a.ravel()
        np.testing.assert_allclose(column.constraint_vector(q), a, rtol=1e-12, atol=1e-12)
        Q_in = column.generalized_input(F_in, torque)
        np.testing.assert_allclose(Q_in, Q.ravel(), rtol=1e-12, atol=1e-12)
        A = np.block([[Mm, a[:, None]], [a[None, :], np.zeros((1, 1))]])
        expected = np.linalg.solve(A, np.append(Q.ravel() - rest.ravel(), -adot))
        qddot, p = column.accelerations(q, qdot, Q_in)
        np.testing.assert_allclose(qddot, expected[:-1], rtol=1e-10, atol=1e-10)
        assert p == pytest.approx(expected[-1], rel=1e-10, abs=1e-10)
        # the energies by their own definition
        assert column.kinetic_energy(q, qdot) == pytest.approx(0.5 * qdot @ Mm @ qdot, rel=1e-12)


@pytest.mark.parametrize("constraint", ["skate", "violin"])
def test_constraint_gradient_matches_finite_differences(constraint):
    params = default_parameters(4, constraint=constraint, beta0=0.2)
    column = Column(params)
    q = np.array([0.1, -0.3, 0.25, 0.4, 0.2])
    h = 1e-6
    fd = np.column_stack(
        [
            (column.constraint_vector(q + h * e) - column.constraint_vector(q - h * e)) / (2 * h)
            for e in np.eye(len(q))
        ]
    )
    np.testing.assert_allclose(column.constraint_gradient(q), fd, atol=1e-9)


def test_headline_matrices_are_the_papers_double_pendulum():
    """Eqs. (55), (56), (58) at the trivial equilibrium, all four dampings on."""
    ctL, crL, ci, ce = 0.3, 0.7, 1.1, 1.9
    params = from_dimensionless([0.5, 15, 15, 50], [ctL, crL, ci, ce], MX=0.4)
    column = Column(params)
    d, ML, I, MX = 0.5, 15, 15, 0.4
    M = np.array(
        [
            [(d**2 + 1 + 2 * ML) / 8, (d + 2 * ML) / 8, 0],
            [(d + 2 * ML) / 8, I + (d**2 + 2 * ML) / 8, 0],
            [0, 0, MX + 1 + ML],
        ]
    )
    C = np.array(
        [
            [2 * ci + ctL / 4 + ce / 6, ctL / 4 + ce / 16 - ci, 0],
            [ctL / 4 + ce / 16 - ci, crL + ci + ctL / 4 + ce / 24, 0],
            [0, 0, ctL + ce],
        ]
    )
    np.testing.assert_allclose(column.inertia.matrix(np.zeros(2)), M, atol=1e-14)
    np.testing.assert_allclose(column.damping.matrix(np.zeros(2)), C, atol=1e-14)
    np.testing.assert_allclose(
        column.constraint_gradient(np.zeros(3)), 0.5 * np.array([[-1, 1, 0], [0, 0, 0], [0, 0, 0]])
    )


@pytest.mark.parametrize(
    "loading, J", [("dead", None), ("spring", None), ("dead", [0.02, 0.05]), ("spring", [0.1, 0.0])]
)
def test_energy_ledger_closes_with_all_dampings_and_inputs(loading, J):
    """E_kin + V + int(dissipation) - int(input power) is constant over tau = 100 to 1e-8
    relative. With rotary inertias J the kinetic energy is counted on its own, as the point
    masses' (J = 0) plus 1/2 sum J_i omega_i^2: equations of motion that dropped J, or counted it
    twice, would not conserve it."""
    params = default_parameters(
        2,
        loading=loading,
        ce=0.3,
        ci=0.5,
        ctL=0.2,
        crL=0.1,
        K=40.0,
        Delta=0.2,
        constraint="violin",
        beta0=0.05,
    )
    if J is not None:
        params = params.replace(J=J)
    column, points = Column(params), Column(params.replace(J=[0.0, 0.0]))

    def inputs(t):
        return 0.3 * math.sin(0.7 * t), [0.05 * math.cos(1.3 * t), -0.02 * math.sin(0.4 * t)]

    y0 = initial_state(params, theta0=[0.01, -0.02])
    run = integrate(
        params, 100.0, y0=y0, t_eval=np.linspace(0, 100, 201), inputs=inputs, rtol=1e-11, atol=1e-13
    )
    ledger = []
    for y, diss, work in zip(run.y, run.E_diss, run.W_in, strict=False):
        obs = points.observe(y)
        rotary = 0.5 * np.dot(params.J, y[3:] ** 2)
        ledger.append(obs["E_kin"] + rotary + obs["E_pot"] + diss - work)
    ledger = np.array(ledger)
    scale = max(abs(ledger[0]), float(np.max(run.E_diss)), float(np.max(np.abs(run.W_in))))
    assert np.max(np.abs(ledger - ledger[0])) < 1e-8 * scale
    if J is not None:  # the rotary energy is a thousand times what the ledger may leave open
        assert np.max([0.5 * np.dot(params.J, y[3:] ** 2) for y in run.y]) > 1e-5 * scale
        assert column.observe(run.y[-1])["E_kin"] == pytest.approx(
            points.observe(run.y[-1])["E_kin"] + 0.5 * np.dot(params.J, run.y[-1, 3:] ** 2),
            rel=1e-12,
        )
    assert run.E_diss[-1] > 1e-3 * scale  # the dampings really worked


@pytest.mark.parametrize(
    "constraint, beta0", [("skate", 0.0), ("skate", 0.2), ("violin", 0.0), ("violin", 0.15)]
)
def test_motion_obeys_the_constraint_as_the_paper_defines_it(constraint, beta0):
    """Independent of a(q): the tip's velocity from central differences of its positions
    (Eq. (7)) must have no component along the skate's direction theta_N + beta0 (Eq. (9)),
    or, for the violin bow, the velocity of the body point at the contact C with the cylinder
    (Eqs. (11), (12)) none along the cylinder's axis (Eq. (13)). At 15 instants of a 30 s
    run started with a large kick (the motion must be large, beta0 != 0 may be stable at F = 80)."""
    params = default_parameters(constraint=constraint, beta0=beta0, F=80.0)
    column = Column(params)
    h = 1e-3
    centres = np.linspace(0.5, 30.0, 15)
    t_eval = np.sort(np.concatenate([centres - h, centres, centres + h]))
    y0 = initial_state(params, theta0=[0.05, -0.05], omega0=[0.2, -0.3])
    run = integrate(params, 30.0 + 2 * h, y0=y0, t_eval=t_eval, rtol=1e-12, atol=1e-13)
    tips = np.array([column.tip(y[: params.N + 1]) for y in run.y])
    along_all, speeds = [], []
    for k in range(len(centres)):
        before, at, after = 3 * k, 3 * k + 1, 3 * k + 2
        vx, vy = (tips[after] - tips[before]) / (2 * h)
        thN, wN = run.theta[at, -1], run.omega[at, -1]
        if constraint == "skate":
            along = vx * math.cos(thN + beta0) + vy * math.sin(thN + beta0)
            speed = math.hypot(vx, vy)
        else:
            xL, yL = tips[at]
            tb = math.tan(beta0)
            zeta = (yL + (params.length - xL) * tb) / (1 + tb * math.tan(thN))
            vCx, vCy = vx + wN * zeta, vy + wN * zeta * math.tan(thN)
            along = vCx * math.cos(beta0) + vCy * math.sin(beta0)
            speed = math.hypot(vCx, vCy)
        along_all.append(abs(along))
        speeds.append(speed)
    assert max(speeds) > 0.05  # the column really moves
    assert max(along_all) < 1e-5 * max(speeds)  # the O(h^2) error of the differences


def test_skate_across_the_guide_is_reported():
    params = default_parameters()
    column = Column(params)
    y = np.array([0.0, math.pi / 2, 0.0, 0.1, 0.1])
    with pytest.raises(SingularConstraintError, match="theta_N"):
        column.state_derivative(y)
