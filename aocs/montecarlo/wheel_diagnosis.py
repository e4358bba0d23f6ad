"""How large the wheel faults are, over a campaign (issue 14).

Every campaign row isolated to a wheel carries the size the FDI system's own signals give
(:meth:`aocs.simulation.RunResult.wheel_diagnosis`, :mod:`aocs.fdi.wheel_faults`):
``diagnosed_as`` (``wheel<i>``), ``diagnosed_kind``, ``diagnosed_magnitude`` and
``diagnosed_magnitude_sigma`` (the Coulomb factor m̂_c of a friction fault, the scale ψ̂
of a tachometer), ``diagnosed_viscous`` and ``diagnosed_viscous_sigma`` (m̂_v).
:func:`wheel_diagnosis_summary` compares them with the drawn truth per fault kind.

Examples
--------
>>> import pandas as pd
>>> rows = pd.DataFrame({"kind": ["rw_tachometer"] * 2, "component": [2, 3], "status": "ok",
...                      "detected": True, "isolated_as": ["rw2_tachometer", "rw3_tachometer"],
...                      "magnitude": [1.5, 2.0], "diagnosed_magnitude": [1.515, 1.98],
...                      "diagnosed_magnitude_sigma": [0.01, 0.01]})
>>> s = wheel_diagnosis_summary(rows).loc["rw_tachometer"]
>>> float(s["magnitude_rms_pct"]), float(s["coverage_pct"])
(1.0, 50.0)
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import stats

from aocs._validate import Real, check_parameters
from aocs.model.faults import WHEEL_FAULTS
from aocs.montecarlo.thruster_diagnosis import detected_rows, magnitude_accuracy

__all__ = ["wheel_diagnosis_summary"]

#: The drawn magnitude each estimate is compared with, per fault kind.
_TRUTH = {"rw_friction": "coulomb_magnitude", "rw_tachometer": "magnitude"}


def wheel_diagnosis_summary(rows: pd.DataFrame, confidence: float = 0.95) -> pd.DataFrame:
    """How well the wheel faults are sized, per fault kind.

    Parameters
    ----------
    rows : pandas.DataFrame
        Campaign rows.
    confidence : float, default 0.95
        Level of the interval ``m̂ ± z σ̂`` whose coverage is counted.

    Returns
    -------
    pandas.DataFrame
        Index the wheel fault kinds present (name ``kind``); ``n_isolated`` (detected,
        isolated to a wheel fault), ``wheel_pct`` (to the faulty wheel and the right
        kind), and over those: ``n_sized``, ``magnitude_bias_pct``, ``magnitude_rms_pct``,
        ``coverage_pct`` (m_c for friction, ψ for a tachometer), and for friction the
        same of m_v (``viscous_*``).

    Raises
    ------
    ValueError
        For rows without the diagnosis columns, naming them.
    """
    level = check_parameters(
        {"confidence": confidence}, {"confidence": Real(0.0, 1.0, low_open=True, high_open=True)}
    )["confidence"]
    need = ("component", "isolated_as", "diagnosed_magnitude", "diagnosed_magnitude_sigma")
    sel = detected_rows(rows, tuple(WHEEL_FAULTS), need)
    z = float(stats.norm.ppf(0.5 + level / 2.0))
    out = []
    for kind in WHEEL_FAULTS:
        part = sel[sel["kind"].eq(kind)]
        part = part[part["isolated_as"].astype(str).str.startswith("rw")]
        if part.empty:
            continue
        suffix = kind.removeprefix("rw_")
        truth_label = [f"rw{int(c)}_{suffix}" for c in part["component"]]
        right = part["isolated_as"].to_numpy(dtype=object) == np.array(truth_label, dtype=object)
        sized = part[right & part["diagnosed_magnitude"].notna()]
        entry = {
            "kind": kind,
            "n_isolated": len(part),
            "wheel_pct": 100.0 * float(right.mean()),
            "n_sized": len(sized),
            **magnitude_accuracy(
                sized[_TRUTH[kind]].to_numpy(dtype=float),
                sized["diagnosed_magnitude"].to_numpy(dtype=float),
                sized["diagnosed_magnitude_sigma"].to_numpy(dtype=float),
                z,
            ),
        }
        if kind == "rw_friction" and "diagnosed_viscous" in sized.columns:
            entry.update(
                magnitude_accuracy(
                    sized["viscous_magnitude"].to_numpy(dtype=float),
                    sized["diagnosed_viscous"].to_numpy(dtype=float),
                    sized["diagnosed_viscous_sigma"].to_numpy(dtype=float),
                    z,
                    prefix="viscous_",
                )
            )
        out.append(entry)
    columns = ["kind", "n_isolated", "wheel_pct", "n_sized"]
    columns += ["magnitude_bias_pct", "magnitude_rms_pct", "coverage_pct"]
    columns += [f"viscous_{c}" for c in columns[-3:]]
    return pd.DataFrame(out).reindex(columns=columns).set_index("kind")
