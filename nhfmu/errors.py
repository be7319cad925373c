"""Every refusal of nhfmu, under one base class.

The command line and the FMU layer catch ``NhfmuError``; the second base of each class keeps the
built-in meaning (a bad value is a ``ValueError``, a failed run a ``RuntimeError``).
"""

from __future__ import annotations

from typing import Any


class NhfmuError(Exception):
    """Base of every error nhfmu raises on purpose (bad input, a case it cannot solve)."""


class ParameterError(NhfmuError, ValueError):
    """A parameter value outside its allowed range; the message names the parameter."""

    def __init__(self, name: str, value: Any, allowed: str):
        self.name, self.value, self.allowed = name, value, allowed
        if value is None:
            super().__init__(f"parameter {name!r} is not valid: expected {allowed}")
        else:
            super().__init__(f"parameter {name} = {value!r} is invalid: allowed {allowed}")


class SingularConstraintError(NhfmuError, RuntimeError):
    """The constraint cannot be solved for Xdot (the skate stands across the block's guide)."""


class EquilibriumError(NhfmuError, RuntimeError):
    """No equilibrium could be found or followed to the requested load (e.g. past a fold:
    buckling)."""


class BranchEndError(EquilibriumError):
    """The branch of equilibria followed from the unloaded column ends (a fold: buckling) between
    the load value ``reached`` (where it stands at ``theta``) and ``beyond`` of the parameter
    ``name`` (F or Delta)."""

    def __init__(self, message: str, name: str, reached: float, beyond: float, theta):
        self.name, self.reached, self.beyond, self.theta = name, reached, beyond, theta
        super().__init__(message)


class AnalysisError(NhfmuError, RuntimeError):
    """A search of the analysis (equilibria, critical loads, Hopf point) used up its budget of
    evaluations without a result; the message names the case's parameters and the range reached.
    """


class LinearizationError(NhfmuError, ValueError):
    """The state space cannot be formed as asked (e.g. X dropped where it is not cyclic)."""


class SimulationError(NhfmuError, RuntimeError):
    """A time integration cannot continue (singular constraint, step size underflow, overflow)."""


class NonFiniteStateError(SimulationError, ArithmeticError):
    """The right-hand side was handed a non-finite state (an overflowed stage of a too-long step:
    the step is rejected; at a start or a communication point the simulation cannot continue)."""


class ControlDesignError(NhfmuError, ValueError):
    """A control design cannot be made as asked (a bad input name, weight or load, or a pair the
    Riccati equation cannot stabilize); the message names what."""


class BuildError(NhfmuError, RuntimeError):
    """An FMU could not be built (e.g. its C binary does not compile)."""


class OutputGridError(NhfmuError, ValueError):
    """A run's result grid would not fit the memory budget (``nhfmu.fmu.hosting.host
    .check_output_grid``); the message (one line) names its rows, columns, bytes, the budget and the
    parameters that made it."""

    def __init__(self, message: str, rows: int, columns: int, nbytes: int, budget: int):
        self.rows, self.columns, self.nbytes, self.budget = rows, columns, nbytes, budget
        super().__init__(message)


class FmuEnvironmentError(NhfmuError, ImportError):
    """The Python running an FMU lacks what the FMU imports; the message (one line) names every
    missing module, the Python the FMU needs and the fix."""


class FmuError(NhfmuError, RuntimeError):
    """An FMU call returned a status other than fmi2OK; the message carries the FMU's own log."""

    def __init__(self, message: str, status: int | None = None, log: tuple[str, ...] = ()):
        self.status, self.log = status, tuple(log)
        super().__init__(message)


class InvalidFmuError(FmuError):
    """A file on disk is not a valid FMU (truncated, corrupt, not an archive, no
    modelDescription.xml); the message says what and how to fix it."""

    def __init__(self, path, reason: str):
        self.path, self.reason = path, reason
        super().__init__(f"not a valid FMU: {path} ({reason}); delete it or run `nhfmu build`")


__all__ = [
    "NhfmuError",
    "ParameterError",
    "SingularConstraintError",
    "EquilibriumError",
    "BranchEndError",
    "AnalysisError",
    "LinearizationError",
    "SimulationError",
    "NonFiniteStateError",
    "ControlDesignError",
    "BuildError",
    "OutputGridError",
    "FmuEnvironmentError",
    "FmuError",
    "InvalidFmuError",
]
