"""The build of every FMU: ``build_model(record, N, ...)`` computes the build context once
(``build_context``) and passes the record and the context through five steps, each a function
here:

1. ``generate``: the files the FMU is made from: a native FMU's C sources (the record's C files,
   the FMI plumbing of the version, its model file, the files generated for N bars, the FMI
   headers; FMI 3.0's buildDescription.xml), a pythonfmu FMU's staged package and its
   ``nhfmu_build.json``;
2. ``describe``: the modelDescription (native: ``nhfmu.fmu.building.fmi_xml``; pythonfmu:
   pythonfmu's archive of the slave script, its modelDescription completed);
3. ``compile``: the binaries (native: for every platform asked; pythonfmu: nhfmu's FMI layer in C
   and the column's core);
4. ``document``: ``documentation/index.html`` (the record's page, with the words on how the FMU
   is built and what it needs at run time);
5. ``archive``: the .fmu, written whole or not at all (``nhfmu.fmu.atomic``), reproducibly.
"""

from __future__ import annotations

import json
import shutil
import sys
import tempfile
import zipfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

from ...errors import BuildError
from ...physics.parameters import SPECS
from ..atomic import (
    ReproducibleZipFile,
    atomic_path,
    reproducible_description,
    with_contents_guid,
)
from ..atomic import archive as open_archive
from ..documentation import (
    DOCUMENTATION,
    native_build_html,
    native_runtime_html,
    pythonfmu_build_html,
    pythonfmu_runtime_html,
)
from ..model_description import complete_model_description, fmi_headers
from . import pythonfmu as pythonfmu_build
from .compiler import binary_folders, compile_binaries
from .fmi_xml import build_description, fmi2_model_description, fmi3_model_description, guid_of
from .platforms import HOST
from .record import BuildContext, ModelRecord
from .variable_table import variable_table_source

FMI_VERSIONS = (2, 3)
#: the headers of each FMI version (fmpy's copies: FMI 2.0.x and FMI 3.0.1, BSD-2-Clause)
FMI_HEADERS = {
    2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
    3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h"),
}
#: the FMI plumbing every native FMU compiles with its model file (nhfmu/fmu/native/)
NATIVE_DIR = Path(__file__).resolve().parents[1] / "native"
#: the variable table every native FMU generates from its variables (``variable_table``)
VARIABLE_TABLE = "model_variables.c"


def check_fmi_version(fmi) -> int:
    """``fmi`` as 2 or 3; a BuildError naming the option for anything else."""
    if str(fmi) not in ("2", "3"):
        raise BuildError(f"--fmi {fmi} is invalid: allowed 2 (FMI 2.0) or 3 (FMI 3.0)")
    return int(fmi)


def plumbing_units(fmi: int) -> tuple[str, ...]:
    """The plumbing's compilation units: the variable table and its checks, what both FMI
    versions share, then the version's own."""
    return ("variables.c", VARIABLE_TABLE, "instance.c", f"fmi{fmi}Functions.c")


def plumbing_files(fmi: int) -> tuple[Path, ...]:
    """The FMI plumbing of FMI version ``fmi`` (not generated): the model contract, the variables'
    header, the shared instance, the version's functions."""
    return (
        NATIVE_DIR / "model.h",
        NATIVE_DIR / "variables.h",
        NATIVE_DIR / "instance.h",
        *(NATIVE_DIR / unit for unit in plumbing_units(fmi) if unit != VARIABLE_TABLE),
    )


def static_files(record: ModelRecord, fmi: int) -> list[Path]:
    """The C files a native FMU of ``record`` copies into its sources (not generated)."""
    return [*record.c_files, *plumbing_files(fmi), record.model_file]


def compilation_units(record: ModelRecord, fmi: int) -> list[str]:
    """A native FMU's compilation units, in the order given to the compiler."""
    return [*record.c_units, *plumbing_units(fmi), record.model_file.name]


def fmu_file_name(model_id: str, fmi: int) -> str:
    """FMI 2.0: ``{model_id}.fmu`` (as always); FMI 3.0: ``{model_id}_fmi3.fmu``."""
    return f"{model_id}.fmu" if fmi == 2 else f"{model_id}_fmi3.fmu"


def build_context(
    record: ModelRecord,
    N: int,
    out: str | Path,
    fmi: int | str = 2,
    platforms: str = HOST,
    host_compiler: str = "system",
    compiled_core: bool = True,
) -> BuildContext:
    """What one build of ``record`` is, computed once (bad values refused before anything is
    built): N, the FMI version, the variables, the GUID of a native FMU's sources (it changes
    whenever the sources, the interface or the FMI version change, and only then), the target."""
    N = SPECS["N"].check(N)
    fmi = check_fmi_version(fmi)
    if record.native:
        binary_folders(fmi, platforms)
    elif fmi != 2:
        raise BuildError(f"--fmi {fmi}: the pythonfmu FMUs are FMI 2.0 only")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    model_id = record.identifier(N)
    variables = record.variables(N)
    guid = ""
    if record.native:
        generated = generated_files(record, N, variables, "")
        guid = guid_of(model_id, static_files(record, fmi), generated, fmi)
    return BuildContext(
        N=N,
        fmi=fmi,
        model_id=model_id,
        description=record.description,
        variables=variables,
        guid=guid,
        target=(out / fmu_file_name(model_id, fmi)).resolve(),
        platforms=platforms,
        host_compiler=host_compiler,
        compiled_core=compiled_core
        and record.steps_compiled_core
        and pythonfmu_build.can_compile_core(),
    )


@dataclass(frozen=True)
class Sources:
    """What ``generate`` made in the build's folder: a native FMU's sources/ folder and its
    compilation units; a pythonfmu FMU's staged files and its build configuration."""

    folder: Path
    units: list[str]
    config: dict | None = None


def generated_files(record: ModelRecord, N: int, variables: list, guid: str) -> dict[str, str]:
    """{file name: text} of every C file generated for a native FMU: its record's, then the
    variable table."""
    generator = f"nhfmu.fmu.building.variable_table for {record.identifier(N)}"
    table = variable_table_source(variables, generator)
    return {**record.generated(N, variables, guid), VARIABLE_TABLE: table}


# --- 1. generate ----------------------------------------------------------------------------------
def generate(record: ModelRecord, context: BuildContext, work: Path) -> Sources:
    """The files the FMU is made from, in ``work``."""
    if not record.native:
        return _stage_pythonfmu(record, context, work)
    folder = work / "sources"
    folder.mkdir(parents=True)
    for path in static_files(record, context.fmi):
        shutil.copy2(path, folder / path.name)
    for name, text in generated_files(record, context.N, context.variables, context.guid).items():
        (folder / name).write_text(text)
    for name in FMI_HEADERS[context.fmi]:
        shutil.copy2(fmi_headers() / name, folder / name)
    units = compilation_units(record, context.fmi)
    if context.fmi == 3:
        (folder / "buildDescription.xml").write_bytes(build_description(context.model_id, units))
    return Sources(folder, units)


def _stage_pythonfmu(record: ModelRecord, context: BuildContext, work: Path) -> Sources:
    """The package copy, ``nhfmu_build.json`` (N, the building interpreter's environment, whether
    nhfmu's FMI layer and the compiled core are in) beside the slave script's bootstrap."""
    stage = work / "stage"
    stage.mkdir()
    libpython = pythonfmu_build.libpython()
    config = {
        "N": context.N,
        "model_identifier": context.model_id,
        "package": pythonfmu_build.stage_package(stage / "nhfmu"),
        "python": list(sys.version_info[:2]),
        "python_executable": sys.executable,
        "site_packages": pythonfmu_build.site_packages(),
        "modules": list(pythonfmu_build.RUNTIME_MODULES),
        "requirements": pythonfmu_build.requirements(),
        "libpython": libpython,
        "status_layer": pythonfmu_build.can_compile_shim(libpython),
        "core_library": pythonfmu_build.core_library_name(context.N)
        if context.compiled_core
        else None,
    }
    (stage / "nhfmu_build.json").write_text(json.dumps(config, indent=1))
    return Sources(stage, [], config)


# --- 2. describe ----------------------------------------------------------------------------------
def describe(record: ModelRecord, context: BuildContext, sources: Sources, work: Path) -> bytes:
    """The FMU's modelDescription.xml."""
    if not record.native:
        return _pythonfmu_description(record, context, sources, work)
    description = fmi2_model_description(record, context, sources.units)
    if context.fmi == 3:
        booleans = [v.name for v in context.variables if v.type == "Boolean"]
        description = fmi3_model_description(
            description, context.guid, booleans, record.event_indicators
        )
    return description


def _raw_archive(context: BuildContext, work: Path) -> Path:
    return work / f"{context.model_id}.fmu"


def _pythonfmu_description(
    record: ModelRecord, context: BuildContext, sources: Sources, work: Path
) -> bytes:
    """pythonfmu's archive of the slave script and the staged files, and its modelDescription
    completed (units, ranges, dependencies, InitialUnknowns: ``complete_model_description``)."""
    raw = _raw_archive(context, work)
    pythonfmu_build.run_pythonfmu_builder(
        record.slave_script,
        raw,
        [sources.folder / "nhfmu", sources.folder / "nhfmu_build.json", pythonfmu_build.BOOTSTRAP],
        work,
    )
    with zipfile.ZipFile(raw) as fmu:
        bare = fmu.read("modelDescription.xml")
    return complete_model_description(
        bare, context.variables, record.output_dependencies, record.generation_tool
    )


# --- 3. compile -----------------------------------------------------------------------------------
def compile(record: ModelRecord, context: BuildContext, sources: Sources, work: Path):
    """The binaries: {path in the archive: the file}."""
    if record.native:
        return compile_binaries(
            sources.folder,
            sources.units,
            context.model_id,
            context.fmi,
            context.platforms,
            work / "binaries",
            context.host_compiler,
        )
    binaries = {}
    if sources.config["status_layer"]:
        shim = pythonfmu_build.compile_shim(work / "shim.so", sources.config["libpython"])
        binaries[f"binaries/linux64/{context.model_id}.so"] = shim
    if sources.config["core_library"]:
        core = pythonfmu_build.compile_core_library(context.N, work / "core")
        binaries[f"resources/{core.name}"] = core
    return binaries


# --- 4. document ----------------------------------------------------------------------------------
def document(record: ModelRecord, context: BuildContext, sources: Sources) -> bytes:
    """The FMU's documentation/index.html."""
    if record.native:
        build = native_build_html(context.model_id, sources.units, context.fmi_version)
        return record.page(context, build, native_runtime_html())
    command = record.command.format(N=context.N)
    runtime = pythonfmu_runtime_html(
        command, sys.executable, sources.config["requirements"], context.compiled_core
    )
    return record.page(context, pythonfmu_build_html(command), runtime)


# --- 5. archive -----------------------------------------------------------------------------------
def archive(
    record: ModelRecord,
    context: BuildContext,
    sources: Sources,
    description: bytes,
    binaries: dict[str, Path],
    page: bytes,
    work: Path,
) -> Path:
    """The .fmu ``context.target``: native: the modelDescription, the binaries, every file of
    the sources as sources/, the documentation; pythonfmu: pythonfmu's archive with the completed
    modelDescription, nhfmu's binary for pythonfmu's, the compiled core and the documentation,
    reproducibly (members by name, the GUID of the contents where pythonfmu draws a new one),
    checked to run before it replaces the one before."""
    if record.native:
        return write_archive(
            context.target, description, binaries, sources.folder, {DOCUMENTATION: page}
        )
    members = {}
    with zipfile.ZipFile(_raw_archive(context, work)) as raw:
        for name in raw.namelist():
            if name.startswith("binaries/") and not name.startswith("binaries/linux64/"):
                # the FMU refers to this machine's Python: no other platform can run it
                continue
            members[name] = raw.read(name)
    for name, path in binaries.items():
        # nhfmu's binary in place of pythonfmu's (none of pythonfmu's: none), the core beside
        if name in members or not name.startswith("binaries/"):
            members[name] = path.read_bytes()
    members = {name: members[name] for name in sorted(members)}
    members["modelDescription.xml"] = reproducible_description(description)
    members[DOCUMENTATION] = page
    guid = ET.fromstring(members["modelDescription.xml"]).get("guid")
    members = with_contents_guid(members, guid, "pythonfmu")
    with atomic_path(context.target) as part:
        with ReproducibleZipFile(part) as fmu:
            for name, data in members.items():
                fmu.writestr(name, data)
        # complete on disk, checked before it replaces the old archive
        pythonfmu_build.check_built_fmu(part, context.target)
    return context.target


def write_archive(
    target: Path,
    description: bytes,
    binaries: dict[str, Path],
    sources: Path,
    extra: Mapping[str, bytes] | None = None,
) -> Path:
    """The native .fmu ``target``: the modelDescription, the ``binaries`` {path in the archive:
    file}, every file of the folder ``sources`` as sources/, and ``extra`` {archive name: bytes}
    (the documentation)."""
    with open_archive(target) as fmu:
        fmu.writestr("modelDescription.xml", description)
        for name, path in binaries.items():
            fmu.write(path, name)
        for path in sorted(sources.iterdir()):
            fmu.write(path, f"sources/{path.name}")
        for name, data in (extra or {}).items():
            fmu.writestr(name, data)
    return target


def build_model(
    record: ModelRecord,
    N: int = 2,
    out: str | Path = "fmus",
    fmi: int | str = 2,
    platforms: str = HOST,
    host_compiler: str = "system",
    compiled_core: bool = True,
) -> Path:
    """Build the FMU of ``record`` for N bars into ``out`` through the five steps; returns its
    path. ``platforms``: ``host``, ``all`` or a comma-separated list of
    ``nhfmu.fmu.building.platforms.PLATFORMS`` (a native FMU's); ``compiled_core=False`` leaves
    the compiled core out of a pythonfmu FMU that can step it."""
    context = build_context(record, N, out, fmi, platforms, host_compiler, compiled_core)
    with tempfile.TemporaryDirectory(prefix=f"nhfmu_{record.name}_") as tmp:
        work = Path(tmp)
        sources = generate(record, context, work)
        description = describe(record, context, sources, work)
        binaries = compile(record, context, sources, work)
        page = document(record, context, sources)
        return archive(record, context, sources, description, binaries, page, work)


__all__ = [
    "FMI_VERSIONS",
    "Sources",
    "archive",
    "build_context",
    "build_model",
    "check_fmi_version",
    "compilation_units",
    "compile",
    "describe",
    "document",
    "fmu_file_name",
    "generate",
    "plumbing_files",
    "static_files",
    "write_archive",
]
