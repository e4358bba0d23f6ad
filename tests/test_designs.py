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
from aocs.fdi.calibration import Calibration, default_calibration
from aocs.fdi.consistency import consistency_table
from aocs.fdi.designs import FDI_DESIGNS, fdi_design
from aocs.fdi.estimator import estimator_model, thruster_error_psd
from aocs.model.uncertainty import draw_uncertainty
from aocs.montecarlo import campaign
from aocs.montecarlo.calibrate import calibrate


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


@pytest.mark.parametrize("seed", [11, 12])
def test_inertia_states_converge_to_the_drawn_inertia_within_3_sigma(case, seed):
    """On runs with the inertia errors of Table 5.3, θ̂ stays within 3σ of the drawn δ."""
    run = aocs.simulate(
        seed=seed, uncertain="inertia", fdi="inertia", calibration=calibration_for(case, "inertia")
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


@pytest.mark.parametrize("uncertain", [False, "inertia"])
def test_robust_filter_consistency_app_b2(case, uncertain):
    """App. B.2 with the 17-state filter: ≥ 99.5 % inside ±3σ, nominal and inertia runs."""
    run = aocs.simulate(
        seed=21, uncertain=uncertain, fdi="robust", calibration=calibration_for(case, "robust")
    )
    frame = run.to_frame()
    assert list(frame.columns) == list(aocs.COLUMNS)  # the inertia states included
    table = consistency_table(frame)
    print(f"\n[robust consistency, {uncertain}]\n{table['within_pct'].round(2).to_string()}")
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
    assert estimator_model(case, FDI_DESIGNS["robust"]).thruster_error_psd.any()
