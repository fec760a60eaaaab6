"""The variables of each FMU, declared once, from prhts: the parameter dataclasses' fields
(unit, description, range check), the operating point (start values) and fmu_ode.OUTPUTS.

Three readers: the PythonFMU slaves register their variables from it (slave.py),
fmu/model_description.py writes both variants' model descriptions from it, and the native
generator writes its variable table from it (fmu/native/generate.py).  No PythonFMU here:
the native build reads it without one.  A variable's value reference is its position.

Bundled into each FMU as ``<core package>/spec.py`` next to slave.py.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from dataclasses import dataclass

from prhts import fmu_ode
from prhts import gear_train as gt
from prhts.operating_point import solve_operating_point
from prhts.parameters import GearTrainParams, SystemParams, TorqueConverterParams

MAX_SUBSTEPS = 1000  # the least RK4 steps per doStep a host may ask for (bounded time)
# a communication point within this fraction of max(|time|, step) of the instance's time,
# and within half the step, is that time (a host that counts t = n h rather than adding h
# rounds differently; the half step keeps a repeated or skipped step an error at any t/h):
# the front end's rule (fmu/export/fmi2Functions.c, fmi2_modes.h: time_tolerance)
TIME_TOLERANCE = 1e-9
DEFAULT_EXPERIMENT = (0.0, 0.006, 1.5e-5)  # s: start, stop, step of either FMU alone

# roles: a parameter dataclass field, a setting of the runtime (substeps, compiled), a
# start-value parameter, an input, an output of fmu_ode.outputs, a calculated parameter
PARAMETER, SETTING, START, INPUT, OUTPUT, CALCULATED = (
    "parameter",
    "setting",
    "start",
    "input",
    "output",
    "calculated",
)
CAUSALITY = {
    PARAMETER: "parameter",
    SETTING: "parameter",
    START: "parameter",
    INPUT: "input",
    OUTPUT: "output",
    CALCULATED: "calculatedParameter",
}


@dataclass(frozen=True)
class Variable:
    """One variable of an FMU."""

    name: str
    role: str
    type: str  # "Real", "Integer" or "Boolean"
    unit: str | None  # (None: none written, the settings)
    description: str
    start: float | int | bool | None = None  # None: calculated (outputs, calculated parameters)
    check: object = None  # PARAMETER: its dataclass field's check (prhts.parameters._check)
    minimum: float | None = None  # START: its least value (None: any finite value)
    index: int | None = None  # OUTPUT: its index in fmu_ode.OUTPUTS[ode_model]
    kernel: str | None = None  # CALCULATED: an expression in p and h_max, Python and C alike
    depends_on: tuple[str, ...] = ()  # OUTPUT: the inputs it reads directly (feedthrough)

    @property
    def causality(self) -> str:
        return CAUSALITY[self.role]

    @property
    def variability(self) -> str:
        return "continuous" if self.role in (INPUT, OUTPUT) else "fixed"


@dataclass(frozen=True)
class ModelSpec:
    """One FMU: its identity, its equations and its variables in value-reference order."""

    identifier: str
    description: str
    ode_model: int  # which fmu_ode model it integrates
    params_class: type
    port_names: tuple[str, ...]  # the two bonds whose work it integrates
    default_experiment: tuple[float, float, float]  # start time, stop time, step size
    variables: tuple[Variable, ...]

    def vr(self, name: str) -> int:
        """The value reference of variable ``name``."""
        return [v.name for v in self.variables].index(name)


def _parameters(params_class: type) -> list[Variable]:
    """The dataclass fields, Integer where the default is an int."""
    return [
        Variable(
            f.name,
            PARAMETER,
            "Integer" if isinstance(f.default, int) else "Real",
            f.metadata["unit"],
            f.metadata["description"],
            start=f.default,
            check=f.metadata["check"],
        )
        for f in dataclasses.fields(params_class)
    ]


# what the runtime adds to every FMU, after the parameters
RUNTIME = (
    Variable(
        "substeps",
        SETTING,
        "Integer",
        None,
        f"least RK4 steps per communication step (1 to {MAX_SUBSTEPS}); a step takes more "
        "where its length needs them: no internal step is longer than the calculated "
        "parameter max_internal_step",
        start=8,
    ),
    Variable(
        "compiled",
        SETTING,
        "Boolean",
        None,
        "true (default): run do_step's RK4 compiled by numba if the host process can import "
        "it (same equations and results, 18-30x faster); false: the plain-Python RK4",
        start=True,
    ),
    Variable(
        "max_internal_step",
        CALCULATED,
        "Real",
        "s",
        "longest internal RK4 step, set by the dynamics (fmu_ode.max_step): a communication "
        "step takes as many of them as it needs, and at least substeps",
        kernel="h_max",
    ),
)


def _start(name, start, unit, description, minimum=None) -> Variable:
    return Variable(name, START, "Real", unit, description, start=start, minimum=minimum)


def _input(name, start, unit, description) -> Variable:
    return Variable(name, INPUT, "Real", unit, description, start=start)


def _outputs(ode_model: int, declared: dict) -> list[Variable]:
    """The outputs in fmu_ode's order; ``declared``: name -> (unit, description[, inputs
    it reads directly])."""
    names = fmu_ode.OUTPUTS[ode_model]
    if set(declared) != set(names):
        raise ValueError(f"outputs {sorted(declared)} are not fmu_ode's {sorted(names)}")
    return [
        Variable(name, OUTPUT, "Real", *declared[name][:2], index=i, depends_on=declared[name][2:])
        for i, name in enumerate(names)
    ]


def _gear_train() -> ModelSpec:
    op = solve_operating_point(SystemParams())
    ode_model = fmu_ode.GEAR_TRAIN
    variables = [
        *_parameters(GearTrainParams),
        *RUNTIME,
        _start(
            "omega_carrier_start",
            op.omega_carrier,
            "rad/s",
            "carrier (input shaft) speed at the start; default: operating point",
            minimum=0.0,
        ),
        _start(
            "omega_ring_start",
            op.omega_ring,
            "rad/s",
            "ring (output) speed at the start; default: operating point",
            minimum=0.0,
        ),
        _start(
            "tau_sun_start",
            op.tau_sun,
            "N.m",
            "pump-shaft torque on the sun that the start state carries (static mesh "
            "deflection); default: operating point.  The inputs at initialization do not "
            "enter the start state",
        ),
        _input("tau_sun", op.tau_sun, "N.m", "torque applied to the sun by the pump shaft"),
        _input(
            "tau_input",
            op.tau_input,
            "N.m",
            "torque applied to the input shaft (carrier) by the turbine shaft",
        ),
        *_outputs(
            ode_model,
            {
                "omega_carrier": ("rad/s", "carrier and input-shaft speed"),
                "omega_ring": ("rad/s", "ring (output) speed"),
                "omega_sun": ("rad/s", "sun speed (drives the pump shaft)"),
                "omega_planet": ("rad/s", "planet 1 absolute speed about its own axis"),
                "omega_engine": ("rad/s", "engine flywheel speed"),
                "x": ("1", "dimensionless displacement x = delta_s1 / b of the sun-planet-1 mesh"),
                "x_dot": ("1", "dx/dtau, tau = omega_n t"),
                "F_sun_1": ("N", "sun-planet-1 mesh force"),
                "F_ring_1": ("N", "ring-planet-1 mesh force"),
                "F_sun_total": ("N", "sum of the sun-planet mesh forces"),
                "F_ring_total": ("N", "sum of the ring-planet mesh forces"),
                "load_sharing": (
                    "1",
                    "largest sun-planet mesh force over the mean (1 = equal sharing)",
                ),
                "torque_engine": ("N.m", "engine governor torque"),
                "torque_load": ("N.m", "vehicle load torque on the ring"),
                "energy": ("J", "kinetic and strain energy stored in the gear train and engine"),
                "work_sun": (
                    "J",
                    "work done on the gear train by the pump shaft since the start (sun/pump bond)",
                ),
                "work_input": (
                    "J",
                    "work done on the gear train by the turbine shaft since the start (input-shaft/turbine bond)",
                ),
            },
        ),
        Variable(
            "omega_n",
            CALCULATED,
            "Real",
            "rad/s",
            "mesh natural frequency omega_n = sqrt(k_sp / m_e)",
            kernel=f"p[{gt.OMEGA_N}]",
        ),
        Variable(
            "mesh_period",
            CALCULATED,
            "Real",
            "s",
            "mesh period 2 pi / (Omega omega_n): the Poincare-section interval",
            kernel=f"2.0 * {math.pi!r} / p[{gt.OMEGA_M}]",
        ),
    ]
    return ModelSpec(
        "PlanetaryGearTrain",
        "PRHTS planetary gear train (purely torsional, Lin & Parker) with engine and vehicle load",
        ode_model,
        GearTrainParams,
        ("sun", "input"),
        DEFAULT_EXPERIMENT,
        tuple(variables),
    )


def _torque_converter() -> ModelSpec:
    op = solve_operating_point(SystemParams())
    ode_model = fmu_ode.TORQUE_CONVERTER
    variables = [
        *_parameters(TorqueConverterParams),
        *RUNTIME,
        _input(
            "omega_pump",
            op.omega_sun,
            "rad/s",
            "speed of the gear-train end of the pump shaft (the sun)",
        ),
        _input(
            "omega_turbine",
            op.omega_carrier,
            "rad/s",
            "speed of the gear-train end of the turbine shaft (the input shaft)",
        ),
        _start(
            "omega_pump_start",
            op.omega_sun,
            "rad/s",
            "pump-shaft (sun) speed of the start state; default: operating point.  The "
            "inputs at initialization do not enter the start state",
            minimum=0.0,
        ),
        _start(
            "omega_turbine_start",
            op.omega_carrier,
            "rad/s",
            "turbine-shaft (input shaft) speed of the start state; default: operating point",
            minimum=0.0,
        ),
        *_outputs(
            ode_model,
            {
                "tau_pump": (
                    "N.m",
                    "torque the pump shaft applies to the sun (= minus the torque driving the pump)",
                    "omega_pump",  # through the shaft damping
                ),
                "tau_turbine": (
                    "N.m",
                    "torque the turbine shaft applies to the input shaft",
                    "omega_turbine",
                ),
                "omega_pump_impeller": ("rad/s", "pump impeller speed n_p"),
                "omega_turbine_impeller": ("rad/s", "turbine speed n_t"),
                "omega_stator": ("rad/s", "stator speed n_st (0 while the one-way clutch holds)"),
                "Q": ("m3/s", "torus volume flow"),
                "speed_ratio": ("1", "turbine over pump speed"),
                "torque_ratio": ("1", "turbine over pump hydrodynamic torque, -h_t / h_p"),
                "torque_stator": (
                    "N.m",
                    "torque from the housing on the stator (one-way clutch reaction)",
                    "omega_pump",
                    "omega_turbine",
                ),
                "work_pump": (
                    "J",
                    "work done on the converter through the pump shaft since the start (sun/pump bond)",
                ),
                "work_turbine": (
                    "J",
                    "work done on the converter through the turbine shaft since the start (input-shaft/turbine bond)",
                ),
                "energy": ("J", "kinetic energy of impellers and fluid plus shaft strain energy"),
            },
        ),
    ]
    return ModelSpec(
        "TorqueConverter",
        "PRHTS torque converter (Hrovat & Tobler) with compliant pump and turbine shafts",
        ode_model,
        TorqueConverterParams,
        ("pump", "turbine"),
        DEFAULT_EXPERIMENT,
        tuple(variables),
    )


_BUILDERS = {"PlanetaryGearTrain": _gear_train, "TorqueConverter": _torque_converter}
MODELS = tuple(_BUILDERS)


@functools.cache
def model_spec(model: str) -> ModelSpec:
    """The spec of FMU ``model`` (PlanetaryGearTrain, TorqueConverter), built once: the
    operating point is solved for its start values."""
    spec = _BUILDERS[model]()
    _validate(spec)
    return spec


def _validate(spec: ModelSpec) -> None:
    """What every reader relies on: unique names, feedthrough only from inputs."""
    names = [v.name for v in spec.variables]
    if len(set(names)) != len(names):
        raise ValueError(f"{spec.identifier}: a variable name is declared twice")
    inputs = {v.name for v in spec.variables if v.role == INPUT}
    for v in spec.variables:
        for name in v.depends_on:
            if name not in inputs:
                raise ValueError(f"output {v.name}: depends on unknown input {name}")


# --- the front end's variable table (fmu/export/model.h: prhts_variable) -----------------------
@dataclass(frozen=True)
class Row:
    """One variable as the FMI front end sees it: where its value lives (role, index) and
    the check a value set must pass, with the name a refusal gives it (label)."""

    vr: int
    name: str
    type: str  # VAR_REAL, VAR_INTEGER, VAR_BOOLEAN
    role: str  # ROLE_PARAMETER (values[index]), ROLE_INPUT, ROLE_OUTPUT, ROLE_CALCULATED
    index: int
    start: float
    check: str  # CHECK_NONE, CHECK_FINITE, CHECK_MIN, ...
    lo: float
    hi: float
    integer_bounds: int
    label: str


def _row_check(meta_check) -> tuple[str, float, float, int]:
    """A dataclass field's check as (check, lo, hi, integer bounds)."""
    if meta_check == "positive":
        return "CHECK_POSITIVE", 0.0, 0.0, 0
    if meta_check == "nonnegative":
        return "CHECK_NONNEGATIVE", 0.0, 0.0, 0
    if meta_check == "integer":
        return "CHECK_INTEGER", 0.0, 0.0, 0
    lo, hi = meta_check
    return "CHECK_RANGE", float(lo), float(hi), int(isinstance(lo, int) and isinstance(hi, int))


def variable_table(spec: ModelSpec) -> tuple[Row, ...]:
    """The variables of ``spec`` in value-reference order, as the front end's table: a
    parameter, setting or start value is a slot of the parameter values, an input a slot
    of the input holds, an output its index in fmu_ode.OUTPUTS, a calculated parameter its
    index among them."""
    owner = spec.params_class.__name__
    calculated = [v for v in spec.variables if v.role == CALCULATED]
    rows, n_values, n_inputs = [], 0, 0
    for vr, v in enumerate(spec.variables):
        kind = {"Real": "VAR_REAL", "Integer": "VAR_INTEGER", "Boolean": "VAR_BOOLEAN"}[v.type]
        check, lo, hi, integer, label = "CHECK_NONE", 0.0, 0.0, 0, v.name
        if v.role in (PARAMETER, SETTING, START):
            role, index = "ROLE_PARAMETER", n_values
            n_values += 1
            if v.role == PARAMETER:
                check, lo, hi, integer = _row_check(v.check)
                label = f"{owner}.{v.name}"
            elif v.role == START:
                check, lo = ("CHECK_FINITE", 0.0) if v.minimum is None else ("CHECK_MIN", v.minimum)
        elif v.role == INPUT:
            role, index, check = "ROLE_INPUT", n_inputs, "CHECK_FINITE"
            n_inputs += 1
        elif v.role == OUTPUT:
            role, index = "ROLE_OUTPUT", v.index
        else:
            role, index = "ROLE_CALCULATED", calculated.index(v)
        start = 0.0 if v.start is None else float(v.start)  # (calculated: no start)
        rows.append(Row(vr, v.name, kind, role, index, start, check, lo, hi, integer, label))
    return tuple(rows)


def value_slots(spec: ModelSpec) -> dict[str, int]:
    """Name -> slot in the parameter values of every parameter, setting and start value."""
    rows = variable_table(spec)
    return {r.name: r.index for r in rows if r.role == "ROLE_PARAMETER"}
