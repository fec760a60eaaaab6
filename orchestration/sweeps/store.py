"""Sweep results on disk: one small file per finished point, then one NetCDF file.

``<out>.parts/`` holds ``manifest.json`` (the sweep's definition) and one ``.npz`` per
finished point, each written atomically, so a killed sweep loses only the points in
flight and a re-run skips what is done.  ``assemble`` writes the self-describing
NetCDF file (xarray) from the parts.
"""

import hashlib
import json
import logging
import os
import platform
import sys
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

import numpy as np

from ..cliutil import probe_folder
from ..errors import CoSimulationError
from .point import META_FIELDS, PointResult

log = logging.getLogger(__name__)

PACKAGES = (
    "prhts",
    "numpy",
    "numba",
    "scipy",
    "fmpy",
    "pythonfmu",
    "dask",
    "distributed",
    "xarray",
)


class ResultStore:
    def __init__(self, out: str | Path, manifest: dict, replace: bool = False):
        """The store of the sweep ``manifest`` at ``out``.  Results of a different sweep
        there are refused, or with ``replace`` deleted (a file that no sweep wrote is
        never touched)."""
        self.out = Path(out)
        self.parts = self.out.with_name(self.out.name + ".parts")
        self.manifest = manifest
        self.manifest_hash = hashlib.sha256(
            json.dumps(manifest, sort_keys=True).encode()
        ).hexdigest()
        manifest_file = self.parts / "manifest.json"
        replaced = False
        damaged = replace and is_damaged_result(self.out)  # (before the parts are replaced)
        if manifest_file.exists():
            try:
                old = json.loads(manifest_file.read_text())
            except (OSError, ValueError) as err:
                raise CoSimulationError(
                    f"{manifest_file}: unreadable sweep manifest ({err}); move it away to start over"
                ) from err
            if old != manifest:
                diff = sorted(k for k in set(old) | set(manifest) if old.get(k) != manifest.get(k))
                if not replace:
                    raise CoSimulationError(
                        f"{self.out} belongs to a different sweep (differs in {', '.join(diff)}): "
                        "choose another --out, delete it and its .parts folder, or --replace"
                    )
                print(
                    f"{self.out}: replacing the results of a different sweep "
                    f"(differs in {', '.join(diff)})",
                    file=sys.stderr,
                )
                self._remove_parts()
                replaced = True
        if replace and self.out.exists() and not _is_sweep_file(self.out, manifest):
            if is_any_sweep_file(self.out):  # another sweep's NetCDF (a foreign file: kept)
                if not replaced:
                    print(
                        f"{self.out}: replacing the results of a different sweep", file=sys.stderr
                    )
                self.out.unlink()
            elif damaged:
                aside = set_aside(self.out)
                print(
                    f"{self.out}: unreadable, beside a sweep's parts folder (a damaged results "
                    f"file): moved aside to {aside.name}, assembled again from the parts",
                    file=sys.stderr,
                )
        if self.out.exists() and not _is_sweep_file(self.out, manifest):
            if is_damaged_result(self.out):
                raise CoSimulationError(
                    f"{self.out} is unreadable, beside a sweep's parts folder (a damaged "
                    "results file): --replace moves it aside and assembles it again"
                )
            raise CoSimulationError(
                f"{self.out} exists and is not this sweep's NetCDF file: it is never "
                "overwritten; choose another --out or move it away"
            )
        # the manifest is written with the first part (or the file): a store that is only
        # opened, to check --out before any work, or whose sweep then fails to start,
        # leaves nothing behind; that the parts folder can be made is known now
        self._manifest_file = manifest_file
        if not self.parts.exists():
            probe_folder(self.parts)
        for stale in self.parts.glob("*.tmp*"):  # left by a process killed mid-write
            log.info("removing %s, left by an interrupted write", stale)
            stale.unlink(missing_ok=True)

    def _remove_parts(self) -> None:
        """Delete the parts folder's own files (and the folder, if that empties it)."""
        for pattern in ("*.npz", "*.tmp*", "*.corrupt", "manifest.json"):
            for path in self.parts.glob(pattern):
                path.unlink(missing_ok=True)
        try:
            self.parts.rmdir()
        except OSError:  # something else in it: left alone
            pass

    def _path(self, branch: str, index: int) -> Path:
        return self.parts / f"{branch}-{index:05d}.npz"

    def _read(self, branch: str, index: int, value: float) -> PointResult | None:
        """The stored point if it is intact and is this point, else None (moved aside)."""
        path = self._path(branch, index)
        if not path.exists():
            return None
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                arrays = {k: z[k].copy() for k in z.files if k != "meta"}
            identity = (meta["branch"], meta["index"], meta["value"], meta["manifest"])
            if identity != (branch, index, value, self.manifest_hash):
                raise ValueError(f"part belongs to another point: {identity[:3]}")
            if meta["checksum"] != _checksum(arrays, meta):
                raise ValueError("checksum mismatch (arrays or record altered)")
            state = {k[6:]: v for k, v in arrays.items() if k.startswith("state_")}
            result = PointResult(
                x=arrays["x"],
                x_dot=arrays["x_dot"],
                final_state=state,
                **{k: meta[k] for k in META_FIELDS},
            )
        except Exception as err:  # noqa: BLE001 - any damage: keep the file for inspection, redo
            os.replace(path, path.with_suffix(".corrupt"))
            log.warning("%s: %s; moved aside as .corrupt, the point is computed again", path, err)
            return None
        return result

    def load(self, branch: str, index: int, value: float) -> PointResult | None:
        """The finished point, or None (missing, failed or damaged: to be computed again)."""
        result = self._read(branch, index, value)
        return None if result is None or result.label == "failed" else result

    def discard_after(self, branch: str, index: int) -> None:
        """Delete the parts of ``branch`` after ``index`` (they continued from it)."""
        for path in self.parts.glob(f"{branch}-*.npz"):
            number = path.stem[len(branch) + 1 :]
            if number.isdigit() and int(number) > index:  # (files of other names: not ours)
                path.unlink()

    def _write_manifest(self) -> None:
        if not self._manifest_file.exists():
            self.parts.mkdir(parents=True, exist_ok=True)
            _atomic_write(
                self._manifest_file, json.dumps(self.manifest, indent=1, sort_keys=True).encode()
            )

    def save(self, branch: str, index: int, r: PointResult) -> None:
        self._write_manifest()
        arrays = {"x": np.asarray(r.x, float), "x_dot": np.asarray(r.x_dot, float)}
        for key, value in r.final_state.items():
            arrays["state_" + key] = np.asarray(value, float)
        meta = {k: _plain(getattr(r, k)) for k in META_FIELDS}
        meta.update(branch=branch, index=index, manifest=self.manifest_hash)
        meta["checksum"] = _checksum(arrays, meta)
        path = self._path(branch, index)
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez(tmp, meta=np.array(json.dumps(meta)), **arrays)
        os.replace(tmp, path)

    def assemble(self, branches: dict, attrs: dict) -> Path:
        """Write the NetCDF file from every part (failed and pending points included)."""
        self._write_manifest()
        rows = [
            (branch, value, self._read(branch, index, value))
            for branch, values in branches.items()
            for index, value in enumerate(values)
        ]
        _write_netcdf(self.out, rows, attrs)
        return self.out


# NetCDF attributes of the per-point variables; the variables themselves are META_FIELDS
VARIABLE_ATTRS = {
    "label": {"long_name": "motion label (P1..Pn, QP, chaos, aperiodic, failed, pending)"},
    "period": {"long_name": "Poincare period n (0: none)"},
    "period_residual": {"long_name": "residual of the period test"},
    "k01": {"long_name": "0-1 test K"},
    "lle": {"long_name": "largest Lyapunov exponent", "units": "1/tau"},
    "criteria_agree": {"long_name": "1 if the exponent and the 0-1 test agree on chaos"},
    "transient": {"long_name": "mesh periods discarded before the section"},
    "settled": {"long_name": "1 if the section settled within the maximum transient"},
    "settled_by": {
        "long_name": "how the label was decided: window (the section settled) or floquet "
        "(a stable orbit the unsettled reference converges to)"
    },
    "error": {"long_name": "why the point failed"},
    "wall_time": {"units": "s"},
}


def _write_netcdf(out: Path, rows: list, attrs: dict) -> None:
    import xarray as xr

    pending = PointResult(float("nan"), np.empty(0), np.empty(0), label="pending")
    results = [r if r is not None else pending for _, _, r in rows]
    width = max([len(r.x) for r in results] or [1]) or 1
    x = np.full((len(rows), width), np.nan)
    xd = np.full((len(rows), width), np.nan)
    guids = {}
    for i, r in enumerate(results):
        x[i, : len(r.x)], xd[i, : len(r.x_dot)] = r.x, r.x_dot
        guids.update(r.guids or {})
    data = {
        "x": (
            ("point", "section"),
            x,
            {"long_name": "x = delta_s1 / b at the Poincare section", "units": "1"},
        ),
        "x_dot": (
            ("point", "section"),
            xd,
            {"long_name": "dx/dtau at the Poincare section", "units": "1"},
        ),
    }
    for name in META_FIELDS:
        if name in ("value", "guids"):
            continue
        column = [getattr(r, name) for r in results]
        if name in ("label", "error", "settled_by"):
            array = np.array(column, dtype=str)
        elif name == "period":
            array = np.array(column, dtype=np.int32)
        elif name == "criteria_agree":
            array = np.array(column, dtype=np.int8)
        else:
            array = np.array(column, dtype=float)
        data[name] = ("point", array, VARIABLE_ATTRS.get(name, {}))
    coords = {
        "point": np.arange(len(rows)),
        "value": ("point", np.array([v for _, v, _ in rows], float)),
        "branch": ("point", np.array([b for b, _, _ in rows])),
        "section": np.arange(width),
    }
    ds = xr.Dataset(data, coords=coords)
    ds.attrs.update(
        {
            k: (json.dumps(v, sort_keys=True) if isinstance(v, (dict, list, tuple)) else v)
            for k, v in attrs.items()
        }
    )
    ds.attrs["fmu_guids"] = json.dumps(guids)
    ds.attrs["package_versions"] = json.dumps(package_versions())
    ds.attrs["python"] = platform.python_version()
    ds.attrs["created"] = datetime.now(timezone.utc).isoformat(timespec="seconds")
    tmp = out.with_name(out.name + ".tmp")
    ds.to_netcdf(tmp, engine="netcdf4")
    os.replace(tmp, out)


def _plain(value):
    """JSON-ready: NumPy scalars to Python ones."""
    if isinstance(value, np.generic):
        return value.item()
    return value


def _checksum(arrays: dict, meta: dict) -> str:
    """Of everything a part records: its arrays and its record (label, period, K, λ, ...)."""
    h = hashlib.sha256()
    for key in sorted(arrays):
        h.update(key.encode())
        h.update(np.ascontiguousarray(arrays[key]).tobytes())
    record = {k: v for k, v in meta.items() if k != "checksum"}
    h.update(json.dumps(record, sort_keys=True).encode())
    return h.hexdigest()


def is_any_sweep_file(path: Path) -> bool:
    """Whether ``path`` is a NetCDF file that a sweep wrote (of any definition)."""
    import xarray as xr

    try:
        with xr.open_dataset(path) as ds:
            title = str(ds.attrs.get("title", ""))
    except Exception:  # noqa: BLE001 - not NetCDF, unreadable: not a sweep's
        return False
    return title.startswith("PRHTS bifurcation sweep of ")


def check_parts_folder(out: Path) -> None:
    """Refuse, before any work, a ``<out>.parts`` that is there but is no folder."""
    parts = Path(out).with_name(Path(out).name + ".parts")
    if parts.exists() and not parts.is_dir():
        raise CoSimulationError(
            f"--out {out}: {parts.name} exists and is not a folder (where the sweep keeps its "
            "finished points); move it away"
        )


def is_damaged_result(out: Path) -> bool:
    """Whether ``out`` is a file no sweep could have written as it is now, that sits where a
    sweep writes its results: no sweep's NetCDF, but ``<out>.parts/manifest.json`` beside
    it (a results file damaged by a crash, or by concurrent runs of an older version)."""
    out = Path(out)
    parts = out.with_name(out.name + ".parts")
    return (
        out.is_file()
        and not parts.is_symlink()
        and (parts / "manifest.json").is_file()
        and not is_any_sweep_file(out)
    )


def set_aside(out: Path) -> Path:
    """Rename ``out`` to ``<out>.damaged`` (``.damaged-2`` ... if taken): kept, not deleted."""
    out = Path(out)
    aside, n = out.with_name(out.name + ".damaged"), 1
    while aside.exists():
        n += 1
        aside = out.with_name(f"{out.name}.damaged-{n}")
    os.replace(out, aside)
    return aside


def fixed_parameters(attrs: dict) -> dict:
    """The parameters a sweep file's points share, from its attributes: the SSP's values
    (``from_ssp``) under the command line's (``base``), the swept one left out; only those
    that differ from the defaults of docs/model.md, so that two sweeps of the same physics
    say the same whatever the source of their values."""
    import dataclasses

    from prhts import SystemParams

    merged = {}
    for key in ("from_ssp", "base"):
        try:
            merged.update(json.loads(attrs.get(key, "{}") or "{}"))
        except (TypeError, ValueError):
            raise ValueError(f"unreadable {key!r} attribute: {attrs.get(key)!r}") from None
    merged.pop(attrs.get("parameter"), None)
    defaults = SystemParams()
    params = defaults.replace(**merged)
    out = {}
    for part in ("gear", "converter"):
        ours, theirs = getattr(params, part), getattr(defaults, part)
        for f in dataclasses.fields(ours):
            if getattr(ours, f.name) != getattr(theirs, f.name):
                out[f.name] = getattr(ours, f.name)
    return out


def _is_sweep_file(path: Path, manifest: dict) -> bool:
    """Whether ``path`` is a NetCDF file this sweep wrote (its attributes carry the
    manifest)."""
    import xarray as xr

    try:
        with xr.open_dataset(path) as ds:
            attrs = dict(ds.attrs)
    except Exception:  # noqa: BLE001 - not NetCDF, unreadable: not ours
        return False
    for key, value in manifest.items():
        stored = attrs.get(key)
        if stored is None:
            return False
        if isinstance(value, (dict, list, tuple)):  # as data: key order does not count
            try:
                if json.loads(stored) != json.loads(json.dumps(value)):
                    return False
            except (TypeError, ValueError):
                return False
        elif str(stored) != str(value):
            return False
    return True


def package_versions() -> dict:
    out = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)
