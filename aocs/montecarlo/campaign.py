"""Monte Carlo campaigns of the study case (thesis 3.2.1, 5.4).

The thesis evaluates the FDI system with two campaigns of 150 runs for each of the seven
cases (fault free and the six fault kinds): one without uncertainties, one with the
uncertain inertia and misalignments of 3.1.5 (5.4), 2100 runs in all. :func:`run` executes
such a campaign, one task per run, on a local process pool or on any
:class:`concurrent.futures.Executor` (e.g. a ``dask.distributed`` cluster), and keeps every
finished run on disk as soon as it completes, so that an interrupted campaign resumes
where it stopped and a campaign can be extended with more runs.

File layout (``name`` = :func:`campaign_name`, e.g. ``seed2019_nominal``)::

    <out_dir>/<name>/<kind>.parquet            consolidated rows, sorted by run_index
    <out_dir>/<name>/<kind>.parts/<run_id>.json      one row per run finished since
    <out_dir>/<name>/quarantine/                     unreadable files, moved aside

An unreadable (e.g. truncated) file is moved to ``quarantine/`` with a warning, and its
runs are computed again.

A run's sampled fault (:func:`aocs.montecarlo.sampling.sample_runs`) and its seed
(:func:`aocs.montecarlo.sampling.run_seed`) depend only on the campaign seed, the kind and the run
index, so a run's row does not depend on the executor, the worker count, the order of
completion or on how many runs the campaign has.

Examples
--------
>>> from aocs.montecarlo import campaign
>>> df = campaign.run("leakage", n_runs=150, out_dir="results")      # doctest: +SKIP
>>> df = campaign.run("all", n_runs=150, uncertain=True)              # doctest: +SKIP
>>> df = campaign.load("results", seed=2019, uncertain=False)         # doctest: +SKIP
"""

from __future__ import annotations

import concurrent.futures as cf
import ctypes
import ctypes.util
import json
import math
import os
import signal
import sys
import threading
import time
import traceback
import uuid
import warnings
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pyarrow as pa

from aocs._cache import code_fingerprint
from aocs._validate import Options, check_bool, check_int, check_parameters
from aocs.fdi.calibration import Calibration, calibration_fingerprint, default_calibration
from aocs.fdi.designs import DEFAULT_DESIGN, FDI_DESIGNS, fdi_design
from aocs.fdi.isolation import RESIDUAL_GROUPS, RESIDUAL_NAMES
from aocs.fdi.outcome import (
    CROSSING_SCALES,
    crossing_column,
    detector_crossing_column,
    isolation_column,
)
from aocs.model.case import StudyCase, load_case
from aocs.model.faults import FAULT_KINDS
from aocs.montecarlo import sampling
from aocs.simulation import simulate

__all__ = [
    "CAMPAIGN_KINDS",
    "campaign_name",
    "load",
    "run",
    "run_one",
]

#: The accepted ``kind`` values of :func:`run` and :func:`load`.
CAMPAIGN_KINDS = (*FAULT_KINDS, "all")

#: Columns that are nullable booleans whatever rows a file holds (NA: not applicable or
#: a failed run), and columns that are strings.
_BOOLEAN_COLUMNS = frozenset(
    {
        "detectable",
        "alarm_before_t_f",
        "false_alarm",
        "detected",
        "missed",
        "equipment_isolated",
        "fault_type_isolated",
    }
)
_STRING_COLUMNS = frozenset(
    {
        "run_id",
        "kind",
        "seed_entropy",
        "seed_spawn_key",
        "isolated_as",
        "fired",
        "status",
        "error",
        "case_fingerprint",
        "calibration_fingerprint",
        "code_fingerprint",
        "fdi_design",
        "diagnosed_as",
        "diagnosed_kind",
        *(isolation_column(scale) for scale in CROSSING_SCALES),
    }
)

_STATUS_OK = "ok"
_STATUS_FAILED = "failed"


# --------------------------------------------------------------------------- names, paths


def _design_name(fdi: Any) -> str:
    design = fdi_design(fdi)
    if design is None:
        raise ValueError(
            f"fdi must name an FDI design for a campaign (allowed: True, "
            f"{', '.join(FDI_DESIGNS)}), got False"
        )
    return design.name


def campaign_name(seed: int, uncertain: bool, fdi: bool | str = DEFAULT_DESIGN) -> str:
    """Name of a campaign: its directory under ``out_dir``.

    Parameters
    ----------
    seed : int
        The campaign seed.
    uncertain : bool
        Whether the uncertain parameters are drawn (the second campaign of 5.4).
    fdi : bool or str, default "thesis"
        The FDI design (:data:`aocs.fdi.designs.FDI_DESIGNS`); another than the thesis'
        gets its own folder, so the designs' rows never mix.

    Returns
    -------
    str
        ``seed<seed>_nominal`` or ``seed<seed>_uncertain``, with ``_<design>`` for a
        design other than the thesis'.

    Examples
    --------
    >>> campaign_name(2019, False)
    'seed2019_nominal'
    >>> campaign_name(2019, True)
    'seed2019_uncertain'
    >>> campaign_name(2019, True, fdi="robust")
    'seed2019_uncertain_robust'
    """
    _check_seed(seed)
    check_bool("uncertain", uncertain)
    name = _design_name(fdi)
    suffix = "" if name == DEFAULT_DESIGN else f"_{name}"
    return f"seed{int(seed)}_{'uncertain' if uncertain else 'nominal'}{suffix}"


def _result_path(root: Path, kind: str) -> Path:
    return root / f"{kind}.parquet"


def _parts_dir(root: Path, kind: str) -> Path:
    return root / f"{kind}.parts"


# --------------------------------------------------------------------------- validation


# aocs._validate: numpy scalars accepted, bool refused where an int is meant


def _check_seed(seed: Any) -> int:
    return check_int("seed", seed, 0)


def _kinds(kind: Any) -> tuple[str, ...]:
    kind = check_parameters({"kind": kind}, {"kind": Options(CAMPAIGN_KINDS)})["kind"]
    return FAULT_KINDS if kind == "all" else (kind,)


# --------------------------------------------------------------------------- one run


def _plain(value: Any) -> Any:
    """Return a plain Python value: numpy scalars unwrapped, pandas NA as None."""
    if value is None or value is pd.NA:
        return None
    if isinstance(value, np.generic):
        return value.item()
    return value


def run_one(
    kind: str,
    run_index: int,
    campaign_seed: int,
    uncertain: bool,
    row: Mapping[str, Any],
    case: StudyCase | None = None,
    calibration: Calibration | None = None,
    fdi: bool | str = DEFAULT_DESIGN,
) -> dict[str, Any]:
    """Simulate one campaign run and return its result row; never raises for a run error.

    This is the task :func:`run` submits, one per run; it is a top-level function of
    plain, picklable arguments so that any executor can run it.

    Parameters
    ----------
    kind : str
        Fault kind of the run (one of :data:`aocs.FAULT_KINDS`).
    run_index : int
        Index of the run within its kind.
    campaign_seed : int
        The campaign seed; the run seed is ``aocs.montecarlo.sampling.run_seed(campaign_seed, kind,
        run_index)``.
    uncertain : bool
        Draw the uncertain parameters (3.1.5).
    row : Mapping
        The run's sampled parameters, a row of :func:`aocs.montecarlo.sampling.sample_runs`.
    case : StudyCase, optional
        The study case; the shipped one when omitted.
    calibration : Calibration, optional
        The GLR calibration; the case default when omitted.
    fdi : bool or str, default "thesis"
        The FDI design (:data:`aocs.fdi.designs.FDI_DESIGNS`).

    Returns
    -------
    dict
        The sampled parameters, ``uncertain``, ``fdi_design``, the run seed (``seed_entropy``,
        ``seed_spawn_key``), the outcome indices (:func:`aocs.fdi.outcome.run_outcome`), the
        drawn uncertain values, ``glr_max_before_<r>``, ``glr_max_after_<r>`` and
        ``first_cross_s_<r>`` of the 17 residuals, their first crossing times at each
        scale of :data:`aocs.fdi.outcome.CROSSING_SCALES`
        (:func:`aocs.fdi.outcome.crossing_column`), the pointing RMS per axis (arcsec),
        the largest wheel speed and command, ``wall_s``, ``status`` (``"ok"``) and
        ``error`` (``""``). If the run raises: the sampled parameters, the seed,
        ``wall_s``, ``status="failed"`` and ``error`` (exception type and message, then
        the traceback's last frames).

    Examples
    --------
    >>> from aocs.montecarlo.sampling import sample_runs                         # doctest: +SKIP
    >>> case = aocs.load_case()                                       # doctest: +SKIP
    >>> row = sampling.sample_runs("leakage", 1, 2019, case).iloc[0].to_dict() # doctest: +SKIP
    >>> run_one("leakage", 0, 2019, False, row, case)["detected"]     # doctest: +SKIP
    """
    return run_rows(kind, run_index, campaign_seed, uncertain, row, case, calibration, fdi)[0]


def run_rows(
    kind: str,
    run_index: int,
    campaign_seed: int,
    uncertain: bool,
    row: Mapping[str, Any],
    case: StudyCase | None = None,
    calibration: Calibration | None = None,
    fdi: bool | str = DEFAULT_DESIGN,
    extra_calibrations: tuple[Calibration, ...] = (),
) -> list[dict[str, Any]]:
    """:func:`run_one` decided with the calibration and each of ``extra_calibrations``.

    One simulation (``aocs.simulate(..., extra_calibrations=...)``), a row for each
    calibration: each the row :func:`run_one` gives with that calibration, to the bit,
    but for ``wall_s``, which is the one call's wall time in every row. This is the task
    :func:`run` submits for a campaign with ``extra_calibrations``. Never raises for a
    run error: a failed run is a failed row for each calibration.

    Parameters
    ----------
    kind, run_index, campaign_seed, uncertain, row, case, calibration, fdi
        As for :func:`run_one`.
    extra_calibrations : tuple of Calibration, default ()
        Further calibrations of the same design.

    Returns
    -------
    list of dict
        The rows, the calibration's first, then those of ``extra_calibrations`` in order.
    """
    first: dict[str, Any] = {c: _plain(row.get(c)) for c in sampling.COLUMNS}
    first.update(kind=kind, run_index=int(run_index), campaign_seed=int(campaign_seed))
    first["run_id"] = first["run_id"] or f"{kind}-{int(run_index):05d}"
    first["uncertain"] = bool(uncertain)
    first["fdi_design"] = str(fdi if isinstance(fdi, str) else DEFAULT_DESIGN)
    outs = [first] + [dict(first) for _ in extra_calibrations]
    t0 = time.perf_counter()
    try:
        seed = sampling.run_seed(int(campaign_seed), kind, int(run_index))
        for out in outs:
            out["seed_entropy"] = str(seed.entropy)
            out["seed_spawn_key"] = ",".join(str(k) for k in seed.spawn_key)
        fault = sampling.row_fault(row, case)
        decided = simulate(
            fault,
            seed=seed,
            uncertain=bool(uncertain),
            case=case,
            record_every=0,
            calibration=calibration,
            fdi=fdi,
            extra_calibrations=tuple(extra_calibrations),
        )
        for out, result in zip(outs, (decided, *decided.other_calibrations), strict=True):
            _fill_row(out, result)
        wall = time.perf_counter() - t0
        for out in outs:
            out["wall_s"] = wall
            out["status"] = _STATUS_OK
            out["error"] = ""
    except Exception as exc:  # a failed run is a row, never a lost run
        wall = time.perf_counter() - t0
        tb = "".join(traceback.format_exception(exc, limit=-3))
        for out in outs:
            out["wall_s"] = wall
            out["status"] = _STATUS_FAILED
            out["error"] = f"{type(exc).__name__}: {exc}\n{tb}"
    return outs


def _fill_row(out: dict[str, Any], result: Any) -> None:
    """A finished run's figures into its row (:func:`run_one`'s columns)."""
    out.update(result.outcome())
    out.update(result.uncertainty.as_dict())
    fdi = result.fdi
    for prefix, values in (
        ("glr_max_before", fdi.glr_max_before),
        ("glr_max_after", fdi.glr_max_after),
        ("first_cross_s", result.first_cross_s),
    ):
        for name, v in zip(RESIDUAL_NAMES, np.asarray(values, dtype=float), strict=True):
            out[f"{prefix}_{name}"] = float(v)
    # exact re-decision at other thresholds (aocs.fdi.redecide.rethreshold_row)
    for scale, times in zip(CROSSING_SCALES, result.scale_crossings_s, strict=True):
        for name, v in zip(RESIDUAL_NAMES, times, strict=True):
            out[crossing_column(name, scale)] = float(v)
        # ... and exact isolation with every threshold at that scale
        out[isolation_column(scale)] = result.outcome(scale)["isolated_as"]
    # the detectors beside the GLR (issue 15): maxima per statistic, alarm times per
    # group and kept scale (a group alarms when one of its statistics crosses)
    for prefix, values, names in (
        ("cusum_max_before", fdi.cusum_max_before, RESIDUAL_NAMES),
        ("cusum_max_after", fdi.cusum_max_after, RESIDUAL_NAMES),
        ("group_glr_max_before", fdi.group_glr_max_before, tuple(RESIDUAL_GROUPS)),
        ("group_glr_max_after", fdi.group_glr_max_after, tuple(RESIDUAL_GROUPS)),
    ):
        for name, v in zip(names, np.asarray(values, dtype=float), strict=True):
            out[f"{prefix}_{name}"] = float(v)
    for scale, cusum, group_glr in zip(
        CROSSING_SCALES,
        result.cusum_crossings_s,
        result.group_glr_crossings_s,
        strict=True,
    ):
        for j, (group, idx) in enumerate(RESIDUAL_GROUPS.items()):
            # the GLR's group alarm is the earliest of its crossing columns above
            times = cusum[list(idx)]
            first = (
                float(np.min(times[np.isfinite(times)])) if np.isfinite(times).any() else np.nan
            )
            out[detector_crossing_column("cusum", group, scale)] = first
            out[detector_crossing_column("group_glr", group, scale)] = float(group_glr[j])
    # which thruster, which kind, how large (issue 14), after a thruster isolation;
    # how large, after a wheel isolation
    diagnosis = result.thruster_diagnosis() if out["isolated_as"] == "thrusters" else None
    wheel = result.wheel_diagnosis() if diagnosis is None else None
    sized = diagnosis if wheel is None else wheel
    out["diagnosed_as"] = None if sized is None else sized.label
    out["diagnosed_kind"] = None if sized is None else sized.kind
    out["diagnosed_thruster"] = (
        np.nan if diagnosis is None or diagnosis.thruster is None else diagnosis.thruster
    )
    out["diagnosed_magnitude"] = np.nan if sized is None else sized.magnitude
    out["diagnosed_magnitude_sigma"] = np.nan if sized is None else sized.magnitude_sigma
    out["diagnosed_viscous"] = np.nan if wheel is None else wheel.viscous
    out["diagnosed_viscous_sigma"] = np.nan if wheel is None else wheel.viscous_sigma
    out["filter_diverged_s"] = result.filter_diverged_s
    for a, v in zip("xyz", result.pointing_rms_arcsec, strict=True):
        out[f"pointing_rms_{a}_arcsec"] = float(v)
    out["max_wheel_speed_rad_s"] = float(result.max_wheel_speed_rad_s)
    out["max_wheel_command_Nm"] = float(result.max_wheel_command_Nm)


# --------------------------------------------------------------------------- storage


def _isnull(value: Any) -> bool:
    return value is None or value is pd.NA or (isinstance(value, float) and math.isnan(value))


def _normalise(df: pd.DataFrame) -> pd.DataFrame:
    """Give the columns stable dtypes whatever mix of ok and failed rows the frame has."""
    df = df.copy()
    for col in df.columns:
        s = df[col]
        if col in ("run_index", "campaign_seed"):
            df[col] = s.astype("int64")
        elif col == "component":
            df[col] = pd.array([None if pd.isna(v) else int(v) for v in s], dtype="Int64")
        elif col == "uncertain":
            df[col] = s.astype(bool)
        elif col in _BOOLEAN_COLUMNS:
            df[col] = pd.array([None if _isnull(v) else bool(v) for v in s], dtype="boolean")
        elif col in _STRING_COLUMNS:
            df[col] = pd.Series(
                [None if _isnull(v) else str(v) for v in s], index=df.index, dtype=object
            )
        elif s.dtype == bool or str(s.dtype) == "boolean":
            df[col] = s.astype("boolean")
        elif pd.api.types.is_integer_dtype(s.dtype):
            # a count: float, as an all-number object column is made below
            df[col] = s.astype("float64")
        elif s.dtype == object:
            vals = [v for v in s if not _isnull(v)]
            if vals and all(isinstance(v, (bool, np.bool_)) for v in vals):
                df[col] = pd.array([None if pd.isna(v) else bool(v) for v in s], dtype="boolean")
            elif vals and all(isinstance(v, str) for v in vals):
                df[col] = pd.Series(
                    [v if isinstance(v, str) else None for v in s], index=df.index, dtype=object
                )
            elif not vals or all(
                isinstance(v, (int, float, np.integer, np.floating))
                and not isinstance(v, (bool, np.bool_))
                for v in vals
            ):
                df[col] = pd.to_numeric(s.where(s.notna(), np.nan), errors="raise").astype(
                    "float64"
                )
        elif str(s.dtype) in ("str", "string"):
            df[col] = s.astype(object).where(s.notna(), None)
    return df


def _concat(frames: list[pd.DataFrame]) -> pd.DataFrame:
    """The frames one below the other, for :func:`_normalise` to give stable dtypes.

    Frames whose shared columns agree in dtype (files this module wrote) are joined as
    they are; otherwise every value goes through ``object`` first, so that no column is
    cast by pandas' concatenation rules before it is normalised (a slow path: a row holds
    some 500 columns).
    """
    dtypes: dict[str, Any] = {}
    for f in frames:
        for col, dtype in f.dtypes.items():
            if dtypes.setdefault(col, dtype) != dtype:
                frames = [g.astype(object).where(g.notna(), None) for g in frames]
                return pd.concat(frames, ignore_index=True)
    return pd.concat(frames, ignore_index=True)


def _reference_columns(frames: list[pd.DataFrame]) -> list[str]:
    """Columns of the first frame holding an ok run (every ok row has every column)."""
    for f in frames:
        if "status" in f.columns and (f["status"] == _STATUS_OK).any():
            return list(f.columns)
    return []


def _order_columns(df: pd.DataFrame, reference: list[str]) -> pd.DataFrame:
    """The sampled columns, the order of an ok row, then anything else (failed rows)."""
    cols = [c for c in sampling.COLUMNS if c in df.columns]
    cols += [c for c in reference if c in df.columns and c not in cols]
    cols += [c for c in df.columns if c not in cols]
    return df[cols]


def _atomic_write(path: Path, write: Callable[[Path], None]) -> None:
    """``write(tmp)`` to a temporary file beside ``path``, then rename it to ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()


def _atomic_parquet(data: pd.DataFrame, path: Path) -> None:
    _atomic_write(path, lambda tmp: data.to_parquet(tmp, index=False))


#: The Python types of the values a :func:`run_one` row holds, which JSON keeps exactly:
#: a float by its shortest repr (NaN, ±inf and -0.0 included), an int of any size, a bool
#: as a bool, None as null.
_JSON_VALUE_TYPES = frozenset({float, str, bool, int, type(None)})


def _write_part(root: Path, row: Mapping[str, Any]) -> None:
    """Store one finished run's row at once, as ``<kind>.parts/<run_id>.json``.

    A JSON object of the row's values, which reads back as the same dict: a part file
    costs about 0.3 ms to write and 0.2 ms to read, against 17 ms and 19 ms as a one-row
    Parquet file of some 500 columns. The campaign's main process writes one per run and
    reads them all at the consolidation, after the last run, while the workers wait: in
    Parquet that was about 10 % of the study's wall time on two cores (environment notes,
    item 201). A row holding a value of another type is stored the pandas way, as
    ``<run_id>.parquet``.
    """
    parts = _parts_dir(root, row["kind"])
    if all(type(value) in _JSON_VALUE_TYPES for value in row.values()):
        text = json.dumps(dict(row), allow_nan=True)
        _atomic_write(parts / f"{row['run_id']}.json", lambda tmp: tmp.write_text(text))
    else:
        _atomic_parquet(pd.DataFrame([dict(row)]), parts / f"{row['run_id']}.parquet")


def _quarantine_dir(root: Path) -> Path:
    return root / "quarantine"


def _quarantine(path: Path, root: Path, exc: BaseException) -> None:
    """Move an unreadable result file to ``<root>/quarantine/`` and warn.

    The file is kept (renamed ``<name>.corrupt-<timestamp>``) for inspection; the runs
    it held are then simply missing, so that :func:`run` computes them again.
    """
    folder = _quarantine_dir(root)
    folder.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime("%Y%m%dT%H%M%S")
    dest = folder / f"{path.name}.corrupt-{stamp}"
    i = 1
    while dest.exists():  # the same file name quarantined twice within a second
        dest = folder / f"{path.name}.corrupt-{stamp}-{i}"
        i += 1
    try:
        os.replace(path, dest)
    except FileNotFoundError:  # another process quarantined it meanwhile
        return
    warnings.warn(
        f"unreadable campaign file {path} ({type(exc).__name__}: {exc}); moved to {dest}. "
        "The runs it held (unless another file holds them) are missing and are computed "
        "again by aocs.montecarlo.campaign.run.",
        RuntimeWarning,
        stacklevel=4,
    )


def _read_result_file(path: Path, root: Path) -> pd.DataFrame | None:
    """Rows of a part or consolidated file; None if it is corrupt (then quarantined)."""
    try:
        return pd.read_parquet(path)
    except (pa.ArrowInvalid, OSError) as exc:
        # pyarrow reports a damaged file as ArrowInvalid (truncated: no footer) or as an
        # OSError without errno (e.g. "Couldn't deserialize thrift"); an OSError with an
        # errno (missing file, permission, I/O) is the system's, not the file's: raise it
        if isinstance(exc, OSError) and exc.errno is not None:
            raise
        _quarantine(path, root, exc)
        return None


def _read_part_row(path: Path, root: Path) -> dict[str, Any] | None:
    """The row of a JSON part file; None if it is corrupt (then quarantined)."""
    try:
        row = json.loads(path.read_bytes())
        if not isinstance(row, dict) or "run_id" not in row:
            raise ValueError("not a campaign row")
    except ValueError as exc:  # JSONDecodeError and UnicodeDecodeError are ValueErrors
        _quarantine(path, root, exc)
        return None
    return row


def _rows_frame(rows: list[dict[str, Any]]) -> pd.DataFrame:
    """The part rows as one frame: the columns of the first ok row first, in its order."""
    columns: dict[str, None] = {}
    for row in sorted(rows, key=lambda r: r.get("status") != _STATUS_OK):
        columns.update(dict.fromkeys(row))
    return pd.DataFrame(rows, columns=list(columns))


def _read_kind(root: Path, kind: str) -> pd.DataFrame | None:
    """Consolidated rows plus parts of one kind (parts win), or None if there are none.

    An unreadable file is quarantined (:func:`_quarantine`) and its runs count as missing.
    """
    frames = []
    path = _result_path(root, kind)
    if path.is_file():
        frames.append(_read_result_file(path, root))
    parts = _parts_dir(root, kind)
    if parts.is_dir():
        rows = [_read_part_row(p, root) for p in sorted(parts.glob("*.json"))]
        rows = [r for r in rows if r is not None]
        if rows:
            frames.append(_rows_frame(rows))
        # a row of other types, or a part of the code before the JSON parts
        frames += [_read_result_file(p, root) for p in sorted(parts.glob("*.parquet"))]
    frames = [f for f in frames if f is not None and len(f)]
    if not frames:
        return None
    reference = _reference_columns(frames)
    df = frames[0] if len(frames) == 1 else _concat(frames)
    df = df.drop_duplicates("run_id", keep="last")
    df = _normalise(df).sort_values("run_index", kind="stable").reset_index(drop=True)
    return _order_columns(df, reference)


def _consolidate(root: Path, kind: str) -> pd.DataFrame | None:
    """Write ``<kind>.parquet`` from the consolidated rows and the parts; remove the parts."""
    df = _read_kind(root, kind)
    parts = _parts_dir(root, kind)
    if df is None:
        return None
    if parts.is_dir():
        _atomic_parquet(df, _result_path(root, kind))
        for p in [*parts.glob("*.json"), *parts.glob("*.parquet")]:
            p.unlink()
        try:
            parts.rmdir()
        except OSError:  # a stray temp file of a killed writer: leave it
            pass
    return df


def _concat_kinds(frames: Iterable[pd.DataFrame | None]) -> pd.DataFrame:
    frames = [f for f in frames if f is not None and len(f)]
    if not frames:
        return pd.DataFrame(columns=list(sampling.COLUMNS))
    if len(frames) == 1:
        return frames[0].reset_index(drop=True)
    reference = _reference_columns(frames)
    df = _normalise(_concat(frames))
    order = {k: i for i, k in enumerate(FAULT_KINDS)}
    df = df.sort_values(
        ["kind", "run_index"], key=lambda s: s.map(order) if s.name == "kind" else s
    )
    return _order_columns(df.reset_index(drop=True), reference)


def load(
    out_dir: str | Path = "results",
    seed: int = 2019,
    uncertain: bool = False,
    kind: str = "all",
    fdi: bool | str = DEFAULT_DESIGN,
) -> pd.DataFrame:
    """Read a finished or partial campaign (consolidated rows and parts).

    Parameters
    ----------
    out_dir : str or Path, default "results"
        The ``out_dir`` the campaign was run with.
    seed : int, default 2019
        The campaign seed.
    uncertain : bool, default False
        Which of the two campaigns of 5.4.
    kind : str, default "all"
        A fault kind or ``"all"``.
    fdi : bool or str, default "thesis"
        The FDI design the campaign was run with (:func:`campaign_name`).

    Returns
    -------
    pandas.DataFrame
        Every stored row of the kind(s), sorted by kind (order of
        :data:`aocs.FAULT_KINDS`) and run_index; failed runs included (``status``).

    Raises
    ------
    ValueError
        For a bad seed, ``uncertain`` or kind.
    FileNotFoundError
        If no row of the kind(s) is stored.

    Examples
    --------
    >>> df = load("results", seed=2019, uncertain=True)               # doctest: +SKIP
    >>> df.groupby("kind")["detected"].mean()                          # doctest: +SKIP
    """
    kinds = _kinds(kind)
    root = Path(out_dir) / campaign_name(seed, uncertain, fdi)
    frames = [_read_kind(root, k) for k in kinds]
    if all(f is None for f in frames):
        raise FileNotFoundError(f"no campaign rows of kind {kind!r} under {root}")
    return _concat_kinds(frames)


# --------------------------------------------------------------------------- campaign


def _check_consistent(
    df: pd.DataFrame | None,
    case_fp: str,
    cal_fp: str,
    code_fp: str,
    where: Path,
    design: str = DEFAULT_DESIGN,
) -> None:
    """Refuse to add runs to stored rows made with another case, calibration or code."""
    if df is None or not len(df):
        return
    fresh = (
        "start afresh with another out_dir, or move the folder away (the campaign name "
        "encodes only the seed and uncertain)"
    )
    if "code_fingerprint" not in df.columns:
        raise ValueError(
            f"{where} holds runs made before rows carried a code fingerprint, so by code that "
            f"may differ from the installed one (code fingerprint {code_fp}); "
            f"resuming would mix their rows with this code's: {fresh}"
        )
    for col, fp, what in (
        ("fdi_design", design, "FDI design"),
        ("case_fingerprint", case_fp, "study case"),
        ("calibration_fingerprint", cal_fp, "calibration"),
        ("code_fingerprint", code_fp, "code"),
    ):
        if col in df.columns:
            other = set(df[col].dropna()) - {fp}
            if other:
                raise ValueError(
                    f"{where} holds runs made with another {what} ({col} "
                    f"{', '.join(sorted(map(str, other)))}, installed {fp}); resuming would "
                    f"mix their rows with this {what}'s: {fresh}"
                )


def run(
    kind: str = "all",
    n_runs: int = 150,
    uncertain: bool = False,
    seed: int = 2019,
    *,
    case: StudyCase | None = None,
    calibration: Calibration | None = None,
    executor: cf.Executor | None = None,
    scheduler: str | None = None,
    workers: int | None = None,
    out_dir: str | Path = "results",
    progress: bool = True,
    retry_failed: bool = False,
    fdi: bool | str = DEFAULT_DESIGN,
    extra_calibrations: Iterable[tuple[str | os.PathLike, Calibration]] = (),
) -> pd.DataFrame:
    """Run (or resume, or extend) a Monte Carlo campaign (3.2.1, 5.4).

    Each run samples its fault (:func:`aocs.montecarlo.sampling.sample_runs`), gets its own seed
    (:func:`aocs.montecarlo.sampling.run_seed`) and simulates the 9000-s scenario without traces
    (:func:`run_one`). Every finished run is written at once to
    ``<out_dir>/<name>/<kind>.parts/<run_id>.json`` (:func:`_write_part`); at the end the parts are
    consolidated into ``<out_dir>/<name>/<kind>.parquet`` and removed. A rerun of the same
    campaign computes only the run ids not stored yet (``n_runs`` may grow), so an
    interrupted campaign (KeyboardInterrupt, killed process) loses no finished run.

    Parameters
    ----------
    kind : str, default "all"
        One of :data:`aocs.FAULT_KINDS`, or ``"all"`` for the seven cases.
    n_runs : int, default 150
        Runs per case (run indices ``0 .. n_runs-1``); the thesis uses 150.
    uncertain : bool, default False
        Draw the uncertain inertia and misalignments (3.1.5): the second campaign.
    seed : int, default 2019
        Campaign seed (non-negative).
    case : StudyCase, optional
        The study case; the shipped one when omitted.
    calibration : Calibration, optional
        GLR calibration; the case default (:func:`aocs.fdi.calibration.default_calibration`)
        when omitted.
    executor : concurrent.futures.Executor, optional
        Used as given, e.g. ``dask.distributed.Client(...).get_executor()``; not shut down.
    scheduler : str, optional
        Address of a ``dask.distributed`` scheduler: a client is created, its executor
        used and the client closed at the end. Exclusive with ``executor``.
    workers : int, optional
        Processes of the local pool (default: all cores). ``workers=1`` runs in the
        calling process, without a pool.
    out_dir : str or Path, default "results"
        Root directory of the campaign files.
    progress : bool, default True
        Show progress: a ``tqdm`` bar (the notebook widget in Jupyter, in a terminal
        a text bar) and plain lines such as ``campaign runs: 37/150 (24 %), 41 s
        elapsed, ~2 min left`` at the start, at most every 10 s and at the end, on the
        process' stderr: in Jupyter the kernel's own stderr, which is the terminal of
        ``papermill`` (also without ``--log-output``) or of ``jupyter lab``, not the cell.
    retry_failed : bool, default False
        Recompute stored runs whose ``status`` is ``"failed"``.
    fdi : bool or str, default "thesis"
        The FDI design (:data:`aocs.fdi.designs.FDI_DESIGNS`; ``True`` is the thesis').
        Each design's rows go to their own folder (:func:`campaign_name`), and carry
        ``fdi_design``; the default calibration is the design's.
    extra_calibrations : iterable of (path, Calibration), default ()
        The same runs decided with other calibrations of the design, each stored as the
        campaign ``run(..., calibration=c, out_dir=path)`` would make, to the bit but for
        ``wall_s``: the detectors only observe, so one simulation serves them all
        (:func:`run_rows`; a second calibration costs a few per cent of a run, not a run).
        A run is simulated when one of the campaigns lacks it; each campaign's folder
        must differ from the others'.

    Returns
    -------
    pandas.DataFrame
        The rows of runs ``0 .. n_runs-1`` of the requested case(s), sorted by kind
        (order of :data:`aocs.FAULT_KINDS`) and run_index. Columns: see :func:`run_one`,
        plus ``case_fingerprint``, ``calibration_fingerprint`` and ``code_fingerprint``
        (:func:`aocs._cache.code_fingerprint`: the code that made the row). Rows of more runs
        stored earlier stay in the files (:func:`load`).

    Raises
    ------
    ValueError
        Before any computation, for a bad argument, or if ``out_dir`` already holds this
        campaign made with another case, calibration or code (or by code that did not
        record its fingerprint): a campaign never mixes rows of different code.
    RuntimeError
        If the executor breaks (e.g. a worker process dies); the finished runs are kept.

    Examples
    --------
    >>> from aocs.montecarlo import campaign
    >>> df = campaign.run("all", n_runs=150, seed=2019)                 # doctest: +SKIP
    >>> df = campaign.run("all", n_runs=385, seed=2019)   # 235 more each  # doctest: +SKIP
    >>> df.groupby("kind")[["detected", "false_alarm"]].mean()          # doctest: +SKIP
    """
    kinds = _kinds(kind)
    design = _design_name(fdi)
    check_int("n_runs", n_runs, 1)
    check_bool("uncertain", uncertain)
    _check_seed(seed)
    check_bool("progress", progress)
    check_bool("retry_failed", retry_failed)
    if case is not None and not isinstance(case, StudyCase):
        raise ValueError("case must be an aocs.StudyCase or None")
    if calibration is not None and not isinstance(calibration, Calibration):
        raise ValueError("calibration must be an aocs.fdi.calibration.Calibration or None")
    if executor is not None and not isinstance(executor, cf.Executor):
        raise ValueError("executor must be a concurrent.futures.Executor or None")
    if scheduler is not None and (not isinstance(scheduler, str) or not scheduler.strip()):
        raise ValueError(f"scheduler must be a dask scheduler address string, got {scheduler!r}")
    if executor is not None and scheduler is not None:
        raise ValueError("give either executor or scheduler, not both")
    if workers is not None:
        check_int("workers", workers, 1)
    if not isinstance(out_dir, (str, os.PathLike)):
        raise ValueError(f"out_dir must be a path, got {out_dir!r}")
    extras = list(extra_calibrations)
    for extra in extras:
        if not (
            isinstance(extra, tuple)
            and len(extra) == 2
            and isinstance(extra[0], (str, os.PathLike))
            and isinstance(extra[1], Calibration)
        ):
            raise ValueError(
                "extra_calibrations must hold (out_dir, aocs.fdi.calibration.Calibration) "
                f"pairs, got {extra!r}"
            )

    n_runs = int(n_runs)
    seed = int(seed)
    workers = None if workers is None else int(workers)  # a numpy integer too
    case = load_case() if case is None else case
    case_fp = case.fingerprint()[:16]
    cal_fp = calibration_fingerprint(
        default_calibration(case, fdi=design) if calibration is None else calibration
    )
    code_fp = code_fingerprint()
    name = campaign_name(seed, uncertain, design)
    root = Path(out_dir) / name
    # the campaign's folder and fingerprint, then each extra calibration's
    targets = [(root, cal_fp)]
    targets += [(Path(folder) / name, calibration_fingerprint(c)) for folder, c in extras]
    folders = [t[0].resolve() for t in targets]
    if len(set(folders)) < len(folders):
        raise ValueError(
            "each of extra_calibrations needs an out_dir of its own, apart from out_dir: "
            f"got the campaign folders {', '.join(map(str, folders))}"
        )

    # what is stored, and what is left to do: a run any of the campaigns lacks
    todo: list[tuple[str, dict[str, Any]]] = []
    for k in kinds:
        done: set[str] | None = None
        for where, fp in targets:
            stored = _read_kind(where, k)
            _check_consistent(stored, case_fp, fp, code_fp, where, design)
            have: set[str] = set()
            if stored is not None:
                keep = stored if not retry_failed else stored[stored["status"] != _STATUS_FAILED]
                have = set(keep["run_id"])
            done = have if done is None else done & have
        sampled = sampling.sample_runs(k, n_runs, seed, case)
        for rec in sampled.to_dict("records"):
            if rec["run_id"] not in done:
                todo.append((k, {c: _plain(v) for c, v in rec.items()}))

    def finish(rows: list[dict[str, Any]]) -> None:
        for row, (where, fp) in zip(rows, targets, strict=True):
            row["case_fingerprint"] = case_fp
            row["calibration_fingerprint"] = fp
            row["code_fingerprint"] = code_fp
            _write_part(where, row)

    if todo:
        for where, _ in targets:
            where.mkdir(parents=True, exist_ok=True)
        _execute(
            todo,
            seed,
            uncertain,
            case,
            calibration,
            executor,
            scheduler,
            workers,
            progress,
            finish,
            design,
            tuple(c for _, c in extras),
        )

    for where, _ in targets[1:]:
        for k in kinds:
            _consolidate(where, k)
    frames = []
    for k in kinds:
        df = _consolidate(root, k)
        if df is not None:
            df = df[df["run_index"] < n_runs].reset_index(drop=True)
        frames.append(df)
    return _concat_kinds(frames)


def _failed_row(
    kind: str, row: Mapping[str, Any], uncertain: bool, exc: BaseException
) -> dict[str, Any]:
    out = {c: row.get(c) for c in sampling.COLUMNS}
    out.update(uncertain=bool(uncertain), wall_s=math.nan, status=_STATUS_FAILED)
    out["error"] = f"{type(exc).__name__}: {exc}"
    return out


# --------------------------------------------------------------------------- local pool

_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>

#: Seconds between two checks of a pool worker that its parent process is still there.
_PARENT_POLL_S = 1.0


def _set_parent_death_signal() -> None:
    """Ask Linux to send SIGTERM to this process when its parent dies (no-op elsewhere).

    Linux sends it when the parent *thread* that forked the worker ends; the campaign's
    pool is created, used and shut down within one call in one thread (:func:`_execute`).
    """
    if not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6", use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, int(signal.SIGTERM), 0, 0, 0)
    except (OSError, AttributeError):  # no usable libc: the polling thread still works
        pass


def _watch_parent(ppid: int) -> None:
    while True:
        time.sleep(_PARENT_POLL_S)
        if os.getppid() != ppid:  # reparented: the parent has died
            os._exit(1)


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, another user's
        return True
    return True


def _worker_init(parent_pid: int) -> None:
    """Initializer of the local pool's workers: exit when the campaign process dies.

    A worker of a killed (SIGKILL) parent would otherwise wait for tasks forever (about
    300 MB each). Linux sends it SIGTERM when its parent dies (``PR_SET_PDEATHSIG``); as a
    portable fallback, a daemon thread exits the process once ``os.getppid()`` changes.

    Parameters
    ----------
    parent_pid : int
        Process id of the campaign process that created the pool.
    """
    _set_parent_death_signal()
    ppid = os.getppid()
    # the parent may have died before the death signal was set; under "forkserver" the
    # parent is the fork server (which exits with the campaign process), not parent_pid
    if ppid != parent_pid and not _pid_alive(parent_pid):
        os._exit(1)
    threading.Thread(
        target=_watch_parent, args=(ppid,), name="aocs-parent-watch", daemon=True
    ).start()


def _local_pool(workers: int | None) -> cf.ProcessPoolExecutor:
    """The campaign's own process pool, whose workers exit if this process is killed."""
    return cf.ProcessPoolExecutor(
        max_workers=workers, initializer=_worker_init, initargs=(os.getpid(),)
    )


# --------------------------------------------------------------------------- progress

#: Least number of seconds between two plain-text progress lines (the last is always
#: written).
_PROGRESS_INTERVAL_S = 10.0


def _duration(seconds: float) -> str:
    if seconds < 90:
        return f"{seconds:.0f} s"
    if seconds < 90 * 60:
        return f"{seconds / 60:.0f} min"
    return f"{seconds / 3600:.1f} h"


def _progress_line(
    desc: str, n: int, total: int, elapsed_s: float, left_s: float | None = None
) -> str:
    """One plain progress line.

    E.g. ``campaign runs: 37/150 (24 %), 41 s elapsed, ~2 min left``; the percentage is
    rounded down, so that 100 % means done, and the time left is written when it is known.
    """
    pct = 100 * n // total if total else 100
    line = f"{desc}: {n}/{total} ({pct} %), {_duration(elapsed_s)} elapsed"
    if left_s is not None and 0 < n < total:
        line += f", ~{_duration(left_s)} left"
    return line


class _ProgressLines:
    """Newline-terminated progress lines, throttled.

    Written at the start, at most every ``interval_s`` seconds and at the end, for the
    logs and terminals where a bar redrawn in place does not show (papermill's terminal,
    a redirected ``python -m aocs campaign``). The time left is estimated from the runs
    finished after the first: the first run of each worker also pays for its start and,
    on a fresh install, for numba's compilation (a minute or more), which would make the
    estimate of a long campaign hours too long.
    """

    def __init__(
        self,
        total: int,
        write: Callable[[str], None],
        desc: str = "campaign runs",
        interval_s: float | None = None,
        clock: Callable[[], float] = time.monotonic,
    ):
        self.total, self.write, self.desc, self.clock = total, write, desc, clock
        self.interval_s = _PROGRESS_INTERVAL_S if interval_s is None else interval_s
        self.n = 0
        self.t0 = clock()
        self._last_n: int | None = None
        self._first: tuple[float, int] | None = None  # time and count of the first update
        self._emit(self.t0)

    def _left_s(self, now: float) -> float | None:
        if self._first is None or self.n <= self._first[1]:
            return None
        t_first, n_first = self._first
        return (now - t_first) / (self.n - n_first) * (self.total - self.n)

    def _emit(self, now: float, suffix: str = "") -> None:
        self._last_t, self._last_n = now, self.n
        line = _progress_line(self.desc, self.n, self.total, now - self.t0, self._left_s(now))
        self.write(line + suffix)

    def update(self, n: int = 1) -> None:
        self.n += n
        now = self.clock()
        if self._first is None:
            self._first = (now, self.n)
        if now - self._last_t >= self.interval_s:
            self._emit(now)

    def close(self) -> None:
        if self.n != self._last_n:
            self._emit(self.clock(), "" if self.n >= self.total else ", stopped")


def _in_kernel(stream: Any) -> bool:
    return type(stream).__module__.startswith("ipykernel.")


def _kernel_terminal_writer() -> Callable[[str], None] | None:
    """A writer to the Jupyter kernel process' own stderr, which is not the cell's output.

    ipykernel (>= 6, Linux and macOS) redirects file descriptor 2 into a pipe whose data
    it shows in the cell as well as on the real stderr, so ``sys.__stderr__`` lands in
    the cell too; ``sys.stderr.fileno()`` is its copy of the real stderr: papermill's
    terminal, or the terminal of ``jupyter lab``. Without that redirection
    ``sys.__stderr__`` is the real stderr.
    """
    for stream in (sys.stderr, sys.__stderr__):
        try:
            fd = stream.fileno()
        except (AttributeError, OSError, ValueError):  # io.UnsupportedOperation
            continue

        def write(line: str, fd: int = fd) -> None:
            try:
                os.write(fd, (line + "\n").encode(errors="replace"))
            except OSError:  # the terminal has gone: progress is not worth a failure
                pass

        return write
    return None


def _progress(total: int, progress: bool) -> tuple[Any, _ProgressLines | None]:
    """The progress bar and the plain progress lines of a campaign of ``total`` runs.

    In a Jupyter kernel: the tqdm notebook widget in the cell, and plain lines to the
    kernel process' stderr (the terminal of papermill or of ``jupyter lab``), which keeps
    the cell to one bar. Elsewhere: a tqdm bar if stderr is a terminal, and the plain
    lines on stderr (above the bar), so that a log shows them when stderr is redirected.
    """
    from tqdm.auto import tqdm

    kernel = _in_kernel(sys.stderr)
    tty = not kernel and bool(getattr(sys.stderr, "isatty", lambda: False)())
    bar = tqdm(
        total=total,
        disable=not progress or not (kernel or tty),
        desc="campaign runs",
        unit="run",
    )
    if not progress or sys.stderr is None:  # None: no console (pythonw)
        return bar, None
    if kernel:
        write = _kernel_terminal_writer()
    elif tty:

        def write(line: str) -> None:
            tqdm.write(line, file=sys.stderr)

    else:

        def write(line: str) -> None:
            sys.stderr.write(line + "\n")
            sys.stderr.flush()

    return bar, None if write is None else _ProgressLines(total, write)


def _execute(
    todo: list[tuple[str, dict[str, Any]]],
    seed: int,
    uncertain: bool,
    case: StudyCase,
    calibration: Calibration | None,
    executor: cf.Executor | None,
    scheduler: str | None,
    workers: int | None,
    progress: bool,
    finish,
    design: str = DEFAULT_DESIGN,
    extra_calibrations: tuple[Calibration, ...] = (),
) -> None:
    """Run the tasks, calling ``finish(rows)`` for each as soon as it completes.

    ``rows`` holds the run's row of each calibration: the calibration's, then those of
    ``extra_calibrations``.
    """
    bar, lines = _progress(len(todo), progress)
    # one row a run, or one of each calibration
    task = run_rows if extra_calibrations else run_one
    n_rows = 1 + len(extra_calibrations)

    def done(result: dict[str, Any] | list[dict[str, Any]]) -> None:
        finish(result if isinstance(result, list) else [result])
        bar.update()
        if lines is not None:
            lines.update()

    args = [
        (k, int(r["run_index"]), seed, bool(uncertain), r, case, calibration, design)
        + ((extra_calibrations,) if extra_calibrations else ())
        for k, r in todo
    ]
    try:
        if executor is None and scheduler is None and workers == 1:
            for a in args:  # in the calling process (debugging, monkeypatching)
                done(task(*a))
            return
        own = None
        client = None
        if executor is not None:
            pool = executor
        elif scheduler is not None:
            try:
                from dask.distributed import Client
            except ImportError as exc:  # pragma: no cover - depends on the environment
                raise ImportError(
                    "scheduler= needs dask.distributed: pip install 'dask[distributed]'"
                ) from exc
            client = Client(scheduler)
            pool = client.get_executor()
        else:
            own = pool = _local_pool(workers)
        futures: dict[cf.Future, tuple] = {}
        try:
            for a in args:
                futures[pool.submit(task, *a)] = a
            broken: BaseException | None = None
            for fut in cf.as_completed(futures):
                a = futures.pop(fut)
                try:
                    row = fut.result()
                except cf.BrokenExecutor as exc:
                    broken = exc
                    continue
                except Exception as exc:  # the task itself failed (e.g. pickling, killed)
                    row = [_failed_row(a[0], a[4], uncertain, exc) for _ in range(n_rows)]
                done(row)
            if broken is not None:
                raise RuntimeError(
                    f"the executor broke ({type(broken).__name__}: {broken}); the finished "
                    "runs are stored, run the campaign again to compute the others"
                ) from broken
        finally:
            for fut in futures:
                fut.cancel()
            if own is not None:
                own.shutdown(wait=True, cancel_futures=True)
                # an interrupt: keep the runs that were running and have finished since
                for fut in futures:
                    if fut.done() and not fut.cancelled() and fut.exception() is None:
                        done(fut.result())
            if client is not None:
                client.close()
    finally:
        bar.close()
        if lines is not None:
            lines.close()


#: The reference study: the thesis' seed-2019, 150-runs-per-case study, whose rows are
#: shipped (:mod:`aocs.montecarlo.reference_study`) and whose summaries are committed.
