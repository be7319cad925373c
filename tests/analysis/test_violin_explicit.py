"""The violin bow's explicit equilibrium (``violin_solution``) by itself, before any Newton polish:
it must satisfy the static equations to rounding. Both users polish it (``equilibrium``,
``equilibria``), and the polish repaired a wrong first hinge in the cases tested before (writing
tan(beta0) for sin(beta0) in theta_1 where |beta0| > 0.5 passed the suite); in longer chains at
large |beta0| it does not, and then ``equilibria`` returned [] and ``equilibrium`` raised."""

import math

import numpy as np
import pytest

from nhfmu.analysis.equilibria import block_load, equilibrium, violin_solution
from nhfmu.analysis.equilibrium_set import equilibria
from nhfmu.physics.parameters import default_parameters

EPS = np.finfo(float).eps

#: (N, beta0, X, overrides): short and long chains, small and large |beta0|, wound ones, both loads
CASES = [
    (2, 0.3, 0.0, {}),  # the issue-era case: theta_2 wound to 5.62 rad
    (2, -1.2, 0.0, {}),
    (3, 0.8, 0.0, {"F": 20.0}),
    (5, 1.0, 0.0, {"F": 30.0}),
    (7, 0.9, 0.0, {"F": 5.0}),
    (4, -0.7, 0.05, {"loading": "spring", "Delta": 0.4}),
    (6, 1.3, -0.1, {"loading": "spring", "Delta": 0.2, "K": 40.0}),
]


def static_rows(params, beta0, X, theta, p):
    """The terms of the paper's static equations (Eq. (24)) of the violin bow, written out here:
    hinge row i: k_i d_i - k_{i+1} d_{i+1} + p a_i (d_i = theta_i - theta_{i-1}, d_{N+1} = 0), the
    X row: -P + p a_X, with a_i = l_i sin(beta0 - theta_i) for i < N, a_N = (L - X) sin(beta0) -
    sum_{i<N} a_i (Eq. (14), the exact coefficient of the misaligned cylinder through (L, 0)) and
    a_X = cos(beta0). Returns the residuals and the largest term of each row."""
    k, l = np.append(params.k, 0.0), np.asarray(params.l)
    d = np.append(np.diff(np.concatenate([[0.0], theta])), 0.0)
    inner = l[:-1] * np.sin(beta0 - theta[:-1])
    a = np.append(inner, (l.sum() - X) * math.sin(beta0) - inner.sum())
    P = block_load(params, X)
    N = params.N
    terms = np.stack([k[:N] * d[:N], -k[1:] * d[1:], p * a])  # 3 x N
    residual = np.append(terms.sum(axis=0), -P + p * math.cos(beta0))
    scale = np.append(np.abs(terms).max(axis=0), max(abs(P), abs(p * math.cos(beta0))))
    # the a_N term sums N terms: its own size bounds its rounding, not the size of the result
    scale[N - 1] = max(scale[N - 1], abs(p) * (np.abs(inner).sum() + abs(l.sum() - X)))
    return residual, scale


@pytest.mark.parametrize("N, beta0, X, overrides", CASES)
def test_the_explicit_solution_holds_to_rounding_unpolished(N, beta0, X, overrides):
    """Each row's residual within rounding of the row's largest term: the recursion takes a
    handful of operations per hinge, and an error of theta_j of eps |theta_j| enters
    sin(beta0 - theta_j) absolutely, so the bound is 8 N eps (1 + max |theta|) of the scale."""
    params = default_parameters(N, constraint="violin", **overrides)
    theta, p = violin_solution(params, beta0, block_load(params, X), X)
    residual, scale = static_rows(params, beta0, X, theta, p)
    bound = 8 * N * EPS * (1.0 + np.abs(theta).max())
    assert np.all(np.abs(residual) <= bound * scale), (residual / scale, bound)
    assert p == block_load(params, X) / math.cos(beta0)


@pytest.mark.parametrize("N, beta0, F", [(5, 1.0, 30.0), (7, 0.9, 5.0)])
def test_long_chains_at_large_beta0_through_equilibria_and_equilibrium(N, beta0, F):
    """The issue's two cases through both public entries: one equilibrium each, the explicit one
    (polishing moves it by rounding only), holding the static equations."""
    params = default_parameters(N, constraint="violin", beta0=beta0, F=F)
    theta, p = violin_solution(params, beta0, F, 0.0)
    (only,) = equilibria(params, 0.0, beta0)
    followed = equilibrium(params)
    for e in (only, followed):
        np.testing.assert_allclose(e.q[:-1], theta, rtol=0, atol=1e-12 * (1 + np.abs(theta).max()))
        assert e.p == pytest.approx(p, rel=1e-12)
        residual, scale = static_rows(params, beta0, 0.0, e.q[:-1], e.p)
        assert np.all(np.abs(residual) <= 1e-12 * scale.max())
