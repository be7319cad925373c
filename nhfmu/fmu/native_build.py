"""Build the native NonholonomicColumn FMU: the column in C, no Python at run time (issue 10).

``build_native_fmu(N)`` writes ``{out}/NonholonomicColumnNative_N{N}.fmu``, an FMI 2.0 FMU with both
``<CoSimulation>`` and ``<ModelExchange>`` and one binary for both:

* ``sources/``: the C files of ``nhfmu/fmu/native/`` (physics, the DOP853 stepper, the column's core
  and the generic FMI plumbing with its model file), the FMI 2.0 headers, and three generated files:
  ``model_config.h`` and ``model_variables.c`` from the pythonfmu FMU's variable list
  (``nhfmu.fmu.variables.fmu_variables``, itself from ``PARAMETER_SPECS``: names, value references,
  types, causality, variability, start values, ranges and their words) plus the Model Exchange
  state derivatives, and ``dop853_coefficients.h`` from scipy's DOP853 tableau. The
  modelDescription lists them as ``<SourceFiles>`` (what FMI 2.0 importers and fmpy compile).
* ``binaries/linux64/NonholonomicColumnNative_N{N}.so``, compiled from exactly those sources; it
  needs libc and libm only and exports the fmi2 functions only.
* ``modelDescription.xml``: every variable of the pythonfmu FMU with the same name, value reference,
  causality, variability, unit, min/max, start and description (units, bounds, descriptions and
  InitialUnknowns by ``nhfmu.fmu.build.complete_model_description``), then ``der(...)`` locals for
  the continuous states theta, X, omega, E_diss, W_in, and the ModelStructure's dependencies.

``build_core_library(N)`` compiles the same physics and core, without FMI, into a shared library
that exports them (``-DNH_EXPORT_CORE``): the tests check every function against
``nhfmu.physics.model.Column`` through ctypes.
"""

from __future__ import annotations

import ast
import hashlib
import shutil
import subprocess
import sys
import tempfile
import uuid
import zipfile
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree as ET

from ..errors import ParameterError
from ..physics.parameters import PARAMETER_SPECS, SPECS, TUNABLE, default_parameters
from .build import COLUMN, _fmt, complete_model_description, fmi_headers
from .stepper import ATOL_RATIO, MAX_STEPS
from .variables import OUTPUTS, FmuVariable, fmu_variables

NATIVE_DIR = Path(__file__).resolve().parent / "native"
MODEL_NAME = "NonholonomicColumnNative"
GENERATION_TOOL = "nhfmu.fmu.native_build (C sources generated from nhfmu's variable list)"
#: the C files of the core library (physics, integrator, core) and those the FMU adds (FMI)
CORE_SOURCES = (
    "pyformat.c",
    "variables.c",
    "dop853.c",
    "column_physics.c",
    "column_eval_real.c",
    "column_eval_dual.c",
    "column_core.c",
    "model_variables.c",
)
FMU_SOURCES = CORE_SOURCES + ("fmi2_plumbing.c", "column_fmu.c")
#: the generic FMI 2.0 plumbing that another native FMU compiles with its own model file and its
#: generated model_config.h and model_variables.c
PLUMBING_FILES = (
    "fmi2_plumbing.c",
    "fmi2_model.h",
    "variables.c",
    "variables.h",
    "pyformat.c",
    "pyformat.h",
    "nh_common.h",
)
FMI_HEADERS = ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h")
CFLAGS = ("-std=c99", "-O2", "-fPIC", "-fvisibility=hidden", "-Wall", "-Wextra", "-pedantic")
LOG_CATEGORIES = (
    ("logStatusWarning", "Log messages with fmi2Warning status."),
    ("logStatusDiscard", "Log messages with fmi2Discard status."),
    ("logStatusError", "Log messages with fmi2Error status."),
    ("logStatusFatal", "Log messages with fmi2Fatal status."),
    ("logAll", "Log all messages."),
    (
        "logTerminate",
        (
            "the FMU cannot continue (a failed step): fmi2Terminated becomes true; "
            "reset or restore a state"
        ),
    ),
)
#: the unit of a state's time derivative
DERIVATIVE_UNITS = {"rad": "rad/s", "m": "m/s", "rad/s": "rad/s2", "J": "W"}


def identifier(N: int) -> str:
    return f"{MODEL_NAME}_N{N}"


def state_names(N: int) -> list[str]:
    """The continuous states in the order of the integration state
    z = [theta, X, omega, E_diss, W_in] (nhfmu.fmu.stepper): outputs of the FMU, so a host reads
    them by name."""
    bars = range(1, N + 1)
    return (
        [f"theta[{i}]" for i in bars] + ["X"] + [f"omega[{i}]" for i in bars] + ["E_diss", "W_in"]
    )


def native_variables(N: int) -> list[FmuVariable]:
    """The pythonfmu FMU's variables (same order, hence the same value references), then one
    ``der(...)`` local per continuous state."""
    variables = fmu_variables(N)
    by_name = {v.name: v for v in variables}
    for state in state_names(N):
        v = by_name[state]
        variables.append(
            FmuVariable(
                f"der({state})",
                "Real",
                "local",
                "continuous",
                DERIVATIVE_UNITS[v.unit],
                f"time derivative of {state} (a Model Exchange state derivative)",
                None,
                None,
                f"der({v.base})",
                v.index,
            )
        )
    return variables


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
    return table


def _pythonfmu_slave_attributes() -> dict:
    """``description`` and ``stop_time`` of the pythonfmu slave class (one source for both FMUs)."""
    tree = ast.parse(COLUMN.slave_script.read_text())
    values = {}
    for node in ast.walk(tree):
        if isinstance(node, ast.ClassDef):
            for statement in node.body:
                if isinstance(statement, ast.Assign) and isinstance(statement.targets[0], ast.Name):
                    name = statement.targets[0].id
                    if name in ("description", "stop_time"):
                        values[name] = ast.literal_eval(statement.value)
    return values


def _singular_mass_message() -> str:
    """The refusal of Column's mass check, taken from Column itself."""
    from ..physics.model import Column

    try:
        Column(default_parameters(1, m=[0.0], ML=0.0, IrL=0.0))
    except ParameterError as exc:
        return str(exc)
    raise AssertionError("a massless column passed Column's mass check")


# --- generated C ------------------------------------------------------------------------------
def _c_string(text: str) -> str:
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _c_double(x: float) -> str:
    return repr(float(x))


def _macro_name(name: str) -> str:
    return name.replace("(", "_").replace(")", "").replace("[", "_").replace("]", "")


def _first_indices(variables) -> dict[str, int]:
    """value reference of each base name (of index 1 for a per-bar variable)"""
    first: dict[str, int] = {}
    for vr, v in enumerate(variables):
        first.setdefault(v.base or v.name, vr)
    return first


def model_config_header(N: int, guid: str) -> str:
    variables = native_variables(N)
    index = {v.name: vr for vr, v in enumerate(variables)}
    physical = [s for s in PARAMETER_SPECS if s.name != "N"]
    n_physical = sum(N if s.per_bar else 1 for s in physical)
    assert all(variables[vr].spec is SPECS.get(variables[vr].base) for vr in range(n_physical))
    outputs = [vr for vr, v in enumerate(variables) if v.causality == "output"]
    derivatives = [index[f"der({s})"] for s in state_names(N)]
    assert outputs == list(
        range(outputs[0], outputs[0] + len(outputs))
    )  # contiguous, in OUTPUTS order
    assert derivatives == list(range(derivatives[0], derivatives[0] + len(derivatives)))
    lines = [
        f"/* Generated by nhfmu.fmu.native_build for N = {N} from",
        " * nhfmu.fmu.variables.fmu_variables and nhfmu.physics.parameters.PARAMETER_SPECS:",
        " * do not edit. */",
        "#ifndef NH_MODEL_CONFIG_H",
        "#define NH_MODEL_CONFIG_H",
        "",
        f"#define MODEL_IDENTIFIER {identifier(N)}",
        f"#define MODEL_IDENTIFIER_STRING {_c_string(identifier(N))}",
        f"#define MODEL_GUID {_c_string(guid)}",
        f"#define NH_N {N}",
        f"#define NUMBER_OF_VARIABLES {len(variables)}",
        f"#define NUMBER_OF_STATES {len(state_names(N))}",
        "/* the physical parameters (Parameters.flat() without N) are value references",
        f" * 0 .. {n_physical - 1} */",
        f"#define NH_PARAMETERS {n_physical}",
        f"#define NH_FIRST_OUTPUT {outputs[0]}",
        f"#define NH_OUTPUTS {len(outputs)}",
        f"#define NH_FIRST_DERIVATIVE {derivatives[0]}",
        f"#define NH_ATOL_RATIO {_c_double(ATOL_RATIO)}",
        f"#define NH_MAX_STEPS {MAX_STEPS}UL",
        f"#define MODEL_TUNABLE_NAMES {_c_string(', '.join(TUNABLE))}",
        "#define NH_TUNABLE_NAMES MODEL_TUNABLE_NAMES",
        f"#define NH_SINGULAR_MASS_MESSAGE {_c_string(_singular_mass_message())}",
        "",
        "/* the codes of the choice parameters */",
    ]
    for spec in physical:
        for code, choice in enumerate(spec.choices, start=1):
            lines.append(f"#define {spec.name.upper()}_{choice.upper()} {code}")
    lines += ["", "/* value references; a per-bar variable's is that of bar 1 (bar i: + i - 1) */"]
    lines += [
        f"#define VR_{_macro_name(base)} {vr}" for base, vr in _first_indices(variables).items()
    ]
    lines += ["", "/* positions in the output vector (the output variables' order) */"]
    position = 0
    for base, _, _, per_bar in OUTPUTS:
        lines.append(f"#define OUT_{base} {position}")
        position += N if per_bar else 1
    lines += [
        "",
        "/* the continuous states (z = [theta, X, omega, E_diss, W_in]) and their derivatives */",
        f"#define NH_STATE_VRS {{{', '.join(str(index[s]) for s in state_names(N))}}}",
        f"#define NH_DERIVATIVE_VRS {{{', '.join(map(str, derivatives))}}}",
        "",
        "#endif",
        "",
    ]
    return "\n".join(lines)


_CAUSALITY = {
    "parameter": "CAUSALITY_PARAMETER",
    "input": "CAUSALITY_INPUT",
    "output": "CAUSALITY_OUTPUT",
    "local": "CAUSALITY_LOCAL",
}
_VARIABILITY = {
    "constant": "VARIABILITY_CONSTANT",
    "fixed": "VARIABILITY_FIXED",
    "tunable": "VARIABILITY_TUNABLE",
    "continuous": "VARIABILITY_CONTINUOUS",
}


def _c_bool(flag: bool) -> str:
    return "true" if flag else "false"


def _table_row(v: FmuVariable) -> str:
    spec = v.spec
    check, has_min, has_max, min_open, max_open, lo, hi, allowed = (
        "CHECK_NONE",
        0,
        0,
        0,
        0,
        0.0,
        0.0,
        "",
    )
    if v.causality == "input":
        check, allowed = "CHECK_FINITE", "a finite number"
    elif spec is not None and spec.kind == "choice":
        check, has_min, has_max, lo, hi, allowed = (
            "CHECK_CHOICE",
            1,
            1,
            1.0,
            float(len(spec.choices)),
            spec.allowed,
        )
    elif spec is not None:
        check, allowed = "CHECK_REAL", spec.allowed
        has_min, has_max = spec.minimum is not None, spec.maximum is not None
        min_open, max_open = spec.min_open, spec.max_open
        lo = 0.0 if spec.minimum is None else float(spec.minimum)
        hi = 0.0 if spec.maximum is None else float(spec.maximum)
    start = 0.0 if v.start is None else float(v.start)
    return (
        f"    {{{_c_string(v.name)}, {'TYPE_REAL' if v.type == 'Real' else 'TYPE_INTEGER'}, "
        f"{_CAUSALITY[v.causality]}, {_VARIABILITY[v.variability]}, {_c_double(start)}, {check}, "
        f"{_c_bool(has_min)}, {_c_bool(has_max)}, {_c_bool(min_open)}, {_c_bool(max_open)}, "
        f"{_c_double(lo)}, {_c_double(hi)}, {_c_string(allowed)}}},"
    )


def model_variables_source(N: int) -> str:
    return variable_table_source(native_variables(N), f"nhfmu.fmu.native_build for N = {N}")


def variable_table_source(variables, generator: str) -> str:
    """``model_variables.c`` of a native FMU: the plumbing's table of ``variables`` (FmuVariable,
    in value-reference order; ``generator`` names who wrote it)."""
    rows = [_table_row(v) for v in variables]
    return "\n".join(
        [
            f"/* Generated by {generator}: every variable of the FMU in",
            " * value-reference order, with the start value and the range of its ParameterSpec",
            " * (bounds as the parameter has them, open or closed; the modelDescription declares",
            " * the nearest floats inside): do not edit. */",
            "#include <stdbool.h>",
            "",
            '#include "model_config.h"',
            '#include "variables.h"',
            "",
            "const VariableInfo model_variables[NUMBER_OF_VARIABLES] = {",
            *rows,
            "};",
            "",
        ]
    )


def dop853_coefficients_header() -> str:
    import scipy
    from scipy.integrate._ivp import dop853_coefficients as dop

    def array(values) -> str:
        if getattr(values, "ndim", 1) == 1:
            return "{" + ", ".join(_c_double(x) for x in values) + "}"
        return "{\n    " + ",\n    ".join(array(row) for row in values) + "}"

    stages = dop.N_STAGES
    return "\n".join(
        [
            "/* Generated by nhfmu.fmu.native_build from",
            f" * scipy.integrate._ivp.dop853_coefficients (scipy {scipy.__version__}): the tableau",
            " * of nhfmu.fmu.stepper's Simulation; do not edit. The right-hand side is autonomous:",
            " * C is not needed. */",
            "#ifndef NH_DOP853_COEFFICIENTS_H",
            "#define NH_DOP853_COEFFICIENTS_H",
            "",
            f"#define DOP853_STAGES {stages}",
            f"#define DOP853_STAGES_EXTENDED {dop.N_STAGES_EXTENDED}",
            f"#define DOP853_INTERPOLATOR_POWER {dop.INTERPOLATOR_POWER}",
            "",
            f"static const double DOP853_A[{dop.A.shape[0]}][{dop.A.shape[1]}] = {array(dop.A)};",
            f"static const double DOP853_B[{stages}] = {array(dop.B)};",
            f"static const double DOP853_E3[{stages + 1}] = {array(dop.E3)};",
            f"static const double DOP853_E5[{stages + 1}] = {array(dop.E5)};",
            f"static const double DOP853_D[{dop.D.shape[0]}][{dop.D.shape[1]}] = {array(dop.D)};",
            "",
            "#endif",
            "",
        ]
    )


def _static_files() -> list[Path]:
    return sorted(p for p in NATIVE_DIR.iterdir() if p.suffix in (".c", ".h", ".inc"))


def generated_sources(N: int, guid: str) -> dict[str, str]:
    return {
        "model_config.h": model_config_header(N, guid),
        "model_variables.c": model_variables_source(N),
        "dop853_coefficients.h": dop853_coefficients_header(),
    }


def _guid(N: int) -> str:
    """A GUID that changes whenever the sources or the interface change (and only then)."""
    digest = hashlib.sha256()
    for path in _static_files():
        digest.update(path.name.encode() + path.read_bytes())
    for name, text in generated_sources(N, "").items():
        digest.update(name.encode() + text.encode())
    return (
        "{"
        + str(uuid.uuid5(uuid.NAMESPACE_URL, f"nhfmu:{identifier(N)}:{digest.hexdigest()}"))
        + "}"
    )


def write_sources(N: int, folder: Path, guid: str | None = None) -> list[str]:
    """Every C file the FMU needs, into ``folder``; returns the names of the compilation units."""
    folder.mkdir(parents=True, exist_ok=True)
    for path in _static_files():
        shutil.copy2(path, folder / path.name)
    for name, text in generated_sources(N, guid or _guid(N)).items():
        (folder / name).write_text(text)
    for name in FMI_HEADERS:
        shutil.copy2(fmi_headers() / name, folder / name)
    return list(FMU_SOURCES)


def compiler() -> str:
    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None:
        raise OSError("the native FMU needs a C compiler (gcc or cc on the PATH)")
    return gcc


def compile_library(sources_dir: Path, units, target: Path, extra_flags=()) -> Path:
    """Compile ``units`` of ``sources_dir`` into the shared library ``target`` (warnings are errors:
    the sources compile clean with -Wall -Wextra -pedantic)."""
    cmd = [
        compiler(),
        *CFLAGS,
        "-Werror",
        "-shared",
        *extra_flags,
        f"-I{sources_dir}",
        *(str(sources_dir / unit) for unit in units),
        "-o",
        str(target),
        "-Wl,--no-undefined",
        "-lm",
    ]
    result = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if result.returncode != 0:
        raise OSError(f"compiling {target.name} failed:\n{' '.join(cmd)}\n{result.stderr}")
    return target


def build_core_library(N: int, out: str | Path) -> Path:
    """``{out}/libnhfmu_core_N{N}.so``: the physics and the core with their symbols exported."""
    N = SPECS["N"].check(N)
    out = Path(out)
    sources = out / f"core_sources_N{N}"
    write_sources(N, sources)
    return compile_library(
        sources, CORE_SOURCES, out / f"libnhfmu_core_N{N}.so", ["-DNH_EXPORT_CORE"]
    )


# --- the modelDescription -------------------------------------------------------------------------
def model_description(N: int, guid: str, sources: list[str]) -> bytes:
    variables = native_variables(N)
    index = {v.name: i for i, v in enumerate(variables, start=1)}
    slave = _pythonfmu_slave_attributes()
    model_id = identifier(N)
    root = ET.Element(
        "fmiModelDescription",
        {
            "fmiVersion": "2.0",
            "modelName": model_id,
            "guid": guid,
            "description": slave["description"],
            "author": "nhfmu developers",
            "license": "MIT",
            "version": "0.1.0",
            "variableNamingConvention": "structured",
            "numberOfEventIndicators": "0",
        },
    )
    flags = {
        "canNotUseMemoryManagementFunctions": "true",
        "canGetAndSetFMUstate": "true",
        "canSerializeFMUstate": "true",
        "providesDirectionalDerivative": "true",
    }
    interfaces = (
        ("ModelExchange", {"completedIntegratorStepNotNeeded": "true"}),
        (
            "CoSimulation",
            {
                "canHandleVariableCommunicationStepSize": "true",
                "canInterpolateInputs": "false",
                "maxOutputDerivativeOrder": "0",
                "canBeInstantiatedOnlyOncePerProcess": "false",
            },
        ),
    )
    for tag, attributes in interfaces:
        element = ET.SubElement(
            root,
            tag,
            {"modelIdentifier": model_id, "needsExecutionTool": "false", **attributes, **flags},
        )
        files = ET.SubElement(element, "SourceFiles")
        for name in sources:
            ET.SubElement(files, "File", name=name)
    add_log_categories(root)
    ET.SubElement(
        root,
        "DefaultExperiment",
        startTime="0.0",
        stopTime=_fmt(float(slave["stop_time"])),
        stepSize="0.01",
    )
    add_variables_and_outputs(root, variables)
    completed = ET.fromstring(
        complete_model_description(ET.tostring(root, encoding="UTF-8"), variables)
    )
    completed.set("generationTool", GENERATION_TOOL)
    # Model Exchange: the dependencies on states and inputs, the derivatives, the initial unknowns
    deps = dependencies(N)
    structure = completed.find("ModelStructure")
    for unknown in structure.find("Outputs"):
        name = variables[int(unknown.get("index")) - 1].name
        unknown.set("dependencies", " ".join(str(index[k]) for k in deps[name]))
    derivatives = ET.Element("Derivatives")
    for state in state_names(N):
        ET.SubElement(
            derivatives,
            "Unknown",
            index=str(index[f"der({state})"]),
            dependencies=" ".join(str(index[k]) for k in deps[f"der({state})"]),
        )
    structure.insert(1, derivatives)
    initial = structure.find("InitialUnknowns")
    for state in state_names(N):
        ET.SubElement(initial, "Unknown", index=str(index[f"der({state})"]))
    return pretty_xml(completed)


def add_log_categories(root: ET.Element) -> None:
    """The LogCategories of the native plumbing (``LOG_CATEGORIES``) into ``root``."""
    categories = ET.SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES:
        ET.SubElement(categories, "Category", name=name, description=text)


def add_variables_and_outputs(root: ET.Element, variables: list[FmuVariable]) -> None:
    """ModelVariables (value references in list order, ``der(x)`` marked as x's derivative) and
    the ModelStructure's Outputs into ``root``; ``complete_model_description`` adds the rest."""
    index = {v.name: i for i, v in enumerate(variables, start=1)}
    model_variables = ET.SubElement(root, "ModelVariables")
    for vr, v in enumerate(variables):
        sv = ET.SubElement(
            model_variables,
            "ScalarVariable",
            name=v.name,
            valueReference=str(vr),
            causality=v.causality,
            variability=v.variability,
        )
        typed = ET.SubElement(sv, v.type)
        if v.start is not None:
            typed.set("start", _fmt(v.start))
        if v.name.startswith("der("):
            typed.set("derivative", str(index[v.name[4:-1]]))
    outputs = ET.SubElement(ET.SubElement(root, "ModelStructure"), "Outputs")
    for i, v in enumerate(variables, start=1):
        if v.causality == "output":
            ET.SubElement(outputs, "Unknown", index=str(i))


def pretty_xml(element: ET.Element) -> bytes:
    """``element`` as indented UTF-8 XML (whitespace of an earlier printing dropped first)."""
    for node in element.iter():
        if node.text is not None and not node.text.strip():
            node.text = None
        node.tail = None
    text = ET.tostring(element, encoding="UTF-8")
    return minidom.parseString(text).toprettyxml(indent="  ", encoding="UTF-8")


def build_native_fmu(N: int = 2, out: str | Path = "fmus") -> Path:
    """Build ``{out}/NonholonomicColumnNative_N{N}.fmu`` and return its path."""
    N = SPECS["N"].check(N)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    model_id = identifier(N)
    target = (out / f"{model_id}.fmu").resolve()
    if not sys.platform.startswith("linux"):
        raise OSError("the native FMU's binary is built on Linux (its sources/ build elsewhere)")
    guid = _guid(N)
    with tempfile.TemporaryDirectory(prefix="nhfmu_native_") as tmp:
        sources = Path(tmp) / "sources"
        units = write_sources(N, sources, guid)
        binary = compile_library(sources, units, Path(tmp) / f"{model_id}.so")
        write_archive(target, model_description(N, guid, units), binary, sources)
    return target


def write_archive(target: Path, description: bytes, binary: Path, sources: Path) -> Path:
    """The .fmu ``target``: the modelDescription, ``binary`` as binaries/linux64/, every file of
    the folder ``sources`` as sources/."""
    with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as fmu:
        fmu.writestr("modelDescription.xml", description)
        fmu.write(binary, f"binaries/linux64/{binary.name}")
        for path in sorted(sources.iterdir()):
            fmu.write(path, f"sources/{path.name}")
    return target


__all__ = [
    "build_core_library",
    "build_native_fmu",
    "dependencies",
    "identifier",
    "model_description",
    "native_variables",
    "state_names",
    "variable_table_source",
    "write_archive",
    "write_sources",
]
