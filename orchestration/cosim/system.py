"""The PRHTS as a co-simulation system: two FMUs, four connections, two power bonds."""

import dataclasses
import tempfile
from pathlib import Path

from fmpy import read_model_description

from prhts import GearTrainParams, SystemParams, TorqueConverterParams, solve_operating_point
from prhts.cli_parser import Parser

from ..defaults import (
    DEFAULT_FMU_DIR,
    DEFAULT_NATIVE_FMU_DIR,
    DEFAULT_NATIVE_SSP,
    DEFAULT_SSP,
    DEFAULT_STEPS_PER_PERIOD,
    REFERENCE_STEPS,
)
from ..errors import CoSimulationError
from .ssp import Bond, Component, Connection, SystemDescription, read_ssp, write_ssp

GEAR = "gear"
CONVERTER = "converter"
FMU_FILES = {GEAR: "PlanetaryGearTrain.fmu", CONVERTER: "TorqueConverter.fmu"}
# the Python-free twins (fmu/native): the same variables, their own model identifiers
NATIVE_FMU_FILES = {GEAR: "PlanetaryGearTrainNative.fmu", CONVERTER: "TorqueConverterNative.fmu"}
CONNECTIONS = [
    Connection(GEAR, "omega_sun", CONVERTER, "omega_pump"),
    Connection(GEAR, "omega_carrier", CONVERTER, "omega_turbine"),
    Connection(CONVERTER, "tau_pump", GEAR, "tau_sun"),
    Connection(CONVERTER, "tau_turbine", GEAR, "tau_input"),
]
BONDS = [
    Bond("sun/pump", (GEAR, "work_sun"), (CONVERTER, "work_pump")),
    Bond("input-shaft/turbine", (GEAR, "work_input"), (CONVERTER, "work_turbine")),
]


def component_values(params: SystemParams | None = None) -> dict:
    """Every FMU parameter plus the operating-point start values, per component."""
    params = params or SystemParams()
    op = solve_operating_point(params)
    gear = {f.name: getattr(params.gear, f.name) for f in dataclasses.fields(params.gear)}
    gear.update(
        omega_carrier_start=op.omega_carrier,
        omega_ring_start=op.omega_ring,
        tau_sun_start=op.tau_sun,
        tau_sun=op.tau_sun,
        tau_input=op.tau_input,
    )
    conv = {f.name: getattr(params.converter, f.name) for f in dataclasses.fields(params.converter)}
    conv.update(omega_pump=op.omega_sun, omega_turbine=op.omega_carrier)
    conv.update(omega_pump_start=op.omega_sun, omega_turbine_start=op.omega_carrier)
    return {GEAR: gear, CONVERTER: conv}


# each component of the PRHTS system: the model its FMU must be (either variant)
MODELS = {GEAR: "PlanetaryGearTrain", CONVERTER: "TorqueConverter"}
PARAMETER_CLASSES = {GEAR: GearTrainParams, CONVERTER: TorqueConverterParams}


def check_prhts_system(system: SystemDescription, path: str | Path) -> None:
    """CoSimulationError, before any work, if the SSP at ``path`` is not the PRHTS system:
    its components must be the gear train and the converter (either variant's FMU), and
    every parameter it binds and every connector it names a variable of that FMU."""
    names = sorted(system.components)
    if names != sorted(MODELS):
        raise CoSimulationError(
            f"{path}: components {', '.join(names) or '(none)'}; the PRHTS system has "
            f"{GEAR} and {CONVERTER}"
        )
    for name, model in MODELS.items():
        comp = system.components[name]
        try:
            md = read_model_description(comp.source)
        except Exception as err:  # noqa: BLE001 - whatever the file is, it is no FMU of ours
            raise CoSimulationError(
                f"{path}: component {name}: not a readable FMU ({err})"
            ) from None
        identifier = md.coSimulation.modelIdentifier if md.coSimulation else None
        if identifier not in (model, model + "Native"):
            raise CoSimulationError(
                f"{path}: component {name} is {identifier}, not {model} (or {model}Native)"
            )
        known = {v.name for v in md.modelVariables}
        for kind, given in (("parameter", comp.parameters), ("connector", comp.connectors)):
            unknown = sorted(set(given) - known)
            if unknown:
                raise CoSimulationError(
                    f"{path}: component {name}: {kind} {unknown[0]!r} is no variable of {model}"
                )


def ssp_parameters(path: str | Path) -> dict:
    """The PRHTS parameters (name -> value) that the SSP's bindings set to other than
    the defaults: an SSP is data, and a run or sweep on it starts from its values.
    CoSimulationError if the SSP is not the PRHTS system (``check_prhts_system``)."""
    return ssp_values(path)[0]


def ssp_values(path: str | Path) -> tuple[dict, dict]:
    """(``ssp_parameters``, ``edited_start_values``) of the SSP at ``path``, read once."""
    with tempfile.TemporaryDirectory(prefix="prhts_ssp_") as tmp:
        system = read_ssp(path, tmp)
        check_prhts_system(system, path)
    return bound_parameters(system), edited_start_values(system, path)


def bound_parameters(system: SystemDescription) -> dict:
    """The PRHTS parameters the system's bindings set to other than the defaults."""
    defaults = SystemParams()
    out = {}
    for name, group in ((GEAR, defaults.gear), (CONVERTER, defaults.converter)):
        comp = system.components.get(name)
        bound = comp.parameters if comp is not None else {}
        for f in dataclasses.fields(group):
            if f.name in bound and bound[f.name] != getattr(group, f.name):
                out[f.name] = bound[f.name]
    return out


def edited_start_values(system: SystemDescription, path: str | Path = "SSP") -> dict:
    """component -> {variable: value}: the bindings of variables that are no model
    parameter (the start values of the state and of the inputs, the FMUs' settings) whose
    value is not what ``prhts ssp`` writes for the system's own parameters (the operating
    point's): edited, by hand or by another tool.  An SSP tool applies them to the FMU
    instances, and so does ``run_values``."""
    try:
        written = component_values(SystemParams().replace(**bound_parameters(system)))
    except (ValueError, ArithmeticError) as err:
        raise CoSimulationError(f"{path}: {err}") from None
    out = {}
    for name, comp in system.components.items():
        parameters = {f.name for f in dataclasses.fields(PARAMETER_CLASSES[name])}
        edited = {
            var: value
            for var, value in comp.parameters.items()
            if var not in parameters and written[name].get(var) != value
        }
        if edited:
            out[name] = edited
    return out


def with_ssp(ssp: str | Path, changes: dict) -> tuple[dict, dict]:
    """(parameter changes, where each came from): the SSP's values (``ssp_parameters``)
    under the user's ``changes`` (--set, --params-file), which win."""
    from_ssp = ssp_parameters(ssp) if Path(ssp).is_file() else {}
    merged = {**from_ssp, **changes}
    return merged, {k: ("--set" if k in changes else "ssp") for k in merged}


def run_values(params: SystemParams, macro_per_period: int, edited: dict | None = None) -> dict:
    """Component values with the FMU sub-steps matching the reference RK4 step; ``edited``
    (``edited_start_values`` of the SSP) over them, as any SSP tool applies an SSP's start
    values: a start value edited in the SSP is the run's.  CoSimulationError for an edited
    ``substeps``, which the macro step sets here."""
    if REFERENCE_STEPS % macro_per_period:
        raise ValueError(f"macro steps per period must divide {REFERENCE_STEPS}")
    values = component_values(params)
    for comp in values.values():
        comp["substeps"] = REFERENCE_STEPS // macro_per_period
        comp["compiled"] = True  # the FMUs' RK4 compiled when numba is importable (the default)
    for name, changes in (edited or {}).items():
        substeps = values[name]["substeps"]
        if changes.get("substeps", substeps) != substeps:
            raise CoSimulationError(
                f"the SSP binds {name}.substeps = {changes['substeps']}, but the RK4 steps per "
                f"macro step follow --steps-per-period ({substeps} here): remove the binding"
            )
        values[name].update(changes)
    return values


def prhts_system(
    fmu_dir: str | Path,
    params: SystemParams | None = None,
    periods: int = 50,
    files: dict = FMU_FILES,
) -> SystemDescription:
    """The coupled system with parameter bindings for ``params`` (FMUs ``files`` from
    ``fmu_dir``)."""
    params = params or SystemParams()
    fmu_dir = Path(fmu_dir)
    values = component_values(params)
    components = {}
    for name, fmu in files.items():
        md = read_model_description(str(fmu_dir / fmu))
        units = {v.name: (v.causality, v.unit) for v in md.modelVariables}
        used = {c.start_connector for c in CONNECTIONS if c.start_element == name}
        used |= {c.end_connector for c in CONNECTIONS if c.end_element == name}
        components[name] = Component(
            name,
            f"resources/{fmu}",
            values[name],
            {v: units[v] for v in sorted(used)},
        )
    period = params.gear.mesh_period
    return SystemDescription(
        "PRHTS",
        components,
        list(CONNECTIONS),
        list(BONDS),
        0.0,
        periods * period,
        period / DEFAULT_STEPS_PER_PERIOD,  # the default macro step, for hosts that read one
    )


def write_prhts_ssp(
    path: str | Path,
    fmu_dir: str | Path,
    params: SystemParams | None = None,
    files: dict = FMU_FILES,
) -> Path:
    system = prhts_system(fmu_dir, params, files=files)
    return write_ssp(path, system, {name: Path(fmu_dir) / f for name, f in files.items()})


def main(argv=None) -> int:

    parser = Parser(description="Write the PRHTS SSP file from the built FMUs.")
    parser.add_argument(
        "--fmu-dir",
        default=None,
        help=f"folder of the built FMUs (default: {DEFAULT_FMU_DIR}, with --native "
        f"{DEFAULT_NATIVE_FMU_DIR})",
    )
    parser.add_argument(
        "--out",
        default=None,
        help=f"SSP file to write (default: {DEFAULT_SSP}, with --native {DEFAULT_NATIVE_SSP})",
    )
    parser.add_argument(
        "--native",
        action="store_true",
        help="the SSP of the native pair (prhts build-fmus --native)",
    )
    args = parser.parse_args(argv)
    files = NATIVE_FMU_FILES if args.native else FMU_FILES
    fmu_dir = args.fmu_dir or (DEFAULT_NATIVE_FMU_DIR if args.native else DEFAULT_FMU_DIR)
    out = args.out or (DEFAULT_NATIVE_SSP if args.native else DEFAULT_SSP)
    missing = [f for f in files.values() if not (Path(fmu_dir) / f).is_file()]
    if missing:  # bad input before any work: one line, exit 2
        native = " --native" if args.native else ""
        parser.error(
            f"no {missing[0]} in {fmu_dir} (give --fmu-dir, or build them: "
            f"prhts build-fmus{native} --out {fmu_dir})"
        )
    print(write_prhts_ssp(out, fmu_dir, files=files))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
