"""Rendering frames in parallel: in this process, a local process pool, or a Dask cluster.

A *frame source* is any picklable object with a ``render(t) -> PIL.Image`` method (for example
:class:`animkit.export.FrameJob`).  Frames are rendered independently of each other, in chunks
of consecutive indices, and every result carries its frame index, so the output does not depend
on the number of workers or on the order in which chunks finish: one worker and sixteen write
the same bytes.

On a cold numba cache (:func:`~animkit.export.warmup.kernels_cold`) the first frame is rendered
in this process before the pool starts, so that the workers load the compiled kernels instead
of each compiling all of them.

Workers are started with the ``spawn`` method: forking a process that already runs threads
(numba, tqdm, a Dask client) can deadlock, and spawn behaves the same on every platform.
Spawned workers normally run the parent's ``__main__`` script again; they skip it when the
frame source does not need it (a :class:`~animkit.export.FrameJob` never does), so an export
called from a plain script needs no ``if __name__ == "__main__":`` guard.

Workers ignore Ctrl-C (the terminal sends it to the whole process group): on an interrupt the
parent terminates them at once instead of waiting for their chunks.  They also die with the
parent: on Linux the kernel sends them SIGKILL when it exits (``PR_SET_PDEATHSIG``), elsewhere
a watchdog thread polls the parent's pid, so a parent killed with SIGKILL leaves no workers.
"""

from __future__ import annotations

import ctypes
import math
import os
import pickle
import signal
import sys
import threading
import time
import types
import warnings
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from contextlib import contextmanager
from multiprocessing import get_context
from typing import Iterable, Iterator, Sequence

import numpy as np

from ..errors import AnimkitWarning, ExportError
from . import png
from .warmup import kernels_cold

__all__ = ["KINDS", "check_workers", "render_chunk", "render_frames"]

#: What a worker sends back per frame: ``"png"`` encoded PNG bytes, ``"rgba"`` a
#: ``(height, width, 4)`` uint8 array.
KINDS = ("png", "rgba")

# Enough chunks per worker to balance uneven frames, few enough to keep the overhead small.
_CHUNKS_PER_WORKER = 4
_MAX_CHUNK = 16
# prctl option number from <linux/prctl.h>.
_PR_SET_PDEATHSIG = 1
# How often a worker without PR_SET_PDEATHSIG checks that its parent is alive (seconds).
_PARENT_POLL = 0.5
# Seconds a terminated worker gets to exit before the parent moves on.
_STOP_WAIT = 0.5
# Seconds to reach a Dask scheduler before giving up (distributed's own default is 30).
DASK_CONNECT_TIMEOUT = 3.0


def check_workers(workers) -> int:
    """Return the worker count: ``None`` means :func:`os.cpu_count`; otherwise an int >= 1."""
    if workers is None:
        return os.cpu_count() or 1
    if isinstance(workers, bool) or not isinstance(workers, (int, np.integer)) or workers < 1:
        raise ExportError(f"workers must be a whole number >= 1, got {workers!r}")
    return int(workers)


def _encode(image, kind: str):
    if kind == "png":
        return png.encode(np.asarray(image if image.mode in ("RGB", "RGBA") else image.convert("RGBA")))
    return np.asarray(image.convert("RGBA"), dtype=np.uint8)


def render_chunk(source, items: Sequence[tuple[int, float]], kind: str) -> list[tuple[int, object]]:
    """Render ``(index, t)`` pairs with ``source`` and return ``(index, payload)`` pairs.

    Top-level so that process pools and Dask workers can import it by name.

    Parameters
    ----------
    source : frame source
        Object with ``render(t) -> PIL.Image``.
    items : sequence of (int, float)
        Frame indices and times in seconds.
    kind : {"png", "rgba"}
        Payload: PNG bytes or a ``(height, width, 4)`` uint8 array.
    """
    return [(index, _encode(source.render(t), kind)) for index, t in items]


def _chunks(items: list[tuple[int, float]], slots: int) -> list[list[tuple[int, float]]]:
    size = max(1, min(_MAX_CHUNK, math.ceil(len(items) / (slots * _CHUNKS_PER_WORKER))))
    return [items[i : i + size] for i in range(0, len(items), size)]


def render_frames(
    source,
    times: Sequence[float],
    indices: Iterable[int],
    *,
    kind: str = "png",
    workers: int | None = None,
    dask=None,
) -> Iterator[tuple[int, object]]:
    """Render the frames ``indices`` of ``times`` and yield ``(index, payload)`` as they finish.

    Parameters
    ----------
    source : frame source
        Picklable object with ``render(t) -> PIL.Image``.
    times : sequence of float, shape (n,)
        Frame times in seconds.
    indices : iterable of int
        Which frames to render.
    kind : {"png", "rgba"}
        Payload per frame, see :data:`KINDS`.
    workers : int, optional
        Local processes; ``None`` is :func:`os.cpu_count`, 1 renders in this process.
    dask : str or distributed.Client, optional
        Scheduler address (``"tcp://host:8786"``) or a client; chunks are then submitted to
        that cluster instead of a local pool.

    Yields
    ------
    (int, bytes or ndarray)
        Completion order, not index order.

    Raises
    ------
    ExportError
        Bad ``workers``, ``distributed`` missing, or a worker process that died.
    """
    if kind not in KINDS:
        raise ExportError(f"kind must be one of {KINDS}, got {kind!r}")
    workers = check_workers(workers)
    items = [(int(i), float(times[i])) for i in indices]
    if not items:
        return
    if dask is not None:
        yield from _render_dask(source, items, kind, dask)
    elif workers == 1 or len(items) == 1:
        for item in items:
            yield from render_chunk(source, [item], kind)
    else:
        if kernels_cold():
            # numba's cache is cold: every worker would compile every kernel, side by side.  The
            # first frame here instead (which compiles the shade in a child beside this process,
            # animkit._jit.compile_ahead), then the workers load them from the cache.
            yield from render_chunk(source, items[:1], kind)
            items = items[1:]
        yield from _render_pool(source, items, kind, workers)


def _exit_with_parent(parent_pid: int) -> None:
    """End this worker when the process that started it ends, even by SIGKILL."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)
            armed = libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0) == 0
        except (OSError, AttributeError):
            armed = False
        if armed:
            if os.getppid() != parent_pid:  # the parent died before the signal was armed
                os._exit(1)
            return

    def watch():
        while os.getppid() == parent_pid:
            time.sleep(_PARENT_POLL)
        os._exit(1)

    threading.Thread(target=watch, name="animkit-parent-watch", daemon=True).start()


def _init_worker(parent_pid: int) -> None:
    # The pool already uses every core: numba's tile threads inside each worker would only
    # oversubscribe them.  Runs before the first task imports numba, which reads this once.
    os.environ["NUMBA_NUM_THREADS"] = "1"
    # Ctrl-C reaches every process of the terminal's group; the parent stops the workers.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # The parent loaded the same file and reports its warnings once.
    warnings.simplefilter("ignore", AnimkitWarning)
    _exit_with_parent(parent_pid)


@contextmanager
def _main_script_not_rerun(source):
    """While workers are spawned, hide ``__main__`` from them unless ``source`` refers to it.

    Spawn makes each worker run the parent's main script (as ``__mp_main__``) so that objects
    defined there can be unpickled; a script that calls :func:`export` at top level would then
    export again in every worker.  Workers are started synchronously by ``submit``, so the
    main module is swapped for an empty one only around the submits.
    """
    main = sys.modules.get("__main__")
    try:
        needs_main = b"__main__" in pickle.dumps(source)
    except Exception:  # unpicklable: submit reports it
        needs_main = True
    if main is None or needs_main:
        yield
        return
    sys.modules["__main__"] = types.ModuleType("__main__")
    try:
        yield
    finally:
        sys.modules["__main__"] = main


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    """Terminate the pool's workers now, not after their running chunks.

    ``ProcessPoolExecutor`` has no public way to do it before Python 3.14
    (``terminate_workers``); ``_processes`` is its pid -> Process map.
    """
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for process in processes:
        process.terminate()
    deadline = time.monotonic() + _STOP_WAIT
    for process in processes:
        process.join(max(0.0, deadline - time.monotonic()))
        if process.is_alive():
            process.kill()
    pool.shutdown(wait=True, cancel_futures=True)


def _render_pool(source, items, kind, workers):
    chunks = _chunks(items, workers)
    pool = ProcessPoolExecutor(max_workers=min(workers, len(chunks)), mp_context=get_context("spawn"),
                               initializer=_init_worker, initargs=(os.getpid(),))
    done = False
    try:
        with _main_script_not_rerun(source):
            pending = {pool.submit(render_chunk, source, chunk, kind) for chunk in chunks}
        while pending:
            finished, pending = wait(pending, return_when=FIRST_COMPLETED)
            for future in finished:
                try:
                    results = future.result()
                except BrokenProcessPool as err:
                    raise ExportError("a render worker process died before finishing its frames") from err
                yield from results
        done = True
    finally:
        if done:
            pool.shutdown(wait=True)
        else:
            # An error, Ctrl-C or a closed generator: drop the queued chunks and the running ones.
            _stop_workers(pool)


def _render_dask(source, items, kind, address):
    try:
        import distributed
    except ImportError:
        raise ExportError(
            "rendering on a Dask cluster needs the distributed package: "
            "pip install 'animkit[distributed]'"
        ) from None
    own = not isinstance(address, distributed.Client)
    try:
        client = distributed.Client(address, timeout=DASK_CONNECT_TIMEOUT) if own else address
    except (OSError, TimeoutError) as err:
        raise ExportError(f"cannot connect to the Dask scheduler at {address!r} "
                          f"(no answer within {DASK_CONNECT_TIMEOUT:g} s): {err}") from err
    except Exception as err:  # something answered that is no scheduler (distributed fails in any way)
        raise ExportError(f"cannot connect to the Dask scheduler at {address!r}: the peer there does not "
                          f"speak Dask's protocol ({type(err).__name__})") from err
    try:
        slots = max(1, sum(client.nthreads().values()))
        futures = [
            client.submit(render_chunk, source, chunk, kind, pure=False)
            for chunk in _chunks(items, slots)
        ]
        try:
            for future in distributed.as_completed(futures):
                yield from future.result()
        finally:
            client.cancel(futures)
    finally:
        if own:
            client.close()
