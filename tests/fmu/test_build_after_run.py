"""A pythonfmu build in a process that ran a pythonfmu FMU before: the FMU's run leaves
``pythonfmu`` imported from the FMU's extracted resources (a copy without binaries, its folder
deleted by fmpy after the run); a build with that copy wrote an FMU without a binary, silently.
The build uses the installed pythonfmu, and an archive that would not run here never replaces the
one before."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import zipfile

import pytest

from nhfmu.errors import BuildError, InvalidFmuError
from nhfmu.fmu.building import pythonfmu as python_build
from nhfmu.fmu.hosting import host
from nhfmu.fmu.python.fmus import build_fmu
from nhfmu.scenarios import fmus

#: run in a fresh interpreter: an FMU simulated first (pythonfmu then comes from its resources),
#: then the builds of the issue (the column for N = 3, the driven column through ensure_fmu), each
#: simulated
AFTER_A_RUN = """
import json, sys, zipfile
import fmpy
first, out = sys.argv[1], sys.argv[2]
fmpy.simulate_fmu(first, stop_time=0.05, output_interval=0.01)
found = {"pythonfmu_after_the_run": sys.modules["pythonfmu"].__file__}
from nhfmu.fmu.python.fmus import build_fmu
from nhfmu.scenarios.fmus import ensure_fmu
for built in (build_fmu(N=3, out=out), ensure_fmu("driven", N=2, folder=out, quiet=True)):
    with zipfile.ZipFile(built) as z:
        binaries = sorted(n for n in z.namelist() if n.startswith("binaries/"))
    result = fmpy.simulate_fmu(str(built), stop_time=0.05, output_interval=0.01)
    found[built.name] = {"binaries": binaries, "rows": len(result)}
print(json.dumps(found))
"""


def test_a_build_after_running_a_pythonfmu_fmu_has_its_binary(fmu_path, tmp_path):
    """As the issue reproduced it: ``fmpy.simulate_fmu`` of a built FMU, then ``build_fmu(N=3)``
    and ``ensure_fmu('driven')`` in the same process. Before the fix both FMUs had an empty
    ``binaries/`` (fmpy: "cannot be simulated on the current platform")."""
    res = subprocess.run(
        [sys.executable, "-c", AFTER_A_RUN, str(fmu_path), str(tmp_path)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=500,
    )
    assert res.returncode == 0, res.stderr[-3000:]
    found = json.loads(res.stdout.strip().splitlines()[-1])
    # the condition of the bug holds: this process's pythonfmu is not the installed one
    installed = os.path.dirname(os.path.dirname(python_build.__file__))
    assert "resources" in found["pythonfmu_after_the_run"], found
    assert not found["pythonfmu_after_the_run"].startswith(installed)
    for name in ("NonholonomicColumn_N3", "NonholonomicDriven_N2"):
        assert found[f"{name}.fmu"] == {"binaries": [f"binaries/linux64/{name}.so"], "rows": 6}


def _without_binaries(source, dest):
    with zipfile.ZipFile(source) as src, zipfile.ZipFile(dest, "w") as dst:
        for item in src.infolist():
            if not item.filename.startswith("binaries/"):
                dst.writestr(item, src.read(item.filename))


def test_a_written_fmu_that_would_not_run_leaves_the_one_before(tmp_path, monkeypatch):
    """pythonfmu's archive made without binaries (what the stale copy wrote): the build refuses in
    one line naming the missing binary, and the FMU built before stays, alone in its folder."""
    real = python_build.run_pythonfmu_builder

    def binaryless(script, dest, project_files, cwd):
        real(script, dest, project_files, cwd)
        _without_binaries(dest, cwd / "stripped.fmu")
        os.replace(cwd / "stripped.fmu", dest)

    monkeypatch.setattr(python_build, "run_pythonfmu_builder", binaryless)
    out = tmp_path / "fmus"
    out.mkdir()
    target = out / "NonholonomicColumn_N2.fmu"
    target.write_bytes(b"the one before")
    with pytest.raises(BuildError) as info:
        build_fmu(2, out, compiled_core=False)
    assert str(info.value) == (
        f"the FMU built for {target} would not run: no binary for this platform "
        "(binaries/linux64/NonholonomicColumn_N2.so missing); NonholonomicColumn_N2.fmu left as "
        "it was"
    )
    assert target.read_bytes() == b"the one before" and os.listdir(out) == [target.name]


def test_a_runnable_fmu_has_a_parsing_description_and_its_binary(fmu_path, tmp_path):
    """``check_runnable_fmu``: the built FMU passes; without its binary, with an empty one, with a
    modelDescription that does not parse, each is refused naming what."""
    host.check_runnable_fmu(fmu_path)
    binary = "binaries/linux64/NonholonomicColumn_N2.so"
    cases = {
        "missing": (lambda name: name.startswith("binaries/"), None),
        "empty": (lambda name: False, {binary: b""}),
        "xml": (lambda name: False, {"modelDescription.xml": b"<fmiModelDescription"}),
    }
    reasons = {}
    for case, (drop, replace) in cases.items():
        path = tmp_path / f"{case}.fmu"
        with zipfile.ZipFile(fmu_path) as src, zipfile.ZipFile(path, "w") as dst:
            for item in src.infolist():
                if not drop(item.filename):
                    data = (replace or {}).get(item.filename, src.read(item.filename))
                    dst.writestr(item.filename, data)
        with pytest.raises(InvalidFmuError) as info:
            host.check_runnable_fmu(path)
        reasons[case] = info.value.reason
    assert reasons["missing"] == f"no binary for this platform ({binary} missing)"
    assert reasons["empty"] == f"no binary for this platform ({binary} empty)"
    assert reasons["xml"].startswith("modelDescription.xml does not parse: ")


def test_ensure_fmu_rebuilds_an_fmu_without_its_binary(fmu_path, tmp_path, capsys):
    """An FMU left by the old build (no binary, newer than the sources) is rebuilt, not used."""
    path = tmp_path / fmu_path.name
    _without_binaries(fmu_path, path)
    assert fmus.ensure_fmu("column", N=2, folder=tmp_path) == path
    assert capsys.readouterr().out.startswith(
        f"building {path} (not a valid FMU: no binary for this platform "
        "(binaries/linux64/NonholonomicColumn_N2.so missing)) ..."
    )
    host.check_runnable_fmu(path)
