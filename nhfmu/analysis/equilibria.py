"""Equilibria of the column (the quasi-static problem, Eq. (24) of the paper's Sec. 4).

With the block position X prescribed, an equilibrium solves K theta + p a_theta(q) = 0 with the
reaction p from the X equation dXi/dX + p a_X = 0. For beta0 = 0 it is the straight column;
otherwise ``equilibrium`` follows the branch from the unloaded column to the case's load.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import root

from ..errors import EquilibriumError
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


def equilibrium(params: Parameters, X: float = 0.0, steps: int = 40, guess=None) -> Equilibrium:
    """The quasi-static solution with X^QS = X prescribed (Eq. (24)).

    For beta0 = 0 it is the straight column. Otherwise the branch is followed from the unloaded
    straight column (load 0) to the case's load in ``steps`` steps, or solved from ``guess``."""
    column = Column(params)
    N = params.N
    if params.beta0 == 0.0:
        q = np.zeros(N + 1)
        q[N] = X
        return Equilibrium(q, float(reaction(column, q)))
    if guess is not None:
        theta = _solve_theta(column, np.asarray(guess, float)[:N], X)
        if theta is None:
            raise EquilibriumError(f"no equilibrium found near theta = {list(guess)[:N]}")
    else:
        target = load_value(params)
        unloaded = 0.0 if params.loading == "dead" else X  # p = 0: the straight column
        theta = np.zeros(N)
        reached = unloaded
        for value in np.linspace(unloaded, target, steps + 1)[1:]:
            col = Column(with_load(params, value))
            nxt = _solve_theta(col, theta, X)
            if nxt is None:
                name = "F" if params.loading == "dead" else "Delta"
                raise EquilibriumError(
                    "the equilibrium branch from the straight column ends between "
                    f"{name} = {reached:.6g} and {value:.6g} (a fold of the equilibria: buckling); "
                    f"no equilibrium at {name} = {target:.6g}"
                )
            theta, reached = nxt, value
    q = np.append(theta, X)
    return Equilibrium(q, float(reaction(column, q)))


__all__ = ["Equilibrium", "equilibrium", "load_value", "reaction", "with_load"]
