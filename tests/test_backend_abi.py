"""The one int64 ABI of the Python back end's step and outputs: the C function types the
front end calls through (fmu/export/python_backend.c), the numba cfuncs' signatures
(fmu/runtime/compiled.py) and the plain path's ctypes callbacks (fmu/runtime/equations.py)
name the same argument types in the same order."""

import ctypes
import re

from fmu import export_library
from fmu.runtime import compiled, equations

C_TYPES = {
    "int64_t": "int64",
    "double": "float64",
    "double *": "CPointer(float64)",
}  # (C spelling -> numba)
CTYPES = {ctypes.c_int64: "int64", ctypes.c_double: "float64", ctypes.c_void_p: "CPointer(float64)"}


def _c_signature(name: str) -> list[str]:
    """Return and argument types of typedef ``name`` in python_backend.c, numba-style."""
    text = (export_library.EXPORT / "python_backend.c").read_text()
    found = re.search(rf"typedef (\w+) \(\*{name}\)\(([^)]*)\);", text)
    assert found, name
    args = [
        re.sub(r"\s*\w+$", "", a.strip()).replace("*", " *").replace("  ", " ")
        for a in found[2].split(",")
    ]
    return [C_TYPES[found[1]], *(C_TYPES[a.strip()] for a in args)]


def _numba_signature(text: str) -> list[str]:
    result, args = re.fullmatch(r"(\w+)\((.*)\)", text.replace(" ", "")).groups()
    return [result, *re.findall(r"CPointer\(\w+\)|\w+", args)]


def _ctypes_signature(kind) -> list[str]:
    return [CTYPES[kind._restype_], *(CTYPES[a] for a in kind._argtypes_)]


def test_step_and_outputs_have_one_abi():
    for c_name, numba_text, plain in (
        ("step_fn", compiled.STEP_SIGNATURE, equations.STEP_TYPE),
        ("outputs_fn", compiled.OUTPUTS_SIGNATURE, equations.OUTPUTS_TYPE),
    ):
        c = _c_signature(c_name)
        assert len(c) == {"step_fn": 13, "outputs_fn": 12}[c_name], c  # (result and arguments)
        assert _numba_signature(numba_text) == c, (c_name, numba_text)
        assert _ctypes_signature(plain) == c, c_name
