"""The serialized FMU states of both pairs, one format (docs/interop.md, *FMU states: the
serialized format*; written and checked by ``fmu/export/fmu_state.h``): read into a
document {"y": [...], "time": ..., ...} and written back, so that the engine reads and
edits a state's ``y`` whichever pair it runs.  The checksum is zlib's CRC-32, the one
fmu_state.h computes; the FMU checks everything else when it deserializes the bytes.
"""

from __future__ import annotations

import struct
import zlib

MAGIC = b"PRHTS_ST"
VERSION = 1
# magic, version, size, CRC-32 (of all after it), mode, identifier, GUID, n_inputs, n_y,
# n_values, reserved; then the doubles time, start_time, h_max, inputs, y, values
_HEADER = struct.Struct("<8sIIIi64s64siiii")
_CRC_FROM = 20  # the checksum covers the bytes from the mode on


def _text(field: bytes) -> str:
    return field.split(b"\0", 1)[0].decode("ascii")


def decode(blob: bytes) -> dict:
    """A serialized state as a document of its fields (mode, identifier, guid, time,
    start_time, h_max, inputs, y, values)."""
    blob = bytes(blob)
    magic, version, size, _, mode, ident, guid, n_in, n_y, n_val, _ = _HEADER.unpack_from(blob)
    if magic != MAGIC or version != VERSION or size != len(blob):
        raise ValueError("not a serialized prhts FMU state of format version 1")
    doubles = struct.unpack_from(f"<{3 + 3 * n_in + n_y + n_val}d", blob, _HEADER.size)
    return {
        "mode": mode,
        "identifier": _text(ident),
        "guid": _text(guid),
        "time": doubles[0],
        "start_time": doubles[1],
        "h_max": doubles[2],
        "inputs": list(doubles[3 : 3 + 3 * n_in]),
        "y": list(doubles[3 + 3 * n_in : 3 + 3 * n_in + n_y]),
        "values": list(doubles[3 + 3 * n_in + n_y :]),
    }


def encode(doc: dict) -> bytes:
    """The serialized state of a document from :func:`decode` (fields possibly edited)."""
    y, inputs, values = ([float(v) for v in doc[k]] for k in ("y", "inputs", "values"))
    payload = struct.pack(
        f"<{3 + len(inputs) + len(y) + len(values)}d",
        doc["time"],
        doc["start_time"],
        doc["h_max"],
        *inputs,
        *y,
        *values,
    )
    size = _HEADER.size + len(payload)
    fields = (doc["identifier"].encode(), doc["guid"].encode(), len(inputs) // 3, len(y))
    head = _HEADER.pack(MAGIC, VERSION, size, 0, doc["mode"], *fields, len(values), 0)
    crc = zlib.crc32(head[_CRC_FROM:] + payload)
    return head[:16] + struct.pack("<I", crc) + head[_CRC_FROM:] + payload
