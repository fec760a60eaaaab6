"""Monolithic reference speed: numba RK4 against SciPy solve_ivp on the same interval.

    python bench/monolithic_vs_scipy.py [--periods 200] [--repeats 5]

Prints medians over repeats, measured side by side in one run, and their ratios.
"""

import argparse
import statistics
import time

import numpy as np
from scipy.integrate import solve_ivp

from prhts import SystemParams, system
from prhts import monolithic as mono


def _median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--periods", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5)
    args = parser.parse_args()
    params = SystemParams()
    pg, pc, y0 = mono.prepare(params)
    t_end = args.periods * params.gear.mesh_period
    spp = 128
    steps = args.periods * spp

    mono.simulate(params, periods=1)  # compile outside the timing
    t_rk4 = _median_time(
        lambda: mono.simulate(params, periods=args.periods, steps_per_period=spp, record_every=spp),
        args.repeats,
    )

    def pure_rhs(t, y):
        dy = np.empty_like(y)
        system.rhs(t, y, pg, pc, dy)
        return dy

    runs = {}
    for label, fun, rtol, method in (
        (
            "solve_ivp RK45 rtol 1e-8, compiled rhs",
            lambda t, y: mono.rhs_compiled(t, y, pg, pc),
            1e-8,
            "RK45",
        ),
        (
            "solve_ivp DOP853 rtol 1e-10, compiled rhs",
            lambda t, y: mono.rhs_compiled(t, y, pg, pc),
            1e-10,
            "DOP853",
        ),
        ("solve_ivp RK45 rtol 1e-8, plain-Python rhs", pure_rhs, 1e-8, "RK45"),
    ):
        repeats = 1 if "plain" in label else args.repeats
        nfev = []

        def run(fun=fun, rtol=rtol, method=method, nfev=nfev):
            sol = solve_ivp(fun, (0.0, t_end), y0, method=method, rtol=rtol, atol=rtol * 1e-3)
            nfev.append(sol.nfev)

        runs[label] = (_median_time(run, repeats), nfev[-1])

    print(
        f"interval: {args.periods} mesh periods ({t_end * 1e3:.2f} ms), RK4 with {spp} steps/period"
    )
    print(
        f"numba RK4: {t_rk4 * 1e3:9.1f} ms  {steps / t_rk4:12.0f} steps/s  (median of {args.repeats})"
    )
    for label, (t, nfev) in runs.items():
        print(f"{label}: {t * 1e3:9.1f} ms  ({nfev} rhs calls)  ratio to RK4: {t / t_rk4:7.1f}x")


if __name__ == "__main__":
    main()
