"""The sizes every kernel and table shares: equipment counts, filter states, measurements.

The study case has 12 thrusters and 4 reaction wheels (3.1.3-3.1.4); the filter has 14
states ``[δg, ω, ω_w, T_f]`` (4.16) and 13 scalar measurements (4.21), and the FDI system
forms 17 residuals (4.31)-(4.35).
"""

__all__ = [
    "N_THRUSTERS",
    "N_WHEELS",
    "N_TRUTH_STATES",
    "N_STATES",
    "N_MEASUREMENTS",
    "N_RESIDUALS",
    "RESIDUAL_GROUP_STARTS",
    "N_RESIDUAL_GROUPS",
]

#: Thrusters of the RCS (3.1.4).
N_THRUSTERS = 12
#: Reaction wheels (3.1.3).
N_WHEELS = 4
#: Truth state ``[q, ω, ω_w]`` (3.10)-(3.12).
N_TRUTH_STATES = 4 + 3 + N_WHEELS
#: Filter state ``[δg, ω, ω_w, T_f]`` (4.16).
N_STATES = 3 + 3 + 2 * N_WHEELS
#: Scalar measurements: two star trackers' Gibbs errors, the rate unit, the tachometers (4.21).
N_MEASUREMENTS = 3 + 3 + 3 + N_WHEELS
#: Residuals: attitude per tracker, rate, wheel speed and friction per wheel (4.31)-(4.35).
N_RESIDUALS = 3 + 3 + 3 + 2 * N_WHEELS
#: First residual of each group, in the residual vector's order: attitude (both trackers),
#: rate, wheel speed, wheel friction (4.35); each group runs to the next start.
RESIDUAL_GROUP_STARTS = (0, 6, 9, 9 + N_WHEELS)
#: Residual groups (:data:`RESIDUAL_GROUP_STARTS`).
N_RESIDUAL_GROUPS = len(RESIDUAL_GROUP_STARTS)
