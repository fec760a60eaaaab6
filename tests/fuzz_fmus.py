"""Fuzzing both FMUs through FMPy, every case in a child process that may crash or hang.

A case is a call sequence on one FMU: parameters, inputs, step sizes, communication
points, life-cycle calls in legal and illegal orders, unknown value references, wrong
types, FMU state get/set/serialize/deserialize (also of empty or garbage bytes), calls
after an error, instances freed and made anew, garbage collections in between.

Run as a script for the long figures (cases, crashes, hangs, contract violations)::

    python tests/fuzz_fmus.py --cases 800 --seed 1 --fmu-dir build/fmu [--batch 1]

(``--fmu-dir build/fmu-native``: the native twins.)

``--batch 1`` runs every case in a fresh child; larger batches run several cases per
child (faster; a crash then ends the child and the rest of its batch is re-run in a new
one).  tests/test_fuzz.py draws cases with hypothesis and runs them the same way.

The child only needs FMPy: it is this file run with ``--child``; it reads one JSON case
per line on stdin and answers one JSON result per line on stdout.
"""

from __future__ import annotations

import argparse
import json
import math
import random
import select
import subprocess
import sys
import tempfile
import time
from pathlib import Path

MODELS = ("PlanetaryGearTrain", "TorqueConverter")
OK, WARNING, DISCARD, ERROR, FATAL = range(5)
TYPES = ("Real", "Integer", "Boolean", "String")

SPECIAL_REALS = [
    0.0,
    -0.0,
    -1.0,
    1.0,
    5e-324,
    -5e-324,
    1e-300,
    1e300,
    -1e300,
    math.nan,
    math.inf,
    -math.inf,
    2.0**31,
]
SPECIAL_INTS = [0, 1, -1, 2, 3, 7, 1000, 2**31 - 1, -(2**31)]
FACTORS = [0.5, 0.9, 1.0, 1.1, 2.0, 10.0, 1e-3, 1e3, -1.0, 1e-300, 1e300]
STEP_SIZES = [1.5e-5, 1e-5, 3e-5, 1e-4, 1e-3, 0.1, 0.0, -1e-5, 1e-300, 1e300, math.nan, math.inf]


# --- case generation -----------------------------------------------------------------
class RandomDraw:
    """Draws from random.Random (the script)."""

    def __init__(self, rnd: random.Random):
        self.rnd = rnd

    def choice(self, seq):
        return seq[self.rnd.randrange(len(seq))]

    def integer(self, lo: int, hi: int) -> int:
        return self.rnd.randint(lo, hi)


class HypothesisDraw:
    """Draws from hypothesis' data object (the test: shrinkable)."""

    def __init__(self, data):
        from hypothesis import strategies as st

        self.data, self.st = data, st

    def choice(self, seq):
        return self.data.draw(self.st.sampled_from(seq))

    def integer(self, lo: int, hi: int) -> int:
        return self.data.draw(self.st.integers(lo, hi))


def fmu_file(fmu_dir: Path, model: str) -> Path:
    """The FMU of ``model`` in ``fmu_dir``: the PythonFMU one (``<model>.fmu``) or its
    native twin (``<model>Native.fmu``, fmu/native), whichever the folder holds."""
    for name in (f"{model}.fmu", f"{model}Native.fmu"):
        if (fmu_dir / name).is_file():
            return fmu_dir / name
    return fmu_dir / f"{model}.fmu"


def variables(fmu_dir: Path) -> dict:
    """model -> list of (name, vr, type, causality, start) from the model descriptions."""
    from fmpy import read_model_description

    out = {}
    for model in MODELS:
        md = read_model_description(str(fmu_file(fmu_dir, model)))
        out[model] = [
            (v.name, v.valueReference, v.type, v.causality, v.start) for v in md.modelVariables
        ]
    return out


def _value(draw, typ: str, start):
    if typ == "Integer":  # (an Integer access to any variable: a Boolean's start is "true")
        number = {"true": 1, "false": 0}.get(start, start)
        if number not in (None, "") and draw.integer(0, 1):
            return int(float(number)) + draw.choice([-2, -1, 0, 1, 2, 3])
        return draw.choice(SPECIAL_INTS)
    if typ == "Boolean":
        return draw.choice([0, 1])
    if typ == "String":
        return draw.choice(["", "x", "1.0"])
    start = float(start) if start not in (None, "", "true", "false") else 1.0
    if draw.integer(0, 1):
        return start * draw.choice(FACTORS)
    return draw.choice(SPECIAL_REALS)


def _set(draw, var, typ=None):
    name, vr, vtype, causality, start = var
    typ = typ or vtype
    return ["set", typ, vr, _value(draw, vtype if typ == vtype else typ, start)]


def _random_op(draw, vars_):
    kind = draw.choice(
        [
            "set",
            "set",
            "set_wrong",
            "get",
            "get_wrong",
            "step",
            "setup",
            "enter",
            "exit",
            "terminate",
            "reset",
            "getstate",
            "setstate",
            "freestate",
            "serialize",
            "deserialize",
            "gc",
            "renew",
            "unknown_vr",
        ]
    )
    var = draw.choice(vars_)
    if kind == "set":
        return _set(draw, var)
    if kind == "set_wrong":
        return _set(draw, var, draw.choice([t for t in TYPES if t != var[2]]))
    if kind == "get":
        return ["get", var[2], var[1]]
    if kind == "get_wrong":
        return ["get", draw.choice([t for t in TYPES if t != var[2]]), var[1]]
    if kind == "unknown_vr":
        vr = draw.choice([len(vars_), len(vars_) + 7, 2**31 - 1, 2**32 - 1])
        if draw.integer(0, 1):
            return ["get", draw.choice(TYPES[:2]), vr]
        return ["set", draw.choice(TYPES[:2]), vr, 1]
    if kind == "step":
        return [
            "step",
            draw.choice(["now", "now", "now", 0.0, -1.0, 1e300, math.nan]),
            draw.choice(STEP_SIZES),
        ]
    if kind == "setup":
        return ["setup", draw.choice([0.0, 0.0, 1.0, -1.0, math.nan])]
    if kind in ("setstate", "freestate", "serialize"):
        return [kind, draw.integer(0, 2)]
    if kind == "deserialize":
        kinds = ["valid", "empty", "garbage", "truncated", "other", "corrupt", "extended"]
        return ["deserialize", draw.choice(kinds)]
    return [kind]


def make_case(draw, vars_by_model: dict) -> dict:
    """A plausible run (setup, init with some sets, steps with inputs and reads,
    terminate) with random mutations: ops inserted, dropped, duplicated or moved."""
    model = draw.choice(MODELS)
    vars_ = vars_by_model[model]
    params = [v for v in vars_ if v[3] == "parameter"]
    inputs = [v for v in vars_ if v[3] == "input"]
    readable = [v for v in vars_ if v[3] in ("output", "calculatedParameter", "input")]
    # the integer parameters (substeps, counts) and the inputs at initialization get
    # more than their share: they steer loops and the start state
    favoured = [v for v in params if v[2] == "Integer"] + inputs
    ops = [["setup", 0.0], ["enter"]]
    for _ in range(draw.integer(0, 3)):
        ops.append(_set(draw, draw.choice(params if draw.integer(0, 2) else favoured)))
    ops.append(["exit"])
    for _ in range(draw.integer(1, 6)):
        if draw.integer(0, 2) == 0:
            ops.append(_set(draw, draw.choice(inputs)))
        ops.append(
            [
                "step",
                "now",
                draw.choice(STEP_SIZES[:4]) if draw.integer(0, 3) else draw.choice(STEP_SIZES),
            ]
        )
        var = draw.choice(readable)
        ops.append(["get", var[2], var[1]])
    ops.append(["terminate"])
    for _ in range(draw.integer(0, 6)):
        what = draw.integer(0, 3)
        i = draw.integer(0, len(ops))
        if what == 0:
            ops.insert(i, _random_op(draw, vars_))
        elif what == 1 and ops:
            ops.pop(min(i, len(ops) - 1))
        elif what == 2 and ops:
            ops.insert(i, list(ops[min(i, len(ops) - 1)]))
        else:
            ops.append(_random_op(draw, vars_))
    return {"model": model, "ops": ops}


# --- the child: runs cases through FMPy ----------------------------------------------
class _Instance:
    """One FMU instance whose log lines land in self.log as (status, text)."""

    def __init__(self, md, directory, name):
        from fmpy.fmi2 import FMU2Slave

        from orchestration.cosim.fmu_unit import make_callbacks

        self.log = []
        self.callbacks = make_callbacks(self.log)
        self.fmu = FMU2Slave(
            guid=md.guid,
            unzipDirectory=directory,
            modelIdentifier=md.coSimulation.modelIdentifier,
            instanceName=name,
        )
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=True)
        self.states = []
        self.serialized = None

    def free(self):
        for state in self.states:
            if state is not None:
                self.fmu.freeFMUstate(state)
        self.states = []
        self.fmu.freeInstance()


# FMPy's logger callbacks of freed instances stay referenced: PythonFMU 0.7's binary could
# log late, and --fmu-dir may name FMUs built with it
_KEEP = []


# serialized states every FMU refuses at fmi2DeSerializeFMUstate
INVALID_STATES = ("empty", "garbage", "truncated", "corrupt", "extended")


def _flipped(blob: bytes) -> bytes:
    """blob with one bit of its middle byte flipped (inside a double of a real state)."""
    i = len(blob) // 2
    return blob[:i] + bytes([blob[i] ^ 0x04]) + blob[i + 1 :]


def _run_op(inst, op, t, peers):
    """Run one op; returns (status, value, new time)."""
    from fmpy.fmi2 import fmi2FMUstate

    fmu = inst.fmu
    kind = op[0]
    value = None
    if kind == "setup":
        fmu.setupExperiment(startTime=op[1])
        t = op[1]
    elif kind == "enter":
        fmu.enterInitializationMode()
    elif kind == "exit":
        fmu.exitInitializationMode()
    elif kind == "terminate":
        fmu.terminate()
    elif kind == "reset":
        fmu.reset()
        t = 0.0
    elif kind == "step":
        now = t if op[1] == "now" else op[1]
        fmu.doStep(currentCommunicationPoint=now, communicationStepSize=op[2])
        t = now + op[2]
    elif kind == "set":
        typ, vr, v = op[1], op[2], op[3]
        getattr(fmu, "set" + typ)([vr], [v if typ != "String" else str(v)])
    elif kind == "get":
        value = getattr(fmu, "get" + op[1])([op[2]])[0]
        value = value.decode("utf-8", "replace") if isinstance(value, bytes) else value
    elif kind == "getstate":
        inst.states.append(fmu.getFMUstate())
    elif kind == "setstate":
        if inst.states:
            state = inst.states[op[1] % len(inst.states)]
            if state is not None:
                fmu.setFMUstate(state)
    elif kind == "freestate":
        if inst.states:
            i = op[1] % len(inst.states)
            state, inst.states[i] = inst.states[i], None
            if state is not None:
                fmu.freeFMUstate(state)
    elif kind == "serialize":
        if inst.states and inst.states[op[1] % len(inst.states)] is not None:
            inst.serialized = fmu.serializeFMUstate(inst.states[op[1] % len(inst.states)])
    elif kind == "deserialize":
        which = op[1]
        if which == "valid" and not inst.serialized:
            return "skipped", t
        data = {
            "valid": inst.serialized or b"",
            "empty": b"",
            "garbage": bytes(range(7, 90)),
            "truncated": (inst.serialized or b"\x80\x04")[:-3],
            # (the format's checksum and size: docs/interop.md, FMU states)
            "corrupt": _flipped(inst.serialized or b"\x80\x04"),
            "extended": (inst.serialized or b"\x80\x04") + b"\0",
            "other": peers.get("serialized") or b"\x80\x04N.",
        }[which]
        state = fmi2FMUstate()
        fmu.deSerializeFMUstate(data, state)
        inst.states.append(state)
        fmu.setFMUstate(state)
    elif kind == "gc":
        import gc

        gc.collect()
    else:
        raise ValueError(f"unknown op {kind}")
    return value, t


def _child() -> None:
    import gc

    from fmpy import extract, read_model_description
    from fmpy.fmi1 import FMICallException

    fmu_dir = Path(sys.argv[sys.argv.index("--child") + 1])
    unpacked = {}
    peers = {}
    for line in sys.stdin:
        case = json.loads(line)
        model = case["model"]
        if model not in unpacked:
            path = str(fmu_file(fmu_dir, model))
            unpacked[model] = (read_model_description(path), extract(path))
        md, directory = unpacked[model]
        inst = _Instance(md, directory, "fuzz")
        _KEEP.append(inst.callbacks)
        results = []
        t = 0.0
        for op in case["ops"]:
            if op[0] == "renew":
                inst.free()
                gc.collect()
                inst = _Instance(md, directory, "fuzz")
                _KEEP.append(inst.callbacks)
                t = 0.0
                results.append([OK, None, []])
                continue
            n_log = len(inst.log)
            status = OK
            value = None
            try:
                value, t = _run_op(inst, op, t, peers)
            except FMICallException as err:
                status = err.status
            except (ValueError, OverflowError, TypeError) as err:  # FMPy rejects the argument
                status = -1
                value = str(err)
            if isinstance(value, float) and not math.isfinite(value):
                value = repr(value)
            results.append([status, value, inst.log[n_log:]])
        if inst.serialized:
            peers["serialized"] = inst.serialized
        inst.free()
        gc.collect()
        print(json.dumps(results), flush=True)


# --- the parent: runs cases in children, bounded in time -------------------------------
def _tail(err_file, n: int = 600) -> str:
    err_file.seek(0)
    return err_file.read().decode("utf-8", "replace")[-n:].replace("\n", " | ")


class Child:
    """A child process running cases; replaced by a new one after a crash or a hang."""

    def __init__(self, fmu_dir: Path, timeout: float = 30.0):
        self.fmu_dir, self.timeout = fmu_dir, timeout
        self.proc = None

    def _start(self):
        self.err = tempfile.TemporaryFile()
        self.proc = subprocess.Popen(
            [sys.executable, "-X", "faulthandler", str(Path(__file__).resolve())]
            + ["--child", str(self.fmu_dir)],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=self.err,
            text=True,
        )

    def run(self, case: dict):
        """("ok", results) | ("crash", why) | ("hang", None) for one case."""
        if self.proc is None:
            self._start()
        deadline = time.monotonic() + self.timeout
        line = ""
        try:
            self.proc.stdin.write(json.dumps(case) + "\n")
            self.proc.stdin.flush()
            while not line and time.monotonic() < deadline:
                ready, _, _ = select.select([self.proc.stdout], [], [], deadline - time.monotonic())
                if ready:
                    line = self.proc.stdout.readline()
                    break
        except BrokenPipeError:
            pass
        if line:
            return "ok", json.loads(line)
        hung = self.proc.poll() is None
        if hung:
            self.proc.kill()
        self.close()
        return ("hang", None) if hung else ("crash", self.why)

    def close(self):
        """End the child; its exit status (nonzero: crashed at exit) goes to self.why."""
        self.why = None
        if self.proc is None:
            return 0
        try:
            self.proc.stdin.close()
        except BrokenPipeError:
            pass
        try:
            code = self.proc.wait(timeout=self.timeout)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            code = self.proc.wait()
        if code != 0:
            self.why = f"exit status {code}; {_tail(self.err)}"
        self.err.close()
        self.proc = None
        return code


def run_cases(cases: list, fmu_dir: Path, batch: int = 20, timeout: float = 30.0) -> list:
    """Outcome of each case: ("ok", results) | ("crash", why) | ("hang", None).

    Cases run ``batch`` at a time in one child; a crash or a hang ends that child, and
    the cases after it go to a new one.  A child that crashes while exiting counts as a
    crash of its last case."""
    outcomes = []
    child = Child(fmu_dir, timeout)
    for i, case in enumerate(cases):
        outcomes.append(child.run(case))
        if (i + 1) % batch == 0 or i + 1 == len(cases):
            if child.close() != 0 and outcomes[-1][0] == "ok":
                outcomes[-1] = ("crash", f"at exit: {child.why}")
    return outcomes


# --- the contract ------------------------------------------------------------------------
# the FMUs' names of the modes in a refusal ("not allowed in Step Complete (allowed in: ...)")
MODE_NAMES = {
    "instantiated": "Instantiated",
    "initialization": "Initialization Mode",
    "stepComplete": "Step Complete",
    "terminated": "Terminated",
    "error": "Error",
}


class Expect:
    """The FMI 2.0 co-simulation state machine as the FMUs enforce it: which calls of a
    case must fail.  Tracks the mode the FMU should be in after each call."""

    # refusals that leave the instance as it was (a legal call that fails is FMI's Error)
    KEEP_MODE = ("is not the instance's time", "internal RK4 steps", "not UTF-8")

    def __init__(self, vars_):
        self.vars = {v[1]: v for v in vars_}
        self.mode = "instantiated"  # "unknown" after a restored FMU state (its own mode)
        self.has_state = False
        self.t = 0.0  # the child's clock ("now")
        self.time = 0.0  # the FMU's time; None: unknown (after a restored state)

    def _point(self, op) -> float:
        return self.t if op[1] == "now" else op[1]

    def must_fail(self, op) -> str | None:
        """Why op must be refused, or None when it may pass."""
        kind, mode = op[0], self.mode
        known = mode != "unknown"  # (a restored state's mode: only argument checks)
        if kind == "setup" and known and mode != "instantiated":
            return "setupExperiment outside Instantiated"
        if kind == "enter" and known and mode != "instantiated":
            return "enterInitializationMode outside Instantiated"
        if kind == "exit" and known and mode != "initialization":
            return "exitInitializationMode outside Initialization Mode"
        if kind == "step":
            if known and mode != "stepComplete":
                return f"doStep in mode {mode}"
            if not (isinstance(op[2], float) and math.isfinite(op[2]) and op[2] > 0):
                return "doStep with a step size that is not finite and > 0"
            if op[1] != "now" and not (isinstance(op[1], float) and math.isfinite(op[1])):
                return "doStep at a non-finite time"
            now = self._point(op)
            if self.time is not None and abs(now - self.time) > 1e-9 * max(abs(self.time), op[2]):
                return "doStep from another time than the instance's"
        if kind in ("set", "get"):
            var = self.vars.get(op[2])
            if var is None:
                return "unknown value reference"
            if var[2] != op[1]:
                return f"{op[1]} access to a {var[2]}"
            if kind == "set" and var[3] in ("output", "calculatedParameter"):
                return f"set on an {var[3]}"
            if (
                kind == "set"
                and var[3] == "parameter"
                and mode not in ("instantiated", "initialization", "unknown")
            ):
                return "fixed parameter set after initialization"
            if kind == "set" and mode == "terminated":
                return "set after terminate"
            if (
                kind == "set"
                and isinstance(op[3], float)
                and not math.isfinite(op[3])
                and var[3] == "input"
            ):
                return None  # refused at the next doStep or immediately: either is fine
        if kind == "terminate" and known and mode != "stepComplete":
            return f"terminate in mode {mode}"
        if kind == "get" and known and mode == "instantiated":
            return "a value read before Initialization Mode"
        if kind == "deserialize" and op[1] in INVALID_STATES:
            return "restoring an invalid serialized state"
        return None

    def after(self, op, status, errors=()) -> None:
        """Move to the mode (and time) after op returned status with these error lines."""
        kind = op[0]
        failed = status not in (OK, WARNING)
        kept = any(k in text for k in self.KEEP_MODE for text in errors)
        told = [
            m for m, name in MODE_NAMES.items() for t in errors if f"not allowed in {name} " in t
        ]
        if failed and told and self.mode == "unknown":  # (after a restore, or a setstate
            self.mode = told[0]  # that had no state to set): a refusal names the mode
            return
        if kind == "renew" or kind == "reset":
            self.mode = "instantiated"
            self.has_state = False
            self.t = self.time = 0.0
        elif failed:
            if kind in ("step", "exit") and not self.must_fail(op) and not kept:
                self.mode = "error"  # a legal call that failed: FMI 2.0 Error state
        elif kind == "setup":
            self.t = self.time = op[1]
        elif kind == "enter":
            self.mode = "initialization"
        elif kind == "exit":
            self.mode = "stepComplete"
        elif kind == "step":
            self.mode = "stepComplete"
            self.t = self.time = self._point(op) + op[2]
        elif kind == "terminate":
            self.mode = "terminated"
        elif kind in ("setstate", "deserialize"):
            self.mode, self.time = "unknown", None  # the state's own mode and time


def violations(case: dict, results: list, vars_by_model: dict) -> list:
    """Contract breaches in one case's results (empty: all good)."""
    out = []
    expect = Expect(vars_by_model[case["model"]])
    for op, (status, value, log) in zip(case["ops"], results, strict=False):
        if status == -1:  # FMPy refused the argument before calling the FMU
            continue
        reason = expect.must_fail(op) if op[0] not in ("setstate", "freestate") else None
        if reason and status in (OK, WARNING):
            out.append(f"accepted: {reason}: {op}")
        if status == FATAL:  # fmi2Fatal is for a broken instance: ours stay usable
            out.append(f"fmi2Fatal (an error must be fmi2Error): {op}")
        errors = [text for s, text in log if s == ERROR and text]
        if status >= ERROR and not errors:
            out.append(f"status {status} without an error log line: {op}")
        by_mode = any(" not allowed in " in text for text in errors)  # (no variable's fault)
        if status >= ERROR and errors and op[0] in ("set", "get") and not by_mode:
            var = expect.vars.get(op[2])
            names = [f"value reference {op[2]}"] + ([var[0]] if var else [])
            if not any(n in text for n in names for text in errors):
                out.append(f"refused without naming the variable: {op}: {errors}")
        if op[0] == "get" and status == OK and isinstance(value, str) and op[1] == "Real":
            out.append(f"getReal returned {value} with OK: {op}")
        expect.after(op, status, errors)
    return out


def summarize(cases, outcomes, vars_by_model) -> dict:
    counts = {"cases": len(cases), "crashes": 0, "hangs": 0, "violations": 0, "calls": 0}
    examples = []
    for case, (kind, payload) in zip(cases, outcomes, strict=True):
        if kind == "crash":
            counts["crashes"] += 1
            examples.append(f"crash (exit status {payload}): {json.dumps(case)}")
        elif kind == "hang":
            counts["hangs"] += 1
            examples.append(f"hang: {json.dumps(case)}")
        else:
            counts["calls"] += len(payload)
            bad = violations(case, payload, vars_by_model)
            counts["violations"] += bool(bad)
            examples.extend(bad[:1])
    return counts, examples


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", type=int, default=800)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--fmu-dir", type=Path, default=Path("build/fmu"))
    parser.add_argument("--batch", type=int, default=1, help="cases per child process")
    parser.add_argument("--timeout", type=float, default=30.0, help="seconds per case")
    parser.add_argument("--examples", type=int, default=10, help="violations to print")
    args = parser.parse_args(argv)
    vars_by_model = variables(args.fmu_dir)
    rnd = random.Random(args.seed)
    cases = [make_case(RandomDraw(rnd), vars_by_model) for _ in range(args.cases)]
    start = time.monotonic()
    outcomes = run_cases(cases, args.fmu_dir.resolve(), batch=args.batch, timeout=args.timeout)
    counts, examples = summarize(cases, outcomes, vars_by_model)
    for text in examples[: args.examples]:
        print("  " + (text if text.startswith(("crash", "hang")) else text[:300]))
    print(
        f"cases {counts['cases']}  crashes {counts['crashes']}  hangs {counts['hangs']}  "
        f"cases with contract violations {counts['violations']}  FMI calls {counts['calls']}  "
        f"({time.monotonic() - start:.0f} s, seed {args.seed}, batch {args.batch})"
    )
    return 1 if counts["crashes"] or counts["hangs"] else 0


if __name__ == "__main__":
    if "--child" in sys.argv:
        _child()
    else:
        sys.exit(main())
