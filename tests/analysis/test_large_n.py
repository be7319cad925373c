"""The Hopf analysis and the critical loads of long chains, against independent computations: a
Richardson-extrapolated finite difference of the eigenvalue from the paper's bordered determinant,
a 40-digit Newton iteration, the reduced field's complex-step Jacobian, the dense search."""

import mpmath
import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from nhfmu.analysis import stability
from nhfmu.analysis.equilibria import equilibrium
from nhfmu.analysis.hopf import hopf_point, jacobian, theta_pencil
from nhfmu.analysis.pencil import QuadraticPencil
from nhfmu.analysis.stability import critical_loads, linear_model
from nhfmu.analysis.summary import analyze, summary_text
from nhfmu.physics.model import Column
from nhfmu.physics.parameters import default_parameters


def bordered_eigenvalue(params, guess):
    """The eigenvalue nearest ``guess`` at the case's equilibrium as a root of
    det [[lambda^2 M + lambda C + K + pG, w], [w^T, 0]] (the paper's Eq. (43)), by Newton's method
    on the determinant, d log det / d lambda = tr(P^-1 P'): no eigenvectors, no pencil."""
    eq = equilibrium(params)
    column, N = Column(params), params.N
    M, C = column.inertia.matrix(eq.q[:N]), column.damping.matrix(eq.q[:N])
    Kp = column.stiffness_matrix() + eq.p * column.constraint_gradient(eq.q)
    w = column.constraint_vector(eq.q)
    lam = complex(guess)
    for _ in range(40):
        P = np.zeros((N + 2, N + 2), complex)
        P[: N + 1, : N + 1] = lam * lam * M + lam * C + Kp
        P[: N + 1, N + 1] = P[N + 1, : N + 1] = w
        dP = np.zeros_like(P)
        dP[: N + 1, : N + 1] = 2 * lam * M + C
        try:
            step = 1.0 / np.trace(np.linalg.solve(P, dP))
        except np.linalg.LinAlgError:  # exactly on the eigenvalue
            break
        lam -= step
        if abs(step) <= 1e-15 * abs(lam):
            break
    return lam


def richardson_crossing_speed(params, F, guess, rel=1e-3):
    """d Re(lambda)/dF by central differences at steps h, h/2, h/4 (h = rel F), extrapolated
    twice (error O(h^6)); the equilibrium solved anew at every load."""

    def central(h):
        up = bordered_eigenvalue(params.replace(F=F + h), guess)
        down = bordered_eigenvalue(params.replace(F=F - h), guess)
        return (up - down).real / (2 * h)

    h = rel * F
    with threadpool_limits(limits=1, user_api="blas"):
        d1, d2, d4 = central(h), central(h / 2), central(h / 4)
    r1, r2 = (4 * d2 - d1) / 3, (4 * d4 - d2) / 3
    return (16 * r2 - r1) / 15


@pytest.mark.parametrize("constraint", ["skate", "violin"])
@pytest.mark.parametrize("N", [10, 30, 60, 100])
def test_crossing_speed_is_the_eigenvalues_finite_difference(N, constraint):
    """To 1e-6 at every N (measured: 1e-10 or better; main's finite difference of the Jacobian's
    eigenvalues was 25 % off at N = 60 and of the wrong sign at N = 100)."""
    params = default_parameters(N, constraint=constraint)
    h = hopf_point(params)
    assert h.trusted, h.caveat
    reference = richardson_crossing_speed(params, h.F, h.eigenvalues[0])
    assert h.crossing_speed == pytest.approx(reference, rel=1e-6)
    assert abs(h.eigenvalues[0].real) < 1e-12  # the critical pair on the axis at F_cr


@pytest.fixture(scope="module")
def misaligned():
    """The headline skate at beta0 = 0.01 and its Hopf point (F_cr = 83.4336)."""
    params = default_parameters(beta0=0.01)
    return params, hopf_point(params)


def test_crossing_speed_along_the_bent_branch(misaligned):
    """beta0 != 0: the equilibrium moves with the load (d theta0/dF = -Ke^-1 w_theta / w_X);
    the difference quotient solves the equilibrium anew at each load."""
    params, h = misaligned
    assert h.F == pytest.approx(83.433608, abs=1e-6)
    assert np.any(h.x0[:2] != 0.0)
    reference = richardson_crossing_speed(params, h.F, h.eigenvalues[0])
    assert h.crossing_speed == pytest.approx(reference, rel=1e-6)


def test_the_pencil_is_the_reduced_fields_jacobian():
    """J = [[0, I], [-Me^-1 Ke, -Me^-1 Ce]] of ``theta_pencil`` against the complex-step
    Jacobian of the nonlinear reduced field, on a bent skate with every damping (1e-10)."""
    params = default_parameters(3, beta0=0.2, F=1.0, ci=0.3, ctL=0.2, crL=0.1)
    eq = equilibrium(params)
    column = Column(params)
    x0 = np.concatenate([eq.q[:3], np.zeros(3)])
    J = jacobian(column.reduced_field, x0)
    pencil = theta_pencil(column, eq.q, eq.p)
    A = np.block(
        [
            [np.zeros((3, 3)), np.eye(3)],
            [-np.linalg.solve(pencil.M, pencil.K), -np.linalg.solve(pencil.M, pencil.C)],
        ]
    )
    np.testing.assert_allclose(A, J, rtol=1e-10, atol=1e-10 * np.abs(J).max())


def test_low_eigenvalues_against_30_digits():
    """The flutter pair of N = 34 near its critical load from the pencil (Arnoldi on the
    reversed pencil) against a Newton step in 30-digit arithmetic on the same matrices:
    1e-13 relative; the dense companion form's value is further off."""
    N = 34
    lin = linear_model(default_parameters(N).replace(F=0.158))
    Mr, Cr, Kr = lin.reduced()
    low = QuadraticPencil(Mr, Cr, Kr).low_eigenvalues(8)
    lam = low[np.argmax(low.real)]
    mpmath.mp.dps = 30
    M, C, K = (mpmath.matrix(A.tolist()) for A in (Mr, Cr, Kr))
    ones = mpmath.matrix([1] * N)
    exact = mpmath.mpc(lam)
    T = M * exact**2 + C * exact + K  # Newton on 1 / (1^T T^-1 1): quadratic, from 1e-13
    u = mpmath.lu_solve(T, ones)
    v = mpmath.lu_solve(T, (M * (2 * exact) + C) * u)
    exact = complex(exact - (ones.T * u)[0] / (ones.T * v)[0])
    assert abs(lam - exact) <= 1e-13 * abs(exact)
    dense = np.linalg.eigvals(lin.companion())
    assert abs(lam - exact) < np.min(np.abs(dense - exact))


def test_low_search_equals_the_dense_search(monkeypatch):
    """N = 40: the loads found on the 8 eigenvalues of smallest modulus are the dense search's
    to 1e-10 (the dense values of the flutter pair carry ~1e-11 there)."""
    params = default_parameters(40, constraint="violin")
    low = critical_loads(params)
    monkeypatch.setattr(stability, "LOW_SEARCH_N", 10**6)
    dense = critical_loads(params)
    assert low.flutter == pytest.approx(dense.flutter, rel=1e-10)
    assert low.divergence == pytest.approx(dense.divergence, rel=1e-10)


def test_untrusted_hopf_point_gives_no_verdict():
    """A vanishing damping (c_e = 1e-12) leaves the other pair within 1e-9 of the imaginary
    axis: the Hopf type is not told, the JSON says why and the summary says so in words."""
    params = default_parameters(2).replace(ci=0.0, ce=1e-12)
    h = hopf_point(params)
    assert not h.trusted and h.kind == "not trusted"
    assert "imaginary axis" in h.caveat
    result = analyze(params)
    assert result["hopf"]["trusted"] is False and result["hopf"]["type"] == "not trusted"
    assert "cannot be trusted" in summary_text(result)
    headline = analyze(default_parameters(2))["hopf"]
    assert headline["trusted"] is True and headline["caveat"] is None


def test_condition_number_of_a_near_double_eigenvalue():
    """The pencil's condition number grows without bound as two eigenvalues meet: lambda^2 = -s
    with s = 1 +- sqrt(eps) the eigenvalues of K = [[1, 1], [eps, 1]], a Jordan block at
    eps = 0: kappa ~ eps^-1/2."""
    conditions = []
    for eps in (1e-2, 1e-4, 1e-6):
        K = np.array([[1.0, 1.0], [eps, 1.0]])
        pencil = QuadraticPencil(np.eye(2), np.zeros((2, 2)), K)
        lam = pencil.low_eigenvalues(4)
        conditions.append(pencil.condition(pencil.refine(lam[0])))
    np.testing.assert_allclose(np.diff(np.log10(conditions)), 1.0, atol=0.05)


def radial_growth(params, hopf, r0: float, T: float, rtol: float = 1e-10):
    """d(1/r^2)/dt of the critical mode's amplitude r = |<p, x - x0>| simulated at F = F_cr on
    the compiled C core (the FMUs' O(N) recursion, independent of the analysis's Python Column):
    started at x0 + 2 Re(r0 q), the normal form's dr/dt = w0 l1 r^3 makes 1/r^2 fall linearly at
    2 w0 l1, up to O(r0^2); a least-squares line over [0, T] sampled ten times a second."""
    import tempfile

    from nhfmu.fmu.building.compiler import build_core_library
    from nhfmu.fmu.stepping.compiled_stepper import CompiledSimulation, load_core

    N = params.N
    with tempfile.TemporaryDirectory() as folder:
        core = load_core(str(build_core_library(N, folder)), N)
        x = hopf.x0 + 2 * np.real(r0 * hopf.q)
        run = CompiledSimulation(core, params.replace(F=hopf.F), x[:N], x[N:], rtol=rtol)
        times, z = np.linspace(0.0, T, int(10 * T) + 1), []
        for t in times:
            run.advance(t)
            state = np.array(run.state_vector())
            z.append(np.vdot(hopf.p, np.concatenate([state[:N], state[N + 1 : 2 * N + 1]])))
    r = np.abs(np.array(z) - np.vdot(hopf.p, hopf.x0))
    return np.polyfit(times, 1.0 / r**2, 1)[0]


def test_ten_bar_lyapunov_coefficient_by_simulation():
    """N = 10 (defaults): subcritical, l1 = +0.0636, checked by its growth on the compiled core at
    F_cr from r0 = 0.025 over 600 s (13 periods, ~5 s): 1/r^2 falls at -2 w0 l1 to 1e-2
    (measured 1.2e-3; r0 = 0.05: 8.9e-3, an O(r0^2) bias). N = 30 likewise in
    tests/benchmarks/bench_large_n_analysis.py (7e-4, but six minutes)."""
    params = default_parameters(10)
    hopf = hopf_point(params)
    assert hopf.kind == "subcritical" and hopf.trusted
    assert radial_growth(params, hopf, 0.025, 600.0) == pytest.approx(
        -2 * hopf.omega * hopf.lyapunov, rel=1e-2
    )


def test_twenty_one_bar_lyapunov_coefficient_by_simulation():
    """N = 21 (defaults, beta0 = 0: l1 is the cubic term alone): subcritical, l1 = +0.0537 at
    F_cr = 0.2641 with w0 = 0.0916 (a period of 68.6 s), checked as at N = 10 from r0 = 0.025, over
    eight whole periods (549 s; about 12 s CPU, N = 30 over ten periods took six minutes): measured
    -1.8e-3 relative. The error is the fit's, not the normal form's: it falls with the periods
    fitted (four: -1.1e-2, as the oscillating parts of |<p, x>| and the decaying non-critical modes
    average out) and hardly moves with r0 (0.0125: -2.8e-3; an O(r0^2) bias would fall fourfold);
    the integration (rtol 1e-10) adds nothing near it. Hence 1e-2, five times the measured error;
    the sign of l1 flipped for N > 20 (which passed the suite before) is off by 2, the wrong
    type."""
    params = default_parameters(21)
    hopf = hopf_point(params)
    slope = radial_growth(params, hopf, 0.025, 8 * 2 * np.pi / hopf.omega)
    assert slope == pytest.approx(-2 * hopf.omega * hopf.lyapunov, rel=1e-2)
    # the type from the simulation: 1/r^2 falling, the amplitude grows at F_cr (subcritical)
    assert hopf.trusted and hopf.kind == ("subcritical" if slope < 0 else "supercritical")
    assert hopf.lyapunov == pytest.approx(0.0537, abs=5e-4)
