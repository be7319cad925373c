"""FMU runs over many processes (nhfmu.fmu.ensemble)."""

import numpy as np

from nhfmu.fmu.ensemble import simulate_fmu_cases


def test_fmu_runs_over_processes_equal_serial_runs(fmu_path):
    import fmpy

    cases = [{"F": 70.0}, {"F": 80.0, "constraint": 2}]
    options = dict(stop_time=5.0, output_interval=0.05, output=["theta[1]", "X"])
    parallel = simulate_fmu_cases(fmu_path, cases, max_workers=2, **options)
    for case, result in zip(cases, parallel, strict=False):
        serial = fmpy.simulate_fmu(str(fmu_path), start_values=case, **options)
        np.testing.assert_array_equal(result["theta[1]"], serial["theta[1]"])
        np.testing.assert_array_equal(result["X"], serial["X"])
    assert not np.array_equal(parallel[0]["theta[1]"], parallel[1]["theta[1]"])
