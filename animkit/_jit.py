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
"""

from __future__ import annotations

from numba import njit

__all__ = ["kernel", "helper"]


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
