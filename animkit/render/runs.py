"""Parallel runs: a kernel applied to consecutive index ranges on plain threads.

The pipeline's kernels release the GIL (``nogil=True``), so Python threads run them in
parallel; a numba parallel region (``prange``) would cost seconds of compilation on first use
(its parfor pass, for each specialization).  Each run writes its own slice of preallocated
outputs (its own items, or its own screen tiles), so the result does not depend on the number
of runs or on which thread took which chunk.
"""

from __future__ import annotations

import itertools
from concurrent.futures import ThreadPoolExecutor

import numba

__all__ = ["run_count", "in_parallel", "over_ranges", "over_chunks"]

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


def over_chunks(fn, n, n_runs, chunk=1):
    """Call ``fn(lo, hi)`` on chunks of ``chunk`` consecutive items of [0, n), pulled by
    ``n_runs`` threads as each finishes its last one (dynamic scheduling: a thread the OS parks
    for a while, or an expensive chunk, does not hold the others up)."""
    if n_runs <= 1 or n <= chunk:
        fn(0, n)
        return
    starts = itertools.count(0, chunk)  # next() on it is atomic under the GIL

    def run(_):
        for lo in starts:
            if lo >= n:
                return
            fn(lo, min(n, lo + chunk))

    in_parallel(run, n_runs)
