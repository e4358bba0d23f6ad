"""The workbench's on-disk caches and the code fingerprint of its results.

- :func:`cache_root` -- ``$AOCS_CACHE_DIR`` (default ``~/.cache/aocs``): numba's compiled
  kernels (in a folder named after :func:`kernel_source_hash`) and the RCS schedules;
- :func:`per_case` -- the one in-memory cache of objects derived from a study case: each
  declares the case sections it depends on and is kept per fingerprint of those;
- :func:`code_fingerprint` -- what stored results carry to say which code made them: the
  package version and the code tokens of every module a campaign row depends on
  (:data:`RESULT_MODULES`), blind to comments, docstrings and layout, so a reformatted
  or re-documented module keeps its results and any change of code that could change a
  number does not.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import io
import os
import textwrap
import tokenize
from collections import OrderedDict
from collections.abc import Callable, Hashable
from pathlib import Path
from typing import Any, TypeVar

from aocs._version import __version__

__all__ = [
    "PACKAGE_DIR",
    "RESULT_MODULES",
    "cache_root",
    "kernel_source_hash",
    "per_case",
    "code_fingerprint",
]

T = TypeVar("T")

#: The installed package's folder.
PACKAGE_DIR = Path(__file__).resolve().parent

#: The modules (paths below the package) whose code makes a campaign row, the
#: row-making functions of ``montecarlo/campaign.py`` and the kernel call of
#: ``compiled_kernel.py:run_closed_loop`` (compiled ahead of time or jitted: the same
#: code of ``core/``). The recovery's rule (``fdi/reconfiguration.py``, ``recovery.py``)
#: is not here: no row runs it.
RESULT_MODULES = (
    "core/*.py",
    "compiled_kernel.py:run_closed_loop",
    "model/*.py",
    "model/rcs/*.py",
    "fdi/calibration.py",
    "fdi/designs.py",
    "fdi/estimator.py",
    "fdi/isolation.py",
    "fdi/outcome.py",
    "fdi/thruster_faults.py",
    "fdi/wheel_faults.py",
    "simulation.py",
    "montecarlo/sampling.py",
    "montecarlo/campaign.py:run_one",
    "montecarlo/campaign.py:run_rows",
    "montecarlo/campaign.py:_fill_row",
)

_SKIP_TOKENS = frozenset(
    {tokenize.COMMENT, tokenize.NL, tokenize.NEWLINE, tokenize.INDENT, tokenize.DEDENT}
)


def cache_root() -> Path:
    """Return the workbench's on-disk cache folder (``$AOCS_CACHE_DIR``, ``~/.cache/aocs``).

    Returns
    -------
    pathlib.Path
    """
    return Path(os.environ.get("AOCS_CACHE_DIR") or Path.home() / ".cache" / "aocs")


def kernel_source_hash() -> str:
    """16 hex digits of the SHA-256 over the bytes of the jitted kernels' sources (``core/``).

    numba invalidates a cached function only when its own file changes, not when a
    function it calls (in another file) does, so the compiled kernels are kept in a
    folder named after this hash: any change to a kernel recompiles them all.

    Returns
    -------
    str
    """
    sources = sorted((PACKAGE_DIR / "core").glob("*.py"))
    return hashlib.sha256(b"".join(p.read_bytes() for p in sources)).hexdigest()[:16]


def per_case(
    sections: tuple[str, ...] | None, maxsize: int = 8
) -> Callable[[Callable[..., T]], Callable[..., T]]:
    """Cache a function of a study case per fingerprint of the case sections it depends on.

    The decorated function takes the case first, then hashable arguments; a call with a
    case whose ``sections`` equal those of a cached call (and the same arguments) returns
    the cached object. The case's fingerprint is computed once per case
    (:meth:`aocs.model.case.StudyCase.fingerprint`). The ``maxsize`` most recently used
    entries are kept.

    Parameters
    ----------
    sections : tuple of str or None
        The case sections the result depends on (every section when None).
    maxsize : int, default 8
        Entries kept, least recently used dropped first.

    Returns
    -------
    callable
        The decorator. The cached function has ``sections`` and ``cache_clear()``.

    Examples
    --------
    >>> @per_case(("wheels",))
    ... def wheel_count(case):
    ...     return len(case.wheels.axes[0])
    >>> wheel_count.sections
    ('wheels',)
    """

    def decorate(fn: Callable[..., T]) -> Callable[..., T]:
        memo: OrderedDict[tuple[str, tuple[Hashable, ...]], T] = OrderedDict()

        @functools.wraps(fn)
        def cached(case: Any, *args: Hashable) -> T:
            key = (case.fingerprint(sections), args)
            if key in memo:
                memo.move_to_end(key)
                return memo[key]
            value = fn(case, *args)
            memo[key] = value
            while len(memo) > maxsize:
                memo.popitem(last=False)
            return value

        cached.sections = sections  # type: ignore[attr-defined]
        cached.cache_clear = memo.clear  # type: ignore[attr-defined]
        return cached

    return decorate


def _code_tokens(source: str) -> str:
    """The code of ``source`` without comments, docstrings and layout, as one string.

    Tokens are joined without separators, which gives the same text for an f-string
    whether the tokenizer splits it (Python ≥ 3.12) or not.
    """
    source = textwrap.dedent(source)
    docstring_lines: set[int] = set()
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.Module | ast.ClassDef | ast.FunctionDef | ast.AsyncFunctionDef):
            first = node.body[0] if node.body else None
            if (
                isinstance(first, ast.Expr)
                and isinstance(first.value, ast.Constant)
                and isinstance(first.value.value, str)
            ):
                docstring_lines.update(range(first.lineno, first.end_lineno + 1))
    parts = [
        tok.string
        for tok in tokenize.generate_tokens(io.StringIO(source).readline)
        if tok.type not in _SKIP_TOKENS and tok.start[0] not in docstring_lines
    ]
    return "".join(parts)


def _function_source(path: Path, name: str) -> str:
    """The source of the top-level function ``name`` of the file ``path``."""
    source = path.read_text()
    for node in ast.parse(source).body:
        if isinstance(node, ast.FunctionDef) and node.name == name:
            return ast.get_source_segment(source, node) or ""
    raise LookupError(f"{path} has no top-level function {name!r}")


@functools.cache
def code_fingerprint() -> str:
    """Fingerprint of the code that makes a campaign row (computed once per process).

    Returns
    -------
    str
        16 hex digits of the SHA-256 over the package version and the code tokens of
        :data:`RESULT_MODULES`, blind to comments, docstrings and formatting.
    """
    h = hashlib.sha256(f"aocs {__version__}\n".encode())
    for entry in RESULT_MODULES:
        pattern, _, function = entry.partition(":")
        for path in sorted(PACKAGE_DIR.glob(pattern)):
            source = _function_source(path, function) if function else path.read_text()
            h.update(path.relative_to(PACKAGE_DIR).as_posix().encode())
            h.update(_code_tokens(source).encode())
    return h.hexdigest()[:16]
