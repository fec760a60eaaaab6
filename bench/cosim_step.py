"""Cost of one co-simulation macro step, next to its floor and the monolithic model.

    python bench/cosim_step.py [--periods 40] [--repeats 5]

* co-simulation: both FMUs, all FMI calls of a macro step (outputs, inputs, two doSteps)
  through our master at H = T_m/16, for 8 RK4 sub-steps (default) and for 1;
* floor: two trivial PythonFMU FMUs (do_step does nothing) driven the same way;
* monolithic: the numba RK4 reference over the same interval (8 steps per macro step).
Medians over repeats, measured side by side in one run; ratios to the floor.
"""

import argparse
import statistics
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from orchestration.cosim import CoSimulation, Recorder, run_values, write_prhts_ssp  # noqa: E402
from orchestration.cosim.ssp import Component, Connection, SystemDescription  # noqa: E402
from prhts import SystemParams  # noqa: E402
from prhts import monolithic as mono  # noqa: E402

TRIVIAL = """
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class {name}(Fmi2Slave):
    description = "does nothing: the cost floor of a PythonFMU step"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.a = 0.0
        self.b = 0.0
        self.y1 = 0.0
        self.y2 = 0.0
        for n in ("a", "b"):
            self.register_variable(Real(n, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous, description=n))
        for n in ("y1", "y2"):
            self.register_variable(Real(n, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous, description=n))

    def do_step(self, t, h):
        return True
"""


def trivial_system(tmp: Path) -> SystemDescription:
    from pythonfmu.builder import FmuBuilder

    components = {}
    for name in ("TrivialA", "TrivialB"):
        script = tmp / f"{name}.py"
        script.write_text(textwrap.dedent(TRIVIAL.format(name=name)))
        fmu = FmuBuilder.build_FMU(script, dest=tmp, needsExecutionTool=False)
        components[name] = Component(name, str(fmu))
    conns = [
        Connection("TrivialA", "y1", "TrivialB", "a"),
        Connection("TrivialA", "y2", "TrivialB", "b"),
        Connection("TrivialB", "y1", "TrivialA", "a"),
        Connection("TrivialB", "y2", "TrivialA", "b"),
    ]
    return SystemDescription("floor", components, conns)


def median_us_per_step(run, steps, repeats):
    samples = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run()
        samples.append((time.perf_counter() - t0) / steps * 1e6)
    return statistics.median(samples)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--periods", type=int, default=40)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    params = SystemParams()
    period = params.gear.mesh_period
    m = 16
    steps = args.periods * m
    results = {}
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        with CoSimulation(trivial_system(tmp)) as floor:
            results["floor: two trivial PythonFMU FMUs"] = median_us_per_step(
                lambda: floor.run(steps * 1e-3, 1e-3, recorder=Recorder([])), steps, args.repeats
            )
        ssp = write_prhts_ssp(tmp / "PRHTS.ssp", ROOT / "build" / "fmu")
        with CoSimulation.from_ssp(ssp) as sim:
            for algorithm in ("jacobi", "extrapolation"):
                for sub in (8, 1):
                    values = run_values(params, m)
                    for comp in values.values():
                        comp["substeps"] = sub
                    results[f"co-simulation {algorithm}, {sub} RK4 sub-steps"] = median_us_per_step(
                        lambda values=values, algorithm=algorithm: sim.run(
                            args.periods * period,
                            period / m,
                            algorithm=algorithm,
                            values=values,
                            recorder=Recorder(["gear.x"], every=m),
                        ),
                        steps,
                        args.repeats,
                    )
    mono.simulate(params, periods=1)  # compile first
    results["monolithic numba RK4 (8 steps)"] = median_us_per_step(
        lambda: mono.simulate(
            params, periods=args.periods * 10, steps_per_period=128, record_every=128
        ),
        steps * 10,
        args.repeats,
    )
    floor_us = results["floor: two trivial PythonFMU FMUs"]
    print(f"macro step H = T_m/{m}, {steps} macro steps, median of {args.repeats}")
    for label, us in results.items():
        print(f"{label:48s} {us:9.2f} us per macro step   {us / floor_us:7.2f} x floor")


if __name__ == "__main__":
    main()
