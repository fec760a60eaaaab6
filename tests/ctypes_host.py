"""A Python host of one FMU binary through ctypes, standard library only (as FMPy's FMU2Slave
calls it): the FMU runs in this process's own interpreter.  Run by the tests with a Windows
CPython under Wine (tests/test_windows.py); prints what tests/c_host.c prints.

    python ctypes_host.py <binary> <resource URI> <guid> <steps> <vr,vr,...>
"""

import ctypes
import sys

LOGGER = ctypes.CFUNCTYPE(
    None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p
)
ALLOCATE = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_size_t, ctypes.c_size_t)
FREE = ctypes.CFUNCTYPE(None, ctypes.c_void_p)
STEP_FINISHED = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int)


class Callbacks(ctypes.Structure):
    _fields_ = [
        ("logger", LOGGER),
        ("allocateMemory", ALLOCATE),
        ("freeMemory", FREE),
        ("stepFinished", STEP_FINISHED),
        ("componentEnvironment", ctypes.c_void_p),
    ]


def _log(env, name, status, category, message):
    print(f"log {name.decode()} {status} {category.decode()}: {message.decode()}", flush=True)


def main() -> int:
    binary, uri, guid, steps, vrs = sys.argv[1:6]
    lib = ctypes.CDLL(binary)
    lib.fmi2Instantiate.restype = ctypes.c_void_p
    lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p]
    lib.fmi2Instantiate.argtypes += [ctypes.c_char_p, ctypes.POINTER(Callbacks)]
    lib.fmi2Instantiate.argtypes += [ctypes.c_int, ctypes.c_int]
    for name in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate"):
        getattr(lib, name).argtypes = [ctypes.c_void_p]
    lib.fmi2SetupExperiment.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_double]
    lib.fmi2SetupExperiment.argtypes += [ctypes.c_double, ctypes.c_int, ctypes.c_double]
    lib.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
    lib.fmi2GetReal.argtypes = [ctypes.c_void_p, ctypes.c_void_p, ctypes.c_size_t]
    lib.fmi2GetReal.argtypes += [ctypes.c_void_p]
    lib.fmi2FreeInstance.argtypes = [ctypes.c_void_p]
    libc = ctypes.cdll.msvcrt if sys.platform == "win32" else ctypes.CDLL(None)
    libc.calloc.restype = ctypes.c_void_p
    libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
    libc.free.argtypes = [ctypes.c_void_p]
    callbacks = Callbacks(
        LOGGER(_log), ALLOCATE(libc.calloc), FREE(libc.free), STEP_FINISHED(), None
    )
    c = lib.fmi2Instantiate(b"host", 1, guid.encode(), uri.encode(), callbacks, 0, 1)
    if not c:
        print("instantiate failed", flush=True)
        return 1
    h = 1.5e-5
    ok = lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == 0
    ok = ok and lib.fmi2EnterInitializationMode(c) == 0 and lib.fmi2ExitInitializationMode(c) == 0
    for i in range(int(steps)):
        ok = ok and lib.fmi2DoStep(c, i * h, h, 1) == 0
    refs = [int(v) for v in vrs.split(",")]
    vr = (ctypes.c_uint * len(refs))(*refs)
    values = (ctypes.c_double * len(refs))()
    ok = ok and lib.fmi2GetReal(c, vr, len(refs), values) == 0
    if ok:
        print("values " + " ".join(repr(v) for v in values), flush=True)
    print(f"terminate: status {lib.fmi2Terminate(c)}", flush=True)
    lib.fmi2FreeInstance(c)
    print("done", flush=True)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
