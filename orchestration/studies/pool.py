"""Independent study jobs in worker processes (or in this one, for ``workers`` = 1)."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor


def parallel_map(function: Callable, jobs: Iterable, workers: int) -> list:
    """``[function(job) for job in jobs]``, in order, on ``workers`` processes."""
    if workers > 1:
        with ProcessPoolExecutor(workers) as pool:
            return list(pool.map(function, jobs))
    return [function(job) for job in jobs]
