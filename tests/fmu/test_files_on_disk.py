"""FMU files on disk: a truncated or corrupt .fmu is refused in one line (and rebuilt by the
commands that build on demand), a failed extraction leaves no folder behind, and an interrupted
build leaves neither a temporary folder nor a half-written archive (nor loses the one before)."""

from __future__ import annotations

import collections
import os
import tempfile
import types
import zipfile

import fmpy
import pytest

from nhfmu.errors import InvalidFmuError
from nhfmu.fmu.atomic import atomic_path
from nhfmu.fmu.building import pipeline as native_build
from nhfmu.fmu.building import pipeline as python_build
from nhfmu.fmu.hosting import host, system
from nhfmu.fmu.python.fmus import build_fmu
from nhfmu.physics.parameters import default_parameters
from nhfmu.scenarios import fmus


@pytest.fixture
def scratch_tmp(tmp_path, monkeypatch):
    """Python's temporary folder, empty, for this test alone (what a build leaves shows there)."""
    folder = tmp_path / "tmp"
    folder.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(folder))
    return folder


def damaged(data: bytes) -> dict[str, bytes]:
    """An FMU's bytes damaged the ways a file on disk is: cut short, a flipped byte inside a
    member, emptied, overwritten by text, or an archive without a modelDescription."""
    flip = len(data) // 3
    stripped = tempfile.SpooledTemporaryFile()
    with zipfile.ZipFile(stripped, "w") as z:
        z.writestr("binaries/linux64/x.so", b"\0")
    stripped.seek(0)
    return {
        "truncated": data[: len(data) // 2],
        "a flipped byte": data[:flip] + bytes([data[flip] ^ 0xFF]) + data[flip + 1 :],
        "empty": b"",
        "text": b"<html>a download that failed</html>",
        "no modelDescription.xml": stripped.read(),
    }


def test_a_corrupt_fmu_is_one_line_naming_it_and_the_fix(fmu_path, tmp_path, scratch_tmp):
    data = fmu_path.read_bytes()
    for what, bad in damaged(data).items():
        path = tmp_path / f"{what.replace(' ', '_')}.fmu"
        path.write_bytes(bad)
        for read in (host.check_fmu, host.model_description, host.unzipped, host.FmuInstance):
            with pytest.raises(InvalidFmuError) as caught:
                read(path)
            message = str(caught.value)
            assert "\n" not in message, what
            assert message.startswith(f"not a valid FMU: {path} (")
            assert message.endswith("; delete it or run `nhfmu build`"), what
        assert list(scratch_tmp.iterdir()) == []  # no extraction folder left behind
    host.check_fmu(fmu_path)  # the intact one passes
    with pytest.raises(FileNotFoundError):  # a missing file stays a file error
        host.check_fmu(tmp_path / "missing.fmu")


def test_a_failed_extraction_leaves_no_folder(fmu_path, tmp_path, scratch_tmp, monkeypatch):
    copy = tmp_path / "copy.fmu"  # a file this process has not extracted yet
    copy.write_bytes(fmu_path.read_bytes())

    def extract_then_fail(filename, unzipdir):
        (open(os.path.join(unzipdir, "modelDescription.xml"), "w")).close()
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(fmpy, "extract", extract_then_fail)
    with pytest.raises(OSError, match="No space left"):
        host.unzipped(copy)
    assert list(scratch_tmp.iterdir()) == []


def test_ensure_fmu_rebuilds_a_corrupt_fmu(fmu_path, tmp_path, capsys):
    """The demo, the scenarios and ``nhfmu figures`` take their FMUs from ``ensure_fmu``: a
    corrupt file newer than the sources is rebuilt, not handed on."""
    folder = tmp_path / "fmus"
    folder.mkdir()
    corrupt = folder / fmu_path.name
    corrupt.write_bytes(fmu_path.read_bytes()[:1000])
    path = fmus.ensure_fmu("column", 2, folder)
    assert path == corrupt.resolve() and "not a valid FMU" in capsys.readouterr().out
    host.check_fmu(path)
    assert fmus.ensure_fmu("column", 2, folder) == corrupt  # and then kept
    assert capsys.readouterr().out == ""


def test_atomic_path_writes_whole_or_not_at_all(tmp_path):
    target = tmp_path / "archive.fmu"
    target.write_bytes(b"the one before")
    with pytest.raises(KeyboardInterrupt), atomic_path(target) as part:
        part.write_bytes(b"half")
        raise KeyboardInterrupt
    assert target.read_bytes() == b"the one before" and os.listdir(tmp_path) == ["archive.fmu"]
    with atomic_path(target) as part:
        part.write_bytes(b"the new one")
        assert target.read_bytes() == b"the one before"  # until the block ends
    assert target.read_bytes() == b"the new one" and os.listdir(tmp_path) == ["archive.fmu"]


def _interrupt(*args, **kwargs):
    raise KeyboardInterrupt


def _assert_untouched(folder, target, before: bytes):
    assert target.read_bytes() == before
    assert sorted(os.listdir(folder)) == [target.name]


def test_an_interrupted_pythonfmu_build_leaves_nothing(tmp_path, scratch_tmp, monkeypatch):
    """Interrupted while it writes the archive (pythonfmu's build, the shim and the compiled
    core done in temporary folders before)."""
    out = tmp_path / "fmus"
    out.mkdir()
    target = out / "NonholonomicColumn_N2.fmu"
    target.write_bytes(b"the one before")
    monkeypatch.setattr(python_build, "complete_model_description", _interrupt)
    with pytest.raises(KeyboardInterrupt):
        build_fmu(2, out)
    _assert_untouched(out, target, b"the one before")
    assert list(scratch_tmp.iterdir()) == []


def test_interrupted_native_controller_ssp_and_container_writes_leave_nothing(
    tmp_path, monkeypatch
):
    """The native FMU's and the controller's archive (``write_archive``), the SSP and the
    container FMU, each interrupted after its first member."""
    sources = tmp_path / "sources"
    sources.mkdir()
    (sources / "model.c").write_text("int x;\n")
    binary = tmp_path / "model.so"
    binary.write_bytes(b"\x7fELF")
    out = tmp_path / "out"
    out.mkdir()
    container = tmp_path / "container.fmu"
    with zipfile.ZipFile(container, "w") as z:
        z.writestr(
            "modelDescription.xml", "<fmiModelDescription><CoSimulation/>\n</fmiModelDescription>"
        )
        z.writestr("resources/container.json", '{"connections": []}')
    writes = {
        "native_and_controller.fmu": lambda target: native_build.write_archive(
            target, b"<fmiModelDescription/>", {"binaries/linux64/model.so": binary}, sources
        ),
        "closed_loop.ssp": lambda target: system.build_ssp(
            binary, binary, default_parameters(2), target, stop_time=1.0
        ),
        "container.fmu": lambda target: system._mend_container(container, target),
    }
    # the SSP's members are generated from its FMUs: stand them in
    monkeypatch.setattr(system, "system_description_xml", lambda *a: b"<ssd/>")
    no_units = collections.defaultdict(lambda: types.SimpleNamespace(unit=None))
    monkeypatch.setattr(system, "_variables", lambda *a: no_units)
    original = {name: getattr(zipfile.ZipFile, name) for name in ("write", "writestr")}
    for name, write in writes.items():
        calls = []

        def counted(method, calls=calls):
            def call(self, *args, **kwargs):
                calls.append(method)
                if len(calls) > 1:
                    raise KeyboardInterrupt
                return original[method](self, *args, **kwargs)

            return call

        for method in original:
            monkeypatch.setattr(zipfile.ZipFile, method, counted(method))
        target = out / name
        target.write_bytes(b"the one before")
        with pytest.raises(KeyboardInterrupt):
            write(target)
        assert len(calls) == 2, name
        _assert_untouched(out, target, b"the one before")
        target.unlink()
