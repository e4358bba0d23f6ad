"""The FDI system in the closed loop: filter consistency (App. B.2), alarms, sample faults."""

import numpy as np
import pytest
from scipy import stats

import aocs
from aocs.core.quaternion import quat_conjugate, quat_multiply
from aocs.fdi.calibration import default_calibration
from aocs.fdi.isolation import RESIDUAL_GROUPS, RESIDUAL_NAMES
from aocs.montecarlo.calibrate import CALIBRATION_SEED_BASE, calibrate
from aocs.simulation import MEASUREMENT_NAMES
from aocs.thesis import SAMPLE_FAULTS

ARCSEC = np.pi / 180 / 3600
SEED = 4242


@pytest.fixture(scope="module")
def case():
    return aocs.load_case()


@pytest.fixture(scope="module")
def run(case):
    return aocs.simulate(seed=SEED, case=case)


def true_errors(run):
    """True minus estimated ω, ω_w and T_f, and their 1-sigma, after arming."""
    df = run.to_frame()
    arm = df.index >= run.case.fdi.arm_after_s
    truth = {
        **{f"rate_{a}": df[f"rate_{a}_rad_s"] for a in "xyz"},
        **{f"wheel{i}_speed": df[f"wheel{i}_speed_rad_s"] for i in range(1, 5)},
        **{f"wheel{i}_friction": df[f"wheel{i}_friction_Nm"] for i in range(1, 5)},
    }
    return {
        name: ((t - df[f"est_{name}"])[arm].to_numpy(), df[f"est_{name}_sigma"][arm].to_numpy())
        for name, t in truth.items()
    }


def test_true_errors_inside_3_sigma(run):
    """App. B.2 / Table B.2: each ω, ω_w, T_f true error inside ±3σ ≥ 99.5 % of the time."""
    print("\nstate            within ±3σ  (thesis: 99.79-99.94 %)")
    for name, (err, sig) in true_errors(run).items():
        share = np.mean(np.abs(err) <= 3 * sig)
        print(f"{name:16s} {100 * share:7.2f} %")
        assert share >= 0.995, name


def test_measurement_errors_inside_3_sigma_of_innovation_covariance(run):
    """App. B.2 / Table B.3: innovations inside ±3 sqrt(S_jj) ≥ 99.5 % of the time."""
    df = run.to_frame()
    arm = df.index >= run.case.fdi.arm_after_s
    print("\nmeasurement      within ±3σ  (thesis: 99.76-99.93 %)")
    for name in MEASUREMENT_NAMES:
        nu = df[f"innovation_{name}"][arm].to_numpy()
        s = df[f"innovation_{name}_sigma"][arm].to_numpy()
        share = np.mean(np.abs(nu) <= 3 * s)
        print(f"{name:16s} {100 * share:7.2f} %")
        assert share >= 0.995, name


def test_nees_averaged_over_20_runs_within_chi2_upper_bound(case):
    """Average NEES of the 14 states over 20 runs vs the 95 % χ²(20·14)/20 band."""
    n_runs, every = 20, 100
    nees = []
    for seed in range(500, 500 + n_runs):
        r = aocs.simulate(seed=seed, case=case, record_every=every, record_covariance=True)
        tr = r.traces
        k0 = int(case.fdi.arm_after_s / case.simulation.dt_s) // every
        eps = []
        for k in range(k0, tr.q.shape[0]):
            dq = quat_multiply(tr.q[k], quat_conjugate(tr.q_hat[k]))
            e = np.concatenate(
                [
                    dq[:3] / dq[3],  # true δg, Gibbs vector (4.8), (4.12)
                    tr.rate[k] - tr.estimate[k, 3:6],
                    tr.wheel_speed[k] - tr.estimate[k, 6:10],
                    tr.friction[k] - tr.estimate[k, 10:14],
                ]
            )
            eps.append(e @ np.linalg.solve(tr.covariance[k], e))
        nees.append(eps)
    mean_nees = np.mean(nees, axis=0)
    dof = 14
    lo, hi = stats.chi2.ppf([0.025, 0.975], n_runs * dof) / n_runs
    above = np.mean(mean_nees > hi)
    below = np.mean(mean_nees < lo)
    print(
        f"\nNEES over {n_runs} runs: time mean {mean_nees.mean():.2f} (dof {dof}); "
        f"95 % band [{lo:.2f}, {hi:.2f}]; above {100 * above:.1f} %, below {100 * below:.1f} %"
    )
    assert mean_nees.mean() <= hi
    assert above <= 0.05


def test_attitude_estimate_error_below_2_arcsec(run):
    rms = run.attitude_estimate_rms_rad / ARCSEC
    print(f"\nattitude estimation error RMS [arcsec]: {np.round(rms, 3)}")
    assert np.all(rms < 2.0)


def test_covariance_stays_positive(run):
    sig = run.traces.sigma
    assert np.all(np.isfinite(sig)) and np.all(sig > 0)


@pytest.mark.parametrize("seed", range(101, 111))
def test_fault_free_runs_raise_no_alarm(case, seed):
    r = aocs.simulate(seed=seed, case=case, record_every=0)
    o = r.outcome()
    margin = r.calibration.thresholds / np.maximum(r.fdi.glr_max_before, 1e-300)
    print(
        f"seed {seed}: smallest threshold margin {margin.min():.2f} "
        f"({RESIDUAL_NAMES[int(np.argmin(margin))]})"
    )
    assert not o["false_alarm"]
    assert np.all(r.fdi.first_cross < 0)


# the sample runs of 5.3 and what the thesis isolates them as
EXPECTED_LABELS = {
    "leakage": "thrusters",
    "loe": "thrusters",
    "stuck_closed": "thrusters",
    "stuck_open": "thrusters",
    "rw_friction": "rw3_friction",
    "rw_tachometer": "rw1_tachometer",
}
SAMPLES = [(SAMPLE_FAULTS[k], label) for k, label in EXPECTED_LABELS.items()]


@pytest.mark.parametrize(("fault", "label"), SAMPLES, ids=[f.kind for f, _ in SAMPLES])
def test_thesis_sample_faults_detected_and_isolated(case, fault, label):
    """The sample runs of 5.3 (Figs. 5.10-5.19): detected, isolated, right residuals fire."""
    r = aocs.simulate(fault, seed=SEED, case=case, record_every=0)
    o = r.outcome()
    print(
        f"\n{fault.kind}: isolated as {o['isolated_as']} after "
        f"{o['detection_time_s']:.1f} s from {o['fired']}"
    )
    assert o["detectable"] and o["detected"] and not o["false_alarm"]
    assert o["isolated_as"] == label
    fired = set(o["fired"].split(","))
    groups = {g: {RESIDUAL_NAMES[i] for i in idx} for g, idx in RESIDUAL_GROUPS.items()}
    # attitude residuals are not affected by any of the faults (4.1.7, Figs. 5.10-5.19)
    assert np.all(
        r.fdi.glr_max_after[list(RESIDUAL_GROUPS["attitude"])]
        < r.calibration.thresholds[list(RESIDUAL_GROUPS["attitude"])]
    )
    if label == "thrusters":
        assert fired <= groups["rate"] and fired  # Fig. 5.10b, 5.13b, 5.15b, 5.17b
    elif label == "rw3_friction":
        assert fired == {"wheel3_friction"}  # Fig. 5.18b: only RW3's friction GLR
    else:
        assert {"wheel1_speed", "wheel1_friction"} <= fired  # Fig. 5.19: both cross together
        assert fired - groups["rate"] == {"wheel1_speed", "wheel1_friction"}


@pytest.mark.parametrize("uncertain", [False, True])
def test_shipped_calibration_provenance(case, uncertain):
    cal = default_calibration(case, uncertain=uncertain)
    prov = cal.provenance
    print({k: v for k, v in prov.items() if k != "max_fault_free_glr"})
    assert prov["source"] == "aocs.montecarlo.calibrate.calibrate"
    assert prov.get("uncertain", False) is uncertain  # files before the switch: nominal
    assert prov["n_runs"] >= 50 and prov["seeds"][0] >= CALIBRATION_SEED_BASE
    g_max = np.array(prov["max_fault_free_glr"])
    np.testing.assert_allclose(cal.thresholds, prov["margin"] * g_max)
    assert prov["margin"] > 1


@pytest.mark.parametrize("uncertain", [False, True])
def test_calibration_moments_and_thresholds_recomputed_from_traces(case, uncertain):
    """calibrate() pools μ, σ and sets Υ = margin · max GLR: recomputed here from traces."""
    seeds_base, n = CALIBRATION_SEED_BASE + 900, 2
    cal = calibrate(
        n_runs=n, case=case, seed_base=seeds_base, margin=1.5, workers=1, uncertain=uncertain
    )
    assert cal.provenance["uncertain"] is uncertain
    res, glr = [], []
    for i in range(n):
        r = aocs.simulate(seed=seeds_base + i, case=case, calibration=cal, uncertain=uncertain)
        arm = r.t_s >= case.fdi.arm_after_s
        res.append(r.traces.residual[arm])
        glr.append(r.traces.glr[arm].max(axis=0))
    res = np.concatenate(res)
    np.testing.assert_allclose(cal.mu, res.mean(axis=0), rtol=1e-6, atol=1e-20)
    np.testing.assert_allclose(cal.sigma, res.std(axis=0), rtol=1e-6)
    np.testing.assert_allclose(cal.thresholds, 1.5 * np.max(glr, axis=0), rtol=1e-12)


def test_default_calibration_refuses_a_non_boolean_switch(case):
    with pytest.raises(ValueError, match="uncertain must be True or False"):
        default_calibration(case, uncertain="yes")


def test_uncertain_calibration_keeps_its_own_runs_alarm_free(case):
    """Thresholds from uncertain fault-free runs: a calibration run of them stays below."""
    cal = default_calibration(case, uncertain=True)
    seed = cal.provenance["seeds"][0]
    r = aocs.simulate(seed=seed, case=case, record_every=0, calibration=cal, uncertain=True)
    assert np.all(r.fdi.first_cross < 0)
    # Υ = margin × the largest g of its runs: exact on the machine that made the shipped
    # calibration; on another the kernel's floats differ in the last bits, which 9000 s
    # of an uncertain run amplify to about 1e-6 of g (environment-notes.md 102)
    assert np.all(r.fdi.glr_max_before <= cal.thresholds / cal.provenance["margin"] * (1 + 1e-4))
