"""Cost of one do_step of each FMU called from FMPy, in microseconds.

    python bench/fmu_do_step.py [--steps 2000] [--repeats 5]

Step size T_m / 16 of the default point; medians over repeats, for 1 and 8 RK4 sub-steps.
"""

import argparse
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from orchestration.cosim import FmuUnit  # noqa: E402
from prhts import SystemParams  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    h = SystemParams().gear.mesh_period / 16
    for model in ("PlanetaryGearTrain", "TorqueConverter"):
        path = ROOT / "build" / "fmu" / f"{model}.fmu"
        for substeps in (1, 8):
            samples = []
            for _ in range(args.repeats):
                unit = FmuUnit("bench", path)
                unit.initialize(0.0, {"substeps": substeps})
                t0 = time.perf_counter()
                for k in range(args.steps):
                    unit.fmu.doStep(k * h, h)
                samples.append((time.perf_counter() - t0) / args.steps * 1e6)
                unit.close()
            print(
                f"{model:20s} substeps={substeps}: {statistics.median(samples):8.1f} us per do_step (median of {args.repeats})"
            )


if __name__ == "__main__":
    main()
