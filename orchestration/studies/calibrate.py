"""Calibration of physical parameters against the paper's regime sequence.

``python -m orchestration.studies.calibrate [--seed S] [--budget SECONDS] [--out DIR]``

Objective (smaller is better), from the monolithic engine:

* Floquet boundaries (cheap, smooth in the parameters), each as ((value - target) / tol)^2:
  - Omega sweep at zeta = 0.035: period doubling of P1 at 1.13 +- 0.03; loss of stability
    of the P2 orbit (the paper's torus: a Neimark-Sacker bifurcation) at 1.25 +- 0.03;
  - zeta sweep at Omega = 1.3: P1 loses stability (period doubling) at 0.061 +- 0.005;
    P2 loses stability (Neimark-Sacker, the torus) at 0.039 +- 0.005.
  A boundary that is not found in the scanned range costs ``MISSING``; a P2 loss of
  stability that is not a Neimark-Sacker bifurcation costs ``WRONG_KIND`` extra.
* lambda check of the chaos onset (only for sets whose Floquet part is below
  ``LAMBDA_GATE``): the largest Lyapunov exponent from a random full-state perturbation
  (planet asymmetry included) must say chaos at (Omega, zeta) = (1.40, 0.035) and
  (1.3, 0.03) and not chaos at (1.3, 0.035); each wrong verdict costs ``WRONG_LAMBDA``.

Every searched parameter has a documented physical range (``RANGES``); structural options
(planet mesh phasing from the tooth counts, the contact-ratio stiffness waveform) are
searched as discrete choices.  The log (one JSON line per evaluated set) and the best set
go to ``--out`` (default ``results/calibration``; the record of docs/floquet.md is in
``docs/calibration``).
"""

import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from prhts import SystemParams
from prhts.analysis import floquet as fq
from prhts.analysis.lyapunov import largest_lyapunov
from prhts.cli_parser import Parser
from prhts.monolithic import simulate
from prhts.numerics import REFERENCE_STEPS

from ..cliutil import json_object, positive_float
from ..defaults import DEFAULT_CALIBRATION_DIR
from .sample_points import OMEGA_ZETA_SWEEP  # the Omega of the paper's zeta sweep

ZETA_OMEGA_SWEEP = 0.035
TARGETS = {  # name: (target, tolerance)
    "Omega_PD": (1.13, 0.03),
    "Omega_P2_loss": (1.25, 0.03),
    "zeta_P1_loss": (0.061, 0.005),
    "zeta_P2_loss": (0.039, 0.005),
}
LAMBDA_POINTS = (  # (Omega, zeta, chaos expected)
    (1.40, 0.035, True),
    (1.30, 0.030, True),
    (1.30, 0.035, False),
)
LAMBDA_CHAOS = 0.002  # per unit tau, as the classification
MISSING = 25.0
WRONG_KIND = 4.0
WRONG_LAMBDA = 4.0
LAMBDA_GATE = 30.0

# physical ranges of the searched parameters (see docs/floquet.md for the reasons)
RANGES = {
    "epsilon": (0.10, 0.40),  # fundamental of the single/double contact stiffness variation
    "te_sun": (2.0e-6, 12.0e-6),  # profile/pitch error of ISO quality 5-8 at module 4
    "te_ring": (2.0e-6, 12.0e-6),
    "phase_ring": (0.0, 2.0 * math.pi),  # sun-ring mesh phase: set by tooth geometry
    "load_torque": (300.0, 800.0),  # vehicle load on the ring (rolling + grade)
}
# backlash is not searched: with the transmission error in metres and no back-side contact
# the dynamics are the same for every b (measured: identical boundaries for b = 15 and 40 um)
STRUCTURES = {  # name: parameter changes
    "in-phase, cosine": {},
    "in-phase, contact-ratio wave": {"mesh_harmonics": 4},
    "sequential (19/29/77), cosine": {"z_sun": 19, "z_planet": 29},
    "sequential (19/29/77), contact-ratio wave": {"z_sun": 19, "z_planet": 29, "mesh_harmonics": 4},
}
DEFAULT_STRUCTURES = ("in-phase, cosine", "in-phase, contact-ratio wave")


# ------------------------------------------------------------------ Floquet boundaries


def first_loss(make_map, y0, values, periods: int, tol: float = 1e-3):
    """Continue the period-``periods`` orbit over ``values``; where it first loses stability.

    Returns (bifurcation or None, branch).  A branch that ends because Newton fails (after
    step halving) ends at a fold of the orbit, reported as kind 'fold' at its last value.
    """
    branch = fq.continue_branch(make_map, values, y0, periods)
    bif = fq.first_instability(make_map, branch, tol)
    if bif is None and branch and len(branch) and branch[-1].value != float(values[-1]):
        last = branch[-1]
        if last.orbit.stable:
            bif = fq.Bifurcation("fold", last.value, last.orbit.multipliers, periods, last)
    return bif, branch


def sequence_boundaries(
    params: SystemParams, name: str, values, start_value: float, tol: float = 1e-3
) -> dict:
    """P1 loss of stability along ``values`` of ``name``, and that of the P2 born there."""
    make = fq.prhts_map_factory(params, name)
    y0 = fq.attractor_state(params.replace(**{name: start_value}), transient=1000)
    out = {"P1_loss": None, "P1_kind": None, "P2_loss": None, "P2_kind": None}
    bif, branch = first_loss(make, y0, values, 1, tol)
    if bif is None:
        if not branch:
            out["P1_kind"] = "no P1 at start"
        elif not branch[0].orbit.stable:
            out["P1_kind"] = "P1 unstable at start"
        return out
    out["P1_loss"], out["P1_kind"] = bif.value, bif.kind
    if bif.kind != "PD":
        return out
    step = values[1] - values[0]
    p2 = stable_doubled(make, params, name, bif, step)
    if p2 is None:
        out["P2_kind"] = "no stable P2"
        return out
    for _jump in range(3):  # follow the stable P2 attractor across folds of P2 branches
        rest = [v for v in values if (v - p2.value) * step > 0]
        bif2, _ = first_loss(make, p2.y, [p2.value] + rest, 2, tol)
        if bif2 is None:
            return out
        out["P2_loss"], out["P2_kind"] = bif2.value, bif2.kind
        if bif2.kind != "fold":
            return out
        p2 = stable_doubled(make, params, name, bif2, step, jump_only=True)
        if p2 is None:
            return out
    return out


def stable_doubled(make, params, name, bif, step, jump_only=False):
    """The stable P2 orbit just past a period doubling: from the period-doubled branch
    (supercritical case), else from the attractor reached by a run that starts on the
    now unstable P1 orbit (subcritical case: the P2 that the sweep jumps to)."""
    if not jump_only:
        try:
            p2 = fq.switch_to_doubled(make, bif, bif.value + 0.5 * step)
            if p2.orbit.stable:
                return p2
        except fq.FloquetError:
            pass
    for k in (1, 2, 4):
        value = bif.value + k * step
        y = simulate(
            params.replace(**{name: value}),
            periods=1500,
            y0=bif.point.y,
            record_every=1500 * REFERENCE_STEPS,
        ).y_final
        try:
            p2 = fq.shoot_from(make, value, y, 2)
        except fq.FloquetError:
            continue
        half = make(value)(p2.orbit.z, 1)[0]
        if p2.orbit.stable and np.max(np.abs(half - p2.orbit.z)) > 1e-5:
            return p2
    return None


def floquet_boundaries(params: SystemParams, tol: float = 1e-3, fine: bool = False) -> dict:
    """The four boundaries of the objective (``fine``: smaller continuation steps)."""
    d_om, d_ze = (0.01, 0.0025) if fine else (0.02, 0.005)
    # from the paper's P1 sample point Omega = 1.1 (the model has a QP/chaotic pocket at
    # the primary resonance, Omega ~ 1.0-1.05, that the paper does not show)
    om = sequence_boundaries(
        params.replace(zeta=ZETA_OMEGA_SWEEP), "Omega", np.arange(1.10, 1.50, d_om), 1.10, tol
    )
    ze = sequence_boundaries(
        params.replace(Omega=OMEGA_ZETA_SWEEP), "zeta", np.arange(0.15, 0.0195, -d_ze), 0.15, tol
    )
    return {
        "Omega_P1_loss": om["P1_loss"],
        "Omega_P1_kind": om["P1_kind"],
        "Omega_PD": om["P1_loss"] if om["P1_kind"] == "PD" else None,
        "Omega_P2_loss": om["P2_loss"],
        "Omega_P2_kind": om["P2_kind"],
        "zeta_P1_loss_value": ze["P1_loss"],
        "zeta_P1_kind": ze["P1_kind"],
        "zeta_P1_loss": ze["P1_loss"] if ze["P1_kind"] == "PD" else None,
        "zeta_P2_loss": ze["P2_loss"],
        "zeta_P2_kind": ze["P2_kind"],
    }


def floquet_cost(b: dict) -> float:
    cost = 0.0
    for key, (target, tol) in TARGETS.items():
        v = b.get(key)
        cost += MISSING if v is None else ((v - target) / tol) ** 2
    for key in ("Omega_P2_kind", "zeta_P2_kind"):
        if b.get(key) not in (None, "NS"):
            cost += WRONG_KIND
    return float(cost)


# ------------------------------------------------------------------ lambda (full state)


def lyapunov_full(params: SystemParams, y0: np.ndarray, periods: int = 2000, seed: int = 1):
    """Largest Lyapunov exponent per unit tau from a random full-state perturbation
    (``prhts.analysis.lyapunov``: the one Benettin implementation of the project)."""
    return largest_lyapunov(params, y0=y0, periods=periods, seed=seed).exponent


def lambda_checks(params: SystemParams, transient: int = 1500, periods: int = 2000) -> list:
    rows = []
    for omega, zeta, chaos in LAMBDA_POINTS:
        p = params.replace(Omega=omega, zeta=zeta)
        y = fq.attractor_state(p, transient)
        lam = lyapunov_full(p, y, periods)
        rows.append(
            {"Omega": omega, "zeta": zeta, "lambda": lam, "ok": (lam >= LAMBDA_CHAOS) == chaos}
        )
    return rows


# ------------------------------------------------------------------ search


def evaluate(changes: dict, with_lambda: bool = True, fine: bool = False) -> dict:
    """Objective of one parameter set (changes to the defaults), with its parts."""
    began = time.perf_counter()
    record = {"changes": changes}
    try:
        params = SystemParams().replace(**changes)
        b = floquet_boundaries(params, 1e-4 if fine else 1e-3, fine)
        record["boundaries"] = b
        record["floquet_cost"] = cost = floquet_cost(b)
        if with_lambda and cost < LAMBDA_GATE:
            checks = lambda_checks(params)
            record["lambda"] = checks
            cost += WRONG_LAMBDA * sum(not c["ok"] for c in checks)
        record["cost"] = cost
    except Exception as err:  # noqa: BLE001 - a failed set is logged, the search goes on
        record["error"] = f"{type(err).__name__}: {err}"
        record["cost"] = float("inf")
    record["seconds"] = round(time.perf_counter() - began, 2)
    return record


def perturb(rng, centre: dict, structure: str, spread: float) -> dict:
    """A candidate near ``centre``: each searched parameter moved by a normal step of
    ``spread`` times its physical range, clipped to the range."""
    changes = dict(STRUCTURES[structure])
    defaults = SystemParams()
    for name, (lo, hi) in RANGES.items():
        base = centre.get(name, getattr(defaults.gear, name))
        changes[name] = float(np.clip(base + spread * (hi - lo) * rng.standard_normal(), lo, hi))
    return changes


def search(structure: str, rng, budget: float, log, spread: float = 0.12) -> dict:
    """(1+1) evolution strategy from the defaults: keep a candidate if it lowers the cost;
    the step shrinks after repeated failures (1/5th-rule style)."""
    began = time.perf_counter()
    best = evaluate(dict(STRUCTURES[structure]))
    best["structure"] = structure
    log(best)
    fails = 0
    while time.perf_counter() - began < budget:
        cand = evaluate(perturb(rng, best["changes"], structure, spread))
        cand["structure"] = structure
        log(cand)
        if cand["cost"] < best["cost"]:
            best, fails = cand, 0
        else:
            fails += 1
            if fails >= 5:
                spread, fails = max(0.5 * spread, 0.02), 0
    return best


def main(argv=None) -> int:
    ap = Parser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0, help="random seed")
    ap.add_argument(
        "--structures",
        nargs="*",
        choices=tuple(STRUCTURES),
        default=list(DEFAULT_STRUCTURES),
        help="model structures to search (planet phasing, stiffness waveform)",
    )
    ap.add_argument(
        "--out",
        default=DEFAULT_CALIBRATION_DIR,
        help="folder of the calibration record (docs/calibration: ours)",
    )
    ap.add_argument(
        "--budget", type=positive_float, default=540.0, help="stop after this many seconds"
    )
    ap.add_argument(
        "--evaluate", type=json_object, help="JSON of parameter changes: evaluate this one set"
    )
    ap.add_argument(
        "--table",
        type=json_object,
        help="JSON of parameter changes: the sample-point table of this set",
    )
    ap.add_argument("--fine", action="store_true", help="with --evaluate: boundaries to 1e-4")
    args = ap.parse_args(argv)
    for flag, changes in (("--evaluate", args.evaluate), ("--table", args.table)):
        try:
            SystemParams().replace(**(changes or {}))
        except (TypeError, ValueError) as err:
            ap.error(f"{flag}: {err}")
    if args.evaluate is not None:
        rec = evaluate(args.evaluate, fine=args.fine)
        print(json.dumps(rec, indent=1, default=float))
        return 0
    if args.table is not None:
        from .sample_points import sample_point_table, table_markdown

        rows = sample_point_table(SystemParams().replace(**args.table), ("monolithic",))
        print(table_markdown(rows, ("monolithic",)))
        print(json.dumps(rows, default=float))
        return 0
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        ap.error(f"--out {out}: {err.strerror}")
    rng = np.random.default_rng(args.seed)
    path = out / f"log_seed{args.seed}.jsonl"
    results = []
    with path.open("a") as fh:

        def log(rec):
            fh.write(json.dumps(rec, default=float) + "\n")
            fh.flush()
            print(f"{rec['structure']:40s} cost {rec['cost']:8.2f} {rec.get('boundaries')}")

        for structure in args.structures:
            results.append(search(structure, rng, args.budget / len(args.structures), log))
    best = min(results, key=lambda r: r["cost"])
    (out / f"best_seed{args.seed}.json").write_text(
        json.dumps({"best": best, "per_structure": results}, indent=1, default=float)
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
