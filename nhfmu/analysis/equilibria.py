"""Equilibria of the column (the quasi-static problem, Eq. (24) of the paper's Sec. 4).

With the block position X prescribed, an equilibrium solves K theta + p a_theta(q) = 0 with the
reaction p from the X equation dXi/dX + p a_X = 0. For beta0 = 0 it is the straight column;
otherwise ``equilibrium`` follows the branch from the unloaded column to the case's load.

The violin bow's equilibrium is explicit (``violin_solution``): the X equation gives
p = P / cos(beta0) directly and the sum of all hinge rows gives k_1 theta_1 = -p (L - X) sin(beta0);
rows 1 .. N-1 then give theta_2 .. theta_N in turn. The equilibrium at a given X is unique.
Every equilibrium at a prescribed X at once (Fig. 7): ``nhfmu.analysis.equilibrium_set``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import root

from ..errors import AnalysisError, BranchEndError, EquilibriumError
from ..physics.model import Column
from ..physics.parameters import Parameters


@dataclass(frozen=True)
class Equilibrium:
    """q^QS = [theta, X] and the compressive reaction p^QS there."""

    q: np.ndarray
    p: float


def load_value(params: Parameters) -> float:
    """The load parameter of the case: F (dead loading) or Delta (spring loading)."""
    return params.F if params.loading == "dead" else params.Delta


def with_load(params: Parameters, value: float) -> Parameters:
    """The case with its load parameter (F or Delta) set to ``value``."""
    return params.replace(F=value) if params.loading == "dead" else params.replace(Delta=value)


def reaction(column: Column, q) -> float:
    """p^QS from the X equation: dXi/dX + p a_X = 0."""
    return -column.potential_gradient(q)[-1] / column.constraint_vector(q)[-1]


def _residual(column: Column, theta, X):
    q = np.append(theta, X)
    a = column.constraint_vector(q)
    p = reaction(column, q)
    return column.hinge_stiffness @ theta + p * a[:-1]


def _solve_theta(column: Column, theta_guess, X):
    sol = root(lambda th: _residual(column, th, X), theta_guess, method="hybr", tol=1e-13)
    # judged by the residual itself: hybr reports "no progress" once it sits at rounding level
    ok = np.all(np.isfinite(sol.x)) and np.max(np.abs(_residual(column, sol.x, X))) < 1e-11 * max(
        column.params.k
    )
    return sol.x if ok else None


def equilibrium(
    params: Parameters, X: float = 0.0, steps: int = 40, guess=None, start=None
) -> Equilibrium:
    """The quasi-static solution with X^QS = X prescribed (Eq. (24)).

    For beta0 = 0 it is the straight column; for the violin bow it is explicit and unique at every
    load (see the module's notes; polished by Newton's method), so that its branch never folds.
    The skate's is solved from ``guess`` (theta), or its branch is followed to the case's load
    from ``start`` = (load value, theta) on it (default: the unloaded straight column, load 0) in
    ``steps`` steps, each halved where Newton's method fails from the last point (a long step,
    not the end of the branch) down to 1e-9 of the whole way (the branch ends there, a fold:
    ``BranchEndError`` with the last point reached), within ``steps + BRANCH_SOLVES_MARGIN``
    Newton solves (past them: ``AnalysisError``)."""
    column = Column(params)
    N = params.N
    if params.beta0 == 0.0:
        q = np.zeros(N + 1)
        q[N] = X
        return Equilibrium(q, float(reaction(column, q)))
    if params.constraint == "violin":
        explicit, _ = violin_solution(params, params.beta0, block_load(params, X), X)
        theta = _solve_theta(column, explicit, X)
        if theta is None:
            raise EquilibriumError(
                f"the violin bow's equilibrium at X = {X:g} does not hold to rounding "
                f"(theta = {list(explicit)})"
            )
    elif guess is not None:
        theta = _solve_theta(column, np.asarray(guess, float)[:N], X)
        if theta is None:
            raise EquilibriumError(f"no equilibrium found near theta = {list(guess)[:N]}")
    else:
        if start is None:  # p = 0: the straight column
            start = (0.0 if params.loading == "dead" else X, np.zeros(N))
        theta = _follow_branch(params, X, float(start[0]), np.asarray(start[1], float), steps)
    q = np.append(theta, X)
    return Equilibrium(q, float(reaction(column, q)))


#: the Newton solves one continuation may spend beyond one a step (its step halvings, 1e-9 of the
#: way and the slow approach of a fold take about 100): past them it is an ``AnalysisError``
BRANCH_SOLVES_MARGIN = 200


def _follow_branch(params: Parameters, X: float, reached: float, theta, steps: int):
    """theta at the case's load, followed from ``theta`` at the load value ``reached``.

    A step that no longer moves the load (below its rounding) goes to the target at once, so that
    the loop ends; the Newton solves are counted against ``steps + BRANCH_SOLVES_MARGIN``."""
    target = load_value(params)
    name = "F" if params.loading == "dead" else "Delta"
    full = (target - reached) / steps
    origin, step, way = reached, full, abs(target - reached)
    budget, solves = steps + BRANCH_SOLVES_MARGIN, 0
    while reached != target:
        near = abs(target - reached) <= abs(step) or reached + step == reached
        value = target if near else reached + step
        if solves == budget:
            raise AnalysisError(
                f"following the equilibria of N = {params.N}, {params.constraint}, "
                f"{params.loading} loading, beta0 = {params.beta0:g} from {name} = {origin:.6g} to "
                f"{target:.6g} used its {budget} Newton solves at "
                f"{name} = {reached:.6g}"
            )
        solves += 1
        nxt = _solve_theta(Column(with_load(params, value)), theta, X)
        if nxt is not None:
            theta, reached = nxt, value
            step = full if abs(2 * step) >= abs(full) else 2 * step
            continue
        step /= 2
        if abs(step) < 1e-9 * way or reached + step == reached:
            raise BranchEndError(
                "the equilibrium branch from the straight column ends between "
                f"{name} = {reached:.6g} and {value:.6g} (a fold of the equilibria: buckling); "
                f"no equilibrium at {name} = {target:.6g}",
                name,
                float(reached),
                float(value),
                np.array(theta),
            )
    return theta


def block_load(params: Parameters, X: float) -> float:
    """P = -dXi/dX at X: the compressive force the load puts on the block (F, or K (Delta - X))."""
    return params.K * (params.Delta - X) if params.loading == "spring" else params.F


def violin_solution(params: Parameters, beta0: float, P: float, X: float):
    """The violin bow's unique equilibrium at X: theta, p."""
    k, l = np.asarray(params.k), np.asarray(params.l)
    p = P / math.cos(beta0)
    theta = np.empty(params.N)
    theta[0] = -p * (params.length - X) * math.sin(beta0) / k[0]
    d = theta[0]
    for i in range(params.N - 1):  # row i + 1 gives d_{i+2}
        d = (k[i] * d + p * l[i] * math.sin(beta0 - theta[i])) / k[i + 1]
        theta[i + 1] = theta[i] + d
    return theta, p


__all__ = [
    "Equilibrium",
    "block_load",
    "equilibrium",
    "load_value",
    "reaction",
    "violin_solution",
    "with_load",
]
