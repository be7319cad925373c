"""The closed loop as a system: the column FMU and the controller FMU composed for exchange
(issue 13).

* ``build_ssp``: an SSP 1.0 archive (System Structure and Parameterization) holding the column FMU
  (the native one by default, the pythonfmu one on request), the controller FMU of
  ``nhfmu.fmu.native.builder``, the connections name to name (each column state output the
  controller reads, each controller output to the column input of the same name) and the parameter
  set ``closed_loop`` with the case the column is run at (the load, the damping, every physical
  parameter, the start at that case's equilibrium, its tolerance) and the controller's switch-on
  time. The set is one SSV file per component (``resources/column.ssv``,
  ``resources/controller.ssv``, bare variable names) bound on its component: the binding every
  importer reads (libcosim and ecos read bindings on components only; fmpy's reader reads both).
* ``build_container``: the same closed loop as one FMI 2.0 co-simulation FMU through
  ``fmpy.container_fmu``, with what fmpy 0.3.32's writer gets wrong mended in our code: it types
  FMI 2 connections ``Real`` where its runtime expects ``Float64``, and it writes no
  ModelStructure (we give the container's outputs and initial unknowns).
* ``simulate_system`` runs the SSP with ``fmpy.ssp.simulate_ssp`` and its own parameter set
  (``parameter_set``: every binding of the archive under its hierarchical names);
  ``master_loop`` runs the two FMUs in a plain fmpy loop (``nhfmu.fmu.hosting.host.FmuInstance``).

Every master here is a Jacobi scheme as fmpy's SSP master is: each step all FMUs step, then every
connection passes the values after the step. The controller's output therefore reaches the column
one communication step after the state it was computed from (``LQRDesign.sampled_poles(h, 1)``).
fmpy's SSP master starts every connection at 0 and the container passes the values at
initialization, so the two differ in what the controller sends over the first step; with the
controller switched on after it (``t_on`` > h) they are the same loop, step for step.
"""

from __future__ import annotations

import json
import tempfile
import uuid
import zipfile
from decimal import Decimal
from pathlib import Path
from xml.dom import minidom
from xml.etree import ElementTree as ET

import numpy as np

from ...analysis.equilibria import equilibrium
from ...physics.parameters import Parameters
from ..atomic import archive, reproducible_description, with_contents_guid
from ..model_description import UNIT_EXPONENTS
from .host import FmuInstance, model_description

SSD = "http://ssp-standard.org/SSP1/SystemStructureDescription"
SSC = "http://ssp-standard.org/SSP1/SystemStructureCommon"
SSV = "http://ssp-standard.org/SSP1/SystemStructureParameterValues"
#: OMSimulator's namespace of its vendor annotation (its schema/oms.xsd)
OMS = "https://raw.githubusercontent.com/OpenModelica/OMSimulator/master/schema/oms.xsd"
#: OMSimulator's fixed-step master of a weakly coupled (co-simulation) system, its default
#: tolerance (of the algebraic loops it solves)
OMS_MASTER, OMS_TOLERANCE = "oms-ma", 1e-4
#: the name of the parameter set in every SSV file (ecos applies a set by this name: ``init``)
PARAMETER_SET = "closed_loop"
COLUMN, CONTROLLER = "column", "controller"
GENERATION_TOOL = "nhfmu.fmu.hosting.system"
#: the column's tolerance in the loop: a closed loop decays over decades, which the FMU's default
#: (rtol 1e-8, atol 1e-10) would blur below |x| ~ 1e-7
RTOL = 1e-10


def _q(namespace: str, tag: str) -> str:
    return f"{{{namespace}}}{tag}"


def _variables(fmu) -> dict:
    return {v.name: v for v in model_description(fmu).modelVariables}


def loop_signals(controller_fmu) -> tuple[list[str], list[str]]:
    """(the column outputs the controller reads, the column inputs it drives): the controller's
    inputs and outputs, which carry the column's names."""
    variables = _variables(controller_fmu).values()
    return (
        [v.name for v in variables if v.causality == "input"],
        # the column inputs it drives (not its constant closed_loop_growth_rate)
        [v.name for v in variables if v.causality == "output" and v.variability != "constant"],
    )


def connections(controller_fmu) -> list[tuple[str, str, str, str]]:
    """(start element, connector, end element, connector), name to name: the controller's outputs
    to the column first, then the column's states to the controller (the order a container updates
    them in: each reads the values after the step, a Jacobi scheme as fmpy's SSP master)."""
    reads, drives = loop_signals(controller_fmu)
    return [(CONTROLLER, u, COLUMN, u) for u in drives] + [
        (COLUMN, x, CONTROLLER, x) for x in reads
    ]


def run_parameters(
    params: Parameters, t_on: float = 0.0, rtol: float = RTOL
) -> dict[str, float | int]:
    """The parameter set of the closed loop, {element.variable: value}: every physical parameter
    of the case the column is run at (the load and the damping among them; choices as their FMU
    codes), its start at that case's equilibrium (theta_start, X_start; omega_start keeps the
    FMU's default disturbance), its integrator's tolerance and the controller's switch-on
    time."""
    eq = equilibrium(params)
    values = {f"{COLUMN}.{k}": v for k, v in params.coded().items() if k != "N"}
    values.update(
        {f"{COLUMN}.theta_start[{i}]": float(eq.q[i - 1]) for i in range(1, params.N + 1)}
    )
    values[f"{COLUMN}.X_start"] = float(eq.q[params.N])
    values[f"{COLUMN}.rtol"] = float(rtol)
    values[f"{CONTROLLER}.t_on"] = float(t_on)
    return values


def _typed(parent, namespace: str, value, unit: str | None = None):
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return ET.SubElement(parent, _q(namespace, "Integer"), value=str(int(value)))
    element = ET.SubElement(parent, _q(namespace, "Real"), value=repr(float(value)))
    if unit:
        element.set("unit", unit)
    return element


def _units_element(parent, namespace_units: str, units) -> None:
    container = ET.SubElement(parent, _q(namespace_units, "Units"))
    for name in units:
        unit = ET.SubElement(container, _q(SSC, "Unit"), name=name)
        ET.SubElement(
            unit, _q(SSC, "BaseUnit"), {k: str(e) for k, e in UNIT_EXPONENTS[name].items()}
        )


def parameter_source(element: str) -> str:
    """The archive path of the SSV file bound on ``element``."""
    return f"resources/{element}.ssv"


def parameter_set_xml(values: dict, units: dict[str, str]) -> bytes:
    """The SSV file of ``values`` ({variable: value}; ``units`` of the Real ones)."""
    ET.register_namespace("ssv", SSV)
    ET.register_namespace("ssc", SSC)
    root = ET.Element(_q(SSV, "ParameterSet"), version="1.0", name=PARAMETER_SET)
    parameters = ET.SubElement(root, _q(SSV, "Parameters"))
    used = []
    for name, value in values.items():
        parameter = ET.SubElement(parameters, _q(SSV, "Parameter"), name=name)
        unit = units.get(name)
        if unit and unit != "1" and not isinstance(value, int):
            used.append(unit)
        _typed(parameter, SSV, value, unit if unit != "1" else None)
    _units_element(root, SSV, dict.fromkeys(used))
    return _pretty(root)


def _pretty(root) -> bytes:
    return minidom.parseString(ET.tostring(root, encoding="UTF-8")).toprettyxml(
        indent="  ", encoding="UTF-8"
    )


def _decimal(x: float) -> str:
    """``x`` as an xs:decimal (no exponent): the shortest digits that read back as ``x``."""
    return format(Decimal(repr(float(x))), "f")


def openmodelica_annotation(parent, step: float) -> None:
    """The vendor annotation OMSimulator's own importer (``oms_importFile``, OMEdit's *Open
    Composite Model*) needs on a system: it takes the system's type only from an
    ``oms:SimulationInformation`` there (Model::getSystemType; without it the system is added as
    no type and the import fails), read by the elements' qualified names exactly as written
    (``ssd:Annotations`` / ``ssc:Annotation type="org.openmodelica"`` / ``oms:Annotations``); a
    ``oms:FixedStepMaster`` makes it a weakly coupled system (co-simulation FMUs) stepped at
    ``step`` by its master ``oms-ma`` (SystemWC::importFromSSD_SimulationInformation), with the
    attributes its schema requires. SSP 1.0 allows any content in an ssc:Annotation."""
    annotations = ET.SubElement(parent, _q(SSD, "Annotations"))
    annotation = ET.SubElement(annotations, _q(SSC, "Annotation"), type="org.openmodelica")
    information = ET.SubElement(
        ET.SubElement(annotation, _q(OMS, "Annotations")), _q(OMS, "SimulationInformation")
    )
    ET.SubElement(
        information,
        _q(OMS, "FixedStepMaster"),
        description=OMS_MASTER,
        stepSize=_decimal(step),
        relativeTolerance=_decimal(OMS_TOLERANCE),
    )


def system_description_xml(
    column_fmu, controller_fmu, name: str, stop_time: float, step: float = 0.01
) -> bytes:
    """SystemStructure.ssd: the two components with the connectors that the connections use, and
    OMSimulator's annotation of the system (its master's step ``step``)."""
    ET.register_namespace("ssd", SSD)
    ET.register_namespace("ssc", SSC)
    ET.register_namespace("oms", OMS)
    root = ET.Element(
        _q(SSD, "SystemStructureDescription"),
        version="1.0",
        name=name,
        generationTool=GENERATION_TOOL,
    )
    system = ET.SubElement(
        root,
        _q(SSD, "System"),
        name="closed_loop",
        description="the non-holonomic column under the LQR state feedback",
    )
    elements = ET.SubElement(system, _q(SSD, "Elements"))
    links = connections(controller_fmu)
    used = []
    for element, fmu in ((COLUMN, column_fmu), (CONTROLLER, controller_fmu)):
        variables = _variables(fmu)
        component = ET.SubElement(
            elements,
            _q(SSD, "Component"),
            name=element,
            source=f"resources/{Path(fmu).name}",
            type="application/x-fmu-sharedlibrary",
        )
        connectors = ET.SubElement(component, _q(SSD, "Connectors"))
        for connector in _connectors(variables, element, links):
            v = variables[connector]
            node = ET.SubElement(connectors, _q(SSD, "Connector"), name=connector, kind=v.causality)
            if _SSC_TYPES[v.type] != "Real":  # the column's stability flags
                ET.SubElement(node, _q(SSC, _SSC_TYPES[v.type]))
                continue
            ET.SubElement(node, _q(SSC, "Real"), unit=v.unit)
            used.append(v.unit)
        bindings = ET.SubElement(component, _q(SSD, "ParameterBindings"))
        ET.SubElement(bindings, _q(SSD, "ParameterBinding"), source=parameter_source(element))
    wires = ET.SubElement(system, _q(SSD, "Connections"))
    for start, start_connector, end, end_connector in links:
        ET.SubElement(
            wires,
            _q(SSD, "Connection"),
            startElement=start,
            startConnector=start_connector,
            endElement=end,
            endConnector=end_connector,
        )
    openmodelica_annotation(system, step)
    _units_element(root, SSD, dict.fromkeys(used))
    ET.SubElement(root, _q(SSD, "DefaultExperiment"), startTime="0.0", stopTime=repr(stop_time))
    return _pretty(root)


#: a connector's SSP type from its variable's type (FMI 2.0 or 3.0)
_SSC_TYPES = {
    "Real": "Real",
    "Float64": "Real",
    "Integer": "Integer",
    "Int32": "Integer",
    "Boolean": "Boolean",
}


def _connectors(variables: dict, element: str, links) -> list[str]:
    """The connectors of ``element``: every output (an SSP master records its connectors: fmpy's
    records nothing else) and the inputs the connections drive, in value-reference order."""
    driven = {c for _, _, e, c in links if e == element}
    names = [n for n, v in variables.items() if v.causality == "output" or n in driven]
    return sorted(names, key=lambda n: variables[n].valueReference)


def _split(values: dict) -> dict[str, dict]:
    """{element.variable: value} as {element: {variable: value}}."""
    out: dict[str, dict] = {}
    for name, value in values.items():
        element, variable = name.split(".", 1)
        out.setdefault(element, {})[variable] = value
    return out


def build_ssp(
    column_fmu,
    controller_fmu,
    params: Parameters,
    out: str | Path = "closed_loop.ssp",
    t_on: float = 0.0,
    stop_time: float = 60.0,
    rtol: float = RTOL,
    step: float = 0.01,
) -> Path:
    """The SSP archive ``out`` of the closed loop: the two FMUs, the connections, the parameter set
    of the case ``params`` the column is run at (see ``run_parameters``), one SSV file per
    component bound on it; ``step``: the communication step OMSimulator's annotation gives its
    master (the other importers take theirs from the caller)."""
    out = Path(out).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    fmus = {COLUMN: column_fmu, CONTROLLER: controller_fmu}
    name = f"ClosedLoop_N{params.N}"
    with archive(out) as ssp:
        ssp.writestr(
            "SystemStructure.ssd",
            system_description_xml(column_fmu, controller_fmu, name, stop_time, step),
        )
        for element, values in _split(run_parameters(params, t_on, rtol)).items():
            variables = _variables(fmus[element])
            units = {k: variables[k].unit for k in values}
            ssp.writestr(parameter_source(element), parameter_set_xml(values, units))
        for fmu in fmus.values():
            ssp.write(fmu, f"resources/{Path(fmu).name}")
    return out


def parameter_set(ssp, overrides: dict | None = None):
    """The parameter set the SSP binds, as one fmpy ``ParameterSet`` of hierarchical names
    (``fmpy.ssp.simulate_ssp`` applies only the one it is given): every binding fmpy's reader
    finds, on the system and on its components, with the SSP 1.0 name rules (the binding's
    ``prefix`` prepended, then the element's name and a dot for a component), ``overrides``
    {element.variable: value} added or replaced."""
    from fmpy.ssp.ssd import Parameter, ParameterSet, read_ssd

    system = read_ssd(str(ssp)).system
    bound = ParameterSet(name=PARAMETER_SET)
    for element, path in [(system, "")] + [(e, e.name + ".") for e in system.elements]:
        for binding in element.parameterBindings:
            for values in binding.parameterValues:
                for p in values.parameters:
                    name = path + (binding.prefix or "") + p.name
                    bound.parameters.append(Parameter(name=name, type=p.type, value=p.value))
    for name, value in (overrides or {}).items():
        bound.parameters = [p for p in bound.parameters if p.name != name]
        kind = "Integer" if isinstance(value, int) else "Real"
        bound.parameters.append(Parameter(name=name, type=kind, value=str(value)))
    return bound


def simulate_system(ssp, stop_time: float, step: float, overrides: dict | None = None):
    """Run the SSP with ``fmpy.ssp.simulate_ssp`` and its parameter set (``overrides`` on top).
    Its rows are the values after each step, stamped with the step's start time: the row of time
    t_k holds the values at t_k + h."""
    from fmpy.ssp.simulation import simulate_ssp

    return simulate_ssp(
        str(ssp),
        stop_time=stop_time,
        step_size=step,
        parameter_set=parameter_set(ssp, overrides),
    )


def master_loop(
    column_fmu, controller_fmu, values: dict, stop_time: float, step: float
) -> dict[str, np.ndarray]:
    """The closed loop in a plain fmpy master over the two FMUs (``FmuInstance``), the scheme of
    fmpy's SSP master: connections start at 0, every step both FMUs step with the inputs of the
    connections, then the connections take the outputs after the step. ``values``:
    {element.variable: value}, set before initialization. Returns {"time": t_k + h, name: the
    value of each connected signal after the step at t_k} (the column's signals by name)."""
    links = connections(controller_fmu)
    instances = {
        COLUMN: FmuInstance(column_fmu, name=COLUMN),
        CONTROLLER: FmuInstance(controller_fmu, name=CONTROLLER),
    }
    try:
        for element, instance in instances.items():
            start = {
                k.split(".", 1)[1]: v for k, v in values.items() if k.startswith(element + ".")
            }
            instance.initialize(start)
        wire = {(end, end_connector): 0.0 for _, _, end, end_connector in links}
        n = int(round(stop_time / step))
        rows = {(start, c): np.empty(n) for start, c, _, _ in links}
        for k in range(n):
            for element, instance in instances.items():  # the column first, as in the SSD
                inputs = {c: v for (e, c), v in wire.items() if e == element}
                instance.set(inputs)
                instance.step(step)
            for start, start_connector, end, end_connector in links:
                value = instances[start].get([start_connector])[0]
                rows[start, start_connector][k] = value
                wire[end, end_connector] = value
        result = {"time": (np.arange(n) + 1) * step}
        result.update({c: v for (_, c), v in rows.items()})
        return result
    finally:
        for instance in instances.values():
            instance.close()


# --- the container FMU --------------------------------------------------------------------------
def build_container(
    column_fmu,
    controller_fmu,
    params: Parameters,
    out: str | Path,
    step: float = 0.01,
    t_on: float = 0.0,
    stop_time: float = 60.0,
    rtol: float = RTOL,
) -> Path:
    """``out``: the closed loop as one FMI 2.0 co-simulation FMU (fmpy's container, fixed step
    ``step``). Its parameters are those of the parameter set (``run_parameters``) and the
    controller's gains, equilibrium and switch-on time, named element.variable; its outputs the
    signals of the loop, named the same way."""
    from fmpy.container_fmu.cli import create_container_fmu
    from fmpy.container_fmu.config import Component, Configuration, Connection
    from fmpy.model_description import (
        BaseUnit,
        CoSimulation,
        DefaultExperiment,
        ModelDescription,
        ModelVariable,
        Unit,
        Unknown,
    )

    out = Path(out).resolve()
    out.parent.mkdir(parents=True, exist_ok=True)
    fmus = {COLUMN: Path(column_fmu), CONTROLLER: Path(controller_fmu)}
    variables = {element: _variables(fmu) for element, fmu in fmus.items()}
    components = {
        element: Component(name=element, filename=fmu, modelDescription=model_description(fmu))
        for element, fmu in fmus.items()
    }
    start_values = run_parameters(params, t_on, rtol)
    controller_parameters = [
        f"{CONTROLLER}.{v.name}"
        for v in variables[CONTROLLER].values()
        if v.causality == "parameter" and f"{CONTROLLER}.{v.name}" not in start_values
    ]
    links = connections(controller_fmu)
    exposed_outputs = [f"{start}.{connector}" for start, connector, _, _ in links]
    mappings, container_variables, outputs = {}, [], []
    time = ModelVariable(
        name="time", type="Real", causality="independent", variability="continuous"
    )
    for name in list(start_values) + controller_parameters + exposed_outputs:
        element, variable_name = name.split(".", 1)
        inner = variables[element][variable_name]
        variable = ModelVariable(
            name=name,
            type=inner.type,
            causality=inner.causality,
            variability=inner.variability,
            description=inner.description,
            unit=inner.unit,
        )
        if inner.causality == "parameter":
            value = start_values.get(name, inner.start)
            variable.start = str(int(value)) if inner.type == "Integer" else repr(float(value))
        else:
            outputs.append(variable)
        container_variables.append(variable)
        mappings[variable] = [(components[element], inner)]
    units = dict.fromkeys(v.unit for v in container_variables if v.unit)
    description = ModelDescription(
        fmiVersion="2.0",
        modelName=out.stem,
        instantiationToken="{" + str(uuid.uuid4()) + "}",
        description=(
            f"the non-holonomic column ({Path(column_fmu).stem}) under the LQR state feedback "
            f"({Path(controller_fmu).stem}), connected name to name: fmpy's container FMU, "
            f"{step:g} s fixed steps (a communication step is a whole multiple of them)"
        ),
        generationTool=f"{GENERATION_TOOL} (fmpy.container_fmu)",
        variableNamingConvention="structured",
        unitDefinitions=[Unit(name=u, baseUnit=BaseUnit(**UNIT_EXPONENTS[u])) for u in units],
        defaultExperiment=DefaultExperiment(
            startTime="0.0", stopTime=repr(stop_time), stepSize=repr(step)
        ),
        coSimulation=CoSimulation(modelIdentifier="container_fmu", fixedInternalStepSize=step),
        modelVariables=[time] + container_variables,
        # the ModelStructure fmpy leaves empty: the container has no inputs, so its outputs
        # depend on none
        outputs=[Unknown(variable=v, dependencies=[]) for v in outputs],
        initialUnknowns=[Unknown(variable=v) for v in outputs],
    )
    configuration = Configuration(
        parallelDoStep=False,
        modelDescription=description,
        components=[components[COLUMN], components[CONTROLLER]],
        connections=[
            Connection(
                components[start],
                [variables[start][start_connector]],
                components[end],
                [variables[end][end_connector]],
            )
            for start, start_connector, end, end_connector in links
        ],
        variableMappings=mappings,
    )
    with tempfile.TemporaryDirectory(prefix="nhfmu_container_") as tmp:
        unzipped = Path(tmp) / "unzipped"
        unzipped.mkdir()  # fmpy empties it first
        create_container_fmu(configuration, unzipped, Path(tmp) / "container.fmu")
        _mend_container(Path(tmp) / "container.fmu", out)
    return out


#: what the container's runtime (fmpy 0.3.32's) can do, declared: a doStep takes
#: communicationStepSize / fixedStepSize of its fixed steps and refuses a step that is not a whole
#: multiple of it with fmi2Error, so it cannot handle a variable communication step size (FMI
#: 2.0: any step, not a constant one); its fmi2GetFMUstate and fmi2GetDirectionalDerivative
#: return fmi2Error ("not implemented")
CONTAINER_CAPABILITIES = {
    "canHandleVariableCommunicationStepSize": "false",
    "canInterpolateInputs": "false",
    "maxOutputDerivativeOrder": "0",
    "canGetAndSetFMUstate": "false",
    "canSerializeFMUstate": "false",
    "providesDirectionalDerivative": "false",
}


def _mend_container(built: Path, out: Path) -> None:
    """Copy the container ``built`` to ``out`` with its FMI 2 connections typed Float64 (what the
    runtime reads; fmpy's writer says Real) and its capabilities declared in words
    (``CONTAINER_CAPABILITIES``; fmpy's writer leaves them to FMI's defaults); reproducibly:
    the GUID of the contents for fmpy's random one, without the stray ``Container.zip`` (the
    first bytes of the archive itself, which fmpy's writer packs into it)."""
    members = {}
    with zipfile.ZipFile(built) as source:
        for item in source.infolist():
            if item.filename == "Container.zip":
                continue
            data = source.read(item.filename)
            if item.filename == "modelDescription.xml":
                root = ET.fromstring(data)
                root.find("CoSimulation").attrib.update(CONTAINER_CAPABILITIES)
                guid = root.get("guid")
                data = reproducible_description(
                    ET.tostring(root, encoding="UTF-8", xml_declaration=True)
                )
            elif item.filename == "resources/container.json":
                config = json.loads(data)
                for connection in config["connections"]:
                    if connection["variableType"] == "Real":
                        connection["variableType"] = "Float64"
                data = json.dumps(config, indent=2).encode()
            members[item.filename] = data
    with archive(out) as dest:
        for name, data in with_contents_guid(members, guid, "container").items():
            dest.writestr(name, data)


__all__ = [
    "build_container",
    "build_ssp",
    "connections",
    "loop_signals",
    "master_loop",
    "parameter_set",
    "run_parameters",
    "simulate_system",
]
