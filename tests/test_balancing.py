"""Tests of acsr_core.balancing: Hankel singular values, balanced realization (Eq. 3), truncation (Eq. 4).

Reference data no one here wrote: the SLICOT model-reduction benchmarks in
tests/data/slicot with their stored Hankel singular values, slycot's AB09AD and
python-control's balred. Properties over random stable systems: similarity
invariance, balanced Gramians, the Enns/Glover error bounds.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import control
import numpy as np
import pytest
import scipy.io
import scipy.linalg as sla
import scipy.sparse
import slycot
from hypothesis import assume, given
from hypothesis import strategies as st

from acsr_core.balancing import (
    DISTINCT_RTOL,
    balanced_realization,
    balanced_truncation,
    gramian_factors,
    hankel_singular_values,
    hinf_error,
    truncation_error_bound,
)

SLICOT = Path(__file__).parent / "data" / "slicot"
EPS = np.finfo(float).eps


# ----------------------------------------------------------------------------- helpers


def frequency_response(sys, w):
    """G(j w) for each w, shape (len(w), p, m), by direct solves."""
    A, B, C, D = (np.asarray(M, dtype=float) for M in (sys.A, sys.B, sys.C, sys.D))
    eye = np.eye(A.shape[0])
    return np.array([C @ np.linalg.solve(1j * wk * eye - A, B) + D for wk in w])


def relative_response_gap(G, G_ref):
    """max over frequency of ||G - G_ref||_2 / ||G_ref||_2 (spectral norms per frequency)."""
    gap = np.linalg.norm(G - G_ref, ord=2, axis=(1, 2))
    return float(np.max(gap / np.linalg.norm(G_ref, ord=2, axis=(1, 2))))


def random_stable_system(seed, n, m, p, lightly_damped=False):
    """A stable, minimal (generically) and moderately conditioned random system.

    Modal form: real poles in [-10, -0.1] and complex pairs with natural
    frequency in [0.1, 10] and damping ratio in [0.002, 0.7] (in [0.002, 0.007]
    if lightly_damped), then a similarity with condition number <= e^2, so the
    system is not in any special basis.
    """
    rng = np.random.default_rng(seed)
    blocks = []
    size = 0
    while size < n:
        if n - size >= 2 and rng.random() < 0.6:
            omega = 10 ** rng.uniform(-1, 1)
            zeta = rng.uniform(0.002, 0.007) if lightly_damped else 10 ** rng.uniform(np.log10(0.002), np.log10(0.7))
            blocks.append(np.array([[0.0, 1.0], [-(omega**2), -2 * zeta * omega]]))
            size += 2
        else:
            blocks.append(np.array([[-(10 ** rng.uniform(-1, 1))]]))
            size += 1
    A = sla.block_diag(*blocks)
    T = well_conditioned(rng, n)
    T_inv = np.linalg.inv(T)
    D = rng.standard_normal((p, m))
    return control.ss(T @ A @ T_inv, T @ rng.standard_normal((n, m)), rng.standard_normal((p, n)) @ T_inv, D)


def well_conditioned(rng, n):
    """Q1 diag(e^u) Q2 with u in [-1, 1]: condition number <= e^2."""
    Q1 = np.linalg.qr(rng.standard_normal((n, n)))[0]
    Q2 = np.linalg.qr(rng.standard_normal((n, n)))[0]
    return Q1 @ np.diag(np.exp(rng.uniform(-1, 1, n))) @ Q2


def assert_right_inverse(T, Tinv, hsv):
    """T Tinv = I to the accuracy of the square-root method.

    Entry (i, j) of T Tinv - I is an entry of the SVD residual, about
    n eps sigma_1, divided by sqrt(sigma_i sigma_j): small values make the
    balancing transformation ill-conditioned, so the check is scaled.
    """
    k = T.shape[0]
    root = np.sqrt(hsv[:k])
    scaled = root[:, None] * (T @ Tinv - np.eye(k)) * root[None, :]
    assert np.abs(scaled).max() <= 100 * hsv.size * EPS * hsv[0]


def spread_grid(sys, points=600):
    """Log grid from a decade below the slowest to a decade above the fastest pole, plus the resonances."""
    poles = np.linalg.eigvals(sys.A)
    mags = np.abs(poles)
    grid = np.logspace(np.log10(mags.min()) - 1, np.log10(mags.max()) + 1, points)
    return np.sort(np.concatenate([grid, np.abs(poles.imag[poles.imag > 0])]))


systems = st.builds(
    random_stable_system,
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(1, 30),
    m=st.integers(1, 5),
    p=st.integers(1, 5),
    lightly_damped=st.booleans(),
)


@lru_cache(maxsize=None)
def benchmark(name):
    """A SLICOT benchmark as (StateSpace, stored hsv); every matrix made a dense float64 array."""
    data = scipy.io.loadmat(SLICOT / f"{name}.mat")

    def dense(x):
        return np.asarray(x.toarray() if scipy.sparse.issparse(x) else x, dtype=np.float64)

    A, B, C = dense(data["A"]), dense(data["B"]), dense(data["C"])
    sys = control.ss(A, B, C, np.zeros((C.shape[0], B.shape[1])))
    return sys, dense(data["hsv"]).ravel()


@lru_cache(maxsize=None)
def slycot_hsv(name):
    """Hankel singular values and minimal order from slycot AB09AD (square-root B&T, no scaling)."""
    sys, _ = benchmark(name)
    nr, *_, hsv = slycot.ab09ad("C", "B", "N", sys.nstates, sys.ninputs, sys.noutputs, sys.A, sys.B, sys.C, tol=0.0)
    return hsv, nr


@lru_cache(maxsize=None)
def our_hsv(name):
    return hankel_singular_values(benchmark(name)[0])


def band_errors(values, reference):
    """Max relative difference for reference values >= 1e-8 sigma_1, and for those in [1e-12, 1e-8) sigma_1."""
    rel = np.abs(values - reference) / reference
    upper = reference >= 1e-8 * reference[0]
    lower = ~upper & (reference >= 1e-12 * reference[0])
    return rel[upper].max(), (rel[lower].max() if lower.any() else 0.0)


BENCHMARKS = ["building", "CDplayer", "iss", "beam"]
# Orders at a clear gap sigma_r / sigma_{r+1} > 1.09, so the truncated model is well determined.
TRUNCATION_ORDERS = {"building": 10, "CDplayer": 20, "iss": 30, "beam": 20}


# ----------------------------------------------------------------------------- SLICOT benchmarks


@pytest.mark.parametrize("name", BENCHMARKS)
def test_benchmark_values_match_stored_hsv(name):
    """<= 1e-8 relative for values >= 1e-8 sigma_1, <= 1e-6 down to 1e-12 sigma_1 (the issue's tolerances)."""
    _, stored = benchmark(name)
    upper, lower = band_errors(our_hsv(name), stored)
    assert upper <= 1e-8
    assert lower <= 1e-6


@pytest.mark.parametrize("name", BENCHMARKS)
def test_benchmark_values_match_slycot(name):
    """Same bands against slycot AB09AD (an independent implementation of the square-root method)."""
    hsv, _ = slycot_hsv(name)
    upper, lower = band_errors(our_hsv(name), hsv)
    assert upper <= 1e-8
    assert lower <= 1e-6


@pytest.mark.parametrize("name", BENCHMARKS)
def test_benchmark_truncation_matches_balred(name):
    sys, _ = benchmark(name)
    r = TRUNCATION_ORDERS[name]
    ours, info = balanced_truncation(sys, r)
    reference = control.balred(sys, r, method="truncate")
    w = spread_grid(sys, points=300)
    assert ours.nstates == r
    assert relative_response_gap(frequency_response(ours, w), frequency_response(reference, w)) <= 1e-8
    assert info.bound == pytest.approx(truncation_error_bound(info.hsv, r))


def test_cd_player_is_not_minimal_and_handled():
    """slycot finds 118 of 120 states; so do we, and the realization keeps the minimal part."""
    sys, _ = benchmark("CDplayer")
    _, nr = slycot_hsv("CDplayer")
    assert nr == 118
    balanced, T, Tinv, hsv = balanced_realization(sys)
    assert balanced.nstates == 118
    assert T.shape == (118, 120) and Tinv.shape == (120, 118)
    assert hsv.size == 120
    assert_right_inverse(T, Tinv, hsv)
    with pytest.raises(ValueError, match=r"r = 119 exceeds the numerical rank 118"):
        balanced_truncation(sys, 119)
    _, info = balanced_truncation(sys, 118)
    assert info.rank == 118 and info.lower_bound == 0.0 and info.bound == 0.0


# ----------------------------------------------------------------------------- properties


@given(systems, st.data())
def test_values_invariant_under_similarity(sys, data):
    rng = np.random.default_rng(data.draw(st.integers(0, 2**32 - 1)))
    T = well_conditioned(rng, sys.nstates)
    T_inv = np.linalg.inv(T)
    moved = control.ss(T @ sys.A @ T_inv, T @ sys.B, sys.C @ T_inv, sys.D)
    hsv, hsv_moved = hankel_singular_values(sys), hankel_singular_values(moved)
    assert np.all(np.diff(hsv) <= 0)
    # Backward error of the square-root method: absolute, about cond * n * eps * sigma_1.
    np.testing.assert_allclose(hsv_moved, hsv, rtol=1e-9, atol=1e3 * sys.nstates * EPS * hsv[0])


@given(systems)
def test_balanced_gramians_are_equal_and_diagonal(sys):
    balanced, T, Tinv, hsv = balanced_realization(sys)
    k = balanced.nstates
    Sigma = np.diag(hsv[:k])
    A, B, C = balanced.A, balanced.B, balanced.C
    # The definitions: A Sigma + Sigma A^T + B B^T = 0 and A^T Sigma + Sigma A + C^T C = 0.
    scale_c = np.linalg.norm(A) * hsv[0] + np.linalg.norm(B) ** 2
    scale_o = np.linalg.norm(A) * hsv[0] + np.linalg.norm(C) ** 2
    assert np.linalg.norm(A @ Sigma + Sigma @ A.T + B @ B.T) <= 1e-9 * scale_c
    assert np.linalg.norm(A.T @ Sigma + Sigma @ A + C.T @ C) <= 1e-9 * scale_o
    # And independently: Bartels-Stewart Gramians of the balanced model.
    P = sla.solve_continuous_lyapunov(A, -B @ B.T)
    Q = sla.solve_continuous_lyapunov(A.T, -C.T @ C)
    np.testing.assert_allclose(P, Sigma, atol=1e-7 * hsv[0])
    np.testing.assert_allclose(Q, Sigma, atol=1e-7 * hsv[0])
    assert_right_inverse(T, Tinv, hsv)


@given(systems, st.data())
def test_error_between_lower_and_a_priori_bound(sys, data):
    """sigma_{r+1} <= ||G - G_r||_inf <= 2 * (sum of the discarded distinct values).

    Both bounds hold for the exact truncation. The computed error carries
    round-off: perturbing A by eps ||A|| changes the response near the
    least-damped pole by a relative n eps ||A|| / min |Re lambda|, large for
    lightly damped models; this matters only where sigma_{r+1} is itself that
    small. (Over 3000 random cases the largest excess was 0.14 of that floor;
    the test allows ten times the floor.)
    """
    hsv = hankel_singular_values(sys)
    rank = int(np.count_nonzero(hsv > hsv.size * EPS * hsv[0]))
    assume(rank >= 2)
    r = data.draw(st.integers(1, rank - 1))
    assume(hsv[r - 1] - hsv[r] > DISTINCT_RTOL * hsv[r - 1])  # r must not split a repeated value
    reduced, info = balanced_truncation(sys, r)
    error = info.hinf_error()
    assert reduced.nstates == r
    assert info.lower_bound == pytest.approx(hsv[r], rel=1e-12)
    slowest_decay = np.abs(np.linalg.eigvals(sys.A).real).min()
    round_off = 10 * sys.nstates * EPS * hsv[0] * np.linalg.norm(sys.A) / slowest_decay
    assert error >= info.lower_bound * (1 - 1e-7) - round_off
    assert error <= info.bound * (1 + 1e-7) + round_off


@given(systems)
def test_truncation_to_full_order_reproduces_the_transfer_function(sys):
    rank = balanced_truncation(sys, 1)[1].rank
    assume(rank == sys.nstates)
    reduced, info = balanced_truncation(sys, sys.nstates)
    w = spread_grid(sys, points=200)
    assert relative_response_gap(frequency_response(reduced, w), frequency_response(sys, w)) <= 1e-8
    assert info.bound == 0.0
    np.testing.assert_array_equal(reduced.D, sys.D)


@given(systems)
def test_gramian_factors_solve_the_lyapunov_equations(sys):
    Lc, Lo = gramian_factors(sys)
    A, B, C = sys.A, sys.B, sys.C
    assert np.array_equal(Lc, np.triu(Lc)) and np.array_equal(Lo, np.tril(Lo))
    P, Q = Lc @ Lc.T, Lo @ Lo.T
    size_c = 2 * np.linalg.norm(A) * np.linalg.norm(P) + np.linalg.norm(B) ** 2
    size_o = 2 * np.linalg.norm(A) * np.linalg.norm(Q) + np.linalg.norm(C) ** 2
    assert np.linalg.norm(A @ P + P @ A.T + B @ B.T) <= 1e-10 * size_c
    assert np.linalg.norm(A.T @ Q + Q @ A + C.T @ C) <= 1e-10 * size_o


# ----------------------------------------------------------------------------- single cases


def test_values_of_a_first_order_system():
    """G = b c / (s + a): P = b^2 / 2a, Q = c^2 / 2a, sigma = |b c| / 2a."""
    sys = control.ss([[-3.0]], [[2.0]], [[5.0]], [[0.0]])
    np.testing.assert_allclose(hankel_singular_values(sys), [10.0 / 6.0], rtol=1e-14)


def test_small_values_are_kept_where_eig_of_PQ_loses_them():
    """The lightly damped benchmark (ISS): python-control's hsvd (eig of P Q) against the stored values."""
    sys, stored = benchmark("iss")
    keep = stored >= 1e-12 * stored[0]
    ours = np.abs(our_hsv("iss") - stored)[keep] / stored[keep]
    theirs = np.abs(np.sort(control.hsvd(sys))[::-1] - stored)[keep] / stored[keep]
    assert ours.max() <= 1e-6 < theirs.max()


def test_more_inputs_than_states():
    sys = control.ss([[-1.0, 2.0], [0.0, -3.0]], np.arange(10.0).reshape(2, 5), np.ones((3, 2)), np.zeros((3, 5)))
    Lc, Lo = gramian_factors(sys)
    P = sla.solve_continuous_lyapunov(sys.A, -sys.B @ sys.B.T)
    np.testing.assert_allclose(Lc @ Lc.T, P, rtol=1e-12)
    assert hankel_singular_values(sys).shape == (2,)


def test_names_and_D_are_kept():
    sys = random_stable_system(1, 8, 3, 2)
    sys = control.ss(sys.A, sys.B, sys.C, sys.D, inputs=["w1", "u1", "u2"], outputs=["y1", "y2"])
    reduced, _ = balanced_truncation(sys, 4)
    balanced, *_ = balanced_realization(sys)
    for out in (reduced, balanced):
        assert out.input_labels == ["w1", "u1", "u2"]
        assert out.output_labels == ["y1", "y2"]
        np.testing.assert_array_equal(out.D, sys.D)


def test_transformation_follows_eq_3():
    """x_b = T x_1: A_b = T A T^-1, B_b = T B, C_b = C T^-1, and T^-1 is the inverse for a minimal system."""
    sys = random_stable_system(2, 10, 2, 2)
    balanced, T, Tinv, hsv = balanced_realization(sys)
    np.testing.assert_allclose(Tinv, np.linalg.inv(T), rtol=1e-9, atol=1e-12 * np.abs(Tinv).max())
    np.testing.assert_allclose(balanced.A, T @ sys.A @ Tinv, atol=1e-12 * np.abs(balanced.A).max())
    np.testing.assert_allclose(balanced.B, T @ sys.B, atol=1e-12 * np.abs(balanced.B).max())
    np.testing.assert_allclose(balanced.C, sys.C @ Tinv, atol=1e-12 * np.abs(balanced.C).max())
    reduced, info = balanced_truncation(sys, 4)
    np.testing.assert_allclose(info.T, T[:4], rtol=1e-10, atol=1e-12 * np.abs(T).max())
    np.testing.assert_allclose(info.Tinv, Tinv[:, :4], rtol=1e-10, atol=1e-12 * np.abs(Tinv).max())


def test_non_minimal_system_keeps_its_minimal_part():
    """A duplicated state (an uncontrollable direction): n = 7, numerical rank 6."""
    base = random_stable_system(3, 6, 2, 2)
    A = sla.block_diag(base.A, [[-2.0]])
    B = np.vstack([base.B, np.zeros((1, 2))])
    C = np.hstack([base.C, np.ones((2, 1))])
    sys = control.ss(A, B, C, base.D)
    balanced, T, Tinv, hsv = balanced_realization(sys)
    assert hsv.size == 7 and hsv[-1] <= 7 * EPS * hsv[0]
    assert balanced.nstates == 6 and T.shape == (6, 7)
    w = spread_grid(sys, 100)
    assert relative_response_gap(frequency_response(balanced, w), frequency_response(sys, w)) <= 1e-9
    with pytest.raises(ValueError, match=r"r = 7 exceeds the numerical rank 6"):
        balanced_truncation(sys, 7)


def test_repeated_values_count_once_in_the_bound():
    """G = diag(g, g): every value is double; truncating g's second state is bounded by 2 sigma_3, not 4."""
    g = control.ss([[0.0, 1.0], [-4.0, -0.4]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])
    A = sla.block_diag(g.A, g.A)
    sys = control.ss(A, sla.block_diag(g.B, g.B), sla.block_diag(g.C, g.C), np.zeros((2, 2)))
    hsv = hankel_singular_values(sys)
    np.testing.assert_allclose(hsv[0], hsv[1], rtol=DISTINCT_RTOL)
    reduced, info = balanced_truncation(sys, 2)
    assert info.bound == pytest.approx(2 * hsv[2], rel=1e-12)
    assert info.lower_bound <= info.hinf_error() * (1 + 1e-9) <= info.bound * (1 + 2e-9)
    with pytest.raises(ValueError, match=r"r = 1 splits a repeated Hankel singular value"):
        balanced_truncation(sys, 1)


def test_bound_counts_values_below_round_off_as_zero():
    assert truncation_error_bound([1.0, 0.5, 1e-17, 0.0], 2) == 0.0
    assert truncation_error_bound([1.0, 0.5, 0.25], 1) == pytest.approx(1.5)
    assert truncation_error_bound([1.0, 0.5, 0.5 * (1 - DISTINCT_RTOL / 2), 0.25], 1) == pytest.approx(1.5)


@pytest.mark.parametrize("zeta", [0.002, 0.007])
def test_hinf_error_finds_lightly_damped_peaks_exactly(zeta):
    """Two decoupled modes g_i = 1/(s^2 + 2 zeta w_i s + w_i^2): ||G||_inf = max_i 1/(2 zeta sqrt(1-zeta^2) w_i^2)."""
    omegas = [0.66, 2.3]
    A = sla.block_diag(*[np.array([[0.0, 1.0], [-(w**2), -2 * zeta * w]]) for w in omegas])
    B = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
    C = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]])
    G = control.ss(A, B, C, np.zeros((2, 2)))
    nothing = control.ss([[-1.0]], np.zeros((1, 2)), np.zeros((2, 1)), np.zeros((2, 2)))
    exact = max(1 / (2 * zeta * np.sqrt(1 - zeta**2) * w**2) for w in omegas)
    assert hinf_error(G, nothing) == pytest.approx(exact, rel=1e-9)


def test_reduced_model_keeps_lightly_damped_dominant_modes():
    sys = random_stable_system(4, 30, 5, 5, lightly_damped=True)
    reduced, info = balanced_truncation(sys, 12)
    error = info.hinf_error()
    assert info.lower_bound * (1 - 1e-7) <= error <= info.bound * (1 + 1e-7)
    assert np.all(np.linalg.eigvals(reduced.A).real < 0)


# ----------------------------------------------------------------------------- bad input


STABLE = control.ss([[-1.0, 0.0], [0.0, -2.0]], [[1.0], [1.0]], [[1.0, 1.0]], [[0.0]])
DISCRETE = control.ss([[0.5]], [[1.0]], [[1.0]], [[0.0]], 0.1)
UNSTABLE = control.ss([[0.1, 0.0], [0.0, -1.0]], [[1.0], [1.0]], [[1.0, 1.0]], [[0.0]])
# A rigid-body mode: a double integrator (defective zero), with round-off in A.
RIGID = control.ss([[1e-17, 1.0], [-1e-16, -1e-17]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]])

ONE_SYSTEM = [hankel_singular_values, gramian_factors, balanced_realization, lambda s: balanced_truncation(s, 1)]


@pytest.mark.parametrize("function", ONE_SYSTEM + [lambda s: hinf_error(s, STABLE), lambda s: hinf_error(STABLE, s)])
def test_rejects_what_is_not_a_state_space(function):
    for bad in (np.eye(2), control.tf([1], [1, 1]), None):
        with pytest.raises(TypeError, match="expected a control.StateSpace"):
            function(bad)


@pytest.mark.parametrize("function", ONE_SYSTEM + [lambda s: hinf_error(s, STABLE)])
def test_rejects_discrete_time(function):
    with pytest.raises(ValueError, match="continuous-time"):
        function(DISCRETE)


@pytest.mark.parametrize("function", ONE_SYSTEM + [lambda s: hinf_error(s, STABLE)])
def test_rejects_non_finite_matrices(function):
    bad = control.ss([[-1.0, 0.0], [0.0, -2.0]], [[1.0], [np.nan]], [[1.0, 1.0]], [[0.0]])
    with pytest.raises(ValueError, match="non-finite"):
        function(bad)


@pytest.mark.parametrize("function", ONE_SYSTEM)
@pytest.mark.parametrize("plant", [UNSTABLE, RIGID], ids=["unstable", "rigid-body mode"])
def test_rejects_unstable_and_marginal_systems(function, plant):
    with pytest.raises(ValueError, match=r"not asymptotically stable.*decouple the rigid-body"):
        function(plant)


def test_hinf_error_rejects_unstable_or_mismatched_models():
    with pytest.raises(ValueError, match="not asymptotically stable"):
        hinf_error(STABLE, UNSTABLE)
    two_inputs = control.ss([[-1.0]], [[1.0, 1.0]], [[1.0]], [[0.0, 0.0]])
    with pytest.raises(ValueError, match="different input/output dimensions"):
        hinf_error(STABLE, two_inputs)


@pytest.mark.parametrize("r", [0, -1, 3])
def test_rejects_orders_outside_one_to_n(r):
    with pytest.raises(ValueError, match=rf"order r = {r} is outside 1 \.\. n = 2"):
        balanced_truncation(STABLE, r)


@pytest.mark.parametrize("r", [1.5, "1", True, None])
def test_rejects_non_integer_orders(r):
    with pytest.raises(TypeError, match="order r must be an integer"):
        balanced_truncation(STABLE, r)


def test_accepts_numpy_integer_orders():
    assert balanced_truncation(STABLE, np.int64(1))[0].nstates == 1


def test_rejects_a_zero_transfer_function():
    zero = control.ss([[-1.0]], [[0.0]], [[1.0]], [[2.0]])
    with pytest.raises(ValueError, match="all Hankel singular values are zero"):
        balanced_realization(zero)
    with pytest.raises(ValueError, match="exceeds the numerical rank 0"):
        balanced_truncation(zero, 1)


@pytest.mark.parametrize(
    "hsv, r, message",
    [
        ([], 1, "non-empty"),
        ([1.0, -0.1], 1, "non-negative"),
        ([1.0, np.inf], 1, "finite"),
        ([[1.0, 0.5]], 1, "vector"),
        ([0.5, 1.0], 1, "descending"),
        ([1.0, 0.5], 3, r"r = 3 is outside 1 \.\. n = 2"),
    ],
)
def test_bound_rejects_bad_values(hsv, r, message):
    with pytest.raises(ValueError, match=message):
        truncation_error_bound(hsv, r)
