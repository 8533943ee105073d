"""The controller on the full plant: the closed loop, its spectrum, harmonic levels and forces (Section III.C).

The synthetic plant: a rigid gearbox bar (heave, pitch) on two spring-damper-
actuator mounts over a free-free chain of masses (vertical displacements,
neighbours coupled by springs and stiffness-proportional dampers). The hub
load pushes the gearbox; each actuator pushes the gearbox and the fuselage
node below it equally and oppositely. The whole thing translates freely: one
rigid-body mode, a defective double eigenvalue at zero, uncontrollable from
the actuators and excited by the hub load.
"""

import control as ct
import numpy as np
import pytest
from scipy.linalg import block_diag, null_space
from scipy.optimize import linear_sum_assignment

from acsr_core.closedloop import close_loop, closed_loop_matrix, control_forces, max_real_part, split_spectrum, vibration_levels
from acsr_core.frequency import evaluate, harmonic_response
from acsr_core.rejection import design
from acsr_core.units import harmonic_acceleration_in_g

OMEGA0 = 4.0
N_RIGID = 2  # one rigid mode, a 2 x 2 Jordan block


def gearbox_on_chain(n_nodes=8, mounts=(2, 5), arm=0.5, external=False):
    """Second-order model -> StateSpace with inputs w, u<node>.., outputs z0 (gearbox), z1..z<n>.

    ``external=True`` makes the actuators push only the fuselage (no reaction on the
    gearbox): a force that can move the rigid-body mode, the negative control.
    """
    n = 2 + n_nodes  # q = (gearbox heave, gearbox pitch, node 1..n_nodes)
    M = np.diag([2.0, 0.3] + list(np.linspace(0.8, 1.2, n_nodes)))
    K = np.zeros((n, n))
    for i in range(n_nodes - 1):  # the chain
        e = np.zeros(n)
        e[2 + i], e[3 + i] = 1.0, -1.0
        K += (20.0 + 5.0 * i) * np.outer(e, e)
    C = 0.01 * K
    mount_vectors = []
    for side, node in zip((-arm, arm), mounts):  # relative mount displacement gearbox - fuselage
        bvec = np.zeros(n)
        bvec[0], bvec[1], bvec[1 + node] = 1.0, side, -1.0
        K += 8.0 * np.outer(bvec, bvec)
        C += 0.4 * np.outer(bvec, bvec)
        mount_vectors.append(bvec)
    Bw = np.zeros((n, 1))
    Bw[0] = 1.0
    Bu = np.column_stack(mount_vectors)
    if external:
        Bu[:2] = 0.0
    Minv = np.linalg.inv(M)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-Minv @ K, -Minv @ C]])
    B = np.vstack([np.zeros((n, 1 + len(mounts))), Minv @ np.hstack([Bw, Bu])])
    Cz = np.hstack([np.eye(n), np.zeros((n, n))])[[0] + list(range(2, n))]  # gearbox c.g. and the nodes
    inputs = ["w"] + [f"u{m}" for m in mounts]
    outputs = [f"z{i}" for i in range(n_nodes + 1)]
    return ct.StateSpace(A, B, Cz, 0.0, inputs=inputs, outputs=outputs), (M, K, C)


def flexible_part(plant, matrices):
    """The plant in the coordinates orthogonal (in M) to the rigid translation: the 'decoupled' flexible model."""
    M, K, C = matrices
    n = M.shape[0]
    rigid = np.zeros(n)
    rigid[0], rigid[2:] = 1.0, 1.0  # everything translates, the gearbox does not pitch
    assert np.abs(K @ rigid).max() < 1e-12 and np.abs(C @ rigid).max() < 1e-12
    Phi = null_space((M @ rigid)[None, :])  # orthonormal basis of the M-orthogonal complement of the rigid mode
    T = block_diag(Phi, Phi)  # physical state = T @ flexible state + rigid part
    project = np.eye(n) - np.outer(rigid, M @ rigid) / (rigid @ M @ rigid)  # along the rigid mode
    return ct.StateSpace(
        T.T @ plant.A @ T, T.T @ block_diag(project, project) @ plant.B, plant.C @ T, 0.0,
        inputs=plant.input_labels, outputs=plant.output_labels,
    )


SENSORS = ["z1", "z4", "z7"]
ACTUATORS = ["u2", "u5"]


def designed(plant, matrices, sensors=SENSORS):
    flex = flexible_part(plant, matrices)
    rows = [flex.output_labels.index(s) for s in sensors]
    reduced = ct.StateSpace(flex.A, flex.B, flex.C[rows], 0.0, inputs=flex.input_labels, outputs=sensors)
    return design(reduced, "w", ACTUATORS, sensors, sensors, OMEGA0), flex


@pytest.fixture(scope="module")
def setting():
    plant, matrices = gearbox_on_chain()
    d, flex = designed(plant, matrices)
    return plant, matrices, d, flex


def matched_distance(a, b):
    """Largest distance between two multisets of eigenvalues, optimally paired."""
    distance = np.abs(a[:, None] - b[None, :])
    rows, cols = linear_sum_assignment(distance)
    return distance[rows, cols].max()


def reference_loop(plant, K, sensors, actuators):
    """The same loop through python-control's interconnect: u = K y, summing junctions, named signals."""
    P = ct.StateSpace(plant, inputs=plant.input_labels, outputs=plant.output_labels, name="P")
    y, k = [f"y_{s}" for s in sensors], [f"k_{a}" for a in actuators]
    Kn = ct.StateSpace(K.A, K.B, K.C, K.D, inputs=y, outputs=k, name="K")
    connections = [[f"P.{a}", f"K.k_{a}"] for a in actuators] + [[f"K.y_{s}", f"P.{s}"] for s in sensors]
    return ct.interconnect(
        [P, Kn],
        connections=connections,
        inplist=["P.w"],
        outlist=[f"P.{z}" for z in plant.output_labels] + [f"K.k_{a}" for a in actuators],
    )


# --- the closed loop -------------------------------------------------------------------------


def test_close_loop_matches_an_independent_interconnection(setting):
    plant, _, d, _ = setting
    assert np.abs(d.K.D).max() > 0.1  # Eq. 15's leading 1: a direct feedthrough in K
    cl = close_loop(plant, d.K, SENSORS, ACTUATORS)
    ref = reference_loop(plant, d.K, SENSORS, ACTUATORS)
    assert cl.input_labels == ["w"] and cl.output_labels == plant.output_labels + ACTUATORS
    assert cl.nstates == plant.nstates + d.K.nstates
    for omega in (0.5, 1.0, OMEGA0, 9.0):  # not 0: the rigid mode is a double pole there
        np.testing.assert_allclose(harmonic_response(cl, omega), evaluate(ref, 1j * omega), rtol=1e-9, atol=1e-12)
    assert matched_distance(np.linalg.eigvals(cl.A), np.linalg.eigvals(ref.A)) <= 1e-6


def test_close_loop_with_plant_feedthrough_solves_the_algebraic_loop():
    """Plant D_yu != 0 and D_K != 0: against the frequency-domain loop u = K y, y = P_yw w + P_yu u."""
    rng = np.random.default_rng(1)
    plant = ct.StateSpace(
        -np.eye(4) + 0.3 * rng.standard_normal((4, 4)), rng.standard_normal((4, 3)), rng.standard_normal((3, 4)),
        0.4 * rng.standard_normal((3, 3)), inputs=["w", "a", "b"], outputs=["p", "q", "r"],
    )
    B_K, C_K, D_K = rng.standard_normal((2, 2)), rng.standard_normal((2, 2)), 0.5 * rng.standard_normal((2, 2))
    K = ct.StateSpace(-2 * np.eye(2), B_K, C_K, D_K)
    cl = close_loop(plant, K, ["r", "p"], ["b", "a"])
    for omega in (0.0, 0.7, 3.0):
        G, k = evaluate(plant, 1j * omega), evaluate(K, 1j * omega)
        Gzw, Gzu = G[:, [0]], G[:, [2, 1]]
        Gyw, Gyu = Gzw[[2, 0]], Gzu[[2, 0]]
        u = np.linalg.solve(np.eye(2) - k @ Gyu, k @ Gyw)
        expected = np.vstack([Gzw + Gzu @ u, u])
        np.testing.assert_allclose(harmonic_response(cl, omega), expected, rtol=1e-10, atol=1e-12)


def test_closed_loop_matrix_is_the_closed_loops_state_matrix_bit_for_bit(setting):
    """The stability test's shortcut (the Monte Carlo's) against the system close_loop builds, with and without feedthrough."""
    plant, _, d, _ = setting
    np.testing.assert_array_equal(closed_loop_matrix(plant, d.K, SENSORS, ACTUATORS), close_loop(plant, d.K, SENSORS, ACTUATORS).A)
    rng = np.random.default_rng(2)
    fed = ct.StateSpace(-np.eye(4) + 0.3 * rng.standard_normal((4, 4)), rng.standard_normal((4, 3)), rng.standard_normal((3, 4)),
                        0.4 * rng.standard_normal((3, 3)), inputs=["w", "a", "b"], outputs=["p", "q", "r"])
    K = ct.StateSpace(-2 * np.eye(2), rng.standard_normal((2, 2)), rng.standard_normal((2, 2)), 0.5 * rng.standard_normal((2, 2)))
    np.testing.assert_array_equal(closed_loop_matrix(fed, K, ["r", "p"], ["b", "a"]), close_loop(fed, K, ["r", "p"], ["b", "a"]).A)
    with pytest.raises(ValueError, match="z99 not among"):
        closed_loop_matrix(plant, d.K, ["z1", "z99", "z7"], ACTUATORS)
    with pytest.raises(ValueError, match="expected 2 sensors"):
        closed_loop_matrix(plant, d.K, ["z1", "z4"], ACTUATORS)


def test_ill_posed_loop_is_rejected():
    plant = ct.StateSpace([[-1.0]], [[1.0, 1.0]], [[1.0]], [[0.0, 2.0]], inputs=["w", "u"], outputs=["y"])
    K = ct.StateSpace([], [], [], [[0.5]])
    with pytest.raises(ValueError, match="singular"):
        close_loop(plant, K, ["y"], ["u"])


def test_rigid_eigenvalues_are_left_at_zero_by_internal_forces(setting):
    plant, matrices, d, _ = setting
    rigid_open = split_spectrum(plant, N_RIGID)[0]
    assert np.abs(rigid_open).max() < 1e-6
    for gain in (1.0, 30.0):
        K = ct.StateSpace(d.K.A, d.K.B * gain, d.K.C, d.K.D * gain)
        cl = close_loop(plant, K, SENSORS, ACTUATORS)
        rigid, rest = split_spectrum(cl, N_RIGID)
        assert np.abs(rigid).max() < 1e-6
        assert np.abs(rest).min() > 1e-3  # no other eigenvalue comes near zero
    # an external force (no reaction on the gearbox) does move them: the check can fail
    external, _ = gearbox_on_chain(external=True)
    K = ct.StateSpace(d.K.A, d.K.B * 30.0, d.K.C, d.K.D * 30.0)
    moved = split_spectrum(close_loop(external, K, SENSORS, ACTUATORS), N_RIGID)[0]
    assert np.abs(moved).max() > 1e-3


def test_reduced_design_closes_a_stable_loop_on_the_full_plant(setting):
    """The design on the exact flexible model: stable on the full plant but for the rigid zeros."""
    plant, _, d, flex = setting
    cl = close_loop(plant, d.K, SENSORS, ACTUATORS)
    assert max_real_part(cl, N_RIGID) < 0
    # on the flexible model alone the design's closed loop is reproduced: T_zw(j omega0) at the Eq. 14 residual
    cl_flex = close_loop(flex, d.K, SENSORS, ACTUATORS)
    g = harmonic_response(cl_flex, OMEGA0)[[cl_flex.output_labels.index(s) for s in SENSORS]]
    p1 = evaluate(d.P.P1, 4j)
    assert np.linalg.norm(g, 2) / np.linalg.norm(p1, 2) == pytest.approx(d.residual, rel=1e-7)


def test_spectrum_split_and_stability_on_known_eigenvalues():
    A = np.diag([1e-9, -1e-9, -0.5, 0.2, -3.0])
    rigid, rest = split_spectrum(A, 2)
    np.testing.assert_allclose(np.sort(rigid.real), [-1e-9, 1e-9])
    np.testing.assert_allclose(np.sort(rest.real), [-3.0, -0.5, 0.2])
    assert max_real_part(A, 2) == pytest.approx(0.2)
    assert not max_real_part(A, 2) < 0
    assert max_real_part(np.diag([1e-9, -1e-9, -0.5, -3.0]), 2) < 0
    assert not max_real_part(np.diag([2e-9, -1e-9, -0.5, -3.0]), 1) < 0  # the +2e-9 counts if not excluded
    assert max_real_part(np.diag([0.0, 0.0]), 2) == -np.inf
    with pytest.raises(ValueError, match="n_rigid"):
        split_spectrum(A, 6)


# --- harmonic response, levels and forces ----------------------------------------------------


def test_harmonic_response_matches_python_control(setting):
    plant = setting[0]
    response = harmonic_response(plant, 2.5)
    reference = ct.frequency_response(plant, [2.5])
    np.testing.assert_allclose(response, reference.complex[:, :, 0], rtol=1e-10)


def test_vibration_levels_are_acceleration_in_g(setting):
    plant, _, d, _ = setting
    cl = close_loop(plant, d.K, SENSORS, ACTUATORS)
    F_z = 0.37
    levels = vibration_levels(cl, OMEGA0, F_z, outputs=["z3", "z0"])
    z = F_z * harmonic_response(cl, OMEGA0)[[3, 0], 0]
    np.testing.assert_allclose(levels, np.abs(z) * OMEGA0**2 * (32.0**2 * 6.0 / 9.80665), rtol=1e-12)
    np.testing.assert_allclose(levels, harmonic_acceleration_in_g(z, OMEGA0), rtol=1e-12)
    everything = vibration_levels(cl, OMEGA0, F_z)
    assert everything.shape == (cl.noutputs,)
    # baseline on the open-loop plant: select the hub-load column by name
    baseline = vibration_levels(plant, OMEGA0, F_z, outputs=["z3"])
    open_loop = F_z * harmonic_response(plant, OMEGA0)[3, 0]
    np.testing.assert_allclose(baseline, harmonic_acceleration_in_g(open_loop, OMEGA0))


def test_isolation_limit_of_the_synthetic_plant(setting):
    """Consistent with the physics: where the forces cancel the mounts, the gearbox moves as a free body.

    On the full plant P1 lies in the range of P2 at omega0 (the load reaches the fuselage only through
    the mounts), so u = -P2^+ P1 w isolates the fuselage; the gearbox heave is then w / (m_GB s^2).
    """
    plant = setting[0]
    G = harmonic_response(plant, OMEGA0)
    P1, P2 = G[1:, [0]], G[1:, 1:]
    u = -np.linalg.lstsq(P2, P1, rcond=None)[0]
    assert np.linalg.norm(P1 + P2 @ u) <= 1e-10 * np.linalg.norm(P1)
    gearbox = G[0, 0] + G[0, 1:] @ u[:, 0]
    np.testing.assert_allclose(gearbox, -1.0 / (2.0 * OMEGA0**2), rtol=1e-9)


def test_control_forces_magnitude_and_phase(setting):
    plant, _, d, _ = setting
    cl = close_loop(plant, d.K, SENSORS, ACTUATORS)
    F_z = 2.0
    magnitude, phase = control_forces(cl, OMEGA0, F_z, ACTUATORS[::-1])
    u = F_z * harmonic_response(cl, OMEGA0)[[cl.output_labels.index(a) for a in ACTUATORS[::-1]], 0]
    np.testing.assert_allclose(magnitude, np.abs(u), rtol=1e-12)
    np.testing.assert_allclose(magnitude * np.cos(np.radians(phase)), u.real, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(magnitude * np.sin(np.radians(phase)), u.imag, rtol=1e-10, atol=1e-14)
    assert np.all(np.abs(phase) <= 180.0)


# --- bad input ---------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "sensors, actuators, disturbance, message",
    [
        (["z1", "z99", "zz"], ACTUATORS, "w", "z99, zz not among"),
        (["z1", "z1", "z7"], ACTUATORS, "w", "repeated: z1"),
        ([], ACTUATORS, "w", "no sensor"),
        (SENSORS, ["u2", "u9"], "w", "u9 not among"),
        (SENSORS, ["u2", "u2"], "w", "repeated: u2"),
        (SENSORS, ACTUATORS, "hub", "hub not among"),
        (SENSORS, ACTUATORS, "u2", "both disturbance and actuator"),
        (["z1", "z4"], ACTUATORS, "w", "expected 2 sensors"),
        (["z4", "z1", "z7"], ACTUATORS, "w", "another order"),
    ],
)
def test_close_loop_rejects_bad_signals(setting, sensors, actuators, disturbance, message):
    plant, _, d, _ = setting
    with pytest.raises(ValueError, match=message):
        close_loop(plant, d.K, sensors, actuators, disturbance)


def test_levels_and_forces_reject_unknown_names(setting):
    plant, _, d, _ = setting
    cl = close_loop(plant, d.K, SENSORS, ACTUATORS)
    with pytest.raises(ValueError, match="z42"):
        vibration_levels(cl, OMEGA0, 1.0, outputs=["z42"])
    with pytest.raises(ValueError, match="hub"):
        vibration_levels(cl, OMEGA0, 1.0, disturbance="hub")
    with pytest.raises(ValueError, match="u7"):
        control_forces(cl, OMEGA0, 1.0, ["u7"])
