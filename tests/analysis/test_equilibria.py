"""Every equilibrium at a prescribed block position (the paper's Fig. 7), at any winding of the
hinges, checked independently: the static equations from a separately written potential and the
tip kinematics, random multi-start searches on the paper's equations written out here that find
nothing new (also far beyond one turn), the one-bar skate's scalar equation, continuation in the
load, and stability from the paper's bordered pencil."""

import math

import numpy as np
import pytest
from scipy.linalg import eig
from scipy.optimize import brentq, root

from nhfmu.analysis.equilibria import equilibrium
from nhfmu.analysis.equilibrium_set import SAMPLES_PER_TURN, equilibria, search_range
from nhfmu.analysis.stability import linear_model
from nhfmu.errors import EquilibriumError, ParameterError
from nhfmu.physics.parameters import default_parameters

#: Fig. 7: N = 7 uniform bars, equal k_i, skate, spring, X = 0, K L Delta / k and beta0
FIG7 = {"upper": (0.1, math.pi / 4), "lower": (1.5, math.pi / 2)}


def fig7_case(name):
    load, beta0 = FIG7[name]
    base = default_parameters(7).replace(k=[1.0] * 7, loading="spring")
    return base.replace(Delta=load / base.K), beta0  # L = k = 1


@pytest.fixture(scope="module", params=list(FIG7))
def fig7(request):
    params, beta0 = fig7_case(request.param)
    return request.param, params, beta0, equilibria(params, 0.0, beta0, max_hinge_rotation=math.pi)


def potential_gradient_by_hand(params, q, h=1e-6):
    """grad V by central differences of V = 1/2 sum k_i (theta_i - theta_{i-1})^2 + 1/2 K (X -
    Delta)^2, written here without the library."""

    def V(q):
        rot = np.diff(np.concatenate([[0.0], q[:-1]]))
        return 0.5 * np.dot(params.k, rot**2) + 0.5 * params.K * (q[-1] - params.Delta) ** 2

    return np.array([(V(q + h * e) - V(q - h * e)) / (2 * h) for e in np.eye(len(q))])


def skate_constraint_by_hand(params, beta0, q, h=1e-6):
    """a_k = (d r_L / d q_k) . e: the tip's velocity along e = (cos, sin)(theta_N + beta0) is
    zero (the paper's definition of the skate), with r_L differentiated numerically."""

    def tip(q):
        th = q[:-1]
        return np.array([q[-1] + np.dot(params.l, np.cos(th)), np.dot(params.l, np.sin(th))])

    phi = q[-2] + beta0
    e = np.array([math.cos(phi), math.sin(phi)])
    return np.array([(tip(q + h * u) - tip(q - h * u)) @ e / (2 * h) for u in np.eye(len(q))])


def bordered_pencil_growth(lin):
    """The largest real part of the finite non-zero roots of the paper's bordered determinant,
    det [M w^2 + C w + K + pG, w; w w^T, 0] = 0, as one generalized eigenproblem in (q, w q, p)."""
    n = len(lin.w)
    Z, I = np.zeros((n, n)), np.eye(n)
    col, row = lin.w[:, None], lin.w[None, :]
    A = np.block(
        [[lin.K + lin.p * lin.G, lin.C, col], [Z, I, 0 * col], [0 * row, row, np.zeros((1, 1))]]
    )
    B = np.block([[Z, -lin.M, 0 * col], [I, Z, 0 * col], [0 * row, 0 * row, np.zeros((1, 1))]])
    lam = eig(A, B, right=False)
    lam = lam[np.isfinite(lam) & (np.abs(lam) > 1e-9)]
    assert len(lam) == 2 * (n - 1)  # 2N non-trivial roots
    return float(lam.real.max())


def test_static_equations_hold_from_the_energies(fig7):
    _, params, beta0, found = fig7
    assert len(found) >= 2
    for e in found:
        assert e.X == 0.0
        residual = potential_gradient_by_hand(params, e.q) + e.p * skate_constraint_by_hand(
            params, beta0, e.q
        )
        assert np.max(np.abs(residual)) < 1e-7 * (1 + abs(e.p))
        assert np.max(np.abs(np.diff(np.concatenate([[0.0], e.theta])))) < math.pi


def static_equations(params, beta0, X=0.0):
    """f(z), z = [theta, p]: the paper's equilibrium equations (Eq. (24)) written out here, the
    hinge rows k_i d_i - k_{i+1} d_{i+1} + p a_i and the X row -P + p a_X, with a(q) of the
    skate (Eq. (10)) or of the violin bow (Eq. (14), the exact coefficient (L - X) sin beta0 of
    its last row)."""
    N = params.N
    k, l = np.append(params.k, 0.0), np.asarray(params.l)
    P = params.K * (params.Delta - X) if params.loading == "spring" else params.F

    def f(z):
        theta, p = z[:N], z[N]
        hinge = np.append(np.diff(np.concatenate([[0.0], theta])), 0.0)
        if params.constraint == "skate":
            phi = theta[-1] + beta0
            a, a_X = l * np.sin(phi - theta), math.cos(phi)
        else:
            inner = l[:-1] * np.sin(beta0 - theta[:-1])
            a = np.append(inner, (l.sum() - X) * math.sin(beta0) - inner.sum())
            a_X = math.cos(beta0)
        return np.append(k[:N] * hinge[:N] - k[1:] * hinge[1:] + p * a, -P + p * a_X)

    return f


def multistart(params, beta0, found, starts, hinge_span, p_max=math.inf, seed=7):
    """Newton (scipy hybr) on ``static_equations`` from random starts, hinge rotations uniform in
    +-hinge_span: every solution reached within the range (|p| <= p_max, every hinge within
    hinge_span) must be one of ``found``; returns the indices of those reached."""
    N, rng = params.N, np.random.default_rng(seed)
    f = static_equations(params, beta0)
    known = np.array([np.append(e.theta, e.p) for e in found]).reshape(-1, N + 1)
    scale = max(1.0, max(params.k))
    P = params.K * params.Delta if params.loading == "spring" else params.F
    reached = set()
    for _ in range(starts):
        start = np.cumsum(rng.uniform(-hinge_span, hinge_span, N))
        if params.constraint == "skate":
            cos = math.cos(start[-1] + beta0)
            p0 = P / math.copysign(max(abs(cos), 0.05), cos) if P else rng.uniform(-p_max, p_max)
        else:
            p0 = P / math.cos(beta0)
        z = root(f, np.append(start, p0), method="hybr", tol=1e-13).x
        if not np.all(np.isfinite(z)) or np.max(np.abs(f(z))) > 1e-9 * scale * (1 + abs(z[N])):
            continue
        if (
            abs(z[N]) > p_max
            or np.max(np.abs(np.diff(np.concatenate([[0.0], z[:N]])))) > hinge_span
        ):
            continue
        distance = np.max(np.abs(known - z), axis=1) if len(known) else np.array([np.inf])
        assert distance.min() < 1e-6 * (1 + np.abs(z).max()), f"an equilibrium ours missed: {z}"
        reached.add(int(distance.argmin()))
    return reached


def test_random_multistart_search_finds_nothing_new(fig7):
    """200 random starts in the half-turn box of Fig. 7: every in-box solution reached is ours."""
    _, params, beta0, found = fig7
    assert len(multistart(params, beta0, found, 200, math.pi)) >= 4


#: misaligned cases whose equilibria lie beyond one turn: (N, constraint, beta0, overrides)
WOUND = {
    "violin, N = 2, beta0 = 0.3 (the issue's case)": (2, "violin", 0.3, {}),
    "violin, N = 2, beta0 = -1.2": (2, "violin", -1.2, {}),
    "violin, N = 3, beta0 = 0.8, F = 20": (3, "violin", 0.8, {"F": 20.0}),
    "skate, N = 2, beta0 = 0.3": (2, "skate", 0.3, {}),
    "skate, N = 2, beta0 = 1.0": (2, "skate", 1.0, {}),
    "skate, N = 3, beta0 = -0.5, spring": (3, "skate", -0.5, {"loading": "spring", "Delta": 0.3}),
}


@pytest.fixture(scope="module", params=list(WOUND))
def wound(request):
    N, constraint, beta0, overrides = WOUND[request.param]
    params = default_parameters(N, constraint=constraint, **overrides)
    return request.param, params, beta0, equilibria(params, 0.0, beta0)


def test_wound_equilibria_hold_and_lie_beyond_half_a_turn(wound):
    """Every equilibrium found satisfies the equations written out here, lies in the stated range
    (the skate's range bounds each hinge as its rows sum: |k_i d_i| <= |p| sum_{j >= i} l_j),
    and every one has a hinge wound beyond half a turn: the old one-turn box found none."""
    _, params, beta0, found = wound
    searched = search_range(params, 0.0, beta0)
    f = static_equations(params, beta0)
    assert found
    reach = np.cumsum(np.asarray(params.l)[::-1])[::-1]
    for e in found:
        assert np.max(np.abs(f(np.append(e.theta, e.p)))) < 1e-9 * max(params.k) * (1 + abs(e.p))
        assert searched.contains(e) and abs(e.p) <= searched.max_reaction
        if params.constraint == "skate":
            moments = np.abs(np.asarray(params.k) * e.hinge_rotations)
            assert np.all(moments <= abs(e.p) * reach * (1 + 1e-12))
    assert min(np.abs(e.hinge_rotations).max() for e in found) > math.pi


def test_wound_equilibria_against_an_independent_solve(wound):
    """The violin bow: its one equilibrium is what continuation in the load from the straight
    column reaches on the equations written out here, and no random start anywhere up to eight
    turns per hinge converges to another. The skate: random starts spread over the whole range
    searched reach only equilibria we found, and most of them."""
    _, params, beta0, found = wound
    if params.constraint == "violin":
        (only,) = found
        f = static_equations(params, beta0)
        z = np.zeros(params.N + 1)
        for F in np.linspace(0.0, params.F, 801)[1:]:  # continuation in the dead load
            z = root(static_equations(params.replace(F=F), beta0), z, method="hybr", tol=1e-13).x
        assert np.max(np.abs(f(z))) < 1e-8
        np.testing.assert_allclose(z, np.append(only.theta, only.p), rtol=1e-9, atol=1e-9)
        multistart(params, beta0, found, 300, 16 * math.pi)
        return
    searched = search_range(params, 0.0, beta0)
    span = max(searched.hinge_bounds)
    reached = multistart(params, beta0, found, 600, span, p_max=searched.max_reaction)
    assert len(reached) >= 0.5 * len(found), (len(reached), len(found))


def test_the_issue_s_misaligned_violin_bow():
    """``nhfmu equilibria --set constraint=violin --set beta0=0.3`` found nothing; ``nhfmu
    analyze`` gives q = (-0.51951, 5.62326, 0) at p = 87.8976 (the second hinge turned by
    6.14 rad): it is the one equilibrium, at any winding."""
    params = default_parameters(2, constraint="violin")
    (only,) = equilibria(params, 0.0, 0.3)
    np.testing.assert_allclose(only.q, [-0.51951, 5.62326, 0.0], atol=5e-6)
    assert only.p == pytest.approx(87.8976, abs=5e-5)
    assert only.p == pytest.approx(params.F / math.cos(0.3), rel=1e-12)
    assert search_range(params, 0.0, 0.3).describe() == "the unique equilibrium at any winding"


def test_one_bar_skate_against_its_scalar_equation():
    """N = 1: the rows reduce to k theta cos(theta + beta0) = -P l sin(beta0) with
    p = -k theta / (l sin beta0): infinitely many roots (one near every zero of the cosine), so
    |p| <= p_max is |theta| <= p_max l |sin beta0| / k; every root there, found here by a dense
    scan of that scalar equation, is one of ours and no other."""
    params = default_parameters(1).replace(F=10.0)
    k, l, P, beta0, p_max = params.k[0], params.l[0], params.F, 0.4, 3000.0
    limit = p_max * l * abs(math.sin(beta0)) / k

    def g(theta):
        return k * theta * np.cos(theta + beta0) + P * l * math.sin(beta0)

    grid = np.linspace(-limit, limit, 2_000_001)
    values = g(grid)
    roots = [
        brentq(g, grid[j], grid[j + 1], xtol=1e-14)
        for j in np.nonzero(np.sign(values[:-1]) != np.sign(values[1:]))[0]
    ]
    found = equilibria(params, 0.0, beta0, max_reaction=p_max)
    assert len(found) == len(roots) >= 10
    np.testing.assert_allclose(sorted(e.theta[0] for e in found), sorted(roots), atol=1e-10)
    for e in found:
        assert e.p == pytest.approx(-k * e.theta[0] / (l * math.sin(beta0)), rel=1e-10)
    # the default ranges: reactions up to twice the load, and the hinge within half a turn
    default = [e.p for e in equilibria(params, 0.0, beta0)]
    expected = [e.p for e in found if abs(e.p) <= 2 * P or abs(e.theta[0]) <= math.pi]
    np.testing.assert_allclose(default, expected, rtol=1e-12)


def test_the_scan_is_converged():
    """Four times the samples find the same equilibria (the step adapts to the fastest sine
    argument; the one-turn scan's fixed step missed 31 of Fig. 7's 42 in the upper case, and a
    sixteenth of our default misses some in each of these cases)."""
    for params, beta0, bounds in (
        (fig7_case("lower")[0], math.pi / 2, {"max_hinge_rotation": math.pi}),
        (default_parameters(2), 1.0, {}),
        (default_parameters(3).replace(loading="spring", Delta=0.3), -0.5, {}),
    ):
        once = equilibria(params, 0.0, beta0, **bounds)
        finer = equilibria(params, 0.0, beta0, samples_per_turn=4 * SAMPLES_PER_TURN, **bounds)
        assert len(once) == len(finer) >= 2

        def ordered(found):
            return sorted((e.p, *e.q) for e in found)

        np.testing.assert_allclose(ordered(once), ordered(finer), atol=1e-9)


def test_unloaded_skate_winds_only_with_a_reaction_across_the_guide():
    """P = 0 (the block where the spring is relaxed): p cos(phi) = 0, so an equilibrium is the
    straight column (p = 0) or has its reaction perpendicular to the guide (cos phi = 0), found
    along those lines; multistart finds nothing else."""
    params = fig7_case("lower")[0].replace(Delta=0.0)
    found = equilibria(params, 0.0, 0.3, max_reaction=20.0)
    assert len(found) >= 5 and np.all(found[0].theta == 0.0) and found[0].p == 0.0
    for e in found[1:]:
        assert abs(math.cos(e.theta[-1] + 0.3)) < 1e-12 and e.stable is None
    assert len(multistart(params, 0.3, found, 300, math.pi, p_max=20.0)) >= 3


def test_bounds_are_checked():
    params = default_parameters(2)
    for name in ("max_reaction", "max_hinge_rotation"):
        for value in (0.0, -1.0, math.nan):
            with pytest.raises(ParameterError, match=name):
                equilibria(params, 0.0, 0.3, **{name: value})
    # twelve bars under 50 N: the hinges wind too fast to sample in memory, refused in time
    with pytest.raises(EquilibriumError, match="narrow it with max_reaction"):
        equilibria(default_parameters(12).replace(F=50.0), 0.0, 0.5)


def test_stability_from_the_bordered_pencil(fig7):
    _, params, beta0, found = fig7
    for e in found:
        growth = bordered_pencil_growth(linear_model(params, e, beta0=beta0))
        assert (growth <= 1e-9) == e.stable
        assert growth == pytest.approx(float(e.eigenvalues.real.max()), abs=1e-8)


def test_fig7_case_numbers(fig7):
    """The near-straight solution of the upper case (a mild compression, stable) and the mirror
    pairs of the lower one (beta0 = pi/2: (theta, p) -> (-theta, -p) maps equilibria onto
    equilibria with the same spectrum)."""
    name, params, beta0, found = fig7
    if name == "upper":
        first = found[0]
        assert first.stable and 0 < first.p < 0.2 and np.all(first.theta < 0)
        assert len(found) == 42  # the one-turn scan's fixed step found 11 of them
    else:
        assert len(found) == 16
        for e in found:
            mirror = [m for m in found if np.max(np.abs(m.theta + e.theta)) < 1e-8]
            assert len(mirror) == 1 and mirror[0].p == pytest.approx(-e.p, rel=1e-10)
            np.testing.assert_allclose(
                np.sort_complex(mirror[0].eigenvalues), np.sort_complex(e.eigenvalues), atol=1e-9
            )


@pytest.mark.parametrize("constraint", ["skate", "violin"])
@pytest.mark.parametrize("loading", ["dead", "spring"])
def test_aligned_constraint_has_only_the_straight_equilibrium(constraint, loading):
    """beta0 = 0: the straight column is the unique equilibrium (paper, Appendix B), p = load."""
    params = default_parameters(
        7, constraint=constraint, loading=loading, F=30.0, K=100.0, Delta=0.3
    )
    (only,) = equilibria(params, X=0.05)
    np.testing.assert_array_equal(only.theta, 0.0)
    load = 30.0 if loading == "dead" else 100.0 * (0.3 - 0.05)
    assert only.p == pytest.approx(load, rel=1e-14)


def test_misaligned_violin_is_unique_and_matches_the_paper_and_the_branch():
    params = default_parameters(2, constraint="violin", beta0=math.pi / 100, F=80.0)
    (only,) = equilibria(params)
    np.testing.assert_allclose(only.theta, [-0.050282, 0.701512], atol=1e-6)  # paper, Sec. 6.2
    np.testing.assert_allclose(only.q, equilibrium(params).q, atol=1e-12)
    assert only.stable is False  # beyond its flutter load 78.27


def test_the_followed_branch_is_among_the_equilibria():
    params = default_parameters(3, beta0=0.2, F=8.0)
    branch = equilibrium(params)
    found = equilibria(params)
    assert min(np.max(np.abs(e.q - branch.q)) for e in found) < 1e-10


def test_beta0_half_pi_is_static_only():
    with pytest.raises(ParameterError, match="beta0"):
        default_parameters(2, beta0=math.pi / 2)  # the dynamics stay refused
    params, _ = fig7_case("lower")
    with pytest.raises(ParameterError, match=r"beta0 = 1\.6 .*1\.5708"):
        equilibria(params, 0.0, 1.6)
    with pytest.raises(ParameterError, match="violin"):
        equilibria(params.replace(constraint="violin"), 0.0, math.pi / 2)
    unloaded = equilibria(params.replace(Delta=0.0), 0.0, math.pi / 2)  # hinges up to pi
    assert np.all(unloaded[0].theta == 0.0)  # the straight skate across the guide, and ...
    assert len(unloaded) > 1 and all(e.stable is None for e in unloaded)  # ... wound, a_X = 0
