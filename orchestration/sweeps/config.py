"""A sweep's definition: the swept parameter, its grid, the engine and run settings.

``SweepConfig.manifest()`` is what makes two sweeps the same (a resumed sweep must match).
"""

import dataclasses
import functools
import hashlib
import os
from pathlib import Path

import numpy as np

from prhts import GearTrainParams, SystemParams, TorqueConverterParams
from prhts.engine import phase_steps
from prhts.parameters import unknown_parameter

from ..cosim.master import ALGORITHMS
from ..cosim.ssp import require_ssp
from ..cosim.system import run_values, ssp_values
from ..defaults import DEFAULT_ALGORITHM, DEFAULT_SSP, DEFAULT_STEPS_PER_PERIOD, REFERENCE_STEPS
from ..errors import CoSimulationError
from ..parameter_options import (  # noqa: F401
    INTEGER_PARAMETERS,
    effective_changes,
    parameter_changes,
    parse_set,
)
from .point import ENGINES, PointSpec

CONTINUATION = ("none", "up", "down", "both")


@dataclasses.dataclass
class SweepConfig:
    parameter: str
    start: float
    stop: float
    points: int
    engine: str = "cosim"
    base: dict = dataclasses.field(default_factory=dict)
    transient: int = 800
    record: int = 200
    continuation: str = "none"
    lle_periods: int = 0
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD
    algorithm: str = DEFAULT_ALGORITHM
    ssp: str = DEFAULT_SSP
    max_transient: int | None = None  # None: 5 x transient
    section_phase: float = 0.0  # the Poincaré section at t = (k + section_phase) T_m
    # the parameter values the SSP's bindings set (co-simulation): data, under ``base``
    from_ssp: dict = dataclasses.field(default_factory=dict, init=False)
    # the start values edited in the SSP (co-simulation): the FMUs start from them
    # (orchestration/cosim/system.py edited_start_values)
    ssp_starts: dict = dataclasses.field(default_factory=dict, init=False)

    def __post_init__(self):
        if self.max_transient is None:
            self.max_transient = 5 * self.transient
        if self.engine == "cosim" and Path(self.ssp).is_file():
            self.from_ssp, self.ssp_starts = ssp_values(self.ssp)

    def validate(self) -> None:
        names = {f.name for f in dataclasses.fields(GearTrainParams)} | {
            f.name for f in dataclasses.fields(TorqueConverterParams)
        }
        if self.parameter not in names:
            raise CoSimulationError(f"--param: {unknown_parameter(self.parameter)}")
        if not (np.isfinite(self.start) and np.isfinite(self.stop)) or not self.start < self.stop:
            raise CoSimulationError(
                f"--range: start must be below stop (got {self.start} .. {self.stop})"
            )
        if self.points < 2:
            raise CoSimulationError(f"--points must be >= 2 (got {self.points})")
        _check_size(self.points, self.max_transient, self.record, self.lle_periods)
        if self.parameter in INTEGER_PARAMETERS:
            self._check_integer_grid()
        if self.engine not in ENGINES:
            raise CoSimulationError(
                f"--engine must be one of {', '.join(ENGINES)} (got {self.engine!r})"
            )
        if self.continuation not in CONTINUATION:
            raise CoSimulationError(
                f"--continuation must be one of {', '.join(CONTINUATION)} (got {self.continuation!r})"
            )
        if self.transient < 0 or self.record < 40:
            raise CoSimulationError(
                f"--transient must be >= 0 and --record >= 40 (got {self.transient}, {self.record})"
            )
        if self.max_transient < self.transient:
            raise CoSimulationError(
                f"--max-transient must be >= --transient (got {self.max_transient} < {self.transient})"
            )
        if self.steps_per_period < 1 or REFERENCE_STEPS % self.steps_per_period:
            raise CoSimulationError(
                f"--steps-per-period must divide {REFERENCE_STEPS} (got {self.steps_per_period})"
            )
        steps = REFERENCE_STEPS if self.engine == "monolithic" else self.steps_per_period
        try:
            phase_steps(self.section_phase, steps)
        except (ValueError, TypeError) as err:  # (cosim: of --steps-per-period)
            raise CoSimulationError(f"--section-phase {err}") from None
        if self.algorithm not in ALGORITHMS:
            raise CoSimulationError(f"unknown algorithm {self.algorithm!r}")
        if self.engine == "cosim":
            require_ssp(self.ssp)
        for name in self.base:
            if name not in names:
                raise CoSimulationError(f"--set: {unknown_parameter(name)}")
        if self.parameter in self.base:
            raise CoSimulationError(
                f"--set {self.parameter} conflicts with the swept parameter {self.parameter}"
            )
        if self.lle_periods < 0 or 0 < self.lle_periods < 10:
            raise CoSimulationError(
                f"--lle must be 0 (off) or at least 10 periods (got {self.lle_periods})"
            )
        if self.record < 100 and not self.lle_periods:
            raise CoSimulationError(
                f"--record must be >= 100 for the 0-1 test unless --lle is given (got {self.record})"
            )
        # every grid value must give a valid parameter set; one without an operating point
        # fails alone, and the sweep goes on
        for value in (self.start, self.stop):
            try:
                params = SystemParams().replace(
                    **self.fixed(), **{self.parameter: self._cast(value)}
                )
            except (ValueError, ArithmeticError) as err:
                raise CoSimulationError(str(err)) from None
        if self.ssp_starts:  # an edited start value the FMUs cannot be given: refused now
            try:
                run_values(params, self.steps_per_period, self.ssp_starts)
            except (ValueError, ArithmeticError):  # (no operating point: that point fails)
                pass

    def _check_integer_grid(self) -> None:
        """An integer parameter's grid of repeated values (1, 2, 2, 2, 3) is refused."""
        grid = self.grid()
        distinct = len(set(grid))
        if distinct < len(grid):
            shown = ", ".join(map(str, grid[:12])) + (", ..." if len(grid) > 12 else "")
            raise CoSimulationError(
                f"--param {self.parameter} is an integer: --range {self.start:g} {self.stop:g} "
                f"--points {self.points} repeats values ({shown}); give --points {distinct} "
                "or fewer"
            )

    def fixed(self) -> dict:
        """The parameters every point shares: the SSP's values under ``base`` (--set
        wins), the swept one left out."""
        merged = {**self.from_ssp, **self.base}
        return {k: v for k, v in merged.items() if k != self.parameter}

    def _cast(self, value):
        return int(round(value)) if self.parameter in INTEGER_PARAMETERS else float(value)

    def grid(self) -> list:
        return [self._cast(v) for v in np.linspace(self.start, self.stop, self.points)]

    def branches(self) -> dict:
        """branch name -> values in the order they are computed."""
        grid = self.grid()
        if self.continuation == "none":
            return {"fresh": grid}
        out = {}
        if self.continuation in ("up", "both"):
            out["up"] = grid
        if self.continuation in ("down", "both"):
            out["down"] = grid[::-1]
        return out

    def spec(self, value) -> PointSpec:
        return PointSpec(
            self.parameter,
            value,
            tuple(sorted(self.fixed().items())),
            self.engine,
            self.transient,
            self.record,
            self.lle_periods,
            self.steps_per_period,
            self.algorithm,
            str(Path(self.ssp).resolve()),
            self.max_transient,
            self.section_phase,
        )

    def manifest(self) -> dict:
        """What makes two sweeps the same: settings, the SSP's content (not its path), and
        the code that computes a point (the model, the analysis, the engines)."""
        d = dataclasses.asdict(self)
        # settings added later are the identity only when not at their default (which is
        # what every sweep before them computed): earlier sweeps still resume
        if not self.ssp_starts:
            del d["ssp_starts"]
        if not self.section_phase:
            del d["section_phase"]
        # a --set equal to the value it replaces is no difference (as if not given)
        d["base"] = effective_changes(self.base, self.from_ssp)
        d["code"] = code_digest()
        d["ssp"] = (
            hashlib.sha256(Path(self.ssp).read_bytes()).hexdigest()
            if self.engine == "cosim"
            else ""
        )
        if self.engine == "monolithic":
            d["steps_per_period"], d["algorithm"] = REFERENCE_STEPS, "rk4"
        return d


@functools.cache
def code_digest() -> str:
    """Hash of the sources a point's result depends on: all of prhts (equations, integrators,
    analysis), the co-simulation engine and the point computation; an edit of any of them
    makes earlier results another sweep's."""
    from prhts._jit_cache import sources_digest

    here = Path(__file__).resolve().parent
    digest = hashlib.sha256(sources_digest().encode())
    for path in sorted([here / "point.py", *(here.parent / "cosim").glob("*.py")]):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


MAX_POINTS = 1_000_000  # points of one sweep (a larger one: several sweeps, or a cluster)
MAX_PERIODS = 10**9  # mesh periods of one point (about a day of the monolithic kernel)


def _check_size(points: int, transient: int, record: int, lle: int) -> None:
    """Refuse, before anything is allocated, a sweep too large for this machine."""
    if points > MAX_POINTS:
        raise CoSimulationError(f"--points must be at most {MAX_POINTS} (got {points})")
    periods = transient + record + 2 * lle  # the exponent aligns for as long as it counts
    if periods > MAX_PERIODS:
        raise CoSimulationError(
            f"--max-transient + --record + 2 x --lle must be at most {MAX_PERIODS} mesh periods "
            f"per point (got {periods})"
        )
    need = points * record * 2 * 8  # x and dx/dtau at the section, float64
    try:
        memory = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # (not POSIX)
        memory = None
    if memory and need > memory / 2:
        raise CoSimulationError(
            f"--points x --record = {points * record} section points need {need / 2**30:.3g} "
            f"GiB, more than half of this machine's {memory / 2**30:.3g} GiB"
        )
