"""Build the NonholonomicDriven co-simulation FMU (the driven column of Sec. 6, ``nhfmu.driven``).

``build_driven_fmu(N)`` writes ``fmus/NonholonomicDriven_N{N}.fmu`` the way ``nhfmu.fmu_build``
writes the free column's FMU, with the same helpers: the slave ``fmus/nonholonomic_driven.py`` with a
copy of the ``nhfmu`` package and ``nhfmu_build.json`` in the resources, the modelDescription
completed (units, min/max, InitialUnknowns) and, with gcc, the same C status layer.
"""
from __future__ import annotations

import contextlib
import json
import sys
import tempfile
import zipfile
from pathlib import Path

from . import fmu_build as _fb
from .driven import driven_fmu_variables

SLAVE_SCRIPT = _fb.REPO_DIR / "fmus" / "nonholonomic_driven.py"


@contextlib.contextmanager
def _variables_of_driven_fmu():
    """``fmu_build.complete_model_description`` reads the variables of the free column's FMU from
    its module global ``fmu_variables``; point it at the driven FMU's list while completing."""
    saved = _fb.fmu_variables
    _fb.fmu_variables = driven_fmu_variables
    try:
        yield
    finally:
        _fb.fmu_variables = saved


def complete_driven_model_description(xml_text: bytes, N: int) -> bytes:
    with _variables_of_driven_fmu():
        return _fb.complete_model_description(xml_text, N)


def build_driven_fmu(N: int = 2, out: str | Path = "fmus") -> Path:
    """Build ``{out}/NonholonomicDriven_N{N}.fmu`` and return its path."""
    from pythonfmu.builder import FmuBuilder

    from .parameters import SPECS

    N = SPECS["N"].check(N)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    identifier = f"NonholonomicDriven_N{N}"
    target = (out / f"{identifier}.fmu").resolve()
    libpython = _fb._libpython()
    with tempfile.TemporaryDirectory(prefix="nhfmu_driven_build_") as tmp:
        tmp = Path(tmp)
        shim = tmp / "shim.so"
        have_shim = sys.platform.startswith("linux") and _fb.compile_shim(shim, libpython)
        stage = tmp / "stage"
        stage.mkdir()
        _fb._stage_package(stage / "nhfmu")
        config = {"N": N, "python": list(sys.version_info[:2]), "site_packages": _fb._site_packages(),
                  "libpython": libpython, "status_layer": bool(have_shim)}
        (stage / "nhfmu_build.json").write_text(json.dumps(config, indent=1))
        raw = tmp / f"{identifier}.fmu"
        FmuBuilder.build_FMU(SLAVE_SCRIPT, dest=raw, project_files=[stage / "nhfmu", stage / "nhfmu_build.json"],
                             canGetAndSetFMUstate=True, canSerializeFMUstate=True)
        with zipfile.ZipFile(raw) as src, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as dst:
            for item in src.infolist():
                data = src.read(item.filename)
                if item.filename == "modelDescription.xml":
                    data = complete_driven_model_description(data, N)
                elif have_shim and item.filename == f"binaries/linux64/{identifier}.so":
                    dst.writestr("binaries/linux64/pythonfmu-export.so", data)
                    data = shim.read_bytes()
                dst.writestr(item.filename, data)
    return target


__all__ = ["build_driven_fmu", "complete_driven_model_description"]
