"""The FDI designs (issue 12): the switch, the inertia states, the thruster term, the test.

Independent truth: the drawn inertia of the run (the inertia states must find it), central
differences of the truth dynamics (the inertia columns of F), a Monte Carlo of drawn
thruster misalignments (the torque-error PSD), and the thesis' design's own rows (the
switch must leave it bit-identical).
"""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

import aocs
from aocs.core import estimator as est
from aocs.core.dynamics import state_derivative
from aocs.fdi.calibration import Calibration, calibration_file, default_calibration
from aocs.fdi.consistency import consistency_table
from aocs.fdi.designs import FDI_DESIGNS, fdi_design
from aocs.fdi.estimator import estimator_model, thruster_alignment_axes, thruster_error_psd
from aocs.model.uncertainty import UNCERTAINTY_SOURCES, draw_uncertainty
from aocs.montecarlo import campaign
from aocs.montecarlo.calibrate import CALIBRATION_SEED_BASE, calibrate


@pytest.fixture(scope="module")
def case():
    return aocs.load_case()


def calibration_for(case, design: str) -> Calibration:
    """The design's shipped calibration, or the thesis' values relabelled for it."""
    cal = default_calibration(case, fdi=design)
    if cal.provenance.get("fdi_design") == design:
        return cal
    base = default_calibration(case)
    return Calibration(base.mu, base.sigma, base.thresholds, {"fdi_design": design})


# ---------------------------------------------------------------- the switch


@pytest.mark.parametrize("bad", ["robst", "", 1, None, "Thesis"])
def test_bad_fdi_values_are_refused_naming_the_designs(bad):
    with pytest.raises(ValueError) as err:
        aocs.simulate(fdi=bad, record_every=0)
    for name in FDI_DESIGNS:
        assert name in str(err.value)
    with pytest.raises(ValueError, match="robust"):
        campaign.run("none", 1, fdi=bad, out_dir="never-written")
    with pytest.raises(ValueError, match="robust"):
        campaign.campaign_name(2019, True, fdi=bad)
    with pytest.raises(ValueError, match="robust"):
        calibrate(n_runs=2, fdi=bad)


def test_a_campaign_needs_an_fdi_system(tmp_path):
    with pytest.raises(ValueError, match="fdi must name an FDI design"):
        campaign.run("none", 1, fdi=False, out_dir=tmp_path)
    assert not any(tmp_path.iterdir())


def test_true_is_the_thesis_design():
    assert fdi_design(True) is FDI_DESIGNS["thesis"]
    assert fdi_design(False) is None


def test_a_calibration_of_another_design_is_refused(case):
    with pytest.raises(ValueError, match="made for the FDI design 'thesis', not 'robust'"):
        aocs.simulate(fdi="robust", calibration=default_calibration(case), record_every=0)


def test_the_robust_design_is_calibrated_on_uncertain_runs_outside_the_study(case):
    """Its one shipped calibration was made on uncertain fault-free runs of seeds from
    CALIBRATION_SEED_BASE on (not the study's campaign streams), and ``calibrate``
    defaults to each design's choice: uncertain for robust, nominal for the thesis'."""
    prov = default_calibration(case, fdi="robust").provenance
    assert prov["fdi_design"] == "robust" and prov["uncertain"] is True
    assert prov["seeds"][0] >= CALIBRATION_SEED_BASE and prov["n_runs"] >= 50
    assert calibration_file(False, "robust") == calibration_file(True, "robust")
    assert default_calibration(case, uncertain=True, fdi="robust").provenance == prov
    assert default_calibration(case).provenance["uncertain"] is False
    for design, expected in (("robust", True), ("thesis", False)):
        made = calibrate(n_runs=2, case=case, seed_base=7_000_000, workers=1, fdi=design)
        assert made.provenance["uncertain"] is expected


def test_the_thesis_design_is_unchanged_by_the_switch(case):
    """``fdi=True`` and ``"thesis"`` reproduce a shipped reference-study row exactly."""
    from aocs.montecarlo import sampling
    from aocs.montecarlo.reference_study import REFERENCE_DIR

    rows = pd.read_parquet(REFERENCE_DIR / "seed2019_nominal" / "leakage.parquet")
    stored = rows[rows["run_index"] == 2].iloc[0]
    sample = sampling.sample_runs("leakage", 3, 2019, case).iloc[2].to_dict()
    for fdi in (True, "thesis"):
        row = campaign.run_one("leakage", 2, 2019, False, sample, case, fdi=fdi)
        assert row["fdi_design"] == "thesis"
        for col in stored.index:
            if col.startswith(("glr_max", "first_cross_s")):
                assert row[col] == stored[col] or (np.isnan(row[col]) and np.isnan(stored[col]))


def test_campaign_folders_and_rows_record_the_design(tmp_path, case):
    assert campaign.campaign_name(2019, True) == "seed2019_uncertain"
    assert campaign.campaign_name(2019, True, "robust") == "seed2019_uncertain_robust"
    rows = pd.DataFrame({"fdi_design": ["thesis"], "code_fingerprint": ["x"]})
    with pytest.raises(ValueError, match="another FDI design"):
        campaign._check_consistent(rows, "a", "b", "x", tmp_path, "robust")


# ---------------------------------------------------------------- the inertia states


def test_the_estimated_inertia_and_its_inverse_match_numpy(case):
    """Ĵ of the inertia states and the adjugate Ĵ⁻¹ the kernel uses (issue 13) against
    ``numpy.linalg.inv``, over θ̂ up to the bound and the case's products of inertia."""
    model = estimator_model(case, FDI_DESIGNS["robust"])
    bound = FDI_DESIGNS["robust"].inertia_bound
    rng = np.random.default_rng(12)
    j, j_inv = np.empty((3, 3)), np.empty((3, 3))
    for theta in [np.zeros(3), np.full(3, bound), np.full(3, -bound)] + [
        rng.uniform(-bound, bound, 3) for _ in range(20)
    ]:
        est.estimated_inertia_into(model.inertia, theta, j, j_inv)
        np.testing.assert_array_equal(j, est.estimated_inertia(model.inertia, theta))
        np.testing.assert_allclose(j_inv, np.linalg.inv(j), rtol=1e-13, atol=0)
        np.testing.assert_allclose(j_inv @ j, np.eye(3), rtol=0, atol=1e-14)


def test_inertia_columns_of_the_jacobian_match_central_differences(case):
    """∂ω̇/∂θ of (issue 12) against central differences of the truth dynamics (3.17)."""
    model = estimator_model(case, FDI_DESIGNS["inertia"])
    rng = np.random.default_rng(3)
    w = rng.normal(0, 2e-3, 3)
    ws = rng.normal(50, 10, 4)
    tf = rng.normal(0, 5e-3, 4)
    ext = rng.normal(0, 0.5, 3)
    u = rng.normal(0, 0.05, 4)
    theta = rng.normal(0, 0.05, 3)
    j0 = model.inertia
    j = est.estimated_inertia(j0, theta)
    f14 = est.filter_jacobian(w, ws, j, np.linalg.inv(j), model.wheel_axes, model.wheel_inertia)
    f = est.inertia_jacobian(
        f14,
        w,
        ws,
        tf,
        ext,
        u,
        j,
        np.linalg.inv(j),
        np.diag(j0).copy(),
        model.wheel_axes,
        model.wheel_inertia,
    )
    assert f.shape == (17, 17)
    np.testing.assert_array_equal(f[:14, :14], f14)

    def w_dot(th):
        jj = est.estimated_inertia(j0, th)
        x = np.r_[0.0, 0.0, 0.0, 1.0, w, ws]
        dx = np.empty(11)
        state_derivative(
            x,
            ext,
            u,
            tf,
            jj,
            np.linalg.inv(jj),
            model.wheel_axes,
            model.wheel_inertia,
            np.array([0.0, 0.0, 1.0]),
            np.ones((4, 2)),
            dx,
        )
        return dx[4:7]

    h = 1e-6
    for a in range(3):
        e = np.zeros(3)
        e[a] = h
        fd = (w_dot(theta + e) - w_dot(theta - e)) / (2 * h)
        np.testing.assert_allclose(f[3:6, 14 + a], fd, rtol=1e-6, atol=1e-6 * np.abs(fd).max())
    assert not f[14:].any()


#: Every source of Table 5.3 but the thrusters': their misalignments' torque during the
#: firings is a per-firing bias the filter takes as white noise (the thruster term), and
#: the inertia states, observable only through the same accelerations, take part of it
#: up (environment-notes.md, item 82).
ALL_BUT_THRUSTERS = tuple(s for s in UNCERTAINTY_SOURCES if s != "thrusters")


@pytest.mark.parametrize(
    "seed, design, uncertain",
    [(11, "inertia", "inertia"), (12, "inertia", "inertia"), (21, "robust", ALL_BUT_THRUSTERS)],
)
def test_inertia_states_converge_to_the_drawn_inertia_within_3_sigma(
    case, seed, design, uncertain
):
    """On runs with the inertia errors of Table 5.3, θ̂ stays within 3σ of the drawn δ."""
    run = aocs.simulate(
        seed=seed, uncertain=uncertain, fdi=design, calibration=calibration_for(case, design)
    )
    truth = run.uncertainty.inertia_rel_error
    est_ = run.traces.estimate[:, 14:17]
    sig = run.traces.sigma[:, 14:17]
    after_slew = run.t_s >= 2400.0  # the end of the first slew: observable from there
    z = np.abs(est_[after_slew] - truth) / sig[after_slew]
    print(f"\n[inertia states, seed {seed}] δ {truth.round(4)}, max |θ̂ - δ|/σ {z.max(0).round(2)}")
    assert np.all(z <= 3.0)
    # and the estimate is informative: σ far below the prior's 5 %
    assert np.all(sig[-1] < 0.2 * case.uncertainty.inertia_rel_sigma)


@pytest.mark.parametrize("seed", [12, 31])
def test_rate_unit_states_converge_to_the_drawn_misalignment_within_3_sigma(case, seed):
    """With every source of Table 5.3 on, ε̂ stays within 3σ of the drawn rotation vector."""
    run = aocs.simulate(
        seed=seed, uncertain=True, fdi="robust", calibration=calibration_for(case, "robust")
    )
    u = run.uncertainty
    truth = u.rmu_angle_rad * np.asarray(u.rmu_axis)  # (3.15): the angle about the axis
    r0 = FDI_DESIGNS["robust"].rate_unit_states
    est_ = run.traces.estimate[:, r0 : r0 + 3]
    sig = run.traces.sigma[:, r0 : r0 + 3]
    after_slew = run.t_s >= 2400.0
    z = np.abs(est_[after_slew] - truth) / sig[after_slew]
    print(f"\n[rate-unit states, seed {seed}] ε {truth}, max |ε̂ - ε|/σ {z.max(0).round(2)}")
    assert np.all(z <= 3.0)
    # informative: the slews shrink σ below the prior's (σ_angle / √3 per component)
    prior = np.deg2rad(case.uncertainty.rmu_misalignment_deg) / np.sqrt(3.0)
    assert np.all(sig[-1] < 0.6 * prior)


def _drawn_thruster_alignment(case, u):
    """The drawn misalignments on the filter's two axes per thruster (the states' truth)."""
    delta = u.thruster_angles_rad[:, None] * np.asarray(u.thruster_rotation_axes)  # (3.8)
    return np.einsum("ikc,ik->ic", thruster_alignment_axes(case), delta).ravel()


def test_thruster_alignment_torque_is_the_first_order_torque_error(case):
    """F u r × (f' - f) of the truth's rotated directions (3.8), against the states' torque."""
    thr = case.thrusters
    torque = estimator_model(case, FDI_DESIGNS["robust"]).alignment_torque
    axes = thruster_alignment_axes(case)
    # the axes are orthonormal and normal to the nominal direction
    for i in range(thr.count):
        np.testing.assert_allclose(axes[i].T @ axes[i], np.eye(2), atol=1e-12)
        np.testing.assert_allclose(thr.force_directions[i] @ axes[i], 0.0, atol=1e-12)
    u = draw_uncertainty(case, np.random.default_rng(3))
    exact = thr.max_thrust_N[:, None] * np.cross(
        thr.positions_m, u.thruster_directions(case) - thr.force_directions
    )
    linear = np.einsum("ijc,ic->ij", torque, _drawn_thruster_alignment(case, u).reshape(12, 2))
    # first order: the rest is O(δ²), δ ≈ 0.5° = 8.7 mrad
    scale = np.abs(exact).max()
    np.testing.assert_allclose(linear, exact, atol=2e-2 * scale)
    assert np.abs(linear - exact).max() > 0.0


@pytest.mark.parametrize("seed", [12, 31])
def test_thruster_and_inertia_states_converge_with_every_source_on(case, seed):
    """All of Table 5.3 on: δ̂ and θ̂ of the robust design stay within 3σ of the draw."""
    run = aocs.simulate(
        seed=seed, uncertain=True, fdi="robust", calibration=calibration_for(case, "robust")
    )
    u = run.uncertainty
    a0 = FDI_DESIGNS["robust"].thruster_alignment_states
    after_slew = run.t_s >= 2400.0
    for name, sl, truth in [
        ("thruster", slice(a0, a0 + 24), _drawn_thruster_alignment(case, u)),
        ("inertia", slice(14, 17), u.inertia_rel_error),
    ]:
        est_ = run.traces.estimate[after_slew, sl]
        sig = run.traces.sigma[after_slew, sl]
        z = np.abs(est_ - truth) / sig
        print(f"\n[{name} states, seed {seed}] max |x̂ - x|/σ {z.max():.2f}")
        assert np.all(z <= 3.0)
    # informative: every thruster's σ below its prior (σ_ε/√2) by the end of the run
    prior = np.deg2rad(case.uncertainty.thruster_misalignment_deg) / np.sqrt(2.0)
    assert np.all(run.traces.sigma[-1, a0 : a0 + 24] < prior)


@pytest.mark.parametrize(
    ("design", "uncertain"),
    [
        ("robust", False),
        ("robust", "inertia"),
        ("robust", True),
        ("robust_thruster_noise", True),
    ],
)
def test_robust_filter_consistency_app_b2(case, design, uncertain):
    """App. B.2 with the robust filters: ≥ 99.5 % inside ±3σ, nominal and uncertain runs."""
    run = aocs.simulate(
        seed=21, uncertain=uncertain, fdi=design, calibration=calibration_for(case, design)
    )
    frame = run.to_frame()
    columns = list(frame.columns)
    assert columns == [c for c in aocs.COLUMNS if c in columns]
    if design == "robust":  # every state of COLUMNS: inertia, thrusters', rate unit's
        assert columns == list(aocs.COLUMNS)
    table = consistency_table(frame)
    print(f"\n[{design} consistency, {uncertain}]\n{table['within_pct'].round(2).to_string()}")
    assert (table["within_pct"] >= 99.5).all()


# ---------------------------------------------------------------- the thruster term


def test_thruster_error_psd_matches_drawn_misalignments(case):
    """The torque-error covariance of (issue 12) against drawn misalignments (3.8)."""
    psd = thruster_error_psd(case, 1.0)
    thr = case.thrusters
    rng = np.random.default_rng(5)
    draws = [draw_uncertainty(case, rng).thruster_directions(case) for _ in range(4000)]
    errs = np.array(
        [
            thr.max_thrust_N[:, None] * np.cross(thr.positions_m, d - thr.force_directions)
            for d in draws
        ]
    )  # (draws, 12, 3)
    for i in (0, 5, 11):
        cov = errs[:, i, :].T @ errs[:, i, :] / len(draws)
        scale = np.abs(psd[i]).max()
        np.testing.assert_allclose(cov, psd[i], atol=0.08 * scale)


def test_designs_without_the_thruster_term_have_none(case):
    assert not estimator_model(case).thruster_error_psd.any()
    assert not estimator_model(case, FDI_DESIGNS["robust"]).thruster_error_psd.any()
    assert estimator_model(case, FDI_DESIGNS["robust_thruster_noise"]).thruster_error_psd.any()


# ---------------------------------------------------------------- filterpy cross-check


K0 = 6000  # 600 s: the first slew starts, the thrusters fire, θ is being observed
N_CROSS = 600


def _robust_inputs(case, run, model):
    """What the filter is fed: tracker quaternions, RMU, tachometers, u, commanded torque."""
    tr = run.traces
    sched = run._scenario.schedule
    prod = sched[:, :, None] * model.thrust_torque[None, :, :]
    thr = np.cumsum(prod, axis=1)[:, -1, :]  # the kernel's summation order, bit for bit
    return tr.q_str, tr.rate_meas, tr.wheel_speed_meas, tr.wheel_cmd, thr, sched


def _commanded_torque(model, x, thr_k, sched_k):
    """The thrusters' torque the filter predicts with: nominal, plus any misalignments'."""
    a0 = model.design.thruster_alignment_states
    if a0 < 0:
        return thr_k
    alpha = x[a0 : a0 + 24].reshape(12, 2)
    return thr_k + np.einsum("i,ijc,ic->j", sched_k, model.alignment_torque, alpha)


def _robust_predict_inputs(model, x, thr_k, u_k, sched_k, dt):
    """Ĵ(θ̂), F (n×n), Φ, Q_d of the step, as the kernel forms them (issue 12).

    ``thr_k`` is :func:`_commanded_torque`'s.
    """
    j = est.estimated_inertia(model.inertia, x[14:17])
    j_inv = np.linalg.inv(j)
    f14 = est.filter_jacobian(x[3:6], x[6:10], j, j_inv, model.wheel_axes, model.wheel_inertia)
    f = est.inertia_jacobian(
        f14,
        x[3:6],
        x[6:10],
        x[10:14],
        thr_k + model.disturbance,
        u_k,
        j,
        j_inv,
        np.diag(model.inertia).copy(),
        model.wheel_axes,
        model.wheel_inertia,
    )
    f = est.padded_jacobian(f, model.p0_diag.shape[0])  # the rate-unit states: constants
    a0 = model.design.thruster_alignment_states
    if a0 >= 0:  # ∂ω̇/∂δ_i = Ĵ⁻¹ u_i F_i A_i [e_a e_b]
        f = f.copy()
        for i in range(12):
            f[3:6, a0 + 2 * i : a0 + 2 * i + 2] = j_inv @ (sched_k[i] * model.alignment_torque[i])
    q = model.q_psd.copy()
    torque = np.einsum("i,iab->ab", sched_k**2, model.thruster_error_psd)
    q[3:6, 3:6] += j_inv @ torque @ j_inv.T
    return j, j_inv, f, est.transition_matrix(f, dt), est.discrete_process_noise(f, q, dt)


def _robust_prior(model, x, q_hat, thr_k, u_k, j, j_inv, dt):
    q_new, w, v = est.propagate_state(
        q_hat,
        x[3:6].copy(),
        x[6:10].copy(),
        x[10:14].copy(),
        thr_k,
        u_k,
        dt,
        j,
        j_inv,
        model.disturbance,
        model.wheel_axes,
        model.wheel_inertia,
    )
    x_new = x.copy()
    x_new[3:6], x_new[6:10] = w, v
    return x_new, q_new


def _robust_fast_step(model, inputs, k, x, p, q, dt, limit=np.inf):
    """One kernel cycle of the robust filter: predict from step k, update with k+1."""
    q_str, rate, wheel, u, thr, sched = inputs
    thr_k = _commanded_torque(model, x, thr[k], sched[k])
    j, j_inv, _, phi, qd = _robust_predict_inputs(model, x, thr_k, u[k], sched[k], dt)
    p = est.propagate_covariance(p, phi, qd)
    x, q = _robust_prior(model, x, q, thr_k, u[k], j, j_inv, dt)
    z = np.r_[
        est.attitude_measurement(q_str[k + 1, 0], q),
        est.attitude_measurement(q_str[k + 1, 1], q),
        rate[k + 1],
        wheel[k + 1],
    ]
    q = est.measurement_update(
        x,
        p,
        q,
        z,
        model.r_diag,
        u[k],
        model.wheel_inertia,
        model.gamma,
        np.zeros(13),
        np.zeros(13),
        limit,
        model.design.rate_unit_states,
    )
    return x, p, q


@pytest.mark.parametrize(("design", "n_states"), [("robust_thruster_noise", 20), ("robust", 44)])
def test_robust_filter_equals_a_filterpy_reference_over_a_slew(case, design, n_states):
    """The robust filter's sequential updates against filterpy's batch EKF, to 1e-9.

    Both start at K0 from the kernel's recorded posterior (P = diag σ²) and are fed the
    recorded measurements and inputs. Reference: ``filterpy.kalman.predict``/``update``
    (13×13 S; H of (4.24) with zero columns for θ and the thrusters' misalignments, and
    the rate unit's rows of the misalignment states, ``h = ω + ε × ω`` linearised at the
    prior: the EKF's
    ``y = z - h(x⁻)`` is passed to filterpy's linear update as ``z - h(x⁻) + H x⁻``), the
    MEKF reset (4.25)-(4.26) and the friction sign logic (4.27)-(4.29) written out;
    shared: the model, F, Φ and Q_d.
    """
    from filterpy.kalman import predict, update

    run = aocs.simulate(seed=7, fdi=design, calibration=calibration_for(case, design))
    model = estimator_model(case, FDI_DESIGNS[design])
    inputs = _robust_inputs(case, run, model)
    q_str, rate, wheel, u, thr, sched = inputs
    dt = case.simulation.dt_s
    n = model.p0_diag.shape[0]
    r0 = model.design.rate_unit_states
    a0 = model.design.thruster_alignment_states
    assert n == n_states and r0 == n - 3  # the rate-unit states come last
    h_lin = np.zeros((13, n))
    h_lin[0:3, 0:3] = h_lin[3:6, 0:3] = np.eye(3)
    h_lin[9:13, 6:10] = np.eye(4)

    def skew(v):
        return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])

    r = np.diag(model.r_diag)
    tr = run.traces
    xr, qr = tr.estimate[K0].copy(), tr.q_hat[K0].copy()
    pr = np.diag(tr.sigma[K0] ** 2)
    xf, qf, pf = xr.copy(), qr.copy(), pr.copy()
    jw, gamma = model.wheel_inertia, model.gamma
    worst = {"x": 0.0, "P": 0.0, "P_in_sigmas": 0.0, "q": 0.0}
    theta_moved = eps_moved = alignment_moved = 0.0
    for k in range(K0, K0 + N_CROSS):
        # reference
        thr_k = _commanded_torque(model, xr, thr[k], sched[k])
        j, j_inv, _, phi, qd = _robust_predict_inputs(model, xr, thr_k, u[k], sched[k], dt)
        x_prior, q_prior = _robust_prior(model, xr, qr, thr_k, u[k], j, j_inv, dt)
        _, p_prior = predict(xr, pr, F=phi, Q=qd)
        z = np.r_[
            est.attitude_measurement(q_str[k + 1, 0], q_prior),
            est.attitude_measurement(q_str[k + 1, 1], q_prior),
            rate[k + 1],
            wheel[k + 1],
        ]
        tf_prior = x_prior[10:14].copy()
        w_p, eps_p = x_prior[3:6], x_prior[r0 : r0 + 3]
        h = h_lin.copy()
        h[6:9, 3:6] = np.eye(3) + skew(eps_p)  # ∂(ω + ε × ω)/∂ω
        h[6:9, r0 : r0 + 3] = -skew(w_p)  # ∂(ε × ω)/∂ε
        hx = h_lin @ x_prior
        hx[6:9] = w_p + np.cross(eps_p, w_p)
        x_post, pr = update(x_prior, p_prior, z - hx + h @ x_prior, r, h)
        dg = x_post[0:3].copy()
        e = np.r_[dg, 1.0] / np.sqrt(1.0 + dg @ dg)
        qv, q4, pv, p4 = e[:3], e[3], q_prior[:3], q_prior[3]
        qr = np.r_[q4 * pv + p4 * qv - np.cross(qv, pv), q4 * p4 - qv @ pv]
        qr /= np.linalg.norm(qr)
        x_post[0:3] = 0.0
        for i in range(4):
            inc = x_post[10 + i] - tf_prior[i]
            if abs(jw * x_post[6 + i]) < gamma:
                sgn = -np.copysign(1.0, u[k][i] + tf_prior[i])
            else:
                sgn = -np.copysign(1.0, x_post[6 + i])
            x_post[10 + i] = sgn * (abs(tf_prior[i]) + sgn * inc)
        theta_moved = max(theta_moved, float(np.abs(x_post[14:17] - xr[14:17]).max()))
        eps_moved = max(eps_moved, float(np.abs(x_post[r0 : r0 + 3] - xr[r0 : r0 + 3]).max()))
        if a0 >= 0:
            moved = float(np.abs(x_post[a0 : a0 + 24] - xr[a0 : a0 + 24]).max())
            alignment_moved = max(alignment_moved, moved)
        xr = x_post
        # package fast path
        xf, pf, qf = _robust_fast_step(model, inputs, k, xf, pf, qf, dt)
        scale = np.abs(xr) + 1e-3 * np.abs(tr.estimate[K0 : K0 + N_CROSS]).max(0) + 1e-300
        worst["x"] = max(worst["x"], float(np.max(np.abs(xf - xr) / scale)))
        d = np.sqrt(np.diag(pr))
        # relative to the entry, below a correlation of 1e-5 relative to σ_i σ_j: with 44
        # states, near-zero covariances are differences of sums that cancel, whose
        # round-off shows only relative to the sum's own size (the second figure)
        dd = np.outer(d, d)
        worst["P"] = max(worst["P"], float(np.max(np.abs(pf - pr) / (np.abs(pr) + 1e-5 * dd))))
        worst["P_in_sigmas"] = max(worst["P_in_sigmas"], float(np.max(np.abs(pf - pr) / dd)))
        worst["q"] = max(worst["q"], float(np.max(np.abs(qf - qr))))
    print(
        f"\n[{design} cross-check] {N_CROSS} steps from {K0}: {worst}, θ moved {theta_moved:.2e},"
        f" ε moved {eps_moved:.2e}"
    )
    assert theta_moved > 0.0 and eps_moved > 0.0  # the added states were updated
    assert (alignment_moved > 0.0) == (a0 >= 0)
    assert max(worst["x"], worst["P"], worst["q"]) <= 1e-9
    assert worst["P_in_sigmas"] <= 1e-13


@pytest.mark.parametrize("design", ["robust_thruster_noise", "robust"])
def test_robust_fast_path_reproduces_the_kernel_from_its_start(case, design):
    """From the kernel's initialisation, the offline fast path gives the recorded filter."""
    run = aocs.simulate(seed=8, fdi=design, calibration=calibration_for(case, design))
    model = estimator_model(case, FDI_DESIGNS[design])
    inputs = _robust_inputs(case, run, model)
    q_str, rate, wheel = inputs[:3]
    dt = case.simulation.dt_s
    tr = run.traces
    x = np.zeros(model.p0_diag.shape[0])
    x[3:6], x[6:10] = rate[0], wheel[0]
    q = q_str[0, 0].copy()
    p = np.diag(model.p0_diag)
    limit = 0.045 + 2e-4 * 68.0 / 0.1  # never reached in a fault-free run
    worst = 0.0
    for k in range(6500):  # through the start of the first slew
        x, p, q = _robust_fast_step(model, inputs, k, x, p, q, dt, limit)
        b = tr.estimate[k + 1]
        scale = np.abs(b) + 1e-3 * np.abs(tr.estimate[: k + 2]).max(0) + 1e-300
        worst = max(worst, float(np.max(np.abs(x - b) / scale)))
        worst = max(
            worst, float(np.max(np.abs(np.sqrt(np.diag(p)) - tr.sigma[k + 1]) / tr.sigma[k + 1]))
        )
    print(f"\n[robust replay] 6500 steps, max relative difference {worst:.2e}")
    assert worst <= 1e-9


def test_a_diverged_filter_alarms_on_every_residual_and_the_loop_holds(case, monkeypatch):
    """A filter that is no longer finite raises an alarm everywhere, never an exception."""
    import aocs.simulation as sim

    real = sim._loop_params

    def broken(*args, **kwargs):
        # an impossible initial covariance: the first update makes the state NaN
        p = real(*args, **kwargs)
        p0 = p.fdi_model.p0_diag.copy()
        p0[3] = np.nan
        return p._replace(fdi_model=p.fdi_model._replace(p0_diag=p0))

    monkeypatch.setattr(sim, "_loop_params", broken)
    run = aocs.simulate(aocs.Fault(), seed=11, case=case, record_every=0, fdi="robust")
    monkeypatch.undo()
    dt = case.simulation.dt_s
    assert run.filter_diverged_s == pytest.approx(dt)
    # every residual alarms at the arming time
    np.testing.assert_allclose(run.first_cross_s, case.fdi.arm_after_s, atol=dt / 2)
    assert run.outcome()["false_alarm"]
    # the wheels fall back on the model's friction compensation: the loop of no FDI system
    assert np.isfinite(run.x_final).all()
    alone = aocs.simulate(aocs.Fault(), seed=11, case=case, record_every=0, fdi=False)
    np.testing.assert_allclose(run.pointing_rms_arcsec, alone.pointing_rms_arcsec, rtol=1e-3)


def test_the_inertia_states_stay_inside_their_bound(case):
    """θ̂ is projected onto the physical set after every update, even after a fault.

    The study's uncertain stuck-open run 29 once drove θ̂ below -1 (a singular Ĵ) and
    stopped with an exception.
    """
    from aocs.montecarlo import sampling

    bound = FDI_DESIGNS["robust"].inertia_bound
    fault = aocs.Fault("stuck_open", component=12, t_f_s=1660.9353283565204)
    seed = sampling.run_seed(2019, "stuck_open", 29)
    run = aocs.simulate(fault, seed=seed, case=case, uncertain=True, record_every=50, fdi="robust")
    theta = run.traces.estimate[:, 14:17]
    assert np.isfinite(theta).all()
    assert (np.abs(theta) <= bound).all()


# ---------------------------------------------------------------- exact re-thresholding


@pytest.mark.parametrize("fdi", ["thesis", "robust"])
def test_rethresholding_at_kept_scales_equals_the_kernel_and_a_rerun(tmp_path, case, fdi):
    """Scale 1 reproduces the kernel's outcome; other kept scales equal a full rerun."""
    from aocs.fdi.outcome import CROSSING_SCALES
    from aocs.fdi.redecide import GROUPS, group_thresholds
    from aocs.montecarlo import sampling
    from aocs.montecarlo.thresholds import rethreshold_at_scales

    cal = default_calibration(case, fdi=fdi)
    rows = pd.concat(
        [
            campaign.run(k, 2, out_dir=tmp_path, workers=1, progress=False, fdi=fdi)
            for k in ("leakage", "rw_friction")
        ],
        ignore_index=True,
    )
    same = rethreshold_at_scales(rows, cal.thresholds, {}, case)
    for c in ("false_alarm", "detected", "missed", "isolated_as", "equipment_isolated"):
        assert same[c].tolist() == rows[c].tolist(), c
    np.testing.assert_array_equal(same["detection_time_s"], rows["detection_time_s"])
    assert rows["detected"].any()

    def reruns_at(thresholds):
        for i, row in rows.iterrows():
            fault = sampling.row_fault(row.to_dict(), case)
            seed = sampling.run_seed(2019, row["kind"], int(row["run_index"]))
            run = aocs.simulate(
                fault,
                seed=seed,
                case=case,
                record_every=0,
                calibration=cal.with_thresholds(thresholds),
                fdi=fdi,
            )
            yield i, row, run.outcome()

    scales = {"rate": 0.5, "wheel_friction": CROSSING_SCALES[-1], "attitude": 0.25}
    other = rethreshold_at_scales(rows, cal.thresholds, scales, case)
    for i, _, rerun in reruns_at(group_thresholds(cal.thresholds, scales)):
        for c in ("false_alarm", "detected", "missed"):
            assert bool(other[c].iat[i]) == rerun[c], (i, c)
        a, b = other["detection_time_s"].iat[i], rerun["detection_time_s"]
        assert a == b or (np.isnan(a) and np.isnan(b)), (i, a, b)

    # one scale for every group: the isolation is exact too
    scale = CROSSING_SCALES[4]
    uniform = rethreshold_at_scales(rows, cal.thresholds, dict.fromkeys(GROUPS, scale), case)
    reruns = []
    for i, row, rerun in reruns_at(scale * cal.thresholds):
        for c in ("false_alarm", "detected", "isolated_as", "equipment_isolated"):
            assert uniform[c].iat[i] == rerun[c], (i, c)
        reruns.append({**row.to_dict(), **rerun})

    # the campaign explorer is exact at that scale: its table is the reruns' indices
    from aocs.explore import EXPLORER_COLUMNS, CampaignThresholdExplorer
    from aocs.montecarlo.metrics import case_summary

    explorer = CampaignThresholdExplorer(rows, case=case, calibration=cal)
    table = explorer.rates(dict.fromkeys(GROUPS, scale))
    assert explorer.exact
    expected = case_summary(pd.DataFrame(reruns), with_times=False)
    for c in EXPLORER_COLUMNS:
        np.testing.assert_array_equal(table[(c, "current")], expected[c].astype(float))
    explorer.rates({"rate": 0.7})
    assert not explorer.exact


def test_rethresholding_refuses_a_scale_that_is_not_kept(case):
    from aocs.montecarlo.thresholds import rethreshold_at_scales

    with pytest.raises(ValueError, match="one of the kept crossing scales"):
        rethreshold_at_scales(pd.DataFrame(), np.ones(17), {"rate": 0.7}, case)


def test_studies_refuse_a_bad_design_before_running(tmp_path):
    from aocs.montecarlo import study

    with pytest.raises(ValueError, match="robust"):
        study.study(1, out_dir=tmp_path, fdi="robst")
    with pytest.raises(ValueError, match="robust"):
        study.design_comparison(1, designs="thesis,robst", out_dir=tmp_path)
    with pytest.raises(ValueError, match="thesis' FDI design only"):
        study.load_or_run(tmp_path, thresholds="uncertain", fdi="robust")
    assert not any(tmp_path.iterdir())
