"""The co-simulation against the monolithic reference at a parameter set a user names.

    python -m orchestration.studies.check --set Omega=1.1
    prhts check --set Omega=1.5 --set zeta=0.025 --out results/check

Both engines (``prhts.engine.MonolithicEngine`` and ``orchestration.cosim.engine.CoSimEngine``)
start from the operating point with the same parameters.  The motion is classified on the
monolithic reference first; then

* regular motion (Pn): the same label from the co-simulation, the largest |x_cosim - x_ref|
  at the section points of the recorded window (the n-cycle phase aligned), the relative
  difference of the steady peak-to-peak amplitude of x, the bond energy residual, and the
  observed order of the coupling error over a few macro steps against the order the master
  algorithm promises;
* chaotic or quasi-periodic motion: the distributions of the section points of x (means,
  spreads, two-sample Kolmogorov-Smirnov and first Wasserstein distances), both largest
  Lyapunov exponents, the label and the bond energy residual.

Each criterion is printed with its value, tolerance and PASS/FAIL.  Exit status 0 if all
pass, 1 if one fails (or the co-simulation fails), 2 on bad input (one ``error:`` line).
Tolerances and why: docs/cosimulation.md, section "prhts check".
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import sys
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

from prhts import SystemParams
from prhts import monolithic as mono
from prhts.analysis import Classification, classify
from prhts.analysis.lyapunov import largest_lyapunov
from prhts.cli_parser import Parser
from prhts.engine import MonolithicEngine, Section, poincare

from ..cliutil import Status, check_output_folder
from ..cosim.master import ALGORITHMS, CoSimulation
from ..cosim.recorder import Recorder
from ..cosim.ssp import require_ssp
from ..cosim.system import run_values
from ..defaults import DEFAULT_ALGORITHM, DEFAULT_SSP, DEFAULT_STEPS_PER_PERIOD, REFERENCE_STEPS
from ..errors import CoSimulationError
from ..parameter_options import add_parameter_options, parameter_changes

log = logging.getLogger(__name__)

# order of the coupling error each master algorithm promises (docs/cosimulation.md)
PROMISED_ORDER = {
    "jacobi": 1,
    "gauss-seidel": 1,
    "gauss-seidel-reverse": 1,
    "extrapolation": 2,
    "iterative": 2,
}


@dataclass
class Criterion:
    name: str
    value: float | str
    tolerance: float | str
    passed: bool
    relation: str = "<="  # how value is held against tolerance

    def row(self) -> str:
        v = self.value if isinstance(self.value, str) else f"{self.value:.3g}"
        t = self.tolerance if isinstance(self.tolerance, str) else f"{self.tolerance:.3g}"
        return f"  {self.name:<38s} {v:>12s}  {self.relation} {t:<9s} {'PASS' if self.passed else 'FAIL'}"


@dataclass
class CheckReport:
    changes: dict
    settings: dict
    regime: str  # "regular" or "irregular"
    monolithic: dict  # classification of the reference
    cosim: dict  # classification of the co-simulation
    criteria: list = field(default_factory=list)
    numbers: dict = field(default_factory=dict)
    wall_time: float = 0.0

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.criteria)

    def as_dict(self) -> dict:
        """JSON-ready: NaN (not computed) as null."""
        d = asdict(self)
        d["passed"] = self.passed
        return _finite_or_none(d)


def _finite_or_none(obj):
    if isinstance(obj, dict):
        return {str(k): _finite_or_none(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite_or_none(v) for v in obj]
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def build_parser() -> argparse.ArgumentParser:
    p = Parser(
        prog="prhts check",
        description=__doc__.splitlines()[0],
    )
    add_parameter_options(p, "parameter changes")
    p.add_argument(
        "--no-progress", action="store_true", help="no stage lines on stderr (at a terminal)"
    )
    p.add_argument("--ssp", default=DEFAULT_SSP, help="SSP file of the two FMUs")
    p.add_argument(
        "--steps-per-period",
        type=int,
        default=DEFAULT_STEPS_PER_PERIOD,
        help="macro steps per mesh period",
    )
    p.add_argument(
        "--algorithm", choices=ALGORITHMS, default=DEFAULT_ALGORITHM, help="master algorithm"
    )
    p.add_argument("--transient", type=int, default=800, help="mesh periods discarded")
    p.add_argument("--record", type=int, default=1000, help="section points compared")
    p.add_argument(
        "--lle",
        type=int,
        default=1000,
        metavar="PERIODS",
        help="periods of the largest Lyapunov exponent (classifies non-periodic motion and "
        "is compared there on both engines; 0: the 0-1 test alone)",
    )
    p.add_argument("--seed", type=int, default=0, help="first direction of the exponent")
    p.add_argument("--tail", type=int, default=10, help="last mesh periods of the steady amplitude")
    p.add_argument(
        "--order-steps",
        default="8,16,32",
        help="macro steps per period of the observed order (comma separated)",
    )
    p.add_argument("--order-periods", type=int, default=50, help="mesh periods of the order study")
    p.add_argument(
        "--out", type=Path, help="folder for check.png and check.json (none: print only)"
    )
    t = p.add_argument_group("tolerances")
    t.add_argument("--tol-section", type=float, default=0.01, help="max |dx| at the section")
    t.add_argument(
        "--tol-amplitude", type=float, default=0.01, help="relative peak-to-peak difference"
    )
    t.add_argument(
        "--tol-energy", type=float, default=1e-3, help="bond residual / work through the bond"
    )
    t.add_argument(
        "--tol-order", type=float, default=0.3, help="observed order below the promised one"
    )
    t.add_argument(
        "--tol-mean", type=float, default=0.05, help="|mean difference| / reference spread"
    )
    t.add_argument("--tol-std", type=float, default=0.10, help="relative spread difference")
    t.add_argument(
        "--ks-alpha",
        type=float,
        default=0.01,
        help="level of the KS critical value that is the KS tolerance",
    )
    t.add_argument(
        "--tol-wasserstein", type=float, default=0.10, help="Wasserstein / reference spread"
    )
    t.add_argument(
        "--tol-lle", type=float, default=0.005, help="|exponent difference| per unit tau"
    )
    return p


def _validate(args) -> tuple[dict, SystemParams, list]:
    from ..cosim.system import ssp_values, with_ssp

    if args.out:
        check_output_folder(args.out, "--out")
    changes, _ = with_ssp(args.ssp, parameter_changes(args.set, args.params_file))
    edited = ssp_values(args.ssp)[1] if Path(args.ssp).is_file() else {}
    if edited:  # the co-simulation would start from them, the reference cannot: refused
        names = ", ".join(f"{c}.{v}" for c, values in edited.items() for v in values)
        raise CoSimulationError(
            f"{args.ssp}: start values edited in the SSP ({names}): check compares with the "
            "monolithic reference, which starts on the operating point; use an SSP without them"
        )
    try:
        params = SystemParams().replace(**changes)
        mono.prepare(params)  # the operating point both engines start from
    except (ValueError, TypeError, ArithmeticError) as err:
        raise CoSimulationError(str(err)) from None
    m = args.steps_per_period
    if m < 1 or REFERENCE_STEPS % m:
        raise CoSimulationError(f"--steps-per-period must divide {REFERENCE_STEPS} (got {m})")
    try:
        steps = sorted({int(s) for s in args.order_steps.split(",")})
    except ValueError:
        raise CoSimulationError(
            f"--order-steps {args.order_steps!r}: expected e.g. 8,16,32"
        ) from None
    if len(steps) < 2 or any(s < 1 or REFERENCE_STEPS % s for s in steps):
        raise CoSimulationError(
            f"--order-steps: two or more values dividing {REFERENCE_STEPS} (got {args.order_steps})"
        )
    if args.transient < 0 or args.record < 40:
        raise CoSimulationError(
            f"--transient must be >= 0 and --record >= 40 (got {args.transient}, {args.record})"
        )
    if args.record < 100 and not args.lle:
        raise CoSimulationError(
            f"--record must be >= 100 for the 0-1 test unless --lle is given (got {args.record})"
        )
    if args.lle and args.lle < 2:
        raise CoSimulationError(f"--lle must be 0 or >= 2 (got {args.lle})")
    if not 1 <= args.tail <= args.record:
        raise CoSimulationError(f"--tail must be in 1..--record (got {args.tail})")
    if args.order_periods < 1:
        raise CoSimulationError(f"--order-periods must be >= 1 (got {args.order_periods})")
    for name in ("tol_section", "tol_amplitude", "tol_energy", "tol_order", "tol_mean"):
        if not getattr(args, name) > 0:
            raise CoSimulationError(f"--{name.replace('_', '-')} must be > 0")
    for name in ("tol_std", "tol_wasserstein", "tol_lle"):
        if not getattr(args, name) > 0:
            raise CoSimulationError(f"--{name.replace('_', '-')} must be > 0")
    if not 0 < args.ks_alpha < 1:
        raise CoSimulationError(f"--ks-alpha must be in (0, 1) (got {args.ks_alpha})")
    require_ssp(args.ssp)
    return changes, params, steps


# --- measurements -----------------------------------------------------------------------
def _label(sec: Section, lle: float | None) -> Classification:
    return classify(sec.x, sec.x_dot, lle)


def aligned_max_difference(x_ref: np.ndarray, x: np.ndarray, period: int) -> tuple[float, int]:
    """max |x - x_ref| over the section points, x shifted by the k of 0..period-1 that
    fits best (two runs on the same n-cycle may sit in different phases of it)."""
    best = (math.inf, 0)
    n = min(len(x_ref), len(x))
    for k in range(max(period, 1)):
        d = float(np.max(np.abs(x[k:n] - x_ref[: n - k])))
        best = min(best, (d, k))
    return best


def ks_critical(n: int, m: int, alpha: float) -> float:
    """Asymptotic two-sample Kolmogorov-Smirnov critical distance at level ``alpha``."""
    return math.sqrt(-math.log(alpha / 2) / 2) * math.sqrt((n + m) / (n * m))


def observed_orders(errors: dict) -> list[float]:
    """log(e_i / e_i+1) / log(m_i+1 / m_i) for successive macro steps per period m."""
    ms = sorted(errors)
    if not all(errors[k] > 0 and math.isfinite(errors[k]) for k in ms):
        return [math.nan] * (len(ms) - 1)  # no error to measure an order by
    return [
        float(math.log(errors[a] / errors[b]) / math.log(b / a))
        for a, b in zip(ms[:-1], ms[1:], strict=True)
    ]


def tail_runs(params, m, algorithm, tail, mono_engine, cosim_engine):
    """x at every macro step over ``tail`` more periods of both engines, and the bond
    energy of the co-simulation since t = 0.

    The co-simulation continues its own master (``CoSimulation.advance``): a restart
    there (hold on the first step) would kick the lightly damped orbit by more than the
    amplitude difference measured.  The bonds come from one more period run from the
    engine's FMU states, which carry the port work since t = 0.
    """
    period = params.gear.mesh_period
    ref = mono.simulate(
        params,
        periods=tail,
        steps_per_period=REFERENCE_STEPS,
        record_every=REFERENCE_STEPS // m,
        y0=mono_engine.get_state(),
        t0=mono_engine.time,
    )
    sim = cosim_engine.sim
    recorder = Recorder(["gear.x"])
    sim.advance(tail * m, recorder)
    t_co, values = recorder.arrays()
    t0 = sim.time
    run = sim.run(
        t0 + period,
        period / m,
        algorithm=algorithm,
        values=run_values(params, m),
        start_time=t0,
        initial_states=cosim_engine.snapshots(),
    )
    # the reference's first sample is its start; the co-simulation samples after each step
    return ref.t[1:], ref["x"][1:], t_co, values["gear.x"], run.bonds


def order_study(ssp, params, algorithm, steps, periods, sim) -> dict:
    """max |x - x_ref| at the section over ``periods`` periods from the operating point,
    for each macro step T_m / m (FMU sub-steps = the reference RK4 step)."""
    from ..cosim.engine import CoSimEngine

    ref = MonolithicEngine(params, REFERENCE_STEPS).advance(periods).x
    errors = {}
    for m in steps:
        engine = CoSimEngine(ssp, params, steps_per_period=m, algorithm=algorithm, simulation=sim)
        errors[m] = float(np.max(np.abs(engine.advance(periods).x - ref)))
    return errors


def _at_most(name: str, value: float, tolerance: float) -> Criterion:
    return Criterion(name, value, tolerance, bool(value <= tolerance))


def regular_criteria(args, steps, params, sec_m, sec_c, period, tail, sim) -> tuple[list, dict]:
    """Section error, steady amplitude and observed order of a periodic response."""
    _, x_ref, _, x_co = tail
    dx, shift = aligned_max_difference(sec_m.x, sec_c.x, period)
    amp_m, amp_c = float(np.ptp(x_ref)), float(np.ptp(x_co))
    amp = abs(amp_c - amp_m) / amp_m if amp_m > 0 else math.inf
    log.info("order study: H = T_m/%s over %d periods", steps, args.order_periods)
    errors = order_study(args.ssp, params, args.algorithm, steps, args.order_periods, sim)
    orders = observed_orders(errors)
    promised = PROMISED_ORDER[args.algorithm]
    least = promised - args.tol_order
    crit = [
        _at_most("max |dx| at the section", dx, args.tol_section),
        _at_most(f"steady amplitude, relative (last {args.tail})", amp, args.tol_amplitude),
        Criterion(
            f"observed order (T_m/{steps[-2]}..T_m/{steps[-1]})",
            orders[-1],
            least,
            bool(orders[-1] >= least),
            ">=",
        ),
    ]
    numbers = {
        "section_max_dx": dx,
        "phase_shift": shift,
        "amplitude": (amp_m, amp_c),
        "order_errors": errors,
        "observed_orders": orders,
        "promised_order": promised,
    }
    return crit, numbers


def irregular_criteria(args, sec_m, sec_c, lle_m, lle_c) -> tuple[list, dict]:
    """Distributions of the section points of x and both exponents."""
    from scipy.stats import ks_2samp, wasserstein_distance

    xm, xc = sec_m.x, sec_c.x
    mean = (float(xm.mean()), float(xc.mean()))
    std = (float(xm.std()), float(xc.std()))
    ks = float(ks_2samp(xm, xc).statistic)
    ks_tol = ks_critical(len(xm), len(xc), args.ks_alpha)
    w = float(wasserstein_distance(xm, xc))
    crit = [
        _at_most("|mean difference| / spread", abs(mean[1] - mean[0]) / std[0], args.tol_mean),
        _at_most("spread, relative", abs(std[1] - std[0]) / std[0], args.tol_std),
        _at_most("Kolmogorov-Smirnov distance", ks, ks_tol),
        _at_most("Wasserstein distance / spread", w / std[0], args.tol_wasserstein),
    ]
    numbers = {"mean": mean, "std": std, "ks": ks, "ks_critical": ks_tol, "wasserstein": w}
    if lle_m is not None:
        numbers["lle"] = (lle_m, lle_c)
        name = f"|d lambda| ({lle_m:+.4f} vs {lle_c:+.4f})"
        crit.append(_at_most(name, abs(lle_c - lle_m), args.tol_lle))
    return crit, numbers


def run_check(args, changes: dict, params: SystemParams, steps: list) -> tuple[CheckReport, dict]:
    """All measurements and criteria; the arrays for the figure."""
    from ..cosim.engine import CoSimEngine

    began = time.perf_counter()
    status = Status(False if getattr(args, "no_progress", False) else None)
    settings = {
        k: v for k, v in vars(args).items() if k not in ("set", "params_file", "out", "no_progress")
    }
    settings["order_steps"] = steps
    periods = f"{args.transient} + {args.record} mesh periods"
    with status.stage(f"monolithic reference: {periods}"):
        mono_engine = MonolithicEngine(params, REFERENCE_STEPS)
        sec_m = poincare(mono_engine, args.transient, args.record)
        c_m = _label(sec_m, None)
    regular = c_m.period > 0
    lle_m = lle_c = None
    if not regular and args.lle:
        with status.stage(f"monolithic Lyapunov exponent over {args.lle} periods"):
            lle_m = largest_lyapunov(mono_engine, periods=args.lle, seed=args.seed).exponent
        c_m = _label(sec_m, lle_m)
    with CoSimulation.from_ssp(args.ssp) as sim:
        with status.stage(f"co-simulation ({args.algorithm}): {periods}"):
            cosim_engine = CoSimEngine(
                args.ssp,
                params,
                steps_per_period=args.steps_per_period,
                algorithm=args.algorithm,
                simulation=sim,
            )
            sec_c = poincare(cosim_engine, args.transient, args.record)
        if not np.all(np.isfinite(sec_c.x)):
            raise CoSimulationError("the co-simulation's section points are not finite")
        if not regular and args.lle:
            with status.stage(f"co-simulation Lyapunov exponent over {args.lle} periods"):
                lle_c = largest_lyapunov(cosim_engine, periods=args.lle, seed=args.seed).exponent
        c_c = _label(sec_c, lle_c)
        with status.stage("both engines over the last periods, and the criteria"):
            *tail, bonds = tail_runs(
                params, args.steps_per_period, args.algorithm, args.tail, mono_engine, cosim_engine
            )
            if regular:
                crit, numbers = regular_criteria(
                    args, steps, params, sec_m, sec_c, c_m.period, tail, sim
                )
            else:
                crit, numbers = irregular_criteria(args, sec_m, sec_c, lle_m, lle_c)
    label = Criterion("motion label", c_c.label, c_m.label, c_c.label == c_m.label, "==")
    energy = max(b.relative_residual for b in bonds)
    crit = [label, *crit, _at_most("bond energy residual, relative", energy, args.tol_energy)]
    numbers["bond_residuals"] = {b.name: b.relative_residual for b in bonds}
    report = CheckReport(
        changes,
        settings,
        "regular" if regular else "irregular",
        c_m.as_dict(),
        c_c.as_dict(),
        crit,
        numbers,
        time.perf_counter() - began,
    )
    return report, {"mono": sec_m, "cosim": sec_c, "tail": tuple(tail)}


def check(parameters: dict | None = None, **options) -> CheckReport:
    """``prhts check`` from Python: the co-simulation against the monolithic reference at
    ``parameters`` (name -> value, over the SSP's), ``options`` the command's by their
    Python names (``transient=800``, ``ssp="build/PRHTS.ssp"``, ``tol_section=0.01``, ...;
    the rest at the command's defaults).  CoSimulationError for bad input."""
    args = build_parser().parse_args([])
    for name, value in options.items():
        if name in ("set", "params_file", "out") or not hasattr(args, name):
            raise TypeError(f"check() has no option {name!r}")
        setattr(args, name, value)
    args.set, args.no_progress = [f"{k}={v}" for k, v in (parameters or {}).items()], True
    changes, params, steps = _validate(args)
    return run_check(args, changes, params, steps)[0]


# --- output -------------------------------------------------------------------------------
def _motion(c: dict) -> str:
    lam = "" if math.isnan(c["lle"]) else f", lambda = {c['lle']:+.4f} per tau"
    k = "" if math.isnan(c["k01"]) else f"K = {c['k01']:.2f}"
    return f"{c['label']} ({k or 'no 0-1 test'}{lam})"


def verdict(report: CheckReport) -> str:
    s = report.settings
    point = ", ".join(f"{k}={v}" for k, v in report.changes.items()) or "defaults"
    m, c = report.monolithic, report.cosim
    lines = [
        f"prhts check at {point}",
        f"  co-simulation: {s['algorithm']}, H = T_m/{s['steps_per_period']}; "
        f"{s['transient']} transient + {s['record']} recorded mesh periods",
        f"  motion: monolithic {_motion(m)}, co-simulation {_motion(c)}",
        f"  {'criterion':<38s} {'value':>12s}     {'tolerance':<9s}",
    ]
    lines += [c.row() for c in report.criteria]
    failed = sum(not c.passed for c in report.criteria)
    lines.append(
        f"verdict: {'PASS' if not failed else 'FAIL'} "
        f"({len(report.criteria) - failed} of {len(report.criteria)} criteria pass; "
        f"{report.wall_time:.0f} s)"
    )
    return "\n".join(lines)


def plot_overlay(report: CheckReport, arrays: dict, path: Path) -> Path:
    """Co-simulation over the monolithic reference: x at the section against time, the
    Poincaré map, and x over the last periods."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    sec_m, sec_c = arrays["mono"], arrays["cosim"]
    t_ref, x_ref, t_co, x_co = arrays["tail"]
    fig = Figure(figsize=(13, 3.8), layout="constrained")
    FigureCanvasAgg(fig)
    a, b, c = fig.subplots(1, 3)
    s = report.settings
    cosim = f"co-simulation ({s['algorithm']}, H = T_m/{s['steps_per_period']})"
    k = np.arange(len(sec_m.x))
    a.plot(k, sec_m.x, ".", ms=4, color="0.6", label="monolithic RK4")
    a.plot(np.arange(len(sec_c.x)), sec_c.x, ".", ms=1.5, color="C3", label=cosim)
    a.set_xlabel(f"section k (after {s['transient']} periods)")
    a.set_ylabel("x at t = k T_m")
    a.set_title("(a) x at the section")
    a.legend(fontsize=7, loc="lower right")
    b.plot(sec_m.x, sec_m.x_dot, ".", ms=4, color="0.6")
    b.plot(sec_c.x, sec_c.x_dot, ".", ms=1.5, color="C3")
    b.set_xlabel("x")
    b.set_ylabel("dx/dτ")
    b.set_title("(b) Poincaré map")
    period = 1.0 / (t_ref[1] - t_ref[0]) / s["steps_per_period"]  # mesh frequency
    c.plot((t_ref - t_ref[0]) * period, x_ref, lw=2.4, color="0.7", label="monolithic RK4")
    c.plot((t_co - t_co[0]) * period, x_co, lw=0.8, ls="--", color="C3", label=cosim)
    difference = float(np.max(np.abs(np.interp(t_co, t_ref, x_ref) - x_co)))
    c.set_xlabel("t / T_m (last periods)")
    c.set_ylabel("x")
    c.set_title(f"(c) steady response: max |Δx| = {difference:.1e}")
    c.legend(fontsize=7, loc="lower right")
    point = ", ".join(f"{k}={v}" for k, v in report.changes.items()) or "defaults"
    fig.suptitle(
        f"prhts check at {point}: monolithic {report.monolithic['label']}, "
        f"co-simulation {report.cosim['label']} - {'PASS' if report.passed else 'FAIL'}"
    )
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=120)
    return path


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)  # bad usage: one line, SystemExit(2)
    except SystemExit as stop:
        return int(stop.code or 0)
    try:
        changes, params, steps = _validate(args)
    except CoSimulationError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    try:
        report, arrays = run_check(args, changes, params, steps)
    except (CoSimulationError, ValueError) as err:  # a run could not go on at this point
        print(f"error: {err}", file=sys.stderr)
        return 1
    print(verdict(report))
    if args.out:
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "check.json").write_text(json.dumps(report.as_dict(), indent=1))
        print(f"wrote {plot_overlay(report, arrays, args.out / 'check.png')} and check.json")
    return 0 if report.passed else 1


if __name__ == "__main__":
    raise SystemExit(main())
