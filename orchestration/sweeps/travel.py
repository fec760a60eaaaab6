"""What a sweep's points need besides the project's code, sent with the work, and the check
that every Dask worker runs the client's code.

A worker may be another machine with a file system of its own: it never reads the client's
files.  The SSP (and with it the FMUs) travels as bytes, scattered once to the cluster and
named by their SHA-256; each worker unpacks them once into a cache of its own
(``<temp dir>/prhts-ssp/<digest>.ssp``) and runs its points on that copy.  Before the first
point, each worker reports its prhts version and code digest (``config.code_digest``): a
worker without the project, or running other code, is one clear error naming it, at once.
"""

from __future__ import annotations

import dataclasses
import hashlib
import os
import tempfile
from pathlib import Path

from ..errors import CoSimulationError
from .config import code_digest
from .point import PointResult, PointSpec, compute_point

CACHE_ENV = "PRHTS_SSP_CACHE"  # a worker's folder for the SSPs it is sent (default: temp)


def ssp_payload(path: str | Path) -> tuple[str, bytes]:
    """(SHA-256, bytes) of the SSP at ``path`` (on the client)."""
    data = Path(path).read_bytes()
    return hashlib.sha256(data).hexdigest(), data


# copies this process has checked: path -> (size, mtime) when checked (a point then only
# stats its copy instead of reading and hashing it again)
_CHECKED: dict[Path, tuple[int, int]] = {}


def local_ssp(digest: str, data: bytes) -> str:
    """The path of this machine's copy of the SSP ``data`` (written once, atomically; a
    copy whose bytes are not ``digest``'s is written again)."""
    folder = Path(os.environ.get(CACHE_ENV) or Path(tempfile.gettempdir()) / "prhts-ssp")
    path = folder / f"{digest}.ssp"
    if path.is_file():
        stat = path.stat()
        if _CHECKED.get(path) == (stat.st_size, stat.st_mtime_ns):
            return str(path)
        if hashlib.sha256(path.read_bytes()).hexdigest() == digest:
            _CHECKED[path] = (stat.st_size, stat.st_mtime_ns)
            return str(path)
    if hashlib.sha256(data).hexdigest() != digest:
        raise ValueError(f"the SSP sent is not the one named {digest[:12]}")
    folder.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=folder, suffix=".part")
    with os.fdopen(fd, "wb") as f:
        f.write(data)
    os.replace(tmp, path)
    return str(path)


def run_point(
    spec: PointSpec, start: dict | None = None, ssp: tuple[str, bytes] | None = None
) -> PointResult:
    """compute_point on a worker, on its own copy of the SSP ``ssp`` (digest, bytes) when
    one is sent (the spec's path is the client's)."""
    if ssp is not None:
        spec = dataclasses.replace(spec, ssp=local_ssp(*ssp))
    return compute_point(spec, start)


def identity() -> tuple[str, str]:
    """(prhts version, code digest) of the process it runs in."""
    from prhts import __version__

    return __version__, code_digest()


def check_workers(client) -> None:
    """Every worker of ``client``'s cluster runs this client's prhts version and code; else
    one CoSimulationError naming the first that does not."""
    ours = identity()
    answers = client.run(identity, on_error="return")
    for address, theirs in sorted(answers.items()):
        if isinstance(theirs, BaseException):
            raise CoSimulationError(
                f"Dask worker {address} cannot run prhts ({type(theirs).__name__}: "
                f"{theirs}): install prhts {ours[0]}, the client's, on it"
            )
        if tuple(theirs) != ours:
            raise CoSimulationError(
                f"Dask worker {address} runs prhts {theirs[0]} (code {theirs[1][:12]}), this "
                f"client prhts {ours[0]} (code {ours[1][:12]}): its points would be another "
                "sweep's; install the client's version on every worker"
            )
