"""do_step's RK4 compiled by numba when the host process can import numba.

Bundled into each FMU as ``<core package>/compiled.py``.  The FMU's equations are plain
Python (``fmu_ode.rk4`` and what it calls); when numba is importable, they are compiled
from that same bundled source, so both paths agree to round-off.  The bundle's
``_kernel.kernel`` records every equation function; numba learns them here with
``register_jitable``, under this FMU's private package name (``prhts_pgt`` or
``prhts_tc``), so an FMU never imports the project.

The compiled code is cached per user, never inside the unpacked FMU (a temporary
directory): under ``$NUMBA_CACHE_DIR/prhts-fmu`` if that is set, else
``$XDG_CACHE_HOME/prhts/fmu-numba`` (default ``~/.cache/prhts/fmu-numba``), in a
folder named after the package and a hash of its sources, so that a sweep worker
compiles once and a rebuilt FMU never loads stale code (``PRHTS_FMU_CACHE=0``: no disk
cache, each process compiles once).

The plain-Python path runs when the FMU parameter ``compiled`` is false, when the
environment variable ``PRHTS_FMU_PLAIN`` is set to anything but ``0`` or empty, when
numba is not importable, or if compilation fails; the FMU logs which path it runs.
Two FMUs with the same model identifier in one process share the module imported first
(the export library imports the slave module by name), hence share its compiled code too: the log names
the package directory the code runs from.
"""

import hashlib
import importlib.util
import os
import sys
import time
from pathlib import Path

from . import _kernel, fmu_ode

PLAIN_ENV = "PRHTS_FMU_PLAIN"
CACHE_ENV = "PRHTS_FMU_CACHE"  # "0": no per-user disk cache
PACKAGE = __name__.rpartition(".")[0]
HERE = Path(__file__).resolve().parent

# the compiled entry point of this package, built once per process: (function, note),
# or the exception that building it raised
_compiled = None


def cache_root() -> Path:
    """Per-user directory of the FMUs' compiled code (see the module docstring)."""
    numba_dir = os.environ.get("NUMBA_CACHE_DIR")
    if numba_dir:
        return Path(numba_dir) / "prhts-fmu"
    xdg = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(xdg) / "prhts" / "fmu-numba"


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

    class Impl(caching.CompileResultCacheImpl):
        _locator_classes = [Locator]

    class Cache(caching.FunctionCache):
        _impl_class = Impl

    return Cache(py_func)


def _build():
    """Compile (or load from the cache) fmu_ode.rk4; return (function, note)."""
    import numba
    from numba.extending import register_jitable

    for function in _kernel.KERNELS:
        register_jitable(function)
    rk4 = numba.njit(_nrt=False)(fmu_ode.rk4)  # allocation-free: no reference counting
    # the per-user disk cache, unless PRHTS_FMU_CACHE=0 (then every process compiles once)
    where = "compiled in this process (PRHTS_FMU_CACHE=0: no disk cache)"
    if os.environ.get(CACHE_ENV, "1") != "0":
        directory = cache_root() / f"{PACKAGE}-{numba.__version__}-{_sources_digest()}"
        try:
            rk4._cache = _cache_for(rk4.py_func, directory)
            where = f"cache {directory}"
        except Exception as err:  # noqa: BLE001 - numba internals differ: compile uncached
            where = f"not cached ({type(err).__name__}: {err})"
    signature = "void(int64, float64, float64[::1], float64, int64, float64[::1], float64[::1], float64[:, ::1])"
    t0 = time.perf_counter()
    rk4.compile(signature)
    how = "loaded" if sum(rk4.stats.cache_hits.values()) else "compiled"
    note = f"numba {numba.__version__}, {how} in {time.perf_counter() - t0:.2f} s, {where}"
    return rk4, note


def _numba_rk4():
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
    """fmu_ode.rk4 run by the interpreter on lists."""

    def __init__(self, size: int) -> None:
        self.work = [[0.0] * size for _ in range(fmu_ode.WORK_ROWS)]

    def __call__(self, model, t, y, h, n, u, p):
        y = list(y)
        fmu_ode.rk4(model, t, y, h, n, u, p, self.work)
        return y


class CompiledRK4:
    """fmu_ode.rk4 compiled by numba, on arrays converted from and back to lists."""

    def __init__(self, function, size: int) -> None:
        import numpy

        self.np = numpy
        self.function = function
        self.work = numpy.empty((fmu_ode.WORK_ROWS, size))
        self._p = self._p_array = None
        self._state = numpy.empty(size)
        self._returned = None  # the list this stepper returned last (its values are _state)

    def __call__(self, model, t, y, h, n, u, p):
        np = self.np
        if p is not self._p:  # the parameter vector is fixed after initialisation
            self._p, self._p_array = p, np.array(p, dtype=np.float64)
        state = self._state
        if y is not self._returned:  # a state from elsewhere (start, restore): copy it in
            state[:] = y
        self.function(
            model, t, state, h, n, np.array(u, dtype=np.float64), self._p_array, self.work
        )
        self._returned = state.tolist()
        return self._returned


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
        function, note = _numba_rk4()
    except Exception as err:  # noqa: BLE001 - any failure of numba leaves the plain path
        message = f"do_step: plain-Python RK4 (numba failed: {type(err).__name__}: {err}) {origin}"
        return PlainRK4(size), message, True
    return CompiledRK4(function, size), f"do_step: compiled RK4 ({note}) {origin}", False
