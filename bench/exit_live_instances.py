"""Processes that end with compiled-path FMU instances still alive: do they exit cleanly?

    python bench/exit_live_instances.py [--runs 20] [--fmu-dir build/fmu] [--no-cache]

Each run is a child process (FMPy) that makes, initialises, steps and frees each FMU
``--cycles`` times (one refused call each), then instantiates both FMUs with
``compiled = true``, steps them, provokes a few refused calls (unknown value reference, non-finite input,
doStep before initialisation of a second instance), and then returns from its script
without freeing anything: the interpreter exits with the instances alive.  With
PythonFMU 0.7's export binary this aborted ("corrupted double-linked list", SIGABRT) at
exit (docs/pythonfmu_faults.md, fault 2).  By default the compiled code comes from the
per-user disk cache (``PRHTS_FMU_CACHE=1`` in a temporary cache folder: the first run
compiles, the others load), the combination that aborted most often; ``--no-cache``
compiles in every run.  Prints the exit status of every run and the number of bad ones.
"""

import argparse
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent

CHILD = """
import sys
sys.path.insert(0, {tests!r})
from fmpy.fmi1 import FMICallException
from fmu_host import Host

hosts = []
for model, bad in (("PlanetaryGearTrain", "tau_sun"), ("TorqueConverter", "omega_pump")):
    for i in range({cycles}):  # instances made, used, refused and freed first
        cycled = Host({fmu_dir!r} + "/" + model + ".fmu", "cycled")
        cycled.init(compiled=True)
        cycled.fmu.doStep(0.0, 1.5e-5)
        try:
            cycled.set(**{{bad: float("inf")}})
        except FMICallException:
            pass
        cycled.fmu.freeInstance()
    host = Host({fmu_dir!r} + "/" + model + ".fmu", "alive")
    host.init(compiled=True)
    for i in range(20):
        host.fmu.doStep(i * 1.5e-5, 1.5e-5)
    for call in (lambda: host.fmu.getReal([10**6]), lambda: host.set(**{{bad: float("nan")}})):
        try:
            call()
        except FMICallException:
            pass
    hosts.append(host)
    idle = Host({fmu_dir!r} + "/" + model + ".fmu", "idle")
    try:
        idle.fmu.doStep(0.0, 1.5e-5)  # refused: not initialised
    except FMICallException:
        pass
    hosts.append(idle)
print("compiled" if all("compiled RK4" in h.messages() for h in hosts[::2]) else "PLAIN")
"""


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=20)
    parser.add_argument("--fmu-dir", type=Path, default=ROOT / "build" / "fmu")
    parser.add_argument("--no-cache", action="store_true", help="compile in every run")
    parser.add_argument(
        "--cycles", type=int, default=12, help="instances per FMU made and freed before"
    )
    args = parser.parse_args(argv)
    script = CHILD.format(
        tests=str(ROOT / "tests"), fmu_dir=str(args.fmu_dir.resolve()), cycles=args.cycles
    )
    bad = 0
    with tempfile.TemporaryDirectory(prefix="prhts_exit_") as cache:
        env = {k: v for k, v in os.environ.items() if k not in ("NUMBA_CACHE_DIR",)}
        env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")]).rstrip(":")
        env.pop("PRHTS_FMU_PLAIN", None)
        if not args.no_cache:
            env["PRHTS_FMU_CACHE"] = "1"
            env["XDG_CACHE_HOME"] = cache
        for run in range(args.runs):
            proc = subprocess.run(
                [sys.executable, "-c", script], capture_output=True, text=True, env=env
            )
            out = proc.stdout.strip().splitlines()
            tail = proc.stderr.strip().splitlines()[-1:] if proc.returncode else []
            ok = proc.returncode == 0 and out[-1:] == ["compiled"]
            bad += not ok
            print(f"run {run + 1}: exit status {proc.returncode} {out[-1:]} {tail}", flush=True)
    print(f"{bad} of {args.runs} runs did not exit cleanly (or did not run compiled)")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
