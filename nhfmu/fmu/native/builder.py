"""The native FMUs, no Python at run time, as records of the build pipeline
(``nhfmu.fmu.building``): the column (issue 10) and the LQR controller (issue 13), each as an
FMI 2.0 or an FMI 3.0 FMU (issue 17) with binaries for one or every platform.

``build_native_fmu(N)`` writes ``{out}/NonholonomicColumnNative_N{N}.fmu``, an FMI 2.0 FMU, and
``build_native_fmu(N, fmi=3)`` ``{out}/NonholonomicColumnNative_N{N}_fmi3.fmu``, its FMI 3.0 twin
(the same model identifier, variables and value references; a master swaps one for the other by
file name). Each has both ``<CoSimulation>`` and ``<ModelExchange>`` and one binary for both:

* ``sources/``: the C files of the core (``nhfmu/fmu/core/``: physics, the DOP853 stepper, the
  column's core API, the equilibrium's stability and critical loads with their eigenvalue solver,
  the value checks, the message formatting), the model contract ``model.h``
  with the column's model file ``column_fmu.c``, the plumbing every native FMU shares
  (``variables.[ch]``, ``instance.[ch]``) and the version's own (``fmi2Functions.c`` or
  ``fmi3Functions.c``), the version's FMI headers, and four generated files from the variable
  list (``nhfmu.fmu.variables.native_variables``, itself from ``PARAMETER_SPECS``):
  ``model_config.h``, ``model_parameters.c`` and ``dop853_coefficients.h``
  (``nhfmu.fmu.core.sources``) and the plumbing's ``model_variables.c``
  (``nhfmu.fmu.building.variable_table``). FMI 2.0 lists them as ``<SourceFiles>``, FMI 3.0 in
  ``sources/buildDescription.xml``.
* ``binaries/``: the shared library compiled from exactly those sources for each platform asked
  (``nhfmu.fmu.building.platforms``: the host's with the system compiler, the others with zig);
  it needs the C runtime only and exports the FMI functions only.
* ``modelDescription.xml`` (``nhfmu.fmu.building.fmi_xml``): every variable of the pythonfmu FMU
  with the same name, value reference, causality, variability, unit, min/max, start and
  description, then the stability outputs (``STABILITY_OUTPUTS``, ``CRITICAL_LOAD_OUTPUTS``; the
  flags Boolean in FMI 3.0, Integer 0/1 in FMI 2.0), ``der(...)`` locals for the continuous
  states theta, X, omega, E_diss, W_in, the two event indicators of Model Exchange
  (``EVENT_INDICATORS``) and the ModelStructure's dependencies (``dependencies``,
  ``initial_dependencies``).

``build_controller_fmu(design)`` writes ``{out}/LqrController_N{N}.fmu`` (``fmi=3``:
``LqrController_N{N}_fmi3.fmu``) for an ``nhfmu.linear.control.LQRDesign``: the static state
feedback u = -K (x - x_eq), the same plumbing with the model file ``lqr_controller.c`` and the
files generated from ``controller_variables(design)``, the one variable list the C table, the
modelDescription and the docs come from:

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
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ...linear.control import LQRDesign
from ...physics.parameters import ParameterSpec
from .. import descriptions
from ..building.pipeline import build_model
from ..building.platforms import HOST
from ..building.record import BuildContext, ModelRecord, page_of
from ..core.sources import (
    CORE_DIR,
    CORE_SOURCES,
    MODEL_NAME,
    c_string,
    core_files,
    generated_sources,
)
from ..documentation import column_page, controller_page
from ..variables import (
    CRITICAL_LOAD_OUTPUTS,
    EVENT_INDICATORS,
    INPUTS,
    OUTPUTS,
    STABILITY_OUTPUTS,
    FmuVariable,
    native_variables,
    state_names,
)

NATIVE_DIR = Path(__file__).resolve().parent


# --- the column -----------------------------------------------------------------------------------
def dependencies(N: int) -> dict[str, list[str]]:
    """What each state derivative and output depends on among the states and inputs (Model
    Exchange's knowns) for any parameter values: a structural superset of the Jacobian's pattern,
    which the tests check against the directional derivatives. An output that is a state depends
    on that state."""
    theta = [f"theta[{i}]" for i in range(1, N + 1)]
    omega = [f"omega[{i}]" for i in range(1, N + 1)]
    inputs = ["F_in"] + [f"torque[{i}]" for i in range(1, N + 1)]
    motion = theta + ["X"] + omega  # Xdot = -(a . omega) / a_X, a(theta, X)
    table = {f"der({t})": [w] for t, w in zip(theta, omega, strict=True)}
    table.update({"der(X)": motion, "der(E_diss)": motion, "der(W_in)": motion + inputs})
    table.update({f"der({w})": motion + inputs for w in omega})
    table.update({state: [state] for state in state_names(N)})
    table.update(
        {
            "Xdot": motion,
            "p": motion + inputs,
            "xL": theta + ["X"],
            "yL": theta,
            "E_kin": motion,
            "E_pot": theta + ["X"],
            "constraint_residual": motion,
        }
    )
    # the stability of the equilibrium at the current X: of the parameters, and of X where the
    # equilibrium depends on it (spring loading, the violin bow with beta0 != 0)
    table.update({name: ["X"] for name, _, _, _ in STABILITY_OUTPUTS})
    # the critical loads of the straight column: of the parameters alone; the margin's load
    # follows X (spring loading)
    table.update({name: [] for name, _, _, _ in CRITICAL_LOAD_OUTPUTS})
    table["load_margin"] = ["X"]
    return table


def initial_dependencies(N: int) -> dict[str, list[str]]:
    """What each InitialUnknown (output, state derivative) depends on in Initialization Mode,
    among the inputs and the parameters (FMI 2.0, 2.2.8: the knowns there): a state output is its
    start value (E_diss and W_in start at 0), der(theta[i]) is omega_start[i]; every other
    unknown is a function of the start state, the inputs of ``dependencies`` and the physical
    parameters. A structural superset of the pattern, which the tests check against the
    directional derivatives and against a change of each parameter in Initialization Mode."""
    start = {f"theta[{i}]": [f"theta_start[{i}]"] for i in range(1, N + 1)}
    start.update({f"omega[{i}]": [f"omega_start[{i}]"] for i in range(1, N + 1)})
    start.update({"X": ["X_start"], "E_diss": [], "W_in": []})
    physical = [v.name for v in native_variables(N) if v.causality == "parameter"]
    physical = [n for n in physical if n != "rtol" and not any(n in s for s in start.values())]
    table = {}
    for unknown, knowns in dependencies(N).items():
        if unknown in start:
            table[unknown] = start[unknown]
            continue
        at_start = [s for k in knowns for s in start.get(k, [k])]
        physics = [] if unknown.startswith("der(theta[") else physical
        table[unknown] = at_start + physics
    return table


#: what the column's page says of this FMU
ABOUT_NATIVE = (
    "Co-simulation and model exchange from one binary, with exact directional derivatives"
    " (dual numbers through the same C code) and FMU states; no Python at run time."
)


#: the column compiled from the core (``nhfmu/fmu/core/``) with its model file
COLUMN = ModelRecord(
    MODEL_NAME,
    descriptions.COLUMN.description,
    native_variables,
    page_of(column_page, about_html=ABOUT_NATIVE),
    "nhfmu build --native --bars {N}",
    default_experiment=(0.0, descriptions.COLUMN.stop_time, descriptions.STEP_SIZE),
    generation_tool="nhfmu.fmu.native.builder (C sources generated from nhfmu's variable list)",
    model_file=NATIVE_DIR / "column_fmu.c",
    c_files=tuple(core_files()),
    c_units=CORE_SOURCES,
    generated=generated_sources,
    interfaces=("ModelExchange", "CoSimulation"),
    dependencies=dependencies,
    initial_dependencies=initial_dependencies,
    event_indicators=tuple(name for name, _, _ in EVENT_INDICATORS),
)


def build_native_fmu(
    N: int = 2,
    out: str | Path = "fmus",
    fmi: int | str = 2,
    platforms: str = HOST,
    host_compiler: str = "system",
) -> Path:
    """Build ``{out}/NonholonomicColumnNative_N{N}.fmu`` (FMI 2.0) or ``..._fmi3.fmu`` (FMI 3.0)
    with the binaries of ``platforms`` (``host``, ``all`` or a comma-separated list of
    ``nhfmu.fmu.building.platforms.PLATFORMS``) and return its path."""
    return build_model(COLUMN, N, out, fmi, platforms, host_compiler)


# --- the LQR controller ---------------------------------------------------------------------------
CONTROLLER_NAME = "LqrController"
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
    the equilibrium, t_on, the inputs (the design's states), the outputs (its inputs), the
    closed loop's growth rate at the design point (a constant output)."""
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
    variables.append(
        FmuVariable(
            GROWTH_RATE,
            "Real",
            "output",
            "constant",
            "1/s",
            "the closed loop's growth rate at the design point: the largest real part of the "
            "poles of the column's linearization at "
            f"F = {F:.6g} N under the design's gain (nhfmu controller prints them); computed at "
            "the build from the design, it does not follow K or the equilibrium tuned in the FMU",
            design_growth_rate(design),
            None,
            GROWTH_RATE,
        )
    )
    return variables


#: the controller's constant output: the closed loop's growth rate at its design point
GROWTH_RATE = "closed_loop_growth_rate"


def design_growth_rate(design: LQRDesign) -> float:
    """The largest real part of the closed-loop poles of ``design`` at its design point."""
    return float(np.max(np.real(design.closed_poles)))


def _state_equilibrium(design: LQRDesign) -> list[float]:
    """The equilibrium values of the design's states (what the column's outputs read there)."""
    from ...linear.statespace import linearization

    lin = linearization(design.params, keep_X="X" in design.states)
    return [float(v) for v in lin.state_offsets]


def controller_config_header(design: LQRDesign, variables: list[FmuVariable], guid: str) -> str:
    """``model_config.h`` of the controller of ``design`` with its ``variables``
    (``controller_variables(design)``)."""
    first = {}
    for vr, v in enumerate(variables):
        first.setdefault(v.causality if v.causality in ("input", "output") else v.base, vr)
    n_x, n_u = len(design.states), len(design.inputs)
    equilibrium = first[_base_index(_equilibrium_name(design.states[0]))[0]]
    assert [v.name for v in variables[equilibrium : equilibrium + n_x]] == [
        _equilibrium_name(x) for x in design.states
    ]
    model_id = CONTROLLER_NAME + f"_N{design.params.N}"
    return "\n".join(
        [
            f"/* Generated by nhfmu.fmu.native.builder for {model_id} from the design's",
            " * variable list (nhfmu.fmu.native.builder.controller_variables): do not edit. */",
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
            f"#define VR_GROWTH_RATE {[v.name for v in variables].index(GROWTH_RATE)} "
            "/* constant: its start value */",
            "",
            "#endif",
            "",
        ]
    )


def controller_sources(
    design: LQRDesign, variables: list[FmuVariable], guid: str
) -> dict[str, str]:
    """The file generated for the controller of ``design`` with its ``variables`` (the pipeline
    writes the variable table of every native FMU)."""
    return {"model_config.h": controller_config_header(design, variables, guid)}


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


def controller_initial_dependencies(design: LQRDesign) -> dict[str, list[str]]:
    """What each output u[j] = -K[j,:] (x - x_eq) (0 before t_on) depends on in Initialization
    Mode: every input, its row of gains, the equilibrium and t_on."""
    inputs = list(design.states)
    equilibrium = [_equilibrium_name(x) for x in design.states]
    return {
        u: inputs + [f"K[{j},{i}]" for i in range(1, len(inputs) + 1)] + equilibrium + ["t_on"]
        for j, u in enumerate(design.inputs, start=1)
    }


#: the C files of the core the controller compiles: the value checks, the messages
CONTROLLER_C_FILES = tuple(
    CORE_DIR / name
    for name in ("value_checks.c", "value_checks.h", "pyformat.c", "pyformat.h", "nh_common.h")
)


def controller_record(design: LQRDesign) -> ModelRecord:
    """The record of the controller FMU of ``design``."""
    variables = controller_variables(design)
    inputs = tuple(dict.fromkeys(_base_index(x)[0] for x in design.states))

    def page(context: BuildContext, build: Sequence[str], runtime: str) -> bytes:
        return controller_page(
            design,
            context.variables,
            context.description,
            context.model_id,
            context.fmi_version,
            build,
        )

    return ModelRecord(
        CONTROLLER_NAME,
        _design_text(design),
        lambda N: list(variables),
        page,
        "nhfmu controller --bars {N}",
        # the constant growth rate depends on nothing
        output_dependencies={_base_index(u)[0]: inputs for u in design.inputs},
        # linear in the inputs with factors that are tunable parameters (the gains)
        generation_tool=(
            "nhfmu.fmu.native.builder (C sources generated from the design's variable list)"
        ),
        model_file=NATIVE_DIR / "lqr_controller.c",
        c_files=CONTROLLER_C_FILES,
        c_units=("pyformat.c", "value_checks.c"),
        generated=lambda N, variables, guid: controller_sources(design, variables, guid),
        dependencies_kind="tunable",
        initial_dependencies=lambda N: controller_initial_dependencies(design),
    )


def build_controller_fmu(
    design: LQRDesign,
    out: str | Path = "fmus",
    fmi: int | str = 2,
    platforms: str = HOST,
    host_compiler: str = "system",
) -> Path:
    """Build ``{out}/LqrController_N{N}.fmu`` (FMI 2.0) or ``..._fmi3.fmu`` (FMI 3.0) for
    ``design`` with the binaries of ``platforms`` (as ``build_native_fmu``'s); returns its path."""
    record = controller_record(design)
    return build_model(record, design.params.N, out, fmi, platforms, host_compiler)


__all__ = [
    "COLUMN",
    "build_controller_fmu",
    "build_native_fmu",
    "controller_record",
    "controller_variables",
    "dependencies",
    "initial_dependencies",
]
