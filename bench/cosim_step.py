"""Cost of one co-simulation macro step against its floor, and against the monolithic RK4.

    python bench/cosim_step.py [--periods 100] [--repeats 5] [--ssp build/PRHTS.ssp]

* co-simulation at the master's default (extrapolation, H = T_m/16, 8 RK4 sub-steps per
  FMU), the FMUs' RK4 compiled by numba (the default when numba is importable) with the
  export library's native path (fmi2SetReal/GetReal/DoStep served in C, the default),
  with it off (``PRHTS_FMU_NATIVE=0``: every call enters Python, which calls the compiled
  RK4), and forced to plain Python (FMU parameter ``compiled = false``);
* floor: two trivial PythonFMU slaves in FMUs with our export library, as the real ones,
  with the same interface (the real FMUs' input,
  input-rate and output variables, by name), the same connections and the same recorded
  output, run by the same master the same way: the same FMI calls per macro step
  (2 fmi2GetReal, 2 fmi2SetReal, 2 fmi2DoStep), with do_step doing nothing;
* monolithic: the numba RK4 reference over the same interval (8 steps per macro step).
Each round runs every contender once (interleaved); medians over the rounds, ratios to
the floor.
"""

import argparse
import os
import statistics
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402
from fmpy import read_model_description  # noqa: E402

from orchestration.cosim import CoSimulation, Recorder, read_ssp, run_values  # noqa: E402
from orchestration.cosim.ssp import Component, SystemDescription  # noqa: E402
from prhts import SystemParams, system  # noqa: E402
from prhts import monolithic as mono  # noqa: E402

M = 16  # macro steps per mesh period: the master's default H = T_m/16

TRIVIAL = """
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class {name}(Fmi2Slave):
    description = "interface of {model} with a do_step that does nothing: the floor"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        for n in {inputs!r}:
            setattr(self, n, 0.0)
            self.register_variable(Real(n, causality=Fmi2Causality.input, variability=Fmi2Variability.continuous))
        for n in {outputs!r}:
            setattr(self, n, 0.0)
            self.register_variable(Real(n, causality=Fmi2Causality.output, variability=Fmi2Variability.continuous))

    def do_step(self, t, h):
        return True
"""


def floor_system(real: SystemDescription, tmp: Path) -> SystemDescription:
    """Trivial FMUs with the interface of each component of ``real``, same connections."""
    from pythonfmu.builder import FmuBuilder

    from fmu import bundle, export_library
    from fmu.pythonfmu_pair import install_library

    library = export_library.build(tmp / "prhts_fmi2.so")
    components = {}
    for name, comp in real.components.items():
        md = read_model_description(comp.source)
        model = md.coSimulation.modelIdentifier
        by_causality = {
            c: [v.name for v in md.modelVariables if v.causality == c] for c in ("input", "output")
        }
        script = tmp / f"Floor{model}.py"
        script.write_text(
            textwrap.dedent(
                TRIVIAL.format(
                    name=f"Floor{model}",
                    model=model,
                    inputs=by_causality["input"],
                    outputs=by_causality["output"],
                )
            )
        )
        fmu = FmuBuilder.build_FMU(script, dest=tmp, needsExecutionTool=False)
        # the real FMUs' runtime and layout: the slave in a package of its own
        source = bundle.relative_imports(script.read_text(), f"Floor{model}").encode()
        resources = bundle.package_resources(
            f"floor_{model.lower()}", {"__init__.py": b"", "model.py": source}
        )
        install_library(Path(fmu), f"Floor{model}", {"linux64": library}, resources=resources)
        components[name] = Component(name, str(fmu))
    return SystemDescription("floor", components, list(real.connections))


def monolithic(params: SystemParams, macro_steps: int):
    """The reference RK4 over the same interval, from the operating point."""
    pg, pc, y0 = mono.prepare(params)
    dt = params.gear.mesh_period / (8 * M)
    work, row, out = (
        mono.work_buffer(y0.size),
        np.empty(system.N_OUTPUTS),
        np.empty((1, system.N_OUTPUTS)),
    )

    def run():
        mono.advance(y0.copy(), 0.0, dt, 8 * macro_steps, 0, pg, pc, work, row, out)

    return run


def from_python(run):
    """``run`` with the FMUs' native path off (PRHTS_FMU_NATIVE=0, read by each instance
    when it enters Step Complete): the export library calls into Python for every FMI
    call, and Python calls the compiled RK4."""

    def wrapped():
        os.environ["PRHTS_FMU_NATIVE"] = "0"
        try:
            run()
        finally:
            del os.environ["PRHTS_FMU_NATIVE"]

    return wrapped


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--periods", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--ssp", type=Path, default=ROOT / "build" / "PRHTS.ssp")
    args = parser.parse_args()
    params = SystemParams()
    period = params.gear.mesh_period
    steps = args.periods * M
    stop = args.periods * period
    compiled_values = run_values(params, M)
    plain_values = {c: {**v, "compiled": False} for c, v in compiled_values.items()}
    with tempfile.TemporaryDirectory() as tmp:
        real = read_ssp(args.ssp, Path(tmp) / "ssp")
        with (
            CoSimulation(floor_system(real, Path(tmp))) as floor,
            CoSimulation(real) as sim,
        ):

            def cosim(values):
                def run():
                    rec = Recorder(["gear.x"], every=M)
                    sim.run(
                        stop, period / M, algorithm="extrapolation", values=values, recorder=rec
                    )

                return run

            contenders = {
                # (jacobi: the trivial FMUs take no input derivatives, which extrapolation
                # sets; the same exchange otherwise)
                "floor: two trivial PythonFMU FMUs": lambda: floor.run(
                    stop,
                    period / M,
                    algorithm="jacobi",
                    recorder=Recorder(["gear.x"], every=M),
                ),
                "co-simulation, compiled RK4 in the FMUs": cosim(compiled_values),
                "co-simulation, compiled RK4 called from Python": from_python(
                    cosim(compiled_values)
                ),
                "co-simulation, plain-Python RK4 in the FMUs": cosim(plain_values),
                "monolithic numba RK4 (8 steps per macro step)": monolithic(params, steps),
            }
            logs = {}
            for label, run in contenders.items():  # warm up: FMU loading, numba compile/load
                run()
                if label.startswith("co-simulation") and label not in logs:
                    logs[label] = [
                        text for u in sim.units.values() for _, text in u.log if "do_step:" in text
                    ]
            samples = {label: [] for label in contenders}
            for _ in range(args.repeats):
                for label, run in contenders.items():
                    t0 = time.perf_counter()
                    run()
                    samples[label].append((time.perf_counter() - t0) / steps * 1e6)
    med = {label: statistics.median(s) for label, s in samples.items()}
    floor_us = med["floor: two trivial PythonFMU FMUs"]
    print(
        f"macro step H = T_m/{M}, extrapolation, {steps} macro steps; medians of {args.repeats} interleaved rounds"
    )
    for label, us in med.items():
        print(f"  {label:48s} {us:9.2f} us per macro step   {us / floor_us:6.2f} x floor")
    for label, texts in logs.items():
        print(f"  FMU logs, {label}:")
        for text in texts:
            print(f"    {text}")


if __name__ == "__main__":
    main()
