"""Sweep wall time on 1 and 2 Dask workers, both engines, and a sweep point's memory.

    python bench/sweep_scaling.py [--points 200] [--cosim-points 200] [--repeats 3]
                                  [--transient 800] [--record 200] [--cosim-transient 100]

Prints wall times measured side by side in one run (medians of repeats on started, warmed
clusters), the 2-worker speed-up, a SciPy
solve_ivp baseline of one sweep point, and the peak resident memory of one point with a
short and a long record (it must grow only by the stored Poincaré points).
"""

import argparse
import dataclasses
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from orchestration.sweep import SweepConfig, run_sweep  # noqa: E402

MEMORY = """
import resource, sys, tracemalloc
sys.path.insert(0, {root!r})
from orchestration.sweeps.point import PointSpec, compute_point
def spec(record):
    return PointSpec("Omega", 1.5, (("zeta", 0.025),), {engine!r}, 50, record, 0, 16, "extrapolation", {ssp!r})
compute_point(spec(40))  # warm up: imports, compilation, FMU loading
tracemalloc.start()
r = compute_point(spec({record}))
peak = tracemalloc.get_traced_memory()[1]
assert r.label != "failed", r.error
print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, peak)
"""


def warm(client, cfg) -> float:
    """Pay every worker's start-up (imports, JIT, FMU loading) outside the timed sweeps;
    returns the seconds it took."""
    from orchestration.sweeps.point import compute_point

    workers = list(client.scheduler_info()["workers"])
    spec = dataclasses.replace(cfg.spec(cfg.start), transient=1, record=40, lle_periods=0)
    t0 = time.perf_counter()
    client.gather(
        [client.submit(compute_point, spec, None, pure=False, workers=[w]) for w in workers]
    )
    return time.perf_counter() - t0


def timed_sweeps(cfg, workers: int, repeats: int, tmp) -> tuple[list, float]:
    """Wall times of ``repeats`` identical sweeps on an already started, warmed cluster."""
    from dask.distributed import Client

    from orchestration.sweeps.runner import local_cluster

    with (
        local_cluster(workers) as cluster,
        Client(cluster) as client,
    ):
        startup = warm(client, cfg)
        times = []
        for _ in range(repeats):
            out = Path(tmp) / f"{cfg.engine}_{workers}_{time.time_ns()}.nc"
            t0 = time.perf_counter()
            run_sweep(cfg, out, scheduler=cluster.scheduler_address, progress=False)
            times.append(time.perf_counter() - t0)
    return times, startup


def peak_memory(engine, record, ssp):
    """(peak RSS of the process in KiB, peak Python/NumPy allocation of the point in bytes)."""
    code = MEMORY.format(root=str(ROOT), engine=engine, record=record, ssp=ssp)
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    rss, peak = run.stdout.split()[-2:]
    return int(rss), int(peak)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points", type=int, default=200)
    parser.add_argument("--cosim-points", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--transient", type=int, default=800)
    parser.add_argument("--record", type=int, default=200)
    parser.add_argument("--cosim-transient", type=int, default=100)
    parser.add_argument("--memory-only", action="store_true", help="only the memory measurement")
    args = parser.parse_args()
    if args.memory_only:
        return memory(str(ROOT / "build" / "PRHTS.ssp"))
    ssp = str(ROOT / "build" / "PRHTS.ssp")
    with tempfile.TemporaryDirectory() as tmp:
        mono = SweepConfig(
            "Omega", 1.0, 1.6, args.points, "monolithic", {}, args.transient, args.record
        )
        cosim = SweepConfig(
            "Omega", 1.0, 1.6, args.cosim_points, "cosim", {}, args.cosim_transient, 100, ssp=ssp
        )
        rows = []
        for label, cfg in (("monolithic", mono), ("cosim", cosim)):
            w1, s1 = timed_sweeps(cfg, 1, args.repeats, tmp)
            w2, s2 = timed_sweeps(cfg, 2, args.repeats, tmp)
            rows.append((label, cfg.points, cfg.transient + cfg.record, w1, w2, s1, s2))
    print(
        "sweep of Omega over [1.0, 1.6], fresh starts; cluster start and each worker's first point "
        "(imports, JIT, FMU loading) outside the timed part"
    )
    for label, n, periods, w1, w2, s1, s2 in rows:
        m1, m2 = statistics.median(w1), statistics.median(w2)
        print(
            f"  {label:10s} {n:4d} points x {periods} mesh periods: 1 worker {m1:7.1f} s, "
            f"2 workers {m2:7.1f} s (medians of {len(w1)}), speed-up {m1 / m2:4.2f} "
            f"(per repeat {', '.join(f'{a / b:.2f}' for a, b in zip(w1, w2, strict=True))}); "
            f"worker start-up {s1:.1f} s / {s2:.1f} s"
        )

    from scipy.integrate import solve_ivp

    from prhts import SystemParams
    from prhts import monolithic as m

    params = SystemParams().replace(Omega=1.3)
    pg, pc, y0 = m.prepare(params)
    n_periods = args.transient + args.record
    m.simulate(params, periods=1)
    t0 = time.perf_counter()
    m.poincare_section(params, transient_periods=args.transient, periods=args.record)
    t_rk4 = time.perf_counter() - t0
    t0 = time.perf_counter()
    sol = solve_ivp(
        m.rhs_compiled,
        (0, n_periods * params.gear.mesh_period),
        y0,
        method="RK45",
        rtol=1e-8,
        atol=1e-11,
        args=(pg, pc),
    )
    t_ivp = time.perf_counter() - t0
    steps = n_periods * 128
    print(
        f"one sweep point ({n_periods} periods, Omega 1.3): numba RK4 {t_rk4:.2f} s ({steps / t_rk4:.0f} steps/s); "
        f"solve_ivp RK45 rtol 1e-8 with the compiled rhs {t_ivp:.2f} s ({sol.nfev} rhs calls): ratio {t_ivp / t_rk4:.1f}"
    )
    memory(ssp)


def memory(ssp: str) -> None:
    for engine in ("monolithic", "cosim"):
        (rss_s, py_s), (rss_l, py_l) = peak_memory(engine, 200, ssp), peak_memory(engine, 4000, ssp)
        print(
            f"one {engine} point, record 200 -> 4000 Poincare points: peak allocation during the point "
            f"{py_s / 1024:.0f} KiB -> {py_l / 1024:.0f} KiB, process peak RSS {rss_s / 1024:.0f} -> "
            f"{rss_l / 1024:.0f} MiB (the 3800 extra points of x and dx/dtau are {2 * 8 * 3800 / 1024:.0f} KiB)"
        )


if __name__ == "__main__":
    main()
