"""do_step's RK4 (fmu_ode.advance) and the outputs compiled by numba when the host process
can import numba.

Bundled into each FMU as ``<core package>/compiled.py``.  The FMU's equations are plain
Python (``fmu_ode.advance``, ``fmu_ode.outputs`` and what they call); when numba is
importable, they are compiled from that same bundled source, so both paths agree to
round-off.  The bundle's ``_kernel.kernel`` records every equation function; numba learns
them here with ``register_jitable``, under this FMU's private package name (``prhts_pgt_<hash>``
or ``prhts_tc_<hash>``), so an FMU never imports the project.  The compiled step and outputs are
C-callable (numba cfuncs): the export library calls them directly on the buffers of
``Native`` (its native path), the Python path through ctypes (``CompiledRK4``).

The compiled code is cached per user, never inside the unpacked FMU (a temporary
directory): under ``$NUMBA_CACHE_DIR/prhts-fmu`` if that is set, else
``$XDG_CACHE_HOME/prhts/fmu-numba`` (default ``~/.cache/prhts/fmu-numba``), in a
folder named after the package and a hash of its sources, so that a sweep worker
compiles once and a rebuilt FMU never loads stale code (``PRHTS_FMU_CACHE=0``: no disk
cache, each process compiles once).

The plain-Python path runs when the FMU parameter ``compiled`` is false, when the
environment variable ``PRHTS_FMU_PLAIN`` is set to anything but ``0`` or empty, when
numba is not importable, or if compilation fails; ``PRHTS_FMU_NATIVE=0`` keeps the
compiled code but calls it from Python only.  The FMU logs which path it runs.
Each build of an FMU runs its own code (its package name carries the build's hash), and
the log names the package directory the code runs from.
"""

import functools
import hashlib
import importlib.util
import os
import sys
import time
from pathlib import Path

from prhts import _kernel, fmu_ode  # (in an FMU: its own copies, fmu/bundle.py)

PLAIN_ENV = "PRHTS_FMU_PLAIN"
NATIVE_ENV = "PRHTS_FMU_NATIVE"  # "0": the compiled code is called from Python only
CACHE_ENV = "PRHTS_FMU_CACHE"  # "0": no per-user disk cache
PACKAGE = __name__.rpartition(".")[0]
HERE = Path(__file__).resolve().parent

# the compiled entry points of this package, built once per process (Kernels), or the
# exception that building them raised
_compiled = None


def cache_root() -> Path:
    """Per-user directory of the FMUs' compiled code (see the module docstring)."""
    numba_dir = os.environ.get("NUMBA_CACHE_DIR")
    if numba_dir:
        return Path(numba_dir) / "prhts-fmu"
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "prhts" / "fmu-numba"


@functools.cache
def _sources_digest() -> str:
    digest = hashlib.sha256(sys.version.encode())
    for path in sorted(HERE.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def _cache_for(py_func, directory: Path):
    """A numba function cache that stores in ``directory`` (numba's own locators would
    store next to the source, i.e. in the temporary unpacked FMU)."""
    from numba.core import caching

    class Locator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
        def __init__(self, py_func, py_file):
            self._py_file = py_file
            self._lineno = py_func.__code__.co_firstlineno

        def get_cache_path(self):
            return str(directory)

        def get_source_stamp(self):
            # the bundle's content, not the source file's mtime: every host unpacks the FMU
            # anew (new mtimes), and numba before 0.62 would then never reuse the cache
            return _sources_digest()

    class Impl(caching.CompileResultCacheImpl):
        _locator_classes = [Locator]

    class Cache(caching.FunctionCache):
        _impl_class = Impl

    return Cache(py_func)


# The two C-callable entry points (numba cfuncs), for the export library and for ctypes.
# Their bodies turn the pointers into arrays and call the allocation-free compiled
# equations; ``_build`` binds the three globals they use (numba is optional here).  They
# return 0, or 1 if the equations raised (a division by zero): a cfunc would otherwise
# only print the exception and return with half-written results.
STEP_SIGNATURE = (
    "int64(int64, float64, CPointer(float64), int64, float64, int64, float64, "
    "CPointer(float64), int64, CPointer(float64), int64, CPointer(float64))"
)
OUTPUTS_SIGNATURE = (
    "int64(int64, float64, CPointer(float64), int64, CPointer(float64), int64, "
    "CPointer(float64), int64, CPointer(float64), int64, CPointer(float64))"
)
_carray = _advance = _outputs = None


def _step_entry(model, t, y, m, step, substeps, h_max, u, nu, p, n_p, work):
    """fmu_ode.advance on y[m] (in place), inputs u[nu], parameters p[n_p], work[5, m];
    returns its code (fmu_ode.TOO_MANY_STEPS: y untouched)."""
    try:
        return _advance(
            model,
            t,
            _carray(y, m),
            step,
            substeps,
            h_max,
            _carray(u, nu),
            _carray(p, n_p),
            _carray(work, (fmu_ode.WORK_ROWS, m)),
        )
    except Exception:  # noqa: BLE001 - reported by the caller (see above)
        return 1


def _outputs_entry(model, t, y, m, u, nu, p, n_p, out, n_out, scratch):
    """fmu_ode.outputs into out[n_out]; scratch[m]."""
    try:
        _outputs(
            model,
            t,
            _carray(y, m),
            _carray(u, nu),
            _carray(p, n_p),
            _carray(out, n_out),
            _carray(scratch, m),
        )
    except Exception:  # noqa: BLE001 - reported by the caller (see above)
        return 1
    return 0


class Kernels:
    """The compiled step and outputs: C addresses (for the export library) and ctypes
    functions (for the Python path), and how they were obtained."""

    def __init__(self, step, outputs, note: str) -> None:
        import ctypes

        self.note = note
        self.step_address = step.address
        self.outputs_address = outputs.address
        i64, f64, ptr = ctypes.c_int64, ctypes.c_double, ctypes.c_void_p
        self.step = ctypes.CFUNCTYPE(
            i64, i64, f64, ptr, i64, f64, i64, f64, ptr, i64, ptr, i64, ptr
        )(self.step_address)
        self.outputs = ctypes.CFUNCTYPE(i64, i64, f64, ptr, i64, ptr, i64, ptr, i64, ptr, i64, ptr)(
            self.outputs_address
        )


def _build() -> Kernels:
    """Compile (or load from the cache) the step and outputs entry points."""
    global _carray, _advance, _outputs
    import numba
    from numba.core.ccallback import CFunc
    from numba.core.sigutils import normalize_signature
    from numba.extending import register_jitable

    # the bundle's identity decorator recorded them; in place, prhts._kernel registered
    # them already
    for function in getattr(_kernel, "KERNELS", ()):
        register_jitable(forceinline=True)(function)  # LLVM inlines every equation
    _carray = numba.carray
    # allocation-free: no reference counting in the hot loop (only in the thin entries)
    _advance = numba.njit(_nrt=False)(fmu_ode.advance)
    _outputs = numba.njit(_nrt=False)(fmu_ode.outputs)
    # built as numba.cfunc builds them, but compiled only once the cache is in place
    step = CFunc(_step_entry, normalize_signature(STEP_SIGNATURE), locals={}, options={})
    outputs = CFunc(_outputs_entry, normalize_signature(OUTPUTS_SIGNATURE), locals={}, options={})
    # the per-user disk cache, unless PRHTS_FMU_CACHE=0 (then every process compiles once)
    where = "compiled in this process (PRHTS_FMU_CACHE=0: no disk cache)"
    if os.environ.get(CACHE_ENV, "1") != "0":
        directory = cache_root() / f"{PACKAGE}-{numba.__version__}-{_sources_digest()}"
        try:
            step._cache = _cache_for(_step_entry, directory)
            outputs._cache = _cache_for(_outputs_entry, directory)
            where = f"cache {directory}"
        except Exception as err:  # noqa: BLE001 - numba internals differ: compile uncached
            where = f"not cached ({type(err).__name__}: {err})"
    t0 = time.perf_counter()
    step.compile()
    outputs.compile()
    how = "loaded" if step.cache_hits and outputs.cache_hits else "compiled"
    note = f"numba {numba.__version__}, {how} in {time.perf_counter() - t0:.2f} s, {where}"
    return Kernels(step, outputs, note)


def _kernels() -> Kernels:
    global _compiled
    if _compiled is None:
        try:
            _compiled = _build()
        except Exception as err:  # noqa: BLE001 - remembered: do not retry per instance
            _compiled = err
    if isinstance(_compiled, Exception):
        raise _compiled
    return _compiled


class PlainRK4:
    """fmu_ode.advance and fmu_ode.outputs run by the interpreter on lists."""

    kernels = None
    # internal steps one communication step may take: about 4 s here (30 us each for the
    # gear train), as the compiled path's MAX_INTERNAL_STEPS is about 1 s there
    max_steps = 1 << 17

    def __init__(self, size: int) -> None:
        self.work = [[0.0] * size for _ in range(fmu_ode.WORK_ROWS)]

    def __call__(self, model, t, y, step, substeps, h_max, u, p):
        y = list(y)
        _check_advanced(fmu_ode.advance(model, t, y, step, substeps, h_max, u, p, self.work))
        return y

    def outputs(self, model, t, y, u, p, n_out):
        out = [0.0] * n_out
        fmu_ode.outputs(model, t, y, u, p, out, self.work[0])
        return out


class CompiledRK4:
    """The compiled step and outputs, called through ctypes on arrays it keeps, converted
    from and back to lists (the export library calls them directly: ``Native``)."""

    max_steps = fmu_ode.MAX_INTERNAL_STEPS

    def __init__(self, kernels: Kernels, size: int) -> None:
        self.kernels = kernels
        self._arrays = {}  # name -> (array, address), allocated once
        self.work, self._work_at = self._array("work", (fmu_ode.WORK_ROWS, size))
        self._p = None
        self._returned = None  # the list this stepper returned last (its values are state)

    def _array(self, name, shape):
        entry = self._arrays.get(name)
        if entry is None or entry[0].shape != shape:
            import numpy  # (numba is importable, so numpy is)

            array = numpy.zeros(shape)
            entry = self._arrays[name] = (array, array.ctypes.data)
        return entry

    def _load(self, name, values):
        array, at = self._array(name, (len(values),))
        array[:] = values
        return at

    def _parameters(self, p):
        if p is not self._p:  # the parameter vector is fixed after initialisation
            self._p = p
            self._load("p", p)
        return self._arrays["p"][1]

    def _check(self, y) -> None:
        if len(y) != self.work.shape[1]:  # the compiled code would index past its buffers
            raise ValueError(f"state of {len(y)} entries, the stepper's {self.work.shape[1]}")

    def __call__(self, model, t, y, step, substeps, h_max, u, p):
        self._check(y)
        p_at = self._parameters(p)
        state, state_at = self._array("state", (len(y),))
        if y is not self._returned:  # a state from elsewhere (start, restore): copy it in
            state[:] = y
        u_at = self._load("u", u)
        code = self.kernels.step(
            model,
            t,
            state_at,
            state.size,
            step,
            substeps,
            h_max,
            u_at,
            len(u),
            p_at,
            len(p),
            self._work_at,
        )
        if code:
            self._returned = None  # the state array may be half-stepped
            _check_advanced(code)
            _raise_as_python(PlainRK4(len(y)), model, t, y, step, substeps, h_max, u, p)
        self._returned = state.tolist()
        return self._returned

    def outputs(self, model, t, y, u, p, n_out):
        self._check(y)
        p_at = self._parameters(p)
        out, out_at = self._array("out", (n_out,))
        y_at, u_at = self._load("y", y), self._load("u", u)
        if self.kernels.outputs(
            model, t, y_at, len(y), u_at, len(u), p_at, len(p), out_at, n_out, self._work_at
        ):
            _raise_as_python(PlainRK4(len(y)).outputs, model, t, y, u, p, n_out)
        return out.tolist()


def _check_advanced(code) -> None:
    """Raise if fmu_ode.advance refused the step (the slave checks before it steps)."""
    if code == fmu_ode.TOO_MANY_STEPS:
        raise ValueError(
            f"the step needs more than {fmu_ode.MAX_INTERNAL_STEPS} internal RK4 steps"
        )


def _raise_as_python(plain, *args):
    """The compiled code raised: run the plain-Python code for the exception and its text."""
    plain(*args)
    raise ArithmeticError("the compiled code raised an arithmetic error that Python did not")


NATIVE_VERSION = 2  # PRHTS_NATIVE_VERSION of the export library's header


def _native_struct():
    """ctypes mirror of ``prhts_native`` (fmu/export/prhts_fmi2.h): the one contract
    between the export library and this module."""
    import ctypes

    i64, f64 = ctypes.c_int64, ctypes.c_double
    doubles, vrs = ctypes.POINTER(ctypes.c_double), ctypes.POINTER(ctypes.c_uint32)

    class NativeStruct(ctypes.Structure):
        _fields_ = [
            ("version", i64),
            ("advance", ctypes.c_void_p),
            ("outputs", ctypes.c_void_p),
            ("model", i64),
            ("substeps", i64),
            ("m", i64),
            ("n_inputs", i64),
            ("np", i64),
            ("nout", i64),
            ("h_max", f64),
            ("time_tolerance", f64),
            ("y", doubles),
            ("trial", doubles),
            ("u", doubles),
            ("p", doubles),
            ("work", doubles),
            ("out", doubles),
            ("clock", doubles),
            ("in_vr", vrs),
            ("out_vr", vrs),
        ]

    return NativeStruct


class Native:
    """The buffers through which the export library steps the FMU and serves its Real
    inputs and outputs itself, in C, without entering Python (see the export library's
    "native path").  The slave loads them on entering the path and reads them back on
    leaving it; ``address`` is that of the ``prhts_native`` struct that tells the
    library where everything is (this object keeps it and the buffers alive)."""

    def __init__(
        self, kernels: Kernels, model, p, size, input_vrs, output_vrs, substeps, h_max, tolerance
    ):
        import ctypes

        import numpy as np

        self.y = np.zeros(size)
        self.trial = np.zeros(size)
        self.u = np.zeros(3 * len(input_vrs))  # (value, derivative, time set) of each input
        self.p = np.array(p, dtype=np.float64)
        self.work = np.zeros((fmu_ode.WORK_ROWS, size))
        self.out = np.zeros(len(output_vrs))
        self.clock = np.zeros(1)  # the FMU's time
        self.in_vr = np.array(input_vrs, dtype=np.uint32)  # in fmu_ode's input order
        self.out_vr = np.array(output_vrs, dtype=np.uint32)  # in fmu_ode.OUTPUTS order

        def at(array, kind=ctypes.c_double):
            return array.ctypes.data_as(ctypes.POINTER(kind))

        self.struct = _native_struct()(
            NATIVE_VERSION,
            kernels.step_address,
            kernels.outputs_address,
            model,
            substeps,
            size,
            len(input_vrs),
            self.p.size,
            self.out.size,
            h_max,
            tolerance,
            at(self.y),
            at(self.trial),
            at(self.u),
            at(self.p),
            at(self.work),
            at(self.out),
            at(self.clock),
            at(self.in_vr, ctypes.c_uint32),
            at(self.out_vr, ctypes.c_uint32),
        )
        self.address = ctypes.addressof(self.struct)

    def load(self, y, u, time_) -> None:
        if len(y) != self.y.size:  # (numpy would broadcast a single value)
            raise ValueError(f"state of {len(y)} entries, the native buffers' {self.y.size}")
        self.y[:] = y
        self.u[:] = u
        self.clock[0] = time_

    def unload(self):
        """(y, input holds, time) as lists and float."""
        u = self.u.tolist()
        return self.y.tolist(), [u[i : i + 3] for i in range(0, len(u), 3)], float(self.clock[0])


def native_enabled() -> bool:
    """Whether the export library may serve the hot FMI calls itself (PRHTS_FMU_NATIVE=0: no)."""
    return os.environ.get(NATIVE_ENV, "1") != "0"


def stepper(use_compiled: bool, size: int):
    """(RK4 callable for states of ``size`` entries, log message, is it a warning)."""
    origin = f"from {HERE}"
    if not use_compiled:
        return (
            PlainRK4(size),
            f"do_step: plain-Python RK4 (parameter compiled = false) {origin}",
            False,
        )
    if os.environ.get(PLAIN_ENV, "") not in ("", "0"):
        return PlainRK4(size), f"do_step: plain-Python RK4 ({PLAIN_ENV} is set) {origin}", False
    if importlib.util.find_spec("numba") is None:
        return (
            PlainRK4(size),
            f"do_step: plain-Python RK4 (numba is not importable) {origin}",
            False,
        )
    try:
        kernels = _kernels()
    except Exception as err:  # noqa: BLE001 - any failure of numba leaves the plain path
        message = f"do_step: plain-Python RK4 (numba failed: {type(err).__name__}: {err}) {origin}"
        return PlainRK4(size), message, True
    native = (
        "; the export library runs it and serves the Real inputs and outputs in C"
        if native_enabled()
        else f" ({NATIVE_ENV}=0: called from Python)"
    )
    return (
        CompiledRK4(kernels, size),
        f"do_step: compiled RK4 ({kernels.note}){native} {origin}",
        False,
    )
