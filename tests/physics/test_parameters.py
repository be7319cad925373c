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


def test_readme_parameter_table_is_generated_from_the_description():
    from pathlib import Path

    from nhfmu.physics.parameters import parameters_table_markdown

    readme = (Path(__file__).resolve().parents[2] / "README.md").read_text()
    assert parameters_table_markdown(2) in readme
