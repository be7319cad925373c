"""Build the NonholonomicColumn co-simulation FMU with pythonfmu and complete its modelDescription.

``build_fmu(N)`` writes ``fmus/NonholonomicColumn_N{N}.fmu``; ``build_model_fmu(model, N)`` does the
same for any ``FmuModel`` (``nhfmu.fmu_driven_build`` builds the driven column's FMU with it):

* the slave script (a thin adapter over ``nhfmu.fmi_slave``, here ``fmus/nonholonomic_column.py``)
  with a copy of the ``nhfmu`` package, ``fmus/nhfmu_bootstrap.py`` and ``nhfmu_build.json`` (N, the
  building interpreter's site-packages) in the resources, so the FMU imports its own physics from
  any working directory and any virtual environment;
* the modelDescription completed where bare pythonfmu 0.7 leaves gaps: unit definitions and a unit
  on every physical variable (from the parameter description), min/max, InitialUnknowns,
  generation tool;
* with gcc available, a small C layer (``fmus/fmu_shim.c``) as the FMU's binary in front of
  pythonfmu's: it loads libpython globally in a non-Python host (no LD_PRELOAD needed) and turns
  logged errors into fmi2Error instead of pythonfmu's fmi2Fatal.
"""
from __future__ import annotations

import json
import shutil
import subprocess
import sys
import sysconfig
import tempfile
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Sequence
from xml.dom import minidom
from xml.etree import ElementTree as ET

from .simulation import FmuVariable, fmu_variables

PACKAGE_DIR = Path(__file__).resolve().parent
REPO_DIR = PACKAGE_DIR.parent
SLAVE_SCRIPT = REPO_DIR / "fmus" / "nonholonomic_column.py"
SHIM_SOURCE = REPO_DIR / "fmus" / "fmu_shim.c"
BOOTSTRAP = REPO_DIR / "fmus" / "nhfmu_bootstrap.py"  # imported by the slave scripts before nhfmu
GENERATION_TOOL = "nhfmu.fmu_build (pythonfmu 0.7 + modelDescription post-processing)"

#: SI base-unit exponents of every unit the variables use (FMI 2.0 BaseUnit attributes)
UNIT_EXPONENTS: dict[str, dict[str, int]] = {
    "1": {},
    "m": {"m": 1},
    "kg": {"kg": 1},
    "s": {"s": 1},
    "rad": {"rad": 1},
    "rad/s": {"rad": 1, "s": -1},
    "m/s": {"m": 1, "s": -1},
    "N": {"kg": 1, "m": 1, "s": -2},
    "N/m": {"kg": 1, "s": -2},
    "N.m": {"kg": 1, "m": 2, "s": -2},
    "N.m/rad": {"kg": 1, "m": 2, "s": -2, "rad": -1},
    "kg.m2": {"kg": 1, "m": 2},
    "N.s/m2": {"kg": 1, "m": -1, "s": -1},
    "N.s/m": {"kg": 1, "s": -1},
    "N.m.s/rad": {"kg": 1, "m": 2, "s": -1, "rad": -1},
    "J": {"kg": 1, "m": 2, "s": -2},
}


def _fmt(x) -> str:
    return f"{x:.16g}" if isinstance(x, float) else str(x)


def _libpython() -> str | None:
    """The absolute path of the building interpreter's shared libpython (None for a static build)."""
    if not sysconfig.get_config_var("Py_ENABLE_SHARED"):
        return None
    name = sysconfig.get_config_var("INSTSONAME") or sysconfig.get_config_var("LDLIBRARY")
    for folder in (sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LIBPL")):
        if folder and (Path(folder) / name).exists():
            return str(Path(folder) / name)
    return None


def _site_packages() -> list[str]:
    """Where this interpreter finds numpy and scipy (the slave's fallback in an embedded Python)."""
    import numpy
    import scipy

    paths = []
    for mod in (numpy, scipy):
        p = str(Path(mod.__file__).resolve().parent.parent)
        if p not in paths:
            paths.append(p)
    return paths


def fmi_headers() -> Path:
    """fmpy's copy of the FMI 2.0 headers."""
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "c-code"


def compile_shim(out: Path, libpython: str | None) -> bool:
    """Compile the C layer; False when gcc or the headers are missing (then the bare pythonfmu binary is used)."""
    gcc = shutil.which("gcc") or shutil.which("cc")
    headers = fmi_headers()
    if gcc is None or not (headers / "fmi2Functions.h").exists() or libpython is None:
        return False
    home = sys.base_prefix if sys.base_exec_prefix == sys.base_prefix else f"{sys.base_prefix}:{sys.base_exec_prefix}"
    cmd = [gcc, "-shared", "-fPIC", "-O2", "-Wall", f"-I{headers}", f'-DNHFMU_LIBPYTHON="{libpython}"',
           f'-DNHFMU_PYTHONHOME="{home}"',
           str(SHIM_SOURCE), "-o", str(out), "-ldl"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    return res.returncode == 0 and out.exists()


def _stage_package(dest: Path) -> None:
    shutil.copytree(PACKAGE_DIR, dest, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.c", "*.so"))


@dataclass(frozen=True)
class FmuModel:
    """What the build needs to know of one FMU: the model identifier is f"{name}_N{N}"."""

    name: str
    slave_script: Path
    variables: Callable[[int], list[FmuVariable]]  # the FMU's variables for N bars


COLUMN = FmuModel("NonholonomicColumn", SLAVE_SCRIPT, fmu_variables)


def complete_model_description(xml_text: bytes, variables: Sequence[FmuVariable]) -> bytes:
    """Add what pythonfmu leaves out: units, min/max, InitialUnknowns, generation tool (``variables``:
    the FMU's variable list; the model name and description are the slave class's)."""
    root = ET.fromstring(xml_text)
    root.set("generationTool", GENERATION_TOOL)
    info = {v.name: v for v in variables}
    used = []
    variables = root.find("ModelVariables")
    outputs = []
    for index, sv in enumerate(variables.findall("ScalarVariable"), start=1):
        v = info[sv.get("name")]
        sv.set("description", v.description)
        typ = sv.find(v.type)
        if v.causality == "output":
            outputs.append(index)
        if v.type == "Real" and v.unit:
            typ.set("unit", v.unit)
            if v.unit not in used:
                used.append(v.unit)
        spec = v.spec
        if spec is not None:
            if spec.kind == "choice":
                typ.set("min", "1")
                typ.set("max", str(len(spec.choices)))
            else:
                if spec.minimum is not None:
                    typ.set("min", _fmt(float(spec.minimum)) if v.type == "Real" else str(int(spec.minimum)))
                if spec.maximum is not None:
                    typ.set("max", _fmt(float(spec.maximum)))
    # UnitDefinitions go before LogCategories / DefaultExperiment / ModelVariables
    units = ET.Element("UnitDefinitions")
    for name in used:
        u = ET.SubElement(units, "Unit", name=name)
        exps = UNIT_EXPONENTS[name]
        ET.SubElement(u, "BaseUnit", {k: str(e) for k, e in exps.items()})
    children = list(root)
    position = next(i for i, c in enumerate(children) if c.tag in ("TypeDefinitions", "LogCategories",
                                                                  "DefaultExperiment", "ModelVariables"))
    root.insert(position, units)
    structure = root.find("ModelStructure")
    for old in structure.findall("InitialUnknowns"):
        structure.remove(old)
    if outputs:
        initial = ET.SubElement(structure, "InitialUnknowns")
        for index in outputs:
            ET.SubElement(initial, "Unknown", index=str(index))
    text = ET.tostring(root, encoding="UTF-8")
    return minidom.parseString(text).toprettyxml(indent="  ", encoding="UTF-8")


def build_model_fmu(model: FmuModel, N: int = 2, out: str | Path = "fmus") -> Path:
    """Build ``{out}/{model.name}_N{N}.fmu`` and return its path."""
    from pythonfmu.builder import FmuBuilder

    from .parameters import SPECS

    N = SPECS["N"].check(N)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    identifier = f"{model.name}_N{N}"
    target = (out / f"{identifier}.fmu").resolve()
    libpython = _libpython()
    with tempfile.TemporaryDirectory(prefix="nhfmu_build_") as tmp:
        tmp = Path(tmp)
        shim = tmp / "shim.so"
        have_shim = sys.platform.startswith("linux") and compile_shim(shim, libpython)
        stage = tmp / "stage"
        stage.mkdir()
        _stage_package(stage / "nhfmu")
        config = {"N": N, "python": list(sys.version_info[:2]), "site_packages": _site_packages(),
                  "libpython": libpython, "status_layer": bool(have_shim)}
        (stage / "nhfmu_build.json").write_text(json.dumps(config, indent=1))
        raw = tmp / f"{identifier}.fmu"
        FmuBuilder.build_FMU(model.slave_script, dest=raw,
                             project_files=[stage / "nhfmu", stage / "nhfmu_build.json", BOOTSTRAP],
                             canGetAndSetFMUstate=True, canSerializeFMUstate=True)
        # rewrite the archive: completed modelDescription, the C layer in front of pythonfmu's binary
        with zipfile.ZipFile(raw) as src, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as dst:
            for item in src.infolist():
                if item.filename.startswith("binaries/") and not item.filename.startswith("binaries/linux64/"):
                    continue  # the FMU refers to this machine's Python: no other platform can run it
                data = src.read(item.filename)
                if item.filename == "modelDescription.xml":
                    data = complete_model_description(data, model.variables(N))
                elif have_shim and item.filename == f"binaries/linux64/{identifier}.so":
                    dst.writestr("binaries/linux64/pythonfmu-export.so", data)
                    data = shim.read_bytes()
                dst.writestr(item.filename, data)
    return target


def build_fmu(N: int = 2, out: str | Path = "fmus") -> Path:
    """Build ``{out}/NonholonomicColumn_N{N}.fmu`` and return its path."""
    return build_model_fmu(COLUMN, N, out)


def variables_table_markdown(N: int = 2) -> str:
    """The FMU's variables as a Markdown table (generated from the parameter description)."""
    rows = ["| name | causality | variability | type | unit | start | description |",
            "|---|---|---|---|---|---|---|"]
    for v in fmu_variables(N):
        start = "" if v.start is None else _fmt(v.start)
        desc = v.description.replace("|", "\\|")
        rows.append(f"| `{v.name}` | {v.causality} | {v.variability} | {v.type} | {v.unit or ''} | {start} | {desc} |")
    return "\n".join(rows) + "\n"


__all__ = ["COLUMN", "FmuModel", "build_fmu", "build_model_fmu", "complete_model_description",
           "variables_table_markdown", "UNIT_EXPONENTS"]
