"""The co-simulation as an engine (``prhts.engine.Engine``): the two FMUs under the master.

The dynamic state is the monolithic state vector: the gear-train FMU's integrated states
followed by the torque-converter FMU's.  Both FMUs are this project's: their serialized
FMU state is a JSON document whose ``y`` holds the integrated states (in the order of
``prhts.gear_train`` / ``prhts.torque_converter``) followed by the port-work
quadratures (docs/interop.md).  Setting a state writes those states into each FMU
(port work and input holds kept) and restarts the master's exchange, as a fresh start
does.
"""

from __future__ import annotations

import numpy as np

from prhts import SystemParams
from prhts import gear_train as gt
from prhts import torque_converter as tc
from prhts.engine import Section

from ..defaults import DEFAULT_ALGORITHM, DEFAULT_STEPS_PER_PERIOD
from ..errors import CoSimulationError
from . import fmu_state
from .master import CoSimulation
from .recorder import Recorder
from .system import CONVERTER, GEAR, edited_start_values, run_values


class CoSimEngine:
    """The PRHTS co-simulated through the FMUs of an SSP file, at one parameter set."""

    def __init__(
        self,
        ssp: str,
        params: SystemParams | None = None,
        *,
        steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
        algorithm: str = DEFAULT_ALGORITHM,
        simulation: CoSimulation | None = None,
    ):
        self.ssp = str(ssp)
        self.params = params or SystemParams()
        self.steps_per_period = steps_per_period
        self.algorithm = algorithm
        self._owned = simulation is None
        self.sim = simulation or CoSimulation.from_ssp(self.ssp)
        try:
            # the SSP's edited start values are the run's, as in any SSP tool
            edited = edited_start_values(self.sim.system, self.ssp)
            self._values = run_values(self.params, steps_per_period, edited)
        except CoSimulationError:
            self.close()
            raise
        except ValueError as err:  # e.g. no operating point for these parameters
            self.close()
            raise CoSimulationError(str(err)) from None
        n_gear = gt.n_states(self.params.gear.n_planets)
        self._sizes = {GEAR: n_gear, CONVERTER: tc.N_STATES}
        self._recorder = Recorder(["gear.x", "gear.x_dot"], every=steps_per_period)
        self.reset()

    @property
    def time(self) -> float:
        return self.sim.time

    @property
    def period(self) -> float:
        return self.params.gear.mesh_period

    def reset(self) -> None:
        self._known = None
        self.sim.start(
            self.period / self.steps_per_period, algorithm=self.algorithm, values=self._values
        )

    def advance(self, periods: int, *, sample: bool = True) -> Section:
        if periods < 0:
            raise ValueError(f"periods must be >= 0 (got {periods})")
        rec = self._recorder
        rec.reset()
        self._known = None
        self.sim.advance(periods * self.steps_per_period, rec if sample else None)
        if not sample or not periods:
            return Section(np.empty(0), np.empty(0), np.empty(0))
        t, values = rec.arrays()
        return Section(t, values["gear.x"], values["gear.x_dot"])

    def advance_steps(self, steps: int) -> None:
        """Advance ``steps`` macro steps, unsampled (``prhts.engine.shift_phase``)."""
        if steps < 0:
            raise ValueError(f"steps must be >= 0 (got {steps})")
        self._known = None
        self.sim.advance(steps, None)

    # --- state --------------------------------------------------------------------------
    def _documents(self) -> dict:
        return {name: fmu_state.decode(blob) for name, blob in self.sim.snapshots().items()}

    # The FMU states read by get_state are kept until the engine moves (advance, reset,
    # restore): a Lyapunov loop sets each state it has just read, and reading the FMUs'
    # serialized states costs more than the period it advances.
    def _current(self) -> tuple[dict, np.ndarray]:
        if self._known is None:
            docs = self._documents()
            y = np.array(
                [v for name in (GEAR, CONVERTER) for v in docs[name]["y"][: self._sizes[name]]],
                dtype=float,
            )
            self._known = (docs, y)
        return self._known

    def get_state(self) -> np.ndarray:
        return self._current()[1].copy()

    def set_state(self, y: np.ndarray) -> None:
        y = np.asarray(y, dtype=float)
        total = sum(self._sizes.values())
        if y.shape != (total,):
            raise ValueError(f"state must have {total} entries (got {y.size})")
        docs, current = self._current()
        if np.array_equal(y, current):  # the state it is in: restoring it would only
            self.sim.restart_exchange()  # restart the exchange
            return
        blobs, i = {}, 0
        for name in (GEAR, CONVERTER):
            n = self._sizes[name]
            doc = dict(docs[name], y=[float(v) for v in y[i : i + n]] + docs[name]["y"][n:])
            blobs[name] = fmu_state.encode(doc)
            i += n
        self.restore(blobs)

    def snapshots(self) -> dict:
        """The FMUs' own serialized states (for an exact continuation)."""
        return self.sim.snapshots()

    def restore(self, snapshots: dict) -> None:
        self._known = None
        for name, blob in snapshots.items():
            self.sim.units[name].restore(blob, self.sim.time)
        self.sim.restart_exchange()

    def clone(self) -> CoSimEngine:
        other = CoSimEngine(
            self.ssp,
            self.params,
            steps_per_period=self.steps_per_period,
            algorithm=self.algorithm,
        )
        other.sim.time = self.sim.time  # restore puts each FMU at the master's time
        other.restore(self.snapshots())
        return other

    def close(self) -> None:
        if self._owned:
            self.sim.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
