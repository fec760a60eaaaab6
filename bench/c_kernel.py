"""Build and load the monolithic RK4 as C generated from the prhts equations.

``fmu/native/translate.py`` writes ``monolithic.advance`` (the reference step cut at
every contact change, what the sweeps run) and ``system.rhs`` as C, operation by
operation, from the same Python source numba compiles; compiled here with gcc -O2
-ffp-contract=off it is the contender that shows what numba leaves on the table.  There is
no hand-written transcription to drift: an edit of an equation changes both.
"""

import ctypes
import shutil
import subprocess
import tempfile
from pathlib import Path

import numpy as np

from fmu.native.translate import DOUBLE, LONG, MAT, VEC, Translator
from prhts import monolithic, system

CFLAGS = ("-ffp-contract=off", "-fno-fast-math", "-shared", "-fPIC")  # and an -O level


def source() -> str:
    """The generated C of the monolithic derivative and RK4 loop."""
    tr = Translator("prhts")
    tr.root(system.rhs, (DOUBLE, VEC, VEC, VEC, VEC), "prhts_rhs")
    tr.root(
        monolithic.advance,
        (VEC, DOUBLE, DOUBLE, LONG, LONG, VEC, VEC, MAT, VEC, MAT),
        "prhts_rk4",
    )
    return tr.source()


class CKernel:
    """The compiled C derivative and RK4 loop, called through ctypes."""

    def __init__(self, optimization: str = "-O2") -> None:
        if shutil.which("gcc") is None:
            raise RuntimeError("gcc not found: the C comparison needs a C compiler")
        self._tmp = tempfile.TemporaryDirectory(prefix="prhts_c_")
        tmp = Path(self._tmp.name)
        (tmp / "prhts_rk4.c").write_text(source())
        lib = tmp / "libprhts_rk4.so"
        cmd = ["gcc", optimization, *CFLAGS, str(tmp / "prhts_rk4.c"), "-o", str(lib), "-lm"]
        subprocess.run(cmd, check=True)
        self.command = f"gcc {optimization} -ffp-contract=off"
        self._lib = ctypes.CDLL(str(lib))
        dptr = np.ctypeslib.ndpointer(dtype=np.float64, flags="C_CONTIGUOUS")
        L, D = ctypes.c_int64, ctypes.c_double  # (the generated C's int64_t)
        F = ctypes.c_char_p  # (the fault buffer: None, not wanted here)
        self._lib.prhts_rhs.argtypes = [D, dptr, L, dptr, L, dptr, L, dptr, L, F]
        self._lib.prhts_rhs.restype = None
        self._lib.prhts_rk4.argtypes = [dptr, L, D, D, L, L, dptr, L, dptr, L]
        self._lib.prhts_rk4.argtypes += [dptr, L, L, dptr, L, dptr, L, L, F]
        self._lib.prhts_rk4.restype = None
        self._row = np.empty(system.N_OUTPUTS)
        self._out = np.empty((1, system.N_OUTPUTS))

    def rhs(self, t: float, y: np.ndarray, pg: np.ndarray, pc: np.ndarray) -> np.ndarray:
        dy = np.empty_like(y)
        self._lib.prhts_rhs(t, y, y.size, pg, pg.size, pc, pc.size, dy, dy.size, None)
        return dy

    def rk4(self, y, t0, dt, n_steps, pg, pc, work) -> None:
        """Advance ``y`` in place (work: a (WORK_ROWS, y.size) array)."""
        rows, cols = work.shape
        row, out = self._row, self._out
        self._lib.prhts_rk4(
            y, y.size, t0, dt, n_steps, 0, pg, pg.size, pc, pc.size,
            work, rows, cols, row, row.size, out, out.shape[0], out.shape[1], None,
        )  # fmt: skip
