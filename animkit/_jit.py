"""The two numba decorators of animkit's compiled code: kernels and helpers.

Every compiled function is cached on disk (``cache=True``).  numba also builds two wrappers
for each one: a CPython wrapper (what makes it callable from Python) and a C-callable one
(for first-class function use, which animkit never makes).  Building and optimizing them is
about a tenth of a cold first frame's compilation, so:

- :func:`kernel` is for functions that Python calls (entry points, and helpers that tests
  check on their own): no C wrapper;
- :func:`helper` is for functions that only compiled code calls: no wrapper at all.  Calling
  a helper from Python crashes the interpreter (there is nothing to call), so
  ``tests/test_jit.py`` checks that no helper is named outside compiled code.

Both take numba's ``njit`` options (``nogil``, ``inline``, ``_nrt``, ...) and may be used bare
(``@helper``) or called (``@helper(nogil=True)``).

:func:`compile_ahead` compiles a kernel in a child process while this one goes on with others:
the shading pass's kernel is half of a cold first frame's compilation and is needed last, so
on two cores the cold first frame takes about half as long.
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
import subprocess
import sys
from pathlib import Path

from numba import njit

__all__ = ["kernel", "helper", "compile_ahead", "await_ahead"]

#: Seconds a process waits for a child of :func:`compile_ahead` before compiling for itself.
AHEAD_TIMEOUT = 600.0
# The child: compile the named dispatcher for the pickled signature on stdin (numba writes the
# result to its on-disk cache, where the parent loads it from).
_CHILD = ("import importlib, pickle, sys; "
          "getattr(importlib.import_module(sys.argv[1]), sys.argv[2]).compile(pickle.loads(sys.stdin.buffer.read()))")
_ROOT = Path(__file__).resolve().parent.parent  # the folder animkit is imported from
_ahead: dict = {}  # dispatcher -> its child (compile_ahead) until await_ahead


def _decorator(fn, options):
    if fn is not None:
        return njit(cache=True, **options)(fn)
    return njit(cache=True, **options)


def kernel(fn=None, **options):
    """``numba.njit(cache=True, **options)`` without the C-callable wrapper."""
    return _decorator(fn, dict(options, no_cfunc_wrapper=True))


def helper(fn=None, **options):
    """``numba.njit(cache=True, **options)`` with no wrapper: callable from compiled code only."""
    return _decorator(fn, dict(options, no_cfunc_wrapper=True, no_cpython_wrapper=True))


def _on_disk(dispatcher, signature) -> bool:
    """Whether numba's cache holds ``dispatcher`` compiled for ``signature`` (True when that
    cannot be told: then nothing is compiled ahead, and the call does as it always did)."""
    try:
        # numba's own lookup (Cache.load_overload), without loading: the index of the
        # function's cache, keyed by signature and target
        cache = dispatcher._cache
        return cache._index_key(signature, dispatcher.targetctx.codegen()) in cache._cache_file._load_index()
    except Exception:  # noqa: BLE001 - the cache off (NullCache has neither), or numba's internals moved
        return True


def compile_ahead(dispatcher, make_args) -> None:
    """Start compiling ``dispatcher`` in a child process, for the types of ``make_args()``.

    The child compiles it into numba's on-disk cache; a call of the kernel after
    :func:`await_ahead` loads it from there instead of compiling it.  For a kernel with a long
    first compilation that this process needs only after compiling others of its own.
    Nothing is started when this process has compiled (or loaded) the kernel for any types
    already, when it is cached for these, when numba's cache is off, on one CPU, in a worker
    of a process pool (multiprocessing's, as export and Dask use: the workers compile side by
    side already), or with ``ANIMKIT_COMPILE_AHEAD=0``.

    Parameters
    ----------
    dispatcher : numba.core.registry.CPUDispatcher
        A :func:`kernel` (cached) defined at the top level of an animkit module.
    make_args : callable
        Returns arguments like the ones the kernel will be called with (only their numba types
        count); called only when a child may be needed, so a warm call costs a dictionary test.
    """
    if dispatcher.overloads or dispatcher in _ahead:  # (the test a warm call makes: 0.1 us)
        return
    if (os.environ.get("ANIMKIT_COMPILE_AHEAD", "1") == "0" or (os.cpu_count() or 1) < 2
            or multiprocessing.parent_process() is not None):
        # (a pool's worker: its siblings compile beside it already; a child each oversubscribed
        # the cores: a cold 2-worker export on 2 cores took 37.7 s of CPU instead of 31.0)
        return
    signature = tuple(dispatcher.typeof_pyval(a) for a in make_args())
    if _on_disk(dispatcher, signature):
        return
    # The child imports this animkit: its folder first on the path, and as the working folder
    # (which ``-c`` puts before it: an animkit in this process's working folder is not ours).
    path = os.environ.get("PYTHONPATH")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(_ROOT)] + ([path] if path else [])))
    try:
        child = subprocess.Popen([sys.executable, "-c", _CHILD, dispatcher.py_func.__module__,
                                  dispatcher.py_func.__qualname__], stdin=subprocess.PIPE,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env, cwd=_ROOT)
        with child.stdin:
            child.stdin.write(pickle.dumps(signature))
    except (OSError, pickle.PicklingError):
        return
    _ahead[dispatcher] = child


def await_ahead(dispatcher) -> None:
    """Wait for the child compiling ``dispatcher`` (:func:`compile_ahead`), if there is one.

    After :data:`AHEAD_TIMEOUT` seconds the child is stopped.  Either way the next call of the
    kernel loads it from the cache, or compiles it as usual where the child did not finish.
    """
    child = _ahead.pop(dispatcher, None)
    if child is None:
        return
    try:
        child.wait(timeout=AHEAD_TIMEOUT)
    except subprocess.TimeoutExpired:
        child.kill()
        child.wait()
