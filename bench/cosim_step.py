"""Cost of one co-simulation macro step against the monolithic RK4.

    python bench/cosim_step.py [--periods 100] [--repeats 5] [--ssp build/PRHTS.ssp]
                               [--native-ssp build/PRHTS-native.ssp]

* co-simulation at the master's default (extrapolation, H = T_m/16, 8 RK4 sub-steps per
  FMU) through the PythonFMU pair, its equations compiled by numba (the default when numba
  is importable; the one FMI front end calls them in C, no Python per macro step), and
  forced to plain Python (FMU parameter ``compiled = false``);
* the same through the native pair (the same front end over the generated C);
* monolithic: the numba RK4 reference over the same interval (8 steps per macro step).
Each round runs every contender once (interleaved); medians over the rounds, ratios to
the monolithic reference.
"""

import argparse
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import numpy as np  # noqa: E402

from orchestration.cosim import CoSimulation, Recorder, read_ssp, run_values  # noqa: E402
from prhts import SystemParams, system  # noqa: E402
from prhts import monolithic as mono  # noqa: E402

M = 16  # macro steps per mesh period: the master's default H = T_m/16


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


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--periods", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--ssp", type=Path, default=ROOT / "build" / "PRHTS.ssp")
    parser.add_argument("--native-ssp", type=Path, default=ROOT / "build" / "PRHTS-native.ssp")
    args = parser.parse_args()
    params = SystemParams()
    period = params.gear.mesh_period
    steps = args.periods * M
    stop = args.periods * period
    compiled_values = run_values(params, M)
    plain_values = {c: {**v, "compiled": False} for c, v in compiled_values.items()}
    with tempfile.TemporaryDirectory() as tmp:
        with (
            CoSimulation(read_ssp(args.ssp, Path(tmp) / "ssp")) as sim,
            CoSimulation(read_ssp(args.native_ssp, Path(tmp) / "native")) as native,
        ):

            def cosim(master, values):
                def run():
                    rec = Recorder(["gear.x"], every=M)
                    master.run(
                        stop, period / M, algorithm="extrapolation", values=values, recorder=rec
                    )

                return run

            contenders = {
                "monolithic numba RK4 (8 steps per macro step)": monolithic(params, steps),
                "co-simulation, PythonFMU pair, compiled": cosim(sim, compiled_values),
                "co-simulation, native pair": cosim(native, compiled_values),
                "co-simulation, PythonFMU pair, plain Python": cosim(sim, plain_values),
            }
            logs = {}
            for label, run in contenders.items():  # warm up: FMU loading, numba compile/load
                run()
                if "PythonFMU" in label:
                    logs[label] = [
                        text for u in sim.units.values() for _, text in u.log if "RK4" in text
                    ]
            samples = {label: [] for label in contenders}
            for _ in range(args.repeats):
                for label, run in contenders.items():
                    t0 = time.perf_counter()
                    run()
                    samples[label].append((time.perf_counter() - t0) / steps * 1e6)
    med = {label: statistics.median(s) for label, s in samples.items()}
    ref_us = med["monolithic numba RK4 (8 steps per macro step)"]
    print(
        f"macro step H = T_m/{M}, extrapolation, {steps} macro steps; medians of {args.repeats} interleaved rounds"
    )
    for label, us in med.items():
        print(f"  {label:48s} {us:9.2f} us per macro step   {us / ref_us:6.2f} x monolithic")
    for label, texts in logs.items():
        print(f"  FMU logs, {label}:")
        for text in texts:
            print(f"    {text}")


if __name__ == "__main__":
    main()
