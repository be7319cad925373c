"""The continuum-limit figure (beyond the paper): its limit, its registration, its files."""

import csv
from functools import cache

import pytest

from nhfmu.figures import continuum, registry
from nhfmu.figures.base import Settings
from nhfmu.figures.gallery import run_figures


@cache
def flutter_point(N: int, rod: bool = False) -> dict:
    """The undamped chain's flutter point, computed once for the tests that share it."""
    return continuum.flutter_point(N, 0.0, rod)


def test_richardson_limit_of_the_undamped_column_is_becks():
    """N = 128, 160, 200 extrapolated in 1/N: 20.051 (Beck's 20.05) and omega = 11.016 rad/s,
    to the three decimals the figure prints; N = 200 itself is 0.5 % below."""
    rows = [flutter_point(N) for N in (128, 160, 200)]
    bars = [r["N"] for r in rows]
    load = continuum.richardson(bars, [r["load"] for r in rows])
    omega = continuum.richardson(bars, [r["omega"] for r in rows])
    assert load == pytest.approx(20.051, abs=5e-4)
    assert load == pytest.approx(continuum.BECK, rel=1e-4)
    assert omega == pytest.approx(11.016, abs=5e-4)
    assert rows[-1]["load"] == pytest.approx(0.995 * load, rel=1e-3)


def test_the_uniform_rod_converges_to_becks_load_like_the_point_masses():
    """Bars with a uniform rod's rotary inertia (J = m l^2 / 12): N = 128, 160, 200 extrapolated
    give Beck's 20.05 again, within 1e-4 of the point masses' limit (the rotary inertia of a bar
    of length 1/N is an O(1/N^2) effect on the flutter load), at the same first-order rate
    (measured: r = 1.001 against 0.996), each N's load a little below the point masses' (the
    added inertia lowers it: 19.95058 against 19.95102 at N = 200)."""
    bars = (128, 160, 200)
    rod = [flutter_point(N, rod=True) for N in bars]
    points = [flutter_point(N) for N in bars]
    limits, rates = [], []
    for rows in (rod, points):
        limit = continuum.richardson(bars, [r["load"] for r in rows])
        limits.append(limit)
        rates.append(continuum.convergence_rate(bars, [r["load"] for r in rows], limit))
    assert limits[0] == pytest.approx(continuum.BECK, rel=1e-4)
    assert limits[0] == pytest.approx(limits[1], abs=1e-4)
    assert rates[0] == pytest.approx(1.0, abs=0.02) and rates[1] == pytest.approx(1.0, abs=0.02)
    assert all(r["load"] < q["load"] for r, q in zip(rod, points, strict=True))
    assert all(r["rod"] and not q["rod"] for r, q in zip(rod, points, strict=True))


def test_convergence_rate_of_a_power_law():
    bars = (10, 20, 40)
    assert continuum.convergence_rate(bars, [3 + 2 / n**1.5 for n in bars], 3) == pytest.approx(1.5)


def test_richardson_removes_first_and_second_order_terms():
    bars = (10, 20, 40)
    assert continuum.richardson(bars, [3 + 2 / n - 5 / n**2 for n in bars]) == pytest.approx(3)


def test_figure_is_registered_and_made(tmp_path):
    """``nhfmu figures --only continuum --quick`` (N = 2 ... 32): one PNG, one CSV with every
    chain three times (point masses undamped and damped, the uniform rod undamped), the Hopf type
    of each damped chain, the limits' numbers and rates."""
    (fig,) = registry.select(["continuum"])
    assert fig is continuum.FIGURE and registry.select(["15"]) == [fig]
    assert len(fig.tasks(Settings(quick=True))) == 3 * len(continuum.QUICK_BARS)
    (made,) = run_figures(
        tmp_path, only=["continuum"], quick=True, scheduler="serial", progress=False
    )
    assert made.pngs[0].name.startswith("fig15_") and made.pngs[0].stat().st_size > 20_000
    with open(made.csvs[0]) as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 3 * len(continuum.QUICK_BARS)
    damped = [r for r in rows if float(r["ci_Nms"]) > 0]
    assert {r["hopf"] for r in damped} <= {"supercritical", "subcritical", "not trusted"}
    assert [r["bars"] for r in rows].count("uniform rod") == len(continuum.QUICK_BARS)
    quantities = [n.quantity for n in made.numbers]
    assert "continuum flutter load, undamped" in quantities
    rod = {n.quantity: n.value for n in made.numbers}[
        "continuum flutter load, uniform rod (J = m l^2/12), undamped"
    ]
    assert rod == pytest.approx(continuum.BECK, rel=2e-3)  # N = 8, 16, 32: 20.055
    assert "flutter_load_N" in rows[0] and "omega_rad_s" in rows[0]
