"""Build the native NonholonomicColumn FMU: the column in C, no Python at run time (issue 10), as
an FMI 2.0 or an FMI 3.0 FMU (issue 17) with binaries for one or every platform.

``build_native_fmu(N)`` writes ``{out}/NonholonomicColumnNative_N{N}.fmu``, an FMI 2.0 FMU, and
``build_native_fmu(N, fmi=3)`` ``{out}/NonholonomicColumnNative_N{N}_fmi3.fmu``, its FMI 3.0 twin
(the same model identifier, variables and value references; a master swaps one for the other by
file name). Each has both ``<CoSimulation>`` and ``<ModelExchange>`` and one binary for both:

* ``sources/``: the C files of the core (``nhfmu/fmu/core/``: physics, the DOP853 stepper, the
  column's core API), the model contract ``model.h`` with the column's model file
  ``column_fmu.c``, the plumbing both versions share (``instance.[ch]``) and the version's own
  (``fmi2Functions.c`` or ``fmi3Functions.c``), the version's FMI headers, and three generated
  files: ``model_config.h`` and ``model_variables.c`` from the pythonfmu FMU's variable list
  (``nhfmu.fmu.variables.fmu_variables``, itself from ``PARAMETER_SPECS``: names, value
  references, types, causality, variability, start values, ranges and their words) plus the Model
  Exchange state derivatives, and ``dop853_coefficients.h`` from scipy's DOP853 tableau. FMI 2.0
  lists them as ``<SourceFiles>``, FMI 3.0 in ``sources/buildDescription.xml``.
* ``binaries/``: the shared library compiled from exactly those sources for each platform asked
  (``nhfmu.fmu.native.platforms``: the host's with the system compiler, the others with zig); it
  needs the C runtime only and exports the FMI functions only.
* ``modelDescription.xml``: every variable of the pythonfmu FMU with the same name, value reference,
  causality, variability, unit, min/max, start and description (units, bounds, descriptions and
  InitialUnknowns by ``nhfmu.fmu.model_description.complete_model_description``), then ``der(...)``
  locals for the continuous states theta, X, omega, E_diss, W_in, and the ModelStructure's
  dependencies. The FMI 3.0 one is translated from it (``fmi3_model_description``): Float64 and
  Int32 variables, the independent variable ``time`` (value reference after all the others), the
  ModelStructure by value reference.
"""

from __future__ import annotations

import ast
import hashlib
import os
import shutil
import tempfile
import uuid
from collections.abc import Mapping
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree as ET

from ...errors import BuildError
from ...physics.parameters import SPECS
from ..atomic import archive
from ..core.build import (
    CORE_DIR,
    CORE_SOURCES,
    compile_library,
    core_files,
    generated_sources,
    identifier,
    write_core_sources,
)
from ..documentation import DOCUMENTATION, column_page, native_build_html, native_runtime_html
from ..model_description import (
    TIME_DESCRIPTION,
    complete_model_description,
    declare_initial_dependencies,
    fmi_headers,
    fmt_value,
)
from ..python.build import COLUMN
from ..variables import (
    CRITICAL_LOAD_OUTPUTS,
    EVENT_INDICATORS,
    STABILITY_OUTPUTS,
    FmuVariable,
    native_variables,
    stability_variables,
    state_names,
)
from .platforms import (
    ALL,
    CROSS_EXTRA,
    HOST,
    PLATFORMS,
    cross_compiler_available,
    host_platform,
    parse_platforms,
    universal_binary,
    zig_command,
    zig_environment,
)

NATIVE_DIR = Path(__file__).resolve().parent
GENERATION_TOOL = "nhfmu.fmu.native.build (C sources generated from nhfmu's variable list)"
FMI_VERSIONS = (2, 3)
#: the model file of the column
MODEL_FILE = NATIVE_DIR / "column_fmu.c"
#: the headers of each FMI version (fmpy's copies: FMI 2.0.x and FMI 3.0.1, BSD-2-Clause)
FMI_HEADERS = {
    2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
    3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"),
}


def check_fmi_version(fmi) -> int:
    """``fmi`` as 2 or 3; a BuildError naming the option for anything else."""
    if str(fmi) not in ("2", "3"):
        raise BuildError(f"--fmi {fmi} is invalid: allowed 2 (FMI 2.0) or 3 (FMI 3.0)")
    return int(fmi)


def plumbing_units(fmi: int) -> tuple[str, ...]:
    """The plumbing's compilation units: what both FMI versions share, then the version's own."""
    return ("instance.c", f"fmi{fmi}Functions.c")


def plumbing_files(fmi: int) -> tuple[Path, ...]:
    """The FMI plumbing that a native FMU of FMI version ``fmi`` compiles with its model file and
    its generated model_config.h and model_variables.c: the model contract, the shared instance,
    the version's functions and the core's variable checks and message formatting."""
    return (
        NATIVE_DIR / "model.h",
        NATIVE_DIR / "instance.h",
        *(NATIVE_DIR / unit for unit in plumbing_units(fmi)),
        CORE_DIR / "variables.c",
        CORE_DIR / "variables.h",
        CORE_DIR / "pyformat.c",
        CORE_DIR / "pyformat.h",
        CORE_DIR / "nh_common.h",
    )


def fmu_sources(fmi: int) -> tuple[str, ...]:
    """The column FMU's compilation units: the core's, the plumbing's, the model file."""
    return CORE_SOURCES + plumbing_units(fmi) + (MODEL_FILE.name,)


def column_fmu_files(fmi: int) -> tuple[Path, ...]:
    """The column's own FMI files beside the core's."""
    return (
        NATIVE_DIR / "model.h",
        NATIVE_DIR / "instance.h",
        *(NATIVE_DIR / unit for unit in plumbing_units(fmi)),
        MODEL_FILE,
    )


def fmu_file_name(model_id: str, fmi: int) -> str:
    """FMI 2.0: ``{model_id}.fmu`` (as always); FMI 3.0: ``{model_id}_fmi3.fmu``."""
    return f"{model_id}.fmu" if fmi == 2 else f"{model_id}_fmi3.fmu"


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


def _static_files(fmi: int) -> list[Path]:
    return core_files() + list(column_fmu_files(fmi))


def guid_of(name: str, static_files, generated: dict[str, str], fmi: int) -> str:
    """A GUID (FMI 3.0: the instantiationToken) that changes whenever the sources, the interface
    or the FMI version change (and only then)."""
    digest = hashlib.sha256()
    for path in static_files:
        digest.update(path.name.encode() + path.read_bytes())
    for file_name, text in generated.items():
        digest.update(file_name.encode() + text.encode())
    version = "" if fmi == 2 else f":fmi{fmi}"
    return (
        "{"
        + str(uuid.uuid5(uuid.NAMESPACE_URL, f"nhfmu:{name}{version}:{digest.hexdigest()}"))
        + "}"
    )


def _guid(N: int, fmi: int = 2) -> str:
    return guid_of(identifier(N), _static_files(fmi), generated_sources(N, ""), fmi)


def copy_fmi_headers(fmi: int, folder: Path) -> None:
    for name in FMI_HEADERS[fmi]:
        shutil.copy2(fmi_headers() / name, folder / name)


def write_sources(N: int, folder: Path, guid: str | None = None, fmi: int = 2) -> list[str]:
    """Every C file the FMU needs, into ``folder``; returns the names of the compilation units."""
    write_core_sources(N, folder, guid or _guid(N, fmi))
    for path in column_fmu_files(fmi):
        shutil.copy2(path, folder / path.name)
    copy_fmi_headers(fmi, folder)
    return list(fmu_sources(fmi))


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
            "numberOfEventIndicators": str(len(EVENT_INDICATORS)),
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
        stopTime=fmt_value(float(slave["stop_time"])),
        stepSize="0.01",
    )
    add_variables_and_outputs(root, variables)
    completed = ET.fromstring(
        complete_model_description(
            ET.tostring(root, encoding="UTF-8"), variables, None, GENERATION_TOOL
        )
    )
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
    declare_initial_dependencies(structure, [v.name for v in variables], initial_dependencies(N))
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
        typed = ET.SubElement(sv, "Integer" if v.type == "Boolean" else v.type)  # FMI 2.0: 0/1
        if v.start is not None:
            typed.set("start", fmt_value(v.start))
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


# --- FMI 3.0 --------------------------------------------------------------------------------------
#: FMI 2.0's interface attributes under their FMI 3.0 names (None: FMI 3.0 has no such attribute)
_FMI3_ATTRIBUTES = {
    "modelIdentifier": "modelIdentifier",
    "needsExecutionTool": "needsExecutionTool",
    "canBeInstantiatedOnlyOncePerProcess": "canBeInstantiatedOnlyOncePerProcess",
    "canGetAndSetFMUstate": "canGetAndSetFMUState",
    "canSerializeFMUstate": "canSerializeFMUState",
    "providesDirectionalDerivative": "providesDirectionalDerivatives",
    "canHandleVariableCommunicationStepSize": "canHandleVariableCommunicationStepSize",
    "maxOutputDerivativeOrder": "maxOutputDerivativeOrder",
    "canNotUseMemoryManagementFunctions": None,  # FMI 3.0 has no memory callbacks
    "canInterpolateInputs": None,  # FMI 3.0 has no input derivatives
    "completedIntegratorStepNotNeeded": None,  # needsCompletedIntegratorStep below
}
_FMI3_TYPES = {"Real": "Float64", "Integer": "Int32"}


def fmi3_model_description(fmi2_description: bytes, guid: str) -> bytes:
    """The FMI 3.0 modelDescription of a native FMU from its FMI 2.0 one: the same model, log
    categories, default experiment, units and variables (name, value reference, causality,
    variability, description, unit, min, max, start), typed Float64 and Int32 (the stability
    flags Boolean, Integer 0/1 in FMI 2.0); the independent
    variable ``time`` with the value reference after every other; the interfaces' flags under
    their FMI 3.0 names, with adjoint derivatives and no event mode; the ModelStructure by value
    reference (Output, ContinuousStateDerivative, InitialUnknown)."""
    fmi2 = ET.fromstring(fmi2_description)
    dropped = ("fmiVersion", "guid", "numberOfEventIndicators")
    attributes = {k: v for k, v in fmi2.attrib.items() if k not in dropped}
    root = ET.Element(
        "fmiModelDescription", {"fmiVersion": "3.0", **attributes, "instantiationToken": guid}
    )
    for tag in ("ModelExchange", "CoSimulation"):
        interface = fmi2.find(tag)
        if interface is None:
            continue
        flags = {_FMI3_ATTRIBUTES[k]: v for k, v in interface.attrib.items() if _FMI3_ATTRIBUTES[k]}
        flags["providesAdjointDerivatives"] = flags["providesDirectionalDerivatives"]
        if tag == "ModelExchange":
            flags["needsCompletedIntegratorStep"] = "false"
        else:
            flags["hasEventMode"] = "false"
        ET.SubElement(root, tag, flags)
    units = fmi2.find("UnitDefinitions")
    if units.find("Unit[@name='s']") is None:  # the unit of time
        ET.SubElement(ET.SubElement(units, "Unit", name="s"), "BaseUnit", s="1")
    root.append(units)
    for tag in ("LogCategories", "DefaultExperiment"):
        if fmi2.find(tag) is not None:
            root.append(fmi2.find(tag))
    variables = fmi2.find("ModelVariables").findall("ScalarVariable")
    vr_of_index = {i: sv.get("valueReference") for i, sv in enumerate(variables, start=1)}
    model_variables = ET.SubElement(root, "ModelVariables")
    ET.SubElement(
        model_variables,
        "Float64",
        name="time",
        valueReference=str(len(variables)),
        causality="independent",
        variability="continuous",
        description=TIME_DESCRIPTION,
        unit="s",
    )
    booleans = {v.name for v in stability_variables() if v.type == "Boolean"}
    for sv in variables:
        (typed,) = list(sv)
        tag = "Boolean" if sv.get("name") in booleans else _FMI3_TYPES[typed.tag]
        element = ET.SubElement(model_variables, tag, sv.attrib)
        for key, value in typed.attrib.items():
            element.set(key, vr_of_index[int(value)] if key == "derivative" else value)
    structure = ET.SubElement(root, "ModelStructure")
    for group, tag in (
        ("Outputs", "Output"),
        ("Derivatives", "ContinuousStateDerivative"),
        ("InitialUnknowns", "InitialUnknown"),
    ):
        for unknown in fmi2.findall(f"ModelStructure/{group}/Unknown"):
            element = ET.SubElement(
                structure, tag, valueReference=vr_of_index[int(unknown.get("index"))]
            )
            if unknown.get("dependencies") is not None:
                element.set(
                    "dependencies",
                    " ".join(vr_of_index[int(i)] for i in unknown.get("dependencies").split()),
                )
            if unknown.get("dependenciesKind") is not None:
                element.set("dependenciesKind", unknown.get("dependenciesKind"))
    # the event indicators (the column's, in Model Exchange): FMI 3.0 names them by their variables
    vr_of_name = {sv.get("name"): sv.get("valueReference") for sv in variables}
    if fmi2.find("ModelExchange") is not None:
        for name, _, _ in EVENT_INDICATORS[: int(fmi2.get("numberOfEventIndicators", "0"))]:
            ET.SubElement(structure, "EventIndicator", valueReference=vr_of_name[name])
    return pretty_xml(root)


def build_description(model_id: str, sources: list[str]) -> bytes:
    """FMI 3.0's ``sources/buildDescription.xml``: the C99 files to compile for ``model_id``."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    configuration = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model_id)
    files = ET.SubElement(configuration, "SourceFileSet", language="C99")
    for name in sources:
        ET.SubElement(files, "SourceFile", name=name)
    return pretty_xml(root)


# --- binaries -------------------------------------------------------------------------------------
def binary_folders(fmi: int, platforms: str) -> dict[str, list[str]]:
    """{binaries folder: the platforms compiled into it} of ``--platforms`` for FMI version
    ``fmi``: FMI 3.0 one folder a platform; FMI 2.0 its three folders, darwin64 universal, with no
    aarch64-linux (a BuildError when it is named: FMI 2.0 has no folder for it)."""
    names = parse_platforms(platforms)
    if fmi == 3:
        return {name: [name] for name in names}
    folders: dict[str, list[str]] = {}
    for name in names:
        folder = PLATFORMS[name].fmi2_folder
        if folder is None and platforms != ALL:
            raise BuildError(
                f"--platforms {name}: FMI 2.0 names no binaries folder for it; build it into the "
                "FMI 3.0 FMU (--fmi 3), or take --platforms all (which leaves it out of FMI 2.0)"
            )
        if folder is not None:
            folders.setdefault(folder, []).append(name)
    return folders


def compile_binaries(
    sources: Path,
    units: list[str],
    model_id: str,
    fmi: int,
    platforms: str,
    work: Path,
    host_compiler: str = "system",
) -> dict[str, Path]:
    """Compile the FMU's binaries: {path in the archive: the library}. The host's platform with
    the system's C compiler (``host_compiler="zig"``: with the cross-compiler, as the others)."""
    if host_compiler not in ("system", "zig"):
        raise BuildError(f"host_compiler {host_compiler!r} is invalid: allowed 'system' or 'zig'")
    folders = binary_folders(fmi, platforms)
    needed = [name for names in folders.values() for name in names]
    crossed = [n for n in needed if n != host_platform() or host_compiler == "zig"]
    if crossed and not cross_compiler_available():
        raise BuildError(
            f"--platforms {','.join(crossed)} needs the cross-compiler: {CROSS_EXTRA} (ziglang "
            f"and lief); without it build the host's platform only (--platforms {HOST})"
        )

    def compile_for(name: str) -> Path:
        target = PLATFORMS[name]
        library = f"{model_id}{target.suffix}"
        (work / name).mkdir(parents=True)
        # every file the compiler writes (a DLL's .pdb and .lib among them) stays in work/
        return compile_library(
            sources,
            units,
            work / name / library,
            command=zig_command(target) if name in crossed else None,
            link_flags=target.link_flags(library),
            env=zig_environment() if name in crossed else None,
        )

    # one compiler process per core: the platforms' builds are independent (zig locks its cache)
    with ThreadPoolExecutor(max_workers=max(1, min(len(needed), os.cpu_count() or 1))) as pool:
        built = dict(zip(needed, pool.map(compile_for, needed), strict=True))
    binaries = {}
    for folder, names in folders.items():
        library = built[names[0]].name
        if len(names) > 1:  # darwin64: the universal binary of both Mac slices
            universal = work / "darwin64" / library
            universal.parent.mkdir()
            binaries[f"binaries/{folder}/{library}"] = universal_binary(
                [built[n] for n in names], universal
            )
        else:
            binaries[f"binaries/{folder}/{library}"] = built[names[0]]
    return binaries


def build_native_fmu(
    N: int = 2,
    out: str | Path = "fmus",
    fmi: int | str = 2,
    platforms: str = HOST,
    host_compiler: str = "system",
) -> Path:
    """Build ``{out}/NonholonomicColumnNative_N{N}.fmu`` (FMI 2.0) or ``..._fmi3.fmu`` (FMI 3.0)
    with the binaries of ``platforms`` (``host``, ``all`` or a comma-separated list of
    ``nhfmu.fmu.native.platforms.PLATFORMS``) and return its path."""
    N = SPECS["N"].check(N)
    fmi = check_fmi_version(fmi)
    binary_folders(fmi, platforms)  # bad values refused before anything is built
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    model_id = identifier(N)
    target = (out / fmu_file_name(model_id, fmi)).resolve()
    guid = _guid(N, fmi)
    with tempfile.TemporaryDirectory(prefix="nhfmu_native_") as tmp:
        sources = Path(tmp) / "sources"
        units = write_sources(N, sources, guid, fmi)
        description = model_description(N, guid, units)
        if fmi == 3:
            description = fmi3_model_description(description, guid)
            (sources / "buildDescription.xml").write_bytes(build_description(model_id, units))
        binaries = compile_binaries(
            sources, units, model_id, fmi, platforms, Path(tmp) / "binaries", host_compiler
        )
        page = column_page(
            N,
            native_variables(N),
            _pythonfmu_slave_attributes()["description"],
            model_id,
            f"{fmi}.0",
            native_build_html(model_id, units, f"{fmi}.0"),
            native_runtime_html(),
            "Co-simulation and model exchange from one binary, with exact directional derivatives"
            " (dual numbers through the same C code) and FMU states; no Python at run time.",
        )
        write_archive(target, description, binaries, sources, {DOCUMENTATION: page})
    return target


def write_archive(
    target: Path,
    description: bytes,
    binaries: dict[str, Path],
    sources: Path,
    extra: Mapping[str, bytes] | None = None,
) -> Path:
    """The .fmu ``target``: the modelDescription, the ``binaries`` {path in the archive: file},
    every file of the folder ``sources`` as sources/, and ``extra`` {archive name: bytes} (the
    documentation)."""
    with archive(target) as fmu:
        fmu.writestr("modelDescription.xml", description)
        for name, path in binaries.items():
            fmu.write(path, name)
        for path in sorted(sources.iterdir()):
            fmu.write(path, f"sources/{path.name}")
        for name, data in (extra or {}).items():
            fmu.writestr(name, data)
    return target


__all__ = [
    "FMI_VERSIONS",
    "build_description",
    "build_native_fmu",
    "check_fmi_version",
    "compile_binaries",
    "dependencies",
    "fmi3_model_description",
    "fmu_file_name",
    "model_description",
    "plumbing_files",
    "write_archive",
    "write_sources",
]
