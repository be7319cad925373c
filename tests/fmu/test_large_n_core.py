"""The column's O(N) right-hand side in the C core (issue 18): the recursions along the chain (chain
products for C qdot, h and M qdot, the articulated-body solves of M, the reaction as one
multiplier) against the dense formulation of nhfmu.physics.model.Column, on the core library
through ctypes; its dual-number derivatives against complex steps of Column; the energy ledger
of a simulation on it; builds of both FMUs for 200 bars.

N = 1..8 are checked function by function in tests/fmu/test_native_fmu.py; here larger N. The
benchmark tests/benchmarks/bench_large_n.py checks every N from 1 to 50 and times it all."""

from __future__ import annotations

import ctypes
from concurrent.futures import ThreadPoolExecutor

import mpmath
import numpy as np
import pytest

from nhfmu.fmu.building.compiler import build_core_library
from nhfmu.fmu.native.builder import build_native_fmu
from nhfmu.fmu.python.fmus import build_fmu
from nhfmu.fmu.stepping.compiled_stepper import CompiledSimulation, load_core
from nhfmu.fmu.variables import OUTPUTS
from nhfmu.linear.statespace import input_matrix
from nhfmu.physics.model import Column
from nhfmu.physics.parameters import Parameters, default_parameters, rod_inertia

from .. import tolerances

BARS = (13, 20, 50)


class ColumnCore:
    """nh_column_* of one core library (column_core.h): a parameter set, its inputs, the state
    derivative, the outputs and their directional derivatives at any state."""

    def __init__(self, path, N: int):
        self.N, self.path = N, path
        lib = self.lib = ctypes.CDLL(str(path))
        vp, d, sz, i = ctypes.c_void_p, ctypes.c_double, ctypes.c_size_t, ctypes.c_int
        for name, restype, argtypes in (
            ("nh_column_create", vp, [vp, ctypes.c_char_p, sz]),
            ("nh_column_free", None, [vp]),
            ("nh_column_set_inputs", i, [vp, d, vp]),
            ("nh_column_evaluate", i, [vp, vp, vp, vp]),
            ("nh_column_directional_derivative", i, [vp, vp, vp, d, vp, vp, vp]),
        ):
            fn = getattr(lib, name)
            fn.restype, fn.argtypes = restype, argtypes

    def column(self, params: Parameters, F_in: float = 0.0, torque=None):
        values = _doubles(list(params.coded().values()))
        message = ctypes.create_string_buffer(16384)
        handle = self.lib.nh_column_create(_ptr(values), message, len(message))
        assert handle, message.value.decode()
        torque = np.zeros(self.N) if torque is None else np.asarray(torque, float)
        self.lib.nh_column_set_inputs(handle, F_in, _ptr(torque))
        return handle

    def evaluate(self, handle, z):
        dz, out = np.empty(2 * self.N + 3), np.empty(_output_count(self.N))
        assert self.lib.nh_column_evaluate(handle, _ptr(z), _ptr(dz), _ptr(out)) == 0
        return dz, out

    def derivative(self, handle, z, z_seed, u_seed):
        ddz, dout = np.empty(2 * self.N + 3), np.empty(_output_count(self.N))
        torque_seed = np.ascontiguousarray(u_seed[1:])
        status = self.lib.nh_column_directional_derivative(
            handle, _ptr(z), _ptr(z_seed), u_seed[0], _ptr(torque_seed), _ptr(ddz), _ptr(dout)
        )
        assert status == 0
        return np.concatenate([ddz, dout])


def _ptr(array):
    return array.ctypes.data_as(ctypes.c_void_p)


def _doubles(values):
    return np.array(values, dtype=float)


def _output_count(N: int) -> int:
    return sum(N if per_bar else 1 for _, _, _, per_bar in OUTPUTS)


@pytest.fixture(scope="module")
def cores(tmp_path_factory):
    folder = tmp_path_factory.mktemp("large_n_core")
    with ThreadPoolExecutor(2) as pool:
        paths = list(pool.map(lambda N: build_core_library(N, folder), BARS))
    return {N: ColumnCore(path, N) for N, path in zip(BARS, paths, strict=True)}


def random_column(N: int, constraint: str, loading: str, seed, rotary: bool = False) -> Parameters:
    """Non-uniform bars (masses, lever arms, lengths, springs), every damping source, a block mass,
    a misaligned constraint (beta0 = 0.3); with ``rotary``, random rotary inertias J[i] of up to
    twice a uniform bar's m l^2 / 12."""
    rng = np.random.default_rng(seed)
    l = rng.uniform(0.2, 1.0, N)
    params = default_parameters(N).replace(
        {
            "l": l.tolist(),
            "m": rng.uniform(0.1, 1.0, N).tolist(),
            "d": (l * rng.uniform(0.1, 0.9, N)).tolist(),
            "k": rng.uniform(0.5, 50.0, N).tolist(),
            "MX": 0.3,
            "ML": float(rng.uniform(0.5, 5.0)),
            "IrL": float(rng.uniform(0.1, 3.0)),
            "ce": 0.7,
            "ci": 1.1,
            "ctL": 0.4,
            "crL": 0.2,
            "constraint": constraint,
            "loading": loading,
            "beta0": 0.3,
            "F": float(rng.uniform(-20, 60)),
            "K": 30.0,
            "Delta": 0.1,
        }
    )
    if rotary:
        m, l = np.array(params.m), np.array(params.l)
        params = params.replace(J=(m * l**2 * rng.uniform(0.0, 1 / 6, N)).tolist())
    return params


def dense_field(column: Column, z, Q):
    """dz/dt and the outputs (FMU order) of the dense formulation at z = [theta, X, omega, E_diss,
    W_in] with the generalized inputs Q (complex-safe: the reference of the complex steps)."""
    N = column.N
    y = z[: 2 * N + 1]
    dy = column.state_derivative(y, Q)
    q, qdot = y[: N + 1], dy[: N + 1]
    obs = column.observe(y, Q)
    field = np.concatenate([dy, [column.dissipation_power(q, qdot), Q @ qdot]])
    outputs = np.concatenate(
        [
            y[:N],
            y[N + 1 :],
            [y[N], qdot[N], obs["p"], obs["xL"], obs["yL"], obs["E_kin"], obs["E_pot"]],
            z[2 * N + 1 :],
            [0.0],  # the constraint residual, at rounding level
        ]
    )
    return np.concatenate([field, outputs])


def _relative(got, ref):
    return np.abs(got - ref).max() / np.abs(ref).max()


def _state(rng, N, theta_scale=0.6):
    return np.concatenate(
        [rng.normal(size=N + 1) * theta_scale, rng.normal(size=N) * 0.8, [1.5, -0.5]]
    )


def _case(cores, N, constraint, loading, uniform=False, rotary=False):
    """(core, column handle, Column, Q, rng) of a random column (or the uniform one of the
    defaults, with every damping source and beta0 = 0.3; ``rotary``: with rotary inertias) with
    random inputs."""
    if uniform:
        params = default_parameters(
            N, constraint=constraint, loading=loading, K=30.0, Delta=0.1, beta0=0.3, ce=0.7,
            ci=1.1, ctL=0.4, crL=0.2,
        )  # fmt: skip
    else:
        params = random_column(
            N, constraint, loading, [N, len(constraint), len(loading)], rotary=rotary
        )
    if uniform and rotary:
        params = params.replace(J=rod_inertia(params))
    column = Column(params)
    rng = np.random.default_rng(N)
    F_in, torque = float(rng.normal()), rng.normal(size=N)
    core = cores[N]
    return (
        core,
        core.column(params, F_in, torque),
        column,
        column.generalized_input(F_in, torque),
        rng,
    )


@pytest.mark.parametrize("N", BARS)
@pytest.mark.parametrize("constraint", ["skate", "violin"])
@pytest.mark.parametrize("loading", ["dead", "spring"])
@pytest.mark.parametrize("rotary", [False, True], ids=["point-masses", "rotary-inertia"])
def test_recursion_matches_the_dense_equations(cores, N, constraint, loading, rotary):
    """On random states with random inputs, against the dense Column: Xdot, the dissipated and
    input powers, the tip and the energies to 1e-12 of their magnitudes (measured: 2e-14), theta dot
    and the state outputs exactly, the constraint residual at rounding level; the reaction p to
    1e-12 of the generalized forces it balances (measured: 1e-13); the accelerations omega dot to
    1e-12, or to the 1e-16 cond(M) that rounding alone leaves either formulation (measured: 2e-12
    at N = 50, where cond(M) ~ 1e5 and the dense solve is as far from a 30-digit solution as the
    recursion: hence the backward-error test below). With rotary inertias J[i] too (up to twice
    a uniform bar's: J enters the recursion as a second moment, Column's M on its diagonal)."""
    core, handle, column, Q, rng = _case(cores, N, constraint, loading, rotary=rotary)
    try:
        for _ in range(3):
            z = _state(rng, N)
            dz, out = core.evaluate(handle, z)
            ref = dense_field(column, z, Q)
            ref_dz, ref_out = ref[: 2 * N + 3], ref[2 * N + 3 :]
            assert np.array_equal(dz[:N], z[N + 1 : 2 * N + 1])
            assert np.array_equal(out[: 2 * N], ref_out[: 2 * N])
            for k in (N, 2 * N + 1, 2 * N + 2):  # Xdot, dissipated and input power
                assert _relative(dz[k], ref_dz[k]) < 1e-12
            for k in range(2 * N, 2 * N + 9):  # X, Xdot, p, xL, yL, E_kin, E_pot, E_diss, W_in
                if k != 2 * N + 2:
                    assert _relative(out[k], ref_out[k]) < 1e-12
            rounding = max(1e-12, 1e-16 * np.linalg.cond(column.inertia.matrix(z[:N])))
            assert _relative(dz[N + 1 : 2 * N + 1], ref_dz[N + 1 : 2 * N + 1]) < rounding
            q, qdot = z[: N + 1], ref_dz[: N + 1]
            forces = (
                np.abs(column.lagrange_rhs(q, qdot, Q)).max()
                / np.abs(column.constraint_vector(q)).max()
            )
            assert abs(out[2 * N + 2] - ref_out[2 * N + 2]) < 1e-12 * max(
                abs(ref_out[2 * N + 2]), forces
            )
            assert abs(out[-1]) < 1e-13 * np.abs(z[N + 1 : 2 * N + 1]).max() * column.L
    finally:
        core.lib.nh_column_free(handle)


def backward_error(column: Column, q, qdot, omega_dot, p, Q) -> float:
    """The largest componentwise residual of the Lagrange equations M qddot + p a = R (Column's
    dense M, a, R; Xddot from a . qddot = -qdot^T G qdot), relative to the sizes of its terms."""
    N = column.N
    M, a = column.inertia.matrix(q[:N]), column.constraint_vector(q)
    R = column.lagrange_rhs(q, qdot, Q)
    Xddot = (-(qdot @ column.constraint_gradient(q) @ qdot) - a[:N] @ omega_dot) / a[N]
    qddot = np.append(omega_dot, Xddot)
    size = np.abs(M) @ np.abs(qddot) + abs(p) * np.abs(a) + np.abs(R)
    return float(np.max(np.abs(M @ qddot + p * a - R) / size))


@pytest.mark.parametrize("N", BARS)
@pytest.mark.parametrize("uniform", [False, True], ids=["random", "uniform"])
@pytest.mark.parametrize("rotary", [False, True], ids=["point-masses", "rotary-inertia"])
def test_recursion_solves_the_dense_equations_to_rounding(cores, N, uniform, rotary):
    """Whatever the conditioning: the recursion's omega dot and p satisfy Column's dense Lagrange
    equations with a componentwise backward error below 1e-14 (measured: 3e-16 in the bars' rows,
    5e-15 in the block's near straight, where Xddot from the constraint carries the forward error
    of omega dot; the dense solve's own, 1e-15), on random columns and on the uniform column of
    the defaults (cond(M) up to 4e9 near straight), both constraints; with rotary inertias too
    (the uniform rod: J[i] = m l^2 / 12)."""
    for constraint in ("skate", "violin"):
        core, handle, column, Q, rng = _case(cores, N, constraint, "spring", uniform, rotary)
        try:
            for theta_scale in (0.6, 0.01):
                z = _state(rng, N, theta_scale)
                dz, out = core.evaluate(handle, z)
                q, qdot = z[: N + 1], np.append(z[N + 1 : 2 * N + 1], dz[N])
                error = backward_error(column, q, qdot, dz[N + 1 : 2 * N + 1], out[2 * N + 2], Q)
                # a row's sums have N terms or so (measured: 1.4e-14 at N = 20 with FMAs)
                assert error <= tolerances.rounding(1.0, operations=N)
        finally:
            core.lib.nh_column_free(handle)


def test_a_load_the_constraint_holds_never_enters_the_accelerations(cores):
    """A straight skate column at a tilt (a_theta = 0: the constraint holds the block): the dead
    load enters only the reaction, however large. F = 1e300 gives the same theta dot, Xdot and
    omega dot as F = 80, bit for bit, and the reaction p = F / a_X that balances it."""
    N = 20
    z = np.concatenate([np.full(N, 0.3), [0.1], np.linspace(-0.5, 0.5, N), [0.0, 0.0]])
    results = []
    for F in (80.0, 1e300):
        params = random_column(N, "skate", "dead", [N, 3]).replace({"F": F, "beta0": 0.0})
        handle = cores[N].column(params)
        results.append(cores[N].evaluate(handle, z))
        cores[N].lib.nh_column_free(handle)
    (dz_80, out_80), (dz_huge, out_huge) = results
    if tolerances.contracted():  # a*b - c*d as fma(a, b, -c*d): F's terms cancel to rounding only
        F_terms = tolerances.rounding(1e300, operations=N)
        assert np.abs(dz_80[: 2 * N + 1] - dz_huge[: 2 * N + 1]).max() <= F_terms
    else:
        assert np.array_equal(dz_80[: 2 * N + 1], dz_huge[: 2 * N + 1])
    assert out_huge[2 * N + 2] == pytest.approx(1e300 / np.cos(0.3), rel=1e-15)
    assert np.isfinite(out_80[2 * N + 2])


def _exact_accelerations(column: Column, y):
    """omega dot and p of the bordered system [M a; a^T 0] of Column's (rounded) matrices, solved
    in 30 digits."""
    N = column.N
    q, omega = y[: N + 1], y[N + 1 :]
    qdot = np.append(omega, column.block_velocity(q, omega))
    M, a = column.inertia.matrix(q[:N]), column.constraint_vector(q)
    A = mpmath.zeros(N + 2)
    for i in range(N + 1):
        for j in range(N + 1):
            A[i, j] = mpmath.mpf(M[i, j])
        A[i, N + 1] = A[N + 1, i] = mpmath.mpf(a[i])
    rhs = [*column.lagrange_rhs(q, qdot), -(qdot @ column.constraint_gradient(q) @ qdot)]
    with mpmath.workdps(30):
        x = mpmath.lu_solve(A, mpmath.matrix([mpmath.mpf(v) for v in rhs]))
    x = np.array([float(v) for v in x])
    return x[:N], x[N + 1]


@pytest.mark.parametrize("constraint", ["skate", "violin"])
def test_recursion_is_close_to_the_exact_solution_where_m_is_ill_conditioned(cores, constraint):
    """The uniform column of 50 bars near straight: cond(M) is 4e9, and the dense solve misses a
    30-digit solution of the bordered system by more than 1e-12 (measured: 3e-9 on p). The
    recursion's omega dot and p are within 1e-9 of it (measured: 1.1e-10 and 4.7e-10)."""
    N = 50
    params = default_parameters(
        N, constraint=constraint, beta0=0.3, ce=0.7, ci=1.1, ctL=0.4, crL=0.2
    )
    column, core = Column(params), cores[N]
    handle = core.column(params)
    rng = np.random.default_rng(1)
    dense_worst = 0.0
    try:
        for _ in range(2):
            y = np.concatenate([rng.normal(size=N + 1) * 0.01, rng.normal(size=N) * 0.3])
            assert np.linalg.cond(column.inertia.matrix(y[:N])) > 1e9
            dz, out = core.evaluate(handle, np.concatenate([y, [0.0, 0.0]]))
            omega_dot, p = _exact_accelerations(column, y)
            assert _relative(dz[N + 1 : 2 * N + 1], omega_dot) < 1e-9
            assert _relative(out[2 * N + 2], p) < 1e-9
            q, omega = y[: N + 1], y[N + 1 :]
            dense, dense_p = column.accelerations(
                q, np.append(omega, column.block_velocity(q, omega))
            )
            dense_worst = max(dense_worst, _relative(dense[:N], omega_dot), _relative(dense_p, p))
        assert dense_worst > 1e-12
    finally:
        core.lib.nh_column_free(handle)


@pytest.mark.parametrize("constraint", ["skate", "violin"])
def test_dual_derivatives_equal_complex_steps_of_the_dense_model(cores, constraint):
    """The exact directional derivatives (dual numbers through the recursion) of dz/dt and of the
    outputs along random directions of the state and the inputs, against complex-step derivatives
    of Column (both exact to rounding; measured: 3e-13 of the largest)."""
    N = 20
    core = cores[N]
    params = random_column(N, constraint, "spring", [N, 7], rotary=constraint == "violin")
    column = Column(params)
    B = input_matrix(column)  # Q = B [torque, F_in]
    rng = np.random.default_rng([N, 99])
    u = rng.normal(size=N + 1)  # [F_in, torque]
    handle = core.column(params, u[0], u[1:])
    nz = 2 * N + 3
    try:
        z = np.concatenate([rng.normal(size=N + 1) * 0.6, rng.normal(size=N), [0.3, 0.2]])
        for _ in range(3):
            z_seed, u_seed = rng.normal(size=nz), rng.normal(size=N + 1)
            got = core.derivative(handle, z, z_seed, u_seed)
            step = 1e-30
            uc = u + 1j * step * u_seed
            Q = B @ np.concatenate([uc[1:], uc[:1]])
            ref = dense_field(column, z + 1j * step * z_seed, Q).imag / step
            assert got[nz + _output_count(N) - 1] == 0.0  # the residual vanishes identically
            assert np.abs(got - ref).max() < 1e-11 * np.abs(ref).max()
    finally:
        core.lib.nh_column_free(handle)


@pytest.mark.parametrize("rotary", [False, True], ids=["point-masses", "uniform-rod"])
def test_energy_ledger_holds_on_the_recursion(cores, rotary):
    """20 bars, every damping source, a force on the block and torques at two hinges, 2 s: E_kin +
    E_pot + E_diss - W_in stays at its start value within 1e-10 of the energy moved (measured:
    4e-15), while E_diss and W_in grow to a sizable share of it (6 % and 3 %); point masses and
    the uniform rod (J[i] = m l^2 / 12)."""
    N = 20
    params = default_parameters(N, ce=0.02, ci=0.01, ctL=0.3, crL=0.1)
    if rotary:
        params = params.replace(J=rod_inertia(params))
    core = load_core(str(cores[N].path), N)
    sim = CompiledSimulation(core, params, omega0=[0.5] * N)
    torque = np.zeros(N)
    torque[[0, N // 2]] = (0.3, -0.2)
    sim.set_inputs(0.5, torque)
    names = [base for base, _, _, per_bar in OUTPUTS for _ in range(N if per_bar else 1)]
    at = {name: names.index(name) for name in ("E_kin", "E_pot", "E_diss", "W_in")}
    ledger, moved = [], []
    for k in range(1, 201):
        sim.advance(0.01 * k)
        out = sim.outputs_flat()
        e = {name: out[i] for name, i in at.items()}
        ledger.append(e["E_kin"] + e["E_pot"] + e["E_diss"] - e["W_in"])
        moved.append(max(abs(e["E_kin"]), abs(e["E_diss"]), abs(e["W_in"])))
    scale = max(moved)
    assert max(abs(v - ledger[0]) for v in ledger) < 1e-10 * scale
    assert abs(e["E_diss"]) > 0.05 * scale and abs(e["W_in"]) > 0.01 * scale


def test_both_fmus_build_and_step_for_200_bars(tmp_path):
    """The native FMU and the pythonfmu FMU of 200 bars build (timed in the benchmark) and take a
    communication step, stepping the same core: the same values."""
    from nhfmu.fmu.hosting.host import FmuInstance

    N = 200
    with ThreadPoolExecutor(2) as pool:
        native, python = pool.map(lambda build: build(N, tmp_path), (build_native_fmu, build_fmu))
    values = []
    for fmu in (native, python):
        with FmuInstance(fmu) as inst:
            inst.initialize()
            inst.step(1e-4)
            values.append(inst.get([f"theta[{N}]", f"omega[{N}]", "X", "p", "E_kin"]))
    assert np.all(np.isfinite(values[0])) and values[0][1] != 0.0
    assert np.allclose(values[0], values[1], rtol=1e-12, atol=0.0)
