"""RCS command algorithm (5.1.3, Figs. 5.2-5.3) and its V&V (App. B.1).

"Delivered" is always computed with the equipment model
:func:`aocs.core.thrusters.delivered_force_torque` (3.7)-(3.9), step by step on the 0.1-s
grid, never with the RCS module's own thrust matrix: through
:func:`aocs.model.rcs.deliver_on_times` (cycle openings, then the equipment model at each step;
``tests/test_plotting_study_case.py`` checks it against the thrust arithmetic redone with
numpy) or, for the schedule and the thrust matrix, by calling the equipment model here.
"""

from __future__ import annotations

import itertools
import time

import numpy as np
import pytest
from scipy.optimize import linprog

import aocs
from aocs.core.thrusters import delivered_force_torque
from aocs.model.rcs import (
    VV_COMMAND_MAX,
    VV_COMMAND_MIN,
    allocate_on_times,
    cycle_openings,
    deliver_on_times,
    quantise_on_times,
    random_commands,
    rcs_schedule,
    thrust_matrix,
    torque_envelope,
    verification_errors,
)

CASE = aocs.load_case()
THR = CASE.thrusters
DT = CASE.simulation.dt_s
F_MAX = np.ascontiguousarray(THR.max_thrust_N, dtype=float)
DIRS = np.ascontiguousarray(THR.force_directions, dtype=float)
POS = np.ascontiguousarray(THR.positions_m, dtype=float)

# V&V commands (App. B.1): |u_j| ~ U[VV_COMMAND_MIN, VV_COMMAND_MAX_j], random sign each.
N_VV = 10_000


def worst_relative_error(on_times_s, cmd):
    """Larger of the force and torque vector relative errors, noise free (fraction)."""
    table = verification_errors(deliver_on_times(cmd, on_times_s, THR, DT))
    return max(table.loc[1, "rel_err_force_pct"], table.loc[1, "rel_err_torque_pct"]) / 100.0


# ----------------------------------------------------------------------------------------
# V&V Monte Carlo (App. B.1.3)
# ----------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def vv():
    """10 000 random commands, their LP on-times (before quantisation) and thrust noise."""
    rng = np.random.default_rng(20240611)
    cmds = random_commands(N_VV, rng)
    n_cycle = int(round(THR.cycle_s / DT))
    noise = rng.normal(0.0, THR.force_noise_N, size=(N_VV, n_cycle, THR.count))
    t0 = time.perf_counter()
    raw = np.full((N_VV, THR.count), np.nan)
    infeasible = np.zeros(N_VV, dtype=bool)
    for k, c in enumerate(cmds):
        try:
            raw[k] = allocate_on_times(c[:3], c[3:], THR, quantise=False)
        except ValueError:
            infeasible[k] = True
    lp_s = time.perf_counter() - t0
    print(
        f"\n[RCS V&V] {N_VV} LPs in {lp_s:.1f} s ({lp_s / N_VV * 1e3:.2f} ms each); "
        f"infeasible commands: {int(infeasible.sum())}"
    )
    return {"cmds": cmds, "raw": raw, "infeasible": infeasible, "noise": noise}


def pass_fraction(vv, thrusters, mode, noisy):
    """Fraction of the V&V commands with both relative errors < 1 % (infeasible = fail)."""
    feasible = np.flatnonzero(~vv["infeasible"])
    cmds = vv["cmds"][feasible]
    if mode == "nearest":
        t = [quantise_on_times(vv["raw"][k], thrusters) for k in feasible]
    else:
        t = [
            quantise_on_times(vv["raw"][k], thrusters, c[:3], c[3:])
            for k, c in zip(feasible, cmds, strict=True)
        ]
    noise = vv["noise"][feasible] if noisy else None
    cycles = deliver_on_times(cmds, np.vstack(t), thrusters, DT, noise)
    return int(verification_errors(cycles)["passed"].sum()) / len(vv["cmds"])


def test_vv_command_box_is_inside_the_envelope():
    """All 64 corners of the box [-VV_COMMAND_MAX, VV_COMMAND_MAX] are feasible, hence (the
    set of feasible commands being convex) every V&V command is: none is expected to be
    infeasible."""
    assert VV_COMMAND_MIN == 0.1  # u_min of Table B.1
    np.testing.assert_array_equal(VV_COMMAND_MAX, [0.3, 0.3, 1.5, 0.75, 0.75, 0.75])
    for signs in itertools.product([-1.0, 1.0], repeat=6):
        c = VV_COMMAND_MAX * np.array(signs)
        t = allocate_on_times(c[:3], c[3:], THR, quantise=False)
        assert np.all(t >= 0.0) and np.all(t <= THR.cycle_s)


def test_vv_monte_carlo(vv):
    """RCS V&V Monte Carlo (App. B.1.3): 10 000 random commands, noisy equipment model.

    Command distribution: each of the 6 components (force x, y, z in N; torque x, y, z in
    N m) has a random sign and a magnitude uniform in [VV_COMMAND_MIN, VV_COMMAND_MAX]
    (:func:`aocs.model.rcs.random_commands`), from u_min = 0.1 N / N m (Table B.1) to
    (0.3, 0.3, 1.5) N and (0.75, 0.75, 0.75) N m: forces and torques of order 1
    as in Fig. B.5, shaped to the envelope (the thrusters mostly fire along +-Z: the pure
    force envelope is about +-1.1-1.5 N in X, Y and +4.7/-4.2 N in Z; torques up to the
    guidance's 0.8 N m budget). The box's corners are feasible (previous test), so no
    command is infeasible; infeasible ones would be counted as failures and reported.

    Delivered: on-times -> cycle openings -> equipment model at each 0.1-s step with thrust
    noise N(0, force_noise_N^2) per thruster per step (seeded), nominal directions,
    averaged over the cycle. Pass: ||dF||/||F|| < 1 % and ||dT||/||T|| < 1 %.

    With the study case's 10-ms quantum the thesis figure (>= 99.9 %, thesis 99.97 %) is
    not reachable: one quantum of one thruster moves the cycle-mean force by up to
    1.3 N x 10 ms / 3 s = 4.3e-3 N and the torque by up to 5e-3 N m, 1 % of a 0.4-N
    command, and the nearly degenerate integer lattice of the 12 symmetric thrusters
    leaves ~0.2-0.5 % residuals even for the best floor/ceil choice; the thrust noise adds
    ~1e-3. The pass figures are printed and asserted against regression floors; the
    thesis criterion itself is asserted with a finer quantum in the next test.
    """
    t0 = time.perf_counter()
    n_infeasible = int(vv["infeasible"].sum())
    naive = pass_fraction(vv, THR, "nearest", noisy=True)
    best = pass_fraction(vv, THR, "best", noisy=True)
    best_clean = pass_fraction(vv, THR, "best", noisy=False)
    print(
        f"\n[RCS V&V, quantum {THR.on_time_quantum_s * 1e3:g} ms] both errors < 1 %: "
        f"nearest rounding {naive:.2%}, "
        f"floor/ceil quantiser {best:.2%} (noise-free {best_clean:.2%}); "
        f"infeasible {n_infeasible}/{N_VV}  [{time.perf_counter() - t0:.1f} s]"
    )
    assert n_infeasible == 0
    assert best_clean >= 0.999  # quantisation alone meets the thesis criterion
    assert best >= 0.985  # with the 5e-3 N per-step thrust noise (measured 99.2 %)
    assert best >= naive + 0.05  # nearest rounding: ~92 %


@pytest.mark.parametrize("quantum_s", [0.002, 0.001])
def test_vv_monte_carlo_thesis_criterion(vv, quantum_s):
    """App. B.1.3 criterion, >= 99.9 % of the commands with both errors < 1 %, with the
    same commands and noise as :func:`test_vv_monte_carlo` and a finer on-time quantum
    (the thesis' "computer clock at a higher frequency", 5.1.3; thesis: 99.97 %)."""
    thr = CASE.with_values({"thrusters.on_time_quantum_s": quantum_s}).thrusters
    frac = pass_fraction(vv, thr, "best", noisy=True)
    print(f"\n[RCS V&V, quantum {quantum_s * 1e3:g} ms] both errors < 1 %: {frac:.2%}")
    assert frac >= 0.999


# ----------------------------------------------------------------------------------------
# Envelope, optimality, quantisation, openings, schedule
# ----------------------------------------------------------------------------------------


def test_torque_envelope_matches_the_spec():
    env = torque_envelope(THR)
    print("\n[RCS torque envelope, N m]\n" + env.round(3).to_string())
    spec = {"X": (2.28, -2.52), "Y": (2.32, -2.30), "Z": (1.62, -1.90)}
    assert list(env.index) == ["X", "Y", "Z"]
    for axis, (pos, neg) in spec.items():
        assert env.loc[axis, "positive_Nm"] == pytest.approx(pos, rel=0.10)
        assert env.loc[axis, "negative_Nm"] == pytest.approx(neg, rel=0.10)


def test_torque_envelope_is_attained_and_pure():
    """At the envelope the equipment model (noise-free) delivers that pure torque."""
    env = torque_envelope(THR)
    for j, axis in enumerate("XYZ"):
        for col in ("positive_Nm", "negative_Nm"):
            cmd = np.zeros(3)
            cmd[j] = env.loc[axis, col] * 0.999
            t = allocate_on_times(np.zeros(3), cmd, THR, quantise=False)
            delivered = deliver_on_times(np.r_[np.zeros(3), cmd], t, THR, DT).delivered[0]
            force, torque = delivered[:3], delivered[3:]
            np.testing.assert_allclose(torque, cmd, atol=1e-6)
            np.testing.assert_allclose(force, 0.0, atol=1e-6)
            with pytest.raises(ValueError, match="envelope"):
                allocate_on_times(np.zeros(3), cmd * 1.01 / 0.999, THR)


def test_thrust_matrix_equals_the_equipment_model():
    a = thrust_matrix(THR)
    assert a.shape == (6, 12)
    for i in range(12):
        u = np.zeros(12)
        u[i] = 1.0
        force, torque, _ = delivered_force_torque(u, F_MAX, np.zeros(12), DIRS, POS)
        np.testing.assert_allclose(a[:, i], np.r_[force, torque], atol=1e-15)


def brute_force_min_on_time(cmd):
    """Minimum total on-time by enumerating every basis of 6 thrusters (vertices of the
    polytope {t >= 0, A t = cycle cmd}); valid when no on-time reaches the cycle."""
    a = thrust_matrix(THR)
    b = THR.cycle_s * cmd
    best = np.inf
    for cols in itertools.combinations(range(12), 6):
        sub = a[:, cols]
        if abs(np.linalg.det(sub)) < 1e-9:
            continue
        t = np.linalg.solve(sub, b)
        if np.all(t >= -1e-12) and np.all(t <= THR.cycle_s):
            best = min(best, float(t.sum()))
    return best


@pytest.mark.parametrize(
    "cmd",
    [
        [0, 0, 0, 0.3, 0, 0],
        [0, 0, 0, 0, -0.4, 0],
        [0, 0, 0, 0, 0, 0.25],
        [0.05, -0.1, 0.2, 0.2, 0.1, -0.15],
    ],
)
def test_lp_is_minimum_total_on_time_brute_force(cmd):
    cmd = np.asarray(cmd, dtype=float)
    t = allocate_on_times(cmd[:3], cmd[3:], THR, quantise=False)
    assert t.max() < THR.cycle_s  # upper bounds inactive: vertex enumeration is exact
    assert t.sum() == pytest.approx(brute_force_min_on_time(cmd), rel=1e-7)


def test_lp_is_optimal_against_interior_point():
    rng = np.random.default_rng(5)
    a = thrust_matrix(THR)
    for _ in range(20):
        c = random_commands(1, rng)[0]  # the same draws as an (n, 6) call, one at a time
        t = allocate_on_times(c[:3], c[3:], THR, quantise=False)
        ref = linprog(
            np.ones(12),
            A_eq=a,
            b_eq=THR.cycle_s * c,
            bounds=(0, THR.cycle_s),
            method="highs-ipm",
        )
        assert ref.status == 0
        assert t.sum() == pytest.approx(ref.fun, rel=1e-7)
        # quantisation moves each on-time by less than one quantum
        tq = allocate_on_times(c[:3], c[3:], THR)
        assert np.all(np.abs(tq - t) < THR.on_time_quantum_s + 1e-12)


def test_quantised_on_times_are_on_the_grid_and_beat_nearest_rounding():
    rng = np.random.default_rng(11)
    q = THR.on_time_quantum_s
    n_max = round(THR.cycle_s / q)

    for _ in range(50):
        c = random_commands(1, rng)[0]
        raw = allocate_on_times(c[:3], c[3:], THR, quantise=False)
        nearest = quantise_on_times(raw, THR)
        best = quantise_on_times(raw, THR, c[:3], c[3:])
        np.testing.assert_array_equal(nearest, np.round(raw / q) * q)
        for t in (nearest, best):
            counts = t / q
            np.testing.assert_allclose(counts, np.round(counts), atol=1e-9)
            assert counts.min() >= 0 and round(counts.max()) <= n_max
        # nearest rounding is one of the floor/ceil combinations searched
        assert worst_relative_error(best, c) <= worst_relative_error(nearest, c) + 1e-12
    # saturated and tiny on-times stay inside [0, cycle_s]
    t = quantise_on_times(np.r_[THR.cycle_s + 1e-9, -1e-12, np.zeros(10)], THR)
    assert t[0] == pytest.approx(THR.cycle_s) and t[1] == 0.0


def test_cycle_openings_realise_the_impulse_exactly():
    # Fig. 5.3: 2.24 s on a 0.1-s grid -> 22 full steps then 0.4
    u = cycle_openings(np.array([2.24]), 0.1, 3.0)
    assert u.shape == (30, 1)
    np.testing.assert_array_equal(u[:22, 0], 1.0)
    assert u[22, 0] == pytest.approx(0.4, abs=1e-12)
    np.testing.assert_array_equal(u[23:, 0], 0.0)
    # every on-time multiple of 10 ms in [0, 3] s: integer impulse check
    q = THR.on_time_quantum_s
    per_step = round(DT / q)
    counts = np.arange(0, round(THR.cycle_s / q) + 1)
    u = cycle_openings(counts * q, DT, THR.cycle_s)
    realised = u * per_step  # openings in quanta: must be integers
    np.testing.assert_allclose(realised, np.round(realised), atol=1e-9)
    np.testing.assert_array_equal(np.round(realised).astype(int).sum(axis=0), counts)
    np.testing.assert_allclose(u.sum(axis=0) * DT, counts * q, rtol=0, atol=1e-12)
    # whole open steps from the start, at most one partial step, then closed
    assert np.all(np.diff(u, axis=0) <= 0.0)
    assert np.all(((u > 0) & (u < 1)).sum(axis=0) <= 1)
    assert u.min() >= 0.0 and u.max() <= 1.0


def test_rcs_schedule_piecewise_constant_torque():
    n_cycle = round(THR.cycle_s / DT)
    levels = [
        (0.0, 0.0, 0.0),
        (0.8, 0.0, 0.0),
        (0.0, 0.0, 0.0),
        (0.0, -0.8, 0.0),
        (0.0, 0.0, 0.6),
        (0.3, 0.2, -0.5),
        (0.0, 0.0, 0.0),
    ]
    torque = np.vstack([np.tile(lv, (n_cycle, 1)) for lv in levels])
    torque[4 * n_cycle + 10 : 5 * n_cycle, 2] = -0.6  # a switch inside a cycle
    tail = 13  # a last partial cycle
    torque = np.vstack([torque, np.tile([0.0, 0.5, 0.1], (tail, 1))])
    t0 = time.perf_counter()
    u = rcs_schedule(torque, THR, DT)
    print(f"\n[rcs_schedule] {torque.shape[0]} steps in {time.perf_counter() - t0:.3f} s")
    assert u.shape == (torque.shape[0], 12)
    assert u.min() >= 0.0 and u.max() <= 1.0
    a_abs = np.abs(thrust_matrix(THR))
    per_step = round(DT / THR.on_time_quantum_s)
    for start in range(0, torque.shape[0], n_cycle):
        stop = min(start + n_cycle, torque.shape[0])
        m = stop - start
        cmd = torque[start:stop].mean(axis=0)
        block = u[start:stop]
        if not np.any(cmd):
            np.testing.assert_array_equal(block, 0.0)
            continue
        # openings are whole quanta; each thruster open from the start of the cycle
        np.testing.assert_allclose(block * per_step, np.round(block * per_step), atol=1e-9)
        assert np.all(np.diff(block, axis=0) <= 0.0)
        force = np.zeros(3)
        tq = np.zeros(3)
        for k in range(m):
            f, t, _ = delivered_force_torque(block[k], F_MAX, np.zeros(12), DIRS, POS)
            force += f
            tq += t
        force /= m
        tq /= m
        # each on-time is less than one quantum from the exact LP solution
        bound = a_abs.sum(axis=1) * THR.on_time_quantum_s / (m * DT)
        assert np.all(np.abs(tq - cmd) <= bound[3:] + 1e-12), (start, tq, cmd)
        assert np.all(np.abs(force) <= bound[:3] + 1e-12), (start, force)


def test_infeasible_command_names_the_envelope():
    with pytest.raises(ValueError, match="outside the RCS envelope"):
        allocate_on_times([0.0, 0.0, 0.0], [3.0, 0.0, 0.0], THR)
    with pytest.raises(ValueError, match="outside the RCS envelope"):
        allocate_on_times([0.0, 0.0, 6.0], [0.0, 0.0, 0.0], THR)
    torque = np.zeros((60, 3))
    torque[30:, 2] = 2.5
    with pytest.raises(ValueError, match="outside the RCS envelope"):
        rcs_schedule(torque, THR, DT)


def test_zero_command_needs_no_thruster():
    np.testing.assert_array_equal(allocate_on_times(np.zeros(3), np.zeros(3), THR), 0.0)
    np.testing.assert_array_equal(rcs_schedule(np.zeros((95, 3)), THR, DT), 0.0)
