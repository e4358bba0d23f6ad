"""Faults of the study case (3.1.4, Table 5.3): what they are and their valid ranges.

Components are numbered from 1 as in the thesis: thrusters 1-12, wheels 1-4.

Examples
--------
>>> from aocs import Fault, load_case
>>> f = Fault("leakage", component=6, magnitude=0.216, t_f_s=3071.6)
>>> f.validate(load_case())
>>> Fault("rw_friction", component=3, coulomb_magnitude=2.95, viscous_magnitude=14.6,
...       t_f_s=2091.0).kind
'rw_friction'
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from aocs.case import StudyCase
from aocs.core import thrusters as _thr

__all__ = ["FAULT_KINDS", "THRUSTER_FAULTS", "WHEEL_FAULTS", "Fault"]

#: Every fault kind, ``none`` included, in the order of the thesis' tables.
FAULT_KINDS = (
    "none",
    "leakage",
    "loe",
    "stuck_closed",
    "stuck_open",
    "rw_friction",
    "rw_tachometer",
)
THRUSTER_FAULTS = ("leakage", "loe", "stuck_closed", "stuck_open")
WHEEL_FAULTS = ("rw_friction", "rw_tachometer")

_CODES = {
    "none": _thr.FAULT_NONE,
    "leakage": _thr.FAULT_LEAKAGE,
    "stuck_open": _thr.FAULT_STUCK_OPEN,
    "stuck_closed": _thr.FAULT_STUCK_CLOSED,
    "loe": _thr.FAULT_LOE,
    "rw_friction": _thr.FAULT_RW_FRICTION,
    "rw_tachometer": _thr.FAULT_RW_TACHOMETER,
}

# which magnitude fields each kind takes, and the FaultRanges attribute of each
_MAGNITUDES = {
    "none": {},
    "leakage": {"magnitude": "leakage_magnitude"},
    "loe": {"magnitude": "loe_magnitude"},
    "stuck_closed": {},
    "stuck_open": {},
    "rw_friction": {
        "coulomb_magnitude": "rw_friction_coulomb_magnitude",
        "viscous_magnitude": "rw_friction_viscous_magnitude",
    },
    "rw_tachometer": {"magnitude": "rw_tachometer_magnitude"},
}


@dataclass(frozen=True)
class Fault:
    """One fault injected at ``t_f_s`` (3.1.4, 3.21-3.23).

    Parameters
    ----------
    kind : str
        One of :data:`FAULT_KINDS`.
    component : int, optional
        Faulty thruster (1-12) for ``leakage``, ``stuck_open``, ``stuck_closed``; faulty
        wheel (1-4) for ``rw_friction``, ``rw_tachometer``; none for ``loe`` and ``none``.
    magnitude : float, optional
        Leak opening m (``leakage``), lost fraction m (``loe``) or tachometer scale m
        (``rw_tachometer``).
    coulomb_magnitude, viscous_magnitude : float, optional
        Friction factors m_c and m_v of (3.23) (``rw_friction``).
    t_f_s : float, optional
        Fault time, s, in ``(0, t_end]``; none for ``none``.
    """

    kind: str = "none"
    component: int | None = None
    magnitude: float | None = None
    coulomb_magnitude: float | None = None
    viscous_magnitude: float | None = None
    t_f_s: float | None = None

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise ValueError(
                f"unknown fault kind {self.kind!r}; allowed: {', '.join(FAULT_KINDS)}"
            )
        for name in ("magnitude", "coulomb_magnitude", "viscous_magnitude", "t_f_s"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v)):
                raise ValueError(f"fault {name} must be a finite number, got {v!r}")

    @property
    def code(self) -> int:
        """Integer code of the kind used by the jitted kernels."""
        return _CODES[self.kind]

    @property
    def component_count_name(self) -> str:
        """``"thruster"``, ``"wheel"`` or ``""``: what :attr:`component` numbers."""
        if self.kind in ("leakage", "stuck_open", "stuck_closed"):
            return "thruster"
        if self.kind in WHEEL_FAULTS:
            return "wheel"
        return ""

    def validate(self, case: StudyCase) -> None:
        """Check the fault against the case and Table 5.3's ranges.

        Parameters
        ----------
        case : StudyCase
            The case the fault is injected into.

        Raises
        ------
        ValueError
            Naming the allowed values, for a component out of range, a missing or extra
            magnitude, a magnitude outside its range, or ``t_f`` outside ``(0, t_end]``.
        """
        what = self.component_count_name
        if what:
            count = case.thrusters.count if what == "thruster" else case.wheels.count
            if (
                not isinstance(self.component, int)
                or isinstance(self.component, bool)
                or not 1 <= self.component <= count
            ):
                raise ValueError(
                    f"{self.kind} needs a {what} number component in 1..{count}, "
                    f"got {self.component!r}"
                )
        elif self.component is not None:
            raise ValueError(f"{self.kind} takes no component, got {self.component!r}")
        wanted = _MAGNITUDES[self.kind]
        for name in ("magnitude", "coulomb_magnitude", "viscous_magnitude"):
            value = getattr(self, name)
            if name not in wanted:
                if value is not None:
                    takes = ", ".join(wanted) or "no magnitude"
                    raise ValueError(f"{self.kind} takes {takes}; {name} was given")
                continue
            low, high = getattr(case.faults, wanted[name])
            if value is None or not (low < value <= high):
                raise ValueError(
                    f"{self.kind} {name} must be in ({low:g}, {high:g}] (Table 5.3), got {value!r}"
                )
        t_end = case.simulation.t_end_s
        if self.kind == "none":
            if self.t_f_s is not None:
                raise ValueError("fault kind 'none' takes no t_f_s")
            return
        if self.t_f_s is None or not (0.0 < self.t_f_s <= t_end):
            raise ValueError(f"t_f_s must be in (0, {t_end:g}] s, got {self.t_f_s!r}")

    def kernel_values(self, dt_s: float, n_steps: int) -> tuple[int, int, float, float, int]:
        """Return ``(code, index0, m1, m2, first_step)`` for the run kernel.

        Parameters
        ----------
        dt_s : float
            Simulation step, s.
        n_steps : int
            Number of steps of the run; a fault that never acts gets ``n_steps``.

        Returns
        -------
        tuple
            Kind code, 0-based component, first and second magnitude (m, or m_c and m_v
            for friction), first step ``k`` with ``k dt >= t_f``.
        """
        index = (self.component - 1) if self.component is not None else 0
        if self.kind == "rw_friction":
            m1, m2 = float(self.coulomb_magnitude), float(self.viscous_magnitude)
        else:
            m1, m2 = float(self.magnitude or 0.0), 0.0
        if self.t_f_s is None:
            step = n_steps
        else:
            # first step at or after t_f; the rounding guards t_f values on the grid
            step = min(n_steps, math.ceil(round(self.t_f_s / dt_s, 9)))
        return self.code, index, m1, m2, step
