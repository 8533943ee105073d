"""Eq. 14 (least squares at j omega0) and Eq. 15 (the second-order elements of Q_bar), and the whole design."""

import control as ct
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from acsr_core.factorization import evaluate, four_block
from acsr_core.rejection import design, eq15_coefficients, q_bar_realization, solve_eq14

OMEGA0 = 4.0


def at(sys, omega):
    return evaluate(sys, 1j * omega)


def random_stable(rng, n, n_in, n_out, feedthrough=0.0):
    A = rng.standard_normal((n, n))
    A -= (np.linalg.eigvals(A).real.max() + 0.2) * np.eye(n)
    D = feedthrough * rng.standard_normal((n_out, n_in))
    return ct.StateSpace(A, rng.standard_normal((n, n_in)), rng.standard_normal((n_out, n)), D)


def eq15_element(a, b, p, c, s):
    """The elements of Eq. 15 evaluated one by one: (c s^2 + a s + b) / (s + p)^2."""
    return (c * s**2 + a * s + b) / (s + p) ** 2


def reduced_plant(seed, n=8, nu=4, ny=5, through_mounts=False):
    """A stable plant like the reduced fuselage: one disturbance w, nu actuators, z = y (C1 = C2)."""
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    A -= (np.linalg.eigvals(A).real.max() + 0.1) * np.eye(n)
    B2 = rng.standard_normal((n, nu))
    # through_mounts: the disturbance enters where the actuators act, B1 = B2 g, so P1 = P2 g
    B1 = B2 @ rng.standard_normal((nu, 1)) if through_mounts else rng.standard_normal((n, 1))
    C = rng.standard_normal((ny, n))
    u, y = [f"u{i}" for i in range(nu)], [f"y{i}" for i in range(ny)]
    return ct.StateSpace(A, np.hstack([B1, B2]), C, 0.0, inputs=["w"] + u, outputs=y), u, y


def closed_loop_Tzw(d, omega):
    """P1 + P2 K (I - P4 K)^-1 P3 at j omega (Eq. 10), from frequency responses."""
    p1, p2, p3, p4, k = (at(S, omega) for S in (d.P.P1, d.P.P2, d.P.P3, d.P.P4, d.K))
    return p1 + p2 @ k @ np.linalg.solve(np.eye(p4.shape[0]) - p4 @ k, p3)


# --- Eq. 14 ----------------------------------------------------------------------------------


@given(st.integers(0, 10_000), st.integers(1, 3), st.integers(0, 2))
def test_eq14_recovers_a_known_exact_solution(seed, nu, extra):
    """T1 = T2 Q* T3 with T2 left- and T3 right-invertible: Q0 = Q*(j omega0), residual 0."""
    rng = np.random.default_rng(seed)
    nz, ny, nw = nu + extra, nu + 1, nu + 1 + extra  # T2 tall (nz >= nu), T3 wide (nw >= ny)
    T2, T3 = random_stable(rng, 3, nu, nz), random_stable(rng, 4, nw, ny)
    Q_star = random_stable(rng, 2, ny, nu, feedthrough=1.0)
    T1 = T2 * Q_star * T3
    Q0, residual = solve_eq14(T1, T2, T3, OMEGA0)
    np.testing.assert_allclose(Q0, at(Q_star, OMEGA0), rtol=1e-9, atol=1e-9 * np.abs(Q0).max())
    assert residual <= 1e-12


@given(st.integers(0, 10_000))
def test_eq14_consistent_but_underdetermined_gives_the_minimum_norm_solution(seed):
    """One disturbance, five sensors: Q* T3 is all Eq. 14 sees; Q0 is exact and of least Frobenius norm."""
    rng = np.random.default_rng(seed)
    T2, T3 = random_stable(rng, 3, 4, 5), random_stable(rng, 4, 1, 5)
    Q_star = random_stable(rng, 2, 5, 4, feedthrough=1.0)
    T1 = T2 * Q_star * T3
    Q0, residual = solve_eq14(T1, T2, T3, OMEGA0)
    assert residual <= 1e-12
    assert np.linalg.norm(Q0) <= np.linalg.norm(at(Q_star, OMEGA0)) * (1 + 1e-12)
    # the minimum-norm solution lies in the row space of T3^H: Q0 = v T3^H
    t3 = at(T3, OMEGA0)
    assert np.linalg.matrix_rank(np.hstack([Q0.T, t3.conj()]), tol=1e-9 * np.abs(Q0).max()) == 1


def test_eq14_inconsistent_gives_the_least_squares_solution():
    rng = np.random.default_rng(3)
    T1, T2, T3 = random_stable(rng, 3, 1, 5), random_stable(rng, 3, 4, 5), random_stable(rng, 3, 1, 5)
    Q0, residual = solve_eq14(T1, T2, T3, OMEGA0)
    t1, t2, t3 = (at(T, OMEGA0) for T in (T1, T2, T3))
    error = t1 - t2 @ Q0 @ t3
    assert 1e-3 < residual < 1
    assert residual == pytest.approx(np.linalg.norm(error, 2) / np.linalg.norm(t1, 2), rel=1e-12)
    assert np.abs(t2.conj().T @ error).max() <= 1e-12 * np.abs(t1).max()  # normal equations: error orthogonal to T2
    for _ in range(20):  # no perturbation does better
        dQ = 1e-3 * (rng.standard_normal(Q0.shape) + 1j * rng.standard_normal(Q0.shape))
        assert np.linalg.norm(t1 - t2 @ (Q0 + dQ) @ t3) >= np.linalg.norm(error)


@pytest.mark.parametrize("omega0", [0.0, -4.0, np.inf, np.nan, "4"])
def test_eq14_rejects_bad_frequencies(omega0):
    rng = np.random.default_rng(0)
    T = random_stable(rng, 2, 1, 1)
    with pytest.raises(ValueError, match="omega0"):
        solve_eq14(T, T, T, omega0)


# --- Eq. 15 ----------------------------------------------------------------------------------


@given(st.integers(0, 10_000), st.floats(0.1, 10.0), st.floats(0.2, 5.0), st.sampled_from([1.0, 0.0, -2.5]))
def test_eq15_passes_through_q0_and_its_conjugate(seed, omega0, p, c):
    rng = np.random.default_rng(seed)
    Q0 = rng.standard_normal((4, 5)) + 1j * rng.standard_normal((4, 5))
    a, b = eq15_coefficients(Q0, omega0, p, c)
    assert a.dtype == b.dtype == float and a.shape == b.shape == (4, 5)
    s = 1j * omega0
    np.testing.assert_allclose(eq15_element(a, b, p, c, s), Q0, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(eq15_element(a, b, p, c, -s), Q0.conj(), rtol=1e-10, atol=1e-12)


def test_eq15_pair_is_the_solution_of_the_two_real_equations():
    """(a, b) by the 2 x 2 real linear system of Re and Im of (s^2 + a s + b) = q (s + 1)^2 at s = j omega0."""
    q, omega0 = 0.3 - 1.7j, 4.0
    s = 1j * omega0
    rhs = q * (s + 1) ** 2 - s**2
    system = np.array([[s.real, 1.0], [s.imag, 0.0]])  # a s + b: real part a*0 + b, imaginary part a*omega0
    a_ref, b_ref = np.linalg.solve(system, [rhs.real, rhs.imag])
    a, b = eq15_coefficients(np.array([[q]]), omega0)
    assert (a[0, 0], b[0, 0]) == pytest.approx((a_ref, b_ref), rel=1e-14)


def test_eq15_elementwise_leading_coefficient():
    Q0 = np.array([[1 + 1j, 2.0], [0.5j, -1.0]])
    c = np.array([[1.0, 0.0], [2.0, -1.0]])
    a, b = eq15_coefficients(Q0, 3.0, 2.0, c)
    np.testing.assert_allclose(eq15_element(a, b, 2.0, c, 3j), Q0, rtol=1e-12)


@given(st.integers(0, 10_000), st.integers(1, 5), st.integers(1, 5), st.floats(0.2, 5.0), st.sampled_from([1.0, 0.0]))
def test_q_bar_realisation_is_eq15_and_minimal(seed, nu, ny, p, c):
    rng = np.random.default_rng(seed)
    a, b = rng.standard_normal((nu, ny)), rng.standard_normal((nu, ny))
    Q = q_bar_realization(a, b, p, c)
    assert (Q.noutputs, Q.ninputs) == (nu, ny)
    assert Q.nstates == 2 * min(nu, ny)  # generic numerators: the common denominator is minimal
    assert ct.minreal(Q, verbose=False).nstates == Q.nstates
    assert np.linalg.matrix_rank(ct.ctrb(Q.A, Q.B)) == np.linalg.matrix_rank(ct.obsv(Q.A, Q.C)) == Q.nstates
    np.testing.assert_allclose(np.linalg.eigvals(Q.A), -p, atol=1e-6 * p)
    for omega in (0.0, 0.3, 4.0, 50.0):
        s = 1j * omega
        np.testing.assert_allclose(at(Q, omega), eq15_element(a, b, p, c, s), rtol=1e-9, atol=1e-11)


def test_q_bar_realisation_of_a_rank_one_numerator_has_lower_order():
    """All elements equal: Q = q(s) ones(3, 4), McMillan degree 2, not 6."""
    a, b = np.full((3, 4), 0.7), np.full((3, 4), -2.0)
    Q = q_bar_realization(a, b)
    assert Q.nstates == 2 == ct.minreal(Q, verbose=False).nstates
    for omega in (0.0, 4.0):
        np.testing.assert_allclose(at(Q, omega), eq15_element(a, b, 1.0, 1.0, 1j * omega), rtol=1e-10)


def test_q_bar_realisation_of_a_constant_has_no_state():
    """a = 2 p c, b = p^2 c: every element is c (s + p)^2 / (s + p)^2 = c."""
    Q = q_bar_realization(np.full((2, 3), 2.0), np.full((2, 3), 1.0), p=1.0, c=1.0)
    assert Q.nstates == 0
    np.testing.assert_array_equal(Q.D, np.ones((2, 3)))


def test_q_bar_realisation_signals():
    Q = q_bar_realization(np.ones((2, 3)), np.zeros((2, 3)), inputs=["y0", "y1", "y2"], outputs=["u0", "u1"])
    assert Q.input_labels == ["y0", "y1", "y2"] and Q.output_labels == ["u0", "u1"]


@pytest.mark.parametrize("p", [0.0, -1.0, np.nan, np.inf])
def test_unstable_q_bar_is_rejected(p):
    with pytest.raises(ValueError, match="p > 0"):
        q_bar_realization(np.ones((1, 1)), np.ones((1, 1)), p=p)
    with pytest.raises(ValueError, match="p > 0"):
        eq15_coefficients(np.ones((1, 1)), 4.0, p=p)
    sys, u, y = reduced_plant(0)
    with pytest.raises(ValueError, match="p > 0"):
        design(sys, "w", u, y, y, OMEGA0, p=p)


def test_q_bar_realisation_rejects_complex_or_mismatched_coefficients():
    with pytest.raises(ValueError, match="real"):
        q_bar_realization(np.ones((2, 2)) * 1j, np.ones((2, 2)))
    with pytest.raises(ValueError, match="same shape"):
        q_bar_realization(np.ones((2, 2)), np.ones((2, 3)))


# --- the design (Eqs. 5-15 together) ---------------------------------------------------------


@given(st.integers(0, 10_000))
def test_design_rejects_the_disturbance_where_eq14_is_consistent(seed):
    """Disturbance entering through the actuators (P1 = P2 g): T_zw(+-j omega0) = 0 on the design model."""
    sys, u, y = reduced_plant(seed, through_mounts=True)
    d = design(sys, "w", u, y, y, OMEGA0)
    assert d.residual <= 1e-10
    p1 = np.linalg.norm(at(d.P.P1, OMEGA0), 2)
    for omega in (OMEGA0, -OMEGA0):
        assert np.linalg.norm(closed_loop_Tzw(d, omega), 2) <= 1e-9 * p1
    # ... and not at other frequencies
    assert np.linalg.norm(closed_loop_Tzw(d, 2.0), 2) > 1e-3 * np.linalg.norm(at(d.P.P1, 2.0), 2)


@given(st.integers(0, 10_000))
def test_design_residual_is_the_closed_loop_residual(seed):
    """Inconsistent Eq. 14 (generic B1): ||T_zw(j omega0)|| / ||P1(j omega0)|| equals the Eq. 14 residual."""
    sys, u, y = reduced_plant(seed)
    d = design(sys, "w", u, y, y, OMEGA0)
    achieved = np.linalg.norm(closed_loop_Tzw(d, OMEGA0), 2) / np.linalg.norm(at(d.P.P1, OMEGA0), 2)
    assert d.residual == pytest.approx(achieved, rel=1e-8)
    assert d.rejection == pytest.approx(achieved, rel=1e-8)
    np.testing.assert_allclose(at(d.Q_bar, OMEGA0), d.Q0, rtol=1e-9, atol=1e-12)


def test_design_with_lq_gains_rejects_as_well():
    """Another factorisation (nonzero F, H) gives another Q_bar but the same zero of T_zw at omega0."""
    sys, u, y = reduced_plant(4, through_mounts=True)
    A, B2, C = sys.A, sys.B[:, 1:], sys.C
    F = -ct.lqr(A, B2, np.eye(8), np.eye(4))[0]
    H = -ct.lqr(A.T, C.T, np.eye(8), np.eye(5))[0].T
    d = design(sys, "w", u, y, y, OMEGA0, F=F, H=H)
    default = design(sys, "w", u, y, y, OMEGA0)
    assert d.residual <= 1e-10 and d.rejection <= 1e-10
    assert np.linalg.norm(closed_loop_Tzw(d, OMEGA0)) <= 1e-9 * np.linalg.norm(at(d.P.P1, OMEGA0))
    assert np.abs(d.Q0 - default.Q0).max() > 1e-3


@given(st.integers(0, 10_000))
def test_least_squares_closed_loop_does_not_depend_on_the_factorisation(seed):
    """Inconsistent Eq. 14: other F, H give another T1 (another Eq. 14 residual) but the same T_zw(j omega0)."""
    sys, u, y = reduced_plant(seed)
    A, B2, C = sys.A, sys.B[:, 1:], sys.C
    F = -ct.lqr(A, B2, np.eye(8), np.eye(4))[0]
    H = -ct.lqr(A.T, C.T, np.eye(8), np.eye(5))[0].T
    lq, default = design(sys, "w", u, y, y, OMEGA0, F=F, H=H), design(sys, "w", u, y, y, OMEGA0)
    np.testing.assert_allclose(lq.Tzw0, default.Tzw0, rtol=1e-8, atol=1e-12 * np.abs(default.Tzw0).max())
    np.testing.assert_allclose(closed_loop_Tzw(lq, OMEGA0), lq.Tzw0, rtol=1e-8)
    assert lq.rejection == pytest.approx(default.rejection, rel=1e-8)
    assert default.rejection == pytest.approx(default.residual, rel=1e-12)  # F = H = 0: T1 = P1


def test_design_is_internally_stable_with_the_expected_orders():
    sys, u, y = reduced_plant(5, n=10)
    d = design(sys, "w", u, y, y, OMEGA0, p=2.0, c=0.5)
    assert d.Q_bar.nstates == 6  # one disturbance: the Hankel matrix of Eq. 15 has rank 6 < 2 min(4, 5)
    assert d.K.nstates == 10 + d.Q_bar.nstates
    assert d.K.input_labels == y and d.K.output_labels == u
    np.testing.assert_allclose(d.Q_bar.D, 0.5)
    np.testing.assert_allclose(eq15_element(d.a, d.b, 2.0, 0.5, 4j), d.Q0, rtol=1e-10)
    loop = ct.feedback(d.P.P4, d.K, sign=1)
    assert np.linalg.eigvals(loop.A).real.max() < 0


def test_design_rejects_omega0_at_a_plant_pole():
    """A mode at +-4j (exactly, and to 1e-12) must be refused, even with stabilising F, H."""
    for damping in (0.0, 1e-12):
        A = np.zeros((4, 4))
        A[:2, :2] = [[-damping, 4.0], [-4.0, -damping]]
        A[2:, 2:] = -np.eye(2)
        rng = np.random.default_rng(0)
        B, C = rng.standard_normal((4, 3)), rng.standard_normal((2, 4))
        sys = ct.StateSpace(A, B, C, 0, inputs=["w", "u0", "u1"], outputs=["y0", "y1"])
        P4 = four_block(sys, "w", ["u0", "u1"], ["y0", "y1"], ["y0", "y1"]).P4
        F = -ct.lqr(A, P4.B, np.eye(4), np.eye(2))[0]
        H = -ct.lqr(A.T, P4.C.T, np.eye(4), np.eye(2))[0].T
        with pytest.raises(ValueError, match="pole"):
            design(sys, "w", ["u0", "u1"], ["y0", "y1"], ["y0", "y1"], 4.0, F=F, H=H)
    design(sys, "w", ["u0", "u1"], ["y0", "y1"], ["y0", "y1"], 3.0, F=F, H=H)  # elsewhere it is fine


@pytest.mark.parametrize("omega0", [0.0, -4.0, np.inf, np.nan])
def test_design_rejects_bad_frequencies(omega0):
    sys, u, y = reduced_plant(0)
    with pytest.raises(ValueError, match="omega0"):
        design(sys, "w", u, y, y, omega0)


def test_eq14_ignores_round_off_singular_values():
    # T2 of rank 2 plus a round-off direction: the minimum-norm solution must not invert the 1e-14
    rng = np.random.default_rng(7)
    U, _ = np.linalg.qr(rng.normal(size=(4, 4)))
    V, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    t2 = U[:, :3] @ np.diag([1.0, 0.5, 1e-14]) @ V.T
    t1 = rng.normal(size=(4, 1))
    T1, T2, T3 = (ct.ss([], [], [], m) for m in (t1, t2, np.ones((4, 1))))
    Q0, residual = solve_eq14(T1, T2, T3, 4.0)
    assert np.linalg.norm(Q0) < 10.0
    # same residual as the rank-2 least-squares problem
    best = t1 - U[:, :2] @ (U[:, :2].T @ t1)
    assert residual == pytest.approx(np.linalg.norm(best) / np.linalg.norm(t1), rel=1e-9)
