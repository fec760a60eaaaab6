"""Bifurcation sweep of one PRHTS parameter (Omega, zeta, or any parameter by name).

    python -m orchestration.sweep --param Omega --range 1.0 1.6 --points 61
    python orchestration/sweep.py --param zeta --range 0.02 0.08 --points 61 --set Omega=1.3

Each point runs to the attractor (``--transient`` mesh periods), samples ``--record``
Poincaré points of x and classifies the motion.  Points run in parallel on a Dask
cluster: a local one with a worker per core by default, or ``--scheduler ADDRESS``.
Results go to a NetCDF file (``--out``) with everything needed to reproduce them; a
re-run with the same arguments skips the finished points.  ``--figure`` draws the
bifurcation diagram.
"""

import argparse
import dataclasses
import hashlib
import os
import sys
from pathlib import Path

if __package__ in (None, ""):  # run as a script: make the project importable
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import numpy as np  # noqa: E402

from orchestration.errors import CoSimulationError  # noqa: E402
from orchestration.master import ALGORITHMS  # noqa: E402
from orchestration.points import ENGINES, PointResult, PointSpec, compute_point  # noqa: E402
from orchestration.results import ResultStore  # noqa: E402
from orchestration.study import DEFAULT_ALGORITHM, DEFAULT_STEPS_PER_PERIOD, REFERENCE_STEPS  # noqa: E402
from prhts import GearTrainParams, SystemParams, TorqueConverterParams  # noqa: E402

CONTINUATION = ("none", "up", "down", "both")
INTEGER_PARAMETERS = {"n_planets", "z_sun", "z_planet"}


@dataclasses.dataclass
class SweepConfig:
    parameter: str
    start: float
    stop: float
    points: int
    engine: str = "cosim"
    base: dict = dataclasses.field(default_factory=dict)
    transient: int = 800
    record: int = 200
    continuation: str = "none"
    lle_periods: int = 0
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD
    algorithm: str = DEFAULT_ALGORITHM
    ssp: str = "build/PRHTS.ssp"

    def validate(self) -> None:
        names = {f.name for f in dataclasses.fields(GearTrainParams)} | {
            f.name for f in dataclasses.fields(TorqueConverterParams)
        }
        if self.parameter not in names:
            raise CoSimulationError(f"unknown parameter {self.parameter!r}")
        if not (np.isfinite(self.start) and np.isfinite(self.stop)) or not self.start < self.stop:
            raise CoSimulationError(
                f"--range: start must be below stop (got {self.start} .. {self.stop})"
            )
        if self.points < 2:
            raise CoSimulationError(f"--points must be >= 2 (got {self.points})")
        if self.engine not in ENGINES:
            raise CoSimulationError(
                f"--engine must be one of {', '.join(ENGINES)} (got {self.engine!r})"
            )
        if self.continuation not in CONTINUATION:
            raise CoSimulationError(
                f"--continuation must be one of {', '.join(CONTINUATION)} (got {self.continuation!r})"
            )
        if self.transient < 0 or self.record < 40:
            raise CoSimulationError(
                f"--transient must be >= 0 and --record >= 40 (got {self.transient}, {self.record})"
            )
        if self.steps_per_period < 1 or REFERENCE_STEPS % self.steps_per_period:
            raise CoSimulationError(
                f"--steps-per-period must divide {REFERENCE_STEPS} (got {self.steps_per_period})"
            )
        if self.algorithm not in ALGORITHMS:
            raise CoSimulationError(f"unknown algorithm {self.algorithm!r}")
        if self.engine == "cosim" and not Path(self.ssp).is_file():
            raise CoSimulationError(f"SSP file not found: {self.ssp} (run ./build.sh)")
        for name in self.base:
            if name not in names:
                raise CoSimulationError(f"unknown parameter {name!r}")
        if self.parameter in self.base:
            raise CoSimulationError(
                f"--set {self.parameter} conflicts with the swept parameter {self.parameter}"
            )
        if self.record < 100 and not self.lle_periods:
            raise CoSimulationError(
                f"--record must be >= 100 for the 0-1 test unless --lle is given (got {self.record})"
            )
        for value in (self.start, self.stop):  # every grid value must give a valid system
            try:
                SystemParams().replace(**self.base, **{self.parameter: self._cast(value)})
            except ValueError as err:
                raise CoSimulationError(str(err)) from None

    def _cast(self, value):
        return int(round(value)) if self.parameter in INTEGER_PARAMETERS else float(value)

    def grid(self) -> list:
        return [self._cast(v) for v in np.linspace(self.start, self.stop, self.points)]

    def branches(self) -> dict:
        """branch name -> values in the order they are computed."""
        grid = self.grid()
        if self.continuation == "none":
            return {"fresh": grid}
        out = {}
        if self.continuation in ("up", "both"):
            out["up"] = grid
        if self.continuation in ("down", "both"):
            out["down"] = grid[::-1]
        return out

    def spec(self, value) -> PointSpec:
        return PointSpec(
            self.parameter,
            value,
            tuple(sorted(self.base.items())),
            self.engine,
            self.transient,
            self.record,
            self.lle_periods,
            self.steps_per_period,
            self.algorithm,
            str(Path(self.ssp).resolve()),
        )

    def manifest(self) -> dict:
        """What makes two sweeps the same: settings, and the SSP's content (not its path)."""
        d = dataclasses.asdict(self)
        d["ssp"] = (
            hashlib.sha256(Path(self.ssp).read_bytes()).hexdigest()
            if self.engine == "cosim"
            else ""
        )
        if self.engine == "monolithic":
            d["steps_per_period"], d["algorithm"] = REFERENCE_STEPS, "rk4"
        return d


def connect(scheduler: str | None, workers: int | None):
    """A Dask client: to ``scheduler`` if given, else to a new local cluster."""
    from dask.distributed import Client, LocalCluster

    if scheduler:
        try:
            return Client(scheduler, timeout="10s"), None
        except (OSError, TimeoutError) as err:
            raise CoSimulationError(
                f"cannot reach the Dask scheduler at {scheduler}: {err}"
            ) from None
    n = workers or os.cpu_count() or 1
    cluster = LocalCluster(
        n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None
    )
    return Client(cluster), cluster


def run_sweep(
    config: SweepConfig, out: Path, *, scheduler=None, workers=None, progress=True
) -> Path:
    """Compute every unfinished point, save each as it finishes, write the NetCDF file."""
    from dask.distributed import as_completed

    config.validate()
    store = ResultStore(out, config.manifest())
    branches = config.branches()
    total = sum(len(v) for v in branches.values())
    client, cluster = connect(scheduler, workers)
    bar = None
    try:
        if progress:
            from tqdm import tqdm

            bar = tqdm(total=total, desc=f"{config.parameter} sweep ({config.engine})", unit="pt")
        futures = as_completed()
        meta = {}

        def submit(branch, index, start):
            spec = config.spec(branches[branch][index])
            f = client.submit(compute_point, spec, start, pure=False)
            meta[f.key] = (branch, index)
            futures.add(f)

        def advance(branch, index, start):
            """Skip finished points of a chain; submit its next unfinished one.

            The points after it were continued from a state that is about to change
            (it failed, or was lost), so they are computed again too."""
            values = branches[branch]
            while index < len(values):
                done = store.load(branch, index)
                if done is None:
                    store.discard_after(branch, index)
                    submit(branch, index, start)
                    return
                if bar:
                    bar.update()
                start = done.final_state
                index += 1

        if config.continuation == "none":
            for index in range(total):
                done = store.load("fresh", index)
                if done is None:
                    submit("fresh", index, None)
                elif bar:
                    bar.update()
        else:
            for branch in branches:
                advance(branch, 0, None)
        for future in futures:
            branch, index = meta.pop(future.key)
            try:
                result = future.result()
            except Exception as err:  # noqa: BLE001 - a lost worker fails this point only
                value = branches[branch][index]
                empty = np.full(config.record, np.nan)
                result = PointResult(
                    value, empty, empty, error=f"{type(err).__name__}: {err}".splitlines()[0]
                )
            store.save(branch, index, result)
            if bar:
                bar.update()
                bar.set_postfix_str(f"{config.parameter}={result.value:.5g} {result.label}")
            if config.continuation != "none":
                advance(
                    branch, index + 1, result.final_state or None
                )  # a failed point restarts fresh
    finally:
        if bar:
            bar.close()
        client.close()
        if cluster is not None:
            cluster.close()
    attrs = {
        **config.manifest(),
        "title": f"PRHTS bifurcation sweep of {config.parameter}",
        "section": "stroboscopic, once per mesh period, at t = k T_m",
    }
    return store.assemble(branches, attrs)


def parse_set(items, flag: str = "--set") -> dict:
    """NAME=VALUE items as parameter changes (integers where the parameter is one)."""
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep:
            raise CoSimulationError(f"{flag} {item!r}: expected NAME=VALUE")
        try:
            number = float(value)
        except ValueError:
            raise CoSimulationError(f"{flag} {name}: {value!r} is not a number") from None
        out[name] = int(number) if name in INTEGER_PARAMETERS and number.is_integer() else number
    return out


def load_params_file(path: str) -> dict:
    import json

    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError) as err:
        raise CoSimulationError(f"--params-file {path}: {err}") from None
    if not isinstance(data, dict):
        raise CoSimulationError(f"--params-file {path}: expected a JSON object of NAME: VALUE")
    return data


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--param", default="Omega", help="parameter to sweep (default Omega)")
    p.add_argument("--range", nargs=2, type=float, metavar=("START", "STOP"), default=(1.0, 1.6))
    p.add_argument("--points", type=int, default=61)
    p.add_argument("--engine", choices=ENGINES, default="cosim")
    p.add_argument(
        "--set", action="append", default=[], metavar="NAME=VALUE", help="other parameters"
    )
    p.add_argument("--params-file", help="JSON object of other parameters (--set wins)")
    p.add_argument("--transient", type=int, default=800, help="mesh periods discarded per point")
    p.add_argument("--record", type=int, default=200, help="Poincare points recorded per point")
    p.add_argument(
        "--continuation",
        choices=CONTINUATION,
        default="none",
        help="start each point from the previous one's final state, sweeping up, down or both",
    )
    p.add_argument(
        "--lle",
        type=int,
        default=0,
        metavar="PERIODS",
        help="largest Lyapunov exponent over PERIODS mesh periods (monolithic engine)",
    )
    p.add_argument(
        "--steps-per-period",
        type=int,
        default=DEFAULT_STEPS_PER_PERIOD,
        help="macro steps per mesh period (cosim)",
    )
    p.add_argument(
        "--algorithm",
        choices=ALGORITHMS,
        default=DEFAULT_ALGORITHM,
        help="master algorithm (cosim)",
    )
    p.add_argument("--ssp", default="build/PRHTS.ssp")
    p.add_argument("--workers", type=int, help="local Dask workers (default: one per core)")
    p.add_argument(
        "--scheduler", help="address of an existing Dask scheduler, e.g. tcp://host:8786"
    )
    p.add_argument(
        "--out", type=Path, help="NetCDF results file (default results/<param>_sweep_<engine>.nc)"
    )
    p.add_argument("--figure", type=Path, help="bifurcation diagram to write (PNG or PDF)")
    p.add_argument("--no-progress", action="store_true")
    return p


def main(argv=None) -> int:
    args = build_parser().parse_args(argv)
    try:
        base = load_params_file(args.params_file) if args.params_file else {}
        base.update(parse_set(args.set))
        if args.lle and args.engine != "monolithic":
            raise CoSimulationError("--lle needs --engine monolithic")
        if args.workers is not None and args.workers < 1:
            raise CoSimulationError(f"--workers must be >= 1 (got {args.workers})")
        config = SweepConfig(
            args.param,
            args.range[0],
            args.range[1],
            args.points,
            args.engine,
            base,
            args.transient,
            args.record,
            args.continuation,
            args.lle,
            args.steps_per_period,
            args.algorithm,
            args.ssp,
        )
        out = args.out or Path("results") / f"{args.param}_sweep_{args.engine}.nc"
        out.parent.mkdir(parents=True, exist_ok=True)
        path = run_sweep(
            config,
            out,
            scheduler=args.scheduler,
            workers=args.workers,
            progress=not args.no_progress,
        )
        print(f"wrote {path}")
        if args.figure:
            from orchestration.figures import bifurcation_diagram

            print(f"wrote {bifurcation_diagram(path, args.figure)}")
        return 0
    except CoSimulationError as err:
        print(f"error: {err}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
