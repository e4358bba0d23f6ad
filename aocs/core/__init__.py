"""Small numba-jitted kernels on plain floats and arrays, each citing its thesis equation.

No pandas and no classes with behaviour here: the friendly API in :mod:`aocs` sits above.

Compiled kernels are cached on disk. numba invalidates a cached function only when its
own source file changes, not when a function it calls (in another file) does, so the
cache lives in a folder named after a hash of all the kernel sources:
``$AOCS_CACHE_DIR/numba/<hash>`` (default ``~/.cache/aocs``), or
``$NUMBA_CACHE_DIR/<hash>`` when that is set. Any change to a kernel recompiles them all.
"""

import hashlib
import os
from pathlib import Path

import numba


def cache_root() -> Path:
    """Return the workbench's on-disk cache folder (``$AOCS_CACHE_DIR``, ``~/.cache/aocs``)."""
    return Path(os.environ.get("AOCS_CACHE_DIR") or Path.home() / ".cache" / "aocs")


def _kernel_cache_dir() -> str:
    sources = sorted(Path(__file__).parent.glob("*.py"))
    digest = hashlib.sha256(b"".join(p.read_bytes() for p in sources)).hexdigest()[:16]
    base = os.environ.get("NUMBA_CACHE_DIR") or cache_root() / "numba"
    return str(Path(base) / digest)


# must run before the kernel modules are imported: their @njit(cache=True) reads it
numba.config.CACHE_DIR = _kernel_cache_dir()
