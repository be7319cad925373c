"""The native FMUs' binaries for every platform (issue 17), read with lief: each exports exactly
the functions its FMI standard declares (the lists taken from the standard's headers), imports the
operating system's C runtime only, names no path of the build, and is of its folder's machine.
Here they are compiled and inspected; the Windows and Linux aarch64 binaries are run under wine
and qemu-user in test_foreign_platforms (macOS: inspected only), the Linux x86-64 one runs the
suite (test_native_fmu runs it on zig's build of it too).

The four FMUs (column and controller, FMI 2.0 and 3.0, ``--platforms all``) are built once per
session; zig's cache (``~/.cache/zig`` or ``ZIG_GLOBAL_CACHE_DIR``) makes that about a minute once
its C runtimes are compiled (the first Windows build: about four minutes more)."""

from __future__ import annotations

import re
import tempfile
import zipfile
from pathlib import Path

import pytest

from nhfmu.fmu.building.platforms import PLATFORMS
from nhfmu.fmu.model_description import fmi_headers
from nhfmu.fmu.native.builder import build_controller_fmu, build_native_fmu
from nhfmu.linear.control import lqr_design

pytestmark = pytest.mark.cross
lief = pytest.importorskip("lief", reason='the cross extra: pip install "nhfmu[cross]"')
pytest.importorskip("ziglang", reason='the cross extra: pip install "nhfmu[cross]"')
lief.logging.disable()

FMI2_FOLDERS = {"linux64", "win64", "darwin64"}
#: what each platform's binary may import: the C runtime of its operating system
RUNTIME = {
    "linux": lambda name: name in ("libc.so.6", "libm.so.6"),
    "windows": lambda name: name == "KERNEL32.dll" or name.startswith("api-ms-win-crt-"),
    "darwin": lambda name: name == "/usr/lib/libSystem.B.dylib",
}
#: the symbols Apple's linker defines in every dylib (the image's header, its handle)
MACHO_LINKER_SYMBOLS = {"__mh_dylib_header", "___dso_handle"}
MACHINES = {
    "x86_64-linux": "X86_64",
    "aarch64-linux": "AARCH64",
    "x86_64-windows": "AMD64",
    "x86_64-darwin": "X86_64",
    "aarch64-darwin": "ARM64",
}


def standard_functions(fmi: int) -> set[str]:
    """The functions an FMU of FMI version ``fmi`` exports, from the standard's headers (FMI 2.0:
    fmi2FunctionTypes.h's typedefs, 44; FMI 3.0: fmi3Functions.h's FMI3_Export declarations)."""
    if fmi == 2:
        text = (fmi_headers() / "fmi2FunctionTypes.h").read_text()
        return set(re.findall(r"typedef\s+[\w\s*]+?\b(fmi2\w+)TYPE\s*\(", text))
    text = (fmi_headers() / "fmi3Functions.h").read_text()
    return set(re.findall(r"FMI3_Export\s+fmi3\w+TYPE\s+(fmi3\w+)\s*;", text))


@pytest.fixture(scope="session")
def cross_fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("cross")
    design = lqr_design()
    fmus = {}
    for fmi in (2, 3):
        fmus["column", fmi] = build_native_fmu(2, folder, fmi=fmi, platforms="all")
        fmus["controller", fmi] = build_controller_fmu(design, folder, fmi=fmi, platforms="all")
    return fmus


def _binaries(fmu: Path) -> dict[str, bytes]:
    with zipfile.ZipFile(fmu) as z:
        return {n: z.read(n) for n in z.namelist() if n.startswith("binaries/")}


def _build_paths() -> list[bytes]:
    """Paths of a build that must not be in a binary: temporary folders, zig's cache, home."""
    return [
        tempfile.gettempdir().encode() + b"/",
        b"nhfmu_native_",
        b"nhfmu_controller_",
        b".cache/zig",
        b"zig-cache",
        str(Path.home()).encode() + b"/",
    ]


def test_the_standard_lists_are_complete():
    """The lists the checks compare with: FMI 2.0's 44 functions, FMI 3.0's 75."""
    assert len(standard_functions(2)) == 44 and len(standard_functions(3)) == 75
    assert {"fmi3GetFloat64", "fmi3GetAdjointDerivative", "fmi3DoStep"} <= standard_functions(3)


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("model", ["column", "controller"])
def test_every_platform_folder_of_the_standard(cross_fmus, model, fmi):
    """FMI 3.0: the five platform tuples; FMI 2.0: linux64, win64 and darwin64 (universal: both
    Mac slices), no aarch64 Linux (FMI 2.0 names no folder for it); one library each, of the
    model identifier's name, and no .pdb/.lib beside the DLL."""
    names = _binaries(cross_fmus[model, fmi])
    folders = {n.split("/")[1] for n in names}
    assert folders == (set(PLATFORMS) if fmi == 3 else FMI2_FOLDERS)
    assert len(names) == len(folders)
    identifier = "NonholonomicColumnNative_N2" if model == "column" else "LqrController_N2"
    suffixes = {n.split("/")[1]: n.rsplit("/", 1)[1] for n in names}
    for folder, file_name in suffixes.items():
        stem, suffix = file_name.rsplit(".", 1)
        assert stem == identifier
        assert suffix == {"win64": "dll", "x86_64-windows": "dll"}.get(
            folder, "dylib" if "darwin" in folder else "so"
        )


def _inspect(data: bytes):
    """[(machine, exported names, imported libraries, install name or None)] of a binary (a fat
    Mach-O gives one entry a slice)."""
    fat = data[:4] == b"\xca\xfe\xba\xbe"  # lief.parse would give its first slice only
    parsed = lief.MachO.parse(list(data)) if fat else lief.parse(list(data))
    if isinstance(parsed, lief.MachO.FatBinary):
        slices = list(parsed)
    elif isinstance(parsed, lief.MachO.Binary):
        slices = [parsed]
    elif isinstance(parsed, lief.PE.Binary):
        exports = {e.name for e in parsed.get_export().entries}
        machine = parsed.header.machine.name
        return [(machine, exports, [i.name for i in parsed.imports], None)]
    else:
        exports = {s.name for s in parsed.exported_symbols}
        return [(parsed.header.machine_type.name, exports, list(parsed.libraries), None)]
    entries = []
    for macho in slices:
        ids = [
            c.name
            for c in macho.commands
            if isinstance(c, lief.MachO.DylibCommand)
            and c.command == lief.MachO.LoadCommand.TYPE.ID_DYLIB
        ]
        imports = [lib.name for lib in macho.libraries if lib.name not in ids]
        exports = {s.name for s in macho.exported_symbols}
        entries.append((macho.header.cpu_type.name, exports, imports, ids[0] if ids else None))
    return entries


@pytest.mark.parametrize("fmi", [2, 3])
@pytest.mark.parametrize("model", ["column", "controller"])
def test_exports_imports_and_no_build_paths(cross_fmus, model, fmi):
    """Every binary of every platform: exactly the standard's functions exported (macOS with the
    leading underscore, plus the two symbols Apple's linker defines in every dylib), only the C
    runtime of its system imported, its folder's machine, on macOS the install name
    @rpath/NAME.dylib, and none of the build's paths (temporary folders, zig's cache, home) in its
    bytes."""
    expected = standard_functions(fmi)
    tuples = {p.fmi2_folder: p.name for p in PLATFORMS.values() if p.name != "aarch64-darwin"}
    for name, data in _binaries(cross_fmus[model, fmi]).items():
        folder, file_name = name.split("/")[1:]
        platform = tuples.get(folder, folder)
        system = platform.split("-")[1]
        entries = _inspect(data)
        if folder == "darwin64":
            assert sorted(e[0] for e in entries) == ["ARM64", "X86_64"], name
        else:
            assert [e[0] for e in entries] == [MACHINES[platform]], name
        for _, exports, imports, install_name in entries:
            if system == "darwin":
                assert exports == {"_" + f for f in expected} | MACHO_LINKER_SYMBOLS, name
                assert install_name == f"@rpath/{file_name}", name
            else:
                assert exports == expected, name
                assert install_name is None
            assert imports and all(RUNTIME[system](lib) for lib in imports), (name, imports)
        found = [path for path in _build_paths() if path in data]
        assert not found, (name, found)
    assert len(expected) == (44 if fmi == 2 else 75)


def test_linux_binaries_need_glibc_2_17_at_most(cross_fmus):
    """zig links the aarch64 Linux binary against glibc 2.17: it loads on any aarch64 Linux
    since 2012 (the x86_64 one comes from this machine's compiler and glibc)."""
    data = _binaries(cross_fmus["column", 3])[
        "binaries/aarch64-linux/NonholonomicColumnNative_N2.so"
    ]
    elf = lief.parse(list(data))
    versions = {
        aux.name
        for requirement in elf.symbols_version_requirement
        for aux in requirement.get_auxiliary_symbols()
    }
    assert versions and all(v.startswith("GLIBC_") for v in versions)
    assert max(tuple(map(int, v[6:].split("."))) for v in versions) <= (2, 17), versions
