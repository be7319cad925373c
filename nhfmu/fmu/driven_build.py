"""Build the NonholonomicDriven co-simulation FMU (the driven column of Sec. 6, ``nhfmu.driven``).

``build_driven_fmu(N)`` writes ``fmus/NonholonomicDriven_N{N}.fmu`` with the generic build of
``nhfmu.fmu_build`` (``build_model_fmu``): the slave ``fmus/nonholonomic_driven.py`` with a copy of
the ``nhfmu`` package and ``nhfmu_build.json`` in the resources, the modelDescription completed
(units, min/max, the outputs' direct dependencies on the inputs, InitialUnknowns) from the driven
variable list and, with gcc, the same C status layer.
"""
from __future__ import annotations

from pathlib import Path

from . import fmu_build as _fb
from .driven import driven_fmu_variables

SLAVE_SCRIPT = _fb.REPO_DIR / "fmus" / "nonholonomic_driven.py"
#: The driven FMU records its inputs as the prescribed motion at the communication point where they
#: are set, and its outputs there follow them at once (direct feedthrough): the block velocity from
#: the constraint at theta_in, omega_in; the reaction and the actuator torques from the Lagrange
#: equations (the accelerations of the hold polynomial through the new sample, F_in on the block);
#: the tip and the energies from the configuration. X, E_diss and W_in are integrated up to the
#: communication point and depend on no input set there.
DRIVEN_OUTPUT_DEPENDENCIES = {
    "Xdot": ("theta_in", "omega_in"),
    "p": ("F_in", "theta_in", "omega_in"),
    "torque": ("F_in", "theta_in", "omega_in"),
    "xL": ("theta_in",),
    "yL": ("theta_in",),
    "E_kin": ("theta_in", "omega_in"),
    "E_pot": ("theta_in",),
}
DRIVEN = _fb.FmuModel("NonholonomicDriven", SLAVE_SCRIPT, driven_fmu_variables, DRIVEN_OUTPUT_DEPENDENCIES)


def complete_driven_model_description(xml_text: bytes, N: int) -> bytes:
    return _fb.complete_model_description(xml_text, driven_fmu_variables(N), DRIVEN_OUTPUT_DEPENDENCIES)


def build_driven_fmu(N: int = 2, out: str | Path = "fmus") -> Path:
    """Build ``{out}/NonholonomicDriven_N{N}.fmu`` and return its path."""
    return _fb.build_model_fmu(DRIVEN, N, out)


__all__ = ["DRIVEN", "DRIVEN_OUTPUT_DEPENDENCIES", "build_driven_fmu", "complete_driven_model_description"]
