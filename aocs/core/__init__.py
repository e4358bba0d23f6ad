"""Small numba-jitted kernels on plain floats and arrays, each citing its thesis equation.

No pandas and no classes with behaviour here: the friendly API in :mod:`aocs` sits above.

Compiled kernels are cached on disk. numba invalidates a cached function only when its
own source file changes, not when a function it calls (in another file) does, so the
cache lives in a folder named after a hash of all the kernel sources
(:func:`aocs._cache.kernel_source_hash`): ``$AOCS_CACHE_DIR/numba/<hash>`` (default
``~/.cache/aocs``), or ``$NUMBA_CACHE_DIR/<hash>`` when that is set. Any change to a kernel
recompiles them all.
"""

import os
from pathlib import Path

import numba

from aocs._cache import cache_root, kernel_source_hash

# must run before the kernel modules are imported: their @njit(cache=True, ...) reads it
numba.config.CACHE_DIR = str(
    Path(os.environ.get("NUMBA_CACHE_DIR") or cache_root() / "numba") / kernel_source_hash()
)
