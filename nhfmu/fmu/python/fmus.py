"""The pythonfmu FMUs, as records of the build pipeline (``nhfmu.fmu.building``):
``build_fmu(N)`` writes ``fmus/NonholonomicColumn_N{N}.fmu`` (the column; it steps the compiled C
core where the build finds a compiler), ``build_driven_fmu(N)``
``fmus/NonholonomicDriven_N{N}.fmu`` (the driven column of Sec. 7). Each is its slave script (a
thin adapter over ``nhfmu.fmu.python.slave``) with the FMU's copy of the package
(``nhfmu.fmu.building.pythonfmu``), its modelDescription completed where bare pythonfmu 0.7 leaves
gaps (units, min/max, dependencies, InitialUnknowns, generation tool)."""

from __future__ import annotations

from pathlib import Path

from .. import descriptions
from ..building.pipeline import build_model
from ..building.pythonfmu import RESOURCES
from ..building.record import ModelRecord, page_of
from ..documentation import column_page, driven_page
from ..variables import driven_fmu_variables, fmu_variables

GENERATION_TOOL = "nhfmu.fmu.python.fmus (pythonfmu 0.7 + modelDescription post-processing)"


#: the column's inputs act through the next doStep only: no output depends on an input set at t
COLUMN = ModelRecord(
    "NonholonomicColumn",
    descriptions.COLUMN.description,
    fmu_variables,
    page_of(column_page),
    "nhfmu build --bars {N}",
    generation_tool=GENERATION_TOOL,
    slave_script=RESOURCES / "nonholonomic_column.py",
    steps_compiled_core=True,
)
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
DRIVEN = ModelRecord(
    "NonholonomicDriven",
    descriptions.DRIVEN.description,
    driven_fmu_variables,
    page_of(driven_page),
    "python -c 'from nhfmu.fmu.python.fmus import build_driven_fmu; build_driven_fmu({N})'",
    output_dependencies=DRIVEN_OUTPUT_DEPENDENCIES,
    generation_tool=GENERATION_TOOL,
    slave_script=RESOURCES / "nonholonomic_driven.py",
)


def build_fmu(N: int = 2, out: str | Path = "fmus", compiled_core: bool = True) -> Path:
    """Build ``{out}/NonholonomicColumn_N{N}.fmu`` and return its path: stepping on the compiled
    core where a C compiler is found, else (or with ``compiled_core=False``) on the reference
    ``nhfmu.physics`` through scipy."""
    return build_model(COLUMN, N, out, compiled_core=compiled_core)


def build_driven_fmu(N: int = 2, out: str | Path = "fmus") -> Path:
    """Build ``{out}/NonholonomicDriven_N{N}.fmu`` (the driven column of Sec. 7) and return its
    path."""
    return build_model(DRIVEN, N, out)


def _show(x) -> str:
    """A value as the variables table of docs/using-the-fmus.md prints it."""
    return f"{x:.16g}" if isinstance(x, float) else str(x)


#: a type as the table names it: a stability flag is an Integer 0/1 in FMI 2.0, Boolean in 3.0
_TYPE_WORDS = {"Boolean": "Integer 0/1 (FMI 3.0: Boolean)"}


def variables_table_markdown(N: int = 2) -> str:
    """The FMU's variables as a Markdown table (generated from the parameter description)."""
    rows = [
        "| name | causality | variability | type | unit | start | description |",
        "|---|---|---|---|---|---|---|",
    ]
    for v in fmu_variables(N):
        start = "" if v.start is None else _show(v.start)
        desc = v.description.replace("|", "\\|")
        rows.append(
            f"| `{v.name}` | {v.causality} | {v.variability} | {_TYPE_WORDS.get(v.type, v.type)} "
            f"| {v.unit or ''} "
            f"| {start} | {desc} |"
        )
    return "\n".join(rows) + "\n"


__all__ = [
    "COLUMN",
    "DRIVEN",
    "DRIVEN_OUTPUT_DEPENDENCIES",
    "build_driven_fmu",
    "build_fmu",
    "variables_table_markdown",
]
