"""Master algorithms as small strategy objects: one macro step of the coupled FMUs each.

* ``Jacobi``: every FMU steps from the outputs of the others at t, held over the step.
* ``GaussSeidel``: the FMUs step one after the other, each from the newest outputs (in
  the order of the components in the system, or reversed).
* ``Extrapolation``: Jacobi, plus each input ramps over the step with the slope of its
  last two exchanged values (the FMUs' first-order hold, set by
  fmi2SetRealInputDerivatives): second order instead of first.
* ``Iterative``: predictor-corrector waveform relaxation with rollback: the extrapolated
  step is taken, the outputs at t + H give each input's slope over the step, every FMU
  is restored (fmi2SetFMUstate) and steps again; ``iterations`` corrector passes.
* ``DelayedFeedthrough``: the data flow of libcosim's fixed-step algorithm (and ecos):
  every connected output is read before any input is set, so a feedthrough output
  reaches its target one step late.  For reproducing those hosts, not for accuracy.

Outputs that depend directly on inputs (declared in the model structure) are read after
those inputs are set, so direct feedthrough is resolved at every exchange (except by
``DelayedFeedthrough``, on purpose).
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Protocol

from ..errors import CoSimulationError


class CoupledFMUs(Protocol):
    """What an algorithm steps: the master (master.CoSimulation) as the algorithms see it.
    A protocol, not the master's class: the master imports the algorithms, not the reverse."""

    units: dict  # component name -> FmuUnit
    transfers: list  # one per connection: source and target unit, the value exchanged

    def exchange(self, transfers: list, rate_mode: str, h: float) -> None: ...

    def read(self, transfers: list) -> dict: ...

    def write(self, entries: Iterable) -> None: ...


class MasterAlgorithm:
    """One macro step from t0 to t0 + h of every FMU of ``sim``."""

    name = ""
    needs_rates = False  # sets input derivatives: needs FMUs that interpolate their inputs

    def step(self, sim: CoupledFMUs, t0: float, h: float) -> None:
        raise NotImplementedError


class Jacobi(MasterAlgorithm):
    name = "jacobi"

    def step(self, sim, t0, h):
        sim.exchange(sim.transfers, "hold", h)
        for unit in sim.units.values():
            unit.do_step(t0, h)


class GaussSeidel(MasterAlgorithm):
    def __init__(self, reverse: bool = False):
        self.reverse = reverse
        self.name = "gauss-seidel-reverse" if reverse else "gauss-seidel"

    def step(self, sim, t0, h):
        order = list(sim.units.values())
        if self.reverse:
            order.reverse()
        sim.exchange(sim.transfers, "hold", h)
        for i, unit in enumerate(order):
            unit.do_step(t0, h)
            later = {id(u) for u in order[i + 1 :]}
            sim.exchange(
                [t for t in sim.transfers if t.source is unit and id(t.target) in later], "hold", h
            )


class Extrapolation(MasterAlgorithm):
    name = "extrapolation"
    needs_rates = True

    def step(self, sim, t0, h):
        sim.exchange(sim.transfers, "extrapolate", h)
        for unit in sim.units.values():
            unit.do_step(t0, h)


class Iterative(MasterAlgorithm):
    name = "iterative"
    needs_rates = True

    def __init__(self, iterations: int = 1):
        if iterations < 1:
            raise CoSimulationError(f"iterative: iterations must be >= 1 (got {iterations})")
        self.iterations = iterations

    def step(self, sim, t0, h):
        sim.exchange(sim.transfers, "extrapolate", h)
        units = list(sim.units.values())
        states = [(u, u.get_state()) for u in units]
        starts = [t.current for t in sim.transfers]
        try:
            for unit in units:
                unit.do_step(t0, h)
            for _ in range(self.iterations):
                self._correct(sim, states, starts, t0, h)
        finally:
            for u, s in states:
                u.free_state(s)

    @staticmethod
    def _correct(sim, states, starts, t0, h):
        """One corrector pass: slopes from the predicted end values, roll back, re-step."""
        ends = sim.read(sim.transfers)
        for u, s in states:
            u.set_state(s, t0)
        sim.write(
            (t, v0, (ends[id(t)] - v0) / h) for t, v0 in zip(sim.transfers, starts, strict=True)
        )
        for t, v0 in zip(sim.transfers, starts, strict=True):
            t.current = v0
        for u, _ in states:
            u.do_step(t0, h)


class DelayedFeedthrough(MasterAlgorithm):
    name = "delayed-feedthrough"

    def step(self, sim, t0, h):
        values = sim.read(sim.transfers)
        sim.write((t, values[id(t)], 0.0) for t in sim.transfers)
        for unit in sim.units.values():
            unit.do_step(t0, h)


# the algorithms a user picks by name (CLI, sweeps); DelayedFeedthrough is for interop checks
ALGORITHMS = ("jacobi", "gauss-seidel", "gauss-seidel-reverse", "extrapolation", "iterative")


def make_algorithm(name: str | MasterAlgorithm, iterations: int = 1) -> MasterAlgorithm:
    """The strategy for ``name`` (or ``name`` itself if it is one already)."""
    if isinstance(name, MasterAlgorithm):
        return name
    makers = {
        "jacobi": Jacobi,
        "gauss-seidel": GaussSeidel,
        "gauss-seidel-reverse": lambda: GaussSeidel(reverse=True),
        "extrapolation": Extrapolation,
        "iterative": lambda: Iterative(iterations),
        "delayed-feedthrough": DelayedFeedthrough,
    }
    if name not in makers:
        raise CoSimulationError(f"unknown algorithm {name!r} (choose from {', '.join(ALGORITHMS)})")
    return makers[name]()
