"""The monolithic kernel against its limit: a C transcription, and SciPy solve_ivp.

    python bench/kernel_speed.py [--periods 200] [--repeats 5]
    python bench/kernel_speed.py --Omega 1.3 --zeta 0.05 --transient 1000   # on an orbit
                                                                          # that changes contact

Over the same interval from the operating point, or from the state after ``--transient``
periods (the reference step, T_m/128, cut at every contact change):
* numba RK4 (prhts.monolithic.advance, what the reference and the sweeps run);
* the same RK4 and derivative as C generated from the same source (bench/c_kernel.py), compiled with
  gcc -O2 and -O3 -ffp-contract=off; before timing, its derivative is compared with the Python
  source at random states and its end state with numba's, so it cannot drift silently;
* SciPy solve_ivp RK45 at rtol 1e-8 and 1e-6 (atol = rtol / 1000) with the plain-Python
  derivative (the equations as the FMUs run them, on lists; also on NumPy arrays, slower),
  and at rtol 1e-8 with the compiled one.
Each round runs every contender once (interleaved); medians over the rounds and ratios.
"""

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from c_kernel import CKernel  # noqa: E402

from prhts import SystemParams, system  # noqa: E402
from prhts import gear_train as gt  # noqa: E402
from prhts import monolithic as mono  # noqa: E402
from prhts import torque_converter as tc  # noqa: E402


def _no_record():
    """(row, out) scratch for mono.advance with record_every = 0."""
    return np.empty(system.N_OUTPUTS), np.empty((1, system.N_OUTPUTS))


def check_agreement(ck: CKernel, pg, pc, y0, dt, steps) -> str:
    """Raise if the C transcription departs from the Python source; describe agreement."""
    rng = np.random.default_rng(0)
    n = system.n_gear_states(pg)
    worst = 0.0
    for _ in range(200):
        y = y0 * (1 + 0.05 * rng.standard_normal(y0.size))
        y[:6] = y0[:6] + 3e-5 * rng.standard_normal(6)  # both sides of the backlash
        y[n + tc.N_ST] = rng.choice([0.0, 5.0 * rng.random()])  # held and free stator
        t = rng.random() * 1e-3
        p = pg.copy()  # every planet slot exercised: a random static offset on each planet
        for i in range(int(p[gt.N_PLANETS])):
            p[gt.PHASES + gt.PLANET_SLOTS * i + 4] = 5e-6 * rng.standard_normal()
        # the clearance damping and the stiffness harmonics exercised too
        p[gt.CLEARANCE_DAMPING] = rng.choice([1.0, rng.random()])
        p[gt.HARMONICS] = rng.integers(1, gt.MAX_HARMONICS + 1)
        for first, k_mean in ((gt.KH_S, p[gt.K_SP]), (gt.KH_R, p[gt.K_RP])):
            p[first + 1 : first + gt.MAX_HARMONICS] = (
                0.05 * k_mean * rng.random(gt.MAX_HARMONICS - 1)
            )
        ref = [0.0] * y.size
        system.rhs(t, y.tolist(), p.tolist(), pc.tolist(), ref)  # plain Python
        c = ck.rhs(t, y, p, pc)
        worst = max(worst, float(np.max(np.abs(c - ref) / np.maximum(np.abs(ref), 1e-300))))
    if worst > 1e-13:
        raise SystemExit(f"C derivative departs from the Python source: relative {worst:.2e}")
    y_nb, y_c = y0.copy(), y0.copy()
    mono.advance(y_nb, 0.0, dt, steps, 0, pg, pc, mono.work_buffer(y0.size), *_no_record())
    ck.rk4(y_c, 0.0, dt, steps, pg, pc, mono.work_buffer(y0.size))
    end = float(np.max(np.abs(y_c - y_nb) / np.maximum(np.abs(y_nb), 1e-30)))
    if end > 1e-9:
        raise SystemExit(f"C and numba RK4 end states differ: relative {end:.2e}")
    same = "bit-identical" if np.array_equal(y_c, y_nb) else f"max relative {end:.1e}"
    return (
        f"C derivative vs plain Python at 200 random states: max relative {worst:.1e}; "
        f"end states after {steps} steps, C vs numba: {same}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--periods", type=int, default=200)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--scipy-repeats", type=int, default=3, help="rounds with SciPy")
    parser.add_argument("--Omega", type=float, default=SystemParams().gear.Omega)
    parser.add_argument("--zeta", type=float, default=SystemParams().gear.zeta)
    parser.add_argument("--transient", type=int, default=0, help="periods before the interval")
    args = parser.parse_args()
    params = SystemParams().replace(Omega=args.Omega, zeta=args.zeta)
    pg, pc, y0 = mono.prepare(params)
    spp = 128
    dt = params.gear.mesh_period / spp
    steps = args.periods * spp
    t_end = steps * dt
    ck = CKernel()
    ck3 = CKernel("-O3")
    work, (row, out) = mono.work_buffer(y0.size), _no_record()
    # on the attractor after the transient, the time reset to 0 (the clock's phase is
    # the same at every whole period)
    mono.advance(y0, 0.0, dt, args.transient * spp, 0, pg, pc, work, row, out)
    print(check_agreement(ck, pg, pc, y0, dt, steps))
    print("-O3: " + check_agreement(ck3, pg, pc, y0, dt, steps))

    pg_l, pc_l = pg.tolist(), pc.tolist()

    def plain_rhs(t, y):
        dy = [0.0] * len(y)
        system.rhs(t, y.tolist(), pg_l, pc_l, dy)
        return dy

    def plain_rhs_numpy(t, y):  # the same on NumPy arrays (indexing them is slower)
        dy = np.empty_like(y)
        system.rhs(t, y, pg, pc, dy)
        return dy

    def compiled_rhs(t, y):
        return mono.rhs_compiled(t, y, pg, pc)

    def ivp(fun, rtol):
        def run():
            sol = solve_ivp(fun, (0.0, t_end), y0, method="RK45", rtol=rtol, atol=rtol * 1e-3)
            assert sol.success, sol.message
            return sol.nfev

        return run

    def numba_run():
        mono.advance(y0.copy(), 0.0, dt, steps, 0, pg, pc, work, row, out)

    c_work = mono.work_buffer(y0.size)

    def c_run(kernel):
        return lambda: kernel.rk4(y0.copy(), 0.0, dt, steps, pg, pc, c_work)

    contenders = {
        "numba RK4": (numba_run, args.repeats),
        f"C RK4 ({ck.command})": (c_run(ck), args.repeats),
        f"C RK4 ({ck3.command})": (c_run(ck3), args.repeats),
        "solve_ivp RK45 rtol 1e-8, compiled rhs": (ivp(compiled_rhs, 1e-8), args.repeats),
        "solve_ivp RK45 rtol 1e-8, plain-Python rhs": (ivp(plain_rhs, 1e-8), args.scipy_repeats),
        "solve_ivp RK45 rtol 1e-6, plain-Python rhs": (ivp(plain_rhs, 1e-6), args.scipy_repeats),
        "solve_ivp RK45 rtol 1e-8, plain-Python rhs on arrays": (
            ivp(plain_rhs_numpy, 1e-8),
            args.scipy_repeats,
        ),
    }
    samples = {label: [] for label in contenders}
    calls = {}
    for k in range(args.repeats):
        for label, (run, repeats) in contenders.items():
            if k < repeats:
                t0 = time.perf_counter()
                calls[label] = run()
                samples[label].append(time.perf_counter() - t0)
    med = {label: statistics.median(s) for label, s in samples.items() if s}
    nb = med["numba RK4"]
    print(
        f"interval: {args.periods} mesh periods ({t_end * 1e3:.2f} ms) at Omega {args.Omega:g}, "
        f"zeta {args.zeta:g}, after {args.transient} periods; "
        f"RK4 {steps} steps of T_m/{spp}; medians of interleaved rounds"
    )
    for label, t in med.items():
        extra = (
            f"{steps / t / 1e6:6.2f} Msteps/s"
            if "solve_ivp" not in label
            else f"{calls[label]} rhs calls"
        )
        print(f"  {label:52s} {t * 1e3:9.1f} ms  {extra:18s}  {t / nb:7.2f} x numba RK4")
    for kernel in (ck, ck3):
        print(
            f"numba RK4 / C speed ({kernel.command}): {med[f'C RK4 ({kernel.command})'] / nb:.2f}"
        )


if __name__ == "__main__":
    main()
