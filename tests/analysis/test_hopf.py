"""The Hopf point at the flutter load, and a simulation that proves the first Lyapunov
coefficient."""

import numpy as np
import pytest
from scipy.optimize import brentq

from nhfmu.analysis import closed_forms as cf
from nhfmu.analysis.hopf import hopf_point
from nhfmu.physics.dynamics import integrate
from nhfmu.physics.parameters import default_parameters, from_dimensionless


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


def test_limit_cycle_amplitude_matches_normal_form(hopf):
    """Slightly above F_cr (dF = 0.1) a long run started 25 % off the predicted cycle settles on
    an orbit whose amplitude in every coordinate matches 2 |q_j| sqrt(-Re(lambda)' dF / (l1 w0))."""
    constraint, h = hopf
    F = h.F + 0.1
    predicted = h.cycle_amplitude(F)
    x0 = 2 * np.real(1.25 * predicted[0] / (2 * abs(h.q[0])) * h.q)
    params = default_parameters(constraint=constraint, F=F)
    y0 = np.concatenate([x0[:2], [0.0], x0[2:]])
    T = 700.0
    run = integrate(params, T, y0=y0, t_eval=np.linspace(T - 60, T, 6001), rtol=1e-10, atol=1e-12)
    measured = np.concatenate([np.ptp(run.theta, axis=0), np.ptp(run.omega, axis=0)]) / 2
    np.testing.assert_allclose(measured, predicted, rtol=0.01)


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
