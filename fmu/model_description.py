"""Complete the modelDescription.xml that PythonFMU writes.

PythonFMU 0.7 writes no units and no <InitialUnknowns>, so `fmpy validate` fails and
importers show bare numbers, and it names itself as the generation tool although the
binary is ours (bug reports would go to the wrong project).  This sets generationTool
and adds <UnitDefinitions> (SI base-unit exponents),
a ``unit`` on every Real, output dependencies (direct feedthrough stated, nothing else)
and <InitialUnknowns> listing every output and calculated parameter.
"""

import hashlib
import uuid
import xml.etree.ElementTree as ET

import pythonfmu

from prhts import __version__
from prhts.units import BASE_UNITS

# the binary and the bundle are ours; PythonFMU provides the slave API the model code uses
GENERATION_TOOL = f"prhts {__version__} (slave API: PythonFMU {pythonfmu.__version__})"


def complete(
    xml: bytes,
    units: dict,
    feedthrough: dict,
    content: dict | None = None,
    starts: dict | None = None,
) -> bytes:
    """Return the completed XML.

    ``units`` maps variable name -> unit name (every Real must have one);
    ``starts`` maps a Real variable's name -> its exact start value (PythonFMU writes 16
    significant digits, which is not the value the slave starts from);
    ``feedthrough`` maps output name -> names of the inputs it depends on directly;
    ``content`` (the FMU's other entries, name -> bytes), if given, fixes the GUID: a hash
    of this XML without GUID and date and of every entry, and no generation date, so the
    same build gives the same GUID, any change of model, parameters or binaries another.
    """
    root = ET.fromstring(xml)
    root.set("generationTool", GENERATION_TOOL)
    variables = root.find("ModelVariables")
    index = {}  # name -> 1-based index
    for i, sv in enumerate(variables.findall("ScalarVariable"), start=1):
        name = sv.get("name")
        index[name] = i
        if not sv.get("description"):
            raise ValueError(f"variable {name} has no description")
        real = sv.find("Real")
        if real is not None:
            if name not in units:
                raise ValueError(f"variable {name} has no unit")
            real.set("unit", units[name])
            if starts is not None and name in starts and real.get("start") is not None:
                real.set("start", repr(float(starts[name])))

    used = sorted({u for u in units.values()})
    unknown = [u for u in used if u not in BASE_UNITS]
    if unknown:
        raise ValueError(f"no base-unit definition for {unknown}")
    unit_defs = ET.Element("UnitDefinitions")
    for u in used:
        unit = ET.SubElement(unit_defs, "Unit", name=u)
        ET.SubElement(unit, "BaseUnit", {k: str(v) for k, v in BASE_UNITS[u].items()})
    position = list(root).index(root.find("CoSimulation")) + 1
    root.insert(position, unit_defs)

    structure = root.find("ModelStructure")
    for child in list(structure):
        structure.remove(child)
    svs = variables.findall("ScalarVariable")
    outputs = [sv for sv in svs if sv.get("causality") == "output"]
    calculated = [sv for sv in svs if sv.get("causality") == "calculatedParameter"]
    if outputs:
        node = ET.SubElement(structure, "Outputs")
        for sv in outputs:
            deps = " ".join(str(index[n]) for n in feedthrough.get(sv.get("name"), ()))
            ET.SubElement(node, "Unknown", index=str(index[sv.get("name")]), dependencies=deps)
    if outputs or calculated:
        node = ET.SubElement(structure, "InitialUnknowns")
        for sv in sorted(outputs + calculated, key=lambda s: index[s.get("name")]):
            ET.SubElement(node, "Unknown", index=str(index[sv.get("name")]))
    ET.indent(root, space="  ")  # (PythonFMU's own indentation replaced, not doubled)
    if content is not None:
        root.set("guid", "")
        root.attrib.pop("generationDateAndTime", None)
        digest = hashlib.sha256(ET.tostring(root, encoding="UTF-8"))
        for name, data in content.items():
            digest.update(name.encode() + b"\0" + data + b"\0")
        root.set("guid", "{" + str(uuid.UUID(bytes=digest.digest()[:16], version=5)) + "}")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)
