"""Study-case figures (chapter 3, 5.2, App. B.1): layout, RCS envelope, guidance, RCS V&V.

Every figure function returns a :class:`matplotlib.figure.Figure`; :func:`report_figures`
returns them all keyed by file stem. The data behind the figures come from the package
(this module computes none of the RCS model itself):

- the layout (no thesis figure; stem ``study_case_layout``) from
  :attr:`aocs.StudyCase.thrusters` (positions r_i, force directions f_i) and
  :attr:`aocs.model.case.Wheels.axes` (pyramid spin axes, the matrix M of 5.2);
- Fig. 5.4 from :func:`aocs.model.rcs.torque_envelope`;
- Fig. 5.5 from :func:`aocs.model.rcs.torque_polygons`: the exact polytope of cycle-mean
  torques of the thruster set with on-times in [0, cycle] (the zonotope of the torque
  columns of :func:`aocs.model.rcs.thrust_matrix`), with and without the zero-net-force
  condition under which the RCS is operated, projected on and cut by the body planes;
- Fig. 5.6 from :func:`aocs.model.guidance.guidance_profile`;
- Figs. B.1-B.6 from :func:`rcs_vv_cycles`, the three tests of Table B.1 built with
  :func:`aocs.model.rcs.deliver_cycles` (the RCS command algorithm, LP + quantiser, driven
  through the thruster equipment model (3.7)-(3.9) step by step) and
  :func:`aocs.model.rcs.monte_carlo_cycles`, with the errors of
  :func:`aocs.model.rcs.verification_errors` and :func:`aocs.model.rcs.verification_summary`.

Examples
--------
>>> from aocs.plotting.study_case import rcs_vv_cycles
>>> tests = rcs_vv_cycles(seed=1, n_vv_runs=5, n_cycles=2)
>>> {name: cycles.n_cycles for name, cycles in tests.items()}
{'individual': 1, 'multiple': 2, 'monte_carlo': 5}
"""

from __future__ import annotations

import math
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from matplotlib.figure import Figure
from matplotlib.ticker import MaxNLocator

from aocs import thesis
from aocs._validate import Integer, check_parameters
from aocs.core.quaternion import quats_to_euler_xyz
from aocs.model.case import StudyCase, load_case
from aocs.model.guidance import guidance_profile
from aocs.model.rcs import (
    TORQUE_PLANES,
    VV_INDIVIDUAL_COMMAND,
    VV_THRESHOLD_PCT,
    DeliveredCycles,
    deliver_cycles,
    monte_carlo_cycles,
    random_commands,
    torque_envelope,
    torque_polygons,
    verification_errors,
    verification_summary,
)

__all__ = [
    "parameter_table",
    "thruster_table",
    "rcs_vv_cycles",
    "study_case_layout",
    "rcs_torque_per_axis",
    "rcs_torque_envelope",
    "guidance_attitude",
    "rcs_thruster_forces",
    "rcs_cycle_comparison",
    "rcs_cycles_comparison",
    "rcs_vv_runs",
    "rcs_vv_errors",
    "report_figures",
]

_AXES = ("X", "Y", "Z")
_AXIS_STYLE = (
    {"color": "C0", "linestyle": "-", "marker": "o"},
    {"color": "C1", "linestyle": "--", "marker": "s"},
    {"color": "C2", "linestyle": ":", "marker": "^"},
)
_SLEW_SHADE = {"color": "0.85", "zorder": 0}
# Units of the parameter tables, from the key-name suffixes of aocs/data/study_case.toml.
_UNIT_SUFFIXES = (
    ("_kg_m2", "kg m^2"),
    ("_rad_s", "rad/s"),
    ("_Nms", "N m s"),
    ("_Nm", "N m"),
    ("_N", "N"),
    ("_kg", "kg"),
    ("_deg", "deg"),
    ("_rad", "rad"),
    ("_m", "m"),
    ("_s", "s"),
)
_SPECIAL_UNITS = {"wheels.viscous_friction_Nm": "N m (rad/s)^-p"}


def _case(case: StudyCase | None) -> StudyCase:
    return load_case() if case is None else case


# ----------------------------------------------------------------------------------------
# Parameter tables (5.2, Table 5.1)
# ----------------------------------------------------------------------------------------


def _unit(key: str) -> str:
    if key in _SPECIAL_UNITS:
        return _SPECIAL_UNITS[key]
    name = key.partition(".")[2]
    for suffix, unit in _UNIT_SUFFIXES:
        if name.endswith(suffix):
            return unit
    return "-"


def _format_value(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    if isinstance(value, (list, tuple)):
        if value and isinstance(value[0], dict):  # the slews
            return "; ".join(
                f"{v['start_s']:g} s: "
                + " ".join(f"{a}{d:+g}" for a, d in zip(v["axes"], v["angles_deg"], strict=True))
                for v in value
            )
        return "[" + ", ".join(_format_value(v) for v in value) + "]"
    return str(value)


def parameter_table(
    case: StudyCase | None = None,
    sections: tuple[str, ...] = ("spacecraft", "wheels", "thrusters", "sensors", "guidance"),
) -> pd.DataFrame:
    """Parameters of the study case with units and reconstruction marks (5.2, Table 5.1).

    Parameters
    ----------
    case : StudyCase, optional
        The study case (:func:`aocs.load_case` when omitted).
    sections : tuple of str, optional
        Parameter groups of :meth:`aocs.StudyCase.to_dict` to list. The per-thruster
        arrays (thrust, positions, directions) are summarised here and tabulated by
        :func:`thruster_table`.

    Returns
    -------
    pandas.DataFrame
        Index ``parameter`` (``"section.key"``, the name :meth:`StudyCase.with_values`
        takes); columns ``value`` (formatted), ``unit``, ``reconstructed`` (bool: the
        thesis text lost the value, see ``case.reconstructed``) and ``reason`` (the
        reconstruction's one-line reason, empty otherwise).

    Raises
    ------
    ValueError
        If a section is not a parameter group of the study case.

    Examples
    --------
    >>> from aocs.plotting.study_case import parameter_table
    >>> t = parameter_table()
    >>> t.loc["wheels.tilt_deg", ["value", "unit"]].tolist()
    ['15', 'deg']
    >>> bool(t.loc["wheels.tilt_deg", "reconstructed"])
    False
    >>> bool(t.loc["thrusters.on_time_quantum_s", "reconstructed"])
    True
    """
    case = _case(case)
    d = case.to_dict()
    unknown = [s for s in sections if s not in d]
    if unknown:
        raise ValueError(f"unknown sections {unknown}; allowed: {', '.join(d)}")
    rows = []
    for section in sections:
        for name, value in d[section].items():
            key = f"{section}.{name}"
            if section == "thrusters" and name in ("positions_m", "force_directions"):
                value = f"{len(value)} rows, see the thruster table"
            reason = case.reconstructed.get(key, "")
            rows.append((key, _format_value(value), _unit(key), bool(reason), reason))
    frame = pd.DataFrame(rows, columns=["parameter", "value", "unit", "reconstructed", "reason"])
    return frame.set_index("parameter")


def thruster_table(case: StudyCase | None = None) -> pd.DataFrame:
    """Per-thruster parameters: thrust, position, force direction, torque arm (5.2, 3.7).

    Parameters
    ----------
    case : StudyCase, optional
        The study case (:func:`aocs.load_case` when omitted).

    Returns
    -------
    pandas.DataFrame
        Index ``thruster`` 1-12; columns ``F_max [N]``, ``r_x [m]`` ... ``r_z [m]``,
        ``f_x [-]`` ... ``f_z [-]`` (unit force direction) and ``(r x f)_x [m]`` ...
        (torque arm per newton). Columns whose values are reconstructions (the thesis
        gives no thruster geometry) end in ``" (R)"``; ``frame.attrs["reconstructed"]``
        lists the reconstructed keys with their reasons.

    Examples
    --------
    >>> from aocs.plotting.study_case import thruster_table
    >>> t = thruster_table()
    >>> t.shape, float(t.loc[4, "F_max [N]"])
    ((12, 10), 1.3)
    """
    case = _case(case)
    thr = case.thrusters
    rec = case.reconstructed

    def mark(name: str, key: str) -> str:
        return f"{name} (R)" if f"thrusters.{key}" in rec else name

    data: dict[str, np.ndarray] = {mark("F_max [N]", "max_thrust_N"): thr.max_thrust_N}
    for j, ax in enumerate("xyz"):
        data[mark(f"r_{ax} [m]", "positions_m")] = thr.positions_m[:, j]
    for j, ax in enumerate("xyz"):
        data[mark(f"f_{ax} [-]", "force_directions")] = thr.force_directions[:, j]
    arms = thr.torque_directions
    geometry_rec = "thrusters.positions_m" in rec or "thrusters.force_directions" in rec
    for j, ax in enumerate("xyz"):
        data[f"(r x f)_{ax} [m]" + (" (R)" if geometry_rec else "")] = arms[:, j]
    frame = pd.DataFrame(data, index=pd.Index(np.arange(1, thr.count + 1), name="thruster"))
    frame.attrs["reconstructed"] = {k: v for k, v in rec.items() if k.startswith("thrusters.")}
    return frame


# ----------------------------------------------------------------------------------------
# The RCS V&V tests shown in the report (App. B.1, Table B.1)
# ----------------------------------------------------------------------------------------


def rcs_vv_cycles(
    case: StudyCase | None = None,
    *,
    seed: int = 2019,
    n_vv_runs: int = 50,
    n_cycles: int = 10,
) -> dict[str, DeliveredCycles]:
    """The three RCS V&V tests of App. B.1 (Table B.1), seeded.

    ``numpy.random.SeedSequence(seed)`` is spawned into three children, one per test, so
    that changing the size of one test leaves the others unchanged.

    Parameters
    ----------
    case : StudyCase, optional
        The study case (:func:`aocs.load_case` when omitted).
    seed : int, optional
        Seed of the commands and the thrust noise.
    n_vv_runs : int, optional
        Random commands of the Monte Carlo test shown in Figs. B.5-B.6 (the thesis: 50 of
        its 10 000).
    n_cycles : int, optional
        Cycles of the multiple test (Table B.1: 10).

    Returns
    -------
    dict of str to DeliveredCycles
        ``"individual"`` (B.1.1: the command :data:`aocs.model.rcs.VV_INDIVIDUAL_COMMAND`
        through :func:`aocs.model.rcs.deliver_cycles`, thrust noise from child 0),
        ``"multiple"`` (B.1.2: ``n_cycles`` commands of :func:`aocs.model.rcs.random_commands`
        and their noise from child 1), ``"monte_carlo"`` (B.1.3:
        :func:`aocs.model.rcs.monte_carlo_cycles` of ``n_vv_runs`` with child 2).

    Raises
    ------
    ValueError
        If ``seed``, ``n_vv_runs`` or ``n_cycles`` is not a valid integer.
    """
    checked = check_parameters(
        locals(), {"seed": Integer(0), "n_vv_runs": Integer(1), "n_cycles": Integer(1)}
    )
    seed, n_vv_runs, n_cycles = checked["seed"], checked["n_vv_runs"], checked["n_cycles"]
    case = _case(case)
    individual, multiple, monte_carlo = np.random.SeedSequence(seed).spawn(3)
    rng = np.random.default_rng(multiple)
    return {
        "individual": deliver_cycles(
            VV_INDIVIDUAL_COMMAND, case, rng=np.random.default_rng(individual)
        ),
        "multiple": deliver_cycles(random_commands(n_cycles, rng), case, rng=rng),
        "monte_carlo": monte_carlo_cycles(n_vv_runs, case, seed=monte_carlo),
    }


# ----------------------------------------------------------------------------------------
# Figures
# ----------------------------------------------------------------------------------------


def _body_axes_3d(ax: Any, length: float) -> None:
    """Body axes X, Y, Z from the CoM as black arrows with labels."""
    for j, name in enumerate(_AXES):
        e = np.zeros(3)
        e[j] = length
        ax.quiver(0, 0, 0, *e, color="k", linewidth=1.5, arrow_length_ratio=0.08)
        ax.text(*(1.08 * e), f"$\\mathbf{{{name}}}_B$", color="k", fontsize=10)


def study_case_layout(case: StudyCase | None = None) -> Figure:
    """Spacecraft actuator layout in 3-D: thrusters and wheel pyramid (5.2, Table 5.1).

    The thesis has no figure of the layout (its thruster geometry is not given; ours is
    reconstructed, ``aocs/data/study_case.toml``); the report stem is
    ``study_case_layout``.

    Parameters
    ----------
    case : StudyCase, optional
        The study case (:func:`aocs.load_case` when omitted).

    Returns
    -------
    matplotlib.figure.Figure
        (a) the 12 thrusters: positions r_i (markers) and force directions f_i (arrows of
        0.5 m; the nozzle points the other way), numbered at ``r_i + 0.6 f_i``; (b) the
        four wheel spin axes m_i (columns of M, 5.2), unit arrows numbered at
        ``1.15 m_i``; both with the body axes.
    """
    case = _case(case)
    thr = case.thrusters
    pos = np.asarray(thr.positions_m)
    dirs = np.asarray(thr.force_directions)
    fig = plt.figure(figsize=(11, 5.2))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    arrow = 0.5
    ax.plot(*pos.T, linestyle="none", marker="o", color="C0", label="thruster position")
    ax.quiver(
        *pos.T, *(arrow * dirs).T, color="C3", arrow_length_ratio=0.25, label="force direction"
    )
    for i in range(thr.count):
        ax.text(*(pos[i] + 1.2 * arrow * dirs[i]), str(i + 1), fontsize=9, color="C3")
    _body_axes_3d(ax, 1.0)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_box_aspect(np.ptp(np.vstack([pos, pos + arrow * dirs, np.eye(3)]), axis=0))
    ax.set_title(f"(a) {thr.count} thrusters, cant {thr.cant_deg:g} deg", fontsize=10)
    ax.legend(fontsize=8, loc="upper left")
    axw = fig.add_subplot(1, 2, 2, projection="3d")
    m = np.asarray(case.wheels.axes)
    axw.quiver(*np.zeros((3, 4)), *m, color="C2", arrow_length_ratio=0.12, label="spin axis")
    for i in range(m.shape[1]):
        axw.text(*(1.15 * m[:, i]), f"RW{i + 1}", fontsize=9, color="C2")
    _body_axes_3d(axw, 1.0)
    axw.set_xlabel("x [-]")
    axw.set_ylabel("y [-]")
    axw.set_zlabel("z [-]")
    axw.set_xlim(-1.1, 1.1)
    axw.set_ylim(-1.1, 1.1)
    axw.set_zlim(0.0, 1.1)
    axw.set_box_aspect((2.2, 2.2, 1.1))
    axw.set_title(f"(b) 4 wheels, pyramid tilt {case.wheels.tilt_deg:g} deg", fontsize=10)
    axw.legend(fontsize=8, loc="upper left")
    fig.suptitle("Study-case actuator layout (body frame, origin at the CoM)")
    fig.tight_layout()
    return fig


def rcs_torque_per_axis(case: StudyCase | None = None) -> Figure:
    r"""Maximum, minimum and limiting RCS torque per axis (Fig. 5.4).

    Maximum and minimum are the largest positive and most negative pure torque on the
    axis with zero net force (:func:`aocs.model.rcs.torque_envelope`, cycle means); the
    limiting torque is the smaller of the two magnitudes, the torque the AOCS can
    require in either sense on that axis.

    Parameters
    ----------
    case : StudyCase, optional
        The study case (:func:`aocs.load_case` when omitted).

    Returns
    -------
    matplotlib.figure.Figure
        One axes: per body axis a bar up to the maximum (hatched ``//``), one down to
        the minimum (``\\``), and a band ±limiting (``xx``), with the values written.
    """
    env = torque_envelope(_case(case).thrusters)
    pos = env["positive_Nm"].to_numpy()
    neg = env["negative_Nm"].to_numpy()
    lim = np.minimum(pos, -neg)
    x = np.arange(3)
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    w = 0.26
    ax.bar(x - w, pos, w, label="max positive", color="C0", hatch="//", edgecolor="k")
    ax.bar(x, neg, w, label="max negative", color="C1", hatch="\\\\", edgecolor="k")
    ax.bar(
        x + w,
        2 * lim,
        w,
        bottom=-lim,
        label="limiting (±)",
        color="0.8",
        hatch="xx",
        edgecolor="k",
    )
    for xi, p, n_, li in zip(x, pos, neg, lim, strict=True):
        ax.text(xi - w, p + 0.05, f"{p:.2f}", ha="center", va="bottom", fontsize=8)
        ax.text(xi, n_ - 0.05, f"{n_:.2f}", ha="center", va="top", fontsize=8)
        ax.text(xi + w, li + 0.05, f"±{li:.2f}", ha="center", va="bottom", fontsize=8)
    ax.axhline(0.0, color="k", linewidth=0.8)
    ax.set_xticks(x, [f"axis {a}" for a in _AXES])
    ax.set_ylabel("torque [N m]")
    ax.set_xlabel("body axis [-]")
    top = float(max(pos.max(), -neg.min()))
    ax.set_ylim(-1.25 * top, 1.25 * top)
    ax.legend(fontsize=8, ncol=3, loc="upper center")
    ax.set_title("RCS pure torque per axis (zero net force, cycle mean)", fontsize=10)
    fig.tight_layout()
    return fig


def rcs_torque_envelope(case: StudyCase | None = None) -> Figure:
    """RCS torque envelope in the x-y, x-z and z-y planes (Fig. 5.5).

    Parameters
    ----------
    case : StudyCase, optional
        The study case (:func:`aocs.load_case` when omitted).

    Returns
    -------
    matplotlib.figure.Figure
        Three panels (planes of :data:`aocs.model.rcs.TORQUE_PLANES`), each with the closed
        polygons of :func:`aocs.model.rcs.torque_polygons`: zero net force and no torque on the
        third axis ("isolated plane", solid), zero net force and any third-axis torque
        ("all axes", dashed), and the thrusters alone with any net force (dotted), plus
        the per-axis limits of Fig. 5.4 (markers).
    """
    case = _case(case)
    poly = torque_polygons(case.thrusters)
    env = torque_envelope(case.thrusters)
    styles = (
        ("section", "zero force, third axis 0 (isolated plane)", {"color": "C0", "ls": "-"}),
        (
            "projection",
            "zero force, any third-axis torque (all axes)",
            {"color": "C1", "ls": "--"},
        ),
        ("zonotope", "thrusters alone, any net force", {"color": "0.4", "ls": ":"}),
    )
    fig, axes = plt.subplots(1, 3, figsize=(13, 5.0))
    for ax, (name, h, v, _c) in zip(axes, TORQUE_PLANES, strict=True):
        for key, label, style in styles:
            p = poly[name][key]
            closed = np.vstack([p, p[:1]])
            ax.plot(closed[:, 0], closed[:, 1], label=label, linewidth=1.4, **style)
        limits = []
        for j, col in ((h, 0), (v, 1)):
            for value in env.iloc[j].to_numpy():
                pt = [0.0, 0.0]
                pt[col] = value
                limits.append(pt)
        lp = np.array(limits)
        ax.plot(
            lp[:, 0],
            lp[:, 1],
            linestyle="none",
            marker="D",
            color="k",
            markersize=5,
            label="per-axis limit (Fig. 5.4)",
        )
        ax.axhline(0.0, color="k", linewidth=0.5)
        ax.axvline(0.0, color="k", linewidth=0.5)
        ax.set_xlabel(f"torque {_AXES[h]} [N m]")
        ax.set_ylabel(f"torque {_AXES[v]} [N m]")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"{name.upper()} plane", fontsize=10)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, loc="lower center", ncol=2)
    fig.suptitle("RCS torque envelope (cycle-mean torque, on-times within [0, 3 s])")
    fig.tight_layout(rect=(0.0, 0.1, 1.0, 1.0))
    return fig


def guidance_attitude(case: StudyCase | None = None, stride: int = 10) -> Figure:
    """Reference attitude, rate and Sun angle of the scenario (Fig. 5.6).

    Parameters
    ----------
    case : StudyCase, optional
        The study case (:func:`aocs.load_case` when omitted).
    stride : int, optional
        Plot every ``stride``-th sample of the 0.1-s profile (10: one a second; the
        slews last hundreds of seconds).

    Returns
    -------
    matplotlib.figure.Figure
        Three panels on a common time axis, slew windows shaded grey: (a) intrinsic
        X-Y-Z Euler angles of the reference attitude [deg] (the thesis' Fig. 5.6), (b) the
        reference body rates [deg/s], (c) the angle between body +Z and the Sun [deg]
        with the exclusion limit and its forbidden region hatched.

    Raises
    ------
    ValueError
        If ``stride`` is not a positive integer.
    """
    stride = check_parameters({"stride": stride}, {"stride": Integer(1)})["stride"]
    case = _case(case)
    profile = guidance_profile(case)
    t = profile.t_s[::stride]
    q = np.ascontiguousarray(profile.q_ref[::stride])
    euler = np.degrees(quats_to_euler_xyz(q))
    rate = np.degrees(profile.omega_ref[::stride])
    sun = profile.sun_angle_deg()[::stride]
    limit = case.guidance.sun_exclusion_deg
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    every = max(1, len(t) // 18)
    for j, name in enumerate(_AXES):
        axes[0].plot(t, euler[:, j], label=name, markevery=every, markersize=4, **_AXIS_STYLE[j])
        axes[1].plot(t, rate[:, j], label=name, markevery=every, markersize=4, **_AXIS_STYLE[j])
    axes[2].plot(t, sun, color="C4", label="body +Z to Sun")
    axes[2].axhline(limit, color="C3", linestyle="--", label=f"exclusion limit {limit:g} deg")
    axes[2].axhspan(0.0, limit, facecolor="none", edgecolor="C3", hatch="//", linewidth=0.0)
    for ax in axes:
        for k, (start, end) in enumerate(profile.slew_windows()):
            ax.axvspan(start, end, label="slew" if k == 0 else None, gid="slew", **_SLEW_SHADE)
        ax.grid(True, linewidth=0.3)
    axes[0].set_ylabel("Euler angle [deg]")
    axes[1].set_ylabel("body rate [deg/s]")
    axes[2].set_ylabel("Sun angle [deg]")
    axes[2].set_xlabel("time [s]")
    axes[2].set_ylim(0.0, 180.0)
    axes[0].legend(fontsize=8, ncol=4, loc="lower left")
    axes[1].legend(fontsize=8, ncol=4, loc="lower left")
    axes[2].legend(fontsize=8, ncol=3, loc="upper right")
    axes[0].set_title("(a) reference attitude, intrinsic X-Y-Z Euler angles", fontsize=10)
    axes[1].set_title("(b) reference body rate", fontsize=10)
    axes[2].set_title("(c) Sun angle of body +Z and its constraint", fontsize=10)
    fig.tight_layout()
    return fig


def rcs_thruster_forces(cycles: DeliveredCycles, title: str | None = None) -> Figure:
    """Delivered force of each thruster at each step (Figs. B.1 single, B.3 multiple).

    Parameters
    ----------
    cycles : DeliveredCycles
        From :func:`aocs.model.rcs.deliver_cycles` (one cycle: Fig. B.1; several: Fig. B.3).
    title : str, optional
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
        A 4 x 3 grid, panel i the force ``(F_i + η_i) ū_i`` of thruster i over the steps
        of all cycles (a stair per 0.1-s step, ``ax.stairs``) with its maximum F_i as a
        dashed red line; cycle boundaries dotted.
    """
    n_thr = cycles.thrust_N.shape[2]
    force = cycles.thrust_N.reshape(-1, n_thr)
    edges = np.arange(force.shape[0] + 1)
    rows = int(math.ceil(n_thr / 3))
    fig, axes = plt.subplots(rows, 3, figsize=(10, 1.9 * rows + 0.8), sharex=True, sharey=True)
    top = 1.15 * float(cycles.max_thrust_N.max())
    for i, ax in enumerate(axes.flat):
        if i >= n_thr:
            ax.set_visible(False)
            continue
        ax.stairs(force[:, i], edges, color="C0", linewidth=1.2, label="delivered")
        ax.axhline(
            cycles.max_thrust_N[i], color="C3", linestyle="--", linewidth=1.0, label="F_max"
        )
        for b in range(1, cycles.n_cycles):
            ax.axvline(b * cycles.steps_per_cycle, color="0.6", linestyle=":", linewidth=0.8)
        ax.set_ylim(0.0, top)
        ax.set_ylabel(f"thruster {i + 1} [N]")
        if i >= n_thr - 3:
            ax.set_xlabel("time step [-]")
    axes.flat[0].legend(fontsize=8, loc="upper right")
    n = cycles.n_cycles
    default = f"Delivered force per thruster, {n} RCS cycle{'s' if n > 1 else ''}"
    fig.suptitle(title or default)
    fig.tight_layout()
    return fig


def rcs_cycle_comparison(cycles: DeliveredCycles, index: int = 0) -> Figure:
    """Commanded versus delivered force and torque of one RCS cycle (Fig. B.2).

    Parameters
    ----------
    cycles : DeliveredCycles
        From :func:`aocs.model.rcs.deliver_cycles`.
    index : int, optional
        0-based cycle to show.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels, torque (top) and force (bottom): per axis a commanded bar (plain) and
        a delivered bar (hatched), the difference written above each pair.

    Raises
    ------
    ValueError
        If ``index`` is not a cycle of ``cycles``.
    """
    index = check_parameters({"index": index}, {"index": Integer(0)})["index"]
    if index >= cycles.n_cycles:  # the upper bound is the data's
        raise ValueError(f"index must be in [0, {cycles.n_cycles - 1}], got {index!r}")
    cmd = cycles.commands[index]
    dlv = cycles.delivered[index]
    fig, axes = plt.subplots(2, 1, figsize=(6.5, 6))
    x = np.arange(3)
    w = 0.36
    for ax, sl, label, unit in (
        (axes[0], slice(3, 6), "torque", "N m"),
        (axes[1], slice(0, 3), "force", "N"),
    ):
        ax.bar(x - w / 2, cmd[sl], w, label=f"commanded {label}", color="C0", edgecolor="k")
        ax.bar(
            x + w / 2,
            dlv[sl],
            w,
            label=f"delivered {label}",
            color="C1",
            hatch="//",
            edgecolor="k",
        )
        ax.axhline(0.0, color="k", linewidth=0.8)
        span = max(float(np.abs(np.r_[cmd[sl], dlv[sl]]).max()), 1e-12)
        for xi, c, d in zip(x, cmd[sl], dlv[sl], strict=True):
            ax.text(
                xi,
                max(c, d, 0.0) + 0.04 * span,
                f"Δ = {d - c:.1e} {unit}",
                ha="center",
                va="bottom",
                fontsize=8,
            )
        ax.set_ylim(-1.3 * span, 1.3 * span)
        ax.set_xticks(x, [f"axis {a}" for a in _AXES])
        ax.set_ylabel(f"{label} [{unit}]")
        ax.legend(fontsize=8, loc="lower right")
    axes[0].set_title(f"RCS cycle {index + 1}: commanded vs delivered", fontsize=10)
    fig.tight_layout()
    return fig


def rcs_cycles_comparison(cycles: DeliveredCycles) -> Figure:
    """Commanded versus delivered forces and torques over several cycles (Fig. B.4).

    Parameters
    ----------
    cycles : DeliveredCycles
        From :func:`aocs.model.rcs.deliver_cycles` with several random commands (Table B.1:
        10).

    Returns
    -------
    matplotlib.figure.Figure
        A 3 x 2 grid: force (left) and torque (right) about X, Y, Z (rows) against the
        cycle number; commanded as circles, delivered as crosses.
    """
    n = np.arange(1, cycles.n_cycles + 1)
    fig, axes = plt.subplots(3, 2, figsize=(10, 7), sharex=True)
    for j, a in enumerate(_AXES):
        for col, (off, label, unit) in enumerate(((0, "force", "N"), (3, "torque", "N m"))):
            ax = axes[j, col]
            ax.plot(
                n,
                cycles.commands[:, off + j],
                linestyle="-",
                marker="o",
                color="C0",
                label="commanded",
            )
            ax.plot(
                n,
                cycles.delivered[:, off + j],
                linestyle="--",
                marker="x",
                color="C1",
                markersize=8,
                label="delivered",
            )
            ax.set_ylabel(f"{label} {a} [{unit}]")
            ax.grid(True, linewidth=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("RCS cycle [-]")
        ax.xaxis.set_major_locator(MaxNLocator(integer=True))  # cycle numbers, no 2.5
    axes[0, 0].legend(fontsize=8)
    axes[0, 0].set_title("(a) forces", fontsize=10)
    axes[0, 1].set_title("(b) torques", fontsize=10)
    fig.tight_layout()
    return fig


def rcs_vv_runs(cycles: DeliveredCycles) -> Figure:
    """Commanded versus delivered and relative errors of the V&V runs (Fig. B.5).

    Parameters
    ----------
    cycles : DeliveredCycles
        From :func:`aocs.model.rcs.monte_carlo_cycles` (the thesis shows 50 runs).

    Returns
    -------
    matplotlib.figure.Figure
        A 3 x 2 grid, force (left) and torque (right) per axis (rows) against the run
        number: commanded (circles) and delivered (crosses) on the left scale, the
        relative error of :func:`aocs.model.rcs.verification_errors` [%] as triangles on a
        right-hand twin axis (12 axes in all; ``fig.axes[:6]`` are the main ones,
        row-major); the legend is the figure's, below the panels.
    """
    table = verification_errors(cycles)
    n = table.index.to_numpy()
    fig, axes = plt.subplots(3, 2, figsize=(11, 7.5), sharex=True)
    twins = []
    for j, a in enumerate(_AXES):
        for col, (label, unit) in enumerate((("force", "N"), ("torque", "N m"))):
            ax = axes[j, col]
            suffix = f"{label}_{a.lower()}_{'N' if label == 'force' else 'Nm'}"
            ax.plot(
                n,
                table[f"cmd_{suffix}"],
                linestyle="none",
                marker="o",
                color="C0",
                label="commanded",
            )
            ax.plot(
                n,
                table[f"del_{suffix}"],
                linestyle="none",
                marker="x",
                color="C1",
                markersize=7,
                label="delivered",
            )
            ax.set_ylabel(f"{label} {a} [{unit}]")
            tw = ax.twinx()
            tw.plot(
                n,
                table[f"rel_err_{label}_{a.lower()}_pct"],
                linestyle="none",
                marker="^",
                color="C2",
                markersize=4,
                label="relative error",
            )
            tw.set_ylabel("rel. error [%]", color="C2")
            twins.append(tw)
    for ax in axes[-1]:
        ax.set_xlabel("run [-]")
    h1, l1 = axes[0, 0].get_legend_handles_labels()
    h2, l2 = twins[0].get_legend_handles_labels()
    # below the panels: 50 runs fill every panel, any legend inside would hide some
    fig.legend(h1 + h2, l1 + l2, fontsize=8, loc="lower center", ncol=3)
    axes[0, 0].set_title("(a) forces", fontsize=10)
    axes[0, 1].set_title("(b) torques", fontsize=10)
    fig.tight_layout(rect=(0.0, 0.05, 1.0, 1.0))
    return fig


def rcs_vv_errors(cycles: DeliveredCycles) -> Figure:
    """Mean and maximum relative errors per axis of the V&V runs (Fig. B.6).

    Parameters
    ----------
    cycles : DeliveredCycles
        From :func:`aocs.model.rcs.monte_carlo_cycles`.

    Returns
    -------
    matplotlib.figure.Figure
        Two panels, (a) forces and (b) torques: per axis, and for the vector error of
        the criterion, three bars of :func:`aocs.model.rcs.verification_summary`, mean signed
        error (plain), mean magnitude (``..``) and maximum magnitude (``//``), %, with the
        1 % criterion dashed; the title gives the share of runs meeting the criterion.
    """
    summary = verification_summary(cycles)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.4), sharey=True)
    x = np.arange(4)
    w = 0.26
    bars = (
        ("mean_pct", "mean", {"color": "C0"}),
        ("mean_abs_pct", "mean |error|", {"color": "C1", "hatch": ".."}),
        ("max_abs_pct", "max |error|", {"color": "C3", "hatch": "//"}),
    )
    for ax, quantity, tag in zip(axes, ("force", "torque"), ("(a)", "(b)"), strict=True):
        part = summary.loc[quantity]
        for k, (col, label, style) in enumerate(bars):
            ax.bar(x + (k - 1) * w, part[col].to_numpy(), w, label=label, edgecolor="k", **style)
        ax.axhline(
            VV_THRESHOLD_PCT,
            color="k",
            linestyle="--",
            linewidth=1.0,
            label=f"criterion Υ = {VV_THRESHOLD_PCT:g} % (on the vector)",
        )
        ax.axhline(0.0, color="k", linewidth=0.6)
        ax.set_xticks(x, [f"axis {a}" for a in _AXES] + ["vector"])
        ax.set_xlabel("component [-]")
        ax.set_title(f"{tag} commanded {quantity}s", fontsize=10)
    axes[0].set_ylabel("relative error [%]")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, fontsize=8, loc="lower center", ncol=4)
    frac = summary.attrs["pass_fraction"]
    fig.suptitle(
        f"{cycles.n_cycles} random commands: {frac:.2%} within {VV_THRESHOLD_PCT:g} % "
        f"(thesis: {thesis.RCS_PASS_FRACTION:.2%} of 10 000)"
    )
    fig.tight_layout(rect=(0.0, 0.07, 1.0, 1.0))
    return fig


def report_figures(
    case: StudyCase | None = None, seed: int = 2019, n_vv_runs: int = 50, n_cycles: int = 10
) -> dict[str, Figure]:
    """All report figures of the study case (5.2, Figs. 5.4-5.6, App. B.1).

    Parameters
    ----------
    case : StudyCase, optional
        The study case (:func:`aocs.load_case` when omitted).
    seed : int, optional
        Seed of the random commands and thrust noise (:func:`rcs_vv_cycles`).
    n_vv_runs : int, optional
        Random commands of Figs. B.5-B.6 (the thesis shows 50).
    n_cycles : int, optional
        Cycles of the multiple test, Figs. B.3-B.4 (Table B.1: 10).

    Returns
    -------
    dict of str to matplotlib.figure.Figure
        Keyed by file stem: ``study_case_layout``, ``fig5_4_rcs_torque_per_axis``,
        ``fig5_5_rcs_torque_envelope``, ``fig5_6_guidance_profile``,
        ``figB_1_rcs_cycle_forces``, ``figB_2_rcs_cycle_commanded_delivered``,
        ``figB_3_rcs_cycles_forces``, ``figB_4_rcs_cycles_commanded_delivered``,
        ``figB_5_rcs_vv_runs``, ``figB_6_rcs_relative_errors``.

    Raises
    ------
    ValueError
        If ``seed``, ``n_vv_runs`` or ``n_cycles`` is not a valid integer.
    """
    case = _case(case)
    tests = rcs_vv_cycles(case, seed=seed, n_vv_runs=n_vv_runs, n_cycles=n_cycles)
    return {
        "study_case_layout": study_case_layout(case),
        "fig5_4_rcs_torque_per_axis": rcs_torque_per_axis(case),
        "fig5_5_rcs_torque_envelope": rcs_torque_envelope(case),
        "fig5_6_guidance_profile": guidance_attitude(case),
        "figB_1_rcs_cycle_forces": rcs_thruster_forces(tests["individual"]),
        "figB_2_rcs_cycle_commanded_delivered": rcs_cycle_comparison(tests["individual"]),
        "figB_3_rcs_cycles_forces": rcs_thruster_forces(tests["multiple"]),
        "figB_4_rcs_cycles_commanded_delivered": rcs_cycles_comparison(tests["multiple"]),
        "figB_5_rcs_vv_runs": rcs_vv_runs(tests["monte_carlo"]),
        "figB_6_rcs_relative_errors": rcs_vv_errors(tests["monte_carlo"]),
    }
