"""The native FMUs (fmu/native): C generated from the prhts equations, no Python.

They equal their PythonFMU twins (same variables, checks and results: bit for bit where
the arithmetic is the same), name no libpython, run in a C host with no Python anywhere
and, built for win64, in a Windows host under Wine with linux64's results.
"""

import ctypes
import dataclasses
import inspect
import json
import math
import os
import re
import shutil
import subprocess
import zipfile
from pathlib import Path

import c_hosts
import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.validation import validate_fmu
from fmu_host import Host
from wine import windows_c_host

from fmu.native import generate, translate
from orchestration.interop import host_steps
from prhts import fmu_ode
from prhts.operating_point import initial_state, solve_operating_point
from prhts.parameters import GearTrainParams, SystemParams
from tests import test_fmus_in_any_host as any_host
from tests.test_fmus_in_any_host import fmpy_derivative_slots  # noqa: F401 (a fixture)

HERE = Path(__file__).resolve().parent
MODELS = ("PlanetaryGearTrain", "TorqueConverter")
INPUTS = {
    "PlanetaryGearTrain": ("tau_sun", "tau_input"),
    "TorqueConverter": ("omega_pump", "omega_turbine"),
}
CFLAGS = ["-O2", "-ffp-contract=off", "-fno-fast-math", "-shared", "-fPIC"]


# --- the translator ----------------------------------------------------------------------
def _slice(y):
    return y[1:3]


def _for_else(n):
    total = 0.0
    for i in range(n):
        total += i
    else:
        total = -1.0
    return total


def _string(x):
    return "x"


def _last(y):
    return y[-1]


@pytest.mark.parametrize(
    "function, types, message",
    [
        (_slice, (translate.VEC,), "slices are not supported"),
        (_for_else, (translate.LONG,), "for ... else is not supported"),
        (_string, (translate.DOUBLE,), "is not a number"),
        (_last, (translate.VEC,), "negative indices are not supported"),
    ],
)
def test_the_translator_refuses_what_it_cannot_translate_naming_the_line(function, types, message):
    with pytest.raises(translate.TranslationError, match=message) as err:
        translate.Translator().root(function, types, "f")
    assert re.search(r"test_native_fmus\.py:\d+:", str(err.value))


def _python_semantics(a, b, n):
    """Remainders and floor division take the divisor's sign, min and max keep the first
    of equals, chained comparisons, integer true division."""
    r = (a % b) + (n % 3) + (n // 3) * 1.0
    if min(a, b) <= max(a, b) <= 10.0:
        r += n / 4
    return r


@pytest.mark.parametrize(
    "a, b, n", [(7.5, -2.0, -7), (-7.5, 2.0, 7), (3.0, 3.0, -1), (12.0, 0.5, 0)]
)
def test_translated_arithmetic_keeps_pythons_semantics(tmp_path, a, b, n):
    tr = translate.Translator()
    tr.root(_python_semantics, (translate.DOUBLE, translate.DOUBLE, translate.LONG), "f")
    lib = _compile(tr.source(), tmp_path)
    lib.f.argtypes = [ctypes.c_double, ctypes.c_double, ctypes.c_int64, ctypes.c_char_p]
    lib.f.restype = ctypes.c_double
    assert lib.f(a, b, n, None) == _python_semantics(a, b, n)


def _late_types(n):
    """x1 takes x10's float type only after ten inference passes."""
    x1, x2, x3, x4, x5, x6, x7, x8, x9, x10 = 0, 0, 0, 0, 0, 0, 0, 0, 0, 0
    for _ in range(n):
        x1 = x2
        x2 = x3
        x3 = x4
        x4 = x5
        x5 = x6
        x6 = x7
        x7 = x8
        x8 = x9
        x9 = x10
        x10 = 0.5
    return x1


def test_type_inference_runs_to_a_fixed_point(tmp_path):
    tr = translate.Translator()
    assert tr.root(_late_types, (translate.LONG,), "f") == translate.DOUBLE
    lib = _compile(tr.source(), tmp_path)
    lib.f.argtypes = [ctypes.c_int64, ctypes.c_char_p]
    lib.f.restype = ctypes.c_double
    assert lib.f(10, None) == _late_types(10) == 0.5


def test_types_that_do_not_settle_are_an_error_naming_the_function(tmp_path, monkeypatch):
    """A chain longer than the translator's passes: an error, not C of the wrong types."""
    n = translate._MAX_PASSES + 2
    body = "".join(f"        x{k} = x{k + 1}\n" for k in range(n)) + f"        x{n} = 0.5\n"
    (tmp_path / "long_chain.py").write_text(
        "def long_chain(m):\n"
        + "".join(f"    x{k} = 0\n" for k in range(n + 1))
        + "    for _ in range(m):\n"
        + body
        + "    return x0\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    from long_chain import long_chain

    with pytest.raises(translate.TranslationError, match="long_chain: the types of its locals"):
        translate.Translator().root(long_chain, (translate.LONG,), "f")


def _bump(v):
    v[0] += 1.0
    return v[0]


def _chained(v):
    if 0.0 < _bump(v) < 10.0:
        return v[0]
    return -1.0


def test_a_chained_comparison_evaluates_its_middle_operand_once(tmp_path):
    tr = translate.Translator()
    tr.root(_chained, (translate.VEC,), "f")
    lib = _compile(tr.source(), tmp_path)
    lib.f.argtypes = [ctypes.POINTER(ctypes.c_double), ctypes.c_int64, ctypes.c_char_p]
    lib.f.restype = ctypes.c_double
    v = np.zeros(1)
    assert lib.f(_ptr(v), 1, None) == _chained([0.0]) == 1.0


def _wide(n):
    return n * 4294967296 + len_bits(n)


def len_bits(n):
    return n << 33


def test_python_ints_are_64_bit_on_every_platform(tmp_path):
    """int64_t, never long (32 bits on win64), in the generated code and its roots."""
    tr = translate.Translator()
    tr.root(_wide, (translate.LONG,), "f")
    source = tr.source() + tr.prototypes()
    assert not re.search(r"\blong\b", source), source
    lib = _compile(tr.source(), tmp_path)
    lib.f.argtypes = [ctypes.c_int64, ctypes.c_char_p]
    lib.f.restype = ctypes.c_int64
    assert lib.f(3, None) == _wide(3)


def _raises(x, n):
    """Each case one place where Python raises (x, n select it)."""
    if n == 0:
        return math.sqrt(x)
    if n == 1:
        return math.log(x)
    if n == 2:
        return float(int(x))
    if n == 3:
        return float(math.floor(x))
    if n == 4:
        return 1.0 / x
    if n == 5:
        return float(7 % int(x))
    return math.cos(x)


@pytest.mark.parametrize(
    "x, n, error",
    [
        (-1.0, 0, "ValueError: math domain error"),
        (0.0, 1, "ValueError: math domain error"),
        (math.nan, 2, "ValueError: cannot convert float NaN to integer"),
        (math.inf, 3, "OverflowError: cannot convert float infinity to integer"),
        (0.0, 4, "ZeroDivisionError"),
        (0.0, 5, "ZeroDivisionError"),
        (math.inf, 6, "ValueError: math domain error"),
    ],
)
def test_where_python_raises_the_generated_code_reports_the_error(tmp_path, x, n, error):
    """Python's domain errors are kept: the call records them (Python's exception, its
    words, the source line), the next call starts clean; no undefined C on the way."""
    with pytest.raises((ValueError, ArithmeticError)) as raised:
        _raises(x, n)
    assert error.startswith(type(raised.value).__name__)
    tr = translate.Translator("t")
    tr.root(_raises, (translate.DOUBLE, translate.LONG), "f")
    lib = _compile(tr.source(), tmp_path)
    lib.f.argtypes = [ctypes.c_double, ctypes.c_int64, ctypes.c_char_p]
    lib.f.restype = ctypes.c_double
    buffer = ctypes.create_string_buffer(240)  # (PRHTS_FAULT_LEN)
    lib.f(x, n, buffer)
    fault = buffer.value.decode()
    assert fault.startswith(error), fault
    assert re.search(r"test_native_fmus\._raises, line \d+\)$", fault), fault
    assert lib.f(2.0, n, buffer) == _raises(2.0, n) and buffer.value == b""


def _compile(source: str, tmp_path: Path):
    if shutil.which("gcc") is None:
        pytest.skip("no gcc")
    c = tmp_path / "gen.c"
    c.write_text(source)
    so = tmp_path / "gen.so"
    subprocess.run(["gcc", *CFLAGS, str(c), "-o", str(so), "-lm"], check=True)
    return ctypes.CDLL(str(so))


# --- the generated equations against numba ------------------------------------------------
@pytest.fixture(scope="module")
def equations(tmp_path_factory):
    source, _ = generate.equations()
    return _compile(source, tmp_path_factory.mktemp("equations"))


def _ptr(a):
    return a.ctypes.data_as(ctypes.POINTER(ctypes.c_double))


def test_generated_steps_and_outputs_equal_numbas_bit_for_bit(equations):
    """fmu_ode.advance and fmu_ode.outputs, compiled by numba and generated as C, over 300
    communication steps of each subsystem with first-order-held inputs: the same bits."""
    import numba

    @numba.njit
    def advance(model, t, y, step, substeps, h_max, u, p, work):
        return fmu_ode.advance(model, t, y, step, substeps, h_max, u, p, work)

    @numba.njit
    def outputs(model, t, y, u, p, out, scratch):
        fmu_ode.outputs(model, t, y, u, p, out, scratch)

    lib = equations
    L, D, P = ctypes.c_int64, ctypes.c_double, ctypes.POINTER(ctypes.c_double)
    lib.prhts_advance.argtypes = [L, D, P, L, D, L, D, P, L, P, L, P, L, L, ctypes.c_char_p]
    lib.prhts_advance.restype = L
    lib.prhts_outputs.argtypes = [L, D, P, L, P, L, P, L, P, L, P, L, ctypes.c_char_p]
    op = solve_operating_point(SystemParams())
    pg, pc, y0 = initial_state(SystemParams(), op)
    ng = len(y0) - 6
    cases = (
        (fmu_ode.GEAR_TRAIN, pg, y0[:ng], [op.tau_sun, 3e3, 0.0, op.tau_input, -2e3, 0.0]),
        (
            fmu_ode.TORQUE_CONVERTER,
            pc,
            y0[ng:],
            [op.omega_sun, 50.0, 0.0, op.omega_carrier, 9.0, 0.0],
        ),
    )
    for model, p, y, u in cases:
        p, u = np.array(p), np.array(u)
        ya, yb = np.array(y + [0.0, 0.0]), np.array(y + [0.0, 0.0])
        wa, wb = np.zeros((10, ya.size)), np.zeros((10, ya.size))
        h_max = fmu_ode.max_step(
            model,
            0.0,
            list(ya),
            list(u),
            list(p),
            [[0.0] * len(ya) for _ in range(fmu_ode.WORK_ROWS)],
        )
        t, step = 0.0, 1e-4
        for _ in range(300):
            assert advance(model, t, ya, step, 8, h_max, u, p, wa) == 0
            code = lib.prhts_advance(
                model, t, _ptr(yb), yb.size, step, 8, h_max, _ptr(u), u.size, _ptr(p), p.size,
                _ptr(wb), 10, yb.size, None,
            )  # fmt: skip
            assert code == 0
            t += step
        assert np.array_equal(ya, yb), np.max(np.abs(ya - yb))
        n = len(fmu_ode.OUTPUTS[model])
        oa, ob, s = np.zeros(n), np.zeros(n), np.zeros(ya.size)
        outputs(model, t, ya, u, p, oa, s)
        lib.prhts_outputs(
            model,
            t,
            _ptr(yb),
            yb.size,
            _ptr(u),
            u.size,
            _ptr(p),
            p.size,
            _ptr(ob),
            n,
            _ptr(s),
            s.size,
            None,
        )
        assert np.array_equal(oa, ob)


def _fields(gear: GearTrainParams) -> dict:
    return {f.name: getattr(gear, f.name) for f in dataclasses.fields(gear)}


def _native_gear_start(lib, fields: dict, omega_c, omega_r, tau_sun):
    """prhts_gear_consistency, prhts_pack_gear and prhts_gear_start (the generated
    packing and start state) on the field values: (rule code, p, y, the fault of each)."""
    from prhts import gear_train as gt
    from prhts import packing

    values = {**fields, "omega_carrier": omega_c, "omega_ring": omega_r}

    def args(function):
        names = [n for n in inspect.signature(function).parameters if n != "p"]
        kinds = [ctypes.c_int64 if isinstance(values[n], int) else ctypes.c_double for n in names]
        return [k(values[n]) for k, n in zip(kinds, names, strict=True)]

    fault = ctypes.create_string_buffer(240)  # (PRHTS_FAULT_LEN)
    lib.prhts_gear_consistency.restype = ctypes.c_int64
    code = lib.prhts_gear_consistency(*args(packing.gear_consistency), fault)
    faults = [fault.value]
    p = np.zeros(gt.n_params(values["n_planets"]))
    y = np.zeros(gt.n_states(values["n_planets"]) + fmu_ode.N_PORTS)
    lib.prhts_pack_gear(*args(packing.pack_gear), _ptr(p), ctypes.c_int64(p.size), fault)
    faults.append(fault.value)
    lib.prhts_gear_start(_ptr(p), ctypes.c_int64(p.size), ctypes.c_double(tau_sun), _ptr(y),
                         ctypes.c_int64(y.size), fault)  # fmt: skip
    faults.append(fault.value)
    return code, p, y, faults


@pytest.mark.parametrize(
    "changes",
    [
        {},
        {"n_planets": 4, "z_sun": 20, "z_planet": 28},
        {"n_planets": 5, "z_sun": 30, "z_planet": 25, "mesh_harmonics": 3},
        {"mesh_harmonics": 4, "pin_error": 2e-5, "te_sun": 1e-5, "phase_ring": -1.0},
        {"n_planets": 4, "z_sun": 20, "z_planet": 28, "mesh_harmonics": 2, "pin_error": -3e-5},
    ],
)
def test_generated_packing_and_start_state_equal_pythons_bit_for_bit(equations, changes):
    """GearTrainParams.pack and gear_train.static_state against the generated C, off the
    defaults too: other planet counts (phased meshes), stiffness harmonics, a pin error."""
    from prhts import gear_train as gt

    gear = GearTrainParams().replace(**changes)
    omega_c, omega_r, tau_sun = 180.0, 120.0, 350.0
    code, p, y, faults = _native_gear_start(equations, _fields(gear), omega_c, omega_r, tau_sun)
    assert code == 0 and faults == [b"", b"", b""]
    expected_p = gear.pack(omega_c, omega_r)
    assert p.tolist() == expected_p
    expected_y = gt.static_state(expected_p, tau_sun) + [0.0] * fmu_ode.N_PORTS
    assert y.tolist() == expected_y


def test_the_generated_packing_reports_pythons_math_domain_error(equations):
    """At 12 deg the default ring's tip circle lies inside its base circle: Python's
    contact ratio takes the root of a negative number and raises; the generated C reports
    it (and the consistency rule refuses the geometry first, in both)."""
    from prhts import packing

    values = {**_fields(GearTrainParams()), "pressure_angle": math.radians(12.0)}
    with pytest.raises(ValueError, match="math domain error"):
        packing.pack_gear(**values, omega_carrier=1.0, omega_ring=1.0, p=[0.0] * 64)
    code, _, _, faults = _native_gear_start(equations, values, 1.0, 1.0, 0.0)
    assert code == 7, "the geometry rule"
    assert faults[1].decode().startswith("ValueError: math domain error (prhts.packing._arm")


# --- the FMUs ------------------------------------------------------------------------------
@pytest.mark.parametrize("model", MODELS)
def test_native_fmus_validate_and_carry_both_platforms_and_their_sources(native_paths, model):
    path = native_paths[model]
    assert validate_fmu(str(path)) == []
    with zipfile.ZipFile(path) as z:
        names = set(z.namelist())
        xml = z.read("modelDescription.xml").decode()
    ident = f"{model}Native"
    assert f"binaries/linux64/{ident}.so" in names
    assert {"sources/fmi2Functions.c", "sources/model.c", "sources/equations.c"} <= names
    assert f'modelIdentifier="{ident}"' in xml
    assert 'generationTool="prhts' in xml and "native C generated" in xml
    if shutil.which("x86_64-w64-mingw32-gcc"):
        assert f"binaries/win64/{ident}.dll" in names


@pytest.mark.parametrize("model", MODELS)
def test_native_fmus_have_the_variables_of_their_twins(fmu_paths, native_paths, model):
    a, b = Host(fmu_paths[model], "py"), Host(native_paths[model], "native")
    try:
        va = [
            (v.name, v.valueReference, v.type, v.causality, v.start, v.unit)
            for v in a.md.modelVariables
        ]
        vb = [
            (v.name, v.valueReference, v.type, v.causality, v.start, v.unit)
            for v in b.md.modelVariables
        ]
        assert va == vb
    finally:
        a.close()
        b.close()


@pytest.mark.parametrize("model", MODELS)
def test_native_binaries_name_no_python(native_paths, model, tmp_path):
    with zipfile.ZipFile(native_paths[model]) as z:
        so = z.read(f"binaries/linux64/{model}Native.so")
        dll = (
            z.read(f"binaries/win64/{model}Native.dll")
            if shutil.which("x86_64-w64-mingw32-gcc")
            else b""
        )
    for binary in (so, dll):
        assert b"python" not in binary.lower()  # no libpython named, none to dlopen
    (tmp_path / "lib.so").write_bytes(so)
    needed = subprocess.run(
        ["readelf", "-d", str(tmp_path / "lib.so")], capture_output=True, text=True
    ).stdout
    assert set(
        re.findall(r"\[(.+?)\]", " ".join(line for line in needed.splitlines() if "NEEDED" in line))
    ) <= {
        "libm.so.6",
        "libc.so.6",
    }
    if dll:
        from test_windows import FMI2_FUNCTIONS, pe_tables

        exports, imports = pe_tables(dll)
        assert exports == FMI2_FUNCTIONS
        assert imports <= {"kernel32.dll", "msvcrt.dll"}, imports


def _drive(host, model, steps, h=1.5e-5):
    """Steps with inputs that vary (sines, set with their derivatives): every Real output
    after each step."""
    host.init()
    base = dict(zip(INPUTS[model], host.get(*INPUTS[model]), strict=True))
    outs = [v.name for v in host.md.modelVariables if v.causality == "output"]
    rows = []
    for k in range(steps):
        t = k * h
        values = {
            n: b * (1 + 0.01 * math.sin(2e3 * t + i)) for i, (n, b) in enumerate(base.items())
        }
        rates = {n: b * 0.01 * 2e3 * math.cos(2e3 * t + i) for i, (n, b) in enumerate(base.items())}
        host.set(**values)
        host.slopes(**rates)
        host.fmu.doStep(t, h)
        rows.append(host.get(*outs))
    return np.array(rows)


@pytest.mark.parametrize("model", MODELS)
def test_native_outputs_equal_the_pythonfmu_twin_over_1000_steps(fmu_paths, native_paths, model):
    a, b = Host(fmu_paths[model], "py"), Host(native_paths[model], "native")
    try:
        ra, rb = _drive(a, model, 1000), _drive(b, model, 1000)
    finally:
        a.close()
        b.close()
    scale = np.maximum(np.abs(ra), 1e-300)
    assert np.max(np.abs(ra - rb) / scale) <= 1e-12


@pytest.fixture(scope="module")
def c_host(tmp_path_factory):
    return c_hosts.build("c_host.c", tmp_path_factory.mktemp("c_host") / "c_host", "-ldl")


def _unpacked(path: Path, where: Path) -> tuple[Path, str, str]:
    with zipfile.ZipFile(path) as z:
        z.extractall(where)
    xml = (where / "modelDescription.xml").read_text()
    return where, re.search(r' guid="([^"]+)"', xml)[1], xml


def _output_vrs(xml: str) -> str:
    return ",".join(re.findall(r'valueReference="(\d+)"[^>]*causality="output"', xml))


@pytest.mark.parametrize("model", MODELS)
def test_a_c_host_with_no_python_anywhere_runs_them(native_paths, c_host, tmp_path, model):
    """The C host in an empty environment (no PATH to any python, no PYTHONHOME, no
    LD_LIBRARY_PATH): 200 steps, every output finite."""
    where, guid, xml = _unpacked(native_paths[model], tmp_path / model)
    binary = where / "binaries" / "linux64" / f"{model}Native.so"
    proc = subprocess.run(
        [str(c_host), str(binary), (where / "resources").as_uri(), guid, "200", _output_vrs(xml)],
        env={"PATH": "/nonexistent"},
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    values = [float(v) for v in re.search(r"^values (.+)$", proc.stdout, re.M)[1].split()]
    assert len(values) == len(re.findall('causality="output"', xml)) and all(
        map(math.isfinite, values)
    )


def _pythons() -> tuple[list, list]:
    """(folders, files) that hold a Python on this machine: every pyenv and the building
    prefix (folders), every libpython and python executable in the system's folders."""
    import glob
    import sys

    folders = {sys.base_prefix, sys.prefix, str(Path.home() / ".pyenv")}
    cache = subprocess.run(["ldconfig", "-p"], capture_output=True, text=True).stdout
    files = set(re.findall(r"=> (\S*libpython3\S*)", cache))  # what the loader would find
    for pattern in ("/usr/bin/python3*", "/usr/local/bin/python3*", "/usr/local/lib/libpython3*"):
        files.update(glob.glob(pattern))
    folders = {f for f in folders if Path(f).is_dir()}
    folders = {f for f in folders if not any(f.startswith(d + "/") for d in folders)}  # outermost
    files = {f for f in files if not any(f.startswith(d + "/") for d in folders)}
    return sorted(folders), sorted(files)


@pytest.mark.parametrize("model", MODELS)
def test_a_c_host_runs_them_with_every_python_hidden(
    fmu_paths, native_paths, c_host, tmp_path, model
):
    """In a private mount namespace, a tmpfs over every folder that holds a Python (the
    pyenvs, the building prefix, the venv) and /dev/null over every libpython and python
    executable elsewhere: the C host still runs 200 steps, where the PythonFMU twin finds no
    Python (which shows that none is left)."""
    folders, files = _pythons()
    where, guid, xml = _unpacked(native_paths[model], tmp_path / model)
    binary = where / "binaries" / "linux64" / f"{model}Native.so"
    hide = " && ".join(
        [*(f'mount -t tmpfs none "{f}"' for f in folders)]
        + [*(f'mount --bind /dev/null "{f}"' for f in files)]
        + ['exec "$@"']
    )
    cmd = ["unshare", "-m", "sh", "-c", hide, "sh", str(c_host), str(binary), "x", guid, "200"]
    cmd.append(_output_vrs(xml))
    probe = subprocess.run(["unshare", "-m", "true"], capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.skip(f"no private mount namespace here: {probe.stderr.strip()}")
    # the hiding works: inside, no libpython is readable and the folders are empty
    seen = subprocess.run(
        ["unshare", "-m", "sh", "-c", hide.replace('exec "$@"', 'cat "$@" | wc -c; ls -A "$0"')]
        + [folders[0], *files],
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert seen.returncode == 0 and seen.stdout.split() == ["0"], seen.stdout + seen.stderr
    proc = subprocess.run(
        cmd, env={"PATH": "/usr/bin:/bin"}, capture_output=True, text=True, timeout=60
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    values = [float(v) for v in re.search(r"^values (.+)$", proc.stdout, re.M)[1].split()]
    assert all(map(math.isfinite, values))


def test_a_windows_host_under_wine_steps_both_like_linux64(native_paths, c_host, tmp_path):
    """The win64 DLLs in a Windows C host under Wine (a prefix of its own, no Python):
    200 steps of each FMU give linux64's outputs to 1e-12."""
    wine, exe = windows_c_host(tmp_path)
    for model in MODELS:
        where, guid, xml = _unpacked(native_paths[model], tmp_path / model)
        vrs = _output_vrs(xml)
        linux = subprocess.run(
            [str(c_host), str(where / "binaries" / "linux64" / f"{model}Native.so"), "x", guid, "200", vrs],
            capture_output=True, text=True, timeout=60,
        )  # fmt: skip
        dll = "Z:" + str(where / "binaries" / "win64" / f"{model}Native.dll").replace("/", "\\")
        env = {
            "PATH": "/usr/bin:/bin",
            "HOME": str(tmp_path),
            "WINEPREFIX": str(tmp_path / "prefix"),
            "WINEDEBUG": "-all",
        }
        windows = subprocess.run(
            [wine, str(exe), dll, "x", guid, "200", vrs],
            capture_output=True,
            text=True,
            env=env,
            timeout=300,
        )
        assert windows.returncode == 0, windows.stdout + windows.stderr
        a = np.array([float(v) for v in re.search(r"^values (.+)$", linux.stdout, re.M)[1].split()])
        b = np.array(
            [float(v) for v in re.search(r"^values (.+)$", windows.stdout, re.M)[1].split()]
        )
        assert a.size == b.size > 10
        assert np.max(np.abs(a - b) / np.maximum(np.abs(a), 1e-300)) <= 1e-12


# --- FMI semantics -------------------------------------------------------------------------
def test_states_round_trip_serialize_and_restore_into_a_fresh_instance(native_paths):
    """A serialized state restored into a fresh instance (fmusim's
    --initial-fmu-state-file workflow) continues exactly like the original."""
    path = native_paths["PlanetaryGearTrain"]
    a = Host(path, "a")
    b = Host(path, "b")
    try:
        a.init()
        for k in range(50):
            a.fmu.doStep(k * 1e-5, 1e-5)
        state = a.fmu.getFMUstate()
        blob = a.fmu.serializeFMUstate(state)
        a.fmu.freeFMUstate(state)
        for k in range(50, 80):
            a.fmu.doStep(k * 1e-5, 1e-5)
        expected = a.get("x", "omega_sun", "work_sun")
        restored = b.fmu.deSerializeFMUstate(blob)
        b.fmu.setFMUstate(restored)  # b was never initialised: the state carries its mode
        b.fmu.freeFMUstate(restored)
        for k in range(50, 80):
            b.fmu.doStep(k * 1e-5, 1e-5)
        assert b.get("x", "omega_sun", "work_sun") == expected
        with pytest.raises(FMICallException):
            b.fmu.deSerializeFMUstate(blob[:-8])
        assert "not a serialized state" in b.messages() or "bytes" in b.messages()
    finally:
        a.close()
        b.close()


def test_refusals_are_errors_with_a_reason_and_the_instance_stays_usable(native_paths):
    h = Host(native_paths["PlanetaryGearTrain"], "bad")
    try:
        with pytest.raises(FMICallException):
            h.set(zeta=-1.0)
        assert "GearTrainParams.zeta must be in" in h.messages()
        h.set(z_sun=19)  # breaks a consistency rule: refused at initialisation
        with pytest.raises(FMICallException):
            h.init()
        assert "must be divisible by n_planets" in h.messages()
        h.fmu.reset()  # back to Instantiated with the start values
        h.init()
        h.fmu.doStep(0.0, 1e-5)
        for bad_call, reason in (
            (lambda: h.fmu.doStep(0.0, 1e-5), "is not the instance's time"),
            (lambda: h.fmu.doStep(1e-5, 10.0), "internal RK4 steps"),
            (lambda: h.set(zeta=0.05), "fixed parameter"),
            (lambda: h.set(tau_sun=math.nan), "tau_sun must be finite"),
            (lambda: h.fmu.setRealInputDerivatives([h.vr["tau_sun"]], [2], [1.0]), "order 1"),
            (lambda: h.fmu.setString([h.vr["zeta"]], ["0.1"]), "not String"),
            (lambda: h.fmu.setReal([h.vr["x"]], [0.0]), "cannot be set"),
        ):
            with pytest.raises(FMICallException):
                bad_call()
            assert reason in h.messages(), (reason, h.messages())
        h.fmu.doStep(1e-5, 1e-5)  # still usable
        assert all(map(math.isfinite, h.get("x", "omega_sun")))
    finally:
        h.close()


def test_a_bad_start_state_is_an_error_at_initialisation_not_a_crash(native_paths):
    h = Host(native_paths["TorqueConverter"], "flow")
    try:
        h.fmu.setupExperiment(startTime=0.0)
        h.fmu.enterInitializationMode()
        h.set(omega_pump_start=100.0, omega_turbine_start=200.0)  # turbine faster: no flow
        with pytest.raises(FMICallException):
            h.fmu.exitInitializationMode()
        assert "omega_pump_start / omega_turbine_start: steady flow needs" in h.messages()
    finally:
        h.close()


@pytest.mark.parametrize("degrees", [10.0, 12.0, 13.5])
def test_both_pairs_refuse_a_ring_tip_inside_its_base_circle_in_the_same_words(
    fmu_paths, native_paths, degrees
):
    """Inside the declared range of pressure_angle, below acos(1 - 2 / z_ring) (13.54 deg
    for the default teeth), the gear geometry has no ring flank: both twins refuse it at
    fmi2ExitInitializationMode with the rule's words (the native one used to step on)."""
    words = []
    for path in (fmu_paths["PlanetaryGearTrain"], native_paths["PlanetaryGearTrain"]):
        h = Host(path, "alpha")
        try:
            with pytest.raises(FMICallException):
                h.init(pressure_angle=math.radians(degrees))
            line = [text for _, text in h.log if "tip circle" in text]
            assert line, h.messages()
            words.append(re.sub(r"pressure_angle = [0-9.e-]+", "", line[-1]))
        finally:
            h.close()
    assert words[0] == words[1]
    assert "the ring's tip circle lies inside its base circle" in words[0]


_MANY_READS = """
import ctypes, json, sys, time
from fmu_host import Host

h = Host(sys.argv[1], "reads")
h.fmu.setupExperiment(startTime=0.0)
h.fmu.enterInitializationMode()
h.set(**json.loads(sys.argv[2]))
names = [v.name for v in h.md.modelVariables
         if v.type == "Real" and v.causality in ("output", "calculatedParameter")]
single = [h.fmu.getReal([h.vr[n]])[0] for n in names]
vrs = ([h.vr[n] for n in names] * (100_000 // len(names) + 1))[:100_000]
vr, out = (ctypes.c_uint * len(vrs))(*vrs), (ctypes.c_double * len(vrs))()
start = time.perf_counter()  # (the FMU's time, not the host's conversions)
status = h.fmu.fmi2GetReal(h.fmu.component, vr, len(vrs), out)
elapsed = time.perf_counter() - start
assert status == 0, h.messages()
many = list(out)
h.set(**json.loads(sys.argv[3]))  # a parameter set since: its start state, not the cached one
moved = h.fmu.getReal([h.vr[n] for n in names])
h.close()
print(json.dumps([elapsed, single, many, moved, names]))
"""


@pytest.mark.parametrize("pair, bound", [("python", 10.0), ("native", 0.03)])
@pytest.mark.parametrize("model", MODELS)
def test_many_reads_before_initialisation_compute_the_start_state_once(
    fmu_paths, native_paths, tmp_path, pair, bound, model
):
    """fmi2GetReal of 10^5 outputs and calculated parameters in Initialization Mode: the
    start state is computed once per change of the parameters, not once per value
    reference (it took 0.4-2 ms each in the PythonFMU pair: 10^6 references did not return
    in 600 s); the values equal those of single reads, and a parameter set afterwards
    moves them."""
    path = (fmu_paths if pair == "python" else native_paths)[model]
    before, after = (
        ({"Omega": 1.3, "mesh_harmonics": 3}, {"zeta": 0.07})
        if model == "PlanetaryGearTrain"
        else ({"omega_pump_start": 420.0}, {"omega_pump_start": 450.0})
    )
    script = tmp_path / "reads.py"
    script.write_text(_MANY_READS)
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE), str(HERE.parent)])}
    proc = subprocess.run(
        [os.sys.executable, str(script), str(path), json.dumps(before), json.dumps(after)],
        capture_output=True, text=True, timeout=max(10 * bound, 120), env=env,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    elapsed, single, many, moved, names = json.loads(proc.stdout.splitlines()[-1])
    assert many == (single * (100_000 // len(single) + 1))[:100_000]
    assert moved != single, "the start state of the parameter set after the reads"
    assert elapsed < bound, f"{elapsed:.3f} s for 10^5 references"


def test_calculated_parameters_equal_the_twins(fmu_paths, native_paths):
    names = ("max_internal_step", "omega_n", "mesh_period")
    a, b = (
        Host(fmu_paths["PlanetaryGearTrain"], "py"),
        Host(native_paths["PlanetaryGearTrain"], "n"),
    )
    try:
        a.init(Omega=1.3, zeta=0.05)
        b.init(Omega=1.3, zeta=0.05)
        assert a.get(*names) == b.get(*names)
    finally:
        a.close()
        b.close()


def test_memory_stays_flat_over_instantiate_free_cycles(native_paths, tmp_path):
    """2000 instantiate / initialise / step / state / free cycles in a child: its peak
    resident memory grows by less than 2 MB from the first 200 to the last."""
    script = tmp_path / "cycles.py"
    script.write_text(
        f"""
import resource, sys
sys.path.insert(0, {str(HERE)!r})
from fmu_host import Host
peaks = []
for i in range(2000):
    h = Host({str(native_paths["TorqueConverter"])!r}, "m")
    h.init()
    h.fmu.doStep(0.0, 1e-4)
    s = h.fmu.getFMUstate()
    h.fmu.serializeFMUstate(s)
    h.fmu.freeFMUstate(s)
    h.close()
    if i in (199, 1999):
        peaks.append(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
print(peaks[1] - peaks[0])
"""
    )
    proc = subprocess.run(
        [os.sys.executable, str(script)], capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    assert int(proc.stdout.split()[-1]) < 2048  # kB


@pytest.mark.parametrize("model", MODELS)
def test_any_communication_step_gives_the_fine_answer(native_paths, model):
    """As the PythonFMU pair (tests/test_fmus_in_any_host.py): at output intervals of 1e-5
    to 1e-2 s and in one step of 0.05 s every output ends within 1 % (of its largest value)
    of a 1 us run."""
    fine = host_steps.fine_run(native_paths[model])
    for interval in host_steps.INTERVALS:
        errors = host_steps.end_errors(native_paths[model], interval, fine)
        assert max(errors.values()) <= 0.01, (interval, errors)


@pytest.mark.usefixtures("fmpy_derivative_slots")
@pytest.mark.parametrize("model", MODELS)
def test_fmpy_sets_input_derivatives_on_them_as_on_their_twins(fmu_paths, native_paths, model):
    """canInterpolateInputs: FMPy's simulate_fmu with set_input_derivatives=True and a ramp
    on the first input runs the native FMU to every output of its PythonFMU twin's run
    (bound 1e-12 relative, as above)."""
    md = read_model_description(str(native_paths[model]))
    assert md.coSimulation.canInterpolateInputs
    native = any_host.ramp_run(native_paths[model], True)
    twin = any_host.ramp_run(fmu_paths[model], True)
    for name in host_steps.outputs(native_paths[model]):
        assert np.all(np.isfinite(native[name])), name
        assert np.allclose(native[name], twin[name], rtol=1e-12, atol=0.0), name
