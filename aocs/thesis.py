"""The thesis' printed numbers the workbench compares itself with, in one place.

Everything here is *reference*, not model: the sample runs of 5.3, the consistency
percentages of App. B.2, the result tables of 5.4 (``aocs/data/thesis_results.csv``),
the alarm-free inertia ranges of 5.4.2 and the RCS figures of 5.2 and App. B.1. The
model's own parameters are in ``aocs/data/study_case.toml``.

>>> from aocs import thesis
>>> thesis.SAMPLE_FAULTS["leakage"].component, thesis.SAMPLE_SEED
(6, 4242)
>>> sorted(thesis.result_tables()["campaign"].unique())
['no_uncertainty', 'uncertainty']
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

import pandas as pd

from aocs.model.faults import Fault

__all__ = [
    "SAMPLE_FAULTS",
    "SAMPLE_SEED",
    "CONSISTENCY_PCT",
    "INDEX_COLUMNS",
    "CAMPAIGNS",
    "result_tables",
    "FALSE_ALARM_RATE_UNCERTAIN",
    "ALARM_FREE_RANGES",
    "RCS_PASS_FRACTION",
    "TORQUE_PER_AXIS_NM",
]

# ------------------------------------------------------------------ sample runs (5.3)

#: The sample runs of the thesis' 5.3 (Figs. 5.7-5.19): one fault of each kind, with the
#: components, magnitudes and fault times printed there; run them with seed 4242.
SAMPLE_FAULTS: dict[str, Fault] = {
    "none": Fault(),
    "leakage": Fault("leakage", component=6, magnitude=0.216, t_f_s=3071.6),
    "loe": Fault("loe", magnitude=0.105, t_f_s=1468.0),
    "stuck_closed": Fault("stuck_closed", component=4, t_f_s=1868.0),
    "stuck_open": Fault("stuck_open", component=3, t_f_s=1460.0),
    "rw_friction": Fault(
        "rw_friction", component=3, coulomb_magnitude=2.95, viscous_magnitude=14.6, t_f_s=2091.0
    ),
    "rw_tachometer": Fault("rw_tachometer", component=1, magnitude=2.743, t_f_s=1447.0),
}

#: Seed of the sample runs.
SAMPLE_SEED = 4242


# ------------------------------------------------------- filter consistency (App. B.2)

#: Thesis' Tables B.2 (true errors) and B.3 (innovations): % of the run inside ±3σ.
#:
#: The text extraction of the thesis lost the subscripts of the variables. Both tables are
#: printed in two columns (spacecraft rates left, wheel quantities right) and the values
#: come out row by row; the labels' order (seven ω then four T in B.2, seven ω in B.3)
#: fits only a left column of the three body rates, read ``ω_x, ω_w1, ω_y, ω_w2, ω_z,
#: ω_w3, ω_w4, T_f1 .. T_f4``. That assignment is a reconstruction; the ranges (99.79-99.94
#: and 99.76-99.93 %) are as printed.
CONSISTENCY_PCT: dict[str, float] = {
    "rate_x": 99.79,
    "rate_y": 99.92,
    "rate_z": 99.83,
    "wheel1_speed": 99.82,
    "wheel2_speed": 99.79,
    "wheel3_speed": 99.91,
    "wheel4_speed": 99.79,
    "wheel1_friction": 99.92,
    "wheel2_friction": 99.94,
    "wheel3_friction": 99.91,
    "wheel4_friction": 99.90,
    "rmu_x": 99.76,
    "rmu_y": 99.93,
    "rmu_z": 99.80,
    "tacho1": 99.77,
    "tacho2": 99.82,
    "tacho3": 99.82,
    "tacho4": 99.83,
}


# ------------------------------------------------------------- result tables (5.4.1)

#: The thesis' indices, in the order of ``thesis_results.csv``.
INDEX_COLUMNS = (
    "detection_pct",
    "detection_time_mean_s",
    "detection_time_std_s",
    "equipment_isolation_pct",
    "fault_isolation_pct",
    "miss_detection_pct",
    "equipment_miss_isolation_pct",
    "fault_miss_isolation_pct",
    "false_alarm_pct",
)
#: Campaign names of ``thesis_results.csv``.
CAMPAIGNS = ("no_uncertainty", "uncertainty")


def result_tables(path: str | Path | None = None) -> pd.DataFrame:
    """The thesis' Tables 5.4 and 5.5 (``thesis_results.csv``).

    Parameters
    ----------
    path : str or Path, optional
        A CSV in the same format; the package-shipped ``aocs/data/thesis_results.csv`` when
        omitted.

    Returns
    -------
    pandas.DataFrame
        One row per (campaign, case): columns ``campaign``, ``case`` and
        :data:`INDEX_COLUMNS` (NaN where the thesis prints N/A).
    """
    if path is None:
        source = resources.files("aocs").joinpath("data/thesis_results.csv")
        with resources.as_file(source) as file:
            frame = pd.read_csv(file)
    else:
        frame = pd.read_csv(Path(path))
    missing = [c for c in ("campaign", "case", *INDEX_COLUMNS) if c not in frame.columns]
    if missing:
        raise ValueError(f"thesis reference lacks the column(s) {', '.join(missing)}")
    for column in INDEX_COLUMNS:
        frame[column] = frame[column].astype(float)
    return frame


#: Fraction of the thesis' fault-free uncertain runs with a false alarm (Table 5.5).
FALSE_ALARM_RATE_UNCERTAIN = 0.25

# ------------------------------------------------------ uncertainty analysis (5.4.2)

#: The thesis' alarm-free ranges of the principal-inertia errors (5.4.2, Fig. 5.37), as
#: relative errors (fractions of nominal): ``axis -> (low, high)``.
ALARM_FREE_RANGES: dict[str, tuple[float, float]] = {
    "x": (-0.07, 0.07),
    "y": (-0.10, 0.07),
    "z": (-0.07, 0.10),
}


# ------------------------------------------------------------ RCS (5.2, App. B.1.3)

#: App. B.1.3: share of the 10 000 random commands that met the criterion in the thesis.
RCS_PASS_FRACTION = 0.9997
#: Largest pure torques per axis (positive, negative) of the thesis' Fig. 5.4 as the spec
#: (shared/study-case.md) reads them, N m; the reconstructed layout was chosen to match.
TORQUE_PER_AXIS_NM = {"X": (2.28, -2.52), "Y": (2.32, -2.30), "Z": (1.62, -1.90)}
