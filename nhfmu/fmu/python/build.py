"""Build the project's pythonfmu co-simulation FMUs and complete their modelDescriptions.

``build_fmu(N)`` writes ``fmus/NonholonomicColumn_N{N}.fmu``, ``build_driven_fmu(N)``
``fmus/NonholonomicDriven_N{N}.fmu`` (the driven column of Sec. 7); ``build_model_fmu(model, N)``
does it for any ``FmuModel``:

* the slave script (a thin adapter over ``nhfmu.fmu.python.slave``, from the package data
  ``nhfmu/fmu/python/resources/``) with a copy of the FMU's runtime part of the ``nhfmu`` package
  (``nhfmu.errors``, ``nhfmu.physics``, ``nhfmu.fmu``), ``nhfmu_bootstrap.py`` and
  ``nhfmu_build.json`` (N, the building interpreter's site-packages) in the resources, so the FMU
  imports its own physics from any working directory and any virtual environment;
* the modelDescription completed where bare pythonfmu 0.7 leaves gaps: unit definitions and a unit
  on every physical variable (from the parameter description), min/max, InitialUnknowns,
  generation tool;
* for the column, with a C compiler available, the native FMU's core (``nhfmu/fmu/native/``, the
  same C sources) compiled into ``resources/libnhfmu_core_N{N}.so``: the slave steps it through
  ctypes (``nhfmu.fmu.stepping.compiled_stepper``); without a compiler it steps the reference
  ``nhfmu.physics`` through scipy (``nhfmu.fmu.stepping.reference_stepper``);
* with gcc available, nhfmu's own binary (``resources/fmu_shim.c``) in place of pythonfmu's: the
  FMI functions in C over the Python slave. It loads libpython in a non-Python host (no LD_PRELOAD
  needed), starts the interpreter without ever finalizing it (no crash at exit), imports the slave
  once per process (no leak per instance), can be unloaded, and turns logged errors into fmi2Error
  instead of pythonfmu's fmi2Fatal.

pythonfmu's own step runs in a fresh interpreter (``run_pythonfmu_builder``): after a pythonfmu FMU
ran in this process, ``pythonfmu`` here is the copy from that FMU's resources, which has no
binaries. The archive written is checked (``check_built_fmu``: modelDescription, this platform's
binary) before it replaces the one before.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from xml.etree import ElementTree as ET

from ...errors import BuildError, InvalidFmuError
from ...physics.parameters import SPECS
from ..atomic import ReproducibleZipFile, atomic_path, reproducible_description, with_contents_guid
from ..core.build import build_core_library, host_flags
from ..documentation import (
    DOCUMENTATION,
    column_page,
    driven_page,
    pythonfmu_build_html,
    pythonfmu_runtime_html,
)
from ..hosting.host import check_runnable_fmu
from ..model_description import complete_model_description, fmi_headers
from ..variables import FmuVariable, driven_fmu_variables, fmu_variables

PACKAGE_DIR = Path(__file__).resolve().parents[2]  # the nhfmu package
RESOURCES = Path(__file__).resolve().parent / "resources"  # package data: slave scripts, C layer
SHIM_SOURCE = RESOURCES / "fmu_shim.c"
BOOTSTRAP = RESOURCES / "nhfmu_bootstrap.py"  # imported by the slave scripts before nhfmu
#: the parts of the package an FMU imports at run time (the rest: analysis, linear, scenarios, CLI)
RUNTIME_PARTS = (
    "__init__.py",
    "errors.py",
    "physics",
    "fmu/__init__.py",
    "fmu/variables.py",
    "fmu/core/__init__.py",
    "fmu/core/integrator.py",
    "fmu/stepping",
    "fmu/python/__init__.py",
    "fmu/python/slave.py",
    "fmu/python/fmu_state.py",
    "fmu/python/lifecycle.py",
    "fmu/python/variable_access.py",
)
GENERATION_TOOL = "nhfmu.fmu.python.build (pythonfmu 0.7 + modelDescription post-processing)"


def _show(x) -> str:
    """A value as the variables table of docs/using-the-fmus.md prints it."""
    return f"{x:.16g}" if isinstance(x, float) else str(x)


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
        "-ffp-contract=off",
        "-Wall",
        f"-I{headers}",
        f'-DNHFMU_LIBPYTHON="{libpython}"',
        f'-DNHFMU_PYTHONHOME="{home}"',
        f'-DNHFMU_PYTHON_VERSION="{sys.version_info[0]}.{sys.version_info[1]}"',
        *host_flags(),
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
    loads); None without a C compiler (the FMU then steps the reference through scipy)."""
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
    """The sources an FMU carries: ``package_sources`` in ``RUNTIME_PARTS`` (the slave scripts of
    ``resources/`` go to the FMU's resources folder themselves)."""
    return [
        rel
        for rel in package_sources(package_dir)
        if any(
            rel.as_posix() == part or rel.as_posix().startswith(part + "/")
            for part in RUNTIME_PARTS
        )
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


#: pythonfmu's own build step, run in a fresh interpreter (argv[1]: its arguments as JSON). In this
#: process ``pythonfmu`` may be the copy an FMU run here imported from its resources (fmpy deletes
#: that folder after the run): that copy has no binaries, and the FMU built with it none either.
_PYTHONFMU_BUILD = """
import json, sys
from pathlib import Path
import pythonfmu
from pythonfmu.builder import FmuBuilder
args = json.loads(sys.argv[1])
if not FmuBuilder.has_binary():
    sys.exit(f"the pythonfmu of {sys.executable} ({pythonfmu.__file__}) has no FMU binary for "
             "this platform")
FmuBuilder.build_FMU(Path(args["script"]), dest=Path(args["dest"]),
                     project_files=[Path(p) for p in args["project_files"]],
                     canGetAndSetFMUstate=True, canSerializeFMUstate=True)
"""


def run_pythonfmu_builder(script: Path, dest: Path, project_files: list[Path], cwd: Path) -> None:
    """pythonfmu's archive of ``script`` and ``project_files`` written to ``dest`` by the pythonfmu
    installed for this interpreter, in a fresh process working (and keeping its temporary files)
    in ``cwd``; ``BuildError`` in one line naming why when it fails."""
    args = {
        "script": str(script),
        "dest": str(dest),
        "project_files": [str(p) for p in project_files],
    }
    res = subprocess.run(
        [sys.executable, "-c", _PYTHONFMU_BUILD, json.dumps(args)],
        cwd=cwd,
        env={**os.environ, "TMPDIR": str(cwd)},  # its scratch folders inside the build's
        capture_output=True,
        text=True,
    )
    if res.returncode != 0 or not dest.is_file():
        lines = [line for line in res.stderr.splitlines() if line.strip()]
        why = lines[-1].strip() if lines else f"exit status {res.returncode}"
        raise BuildError(f"pythonfmu could not build {dest.name} with {sys.executable}: {why}")


def check_built_fmu(written: Path, target: Path) -> None:
    """``BuildError`` unless the archive ``written`` for ``target`` runs on this platform (its
    modelDescription parses, its binary for this platform is there; ``check_runnable_fmu``): a
    failed check leaves ``target`` as it was."""
    try:
        check_runnable_fmu(written)
    except InvalidFmuError as exc:
        raise BuildError(
            f"the FMU built for {target} would not run: {exc.reason}; {target.name} left as it was"
        ) from None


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
    #: compile it (``nhfmu.fmu.stepping.compiled_stepper``), else the reference through scipy
    #: (``nhfmu.fmu.stepping.reference_stepper``)
    steps_compiled_core: bool = False
    #: its documentation page (``nhfmu.fmu.documentation``): (N, variables, description, model
    #: identifier, FMI version, build words, run-time words) -> the page's bytes
    page: Callable[..., bytes] = column_page
    #: the command that builds it, {N} for the number of bars
    command: str = "nhfmu build --bars {N}"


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
    page=driven_page,
    command="python -c 'from nhfmu.fmu.python.build import build_driven_fmu; "
    "build_driven_fmu({N})'",
)


def build_model_fmu(
    model: FmuModel, N: int = 2, out: str | Path = "fmus", compiled_core: bool = True
) -> Path:
    """Build ``{out}/{model.name}_N{N}.fmu`` and return its path. ``compiled_core=False`` leaves the
    compiled core out of a model that can step it (as a build without a C compiler does)."""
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
        run_pythonfmu_builder(
            model.slave_script,
            raw,
            [stage / "nhfmu", stage / "nhfmu_build.json", BOOTSTRAP]
            + ([] if core is None else [core]),
            tmp,
        )
        # rewrite the archive: completed modelDescription, nhfmu's binary for pythonfmu's, the
        # documentation; reproducibly (members by name, their times and modes fixed, the GUID
        # of the contents where pythonfmu draws a new one)
        members = {}
        with zipfile.ZipFile(raw) as src:
            for name in sorted(src.namelist()):
                if name.startswith("binaries/") and not name.startswith("binaries/linux64/"):
                    # the FMU refers to this machine's Python: no other platform can run it
                    continue
                data = src.read(name)
                if name == "modelDescription.xml":
                    data = complete_model_description(
                        data, model.variables(N), model.output_dependencies, GENERATION_TOOL
                    )
                    description = ET.fromstring(data).get("description")
                elif have_shim and name == f"binaries/linux64/{identifier}.so":
                    data = shim.read_bytes()  # in place of pythonfmu's binary
                members[name] = data
        members[DOCUMENTATION] = model.page(
            N,
            model.variables(N),
            description,
            identifier,
            "2.0",
            pythonfmu_build_html(model.command.format(N=N)),
            pythonfmu_runtime_html(
                model.command.format(N=N),
                sys.executable,
                config["requirements"],
                core is not None,
            ),
        )
        description_text = reproducible_description(members["modelDescription.xml"])
        members["modelDescription.xml"] = description_text
        guid = ET.fromstring(description_text).get("guid")
        members = with_contents_guid(members, guid, "pythonfmu")
        with atomic_path(target) as part:
            with ReproducibleZipFile(part) as dst:
                for name, data in members.items():
                    dst.writestr(name, data)
            # complete on disk, checked before it replaces the old archive
            check_built_fmu(part, target)
    return target


def build_fmu(N: int = 2, out: str | Path = "fmus", compiled_core: bool = True) -> Path:
    """Build ``{out}/NonholonomicColumn_N{N}.fmu`` and return its path: stepping on the compiled
    core where a C compiler is found, else (or with ``compiled_core=False``) on the reference
    ``nhfmu.physics`` through scipy."""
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
    "package_sources",
    "variables_table_markdown",
]
