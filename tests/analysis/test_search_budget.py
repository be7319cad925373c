"""Every search of ``analyze`` ends within a budget of evaluations, with a consistent answer
(issue 30: ``nhfmu analyze --set loading=spring --set beta0=0.1`` once never returned).

The grid: both constraints, both loadings, beta0 in {0, +-0.05, +-0.1, +-0.3, +-1}, N = 2, 3, 5,
and K, Delta over two decades. The critical loads do not depend on the case's own load (F, Delta):
it sets only the equilibrium whose spectrum is reported; and K only rescales the spring's Delta
(P = K Delta on the block at X = 0), except on the straight column where it stiffens X. So the full
product is not needed: every constraint x loading x beta0 at N = 2 (cheap), the beta0 values of
distinct kinds (0, small, large, each sign once) at N = 3 and 5, and K, Delta in {0.1, 1, 10} x
their defaults' scale for the spring at N = 2 and beta0 = 0.1 (the case of the issue), 0.3.
About 70 s single-process; the full product is tests/benchmarks/bench_search_budget.py.

Evaluations are counted by wrapping the evaluation functions (Newton solves of the equilibrium,
spectra of the linear model), so that the count, and the budget's failure, hold for any search
code: a search past its budget fails the test instead of hanging it.
"""

import numpy as np
import pytest

import nhfmu.analysis.equilibria as equilibria_module
from nhfmu.analysis.equilibria import equilibrium, with_load
from nhfmu.analysis.pencil import QuadraticPencil
from nhfmu.analysis.stability import LinearModel, growth_rates, linear_model
from nhfmu.analysis.summary import analyze
from nhfmu.errors import EquilibriumError
from nhfmu.physics.parameters import default_parameters

#: per analyze(): Newton solves of the equilibrium and spectra (dense or low) — the worst case of
#: the grid needs 646 (N = 5 skate, dead, beta0 = 1) and 284 (N = 5 violin, spring, beta0 = 1)
NEWTON_BUDGET = 3000
SPECTRUM_BUDGET = 1500

BETAS = (0.0, 0.05, -0.05, 0.1, -0.1, 0.3, -0.3, 1.0, -1.0)
CASES = (
    [(2, c, lo, b, {}) for c in ("skate", "violin") for lo in ("dead", "spring") for b in BETAS]
    + [
        (N, c, lo, b, {})
        for N in (3, 5)
        for c in ("skate", "violin")
        for lo in ("dead", "spring")
        for b in (0.0, 0.05, -0.3, 1.0)
    ]
    + [
        (2, c, "spring", b, {"K": K, "Delta": D})
        for c in ("skate", "violin")
        for b in (0.1, 0.3)
        for K in (1.0, 1000.0)
        for D in (0.005, 0.5)
    ]
)


class BudgetExceeded(Exception):
    pass


@pytest.fixture
def counted(monkeypatch):
    """Counters of the Newton solves and spectra, raising past their budget."""
    count = {"newton": 0, "spectrum": 0}

    def wrap(owner, name, key, budget):
        original = getattr(owner, name)

        def counting(*args, **kwargs):
            count[key] += 1
            if count[key] > budget:
                raise BudgetExceeded(f"more than {budget} {key} evaluations")
            return original(*args, **kwargs)

        monkeypatch.setattr(owner, name, counting)

    wrap(equilibria_module, "_solve_theta", "newton", NEWTON_BUDGET)
    wrap(LinearModel, "eigenvalues", "spectrum", SPECTRUM_BUDGET)
    wrap(QuadraticPencil, "low_eigenvalues", "spectrum", SPECTRUM_BUDGET)
    return count


def _growth(params, control: float, straight: bool) -> tuple[float, float, float]:
    """growth_rates at the load value ``control`` (the reaction p on the straight column), and
    the noise level of a growth rate there (1e-9 of the largest eigenvalue modulus)."""
    if straight:
        lam = linear_model(params, p=control).eigenvalues()
    else:
        at = with_load(params, control)
        lam = linear_model(at, equilibrium(at)).eigenvalues()
    return (*growth_rates(lam), 1e-9 * max(1.0, float(np.max(np.abs(lam)))))


@pytest.mark.parametrize("N, constraint, loading, beta0, extra", CASES)
def test_every_analysis_ends_within_its_budget_and_is_consistent(
    counted, N, constraint, loading, beta0, extra
):
    params = default_parameters(N, constraint=constraint, loading=loading, beta0=beta0, **extra)
    result = analyze(params)
    assert counted["newton"] <= NEWTON_BUDGET and counted["spectrum"] <= SPECTRUM_BUDGET
    search, ctrl = result["search"], result["critical_control"]
    straight = beta0 == 0.0
    # the ranges searched are stated: an answer "none" is "none below ..."
    assert search["instabilities_searched_to"] is not None
    assert (search["buckling_searched_to"] is None) == straight
    # a reported fold is a fold: the branch followed afresh from the unloaded column reaches just
    # below it and not just above it
    fold = ctrl["buckling"]
    if fold is not None:
        assert constraint == "skate"  # the violin bow's equilibrium is unique at every load
        equilibrium(with_load(params, fold * (1 - 1e-6)))
        with pytest.raises(EquilibriumError):
            equilibrium(with_load(params, fold * (1 + 1e-6)))
        # under a dead load the fold is a loss of stability: an eigenvalue at zero there
        assert result["buckling_spectrum"]["zero_eigenvalue"] == (loading == "dead")
    # a reported flutter load has a complex pair crossing there (the straight column's
    # search is in the reaction p); none found: the case at the end of the range has none unstable
    s = result["flutter_load"] if straight else ctrl["flutter"]
    if s is not None:
        (before, _, noise), (after, _, _) = (
            _growth(params, s * (1 + d), straight) for d in (-1e-4, 1e-4)
        )
        assert before < noise < after
    if result["divergence_load"] is not None:
        s = result["divergence_load"] if straight else ctrl["divergence"]
        assert _growth(params, s * (1 + 1e-4), straight)[1] > 0


def test_the_issue_case_folds_without_losing_stability():
    """The issue's case, N = 2 skate, spring loading (K = 100), beta0 = 0.1: the branch at X = 0
    folds at Delta = 0.1480008 (P = K Delta = 14.800081 on the block, the dead load's fold:
    statics at X = 0 do not know the loading; reaction p = 23.00723), with no flutter or
    divergence before. Independently: every equilibrium at the prescribed X = 0 by the shooting
    search (``equilibria``), two near the fold just below it and none just above; and, unlike
    under the dead load, no eigenvalue reaches zero there (the spring's stiffness in X keeps
    det S^T(K + pG)S away from 0): the end of the X = 0 branch, not a loss of stability."""
    from nhfmu.analysis.equilibrium_set import equilibria

    params = default_parameters(2, loading="spring", beta0=0.1)
    result = analyze(params)
    fold = result["critical_control"]["buckling"]
    assert fold == pytest.approx(0.14800081, abs=1e-8)
    assert result["buckling_load"] == pytest.approx(23.00723, abs=2e-5)
    assert result["flutter_load"] is None and result["divergence_load"] is None
    assert result["search"]["instabilities_searched_to"] == pytest.approx(fold, rel=1e-8)
    assert not result["buckling_spectrum"]["zero_eigenvalue"]
    dead = analyze(default_parameters(2, beta0=0.1))
    assert dead["critical_control"]["buckling"] == pytest.approx(100 * fold, rel=1e-9)
    assert dead["buckling_spectrum"]["zero_eigenvalue"]
    below, above = (params.replace(Delta=fold * (1 + d)) for d in (-1e-4, 1e-4))
    at_fold = equilibrium(params.replace(Delta=fold * (1 - 1e-9))).q
    near = [e for e in equilibria(below) if np.max(np.abs(e.q - at_fold)) < 0.05]
    assert len(near) == 2 and all(e.stable for e in near)
    assert not [e for e in equilibria(above) if np.max(np.abs(e.q - at_fold)) < 0.05]
    lam = linear_model(
        params.replace(Delta=fold), equilibrium(params.replace(Delta=fold))
    ).eigenvalues()
    assert np.max(lam.real) < -0.04 and np.min(np.abs(lam)) > 0.2


def test_a_spent_budget_is_an_error_naming_the_case_and_the_range(monkeypatch, capsys):
    """Past its budget a search stops with an AnalysisError naming the parameters and the load
    reached (the CLI: one line, status 2), for the critical loads and for one continuation."""
    import nhfmu.analysis.stability as stability
    from nhfmu.cli import main
    from nhfmu.errors import AnalysisError

    params = default_parameters(2, loading="spring", beta0=0.1)
    monkeypatch.setattr(stability, "MAX_EVALUATIONS", 10)
    with pytest.raises(
        AnalysisError, match=r"N = 2, skate, spring loading, beta0 = 0\.1 used its 10"
    ):
        stability.critical_loads(params)
    assert main(["analyze", "--set", "loading=spring", "--set", "beta0=0.1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "used its 10 evaluations at Delta = " in err[0]
    monkeypatch.setattr(equilibria_module, "BRANCH_SOLVES_MARGIN", 0)
    with pytest.raises(AnalysisError, match=r"from Delta = 0 to 0\.16 used its 40 Newton solves"):
        equilibrium(params.replace(Delta=0.16))
