"""The FDI filter (4.1.2-4.1.4): filterpy cross-check, kernel wiring, discretisation, health.

Tolerances ("relative", RTOL = 1e-9) are defined per element as
``|a - b| <= RTOL * (|b| + scale)``, where ``b`` is the reference value and ``scale`` a
small fraction of the element's natural magnitude, so that elements that happen to sit
near zero (a rate component during a single-axis slew, a weakly correlated covariance
entry) are compared at round-off of their natural size instead of at a meaningless
pure-relative level:

- state of block s (ω, ω_w, T_f): ``scale = STATE_FLOOR * max |b_s|`` over the compared
  steps, STATE_FLOOR = 1e-3: an element above 1e-3 of its block's magnitude is held to
  (about) 1e-9 of itself, a smaller one to 1e-12 of the block's magnitude (~4500 ulps;
  where the friction estimate changes sign every step under (4.28), the elements that
  pass near zero carry a few ulps of the block's size);
- covariance entry (i, j): ``scale = 1e-6 * sqrt(P_ii P_jj)`` (the Cauchy-Schwarz bound of
  ``|P_ij|``; an entry of correlation below 1e-6 is a cancellation product whose
  round-off is of order eps * sqrt(P_ii P_jj));
- innovation j: ``scale = 1e-3 * sqrt(S_jj)`` (S from the kernel's record): an innovation
  is a difference of two numbers much larger than itself, and one that happens to fall
  at 1e-5 sigma would otherwise be asked for 1e-24 absolute accuracy. Over a whole run
  it is held to INNOVATION_RTOL = 1e-8: during a slew a rate innovation is the
  difference of two rates about 1e4 times that scale, so a few ulps of them are 1e-9 of
  it, and the replay's numpy math (SIMD paths chosen by the CPU) and the kernel's
  differ by that much: 5e-10 on one machine, 1.4e-9 on another (environment-notes.md
  102); 1e-8 of the scale is still 1e-11 sigma.
"""

import math
import time
from typing import NamedTuple

import numpy as np
import pytest
import scipy.linalg
from filterpy.common import van_loan_discretization
from filterpy.kalman import predict, update
from scipy.spatial.transform import Rotation

import aocs
from aocs.core import estimator as est
from aocs.core.dynamics import state_derivative
from aocs.fdi.estimator import estimator_model

SEED = 7
K0 = 6000  # 600 s, the start of the first slew: the rates are not zero
N_CROSS = 1000
RTOL = 1e-9
INNOVATION_RTOL = 1e-8
STATE_FLOOR = 1e-3
BLOCKS = {"rate": slice(3, 6), "wheel_speed": slice(6, 10), "friction": slice(10, 14)}


# ---------------------------------------------------------------- fixtures and helpers


@pytest.fixture(scope="module")
def case():
    return aocs.load_case()


@pytest.fixture(scope="module")
def model(case):
    return estimator_model(case)


@pytest.fixture(scope="module")
def run(case):
    return aocs.simulate(seed=SEED, case=case, record_every=1)


def selection_h():
    """H of (4.24): δg seen by both trackers, ω by the RMU, ω_w by the tachometers."""
    h = np.zeros((13, 14))
    h[0:3, 0:3] = np.eye(3)
    h[3:6, 0:3] = np.eye(3)
    h[6:9, 3:6] = np.eye(3)
    h[9:13, 6:10] = np.eye(4)
    return h


def qmul(q, p):
    """``q ⊗ p``, scalar last, ``A(q ⊗ p) = A(q) A(p)`` (the thesis' convention, 4.8)."""
    qv, q4, pv, p4 = q[:3], q[3], p[:3], p[3]
    return np.r_[q4 * pv + p4 * qv - np.cross(qv, pv), q4 * p4 - qv @ pv]


def qconj(q):
    return np.r_[-q[:3], q[3]]


def gibbs_error(q_meas, q_hat):
    """(4.22): ``<q_m ⊗ q̂⁻¹>_v / <q_m ⊗ q̂⁻¹>_s``, plain numpy."""
    e = qmul(q_meas, qconj(q_hat))
    return e[:3] / e[3]


class Inputs(NamedTuple):
    """What the filter is fed at each step (the kernel's own, by default)."""

    q_str: np.ndarray  # (n, 2, 4) tracker quaternions
    rate: np.ndarray  # (n, 3) RMU
    wheel: np.ndarray  # (n, 4) tachometers
    u: np.ndarray  # (n, 4) wheel commands u_rw of each step
    thr: np.ndarray  # (n, 3) commanded thruster torque of each step


def commanded_torque(model, run):
    """``Σ_i schedule[k, i] F_i (r_i × f_i)`` of every step, summed in the kernel's order.

    ``cumsum`` adds the 12 products one after the other, like the kernel's loop, so the
    prediction inputs are bit-identical to the kernel's (a BLAS dot would differ by ulps).
    """
    prod = run._scenario.schedule[:, :, None] * model.thrust_torque[None, :, :]
    return np.cumsum(prod, axis=1)[:, -1, :]


def measurements(inp, k, q_prior):
    """z_k of (4.21) against the predicted attitude q̂⁻, (4.22) in plain numpy."""
    return np.r_[
        gibbs_error(inp.q_str[k, 0], q_prior),
        gibbs_error(inp.q_str[k, 1], q_prior),
        inp.rate[k],
        inp.wheel[k],
    ]


def jacobian(model, x):
    return est.filter_jacobian(
        x[3:6], x[6:10], model.inertia, model.inertia_inv, model.wheel_axes, model.wheel_inertia
    )


def predicted_state(model, inp, k, x, q, dt):
    """x̂⁻, q̂⁻ of step k+1 from the posterior of step k, with the inputs of step k.

    The thruster torque is the commanded one, ``inp.thr[k]``, and the wheel command the
    ``u_rw`` of step k; δg stays 0 and T̂_f is held.
    """
    q_new, w, v = est.propagate_state(
        q,
        x[3:6].copy(),
        x[6:10].copy(),
        x[10:14].copy(),
        inp.thr[k],
        inp.u[k],
        dt,
        model.inertia,
        model.inertia_inv,
        model.disturbance,
        model.wheel_axes,
        model.wheel_inertia,
    )
    x_new = x.copy()
    x_new[3:6] = w
    x_new[6:10] = v
    return x_new, q_new


def fast_step(model, inp, k, x, p, q, dt):
    """One kernel cycle, fast path: predict from step k, update with the measurements of k+1."""
    f = jacobian(model, x)
    p = est.propagate_covariance(
        p, est.transition_matrix(f, dt), est.discrete_process_noise(f, model.q_psd, dt)
    )
    x, q = predicted_state(model, inp, k, x, q, dt)
    asym_prior = np.max(np.abs(p - p.T))
    z = np.r_[
        est.attitude_measurement(inp.q_str[k + 1, 0], q),
        est.attitude_measurement(inp.q_str[k + 1, 1], q),
        inp.rate[k + 1],
        inp.wheel[k + 1],
    ]
    innov = np.zeros(13)
    innov_var = np.zeros(13)
    q = est.measurement_update(
        x,
        p,
        q,
        z,
        model.r_diag,
        inp.u[k],  # the update of step k+1 sees u_rw of step k
        model.wheel_inertia,
        model.gamma,
        innov,
        innov_var,
    )
    return x, p, q, innov, innov_var, asym_prior


def rel_err(a, b, scale):
    """``max |a - b| / (|b| + scale)``, the measure behind every RTOL assertion."""
    return float(np.max(np.abs(a - b) / (np.abs(b) + scale)))


def covariance_rel_err(a, b):
    d = np.sqrt(np.einsum("...ii->...i", b))
    nat = d[..., :, None] * d[..., None, :]
    return rel_err(a, b, 1e-6 * nat)


@pytest.fixture(scope="module")
def inputs(model, run):
    tr = run.traces
    return Inputs(
        tr.q_str, tr.rate_meas, tr.wheel_speed_meas, tr.wheel_cmd, commanded_torque(model, run)
    )


@pytest.fixture(scope="module")
def replay(model, run, case, inputs):
    """The fast path run offline over the whole recorded run from the kernel's own start.

    The kernel initialises (4.30) with ``x̂ = [0, ω_m, ω_w,m, 0]``, ``q̂ = q_str1`` and
    ``P = diag(p0)`` at step 0, all known; fed the recorded measurements, ``u_rw`` and
    commanded openings it must reproduce every recorded filter signal.
    """
    tr = run.traces
    n = tr.estimate.shape[0]
    dt = case.simulation.dt_s
    x = np.zeros(14)
    x[3:6] = tr.rate_meas[0]
    x[6:10] = tr.wheel_speed_meas[0]
    q = tr.q_str[0, 0].copy()
    p = np.diag(model.p0_diag)
    out = {
        "estimate": np.empty((n, 14)),
        "sigma": np.empty((n, 14)),
        "q_hat": np.empty((n, 4)),
        "innovation": np.zeros((n, 13)),
        "innovation_sigma": np.zeros((n, 13)),
    }
    out["estimate"][0], out["sigma"][0], out["q_hat"][0] = x, np.sqrt(np.diag(p)), q
    asym_prior = 0.0  # largest |P - Pᵀ| after the prediction (absolute)
    asym_post = 0.0  # largest |P_ij - P_ji| / sqrt(P_ii P_jj) after the update
    checked, min_eig, min_corr_eig = [], np.inf, np.inf
    t0 = time.perf_counter()
    for k in range(n - 1):
        x, p, q, innov, innov_var, a_prior = fast_step(model, inputs, k, x, p, q, dt)
        asym_prior = max(asym_prior, a_prior)
        d = np.sqrt(np.diag(p))
        asym_post = max(asym_post, float(np.max(np.abs(p - p.T) / np.outer(d, d))))
        out["estimate"][k + 1] = x
        out["sigma"][k + 1] = d
        out["q_hat"][k + 1] = q
        out["innovation"][k + 1] = innov
        out["innovation_sigma"][k + 1] = np.sqrt(innov_var)
        if (k + 1) % 100 == 0:
            ps = 0.5 * (p + p.T)
            e = np.linalg.eigvalsh(ps)
            ec = np.linalg.eigvalsh(ps / np.outer(d, d))
            checked.append(e[0] > 0.0 and ec[0] > 0.0)
            min_eig = min(min_eig, float(e[0]))
            min_corr_eig = min(min_corr_eig, float(ec[0]))
    out.update(
        wall=time.perf_counter() - t0,
        asym_prior=asym_prior,
        asym_post=asym_post,
        pd_checked=np.array(checked),
        min_eig=min_eig,
        min_corr_eig=min_corr_eig,
    )
    return out


# ---------------------------------------------------------------- 1. filterpy cross-check


def reference_and_fast(model, inp, k0, n_steps, x0, p0, q0, dt):
    """Run the filterpy reference and the package's fast path side by side.

    Reference: ``filterpy.kalman.predict`` for ``P ← Φ P Φᵀ + Q_d``,
    ``filterpy.kalman.update`` (batch, 13×13 innovation covariance, H of (4.24),
    R = diag(r), Joseph form), then the MEKF reset (4.25)-(4.26) and the friction sign
    logic (4.27)-(4.29) written out here from the thesis. Shared with the package: the
    model (``propagate_state``) and Φ, Q_d from its Jacobian.
    """
    h = selection_h()
    r = np.diag(model.r_diag)
    jw, gamma = model.wheel_inertia, model.gamma
    xr, pr, qr = x0.copy(), p0.copy(), q0.copy()
    xf, pf, qf = x0.copy(), p0.copy(), q0.copy()
    out = {
        "x_ref": np.empty((n_steps, 14)),
        "x_fast": np.empty((n_steps, 14)),
        "p_ref": np.empty((n_steps, 14, 14)),
        "p_fast": np.empty((n_steps, 14, 14)),
        "q_ref": np.empty((n_steps, 4)),
        "q_fast": np.empty((n_steps, 4)),
        "dg_max": 0.0,  # largest |δg⁺| moved by the reset
        "below_gamma": 0,  # wheel-updates that took the ĉ branch of (4.28)
        "flips": 0,  # wheel-updates where the logic changed the plain EKF result's sign
    }
    t0 = time.perf_counter()
    for n, k in enumerate(range(k0, k0 + n_steps)):
        # --- reference: filterpy
        f = jacobian(model, xr)
        phi = est.transition_matrix(f, dt)
        qd = est.discrete_process_noise(f, model.q_psd, dt)
        x_prior, q_prior = predicted_state(model, inp, k, xr, qr, dt)
        _, p_prior = predict(xr, pr, F=phi, Q=qd)  # its x = Φ x is not the model's: unused
        z = measurements(inp, k + 1, q_prior)
        tf_prior = x_prior[10:14].copy()
        x_post, pr = update(x_prior, p_prior, z, r, h)
        # MEKF reset (4.25)-(4.26): q̂⁺ = [δg, 1]/sqrt(1 + |δg|²) ⊗ q̂⁻, δg = 0
        dg = x_post[0:3].copy()
        out["dg_max"] = max(out["dg_max"], float(np.abs(dg).max()))
        qr = qmul(np.r_[dg, 1.0] / math.sqrt(1.0 + dg @ dg), q_prior)
        x_post[0:3] = 0.0
        # friction (4.27)-(4.29): T⁺ = sgn · (|T⁻| + sgn · <K(z - h)>_T), sgn of (4.28)
        u_prev = inp.u[k]  # the command the update of k+1 sees is that of step k
        for i in range(4):
            inc = x_post[10 + i] - tf_prior[i]  # <K (z - h(x̂⁻))> of the friction state
            if abs(jw * x_post[6 + i]) < gamma:
                sgn = -np.copysign(1.0, u_prev[i] + tf_prior[i])  # ĉ = u + T̂_f⁻
                out["below_gamma"] += 1
            else:
                sgn = -np.copysign(1.0, x_post[6 + i])
            x_post[10 + i] = sgn * (abs(tf_prior[i]) + sgn * inc)
            out["flips"] += int(np.sign(x_post[10 + i]) != np.sign(tf_prior[i] + inc))
        xr = x_post
        # --- package fast path
        xf, pf, qf, *_ = fast_step(model, inp, k, xf, pf, qf, dt)
        out["x_ref"][n], out["p_ref"][n], out["q_ref"][n] = xr, pr, qr
        out["x_fast"][n], out["p_fast"][n], out["q_fast"][n] = xf, pf, qf
    out["wall"] = time.perf_counter() - t0
    return out


@pytest.mark.parametrize("variant", ["recorded", "sign_logic_exercised"])
def test_fast_path_equals_a_filterpy_reference_over_1000_steps_of_a_slew(
    model, run, case, inputs, variant
):
    """Sequential scalar updates (package) against the batch EKF of filterpy (4.23)-(4.24).

    Both start at step K0 from the kernel's recorded posterior x̂, q̂ and the same
    P = diag(σ²) of the recorded σ, and are fed the recorded measurements and inputs.
    In the fault-free run every wheel momentum stays far above γ and T̂_f already has the
    sign of -ω̂_w, so (4.28) never acts; the second variant makes it act: the initial T̂_f
    of wheels 2 and 4 has the wrong sign, and wheel 1's tachometer readings (and initial
    ω̂_w) are shifted by -49 rad/s so that it crosses zero inside the window (the ĉ branch).
    """
    tr = run.traces
    dt = case.simulation.dt_s
    x0 = tr.estimate[K0].copy()
    q0 = tr.q_hat[K0].copy()
    p0 = np.diag(tr.sigma[K0] ** 2)
    assert np.all(x0[0:3] == 0.0)
    inp = inputs
    if variant == "sign_logic_exercised":
        wheel = inputs.wheel.copy()
        wheel[:, 0] -= 49.0
        inp = inputs._replace(wheel=wheel)
        x0[6] -= 49.0
        x0[[11, 13]] *= -1.0
    out = reference_and_fast(model, inp, K0, N_CROSS, x0, p0, q0, dt)
    xs_r, xs_f, ps_r, ps_f = out["x_ref"], out["x_fast"], out["p_ref"], out["p_fast"]

    rate_norm = np.linalg.norm(xs_r[:, 3:6], axis=1)
    print(
        f"\n[cross-check {variant}] steps {K0}..{K0 + N_CROSS}, max |ω̂| {rate_norm.max():.3e} "
        f"rad/s, max |δg⁺| before reset {out['dg_max']:.2e}, ĉ-branch wheel-updates "
        f"{out['below_gamma']}, sign changes by (4.28) {out['flips']}, {out['wall']:.2f} s"
    )
    assert rate_norm.max() > 1e-4  # a slew is in the window
    assert np.all(xs_f[:, 0:3] == 0.0) and np.all(xs_r[:, 0:3] == 0.0)
    assert out["dg_max"] > 0.0  # the reset had something to move
    if variant == "sign_logic_exercised":
        assert out["below_gamma"] > 10 and out["flips"] >= 2
    errs = {}
    for name, s in BLOCKS.items():
        errs[name] = rel_err(xs_f[:, s], xs_r[:, s], STATE_FLOOR * np.abs(xs_r[:, s]).max())
    errs["q_hat"] = float(np.max(np.abs(out["q_fast"] - out["q_ref"])))  # unit: absolute
    errs["P"] = covariance_rel_err(ps_f, ps_r)
    for name, e in errs.items():
        print(f"[cross-check {variant}] {name:12s} max relative difference {e:.2e}")
    for a, sa in BLOCKS.items():
        d = np.abs(ps_f[:, sa, sa] - ps_r[:, sa, sa]).max() / np.abs(ps_r[:, sa, sa]).max()
        print(f"[cross-check {variant}] P[{a},{a}] max |ΔP| / max |P| {d:.2e}")
    for name, e in errs.items():
        assert e <= RTOL, name


def test_kernel_innovations_equal_z_minus_h_of_the_propagated_recorded_posterior(
    model, run, case, inputs
):
    """Kernel wiring: innovation_{k+1} = z_{k+1} - H x̂⁻_{k+1}, x̂⁻ from the posterior of k.

    The prediction uses ``u_rw`` recorded at k and the commanded openings of k; the
    attitude components are the Gibbs vectors (4.22) of the tracker quaternions against
    the propagated q̂⁻, checked in plain numpy and against scipy's Rotation.
    """
    tr = run.traces
    dt = case.simulation.dt_s
    ks = range(K0, K0 + N_CROSS)
    got = tr.innovation[K0 + 1 : K0 + N_CROSS + 1]
    sig = tr.innovation_sigma[K0 + 1 : K0 + N_CROSS + 1]
    exp = np.empty_like(got)
    exp_rot = np.empty((N_CROSS, 6))
    for n, k in enumerate(ks):
        x_prior, q_prior = predicted_state(model, inputs, k, tr.estimate[k], tr.q_hat[k], dt)
        exp[n] = measurements(inputs, k + 1, q_prior) - selection_h() @ x_prior
        r_hat = Rotation.from_quat(q_prior)
        for s in range(2):
            # q_m ⊗ q̂⁻¹ is Rotation(q̂)⁻¹ · Rotation(q_m); Gibbs = tan(θ/2) e
            rv = (r_hat.inv() * Rotation.from_quat(tr.q_str[k + 1, s])).as_rotvec()
            th = np.linalg.norm(rv)
            exp_rot[n, 3 * s : 3 * s + 3] = math.tan(th / 2.0) * rv / th
    e_att = rel_err(got[:, 0:6], exp[:, 0:6], 1e-3 * sig[:, 0:6])
    e_rate = rel_err(got[:, 6:9], exp[:, 6:9], 1e-3 * sig[:, 6:9])
    e_wheel = rel_err(got[:, 9:13], exp[:, 9:13], 1e-3 * sig[:, 9:13])
    e_scipy = rel_err(got[:, 0:6], exp_rot, 1e-3 * sig[:, 0:6])
    print(
        f"\n[innovations] attitude {e_att:.2e}, rate {e_rate:.2e}, wheel speed {e_wheel:.2e}, "
        f"attitude vs scipy Rotation {e_scipy:.2e} (relative, scale 1e-3 σ_innovation)"
    )
    assert e_att <= RTOL
    assert e_rate <= RTOL
    assert e_wheel <= RTOL
    assert e_scipy <= 1e-6  # as_rotvec/tan round trip: a convention check, not round-off


def test_fast_path_replay_reproduces_the_kernel_records_over_the_whole_run(run, replay):
    """From the kernel's own initialisation (P0 = diag(p0) is known) the offline fast path
    reproduces the recorded posterior, σ, q̂, innovations and their σ at every step."""
    tr = run.traces
    n = tr.estimate.shape[0]
    errs = {}
    for name, s in BLOCKS.items():
        b = tr.estimate[:, s]
        errs[f"estimate {name}"] = rel_err(
            replay["estimate"][:, s], b, STATE_FLOOR * np.abs(b).max()
        )
    errs["sigma"] = rel_err(replay["sigma"], tr.sigma, 0.0)
    errs["q_hat"] = float(np.max(np.abs(replay["q_hat"] - tr.q_hat)))
    sig = tr.innovation_sigma[1:]
    errs["innovation"] = rel_err(replay["innovation"][1:], tr.innovation[1:], 1e-3 * sig)
    errs["innovation_sigma"] = rel_err(replay["innovation_sigma"][1:], sig, 0.0)
    same = [
        name
        for name in ("estimate", "sigma", "q_hat", "innovation", "innovation_sigma")
        if np.array_equal(replay[name][1:], getattr(tr, name)[1:])
    ]
    print(f"\n[replay] {n} steps offline in {replay['wall']:.1f} s; bit-identical: {same}")
    for name, e in errs.items():
        print(f"[replay] {name:22s} max relative difference {e:.2e}")
    assert np.all(tr.estimate[:, 0:3] == 0.0)
    for name, e in errs.items():
        assert e <= (INNOVATION_RTOL if name == "innovation" else RTOL), name


# ---------------------------------------------------------------- 2. discretisation


def _van_loan_scipy(f, q, dt):
    n = f.shape[0]
    m = np.zeros((2 * n, 2 * n))
    m[:n, :n] = -f * dt
    m[:n, n:] = q * dt
    m[n:, n:] = f.T * dt
    e = scipy.linalg.expm(m)
    phi = e[n:, n:].T
    return phi, phi @ e[:n, n:]


def test_discretisation_error_is_below_the_derived_bound_at_the_largest_rates(model, run, case):
    """Fast Φ and Q_d against the exact van Loan values, at max |ω_ref| and 3× it.

    Bounds (2-norms, A = F Δt, a = ||A||):

    - Φ: ``e^A - (I + A + A²/2) = Σ_{k≥3} A^k/k!`` and ``||A^k|| ≤ ||A³|| a^{k-3}``, so
      ``||ΔΦ|| ≤ ||A³|| e^a / 6``. The plain ``a³/6`` is useless here: ``Δt/J_w = 0.93``
      (T_f → ω_w) dominates ``a`` but that chain is almost nilpotent (A³ is tiny);
    - Q_d: with ``e^{Fs} = I + Fs + R(s)``, ``||R(s)|| ≤ ρ(s) = ||F²|| s² e^a / 2``, the
      integrand error is ``s² F Q Fᵀ + R Q Lᵀ + L Q Rᵀ + R Q Rᵀ`` (``L = I + Fs``), so
      ``||ΔQ_d|| ≤ ||FQFᵀ|| Δt³/3 + ||Q|| ||F²|| e^a (Δt³/3 + ||F|| Δt⁴/4)
      + ||Q|| ||F²||² e^{2a} Δt⁵/20``.
    """
    dt = case.simulation.dt_s
    q = model.q_psd
    w_ref = run._scenario.guidance.omega_ref
    k_max = int(np.argmax(np.linalg.norm(w_ref, axis=1)))
    k_rec = min(k_max, run.traces.estimate.shape[0] - 1)
    wheels = run.traces.estimate[k_rec, 6:10]
    g = np.linalg.cholesky(q)  # filterpy takes Q = G Gᵀ
    nrm = lambda m: np.linalg.norm(m, 2)  # noqa: E731
    for factor in (1.0, 3.0):
        w = factor * w_ref[k_max]
        x = np.zeros(14)
        x[3:6] = w
        x[6:10] = wheels
        f = jacobian(model, x)
        phi = est.transition_matrix(f, dt)
        qd = est.discrete_process_noise(f, q, dt)
        phi_fp, qd_fp = van_loan_discretization(f, g, dt)
        phi_sp, qd_sp = _van_loan_scipy(f, q, dt)
        # the two exact references agree with each other and with expm(F Δt)
        assert nrm(phi_fp - phi_sp) <= 1e-14 * nrm(phi_sp)
        assert nrm(phi_sp - scipy.linalg.expm(f * dt)) <= 1e-14 * nrm(phi_sp)
        assert nrm(qd_fp - qd_sp) <= 1e-12 * nrm(qd_sp)
        a_mat = f * dt
        a = nrm(a_mat)
        f2 = nrm(f @ f)
        bound_phi = nrm(a_mat @ a_mat @ a_mat) * math.exp(a) / 6.0
        bound_qd = (
            nrm(f @ q @ f.T) * dt**3 / 3.0
            + nrm(q) * f2 * math.exp(a) * (dt**3 / 3.0 + nrm(f) * dt**4 / 4.0)
            + nrm(q) * f2**2 * math.exp(2.0 * a) * dt**5 / 20.0
        )
        next_qd = nrm(f @ f @ q + 2.0 * f @ q @ f.T + q @ f.T @ f.T) * dt**3 / 6.0
        err_phi = nrm(phi - phi_sp)
        err_qd = nrm(qd - qd_sp)
        blocks = {"dg": slice(0, 3), **BLOCKS}
        per_block = ", ".join(
            f"{b} {np.abs(qd - qd_sp)[s, s].max() / np.abs(qd_sp[s, s]).max():.1e}"
            for b, s in blocks.items()
        )
        print(
            f"\n[discretisation] |ω| = {np.linalg.norm(w):.2e} rad/s ({factor:g}× max ω_ref), "
            f"||FΔt|| = {a:.3f} (a³/6 = {a**3 / 6:.2e})\n"
            f"  Φ:   ||ΔΦ||/||Φ|| = {err_phi / nrm(phi_sp):.2e}, "
            f"bound ||A³||e^a/6/||Φ|| = {bound_phi / nrm(phi_sp):.2e}\n"
            f"  Q_d: ||ΔQ_d||/||Q_d|| = {err_qd / nrm(qd_sp):.2e}, "
            f"bound/||Q_d|| = {bound_qd / nrm(qd_sp):.2e}, "
            f"next term/||Q_d|| = {next_qd / nrm(qd_sp):.2e}\n"
            f"  Q_d per diagonal block, max|Δ|/max|Q_d|: {per_block}"
        )
        assert err_phi <= bound_phi
        assert err_qd <= bound_qd
        # and the truncation is small: Φ to 1e-8; Q_d misses F Q Fᵀ Δt³/3, the leading
        # friction random-walk term of the wheel-speed block, a fraction
        # σ_rw² / (3 σ_τ²) of it (σ_rw the per-step friction increment, σ_τ the wheel
        # torque noise) that grows with the tuning: kept below 1 % of the filter's P_ii
        assert bound_phi / nrm(phi_sp) < 1e-8
        dq_vs_p = np.abs(np.diag(qd - qd_sp)) / run.traces.sigma[k_rec] ** 2
        print(f"  max |ΔQ_d,ii| / P_ii (recorded P at that step) = {dq_vs_p.max():.1e}")
        assert dq_vs_p.max() < 1e-2
        ww = BLOCKS["wheel_speed"]
        frac = np.abs(qd - qd_sp)[ww, ww].max() / np.abs(qd_sp[ww, ww]).max()
        jw = model.wheel_inertia
        predicted = q[10, 10] * dt**2 / (3.0 * jw**2 * q[6, 6])  # S_tf Δt²/(3 J_w² Q_ww)
        print(
            f"  wheel-speed block: {frac:.3e} measured; the F Q Fᵀ Δt³/3 term it keeps "
            f"is {predicted:.3e} of the block"
        )
        # the Δt³ term carries the friction random walk into the wheel speeds: with it,
        # what remains is of the next order
        assert frac <= 1e-3 * predicted


def test_jacobian_matches_central_differences_of_the_model(model, run):
    """F (the "same Jacobians" both filters use) against the model it linearises.

    ω, ω_w, T_f blocks: central differences of the truth model's ``state_derivative`` with
    the friction law switched off and T̂_f in the place of the wheel torque noise (as
    ``propagate_state`` does). δg block: central differences of ``d/dt`` of the Gibbs
    error of ``q = δq(δg) ⊗ q̂`` flying at ``ω̂ + δω`` against q̂ flying at ω̂.
    """
    tr = run.traces
    k = K0 + 500
    xh = tr.estimate[k].copy()
    xh[10:14] = [1e-3, -2e-3, 3e-3, -4e-3]
    q_hat = tr.q_hat[k]
    u = tr.wheel_cmd[k]
    thr = run._scenario.schedule[k] @ model.thrust_torque + model.disturbance
    no_friction = np.array([0.0, 0.0, 1.0])
    ones = np.ones((4, 2))
    f = jacobian(model, xh)

    def f_dyn(xs):  # xs = [ω, ω_w, T_f]
        x11 = np.r_[q_hat, xs[0:7]]
        dx = np.empty(11)
        state_derivative(
            x11,
            thr,
            u,
            xs[7:11].copy(),
            model.inertia,
            model.inertia_inv,
            model.wheel_axes,
            model.wheel_inertia,
            no_friction,
            ones,
            dx,
        )
        return dx[4:11]

    x0 = xh[3:14]
    steps = np.r_[[1e-4] * 3, [1.0] * 4, [1e-3] * 4]  # f is quadratic in ω, linear in the rest
    num = np.empty((7, 11))
    for j in range(11):
        e = np.zeros(11)
        e[j] = steps[j]
        num[:, j] = (f_dyn(x0 + e) - f_dyn(x0 - e)) / (2.0 * steps[j])
    ana = f[3:10, 3:14]
    err_dyn = np.abs(num - ana).max(axis=1) / np.abs(ana).max(axis=1)

    w_hat = xh[3:6]

    def gdot(v):  # v = [δg, δω]
        dg, dw = v[0:3], v[3:6]
        q = qmul(np.r_[dg, 1.0] / math.sqrt(1.0 + dg @ dg), q_hat)
        qd = 0.5 * qmul(np.r_[w_hat + dw, 0.0], q)
        qhd = 0.5 * qmul(np.r_[w_hat, 0.0], q_hat)
        e = qmul(q, qconj(q_hat))
        ed = qmul(qd, qconj(q_hat)) + qmul(q, qconj(qhd))
        return (ed[:3] * e[3] - e[:3] * ed[3]) / e[3] ** 2

    # check the kinematics convention of gdot against the package's q̇ (state_derivative)
    dx = np.empty(11)
    x11 = np.r_[q_hat, w_hat, xh[6:10]]
    state_derivative(
        x11,
        thr,
        u,
        xh[10:14].copy(),
        model.inertia,
        model.inertia_inv,
        model.wheel_axes,
        model.wheel_inertia,
        no_friction,
        ones,
        dx,
    )
    np.testing.assert_allclose(0.5 * qmul(np.r_[w_hat, 0.0], q_hat), dx[0:4], rtol=0, atol=1e-18)
    h = 1e-7
    num_att = np.empty((3, 6))
    for j in range(6):
        e = np.zeros(6)
        e[j] = h
        num_att[:, j] = (gdot(e) - gdot(-e)) / (2.0 * h)
    err_att = np.abs(num_att - f[0:3, 0:6]).max()
    print(
        f"\n[jacobian] rows ω, ω_w: max|ΔF|/max|F| per row {np.array2string(err_dyn, precision=1)}"
        f"; δg rows: max|ΔF| {err_att:.1e} (entries ½ and |ω̂| = {np.linalg.norm(w_hat):.1e})"
    )
    assert np.all(err_dyn < 1e-6)
    assert err_att < 1e-8
    assert np.all(f[0:3, 6:14] == 0.0) and np.all(f[6:14, 0:10] == 0.0)
    assert np.all(f[10:14] == 0.0)  # T_f is a random walk


# ---------------------------------------------------------------- 3. covariance health


def test_covariance_stays_finite_symmetric_and_positive_definite(run, replay):
    """Recorded σ positive and finite at every step of a fault-free run; the offline fast
    path keeps P exactly symmetric after the prediction, symmetric to 1e-15 (relative to
    sqrt(P_ii P_jj)) after the update, and positive definite at every 100th step."""
    sigma = run.traces.sigma
    n = sigma.shape[0]
    assert n == run.case.simulation.n_steps
    assert np.all(np.isfinite(sigma)) and np.all(sigma > 0.0)
    assert np.all(np.isfinite(run.traces.innovation_sigma[1:]))
    print(
        f"\n[health] recorded σ over {n} steps: min per state "
        f"{np.array2string(sigma.min(axis=0), precision=1)}\n"
        f"[health] offline: max |P - Pᵀ| after prediction {replay['asym_prior']:.1e}, "
        f"after update {replay['asym_post']:.1e} (relative), "
        f"min eig(P) {replay['min_eig']:.2e}, min eig(corr P) {replay['min_corr_eig']:.2e} "
        f"over {replay['pd_checked'].size} checks"
    )
    assert replay["asym_prior"] == 0.0
    assert replay["asym_post"] <= 1e-15
    assert replay["pd_checked"].size >= 50 and np.all(replay["pd_checked"])


# ---------------------------------------------------------------- 4. friction sign logic


def test_friction_sign_logic_gives_the_sign_of_4_28_and_magnitude_of_4_29(model):
    """Four wheels: two below γ (sign from ĉ = u + T̂_f⁻), two above (sign from ω̂_w)."""
    jw, gamma = model.wheel_inertia, model.gamma
    w_prior = np.array([0.5, -0.3, 50.0, -60.0])
    tf_prior = np.array([0.002, 0.003, 0.004, -0.005])
    u = np.array([0.01, -0.02, 0.0, 0.0])  # wheel 2: ĉ < 0 although T̂_f⁻ > 0
    nu = np.array([0.1, -0.05, 0.2, -0.15])  # tachometer innovations
    p_w, p_t, c = 0.01, 1e-6, 5e-5  # var ω_w, var T_f, their covariance
    x = np.zeros(14)
    x[3:6] = [1e-4, -2e-4, 3e-4]
    x[6:10] = w_prior
    x[10:14] = tf_prior
    p = np.diag(np.r_[[1e-12] * 3, [1e-14] * 3, [p_w] * 4, [p_t] * 4])
    for i in range(4):
        p[6 + i, 10 + i] = p[10 + i, 6 + i] = c
    q_hat = np.array([0.0, 0.0, 0.0, 1.0])
    z = np.r_[np.zeros(6), x[3:6], w_prior + nu]
    r_w = model.r_diag[9:13]
    x_in, p_in = x.copy(), p.copy()
    est.measurement_update(x, p, q_hat, z, model.r_diag, u, jw, gamma, np.zeros(13), np.zeros(13))
    # per wheel a scalar Kalman update (P couples only ω_w,i and T_f,i)
    s = p_w + r_w
    w_post = w_prior + p_w / s * nu
    inc = c / s * nu  # <K (z - h)> of T_f,i
    below = np.abs(jw * w_post) < gamma
    assert np.array_equal(below, [True, True, False, False])
    assert np.array_equal(np.abs(jw * w_prior) < gamma, below)  # same side before and after
    c_hat = u + tf_prior
    sgn = np.where(below, -np.sign(c_hat), -np.sign(w_post))  # (4.28)
    magnitude = np.abs(tf_prior) + sgn * inc  # (4.29)
    expected = sgn * magnitude  # (4.27)
    print(
        f"\n[friction] sign {np.sign(x[10:14])} (expected {sgn}), "
        f"magnitude {np.abs(x[10:14])} (expected {magnitude})"
    )
    assert np.array_equal(sgn, [-1.0, 1.0, -1.0, 1.0])
    assert np.all(magnitude > 0.0)
    np.testing.assert_array_equal(np.sign(x[10:14]), sgn)
    np.testing.assert_allclose(np.abs(x[10:14]), magnitude, rtol=1e-14, atol=0)
    np.testing.assert_allclose(x[10:14], expected, rtol=1e-14, atol=0)
    np.testing.assert_allclose(x[6:10], w_post, rtol=1e-14, atol=0)
    # the sign logic acts on the state only: P is the plain Kalman update
    np.testing.assert_allclose(np.diag(p)[10:14], p_t - c * c / s, rtol=1e-12, atol=0)
    np.testing.assert_allclose(np.diag(p)[6:10], p_w - p_w * p_w / s, rtol=1e-12, atol=0)
    # without the logic (plain EKF) wheels 1 and 3 would keep the wrong sign of T̂_f⁻
    assert np.all(np.sign(x_in[10:14] + inc)[[0, 2]] != sgn[[0, 2]])
    assert np.array_equal(p_in[0:6, 0:6], np.diag([1e-12] * 3 + [1e-14] * 3))


# ---------------------------------------------------------------- 5. MEKF reset


def test_mekf_reset_composes_the_gibbs_error_on_the_left_and_zeroes_it(model):
    """After the update δg = 0 and q̂⁺ = δq(δg⁺) ⊗ q̂⁻ (4.25)-(4.26), by scipy's Rotation."""
    rng = np.random.default_rng(11)
    q_prior = Rotation.random(random_state=rng).as_quat()
    p_dg = np.array([4e-6, 9e-6, 2.5e-5])  # prior variance of δg, per axis
    r1, r2 = model.r_diag[0:3], model.r_diag[3:6]
    z1 = np.array([0.01, -0.02, 0.015])
    z2 = z1 + np.array([2e-6, -3e-6, 5e-6])
    x = np.zeros(14)
    x[3:6] = [1e-4, 2e-4, -1e-4]
    x[6:10] = [40.0, -45.0, 50.0, -55.0]
    x[10:14] = [-1e-3, 1e-3, -1e-3, 1e-3]
    p = np.diag(np.r_[p_dg, [1e-14] * 3, [1e-3] * 4, [1e-6] * 4])
    z = np.r_[z1, z2, x[3:6], x[6:10]]
    q_new = est.measurement_update(
        x,
        p,
        q_prior.copy(),
        z,
        model.r_diag,
        np.zeros(4),
        model.wheel_inertia,
        model.gamma,
        np.zeros(13),
        np.zeros(13),
    )
    # δg⁺ by hand: two measurements of one state, prior mean 0 (information form)
    dg = (z1 / r1 + z2 / r2) / (1.0 / p_dg + 1.0 / r1 + 1.0 / r2)
    th = 2.0 * np.arctan(np.linalg.norm(dg))  # Gibbs vector = tan(θ/2) e
    r_dq = Rotation.from_rotvec(th * dg / np.linalg.norm(dg))
    expected = Rotation.from_quat(q_prior) * r_dq  # δq ⊗ q̂⁻ in scipy's order
    wrong = r_dq * Rotation.from_quat(q_prior)  # q̂⁻ ⊗ δq
    err = (expected.inv() * Rotation.from_quat(q_new)).magnitude()
    err_q = min(np.abs(q_new - expected.as_quat()).max(), np.abs(q_new + expected.as_quat()).max())
    print(
        f"\n[reset] |δg⁺| = {np.linalg.norm(dg):.3e}, angle(q̂⁺, expected) = {err:.1e} rad, "
        f"max |Δq| = {err_q:.1e}, other composition order off by "
        f"{(wrong.inv() * Rotation.from_quat(q_new)).magnitude():.1e} rad"
    )
    assert np.all(x[0:3] == 0.0)
    assert abs(np.linalg.norm(q_new) - 1.0) <= 1e-15
    assert err < 1e-12 and err_q < 1e-12
    assert (wrong.inv() * Rotation.from_quat(q_new)).magnitude() > 1e-3
    # (4.22) inverts (4.25): the post-update attitude measured against q̂⁻ is δg⁺
    np.testing.assert_allclose(est.attitude_measurement(q_new, q_prior), dg, rtol=1e-10)
    # the other states do not move (no cross covariance, zero innovations)
    np.testing.assert_array_equal(x[3:10], np.r_[[1e-4, 2e-4, -1e-4], [40.0, -45.0, 50.0, -55.0]])


def test_friction_sign_logic_leaves_estimates_beyond_physical_friction_alone(model):
    """An estimate above the sign limit (not friction) gets the plain Kalman update."""
    jw, gamma = model.wheel_inertia, model.gamma
    w_prior = np.array([50.0, -60.0, 50.0, -60.0])
    # wheels 1, 2: sign already right; wheels 3, 4: the sign logic would flip them
    tf_prior = np.array([-0.002, 0.004, 0.9, -0.9])
    nu = np.array([0.1, -0.05, 0.2, -0.15])
    p_w, p_t, c = 0.01, 1e-6, 5e-5
    x = np.zeros(14)
    x[6:10] = w_prior
    x[10:14] = tf_prior
    p = np.diag(np.r_[[1e-12] * 3, [1e-14] * 3, [p_w] * 4, [p_t] * 4])
    for i in range(4):
        p[6 + i, 10 + i] = p[10 + i, 6 + i] = c
    z = np.r_[np.zeros(9), w_prior + nu]
    args = (model.r_diag, np.zeros(4), jw, gamma, np.zeros(13), np.zeros(13))
    inc = c / (p_w + model.r_diag[9:13]) * nu  # the Kalman increment of each T_f,i
    limited, thesis = x.copy(), x.copy()
    est.measurement_update(limited, p.copy(), np.array([0, 0, 0, 1.0]), z, *args, 0.05)
    est.measurement_update(thesis, p.copy(), np.array([0, 0, 0, 1.0]), z, *args)
    # within the limit: (4.27)-(4.29), the same as without a limit
    thesis_form = -np.sign(w_prior[:2]) * np.abs(tf_prior[:2]) + inc[:2]  # (4.27)-(4.29)
    np.testing.assert_allclose(limited[10:12], thesis_form)
    np.testing.assert_array_equal(limited[10:12], thesis[10:12])
    # beyond it: no sign flip, T̂_f⁻ + ΔT̂_f; without the limit the sign flips
    np.testing.assert_allclose(limited[12:14], tf_prior[2:] + inc[2:], rtol=1e-14)
    np.testing.assert_array_equal(np.sign(thesis[12:14]), -np.sign(w_prior[2:]))


# ---------------------------------------------------- the structured fast path (issue 13)


@pytest.mark.parametrize("name", ["thesis", "inertia", "rate_unit", "alignment", "robust"])
def test_the_block_structure_covers_every_non_zero_of_f_and_q(case, name):
    """The patterns the kernel iterates over hold every entry the model can make non-zero."""
    from aocs.fdi.designs import FDI_DESIGNS

    design = FDI_DESIGNS[name]
    n_states = design.n_states
    n_constant = 3 if design.rate_unit_states >= 0 else 0
    m = estimator_model(case, design)
    assert m.q_psd.shape == (n_states, n_states)
    rng = np.random.default_rng(3)
    seen = np.zeros((n_states, n_states), dtype=bool)
    for _ in range(20):
        w, speed = rng.normal(0, 0.01, 3), rng.normal(0, 100, 4)
        f = est.filter_jacobian(w, speed, m.inertia, m.inertia_inv, m.wheel_axes, m.wheel_inertia)
        if design.estimate_inertia:
            diag = np.diag(m.inertia).copy()
            f = est.inertia_jacobian(
                f, w, speed, rng.normal(0, 0.01, 4), rng.normal(0, 0.1, 3),
                rng.normal(0, 0.1, 4), m.inertia, m.inertia_inv, diag, m.wheel_axes,
                m.wheel_inertia,
            )  # fmt: skip
        f = est.padded_jacobian(f, n_states)
        if design.estimate_thruster_alignment:
            f = f.copy()
            openings = rng.uniform(0.0, 1.0, 12)
            a0 = design.thruster_alignment_states
            est.alignment_jacobian_into(f, openings, m.alignment_torque, m.inertia_inv, a0)
        seen |= f != 0.0
        phi = scipy.linalg.expm(f * 0.1)
        outside = np.abs(phi[~est.transition_pattern(n_states, n_constant)])
        assert not (outside > 1e-9 * np.abs(phi).max()).any()
    structure = est.jacobian_structure(n_states, n_constant)
    assert not (seen & ~structure).any()
    assert (seen == structure).all()  # and no more than the model fills
    assert not (m.q_psd != 0.0)[~est.process_noise_structure(n_states)].any()


@pytest.mark.parametrize(
    ("n_states", "n_constant", "n_noisy"),
    [(14, 0, 14), (17, 0, 17), (17, 3, 17), (20, 3, 20), (38, 0, 38), (44, 3, 44), (44, 3, 17)],
)
def test_the_structured_prediction_equals_the_dense_textbook_one(
    case, n_states, n_constant, n_noisy
):
    """Φ, Q_d and Φ P Φᵀ + Q_d from the blocks equal the dense (4.18)-(4.19) to round-off.

    F and Q are random on their whole patterns (every entry the blocks allow), P random
    dense, so a block the structured code leaves out would show here. With ``n_noisy <
    n_states`` the last states have no process noise, as the robust design's
    misalignment constants (δ, ε): Q_d's shortcut for them is checked too.
    """
    rng = np.random.default_rng(5)
    dt = 0.1
    s = est.jacobian_structure(n_states, n_constant)
    f = np.where(s, rng.normal(size=(n_states, n_states)), 0.0)
    q = np.where(est.process_noise_structure(n_states), rng.normal(size=(n_states,) * 2), 0.0)
    q = q @ q.T * est.process_noise_structure(n_states)  # symmetric on its pattern
    q[n_noisy:, n_noisy:] = 0.0
    a = rng.normal(size=(n_states, n_states))
    p = a @ a.T
    n_dynamic = n_states - n_constant
    # NaN where the structured functions need not write, so that a read of such an entry
    # by the propagation would show: Φ's rows from N_EVOLVING_STATES on (the identity's,
    # set once by the kernel) and, in the first rows, the entries F's blocks keep zero;
    # Q_d off the diagonal from those rows on and (zero, set once) in the columns of the
    # states without process noise
    e = est.N_EVOLVING_STATES
    phi, qd, work = (np.full((n_states, n_states), np.nan) for _ in range(3))
    qd[:e, n_noisy:] = 0.0
    active = np.arange(n_dynamic)
    est.transition_matrix_into(f, dt, active, phi)
    dense_phi = est.transition_matrix(f, dt)
    written = np.zeros((n_states, n_states), dtype=bool)
    written[0:3, active] = True  # g rows
    written[3:6, active[3:]] = True  # w rows
    for i in range(6, e):  # s rows
        written[i, [i, i + 4]] = True
    np.testing.assert_allclose(phi[written], dense_phi[written], rtol=0, atol=1e-14)
    assert np.isnan(phi[~written]).all()
    assert (dense_phi[:e][~written[:e]] == 0.0).all()
    assert (dense_phi[e:] == np.eye(n_states)[e:]).all()
    est.discrete_process_noise_into(f, q, dt, active, work, qd)
    dense_qd = est.discrete_process_noise(f, q, dt)
    written = np.zeros((n_states, n_states), dtype=bool)
    written[:e, :n_noisy] = True
    written[np.diag_indices(n_states)] = True
    np.testing.assert_allclose(qd[written], dense_qd[written], rtol=0, atol=1e-14)
    assert (qd[:e, n_noisy:] == 0.0).all() and (dense_qd[:e, n_noisy:] == 0.0).all()
    untouched = ~written
    untouched[:e, n_noisy:] = False
    assert np.isnan(qd[untouched]).all()
    # what is not written is either zero (between two later states) or the transpose of
    # what is (below the first rows), which the propagation does not read
    later = np.zeros((n_states, n_states), dtype=bool)
    later[e:, e:] = True
    assert (dense_qd[untouched & later] == 0.0).all()
    np.testing.assert_array_equal(dense_qd[e:, :e], dense_qd[:e, e:].T)
    expected = est.propagate_covariance(p, dense_phi, dense_qd)
    est.propagate_covariance_into(p, phi, active, qd, work)
    np.testing.assert_allclose(p, expected, rtol=1e-13, atol=1e-13 * np.abs(expected).max())
    assert (p == p.T).all()


@pytest.mark.parametrize(("n", "rate_unit_states"), [(20, -1), (20, 17), (44, -1), (44, 41)])
def test_the_update_reads_no_work_array_element_before_writing_it(n, rate_unit_states):
    """The kernel passes its work arrays (issue 13): filled with NaN, the update is the same.

    A random state and covariance of 20 states (scalar updates) and 44 (the batch), with
    and without the rate unit's misalignment states; the update with its own arrays is
    the reference. So is the kernel's call, ``measurement_update_into`` writing q̂⁺ over
    q̂⁻, to the bit.
    """
    rng = np.random.default_rng(21)
    x = rng.normal(0, 0.01, n)
    x[0:3] = 0.0
    x[6:10] = rng.normal(0, 100, 4)
    a = rng.normal(size=(n, n)) * 1e-3
    p = a @ a.T + 1e-6 * np.eye(n)
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    z = rng.normal(0, 1e-3, 13)
    args = (rng.uniform(1e-10, 1e-6, 13), rng.normal(0, 0.01, 4), 0.108, 0.3)
    outputs = []
    for work in (None, np.full((est.UPDATE_WORK_ROWS, n), np.nan)):
        xk, pk, iv, ivar = x.copy(), p.copy(), np.zeros(13), np.zeros(13)
        extra = () if work is None else (work, np.full(6, -(2**40), dtype=np.int64))
        qk = est.measurement_update(
            xk, pk, q, z, *args, iv, ivar, np.inf, rate_unit_states, *extra
        )
        outputs.append((xk, pk, qk, iv, ivar))
    xk, pk, qk, iv, ivar = x.copy(), p.copy(), q.copy(), np.zeros(13), np.zeros(13)
    work = np.full((est.UPDATE_WORK_ROWS, n), np.nan)
    est.measurement_update_into(
        xk, pk, qk, z, *args, iv, ivar, np.inf, rate_unit_states, work,
        np.full(6, -(2**40), dtype=np.int64), qk,
    )  # fmt: skip
    outputs.append((xk, pk, qk, iv, ivar))
    for own, *given in zip(*outputs, strict=True):
        assert all((own == other).all() for other in given)
    assert np.isfinite(outputs[1][1]).all()
    assert not (outputs[2][2] == q).all()  # q̂⁺ was written over q̂⁻'s array


@pytest.mark.parametrize(("n", "rate_unit_states"), [(14, -1), (20, 17), (24, -1), (44, 41)])
def test_the_update_equals_the_textbook_kalman_update_of_all_13_measurements(n, rate_unit_states):
    """Both ways of the update (scalars below :data:`BATCH_UPDATE_STATES`, the batch from
    it on) against ``K = P Hᵀ (H P Hᵀ + R)⁻¹``, ``x⁺ = x + K ν``, ``P⁺ = (I - K H) P``
    (4.23)-(4.24) with numpy's solve, on all 13 rows: both trackers' rows apart (H = e_s
    each), so the trackers' information-weighted mean is checked too. The rate unit's rows
    with its misalignment states ε are ``h = ω + ε × ω``, linearised at the prior:
    ``∂h/∂ω = I + [ε×]``, ``∂h/∂ε = -[ω×]``. A random prior with δg = 0 and the friction
    estimates of the sign the logic (4.28) keeps (wheel momenta above γ, T̂_f opposing
    ω̂, innovations of the noise's size), so that (4.27)-(4.29) leave the plain update.
    """
    assert (n >= est.BATCH_UPDATE_STATES) == (n in (24, 44))  # both ways are exercised
    rng = np.random.default_rng(n)
    x = rng.normal(0, 0.01, n)
    x[0:3] = 0.0
    x[6:10] = rng.uniform(100.0, 200.0, 4) * rng.choice([-1.0, 1.0], 4)
    x[10:14] = -np.sign(x[6:10]) * rng.uniform(1e-4, 1e-3, 4)
    a = rng.normal(size=(n, n)) * 1e-3
    p = a @ a.T + 1e-6 * np.eye(n)
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    r_diag = rng.uniform(1e-8, 1e-6, 13)
    h = np.zeros((13, n))
    pred = np.zeros(13)
    for j, s in enumerate([0, 1, 2, 0, 1, 2, 3, 4, 5, 6, 7, 8, 9]):
        h[j, s] = 1.0
        pred[j] = x[s]
    if rate_unit_states >= 0:
        w, eps = x[3:6], x[rate_unit_states : rate_unit_states + 3]
        cross = lambda v: np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])  # noqa: E731
        h[6:9, 3:6] = np.eye(3) + cross(eps)
        h[6:9, rate_unit_states : rate_unit_states + 3] = -cross(w)
        pred[6:9] = w + np.cross(eps, w)
    z = pred + rng.normal(0, 1e-3, 13)  # innovations of the size of the noise
    s_mat = h @ p @ h.T + np.diag(r_diag)
    gain = np.linalg.solve(s_mat, h @ p).T
    x_ref = x + gain @ (z - pred)
    p_ref = (np.eye(n) - gain @ h) @ p
    xk, pk = x.copy(), p.copy()
    est.measurement_update(
        xk, pk, q, z, r_diag, np.zeros(4), 0.108, 0.3, np.zeros(13), np.zeros(13), np.inf,
        rate_unit_states,
    )  # fmt: skip
    scale = np.sqrt(np.diag(p_ref))
    np.testing.assert_allclose(xk[3:], x_ref[3:], rtol=0, atol=1e-9 * scale[3:].max())
    assert np.max(np.abs(pk - p_ref) / np.outer(scale, scale)) < 1e-9
