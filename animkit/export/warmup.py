"""Whether the first frame will wait for numba to compile animkit's kernels.

animkit's kernels are compiled by numba on their first call and cached on disk (``cache=True``),
which makes the first run after an install or an edit of a kernel file silent for many seconds.
:func:`kernels_cold` tells in a few milliseconds, without importing numba or naming any kernel,
whether that is about to happen, so that commands can say so (:data:`NOTICE`) instead of
sitting silent.

numba writes one index file (``<module>.<function>-<line>.py311.nbi``) per cached function,
beside the module in ``__pycache__``, or under ``NUMBA_CACHE_DIR`` when that is set, and
treats it as stale once the module's source is newer.  The cache is cold after a fresh install
(no index at all) and after an edit of a module whose kernels had been cached (all its indexes
older than its source).  A module with several kernels counts as warm once one of them is
cached, and a module never compiled in an otherwise warm install holds kernels of options not
used so far: those compile on first use without a notice rather than announce one every run.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

__all__ = ["NOTICE", "kernels_cold"]

#: What a command prints before a cold first frame.
NOTICE = "compiling the rasterizer (first run only) ..."

_PACKAGE = Path(__file__).resolve().parent.parent
# Every numba decorator in a module's source and its arguments: animkit's own (kernel and
# helper, :mod:`animkit._jit`, always cached) and numba's (njit, jit, numba.njit, ...).
_DECORATOR = re.compile(r"^[ \t]*@(kernel|helper|[\w.]*jit)\b(?:\(([^)]*)\))?", re.M)


def _cache_dir(module: Path) -> Path:
    custom = os.environ.get("NUMBA_CACHE_DIR")
    if custom:
        # numba mirrors the module's absolute folder under NUMBA_CACHE_DIR.
        return Path(custom) / module.parent.relative_to(module.parent.anchor)
    return module.parent / "__pycache__"


def _cache_state(module: Path) -> str | None:
    """``"fresh"``, ``"stale"`` or ``"none"`` (no index yet); None without cached kernels."""
    try:
        # Functions inlined into their callers (inline="always") are never cached on their own.
        cached = [args for name, args in _DECORATOR.findall(module.read_text(encoding="utf-8"))
                  if (name in ("kernel", "helper") or re.search(r"\bcache\s*=\s*True", args)) and "always" not in args]
        if not cached:
            return None
        source_time = module.stat().st_mtime
        times = [index.stat().st_mtime for index in _cache_dir(module).glob(f"{module.stem}.*.nbi")]
    except OSError:
        return None  # unreadable: say nothing rather than something wrong
    if not times:
        return "none"
    return "fresh" if max(times) >= source_time else "stale"


def kernels_cold(package: Path | None = None) -> bool:
    """True when the next render will wait for numba to compile animkit's kernels.

    That is a fresh install (no module has a cached kernel yet) or a module whose kernels
    were cached but whose source changed since.  A module never compiled in a warm install
    holds kernels for options not used so far (they compile on first use, unannounced).

    Parameters
    ----------
    package : Path, optional
        The package folder to look at; animkit's by default.

    Returns
    -------
    bool
        Reads the sources and lists the cache folders; never imports numba.
    """
    root = _PACKAGE if package is None else Path(package)
    states = [state for state in map(_cache_state, sorted(root.rglob("*.py"))) if state is not None]
    return "stale" in states or (bool(states) and all(state == "none" for state in states))
