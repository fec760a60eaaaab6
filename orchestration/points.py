"""One sweep point, computed on a worker: run to the attractor, sample the Poincaré
section, classify.  Either engine gives the same record."""

import time
from dataclasses import dataclass, field

import numpy as np

from prhts import SystemParams
from prhts import monolithic as mono
from prhts.analysis import classify
from prhts.analysis.lyapunov import largest_lyapunov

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

    def params(self) -> SystemParams:
        return SystemParams().replace(**dict(self.base), **{self.parameter: self.value})


@dataclass
class PointResult:
    value: float
    x: np.ndarray  # Poincaré points of x (record of them)
    x_dot: np.ndarray
    label: str = "failed"
    period: int = 0
    period_residual: float = float("nan")
    k01: float = float("nan")
    lle: float = float("nan")
    error: str = ""
    wall_time: float = 0.0
    final_state: dict = field(default_factory=dict)  # for continuation: engine-specific
    guids: dict = field(default_factory=dict)
    criteria_agree: bool = True


_SIMULATIONS = {}  # ssp path -> CoSimulation, one per worker process


def _simulation(ssp: str):
    from .master import CoSimulation

    if ssp not in _SIMULATIONS:
        _SIMULATIONS[ssp] = CoSimulation.from_ssp(ssp)
    return _SIMULATIONS[ssp]


def compute_point(spec: PointSpec, start: dict | None = None) -> PointResult:
    """Run one point; never raises: a failure comes back as label 'failed' + error."""
    began = time.perf_counter()
    empty = np.full(spec.record, np.nan)
    try:
        params = spec.params()
        if spec.engine == "monolithic":
            y0 = None if not start else np.asarray(start["y"])
            sec = mono.poincare_section(
                params, transient_periods=spec.transient, periods=spec.record, y0=y0
            )
            x, x_dot = sec["x"][1:], sec["x_dot"][1:]
            lle = None
            if spec.lle_periods:
                lle = largest_lyapunov(params, y0=sec.y_final, periods=spec.lle_periods).exponent
            final, guids = {"y": sec.y_final}, {}
        else:
            from .recorder import Recorder
            from .study import run_values

            sim = _simulation(spec.ssp)
            period = params.gear.mesh_period
            m = spec.steps_per_period
            run = sim.run(
                (spec.transient + spec.record) * period,
                period / m,
                algorithm=spec.algorithm,
                values=run_values(params, m),
                recorder=Recorder(["gear.x", "gear.x_dot"], every=m),
                initial_states=start or None,
                final_states=True,
            )
            x = run["gear.x"][spec.transient + 1 :]
            x_dot = run["gear.x_dot"][spec.transient + 1 :]
            lle, final, guids = None, run.states, run.guids
        c = classify(x, x_dot, lle)
        return PointResult(
            spec.value,
            x,
            x_dot,
            c.label,
            c.period,
            c.period_residual,
            c.k01,
            c.lle,
            "",
            time.perf_counter() - began,
            final,
            guids,
        )
    except Exception as err:  # noqa: BLE001 - a failed point is recorded, the sweep goes on
        message = f"{type(err).__name__}: {err}".splitlines()[0]
        return PointResult(
            spec.value, empty, empty, error=message, wall_time=time.perf_counter() - began
        )
