"""Run a sweep on a Dask cluster: every unfinished point, each saved as it finishes."""

import contextlib
import logging
import os
import signal
import sys
import threading
import time
from pathlib import Path

from ..cliutil import ProgressLog
from ..errors import CoSimulationError
from ..output_lock import output_lock
from .config import SweepConfig
from .point import PointResult
from .store import ResultStore
from .travel import check_workers, run_point, ssp_payload

log = logging.getLogger(__name__)
WORKER_TIMEOUT = 60  # s to wait for a first worker of an existing cluster
LOG_EVERY = 30.0  # s between progress lines when stderr is not a terminal (docs/sweep.md)


def connect(scheduler: str | None, workers: int | None):
    """A Dask client: to ``scheduler`` if given, else to a new local cluster."""
    from dask.distributed import Client

    if scheduler:
        try:
            client = Client(scheduler, timeout="10s")
        except (OSError, TimeoutError, ValueError) as err:
            raise CoSimulationError(
                f"cannot reach the Dask scheduler at {scheduler}: {err}".splitlines()[0]
            ) from None
        try:
            client.wait_for_workers(1, timeout=WORKER_TIMEOUT)
        except TimeoutError:
            client.close()
            raise CoSimulationError(
                f"the Dask scheduler at {scheduler} has no worker (waited {WORKER_TIMEOUT} s)"
            ) from None
        return client, None
    if workers is not None and workers < 1:
        raise CoSimulationError(f"workers must be >= 1 (got {workers})")
    cluster = local_cluster(workers or os.cpu_count() or 1)
    return Client(cluster), cluster


def local_cluster(workers: int, threads_per_worker: int = 1):
    """A local Dask cluster of ``workers`` processes, quiet on the network: no dashboard,
    and the scheduler's HTTP server (health, metrics), which distributed starts even without
    one, on a free local port instead of 8787, so that a second sweep or another Dask user
    on the machine gives no "Port 8787 is already in use"."""
    from dask.distributed import LocalCluster

    with _sigint_ignored():  # (inherited: Ctrl-C reaches this process only, see Interrupted)
        return LocalCluster(
            n_workers=workers,
            threads_per_worker=threads_per_worker,
            processes=True,
            dashboard_address=None,
            scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
        )


@contextlib.contextmanager
def _sigint_ignored():
    """SIGINT ignored while the worker processes start, so that they inherit it: Ctrl-C at a
    terminal, sent to the whole process group, then stops the sweep (its process closes
    the cluster) instead of printing each worker's and nanny's traceback."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


class Interrupted(KeyboardInterrupt):
    """Ctrl-C during a sweep; its message says what is kept."""


def check_scheduler_address(address: str) -> None:
    """Refuse a scheduler address of no known scheme (``tcp://host:8786``, ...)."""
    from distributed.comm.addressing import parse_address
    from distributed.comm.registry import get_backend

    try:
        get_backend(parse_address(address)[0])
    except ValueError as err:
        raise CoSimulationError(f"--scheduler {address}: {err}") from None


def run_sweep(
    config: SweepConfig,
    out: Path,
    *,
    scheduler=None,
    workers=None,
    progress=True,
    replace: bool = False,
) -> Path:
    """Compute every unfinished point, save each as it finishes, write the NetCDF file.
    ``replace``: results of a different sweep at ``out`` are deleted, not refused."""
    config.validate()
    if scheduler:  # a malformed address is bad input: refused before anything is written
        check_scheduler_address(scheduler)
    with output_lock(out):  # (one run at a time at ``out``: a second is refused)
        return _run_locked(config, Path(out), scheduler, workers, progress, replace)


def _run_locked(config, out, scheduler, workers, progress, replace) -> Path:
    from dask.distributed import as_completed

    manifest = config.manifest()  # (hashes the SSP and the code: once)
    store = ResultStore(out, manifest, replace)
    branches = config.branches()
    total = sum(len(v) for v in branches.values())
    attrs = {
        **manifest,
        "title": f"PRHTS bifurcation sweep of {config.parameter}",
        "section": "stroboscopic, once per mesh period, at t = "
        + (f"(k + {config.section_phase:g}) T_m" if config.section_phase else "k T_m"),
    }
    # every part is read once: (branch, index) -> the finished point
    finished = {
        (branch, i): store.load(branch, i, v)
        for branch, values in branches.items()
        for i, v in enumerate(values)
    }
    finished = {key: r for key, r in finished.items() if r is not None}
    found = len(finished)
    if found:
        print(f"{out}: {found} of {total} points found in {store.parts}", file=sys.stderr)
    if found == total:  # nothing to compute: no cluster either
        print(f"{out}: every point is computed already, none recomputed", file=sys.stderr)
        return store.assemble(branches, attrs)
    # progress from the first second (the cluster takes seconds to start): a bar at a
    # terminal, a line every LOG_EVERY seconds in a log file
    what = f"{config.parameter} sweep ({config.engine})"
    log_lines = ProgressLog(what, total, found, LOG_EVERY) if progress else None
    if progress:
        where = f"the Dask scheduler at {scheduler}" if scheduler else "a local Dask cluster"
        print(f"{out}: {total - found} points to compute; starting {where}", file=sys.stderr)
    client, cluster = connect(scheduler, workers)
    bar = None
    try:
        if cluster is not None:
            # our own workers: quiet when Ctrl-C cancels their work and the scheduler goes
            # (their heartbeat then fails, logged as an error); a point's failure reaches the
            # client with its future, and a lost worker as WORKER_TIMEOUT's error
            client.run(_quiet_dask, level=logging.CRITICAL)
        check_workers(client)  # (before any point: a worker of other code is refused now)
        # the SSP travels with the work: a worker never reads the client's files
        ssp = None
        if config.engine == "cosim":
            ssp = client.scatter(ssp_payload(config.ssp), broadcast=True)
        if progress and sys.stderr.isatty():
            from tqdm import tqdm

            bar, log_lines = tqdm(total=total, desc=what, unit="pt"), None
        futures = as_completed()
        meta = {}

        def submit(branch, index, start):
            spec = config.spec(branches[branch][index])
            f = client.submit(run_point, spec, start, ssp, pure=False)
            meta[f.key] = (branch, index)
            futures.add(f)

        def advance(branch, index, start):
            """Skip finished points of a chain; submit its next unfinished one.

            The points after it were continued from a state that is about to change
            (it failed, or was lost), so they are computed again too."""
            values = branches[branch]
            while index < len(values):
                done = finished.get((branch, index))
                if done is None:
                    store.discard_after(branch, index)
                    for later in range(index + 1, len(values)):
                        finished.pop((branch, later), None)
                    submit(branch, index, start)
                    return
                if bar:
                    bar.update()
                start = done.final_state
                index += 1

        if config.continuation == "none":
            for index in range(total):
                if ("fresh", index) not in finished:
                    submit("fresh", index, None)
                elif bar:
                    bar.update()
        else:
            for branch in branches:
                advance(branch, 0, None)
        for future in _finished(futures, client, log_lines.tick if log_lines else None):
            branch, index = meta.pop(future.key)
            try:
                # a finished point whose worker left before its result was fetched would
                # wait forever for a worker to recompute it: bounded, then failed (and
                # redone on the next run, as every failed point)
                result = future.result(timeout=WORKER_TIMEOUT)
            except Exception as err:  # noqa: BLE001 - a lost worker fails this point only
                result = PointResult.failed(
                    branches[branch][index],
                    config.record,
                    f"{type(err).__name__}: {err}".splitlines()[0],
                )
            if result.label == "failed":
                log.info("%s = %s failed: %s", config.parameter, result.value, result.error)
            store.save(branch, index, result)
            if log_lines:
                log_lines.done(result.label == "failed")
            if bar:
                bar.update()
                bar.set_postfix_str(f"{config.parameter}={result.value:.5g} {result.label}")
            if config.continuation != "none":
                advance(
                    branch, index + 1, result.final_state or None
                )  # a failed point restarts fresh
    except KeyboardInterrupt:
        # (Dask's warnings and errors about the work in flight, as the cluster closes)
        _quiet_dask(level=logging.CRITICAL)
        kept = len(list(store.parts.glob("*.npz")))
        raise Interrupted(
            f"interrupted: {kept} of {total} points are kept in {store.parts}; re-run the "
            "same command to resume"
        ) from None
    finally:
        if bar:
            bar.close()
        client.close()
        if cluster is not None:
            cluster.close()
    return store.assemble(branches, attrs)


def _quiet_dask(*names: str, level: int = logging.ERROR) -> None:
    """Dask's loggers (``names``: these only) to ``level`` and worse."""
    for name in names or ("distributed", "tornado"):
        logging.getLogger(name).setLevel(level)


def _finished(futures, client, tick=None, poll: float = 0.1, check_every: float = 2.0):
    """The futures of ``futures`` as they finish (``tick()`` called while waiting); if the
    cluster has had no worker for WORKER_TIMEOUT seconds while points are pending, a
    CoSimulationError (the points saved so far stay saved: re-running the same command
    resumes)."""
    idle_since, last_check = None, 0.0
    while not futures.is_empty():
        if tick:
            tick()
        if futures.has_ready():
            yield from futures.next_batch(block=False)
            idle_since = None
            continue
        now = time.monotonic()
        if now - last_check >= check_every:
            last_check = now
            if client.scheduler_info().get("workers"):
                idle_since = None
            elif idle_since is None:
                idle_since = now
                log.warning("no live Dask worker; waiting up to %d s for one", WORKER_TIMEOUT)
            elif now - idle_since > WORKER_TIMEOUT:
                raise CoSimulationError(
                    f"no Dask worker for {WORKER_TIMEOUT} s with {futures.count()} points pending; "
                    "the finished points are saved: re-run the same command to resume"
                )
        time.sleep(poll)


def summary(path: Path) -> tuple[int, int, str]:
    """(failed, total, first error) of a finished sweep's NetCDF file."""
    import xarray as xr

    with xr.open_dataset(path) as ds:
        labels = [str(v) for v in ds["label"].values]
        errors = [str(v) for v in ds["error"].values]
    failed = [e for lab, e in zip(labels, errors, strict=True) if lab in ("failed", "pending")]
    return len(failed), len(labels), failed[0] if failed else ""
