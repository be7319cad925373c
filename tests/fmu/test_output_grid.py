"""Result grids over the memory budget are refused before the run, in one line naming the numbers:
``fmpy.simulate_fmu(native, stop_time=1e6, output_interval=1e-7)`` ran 11 minutes and held 20 GB
(fmpy refuses nothing). nhfmu's runners check the grid first: ``ensemble.simulate`` and
``simulate_fmu_cases`` (fmpy's recorder, FMPY_ROW_BYTES + FMPY_VALUE_BYTES a value),
``cosimulate`` (its arrays), the scenarios' ``run``, ``nhfmu animate``."""

from __future__ import annotations

import subprocess
import sys
import zipfile
from xml.etree import ElementTree as ET

import pytest

from nhfmu.errors import NhfmuError, OutputGridError, ParameterError
from nhfmu.fmu.hosting import ensemble, host
from nhfmu.fmu.hosting.experiments import cosimulate
from nhfmu.physics.parameters import default_parameters
from nhfmu.scenarios import fmus


def output_count(fmu_path) -> int:
    """The FMU's output variables, counted in its modelDescription here (fmpy records them all when
    no ``output`` is named)."""
    with zipfile.ZipFile(fmu_path) as z:
        root = ET.fromstring(z.read("modelDescription.xml"))
    return sum(v.get("causality") == "output" for v in root.iter("ScalarVariable"))


def test_the_issue_s_grid_is_refused_with_its_numbers(fmu_path):
    """stop_time = 1e6 s every 1e-7 s: 1e13 + 1 rows of time and every output."""
    columns = 1 + output_count(fmu_path)
    with pytest.raises(OutputGridError) as info:
        ensemble.simulate(fmu_path, stop_time=1e6, output_interval=1e-7)
    e = info.value
    assert (e.rows, e.columns, e.budget) == (10**13 + 1, columns, 2 * 2**30)
    assert e.nbytes == int((10**13 + 1) * (48 + 40 * columns))
    assert isinstance(e, NhfmuError) and "\n" not in str(e)
    assert str(e).startswith(f"fmpy's result would take {e.nbytes:,} bytes (")
    assert f"10,000,000,000,001 rows x {columns} columns, stop_time = 1e+06 s, " in str(e)
    assert (
        "output_interval = 1e-07 s), over the memory budget of 2,147,483,648 bytes (2 GiB)"
        in str(e)
    )


def test_the_budget_is_exact_and_overridable(fmu_path, monkeypatch):
    """101 rows of time and theta[1]: a budget of exactly their bytes runs, one byte less is
    refused; the environment variable sets the default, the argument wins over it."""
    options = dict(stop_time=1.0, output_interval=0.01, output=["theta[1]"])
    need = 101 * (host.FMPY_ROW_BYTES + host.FMPY_VALUE_BYTES * 2)
    res = ensemble.simulate(fmu_path, memory_budget=need, **options)
    assert len(res["time"]) == 101
    with pytest.raises(OutputGridError, match=f"{need:,} bytes .*budget of {need - 1:,} bytes"):
        ensemble.simulate(fmu_path, memory_budget=need - 1, **options)
    monkeypatch.setenv("NHFMU_MEMORY_BUDGET", str(need - 1))
    assert host.memory_budget() == need - 1
    with pytest.raises(OutputGridError):
        ensemble.simulate(fmu_path, **options)
    assert len(ensemble.simulate(fmu_path, memory_budget=need, **options)["time"]) == 101
    for bad in ("lots", "0", "-1", "nan"):
        monkeypatch.setenv("NHFMU_MEMORY_BUDGET", bad)
        with pytest.raises(ParameterError, match="NHFMU_MEMORY_BUDGET"):
            host.memory_budget()
    monkeypatch.delenv("NHFMU_MEMORY_BUDGET")
    with pytest.raises(ParameterError, match="memory_budget"):
        host.memory_budget(0)


def test_an_ensemble_counts_every_run_it_gathers(fmu_path):
    """Three runs each within the budget, together over it: refused before any starts."""
    options = dict(stop_time=1.0, output_interval=0.01, output=["theta[1]"])
    one = 101 * (host.FMPY_ROW_BYTES + host.FMPY_VALUE_BYTES * 2)
    with pytest.raises(OutputGridError, match=r"101 rows x 2 columns x 3 runs"):
        ensemble.simulate_fmu_cases(
            fmu_path, [{}, {}, {}], scheduler="processes", memory_budget=2 * one, **options
        )


def test_cosimulate_and_the_scenarios_refuse_before_the_fmu_opens(fmu_path):
    """cosimulate's arrays (t, theta, omega, X, p, u: 2N + 4 columns of float64) and the scenarios'
    fmpy run."""
    params = default_parameters(2)
    with pytest.raises(OutputGridError) as info:
        cosimulate(fmu_path, params, t_end=1e6, h=1e-7)
    assert (info.value.rows, info.value.columns) == (10**13 + 1, 8)
    assert info.value.nbytes == (10**13 + 1) * 8 * 8
    assert "t_end = 1e+06 s, h = 1e-07 s" in str(info.value)
    with pytest.raises(OutputGridError, match="4 columns, stop_time = 1e\\+06 s"):
        fmus.fmpy_run(fmu_path, 1e6, {}, ["theta[1]", "theta[2]", "X"], step=1e-7, progress=False)


def test_the_command_refuses_in_one_line(tmp_path):
    out = subprocess.run(
        [sys.executable, "-m", "nhfmu.cli", "animate", "--duration", "1e6", "--step", "1e-7"]
        + ["--out", str(tmp_path / "a.gif")],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert out.returncode == 2 and out.stdout == ""
    (line,) = out.stderr.splitlines()
    assert "the animation's samples would take " in line
    assert (
        " GiB: 50,000,000,000,001 rows x 8 columns, duration = 1e+06 s, frame_step / 5 = " in line
    )
    assert not (tmp_path / "a.gif").exists()
