"""The closed-loop kernel compiled ahead of time, when the package is installed (issue 13).

numba compiles :func:`aocs.core.closed_loop.run_closed_loop` at its first call in a
process with an empty cache: 25-40 s on the development machine, the first thing a new
user waits for, and numba's own passes are most of it (environment notes, item 162). So
``pip install`` compiles the same function once more, with ``numba.pycc``, into the
extension module ``aocs._closed_loop_<key>`` (``setup.py`` calls :func:`build`): the
same typed code, the same LLVM, without fast-math, so the same numbers to the bit
(``tests/test_compiled_kernel.py`` runs both).

:func:`run_closed_loop` calls the compiled kernel where it can and the jitted one
otherwise (:func:`status` says which, and why):

- the extension must have been built from the kernel sources of this checkout
  (:func:`aocs._cache.kernel_source_hash`), by the numba version imported and for the
  CPU this process runs on (it is compiled for the build machine's CPU): all three are
  in its name (:func:`extension_name`);
- the call's arguments must have the one signature it was compiled for
  (:data:`PARAMETER_ARRAYS`); a call with other types takes the jitted kernel;
- ``AOCS_KERNEL=jit`` in the environment always takes the jitted kernel (numba's
  allocation counter, for one, sees only the jitted kernel's allocations).

Without a compiler, or with a numba that no longer has ``pycc`` (pending deprecation since
numba 0.57), the install goes on without the extension and every run uses the jitted
kernel.
"""

from __future__ import annotations

import hashlib
import importlib.util
import json
import os
import sysconfig
import typing
from pathlib import Path

import numba
import numpy as np

from aocs._cache import kernel_source_hash
from aocs.core import closed_loop
from aocs.core.closed_loop import (
    SUMMARY_FIELDS,
    TRACE_SHAPES,
    LoopNoise,
    LoopParams,
    LoopSummary,
    LoopTraces,
)

__all__ = [
    "EXTENSION_PREFIX",
    "PARAMETER_ARRAYS",
    "build",
    "extension_name",
    "run_closed_loop",
    "status",
]

#: The start of the extension module's name (:func:`extension_name`), below the package.
EXTENSION_PREFIX = "_closed_loop_"

#: dtype and number of dimensions of every array field of the kernel's parameter and
#: noise tuples (their scalars' types come from the annotations of
#: :mod:`aocs.core.closed_loop`; the summary's and traces' from :data:`SUMMARY_FIELDS`
#: and :data:`TRACE_SHAPES`).
PARAMETER_ARRAYS: dict[str, dict[str, tuple[type, int]]] = {
    "Reference": {
        "schedule": (np.float64, 2),
        "assumed_openings": (np.float64, 2),
        "q_ref": (np.float64, 2),
        "score_mask": (np.bool_, 1),
    },
    "PlantTruth": {
        "x0": (np.float64, 1),
        "inertia": (np.float64, 2),
        "inertia_inv": (np.float64, 2),
        "disturbance": (np.float64, 1),
        "wheel_axes": (np.float64, 2),
        "friction": (np.float64, 1),
        "thrust": (np.float64, 1),
        "thrust_directions": (np.float64, 2),
        "thrust_positions": (np.float64, 2),
        "str_misalignment": (np.float64, 2),
        "rmu_axis": (np.float64, 1),
    },
    "ControlLaw": {
        "ctrl_a": (np.float64, 3),
        "ctrl_b": (np.float64, 2),
        "ctrl_c": (np.float64, 2),
        "ctrl_d": (np.float64, 1),
        "wheel_allocation": (np.float64, 2),
        "compensation_limit": (np.float64, 1),
        "friction": (np.float64, 1),
    },
    "FdiModel": {
        "inertia": (np.float64, 2),
        "inertia_inv": (np.float64, 2),
        "alignment_torque": (np.float64, 3),
        "wheel_axes": (np.float64, 2),
        "disturbance": (np.float64, 1),
        "thrust_torque": (np.float64, 2),
        "friction": (np.float64, 1),
        "q_psd": (np.float64, 2),
        "thruster_error_psd": (np.float64, 3),
        "r_diag": (np.float64, 1),
        "p0_diag": (np.float64, 1),
    },
    "FdiTuning": {
        "mu": (np.float64, 1),
        "sigma": (np.float64, 1),
        "thresholds": (np.float64, 1),
        "baseline": (np.bool_, 1),
        "crossing_scales": (np.float64, 1),
        "cusum_thresholds": (np.float64, 1),
        "group_information": (np.float64, 2),
        "group_starts": (np.int64, 1),
        "group_thresholds": (np.float64, 1),
    },
    "FaultInjection": {},
    "NullMotion": {"vector": (np.float64, 1), "target": (np.float64, 1)},
    "LoopNoise": {
        "thrust": (np.float64, 2),
        "wheel_torque": (np.float64, 2),
        "star_tracker": (np.float64, 3),
        "rate": (np.float64, 2),
        "tachometer": (np.float64, 2),
    },
}

_SCALARS = {"float": 0.0, "int": 0, "bool": False}


def _sample(cls: type) -> tuple:
    """An instance of one of the kernel's named tuples with the types it is compiled for."""
    arrays = PARAMETER_ARRAYS.get(cls.__name__, {})
    hints = typing.get_type_hints(cls, vars(closed_loop))
    fields = {}
    for name in cls._fields:
        hint = hints[name]
        if name in arrays:
            dtype, ndim = arrays[name]
            fields[name] = np.zeros((1,) * ndim, dtype=dtype)
        elif isinstance(hint, type) and issubclass(hint, tuple):
            fields[name] = _sample(hint)
        else:
            fields[name] = _SCALARS[hint.__name__]
    return cls(**fields)


def _samples() -> tuple:
    """Arguments of :func:`aocs.core.closed_loop.run_closed_loop` of its one signature."""
    summary = LoopSummary(
        *(np.zeros((1,) * len(shape), dtype=dtype) for shape, _, dtype in SUMMARY_FIELDS.values())
    )
    traces = LoopTraces(*(np.zeros((1,) * (len(s) + 1)) for s in TRACE_SHAPES.values()))
    return _sample(LoopParams), _sample(LoopNoise), 0, summary, traces


def _signature() -> tuple:
    """The numba types of :func:`_samples`, the kernel's arguments."""
    return tuple(numba.typeof(a) for a in _samples())


def _cpu() -> dict[str, str]:
    """The CPU numba compiles for here: its name and features."""
    from llvmlite import binding

    return {
        "name": binding.get_host_cpu_name(),
        "features": binding.get_host_cpu_features().flatten(),
    }


def _record() -> dict:
    """What a compiled kernel must have been built for to be used in this process.

    The kernel sources, and this module's (its signature, :data:`PARAMETER_ARRAYS`), the
    numba version and the CPU.
    """
    return {
        "kernel_source_hash": kernel_source_hash(),
        "signature_source": hashlib.sha256(Path(__file__).read_bytes()).hexdigest()[:16],
        "numba": numba.__version__,
        "cpu": _cpu(),
    }


def extension_name() -> str:
    """The name of the extension module this process can use: ``_closed_loop_<key>``.

    The key is a hash of the kernel sources, this module's, the numba version and the
    CPU (:func:`_record`), so an extension built for other sources, another numba or
    another CPU has another name and is never loaded.

    Returns
    -------
    str
    """
    key = hashlib.sha256(json.dumps(_record(), sort_keys=True).encode()).hexdigest()[:16]
    return f"{EXTENSION_PREFIX}{key}"


def build(output_dir: str | os.PathLike, name: str | None = None) -> Path:
    """Compile the closed-loop kernel ahead of time into ``output_dir`` (``setup.py``).

    Parameters
    ----------
    output_dir : str or os.PathLike
        Folder of the extension module (the package's folder).
    name : str, optional
        The module's name; by default :func:`extension_name`.

    Returns
    -------
    pathlib.Path
        The extension module written.

    Raises
    ------
    ImportError
        If this numba has no ``numba.pycc``.
    """
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # pycc's pending deprecation: see the module
        from numba.pycc import CC

    out = Path(output_dir)
    out.mkdir(parents=True, exist_ok=True)
    name = extension_name() if name is None else name
    cc = CC(name)
    cc.output_dir = str(out)
    cc.target_cpu = "host"  # as the jitted kernel; the CPU is in the name
    kernel = closed_loop.run_closed_loop
    signature = numba.types.Array(numba.float64, 1, "C")(*_signature())

    @cc.export("run_closed_loop", signature)
    def compiled(p, noise, record_every, summary, tr):  # pragma: no cover - compiled
        return kernel(p, noise, record_every, summary, tr)

    cc.compile()
    return out / (name + _extension_suffix())


def _extension_suffix() -> str:
    return sysconfig.get_config_var("EXT_SUFFIX") or ".so"


def _load(folder: Path | None = None) -> tuple[typing.Callable | None, str]:
    """The compiled kernel and ``"compiled"``, or None and why it is not used.

    ``folder``: where the extension is (the package's folder).

    Raises
    ------
    ValueError
        For an ``AOCS_KERNEL`` other than unset, empty or ``jit``.
    """
    choice = os.environ.get("AOCS_KERNEL", "").strip().lower()
    if choice not in ("", "jit"):
        raise ValueError(
            "AOCS_KERNEL must be unset or empty (the kernel compiled at install where it "
            f"can be used) or 'jit' (always the jitted kernel), got {choice!r}"
        )
    if choice == "jit":
        return None, "jitted: AOCS_KERNEL=jit"
    folder = Path(__file__).resolve().parent if folder is None else folder
    name = extension_name()
    path = folder / (name + _extension_suffix())
    if not path.exists():
        if any(folder.glob(EXTENSION_PREFIX + "*")):
            return None, (
                "jitted: the kernel compiled at install was for other kernel sources, "
                f"another numba than {numba.__version__} or another CPU (reinstall to "
                "compile it again)"
            )
        return None, "jitted: no kernel was compiled at install"
    spec = importlib.util.spec_from_file_location(f"aocs.{name}", path)
    try:
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    except (ImportError, OSError) as exc:
        return None, f"jitted: the compiled kernel does not load ({exc})"
    return module.run_closed_loop, "compiled"


_COMPILED, _STATUS = _load()
_SIGNATURE = _signature() if _COMPILED is not None else None


def status() -> str:
    """Which kernel :func:`run_closed_loop` calls: ``"compiled"``, or ``"jitted: <why>"``.

    Returns
    -------
    str
    """
    return _STATUS


def run_closed_loop(
    p: LoopParams,
    noise: LoopNoise,
    record_every: int,
    summary: LoopSummary,
    tr: LoopTraces,
) -> np.ndarray:
    """:func:`aocs.core.closed_loop.run_closed_loop`, compiled ahead of time where it can be.

    Parameters
    ----------
    p, noise, record_every, summary, tr
        As for :func:`aocs.core.closed_loop.run_closed_loop`.

    Returns
    -------
    x_final : ndarray, shape (11,)
        Truth state at ``t_end``.
    """
    args = (p, noise, record_every, summary, tr)
    if _COMPILED is not None and tuple(numba.typeof(a) for a in args) == _SIGNATURE:
        return _COMPILED(*args)
    return closed_loop.run_closed_loop(*args)
