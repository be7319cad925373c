"""Reproducible FMUs (issue 25): two runs of each build command from the same sources write the
same bytes: ``nhfmu build`` (the pythonfmu FMU), ``nhfmu build --native [--fmi 3]``, ``nhfmu
controller``, ``nhfmu system [--container]``. Every member carries SOURCE_DATE_EPOCH's time
(zip's first, 1980-01-01, where it is not set) and mode 0644 (folders 0755), and no build time
is written into a modelDescription."""

from __future__ import annotations

import hashlib
import stat
import time
import zipfile

import pytest

from nhfmu.cli import main

#: 2026-12-23 12:00:00 UTC (an even second: zip's times are two-second steps)
EPOCH = 1798027200
COMMANDS = {
    "pythonfmu": (["build"], "NonholonomicColumn_N2.fmu"),
    "native": (["build", "--native"], "NonholonomicColumnNative_N2.fmu"),
    "native-fmi3": (["build", "--native", "--fmi", "3"], "NonholonomicColumnNative_N2_fmi3.fmu"),
    "controller": (["controller"], "LqrController_N2.fmu"),
    "system": (["system", "--out", "{out}/closed_loop.ssp"], "closed_loop.ssp"),
    "container": (["system", "--container", "--out", "{out}/closed_loop.fmu"], "closed_loop.fmu"),
}


def _build(kind, folder):
    args, name = COMMANDS[kind]
    args = [a.format(out=folder) for a in args]
    if "--out" not in args:
        args += ["--out", str(folder)]
    assert main(args) == 0
    return folder / name


@pytest.mark.parametrize("kind", COMMANDS)
def test_two_builds_write_the_same_archive(kind, tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("SOURCE_DATE_EPOCH", str(EPOCH))
    first = _build(kind, tmp_path / "first")
    second = _build(kind, tmp_path / "second")
    capsys.readouterr()
    digests = [hashlib.sha256(path.read_bytes()).hexdigest() for path in (first, second)]
    assert digests[0] == digests[1]
    with zipfile.ZipFile(first) as z:
        infos = z.infolist()
        description = (
            z.read("modelDescription.xml") if "modelDescription.xml" in z.namelist() else b""
        )
    assert infos
    for info in infos:
        assert info.date_time == time.gmtime(EPOCH)[:6], info.filename
        mode = info.external_attr >> 16
        folder = info.filename.endswith("/")
        assert stat.S_IMODE(mode) == (0o755 if folder else 0o644), (info.filename, oct(mode))
        assert stat.S_ISDIR(mode) if folder else stat.S_ISREG(mode)
    if b"generationDateAndTime" in description:
        assert b'generationDateAndTime="2026-12-23T12:00:00Z"' in description


def test_without_source_date_epoch_members_carry_zips_first_time(tmp_path, monkeypatch, capsys):
    monkeypatch.delenv("SOURCE_DATE_EPOCH", raising=False)
    fmu = _build("controller", tmp_path)
    capsys.readouterr()
    with zipfile.ZipFile(fmu) as z:
        assert {info.date_time for info in z.infolist()} == {(1980, 1, 1, 0, 0, 0)}
        assert b"generationDateAndTime" not in z.read("modelDescription.xml")


def test_a_source_date_epoch_that_is_no_number_is_refused(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("SOURCE_DATE_EPOCH", "yesterday")
    assert main(["controller", "--out", str(tmp_path)]) == 2
    assert "SOURCE_DATE_EPOCH = 'yesterday' is invalid" in capsys.readouterr().err
    assert not list(tmp_path.iterdir())  # no archive, no temporary file
