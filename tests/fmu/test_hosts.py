"""The FMU in real hosts: C hosts with and without a preloaded libpython, many instances and runs in
one process, and Pythons that lack what the FMU needs.

Measured before nhfmu's own FMU binary (pythonfmu's C++ binary behind a thin C layer), on the
2-core build machine: the preloaded C host crashed at exit 15 times in 20 (full environment) and
could not instantiate in an empty one (20 in 20); 1000 instances after 1000 grew the C host by
10 MB and an fmpy host by 11 MB, adding a sys.path entry and a slave class each; fmpy.simulate_fmu
of the .fmu file added 6 memory mappings per call (a fresh, unloadable binary each time).
"""

from __future__ import annotations

import glob
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import textwrap
import zipfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

from nhfmu.fmu.building.pythonfmu import libpython as _libpython
from nhfmu.fmu.hosting.ensemble import simulate
from nhfmu.fmu.hosting.host import unzipped

from .conftest import c_host_command

CTYPES_HOST = Path(__file__).resolve().parent / "c_host" / "ctypes_host.py"
OUTPUTS = ["theta[1]", "theta[2]", "X"]


def _run(command, env, timeout=120):
    run = subprocess.run(command, capture_output=True, text=True, env=env, timeout=timeout)
    return run.returncode, run.stdout, run.stderr


# --- 1. exit: every combination of preload, dlclose and environment ------------------------------
#: each run starts an embedded Python with numpy and scipy (~1.5 s of CPU); the exit segfault this
#: guards against came 10 times in 10 (7 in 10 with PYTHONHOME set): 6 runs all miss it with
#: probability below 1e-3 (issue 9 ran 20)
RUNS_PER_COMBINATION = 6


def test_c_host_exits_cleanly_with_and_without_preload_dlclose_environment(fmu_path, c_host):
    """6 runs of each of the 8 combinations (LD_PRELOAD of the building libpython or none, dlclose
    before returning from main or not, the test's environment or an empty one): 1000 steps, the
    right result, exit status 0. pythonfmu's binary ran Py_FinalizeEx from its own thread in the
    exit handlers, which with scipy loaded read freed memory (a segfault after correct results)."""
    reference = simulate(fmu_path, stop_time=10.0, output_interval=0.01, output=OUTPUTS)
    expected = [reference[name][-1] for name in OUTPUTS]
    folder = unzipped(fmu_path)
    libpython = _libpython()
    cases = []
    for preload in (False, True):
        for close in (False, True):
            for empty in (False, True):
                env = {"PATH": "/usr/bin:/bin"} if empty else dict(os.environ)
                if preload:
                    env["LD_PRELOAD"] = libpython
                options = ["-q"] + (["-d"] if close else [])
                command = c_host_command(c_host, folder, fmu_path, 10, 0.01, OUTPUTS, options)
                label = (
                    f"preload={'yes' if preload else 'no'} dlclose={'yes' if close else 'no'} "
                    f"environment={'empty' if empty else 'full'}"
                )
                cases += [(label, command, env)] * RUNS_PER_COMBINATION

    def one(case):
        label, command, env = case
        code, out, err = _run(command, env)
        values = [float(x) for x in out.split(",")[1:]] if code == 0 and out else []
        ok = code == 0 and len(values) == 3
        ok = ok and all(abs(a - b) < 1e-9 for a, b in zip(values, expected, strict=True))
        return label, ok, f"exit {code}: {err.strip().splitlines()[-1:] or out}"

    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(one, cases))
    failed = {}
    for label, ok, why in results:
        if not ok:
            failed.setdefault(label, []).append(why)
    assert not failed, "\n".join(
        f"{label}: {len(whys)} of {RUNS_PER_COMBINATION} failed, e.g. {whys[0]}"
        for label, whys in failed.items()
    )


# --- 2. many instances in one process -------------------------------------------------------------
def test_c_host_instances_do_not_grow_memory(fmu_path, c_host):
    """2000 sequential instances (instantiate, initialize, a step, terminate, free) in one C host:
    the last 1000 grow RSS by less than 1 MB (measured 0.3 MB; the first 1000 warm up the
    allocators by about 1.4 MB, instances 2000 to 3000 grow 0.06 MB). pythonfmu's binary: about
    10 kB per instance."""
    options = ["-q", "-n", "2000", "-m", "1000"]
    command = c_host_command(c_host, unzipped(fmu_path), fmu_path, 0.01, 0.01, OUTPUTS, options)
    code, out, err = _run(command, {"PATH": "/usr/bin:/bin"}, timeout=300)
    assert code == 0, err[-2000:]
    rss = dict(item.split("=") for item in err.strip().splitlines()[-1].split()[1:])
    growth_kB = int(rss["last"]) - int(rss["warm"])
    assert growth_kB < 1024, f"1000 instances grew RSS by {growth_kB} kB"


FMPY_INSTANCES = textwrap.dedent(
    """
    import gc, json, sys
    from nhfmu.fmu.hosting.host import FmuInstance

    def rss_kB():
        with open("/proc/self/status") as fh:
            return int(fh.read().split("VmRSS:")[1].split()[0])

    def instance():
        inst = FmuInstance(sys.argv[1]).initialize()
        inst.step(0.01)
        inst.close()

    path_before = list(sys.path)
    for _ in range(1000):
        instance()
    warm = rss_kB()
    for _ in range(1000):
        instance()
    classes = [c for c in gc.get_objects() if isinstance(c, type) and c.__name__ == sys.argv[2]]
    print(json.dumps(dict(growth_kB=rss_kB() - warm, path_unchanged=sys.path == path_before,
                          classes=len(classes))))
    """
)


def test_fmpy_host_instances_do_not_grow_memory_or_sys_path(fmu_path, tmp_path):
    """2000 sequential instances through fmpy (nhfmu.fmu.hosting.host.FmuInstance) in one process:
    the last 1000 grow RSS by less than 1 MB, sys.path is what it was before the first, and the
    slave class exists once. pythonfmu's binary re-ran the slave script (a new class) and inserted
    the resources folder into sys.path at every instantiate, and leaked about 11 kB each."""
    script = tmp_path / "instances.py"
    script.write_text(FMPY_INSTANCES)
    run = subprocess.run(
        [sys.executable, str(script), str(fmu_path), "NonholonomicColumn"],
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    result = json.loads(run.stdout.strip().splitlines()[-1])
    assert result["path_unchanged"] and result["classes"] == 1, result
    assert result["growth_kB"] < 1024, result


# --- 3. many simulations in one process -----------------------------------------------------------
RUNS = textwrap.dedent(
    """
    import json, sys
    import fmpy
    from nhfmu.fmu.hosting.ensemble import simulate

    def rss_kB():
        with open("/proc/self/status") as fh:
            return int(fh.read().split("VmRSS:")[1].split()[0])

    def mappings():
        with open("/proc/self/maps") as fh:
            return sum(1 for _ in fh)

    fmu, how, n = sys.argv[1], sys.argv[2], int(sys.argv[3])
    finals = []
    for i in range(n):
        start = {"F": 70.0 + i % 10}
        if how == "project":
            res = simulate(fmu, start, stop_time=0.1, output=["theta[1]"])
        else:  # fmpy extracts the .fmu file again at every call
            res = fmpy.simulate_fmu(fmu, stop_time=0.1, start_values=start, output=["theta[1]"])
        finals.append(float(res["theta[1]"][-1]))
        if i == 9:
            rss0, maps0 = rss_kB(), mappings()
    print(json.dumps(dict(runs=len(finals), distinct=len(set(finals)),
                          growth_kB=rss_kB() - rss0, new_mappings=mappings() - maps0)))
    """
)


def _runs(fmu_path, tmp_path, how, n):
    script = tmp_path / "runs.py"
    script.write_text(RUNS)
    run = subprocess.run(
        [sys.executable, str(script), str(fmu_path), how, str(n)],
        capture_output=True,
        text=True,
        timeout=900,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads(run.stdout.strip().splitlines()[-1])


def test_2000_simulations_in_one_process(fmu_path, tmp_path):
    """2000 FMU simulations through nhfmu.fmu.hosting.ensemble.simulate (the FMU extracted and its
    model description read once per process): RSS grows by less than 10 MB (measured 1.8 to 2.5 MB;
    the goal was 50 MB; pythonfmu's binary: 21 MB) and no memory mapping is added."""
    result = _runs(fmu_path, tmp_path, "project", 2000)
    assert result["runs"] == 2000 and result["distinct"] == 10, result
    assert result["growth_kB"] < 10 * 1024 and result["new_mappings"] <= 2, result


def test_fmpy_simulate_fmu_of_the_file_in_a_loop_maps_no_new_binary(fmu_path, tmp_path):
    """fmpy.simulate_fmu of the .fmu file itself, 100 times: each call extracts the FMU again and
    loads its binary from the new folder. nhfmu's binary unloads with the call; pythonfmu's could
    not (STB_GNU_UNIQUE symbols): 6 more mappings and 0.28 MB per call, until a process failed at
    about 10 800 calls with 65 532 mappings."""
    result = _runs(fmu_path, tmp_path, "fmpy", 100)
    assert result["runs"] == 100 and result["new_mappings"] <= 2, result


# --- 5. a Python that lacks what the FMU needs ---------------------------------------------------
def _other_pythons():
    """Interpreters of another minor version on this machine (PATH, or next to this one's base
    installation, as pyenv lays them out)."""
    found = {}
    candidates = [shutil.which(f"python3.{minor}") for minor in range(8, 16)]
    candidates += glob.glob(str(Path(sys.base_prefix).parent / "*" / "bin" / "python3"))
    for exe in filter(None, candidates):
        probe = subprocess.run(
            [exe, "-I", "-S", "-c", "import sys; print(sys.version_info[0], sys.version_info[1])"],
            capture_output=True,
            text=True,
        )
        version = tuple(int(v) for v in probe.stdout.split()) if probe.returncode == 0 else ()
        if version[:1] == (3,) and version != tuple(sys.version_info[:2]):
            found.setdefault(version, exe)
    return found


def _ctypes_host(python, folder, fmu_path):
    import fmpy

    md = fmpy.read_model_description(str(fmu_path))
    identifier = md.coSimulation.modelIdentifier
    run = subprocess.run(
        [python, "-I", "-S", str(CTYPES_HOST), str(folder), identifier, md.guid],
        capture_output=True,
        text=True,
        timeout=120,
        env={"PATH": "/usr/bin:/bin"},
    )
    assert run.returncode == 0, run.stderr[-3000:]
    return json.loads(run.stdout)


def _assert_one_line_naming(result, *words):
    assert not result["instantiated"]
    lines = [text for status, _, text in result["messages"] if status >= 3]
    assert len(lines) == 1 and "\n" not in lines[0], result["messages"]
    for word in words:
        assert word in lines[0], (word, lines[0])
    return lines[0]


def test_missing_modules_named_in_one_line(fmu_path, tmp_path):
    """The building Python without any site-packages (-I -S) and without the building machine's
    site-packages to fall back on: fmi2Instantiate fails with one line naming numpy and scipy, the
    Python the FMU needs and the pip command (pythonfmu named only the first module missing)."""
    folder = tmp_path / "fmu"
    with zipfile.ZipFile(fmu_path) as z:
        z.extractall(folder)
    config_path = folder / "resources" / "nhfmu_build.json"
    config = json.loads(config_path.read_text())
    config["site_packages"] = [str(tmp_path / "gone")]  # the building environment was removed
    config_path.write_text(json.dumps(config))
    import numpy
    import scipy

    built = f"{sys.version_info[0]}.{sys.version_info[1]}"
    wanted = f"numpy=={numpy.__version__} scipy=={scipy.__version__}"
    line = _assert_one_line_naming(
        _ctypes_host(sys.executable, folder, fmu_path),
        "lacks numpy (",
        "scipy (",
        f"needs Python {built} with {wanted}",
        f"-m pip install {wanted}",
    )
    assert "run the FMU from Python" not in line  # the right Python: only the modules miss


def test_other_python_named_in_one_line(fmu_path, tmp_path):
    """Another Python (3.10, 3.12, 3.13 where the machine has one), bare: one line naming numpy,
    scipy, the Python the FMU was built with and the fix. A C host that preloads that Python's
    libpython is refused by the FMU's binary with a line naming both versions."""
    others = _other_pythons()
    if not others:
        pytest.skip("no Python of another minor version on this machine")
    built = f"{sys.version_info[0]}.{sys.version_info[1]}"
    folder = unzipped(fmu_path)
    for version, python in sorted(others.items()):
        _assert_one_line_naming(
            _ctypes_host(python, folder, fmu_path),
            f"Python {version[0]}.{version[1]}.",
            "lacks numpy (",
            "scipy (",
            f"the FMU needs Python {built} with numpy==",
            f"fix: run the FMU from Python {built}",
        )


def test_c_host_refuses_a_preloaded_libpython_of_another_version(fmu_path, c_host):
    others = _other_pythons()
    libs = []
    for python in others.values():
        probe = subprocess.run(
            [
                python,
                "-I",
                "-S",
                "-c",
                "import sysconfig as s, os; print(os.path.join(s.get_config_var('LIBDIR'), "
                "s.get_config_var('INSTSONAME') or ''))",
            ],
            capture_output=True,
            text=True,
        )
        lib = probe.stdout.strip()
        if probe.returncode == 0 and os.path.isfile(lib) and lib.endswith((".so", ".so.1.0")):
            libs.append(lib)
    if not libs:
        pytest.skip("no shared libpython of another minor version on this machine")
    built = f"{sys.version_info[0]}.{sys.version_info[1]}"
    command = c_host_command(c_host, unzipped(fmu_path), fmu_path, 0.1, 0.01, OUTPUTS, ["-q"])
    for lib in libs:
        code, out, err = _run(command, {"PATH": "/usr/bin:/bin", "LD_PRELOAD": lib})
        assert code == 3, (lib, code, err[-2000:])  # fmi2Instantiate returned NULL: no crash
        assert f"this FMU needs Python {built}" in err and sysconfig.get_config_var("LIBDIR") in err


# --- the FMU's copy of nhfmu and the host's ------------------------------------------------------
ISOLATION_SCRIPT = """
import json, sys, zipfile
import fmpy
from fmpy.fmi2 import FMU2Slave

column, driven, import_first = sys.argv[1], sys.argv[2], sys.argv[3] == "1"
if import_first:
    import nhfmu.fmu.python.slave
with zipfile.ZipFile(column) as z:
    package = json.loads(z.read("resources/nhfmu_build.json")).get("package")
# fmpy extracts each FMU into a temporary folder and deletes it after the run
fmpy.simulate_fmu(column, stop_time=1.0)
fmpy.simulate_fmu(driven, stop_time=1.0)
# a saved state of the column, serialized and restored, continues as before
unzipdir = fmpy.extract(column)
md = fmpy.read_model_description(column)
vr = {v.name: v.valueReference for v in md.modelVariables}
fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir,
                modelIdentifier=md.coSimulation.modelIdentifier, instanceName="a")
fmu.instantiate()
fmu.setupExperiment(startTime=0.0)
fmu.enterInitializationMode()
fmu.exitInitializationMode()
fmu.doStep(0.0, 0.5)
saved = fmu.serializeFMUstate(fmu.getFMUstate())
fmu.doStep(0.5, 0.5)
ahead = fmu.getReal([vr["theta[1]"]])[0]
fmu.setFMUstate(fmu.deSerializeFMUstate(saved))
fmu.doStep(0.5, 0.5)
again = fmu.getReal([vr["theta[1]"]])[0]
slave_module = [m for m in sys.modules if m.endswith("_nonholonomic_column")]
fmu.terminate()
fmu.freeInstance()
import nhfmu
import nhfmu.fmu.hosting.ensemble
summary = nhfmu.analyze(nhfmu.default_parameters())
print(json.dumps({
    "nhfmu": nhfmu.__file__, "package": package,
    "loaded": sorted(m for m in sys.modules if m.split(".")[0] == package),
    "slave_modules": slave_module, "ahead": ahead, "again": again,
    "flutter_load": summary["flutter_load"],
}))
"""


@pytest.mark.parametrize("import_first", [False, True], ids=["fmu-first", "library-first"])
def test_the_fmu_runs_its_own_copy_of_nhfmu_beside_the_hosts(
    fmu_path, fmu_driven, tmp_path, import_first
):
    """In a Python host the FMU imports the copy of nhfmu it carries under a private name (from a
    digest of its sources), whether or not the host imported nhfmu first; after fmpy has run and
    deleted two FMUs of the same sources, the host's ``import nhfmu`` is the library (not the
    FMU's deleted copy, which left the host's next ``import nhfmu.analysis`` failing), and a
    serialized FMU state of the private copy's classes restores."""
    script = tmp_path / "isolation.py"
    script.write_text(ISOLATION_SCRIPT)
    run = subprocess.run(
        [sys.executable, str(script), str(fmu_path), str(fmu_driven), str(int(import_first))],
        capture_output=True,
        text=True,
        cwd=tmp_path,
        timeout=300,
    )
    assert run.returncode == 0, run.stderr[-3000:]
    got = json.loads(run.stdout.strip().splitlines()[-1])
    import nhfmu

    assert got["nhfmu"] == nhfmu.__file__
    assert got["package"].startswith("_nhfmu_")
    assert {
        f"{got['package']}.fmu.python.slave",
        f"{got['package']}.fmu.stepping.driven_stepper",
    } <= set(got["loaded"])
    assert got["slave_modules"] == [f"{got['package']}_nonholonomic_column"]
    assert got["again"] == got["ahead"]
    assert got["flutter_load"] == pytest.approx(76.33797, abs=1e-5)
