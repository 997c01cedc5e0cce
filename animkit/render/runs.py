"""Parallel runs: a kernel applied to consecutive index ranges on plain threads.

The pipeline's per-vertex and per-triangle kernels release the GIL (``nogil=True``), so Python
threads run them in parallel; a numba parallel region would cost seconds of compilation on
first use, for loops this simple.  Each run writes its own slice of preallocated outputs, so
the result does not depend on the number of runs.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

import numba

__all__ = ["run_count", "in_parallel", "over_ranges"]

_pool = None


def run_count(n, min_per_run=65536):
    """How many runs to cut ``n`` items into: one per numba thread, at least ``min_per_run``
    items each (small inputs are not worth waking threads for)."""
    return max(1, min(numba.get_num_threads(), n // min_per_run))


def in_parallel(fn, n_runs):
    """Call ``fn(r)`` for r in range(n_runs), in parallel threads when n_runs > 1."""
    global _pool
    if n_runs == 1:
        fn(0)
        return
    if _pool is None or _pool._max_workers < n_runs:
        _pool = ThreadPoolExecutor(max_workers=n_runs, thread_name_prefix="animkit-run")
    list(_pool.map(fn, range(n_runs)))


def over_ranges(fn, n, n_runs):
    """Call ``fn(lo, hi)`` on ``n_runs`` consecutive ranges covering [0, n), in parallel."""
    step = -(-n // max(n_runs, 1))
    in_parallel(lambda r: fn(r * step, min(n, (r + 1) * step)), n_runs)
