"""python-control analysis of the exported state space and the LQR design (its run on the FMU:
tests/fmu/test_experiments.py)."""

import numpy as np
import pytest

from nhfmu.analysis.stability import critical_loads, eigenvalues  # noqa: E402
from nhfmu.linear.control import (  # noqa: E402
    load_crossings,
    lqr_design,
    modal_table,
    pair_controllability,
    pole_paths,
)
from nhfmu.linear.statespace import linearize  # noqa: E402
from nhfmu.physics.parameters import default_parameters, from_dimensionless  # noqa: E402

XI_HAT = (0.5, 15.0, 15.0, 50.0)


@pytest.mark.parametrize(
    "ci, flutter, divergence", [(0.0, 76.2073, 95.4109), (1.5, 76.33797, 108.9157)]
)
def test_crossings_of_the_pole_paths_sit_at_the_critical_loads(ci, flutter, divergence):
    params = from_dimensionless(XI_HAT, (0.0, 0.0, ci, 0.0), N=2)
    cross = load_crossings(params, 130.0, scan=130)
    ref = critical_loads(params)
    assert cross.flutter_p == pytest.approx(ref.flutter, rel=1e-9)
    assert cross.divergence_p == pytest.approx(ref.divergence, rel=1e-9)
    assert cross.flutter_p == pytest.approx(flutter, abs=1e-4)  # the paper's digits
    assert cross.divergence_p == pytest.approx(divergence, abs=1e-4)


def test_pole_paths_are_continuous_and_match_the_library():
    params = from_dimensionless(XI_HAT, (0.0, 0.0, 1.5, 0.0), N=2)
    loads = np.linspace(0.0, 130.0, 66)
    pp = pole_paths(params, loads)
    assert pp.poles.shape == (66, 4)
    assert np.allclose(pp.reactions, loads)
    for k in (0, 20, 40, 65):
        ref = eigenvalues(params.replace(F=loads[k]))
        got = np.sort_complex(pp.poles[k])
        assert np.max(np.abs(got - np.sort_complex(ref))) < 1e-9
    # beyond divergence: two real poles in the right half-plane
    last = pp.poles[-1]
    assert np.sum((last.real > 0) & (np.abs(last.imag) < 1e-9)) == 2


def test_modal_table_at_a_stable_load():
    sys = linearize(default_parameters(F=50.0))
    modes = modal_table(sys)
    lam = eigenvalues(default_parameters(F=50.0))
    assert len(modes) == 4
    for m in modes:
        assert m.natural_frequency == pytest.approx(abs(m.pole), rel=1e-12)
        assert m.damping_ratio == pytest.approx(-m.pole.real / abs(m.pole), rel=1e-12)
        assert np.min(np.abs(lam - m.pole)) < 1e-9
    zetas = sorted({round(m.damping_ratio, 6) for m in modes})
    assert zetas == pytest.approx([0.209406, 0.245332], abs=1e-6)


def test_controllability_and_observability_of_each_pair():
    sys = linearize(default_parameters(F=50.0))
    tests = pair_controllability(sys)
    assert len(tests) == 3 * 6
    for (u, y), t in tests.items():
        # torques reach every mode; on the straight column F_in only changes the reaction
        assert t.controllable == (u != "F_in"), (u, y)
        # p changes at first order only through F_in (D), never through the state (beta0 = 0)
        assert t.observable == (y != "p"), (u, y)
    assert tests[("F_in", "theta[1]")].ctrb_rank == 0
    assert tests[("torque[1]", "theta[2]")].min_modal_controllability > 1e-3
    # misaligned skate: the reaction now sees the motion
    mis = pair_controllability(linearize(default_parameters(beta0=0.1, F=10.0)))
    assert mis[("torque[1]", "p")].observable and mis[("F_in", "theta[1]")].controllable


def test_controllability_with_X_as_a_state():
    sys = linearize(default_parameters(loading="spring", Delta=0.5))
    assert sys.nstates == 5
    t = pair_controllability(sys)[("torque[1]", "theta[2]")]
    assert t.n == 4 and t.controllable and t.observable
    assert t.ctrb_rank == 4  # the trivial mode (the invariant w . q) is out of reach of any input


def test_lqr_stabilizes_at_one_and_a_half_flutter_loads():
    d = lqr_design()
    F_cr = critical_loads(default_parameters()).flutter
    assert d.params.F == pytest.approx(1.5 * F_cr, rel=1e-12)
    assert d.input == "torque[1]" and d.K.shape == (1, 4)
    assert np.sum(d.open_poles.real > 0) == 2  # past divergence: two real unstable poles
    assert np.all(d.closed_poles.real < -0.28)
    assert np.allclose(
        np.sort(d.closed_loop().poles().real), np.sort(d.closed_poles.real), atol=1e-9
    )
    assert np.all(d.sampled_poles(0.01).real < 0)
    fast = lqr_design(alpha=0.5)
    assert np.all(fast.closed_poles.real < -0.5)
