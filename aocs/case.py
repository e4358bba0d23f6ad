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
            Hex SHA-256 of the canonical JSON of the values.
        """
        d = self.to_dict()
        if sections is not None:
            d = {k: d[k] for k in sections}
        text = json.dumps(d, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()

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
            If a key does not name a parameter; the message lists the allowed keys.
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


def _build(d: dict[str, Any], reconstructed: dict[str, str]) -> StudyCase:
    """Build a validated StudyCase from nested plain values."""
    sim = Simulation(**{k: float(v) for k, v in d["simulation"].items()})
    if not (sim.dt_s > 0 and sim.t_end_s > 0):
        raise ValueError("simulation.dt_s and simulation.t_end_s must be positive")
    sc = d["spacecraft"]
    spacecraft = Spacecraft(
        inertia_kg_m2=_array(sc["inertia_kg_m2"], (3, 3)),
        mass_kg=float(sc["mass_kg"]),
        disturbance_torque_Nm=_array(sc["disturbance_torque_Nm"], (3,)),
        initial_quaternion=_array(sc["initial_quaternion"], (4,)),
        initial_rate_rad_s=_array(sc["initial_rate_rad_s"], (3,)),
    )
    if not np.all(np.linalg.eigvalsh(spacecraft.inertia_kg_m2) > 0):
        raise ValueError("spacecraft.inertia_kg_m2 must be positive definite")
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
    for sl in slews:
        if len(sl.axes) != len(sl.angles_deg) or set(sl.axes) - set("XYZ"):
            raise ValueError("each slew needs one angle per axis letter, axes from 'XYZ'")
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
    if len(fd["threshold_rate"]) != 3:
        raise ValueError("fdi.threshold_rate needs three values (x, y, z)")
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


def load_case(path: str | Path | None = None) -> StudyCase:
    """Load a study case from a TOML parameter file.

    Parameters
    ----------
    path : str or Path, optional
        A parameter file in the format of the shipped ``aocs/data/study_case.toml``;
        the shipped study case when omitted.

    Returns
    -------
    StudyCase
        The frozen, validated parameters.

    Examples
    --------
    >>> from aocs import load_case
    >>> load_case().thrusters.count
    12
    """
    if path is None:
        text = resources.files("aocs").joinpath("data/study_case.toml").read_text()
    else:
        text = Path(path).read_text()
    raw = tomllib.loads(text)
    reconstructed = dict(raw.pop("reconstructed", {}))
    return _build(raw, reconstructed)
