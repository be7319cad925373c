"""Short versions of the co-simulation scenarios (cosim/*.py) through the built FMUs with fmpy: each
asserts the figures of merit its run measures, and every scenario's energy ledger closes."""

import time
from pathlib import Path

import numpy as np
import pytest

from nhfmu.scenarios import common


@pytest.fixture
def out(tmp_path):
    return tmp_path / "output"


def _figures_exist(summary):
    assert summary["figures"]
    for f in summary["figures"]:
        assert Path(f).stat().st_size > 10_000


def test_driven_fmu_validates_with_units(fmu_dir):
    from fmpy import read_model_description
    from fmpy.validation import validate_fmu

    path = fmu_dir / "NonholonomicDriven_N2.fmu"
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    assert md.coSimulation.modelIdentifier == "NonholonomicDriven_N2"
    units = {v.name: v.unit for v in md.modelVariables}
    assert units["theta_in[1]"] == "rad" and units["omega_in[2]"] == "rad/s" and units["X"] == "m"
    assert units["p"] == "N" and units["torque[1]"] == "N.m" and units["F"] == "N"
    causality = {v.name: v.causality for v in md.modelVariables}
    assert {n for n, c in causality.items() if c == "input"} == {
        "F_in",
        "theta_in[1]",
        "theta_in[2]",
        "omega_in[1]",
        "omega_in[2]",
    }


def test_scenario1_limit_cycles(fmu_dir, out):
    from nhfmu.scenarios import limit_cycles

    s = limit_cycles.run(out, short=True, fmu_dir=fmu_dir, progress=False)
    for c in ("skate", "violin"):
        r = s[c]
        assert r["return_residual"] < 1e-3  # the orbit returns onto itself (Poincare section)
        assert r["mean_velocity_spread"] < 1e-3  # constant mean velocity of the block
        assert r["mean_velocity"] > 1e-3
        assert r["ledger_closure"] < 1e-7
        assert r["tip_speed_ratio"] < 0.02  # the tip stops at the sharp corners of its trajectory
        assert abs(r["F"] / r["F_cr"] - 1.1) < 1e-12 and abs(r["F_cr"] - 76.33797) < 1e-4
    assert s["same_critical_load"] < 1e-9  # identical linearized stability...
    assert s["cycle_difference"] > 0.5  # ...different cycles
    assert abs(s["skate"]["period"] - s["violin"]["period"]) > 0.05
    assert abs(s["skate"]["mean_velocity"] / s["violin"]["mean_velocity"] - 1) > 0.2
    _figures_exist(s)
    assert (out / "limit_cycles_skate.csv").exists()


def test_scenario2_spring_loading_decays(fmu_dir, out):
    from nhfmu.scenarios import spring_decay

    s = spring_decay.run(out, short=True, fmu_dir=fmu_dir, progress=False)
    assert s["initial_spring_force"] > 2 * s["flutter_load"]  # compressed beyond flutter
    assert s["growth"] > 1e5  # the oscillation grows from 1e-7 ...
    assert s["final_spring_force"] < 0.1 * s["flutter_load"]  # ... relieves the spring for good
    assert s["time_spring_below_flutter"] < 30.0 and s["spring_above_after_peak"] < 1.1
    assert s["decay"] < 1e-2  # ... and decays
    assert s["ledger_closure"] < 1e-8
    _figures_exist(s)


def test_scenario3_misaligned_violin(fmu_dir, out):
    from nhfmu.scenarios import misaligned_violin

    s = misaligned_violin.run(out, short=True, fmu_dir=fmu_dir, progress=False)
    assert s["equilibrium_error"] < 1e-6  # the paper's non-trivial equilibrium
    assert abs(s["flutter_vs_paper"]) < 5e-4  # and its flutter load ~ 78.276
    perfect, imperfect = s["perfect"], s["imperfect"]
    assert perfect["return_residual"] < 1e-3
    assert imperfect["detrended_residual"] < 2e-3  # periodic up to the slow drift
    assert imperfect["amplitudes"][0] < perfect["amplitudes"][0]  # smaller oscillations
    assert imperfect["amplitudes"][1] < perfect["amplitudes"][1]
    assert perfect["symmetry"] < 0.01 < 0.1 < imperfect["symmetry"]  # symmetry lost
    assert abs(perfect["centers"][1]) < 1e-3 and imperfect["centers"][1] > 0.5
    assert s["amplitude_drift_per_period"] < 0 and 0.3 < s["X_star"] < 0.4
    for r in (perfect, imperfect):
        assert r["ledger_closure"] < 1e-7
    _figures_exist(s)


def test_scenario4_hopf_ramp_sqrt_growth(fmu_dir, out):
    from nhfmu.scenarios import hopf_ramp

    s = hopf_ramp.run(out, short=True, fmu_dir=fmu_dir, progress=False)
    assert abs(s["exponent"] - 0.5) < 0.05
    lo, hi = s["amplitude_over_prediction_near"]
    assert 0.95 < lo <= hi < 1.05  # the normal form close to F_cr
    assert s["n_cycles_fitted"] >= 10
    assert s["ledger_closure"] < 1e-7
    _figures_exist(s)


def test_scenario5_locomotion_two_fmus(fmu_dir, out, monkeypatch):
    from nhfmu.scenarios import locomotion

    s = locomotion.run(out, short=True, fmu_dir=fmu_dir, progress=False)
    A, B = s["A (same column)"], s["B (other column)"]
    for r in (A, B):
        assert r["X_error"] < 1e-6  # chi(tau) of the free column, whatever the driven column
        assert r["mean_velocity_spread"] < 5e-3
        assert abs(r["mean_velocity"] / s["free"]["mean_velocity"] - 1) < 1e-6
        assert r["ledger_closure"] < 1e-5
    assert (
        B["F"] < 0 < s["free"]["F"]
    )  # a load opposing the motion, dragged at the same mean velocity
    assert (
        B["actuator_work"] > 0.5 * abs(B["F"]) * B["mean_velocity"] * s["stop"] * 0.5
    )  # by the actuators
    assert B["p_difference"] > 50.0  # the reaction differs
    assert A["p_difference"] < 1e-2 * abs(
        s["free"]["p_mean_cycle"]
    )  # the same column reacts the same
    assert A["torque_max"] < 1e-4 * B["torque_max"]  # and needs no actuator torque
    assert s["free"]["ledger_closure"] < 1e-7
    _figures_exist(s)


def test_demo_runs_the_headline_case(fmu_dir, out, monkeypatch, capsys):
    from nhfmu.scenarios.demo import run_demo

    monkeypatch.setattr(common, "FMU_DIR", fmu_dir)
    start = time.perf_counter()
    assert run_demo(out=out, progress=False) == 0
    wall = time.perf_counter() - start
    text = capsys.readouterr().out
    assert "flutter load" in text and "divergence load" in text and "supercritical" in text
    assert "limit_cycles.png" in text and (out / "limit_cycles.png").exists()
    assert wall < 60.0


def test_ledger_helper_detects_a_leak():
    t = np.linspace(0, 1, 11)
    res = {"E_kin": np.zeros(11), "E_pot": -t, "E_diss": t, "W_in": np.zeros(11)}
    assert common.ledger(res)["closure"] < 1e-15
    res["E_diss"] = 0.9 * t
    assert common.ledger(res)["closure"] > 0.05
