"""The XML a native FMU carries: its FMI 2.0 modelDescription written from the model record
(``fmi2_model_description``: the interfaces, source files, log categories, default experiment,
variables and the ModelStructure), the FMI 3.0 one translated from it
(``fmi3_model_description``), FMI 3.0's ``sources/buildDescription.xml``; and the GUID of the
sources (``guid_of``)."""

from __future__ import annotations

import hashlib
import uuid
from collections.abc import Sequence
from xml.dom import minidom
from xml.etree import ElementTree as ET

from ..model_description import (
    TIME_DESCRIPTION,
    complete_model_description,
    declare_initial_dependencies,
    fmt_value,
)
from ..variables import FmuVariable
from .record import BuildContext, ModelRecord

#: the flags both interfaces of every native FMU declare
CAPABILITIES = {
    "canNotUseMemoryManagementFunctions": "true",
    "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true",
    "providesDirectionalDerivative": "true",
}
#: each interface's own attributes
INTERFACE_ATTRIBUTES = {
    "ModelExchange": {"completedIntegratorStepNotNeeded": "true"},
    "CoSimulation": {
        "canHandleVariableCommunicationStepSize": "true",
        "canInterpolateInputs": "false",
        "maxOutputDerivativeOrder": "0",
        "canBeInstantiatedOnlyOncePerProcess": "false",
    },
}
#: the log categories of the native plumbing (native/instance.c)
LOG_CATEGORIES = (
    ("logStatusWarning", "Log messages with fmi2Warning status."),
    ("logStatusDiscard", "Log messages with fmi2Discard status."),
    ("logStatusError", "Log messages with fmi2Error status."),
    ("logStatusFatal", "Log messages with fmi2Fatal status."),
    ("logAll", "Log all messages."),
    (
        "logTerminate",
        (
            "the FMU cannot continue (a failed step): fmi2Terminated becomes true; "
            "reset or restore a state"
        ),
    ),
)


def fmi2_model_description(record: ModelRecord, context: BuildContext, units: list[str]) -> bytes:
    """The FMI 2.0 modelDescription of the native FMU of ``record``: its interfaces with the
    compilation units ``units`` as SourceFiles, the log categories, the default experiment, every
    variable of ``context`` (value references in list order; units, bounds, descriptions and
    InitialUnknowns by ``complete_model_description``), then the ModelStructure's dependencies:
    Model Exchange's on states and inputs (``record.dependencies``), the outputs' kind, the
    initial unknowns' (``record.initial_dependencies``)."""
    variables = context.variables
    root = ET.Element(
        "fmiModelDescription",
        {
            "fmiVersion": "2.0",
            "modelName": context.model_id,
            "guid": context.guid,
            "description": context.description,
            "author": "nhfmu developers",
            "license": "MIT",
            "version": "0.1.0",
            "variableNamingConvention": "structured",
            "numberOfEventIndicators": str(event_indicator_count(record)),
        },
    )
    for tag in record.interfaces:
        element = ET.SubElement(
            root,
            tag,
            {
                "modelIdentifier": context.model_id,
                "needsExecutionTool": "false",
                **INTERFACE_ATTRIBUTES[tag],
                **CAPABILITIES,
            },
        )
        files = ET.SubElement(element, "SourceFiles")
        for name in units:
            ET.SubElement(files, "File", name=name)
    add_log_categories(root)
    if record.default_experiment is not None:
        start, stop, step = record.default_experiment
        ET.SubElement(
            root,
            "DefaultExperiment",
            startTime=fmt_value(start),
            stopTime=fmt_value(stop),
            stepSize=fmt_value(step),
        )
    add_variables_and_outputs(root, variables)
    completed = ET.fromstring(
        complete_model_description(
            ET.tostring(root, encoding="UTF-8"),
            variables,
            record.output_dependencies,
            record.generation_tool,
        )
    )
    structure = completed.find("ModelStructure")
    if record.dependencies is not None:
        add_exchange_dependencies(structure, variables, record.dependencies(context.N))
    if record.dependencies_kind is not None:
        for unknown in structure.find("Outputs"):
            kinds = [record.dependencies_kind] * len(unknown.get("dependencies").split())
            if kinds:  # none for an output of no known (a constant)
                unknown.set("dependenciesKind", " ".join(kinds))
    declare_initial_dependencies(
        structure, [v.name for v in variables], record.initial_dependencies(context.N)
    )
    return pretty_xml(completed)


def event_indicator_count(record: ModelRecord) -> int:
    """How many event indicators the FMU of ``record`` has (Model Exchange's only)."""
    return len(record.event_indicators) if "ModelExchange" in record.interfaces else 0


def add_exchange_dependencies(
    structure: ET.Element, variables: list[FmuVariable], dependencies: dict[str, list[str]]
) -> None:
    """Model Exchange's ModelStructure: each output's ``dependencies`` on the states and inputs,
    the Derivatives (every ``der(x)`` of the variables) and the derivatives as InitialUnknowns."""
    index = {v.name: i for i, v in enumerate(variables, start=1)}
    for unknown in structure.find("Outputs"):
        name = variables[int(unknown.get("index")) - 1].name
        unknown.set("dependencies", " ".join(str(index[k]) for k in dependencies[name]))
    derivatives = [v.name for v in variables if v.name.startswith("der(")]
    element = ET.Element("Derivatives")
    for name in derivatives:
        ET.SubElement(
            element,
            "Unknown",
            index=str(index[name]),
            dependencies=" ".join(str(index[k]) for k in dependencies[name]),
        )
    structure.insert(1, element)
    initial = structure.find("InitialUnknowns")
    for name in derivatives:
        ET.SubElement(initial, "Unknown", index=str(index[name]))


def add_log_categories(root: ET.Element) -> None:
    """The LogCategories of the native plumbing (``LOG_CATEGORIES``) into ``root``."""
    categories = ET.SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES:
        ET.SubElement(categories, "Category", name=name, description=text)


def add_variables_and_outputs(root: ET.Element, variables: list[FmuVariable]) -> None:
    """ModelVariables (value references in list order, ``der(x)`` marked as x's derivative) and
    the ModelStructure's Outputs into ``root``; ``complete_model_description`` adds the rest."""
    index = {v.name: i for i, v in enumerate(variables, start=1)}
    model_variables = ET.SubElement(root, "ModelVariables")
    for vr, v in enumerate(variables):
        sv = ET.SubElement(
            model_variables,
            "ScalarVariable",
            name=v.name,
            valueReference=str(vr),
            causality=v.causality,
            variability=v.variability,
        )
        typed = ET.SubElement(sv, "Integer" if v.type == "Boolean" else v.type)  # FMI 2.0: 0/1
        if v.start is not None:
            typed.set("start", fmt_value(v.start))
        if v.name.startswith("der("):
            typed.set("derivative", str(index[v.name[4:-1]]))
    outputs = ET.SubElement(ET.SubElement(root, "ModelStructure"), "Outputs")
    for i, v in enumerate(variables, start=1):
        if v.causality == "output":
            ET.SubElement(outputs, "Unknown", index=str(i))


def pretty_xml(element: ET.Element) -> bytes:
    """``element`` as indented UTF-8 XML (whitespace of an earlier printing dropped first)."""
    for node in element.iter():
        if node.text is not None and not node.text.strip():
            node.text = None
        node.tail = None
    text = ET.tostring(element, encoding="UTF-8")
    return minidom.parseString(text).toprettyxml(indent="  ", encoding="UTF-8")


#: FMI 2.0's interface attributes under their FMI 3.0 names (None: FMI 3.0 has no such attribute)
_FMI3_ATTRIBUTES = {
    "modelIdentifier": "modelIdentifier",
    "needsExecutionTool": "needsExecutionTool",
    "canBeInstantiatedOnlyOncePerProcess": "canBeInstantiatedOnlyOncePerProcess",
    "canGetAndSetFMUstate": "canGetAndSetFMUState",
    "canSerializeFMUstate": "canSerializeFMUState",
    "providesDirectionalDerivative": "providesDirectionalDerivatives",
    "canHandleVariableCommunicationStepSize": "canHandleVariableCommunicationStepSize",
    "maxOutputDerivativeOrder": "maxOutputDerivativeOrder",
    "canNotUseMemoryManagementFunctions": None,  # FMI 3.0 has no memory callbacks
    "canInterpolateInputs": None,  # FMI 3.0 has no input derivatives
    "completedIntegratorStepNotNeeded": None,  # needsCompletedIntegratorStep below
}
_FMI3_TYPES = {"Real": "Float64", "Integer": "Int32"}


def fmi3_model_description(
    fmi2_description: bytes,
    guid: str,
    booleans: Sequence[str] = (),
    event_indicators: Sequence[str] = (),
) -> bytes:
    """The FMI 3.0 modelDescription of a native FMU from its FMI 2.0 one: the same model, log
    categories, default experiment, units and variables (name, value reference, causality,
    variability, description, unit, min, max, start), typed Float64 and Int32, the variables
    named in ``booleans`` Boolean (FMI 2.0 writes them as Integer 0/1); the independent
    variable ``time`` with the value reference after every other; the interfaces' flags under
    their FMI 3.0 names, with adjoint derivatives and no event mode; the ModelStructure by value
    reference (Output, ContinuousStateDerivative, InitialUnknown, and with Model Exchange an
    EventIndicator for each variable named in ``event_indicators``)."""
    fmi2 = ET.fromstring(fmi2_description)
    dropped = ("fmiVersion", "guid", "numberOfEventIndicators")
    attributes = {k: v for k, v in fmi2.attrib.items() if k not in dropped}
    root = ET.Element(
        "fmiModelDescription", {"fmiVersion": "3.0", **attributes, "instantiationToken": guid}
    )
    for tag in ("ModelExchange", "CoSimulation"):
        interface = fmi2.find(tag)
        if interface is None:
            continue
        flags = {_FMI3_ATTRIBUTES[k]: v for k, v in interface.attrib.items() if _FMI3_ATTRIBUTES[k]}
        flags["providesAdjointDerivatives"] = flags["providesDirectionalDerivatives"]
        if tag == "ModelExchange":
            flags["needsCompletedIntegratorStep"] = "false"
        else:
            flags["hasEventMode"] = "false"
        ET.SubElement(root, tag, flags)
    units = fmi2.find("UnitDefinitions")
    if units.find("Unit[@name='s']") is None:  # the unit of time
        ET.SubElement(ET.SubElement(units, "Unit", name="s"), "BaseUnit", s="1")
    root.append(units)
    for tag in ("LogCategories", "DefaultExperiment"):
        if fmi2.find(tag) is not None:
            root.append(fmi2.find(tag))
    variables = fmi2.find("ModelVariables").findall("ScalarVariable")
    vr_of_index = {i: sv.get("valueReference") for i, sv in enumerate(variables, start=1)}
    model_variables = ET.SubElement(root, "ModelVariables")
    ET.SubElement(
        model_variables,
        "Float64",
        name="time",
        valueReference=str(len(variables)),
        causality="independent",
        variability="continuous",
        description=TIME_DESCRIPTION,
        unit="s",
    )
    for sv in variables:
        (typed,) = list(sv)
        tag = "Boolean" if sv.get("name") in booleans else _FMI3_TYPES[typed.tag]
        element = ET.SubElement(model_variables, tag, sv.attrib)
        for key, value in typed.attrib.items():
            element.set(key, vr_of_index[int(value)] if key == "derivative" else value)
    structure = ET.SubElement(root, "ModelStructure")
    for group, tag in (
        ("Outputs", "Output"),
        ("Derivatives", "ContinuousStateDerivative"),
        ("InitialUnknowns", "InitialUnknown"),
    ):
        for unknown in fmi2.findall(f"ModelStructure/{group}/Unknown"):
            element = ET.SubElement(
                structure, tag, valueReference=vr_of_index[int(unknown.get("index"))]
            )
            if unknown.get("dependencies") is not None:
                element.set(
                    "dependencies",
                    " ".join(vr_of_index[int(i)] for i in unknown.get("dependencies").split()),
                )
            if unknown.get("dependenciesKind") is not None:
                element.set("dependenciesKind", unknown.get("dependenciesKind"))
    if fmi2.find("ModelExchange") is not None:
        vr_of_name = {sv.get("name"): sv.get("valueReference") for sv in variables}
        for name in event_indicators:
            ET.SubElement(structure, "EventIndicator", valueReference=vr_of_name[name])
    return pretty_xml(root)


def build_description(model_id: str, sources: list[str]) -> bytes:
    """FMI 3.0's ``sources/buildDescription.xml``: the C99 files to compile for ``model_id``."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    configuration = ET.SubElement(root, "BuildConfiguration", modelIdentifier=model_id)
    files = ET.SubElement(configuration, "SourceFileSet", language="C99")
    for name in sources:
        ET.SubElement(files, "SourceFile", name=name)
    return pretty_xml(root)


def guid_of(name: str, static_files, generated: dict[str, str], fmi: int) -> str:
    """A GUID (FMI 3.0: the instantiationToken) that changes whenever the sources, the interface
    or the FMI version change (and only then)."""
    digest = hashlib.sha256()
    for path in static_files:
        digest.update(path.name.encode() + path.read_bytes())
    for file_name, text in generated.items():
        digest.update(file_name.encode() + text.encode())
    version = "" if fmi == 2 else f":fmi{fmi}"
    return (
        "{"
        + str(uuid.uuid5(uuid.NAMESPACE_URL, f"nhfmu:{name}{version}:{digest.hexdigest()}"))
        + "}"
    )


__all__ = [
    "LOG_CATEGORIES",
    "build_description",
    "event_indicator_count",
    "fmi2_model_description",
    "fmi3_model_description",
    "guid_of",
    "pretty_xml",
]
