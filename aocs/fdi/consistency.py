"""Filter consistency (App. B.2, Tables B.2-B.3): the share of samples inside ±3σ.

True errors ``e = x - x̂`` of ω, ω_w and T_f against the filter's ``3 sqrt(P_ii)`` and
innovations of the rate unit and the tachometers against ``3 sqrt(S_jj)``, from a run's
:meth:`aocs.simulation.RunResult.to_frame`. The figures of the same check are
:func:`aocs.plotting.fdi.consistency_figure`.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from aocs import thesis
from aocs._validate import InstanceOf, Real, check_parameters
from aocs.model.case import load_case

__all__ = ["CONSISTENCY_VARIABLES", "consistency_table", "error_and_bound", "arm_after"]

_AXES = "xyz"
_WHEELS = (1, 2, 3, 4)

# variable -> (table, what, error = truth col - estimate col | innovation col, sigma col,
# symbol, unit). True errors (Table B.2) of ω, ω_w and T_f; innovations (Table B.3) of the
# rate unit and the tachometers -- the thesis checks neither δg (a true attitude error is
# "meaningless" for it) nor the star-tracker innovations.
CONSISTENCY_VARIABLES: dict[str, tuple[str, str, str, str, str, str, str]] = {}
for _a in _AXES:
    CONSISTENCY_VARIABLES[f"rate_{_a}"] = (
        "B.2",
        "true error",
        f"rate_{_a}_rad_s",
        f"est_rate_{_a}",
        f"est_rate_{_a}_sigma",
        rf"\omega_{_a}",
        "rad/s",
    )
for _i in _WHEELS:
    CONSISTENCY_VARIABLES[f"wheel{_i}_speed"] = (
        "B.2",
        "true error",
        f"wheel{_i}_speed_rad_s",
        f"est_wheel{_i}_speed",
        f"est_wheel{_i}_speed_sigma",
        rf"\omega_{{w,{_i}}}",
        "rad/s",
    )
for _i in _WHEELS:
    CONSISTENCY_VARIABLES[f"wheel{_i}_friction"] = (
        "B.2",
        "true error",
        f"wheel{_i}_friction_Nm",
        f"est_wheel{_i}_friction",
        f"est_wheel{_i}_friction_sigma",
        rf"T_{{f,{_i}}}",
        "N m",
    )
for _a in _AXES:
    CONSISTENCY_VARIABLES[f"rmu_{_a}"] = (
        "B.3",
        "innovation",
        f"innovation_rmu_{_a}",
        "",
        f"innovation_rmu_{_a}_sigma",
        rf"\omega_{{m,{_a}}}",
        "rad/s",
    )
for _i in _WHEELS:
    CONSISTENCY_VARIABLES[f"tacho{_i}"] = (
        "B.3",
        "innovation",
        f"innovation_tacho{_i}",
        "",
        f"innovation_tacho{_i}_sigma",
        rf"\omega_{{w,m,{_i}}}",
        "rad/s",
    )


def arm_after(arm_after_s: float | None) -> float:
    """Start of the counted samples, s: ``arm_after_s`` checked, or the shipped case's."""
    checked = check_parameters({"arm_after_s": arm_after_s}, {"arm_after_s": [None, Real()]})
    if checked["arm_after_s"] is None:
        return float(load_case().fdi.arm_after_s)
    return checked["arm_after_s"]


def error_and_bound(frame: pd.DataFrame, variable: str) -> tuple[np.ndarray, np.ndarray]:
    """Error e(t) and its 1-σ of one consistency variable (App. B.2), whole frame."""
    _, what, col, est, sigma, _, _ = CONSISTENCY_VARIABLES[variable]
    missing = [c for c in (col, est, sigma) if c and c not in frame.columns]
    if missing:
        raise ValueError(
            f"frame lacks column(s) {', '.join(missing)}; pass RunResult.to_frame() of a run "
            "made with the FDI system (fdi=True)"
        )
    err = frame[col].to_numpy(dtype=float)
    if what == "true error":
        err = err - frame[est].to_numpy(dtype=float)  # e = x - x̂ (App. B.2)
    return err, frame[sigma].to_numpy(dtype=float)


def consistency_table(frame: pd.DataFrame, arm_after_s: float | None = None) -> pd.DataFrame:
    """Share of samples inside ±3σ per filter state and measurement (App. B.2, Tables B.2-B.3).

    True errors ``e = x - x̂`` of ω, ω_w and T_f against ``3 sqrt(P_ii)`` (Table B.2) and
    innovations ``z - h(x̂⁻)`` of the rate unit and the tachometers against
    ``3 sqrt(S_jj)``, ``S = H P⁻ Hᵀ + R`` (Table B.3). A sample counts as inside when
    ``|e| <= 3 σ``. Only the samples from ``arm_after_s`` on are counted: before, while
    the friction estimates converge from zero (4.30), the bounds are not meaningful.

    Parameters
    ----------
    frame : pandas.DataFrame
        :meth:`aocs.RunResult.to_frame` of a run with the FDI system (index ``t_s``).
    arm_after_s : float, optional
        Start of the counted samples, s; ``case.fdi.arm_after_s`` (60 s) of the shipped
        study case when omitted.

    Returns
    -------
    pandas.DataFrame
        Index: variable (``rate_x`` .. ``wheel4_friction``, ``rmu_x`` .. ``tacho4``);
        columns ``table`` (``B.2``/``B.3``), ``check`` (``true error``/``innovation``),
        ``within_pct`` (ours), ``thesis_pct`` (:data:`thesis.CONSISTENCY_PCT`),
        ``n_samples``.

    Raises
    ------
    ValueError
        If ``frame`` is not a DataFrame, a needed column is missing or no sample is at or
        after ``arm_after_s``.

    Examples
    --------
    >>> import aocs
    >>> from aocs.fdi.consistency import consistency_table
    >>> consistency_table(aocs.simulate(seed=4242).to_frame())      # doctest: +SKIP
    """
    check_parameters({"frame": frame}, {"frame": InstanceOf(pd.DataFrame, "a pandas DataFrame")})
    armed = np.asarray(frame.index, dtype=float) >= arm_after(arm_after_s)
    n = int(armed.sum())
    if n == 0:
        raise ValueError(f"no sample at or after arm_after_s = {arm_after(arm_after_s)} s")
    rows = []
    for name, (table, what, *_rest) in CONSISTENCY_VARIABLES.items():
        err, sig = error_and_bound(frame, name)
        inside = np.abs(err[armed]) <= 3.0 * sig[armed]
        rows.append(
            {
                "variable": name,
                "table": table,
                "check": what,
                "within_pct": 100.0 * float(np.mean(inside)),
                "thesis_pct": thesis.CONSISTENCY_PCT[name],
                "n_samples": n,
            }
        )
    return pd.DataFrame(rows).set_index("variable")
