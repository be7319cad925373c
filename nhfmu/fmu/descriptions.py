"""Each column FMU's description and default experiment, in one place for both its builds and
its run time: the build records (``nhfmu.fmu.native.builder``, ``nhfmu.fmu.python.fmus``) write
them into the modelDescriptions, the pythonfmu slave scripts (which carry this module in their
copy of the package) declare them."""

from __future__ import annotations

from typing import NamedTuple


class ModelWords(NamedTuple):
    """What a model's modelDescription says of it: its description and the default
    experiment's stop time (it starts at 0 with steps of ``STEP_SIZE``)."""

    description: str
    stop_time: float


#: the default experiment's communication step, in seconds
STEP_SIZE = 0.01
#: the free column (the pythonfmu and the native FMU)
COLUMN = ModelWords(
    "Column of N rigid bars with a non-holonomic end constraint (skate or violin bow) "
    "under a dead or spring load: Cazzolli, Dal Corso & Bigoni, flutter from conservative loads",
    200.0,
)
#: the driven column of Sec. 7: its bar rotations imposed
DRIVEN = ModelWords(
    "Column of N rigid bars with a non-holonomic end constraint whose bar rotations are "
    "imposed (inputs): the block X moves by the constraint alone (locomotion, Sec. 7 of "
    "Cazzolli, Dal Corso & Bigoni); outputs X, Xdot, the reaction p and the actuator torques",
    100.0,
)

__all__ = ["COLUMN", "DRIVEN", "STEP_SIZE", "ModelWords"]
