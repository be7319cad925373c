"""The default range of ``equilibria`` (and ``nhfmu equilibria``) holds every equilibrium of the
paper's Fig. 7. With reactions up to twice the load alone (the default before) it listed 1 of the
upper case's pair and 2 of the lower case's two mirror pairs: the paper draws unwound columns,
whose reactions reach 3.4 (upper) and 3.6 (lower) times the load on the block."""

import math
import subprocess
import sys

import numpy as np
import pytest

from nhfmu.analysis.equilibrium_set import equilibria, search_range
from nhfmu.errors import EquilibriumError
from nhfmu.physics.parameters import default_parameters

#: Fig. 7 (N = 7 uniform bars, k_i = k, skate, spring loading, X = 0): K L Delta / k, beta0, the
#: equilibria with every hinge within half a turn (what the figure draws), and the reactions of
#: those of least elastic energy (the pair, and the two mirror pairs, the paper shows)
FIG7 = {
    "upper": (0.1, math.pi / 4, 42, [0.11292, -0.34065]),
    "lower": (1.5, math.pi / 2, 16, [2.8744, -2.8744, 5.3447, -5.3447]),
}


def fig7_params(load):
    base = default_parameters(7).replace(k=[1.0] * 7, loading="spring")
    return base.replace(Delta=load / base.K)  # L = k = 1: K L Delta / k = K Delta


@pytest.mark.parametrize("case", list(FIG7))
def test_the_default_range_holds_every_equilibrium_fig7_draws(case):
    """The default finds what the half-turn box finds (42 and 16), the least wound first, and
    says it searched that box besides the reactions up to twice the load."""
    load, beta0, count, least = FIG7[case]
    params = fig7_params(load)
    default = equilibria(params, 0.0, beta0)
    box = equilibria(params, 0.0, beta0, max_hinge_rotation=math.pi)
    assert len(default) == len(box) == count

    def ordered(found):
        return np.array(sorted((e.p, *e.q) for e in found))

    # the same roots, polished from Brent roots of two scans: equal to Newton's rounding
    np.testing.assert_allclose(ordered(default), ordered(box), rtol=0, atol=1e-9)
    np.testing.assert_allclose([e.p for e in default[: len(least)]], least, atol=5e-5)
    searched = search_range(params, 0.0, beta0)
    assert searched.max_reaction == pytest.approx(2 * load)  # twice K Delta
    assert searched.also is not None and searched.also.max_hinge_rotation == math.pi
    assert all(searched.contains(e) for e in default)


def test_the_command_says_it_searched_both_ranges():
    """``nhfmu equilibria`` for Fig. 7's lower case, no range given: the 16 equilibria, and a
    first line naming both ranges searched (the JSON's ``searched`` holds the second as
    ``also``)."""
    args = ["--bars", "7", "--set", "k[1]=1", "--set", "loading=spring", "--set", "Delta=0.015"]
    args += ["--set", "beta0=pi/2", "--set", "ci=1.5", "--set", "ce=0"]
    out = subprocess.run(
        [sys.executable, "-m", "nhfmu.cli", "equilibria", *args],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr
    first = out.stdout.splitlines()[0]
    assert first.startswith("16 equilibria at X = 0 (skate, spring loading, Delta = 0.015")
    assert "searched: every equilibrium with reaction |p| <= 3 (so hinge rotations up to" in first
    assert "; and every one with reaction |p| <= 21.9911 and every hinge rotation " in first
    assert "|theta_i - theta_i-1| <= pi (so hinge rotations up to [3.142, " in first


def test_a_half_turn_box_too_fast_to_sample_is_left_out_and_said_so():
    """N = 5 under its headline dead load at beta0 = 0.01: the half-turn box reaches reactions of
    k_N pi / (l_N sin beta0) = 1571 N, where the hinges wind faster than 4e6 samples can follow
    (asked for explicitly it is refused); the default then searches the reactions up to twice the
    load alone, as before, and says what it left out."""
    params = default_parameters(5)
    with pytest.raises(EquilibriumError, match="narrow it with max_reaction"):
        equilibria(params, 0.0, 0.01, max_hinge_rotation=math.pi)
    searched = search_range(params, 0.0, 0.01)
    assert searched.also is None and searched.skipped.startswith("every hinge within half a turn")
    assert searched.describe().endswith(
        "; not searched: every hinge within half a turn (its hinges wind too fast with the "
        "reaction to sample; give --max-hinge-rotation or --max-reaction to try a range)"
    )
    found = equilibria(params, 0.0, 0.01)
    alone = equilibria(params, 0.0, 0.01, max_reaction=2 * params.F)
    assert len(found) == len(alone) >= 1
    np.testing.assert_array_equal([e.q for e in found], [e.q for e in alone])
