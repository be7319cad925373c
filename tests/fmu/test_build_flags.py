"""NHFMU_EXTRA_CFLAGS (CI's second floating-point path, docs/reliability.md): every build with the
host's compiler appends its flags last, a cross-compiler's never, and ``ensure_fmu`` rebuilds an
FMU that was built with other flags."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from nhfmu.fmu.building import compiler as core_build
from nhfmu.fmu.building import pipeline
from nhfmu.fmu.building import pythonfmu as python_build
from nhfmu.fmu.building.compiler import build_core_library
from nhfmu.scenarios import fmus

EXTRA = "-mfma -ffp-contract=fast"


@pytest.fixture
def commands(monkeypatch):
    """The compiler command lines of the builds (none is run)."""
    seen = []

    def run(cmd, *args, **kwargs):
        seen.append(list(cmd))
        return subprocess.CompletedProcess(cmd, 0, "", "")

    monkeypatch.setattr(core_build.subprocess, "run", run)
    monkeypatch.setattr(python_build.subprocess, "run", run)
    return seen


def test_the_extra_flags_come_last_in_every_host_build(commands, monkeypatch, tmp_path):
    monkeypatch.setenv(core_build.SANITIZE_VARIABLE, "1")
    monkeypatch.setenv(core_build.EXTRA_CFLAGS_VARIABLE, EXTRA)
    assert core_build.extra_cflags() == ("-mfma", "-ffp-contract=fast")
    build_core_library(2, tmp_path)
    (tmp_path / "shim.so").write_bytes(b"")  # compile_shim checks that its output exists
    python_build.compile_shim(tmp_path / "shim.so", "/usr/lib/libpython3.so")
    core_build.compile_library(tmp_path, ["a.c"], tmp_path / "x.dll", command=["zig", "cc"])
    host_core, shim, cross = commands
    for cmd in (host_core, shim):
        linking = ("-o", "-l", "-W", "-pthread")
        flags = [c for c in cmd if c.startswith("-") and not c.startswith(linking)]
        assert flags[-2:] == ["-mfma", "-ffp-contract=fast"], cmd  # after -O2 and the sanitizers'
        assert cmd.index("-mfma") > cmd.index("-fsanitize=address,undefined"), cmd
    assert "-mfma" not in cross and "-fsanitize=address,undefined" not in cross


def test_without_the_variable_no_flag_is_added(commands, monkeypatch, tmp_path):
    monkeypatch.delenv(core_build.EXTRA_CFLAGS_VARIABLE, raising=False)
    monkeypatch.delenv(core_build.SANITIZE_VARIABLE, raising=False)
    build_core_library(2, tmp_path)
    (cmd,) = commands
    assert core_build.host_flags() == () and "-mfma" not in cmd
    assert cmd[cmd.index("-O2") + 1 :].count("-O1") == 0


def test_ensure_fmu_rebuilds_an_fmu_built_with_other_flags(fmu_path, tmp_path, monkeypatch):
    folder = tmp_path / "fmus"
    folder.mkdir()
    builds = []

    def build_model_fmu(model, N, out):  # a build: the session's FMU, copied anew
        builds.append(core_build.host_flags())
        return shutil.copy(fmu_path, out / fmu_path.name)

    monkeypatch.setattr(pipeline, "build_model", build_model_fmu)
    monkeypatch.delenv(core_build.SANITIZE_VARIABLE, raising=False)
    monkeypatch.delenv(core_build.EXTRA_CFLAGS_VARIABLE, raising=False)
    fmus.ensure_fmu("column", 2, folder, quiet=True)
    fmus.ensure_fmu("column", 2, folder, quiet=True)  # kept
    monkeypatch.setenv(core_build.EXTRA_CFLAGS_VARIABLE, EXTRA)
    fmus.ensure_fmu("column", 2, folder, quiet=True)  # rebuilt with the flags
    fmus.ensure_fmu("column", 2, folder, quiet=True)  # kept
    monkeypatch.delenv(core_build.EXTRA_CFLAGS_VARIABLE)
    fmus.ensure_fmu("column", 2, folder, quiet=True)  # rebuilt without them
    assert builds == [(), ("-mfma", "-ffp-contract=fast"), ()]
