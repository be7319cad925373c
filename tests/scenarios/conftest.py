"""The full runs of the co-simulation scenarios (``run(..., short=False)``, about 25 s together),
once per session however many xdist workers ask (``shared``): their figures are what
docs/cosimulation.md prints (test_doc_tables.py)."""

import importlib

import pytest

from nhfmu.scenarios.doc_tables import SCENARIOS

from ..conftest import shared


@pytest.fixture(scope="session")
def full_runs(fmu_dir, tmp_path_factory):
    def make(out):
        return {
            name: importlib.import_module(f"nhfmu.scenarios.{name}").run(
                out / name, short=False, fmu_dir=fmu_dir, progress=False
            )
            for name in SCENARIOS
        }

    return shared(tmp_path_factory, "full_runs", make)
