"""The design pipeline on the study's plant: decouple, balance, truncate, design, close the loop."""

import numpy as np
import pytest

from acsr_core import pipeline as pipe
from acsr_core.balancing import balanced_truncation
from acsr_core.frequency import evaluate
from acsr_core.parameters import table1
from acsr_core.study import load
from acsr_core.updating import study_plant

T1 = table1()


@pytest.fixture(scope="module")
def plant():
    return study_plant().sys


@pytest.fixture(scope="module")
def set_I(plant):
    return load().nodes("I")


@pytest.fixture(scope="module")
def pipeline(plant, set_I):
    return pipe.prepare(plant, set_I, T1.omega0)


def test_flexible_part_has_46_states_and_balanced_values(pipeline):
    assert pipeline.flexible.nstates == 46
    assert pipeline.flexible.input_labels == ["w", "u39", "u48", "u46", "u37"]
    assert np.all(np.diff(pipeline.hsv) <= 0) and pipeline.hsv[-1] > 0


@pytest.mark.parametrize("r", [1, 10, 18, 45])
def test_reduced_model_is_the_balanced_truncation(pipeline, r):
    ours = pipe.reduced_model(pipeline, r)
    reference, _ = balanced_truncation(pipeline.flexible, r)
    for w in (0.5, 4.0, 7.0):
        np.testing.assert_allclose(evaluate(ours, 1j * w), evaluate(reference, 1j * w), rtol=1e-7, atol=1e-12)


def test_full_order_design_is_stable_and_keeps_the_rigid_zeros(pipeline):
    # with F = H = 0 and the exact flexible model, the closed-loop spectrum is plant, plant and Q_bar's poles
    result = pipe.design_at_order(pipeline, 46)
    assert result.stable
    lam = np.linalg.eigvals(result.closed_loop.A)
    rigid = np.sort(np.abs(lam))[:6]
    assert np.all(rigid < 1e-6), rigid  # feedback of internal forces leaves the rigid-body zeros in place
    assert np.sort(np.abs(lam))[6] > 0.1


def test_controller_lowers_the_sensors_at_4_per_rev(plant, pipeline):
    result = pipe.design_at_order(pipeline, 46)
    base = pipe.vibration_levels(plant, T1.omega0, T1.F_z, outputs=list(pipeline.sensors))
    controlled = pipe.vibration_levels(result.closed_loop, T1.omega0, T1.F_z, outputs=list(pipeline.sensors))
    assert np.linalg.norm(controlled) < 0.2 * np.linalg.norm(base)


def test_load_path_isolation_on_the_study_plant(plant):
    G = evaluate(plant, 1j * T1.omega0)
    P1, P2 = G[1:, 0], G[1:, 1:]
    u, *_ = np.linalg.lstsq(P2, -P1, rcond=None)
    assert np.linalg.norm(P1 + P2 @ u) <= 1e-10 * np.linalg.norm(P1)
    assert abs(G[0, 0] + G[0, 1:] @ u) * T1.omega0**2 * T1.m_GB == pytest.approx(1.0, rel=1e-9)


def test_order_search_covers_every_order(pipeline):
    results = pipe.order_search(pipeline)
    assert [o.order for o in results] == list(range(1, 47))
    assert results[-1].stable
    chosen = pipe.order_search(pipeline, orders=[10, 46])
    assert [(o.order, o.max_real) for o in chosen] == [(o.order, o.max_real) for o in (results[9], results[45])]


def test_a_search_stopped_at_the_smallest_stable_order_finds_the_whole_searchs_design(plant, pipeline, set_I):
    """study_set(stop_at_stable=True): the same first orders, smallest stable order, controller and levels, bit for bit."""
    whole = pipe.study_set(plant, set_I, T1.omega0, T1.F_z, pipeline=pipeline)
    first = pipe.study_set(plant, set_I, T1.omega0, T1.F_z, pipeline=pipeline, stop_at_stable=True)
    r = whole.min_stable_order
    assert r is not None and 1 < r < 46 and first.min_stable_order == r
    assert [(o.order, o.max_real, o.stable) for o in first.search] == [(o.order, o.max_real, o.stable) for o in whole.search[:r]]
    for name in ("A", "B", "C", "D"):
        np.testing.assert_array_equal(getattr(first.result.design.K, name), getattr(whole.result.design.K, name))
    for name in ("baseline", "controlled", "force_magnitude", "force_phase_deg"):
        np.testing.assert_array_equal(getattr(first, name), getattr(whole, name))


@pytest.mark.parametrize(
    ("call", "match"),
    [
        (lambda p, s: pipe.reduced_model(p, 0), "outside 1 .. n = 46"),
        (lambda p, s: pipe.reduced_model(p, 47), "outside 1 .. n = 46"),
        (lambda p, s: pipe.prepare(s, [1, 2, 99], 4.0), "z99"),
        (lambda p, s: pipe.prepare(s, [1, 1, 2], 4.0), "repeated"),
        (lambda p, s: pipe.prepare(s, [], 4.0), "at least one"),
        (lambda p, s: pipe.design_at_order(p, 10, p=0.0), "need p > 0"),
    ],
)
def test_bad_input(pipeline, plant, call, match):
    with pytest.raises(ValueError, match=match):
        call(pipeline, plant)


def test_eq14_is_consistent_at_full_order_once_the_rigid_body_response_is_added(pipeline):
    """The residual the paper's Eq. 14 leaves at r = 46 comes from the rigid-body motion it omits, not from truncation."""
    paper = pipe.design_at_order(pipeline, 46).design
    full = pipe.design_at_order(pipeline, 46, offset=pipe.rigid_offset(pipeline)).design
    assert paper.residual > 1e-3 and full.residual < 1e-10
    R, _ = pipe.rigid_offset(pipeline)
    with pytest.raises(ValueError, match="offset shapes"):
        pipe.design_at_order(pipeline, 46, offset=(R, R[:2]))
