"""Scans of the first Lyapunov coefficient against one damping source (the paper's Fig. 13)."""

import numpy as np
import pytest

from nhfmu.analysis.hopf import hopf_point
from nhfmu.analysis.lyapunov import (
    SOURCES,
    XI_HAT,
    lyapunov_coefficient,
    lyapunov_scan,
    single_damping,
    single_damping_case,
)
from nhfmu.errors import ParameterError


def test_coefficient_is_the_hopf_point_at_the_closed_form_flutter_load():
    """The headline case (c_i = 1.5 alone): l1 as ``hopf_point`` finds it with its own numeric
    flutter search."""
    for constraint in ("skate", "violin"):
        l1 = lyapunov_coefficient(XI_HAT, constraint, "ci", 1.5)
        assert l1 == pytest.approx(
            hopf_point(single_damping_case(XI_HAT, constraint, "ci", 1.5)).lyapunov, rel=1e-7
        )


def test_scan_locates_the_sign_changes_of_the_skate():
    """c_i and c_e alone: one sign change each, where the paper has 22.07 and 482.14 (its l1, from
    Mathematica, is ~2 % off ours; the thresholds agree to 0.6 %)."""
    ci = lyapunov_scan(XI_HAT, "skate", "ci", [1.0, 10.0, 20.0, 25.0, 40.0])
    assert np.all(ci.l1[:3] < 0) and np.all(ci.l1[3:] > 0)
    (root,) = ci.sign_changes
    assert root == pytest.approx(22.07, rel=5e-3)
    assert abs(lyapunov_coefficient(XI_HAT, "skate", "ci", root)) < 1e-9
    ce = lyapunov_scan(XI_HAT, "skate", "ce", [100.0, 400.0, 600.0])
    assert ce.sign_changes[0] == pytest.approx(482.14, rel=6e-3)


def test_violin_bow_with_xi_hat_has_no_subcritical_hopf():
    """Paper, Fig. 13 lower left: no damping source alone makes l1 positive for xi-hat."""
    values = np.logspace(-2, 3, 6)
    for source in SOURCES:
        scan = lyapunov_scan(XI_HAT, "violin", source, values)
        assert scan.sign_changes == () and np.all(scan.l1 < 0)


def test_bad_source_names_the_parameter():
    with pytest.raises(ParameterError, match="source"):
        single_damping("cx", 1.0)
