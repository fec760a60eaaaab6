"""The native FMUs beside the PythonFMU pair: one macro step in a C host and in our
master, side by side.

    python bench/native_pair.py [--steps 4000] [--periods 100] [--repeats 5]

* C host (bench/c/step_timer.c, no Python of its own; the PythonFMU pair's library starts
  one): fmi2DoStep of each FMU at H = T_m/16 with 8 RK4 sub-steps, inputs at their start
  values, after 200 warm-up steps.
* Our master (FMPy): the coupled system of each pair's SSP (build/PRHTS.ssp,
  build/PRHTS-native.ssp) for ``--periods`` mesh periods at the default algorithm.
Interleaved rounds; medians and ratios.
"""

import argparse
import re
import statistics
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from fmu import export_library  # noqa: E402
from orchestration.cosim import CoSimulation, Recorder, run_values  # noqa: E402
from prhts import SystemParams  # noqa: E402

PAIRS = {
    "PythonFMU": (ROOT / "build" / "fmu", "", ROOT / "build" / "PRHTS.ssp"),
    "native": (ROOT / "build" / "fmu-native", "Native", ROOT / "build" / "PRHTS-native.ssp"),
}
MODELS = ("PlanetaryGearTrain", "TorqueConverter")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=4000)
    parser.add_argument("--periods", type=int, default=100)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    params = SystemParams()
    h = params.gear.mesh_period / 16
    tmp = Path(tempfile.mkdtemp(prefix="prhts_bench_native_"))
    timer = tmp / "step_timer"
    cc = export_library.compiler()
    src = ROOT / "bench" / "c" / "step_timer.c"
    subprocess.run(
        [cc, "-O2", f"-I{export_library.EXPORT}", str(src), "-o", str(timer), "-ldl"], check=True
    )
    hosts = {}
    for variant, (folder, suffix, _) in PAIRS.items():
        for model in MODELS:
            ident = model + suffix
            where = tmp / ident
            with zipfile.ZipFile(folder / f"{ident}.fmu") as z:
                z.extractall(where)
            guid = re.search(r' guid="([^"]+)"', (where / "modelDescription.xml").read_text())[1]
            binary = where / "binaries" / "linux64" / f"{ident}.so"
            hosts[(variant, model)] = [str(timer), str(binary), (where / "resources").as_uri()]
            hosts[(variant, model)] += [guid, repr(h), "200", str(args.steps)]
    sims = {v: CoSimulation.from_ssp(ssp) for v, (_, _, ssp) in PAIRS.items()}
    values = run_values(params, 16)
    stop = args.periods * params.gear.mesh_period

    def c_host(cmd):
        out = subprocess.run(cmd, capture_output=True, text=True, check=True).stdout
        return float(out.split()[-1])

    def master(sim):
        t0 = time.perf_counter()
        sim.run(stop, h, values=values, recorder=Recorder(["gear.x"], every=16))
        return (time.perf_counter() - t0) / (args.periods * 16) * 1e6

    samples = {k: [] for k in [*hosts, *(("master", v) for v in sims)]}
    for sim in sims.values():  # pay loading and compilation once
        master(sim)
    for _ in range(args.repeats):
        for key, cmd in hosts.items():
            samples[key].append(c_host(cmd))
        for v, sim in sims.items():
            samples[("master", v)].append(master(sim))
    for sim in sims.values():
        sim.close()
    med = {k: statistics.median(s) for k, s in samples.items()}
    print(f"macro step H = T_m/16 (8 RK4 sub-steps); medians of {args.repeats} interleaved rounds")
    for model in MODELS:
        py, nat = med[("PythonFMU", model)], med[("native", model)]
        print(
            f"  C host, {model:20s} PythonFMU {py:9.2f} us   native {nat:9.2f} us   ratio {py / nat:6.1f}"
        )
    py, nat = med[("master", "PythonFMU")], med[("master", "native")]
    print(
        f"  our master, coupled pair         PythonFMU {py:9.2f} us   native {nat:9.2f} us   ratio {py / nat:6.1f}"
    )


if __name__ == "__main__":
    main()
