"""The case most scenarios start from: the paper's headline double pendulum, its flutter load, and
the initial state of the scenarios that start near rest."""

from __future__ import annotations

#: the state of the double pendulum, as the FMUs name it
STATES = ["theta[1]", "theta[2]", "omega[1]", "omega[2]"]
#: the initial state of the scenarios that start near rest: straight, thetadot_i(0) = 0.01
KICK = {"theta_start": [0, 0], "omega_start": [0.01, 0.01]}


def headline_params(**kw):
    """The paper's headline double pendulum, xi^ = [1/2, 15, 15, 50], c_i = 1.5 (``kw``: constraint,
    F, ... as ``from_dimensionless`` takes them)."""
    from ..physics.parameters import from_dimensionless

    return from_dimensionless([0.5, 15, 15, 50], c=[0, 0, 1.5, 0], N=2, **kw)


def flutter_control(params) -> float:
    """The flutter load that controls the onset (``critical_loads(..., divergence=False)``)."""
    from ..analysis.stability import critical_loads

    return critical_loads(params, divergence=False).flutter_control


__all__ = ["KICK", "STATES", "flutter_control", "headline_params"]
