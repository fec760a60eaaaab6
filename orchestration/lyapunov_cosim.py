"""Largest Lyapunov exponent of the co-simulation, from a perturbed second pair of FMUs.

Two CoSimulation instances (two pairs of FMU instances) run the same system side by
side one mesh period at a time.  After each period both pairs' FMU states are taken;
the separation of their integrated states is measured in the same scaled norm as the
monolithic Benettin method (prhts.analysis.lyapunov), its logarithmic growth is
accumulated, and the second pair is put back at distance d0 along the separation before
the next period.  Reading and rescaling the states relies on this project's FMUs, whose
serialized FMU state is the JSON of their integrated state (fmu/slave_support.py).
"""

import json
from dataclasses import dataclass

import numpy as np

from prhts import SystemParams
from prhts.analysis.lyapunov import state_scales
from prhts.monolithic import prepare

from .master import CoSimulation
from .recorder import Recorder
from .study import DEFAULT_ALGORITHM, DEFAULT_STEPS_PER_PERIOD, run_values

ORDER = ("gear", "converter")  # the monolithic state is gear states, then converter states
PORT_STATES = 2  # each FMU appends two port-work quadratures to its state


def _split(blob: bytes):
    state = json.loads(bytes(blob).decode("utf-8"))
    return state, np.array(state["y"][:-PORT_STATES], float)


def _join(state: dict, y: np.ndarray) -> bytes:
    state = dict(state)
    state["y"] = [float(v) for v in y] + state["y"][-PORT_STATES:]
    return json.dumps(state).encode("utf-8")


@dataclass
class CosimLyapunovResult:
    exponent: float  # per unit tau
    exponent_first_half: float
    periods: int


def cosim_largest_lyapunov(
    ssp: str,
    params: SystemParams | None = None,
    *,
    transient: int = 300,
    periods: int = 1000,
    d0: float = 1e-8,
    algorithm: str = DEFAULT_ALGORITHM,
    macro_per_period: int = DEFAULT_STEPS_PER_PERIOD,
) -> CosimLyapunovResult:
    params = params or SystemParams()
    period = params.gear.mesh_period
    h = period / macro_per_period
    values = run_values(params, macro_per_period)
    _, _, y_ref = prepare(params)
    weight = 1.0 / state_scales(params, y_ref)
    sizes = {}
    with CoSimulation.from_ssp(ssp) as a, CoSimulation.from_ssp(ssp) as b:

        def advance(sim, states, k0, n):
            run = sim.run(
                (k0 + n) * period,
                h,
                algorithm=algorithm,
                values=values,
                recorder=Recorder([]),
                start_time=k0 * period,
                initial_states=states,
                final_states=True,
            )
            return run.states

        states_a = advance(a, None, 0, transient) if transient else None
        if states_a is None:
            states_a = advance(a, None, 0, 1)
            transient = 1
        parts = {name: _split(states_a[name]) for name in ORDER}
        for name in ORDER:
            sizes[name] = parts[name][1].size
        # the neighbour: the sun position moved by d0 in the scaled norm
        yb = np.concatenate([parts[name][1] for name in ORDER])
        yb[2] += d0 / weight[2]
        states_b = _recombine(parts, yb, sizes)
        logs = np.empty(periods)
        for k in range(periods):
            k0 = transient + k
            states_a = advance(a, states_a, k0, 1)
            states_b = advance(b, states_b, k0, 1)
            pa = {name: _split(states_a[name]) for name in ORDER}
            pb = {name: _split(states_b[name]) for name in ORDER}
            ya = np.concatenate([pa[n][1] for n in ORDER])
            yb = np.concatenate([pb[n][1] for n in ORDER])
            d = float(np.sqrt(np.sum(((yb - ya) * weight) ** 2)))
            logs[k] = np.log(d / d0)
            states_b = _recombine(pb, ya + (yb - ya) * (d0 / d), sizes)
    tau = params.gear.omega_n * period
    half = periods // 2
    return CosimLyapunovResult(
        float(logs.sum() / (periods * tau)), float(logs[:half].sum() / (half * tau)), periods
    )


def _recombine(parts: dict, y: np.ndarray, sizes: dict) -> dict:
    out, i = {}, 0
    for name in ORDER:
        n = sizes[name]
        out[name] = _join(parts[name][0], y[i : i + n])
        i += n
    return out
