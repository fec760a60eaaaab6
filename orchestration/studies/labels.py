"""Point-by-point agreement of the motion labels of two sweeps of the same points.

    python -m orchestration.studies.labels REFERENCE.nc OTHER.nc [--out table.txt]
    prhts compare-labels results/Omega_sweep_monolithic.nc results/Omega_sweep_cosim.nc

The main job's check: the co-simulation sweep's labels against the monolithic
reference's, both labelled with Benettin's exponent (``sweep --lle``).  Prints one line
per point (value, both labels, both exponents, both 0-1 K) and a summary line.  A label
whose section did not settle within the sweep's maximum transient is marked ``*``; where
the labels differ and one of them did not settle, the point is *undecided* (a transient's
label against an attractor's), listed apart, not a disagreement.  Exit 0 when no settled
labels differ, 1 when they do, 2 on bad input (different points, a sweep without
exponents).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

from prhts.analysis.classify import criterion_text
from prhts.cli_parser import Parser

from ..sweeps.results import open_sweep
from ..sweeps.store import fixed_parameters

INCOMPLETE = ("failed", "pending")  # the labels of a point without a result


@dataclass
class PointLabels:
    value: float
    branch: str
    reference: str
    other: str
    lle_reference: float
    lle_other: float
    k_reference: float
    k_other: float
    settled_reference: bool = True
    settled_other: bool = True

    @property
    def incomplete(self) -> bool:
        """A point of either sweep that has no result (it failed, or was never computed):
        a difference, never an agreement or undecided."""
        return self.reference in INCOMPLETE or self.other in INCOMPLETE

    @property
    def agree(self) -> bool:
        return not self.incomplete and self.reference == self.other

    @property
    def undecided(self) -> bool:
        """Different labels, one of them from a section that did not settle."""
        return (
            not self.agree
            and not self.incomplete
            and not (self.settled_reference and self.settled_other)
        )

    @property
    def differs(self) -> bool:
        return not self.agree and not self.undecided


@dataclass
class LabelComparison:
    parameter: str
    criterion: str
    points: list[PointLabels]

    @property
    def agreeing(self) -> int:
        return sum(p.agree for p in self.points)

    @property
    def differing(self) -> int:
        return sum(p.differs for p in self.points)

    def table(self) -> str:
        lines = [
            f"{self.parameter:>8} {'branch':>6} {'reference':>9} {'other':>9}"
            f" {'λ ref /τ':>10} {'λ other /τ':>10} {'K ref':>6} {'K other':>7}"
        ]
        for p in self.points:
            ref = p.reference + ("" if p.settled_reference else "*")
            other = p.other + ("" if p.settled_other else "*")
            note = (
                "  <- no result"
                if p.incomplete
                else "  <- differs"
                if p.differs
                else "  <- undecided"
                if p.undecided
                else ""
            )
            lines.append(
                f"{p.value:8.4f} {p.branch:>6} {ref:>9} {other:>9}"
                f" {p.lle_reference:+10.2e} {p.lle_other:+10.2e}"
                f" {p.k_reference:6.2f} {p.k_other:7.2f}" + note
            )
        if any(not (p.settled_reference and p.settled_other) for p in self.points):
            lines.append("* the section did not settle within the sweep's maximum transient")
        lines.append(self.summary())
        return "\n".join(lines)

    def summary(self) -> str:
        n = len(self.points)
        differ = [p for p in self.points if p.differs and not p.incomplete]
        undecided = [p for p in self.points if p.undecided]
        incomplete = [p for p in self.points if p.incomplete]
        text = f"labels agree at {self.agreeing} of {n} points ({self.criterion})"
        if incomplete:
            text += (
                f"; no result at {len(incomplete)} ("
                + ", ".join(f"{self.parameter} = {p.value:.6g}" for p in incomplete)
                + ": failed or not computed)"
            )
        if undecided:
            text += (
                f"; undecided at {len(undecided)} ("
                + ", ".join(f"{self.parameter} = {p.value:.6g}" for p in undecided)
                + ": not settled)"
            )
        if differ:
            text += "; first difference at " + (
                f"{self.parameter} = {differ[0].value:.6g}: "
                f"{differ[0].reference} (reference) vs {differ[0].other}"
            )
        return text


def criterion(attrs: dict) -> str:
    """Which criterion labelled a sweep, from its stored settings."""
    return criterion_text(int(attrs.get("lle_periods", 0)))


def _settled(ds, i: int) -> bool:
    """Whether point i's section settled (sweeps written before the flag: True)."""
    return bool(ds["settled"].values[i]) if "settled" in ds.variables else True


def compare_labels(reference: str | Path, other: str | Path) -> LabelComparison:
    """Both sweeps' labels point by point; ValueError if they are not sweeps of the
    same points or the reference has no exponents."""
    ref, oth = open_sweep(reference), open_sweep(other)
    if ref.attrs.get("parameter") != oth.attrs.get("parameter"):
        raise ValueError(
            f"the sweeps vary different parameters ({ref.attrs.get('parameter')} and "
            f"{oth.attrs.get('parameter')})"
        )
    if int(ref.attrs.get("lle_periods", 0)) <= 0:
        raise ValueError(f"{reference}: the reference has no Lyapunov exponents (sweep --lle)")
    fixed = [fixed_parameters(ds.attrs) for ds in (ref, oth)]  # from the SSP or --set alike
    if fixed[0] != fixed[1]:
        raise ValueError(
            f"the sweeps fix different other parameters ({fixed[0] or 'the defaults'} and "
            f"{fixed[1] or 'the defaults'})"
        )

    def keyed(ds):
        return {
            (round(float(v), 12), str(b)): i
            for i, (v, b) in enumerate(zip(ds["value"].values, ds["branch"].values, strict=True))
        }

    kr, ko = keyed(ref), keyed(oth)
    if set(kr) != set(ko):
        missing = sorted(set(kr) ^ set(ko))[0]
        raise ValueError(
            f"the sweeps are not of the same points (e.g. {ref.attrs['parameter']} = "
            f"{missing[0]:.6g}, branch {missing[1]}, is in one only)"
        )
    points = []
    for key in sorted(kr):
        i, j = kr[key], ko[key]
        points.append(
            PointLabels(
                value=key[0],
                branch=key[1],
                reference=str(ref["label"].values[i]),
                other=str(oth["label"].values[j]),
                lle_reference=float(ref["lle"].values[i]),
                lle_other=float(oth["lle"].values[j]),
                k_reference=float(ref["k01"].values[i]),
                k_other=float(oth["k01"].values[j]),
                settled_reference=_settled(ref, i),
                settled_other=_settled(oth, j),
            )
        )
    crit_ref, crit_other = criterion(ref.attrs), criterion(oth.attrs)
    crit = crit_ref if crit_ref == crit_other else f"reference: {crit_ref}; other: {crit_other}"
    return LabelComparison(str(ref.attrs["parameter"]), crit, points)


def main(argv: list[str] | None = None) -> int:
    parser = Parser(
        prog="prhts compare-labels",
        description="point-by-point agreement of the motion labels of two sweeps",
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    parser.add_argument("reference", type=Path, help="NetCDF of the reference sweep (with --lle)")
    parser.add_argument("other", type=Path, help="NetCDF of the sweep to check")
    parser.add_argument("--out", type=Path, default=None, help="also write the table here")
    args = parser.parse_args(argv)
    for path in (args.reference, args.other):
        if not path.is_file():
            parser.error(f"no such results file: {path}")
    try:
        comparison = compare_labels(args.reference, args.other)
    except (ValueError, KeyError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    table = comparison.table()
    print(table)
    if args.out is not None:
        try:
            args.out.parent.mkdir(parents=True, exist_ok=True)
            args.out.write_text(table + "\n")
        except OSError as err:
            print(f"error: cannot write {args.out}: {err.strerror or err}", file=sys.stderr)
            return 2
    return 0 if comparison.differing == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
