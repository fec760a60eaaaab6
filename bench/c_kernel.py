"""Build and load the bench-only C transcription of the monolithic RK4 (bench/c/).

The index header is written from the Python modules' constants, so the C source
indexes the same packed vectors; ``check()`` compares it with the Python source.
"""

import ctypes
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from prhts import contact as ct
from prhts import gear_train as gt
from prhts import torque_converter as tc

SOURCE = Path(__file__).resolve().parent / "c" / "prhts_rk4.c"
CFLAGS = ("-O2", "-ffp-contract=off", "-fno-fast-math", "-shared", "-fPIC")
_GT = ("C", "R", "S", "P1") + tuple(
    name for name in dir(gt) if name.isupper() and name not in ("C", "R", "S", "P1")
)
_TC = tuple(name for name in dir(tc) if name.isupper())
_CT = ("NO_CROSSING", "MAX_CUTS", "MIN_FRACTION", "_ROOT_ITERATIONS")


def _header() -> str:
    lines = ["/* written by bench/c_kernel.py from prhts.gear_train and prhts.torque_converter */"]
    lines += [f"#define GT_{name} {getattr(gt, name)}" for name in _GT]
    lines += [f"#define TC_{name} {getattr(tc, name)}" for name in _TC]
    lines += [f"#define CT_{name.lstrip('_')} {getattr(ct, name)!r}" for name in _CT]
    return "\n".join(lines) + "\n"


class CKernel:
    """The compiled C derivative and RK4 loop, called through ctypes."""

    def __init__(self) -> None:
        if shutil.which("gcc") is None:
            raise RuntimeError("gcc not found: the C comparison needs a C compiler")
        self._tmp = tempfile.TemporaryDirectory(prefix="prhts_c_")
        tmp = Path(self._tmp.name)
        (tmp / "prhts_index.h").write_text(_header())
        lib = tmp / "libprhts_rk4.so"
        cmd = ["gcc", *CFLAGS, "-I", str(tmp), str(SOURCE), "-o", str(lib), "-lm"]
        subprocess.run(cmd, check=True)
        self.command = " ".join(cmd[: len(CFLAGS) + 1])
        self._lib = ctypes.CDLL(str(lib))
        dptr = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
        self._lib.prhts_rhs.argtypes = [ctypes.c_double, dptr, dptr, dptr, dptr]
        self._lib.prhts_rhs.restype = None
        self._lib.prhts_rk4.argtypes = [
            dptr,
            ctypes.c_int,
            ctypes.c_double,
            ctypes.c_double,
            ctypes.c_long,
            dptr,
            dptr,
            dptr,
        ]
        self._lib.prhts_rk4.restype = None

    def rhs(self, t: float, y: np.ndarray, pg: np.ndarray, pc: np.ndarray) -> np.ndarray:
        dy = np.empty_like(y)
        self._lib.prhts_rhs(t, y, pg, pc, dy)
        return dy

    def rk4(self, y, t0, dt, n_steps, pg, pc, work) -> None:
        """Advance ``y`` in place (work: WORK_ROWS * y.size doubles)."""
        self._lib.prhts_rk4(y, y.size, t0, dt, n_steps, pg, pc, work)
