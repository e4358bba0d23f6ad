"""The study case: every parameter of the spacecraft, its equipment and the scenario.

The values live in the data file ``aocs/data/study_case.toml`` shipped with the package;
:func:`load_case` reads it into a frozen :class:`StudyCase`. A user changes a value by
making a modified copy (:meth:`StudyCase.with_values`), never by editing a global.

Examples
--------
>>> import aocs
>>> case = aocs.load_case()
>>> case.wheels.inertia_kg_m2
0.108
>>> quiet = case.with_values({"wheels.torque_noise_Nm": 0.0})
>>> quiet.wheels.torque_noise_Nm, case.wheels.torque_noise_Nm
(0.0, 0.003)
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from aocs._validate import check_float, check_int, plain

__all__ = [
    "Simulation",
    "Spacecraft",
    "Wheels",
    "Thrusters",
    "Sensors",
    "Slew",
    "Guidance",
    "ControllerSpec",
    "FaultRanges",
    "UncertaintySpec",
    "FdiSpec",
    "StudyCase",
    "load_case",
]


def _array(value: Any, shape: tuple[int, ...]) -> np.ndarray:
    """Return a read-only float array of the given shape, or raise ValueError."""
    arr = np.array(value, dtype=float)
    if arr.shape != shape:
        raise ValueError(f"expected an array of shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError("parameter arrays must be finite")
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True)
class Simulation:
    """Time grid of a run.

    Attributes
    ----------
    dt_s : float
        Fixed integration and sampling step, s.
    t_end_s : float
        Scenario length, s.
    """

    dt_s: float
    t_end_s: float

    @property
    def n_steps(self) -> int:
        """Number of steps of a run (t_end / dt, rounded)."""
        return int(round(self.t_end_s / self.dt_s))


@dataclass(frozen=True)
class Spacecraft:
    """Rigid body and environment (3.1.1, 3.1.3, 5.2).

    Attributes
    ----------
    inertia_kg_m2 : ndarray, shape (3, 3)
        Inertia matrix J about the CoM in body axes, kg m^2.
    mass_kg : float
        Total mass, kg.
    disturbance_torque_Nm : ndarray, shape (3,)
        Constant solar-pressure torque T_D in body axes, N m.
    initial_quaternion : ndarray, shape (4,)
        Initial attitude, scalar last.
    initial_rate_rad_s : ndarray, shape (3,)
        Initial body rate, rad/s.
    """

    inertia_kg_m2: np.ndarray
    mass_kg: float
    disturbance_torque_Nm: np.ndarray
    initial_quaternion: np.ndarray
    initial_rate_rad_s: np.ndarray


@dataclass(frozen=True)
class Wheels:
    """Four reaction wheels in a classical pyramid (3.10-3.13, 5.2).

    Attributes
    ----------
    tilt_deg : float
        Pyramid tilt alpha, deg.
    inertia_kg_m2 : float
        Wheel inertia J_w, kg m^2.
    torque_limit_Nm : float
        Motor torque command limit, N m.
    speed_limit_rad_s : float
        Wheel speed limit, rad/s.
    torque_noise_Nm : float
        1-sigma torque noise eta per 0.1-s step, N m.
    coulomb_friction_Nm : float
        Coulomb coefficient zeta_c of (3.11), N m.
    viscous_friction_Nm : float
        Viscous coefficient zeta_v of (3.11), N m (rad/s)^-p.
    viscous_exponent : float
        Exponent p of (3.11).
    initial_speed_rad_s : ndarray, shape (4,)
        Initial wheel speeds, rad/s.
    """

    tilt_deg: float
    inertia_kg_m2: float
    torque_limit_Nm: float
    speed_limit_rad_s: float
    torque_noise_Nm: float
    coulomb_friction_Nm: float
    viscous_friction_Nm: float
    viscous_exponent: float
    initial_speed_rad_s: np.ndarray

    @property
    def count(self) -> int:
        """Number of wheels."""
        return 4

    @property
    def axes(self) -> np.ndarray:
        """Nominal spin axes M, shape (3, 4), columns m_i (5.2)."""
        a = math.radians(self.tilt_deg)
        c, s = math.cos(a), math.sin(a)
        m = np.array([[c, 0.0, -c, 0.0], [0.0, c, 0.0, -c], [s, s, s, s]])
        m.flags.writeable = False
        return m


@dataclass(frozen=True)
class Thrusters:
    """Twelve thrusters and the RCS command cycle (3.7-3.9, 5.1.3, Table 5.1).

    Attributes
    ----------
    max_thrust_N : ndarray, shape (12,)
        Maximum thrust F_i, N.
    positions_m : ndarray, shape (12, 3)
        Positions r_i from the CoM in body axes, m.
    force_directions : ndarray, shape (12, 3)
        Unit force directions f_i in body axes (the nozzle points along -f_i).
    cant_deg : float
        Cant angle used in the force directions, deg.
    force_noise_N : float
        1-sigma thrust noise per thruster per 0.1-s step, N.
    cycle_s : float
        RCS command cycle, s.
    on_time_quantum_s : float
        On-time quantisation, s.
    """

    max_thrust_N: np.ndarray
    positions_m: np.ndarray
    force_directions: np.ndarray
    cant_deg: float
    force_noise_N: float
    cycle_s: float
    on_time_quantum_s: float

    @property
    def count(self) -> int:
        """Number of thrusters."""
        return int(self.max_thrust_N.shape[0])

    @property
    def torque_directions(self) -> np.ndarray:
        """Unit-force torque arms r_i x f_i, shape (12, 3), m (3.7)."""
        t = np.cross(self.positions_m, self.force_directions)
        t.flags.writeable = False
        return t


@dataclass(frozen=True)
class Sensors:
    """Star trackers, rate unit and tachometers, all at the simulation step (3.14-3.16).

    Attributes
    ----------
    star_tracker_count : int
        Number of star trackers.
    star_tracker_noise_rad : ndarray, shape (3,)
        1-sigma noise of each tracker as small Euler angles about body X, Y, Z, rad.
    rmu_noise_rad_s : float
        1-sigma rate noise per axis, rad/s.
    tachometer_noise_rad_s : float
        1-sigma wheel speed noise, rad/s.
    """

    star_tracker_count: int
    star_tracker_noise_rad: np.ndarray
    rmu_noise_rad_s: float
    tachometer_noise_rad_s: float


@dataclass(frozen=True)
class Slew:
    """One slew: back-to-back rest-to-rest rotations about body axes (5.1.3).

    Attributes
    ----------
    start_s : float
        Start time of the first sub-manoeuvre, s.
    axes : str
        Body axis of each sub-manoeuvre, e.g. ``"YXY"``.
    angles_deg : tuple of float
        Rotation angle of each sub-manoeuvre (right-hand rule), deg.
    """

    start_s: float
    axes: str
    angles_deg: tuple[float, ...]


@dataclass(frozen=True)
class Guidance:
    """Slew scenario and its constraints (3.1.1, 5.1.3, Fig. 5.6).

    Attributes
    ----------
    torque_budget_Nm : float
        Per-axis torque of the bang-bang sub-manoeuvres, N m.
    slews : tuple of Slew
        The slews in time order.
    sun_direction_inertial : ndarray, shape (3,)
        Unit vector to the Sun in the inertial frame.
    sun_exclusion_deg : float
        Minimum angle between body +Z and the Sun, deg.
    """

    torque_budget_Nm: float
    slews: tuple[Slew, ...]
    sun_direction_inertial: np.ndarray
    sun_exclusion_deg: float


@dataclass(frozen=True)
class ControllerSpec:
    """Design targets of the per-axis attitude controller (5.1.3).

    Attributes
    ----------
    crossover_rad_s : float
        Wanted open-loop crossover frequency of each axis, rad/s.
    min_phase_margin_deg : float
        Required phase margin, deg.
    settling_s : float
        Time after a slew excluded from pointing statistics, s.
    """

    crossover_rad_s: float
    min_phase_margin_deg: float
    settling_s: float


@dataclass(frozen=True)
class FaultRanges:
    """Fault magnitude ranges of Table 5.3, each ``(low, high]``.

    Attributes
    ----------
    leakage_magnitude, loe_magnitude : tuple of float
        Opening leak and loss of effectiveness ranges.
    rw_friction_viscous_magnitude, rw_friction_coulomb_magnitude : tuple of float
        Friction factor ranges m_v and m_c of (3.23).
    rw_tachometer_magnitude : tuple of float
        Tachometer scale range of (3.22).
    t_f_s : tuple of float
        Campaign sampling range of the fault time, s.
    """

    leakage_magnitude: tuple[float, float]
    loe_magnitude: tuple[float, float]
    rw_friction_viscous_magnitude: tuple[float, float]
    rw_friction_coulomb_magnitude: tuple[float, float]
    rw_tachometer_magnitude: tuple[float, float]
    t_f_s: tuple[float, float]


@dataclass(frozen=True)
class UncertaintySpec:
    """Standard deviations of the uncertain parameters (3.1.5, Table 5.3).

    Attributes
    ----------
    inertia_rel_sigma : float
        Relative 1-sigma of each diagonal inertia J(i,i).
    star_tracker_misalignment_deg, rmu_misalignment_deg : float
        1-sigma misalignment angle of each star tracker and of the rate unit, deg.
    wheel_misalignment_deg, thruster_misalignment_deg : float
        1-sigma misalignment angle of each wheel axis and thruster direction, deg.
    """

    inertia_rel_sigma: float
    star_tracker_misalignment_deg: float
    rmu_misalignment_deg: float
    wheel_misalignment_deg: float
    thruster_misalignment_deg: float


@dataclass(frozen=True)
class FdiSpec:
    """Tuning of the FDI system (chapter 4, Tables 5.1-5.2).

    Attributes
    ----------
    star_tracker_variance_divisor : float
        R of the attitude-error measurements is the tracker variance over this (4.24).
    attitude_process_psd : float
        ε of the attitude-error process noise (4.19).
    friction_random_walk_Nm : float
        1-sigma per step of the friction random walk, N m.
    friction_sign_threshold_Nms : float
        γ of the friction sign logic (4.28), N m s.
    initial_friction_sigma_Nm : float
        1-sigma of the initial friction estimate (4.30), N m.
    glr_window_s : float
        GLR window L (4.36), s.
    arm_after_s : float
        Decisions are held at 0 before this time while the filter converges, s.
    threshold_attitude, threshold_wheel_speed, threshold_wheel_friction : float
        Starting thresholds of those residual groups (Table 5.2).
    threshold_rate : tuple of float
        Starting thresholds of the x, y, z rate residuals (Table 5.2).
    """

    star_tracker_variance_divisor: float
    attitude_process_psd: float
    friction_random_walk_Nm: float
    friction_sign_threshold_Nms: float
    initial_friction_sigma_Nm: float
    glr_window_s: float
    arm_after_s: float
    threshold_attitude: float
    threshold_rate: tuple[float, float, float]
    threshold_wheel_speed: float
    threshold_wheel_friction: float


@dataclass(frozen=True)
class StudyCase:
    """Every parameter of the study case, grouped as the thesis does.

    Load it with :func:`load_case`; change it with :meth:`with_values`.

    Attributes
    ----------
    simulation, spacecraft, wheels, thrusters, sensors, guidance, controller, faults, \
uncertainty, fdi
        The parameter groups.
    reconstructed : Mapping[str, str]
        ``"section.key"`` -> one-line reason, for every value the thesis text lost.
    """

    simulation: Simulation
    spacecraft: Spacecraft
    wheels: Wheels
    thrusters: Thrusters
    sensors: Sensors
    guidance: Guidance
    controller: ControllerSpec
    faults: FaultRanges
    uncertainty: UncertaintySpec
    fdi: FdiSpec
    reconstructed: Mapping[str, str] = field(default_factory=dict, compare=False)

    def to_dict(self) -> dict[str, Any]:
        """Return the parameters as nested plain Python values (lists, floats, str)."""
        out = {}
        for f in dataclasses.fields(self):
            if f.name == "reconstructed":
                continue
            out[f.name] = _plain(getattr(self, f.name))
        return out

    def fingerprint(self, sections: tuple[str, ...] | None = None) -> str:
        """Return a stable hash of the parameters (or of some sections only).

        Parameters
        ----------
        sections : tuple of str, optional
            Section names to include; all when omitted.

        Returns
        -------
        str
            Hex SHA-256 of the canonical JSON of the values; computed once per case and
            sections (the case is frozen).
        """
        key = None if sections is None else tuple(sections)
        # a frozen case never changes: each fingerprint is computed once per case
        memo = self.__dict__.setdefault("_fingerprints", {})
        if key not in memo:
            d = self.to_dict()
            if key is not None:
                d = {k: d[k] for k in key}
            text = json.dumps(d, sort_keys=True, separators=(",", ":"))
            memo[key] = hashlib.sha256(text.encode()).hexdigest()
        return memo[key]

    def with_values(self, changes: Mapping[str, Any]) -> StudyCase:
        """Return a copy with some values changed.

        Parameters
        ----------
        changes : Mapping[str, Any]
            ``"section.key"`` -> new value, e.g. ``{"wheels.torque_noise_Nm": 0.0}``.

        Returns
        -------
        StudyCase
            The modified copy; the original is unchanged.

        Raises
        ------
        ValueError
            If a key does not name a parameter (the message lists the allowed keys), or a
            value lies outside its physical domain (the message names the key, the
            domain and the value): noises, frictions and uncertainty sigmas finite and
            >= 0; masses, inertias, limits, steps, thrusts and thresholds finite and > 0;
            the inertia matrix symmetric positive definite; ``t_end_s`` a multiple of
            ``dt_s``; ranges ``[low, high]`` with ``low < high``; angles finite; unit
            quaternion and Sun direction; two star trackers. Numpy scalars and arrays are
            accepted as values; ``bool`` and strings where a number is meant are not.
        """
        d = self.to_dict()
        for key, value in changes.items():
            section, _, name = key.partition(".")
            if section not in d or name not in d[section]:
                allowed = sorted(f"{s}.{k}" for s, v in d.items() for k in v)
                raise ValueError(f"unknown parameter {key!r}; allowed: {', '.join(allowed)}")
            d[section][name] = _plain(value)
        return _build(d, dict(self.reconstructed))


def _plain(value: Any) -> Any:
    """Convert dataclasses, arrays and tuples to JSON-like plain values."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def _directions(rows: list[list[Any]], cant_deg: float) -> np.ndarray:
    """Evaluate the symbolic force directions ("s", "-s", numbers) and normalise them."""
    s = math.sin(math.radians(cant_deg))
    out = []
    for row in rows:
        vals = []
        for v in row:
            if isinstance(v, str):
                if v not in ("s", "-s"):
                    raise ValueError(
                        f"force direction entries are numbers, 's' or '-s'; got {v!r}"
                    )
                vals.append(s if v == "s" else -s)
            else:
                vals.append(float(v))
        out.append(vals)
    d = np.array(out, dtype=float)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


# ---------------------------------------------------------------------- value domains
#
# Every value is checked against its physical domain before a StudyCase is built, both
# when the TOML file is loaded and in StudyCase.with_values: a NaN or negative noise, a
# zero mass or a non-definite inertia would otherwise run and give NaN pointing with no
# alarm. Domains as (low, high, low_open, high_open) for aocs._validate.check_float.

_POSITIVE = (0.0, None, True, False)
_NON_NEGATIVE = (0.0, None, False, False)
_FINITE = (None, None, False, False)
_ANGLE_0_180 = (0.0, 180.0, False, True)

#: Scalar parameters and their domains.
_SCALARS: dict[str, tuple[float | None, float | None, bool, bool]] = {
    "simulation.dt_s": _POSITIVE,
    "simulation.t_end_s": _POSITIVE,
    "spacecraft.mass_kg": _POSITIVE,
    "wheels.tilt_deg": (0.0, 90.0, True, True),  # 0 or 90 deg: the axes span no 3-D space
    "wheels.inertia_kg_m2": _POSITIVE,
    "wheels.torque_limit_Nm": _POSITIVE,
    "wheels.speed_limit_rad_s": _POSITIVE,
    "wheels.torque_noise_Nm": _NON_NEGATIVE,
    "wheels.coulomb_friction_Nm": _NON_NEGATIVE,
    "wheels.viscous_friction_Nm": _NON_NEGATIVE,
    "wheels.viscous_exponent": _POSITIVE,
    "thrusters.cant_deg": _FINITE,
    "thrusters.force_noise_N": _NON_NEGATIVE,
    "thrusters.cycle_s": _POSITIVE,
    "thrusters.on_time_quantum_s": _POSITIVE,
    "sensors.rmu_noise_rad_s": _NON_NEGATIVE,
    "sensors.tachometer_noise_rad_s": _NON_NEGATIVE,
    "guidance.torque_budget_Nm": _POSITIVE,
    "guidance.sun_exclusion_deg": _ANGLE_0_180,
    "controller.crossover_rad_s": _POSITIVE,
    "controller.min_phase_margin_deg": _ANGLE_0_180,
    "controller.settling_s": _NON_NEGATIVE,
    "uncertainty.inertia_rel_sigma": _NON_NEGATIVE,
    "uncertainty.star_tracker_misalignment_deg": _NON_NEGATIVE,
    "uncertainty.rmu_misalignment_deg": _NON_NEGATIVE,
    "uncertainty.wheel_misalignment_deg": _NON_NEGATIVE,
    "uncertainty.thruster_misalignment_deg": _NON_NEGATIVE,
    "fdi.star_tracker_variance_divisor": _POSITIVE,
    "fdi.attitude_process_psd": _NON_NEGATIVE,
    "fdi.friction_random_walk_Nm": _NON_NEGATIVE,
    "fdi.friction_sign_threshold_Nms": _NON_NEGATIVE,
    "fdi.initial_friction_sigma_Nm": _POSITIVE,
    "fdi.glr_window_s": _POSITIVE,
    "fdi.arm_after_s": _NON_NEGATIVE,
    "fdi.threshold_attitude": _POSITIVE,
    "fdi.threshold_wheel_speed": _POSITIVE,
    "fdi.threshold_wheel_friction": _POSITIVE,
}

#: Array parameters: shape (``"n"`` is the thruster count) and the domain of each entry.
_ARRAYS: dict[str, tuple[tuple[int | str, ...], tuple[float | None, float | None, bool, bool]]] = {
    "spacecraft.inertia_kg_m2": ((3, 3), _FINITE),
    "spacecraft.disturbance_torque_Nm": ((3,), _FINITE),
    "spacecraft.initial_quaternion": ((4,), _FINITE),
    "spacecraft.initial_rate_rad_s": ((3,), _FINITE),
    "wheels.initial_speed_rad_s": ((4,), _FINITE),
    "thrusters.max_thrust_N": (("n",), _POSITIVE),
    "thrusters.positions_m": (("n", 3), _FINITE),
    "sensors.star_tracker_noise_rad": ((3,), _NON_NEGATIVE),
    "guidance.sun_direction_inertial": ((3,), _FINITE),
    "fdi.threshold_rate": ((3,), _POSITIVE),
}

#: Fault ranges ``[low, high]`` (Table 5.3) and the domain both ends must lie in.
_RANGES: dict[str, tuple[float, float | None]] = {
    "faults.leakage_magnitude": (0.0, 1.0),  # an opening
    "faults.loe_magnitude": (0.0, 1.0),  # a lost fraction
    "faults.rw_friction_viscous_magnitude": (0.0, None),  # factors of (3.23)
    "faults.rw_friction_coulomb_magnitude": (0.0, None),
    "faults.rw_tachometer_magnitude": (0.0, None),  # a scale of (3.22)
    "faults.t_f_s": (0.0, None),
}

_SECTIONS = {
    "simulation": Simulation,
    "spacecraft": Spacecraft,
    "wheels": Wheels,
    "thrusters": Thrusters,
    "sensors": Sensors,
    "guidance": Guidance,
    "controller": ControllerSpec,
    "faults": FaultRanges,
    "uncertainty": UncertaintySpec,
    "fdi": FdiSpec,
}

# the star trackers the kernel and the 17 residuals of (4.35) are written for
_STAR_TRACKERS = 2
_UNIT_TOLERANCE = 1e-6


def _check_array(
    key: str, value: Any, shape: tuple[int, ...], domain: tuple[Any, ...]
) -> np.ndarray:
    """Check the shape and every entry of an array parameter; return it as floats."""
    try:
        obj = np.asarray(value, dtype=object)
    except ValueError:  # ragged nested lists
        obj = None
    if obj is None or obj.shape != shape:
        raise ValueError(f"{key} must be an array of shape {shape}, got {plain(value)}")
    out = np.empty(shape)
    low, high, low_open, high_open = domain
    for idx in np.ndindex(*shape):
        name = key + "".join(f"[{i}]" for i in idx)
        out[idx] = check_float(name, obj[idx], low, high, low_open=low_open, high_open=high_open)
    return out


def _check_sections(d: Mapping[str, Any]) -> None:
    """Every section and key present, none unknown."""
    unknown = sorted(set(d) - set(_SECTIONS))
    if unknown:
        raise ValueError(
            f"unknown study case section {unknown[0]!r}; allowed: {', '.join(_SECTIONS)}"
        )
    for section, cls in _SECTIONS.items():
        if section not in d or not isinstance(d[section], Mapping):
            raise ValueError(f"the study case lacks the section [{section}]")
        names = [f.name for f in dataclasses.fields(cls)]
        for name in d[section]:
            if name not in names:
                raise ValueError(
                    f"unknown parameter '{section}.{name}'; allowed in [{section}]: "
                    f"{', '.join(names)}"
                )
        for name in names:
            if name not in d[section]:
                raise ValueError(f"the study case lacks '{section}.{name}'")


def _check_directions(rows: Any, n: int) -> None:
    """Force directions: n rows of 3 entries, numbers or ``"s"``/``"-s"``, none all zero."""
    key = "thrusters.force_directions"
    if not isinstance(rows, (list, tuple)) or len(rows) != n:
        raise ValueError(f"{key} must be {n} rows, one per thruster, got {plain(rows)}")
    for i, row in enumerate(rows):
        if not isinstance(row, (list, tuple)) or len(row) != 3:
            raise ValueError(f"{key}[{i}] must be 3 entries, got {plain(row)}")
        nonzero = False
        for j, v in enumerate(row):
            if isinstance(v, str):
                if v not in ("s", "-s"):
                    raise ValueError(
                        f"{key}[{i}][{j}] must be a finite number, 's' or '-s', got {v!r}"
                    )
                nonzero = True  # a direction along sin(cant) alone still needs cant != 0
            else:
                nonzero |= check_float(f"{key}[{i}][{j}]", v) != 0.0
        if not nonzero:
            raise ValueError(f"{key}[{i}] must be a non-zero direction, got {plain(row)}")


def _check_slews(slews: Any) -> None:
    """Each slew: start_s >= 0, axes letters from XYZ, one finite angle per axis."""
    key = "guidance.slews"
    if not isinstance(slews, (list, tuple)):
        raise ValueError(f"{key} must be a list of slew tables, got {plain(slews)}")
    fields = [f.name for f in dataclasses.fields(Slew)]
    for i, sl in enumerate(slews):
        name = f"{key}[{i}]"
        if not isinstance(sl, Mapping) or sorted(sl) != sorted(fields):
            raise ValueError(f"{name} must be a table with keys {', '.join(fields)}, got {sl!r}")
        check_float(f"{name}.start_s", sl["start_s"], *_NON_NEGATIVE[:2])
        axes = sl["axes"]
        if not isinstance(axes, str) or not axes or set(axes) - set("XYZ"):
            raise ValueError(
                f"{name}.axes must be a non-empty string of the letters X, Y, Z, got {axes!r}"
            )
        angles = sl["angles_deg"]
        if not isinstance(angles, (list, tuple)) or len(angles) != len(axes):
            raise ValueError(
                f"{name}.angles_deg must be one angle per axis letter ({len(axes)}), "
                f"got {plain(angles)}"
            )
        for j, a in enumerate(angles):
            check_float(f"{name}.angles_deg[{j}]", a)


def _check_values(d: Mapping[str, Any], reconstructed: Mapping[str, Any]) -> None:
    """Check every value of a nested plain case against its domain, before any use.

    Raises
    ------
    ValueError
        Naming the key (``"section.key"``, with ``[i]`` for an entry), the allowed domain
        and the value given.
    """
    _check_sections(d)
    for key, (low, high, low_open, high_open) in _SCALARS.items():
        section, name = key.split(".")
        check_float(key, d[section][name], low, high, low_open=low_open, high_open=high_open)
    n_thr = d["thrusters"]["max_thrust_N"]
    n_thr = len(n_thr) if isinstance(n_thr, (list, tuple)) and len(n_thr) > 0 else None
    if n_thr is None:
        raise ValueError(
            f"thrusters.max_thrust_N must be a non-empty list of thrusts, got "
            f"{plain(d['thrusters']['max_thrust_N'])}"
        )
    t = d["thrusters"]
    counts = [
        len(v) if isinstance(v, (list, tuple)) else None
        for v in (t["max_thrust_N"], t["positions_m"], t["force_directions"])
    ]
    if len(set(counts)) != 1:
        raise ValueError(
            "thrusters.max_thrust_N, thrusters.positions_m and thrusters.force_directions "
            f"must have one entry per thruster, got {counts[0]}, {counts[1]} and {counts[2]}"
        )
    arrays = {}
    for key, (shape, domain) in _ARRAYS.items():
        section, name = key.split(".")
        real_shape = tuple(n_thr if s == "n" else s for s in shape)
        arrays[key] = _check_array(key, d[section][name], real_shape, domain)
    _check_directions(d["thrusters"]["force_directions"], n_thr)
    _check_slews(d["guidance"]["slews"])
    for key, (low, high) in _RANGES.items():
        section, name = key.split(".")
        lo, hi = _check_array(key, d[section][name], (2,), (low, high, False, False)).tolist()
        if not lo < hi:
            raise ValueError(f"{key} must be [low, high] with low < high, got {[lo, hi]}")
    count = d["sensors"]["star_tracker_count"]
    if check_int("sensors.star_tracker_count", count, 1) != _STAR_TRACKERS:
        raise ValueError(
            f"sensors.star_tracker_count must be {_STAR_TRACKERS} (the FDI system's residuals "
            f"(4.35) are written for two trackers), got {plain(count)}"
        )
    # relations within a section
    sim = d["simulation"]
    steps = sim["t_end_s"] / sim["dt_s"]
    if abs(steps - round(steps)) > 1e-9 * max(1.0, steps) or round(steps) < 1:
        raise ValueError(
            f"simulation.t_end_s must be a positive multiple of simulation.dt_s "
            f"({plain(sim['dt_s'])} s), got {plain(sim['t_end_s'])}"
        )
    j = arrays["spacecraft.inertia_kg_m2"]
    if not np.allclose(j, j.T, rtol=0.0, atol=1e-9 * np.abs(j).max()) or not np.all(
        np.linalg.eigvalsh(j) > 0.0
    ):
        raise ValueError(
            "spacecraft.inertia_kg_m2 must be a symmetric positive definite 3x3 matrix, "
            f"got {j.tolist()}"
        )
    for key in ("spacecraft.initial_quaternion", "guidance.sun_direction_inertial"):
        if abs(np.linalg.norm(arrays[key]) - 1.0) > _UNIT_TOLERANCE:
            raise ValueError(
                f"{key} must have unit norm (within {_UNIT_TOLERANCE:g}), "
                f"got {arrays[key].tolist()} of norm {np.linalg.norm(arrays[key]):.9g}"
            )
    w = d["wheels"]
    speeds = arrays["wheels.initial_speed_rad_s"]
    if np.any(np.abs(speeds) > w["speed_limit_rad_s"]):
        raise ValueError(
            f"wheels.initial_speed_rad_s must be within +-wheels.speed_limit_rad_s "
            f"({plain(w['speed_limit_rad_s'])} rad/s), got {speeds.tolist()}"
        )
    if t["on_time_quantum_s"] > t["cycle_s"]:
        raise ValueError(
            f"thrusters.on_time_quantum_s must be at most thrusters.cycle_s "
            f"({plain(t['cycle_s'])} s), got {plain(t['on_time_quantum_s'])}"
        )
    for key, reason in reconstructed.items():
        section, _, name = str(key).partition(".")
        if section not in d or name not in d[section] or not isinstance(reason, str):
            raise ValueError(
                f'[reconstructed] entries must be \'"section.key" = "reason"\' naming a '
                f"parameter, got {key!r} = {reason!r}"
            )


def _build(d: dict[str, Any], reconstructed: dict[str, str]) -> StudyCase:
    """Build a validated StudyCase from nested plain values."""
    _check_values(d, reconstructed)
    sim = Simulation(**{k: float(v) for k, v in d["simulation"].items()})
    sc = d["spacecraft"]
    spacecraft = Spacecraft(
        inertia_kg_m2=_array(sc["inertia_kg_m2"], (3, 3)),
        mass_kg=float(sc["mass_kg"]),
        disturbance_torque_Nm=_array(sc["disturbance_torque_Nm"], (3,)),
        initial_quaternion=_array(sc["initial_quaternion"], (4,)),
        initial_rate_rad_s=_array(sc["initial_rate_rad_s"], (3,)),
    )
    w = dict(d["wheels"])
    w["initial_speed_rad_s"] = _array(w["initial_speed_rad_s"], (4,))
    wheels = Wheels(**{k: (v if isinstance(v, np.ndarray) else float(v)) for k, v in w.items()})
    t = d["thrusters"]
    n_thr = len(t["max_thrust_N"])
    raw_dirs = t["force_directions"]
    dirs = (
        _array(raw_dirs, (n_thr, 3))
        if all(isinstance(v, (int, float)) for row in raw_dirs for v in row)
        else _directions(raw_dirs, float(t["cant_deg"]))
    )
    dirs = dirs / np.linalg.norm(dirs, axis=1, keepdims=True)
    dirs.flags.writeable = False
    thrusters = Thrusters(
        max_thrust_N=_array(t["max_thrust_N"], (n_thr,)),
        positions_m=_array(t["positions_m"], (n_thr, 3)),
        force_directions=dirs,
        cant_deg=float(t["cant_deg"]),
        force_noise_N=float(t["force_noise_N"]),
        cycle_s=float(t["cycle_s"]),
        on_time_quantum_s=float(t["on_time_quantum_s"]),
    )
    s = d["sensors"]
    sensors = Sensors(
        star_tracker_count=int(s["star_tracker_count"]),
        star_tracker_noise_rad=_array(s["star_tracker_noise_rad"], (3,)),
        rmu_noise_rad_s=float(s["rmu_noise_rad_s"]),
        tachometer_noise_rad_s=float(s["tachometer_noise_rad_s"]),
    )
    g = d["guidance"]
    slews = tuple(
        Slew(
            start_s=float(sl["start_s"]),
            axes=str(sl["axes"]),
            angles_deg=tuple(float(a) for a in sl["angles_deg"]),
        )
        for sl in g["slews"]
    )
    guidance = Guidance(
        torque_budget_Nm=float(g["torque_budget_Nm"]),
        slews=slews,
        sun_direction_inertial=_array(g["sun_direction_inertial"], (3,)),
        sun_exclusion_deg=float(g["sun_exclusion_deg"]),
    )
    controller = ControllerSpec(**{k: float(v) for k, v in d["controller"].items()})
    faults = FaultRanges(
        **{k: (float(v[0]), float(v[1])) for k, v in d["faults"].items()}  # type: ignore[arg-type]
    )
    uncertainty = UncertaintySpec(**{k: float(v) for k, v in d["uncertainty"].items()})
    fd = dict(d["fdi"])
    fd["threshold_rate"] = tuple(float(v) for v in fd["threshold_rate"])
    fdi = FdiSpec(**{k: (v if isinstance(v, tuple) else float(v)) for k, v in fd.items()})
    return StudyCase(
        simulation=sim,
        spacecraft=spacecraft,
        wheels=wheels,
        thrusters=thrusters,
        sensors=sensors,
        guidance=guidance,
        controller=controller,
        faults=faults,
        uncertainty=uncertainty,
        fdi=fdi,
        reconstructed=reconstructed,
    )


#: Folder of the shipped variants of the study case (``<name>.toml``).
VARIANTS_DIR = "data/variants"


def case_variants() -> dict[str, str]:
    """The shipped variants of the study case, with their descriptions.

    A variant keeps earlier values of the study case reachable after the default
    changed (e.g. a reconstruction revised on the thesis' evidence), so that every
    earlier result can be reproduced: ``load_case(variant=name)``. Its file holds the
    changes against today's default and the fingerprint of the case they give.

    Returns
    -------
    dict
        ``name -> description``, sorted by name.
    """
    folder = resources.files("aocs").joinpath(VARIANTS_DIR)
    if not folder.is_dir():
        return {}
    out = {}
    for entry in sorted(folder.iterdir(), key=lambda e: e.name):
        if entry.name.endswith(".toml"):
            raw = tomllib.loads(entry.read_text())
            out[entry.name.removesuffix(".toml")] = str(raw["variant"]["description"])
    return out


def _variant(name: str) -> StudyCase:
    variants = case_variants()
    if name not in variants:
        raise ValueError(
            f"unknown study-case variant {name!r}; allowed: {', '.join(variants) or '(none)'}"
        )
    text = resources.files("aocs").joinpath(VARIANTS_DIR, f"{name}.toml").read_text()
    raw = tomllib.loads(text)
    case = load_case().with_values(raw.get("changes", {}))
    expected = str(raw["variant"]["case_fingerprint"])
    if case.fingerprint() != expected:
        raise ValueError(
            f"study-case variant {name!r} no longer gives the case it was made for "
            f"(fingerprint {case.fingerprint()[:16]}, recorded {expected[:16]}): the default "
            "case changed after it; rewrite its [changes] against the new default"
        )
    return case


def load_case(path: str | Path | None = None, variant: str | None = None) -> StudyCase:
    """Load a study case from a TOML parameter file, or a shipped variant.

    Parameters
    ----------
    path : str or Path, optional
        A parameter file in the format of the shipped ``aocs/data/study_case.toml``;
        the shipped study case when omitted.
    variant : str, optional
        A shipped variant of the study case (:func:`case_variants`), e.g. the values of
        an earlier study; not together with ``path``.

    Returns
    -------
    StudyCase
        The frozen, validated parameters.

    Raises
    ------
    ValueError
        For a missing or unknown section or key, or a value outside its physical domain,
        naming the key, the allowed domain and the value (see
        :meth:`StudyCase.with_values`); for an unknown variant (naming the shipped ones),
        or ``path`` and ``variant`` together.

    Examples
    --------
    >>> from aocs import load_case
    >>> load_case().thrusters.count
    12
    """
    if variant is not None:
        if path is not None:
            raise ValueError("give a path or a variant, not both")
        return _variant(str(variant))
    if path is None:
        text = resources.files("aocs").joinpath("data/study_case.toml").read_text()
    else:
        text = Path(path).read_text()
    raw = tomllib.loads(text)
    reconstructed = dict(raw.pop("reconstructed", {}))
    return _build(raw, reconstructed)
