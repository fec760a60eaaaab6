"""Sweep results on disk: one small file per finished point, then one NetCDF file.

``<out>.parts/`` holds ``manifest.json`` (the sweep's definition) and one ``.npz`` per
finished point, each written atomically, so a killed sweep loses only the points in
flight and a re-run skips what is done.  ``assemble`` writes the self-describing
NetCDF file (xarray) from the parts.
"""

import json
import os
import platform
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path

import numpy as np

from .errors import CoSimulationError
from .points import PointResult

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
    def __init__(self, out: str | Path, manifest: dict):
        self.out = Path(out)
        self.parts = self.out.with_name(self.out.name + ".parts")
        self.manifest = manifest
        manifest_file = self.parts / "manifest.json"
        if manifest_file.exists():
            try:
                old = json.loads(manifest_file.read_text())
            except (OSError, ValueError) as err:
                raise CoSimulationError(
                    f"{manifest_file}: unreadable sweep manifest ({err}); move it away to start over"
                ) from err
            if old != manifest:
                diff = sorted(k for k in set(old) | set(manifest) if old.get(k) != manifest.get(k))
                raise CoSimulationError(
                    f"{self.out} belongs to a different sweep (differs in {', '.join(diff)}): "
                    "choose another --out or delete it and its .parts folder"
                )
        else:
            self.parts.mkdir(parents=True, exist_ok=True)
            _atomic_write(manifest_file, json.dumps(manifest, indent=1, sort_keys=True).encode())

    def _path(self, branch: str, index: int) -> Path:
        return self.parts / f"{branch}-{index:05d}.npz"

    def load(self, branch: str, index: int) -> PointResult | None:
        """The finished point, or None (missing or failed: to be computed again).

        An unreadable part is moved aside as ``.corrupt`` and recomputed."""
        path = self._path(branch, index)
        if not path.exists():
            return None
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                state = {k[6:]: z[k] for k in z.files if k.startswith("state_")}
                result = PointResult(
                    float(meta["value"]),
                    z["x"],
                    z["x_dot"],
                    meta["label"],
                    int(meta["period"]),
                    float(meta["period_residual"]),
                    float(meta["k01"]),
                    float(meta["lle"]),
                    meta["error"],
                    float(meta["wall_time"]),
                    _decode_state(state),
                    meta["guids"],
                    bool(meta.get("criteria_agree", True)),
                )
        except Exception:  # noqa: BLE001 - any damage: keep the file for inspection, redo
            os.replace(path, path.with_suffix(".corrupt"))
            return None
        return None if result.label == "failed" else result

    def discard_after(self, branch: str, index: int) -> None:
        """Delete the parts of ``branch`` after ``index`` (they continued from it)."""
        for path in self.parts.glob(f"{branch}-*.npz"):
            if int(path.stem.split("-")[-1]) > index:
                path.unlink()

    def save(self, branch: str, index: int, r: PointResult) -> None:
        meta = {
            "value": r.value,
            "label": r.label,
            "period": r.period,
            "period_residual": r.period_residual,
            "k01": r.k01,
            "lle": r.lle,
            "error": r.error,
            "wall_time": r.wall_time,
            "guids": r.guids,
            "criteria_agree": bool(r.criteria_agree),
        }
        arrays = {
            "x": np.asarray(r.x, float),
            "x_dot": np.asarray(r.x_dot, float),
            "meta": np.array(json.dumps(meta)),
        }
        for key, value in r.final_state.items():
            arrays["state_" + key] = (
                np.frombuffer(value, np.uint8) if isinstance(value, bytes) else np.asarray(value)
            )
        path = self._path(branch, index)
        tmp = path.with_name(path.name + ".tmp.npz")
        np.savez(tmp, **arrays)
        os.replace(tmp, path)

    def assemble(self, branches: dict, attrs: dict) -> Path:
        """Write the NetCDF file from every part (failed points included)."""
        import xarray as xr

        rows = []
        for branch, values in branches.items():
            for index, value in enumerate(values):
                path = self._path(branch, index)
                r = None
                if path.exists():
                    with np.load(path, allow_pickle=False) as z:
                        meta = json.loads(str(z["meta"]))
                        r = (z["x"].copy(), z["x_dot"].copy(), meta)
                rows.append((branch, index, value, r))
        width = max([len(r[3][0]) for r in rows if r[3] is not None] or [1])
        x = np.full((len(rows), width), np.nan)
        xd = np.full((len(rows), width), np.nan)
        fields = {
            k: []
            for k in (
                "label",
                "period",
                "period_residual",
                "k01",
                "lle",
                "criteria_agree",
                "error",
                "wall_time",
            )
        }
        guids = {}
        for i, (_, _, _, r) in enumerate(rows):
            if r is None:
                meta = {
                    "label": "pending",
                    "period": 0,
                    "period_residual": np.nan,
                    "k01": np.nan,
                    "lle": np.nan,
                    "error": "",
                    "wall_time": np.nan,
                }
            else:
                x[i, : len(r[0])], xd[i, : len(r[1])], meta = r[0], r[1], r[2]
                guids.update(meta.get("guids") or {})
            meta.setdefault("criteria_agree", True)
            for k in fields:
                fields[k].append(meta[k])
        coords = {
            "point": np.arange(len(rows)),
            "value": ("point", np.array([r[2] for r in rows])),
            "branch": ("point", np.array([r[0] for r in rows])),
            "section": np.arange(width),
        }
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
            "label": (
                "point",
                np.array(fields["label"], dtype=str),
                {"long_name": "motion label (P1..Pn, QP, chaos, failed, pending)"},
            ),
            "period": (
                "point",
                np.array(fields["period"], dtype=np.int32),
                {"long_name": "Poincare period n (0: none)"},
            ),
            "period_residual": ("point", np.array(fields["period_residual"], float)),
            "k01": ("point", np.array(fields["k01"], float), {"long_name": "0-1 test K"}),
            "lle": (
                "point",
                np.array(fields["lle"], float),
                {"long_name": "largest Lyapunov exponent", "units": "1/tau"},
            ),
            "criteria_agree": (
                "point",
                np.array(fields["criteria_agree"], dtype=np.int8),
                {"long_name": "1 if the exponent and the 0-1 test agree on chaos"},
            ),
            "error": ("point", np.array(fields["error"], dtype=str)),
            "wall_time": ("point", np.array(fields["wall_time"], float), {"units": "s"}),
        }
        ds = xr.Dataset(data, coords=coords)
        ds.attrs.update(
            {
                k: (json.dumps(v) if isinstance(v, (dict, list, tuple)) else v)
                for k, v in attrs.items()
            }
        )
        ds.attrs["fmu_guids"] = json.dumps(guids)
        ds.attrs["package_versions"] = json.dumps(package_versions())
        ds.attrs["python"] = platform.python_version()
        ds.attrs["created"] = datetime.now(timezone.utc).isoformat(timespec="seconds")
        tmp = self.out.with_name(self.out.name + ".tmp")
        ds.to_netcdf(tmp, engine="netcdf4")
        os.replace(tmp, self.out)
        return self.out


def package_versions() -> dict:
    out = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def _decode_state(state: dict) -> dict:
    """Stored continuation state back to engine form (bytes for FMU states)."""
    return {k: (v.tobytes() if v.dtype == np.uint8 else v) for k, v in state.items()}


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_bytes(data)
    os.replace(tmp, path)
