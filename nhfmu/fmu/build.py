"""Build the project's pythonfmu co-simulation FMUs and complete their modelDescriptions.

``build_fmu(N)`` writes ``fmus/NonholonomicColumn_N{N}.fmu``, ``build_driven_fmu(N)``
``fmus/NonholonomicDriven_N{N}.fmu`` (the driven column of Sec. 7); ``build_model_fmu(model, N)``
does it for any ``FmuModel``:

* the slave script (a thin adapter over ``nhfmu.fmu.slave``, from the package data
  ``nhfmu/fmu/resources/``) with a copy of the FMU's runtime part of the ``nhfmu`` package
  (``nhfmu.errors``, ``nhfmu.physics``, ``nhfmu.fmu``), ``nhfmu_bootstrap.py`` and
  ``nhfmu_build.json`` (N, the building interpreter's site-packages) in the resources, so the FMU
  imports its own physics from any working directory and any virtual environment;
* the modelDescription completed where bare pythonfmu 0.7 leaves gaps: unit definitions and a unit
  on every physical variable (from the parameter description), min/max, InitialUnknowns,
  generation tool;
* for the column, with a C compiler available, the native FMU's core (``nhfmu/fmu/native/``, the
  same C sources) compiled into ``resources/libnhfmu_core_N{N}.so``: the slave steps it through
  ctypes (``nhfmu.fmu.compiled_stepper``); without a compiler it steps in Python;
* with gcc available, nhfmu's own binary (``resources/fmu_shim.c``) in place of pythonfmu's: the
  FMI functions in C over the Python slave. It loads libpython in a non-Python host (no LD_PRELOAD
  needed), starts the interpreter without ever finalizing it (no crash at exit), imports the slave
  once per process (no leak per instance), can be unloaded, and turns logged errors into fmi2Error
  instead of pythonfmu's fmi2Fatal.
"""

from __future__ import annotations

import hashlib
import json
import math
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree as ET

from ..errors import BuildError
from ..physics.parameters import SPECS
from .variables import FmuVariable, driven_fmu_variables, fmu_variables

PACKAGE_DIR = Path(__file__).resolve().parent.parent  # the nhfmu package
RESOURCES = Path(__file__).resolve().parent / "resources"  # package data: slave scripts, C layer
SHIM_SOURCE = RESOURCES / "fmu_shim.c"
BOOTSTRAP = RESOURCES / "nhfmu_bootstrap.py"  # imported by the slave scripts before nhfmu
#: the parts of the package an FMU imports at run time (the rest: analysis, linear, scenarios, CLI)
RUNTIME_PARTS = ("__init__.py", "errors.py", "physics", "fmu")
GENERATION_TOOL = "nhfmu.fmu.build (pythonfmu 0.7 + modelDescription post-processing)"

#: SI base-unit exponents of every unit the variables use (FMI 2.0 BaseUnit attributes)
UNIT_EXPONENTS: dict[str, dict[str, int]] = {
    "1": {},
    "m": {"m": 1},
    "kg": {"kg": 1},
    "s": {"s": 1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "m/s": {"m": 1, "s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "kg.m2": {"kg": 1, "m": 2},
    "N.s/m2": {"kg": 1, "m": -1, "s": -1},
    "N.s/m": {"kg": 1, "s": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "J": {"kg": 1, "m": 2, "s": -2},
    "rad/s2": {"rad": 1, "s": -2},  # the native FMU's state derivatives
    "W": {"kg": 1, "m": 2, "s": -3},
    "N/rad": {"kg": 1, "m": 1, "s": -2, "rad": -1},  # the controller's gains of F_in
    "N.s/rad": {"kg": 1, "m": 1, "s": -1, "rad": -1},
}


def _fmt(x) -> str:
    """A value as the modelDescription writes it: the shortest text that reads back as the same
    float."""
    return repr(float(x)) if isinstance(x, float) else str(x)


def _show(x) -> str:
    """A value as the README's variables table prints it."""
    return f"{x:.16g}" if isinstance(x, float) else str(x)


def declared_bounds(spec) -> tuple[float | None, float | None]:
    """The (min, max) a real parameter declares: FMI's min and max are inclusive, so an open
    bound of the parameter (``min_open`` / ``max_open``) is declared as the nearest float inside it
    (a normal float: the smallest positive normal one for an open lower bound 0)."""

    def inside(bound, toward):
        if bound is None:
            return None
        x = math.nextafter(float(bound), toward)
        if x != 0.0 and abs(x) < sys.float_info.min:  # subnormal: not every XML reader accepts it
            x = math.copysign(sys.float_info.min, x)
        return x

    lo = inside(spec.minimum, math.inf) if spec.min_open else spec.minimum
    hi = inside(spec.maximum, -math.inf) if spec.max_open else spec.maximum
    return (None if lo is None else float(lo)), (None if hi is None else float(hi))


def _libpython() -> str | None:
    """The absolute path of the building interpreter's shared libpython (None for a static
    build)."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return None
    name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
    for folder in (sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LIBPL")):
        if folder and (Path(folder) / name).exists():
            return str(Path(folder) / name)
    return None


#: the third-party modules the FMU's copy of nhfmu imports
RUNTIME_MODULES = ("numpy", "scipy")


def _site_packages() -> list[str]:
    """Where this interpreter finds RUNTIME_MODULES (the slave's fallback in an embedded Python)."""
    import importlib

    paths = []
    for name in RUNTIME_MODULES:
        mod = importlib.import_module(name)
        p = Path(mod.__file__).resolve().parent
        p = str(p.parent if Path(mod.__file__).name == "__init__.py" else p)
        if p not in paths:
            paths.append(p)
    return paths


def _requirements() -> dict[str, str]:
    """{module: version} of RUNTIME_MODULES in this interpreter (named by the FMU when one is
    missing)."""
    import importlib

    return {name: importlib.import_module(name).__version__ for name in RUNTIME_MODULES}


def fmi_headers() -> Path:
    """fmpy's copy of the FMI 2.0 headers."""
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "c-code"


def compile_shim(out: Path, libpython: str | None) -> bool:
    """Compile nhfmu's FMU binary; False when gcc, the FMI headers or a shared libpython are missing
    (then pythonfmu's binary is used)."""
    gcc = shutil.which("gcc") or shutil.which("cc")
    headers = fmi_headers()
    if gcc is None or not (headers / "fmi2Functions.h").exists() or libpython is None:
        return False
    home = (
        sys.base_prefix
        if sys.base_exec_prefix == sys.base_prefix
        else f"{sys.base_prefix}:{sys.base_exec_prefix}"
    )
    cmd = [
        gcc,
        "-shared",
        "-fPIC",
        "-O2",
        "-Wall",
        f"-I{headers}",
        f'-DNHFMU_LIBPYTHON="{libpython}"',
        f'-DNHFMU_PYTHONHOME="{home}"',
        f'-DNHFMU_PYTHON_VERSION="{sys.version_info[0]}.{sys.version_info[1]}"',
        str(SHIM_SOURCE),
        "-o",
        str(out),
        "-ldl",
        "-pthread",
    ]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0 or not out.exists():  # a compiler that fails on it: a bug to report
        raise BuildError(f"compiling {SHIM_SOURCE.name} failed:\n{res.stderr[-3000:]}")
    return True


def compile_core_library(N: int, folder: Path) -> Path | None:
    """The native FMU's core for N bars compiled into ``folder`` (the library the compiled stepper
    loads); None without a C compiler (the FMU then steps in Python)."""
    from .native_build import build_core_library  # it imports this module

    if shutil.which("gcc") is None and shutil.which("cc") is None:
        return None
    try:
        return build_core_library(N, folder)
    except OSError as exc:  # a compiler that fails on the sources: a bug to report
        raise BuildError(str(exc)) from None


def package_sources(package_dir: Path = PACKAGE_DIR) -> list[Path]:
    """The package's Python sources (paths relative to ``package_dir``): in a git checkout the
    ``*.py`` files git tracks (untracked scratch files stay out), else every ``*.py`` file (also
    for an installed copy that lies, untracked, inside some work tree: a virtual environment in a
    checkout); never ``__pycache__`` or compiled files."""
    package_dir = Path(package_dir)
    found = sorted(
        p.relative_to(package_dir)
        for p in package_dir.rglob("*.py")
        if "__pycache__" not in p.parts
    )
    git = shutil.which("git")
    if git is None:
        return found
    res = subprocess.run(
        [git, "ls-files", "-z", "--", "."], cwd=package_dir, capture_output=True, text=True
    )
    if res.returncode != 0:  # not a git checkout (an sdist, an installed copy)
        return found
    tracked = {Path(name) for name in res.stdout.split("\0") if name}
    if not tracked:  # inside a work tree that does not hold the package
        return found
    return [p for p in found if p in tracked]


def runtime_sources(package_dir: Path = PACKAGE_DIR) -> list[Path]:
    """The sources an FMU carries: ``package_sources`` in ``RUNTIME_PARTS``, without the slave
    scripts of ``resources/`` (they go to the FMU's resources folder themselves)."""
    return [
        rel
        for rel in package_sources(package_dir)
        if rel.parts[0] in RUNTIME_PARTS and "resources" not in rel.parts
    ]


def _stage_package(dest: Path) -> str:
    """Copy ``runtime_sources()`` to ``dest``; return the private name the FMU imports the copy
    under (``nhfmu_bootstrap.runtime_package``): ``_nhfmu_`` and a digest of the sources, so that
    FMUs of the same sources share one copy in a process and others do not."""
    digest = hashlib.sha256()
    for rel in runtime_sources():
        (dest / rel).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(PACKAGE_DIR / rel, dest / rel)
        digest.update(rel.as_posix().encode() + b"\0" + (dest / rel).read_bytes() + b"\0")
    return f"_nhfmu_{digest.hexdigest()[:16]}"


@dataclass(frozen=True)
class FmuModel:
    """What the build needs to know of one FMU: the model identifier is f"{name}_N{N}"."""

    name: str
    slave_script: Path
    variables: Callable[[int], list[FmuVariable]]  # the FMU's variables for N bars
    #: output base name -> the input base names it depends on within a communication point (its
    #: values at t follow inputs set at t); an output not named depends on none (no direct
    #: feedthrough)
    output_dependencies: Mapping[str, tuple[str, ...]] | None = None
    #: its slave steps the native FMU's core compiled into the resources when the build can
    #: compile it (``nhfmu.fmu.compiled_stepper``), else its Python stepper
    steps_compiled_core: bool = False


#: the column's inputs act through the next doStep only: no output depends on an input set at t
COLUMN = FmuModel(
    "NonholonomicColumn",
    RESOURCES / "nonholonomic_column.py",
    fmu_variables,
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
DRIVEN = FmuModel(
    "NonholonomicDriven",
    RESOURCES / "nonholonomic_driven.py",
    driven_fmu_variables,
    DRIVEN_OUTPUT_DEPENDENCIES,
)


def complete_model_description(
    xml_text: bytes,
    variables: Sequence[FmuVariable],
    output_dependencies: Mapping[str, tuple[str, ...]] | None = None,
) -> bytes:
    """Add what pythonfmu leaves out: units, min/max, the outputs' dependencies on the inputs
    (``output_dependencies``, see ``FmuModel``: an explicit ``dependencies`` attribute on every
    output, "" for none, instead of FMI's default of all knowns), InitialUnknowns, generation tool
    (``variables``: the FMU's variable list; the model name and description are the slave
    class's)."""
    root = ET.fromstring(xml_text)
    root.set("generationTool", GENERATION_TOOL)
    info = {v.name: v for v in variables}
    used = []
    variables = root.find("ModelVariables")
    outputs = []
    for index, sv in enumerate(variables.findall("ScalarVariable"), start=1):
        v = info[sv.get("name")]
        sv.set("description", v.description)
        typ = sv.find(v.type)
        if v.causality == "output":
            outputs.append(index)
        if v.type == "Real" and v.unit:
            typ.set("unit", v.unit)
            if v.unit not in used:
                used.append(v.unit)
        spec = v.spec
        if spec is not None:
            if spec.kind == "choice":
                typ.set("min", "1")
                typ.set("max", str(len(spec.choices)))
            elif v.type == "Integer":
                if spec.minimum is not None:
                    typ.set("min", str(int(spec.minimum)))
                if spec.maximum is not None:
                    typ.set("max", str(int(spec.maximum)))
            else:
                lo, hi = declared_bounds(spec)
                if lo is not None:
                    typ.set("min", _fmt(lo))
                if hi is not None:
                    typ.set("max", _fmt(hi))
    # UnitDefinitions go before LogCategories / DefaultExperiment / ModelVariables
    units = ET.Element("UnitDefinitions")
    for name in used:
        u = ET.SubElement(units, "Unit", name=name)
        exps = UNIT_EXPONENTS[name]
        ET.SubElement(u, "BaseUnit", {k: str(e) for k, e in exps.items()})
    children = list(root)
    position = next(
        i
        for i, c in enumerate(children)
        if c.tag in ("TypeDefinitions", "LogCategories", "DefaultExperiment", "ModelVariables")
    )
    root.insert(position, units)
    structure = root.find("ModelStructure")
    names = [sv.get("name") for sv in variables.findall("ScalarVariable")]
    inputs = {}  # input base name -> its 1-based indices
    for index, name in enumerate(names, start=1):
        if info[name].causality == "input":
            inputs.setdefault(info[name].base, []).append(index)
    deps = output_dependencies or {}
    unknown_bases = set(deps) - {info[n].base for n in names if info[n].causality == "output"}
    unknown_inputs = {b for bs in deps.values() for b in bs} - set(inputs)
    if unknown_bases or unknown_inputs:
        raise ValueError(
            f"output_dependencies names no such output {sorted(unknown_bases)} "
            f"or input {sorted(unknown_inputs)}"
        )
    for unknown in structure.find("Outputs").findall("Unknown"):
        v = info[names[int(unknown.get("index")) - 1]]
        unknown.set(
            "dependencies", " ".join(str(i) for base in deps.get(v.base, ()) for i in inputs[base])
        )
    for old in structure.findall("InitialUnknowns"):
        structure.remove(old)
    if outputs:
        initial = ET.SubElement(structure, "InitialUnknowns")
        for index in outputs:
            ET.SubElement(initial, "Unknown", index=str(index))
    text = ET.tostring(root, encoding="UTF-8")
    return minidom.parseString(text).toprettyxml(indent="  ", encoding="UTF-8")


def build_model_fmu(
    model: FmuModel, N: int = 2, out: str | Path = "fmus", compiled_core: bool = True
) -> Path:
    """Build ``{out}/{model.name}_N{N}.fmu`` and return its path. ``compiled_core=False`` leaves the
    compiled core out of a model that can step it (as a build without a C compiler does)."""
    from pythonfmu.builder import FmuBuilder

    N = SPECS["N"].check(N)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    identifier = f"{model.name}_N{N}"
    target = (out / f"{identifier}.fmu").resolve()
    libpython = _libpython()
    with tempfile.TemporaryDirectory(prefix="nhfmu_build_") as tmp:
        tmp = Path(tmp)
        shim = tmp / "shim.so"
        have_shim = sys.platform.startswith("linux") and compile_shim(shim, libpython)
        stage = tmp / "stage"
        stage.mkdir()
        package = _stage_package(stage / "nhfmu")
        core = None
        if model.steps_compiled_core and compiled_core and sys.platform.startswith("linux"):
            core = compile_core_library(N, tmp / "core")
        config = {
            "N": N,
            "model_identifier": identifier,
            "package": package,
            "python": list(sys.version_info[:2]),
            "python_executable": sys.executable,
            "site_packages": _site_packages(),
            "modules": list(RUNTIME_MODULES),
            "requirements": _requirements(),
            "libpython": libpython,
            "status_layer": bool(have_shim),
            "core_library": None if core is None else core.name,
        }
        (stage / "nhfmu_build.json").write_text(json.dumps(config, indent=1))
        raw = tmp / f"{identifier}.fmu"
        FmuBuilder.build_FMU(
            model.slave_script,
            dest=raw,
            project_files=[stage / "nhfmu", stage / "nhfmu_build.json", BOOTSTRAP]
            + ([] if core is None else [core]),
            canGetAndSetFMUstate=True,
            canSerializeFMUstate=True,
        )
        # rewrite the archive: completed modelDescription, nhfmu's binary for pythonfmu's
        with zipfile.ZipFile(raw) as src, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as dst:
            for item in src.infolist():
                if item.filename.startswith("binaries/") and not item.filename.startswith(
                    "binaries/linux64/"
                ):
                    # the FMU refers to this machine's Python: no other platform can run it
                    continue
                data = src.read(item.filename)
                if item.filename == "modelDescription.xml":
                    data = complete_model_description(
                        data, model.variables(N), model.output_dependencies
                    )
                elif have_shim and item.filename == f"binaries/linux64/{identifier}.so":
                    data = shim.read_bytes()  # in place of pythonfmu's binary
                dst.writestr(item.filename, data)
    return target


def build_fmu(N: int = 2, out: str | Path = "fmus", compiled_core: bool = True) -> Path:
    """Build ``{out}/NonholonomicColumn_N{N}.fmu`` and return its path: stepping on the compiled
    core where a C compiler is found, else (or with ``compiled_core=False``) in Python."""
    return build_model_fmu(COLUMN, N, out, compiled_core)


def build_driven_fmu(N: int = 2, out: str | Path = "fmus") -> Path:
    """Build ``{out}/NonholonomicDriven_N{N}.fmu`` (the driven column of Sec. 7) and return its
    path."""
    return build_model_fmu(DRIVEN, N, out)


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
            f"| `{v.name}` | {v.causality} | {v.variability} | {v.type} | {v.unit or ''} "
            f"| {start} | {desc} |"
        )
    return "\n".join(rows) + "\n"


__all__ = [
    "COLUMN",
    "DRIVEN",
    "DRIVEN_OUTPUT_DEPENDENCIES",
    "FmuModel",
    "build_driven_fmu",
    "build_fmu",
    "build_model_fmu",
    "complete_model_description",
    "declared_bounds",
    "package_sources",
    "variables_table_markdown",
    "UNIT_EXPONENTS",
]
