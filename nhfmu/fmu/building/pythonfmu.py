"""What a pythonfmu FMU's build does (the steps of ``nhfmu.fmu.building.pipeline`` call it):

* the FMU's runtime part of the ``nhfmu`` package (``RUNTIME_PARTS``: ``nhfmu.errors``,
  ``nhfmu.physics``, the runtime modules of ``nhfmu.fmu``) staged for the FMU's resources
  (``stage_package``), with ``nhfmu_bootstrap.py`` and the building interpreter's environment
  (``libpython``, ``site_packages``, ``requirements``), so the FMU imports its own physics from
  any working directory and any virtual environment;
* pythonfmu's own archive of the slave script (``run_pythonfmu_builder``), in a fresh interpreter:
  after a pythonfmu FMU ran in this process, ``pythonfmu`` here is the copy from that FMU's
  resources, which has no binaries;
* with a C compiler, the column's core (``nhfmu/fmu/core/``, the native FMU's C sources)
  compiled for the resources (``compile_core_library``): the slave steps it through ctypes
  (``nhfmu.fmu.stepping.compiled_stepper``); without one it steps the reference
  ``nhfmu.physics`` through scipy (``nhfmu.fmu.stepping.reference_stepper``);
* with gcc, nhfmu's own binary (``resources/fmu_shim.c``, ``compile_shim``) in place of
  pythonfmu's: the FMI functions in C over the Python slave. It loads libpython in a non-Python
  host (no LD_PRELOAD needed), starts the interpreter without ever finalizing it (no crash at
  exit), imports the slave once per process (no leak per instance), can be unloaded, and turns
  logged errors into fmi2Error instead of pythonfmu's fmi2Fatal;
* the archive written is checked (``check_built_fmu``: modelDescription, this platform's binary)
  before it replaces the one before.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

from ...errors import BuildError, InvalidFmuError
from ..hosting.host import check_runnable_fmu
from ..model_description import fmi_headers
from .compiler import build_core_library, core_compiler, host_flags

PACKAGE_DIR = Path(__file__).resolve().parents[2]  # the nhfmu package
#: package data of nhfmu.fmu.python: the slave scripts, the bootstrap, the C layer
RESOURCES = PACKAGE_DIR / "fmu" / "python" / "resources"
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
    "fmu/descriptions.py",
    "fmu/stepping",
    "fmu/python/__init__.py",
    "fmu/python/slave.py",
    "fmu/python/fmu_state.py",
    "fmu/python/lifecycle.py",
    "fmu/python/variable_access.py",
)


def libpython() -> str | None:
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


def site_packages() -> list[str]:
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


def requirements() -> dict[str, str]:
    """{module: version} of RUNTIME_MODULES in this interpreter (named by the FMU when one is
    missing)."""
    import importlib

    return {name: importlib.import_module(name).__version__ for name in RUNTIME_MODULES}


def can_compile_shim(libpython: str | None) -> bool:
    """Whether nhfmu's FMU binary can be built here: on Linux, with gcc, the FMI headers and a
    shared libpython (else pythonfmu's binary is used)."""
    return (
        sys.platform.startswith("linux")
        and (shutil.which("gcc") or shutil.which("cc")) is not None
        and (fmi_headers() / "fmi2Functions.h").exists()
        and libpython is not None
    )


def compile_shim(out: Path, libpython: str) -> Path:
    """Compile nhfmu's FMU binary to ``out`` (``can_compile_shim``: it can)."""
    gcc = shutil.which("gcc") or shutil.which("cc")
    headers = fmi_headers()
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
    return out


def can_compile_core() -> bool:
    """Whether the column's core can be compiled into a pythonfmu FMU here (Linux; gcc or cc, else
    zig from the cross extra): without, its slave steps the reference ``nhfmu.physics`` through
    scipy."""
    return sys.platform.startswith("linux") and core_compiler() is not None


def core_library_name(N: int) -> str:
    return f"libnhfmu_core_N{N}.so"


def compile_core_library(N: int, folder: Path) -> Path:
    """The column's core for N bars compiled into ``folder`` (the library the compiled stepper
    loads, ``core_library_name(N)``)."""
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


def stage_package(dest: Path) -> str:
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


__all__ = [
    "BOOTSTRAP",
    "PACKAGE_DIR",
    "RUNTIME_MODULES",
    "RUNTIME_PARTS",
    "can_compile_core",
    "can_compile_shim",
    "check_built_fmu",
    "compile_core_library",
    "compile_shim",
    "core_library_name",
    "libpython",
    "package_sources",
    "requirements",
    "run_pythonfmu_builder",
    "runtime_sources",
    "site_packages",
    "stage_package",
]
