"""Why a stepper restarts and what it refuses, in the words every stepping path logs: the inputs
and tunable parameters compared with the ones before, and an FMU state from another stepper."""

from __future__ import annotations

import math

from ...errors import ParameterError
from ...physics.parameters import Parameters


def new_inputs(current: tuple, F_in: float, torque) -> tuple | None:
    """The inputs (F_in, torque) as floats, None where they equal ``current`` (no restart);
    ParameterError where one is not finite."""
    torque = tuple(float(v) for v in torque)
    new = (float(F_in), torque)
    if new == current:
        return None
    if not all(math.isfinite(v) for v in (new[0],) + torque):
        raise ParameterError("F_in/torque", new, "finite input values")
    return new


def inputs_change(old: tuple, new: tuple) -> str:
    """Why the integrator restarts when the inputs (F_in, torque) go from ``old`` to ``new``."""
    return (
        f"inputs changed from F_in = {old[0]:g}, torque = {list(old[1])} "
        f"to F_in = {new[0]:g}, torque = {list(new[1])}"
    )


def parameters_change(old: Parameters, new: Parameters) -> str:
    """Why the integrator restarts when tunable parameters go from ``old`` to ``new``."""
    before = old.flat()
    diff = ", ".join(
        f"{k} = {before[k]:g} -> {v:g}"
        for k, v in new.flat().items()
        if isinstance(v, float) and v != before[k]
    )
    return f"tunable parameters changed: {diff}"


def foreign_state_message(state, stepper) -> str:
    """The refusal of an FMU state that another kind of stepper saved (the compiled core and the
    reference keep different states)."""
    return (
        f"the FMU state was saved by {getattr(state, 'engine', type(state).__name__)}; this "
        f"instance steps with {stepper.engine} and cannot load it (a state loads only into an FMU "
        "stepping as the one that saved it)"
    )


def restart_message(time: float, reason: str) -> str:
    return f"integrator restarted at t = {time:.9g} s ({reason})"
