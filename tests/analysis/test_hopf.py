"""The Hopf point at the flutter load, and simulations that measure the first Lyapunov
coefficient."""

import numpy as np
import pytest
from scipy.optimize import brentq

from nhfmu.analysis import closed_forms as cf
from nhfmu.analysis.equilibria import equilibrium
from nhfmu.analysis.hopf import first_lyapunov, hopf_point
from nhfmu.physics.dynamics import integrate
from nhfmu.physics.parameters import default_parameters, from_dimensionless

from .. import tolerances


@pytest.fixture(scope="module", params=["skate", "violin"])
def hopf(request):
    return request.param, hopf_point(default_parameters(constraint=request.param))


def test_critical_eigenvalues_and_crossing(hopf):
    _, h = hopf
    assert h.F == pytest.approx(76.338, abs=5e-4)
    assert h.omega == pytest.approx(1.01923, abs=5e-6)
    lam = h.eigenvalues
    assert abs(lam[0].real) < 1e-9
    stable = lam[np.argsort(lam.real)][:2]
    np.testing.assert_allclose(sorted(stable.imag), [-0.653007, 0.653007], atol=5e-7)
    np.testing.assert_allclose(stable.real, -0.625886, atol=5e-7)
    # the paper prints 0.0744935; the Jacobian of the nonlinear field and the closed-form quartic
    # (implicit differentiation below) both give 0.0744747 (0.025 % lower): the paper's figure is
    # only checked loosely here, the tight check is the independent one below (1e-6)
    assert h.crossing_speed == pytest.approx(0.0744935, rel=4e-4)
    rho = cf.rho_coefficients([0.5, 15, 15, 50], [0, 0, 1.5, 0], h.F)
    drho = cf.rho_coefficients([0.5, 15, 15, 50], [0, 0, 1.5, 0], h.F + 1.0) - rho
    lam0 = 1j * h.omega
    implicit = -np.polyval(drho, lam0) / np.polyval(np.polyder(rho), lam0)
    assert h.crossing_speed == pytest.approx(implicit.real, rel=1e-6)


def test_lyapunov_coefficient_near_papers_value(hopf):
    constraint, h = hopf
    paper = {"skate": -2.1838, "violin": -0.900238}[constraint]
    assert h.kind == "supercritical"
    assert h.lyapunov == pytest.approx(paper, rel=0.02)


def _cycle_amplitudes(constraint, h, dF, T=200.0):
    """Half the peak-to-peak of theta_1, theta_2, omega_1, omega_2 on the limit cycle at
    F = F_cr + dF (a run started on the predicted cycle, measured over its last 40 s), and the
    normal form's prediction."""
    F = h.F + dF
    predicted = h.cycle_amplitude(F)
    x0 = 2 * np.real(predicted[0] / (2 * abs(h.q[0])) * h.q)
    params = default_parameters(constraint=constraint, F=F)
    y0 = np.concatenate([x0[:2], [0.0], x0[2:]])
    run = integrate(params, T, y0=y0, t_eval=np.linspace(T - 40, T, 4001), rtol=1e-10, atol=1e-12)
    measured = np.concatenate([np.ptp(run.theta, axis=0), np.ptp(run.omega, axis=0)]) / 2
    return measured, predicted


def test_limit_cycles_measure_the_lyapunov_coefficient(hopf):
    """The normal form gives the cycle's amplitude A_j = 2 |q_j| sqrt(-Re(lambda)' dF / (l1 w0)),
    so each amplitude measured by simulation implies an l1; its O(dF) error goes away by linear
    extrapolation from dF = 0.2 and 0.4 to dF = 0. In every coordinate that l1 is hopf_point's
    to 1e-3 (measured: 3e-4 skate, 2e-4 violin bow), and not the paper's Mathematica value,
    1.1 % (skate) or 0.46 % (violin bow) away."""
    constraint, h = hopf
    implied = []
    for dF in (0.2, 0.4):
        measured, predicted = _cycle_amplitudes(constraint, h, dF)
        implied.append(h.lyapunov * (predicted / measured) ** 2)  # A ~ 1 / sqrt(-l1)
    l1 = 2 * implied[0] - implied[1]
    np.testing.assert_allclose(l1, h.lyapunov, rtol=1e-3)
    paper = {"skate": -2.1838, "violin": -0.900238}[constraint]
    assert np.all(np.abs(l1 / paper - 1) > 3e-3)


def _l1(source, value):
    c = {"ctL": 0.0, "crL": 0.0, "ci": 0.0, "ce": 0.0, source: value}
    params = from_dimensionless([0.5, 15, 15, 50], [c["ctL"], c["crL"], c["ci"], c["ce"]])
    F = float(cf.flutter_load([0.5, 15, 15, 50], [c["ctL"], c["crL"], c["ci"], c["ce"]]))
    return hopf_point(params, F).lyapunov


@pytest.mark.parametrize(
    "source, bracket, paper", [("ci", (15, 30), 22.07), ("ce", (300, 700), 482.14)]
)
def test_lyapunov_sign_changes_with_one_damping_source(source, bracket, paper):
    """Skate, xi-hat: l1 changes sign at c_i ~ 22.07 and c_e ~ 482.14 (paper, from Mathematica);
    ours 22.114 and 479.58, within the ~2 % the paper's l1 itself carries."""
    root = brentq(lambda v: _l1(source, v), *bracket, xtol=1e-6)
    assert root == pytest.approx(paper, rel=0.01)
    assert _l1(source, 0.9 * root) * _l1(source, 1.1 * root) < 0


@pytest.fixture(scope="module")
def misaligned_skate():
    """The headline skate at beta0 = 0.01: a bent equilibrium, where the quadratic terms of
    Kuznetsov's formula are about a fifth of l1 (at beta0 = 0 they vanish identically)."""
    params = default_parameters(beta0=0.01)
    return params, hopf_point(params)


def test_misaligned_skate_limit_cycle_measures_l1(misaligned_skate):
    """As for beta0 = 0 above: the cycle amplitudes just past F_cr = 83.4336, from runs around
    the bent equilibrium, imply l1 = -4.1689 to 1e-3 (measured 6e-4); dropping the factor 2 of
    the J^-1 term (l1 = -3.13) or the quadratic terms (-5.02) is 25 % off. The start on the
    first-order cycle is off by the quadratic terms' O(|z|^2), and the approach to the cycle is
    slow (rate 2 Re(lambda)' dF = 0.02 1/s at dF = 0.2): each amplitude is the Aitken limit of
    three windows at T/3, 2T/3, T (an exponential approach is exact for it)."""
    params, h = misaligned_skate
    assert h.F == pytest.approx(83.433608, abs=1e-6) and h.trusted
    implied = []
    T, window = 200.0, 20.0
    ends = (T / 3, 2 * T / 3, T)
    t = np.concatenate([np.linspace(e - window, e, 2001) for e in ends])
    for dF in (0.2, 0.4):
        F = h.F + dF
        predicted = h.cycle_amplitude(F)
        x_eq = equilibrium(params.replace(F=F)).q[:2]
        x0 = 2 * np.real(predicted[0] / (2 * abs(h.q[0])) * h.q)
        y0 = np.concatenate([x_eq + x0[:2], [0.0], x0[2:]])
        run = integrate(params.replace(F=F), T, y0=y0, t_eval=t, rtol=1e-10, atol=1e-12)
        y = np.concatenate([run.theta, run.omega], axis=1).reshape(3, 2001, 4)
        A1, A2, A3 = np.ptp(y, axis=1) / 2
        measured = (A1 * A3 - A2**2) / (A1 + A3 - 2 * A2)
        implied.append(h.lyapunov * (predicted / measured) ** 2)
    np.testing.assert_allclose(2 * implied[0] - implied[1], h.lyapunov, rtol=1e-3)


def test_misaligned_skate_is_mirror_symmetric(misaligned_skate):
    """beta0 -> -beta0 is the mirror image (theta -> -theta): the same load, frequency and l1,
    while the quadratic terms change sign in each factor."""
    _, h = misaligned_skate
    mirror = hopf_point(default_parameters(beta0=-0.01))
    assert mirror.F == pytest.approx(h.F, rel=1e-12)
    assert mirror.lyapunov == pytest.approx(h.lyapunov, rel=1e-9)
    np.testing.assert_allclose(mirror.x0, -h.x0, atol=1e-12)


def test_violin_bow_misaligned_has_no_hopf_point():
    """beta0 != 0 makes X enter the violin bow's constraint ((L - X) sin beta0): X is no
    longer cyclic, the equilibria form a line through every X, and the reduced field on
    [theta, thetadot] does not describe the motion: hopf_point declines (None)."""
    assert hopf_point(default_parameters(constraint="violin", beta0=0.01)) is None


def test_first_lyapunov_of_a_textbook_system():
    """x' = -w y + f, y' = w x + g with quadratic and cubic f, g: Guckenheimer & Holmes's
    a = [f_xxx + f_xyy + g_xxy + g_yyy] / 16 + [f_xy (f_xx + f_yy) - g_xy (g_xx + g_yy)
    - f_xx g_xx + f_yy g_yy] / (16 w) (their Eq. (3.4.11)), derived symbolically here;
    Kuznetsov's l1 with <q, q> = 1 is 2 a / w (r = sqrt(2) |z| in polar form). The quadratic
    part is half of l1 here, so that a lost factor 2 on the J^-1 term shows."""
    import sympy as sp

    X, Y = sp.symbols("x y")
    w = 1.7
    f = 0.8 * X**2 - 1.1 * X * Y + 0.5 * Y**2 - 0.4 * X**3 + 0.3 * X * Y**2
    g = 0.6 * X**2 + 0.9 * X * Y - 0.7 * Y**2 + 0.2 * X**2 * Y - 0.5 * Y**3

    def d(e, *v):
        return float(sp.diff(e, *v).subs({X: 0, Y: 0}))

    cubic = (d(f, X, X, X) + d(f, X, Y, Y) + d(g, X, X, Y) + d(g, Y, Y, Y)) / 16
    quadratic = (
        d(f, X, Y) * (d(f, X, X) + d(f, Y, Y))
        - d(g, X, Y) * (d(g, X, X) + d(g, Y, Y))
        - d(f, X, X) * d(g, X, X)
        + d(f, Y, Y) * d(g, Y, Y)
    ) / (16 * w)
    assert abs(quadratic) > 0.3 * abs(cubic + quadratic)
    fx, gx = sp.lambdify((X, Y), f), sp.lambdify((X, Y), g)

    def field(x):
        return np.array([-w * x[1] + fx(x[0], x[1]), w * x[0] + gx(x[0], x[1])])

    l1, w0, *_ = first_lyapunov(field, np.zeros(2))
    assert w0 == pytest.approx(w, rel=1e-12)
    assert l1 == pytest.approx(2 * (cubic + quadratic) / w, rel=1e-9)


def test_an_ill_conditioned_critical_pair_gets_no_verdict_on_any_machine():
    """xi-tilde, skate, c_i = 421.7 alone (a point of Fig. 13's full grid): at the closed form's
    F_cr = 5.99e5 the critical eigenvalue's condition number is ~1e8, so that its dense
    eigenvalues carry about no digit (the pair came out at -9e-4 +- 1.09i on one machine, at
    +8e-3 +- 1.76i on another, where a real eigenvalue at -1.2e-3 then seemed nearest the axis and
    no Hopf point was found). What hopf_point promises there holds on every machine: the pair
    refined on the pencil, with the caveat and no verdict; l1 NaN in the scan (no verdict)."""
    import math

    from nhfmu.analysis.hopf import TRUST_RTOL
    from nhfmu.analysis.lyapunov import XI_TILDE, lyapunov_coefficient, single_damping_case

    value = 421.6965034285822
    F_cr = float(cf.flutter_load(XI_TILDE, [0.0, 0.0, value, 0.0]))
    hopf = hopf_point(single_damping_case(XI_TILDE, "skate", "ci", value), F_cr)
    assert hopf is not None and hopf.condition * tolerances.EPS > TRUST_RTOL
    assert not hopf.trusted and "ill-conditioned" in hopf.caveat and hopf.kind == "not trusted"
    assert math.isnan(lyapunov_coefficient(XI_TILDE, "skate", "ci", value))
