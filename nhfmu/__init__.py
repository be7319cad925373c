"""nhfmu: the non-holonomic visco-elastic column (Cazzolli, Dal Corso & Bigoni) for general N,
its linear stability and Hopf analysis, FMUs of it (FMI 2.0 and 3.0, co-simulation and model
exchange) and a state-space export.

The layers, each importing only those before it:

* ``nhfmu.physics``  — parameters, the equations of motion from the energies, the driven column;
* ``nhfmu.analysis`` — equilibria, stability, closed forms, Hopf, the summary, sweeps;
* ``nhfmu.linear``   — the state space at an equilibrium, its files, control design;
* ``nhfmu.fmu``      — the FMUs (imports physics only at run time; fmpy and pythonfmu live here);
* ``nhfmu.scenarios``, ``nhfmu.cli`` — the paper's co-simulations, the demo, the command line.

The names below load their modules on first use, so that ``import nhfmu`` stays light (and an
FMU, which carries ``nhfmu.physics`` and ``nhfmu.fmu`` only, never loads the analysis).
"""

from __future__ import annotations

import importlib

from .errors import (
    AnalysisError,
    EquilibriumError,
    FmuError,
    LinearizationError,
    NhfmuError,
    NonFiniteStateError,
    ParameterError,
    SimulationError,
    SingularConstraintError,
)

__version__ = "0.1.0"  # the package's version (pyproject.toml reads it from here)

_LAZY = {
    "PARAMETER_SPECS": "nhfmu.physics.parameters",
    "Parameters": "nhfmu.physics.parameters",
    "default_parameters": "nhfmu.physics.parameters",
    "from_dimensionless": "nhfmu.physics.parameters",
    "Column": "nhfmu.physics.model",
    "analyze": "nhfmu.analysis.summary",
    "critical_loads": "nhfmu.analysis.stability",
    "equilibrium": "nhfmu.analysis.equilibria",
    "hopf_point": "nhfmu.analysis.hopf",
    "linearize": "nhfmu.linear.statespace",
}


def __getattr__(name: str):
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'nhfmu' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__():
    return sorted(set(globals()) | set(_LAZY))


__all__ = [
    "AnalysisError",
    "Column",
    "EquilibriumError",
    "FmuError",
    "LinearizationError",
    "NhfmuError",
    "NonFiniteStateError",
    "PARAMETER_SPECS",
    "ParameterError",
    "Parameters",
    "SimulationError",
    "SingularConstraintError",
    "analyze",
    "critical_loads",
    "default_parameters",
    "equilibrium",
    "from_dimensionless",
    "hopf_point",
    "linearize",
    "__version__",
]
