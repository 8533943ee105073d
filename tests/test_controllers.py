"""The controllers of chapter 14: each design checked against its definition and from its exported matrices.

Closed loops are rebuilt from the exported ``A, B, C, D`` with plain numpy
(not :func:`acsr_core.closedloop.close_loop`); HHC is checked against the
open-loop optimum of chapter 07; the optimised Youla parameter against
Eq. 14; the batched Monte Carlo against chapter 09's loop; the margins
against their definitions (mu on the full grid, a Pade-delayed loop).
"""

import dataclasses
import math
from functools import lru_cache

import control as ct
import numpy as np
import pandas as pd
import pytest

from acsr_core import comparison, controllers, hhc
from acsr_core.factorization import doubly_coprime, four_block, youla_T
from acsr_core.frequency import evaluate, frequency_response
from acsr_core.openloop import harmonic_control
from acsr_core.robustness import input_disk_margin, monte_carlo_stability, resonance_grid
from acsr_core.study import io


@lru_cache(maxsize=1)
def study():
    """The study plant, set I of the paper's rules and its control problem (shared by the slow tests)."""
    from acsr_core.study import load

    st = load()
    return st.table, st.model, st.sets, controllers.problem(st.model, st.nodes("I"), st.omega0, st.F_z)


@lru_cache(maxsize=None)
def designed(method):
    return controllers.design(method, study()[3])


def rebuilt_closed_loop(npz, plant, sensors, actuators):
    """The closed loop ``u = K y`` from exported controller matrices, by the loop equations alone (``D_yu = 0``)."""
    Ak, Bk, Ck, Dk = (npz[k] for k in "ABCD")
    A, B, C = (np.asarray(m, dtype=float) for m in (plant.A, plant.B, plant.C))
    iy = [list(plant.output_labels).index(s) for s in sensors]
    iu = [list(plant.input_labels).index(a) for a in actuators]
    iw = list(plant.input_labels).index("w")
    Bu, Cy = B[:, iu], C[iy]
    Acl = np.block([[A + Bu @ Dk @ Cy, Bu @ Ck], [Bk @ Cy, Ak]])
    Bcl = np.vstack([B[:, [iw]], np.zeros((Ak.shape[0], 1))])
    return Acl, Bcl


# --------------------------------------------------------------------------- every method from its exported matrices

@pytest.mark.parametrize("method", list(controllers.METHODS))
def test_each_method_closed_loop_from_exported_matrices(method, tmp_path, monkeypatch):
    t1, model, sets, pb = study()
    c = designed(method)
    monkeypatch.setenv("ACSR_RESULTS", str(tmp_path))
    paths = io.export_model(c.K, f"controller_{method}_set_I", order=c.K.nstates, sensors=np.array(pb.sensors))
    assert [p.suffix for p in paths] == [".npz", ".mat"]
    npz = np.load(paths[0])
    assert list(npz["input_names"]) == list(pb.sensors) and list(npz["output_names"]) == list(pb.actuators)
    Acl, Bcl = rebuilt_closed_loop(npz, model.sys, pb.sensors, pb.actuators)
    lam = np.linalg.eigvals(Acl)
    flexible = lam[np.argsort(np.abs(lam))[6:]]  # the six rigid-body zeros cannot move
    nominal = comparison.nominal(c, pb)
    assert (flexible.real.max() < 0) == nominal.stable
    # the 4/rev levels of the rebuilt loop are those the comparison reports
    X = np.linalg.solve(1j * c.omega0 * np.eye(Acl.shape[0]) - Acl, Bcl)
    C = np.asarray(model.sys.C)
    rows = [list(model.sys.output_labels).index(n) for n in ["z0", *[f"z{k}" for k in range(1, 65)]]]
    levels = t1.F_z * np.abs(C[rows] @ X[: C.shape[1], 0]) * c.omega0**2
    np.testing.assert_allclose(levels / levels.max(), nominal.controlled_g / nominal.controlled_g.max(), atol=1e-9)


def test_the_designs_reject_what_they_should():
    """HHC and the LQG with an actuator-side disturbance model isolate the fuselage exactly; the paper's does not."""
    pb = study()[3]
    for method in ("hhc", "lqg"):
        nominal = comparison.nominal(designed(method), pb)
        assert nominal.stable and nominal.peak_ratio < 1e-6
    assert comparison.nominal(designed("paper"), pb).peak_ratio > 0.1
    assert comparison.controller_poles(designed("lqg").K)[1] == "internal model"


# --------------------------------------------------------------------------- HHC

def test_hhc_converges_to_the_open_loop_optimum_of_chapter_07():
    t1, model, sets, pb = study()
    G = evaluate(model.sys[list(pb.sensors), ["w", *pb.actuators]], 1j * t1.omega0)
    T, z0 = G[:, 1:], t1.F_z * G[:, 0]
    optimum = harmonic_control(model.sys, sets["I"], t1.omega0, t1.F_z).u
    run = hhc.simulate(T, z0, hhc.harmonic_gain(T), 0.5, 60)
    assert np.linalg.norm(run.u[-1] - optimum) <= 1e-6 * np.linalg.norm(optimum)
    # the regularised gain of the chapter changes the path, not the fixed point: T^H z = 0 there
    G_reg = hhc.harmonic_gain(T, 1e-2)
    assert np.linalg.norm(G_reg @ (T @ optimum + z0)) <= 1e-9 * np.linalg.norm(G_reg @ z0)


def test_hhc_phase_tolerance_is_where_the_update_stops_converging():
    rng = np.random.default_rng(3)
    T = rng.standard_normal((5, 4)) + 1j * rng.standard_normal((5, 4))
    G, mu = hhc.harmonic_gain(T), 0.5
    tol = hhc.phase_tolerance(G, T, mu)
    assert tol == pytest.approx(math.acos(mu / 2))
    assert hhc.convergence_factor(G, T * np.exp(1j * (tol - 1e-3)), mu) < 1
    assert hhc.convergence_factor(G, T * np.exp(1j * (tol + 1e-3)), mu) > 1


def test_adaptive_hhc_identifies_T_and_converges_from_a_wrong_model():
    rng = np.random.default_rng(4)
    T = rng.standard_normal((5, 4)) + 1j * rng.standard_normal((5, 4))
    z0 = T @ (rng.standard_normal(4) + 1j * rng.standard_normal(4))
    wrong = 1.3 * np.exp(1j * np.radians(60)) * T  # a 60 degree phase error, inside the tolerance
    run = hhc.adaptive(T, z0, wrong, 0.5, 80, seed=1)
    assert run.T_error[-1] < 1e-2 * run.T_error[0]
    assert np.linalg.norm(run.z[-1]) < 1e-2 * np.linalg.norm(z0)


def test_rls_update_is_the_least_squares_solution():
    rng = np.random.default_rng(5)
    T = rng.standard_normal((3, 2)) + 1j * rng.standard_normal((3, 2))
    U = rng.standard_normal((2, 6)) + 1j * rng.standard_normal((2, 6))
    Z = T @ U + 1e-3 * (rng.standard_normal((3, 6)) + 1j * rng.standard_normal((3, 6)))
    T_hat, P = np.zeros((3, 2), complex), 1e8 * np.eye(2, dtype=complex)
    for k in range(6):
        T_hat, P = hhc.rls_update(T_hat, P, U[:, k], Z[:, k])
    np.testing.assert_allclose(T_hat, Z @ np.linalg.pinv(U), atol=1e-6)


def test_hhc_lti_equivalent_matches_its_definition():
    rng = np.random.default_rng(6)
    T = rng.standard_normal((5, 4)) + 1j * rng.standard_normal((5, 4))
    mu, period, leak = 0.3, 8 * np.pi, 0.05
    K = hhc.lti_equivalent(T, 4.0, mu, period, regularization=1e-2, leakage=leak)
    G, eps, sigma = hhc.harmonic_gain(T, 1e-2), mu / period, leak / period
    for w in (0.7, 3.9, 4.2, 11.0):
        s = 1j * w
        expected = -eps * (G / (s + sigma - 4j) + G.conj() / (s + sigma + 4j))
        np.testing.assert_allclose(evaluate(K, s), expected, rtol=1e-12, atol=1e-15)


# --------------------------------------------------------------------------- the optimised Youla parameter

def synthetic_plant(seed=7, n_modes=6, m=2, p=3):
    """A stable lightly damped plant whose disturbance enters through the actuators (Eq. 14 consistent, ``z = y``)."""
    rng = np.random.default_rng(seed)
    blocks = []
    for w in np.linspace(1.0, 7.0, n_modes):
        blocks.append(np.array([[-0.02 * w, w], [-w, -0.02 * w]]))
    A = np.block([[blocks[i] if i == j else np.zeros((2, 2)) for j in range(n_modes)] for i in range(n_modes)])
    Bu = rng.standard_normal((2 * n_modes, m))
    Bw = Bu @ rng.standard_normal((m, 1))
    C = rng.standard_normal((p, 2 * n_modes))
    return ct.ss(A, np.hstack([Bw, Bu]), C, np.zeros((p, 1 + m)), inputs=["w", "u1", "u2"], outputs=["y1", "y2", "y3"])


def test_youla_parameter_meets_eq14_exactly_where_it_is_consistent():
    plant, omega0 = synthetic_plant(), 4.0
    P = four_block(plant, "w", ["u1", "u2"], ["y1", "y2", "y3"], ["y1", "y2", "y3"])
    factors = doubly_coprime(P.P4)
    T1, T2, T3 = youla_T(P, factors)
    Q0, residual = controllers.eq14_internal_model(T1, T2, T3, omega0, P.P4, factors, rank=2)
    s = 1j * omega0
    assert np.linalg.norm(evaluate(T1, s) - evaluate(T2, s) @ Q0 @ evaluate(T3, s)) <= 1e-12 * np.linalg.norm(evaluate(T1, s))
    omegas = np.linspace(0.2, 10.0, 300)
    delta = np.full(omegas.size, 1e-2)
    yq = controllers.youla_q(frequency_response(P.P4, omegas), Q0, omegas, omega0, (0.01, 0.05), delta)
    Tzw = evaluate(T1, s) - evaluate(T2, s) @ evaluate(yq.Q_bar, s) @ evaluate(T3, s)
    assert np.linalg.norm(Tzw) <= 1e-12 * np.linalg.norm(evaluate(T1, s))
    assert np.all(np.linalg.eigvals(np.asarray(yq.Q_bar.A)).real < 0)


def test_optimised_youla_design_meets_eq14_at_the_sensors_to_round_off():
    c = designed("youla")
    assert c.info["eq14_residual"] < 1e-12
    # the realised Q_bar interpolates the value the constraint fixed
    k = c.info["internal_model_rank"]
    pb = study()[3]
    P4 = pb.pipeline.flexible[list(pb.pipeline.sensors), list(pb.actuators)]
    U = np.linalg.svd(evaluate(P4, 1j * pb.omega0))[0][:, :k]
    assert np.linalg.norm(U.conj().T @ c.info["Tzw0"]) <= 1e-10 * np.linalg.norm(c.info["Tzw0"])
    assert c.info["robust_stability"] < 1.0  # the small-gain certificate for the stated scatter


# --------------------------------------------------------------------------- metrics against their definitions

def test_batched_monte_carlo_matches_chapter_09_loop():
    t1, model, sets, pb = study()
    perts = comparison.perturbations(model, n_samples=6, seed=2002)
    for method in ("paper", "hhc"):
        c = designed(method)
        batched = comparison.monte_carlo(c, pb, perts)
        looped = monte_carlo_stability(model, {method: (c.K, pb.sensors)}, n_samples=6, seed=2002)
        np.testing.assert_allclose(batched.max_real, looped.max_real[:, 0], rtol=1e-6, atol=1e-9)


def test_pruned_disk_margin_equals_the_full_grid_mu():
    pb = study()[3]
    c = designed("hhc")
    pruned = comparison.disk_margin(c, pb)
    flexible = controllers.sensing_flexible(pb)
    full_grid = resonance_grid([c.K, pb.pipeline.flexible], 20.0, n_uniform=150, n_per_pole=5)
    full_grid = full_grid[np.abs(full_grid - c.omega0) > 1e-6]
    full = input_disk_margin(flexible, c.K, list(pb.sensors), list(pb.actuators), np.union1d(full_grid, pruned.omegas))
    assert pruned.alpha == pytest.approx(full.alpha, rel=1e-9)


def test_delay_margin_against_a_pade_delayed_loop():
    t1, model, sets, pb = study()
    c = designed("hhc")
    tau = comparison.delay_margin(c, pb)
    assert 0 < tau < math.inf

    def stable_with_delay(delay):
        num, den = ct.pade(delay, 8)
        pade = ct.tf2ss(num, den)
        blocks = ct.append(*[pade] * len(pb.actuators))
        Kd = ct.series(ct.ss(c.K.A, c.K.B, c.K.C, c.K.D), blocks)
        Kd = ct.ss(Kd.A, Kd.B, Kd.C, Kd.D, inputs=list(pb.sensors), outputs=list(pb.actuators))
        return controllers.closed_loop(dataclasses.replace(c, K=Kd), pb)[1] < 0

    assert stable_with_delay(0.95 * tau)
    assert not stable_with_delay(1.05 * tau)


def test_accelerometers_measure_minus_omega_squared_times_displacement():
    model = study()[1]
    plant = controllers.acceleration_outputs(model.sys)
    G = evaluate(plant, 4j)
    n = model.sys.noutputs
    np.testing.assert_allclose(G[n:], -16.0 * G[:n], rtol=1e-9, atol=1e-12 * np.abs(G).max())


def test_speed_sweep_with_tracking_is_the_retuned_design():
    pb = study()[3]
    c = designed("hhc")
    sweep = comparison.speed_sweep(c, pb, [0.95, 1.05], retune=True)
    assert np.all(sweep.worst_node_ratio < 1e-6)
    with pytest.raises(ValueError, match="not retuned"):
        comparison.speed_sweep(designed("youla"), pb, [1.0], retune=True)


# --------------------------------------------------------------------------- bad input

def test_unknown_method_is_refused():
    with pytest.raises(ValueError, match="unknown method 'lqr'.*paper"):
        controllers.design("lqr", study()[3])


def test_non_stabilising_weights_are_refused():
    pb = study()[3]
    with pytest.raises(ValueError, match="control_weight must be positive"):
        controllers.design("observer", pb, control_weight=0.0)
    with pytest.raises(ValueError, match="disturbance_weight must be positive"):
        controllers.design("lqg", pb, disturbance_weight=-1.0)
    with pytest.raises(ValueError, match="decay rates must be positive"):
        controllers.youla_q(np.ones((3, 3, 2)), np.ones((2, 3)), np.arange(1.0, 4.0), 4.0, (0.01, -0.1), np.ones(3))
    with pytest.raises(ValueError, match="full column rank"):
        hhc.harmonic_gain(np.ones((5, 4)))


def test_omega0_at_a_plant_pole_is_refused():
    pb = study()[3]
    undamped = ct.ss([[0.0, 3.5], [-3.5, 0.0]], np.zeros((2, 1)), np.zeros((1, 2)), 0)
    at_pole = dataclasses.replace(pb, pipeline=dataclasses.replace(pb.pipeline, flexible=undamped))
    for method in controllers.METHODS:
        with pytest.raises(ValueError, match="at the plant pole"):
            controllers.design(method, at_pole, omega0=3.5)
    with pytest.raises(ValueError, match="positive finite"):
        controllers.design("hhc", pb, omega0=-4.0)


def test_bad_sensor_kind_and_hhc_parameters_are_refused():
    t1, model, sets, _ = study()
    with pytest.raises(ValueError, match="sensor_kind"):
        controllers.problem(model, sets["I"], t1.omega0, t1.F_z, sensor_kind="strain")
    T = np.eye(3, 2, dtype=complex)
    with pytest.raises(ValueError, match="mu must be positive"):
        hhc.simulate(T, np.ones(3), hhc.harmonic_gain(T), 0.0, 5)
    with pytest.raises(ValueError, match="leakage"):
        hhc.lti_equivalent(T, 4.0, 0.1, 1.0, leakage=1.0)


def test_compare_rows_do_not_depend_on_the_workers_or_their_order():
    """``compare`` hands the slow methods out first; its rows come back in the jobs' order, the same with 1 or 2 workers."""
    table, model, sets, pb = study()
    options = dict(methods=("paper", "lqg", "hhc"), n_samples=4, seed=2002, speed_ratios=np.linspace(0.95, 1.05, 3),
                   tracking_ratios=None)
    one, two = (comparison.compare(model, {"I": sets["I"]}, pb.omega0, pb.F_z, processes=p, **options) for p in (1, 2))
    assert [r["method"] for r in one.rows] == ["paper", "lqg", "hhc"]
    frames = [comparison.table(c).drop(columns="design_seconds") for c in (one, two)]
    pd.testing.assert_frame_equal(*frames, check_exact=True)


def test_compare_keeps_the_sweeps_behind_the_speed_columns():
    """``Comparison.sweeps`` are the rows' sweeps, bit for bit: chapter 14 draws them instead of sweeping again."""
    table, model, sets, pb = study()
    nu, tracking = np.linspace(0.95, 1.05, 3), np.linspace(0.97, 1.03, 2)
    result = comparison.compare(model, {"I": sets["I"]}, pb.omega0, pb.F_z, methods=("paper", "youla"), n_samples=2,
                                seed=2002, speed_ratios=nu, tracking_ratios=tracking)
    for row in result.rows:
        job = ("I", row["method"], "displacement")
        fixed, track = result.sweeps[job]
        again = comparison.speed_sweeps(result.controllers[job], result.problems["I", "displacement"], nu, tracking)
        np.testing.assert_array_equal(fixed.worst_node_ratio, again[0].worst_node_ratio)
        assert row["speed_worst_node_fixed"] == fixed.worst_node_ratio.max()
        if row["method"] == "youla":  # not retuned
            assert track is None and again[1] is None and np.isnan(row["speed_worst_node_tracking"])
        else:
            np.testing.assert_array_equal(track.worst_node_ratio, again[1].worst_node_ratio)
            assert row["speed_worst_node_tracking"] == track.worst_node_ratio.max()
