"""Run the PRHTS FMUs under libcosim (libcosimpy): fixed-step or ECCO.

    python -m orchestration.interop.libcosim --fmu-dir build/fmu --out run.npz \
        [--algorithm fixed-step|ecco] [--steps-per-period 16] [--periods 20]

The two FMUs are connected (and the ECCO power bonds declared) before the first step, so
libcosim initialises them connected: in Initialization Mode it copies every connected
output to its input (``do_iteration``), which needs outputs that are valid there (the
FMUs compute them from the start state their parameters and inputs imply).  A failing FMU
makes libcosim call std::terminate from its worker thread: run it in a subprocess
(``run_in_subprocess``) where a crash must not take the caller down.

libcosim counts time in integer nanoseconds: the step is ``round(step_size * 1e9)`` ns,
reported back in the result.  ``master_with_libcosim_transfers`` drives our own FMU units
with libcosim's data flow (the converter's feedthrough torque one step late), which
reproduces its fixed-step results to round-off (docs/interop.md).
"""

import json
import subprocess
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from prhts.cli_parser import Parser

from ..cliutil import positive_int
from ..cosim.algorithms import DelayedFeedthrough
from ..cosim.master import CoSimulation
from ..cosim.recorder import Recorder
from ..cosim.system import CONNECTIONS, CONVERTER, FMU_FILES, GEAR
from ..defaults import DEFAULT_STEPS_PER_PERIOD

# ECCO power bonds: (element a, output a, input a, element b, output b, input b)
POWER_BONDS = [
    (GEAR, "omega_sun", "tau_sun", CONVERTER, "tau_pump", "omega_pump"),
    (GEAR, "omega_carrier", "tau_input", CONVERTER, "tau_turbine", "omega_turbine"),
]
DEFAULT_RECORD = [
    "gear.x",
    "gear.work_sun",
    "gear.work_input",
    "converter.work_pump",
    "converter.work_turbine",
]


@dataclass
class EccoSettings:
    """libcosimpy's EccoParams in seconds; ``None`` step sizes are set from the macro step."""

    safety_factor: float = 0.8
    step_size: float | None = None  # initial step; default: the macro step
    min_step_size: float | None = None  # default: macro step / 8
    max_step_size: float | None = None  # default: 8 x macro step
    min_change_rate: float = 0.2
    max_change_rate: float = 1.5
    abs_tolerance: float = 1e-4  # J
    rel_tolerance: float = 1e-4
    p_gain: float = 0.2
    i_gain: float = 0.15


@dataclass
class LibcosimResult:
    time: np.ndarray  # s, after every macro step, starting with the first
    values: dict  # "component.variable" -> array like ``time``
    step_ns: int  # fixed step (ns); ECCO: the initial step
    algorithm: str
    wall_time: float = 0.0
    meta: dict = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.values[name]

    @property
    def step_sizes(self) -> np.ndarray:
        """Macro step sizes (s) libcosim took (the first from t = 0)."""
        return np.diff(np.concatenate(([0.0], self.time)))

    def save(self, path: str | Path) -> None:
        np.savez(
            path,
            time=self.time,
            step_ns=self.step_ns,
            algorithm=self.algorithm,
            wall_time=self.wall_time,
            meta=json.dumps(self.meta),
            **{"v:" + k: v for k, v in self.values.items()},
        )

    @classmethod
    def load(cls, path: str | Path) -> "LibcosimResult":
        with np.load(path) as f:
            values = {k[2:]: f[k] for k in f.files if k.startswith("v:")}
            return cls(
                f["time"],
                values,
                int(f["step_ns"]),
                str(f["algorithm"]),
                float(f["wall_time"]),
                json.loads(str(f["meta"])),
            )


def _missing_input(fmu_dir: str | Path, ssp: str | Path | None) -> Path | None:
    """The first FMU (or the SSP) that a run on ``fmu_dir`` (or ``ssp``) needs and is not there."""
    paths = [ssp] if ssp is not None else [Path(fmu_dir) / f for f in FMU_FILES.values()]
    return next((Path(p) for p in paths if not Path(p).is_file()), None)


def run_libcosim(
    fmu_dir: str | Path,
    values: dict,
    stop_time: float,
    step_size: float,
    *,
    algorithm: str = "fixed-step",
    ecco: EccoSettings | None = None,
    record: list | None = None,
    ssp: str | Path | None = None,
) -> LibcosimResult:
    """Run the two PRHTS FMUs of ``fmu_dir`` under libcosim until ``stop_time`` (s).

    ``values``: component -> {variable: value}, set as libcosim initial values (before
    initialisation).  ``algorithm`` "fixed-step" or "ecco" (with the power bonds of
    POWER_BONDS).  With ``ssp`` libcosim's own SSP loader builds the fixed-step system
    (components, connections, parameter bindings) instead.  Either way the FMUs are
    connected before initialisation.  Samples ``record`` after every macro step with a
    last-value observer.
    """
    import time as wallclock

    from libcosimpy.CosimAlgorithm import CosimAlgorithm, EccoParams
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    # libcosim crashes (SIGSEGV) on a missing FMU or SSP file: check them first
    missing = _missing_input(fmu_dir, ssp)
    if missing is not None:
        raise FileNotFoundError(f"libcosim: no such file: {missing}")
    if not step_size > 0:
        raise ValueError(f"libcosim: step size must be > 0 (got {step_size})")
    log_output_level(CosimLogLevel.WARNING)
    record = list(record or DEFAULT_RECORD)
    step_ns = round(step_size * 1e9)
    h = step_ns * 1e-9
    algo = None
    slaves = {}  # keep the CosimLocalSlave objects alive with the execution
    index = {}
    if ssp is not None:
        if algorithm != "fixed-step":
            raise ValueError("libcosim's SSP loader is used here with the fixed-step algorithm")
        execution = CosimExecution.from_ssp_file(str(ssp), step_size=step_ns)
        index = {s.name.decode(): s.index for s in execution.slave_infos()}
    elif algorithm == "fixed-step":
        execution = CosimExecution.from_step_size(step_ns)
    elif algorithm == "ecco":
        e = ecco or EccoSettings()
        params = EccoParams(
            safety_factor=e.safety_factor,
            step_size=e.step_size or h,
            min_step_size=e.min_step_size or h / 8,
            max_step_size=e.max_step_size or 8 * h,
            min_change_rate=e.min_change_rate,
            max_change_rate=e.max_change_rate,
            abs_tolerance=e.abs_tolerance,
            rel_tolerance=e.rel_tolerance,
            p_gain=e.p_gain,
            i_gain=e.i_gain,
        )
        algo = CosimAlgorithm.create_ecco_algorithm(params)
        execution = CosimExecution.from_algorithm(algo)
    else:
        raise ValueError(f"unknown libcosim algorithm {algorithm!r} (fixed-step or ecco)")

    for name, fmu in FMU_FILES.items() if ssp is None else []:
        slaves[name] = CosimLocalSlave(str(Path(fmu_dir) / fmu), name)
        index[name] = execution.add_local_slave(slaves[name])
        if index[name] < 0:
            raise RuntimeError(f"libcosim cannot load {fmu}")
    refs = {
        name: {v.name.decode(): v for v in execution.slave_variables(i)}
        for name, i in index.items()
    }

    def ref(component: str, variable: str) -> int:
        return refs[component][variable].reference

    for comp, vals in values.items():
        for name, value in vals.items():
            if isinstance(value, bool):  # the FMUs' Boolean "compiled": libcosim's own default
                continue
            if isinstance(value, int) and not isinstance(value, bool):
                ok = execution.integer_initial_value(index[comp], ref(comp, name), value)
            else:
                ok = execution.real_initial_value(index[comp], ref(comp, name), float(value))
            if not ok:
                raise RuntimeError(f"libcosim refused the initial value {comp}.{name}")

    for c in CONNECTIONS if ssp is None else []:
        rc = execution.connect_real_variables(
            index[c.start_element],
            ref(c.start_element, c.start_connector),
            index[c.end_element],
            ref(c.end_element, c.end_connector),
        )
        if rc < 0:
            raise RuntimeError(f"libcosim cannot connect {c}")
    for ea, ya, ua, eb, yb, ub in POWER_BONDS if algo is not None else []:
        rc = algo.add_power_bond(
            index[ea], ref(ea, ya), ref(ea, ua), index[eb], ref(eb, yb), ref(eb, ub)
        )
        if rc < 0:
            raise RuntimeError(f"libcosim cannot add the power bond {ea}.{ya}")

    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    rec = [(v, *v.split(".", 1)) for v in record]
    times, rows = [], []
    stop_ns = round(stop_time * 1e9)
    began = wallclock.perf_counter()
    while not times or execution.status().current_time < stop_ns - step_ns // 100:
        if not execution.step():
            from libcosimpy._internal import get_last_error_message

            raise RuntimeError(f"libcosim step failed: {get_last_error_message()}")
        times.append(execution.status().current_time * 1e-9)
        rows.append([observer.last_real_values(index[c], [ref(c, n)])[0] for _, c, n in rec])
    wall = wallclock.perf_counter() - began
    data = np.array(rows, dtype=float)
    return LibcosimResult(
        np.array(times),
        {name: data[:, i] for i, (name, _, _) in enumerate(rec)},
        step_ns,
        algorithm,
        wall,
        {"ssp": str(ssp or "")},
    )


def master_with_libcosim_transfers(
    sim: CoSimulation,
    stop_time: float,
    step_size: float,
    values: dict,
    *,
    record: list | None = None,
) -> dict:
    """Our FMU units stepped the way libcosim's fixed-step algorithm (and ecos) moves data.

    After each step libcosim reads every connected output, the converter's feedthrough
    torques included, *before* any input is set: tau(t + H) is computed with the speeds of
    t, and reaches the gear one step late (our master reads it after setting the new
    speeds).  That is the master's ``DelayedFeedthrough`` algorithm.  Returns
    "component.variable" -> samples after every step.
    """
    run = sim.run(
        stop_time,
        step_size,
        algorithm=DelayedFeedthrough(),
        values=values,
        recorder=Recorder(list(record or DEFAULT_RECORD)),
    )
    return {name: values_[1:] for name, values_ in run.values.items()}


def run_in_subprocess(out: str | Path, args: list, timeout: float = 300) -> LibcosimResult:
    """``python -m orchestration.interop.libcosim --out OUT ARGS`` in a fresh interpreter."""
    root = Path(__file__).resolve().parents[2]
    cmd = [
        sys.executable,
        "-m",
        "orchestration.interop.libcosim",
        "--out",
        str(out),
        *map(str, args),
    ]
    proc = subprocess.run(cmd, cwd=root, capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0:
        raise RuntimeError(
            f"{' '.join(cmd)} exited with {proc.returncode}:\n{proc.stdout}\n{proc.stderr}"
        )
    return LibcosimResult.load(out)


def main(argv=None) -> int:
    from prhts import SystemParams

    from ..cosim.system import run_values

    parser = Parser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--fmu-dir", type=Path, default=Path("build/fmu"), help="folder of the built FMUs"
    )
    parser.add_argument("--ssp", type=Path, help="load this SSP with libcosim's SSP loader")
    parser.add_argument("--out", type=Path, required=True, help="result file (.npz)")
    parser.add_argument(
        "--algorithm", choices=("fixed-step", "ecco"), default="fixed-step", help="master algorithm"
    )
    parser.add_argument(
        "--steps-per-period",
        type=positive_int,
        default=DEFAULT_STEPS_PER_PERIOD,
        help="macro steps per mesh period",
    )
    parser.add_argument("--periods", type=positive_int, default=20, help="mesh periods to simulate")
    parser.add_argument(
        "--abs-tolerance",
        type=float,
        default=EccoSettings.abs_tolerance,
        help="ECCO absolute tolerance",
    )
    parser.add_argument(
        "--rel-tolerance",
        type=float,
        default=EccoSettings.rel_tolerance,
        help="ECCO relative tolerance",
    )
    parser.add_argument("--min-step", type=float, help="ECCO minimum step, s")
    parser.add_argument("--max-step", type=float, help="ECCO maximum step, s")
    args = parser.parse_args(argv)
    try:
        import libcosimpy  # noqa: F401 - an optional importer, not a dependency of prhts
    except ImportError:
        parser.error("needs libcosim's Python binding: pip install libcosimpy")
    missing = _missing_input(args.fmu_dir, args.ssp)
    if missing is not None:
        parser.error(f"no such file: {missing} (give --fmu-dir or --ssp)")
    try:
        params = SystemParams()
        m = args.steps_per_period
        step_ns = round(params.gear.mesh_period / m * 1e9)
        result = run_libcosim(
            args.fmu_dir,
            run_values(params, m),
            args.periods * m * step_ns * 1e-9,
            step_ns * 1e-9,
            algorithm=args.algorithm,
            ecco=EccoSettings(
                abs_tolerance=args.abs_tolerance,
                rel_tolerance=args.rel_tolerance,
                min_step_size=args.min_step,
                max_step_size=args.max_step,
            ),
            ssp=args.ssp,
        )
        result.save(args.out)
    except (ValueError, RuntimeError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
