"""Build the NonholonomicDriven co-simulation FMU (the driven column of Sec. 6, ``nhfmu.driven``).

``build_driven_fmu(N)`` writes ``fmus/NonholonomicDriven_N{N}.fmu`` with the generic build of
``nhfmu.fmu_build`` (``build_model_fmu``): the slave ``fmus/nonholonomic_driven.py`` with a copy of
the ``nhfmu`` package and ``nhfmu_build.json`` in the resources, the modelDescription completed
(units, min/max, InitialUnknowns) from the driven variable list and, with gcc, the same C status layer.
"""
from __future__ import annotations

from pathlib import Path

from . import fmu_build as _fb
from .driven import driven_fmu_variables

SLAVE_SCRIPT = _fb.REPO_DIR / "fmus" / "nonholonomic_driven.py"
DRIVEN = _fb.FmuModel("NonholonomicDriven", SLAVE_SCRIPT, driven_fmu_variables)


def complete_driven_model_description(xml_text: bytes, N: int) -> bytes:
    return _fb.complete_model_description(xml_text, driven_fmu_variables(N))


def build_driven_fmu(N: int = 2, out: str | Path = "fmus") -> Path:
    """Build ``{out}/NonholonomicDriven_N{N}.fmu`` and return its path."""
    return _fb.build_model_fmu(DRIVEN, N, out)


__all__ = ["DRIVEN", "build_driven_fmu", "complete_driven_model_description"]
