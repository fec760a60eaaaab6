"""The modelDescription.xml of each FMU, PythonFMU and native, written from its spec
(fmu/runtime/spec.py).

PythonFMU 0.7's own description (which the pair's builder still writes, and which is
replaced) has no units and no <InitialUnknowns>, so `fmpy validate` fails and importers show
bare numbers, writes start values to 16 digits (not the values the slave starts from) and
names PythonFMU as the generation tool although the binary is ours.  This one has the
layout PythonFMU writes with all of that: <UnitDefinitions> (SI base-unit exponents), a
``unit`` on every Real, exact starts, output dependencies (direct feedthrough stated,
nothing else) and <InitialUnknowns> listing every output and calculated parameter.
"""

import hashlib
import uuid
import xml.etree.ElementTree as ET

from prhts import __version__
from prhts.units import BASE_UNITS

from .runtime.spec import CALCULATED, OUTPUT, ModelSpec

# the capabilities both variants have (FMI 2.0 co-simulation)
COSIMULATION = {
    "needsExecutionTool": "false",
    "canHandleVariableCommunicationStepSize": "true",
    "canInterpolateInputs": "true",  # (first-order hold: fmi2SetRealInputDerivatives)
    "canBeInstantiatedOnlyOncePerProcess": "false",
    "canGetAndSetFMUstate": "true",
    "canSerializeFMUstate": "true",
}
# PythonFMU's categories, which fmi2SetDebugLogging of both variants takes
LOG_CATEGORIES = {
    "logStatusWarning": "Log messages with fmi2Warning status.",
    "logStatusDiscard": "Log messages with fmi2Discard status.",
    "logStatusError": "Log messages with fmi2Error status.",
    "logStatusFatal": "Log messages with fmi2Fatal status.",
    "logAll": "Log all messages.",
}


def tree(
    spec: ModelSpec,
    identifier: str,
    generation_tool: str,
    description: str,
    guid: str = "",
    source_files: tuple = (),
    descriptions: dict | None = None,
) -> ET.Element:
    """The model description of ``spec``'s variables as FMU ``identifier``;
    ``source_files`` listed under <SourceFiles>, ``descriptions`` (variable name -> text)
    in place of the spec's."""
    descriptions = descriptions or {}
    root = ET.Element(
        "fmiModelDescription",
        {
            "fmiVersion": "2.0",
            "modelName": identifier,
            "guid": guid,
            "generationTool": generation_tool,
            "variableNamingConvention": "structured",
            "description": description,
            "author": "prhts developers",
            "license": "MIT",
            "version": __version__,
        },
    )
    options = {**COSIMULATION, "modelIdentifier": identifier}
    cs = ET.SubElement(
        root, "CoSimulation", {**options, "canNotUseMemoryManagementFunctions": "true"}
    )
    if source_files:
        files = ET.SubElement(cs, "SourceFiles")
        for name in source_files:
            ET.SubElement(files, "File", name=name)

    units = sorted({v.unit for v in spec.variables if v.unit is not None})
    unknown = [u for u in units if u not in BASE_UNITS]
    if unknown:
        raise ValueError(f"no base-unit definition for {unknown}")
    unit_defs = ET.SubElement(root, "UnitDefinitions")
    for u in units:
        unit = ET.SubElement(unit_defs, "Unit", name=u)
        ET.SubElement(unit, "BaseUnit", {k: str(v) for k, v in BASE_UNITS[u].items()})
    categories = ET.SubElement(root, "LogCategories")
    for name, text in LOG_CATEGORIES.items():
        ET.SubElement(categories, "Category", name=name, description=text)
    start, stop, step = spec.default_experiment
    ET.SubElement(
        root,
        "DefaultExperiment",
        startTime=str(start),
        stopTime=str(stop),
        stepSize=str(step),
    )

    variables = ET.SubElement(root, "ModelVariables")
    for vr, v in enumerate(spec.variables):
        text = descriptions.get(v.name, v.description)
        if not text:
            raise ValueError(f"variable {v.name} has no description")
        attributes = {
            "name": v.name,
            "valueReference": str(vr),
            "description": text,
            "causality": v.causality,
            "variability": v.variability,
        }
        if v.role in (OUTPUT, CALCULATED):
            attributes["initial"] = "calculated"
        sv = ET.SubElement(variables, "ScalarVariable", attributes)
        value = {}
        if v.start is not None:  # exact: the value the FMU starts from
            value["start"] = {"Real": repr(float(v.start)), "Boolean": str(v.start).lower()}.get(
                v.type, str(v.start)
            )
        if v.type == "Real":
            if v.unit is None:
                raise ValueError(f"variable {v.name} has no unit")
            value["unit"] = v.unit
        ET.SubElement(sv, v.type, value)

    structure = ET.SubElement(root, "ModelStructure")
    index = {v.name: i for i, v in enumerate(spec.variables, start=1)}  # (1-based)
    outputs = [v for v in spec.variables if v.role == OUTPUT]
    if outputs:
        node = ET.SubElement(structure, "Outputs")
        for v in outputs:
            deps = " ".join(str(index[n]) for n in v.depends_on)
            ET.SubElement(node, "Unknown", index=str(index[v.name]), dependencies=deps)
    unknowns = [v for v in spec.variables if v.role in (OUTPUT, CALCULATED)]
    if unknowns:
        node = ET.SubElement(structure, "InitialUnknowns")
        for v in unknowns:
            ET.SubElement(node, "Unknown", index=str(index[v.name]))
    ET.indent(root, space="  ")
    return root


def content_guid(root: ET.Element, content: dict) -> str:
    """A GUID from ``root`` (written without one) and the FMU's other entries (name ->
    bytes): the same build gives the same GUID, any change of model, parameters or
    binaries another."""
    digest = hashlib.sha256(ET.tostring(root, encoding="UTF-8"))
    for name, data in content.items():
        digest.update(name.encode() + b"\0" + data + b"\0")
    return "{" + str(uuid.UUID(bytes=digest.digest()[:16], version=5)) + "}"


def to_bytes(root: ET.Element) -> bytes:
    """The file's bytes (UTF-8, with the XML declaration)."""
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)
