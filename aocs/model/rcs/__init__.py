"""The thrusters' Reaction Control System (5.1.3, 5.2, App. B.1).

- :mod:`~aocs.model.rcs.allocation` -- the command algorithm: LP on-times, quantiser,
  valve openings and the scenario's schedule (5.1.3, Figs. 5.2-5.3);
- :mod:`~aocs.model.rcs.envelope` -- the torque envelope (5.2, Figs. 5.4-5.5);
- :mod:`~aocs.model.rcs.verification` -- the validation and verification of App. B.1.
"""

from aocs.model.rcs.allocation import (
    allocate_on_times,
    cycle_openings,
    quantise_on_times,
    rcs_schedule,
    thrust_matrix,
)
from aocs.model.rcs.envelope import TORQUE_PLANES, torque_envelope, torque_polygons
from aocs.model.rcs.verification import (
    VV_COMMAND_MAX,
    VV_COMMAND_MIN,
    VV_INDIVIDUAL_COMMAND,
    VV_THRESHOLD_PCT,
    DeliveredCycles,
    deliver_cycles,
    deliver_on_times,
    monte_carlo_cycles,
    random_commands,
    verification_errors,
    verification_summary,
)

__all__ = [
    "thrust_matrix",
    "allocate_on_times",
    "quantise_on_times",
    "cycle_openings",
    "rcs_schedule",
    "torque_envelope",
    "TORQUE_PLANES",
    "torque_polygons",
    "VV_INDIVIDUAL_COMMAND",
    "VV_COMMAND_MIN",
    "VV_COMMAND_MAX",
    "VV_THRESHOLD_PCT",
    "DeliveredCycles",
    "random_commands",
    "deliver_on_times",
    "deliver_cycles",
    "monte_carlo_cycles",
    "verification_errors",
    "verification_summary",
]
