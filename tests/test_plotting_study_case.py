"""Study-case figures and data (5.2, Figs. 5.4-5.6, App. B.1) and their notebook.

Independent truths: LP support functions (``scipy.optimize.linprog``) for the envelope
polygons, closed-form geometry for the layout, ``scipy.spatial.transform.Rotation`` for
the guidance figure, and the thrust arithmetic (3.7)-(3.9) redone with numpy from the
openings and noise for the RCS verification. The envelope polygons and the V&V data come
from :mod:`aocs.model.rcs` (``torque_polygons``, ``deliver_cycles``, ``monte_carlo_cycles``,
``verification_errors``, ``verification_summary``); they are tested here, beside the
figures they feed, against those independent recomputations.
"""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt
import numpy as np
import papermill as pm
import pytest
from figure_checks import assert_legends_hide_no_point, display_points, legends
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle, StepPatch
from notebook_runner import execute
from scipy.optimize import linprog
from scipy.spatial.transform import Rotation

import aocs
from aocs.model.guidance import guidance_profile
from aocs.model.rcs import (
    TORQUE_PLANES,
    VV_COMMAND_MAX,
    VV_COMMAND_MIN,
    VV_INDIVIDUAL_COMMAND,
    allocate_on_times,
    deliver_cycles,
    monte_carlo_cycles,
    random_commands,
    thrust_matrix,
    torque_envelope,
    torque_polygons,
    verification_errors,
    verification_summary,
)
from aocs.plotting.study_case import (
    guidance_attitude,
    parameter_table,
    rcs_cycle_comparison,
    rcs_cycles_comparison,
    rcs_thruster_forces,
    rcs_torque_envelope,
    rcs_torque_per_axis,
    rcs_vv_cycles,
    rcs_vv_errors,
    rcs_vv_runs,
    report_figures,
    study_case_layout,
    thruster_table,
)

ROOT = Path(__file__).resolve().parents[1]
CASE = aocs.load_case()
THR = CASE.thrusters
A = thrust_matrix(THR)
STEMS = [
    "study_case_layout",
    "fig5_4_rcs_torque_per_axis",
    "fig5_5_rcs_torque_envelope",
    "fig5_6_guidance_profile",
    "figB_1_rcs_cycle_forces",
    "figB_2_rcs_cycle_commanded_delivered",
    "figB_3_rcs_cycles_forces",
    "figB_4_rcs_cycles_commanded_delivered",
    "figB_5_rcs_vv_runs",
    "figB_6_rcs_relative_errors",
]


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def polygons():
    return torque_polygons(THR)


@pytest.fixture(scope="module")
def vv():
    return monte_carlo_cycles(50, seed=7)


# ----------------------------------------------------------------------------------------
# Envelope (Figs. 5.4-5.5)
# ----------------------------------------------------------------------------------------


def lp_support(direction, h, v, c, kind):
    """max d . (T_h, T_v) over on-time fractions s in [0, 1]^12 (cycle means), by LP."""
    cost = -(direction[0] * A[3 + h] + direction[1] * A[3 + v])
    if kind == "zonotope":
        a_eq, b_eq = None, None
    elif kind == "projection":
        a_eq, b_eq = A[:3], np.zeros(3)
    else:
        a_eq, b_eq = np.vstack([A[:3], A[3 + c]]), np.zeros(4)
    res = linprog(cost, A_eq=a_eq, b_eq=b_eq, bounds=(0.0, 1.0), method="highs")
    assert res.status == 0
    return -res.fun


@pytest.mark.parametrize("kind", ["zonotope", "projection", "section"])
def test_envelope_polygons_equal_lp_support_values(polygons, kind):
    """Each polygon's support function equals the LP optimum in 24 directions, so the
    polygon is the achievable set (a convex polygon is the intersection of its support
    half-planes; the vertices found are attained)."""
    angles = np.linspace(0.0, 2.0 * np.pi, 24, endpoint=False) + 0.1
    for name, h, v, c in TORQUE_PLANES:
        poly = polygons[name][kind]
        assert poly.shape[1] == 2 and len(poly) >= 4
        for phi in angles:
            d = np.array([math.cos(phi), math.sin(phi)])
            assert float((poly @ d).max()) == pytest.approx(
                lp_support(d, h, v, c, kind), rel=1e-8, abs=1e-9
            ), (name, kind, phi)


def test_envelope_sets_are_nested(polygons):
    """section (T_c = 0) within the zero-force projection within the zonotope."""
    angles = np.linspace(0.0, 2.0 * np.pi, 72, endpoint=False)
    dirs = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    for name, *_ in TORQUE_PLANES:
        hs = {k: (polygons[name][k] @ dirs.T).max(axis=0) for k in polygons[name]}
        assert np.all(hs["section"] <= hs["projection"] + 1e-9)
        assert np.all(hs["projection"] <= hs["zonotope"] + 1e-9)
        # the force constraint matters: the zonotope is strictly larger somewhere
        assert np.any(hs["zonotope"] > hs["projection"] + 0.5)


def axis_intercepts(poly, coordinate):
    """Min and max of the polygon's boundary on the line where the other coordinate is 0."""
    other = 1 - coordinate
    closed = np.vstack([poly, poly[:1]])
    values = []
    for p, q in zip(closed[:-1], closed[1:], strict=True):
        if p[other] == 0.0:
            values.append(p[coordinate])
        if p[other] * q[other] < 0.0:
            w = p[other] / (p[other] - q[other])
            values.append(p[coordinate] + w * (q[coordinate] - p[coordinate]))
    return min(values), max(values)


def test_section_axis_intercepts_are_the_per_axis_extremes_of_torque_envelope(polygons):
    env = torque_envelope(THR)
    for name, h, v, _c in TORQUE_PLANES:
        sec = polygons[name]["section"]
        for coordinate, axis in ((0, h), (1, v)):
            low, high = axis_intercepts(sec, coordinate)
            row = env.iloc[axis]
            assert high == pytest.approx(row["positive_Nm"], abs=1e-7), (name, axis)
            assert low == pytest.approx(row["negative_Nm"], abs=1e-7), (name, axis)


def test_torque_per_axis_figure_shows_the_lp_extremes():
    fig = rcs_torque_per_axis(CASE)
    assert isinstance(fig, Figure)
    (ax,) = fig.axes
    assert ax.get_ylabel() == "torque [N m]"
    bars = [p for p in ax.patches if isinstance(p, Rectangle)]
    assert len(bars) == 9
    # independent LP: max/min T_j with zero force and zero torque on the other axes
    for j in range(3):
        others = [k for k in range(6) if k != 3 + j]
        ext = []
        for sign in (1.0, -1.0):
            res = linprog(-sign * A[3 + j], A_eq=A[others], b_eq=np.zeros(5), bounds=(0, 1))
            ext.append(float(A[3 + j] @ res.x))
        pos, neg = ext
        lim = min(pos, -neg)
        assert bars[j].get_height() == pytest.approx(pos, rel=1e-7)
        assert bars[3 + j].get_height() == pytest.approx(neg, rel=1e-7)
        assert bars[6 + j].get_y() == pytest.approx(-lim, rel=1e-7)
        assert bars[6 + j].get_height() == pytest.approx(2 * lim, rel=1e-7)


def test_torque_envelope_figure_plots_the_polygons(polygons):
    fig = rcs_torque_envelope(CASE)
    assert len(fig.axes) == 3
    for ax, (name, h, v, _c) in zip(fig.axes, TORQUE_PLANES, strict=True):
        assert ax.get_xlabel() == f"torque {'XYZ'[h]} [N m]"
        assert ax.get_ylabel() == f"torque {'XYZ'[v]} [N m]"
        lines = ax.get_lines()
        for line, key in zip(lines[:3], ("section", "projection", "zonotope"), strict=True):
            xy = np.column_stack(line.get_data())
            poly = polygons[name][key]
            np.testing.assert_allclose(xy, np.vstack([poly, poly[:1]]))


# ----------------------------------------------------------------------------------------
# Layout and guidance
# ----------------------------------------------------------------------------------------


def test_layout_figure_shows_the_thrusters_and_the_wheel_pyramid():
    fig = study_case_layout(CASE)
    ax, axw = fig.axes
    assert [ax.get_xlabel(), ax.get_ylabel(), ax.get_zlabel()] == ["x [m]", "y [m]", "z [m]"]
    assert axw.get_xlabel() == "x [-]"
    xyz = np.column_stack(ax.get_lines()[0].get_data_3d())
    np.testing.assert_allclose(xyz, THR.positions_m)
    # numbers 1-12 at r_i + 0.6 f_i: the directions, checked against the spec's table
    s = math.sin(math.radians(10.0))
    spec_dirs = np.array(
        [[s, 0, 1], [s, 0, -1], [-s, 0, 1], [-s, 0, -1], [0, s, 1], [0, s, -1]]
        + [[0, -s, 1], [0, -s, -1], [-1, 1, s], [1, -1, s], [-1, -1, s], [1, 1, s]]
    )
    spec_dirs /= np.linalg.norm(spec_dirs, axis=1, keepdims=True)
    texts = {t.get_text(): np.array(t.get_position_3d()) for t in ax.texts}
    for i in range(12):
        pos = texts[str(i + 1)]
        np.testing.assert_allclose((pos - THR.positions_m[i]) / 0.6, spec_dirs[i], atol=1e-12)
    # wheel i at 1.15 m_i with the classical pyramid of (5.2), tilt 15 deg
    c, sn = math.cos(math.radians(15.0)), math.sin(math.radians(15.0))
    m = np.array([[c, 0, sn], [0, c, sn], [-c, 0, sn], [0, -c, sn]])
    wtexts = {t.get_text(): np.array(t.get_position_3d()) for t in axw.texts}
    for i in range(4):
        np.testing.assert_allclose(wtexts[f"RW{i + 1}"], 1.15 * m[i], atol=1e-12)
    for a in (ax, axw):
        assert {"$\\mathbf{X}_B$", "$\\mathbf{Y}_B$", "$\\mathbf{Z}_B$"} <= {
            t.get_text() for t in a.texts
        }


def test_guidance_figure_matches_scipy_rotation():
    stride = 50
    fig = guidance_attitude(CASE, stride=stride)
    assert len(fig.axes) == 3
    assert [a.get_ylabel() for a in fig.axes] == [
        "Euler angle [deg]",
        "body rate [deg/s]",
        "Sun angle [deg]",
    ]
    assert fig.axes[2].get_xlabel() == "time [s]"
    profile = guidance_profile(CASE)
    q = profile.q_ref[::stride]
    t = profile.t_s[::stride]
    rot = Rotation.from_quat(q)  # turns the inertial axes into the body axes
    euler = np.degrees(rot.as_euler("XYZ"))
    for j in range(3):
        x, y = fig.axes[0].get_lines()[j].get_data()
        np.testing.assert_allclose(x, t)
        np.testing.assert_allclose(y, euler[:, j], atol=1e-9)
        _, w = fig.axes[1].get_lines()[j].get_data()
        np.testing.assert_allclose(w, np.degrees(profile.omega_ref[::stride, j]))
    z_body = rot.apply([0.0, 0.0, 1.0])
    sun = np.degrees(np.arccos(z_body @ np.array([-1.0, 0.0, 0.0])))
    _, y = fig.axes[2].get_lines()[0].get_data()
    np.testing.assert_allclose(y, sun, atol=1e-9)
    assert y.min() > CASE.guidance.sun_exclusion_deg
    limit_line = fig.axes[2].get_lines()[1]
    np.testing.assert_allclose(limit_line.get_ydata(), CASE.guidance.sun_exclusion_deg)
    # three slew windows shaded in every panel, at the planned times
    windows = profile.slew_windows()
    for ax in fig.axes:
        spans = sorted(
            (float(p.get_x()), float(p.get_x() + p.get_width()))
            for p in ax.patches
            if p.get_gid() == "slew"
        )
        np.testing.assert_allclose(spans, windows)
    with pytest.raises(ValueError, match="stride must be an integer >= 1"):
        guidance_attitude(CASE, stride=0)


# ----------------------------------------------------------------------------------------
# RCS verification (App. B.1)
# ----------------------------------------------------------------------------------------


def thrust_arithmetic(cycles):
    """Cycle-mean (force, torque) from openings and noise by (3.7)-(3.9), numpy only."""
    dirs = np.asarray(THR.force_directions)
    arms = np.cross(np.asarray(THR.positions_m), dirs)
    mags = (THR.max_thrust_N[None, None, :] + cycles.noise_N) * cycles.openings
    force = np.einsum("cki,ij->cj", mags, dirs) / cycles.steps_per_cycle
    torque = np.einsum("cki,ij->cj", mags, arms) / cycles.steps_per_cycle
    return np.hstack([force, torque]), mags


def test_random_commands_are_seeded_and_inside_the_vv_box():
    a = random_commands(200, np.random.default_rng(3))
    b = random_commands(200, np.random.default_rng(3))
    np.testing.assert_array_equal(a, b)
    assert np.all(np.abs(a) >= VV_COMMAND_MIN) and np.all(np.abs(a) <= VV_COMMAND_MAX)
    assert np.any(a < 0) and np.any(a > 0)
    with pytest.raises(ValueError, match="n must be an integer >= 1"):
        random_commands(0, np.random.default_rng(3))
    with pytest.raises(ValueError, match="rng must be a numpy.random.Generator"):
        random_commands(3, 42)


def test_noise_free_cycles_deliver_the_thrust_matrix_impulse():
    cmds = random_commands(8, np.random.default_rng(11))
    cycles = deliver_cycles(cmds, CASE)
    for k, c in enumerate(cmds):
        np.testing.assert_allclose(cycles.on_times_s[k], allocate_on_times(c[:3], c[3:], THR))
    np.testing.assert_array_equal(cycles.noise_N, 0.0)
    # exact impulse of the openings (Fig. 5.3): A t / cycle
    np.testing.assert_allclose(
        cycles.delivered, cycles.on_times_s @ A.T / THR.cycle_s, rtol=0, atol=1e-12
    )
    # each on-time within a quantum of the LP: errors below sum |A| quantum / cycle
    bound = np.abs(A).sum(axis=1) * THR.on_time_quantum_s / THR.cycle_s
    assert np.all(np.abs(cycles.delivered - cmds) <= bound + 1e-12)


def test_vv_error_table_and_summary_equal_an_independent_recomputation(vv):
    delivered, _ = thrust_arithmetic(vv)
    np.testing.assert_allclose(vv.delivered, delivered, rtol=0, atol=1e-12)
    table = verification_errors(vv)
    cmd = vv.commands
    rel = 100.0 * (delivered - cmd) / np.abs(cmd)
    names = [f"force_{a}" for a in "xyz"] + [f"torque_{a}" for a in "xyz"]
    for j, name in enumerate(names):
        np.testing.assert_allclose(table[f"rel_err_{name}_pct"], rel[:, j], atol=1e-9)
    ef = (
        100
        * np.linalg.norm(delivered[:, :3] - cmd[:, :3], axis=1)
        / np.linalg.norm(cmd[:, :3], axis=1)
    )
    et = (
        100
        * np.linalg.norm(delivered[:, 3:] - cmd[:, 3:], axis=1)
        / np.linalg.norm(cmd[:, 3:], axis=1)
    )
    np.testing.assert_allclose(table["rel_err_force_pct"], ef, atol=1e-9)
    np.testing.assert_allclose(table["rel_err_torque_pct"], et, atol=1e-9)
    np.testing.assert_array_equal(table["passed"], (ef < 1.0) & (et < 1.0))
    summary = verification_summary(vv)
    for j, name in enumerate(names):
        quantity, axis = name.split("_")
        row = summary.loc[(quantity, axis.upper())]
        assert row["mean_pct"] == pytest.approx(rel[:, j].mean(), abs=1e-9)
        assert row["mean_abs_pct"] == pytest.approx(np.abs(rel[:, j]).mean(), abs=1e-9)
        assert row["max_abs_pct"] == pytest.approx(np.abs(rel[:, j]).max(), abs=1e-9)
    assert summary.loc[("force", "norm"), "max_abs_pct"] == pytest.approx(ef.max())
    assert summary.loc[("torque", "norm"), "mean_pct"] == pytest.approx(et.mean())
    assert summary.attrs["pass_fraction"] == pytest.approx(np.mean((ef < 1) & (et < 1)))
    # the App. B.1.3 criterion holds for (nearly) all commands with the 10-ms quantum
    assert summary.attrs["pass_fraction"] >= 0.96


def test_vv_thrust_noise_has_the_equipment_model_statistics(vv):
    """Delivered minus the exact impulse, standardised by its variance from (3.8),
    sigma^2 sum_k sum_i (u_ik col_ij)^2 / m^2, is N(0, 1) over 50 runs x 6 components."""
    clean = vv.on_times_s @ A.T / THR.cycle_s
    cols = A / THR.max_thrust_N[None, :]  # per newton: [f_i ; r_i x f_i]
    var = (
        THR.force_noise_N**2
        * np.einsum("cki,ji->cj", vv.openings**2, cols**2)
        / vv.steps_per_cycle**2
    )
    z = ((vv.delivered - clean) / np.sqrt(var)).ravel()
    assert abs(z.mean()) < 0.25
    assert 0.83 < z.std() < 1.17


def test_vv_figures_plot_the_table(vv):
    table = verification_errors(vv)
    fig = rcs_vv_runs(vv)
    assert len(fig.axes) == 12  # 6 panels and their relative-error twins
    main, twins = fig.axes[:6], fig.axes[6:]
    for k, (ax, tw) in enumerate(zip(main, twins, strict=True)):
        a = "xyz"[k // 2]
        label, unit = (("force", "N"), ("torque", "N m"))[k % 2]
        suffix = f"{label}_{a}_{'N' if label == 'force' else 'Nm'}"
        assert ax.get_ylabel() == f"{label} {a.upper()} [{unit}]"
        assert tw.get_ylabel() == "rel. error [%]"
        cmd_line, del_line = ax.get_lines()
        np.testing.assert_allclose(
            cmd_line.get_ydata(), vv.commands[:, "xyz".index(a) + 3 * (k % 2)]
        )
        np.testing.assert_allclose(del_line.get_ydata(), table[f"del_{suffix}"])
        np.testing.assert_allclose(
            tw.get_lines()[0].get_ydata(), table[f"rel_err_{label}_{a}_pct"]
        )
    assert main[-1].get_xlabel() == "run [-]"
    fig6 = rcs_vv_errors(vv)
    assert len(fig6.axes) == 2
    assert fig6.axes[0].get_ylabel() == "relative error [%]"
    delivered, _ = thrust_arithmetic(vv)
    for ax, sl, quantity in zip(
        fig6.axes, (slice(0, 3), slice(3, 6)), ("force", "torque"), strict=True
    ):
        bars = [p for p in ax.patches if isinstance(p, Rectangle)]
        assert len(bars) == 12  # 3 statistics x (3 axes + vector)
        rel = 100.0 * (delivered[:, sl] - vv.commands[:, sl]) / np.abs(vv.commands[:, sl])
        vec = (
            100
            * np.linalg.norm(delivered[:, sl] - vv.commands[:, sl], axis=1)
            / np.linalg.norm(vv.commands[:, sl], axis=1)
        )
        expected = np.column_stack(
            [
                np.r_[rel.mean(axis=0), vec.mean()],
                np.r_[np.abs(rel).mean(axis=0), vec.mean()],
                np.r_[np.abs(rel).max(axis=0), vec.max()],
            ]
        )  # (4 components, 3 statistics); bars are drawn statistic by statistic
        np.testing.assert_allclose([b.get_height() for b in bars], expected.T.ravel(), atol=1e-9)
        assert ax.get_lines()[0].get_ydata()[0] == pytest.approx(1.0), quantity


def test_vv_runs_legend_hides_no_point(vv):
    fig = rcs_vv_runs(vv)  # Fig. B.5: 50 runs fill every panel
    fig.canvas.draw()
    assert len(display_points(fig)) == 6 * 3 * vv.n_cycles  # commanded, delivered, error
    assert [t.get_text() for t in legends(fig)[0].get_texts()] == [
        "commanded",
        "delivered",
        "relative error",
    ]
    assert_legends_hide_no_point(fig)


def test_individual_test_figures_b1_b2():
    cycles = deliver_cycles(VV_INDIVIDUAL_COMMAND, CASE, rng=np.random.default_rng(5))
    _, mags = thrust_arithmetic(cycles)
    fig = rcs_thruster_forces(cycles)
    assert len(fig.axes) == 12
    for i, ax in enumerate(fig.axes):
        assert ax.get_ylabel() == f"thruster {i + 1} [N]"
        (stairs,) = [p for p in ax.patches if isinstance(p, StepPatch)]
        values, edges, _ = stairs.get_data()
        np.testing.assert_allclose(values, mags[0, :, i], atol=1e-12)
        np.testing.assert_array_equal(edges, np.arange(31))
        assert ax.get_lines()[0].get_ydata()[0] == THR.max_thrust_N[i]
    assert fig.axes[-1].get_xlabel() == "time step [-]"
    # Table B.1's command is met within 1 % in torque; the force error is tiny
    table = verification_errors(cycles)
    assert table.loc[1, "rel_err_torque_pct"] < 1.0
    assert np.isnan(table.loc[1, "rel_err_force_pct"]) and bool(table.loc[1, "passed"])
    assert np.abs(cycles.delivered[0, :3]).max() < 0.01
    fig2 = rcs_cycle_comparison(cycles)
    top, bottom = fig2.axes
    assert top.get_ylabel() == "torque [N m]" and bottom.get_ylabel() == "force [N]"
    for ax, sl in ((top, slice(3, 6)), (bottom, slice(0, 3))):
        heights = [p.get_height() for p in ax.patches if isinstance(p, Rectangle)]
        np.testing.assert_allclose(heights[:3], VV_INDIVIDUAL_COMMAND[sl])
        np.testing.assert_allclose(heights[3:], cycles.delivered[0, sl])
    with pytest.raises(ValueError, match="index must be in"):
        rcs_cycle_comparison(cycles, index=1)


def test_multiple_test_figures_b3_b4():
    tests = rcs_vv_cycles(CASE, seed=3, n_vv_runs=2, n_cycles=4)
    assert tests["individual"].n_cycles == 1 and tests["monte_carlo"].n_cycles == 2
    cycles = tests["multiple"]
    _, mags = thrust_arithmetic(cycles)
    fig = rcs_thruster_forces(cycles)
    (stairs,) = [p for p in fig.axes[4].patches if isinstance(p, StepPatch)]
    np.testing.assert_allclose(stairs.get_data()[0], mags[:, :, 4].ravel(), atol=1e-12)
    fig4 = rcs_cycles_comparison(cycles)
    assert len(fig4.axes) == 6
    for k, ax in enumerate(fig4.axes):
        j, col = divmod(k, 2)
        comp = j + 3 * col
        cmd_line, del_line = ax.get_lines()
        np.testing.assert_array_equal(cmd_line.get_xdata(), np.arange(1, 5))
        np.testing.assert_allclose(cmd_line.get_ydata(), cycles.commands[:, comp])
        np.testing.assert_allclose(del_line.get_ydata(), cycles.delivered[:, comp])
    assert fig4.axes[-1].get_xlabel() == "RCS cycle [-]"
    fig4.canvas.draw()
    ticks = fig4.axes[-1].get_xticks()
    np.testing.assert_array_equal(ticks, np.round(ticks))  # cycle numbers: no 1.5
    # a different size of one test leaves the other tests' draws unchanged
    again = rcs_vv_cycles(CASE, seed=3, n_vv_runs=5, n_cycles=4)
    np.testing.assert_array_equal(again["multiple"].commands, cycles.commands)
    np.testing.assert_array_equal(again["multiple"].noise_N, cycles.noise_N)
    np.testing.assert_array_equal(again["individual"].noise_N, tests["individual"].noise_N)


def test_bad_inputs_raise():
    with pytest.raises(ValueError, match="outside the RCS envelope"):
        deliver_cycles([0, 0, 0, 3.0, 0, 0], CASE)
    with pytest.raises(ValueError, match="commands must have shape"):
        deliver_cycles([0, 0, 1.0], CASE)
    with pytest.raises(ValueError, match="seed must be a non-negative integer"):
        monte_carlo_cycles(3, seed=-1)
    with pytest.raises(ValueError, match="n_cycles must be an integer >= 1"):
        report_figures(CASE, n_cycles=0)


def test_report_figures_keys_and_types():
    figs = report_figures(CASE, seed=2019, n_vv_runs=5, n_cycles=3)
    assert list(figs) == STEMS
    assert all(isinstance(f, Figure) for f in figs.values())


# ----------------------------------------------------------------------------------------
# Parameter tables
# ----------------------------------------------------------------------------------------


def test_parameter_tables_mark_the_reconstructed_values():
    table = parameter_table(CASE)
    rec = {k for k in CASE.reconstructed if k.split(".")[0] in table.index.str.split(".").str[0]}
    assert set(table.index[table["reconstructed"]]) == rec
    assert table.loc["thrusters.on_time_quantum_s", "unit"] == "s"
    assert table.loc["spacecraft.inertia_kg_m2", "unit"] == "kg m^2"
    assert table.loc["wheels.torque_noise_Nm", "unit"] == "N m"
    assert table.loc["sensors.rmu_noise_rad_s", "unit"] == "rad/s"
    assert table.loc["spacecraft.mass_kg", "value"] == "6752"
    assert table.loc["guidance.slews", "value"].startswith("600 s: Y+30 X+20 Y+15")
    with pytest.raises(ValueError, match="unknown sections"):
        parameter_table(CASE, sections=("rockets",))
    thr = thruster_table(CASE)
    assert thr.shape == (12, 10)
    np.testing.assert_allclose(thr["r_z [m] (R)"], THR.positions_m[:, 2])
    arms = np.cross(THR.positions_m, THR.force_directions)
    np.testing.assert_allclose(thr["(r x f)_y [m] (R)"], arms[:, 1])
    assert "F_max [N]" in thr.columns  # Table 5.1 gives the thrusts: not reconstructed


# ----------------------------------------------------------------------------------------
# Notebook
# ----------------------------------------------------------------------------------------


def run_notebook(tmp_path, **parameters):
    return execute(ROOT / "notebooks" / "study_case.ipynb", tmp_path, **parameters)


def test_notebook_runs_and_saves_every_report_figure(tmp_path):
    out = tmp_path / "figures"
    nb = run_notebook(tmp_path, n_vv_runs=4, n_cycles=2, seed=5, figures_folder=str(out))
    assert sorted(p.stem for p in out.glob("*.png")) == sorted(STEMS)
    text = "\n".join(
        o.get("text", "") + str(o.get("data", {}).get("text/plain", ""))
        for c in nb.cells
        if c.cell_type == "code"
        for o in c.get("outputs", [])
    )
    # the V&V summary of 4 runs beside the thesis' 99.97 %
    expected = verification_summary(
        rcs_vv_cycles(CASE, seed=5, n_vv_runs=4, n_cycles=2)["monte_carlo"]
    )
    assert f"{expected.attrs['pass_fraction']:.2%}" in text
    assert "99.97" in text


def test_notebook_stops_on_a_bad_parameter(tmp_path):
    with pytest.raises(pm.PapermillExecutionError, match="n_vv_runs must be an integer >= 1"):
        run_notebook(tmp_path, n_vv_runs=0, figures_folder=str(tmp_path / "figs"))
    assert not (tmp_path / "figs").exists()
