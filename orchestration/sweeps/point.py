"""One sweep point, computed on a worker: run to the attractor, sample the Poincaré
section, classify.  Written once against the engine interface (``prhts.engine``), so
both engines give the same record."""

from __future__ import annotations

import atexit
import dataclasses
import threading
import time
from dataclasses import dataclass, field

import numpy as np

from prhts import SystemParams
from prhts.analysis import classify
from prhts.analysis.floquet import attracting_orbit
from prhts.analysis.lyapunov import largest_lyapunov
from prhts.analysis.settle import settle
from prhts.engine import Engine, MonolithicEngine, phase_steps, shift_phase

from ..defaults import REFERENCE_STEPS

ENGINES = ("cosim", "monolithic")


@dataclass(frozen=True)
class PointSpec:
    """Everything a worker needs; plain data so it travels to any Dask worker."""

    parameter: str
    value: float
    base: tuple  # ((name, value), ...) other parameter changes
    engine: str
    transient: int
    record: int
    lle_periods: int
    steps_per_period: int  # macro steps per mesh period (cosim)
    algorithm: str
    ssp: str
    max_transient: int = 0  # the transient extends until the section settles, up to this
    section_phase: float = 0.0  # the section at t = (k + section_phase) T_m

    def params(self) -> SystemParams:
        return SystemParams().replace(**dict(self.base), **{self.parameter: self.value})


@dataclass
class PointResult:
    """The record of one point; the store and the NetCDF file take their fields from here."""

    value: float
    x: np.ndarray  # Poincaré points of x
    x_dot: np.ndarray
    label: str = "failed"
    period: int = 0
    period_residual: float = float("nan")
    k01: float = float("nan")
    lle: float = float("nan")
    criteria_agree: bool = True
    transient: int = 0  # periods discarded before the section
    settled: bool = False  # whether the section settled within the maximum transient
    # how the label was decided: "window" (the section settled), "floquet" (the reference's
    # section had not, and a stable orbit it converges to was found: floquet.attracting_orbit)
    settled_by: str = ""
    error: str = ""
    wall_time: float = 0.0
    guids: dict = field(default_factory=dict)
    final_state: dict = field(default_factory=dict)  # {"y": state} for continuation

    @classmethod
    def failed(cls, value: float, record: int, error: str, wall_time: float = 0.0):
        empty = np.full(record, np.nan)
        return cls(value, empty, empty.copy(), error=error, wall_time=wall_time)


# the per-point scalars (everything but the arrays and the continuation state)
META_FIELDS = tuple(
    f.name for f in dataclasses.fields(PointResult) if f.name not in ("x", "x_dot", "final_state")
)

# One co-simulation (two loaded FMU instances) per worker thread and SSP: loading is paid
# once per thread, and two threads never share FMU instances.
_LOCAL = threading.local()


def _simulation(ssp: str):
    from ..cosim.master import CoSimulation

    cache = _LOCAL.__dict__.setdefault("simulations", {})
    if ssp not in cache:
        sim = cache[ssp] = CoSimulation.from_ssp(ssp)
        # kept for the worker's life; freed (instances, extracted files) when it exits
        atexit.register(sim.close)
    return cache[ssp]


def make_engine(spec: PointSpec, params: SystemParams) -> Engine:
    """The engine the spec names, at ``params``, on its operating point."""
    if spec.engine == "monolithic":
        return MonolithicEngine(params, REFERENCE_STEPS)
    from ..cosim.engine import CoSimEngine

    return CoSimEngine(
        spec.ssp,
        params,
        steps_per_period=spec.steps_per_period,
        algorithm=spec.algorithm,
        simulation=_simulation(spec.ssp),
    )


def _at_period_start(params: SystemParams, y: np.ndarray, spec: PointSpec) -> np.ndarray:
    """The monolithic state ``y`` of the section at ``spec.section_phase`` carried on to
    the next t = k T_m, where the Floquet shooting's period map starts (an orbit of the
    one section is an orbit of the other, of the same period)."""
    if not spec.section_phase:
        return y
    engine = MonolithicEngine(params, REFERENCE_STEPS)
    shift_phase(engine, spec.section_phase)  # to t = phase T_m, then its state is y
    engine.set_state(y)
    engine.advance_steps(REFERENCE_STEPS - phase_steps(spec.section_phase, REFERENCE_STEPS))
    return engine.get_state()


def compute_point(spec: PointSpec, start: dict | None = None) -> PointResult:
    """Run one point; never raises: a failure comes back as label 'failed' + error."""
    began = time.perf_counter()
    try:
        params = spec.params()
        engine = make_engine(spec, params)
        shift_phase(engine, spec.section_phase)
        run = settle(
            engine,
            spec.transient,
            spec.record,
            max(spec.max_transient, spec.transient),
            None if not start else np.asarray(start["y"]),
        )
        sec = run.section
        final = engine.get_state()
        if not (np.all(np.isfinite(sec.x)) and np.all(np.isfinite(final))):
            raise ValueError("the response diverged (non-finite state)")
        lle = None
        if spec.lle_periods:
            # seeded by the point, so a redone point is bit-identical
            lle = largest_lyapunov(engine, periods=spec.lle_periods, seed=7).exponent
        c = classify(sec.x, sec.x_dot, lle)
        settled, settled_by = run.settled, "window" if run.settled else ""
        if not settled and spec.engine == "monolithic" and c.period > 0:
            orbit = attracting_orbit(params, _at_period_start(params, final, spec), c.period)
            if orbit is not None:
                c = dataclasses.replace(
                    c,
                    label=f"P{orbit.periods}",
                    period=orbit.periods,
                    period_residual=orbit.residual,
                )
                settled, settled_by = True, "floquet"
        guids = (
            {u.name: u.guid for u in engine.sim.units.values()} if spec.engine == "cosim" else {}
        )
        return PointResult(
            spec.value,
            sec.x,
            sec.x_dot,
            c.label,
            c.period,
            c.period_residual,
            c.k01,
            c.lle,
            c.criteria_agree,
            run.transient,
            settled,
            settled_by,
            "",
            time.perf_counter() - began,
            guids,
            {"y": final},
        )
    except Exception as err:  # noqa: BLE001 - a failed point is recorded, the sweep goes on
        message = f"{type(err).__name__}: {err}".splitlines()[0]
        return PointResult.failed(spec.value, spec.record, message, time.perf_counter() - began)
