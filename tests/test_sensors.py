"""Kammer's Effective Independence against its definition."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from acsr_core import sensors, structure


def direct_distribution(Phi):
    """diag(Phi (Phi^T Phi)^-1 Phi^T), straight from the definition."""
    return np.diag(Phi @ np.linalg.inv(Phi.T @ Phi) @ Phi.T)


def reference_deletion(Phi, ids, n_keep):
    """Kammer's procedure written naively: recompute E each step, delete its smallest entry."""
    rows, ids = list(range(len(ids))), list(ids)
    deleted = []
    while len(rows) > n_keep:
        k = int(np.argmin(direct_distribution(Phi[rows])))
        deleted.append(ids[rows.pop(k)])
    return deleted


def test_distribution_is_the_projector_diagonal():
    Phi = np.random.default_rng(1).normal(size=(12, 4))
    e = sensors.effective_independence_distribution(Phi)
    np.testing.assert_allclose(e, direct_distribution(Phi), atol=1e-12)
    assert e.sum() == pytest.approx(4.0)


def test_one_step_against_brute_force():
    rng = np.random.default_rng(7)
    Phi = rng.normal(size=(10, 4))
    ids = list(range(101, 111))
    result = sensors.effective_independence(Phi, ids, 9)
    assert result.deleted == (ids[int(np.argmin(direct_distribution(Phi)))],)
    # the deleted row is the one whose removal keeps the largest Fisher determinant
    dets = [np.linalg.det(np.delete(Phi, k, axis=0).T @ np.delete(Phi, k, axis=0)) for k in range(10)]
    assert result.deleted == (ids[int(np.argmax(dets))],)


@given(seed=st.integers(0, 10_000), n_modes=st.integers(1, 5), extra=st.integers(0, 8))
def test_full_run_matches_the_definition(seed, n_modes, extra):
    rng = np.random.default_rng(seed)
    n_candidates = n_modes + extra + 3
    Phi = rng.normal(size=(n_candidates, n_modes))
    ids = rng.permutation(np.arange(1, 100))[:n_candidates]
    n_keep = n_modes + extra
    result = sensors.effective_independence(Phi, ids, n_keep)
    assert list(result.deleted) == reference_deletion(Phi, ids, n_keep)
    assert list(result.kept) == sorted(set(ids.tolist()) - set(result.deleted))
    rows = [list(ids).index(k) for k in result.kept]
    np.testing.assert_allclose(result.effective_independence, direct_distribution(Phi[rows]), atol=1e-10)
    assert result.fisher_determinant == pytest.approx(np.linalg.det(Phi[rows].T @ Phi[rows]), rel=1e-9)


def test_ties_delete_the_last_listed_candidate():
    Phi = np.array([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [0.2, 0.0], [0.2, 0.0]])
    result = sensors.effective_independence(Phi, [5, 6, 7, 8, 9], 4)
    assert result.deleted == (9,)
    assert sensors.effective_independence(Phi, [5, 6, 7, 9, 8], 4).deleted == (8,)


@pytest.mark.parametrize("n_candidates, n_keep", [(3, 3), (6, 3)])
def test_fewer_sensors_than_modes(n_candidates, n_keep):
    Phi = np.random.default_rng(0).normal(size=(n_candidates, 4))
    with pytest.raises(ValueError, match="at least as many sensors as modes"):
        sensors.effective_independence(Phi, range(n_candidates), n_keep)


def test_bad_candidates():
    Phi = np.random.default_rng(0).normal(size=(6, 2))
    with pytest.raises(ValueError, match=r"repeated: \[3\]"):
        sensors.effective_independence(Phi, [1, 2, 3, 3, 4, 5], 4)
    with pytest.raises(ValueError, match="one row per candidate"):
        sensors.effective_independence(Phi, [1, 2, 3], 2)
    with pytest.raises(ValueError, match="exceeds"):
        sensors.effective_independence(Phi, range(6), 7)
    with pytest.raises(ValueError, match="not linearly independent"):
        sensors.effective_independence(np.ones((6, 2)), range(6), 4)


def test_fuselage_keeps_23_nodes():
    model = structure.build()
    nodes = list(model.frame.node_ids)
    result = sensors.effective_independence(model.vertical(nodes), nodes, 23)
    assert len(result.kept) == 23 and len(result.deleted) == 41
    assert result.fisher_determinant > 0
    assert np.all(result.effective_independence > 0)
