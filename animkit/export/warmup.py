"""Whether the first frame will wait for numba to compile animkit's kernels.

animkit's kernels are compiled by numba on their first call and cached on disk (``cache=True``),
which makes the first run after an install or an edit of a kernel file silent for many seconds.
:func:`kernels_cold` tells in a few milliseconds, without importing numba or naming any kernel,
whether that is about to happen, so that commands can say so (:data:`NOTICE`) instead of
sitting silent.

numba writes one index file (``<module>.<function>-<line>.py311.nbi``) per cached function,
beside the module in ``__pycache__``, or under ``NUMBA_CACHE_DIR`` when that is set, and
treats it as stale once the module's source is newer.  A module with a cached kernel (one not
inlined into its callers) is cold when it has no index at least as new as its source.  A module with
several kernels counts as warm once one of them is cached (a kernel used only by rarer
options compiles on its first use); editing the module makes all of them stale at once.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

__all__ = ["NOTICE", "kernels_cold"]

#: What a command prints before a cold first frame.
NOTICE = "compiling the rasterizer (first run only) ..."

_PACKAGE = Path(__file__).resolve().parent.parent
# The arguments of every numba decorator (njit, jit, numba.njit, ...) in a module's source.
_DECORATOR = re.compile(r"@[\w.]*jit\(([^)]*)\)")


def _cache_dir(module: Path) -> Path:
    custom = os.environ.get("NUMBA_CACHE_DIR")
    if custom:
        # numba mirrors the module's absolute folder under NUMBA_CACHE_DIR.
        return Path(custom) / module.parent.relative_to(module.parent.anchor)
    return module.parent / "__pycache__"


def _cold(module: Path) -> bool:
    try:
        # Functions inlined into their callers (inline="always") are never cached on their own.
        cached = [args for args in _DECORATOR.findall(module.read_text(encoding="utf-8"))
                  if re.search(r"\bcache\s*=\s*True", args) and "always" not in args]
        if not cached:
            return False
        source_time = module.stat().st_mtime
        folder = _cache_dir(module)
        return not any(index.stat().st_mtime >= source_time for index in folder.glob(f"{module.stem}.*.nbi"))
    except OSError:
        return False  # unreadable: say nothing rather than something wrong


def kernels_cold() -> bool:
    """True when some animkit module with cached numba kernels has none cached yet.

    Returns
    -------
    bool
        Reads the sources and lists the cache folders; never imports numba.
    """
    return any(_cold(module) for module in sorted(_PACKAGE.rglob("*.py")))
