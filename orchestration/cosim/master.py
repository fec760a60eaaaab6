"""Fixed-step co-simulation master on FMPy's FMU2Slave API.

``CoSimulation`` loads the FMUs of a system once and runs it as often as wanted, either
whole (``run``) or step by step (``start``, then ``advance``).  The master algorithm is a
strategy object (``algorithms.py``), chosen by name or passed in.
"""

import shutil
import time as wallclock
from dataclasses import dataclass, field

import numpy as np

from ..defaults import DEFAULT_ALGORITHM
from ..errors import CoSimulationError
from .algorithms import ALGORITHMS, MasterAlgorithm, make_algorithm  # noqa: F401 - re-exported
from .fmu_unit import FmuUnit
from .recorder import Recorder
from .ssp import SystemDescription, read_ssp


@dataclass
class BondReport:
    """Energy that each side of a power bond received, and what the coupling created."""

    name: str
    work_a: float  # J, received by side a through the bond
    work_b: float  # J, received by side b
    residual: float  # J, work_a + work_b: zero for an exact coupling

    @property
    def relative_residual(self) -> float:
        scale = max(abs(self.work_a), abs(self.work_b))
        return abs(self.residual) / scale if scale > 0 else 0.0


@dataclass
class RunResult:
    time: np.ndarray
    values: dict
    bonds: list
    algorithm: str
    step_size: float
    steps: int
    wall_time: float
    error: str | None = None
    guids: dict = field(default_factory=dict)
    states: dict = field(default_factory=dict)  # component -> serialized FMU state

    def __getitem__(self, name: str) -> np.ndarray:
        return self.values[name]


@dataclass
class _Transfer:
    source: FmuUnit
    source_vr: int
    target: FmuUnit
    target_vr: int
    interpolates: bool  # the target takes input derivatives (canInterpolateInputs)
    feedthrough: bool  # the source output depends directly on an input
    last: float | None = None  # value exchanged at the previous macro step
    current: float | None = None  # value exchanged at this macro step


class CoSimulation:
    """Load the FMUs of a system once; run it as often as wanted."""

    def __init__(self, system: SystemDescription):
        self.system = system
        self.units = {}
        self.algorithm: MasterAlgorithm | None = None
        self.step_size = 0.0
        self.time = 0.0
        self.steps_done = 0
        self._plans = {}  # exchange plans (see _plan)
        try:
            for name, comp in system.components.items():
                self.units[name] = FmuUnit(name, comp.source)
            self.transfers = [self._transfer(c) for c in system.connections]
            for bond in system.bonds:
                for element, var in (bond.side_a, bond.side_b):
                    self._unit(element, f"bond {bond.name}").vr(var)
        except CoSimulationError:
            self.close()
            raise

    @classmethod
    def from_ssp(cls, path) -> "CoSimulation":
        return cls(read_ssp(path))

    def _unit(self, name: str, where: str) -> FmuUnit:
        if name not in self.units:
            raise CoSimulationError(f"{where}: no component named {name!r}")
        return self.units[name]

    def _transfer(self, conn) -> _Transfer:
        src = self._unit(conn.start_element, f"connection {conn}")
        dst = self._unit(conn.end_element, f"connection {conn}")
        out, inp = src.variable(conn.start_connector), dst.variable(conn.end_connector)
        if out.causality != "output":
            raise CoSimulationError(f"connection {conn}: {src.name}.{out.name} is not an output")
        if inp.causality != "input":
            raise CoSimulationError(f"connection {conn}: {dst.name}.{inp.name} is not an input")
        deps = {u.variable.name: u.dependencies for u in src.md.outputs}
        feedthrough = bool(deps[out.name]) if out.name in deps else True
        return _Transfer(
            src, out.valueReference, dst, inp.valueReference, dst.interpolates, feedthrough
        )

    # --- exchange ------------------------------------------------------------------------
    # Which FMU calls a set of transfers needs is worked out once per set (a plan) and
    # kept: every macro step then makes one fmi2GetReal per source FMU and one
    # fmi2SetReal per target FMU on reused arrays (FmuUnit.real_reader / real_writer).
    def _plan(self, kind: str, transfers, build):
        key = (kind, *map(id, transfers))
        plan = self._plans.get(key)
        if plan is None:
            plan = self._plans[key] = build(list(transfers))
        return plan

    @staticmethod
    def _readers(reads):
        """One reader per FMU for (unit, value reference, key) triples: [(reader, keys)]."""
        by_unit = {}
        for unit, vr, key in reads:
            _, vrs, keys = by_unit.setdefault(id(unit), (unit, [], []))
            vrs.append(vr)
            keys.append(key)
        return [(unit.real_reader(vrs), keys) for unit, vrs, keys in by_unit.values()]

    def _read_plan(self, transfers):
        return self._readers((t.source, t.source_vr, id(t)) for t in transfers)

    @staticmethod
    def _read_with(plan) -> dict:
        values = {}
        for reader, keys in plan:
            values.update(zip(keys, reader(), strict=True))
        return values

    def read(self, transfers) -> dict:
        """Current source values of ``transfers`` (id -> value), one fmi2GetReal per
        source FMU."""
        return self._read_with(self._plan("read", transfers, self._read_plan))

    def _exchange_plan(self, transfers):
        """(group, read plan, write plan) of the transfers from sources without
        feedthrough, then of those from feedthrough sources."""
        groups = (
            [t for t in transfers if not t.feedthrough],
            [t for t in transfers if t.feedthrough],
        )
        return [(g, self._read_plan(g), self._write_plan(g)) for g in groups if g]

    def exchange(self, transfers, rate_mode: str, h: float) -> None:
        """Move output values to inputs; feedthrough sources after their own inputs.

        rate_mode "hold" sets the input slopes (fmi2SetRealInputDerivatives) to 0,
        "extrapolate" to the slope from the value exchanged one macro step earlier.
        """
        hold = rate_mode == "hold"
        for group, reads, writes in self._plan("exchange", transfers, self._exchange_plan):
            values = self._read_with(reads)
            entries = []
            for t in group:
                v = values[id(t)]
                slope = 0.0 if hold or t.last is None else (v - t.last) / h
                entries.append((t, v, slope))
                t.current = v
            self._write_with(writes, entries)

    @staticmethod
    def _write_plan(transfers):
        by_target = {}
        for i, t in enumerate(transfers):
            _, slots = by_target.setdefault(id(t.target), (t.target, []))
            slots.append(i)
        plan = []
        for target, slots in by_target.values():
            vrs = [transfers[i].target_vr for i in slots]
            slopes = target.real_derivative_writer(vrs) if target.interpolates else None
            plan.append((target.real_writer(vrs), slopes, slots))
        return plan

    def write(self, entries) -> None:
        """Set, for each (transfer, value, slope), the transfer's input to value and, if
        its FMU interpolates inputs, the input's derivative to slope: one fmi2SetReal and
        one fmi2SetRealInputDerivatives per target FMU."""
        entries = list(entries)
        self._write_with(self._plan("write", [t for t, _, _ in entries], self._write_plan), entries)

    @staticmethod
    def _write_with(plan, entries) -> None:
        for writer, slopes, slots in plan:
            writer([entries[i][1] for i in slots])
            if slopes is not None:
                slopes([entries[i][2] for i in slots])

    def _read_bonds(self):
        reports = []
        for bond in self.system.bonds:
            (ea, va), (eb, vb) = bond.side_a, bond.side_b
            wa = self.units[ea].get_real([self.units[ea].vr(va)])[0]
            wb = self.units[eb].get_real([self.units[eb].vr(vb)])[0]
            reports.append(BondReport(bond.name, wa, wb, wa + wb))
        return reports

    # --- stepping --------------------------------------------------------------------------
    def start(
        self,
        step_size: float,
        *,
        algorithm: str | MasterAlgorithm = DEFAULT_ALGORITHM,
        values: dict | None = None,
        start_time: float = 0.0,
        iterations: int = 1,
        initial_states: dict | None = None,
    ) -> None:
        """Initialise every FMU (``values`` over the system's bindings) at ``start_time``;
        ``initial_states`` maps component -> serialized FMU state to continue from."""
        algo = make_algorithm(algorithm, iterations)
        if not step_size > 0:
            raise CoSimulationError(f"step size must be > 0 (got {step_size})")
        if algo.needs_rates:
            missing = [t for t in self.transfers if not t.interpolates]
            if missing:
                raise CoSimulationError(
                    f"{algo.name}: {missing[0].target.name} cannot interpolate its inputs "
                    "(canInterpolateInputs is false): use jacobi or gauss-seidel"
                )
        values = values or {}
        for name in values:
            self._unit(name, "values")
        self.algorithm, self.step_size, self.time = algo, step_size, start_time
        for name, unit in self.units.items():
            comp = self.system.components[name]
            unit.initialize(start_time, {**comp.parameters, **values.get(name, {})})
            if initial_states and name in initial_states:
                unit.restore(initial_states[name], start_time)
        self.restart_exchange()

    def restart_exchange(self) -> None:
        """Forget the exchange history (after the FMU states were replaced) and pass the
        current outputs on, held: the next step starts like a first one."""
        for t in self.transfers:
            t.last = None
        self.exchange(self.transfers, "hold", self.step_size)

    def advance(self, n_steps: int, recorder: Recorder | None = None) -> None:
        """Take ``n_steps`` macro steps from the current time, sampling ``recorder``
        (already bound with ``bind``) every ``recorder.every`` steps."""
        h, algo = self.step_size, self.algorithm
        sample = self._sampler(recorder) if recorder is not None else None
        for k in range(n_steps):
            t0 = self.time
            algo.step(self, t0, h)
            for t in self.transfers:
                t.last = t.current
            self.time = t0 + h
            self.steps_done += 1
            if sample and (k + 1) % recorder.every == 0:
                sample(self.time)

    def recorded_variable(self, var: str) -> tuple[FmuUnit, int]:
        """The unit and value reference of ``component.variable``, which must be a Real
        (CoSimulationError otherwise): checked before a run starts."""
        comp, _, name = var.partition(".")
        unit = self._unit(comp, f"recorded variable {var}")
        variable = unit.variable(name)
        if variable.type != "Real":
            raise CoSimulationError(
                f"recorded variable {var} is a {variable.type}: only Real variables are recorded"
            )
        return unit, variable.valueReference

    def _sampler(self, recorder: Recorder):
        reads = []  # one fmi2GetReal per FMU: (unit, value reference, column)
        for col, var in enumerate(recorder.variables):
            reads.append((*self.recorded_variable(var), col))
        n = len(recorder.variables)
        readers = self._readers(reads)

        def sample(t):
            row = [0.0] * n
            for read, cols in readers:
                for col, v in zip(cols, read(), strict=True):
                    row[col] = v
            recorder.record(t, row)

        return sample

    def snapshots(self) -> dict:
        """component -> serialized FMU state, to continue another run from it."""
        return {name: u.snapshot() for name, u in self.units.items()}

    def run(
        self,
        stop_time: float,
        step_size: float,
        *,
        algorithm: str | MasterAlgorithm = DEFAULT_ALGORITHM,
        values: dict | None = None,
        recorder: Recorder | None = None,
        start_time: float = 0.0,
        iterations: int = 1,
        initial_states: dict | None = None,
        final_states: bool = False,
    ) -> RunResult:
        """Run from ``start_time`` to ``stop_time`` at macro step ``step_size``.

        ``values`` maps component -> {variable: value}, applied over the system's
        parameter bindings.  ``initial_states`` maps component -> serialized FMU state
        (from a previous run's ``states``) to continue from; ``final_states`` asks for
        them at the end.  Raises CoSimulationError (with ``partial`` results) if an FMU
        fails.
        """
        if not step_size > 0:
            raise CoSimulationError(f"step size must be > 0 (got {step_size})")
        n_steps = round((stop_time - start_time) / step_size)
        if (
            n_steps < 1
            or abs(n_steps * step_size - (stop_time - start_time)) > 1e-9 * step_size * n_steps
        ):
            raise CoSimulationError(
                f"stop_time - start_time = {stop_time - start_time} must be a positive multiple of the step {step_size}"
            )
        recorder = recorder or Recorder([])
        recorder.reset()
        sample = self._sampler(recorder)
        algo = make_algorithm(algorithm, iterations)
        began = wallclock.perf_counter()
        self.steps_done = 0
        try:
            self.start(
                step_size,
                algorithm=algo,
                values=values,
                start_time=start_time,
                initial_states=initial_states,
            )
            sample(start_time)
            self.advance(n_steps, recorder)
        except CoSimulationError as err:
            t_rec, rec = recorder.arrays() if recorder.keep else (np.array([]), {})
            err.partial = RunResult(
                t_rec,
                rec,
                [],
                algo.name,
                step_size,
                self.steps_done,
                wallclock.perf_counter() - began,
                str(err),
            )
            raise
        t_rec, rec = recorder.arrays() if recorder.keep else (np.array([]), {})
        return RunResult(
            t_rec,
            rec,
            self._read_bonds(),
            algo.name,
            step_size,
            n_steps,
            wallclock.perf_counter() - began,
            guids={name: u.guid for name, u in self.units.items()},
            states=self.snapshots() if final_states else {},
        )

    def close(self) -> None:
        for unit in self.units.values():
            unit.close()
        self.units = {}
        if self.system.workdir is not None:  # the SSP's extracted files (read_ssp made them)
            shutil.rmtree(self.system.workdir, ignore_errors=True)
            self.system.workdir = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
