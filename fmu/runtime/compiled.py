"""The step (fmu_ode.advance) and the outputs (fmu_ode.outputs) compiled by numba, when
the host process can import numba.

Bundled into each FMU as ``<core package>/compiled.py``.  The FMU's equations are plain
Python (``fmu_ode.advance``, ``fmu_ode.outputs`` and what they call); when numba is
importable, they are compiled from that same bundled source, so both paths agree to
round-off.  The bundle's ``_kernel.kernel`` records every equation function; numba learns
them here with ``register_jitable``, under this FMU's private package name (``prhts_pgt_<hash>``
or ``prhts_tc_<hash>``), so an FMU never imports the project.  The compiled step and outputs are
C-callable (numba cfuncs): the FMI front end calls them directly on its own buffers
(equations.py hands it their addresses).

The compiled code is cached per user, never inside the unpacked FMU (a temporary
directory): under ``$NUMBA_CACHE_DIR/prhts-fmu`` if that is set, else
``$XDG_CACHE_HOME/prhts/fmu-numba`` (default ``~/.cache/prhts/fmu-numba``), in a
folder named after the package and a hash of its sources, so that a sweep worker
compiles once and a rebuilt FMU never loads stale code (``PRHTS_FMU_CACHE=0``: no disk
cache, each process compiles once).  Each build of an FMU runs its own code (its package
name carries the build's hash).
"""

import functools
import hashlib
import os
import sys
import time
from pathlib import Path

from prhts import _kernel, fmu_ode  # (in an FMU: its own copies, fmu/bundle.py)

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
    """The compiled step and outputs: their C addresses, and how they were obtained."""

    def __init__(self, step, outputs, note: str) -> None:
        self.note = note
        self.step_address = step.address
        self.outputs_address = outputs.address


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


def kernels() -> Kernels:
    """The compiled entry points, built once per process (a failure is remembered)."""
    global _compiled
    if _compiled is None:
        try:
            _compiled = _build()
        except Exception as err:  # noqa: BLE001 - remembered: do not retry per instance
            _compiled = err
    if isinstance(_compiled, Exception):
        raise _compiled
    return _compiled
