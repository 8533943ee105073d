"""The computations of the "Beyond the paper" chapters: modal truncation, robustness, time domain, sensor search.

Each function is checked against its definition or an independent
computation, on small synthetic systems where a closed form exists and on
the study plant where the claim is about it; bad inputs must fail with a
clear error.
"""

from functools import lru_cache

import control as ct
import numpy as np
import pytest
from scipy.linalg import block_diag

from acsr_core import balancing, closedloop, modal, pipeline
from acsr_core.coupled import ACTUATORS
from acsr_core.frequency import evaluate, frequency_response
from acsr_core.signals import fuselage_outputs

# --------------------------------------------------------------------------- helpers

def modal_blocks(freqs, zetas, n_in=2, n_out=3, seed=0):
    """A system given directly in real modal form: one 2 x 2 block per (omega, zeta), random B, C."""
    rng = np.random.default_rng(seed)
    blocks = []
    for w, z in zip(freqs, zetas):
        s, wd = -z * w, w * np.sqrt(1 - z**2)
        blocks.append(np.array([[s, wd], [-wd, s]]))
    A = block_diag(*blocks)
    B = rng.standard_normal((A.shape[0], n_in))
    C = rng.standard_normal((n_out, A.shape[0]))
    return ct.ss(A, B, C, np.zeros((n_out, n_in))), blocks, B, C


def block_term(blocks, B, C, k, s):
    """Transfer function of block k alone at the point s (the independent modal sum)."""
    i = slice(2 * k, 2 * k + 2)
    return C[:, i] @ np.linalg.solve(s * np.eye(2) - blocks[k], B[i])


@lru_cache(maxsize=1)
def study():
    """The study plant, the paper-rule sensor sets and one pipeline per set (shared by the slow tests)."""
    from acsr_core.study import SETS, load

    st = load()
    return st.table, st.plant, st.sets, {k: st.pipeline(k) for k in SETS}


# --------------------------------------------------------------------------- modal truncation

def test_modal_form_keeps_the_transfer_function_and_is_block_diagonal():
    rng = np.random.default_rng(1)
    sys = ct.rss(12, 3, 2, strictly_proper=True)
    # make it comfortably stable and oscillatory (rss may give real poles: both kinds are then covered)
    sys = ct.ss(sys.A - 0.1 * np.eye(12), sys.B, sys.C, rng.standard_normal((3, 2)))
    form = modal.modal_form(sys)
    om = np.linspace(0, 10, 57)
    assert np.allclose(frequency_response(form.sys, om), frequency_response(sys, om), rtol=1e-9, atol=1e-10)
    A = np.asarray(form.sys.A)
    mask = block_diag(*[np.ones((s, s)) for s in form.sizes]).astype(bool)
    assert np.all(A[~mask] == 0)
    assert form.sizes.sum() == 12 and np.all(np.diff(form.frequency) >= 0)


def test_modal_truncation_is_the_sum_of_the_kept_terms():
    freqs, zetas = [0.7, 1.9, 2.0, 4.3, 7.5], [0.01, 0.005, 0.005, 0.02, 0.01]
    sys, blocks, B, C = modal_blocks(freqs, zetas)
    for rule in modal.RULES:
        for r in (2, 4, 6, 10):
            reduced, kept = modal.modal_truncation(sys, r, rule)
            assert reduced.nstates == r and len(kept) == r // 2
            form = modal.modal_form(sys)
            # map the kept modes of the form back to the blocks by frequency
            which = [int(np.argmin(np.abs(np.array(freqs) - form.frequency[k]))) for k in kept]
            for s in (0.3j, 2.0j, 1 + 5j):
                expected = sum(block_term(blocks, B, C, k, s) for k in which)
                assert np.allclose(evaluate(reduced, s), expected, rtol=1e-9, atol=1e-12)


def test_rules_rank_by_peak_gain_and_by_frequency():
    freqs, zetas = [1.0, 2.0, 3.0], [0.2, 0.001, 0.05]  # the middle mode is by far the sharpest
    sys, *_ = modal_blocks(freqs, zetas, seed=3)
    form = modal.modal_form(sys)
    _, kept_peak = modal.modal_truncation(form, 2, "peak")
    _, kept_freq = modal.modal_truncation(form, 2, "frequency")
    assert form.frequency[kept_freq[0]] == pytest.approx(1.0)
    assert kept_peak[0] == int(np.argmax(form.peak))
    assert form.frequency[kept_peak[0]] == pytest.approx(2.0)


def test_peak_gain_of_a_single_mode_is_the_closed_form():
    # x'' + 2 zeta w x' + w^2 x = b.u, y = c x: peak of the complex term |c||b| / (2 zeta w w_d)
    w, z = 3.0, 0.01
    b, c = np.array([[0.5, -1.2]]), np.array([[2.0], [0.3], [-0.7]])
    A = np.array([[0, 1], [-w**2, -2 * z * w]])
    sys = ct.ss(A, np.vstack([np.zeros((1, 2)), b]), np.hstack([c, np.zeros((3, 1))]), 0)
    form = modal.modal_form(sys)
    wd = w * np.sqrt(1 - z**2)
    assert form.peak[0] == pytest.approx(np.linalg.norm(b) * np.linalg.norm(c) / (2 * z * w * wd), rel=1e-10)
    # and it is the true peak gain of the lightly damped mode to O(zeta)
    assert form.peak[0] == pytest.approx(balancing.hinf_error(sys, ct.ss([[-1.0]], np.zeros((1, 2)), np.zeros((3, 1)), 0)), rel=2 * z)
    assert form.damping[0] == pytest.approx(z) and form.frequency[0] == pytest.approx(w)


def test_modal_truncation_rejects_bad_input():
    sys, *_ = modal_blocks([1.0, 2.0], [0.01, 0.01])
    with pytest.raises(ValueError, match="split a complex pair"):
        modal.modal_truncation(sys, 3)
    with pytest.raises(ValueError, match="outside"):
        modal.modal_truncation(sys, 0)
    with pytest.raises(ValueError, match="outside"):
        modal.modal_truncation(sys, 5)
    with pytest.raises(TypeError, match="integer"):
        modal.modal_truncation(sys, 2.0)
    with pytest.raises(ValueError, match="unknown ranking rule"):
        modal.modal_truncation(sys, 2, rule="energy")
    with pytest.raises(ValueError, match="not asymptotically stable"):
        modal.modal_form(ct.ss([[0.0, 1.0], [-1.0, 0.0]], [[0.0], [1.0]], [[1.0, 0.0]], 0))
    with pytest.raises(ValueError, match="defective"):
        modal.modal_form(ct.ss([[-1.0, 1.0], [0.0, -1.0]], [[0.0], [1.0]], [[1.0, 0.0]], 0))
    with pytest.raises(TypeError):
        modal.modal_form(np.eye(2))


def test_band_error_meets_the_level_set_hinf_norm():
    sys, *_ = modal_blocks([0.7, 1.9, 2.0, 4.3, 7.5], [0.01, 0.005, 0.005, 0.02, 0.01], seed=5)
    for r in (2, 4, 6, 8):
        reduced, _ = modal.modal_truncation(sys, r)
        exact = balancing.hinf_error(sys, reduced)
        sampled, where = modal.band_error(sys, reduced, 20.0, n_grid=201)
        assert sampled == pytest.approx(exact, rel=1e-6)
        low, _ = modal.band_error(sys, reduced, 1.0)
        assert low <= sampled * (1 + 1e-12) and 0 <= where <= 20
    assert modal.band_error(sys, sys, 10.0)[0] == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError, match="omega_min < omega_max"):
        modal.band_error(sys, sys, 0.0)
    with pytest.raises(ValueError, match="n_grid"):
        modal.band_error(sys, sys, 5.0, n_grid=1)
    with pytest.raises(ValueError, match="numbers of inputs or outputs"):
        modal.band_error(sys, sys[0, :], 5.0)


def test_full_order_modal_design_is_the_balanced_one():
    """At order 46 both reductions are exact: the controllers have one transfer function, the closed loops one spectrum."""
    t1, plant, sets, pipes = study()
    pipe = pipes["I"]
    form = modal.modal_form(pipe.flexible)
    om = np.linspace(0.1, 8, 41)
    modal_46 = pipeline.reduced_model(pipe, 46, "modal", form=form)
    assert np.allclose(frequency_response(modal_46, om), frequency_response(pipe.flexible, om), rtol=1e-8, atol=1e-12)
    m = pipeline.design_at_order(pipe, 46, "modal", form=form)
    b = pipeline.design_at_order(pipe, 46)
    for s in (1j, 3.9j, 7j):
        assert np.allclose(evaluate(m.design.K, s), evaluate(b.design.K, s), rtol=1e-6, atol=1e-9)
    # one spectrum, up to the round-off of two realisations of lightly damped loops (about 2e-8 on the calibrated frame)
    assert m.stable and b.stable and m.max_real == pytest.approx(b.max_real, abs=1e-6)
    # the Gawronski link the chapter shows: each mode's Hankel singular value pair is about half its peak gain
    ratio = np.sort(pipe.hsv)[::-1][0::2] / (np.sort(form.peak)[::-1] / 2)
    # (Gawronski's approximation assumes well-separated modes; a close pair can break it, so most modes, not all)
    assert abs(np.median(ratio) - 1) < 0.02 and np.mean(np.abs(ratio - 1) < 0.25) >= 0.9


# --------------------------------------------------------------------------- robustness

from acsr_core import robustness  # noqa: E402


def test_fuselage_peak_is_the_max_of_vibration_levels():
    t1, plant, sets, pipes = study()
    omegas = np.array([3.7, 4.0, 4.25])
    peak, node = robustness.fuselage_peak(plant, omegas, t1.F_z)
    names = fuselage_outputs(plant)
    for i, w in enumerate(omegas):
        lv = closedloop.vibration_levels(plant, w, t1.F_z, outputs=names)
        assert peak[i] == pytest.approx(lv.max(), rel=1e-10) and node[i] == int(np.argmax(lv))
    with pytest.raises(ValueError, match="not among"):
        robustness.fuselage_peak(plant, omegas, t1.F_z, disturbance="v")


def test_loop_at_input_is_minus_K_P():
    sys, *_ = modal_blocks([1.0, 2.5], [0.05, 0.02], n_in=2, n_out=3, seed=7)
    plant = ct.ss(sys.A, sys.B, sys.C, 0, inputs=["u1", "u2"], outputs=["y1", "y2", "y3"])
    K = ct.ss([[-2.0]], [[1.0, 0.5, -1.0]], [[0.3], [-0.2]], [[0.1, 0.0, 0.2], [0.0, -0.1, 0.05]])
    L = robustness.loop_at_input(plant, K, ["y1", "y2", "y3"], ["u1", "u2"])
    for s in (0.5j, 2.0j, 1 + 1j):
        assert np.allclose(evaluate(L, s), -evaluate(K, s) @ evaluate(plant, s), rtol=1e-12, atol=1e-12)
    with pytest.raises(ValueError, match="expected"):
        robustness.loop_at_input(plant, K, ["y1", "y2"], ["u1", "u2"])


def test_disk_margin_of_a_siso_loop_is_one_over_peak_of_S_minus_half():
    # SISO: alpha = 1 / max |S - 1/2| with S = 1 / (1 + L) (Seiler, Packard & Gahinet 2020, skew 0)
    P = ct.ss(ct.tf([2.0], [1.0, 0.4, 1.0]))
    P = ct.ss(P.A, P.B, P.C, P.D, inputs=["u"], outputs=["y"])
    K = ct.ss([], [], [], [[-0.3]])  # u = K y = -0.3 y: negative feedback, L = 0.3 P
    om = robustness.resonance_grid([P], 10.0, n_uniform=4000)
    dm = robustness.input_disk_margin(P, K, ["y"], ["u"], om)
    L = 0.3 * np.array([evaluate(P, 1j * w)[0, 0] for w in om])
    S = 1 / (1 + L)
    assert dm.alpha == pytest.approx(1 / np.abs(S - 0.5).max(), rel=1e-6)
    with pytest.raises(ValueError, match="unstable"):
        robustness.input_disk_margin(P, ct.ss([], [], [], [[-10.0]]) * -1, ["y"], ["u"], om)
    with pytest.raises(ValueError, match="positive"):
        robustness.input_disk_margin(P, K, ["y"], ["u"], np.array([0.0, 1.0]))


def test_disk_margin_where_the_worst_can_be_equals_the_whole_curve_bit_for_bit():
    # a two-channel loop on a lightly damped plant: mu(S - I/2) lies between rho and sigma_max (may_be_worst)
    sys, *_ = modal_blocks([1.0, 2.3, 3.1], [0.02, 0.01, 0.03], n_in=2, n_out=2, seed=3)
    plant = ct.ss(sys.A, sys.B, sys.C, sys.D, inputs=["u1", "u2"], outputs=["y1", "y2"])
    K = ct.ss([], [], [], 0.005 * np.array([[-1.0, 0.5], [0.25, -1.5]]))
    om = robustness.resonance_grid([plant], 5.0, n_uniform=300)
    full = robustness.input_disk_margin(plant, K, ["y1", "y2"], ["u1", "u2"], om)
    worst = robustness.input_disk_margin(plant, K, ["y1", "y2"], ["u1", "u2"], om, curve=False)
    assert 0 < worst.omegas.size < om.size / 4
    assert (worst.alpha, worst.gain_margin_db, worst.phase_margin_deg, worst.omega) == \
        (full.alpha, full.gain_margin_db, full.phase_margin_deg, full.omega)
    np.testing.assert_array_equal(worst.alpha_omega, full.alpha_omega[np.isin(om, worst.omegas)])
    # the mask is its definition: sigma_max at least the grid's largest spectral radius (up to the slack)
    L = frequency_response(robustness.loop_at_input(plant, K, ["y1", "y2"], ["u1", "u2"]), om)
    M = np.linalg.inv(np.eye(2) + L) - 0.5 * np.eye(2)
    rho = np.abs(np.linalg.eigvals(M)).max(axis=1)
    sigma = np.linalg.svd(M, compute_uv=False)[:, 0]
    np.testing.assert_array_equal(robustness.may_be_worst(L), sigma >= (1 - robustness.WORST_SLACK) * rho.max())
    assert np.all(rho <= 1 / full.alpha_omega * (1 + 1e-9)) and np.all(1 / full.alpha_omega <= sigma * (1 + 1e-9))


def test_resonance_grid_brackets_every_lightly_damped_peak():
    sys, *_ = modal_blocks([1.0, 3.0], [0.001, 0.002])
    grid = robustness.resonance_grid([sys], 5.0, n_uniform=50)
    for w, z in ((1.0, 0.001), (3.0, 0.002)):
        near = grid[np.abs(grid - w) <= 4 * z * w * 1.0001]
        assert near.size >= 5
    assert grid.min() > 0 and grid.max() <= 5.0 and np.all(np.diff(grid) > 0)
    with pytest.raises(ValueError):
        robustness.resonance_grid([sys], 5.0, omega_min=0.0)


def test_perturbed_plant_against_coupled_plant():
    from acsr_core.coupled import coupled_plant
    from acsr_core.updating import study_plant

    model = study_plant()
    same = robustness.perturbed_plant(model)
    assert np.array_equal(np.asarray(same.sys.A), np.asarray(model.sys.A))
    # a uniform damping factor is the same as the model's own damping ratios scaled
    zeta = model.fuselage.damping(model.table.beta_F)
    scaled = robustness.perturbed_plant(model, damping_scale=np.full(model.fuselage.omega.size, 1.7))
    direct = coupled_plant(model.fuselage, model.table, zeta=1.7 * zeta)
    assert np.allclose(np.asarray(scaled.sys.A), np.asarray(direct.sys.A), rtol=0, atol=1e-13)
    assert np.allclose(scaled.C, direct.C, rtol=0, atol=1e-13)
    # per-mode factors: the modal frequencies and damping ratios of the fuselage-only blocks are the ones asked for
    fs = np.linspace(0.98, 1.02, model.fuselage.omega.size)
    ds = np.linspace(0.5, 2.0, model.fuselage.omega.size)
    p = robustness.perturbed_plant(model, fs, ds)
    n = p.M.shape[0]
    assert np.allclose(np.diag(p.K)[6:] - np.diag(model.K)[6:], (fs**2 - 1) * model.fuselage.omega**2)
    assert np.allclose(np.diag(p.C)[6:] - np.diag(model.C)[6:], 2 * zeta * (ds * fs - 1) * model.fuselage.omega)
    assert np.allclose(np.asarray(p.sys.A)[n:, n:], -np.diag(1 / np.diag(p.M)) @ p.C)
    for bad in (np.ones(3), -np.ones(model.fuselage.omega.size), np.full(model.fuselage.omega.size, np.nan)):
        with pytest.raises(ValueError, match="positive finite factors"):
            robustness.perturbed_plant(model, bad)


def test_sample_perturbations_are_seeded_and_in_range():
    a = robustness.sample_perturbations(500, 20, seed=3)
    b = robustness.sample_perturbations(500, 20, seed=3)
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    fs, ds = a
    assert fs.min() >= 0.98 and fs.max() <= 1.02 and ds.min() >= 0.5 and ds.max() <= 2.0
    assert abs(np.mean(np.log(ds))) < 0.05  # log-uniform about 1
    with pytest.raises(ValueError, match="damping_range"):
        robustness.sample_perturbations(5, 3, 0, damping_range=(2.0, 1.0))
    with pytest.raises(ValueError, match="frequency_spread"):
        robustness.sample_perturbations(5, 3, 0, frequency_spread=1.5)


def test_monte_carlo_without_perturbation_gives_the_nominal_stability():
    from acsr_core.updating import study_plant

    t1, plant, sets, pipes = study()
    results = {k: pipeline.design_at_order(p, r) for (k, p), r in zip(pipes.items(), (20, 4, 46))}
    controllers = {k: (r.design.K, pipes[k].sensors) for k, r in results.items()}
    mc = robustness.monte_carlo_stability(study_plant(), controllers, n_samples=3, seed=1, frequency_spread=0.0, damping_range=(1.0, 1.0))
    for j, k in enumerate(mc.names):
        assert np.allclose(mc.max_real[:, j], results[k].max_real, rtol=1e-9)
        assert mc.fraction_stable()[k] == float(results[k].stable)
    with pytest.raises(ValueError, match="no controllers"):
        robustness.monte_carlo_stability(study_plant(), {}, 2)


def test_wilson_interval():
    lo, hi = robustness.wilson_interval(0, 200)
    assert lo == pytest.approx(0, abs=1e-15) and 0 < hi < 0.02
    lo, hi = robustness.wilson_interval(50, 100)
    assert lo < 0.5 < hi and hi - 0.5 == pytest.approx(0.5 - lo)
    # the textbook value for 8 of 10 at 95 %: (0.490, 0.943)
    assert robustness.wilson_interval(8, 10) == pytest.approx((0.4902, 0.9433), abs=1e-3)
    with pytest.raises(ValueError):
        robustness.wilson_interval(11, 10)


def test_imc_structure_of_the_design_explains_the_margin():
    """With F = H = 0, K = -Q (I - P4 Q)^-1, so (I - K P4)^-1 = I - Q P4 on the design model (chapter 9)."""
    t1, plant, sets, pipes = study()
    d = pipeline.design_at_order(pipes["I"], 46).design
    for w in (0.7, 3.3, 4.0, 6.1):
        s = 1j * w
        K, P4, Q = evaluate(d.K, s), evaluate(d.P.P4, s), evaluate(d.Q_bar, s)
        assert np.allclose(np.linalg.inv(np.eye(4) - K @ P4), np.eye(4) - Q @ P4, rtol=1e-9, atol=1e-9)


# --------------------------------------------------------------------------- time domain

from scipy import signal  # noqa: E402

from acsr_core import simulation  # noqa: E402


def mass_chain():
    """Two masses on springs (one free-free pair plus a ground spring), displacement outputs, inputs w and u."""
    M = np.diag([1.0, 2.0])
    K = np.array([[3.0, -1.0], [-1.0, 1.0]])
    C = 0.02 * K
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((2, 2)), np.eye(2)], [-Minv @ K, -Minv @ C]])
    B = np.vstack([np.zeros((2, 2)), Minv])
    return ct.ss(A, B, np.hstack([np.eye(2), np.zeros((2, 2))]), 0, inputs=["w", "u"], outputs=["z1", "z2"])


def test_acceleration_outputs_are_minus_omega_squared_times_displacement():
    sys = mass_chain()
    acc = simulation.acceleration_outputs(sys)
    for w in (0.3, 1.1, 2.7):
        assert np.allclose(evaluate(acc, 1j * w), -(w**2) * evaluate(sys, 1j * w), rtol=1e-12, atol=1e-14)
    t1, plant, sets, pipes = study()
    acc = simulation.acceleration_outputs(plant, ["z0", "z5"])
    assert np.allclose(evaluate(acc, 4j), -16 * evaluate(plant, 4j)[[0, 5]], rtol=1e-9, atol=1e-15)
    with pytest.raises(ValueError, match="not displacements"):
        simulation.acceleration_outputs(ct.ss(sys.A, sys.B, np.asarray(sys.C) @ np.asarray(sys.A), 0))


def test_harmonic_simulation_against_lsim():
    sys = mass_chain()
    t = np.linspace(0.0, 30.0, 3001)
    y, x_end = simulation.harmonic_simulation(sys, t, 1.3, 0.7, x0=[0.1, 0.0, 0.0, -0.2])
    _, y_ref, x_ref = signal.lsim((sys.A, sys.B[:, :1], sys.C, sys.D[:, :1]), 0.7 * np.cos(1.3 * t), t, X0=[0.1, 0.0, 0.0, -0.2])
    # lsim interpolates the input linearly between samples: agreement to O(dt^2)
    assert np.allclose(y, y_ref, rtol=0, atol=1e-4 * np.abs(y_ref).max())
    assert np.allclose(x_end, x_ref[-1], atol=1e-4)
    # the exact solution: the harmonic particular solution plus the free response, x = e^{At}(x0 - Re X) + Re(X e^{jwt})
    from scipy.linalg import expm

    A, b = np.asarray(sys.A), np.asarray(sys.B)[:, 0] * 0.7
    X = np.linalg.solve(1.3j * np.eye(4) - A, b)
    x0 = np.array([0.1, 0.0, 0.0, -0.2])
    for k in (0, 777, 3000):
        x = expm(A * t[k]) @ (x0 - X.real) + np.real(X * np.exp(1.3j * t[k]))
        assert np.allclose(y[k], np.asarray(sys.C) @ x, rtol=0, atol=1e-10)
    with pytest.raises(ValueError, match="uniform"):
        simulation.harmonic_simulation(sys, np.array([0.0, 1.0, 3.0]), 1.0, 1.0)
    with pytest.raises(ValueError, match="x0"):
        simulation.harmonic_simulation(sys, t, 1.0, 1.0, x0=np.zeros(3))


def test_harmonic_steady_state_is_reproduced_exactly_even_with_rigid_body_modes():
    """Started on the harmonic steady state the response stays on it; its envelope is vibration_levels."""
    t1, plant, sets, pipes = study()
    w0, F = t1.omega0, t1.F_z
    A, B = np.asarray(plant.A), np.asarray(plant.B)[:, 0]
    X = np.linalg.solve(1j * w0 * np.eye(A.shape[0]) - A, B * F)
    dt = 2 * np.pi / (w0 * 16)
    t = dt * np.arange(16 * 30 + 1)
    acc = simulation.acceleration_outputs(plant)
    y, _ = simulation.harmonic_simulation(acc, t, w0, F, x0=X.real)
    expected = np.real(np.outer(np.exp(1j * w0 * t), np.asarray(acc.C) @ X + np.asarray(acc.D)[:, 0] * F))
    assert np.allclose(y, expected, rtol=0, atol=1e-9 * np.abs(expected).max())
    from acsr_core.units import acceleration_in_g

    env = simulation.harmonic_envelope(t, y, w0)
    assert np.allclose(acceleration_in_g(env[-1]), closedloop.vibration_levels(plant, w0, F), rtol=1e-8)


def test_switched_simulation_settles_on_the_closed_loop_steady_state():
    t1, plant, sets, pipes = study()
    pipe = pipes["II"]
    res_ = pipeline.design_at_order(pipe, 46)
    w0, F = t1.omega0, t1.F_z
    dt = 2 * np.pi / (w0 * 16)
    node = pipe.sensors[0]
    out = simulation.switched_simulation(plant, res_.design.K, pipe.sensors, pipe.actuators, w0, F, 20 * dt * 16, 2000.0, dt, [node])
    # before the switch: the open loop from rest, forces zero
    n_on = int(round(out.t_on / dt))
    y_open, _ = simulation.harmonic_simulation(simulation.acceleration_outputs(plant, [node]), out.t[: n_on + 1], w0, F)
    # (at t_on itself the acceleration jumps: the controller's feedthrough acts at once)
    assert np.allclose(out.acceleration[:n_on, 0], y_open[:n_on, 0], rtol=0, atol=1e-12)
    assert np.all(out.forces[:n_on] == 0)
    # long after: the envelopes approach the harmonic steady state of the closed loop (slow modes: loose tolerance)
    from acsr_core.units import acceleration_in_g

    env = acceleration_in_g(simulation.harmonic_envelope(out.t, out.acceleration, w0))[:, 0]
    steady = closedloop.vibration_levels(res_.closed_loop, w0, F, outputs=[node])[0]
    base = closedloop.vibration_levels(plant, w0, F, outputs=[node])[0]
    assert abs(env[-1] - steady) < 0.1 * abs(base - steady)
    force_env = simulation.harmonic_envelope(out.t, out.forces, w0)[-1]
    assert np.allclose(force_env, closedloop.control_forces(res_.closed_loop, w0, F, pipe.actuators)[0], rtol=0.1)
    with pytest.raises(ValueError, match="t_on"):
        simulation.switched_simulation(plant, res_.design.K, pipe.sensors, pipe.actuators, w0, F, 10.0, 5.0, dt, [node])


def test_harmonic_envelope_and_settling_time():
    w = 4.0
    dt = 2 * np.pi / (w * 32)
    t = dt * np.arange(32 * 50)
    y = 0.3 * np.cos(w * t + 0.7) + 0.1 * np.cos(2 * w * t) + 0.05
    env = simulation.harmonic_envelope(t, y, w)
    assert np.all(np.isnan(env[:31])) and np.allclose(env[31:], 0.3, rtol=1e-12)
    assert simulation.samples_per_period(w, dt) == 32
    with pytest.raises(ValueError, match="integer number"):
        simulation.harmonic_envelope(t * 1.01, y, w)
    # an exponential approach c + (b - c) exp(-t/tau): 90 % of the change after tau ln 10
    tt = np.linspace(0.0, 100.0, 100001)
    e = 1.0 + (5.0 - 1.0) * np.exp(-(tt - 10.0).clip(0) / 7.0)
    assert simulation.settling_time(tt, e, 10.0, final=1.0, initial=5.0) == pytest.approx(7.0 * np.log(10), abs=2e-3)
    assert simulation.settling_time(tt, e, 10.0, final=0.0, initial=5.0) == np.inf
    assert simulation.settling_time(tt, np.ones_like(tt), 10.0, final=1.0, initial=5.0) == 0.0
    with pytest.raises(ValueError, match="fraction"):
        simulation.settling_time(tt, e, 10.0, 1.0, 5.0, fraction=1.0)


# --------------------------------------------------------------------------- sensor search

from acsr_core import search  # noqa: E402


def test_steady_objective_is_the_full_order_design():
    t1, plant, sets, pipes = study()
    ctx = search.steady_context(plant, pipes["I"].decoupled.flexible, t1.omega0, t1.F_z, ACTUATORS)
    rows = [[plant.output_labels.index(f"z{n}") for n in v] for v in sets.values()]
    fast = search.steady_levels(ctx, rows)
    for i, p in enumerate(pipes.values()):
        r = pipeline.design_at_order(p, 46)
        assert r.stable
        exact = closedloop.vibration_levels(r.closed_loop, t1.omega0, t1.F_z, outputs=plant.output_labels)
        assert np.allclose(fast[i], exact, rtol=1e-8, atol=1e-12 * exact.max())
        assert np.allclose(search.steady_levels(ctx, rows[i]), fast[i])
    assert np.allclose(search.objective(ctx, rows, "peak"), fast[:, 1:].max(axis=1))
    assert np.allclose(search.objective(ctx, rows, "rms"), np.sqrt(np.mean(fast[:, 1:] ** 2, axis=1)))
    with pytest.raises(ValueError, match="measure"):
        search.objective(ctx, rows, "mean")


def test_exchange_search_finds_the_exhaustive_optimum_of_a_small_problem():
    t1, plant, sets, pipes = study()
    cand = [f"z{n}" for n in range(1, 11)]
    ctx = search.steady_context(plant, pipes["I"].decoupled.flexible, t1.omega0, t1.F_z, ACTUATORS, candidates=cand)
    from itertools import combinations

    combos = np.array(list(combinations(ctx.candidates, 2)))
    values = search.objective(ctx, combos)
    best = tuple(ctx.outputs[j] for j in combos[int(np.argmin(values))])
    res_ = search.exchange_search(ctx, n_sensors=2, budget=5000, n_random=15, seed=0)
    assert res_.best[1] == best and res_.best[0] == pytest.approx(values.min())
    assert res_.evaluations <= 5000 and [v for v, _ in res_.local_optima] == sorted(v for v, _ in res_.local_optima)
    # the same seed gives the same search
    again = search.exchange_search(ctx, n_sensors=2, budget=5000, n_random=15, seed=0)
    assert again.local_optima == res_.local_optima
    with pytest.raises(ValueError, match="n_sensors"):
        search.exchange_search(ctx, n_sensors=10)
    with pytest.raises(ValueError, match="start set"):
        search.exchange_search(ctx, n_sensors=2, starts=[["z1", "z40"]])


def test_text_progress_prints_sparingly(capsys):
    p = search.TextProgress("search", step=0.25)
    for done in range(0, 101):
        p(done, 100)
    lines = capsys.readouterr().out.strip().splitlines()
    assert lines == [f"search: {q} % ({q}/100)" for q in (25, 50, 75, 100)]
    with pytest.raises(ValueError):
        search.TextProgress("x", step=0)


# --------------------------------------------------------------------------- model sensitivity

from acsr_core.study import ledger  # noqa: E402


def test_rerun_judges_every_claim_from_the_chapters_own_tables(tmp_path):
    import pandas as pd

    from acsr_core.data import paper_table
    from acsr_core.study import io, load, tables

    study = load()
    verdicts = ledger.rerun(study, tmp_path)
    assert list(verdicts.id) == list(paper_table("claims").id)
    assert set(verdicts.status) <= set(ledger.STATUSES)
    assert not any(note.startswith("input missing") for note in verdicts.note)
    for kind, name, options in tables.LEDGER_INPUTS:
        if kind == "table":
            written = io.read_table(tables.file_name(name, options.get("sensor_set")), tmp_path)
            pd.testing.assert_frame_equal(written, tables.TABLES[name](study, **options), check_dtype=False, rtol=1e-9)
    with pytest.raises(ValueError, match="no rule for claims C99"):
        ledger.judge(tmp_path, ["C99"])
    with pytest.raises(ValueError, match="not a folder"):
        ledger.rerun(study, tmp_path / "missing")
