"""SSP 1.0 system files: write and read the coupled system as data.

A system is its components (FMUs with parameter values), the connections between their
variables, and power bonds: pairs of port-work outputs, one on each side of a bond,
whose sum is the energy the coupling created (kept in an SSD annotation, since SSP has
no notion of a bond).  FMPy's SSD reader validates what we write against the SSP
schema (tests/test_ssp.py).
"""

import shutil
import tempfile
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from fmu.reproducible import write_zip
from prhts.units import BASE_UNITS

from ..errors import CoSimulationError

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "prhts": "https://github.com/prhts/prhts/ssp",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}
BOND_ANNOTATION = "org.prhts.powerbonds"
# the default experiment's fixed step, as libcosim's SSP loader reads it (without one, and
# without a step handed to the loader, libcosim has no algorithm and crashes)
OSP_ANNOTATION = "com.opensimulationplatform"
for _prefix, _uri in NS.items():
    ET.register_namespace(_prefix, _uri)


def _q(tag: str) -> str:
    prefix, name = tag.split(":")
    return f"{{{NS[prefix]}}}{name}"


@dataclass
class Component:
    name: str
    source: str  # path of the FMU inside the SSP (or on disk once read)
    parameters: dict = field(default_factory=dict)  # name -> float | int
    connectors: dict = field(default_factory=dict)  # name -> (kind, unit)


@dataclass(frozen=True)
class Connection:
    start_element: str
    start_connector: str
    end_element: str
    end_connector: str

    def __str__(self) -> str:
        return f"{self.start_element}.{self.start_connector} -> {self.end_element}.{self.end_connector}"


@dataclass(frozen=True)
class Bond:
    """A power bond: the port-work outputs on its two sides (element, variable)."""

    name: str
    side_a: tuple
    side_b: tuple


@dataclass
class SystemDescription:
    name: str
    components: dict  # name -> Component
    connections: list
    bonds: list = field(default_factory=list)
    start_time: float = 0.0
    stop_time: float = 1.0
    step_size: float | None = None
    workdir: Path | None = None  # the temporary folder read_ssp extracted into (owner: closer)


def write_ssp(path: str | Path, system: SystemDescription, fmu_files: dict) -> Path:
    """Write ``system`` as an SSP package; ``fmu_files`` maps component -> FMU on disk."""
    root = ET.Element(_q("ssd:SystemStructureDescription"), version="1.0", name=system.name)
    sys_el = ET.SubElement(root, _q("ssd:System"), name=system.name)
    elements = ET.SubElement(sys_el, _q("ssd:Elements"))
    units = set()
    for comp in system.components.values():
        c = ET.SubElement(
            elements,
            _q("ssd:Component"),
            name=comp.name,
            type="application/x-fmu-sharedlibrary",
            source=comp.source,
        )
        conns = ET.SubElement(c, _q("ssd:Connectors"))
        for name, (kind, unit) in comp.connectors.items():
            con = ET.SubElement(conns, _q("ssd:Connector"), name=name, kind=kind)
            ET.SubElement(con, _q("ssc:Real"), unit=unit)
            units.add(unit)
        if comp.parameters:
            bindings = ET.SubElement(c, _q("ssd:ParameterBindings"))
            binding = ET.SubElement(bindings, _q("ssd:ParameterBinding"))
            values = ET.SubElement(binding, _q("ssd:ParameterValues"))
            pset = ET.SubElement(values, _q("ssv:ParameterSet"), version="1.0", name=comp.name)
            params = ET.SubElement(pset, _q("ssv:Parameters"))
            for name, value in comp.parameters.items():
                p = ET.SubElement(params, _q("ssv:Parameter"), name=name)
                if isinstance(value, int) and not isinstance(value, bool):
                    ET.SubElement(p, _q("ssv:Integer"), value=str(value))
                else:
                    ET.SubElement(p, _q("ssv:Real"), value=repr(float(value)))
    connections = ET.SubElement(sys_el, _q("ssd:Connections"))
    for conn in system.connections:
        ET.SubElement(
            connections,
            _q("ssd:Connection"),
            startElement=conn.start_element,
            startConnector=conn.start_connector,
            endElement=conn.end_element,
            endConnector=conn.end_connector,
        )
    if system.bonds:
        annotations = ET.SubElement(sys_el, _q("ssd:Annotations"))
        ann = ET.SubElement(annotations, _q("ssc:Annotation"), type=BOND_ANNOTATION)
        container = ET.SubElement(ann, _q("prhts:PowerBonds"))  # an annotation holds one element
        for bond in system.bonds:
            ET.SubElement(
                container,
                _q("prhts:Bond"),
                name=bond.name,
                elementA=bond.side_a[0],
                workA=bond.side_a[1],
                elementB=bond.side_b[0],
                workB=bond.side_b[1],
            )
    units_el = ET.SubElement(root, _q("ssd:Units"))
    for unit in sorted(units):
        u = ET.SubElement(units_el, _q("ssc:Unit"), name=unit)
        ET.SubElement(u, _q("ssc:BaseUnit"), {k: str(v) for k, v in BASE_UNITS[unit].items()})
    exp = {"startTime": repr(system.start_time), "stopTime": repr(system.stop_time)}
    exp_el = ET.SubElement(root, _q("ssd:DefaultExperiment"), exp)
    if system.step_size:
        ann = ET.SubElement(
            ET.SubElement(exp_el, _q("ssd:Annotations")), _q("ssc:Annotation"), type=OSP_ANNOTATION
        )
        ET.SubElement(
            ET.SubElement(ann, _q("osp:Algorithm")),
            _q("osp:FixedStepAlgorithm"),
            baseStepSize=repr(system.step_size),
        )
    ET.indent(root)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    entries = {"SystemStructure.ssd": ET.tostring(root, encoding="UTF-8", xml_declaration=True)}
    for name, comp in system.components.items():
        entries[comp.source] = Path(fmu_files[name]).read_bytes()
    return write_zip(path, entries)  # the same system gives the same bytes


def _number(el):
    if el.tag == _q("ssv:Integer"):
        return int(el.get("value"))
    if el.tag == _q("ssv:Real"):
        return float(el.get("value"))
    raise CoSimulationError(f"SSP: unsupported parameter type {el.tag}")


def require_ssp(path: str | Path) -> Path:
    """``path`` if it is a file, else the error that says how to get one."""
    path = Path(path)
    if not path.is_file():
        raise CoSimulationError(
            f"SSP file not found: {path} (give --ssp, or make one: prhts build-fmus --out "
            "build/fmu && prhts ssp --fmu-dir build/fmu --out build/PRHTS.ssp)"
        )
    return path


def read_ssp(path: str | Path, workdir: str | Path | None = None) -> SystemDescription:
    """Read an SSP package; component sources become paths of the extracted FMUs."""
    path = require_ssp(path)
    owned = workdir is None
    workdir = Path(workdir or tempfile.mkdtemp(prefix="prhts_ssp_"))
    try:
        try:
            system = _read(path, workdir)
        except (TypeError, ValueError, IndexError, AttributeError) as err:  # crafted SSDs
            raise CoSimulationError(
                f"{path}: malformed SystemStructure.ssd ({type(err).__name__}: {err})"
            ) from None
    except BaseException:
        if owned:
            shutil.rmtree(workdir, ignore_errors=True)
        raise
    system.workdir = workdir if owned else None
    return system


def _read(path: Path, workdir: Path) -> SystemDescription:
    try:
        with zipfile.ZipFile(path) as z:
            z.extractall(workdir)
            root = ET.fromstring(z.read("SystemStructure.ssd"))
    except (zipfile.BadZipFile, KeyError, ET.ParseError) as err:
        raise CoSimulationError(f"{path}: not a readable SSP package ({err})") from err
    sys_el = root.find("ssd:System", NS)
    if sys_el is None:
        raise CoSimulationError(f"{path}: SystemStructure.ssd has no System")
    components = {}
    inside = workdir.resolve()
    for c in sys_el.findall("ssd:Elements/ssd:Component", NS):
        if c.get("source") is None:
            raise CoSimulationError(f"{path}: component {c.get('name')} has no source")
        source = (workdir / c.get("source")).resolve()
        if not source.is_relative_to(inside):  # an absolute path, or ../ out of the package
            raise CoSimulationError(
                f"{path}: component {c.get('name')}: source {c.get('source')} lies outside "
                "the SSP package"
            )
        if not source.is_file():
            raise CoSimulationError(
                f"{path}: component {c.get('name')}: FMU {c.get('source')} is missing"
            )
        comp = Component(c.get("name"), str(source))
        for con in c.findall("ssd:Connectors/ssd:Connector", NS):
            real = con.find("ssc:Real", NS)
            comp.connectors[con.get("name")] = (
                con.get("kind"),
                None if real is None else real.get("unit"),
            )
        for p in c.findall(".//ssv:Parameter", NS):
            comp.parameters[p.get("name")] = _number(list(p)[0])
        components[comp.name] = comp
    connections = []
    for el in sys_el.findall("ssd:Connections/ssd:Connection", NS):
        conn = Connection(
            el.get("startElement"),
            el.get("startConnector"),
            el.get("endElement"),
            el.get("endConnector"),
        )
        for element in (conn.start_element, conn.end_element):
            if element not in components:
                raise CoSimulationError(
                    f"{path}: connection {conn}: no component named {element!r}"
                )
        connections.append(conn)
    bonds = [
        Bond(
            b.get("name"), (b.get("elementA"), b.get("workA")), (b.get("elementB"), b.get("workB"))
        )
        for b in sys_el.findall(
            f"ssd:Annotations/ssc:Annotation[@type='{BOND_ANNOTATION}']/prhts:PowerBonds/prhts:Bond",
            NS,
        )
    ]
    exp = root.find("ssd:DefaultExperiment", NS)
    start = float(exp.get("startTime", 0.0)) if exp is not None else 0.0
    stop = float(exp.get("stopTime", 1.0)) if exp is not None else 1.0
    fixed = (
        None
        if exp is None
        else exp.find(
            f"ssd:Annotations/ssc:Annotation[@type='{OSP_ANNOTATION}']/osp:Algorithm/"
            "osp:FixedStepAlgorithm",
            NS,
        )
    )
    step_size = float(fixed.get("baseStepSize")) if fixed is not None else None
    return SystemDescription(
        root.get("name"), components, connections, bonds, start, stop, step_size
    )
