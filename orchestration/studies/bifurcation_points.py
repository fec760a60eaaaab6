"""Bifurcation points of the PRHTS from Floquet multipliers, against a brute-force sweep.

``python -m orchestration.studies.bifurcation_points [--out DIR] [--set NAME=VALUE ...]``

For the Omega sweep at zeta = 0.035 and the zeta sweep at Omega = 1.3 (monolithic engine):

* Floquet: the P1 orbit continued over the whole range (stable and unstable parts), the
  stable P2 orbit born at its period doubling, every bifurcation on them located to 1e-4;
* brute force: a continuation sweep of the stroboscopic map (each point starts from the
  previous final state), the period of the recorded Poincaré points, and where the period
  first changes;
* the largest Lyapunov exponent (full-state random perturbation) on a grid past the
  torus, for the chaos onset.

Writes ``bifurcation_points.json`` and ``floquet_bifurcation.png`` into ``--out``.
"""

import json
import sys
from pathlib import Path

import numpy as np

from prhts import SystemParams
from prhts import gear_train as gt
from prhts.analysis import detect_period
from prhts.analysis import floquet as fq
from prhts.cli_parser import Parser
from prhts.monolithic import poincare_section

from ..defaults import DEFAULT_CALIBRATION_DIR
from ..errors import CoSimulationError
from ..parameter_options import add_parameter_options, parameter_changes
from .calibrate import LAMBDA_CHAOS, lyapunov_full, stable_doubled

SWEEPS = {
    "Omega": {"fixed": {"zeta": 0.035}, "range": (1.10, 1.45), "lambda": (1.26, 1.50)},
    "zeta": {"fixed": {"Omega": 1.3}, "range": (0.15, 0.02), "lambda": (0.020, 0.050)},
}


def _x(pmap: fq.PRHTSMap, y: np.ndarray) -> float:
    return float(gt.dimensionless_displacement(0.0, y, pmap.pg)[0])


def floquet_sweep(params: SystemParams, name: str, lo: float, hi: float, step: float) -> dict:
    make = fq.prhts_map_factory(params, name)
    values = (
        np.arange(lo, hi + 0.5 * step, step)
        if hi > lo
        else np.arange(lo, hi - 0.5 * abs(step), -abs(step))
    )
    step = values[1] - values[0]
    y0 = fq.attractor_state(params.replace(**{name: values[0]}), transient=1500)
    p1 = fq.continue_branch(make, values, y0, 1)
    bifs = [b for b in fq.detect(make, p1, kinds=("PD", "fold", "NS"), tol=1e-4)]
    first = fq.first_instability(make, p1, 1e-4)
    out = {
        "P1": [(b.value, _x(make(b.value), b.y), b.orbit.stable) for b in p1],
        "P1_bifurcations": [(b.kind, b.value) for b in bifs],
        "P1_first_instability": None if first is None else (first.kind, first.value),
        "P2": [],
        "P2_bifurcations": [],
        "P2_first_instability": None,
    }
    if first is None or first.kind != "PD":
        return out
    p2 = stable_doubled(make, params, name, first, step)
    if p2 is None:
        return out
    rest = [v for v in values if (v - p2.value) * step > 0]
    branch = fq.continue_branch(make, [p2.value] + rest, p2.y, 2)
    for b in branch:
        pm = make(b.value)
        y2 = pm.expand(pm(b.orbit.z, 1))[0]
        out["P2"].append((b.value, _x(pm, b.y), _x(pm, y2), b.orbit.stable))
    out["P2_bifurcations"] = [(b.kind, b.value) for b in fq.detect(make, branch, tol=1e-4)]
    f2 = fq.first_instability(make, branch, 1e-4)
    out["P2_first_instability"] = None if f2 is None else (f2.kind, f2.value)
    if branch and branch[-1].value != values[-1]:
        out["P2_branch_end"] = branch[-1].value  # Newton failed past it: a fold
    return out


def brute_force(params: SystemParams, name: str, values, transient: int = 800, record: int = 64):
    """Continuation sweep of the stroboscopic map: period and Poincaré x at each value."""
    rows = []
    y = None
    for i, v in enumerate(values):
        p = params.replace(**{name: float(v)})
        sec = poincare_section(
            p, transient_periods=2000 if i == 0 else transient, periods=record, y0=y
        )
        y = sec.y_final
        pts = np.column_stack([sec["x"][1:], sec["x_dot"][1:]])
        period = detect_period(pts, 16, 1e-4)[0] if np.all(np.isfinite(pts)) else -1
        rows.append((float(v), int(period), sec["x"][1:].tolist()))
    return rows


def bracket(rows, from_period: int) -> tuple | None:
    """The last value with ``from_period`` and the next value, where that period ends."""
    seen = False
    for a, b in zip(rows[:-1], rows[1:], strict=True):
        if a[1] == from_period:
            seen = True
            if b[1] != from_period:
                return a[0], b[0]
        elif seen:
            break
    return None


def chaos_onset(params: SystemParams, name: str, values) -> list:
    rows = []
    for v in values:
        p = params.replace(**{name: float(v)})
        sec = poincare_section(p, transient_periods=1500, periods=1)
        rows.append((float(v), lyapunov_full(p, sec.y_final, 2000)))
    return rows


def figure(results: dict, path: Path) -> None:
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(12, 4.5))
    for ax, (name, res) in zip(axes, results.items(), strict=True):
        for v, _period, xs in res["brute_force"]:
            ax.plot([v] * len(xs), xs, ".", ms=1, color="0.6")
        fl = res["floquet"]
        p1 = np.array([(v, x, s) for v, x, s in fl["P1"]])
        if len(p1):
            st = p1[:, 2] > 0.5
            ax.plot(p1[st, 0], p1[st, 1], "b.", ms=3, label="P1 stable")
            ax.plot(p1[~st, 0], p1[~st, 1], "bx", ms=3, label="P1 unstable")
        p2 = np.array([(v, a, b, s) for v, a, b, s in fl["P2"]])
        if len(p2):
            st = p2[:, 3] > 0.5
            for col in (1, 2):
                ax.plot(p2[st, 0], p2[st, col], "r.", ms=3, label="P2 stable" if col == 1 else None)
                ax.plot(
                    p2[~st, 0], p2[~st, col], "rx", ms=3, label="P2 unstable" if col == 1 else None
                )
        marks = fl["P1_bifurcations"] + fl["P2_bifurcations"]
        if fl.get("P2_branch_end") is not None:
            marks = marks + [("fold", fl["P2_branch_end"])]
        for kind, v in marks:
            ax.axvline(v, color={"PD": "g", "NS": "m", "fold": "k"}[kind], lw=0.8, ls="--")
            ax.text(v, ax.get_ylim()[1], kind, rotation=90, va="top", fontsize=7)
        ax.set_xlabel(name)
        ax.set_ylabel("x (Poincaré)")
        ax.set_title(f"{name} sweep: brute force (grey), Floquet branches, bifurcations")
        ax.legend(fontsize=7, loc="lower left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)


def _rounded(obj):
    """Six significant digits: the JSON stays small and loses nothing measured."""
    if isinstance(obj, (float, np.floating)):
        return float(f"{float(obj):.6g}")
    if isinstance(obj, (list, tuple)):
        return [_rounded(x) for x in obj]
    if isinstance(obj, dict):
        return {k: _rounded(v) for k, v in obj.items()}
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    return obj


def main(argv=None) -> int:
    ap = Parser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--out",
        default=DEFAULT_CALIBRATION_DIR,
        help="folder of the record (docs/calibration: ours)",
    )
    add_parameter_options(ap)
    ap.add_argument("--figure-only", action="store_true", help="redraw from the JSON")
    ap.add_argument(
        "--sweeps",
        nargs="*",
        choices=tuple(SWEEPS),
        default=list(SWEEPS),
        help="recompute only these (the others are read from the folder's JSON)",
    )
    args = ap.parse_args(argv)
    out = Path(args.out)
    record = out / "bifurcation_points.json"
    if (args.figure_only or set(args.sweeps) != set(SWEEPS)) and not record.is_file():
        ap.error(f"no {record} to read (run once with every sweep, or give --out)")
    if args.figure_only:
        results = json.loads(record.read_text())
        figure(results, out / "floquet_bifurcation.png")
        return 0
    try:
        base = SystemParams().replace(**parameter_changes(args.set, args.params_file))
    except (CoSimulationError, ValueError) as err:
        ap.error(str(err).splitlines()[0])
    out.mkdir(parents=True, exist_ok=True)
    results = {}
    if set(args.sweeps) != set(SWEEPS):
        results = json.loads(record.read_text())
    for name, spec in SWEEPS.items():
        if name not in args.sweeps:
            continue
        params = base.replace(**spec["fixed"])
        lo, hi = spec["range"]
        step = 0.01 if name == "Omega" else 0.0025
        fl = floquet_sweep(params, name, lo, hi, step)
        bf_step = 0.0025 if name == "Omega" else 0.00125
        n = int(round(abs(hi - lo) / bf_step)) + 1
        rows = brute_force(params, name, np.linspace(lo, hi, n))
        l_lo, l_hi = spec["lambda"]
        lam = chaos_onset(params, name, np.linspace(l_lo, l_hi, 13))
        results[name] = {
            "fixed": spec["fixed"],
            "floquet": fl,
            "brute_force": rows,
            "brute_P1_end": bracket(rows, 1),
            "brute_P2_end": bracket(rows, 2),
            "lambda": lam,
            "chaotic_values": [v for v, lam_v in lam if lam_v >= LAMBDA_CHAOS],
        }
        print(
            name,
            "Floquet P1:",
            fl["P1_first_instability"],
            "P2:",
            fl["P2_first_instability"],
            "| brute P1 ends",
            results[name]["brute_P1_end"],
            "P2 ends",
            results[name]["brute_P2_end"],
            "| lambda >= 0.002 at",
            [round(v, 4) for v in results[name]["chaotic_values"]],
            flush=True,
        )
    (out / "bifurcation_points.json").write_text(
        json.dumps(_rounded(results), separators=(",", ":"))
    )
    figure(results, out / "floquet_bifurcation.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
