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

from aocs._validate import check_choice, check_float, check_int, plain
from aocs.core import thrusters as _thr
from aocs.model.case import StudyCase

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

    Construction checks what needs no study case: the kind, that the component is an
    integer and that the numbers are finite reals (numpy scalars such as ``np.int64(7)``
    or ``np.float32(2.0)``, as read back from a campaign table, are accepted and stored as
    Python ``int`` and ``float``; ``bool``, strings, NaN and infinities are refused).
    :meth:`validate` checks the rest against the case.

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
        Fault time, s; none for ``none``. Accepted: ``0 < t_f <= t_end - dt`` (8999.9 s for
        the study case), i.e. the fault acts from a step of the run, the first step k with
        ``k dt >= t_f`` (:meth:`kernel_values`). A later ``t_f``, ``t_end`` itself included,
        never acts: the run would be fault free while labelled faulty, so it is refused.

    Notes
    -----
    A fault before the FDI system is armed (``t_f < case.fdi.arm_after_s``, 60 s) is
    accepted: the campaign draws ``t_f ~ U(0, 7000]`` s (Table 5.3), so about 1 % of its
    runs have one. For such a fault the alarm is held until arming, so the first alarm and
    the detection time count from ``t_f`` to the arming step at the earliest; isolation
    reads the decision vectors from the fault's own first crossing of a rate or wheel
    residual (which may precede arming), not from the arming step, where the fault has had
    time to spread to nearly every residual (:mod:`aocs.core.closed_loop`). A fault in the
    first seconds, while the friction estimates still converge from zero (4.30), may be
    taken up by them and isolated to a wheel.
    """

    kind: str = "none"
    component: int | None = None
    magnitude: float | None = None
    coulomb_magnitude: float | None = None
    viscous_magnitude: float | None = None
    t_f_s: float | None = None

    def __post_init__(self) -> None:
        # frozen: the checked plain values replace numpy scalars through object.__setattr__
        object.__setattr__(self, "kind", check_choice("fault kind", self.kind, FAULT_KINDS))
        if self.component is not None:
            object.__setattr__(
                self, "component", check_int(f"fault component ({self.kind})", self.component)
            )
        for name in ("magnitude", "coulomb_magnitude", "viscous_magnitude", "t_f_s"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, check_float(f"fault {name}", v))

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
            magnitude, a magnitude outside its range, or a ``t_f`` outside
            ``(0, t_end - dt]``, at which the fault would never act (see :class:`Fault`).
        """
        what = self.component_count_name
        if what:
            count = case.thrusters.count if what == "thruster" else case.wheels.count
            if self.component is None:
                raise ValueError(
                    f"{self.kind} needs a {what} number component in 1..{count}, got None"
                )
            check_int(f"{self.kind} component (a {what} number)", self.component, 1, count)
        elif self.component is not None:
            raise ValueError(f"{self.kind} takes no component, got {plain(self.component)}")
        wanted = _MAGNITUDES[self.kind]
        for name in ("magnitude", "coulomb_magnitude", "viscous_magnitude"):
            value = getattr(self, name)
            if name not in wanted:
                if value is not None:
                    takes = ", ".join(wanted) or "no magnitude"
                    raise ValueError(f"{self.kind} takes {takes}; {name} was given")
                continue
            low, high = getattr(case.faults, wanted[name])
            if value is None:
                raise ValueError(
                    f"{self.kind} {name} must be in ({low:g}, {high:g}] (Table 5.3), got None"
                )
            check_float(f"{self.kind} {name} (Table 5.3)", value, low, high, low_open=True)
        if self.kind == "none":
            if self.t_f_s is not None:
                raise ValueError("fault kind 'none' takes no t_f_s")
            return
        sim = case.simulation
        # the last step of the run starts at t_end - dt: a later t_f never acts
        t_last = (sim.n_steps - 1) * sim.dt_s
        if (
            self.t_f_s is None
            or not self.t_f_s > 0.0
            or self.kernel_values(sim.dt_s, sim.n_steps)[4] >= sim.n_steps
        ):
            raise ValueError(
                f"t_f_s must be in (0, {t_last:g}] s so that the fault acts within the run "
                f"(t_end = {sim.t_end_s:g} s, last step at t_end - dt), got {plain(self.t_f_s)}"
            )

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
