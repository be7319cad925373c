"""The Windows x86-64 and Linux aarch64 binaries of the native FMUs run (issue 25): the column
(FMI 2.0 and 3.0) and the controller (FMI 2.0 and 3.0) through one C host
(c_host/foreign_host.c) compiled three ways: gcc for Linux x86-64 (the reference: the FMU's own
linux64 / x86_64-linux binary), zig for x86_64-windows-gnu run under wine, zig for
aarch64-linux-gnu.2.17 run under qemu-user (``qemu-aarch64-static -L /usr/aarch64-linux-gnu``).
FMI 2.0 names no folder for Linux on aarch64: there the FMI 2.0 FMU's ``sources/`` are compiled
by the same zig command the build uses.

Each run: the headline case for 10 s at h = 0.01 with every output after every step, the
directional derivatives in Initialization Mode, after it and at the end, the FMU state saved at
5 s and restored, serialized, and a state serialized by the x86-64 binary restored on this one.
Every binary is built with -ffp-contract=off, so aarch64 computes the same sums as x86-64 and
gives the same bits; the Windows binary's sin and cos are its C runtime's (zig's MinGW, musl's
algorithms: 1 ulp from glibc's on a few per cent of arguments), so its trajectory is within
1e-13 of each output's scale (the growing flutter of the headline case amplifies a last-bit
difference over 10 s: measured 1.4e-14, 3.5e-14 from the x86-64 state), and so are its
derivatives.

Needs wine and qemu-user (Debian: ``apt-get install wine64 qemu-user-static
libc6-arm64-cross``); without them the tests skip, except where NHFMU_FOREIGN=1 (CI, .ci/run
installs them) makes their absence a failure."""

from __future__ import annotations

import os
import shutil
import struct
import subprocess
import zipfile
from pathlib import Path
from xml.etree import ElementTree as ET

import fmpy
import numpy as np
import pytest

from nhfmu.fmu.building.compiler import compile_library
from nhfmu.fmu.building.platforms import PLATFORMS, zig_command, zig_environment
from nhfmu.fmu.model_description import fmi_headers
from nhfmu.fmu.native.builder import build_controller_fmu, build_native_fmu
from nhfmu.linear.control import lqr_design

pytestmark = [pytest.mark.cross, pytest.mark.foreign]
pytest.importorskip("ziglang", reason='the cross extra: pip install "nhfmu[cross]"')

HOST_SOURCE = Path(__file__).resolve().parent / "c_host" / "foreign_host.c"
STOP, STEP = 10.0, 0.01
MIDDLE = int(round(STOP / STEP)) // 2
#: Windows' differences from x86-64 Linux, relative to each output's largest magnitude
WINDOWS_TOLERANCE = 1e-13
AARCH64_SYSROOT = Path("/usr/aarch64-linux-gnu")
#: CI sets it (.ci/run): the emulators are installed there, a missing one is a failure
REQUIRED = os.environ.get("NHFMU_FOREIGN", "") == "1"


#: what runs each foreign platform's binaries here, and whether it is installed
EMULATORS = {
    "x86_64-windows": ("wine", shutil.which("wine") is not None),
    "aarch64-linux": (
        "qemu-user",
        shutil.which("qemu-aarch64-static") is not None and AARCH64_SYSROOT.is_dir(),
    ),
}
MISSING = "{} is not installed (Debian: apt-get install wine64 qemu-user-static libc6-arm64-cross)"


def _need(platform: str):
    """Fail where CI requires the emulator (NHFMU_FOREIGN=1) and it is missing; elsewhere the
    test was skipped before its builds (``_platform``)."""
    tool, available = EMULATORS[platform]
    if not available:
        pytest.fail(f"NHFMU_FOREIGN=1: {MISSING.format(tool)}")


def _platform(name: str):
    tool, available = EMULATORS[name]
    skip = pytest.mark.skipif(not available and not REQUIRED, reason=MISSING.format(tool))
    return pytest.param(name, marks=skip)


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("foreign")
    design = lqr_design()
    platforms = {2: "x86_64-linux,x86_64-windows", 3: "x86_64-linux,x86_64-windows,aarch64-linux"}
    built = {}
    for fmi in (2, 3):
        built["column", fmi] = build_native_fmu(2, folder, fmi=fmi, platforms=platforms[fmi])
        built["controller", fmi] = build_controller_fmu(
            design, folder, fmi=fmi, platforms=platforms[fmi]
        )
    return built


def _zig(target: str, source: Path, out: Path, *libraries: str) -> Path:
    platform = PLATFORMS[target]
    subprocess.run(
        [*zig_command(platform), "-O2", "-ffp-contract=off", f"-I{fmi_headers()}", str(source)]
        + ["-o", str(out), *libraries],
        check=True,
        env=zig_environment(),
        capture_output=True,
    )
    return out


@pytest.fixture(scope="module")
def hosts(tmp_path_factory):
    folder = tmp_path_factory.mktemp("foreign_hosts")
    gcc = shutil.which("gcc") or shutil.which("cc")
    x86 = folder / "host"
    subprocess.run(
        [gcc, "-O2", "-ffp-contract=off", f"-I{fmi_headers()}", str(HOST_SOURCE)]
        + ["-o", str(x86), "-ldl"],
        check=True,
    )
    return {
        "x86_64-linux": x86,
        "x86_64-windows": _zig("x86_64-windows", HOST_SOURCE, folder / "host.exe"),
        "aarch64-linux": _zig("aarch64-linux", HOST_SOURCE, folder / "host-aarch64", "-ldl"),
    }


def _binary(fmu: Path, platform: str, work: Path) -> Path:
    """The FMU's binary for ``platform`` unpacked into ``work`` (FMI 2.0 on aarch64: compiled from
    its sources by the build's zig command)."""
    md = fmpy.read_model_description(str(fmu))
    identifier = md.coSimulation.modelIdentifier
    target = PLATFORMS[platform]
    folder = target.name if md.fmiVersion.startswith("3") else target.fmi2_folder
    work.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(fmu) as z:
        if folder is None:
            description = ET.fromstring(z.read("modelDescription.xml"))
            sources = work / "sources"
            for name in z.namelist():
                if name.startswith("sources/"):
                    z.extract(name, work)
            library = work / f"{identifier}{target.suffix}"
            return compile_library(
                sources,
                [f.get("name") for f in description.findall("CoSimulation/SourceFiles/File")],
                library,
                command=zig_command(target),
                link_flags=target.link_flags(library.name),
                env=zig_environment(),
            )
        name = f"binaries/{folder}/{identifier}{target.suffix}"
        (work / Path(name).name).write_bytes(z.read(name))
        return work / Path(name).name


def _windows_path(path: Path) -> str:
    return "Z:" + str(path).replace("/", "\\")


def _arguments(fmu: Path) -> list[str]:
    md = fmpy.read_model_description(str(fmu))
    real = ("Real", "Float64")  # the stability flags (Integer, Boolean) have no fmiXGetReal
    outputs = [
        v.valueReference for v in md.modelVariables if v.causality == "output" and v.type in real
    ]
    inputs = [v.valueReference for v in md.modelVariables if v.causality == "input"]
    states = [d.variable.derivative.valueReference for d in md.derivatives]
    derivatives = [d.variable.valueReference for d in md.derivatives]
    column = bool(md.derivatives)
    unknowns = outputs + derivatives
    knowns = states + inputs
    drive = [] if column else inputs  # the column: the headline case (no input); the controller
    # reads inputs of the host's making

    def text(vrs):
        return ",".join(map(str, vrs)) or "-"

    return [
        md.guid,
        repr(STOP),
        repr(STEP),
        text(outputs),
        text(drive),
        text(unknowns),
        text(knowns),
    ]


def _run(platform, host, library, fmu, state_in, state_out):
    fmi = "3" if fmpy.read_model_description(str(fmu)).fmiVersion.startswith("3") else "2"
    paths = [library, state_in, state_out]
    if platform == "x86_64-windows":
        _need(platform)
        library, state_in, state_out = (_windows_path(p) if p else "-" for p in paths)
        command = ["wine", str(host)]
    elif platform == "aarch64-linux":
        _need(platform)
        library, state_in, state_out = (str(p) if p else "-" for p in paths)
        command = ["qemu-aarch64-static", "-L", str(AARCH64_SYSROOT), str(host)]
    else:
        library, state_in, state_out = (str(p) if p else "-" for p in paths)
        command = [str(host)]
    env = dict(os.environ, WINEDEBUG="-all")
    result = subprocess.run(
        [*command, fmi, library, *_arguments(fmu), state_in, state_out],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    rows: dict[str, list] = {}
    for line in result.stdout.splitlines():
        tag, *fields = line.split()
        if tag in ("R", "S", "X"):
            fields = fields[1:]
        values = [struct.unpack(">d", bytes.fromhex(f))[0] for f in fields]
        rows.setdefault(tag, []).append(values)
    return {tag: np.array(values) for tag, values in rows.items()}


CASES = [("column", 2), ("column", 3), ("controller", 2), ("controller", 3)]


@pytest.fixture(scope="module")
def reference(fmus, hosts, tmp_path_factory):
    """The x86-64 runs and the states they serialized at 5 s."""
    folder = tmp_path_factory.mktemp("reference")
    runs = {}
    for case in CASES:
        work = folder / f"{case[0]}{case[1]}"
        library = _binary(fmus[case], "x86_64-linux", work)
        state = work / "state.bin"
        runs[case] = (
            _run("x86_64-linux", hosts["x86_64-linux"], library, fmus[case], None, state),
            state,
            library,
        )
    return runs


def _same_bits(a, b) -> bool:
    return a.shape == b.shape and a.tobytes() == b.tobytes()


@pytest.mark.parametrize("platform", [_platform("aarch64-linux"), _platform("x86_64-windows")])
@pytest.mark.parametrize("case", CASES, ids=[f"{c}-fmi{v}" for c, v in CASES])
def test_foreign_binary_runs_as_the_x86_64_one(fmus, hosts, reference, case, platform, tmp_path):
    x86, state, x86_library = reference[case]
    library = _binary(fmus[case], platform, tmp_path / "binary")
    run = _run(platform, hosts[platform], library, fmus[case], state, tmp_path / "state.bin")
    # on its own: the derivatives in Initialization Mode are those after it, a restored state
    # continues bit for bit
    for own in (x86, run):
        assert _same_bits(own["J0"], own["J0x"])
        assert _same_bits(own["S"], own["R"][MIDDLE:])
    assert x86["R"].shape == (2 * MIDDLE, x86["R"].shape[1]) and np.abs(x86["R"]).max() > 0
    # the x86-64 state restored on this binary: its serialized form is the same everywhere
    assert (tmp_path / "state.bin").read_bytes()[:16] == state.read_bytes()[:16]
    assert len((tmp_path / "state.bin").read_bytes()) == len(state.read_bytes())
    # and this binary's state restored on the x86-64 one
    back = _run(
        "x86_64-linux",
        hosts["x86_64-linux"],
        x86_library,
        fmus[case],
        tmp_path / "state.bin",
        tmp_path / "again.bin",
    )
    compared = {
        "R": (run["R"], x86["R"]),
        "X": (run["X"], x86["R"][MIDDLE:]),
        "back": (back["X"], run["R"][MIDDLE:]),
        "J0": (run["J0"], x86["J0"]),
        "J1": (run["J1"], x86["J1"]),
    }
    if platform == "aarch64-linux":
        assert (tmp_path / "state.bin").read_bytes() == state.read_bytes()
        for name, (got, expected) in compared.items():
            assert _same_bits(got, expected), name
        return
    scales = _output_scales(fmus[case], x86["R"])
    for name, (got, expected) in compared.items():
        scale = scales if name in ("R", "X", "back") else np.abs(expected).max()
        error = np.abs(got - expected) / np.where(scale > 0, scale, 1.0)
        assert error.max() <= WINDOWS_TOLERANCE, (name, error.max(axis=0))


def _output_scales(fmu, rows):
    """Each output's scale: the largest magnitude over the run of it and of the outputs it is
    computed from (its declared dependencies): the rounding of a quantity that is zero but for
    rounding (the constraint residual a . qdot, ~1e-17) is that of its terms."""
    md = fmpy.read_model_description(str(fmu))
    real = ("Real", "Float64")
    names = [v.name for v in md.modelVariables if v.causality == "output" and v.type in real]
    own = dict(zip(names, np.abs(rows).max(axis=0), strict=True))
    scales = []
    for unknown in (u for u in md.outputs if u.variable.type in real):
        terms = [v.name for v in unknown.dependencies or [] if v.name in own]
        scales.append(max([own[unknown.variable.name]] + [own[t] for t in terms]))
    return np.array(scales)
