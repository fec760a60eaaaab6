"""Resident memory over many instantiate / initialise / step / FMU state / free cycles of
each FMU (the state taken, serialized, deserialized, restored and freed; bytes that are not
a state refused).

    python bench/fmu_instances.py [--cycles 1000] [--fmu-dir build/fmu] [--every 100]

Every tenth cycle (``--fail-every``; 0: none) fails on purpose (a parameter out of range
at initialisation, then a refused doStep), so failed instances are freed too.  Prints the RSS every ``--every``
cycles and the mean growth per cycle over the second half of the run (the first cycles
fill caches: imports, the extracted FMU, compiled code).
"""

import argparse
import gc
import os
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from fmpy import extract, read_model_description  # noqa: E402
from fmpy.fmi1 import FMICallException  # noqa: E402

from tests.fuzz_fmus import _Instance  # noqa: E402 - keeps no callbacks after free

BAD = {"PlanetaryGearTrain": {"J_sun": -1.0}, "TorqueConverter": {"J_pump": -1.0}}


def rss_kib() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") // 1024


def cycle(md, directory, model: str, fail: bool) -> None:
    inst = _Instance(md, directory, "bench")
    fmu, vr = inst.fmu, {v.name: v.valueReference for v in md.modelVariables}
    try:
        fmu.setupExperiment(startTime=0.0)
        fmu.enterInitializationMode()
        for name, value in (BAD[model] if fail else {}).items():
            fmu.setReal([vr[name]], [value])
        fmu.exitInitializationMode()
        fmu.doStep(0.0, 1.5e-5)
        fmu.getReal([v.valueReference for v in md.modelVariables if v.causality == "output"])
        state = fmu.getFMUstate()
        restored = fmu.deSerializeFMUstate(fmu.serializeFMUstate(state))
        fmu.setFMUstate(restored)
        fmu.freeFMUstate(state)
        fmu.freeFMUstate(restored)
        try:
            fmu.deSerializeFMUstate(b"not a state")
        except FMICallException:
            pass
        fmu.terminate()
    except FMICallException:
        try:
            fmu.doStep(0.0, 1.5e-5)  # refused: not initialised
        except FMICallException:
            pass
    inst.free()


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=1000)
    parser.add_argument("--fmu-dir", type=Path, default=ROOT / "build" / "fmu")
    parser.add_argument("--every", type=int, default=100)
    parser.add_argument("--fail-every", type=int, default=10)
    args = parser.parse_args(argv)
    for model in ("PlanetaryGearTrain", "TorqueConverter"):
        path = str(args.fmu_dir / f"{model}.fmu")
        md, directory = read_model_description(path), extract(path)
        samples = []
        start = time.perf_counter()
        for i in range(1, args.cycles + 1):
            cycle(md, directory, model, fail=args.fail_every > 0 and i % args.fail_every == 0)
            if i % args.every == 0 or i == 1:
                gc.collect()
                samples.append((i, rss_kib()))
                print(f"{model:18s} cycle {i:5d}  RSS {samples[-1][1] / 1024:8.1f} MiB", flush=True)
        half = [s for s in samples if s[0] >= args.cycles // 2]
        (i0, r0), (i1, r1) = half[0], half[-1]
        per_cycle = (r1 - r0) / max(i1 - i0, 1)
        print(
            f"{model}: {per_cycle:.2f} KiB per cycle over cycles {i0}-{i1} "
            f"({(time.perf_counter() - start) / args.cycles * 1e3:.1f} ms per cycle)"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
