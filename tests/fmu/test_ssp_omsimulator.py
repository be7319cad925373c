"""The SSP of the closed loop as OMSimulator's own importer reads it (issue 25). OMSimulator cannot
be installed here (its package's sdist downloads prebuilt binaries while it builds), so this
reads the archive the way its sources do (OpenModelica/OMSimulator, src/OMSimulatorLib:
Model::importFromSnapshot, Model::getSystemType and getSystemTypeHelper,
SystemWC::importFromSSD_SimulationInformation and setSolverMethod, System::importFromSnapshot's
choice of component; pugixml matches the elements by their qualified names as written, prefix
and all): the system gets a type (without one, ``[NewSystem] internal error``, ``Unable to add
System``), a fixed-step master and its step; the archive still validates against the SSP 1.0
schemas (fmpy's reader). That fmpy, libcosim and ecos still run it: test_ssp_importers."""

from __future__ import annotations

import zipfile
from xml.dom import minidom

import pytest
from fmpy.ssp.ssd import read_ssd

from nhfmu.fmu.hosting.host import model_description
from nhfmu.fmu.hosting.system import build_ssp

STEP = 0.005
#: what Model::importFromSnapshot accepts at the top of a SystemStructure.ssd ("wrong xml schema
#: detected" for anything else)
TOP_LEVEL = {"ssd:System", "ssd:Units", "ssd:Enumerations", "ssd:DefaultExperiment"}
#: SystemWC::setSolverMethod's masters
WC_MASTERS = {"oms-ma", "oms-mav", "oms-mav2"}


def _elements(node, name=None):
    return [
        c
        for c in node.childNodes
        if c.nodeType == c.ELEMENT_NODE and (name is None or c.tagName == name)
    ]


def _child(node, name):
    found = _elements(node, name)
    return found[0] if found else None


def omsimulator_system(ssd_text: bytes) -> dict:
    """What OMSimulator's importer makes of the (single) root system: its type ("wc", "sc" or
    None: the import fails), and of a weakly coupled one the master and its step."""
    root = minidom.parseString(ssd_text).documentElement
    assert (
        root.tagName == "ssd:SystemStructureDescription" and root.getAttribute("version") == "1.0"
    )
    assert {c.tagName for c in _elements(root)} <= TOP_LEVEL
    (system,) = _elements(root, "ssd:System")
    information = None
    for vendor in _elements(system, "ssd:Annotations"):
        annotation = _child(vendor, "ssc:Annotation")
        if annotation is None or annotation.getAttribute("type") != "org.openmodelica":
            continue
        oms = _child(annotation, "oms:Annotations") or annotation
        information = _child(oms, "oms:SimulationInformation") or information
    if information is None:
        return {"type": None}
    solver = _child(information, "oms:VariableStepSolver") or _child(
        information, "oms:FixedStepSolver"
    )
    if solver is not None and solver.getAttribute("description"):
        return {"type": "sc"}
    master = _child(information, "oms:FixedStepMaster")
    if master is None:
        return {"type": "wc", "master": None}
    return {
        "type": "wc",
        "master": master.getAttribute("description"),
        # pugixml's as_double: strtod of the text, 0 when missing
        "step": float(master.getAttribute("stepSize") or 0),
        "tolerance": float(master.getAttribute("relativeTolerance") or 0),
        "components": [
            (c.getAttribute("type"), c.getAttribute("source"))
            for c in _elements(_child(system, "ssd:Elements"), "ssd:Component")
        ],
    }


@pytest.fixture(scope="module")
def ssp(loop_components, tmp_path_factory):
    design, column, controller = loop_components
    return build_ssp(
        column, controller, design.params, tmp_path_factory.mktemp("oms") / "loop.ssp", step=STEP
    )


def test_omsimulator_reads_a_weakly_coupled_system_with_its_fixed_step_master(ssp):
    with zipfile.ZipFile(ssp) as z:
        text = z.read("SystemStructure.ssd")
        names = set(z.namelist())
        read = omsimulator_system(text)
        fmi_versions = {
            source: model_description(z.extract(source, ssp.parent / "x")).fmiVersion
            for _, source in read["components"]
        }
    assert read["type"] == "wc" and read["master"] in WC_MASTERS
    assert read["step"] == STEP and 0 < read["tolerance"] < 1e-2
    # a weakly coupled system takes FMI 2.0 or 3.0 co-simulation FMUs of this MIME type
    for mime, source in read["components"]:
        assert mime == "application/x-fmu-sharedlibrary" and source in names
    assert set(fmi_versions.values()) == {"2.0"}
    # xs:decimal attributes (its schema/oms.xsd): no exponent
    assert b'stepSize="0.005"' in text and b'relativeTolerance="0.0001"' in text
    read_ssd(str(ssp), validate=True)  # still SSP 1.0 (fmpy's copy of the schemas)


def test_without_the_annotation_omsimulator_finds_no_system_type(ssp):
    """The reader above fails the SSP as OMSimulator failed it before (the check can fail)."""
    with zipfile.ZipFile(ssp) as z:
        text = z.read("SystemStructure.ssd").decode()
    start = text.index("<ssd:Annotations>")
    bare = text[:start] + text[text.index("</ssd:Annotations>") + len("</ssd:Annotations>") :]
    assert omsimulator_system(bare.encode()) == {"type": None}
