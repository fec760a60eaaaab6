"""Zip files whose bytes depend on their contents only (FMUs, SSPs): fixed timestamps and
modes, entries in a fixed order.  A rebuild of unchanged sources gives the same file, so
what was computed from it (a sweep) can be reused."""

import zipfile
from pathlib import Path

EPOCH = (1980, 1, 1, 0, 0, 0)  # the earliest time a zip entry can carry


def write_zip(path: str | Path, entries: dict) -> Path:
    """Write ``entries`` (name -> bytes, in the order given) to the zip file ``path``."""
    path = Path(path)
    with zipfile.ZipFile(path, "w") as z:
        for name, data in entries.items():
            info = zipfile.ZipInfo(name, date_time=EPOCH)
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            z.writestr(info, data)
    return path
