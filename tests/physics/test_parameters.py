"""The single parameter description: defaults, overrides, errors that name the parameter."""

import math
import pickle

import pytest

from nhfmu.physics.parameters import (
    PARAMETER_SPECS,
    ParameterError,
    default_parameters,
    dimensionless,
    from_dimensionless,
)


def test_defaults_are_the_headline_case():
    p = default_parameters()
    assert dimensionless(p)["xi"] == (0.5, 15.0, 15.0, 50.0)
    assert dimensionless(p)["c"] == (0.0, 0.0, 1.5, 0.0)
    assert p.F == pytest.approx(1.1 * 76.33797, rel=1e-9)
    assert dimensionless(p)["T"] == 1.0
    p5 = default_parameters(5)
    assert p5.l == (0.2,) * 5 and p5.k == (50.0, 1.0, 1.0, 1.0, 1.0) and p5.d == (0.1,) * 5


def test_overrides_by_name_and_pickling():
    p = default_parameters().replace({"m[1]": 2, "constraint": "violin", "F": 10})
    assert p.m == (2.0, 0.5) and p.constraint == "violin" and p.F == 10.0
    assert default_parameters(constraint=2).constraint == "violin"
    assert pickle.loads(pickle.dumps(p)) == p
    assert p.value("m[1]") == 2.0
    assert from_dimensionless([0.5, 15, 15, 50], [0, 0, 1.5, 0]) == default_parameters()


@pytest.mark.parametrize(
    "override, name",
    [
        ({"m[1]": -1}, "m[1]"),
        ({"k[2]": 0}, "k[2]"),
        ({"beta0": math.pi / 2}, "beta0"),
        ({"F": math.nan}, "F"),
        ({"loading": "spring", "K": 0}, "K"),
        ({"ci": -0.1}, "ci"),
        ({"d[2]": 0.6}, "d[2]"),
        ({"l[1]": 0}, "l[1]"),
        ({"constraint": "wheel"}, "constraint"),
        ({"N": 0}, "N"),
        ({"N": 2.5}, "N"),
        ({"m[3]": 1}, "m[3]"),
        ({"bogus": 1}, "bogus"),
        ({"IrL": math.inf}, "IrL"),
        ({"J[2]": -1e-3}, "J[2]"),
        ({"J[1]": math.nan}, "J[1]"),
    ],
)
def test_bad_values_name_the_parameter_and_range(override, name):
    with pytest.raises(ParameterError) as err:
        default_parameters().replace(override)
    assert err.value.name == name
    assert name in str(err.value) and ("allowed" in str(err.value) or "expected" in str(err.value))


def test_singular_mass_matrix_is_rejected():
    from nhfmu.physics.model import Column

    with pytest.raises(ParameterError, match="singular"):
        Column(default_parameters(m=[0.0, 0.0], ML=0.0, IrL=0.0))


def test_every_spec_has_unit_description_and_valid_default():
    for spec in PARAMETER_SPECS:
        assert spec.unit and spec.description
        spec.check(spec.default_for(3, 1))


def test_physics_page_parameter_table_is_generated_from_the_description():
    from pathlib import Path

    from nhfmu.physics.parameters import parameters_table_markdown

    page = (Path(__file__).resolve().parents[2] / "docs" / "physics.md").read_text()
    assert parameters_table_markdown(2) in page


# --- the default load of N bars (issue 9: N = 3 diverged with the N = 2 load) --------------------
def test_default_flutter_loads_are_those_of_the_stability_analysis():
    """Every entry of the table in nhfmu.physics.parameters (physics cannot import the analysis)
    is the flutter load critical_loads finds for the default column, to its 7 digits; the column
    flutters before it diverges, and the default load is 1.1 times the flutter load."""
    from nhfmu.analysis.stability import critical_loads
    from nhfmu.physics.parameters import DEFAULT_FLUTTER_LOADS

    assert sorted(DEFAULT_FLUTTER_LOADS) == list(range(2, 13))
    for N, tabled in DEFAULT_FLUTTER_LOADS.items():
        params = default_parameters(N)
        loads = critical_loads(params)
        assert tabled == pytest.approx(loads.flutter, rel=6e-7), N
        assert loads.divergence > 1.3 * loads.flutter, N
        assert params.F == pytest.approx(1.1 * loads.flutter, rel=1e-6), N


@pytest.mark.parametrize("N", [13, 20, 40, 100])
def test_default_load_beyond_the_table_stays_near_1_1_flutter_loads(N):
    from nhfmu.analysis.stability import critical_loads

    params = default_parameters(N)
    ratio = params.F / critical_loads(params).flutter
    assert 1.1 * 0.97 < ratio < 1.1 * 1.003, ratio


def test_one_bar_has_no_critical_load_and_its_load_does_no_work():
    """N = 1 (default F = 0): the end constraint holds the block (a_X Xdot = 0 at beta0 = 0), so the
    load changes neither the linear spectrum nor the motion."""
    import numpy as np

    from nhfmu.analysis.stability import critical_loads, linear_model
    from nhfmu.physics.dynamics import integrate

    params = default_parameters(1)
    assert params.F == 0.0
    loads = critical_loads(params)
    assert loads.flutter is None and loads.divergence is None
    spectra = [np.sort_complex(linear_model(params.replace(F=F)).eigenvalues()) for F in (0, 100)]
    np.testing.assert_allclose(spectra[0], spectra[1], rtol=1e-12)
    runs = [integrate(params.replace(F=F), 20.0, rtol=1e-10, t_eval=[5.0, 20.0]) for F in (0, 50)]
    np.testing.assert_allclose(runs[0].y, runs[1].y, rtol=1e-9, atol=1e-12)
    assert np.all(runs[1].y[:, 1] == 0.0) and abs(runs[1].y[-1, 0]) > 1e-4  # X held, theta moves


def test_defaults_of_three_bars_and_more_damp_the_bars_not_the_hinges():
    """N >= 3: c_e = 1.5, c_i = 0 (hinge damping makes the short bars' zig-zag modes stiff: with
    c_i = 1.5 the fastest rate of N = 6 is -45 000 1/s, with c_e = 1.5 its fastest mode is
    oscillating at 230 rad/s)."""
    import numpy as np

    from nhfmu.analysis.stability import linear_model

    for N in (3, 6):
        p = default_parameters(N)
        assert (p.ci, p.ce) == (0.0, 1.5)
        assert np.abs(linear_model(p).eigenvalues()).max() < 250
        stiff = linear_model(p.replace(ci=1.5, ce=0.0)).eigenvalues()
        assert np.abs(stiff.real).max() > 400
    assert (default_parameters(2).ci, default_parameters(2).ce) == (1.5, 0.0)
