"""The platforms a native FMU carries binaries for, and how each is compiled.

The host's binary (Linux x86-64) comes from the system's C compiler, as always; every other
platform from zig's C compiler (``python -m ziglang cc``), which the optional extra
``pip install "nhfmu[cross]"`` installs with ``lief`` (which the tests read the binaries with).
The folders are those each standard names: FMI 3.0's platform tuples for all five; FMI 2.0's
``linux64``, ``win64`` and ``darwin64``, where ``darwin64`` holds one universal (fat) Mach-O of
the x86-64 and the arm64 binaries, so that a tool on either kind of Mac loads it; FMI 2.0 names no
folder for Linux on aarch64, so that binary is in the FMI 3.0 FMU only.

Zig keeps what it compiles once (its C runtimes: the first Windows build takes minutes) in its
global cache, ``~/.cache/zig`` or ``ZIG_GLOBAL_CACHE_DIR``.
"""

from __future__ import annotations

import importlib.util
import os
import platform
import struct
import sys
from dataclasses import dataclass
from pathlib import Path

from ...errors import BuildError


@dataclass(frozen=True)
class Platform:
    """One platform: ``name`` is FMI 3.0's platform tuple (its binaries folder), ``zig_target``
    the cross-compiler's target, ``fmi2_folder`` FMI 2.0's folder (None: FMI 2.0 names none;
    darwin64 takes a universal binary), ``suffix`` the shared library's."""

    name: str
    zig_target: str
    fmi2_folder: str | None
    suffix: str

    def link_flags(self, library_name: str) -> tuple[str, ...]:
        """What the linker is told: every symbol resolved at link time, and on macOS the install
        name ``@rpath/NAME.dylib`` (not the build's absolute output path)."""
        if self.suffix == ".dylib":
            return (f"-Wl,-install_name,@rpath/{library_name}",)
        if self.suffix == ".so":
            return ("-Wl,--no-undefined",)
        return ()


#: glibc 2.17 for both Linux targets: the oldest glibc zig links against (and aarch64's first),
#: so that the binaries load on any Linux of the last decade; macOS 11, the first with arm64
PLATFORMS: dict[str, Platform] = {
    p.name: p
    for p in (
        Platform("x86_64-linux", "x86_64-linux-gnu.2.17", "linux64", ".so"),
        Platform("aarch64-linux", "aarch64-linux-gnu.2.17", None, ".so"),
        Platform("x86_64-windows", "x86_64-windows-gnu", "win64", ".dll"),
        Platform("x86_64-darwin", "x86_64-macos.11.0", "darwin64", ".dylib"),
        Platform("aarch64-darwin", "aarch64-macos.11.0", "darwin64", ".dylib"),
    )
}
HOST = "host"
ALL = "all"
CROSS_EXTRA = 'pip install "nhfmu[cross]"'


def host_platform() -> str | None:
    """The platform tuple of this machine, or None where no binary is built for it."""
    system = {"linux": "linux", "win32": "windows", "darwin": "darwin"}.get(sys.platform)
    machine = {"amd64": "x86_64", "x86_64": "x86_64", "arm64": "aarch64", "aarch64": "aarch64"}.get(
        platform.machine().lower()
    )
    name = f"{machine}-{system}"
    return name if name in PLATFORMS else None


def parse_platforms(text: str) -> tuple[str, ...]:
    """The platforms of ``--platforms``: ``host`` (this machine's), ``all`` or a comma-separated
    list of platform tuples; a BuildError naming the option for anything else."""
    if text == ALL:
        return tuple(PLATFORMS)
    names = [part.strip() for part in text.split(",")]
    unknown = [n for n in names if n != HOST and n not in PLATFORMS]
    if unknown or not names:
        raise BuildError(
            f"--platforms {text} is invalid: allowed {HOST}, {ALL} or a comma-separated list of "
            + ", ".join(PLATFORMS)
        )
    host = host_platform()
    resolved = [host if n == HOST else n for n in names]
    if None in resolved:
        raise BuildError(
            f"--platforms {HOST}: no binary is built for this machine ({sys.platform} "
            f"{platform.machine()}); name the platforms, e.g. --platforms {ALL}"
        )
    return tuple(dict.fromkeys(resolved))


def cross_compiler_available() -> bool:
    return importlib.util.find_spec("ziglang") is not None


def zig_command(target: Platform) -> list[str]:
    """The cross-compiler's command line for ``target``."""
    return [
        *(sys.executable, "-m", "ziglang", "cc", "-target", target.zig_target),
        # zig writes debug information by default: with it the build's temporary paths
        "-g0",
        # clang's -pedantic warns of the FMI 3.0.1 headers' preemption callbacks, declared "()"
        "-Wno-strict-prototypes",
    ]


def zig_environment() -> dict[str, str]:
    """The cross-compiler's environment: its global cache where the user keeps it, else in
    ~/.cache/zig (zig's default), shared by every build and test run."""
    env = dict(os.environ)
    env.setdefault("ZIG_GLOBAL_CACHE_DIR", str(Path.home() / ".cache" / "zig"))
    return env


# --- the universal Mach-O of FMI 2.0's darwin64 -----------------------------------------------
_FAT_MAGIC = 0xCAFEBABE
_MACHO_MAGIC_64 = 0xFEEDFACF
_SLICE_ALIGNMENT = 14  # 2**14 bytes: the page size of arm64 macOS


def universal_binary(slices: list[Path], target: Path) -> Path:
    """``target``: one fat Mach-O of the thin 64-bit Mach-O ``slices`` (what Apple's lipo
    -create writes: a big-endian fat header, one fat_arch per slice with its CPU type from the
    slice's own header, each slice at a 16 KiB boundary)."""
    parts = []
    for path in slices:
        data = path.read_bytes()
        magic, cputype, cpusubtype = struct.unpack_from("<III", data)
        if magic != _MACHO_MAGIC_64:
            raise BuildError(f"{path.name} is not a 64-bit little-endian Mach-O")
        parts.append((cputype, cpusubtype, data))
    align = 1 << _SLICE_ALIGNMENT
    offset = align  # the header and the fat_arch table fit in the first block
    header = struct.pack(">II", _FAT_MAGIC, len(parts))
    body = b""
    for cputype, cpusubtype, data in parts:
        header += struct.pack(">iiIII", cputype, cpusubtype, offset, len(data), _SLICE_ALIGNMENT)
        padded = data + b"\0" * (-len(data) % align)
        body += padded
        offset += len(padded)
    target.write_bytes(header + b"\0" * (align - len(header)) + body)
    return target


__all__ = [
    "ALL",
    "CROSS_EXTRA",
    "HOST",
    "PLATFORMS",
    "Platform",
    "cross_compiler_available",
    "host_platform",
    "parse_platforms",
    "universal_binary",
    "zig_command",
    "zig_environment",
]
