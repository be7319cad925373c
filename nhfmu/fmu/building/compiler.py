"""Compiling the C of a native FMU or of the column's core: the flags every build takes
(``CFLAGS``; NHFMU_SANITIZE's sanitizers and NHFMU_EXTRA_CFLAGS' flags for the host's compiler),
one shared library (``compile_library``; the column's core for ctypes: ``build_core_library``),
and an FMU's binaries for the platforms asked
(``compile_binaries``: the host's with the system's compiler, the others with zig,
``nhfmu.fmu.building.platforms``)."""

from __future__ import annotations

import os
import shlex
import shutil
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from ...errors import BuildError
from ...physics.parameters import SPECS
from ..core.sources import CORE_SOURCES, write_core_sources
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

#: -ffp-contract=off: no a*b+c fused into one rounding (clang fuses by default where the target
#: has FMA, aarch64 among them): the same sums on every platform, bit for bit
CFLAGS = (
    "-std=c99",
    "-O2",
    "-ffp-contract=off",
    "-fPIC",
    "-fvisibility=hidden",
    "-Wall",
    "-Wextra",
    "-pedantic",
)
#: the environment variable that makes every build with the host's compiler (the native FMUs, the
#: controller, the compiled core, the pythonfmu FMU's binary) an AddressSanitizer and
#: UndefinedBehaviorSanitizer build (docs/reliability.md)
SANITIZE_VARIABLE = "NHFMU_SANITIZE"
#: UBSan aborts at its first report (-fno-sanitize-recover) as ASan does; -g for the reports' lines,
#: -O1 (after CFLAGS' -O2) as ASan's documentation advises: the builds compile several times faster
SANITIZE_FLAGS = (
    "-fsanitize=address,undefined",
    "-fno-omit-frame-pointer",
    "-fno-sanitize-recover=all",
    "-g",
    "-O1",
)


def sanitizing() -> bool:
    """Whether NHFMU_SANITIZE asks for sanitizer builds (set, and neither empty nor 0)."""
    return os.environ.get(SANITIZE_VARIABLE, "") not in ("", "0")


def sanitize_flags() -> tuple[str, ...]:
    """The sanitizer flags of a build with the host's compiler: SANITIZE_FLAGS or none."""
    return SANITIZE_FLAGS if sanitizing() else ()


#: the environment variable whose flags every build with the host's compiler appends last (after
#: CFLAGS and the sanitizers': they win), e.g. "-mfma -ffp-contract=fast" for CI's second
#: floating-point path (docs/reliability.md); a cross-compiler's builds never take them
EXTRA_CFLAGS_VARIABLE = "NHFMU_EXTRA_CFLAGS"


def extra_cflags() -> tuple[str, ...]:
    """The flags NHFMU_EXTRA_CFLAGS holds (split as a shell would), or none."""
    return tuple(shlex.split(os.environ.get(EXTRA_CFLAGS_VARIABLE, "")))


def host_flags() -> tuple[str, ...]:
    """What a build with the host's compiler adds after its own flags: ``sanitize_flags()``, then
    ``extra_cflags()``."""
    return sanitize_flags() + extra_cflags()


def compiler() -> str:
    gcc = shutil.which("gcc") or shutil.which("cc")
    if gcc is None:
        raise OSError("the native FMU needs a C compiler (gcc or cc on the PATH)")
    return gcc


def compile_library(
    sources_dir: Path,
    units,
    target: Path,
    extra_flags=(),
    command=None,
    link_flags=("-Wl,--no-undefined",),
    env=None,
) -> Path:
    """Compile ``units`` of ``sources_dir`` into the shared library ``target`` (warnings are errors:
    the sources compile clean with -Wall -Wextra -pedantic). ``command``: the compiler's command
    line (default the system's ``compiler()``; a cross-compiler's: nhfmu.fmu.building.platforms),
    ``link_flags`` the target's, ``env`` the compiler's environment. The host's compiler builds
    with the sanitizers when NHFMU_SANITIZE is set and appends NHFMU_EXTRA_CFLAGS last
    (``host_flags``); a cross-compiler never."""
    cmd = [
        *(command or [compiler()]),
        *CFLAGS,
        "-Werror",
        "-shared",
        *extra_flags,
        f"-I{sources_dir}",
        *(str(sources_dir / unit) for unit in units),
        *(() if command else host_flags()),
        "-o",
        str(target),
        *link_flags,
        "-lm",
    ]
    result = subprocess.run(cmd, capture_output=True, text=True, check=False, env=env)
    if result.returncode != 0:
        raise OSError(f"compiling {target.name} failed:\n{' '.join(cmd)}\n{result.stderr}")
    return target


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


def core_compiler() -> str | None:
    """What compiles the column's core for this machine: "system" (gcc or cc), else "zig" (the
    cross extra, for this machine's platform), else None."""
    if shutil.which("gcc") is not None or shutil.which("cc") is not None:
        return "system"
    if host_platform() is not None and cross_compiler_available():
        return "zig"
    return None


def build_core_library(N: int, out: str | Path) -> Path:
    """``{out}/libnhfmu_core_N{N}.so``: the physics and the core with their symbols exported,
    compiled by ``core_compiler()``."""
    N = SPECS["N"].check(N)
    out = Path(out)
    sources = out / f"core_sources_N{N}"
    write_core_sources(N, sources)
    target = out / f"libnhfmu_core_N{N}.so"
    if core_compiler() == "zig":
        platform = PLATFORMS[host_platform()]
        return compile_library(
            sources,
            CORE_SOURCES,
            target,
            ["-DNH_EXPORT_CORE"],
            command=zig_command(platform),
            link_flags=platform.link_flags(target.name),
            env=zig_environment(),
        )
    return compile_library(sources, CORE_SOURCES, target, ["-DNH_EXPORT_CORE"])


__all__ = [
    "CFLAGS",
    "EXTRA_CFLAGS_VARIABLE",
    "SANITIZE_FLAGS",
    "SANITIZE_VARIABLE",
    "binary_folders",
    "build_core_library",
    "compile_binaries",
    "compile_library",
    "compiler",
    "core_compiler",
    "extra_cflags",
    "host_flags",
    "sanitize_flags",
    "sanitizing",
]
