"""The N = 2 closed forms against the paper's printed formulas and the numeric general-N path."""

import math

import numpy as np
import pytest
from scipy.optimize import minimize_scalar

from nhfmu.analysis import closed_forms as cf
from nhfmu.analysis.stability import critical_loads
from nhfmu.physics.parameters import from_dimensionless

XI = [0.5, 15, 15, 50]


def test_undamped_closed_form():
    P0, D0 = cf.undamped_loads(XI)
    assert P0 == pytest.approx(20 / 723 * (3102 - math.sqrt(120482)), rel=1e-13)
    assert D0 == pytest.approx(20 / 723 * (3102 + math.sqrt(120482)), rel=1e-13)


def test_paper_single_damping_formulas():
    ci = np.linspace(0.1, 10, 7)
    np.testing.assert_allclose(
        cf.flutter_load(XI, [0, 0, ci, 0]), 64 / 723 * ci**2 + 4410529058 / 57927483, rtol=1e-12
    )
    ce = np.array([0.1, 1.0, 30.0, 500.0])
    paper = (
        11566752096
        + 25235 * ce**2
        - 721 * np.sqrt(245 * (5 * ce**2 + 1465344) * ce**2 + 40956144431616)
    ) / 169589580
    np.testing.assert_allclose(cf.flutter_load(XI, [0, 0, 0, ce]), paper, rtol=1e-10)
    assert cf.flutter_load(XI, [0, 0, 0, 1e7]) == pytest.approx(4 * (50 + 8) / 5, rel=1e-6)  # 46.4
    assert cf.divergence_load(XI, [0, 0, 1.5, 0]) == pytest.approx(108.916, abs=5e-4)


def test_ziegler_limits_of_single_sources():
    assert cf.ziegler_limit(math.pi / 2, math.pi / 2, 0, XI) == pytest.approx(76.1388, abs=5e-5)
    assert cf.ziegler_limit(math.pi / 2, math.pi / 2, math.pi / 2, XI) == pytest.approx(
        40.9964, abs=5e-5
    )
    assert cf.ziegler_limit(0, 0, 0, XI) == pytest.approx(24902 / 479, rel=1e-12)
    assert cf.ziegler_limit(math.pi / 2, 0, 0, XI) == pytest.approx(12694 / 247, rel=1e-12)
    # never above P0 anywhere on the 4-sphere (a grid of directions)
    phi = np.linspace(0, math.pi / 2, 13)
    grid = np.meshgrid(phi, phi, phi, indexing="ij")
    assert np.nanmax(cf.ziegler_limit(*grid, XI)) <= cf.undamped_loads(XI)[0] * (1 + 1e-12)


def test_directions_recovering_P0():
    """c_i - c_e: the paper's Eq. (82) and its exact maximiser (SM: phi3 = 0.944919...; the
    main text's 'phi3 ~ 0.995' disagrees with the SM's own closed form); c_tL - c_rL:
    phi1 ~ 0.771."""
    P0 = cf.undamped_loads(XI)[0]
    for f in (0.3, 0.8, 1.2):
        ct = 1 / math.tan(f)
        paper = 0.8 * (
            (576 * ct * (57927483 * ct + 10504342) + 240974002) / (54519984 * ct + 2826493)
            - 3
            * math.sqrt(2)
            * (12568 * ct + 721)
            * math.sqrt(34704 * ct * (11283138 * ct - 711833) + 987561353)
            / (54519984 * ct + 2826493)
        )
        assert cf.ziegler_limit(math.pi / 2, math.pi / 2, f, XI) == pytest.approx(paper, rel=1e-11)
    best3 = minimize_scalar(
        lambda f: -cf.ziegler_limit(math.pi / 2, math.pi / 2, f, XI),
        bounds=(0.5, 1.4),
        method="bounded",
        options={"xatol": 1e-10},
    )
    s = math.sqrt(120482)
    sm_phi3 = 2 * math.atan(
        (
            math.sqrt(15690571665841035300 * s + 26294588465714004524410)
            - 52150850614
            - 150434475 * s
        )
        / 144389423358
    )
    assert best3.x == pytest.approx(sm_phi3, abs=1e-5)
    assert -best3.fun == pytest.approx(P0, rel=1e-10)
    best1 = minimize_scalar(
        lambda f: -cf.ziegler_limit(f, 0, 0, XI),
        bounds=(0.3, 1.2),
        method="bounded",
        options={"xatol": 1e-10},
    )
    assert best1.x == pytest.approx(0.771, abs=5e-4)
    assert -best1.fun == pytest.approx(P0, rel=1e-10)


def test_vectorized_closed_form_matches_numeric_path_on_random_points():
    rng = np.random.default_rng(3)
    n = 12
    xi = [
        rng.uniform(0.1, 1, n),
        rng.uniform(0, 20, n),
        rng.uniform(0, 20, n),
        rng.uniform(1, 60, n),
    ]
    c = [rng.uniform(0, 2, n) for _ in range(4)]
    batch = cf.flutter_load(xi, c)
    for j in range(n):
        params = from_dimensionless([x[j] for x in xi], [v[j] for v in c])
        numeric = critical_loads(params, divergence=False).flutter
        assert batch[j] == pytest.approx(numeric, rel=1e-8)
