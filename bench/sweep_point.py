"""One sweep point of the main job, co-simulated and monolithic, side by side.

    python bench/sweep_point.py [--transient 400] [--record 100] [--repeats 3] [--omega 1.3]

A point as ``orchestration.sweep`` computes it on a worker (run to the attractor, sample
the Poincaré section, classify), at the main job's settings: 400 transient mesh periods
and 100 recorded ones, co-simulation at the master's default (extrapolation,
H = T_m/16, 8 RK4 sub-steps, the FMUs' RK4 compiled when numba is importable).  Also the
co-simulation with the FMUs forced to their plain-Python RK4 (``PRHTS_FMU_PLAIN=1``), and
with the native pair (``--native-ssp``, C generated from the same equations).
The floor is the same number of macro steps of the matched trivial FMUs of
bench/cosim_step.py: what PythonFMU and the master cost with no model at all.
What a worker pays once (FMU loading, numba compilation or cache loading, the first
operating-point solve) is paid before timing.  Interleaved rounds; medians and ratios.
"""

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from cosim_step import M, floor_system  # noqa: E402

from orchestration.cosim import CoSimulation, Recorder, read_ssp  # noqa: E402
from orchestration.sweeps.point import PointSpec, compute_point  # noqa: E402
from prhts import SystemParams  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--transient", type=int, default=400)
    parser.add_argument("--record", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--omega", type=float, default=1.3)
    parser.add_argument("--ssp", default=str(ROOT / "build" / "PRHTS.ssp"))
    parser.add_argument(
        "--native-ssp",
        default=str(ROOT / "build" / "PRHTS-native.ssp"),
        help="the native pair's SSP (prhts ssp --native); a contender if the file exists",
    )
    args = parser.parse_args()

    def spec(engine, ssp=None):
        return PointSpec(
            "Omega",
            args.omega,
            (),
            engine,
            args.transient,
            args.record,
            0,
            16,
            "extrapolation",
            ssp or args.ssp,
        )

    def plain():
        """The same co-simulation point with the FMUs' plain-Python RK4 (each run resets
        the FMU instances, which choose their RK4 at their first do_step)."""
        os.environ["PRHTS_FMU_PLAIN"] = "1"
        try:
            return compute_point(spec("cosim"))
        finally:
            del os.environ["PRHTS_FMU_PLAIN"]

    tmp = tempfile.TemporaryDirectory()
    floor = CoSimulation(floor_system(read_ssp(args.ssp, Path(tmp.name) / "ssp"), Path(tmp.name)))
    period = SystemParams().replace(Omega=args.omega).gear.mesh_period

    class Floor:
        label = "-"

    def floor_run():
        floor.run(
            (args.transient + args.record) * period,
            period / M,
            algorithm="jacobi",  # (the trivial FMUs take no input derivatives)
            recorder=Recorder(["gear.x", "gear.x_dot"], every=M),
            final_states=False,
        )
        return Floor

    contenders = {
        "monolithic (numba RK4)": lambda: compute_point(spec("monolithic")),
        "co-simulation, compiled RK4 in the FMUs": lambda: compute_point(spec("cosim")),
        "co-simulation, plain-Python RK4 in the FMUs": plain,
        "co-simulation, native FMUs (no Python)": lambda: compute_point(
            spec("cosim", args.native_ssp)
        ),
        "floor: matched trivial FMUs, same macro steps": floor_run,
    }
    if not Path(args.native_ssp).is_file():
        del contenders["co-simulation, native FMUs (no Python)"]
    labels = {}
    for label, run in contenders.items():  # pay the per-worker start-up costs
        result = run()
        if result.label == "failed":
            raise SystemExit(f"{label}: {result.error}")
        labels[label] = result.label
    samples = {label: [] for label in contenders}
    for _ in range(args.repeats):
        for label, run in contenders.items():
            t0 = time.perf_counter()
            run()
            samples[label].append(time.perf_counter() - t0)
    floor.close()
    tmp.cleanup()
    med = {label: statistics.median(s) for label, s in samples.items()}
    mono = med["monolithic (numba RK4)"]
    print(
        f"sweep point Omega = {args.omega}: {args.transient} transient + {args.record} recorded "
        f"mesh periods; medians of {args.repeats} interleaved rounds"
    )
    for label, t in med.items():
        print(f"  {label:46s} {t:8.3f} s  {t / mono:7.2f} x monolithic   ({labels[label]})")


if __name__ == "__main__":
    main()
