"""Reading a finished sweep's NetCDF file: the one check that a file is one, for every
command that reads results (compare-labels, plot, export)."""

from __future__ import annotations

from pathlib import Path

# what every sweep's NetCDF holds (orchestration/sweeps/store.py writes them)
REQUIRED = ("x", "label", "lle", "k01", "value", "branch")


def open_sweep(path: str | Path):
    """The sweep results at ``path``, loaded (an ``xarray.Dataset``); ValueError, with one
    line that names the file, if it is missing or is not a sweep's NetCDF file."""
    import xarray as xr

    path = Path(path)
    if not path.is_file():
        raise ValueError(f"no such results file: {path}")
    try:
        with xr.open_dataset(path) as ds:
            ds = ds.load()
    except Exception as err:  # noqa: BLE001 - whatever the file is, it is no sweep's NetCDF
        reason = str(err).splitlines()[0] if str(err) else type(err).__name__
        raise ValueError(f"{path} is not a sweep results file (NetCDF): {reason}") from None
    missing = [v for v in REQUIRED if v not in ds.variables]
    if missing or "parameter" not in ds.attrs:
        raise ValueError(f"{path} is not a sweep results file (no {(missing or ['parameter'])[0]})")
    return ds
