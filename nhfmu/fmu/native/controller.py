"""The LQR controller as an FMI 2.0 or FMI 3.0 co-simulation FMU in C, no Python at run time
(issues 13, 17).

``build_controller_fmu(design)`` writes ``{out}/LqrController_N{N}.fmu`` (FMI 2.0; ``fmi=3``:
``LqrController_N{N}_fmi3.fmu``) for an ``nhfmu.linear.control.LQRDesign``: the static state
feedback u = -K (x - x_eq), built with the native FMU's machinery (``nhfmu.fmu.native.build``):
the FMI plumbing of the version (``native/instance.c`` with ``fmi2Functions.c`` or
``fmi3Functions.c``) with the model file ``native/lqr_controller.c`` and two files generated from
``controller_variables(design)``, the one variable list the C table, the modelDescription and the
docs come from:

* inputs named as the column's state outputs the design feeds back (``theta[i]``, ``X`` where the
  state keeps it, ``omega[i]``), outputs named as the column inputs it drives (``torque[i]``,
  ``F_in``): an SSP connects them name to name;
* the gain ``K[j,i]`` (output j, state i; unit: the output's over the state's) and the equilibrium
  ``theta_eq[i]``, ``X_eq``, ``omega_eq[i]`` as tunable parameters with their start values from the
  design, and ``t_on``: before it the outputs are 0, the loop open;
* the outputs depend on every input at once (direct feedthrough), declared in the ModelStructure.
"""

from __future__ import annotations

import re
import shutil
import tempfile
from pathlib import Path
from xml.etree import ElementTree as ET

import numpy as np

from ...linear.control import LQRDesign
from ...physics.parameters import ParameterSpec
from ..core.build import c_string, variable_table_source
from ..documentation import DOCUMENTATION, controller_page, native_build_html
from ..model_description import complete_model_description, declare_initial_dependencies
from ..variables import INPUTS, OUTPUTS, FmuVariable
from .build import (
    NATIVE_DIR,
    add_log_categories,
    add_variables_and_outputs,
    build_description,
    check_fmi_version,
    compile_binaries,
    copy_fmi_headers,
    fmi3_model_description,
    fmu_file_name,
    guid_of,
    plumbing_files,
    plumbing_units,
    pretty_xml,
    write_archive,
)
from .platforms import HOST

MODEL_NAME = "LqrController"
MODEL_FILE = NATIVE_DIR / "lqr_controller.c"
GENERATION_TOOL = (
    "nhfmu.fmu.native.controller (C sources generated from the design's variable list)"
)
UNITS = {name: unit for name, unit, _, _ in OUTPUTS + INPUTS}
DESCRIPTIONS = {name: text for name, _, text, _ in OUTPUTS + INPUTS}
#: the unit of a gain: the output's unit over the state's
GAIN_UNITS = {
    ("N.m", "rad"): "N.m/rad",
    ("N.m", "rad/s"): "N.m.s/rad",
    ("N.m", "m"): "N",
    ("N", "rad"): "N/rad",
    ("N", "rad/s"): "N.s/rad",
    ("N", "m"): "N/m",
}
T_ON = ParameterSpec(
    "t_on",
    "real",
    "s",
    "time from which the feedback acts: before it every output is 0 (the loop open)",
    0.0,
    tunable=True,
)


def identifier(N: int) -> str:
    return f"{MODEL_NAME}_N{N}"


def _base_index(name: str) -> tuple[str, int | None]:
    match = re.fullmatch(r"(\w+)\[(\d+)\]", name)
    return (match.group(1), int(match.group(2))) if match else (name, None)


def _equilibrium_name(state: str) -> str:
    base, i = _base_index(state)
    return f"{base}_eq" + (f"[{i}]" if i else "")


def _real(spec: ParameterSpec, name: str, description: str, start: float, unit: str, index=None):
    return FmuVariable(
        name,
        "Real",
        "parameter",
        "tunable",
        unit,
        f"{description} (allowed: {spec.allowed})",
        float(start),
        spec,
        spec.name,
        index,
    )


def controller_variables(design: LQRDesign) -> list[FmuVariable]:
    """The controller FMU's variables in value-reference order: the gains K[j,i] (row-major),
    the equilibrium, t_on, the inputs (the design's states), the outputs (its inputs)."""
    x_eq = _state_equilibrium(design)
    F = design.params.F
    variables = []
    for j, u in enumerate(design.inputs, start=1):
        for i, x in enumerate(design.states, start=1):
            unit = GAIN_UNITS[UNITS[_base_index(u)[0]], UNITS[_base_index(x)[0]]]
            spec = ParameterSpec("K", "real", unit, "gain", 0.0, tunable=True)
            text = f"gain of {u} on {x} in {u} = -K (x - x_eq) (designed at F = {F:.6g} N)"
            variables.append(_real(spec, f"K[{j},{i}]", text, design.K[j - 1, i - 1], unit, j))
    for x, value in zip(design.states, x_eq, strict=True):
        base, i = _base_index(x)
        unit = UNITS[base]
        spec = ParameterSpec(f"{base}_eq", "real", unit, "equilibrium", 0.0, tunable=True)
        text = f"{x} at the equilibrium the feedback holds (the design's, F = {F:.6g} N)"
        variables.append(_real(spec, _equilibrium_name(x), text, value, unit, i))
    variables.append(_real(T_ON, "t_on", T_ON.description, 0.0, "s"))
    for causality, names in (("input", design.states), ("output", design.inputs)):
        for name in names:
            base, i = _base_index(name)
            text = re.sub(r"\bi\b", str(i), DESCRIPTIONS[base]) if i else DESCRIPTIONS[base]
            text += (
                ", read from the column"
                if causality == "input"
                else ", the column's input: -K (x - x_eq)"
            )
            start = 0.0 if causality == "input" else None
            variables.append(
                FmuVariable(
                    name, "Real", causality, "continuous", UNITS[base], text, start, None, base, i
                )
            )
    return variables


def _state_equilibrium(design: LQRDesign) -> list[float]:
    """The equilibrium values of the design's states (what the column's outputs read there)."""
    from ...linear.statespace import linearization

    lin = linearization(design.params, keep_X="X" in design.states)
    return [float(v) for v in lin.state_offsets]


def model_config_header(design: LQRDesign, guid: str) -> str:
    variables = controller_variables(design)
    first = {}
    for vr, v in enumerate(variables):
        first.setdefault(v.causality if v.causality in ("input", "output") else v.base, vr)
    n_x, n_u = len(design.states), len(design.inputs)
    equilibrium = first[_base_index(_equilibrium_name(design.states[0]))[0]]
    assert [v.name for v in variables[equilibrium : equilibrium + n_x]] == [
        _equilibrium_name(x) for x in design.states
    ]
    model_id = identifier(design.params.N)
    return "\n".join(
        [
            f"/* Generated by nhfmu.fmu.native.controller for {model_id} from the design's",
            " * variable list (nhfmu.fmu.native.controller.controller_variables): do not edit. */",
            "#ifndef NH_MODEL_CONFIG_H",
            "#define NH_MODEL_CONFIG_H",
            "",
            f"#define MODEL_IDENTIFIER {model_id}",
            f"#define MODEL_IDENTIFIER_STRING {c_string(model_id)}",
            f"#define MODEL_GUID {c_string(guid)}",
            f"#define NUMBER_OF_VARIABLES {len(variables)}",
            "#define NUMBER_OF_STATES 0",
            f"#define MODEL_TUNABLE_NAMES {c_string('K, the equilibrium, t_on')}",
            "#define MODEL_INPUTS_FEED_THROUGH 1",
            "",
            f"#define CTRL_INPUTS {n_x} /* the states fed back */",
            f"#define CTRL_OUTPUTS {n_u} /* the column inputs driven */",
            "/* value references: K row-major (output j, state i), x_eq, t_on, inputs, outputs */",
            f"#define VR_K {first['K']}",
            f"#define VR_EQUILIBRIUM {equilibrium}",
            f"#define VR_t_on {first['t_on']}",
            f"#define VR_FIRST_INPUT {first['input']}",
            f"#define VR_FIRST_OUTPUT {first['output']}",
            "",
            "#endif",
            "",
        ]
    )


def generated_sources(design: LQRDesign, guid: str) -> dict[str, str]:
    generator = f"nhfmu.fmu.native.controller for {identifier(design.params.N)}"
    return {
        "model_config.h": model_config_header(design, guid),
        "model_variables.c": variable_table_source(controller_variables(design), generator),
    }


def _static_files(fmi: int) -> list[Path]:
    return [*plumbing_files(fmi), MODEL_FILE]


def compilation_units(fmi: int = 2) -> list[str]:
    """The C files compiled, in the order given to the compiler."""
    return ["pyformat.c", "variables.c", "model_variables.c", *plumbing_units(fmi), MODEL_FILE.name]


def _guid(design: LQRDesign, fmi: int = 2) -> str:
    """A GUID that changes whenever the sources, the interface or the design change."""
    generated = generated_sources(design, "")
    return guid_of(identifier(design.params.N), _static_files(fmi), generated, fmi)


def write_sources(design: LQRDesign, folder: Path, guid: str, fmi: int = 2) -> list[str]:
    """Every C file of the controller FMU into ``folder``; returns the compilation units."""
    folder.mkdir(parents=True, exist_ok=True)
    for path in _static_files(fmi):
        shutil.copy2(path, folder / path.name)
    for name, text in generated_sources(design, guid).items():
        (folder / name).write_text(text)
    copy_fmi_headers(fmi, folder)
    return compilation_units(fmi)


def _weights_text(W) -> str:
    if np.allclose(W, np.diag(np.diag(W))):
        return "diag(" + ", ".join(f"{w:g}" for w in np.diag(W)) + ")"
    return "[" + "; ".join(" ".join(f"{w:g}" for w in row) for row in W) + "]"


def _design_text(design: LQRDesign) -> str:
    poles = ", ".join(
        f"{p.real:.6g}" + (f"{p.imag:+.6g}j" if p.imag else "") for p in design.closed_poles
    )
    return (
        f"LQR state feedback {', '.join(design.inputs)} = -K (x - x_eq) of the non-holonomic "
        f"column NonholonomicColumn_N{design.params.N}, designed on its linearized state space at "
        f"F = {design.params.F:.6g} N with Q = {_weights_text(design.Q)}, "
        f"R = {_weights_text(design.R)}, alpha = {design.alpha:g}; closed-loop poles there: "
        f"{poles}"
    )


def model_description(design: LQRDesign, guid: str, sources: list[str]) -> bytes:
    variables = controller_variables(design)
    model_id = identifier(design.params.N)
    root = ET.Element(
        "fmiModelDescription",
        {
            "fmiVersion": "2.0",
            "modelName": model_id,
            "guid": guid,
            "description": _design_text(design),
            "author": "nhfmu developers",
            "license": "MIT",
            "version": "0.1.0",
            "variableNamingConvention": "structured",
            "numberOfEventIndicators": "0",
        },
    )
    cs = ET.SubElement(
        root,
        "CoSimulation",
        {
            "modelIdentifier": model_id,
            "needsExecutionTool": "false",
            "canHandleVariableCommunicationStepSize": "true",
            "canInterpolateInputs": "false",
            "maxOutputDerivativeOrder": "0",
            "canBeInstantiatedOnlyOncePerProcess": "false",
            "canNotUseMemoryManagementFunctions": "true",
            "canGetAndSetFMUstate": "true",
            "canSerializeFMUstate": "true",
            "providesDirectionalDerivative": "true",
        },
    )
    files = ET.SubElement(cs, "SourceFiles")
    for name in sources:
        ET.SubElement(files, "File", name=name)
    add_log_categories(root)
    add_variables_and_outputs(root, variables)
    inputs = tuple(dict.fromkeys(_base_index(x)[0] for x in design.states))
    feedthrough = {_base_index(u)[0]: inputs for u in design.inputs}
    completed = ET.fromstring(
        complete_model_description(
            ET.tostring(root, encoding="UTF-8"), variables, feedthrough, GENERATION_TOOL
        )
    )
    for unknown in completed.find("ModelStructure/Outputs"):
        # linear in the inputs with factors that are tunable parameters (the gains)
        unknown.set("dependenciesKind", " ".join("tunable" for _ in design.states))
    declare_initial_dependencies(
        completed.find("ModelStructure"),
        [v.name for v in variables],
        initial_dependencies(design),
    )
    return pretty_xml(completed)


def initial_dependencies(design: LQRDesign) -> dict[str, list[str]]:
    """What each output u[j] = -K[j,:] (x - x_eq) (0 before t_on) depends on in Initialization
    Mode: every input, its row of gains, the equilibrium and t_on."""
    inputs = list(design.states)
    equilibrium = [_equilibrium_name(x) for x in design.states]
    return {
        u: inputs + [f"K[{j},{i}]" for i in range(1, len(inputs) + 1)] + equilibrium + ["t_on"]
        for j, u in enumerate(design.inputs, start=1)
    }


def build_controller_fmu(
    design: LQRDesign,
    out: str | Path = "fmus",
    fmi: int | str = 2,
    platforms: str = HOST,
    host_compiler: str = "system",
) -> Path:
    """Build ``{out}/LqrController_N{N}.fmu`` (FMI 2.0) or ``..._fmi3.fmu`` (FMI 3.0) for
    ``design`` with the binaries of ``platforms`` (as ``build_native_fmu``'s); returns its path."""
    fmi = check_fmi_version(fmi)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    model_id = identifier(design.params.N)
    target = (out / fmu_file_name(model_id, fmi)).resolve()
    guid = _guid(design, fmi)
    with tempfile.TemporaryDirectory(prefix="nhfmu_controller_") as tmp:
        sources = Path(tmp) / "sources"
        units = write_sources(design, sources, guid, fmi)
        description = model_description(design, guid, units)
        if fmi == 3:
            description = fmi3_model_description(description, guid)
            (sources / "buildDescription.xml").write_bytes(build_description(model_id, units))
        binaries = compile_binaries(
            sources, units, model_id, fmi, platforms, Path(tmp) / "binaries", host_compiler
        )
        page = controller_page(
            design,
            controller_variables(design),
            _design_text(design),
            model_id,
            f"{fmi}.0",
            native_build_html(model_id, units, f"{fmi}.0"),
        )
        write_archive(target, description, binaries, sources, {DOCUMENTATION: page})
    return target


__all__ = [
    "build_controller_fmu",
    "controller_variables",
    "identifier",
    "model_description",
]
