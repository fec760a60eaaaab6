"""The paper's eight sample points, labelled by both engines.

    python -m orchestration.studies.sample_points [--engines monolithic cosim] [--out DIR]
    prhts sample-points --set epsilon=0.3

At each point (Ω, ζ) of the paper's Figs. 5-8 and 11-15, each engine starts fresh on the
operating point, discards at least ``--transient`` mesh periods and more, window by
window, until the section settles (``prhts.analysis.settle``, up to ``--max-transient``),
records ``--record`` Poincaré points and then measures Benettin's largest Lyapunov
exponent over ``--lle`` periods after as many periods of alignment, from a random
full-state perturbation (``prhts.analysis.lyapunov``, the same function for both
engines).  The label is ``prhts.analysis.classify``'s.  Writes
``sample_points.json`` and ``sample_points.md`` (paper / monolithic / co-simulation,
with period, λ and K) to ``--out`` and prints the table; exit 0.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

from prhts import SystemParams
from prhts.analysis.classify import classify, criterion_text
from prhts.analysis.lyapunov import largest_lyapunov
from prhts.analysis.settle import settle
from prhts.cli_parser import Parser
from prhts.engine import MonolithicEngine

from ..cliutil import positive_int
from ..cosim.ssp import require_ssp
from ..defaults import DEFAULT_SSP, DEFAULT_STEPS_PER_PERIOD, REFERENCE_STEPS
from ..errors import CoSimulationError
from ..parameter_options import add_parameter_options, parameter_changes
from .pool import parallel_map

# The paper does not say at which Omega it swept zeta; its Fig. 9(a) (Omega = 1.3, zeta = 0.035)
# and Fig. 13(b) (zeta sweep, zeta = 0.035) show the same two closed Poincare curves, so the zeta
# sweep ran at an Omega in its quasi-periodic band 1.25-1.36: 1.3 (docs/sweep.md)
OMEGA_ZETA_SWEEP = 1.3
ZETA_OMEGA_SAMPLES = 0.035  # the zeta of the paper's Omega sample points
OMEGA_SAMPLES = ((1.1, "P1"), (1.2, "P2"), (1.3, "QP"), (1.5, "chaos"))  # Figs. 5-8
ZETA_SAMPLES = ((0.03, "chaos"), (0.035, "QP"), (0.05, "P2"), (0.07, "P1"))  # Figs. 11-15
SAMPLE_POINTS = tuple((w, ZETA_OMEGA_SAMPLES, label) for w, label in OMEGA_SAMPLES) + tuple(
    (OMEGA_ZETA_SWEEP, z, label) for z, label in ZETA_SAMPLES
)  # (Omega, zeta, the paper's label)
ENGINE_TITLES = {"monolithic": "monolithic", "cosim": "co-simulation"}


def label_point(
    params: SystemParams,
    engine: str,
    *,
    transient: int = 1500,
    record: int = 1000,
    lle_periods: int = 3000,
    max_transient: int = 10000,
    ssp: str = DEFAULT_SSP,
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
) -> dict:
    """Label, period, λ and K of one engine at one parameter set, from a fresh start."""
    began = time.perf_counter()
    if engine == "monolithic":
        eng = MonolithicEngine(params, REFERENCE_STEPS)
    else:
        from ..cosim.engine import CoSimEngine

        eng = CoSimEngine(ssp, params, steps_per_period=steps_per_period)
    try:
        run = settle(eng, transient, record, max(max_transient, transient))
        sec = run.section
        lam = largest_lyapunov(eng, periods=lle_periods, seed=1).exponent
    finally:
        eng.close()
    c = classify(sec.x, sec.x_dot, lam)
    return {
        "label": c.label,
        "period": c.period,
        "period_residual": c.period_residual,
        "lambda": lam,
        "K": c.k01,
        "transient": run.transient,
        "settled": run.settled,
        "wall_time": time.perf_counter() - began,
    }


def _job(args: tuple) -> tuple:
    key, params, engine, kwargs = args
    try:
        return key, engine, label_point(params, engine, **kwargs)
    except (CoSimulationError, ValueError, ArithmeticError) as err:
        return key, engine, {"label": "failed", "error": str(err).splitlines()[0]}


def sample_point_table(
    params: SystemParams,
    engines: tuple = ("monolithic", "cosim"),
    workers: int = 2,
    **kwargs,
) -> list[dict]:
    """One row per sample point: the paper's label and each engine's result."""
    jobs = [
        ((omega, zeta), params.replace(Omega=omega, zeta=zeta), engine, kwargs)
        for omega, zeta, _ in SAMPLE_POINTS
        for engine in engines
    ]
    results = {(key, engine): res for key, engine, res in parallel_map(_job, jobs, workers)}
    return [
        {"Omega": omega, "zeta": zeta, "paper": paper}
        | {engine: results[(omega, zeta), engine] for engine in engines}
        for omega, zeta, paper in SAMPLE_POINTS
    ]


def table_markdown(rows: list[dict], engines: tuple) -> str:
    """The table as docs show it; a label that matches the paper's is bold."""
    head = "| Ω | ζ | paper |"
    rule = "|---|---|---|"
    for e in engines:
        t = ENGINE_TITLES[e]
        head += f" {t} | period | λ per τ | K | transient |"
        rule += "---|---|---|---|---|"
    lines = [head, rule]
    for r in rows:
        line = f"| {r['Omega']} | {r['zeta']} | {r['paper']} |"
        for e in engines:
            res = r[e]
            if res["label"] == "failed":
                line += f" failed: {res['error']} | | | | |"
                continue
            mark = "**" if res["label"] == r["paper"] else ""
            settled = "" if res["settled"] else " (not settled)"
            line += (
                f" {mark}{res['label']}{mark}{settled} | {res['period']} | {res['lambda']:+.2e} |"
                f" {res['K']:.2f} | {res['transient']} |"
            )
        lines.append(line)
    counts = ", ".join(
        f"{ENGINE_TITLES[e]} {sum(r[e]['label'] == r['paper'] for r in rows)} of {len(rows)}"
        for e in engines
    )
    agree = ""
    if len(engines) == 2:
        a, b = engines
        agree = f"; the engines agree at {sum(r[a]['label'] == r[b]['label'] for r in rows)}"
    return "\n".join(lines) + f"\n\nThe paper's label: {counts}{agree}."


def main(argv: list[str] | None = None) -> int:
    parser = Parser(prog="prhts sample-points", description=__doc__.splitlines()[0])
    parser.add_argument(
        "--engines",
        nargs="+",
        choices=tuple(ENGINE_TITLES),
        default=["monolithic", "cosim"],
        help="engines to label the points with",
    )
    add_parameter_options(parser)
    parser.add_argument(
        "--transient", type=int, default=1500, help="mesh periods discarded, at least"
    )
    parser.add_argument(
        "--max-transient",
        type=int,
        default=10000,
        help="the transient extends until the section settles, up to this",
    )
    parser.add_argument("--record", type=positive_int, default=1000, help="Poincaré points")
    parser.add_argument(
        "--lle", type=positive_int, default=3000, help="periods of Benettin's λ (after as many)"
    )
    parser.add_argument(
        "--steps-per-period",
        type=positive_int,
        default=DEFAULT_STEPS_PER_PERIOD,
        help="macro steps per mesh period (co-simulation)",
    )
    parser.add_argument("--ssp", default=DEFAULT_SSP, help="SSP file of the two FMUs")
    parser.add_argument("--workers", type=positive_int, default=2, help="parallel workers")
    parser.add_argument("--out", type=Path, default=Path("results"), help="folder of the table")
    args = parser.parse_args(argv)
    try:
        changes = parameter_changes(args.set, args.params_file)
        params = SystemParams().replace(**changes)
    except (CoSimulationError, ValueError) as err:
        parser.error(str(err).splitlines()[0])
    if args.transient < 0 or args.record < 100 or args.lle < 10:
        parser.error("--transient must be >= 0, --record >= 100 and --lle >= 10")
    if args.max_transient < args.transient:
        parser.error("--max-transient must be >= --transient")
    if "cosim" in args.engines:
        try:
            require_ssp(args.ssp)
        except CoSimulationError as err:
            parser.error(str(err))
    if REFERENCE_STEPS % args.steps_per_period:
        parser.error(f"--steps-per-period must divide {REFERENCE_STEPS}")
    try:
        args.out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        parser.error(f"--out {args.out}: {err.strerror or err}")
    engines = tuple(args.engines)
    rows = sample_point_table(
        params,
        engines,
        workers=args.workers,
        transient=args.transient,
        record=args.record,
        lle_periods=args.lle,
        max_transient=args.max_transient,
        ssp=args.ssp,
        steps_per_period=args.steps_per_period,
    )
    table = table_markdown(rows, engines)
    settings = (
        f"fresh start on the operating point, a transient of {args.transient} periods "
        f"extended until the section settles (at most {args.max_transient}), "
        f"{args.record} Poincaré points, λ over {args.lle} periods after {args.lle} of "
        f"alignment; "
        + (
            f"co-simulation at {args.steps_per_period} macro steps per period; "
            if "cosim" in engines
            else ""
        )
        + f"labels: {criterion_text(args.lle)}"
    )
    (args.out / "sample_points.md").write_text(table + f"\n\n({settings})\n")
    (args.out / "sample_points.json").write_text(
        json.dumps({"changes": changes, "settings": settings, "rows": rows}, indent=1)
    )
    print(table)
    print(settings)
    return 0


if __name__ == "__main__":
    sys.exit(main())
