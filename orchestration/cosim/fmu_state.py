"""The serialized FMU states of both variants, as one document {"y": [...], ...}.

The PythonFMU FMUs serialize a JSON object (``fmu/runtime/slave.py``); the native FMUs a
fixed binary layout (``fmu/native/fmi2Functions.c``): an 8-byte magic ``PRHTSNS1``, a
64-bit hash of the GUID, int32 mode, number of states, number of inputs and a reserved
int32, then the time, (value, rate, time set) of each input and the states, as doubles in
the machine's byte order.  The engine reads and edits a state's ``y`` through this one
interface whichever variant it runs.
"""

from __future__ import annotations

import json
import struct

NATIVE_MAGIC = b"PRHTSNS1"
_HEADER = struct.Struct("=8sQiiii")


def decode(blob: bytes) -> dict:
    """A serialized state as {"y": list, "time": float, ...} (the native layout's fields
    under ``_native``, which :func:`encode` needs)."""
    blob = bytes(blob)
    if blob.startswith(NATIVE_MAGIC):
        magic, guid, mode, n_y, n_in, _ = _HEADER.unpack_from(blob)
        doubles = struct.unpack_from(f"={1 + 3 * n_in + n_y}d", blob, _HEADER.size)
        return {
            "time": doubles[0],
            "y": list(doubles[1 + 3 * n_in :]),
            "_native": (guid, mode, n_in, list(doubles[1 : 1 + 3 * n_in])),
        }
    return json.loads(blob.decode("utf-8"))


def encode(doc: dict) -> bytes:
    """The serialized state of a document from :func:`decode` (``y`` possibly edited)."""
    if "_native" not in doc:
        return json.dumps(doc).encode("utf-8")
    guid, mode, n_in, inputs = doc["_native"]
    y = [float(v) for v in doc["y"]]
    head = _HEADER.pack(NATIVE_MAGIC, guid, mode, len(y), n_in, 0)
    return head + struct.pack(f"={1 + 3 * n_in + len(y)}d", doc["time"], *inputs, *y)
