"""What the documentation page costs each build: ``python tests/benchmarks/bench_documentation.py``.

For each kind of FMU (native column N = 2 and 3, pythonfmu column N = 2, LQR controller N = 2),
in one process and one run (the machine may be busy: compare the ratios, not the seconds):

1. the whole build, as ``nhfmu build`` / ``nhfmu controller`` run it (the page included);
2. the page alone, cold: ``nhfmu.fmu.documentation``'s analysis cache cleared first (a build of a
   new N pays it; the second build of the same N in a process does not);
3. their ratio, and the page's size.
"""

from __future__ import annotations

import tempfile
import time
import zipfile
from pathlib import Path

from nhfmu.fmu import documentation
from nhfmu.fmu.native.builder import build_controller_fmu, build_native_fmu, controller_variables
from nhfmu.fmu.python.fmus import build_fmu
from nhfmu.fmu.variables import fmu_variables, native_variables
from nhfmu.linear.control import lqr_design


def _seconds(call) -> tuple[float, object]:
    start = time.perf_counter()
    value = call()
    return time.perf_counter() - start, value


def main() -> None:
    design = lqr_design()
    pages = {
        "native N=2": lambda: documentation.column_page(
            2, native_variables(2), "", "x", "2.0", [], ""
        ),
        "native N=3": lambda: documentation.column_page(
            3, native_variables(3), "", "x", "2.0", [], ""
        ),
        "pythonfmu N=2": lambda: documentation.column_page(
            2, fmu_variables(2), "", "x", "2.0", [], ""
        ),
        "controller N=2": lambda: documentation.controller_page(
            design, controller_variables(design), "", "x", "2.0", []
        ),
    }
    with tempfile.TemporaryDirectory() as tmp:
        builds = {
            "native N=2": lambda: build_native_fmu(2, tmp),
            "native N=3": lambda: build_native_fmu(3, tmp),
            "pythonfmu N=2": lambda: build_fmu(2, tmp),
            "controller N=2": lambda: build_controller_fmu(design, tmp),
        }
        build_native_fmu(2, tmp)  # imports and compiler caches warm
        print(f"{'FMU':16} {'build [s]':>10} {'page [s]':>9} {'page/build':>11} {'page [kB]':>10}")
        for name, build in builds.items():
            documentation._column_analysis.cache_clear()
            built, fmu = _seconds(build)
            documentation._column_analysis.cache_clear()
            page, _ = _seconds(pages[name])
            with zipfile.ZipFile(Path(fmu)) as z:
                size = len(z.read(documentation.DOCUMENTATION)) / 1000
            print(f"{name:16} {built:10.2f} {page:9.2f} {page / built:11.2f} {size:10.1f}")


if __name__ == "__main__":
    main()
