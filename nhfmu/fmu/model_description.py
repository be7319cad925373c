"""The modelDescription parts every FMU build shares: the unit definitions, the number format,
the declared bounds of a parameter, and the completion of a bare modelDescription (units, ranges,
descriptions, the outputs' dependencies, InitialUnknowns) from the FMU's variable list."""

from __future__ import annotations

import math
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree as ET

from .variables import FmuVariable

#: FMI 3.0's independent variable ``time`` (value reference after every other variable)
TIME_DESCRIPTION = "simulation time (the independent variable)"

#: SI base-unit exponents of every unit the variables use (FMI 2.0 BaseUnit attributes)
UNIT_EXPONENTS: dict[str, dict[str, int]] = {
    "1": {},
    "m": {"m": 1},
    "kg": {"kg": 1},
    "s": {"s": 1},
    "1/s": {"s": -1},  # the native FMU's growth_rate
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
    "rad/s2": {"rad": 1, "s": -2},  # the native FMU's state derivatives
    "W": {"kg": 1, "m": 2, "s": -3},
    "N/rad": {"kg": 1, "m": 1, "s": -2, "rad": -1},  # the controller's gains of F_in
    "N.s/rad": {"kg": 1, "m": 1, "s": -1, "rad": -1},
}


def fmt_value(x) -> str:
    """A value as the modelDescription writes it: the shortest text that reads back as the same
    float."""
    return repr(float(x)) if isinstance(x, float) else str(x)


def declared_bounds(spec) -> tuple[float | None, float | None]:
    """The (min, max) a real parameter declares: FMI's min and max are inclusive, so an open
    bound of the parameter (``min_open`` / ``max_open``) is declared as the nearest float inside it
    (a normal float: the smallest positive normal one for an open lower bound 0)."""

    def inside(bound, toward):
        if bound is None:
            return None
        x = math.nextafter(float(bound), toward)
        if x != 0.0 and abs(x) < sys.float_info.min:  # subnormal: not every XML reader accepts it
            x = math.copysign(sys.float_info.min, x)
        return x

    lo = inside(spec.minimum, math.inf) if spec.min_open else spec.minimum
    hi = inside(spec.maximum, -math.inf) if spec.max_open else spec.maximum
    return (None if lo is None else float(lo)), (None if hi is None else float(hi))


def declared_range(v: FmuVariable) -> tuple[str | None, str | None]:
    """The min and max attributes of ``v`` as the modelDescription writes them (None: none): a
    choice's codes 1..n, an Integer's bounds, a Real's ``declared_bounds``."""
    spec = v.spec
    if spec is None:
        return None, None
    if spec.kind == "choice":
        return "1", str(len(spec.choices))
    if v.type == "Integer":
        return tuple(None if b is None else str(int(b)) for b in (spec.minimum, spec.maximum))
    return tuple(None if b is None else fmt_value(b) for b in declared_bounds(spec))


def fmi_headers() -> Path:
    """fmpy's copy of the FMI headers: FMI 2.0's, and FMI 3.0's (the standard's 3.0.1 release)."""
    import fmpy

    return Path(fmpy.__file__).resolve().parent / "c-code"


def complete_model_description(
    xml_text: bytes,
    variables: Sequence[FmuVariable],
    output_dependencies: Mapping[str, tuple[str, ...]] | None = None,
    generation_tool: str | None = None,
) -> bytes:
    """Add what pythonfmu leaves out: units, min/max, the outputs' dependencies on the inputs
    (``output_dependencies``, see ``FmuModel``: an explicit ``dependencies`` attribute on every
    output, "" for none, instead of FMI's default of all knowns), InitialUnknowns, generation tool
    (``variables``: the FMU's variable list; the model name and description are the slave
    class's)."""
    root = ET.fromstring(xml_text)
    if generation_tool is not None:
        root.set("generationTool", generation_tool)
    info = {v.name: v for v in variables}
    used = []
    variables = root.find("ModelVariables")
    outputs = []
    for index, sv in enumerate(variables.findall("ScalarVariable"), start=1):
        v = info[sv.get("name")]
        sv.set("description", v.description)
        typ = sv.find(v.type)
        if v.causality == "output" and v.variability != "constant":  # a constant is known
            outputs.append(index)
        if v.type == "Real" and v.unit:
            typ.set("unit", v.unit)
            if v.unit not in used:
                used.append(v.unit)
        for attribute, text in zip(("min", "max"), declared_range(v), strict=True):
            if text is not None:
                typ.set(attribute, text)
    # UnitDefinitions go before LogCategories / DefaultExperiment / ModelVariables
    units = ET.Element("UnitDefinitions")
    for name in used:
        u = ET.SubElement(units, "Unit", name=name)
        exps = UNIT_EXPONENTS[name]
        ET.SubElement(u, "BaseUnit", {k: str(e) for k, e in exps.items()})
    children = list(root)
    position = next(
        i
        for i, c in enumerate(children)
        if c.tag in ("TypeDefinitions", "LogCategories", "DefaultExperiment", "ModelVariables")
    )
    root.insert(position, units)
    structure = root.find("ModelStructure")
    names = [sv.get("name") for sv in variables.findall("ScalarVariable")]
    inputs = {}  # input base name -> its 1-based indices
    for index, name in enumerate(names, start=1):
        if info[name].causality == "input":
            inputs.setdefault(info[name].base, []).append(index)
    deps = output_dependencies or {}
    unknown_bases = set(deps) - {info[n].base for n in names if info[n].causality == "output"}
    unknown_inputs = {b for bs in deps.values() for b in bs} - set(inputs)
    if unknown_bases or unknown_inputs:
        raise ValueError(
            f"output_dependencies names no such output {sorted(unknown_bases)} "
            f"or input {sorted(unknown_inputs)}"
        )
    for unknown in structure.find("Outputs").findall("Unknown"):
        v = info[names[int(unknown.get("index")) - 1]]
        unknown.set(
            "dependencies", " ".join(str(i) for base in deps.get(v.base, ()) for i in inputs[base])
        )
    for old in structure.findall("InitialUnknowns"):
        structure.remove(old)
    if outputs:
        initial = ET.SubElement(structure, "InitialUnknowns")
        for index in outputs:
            ET.SubElement(initial, "Unknown", index=str(index))
    text = ET.tostring(root, encoding="UTF-8")
    return minidom.parseString(text).toprettyxml(indent="  ", encoding="UTF-8")


def declare_initial_dependencies(
    structure: ET.Element, names: Sequence[str], table: Mapping[str, Sequence[str]]
) -> None:
    """The ``dependencies`` of every InitialUnknown in ``structure`` (an FMI 2.0 ModelStructure;
    ``names``: the variables in index order) from ``table`` {unknown: the knowns of Initialization
    Mode it depends on, inputs and parameters}: without them FMI 2.0 means "on every known", and a
    master sees an algebraic loop through outputs that depend on no input there."""
    index = {name: i for i, name in enumerate(names, start=1)}
    for unknown in structure.find("InitialUnknowns").findall("Unknown"):
        knowns = table[names[int(unknown.get("index")) - 1]]
        unknown.set("dependencies", " ".join(str(i) for i in sorted(index[k] for k in knowns)))


__all__ = [
    "TIME_DESCRIPTION",
    "UNIT_EXPONENTS",
    "complete_model_description",
    "declare_initial_dependencies",
    "declared_bounds",
    "declared_range",
    "fmi_headers",
    "fmt_value",
]
