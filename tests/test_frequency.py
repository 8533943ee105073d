"""acsr_core.frequency against python-control on the coupled plant and on random systems."""

import control
import numpy as np
import pytest

from acsr_core.frequency import frequency_response
from acsr_core.updating import study_plant

OMEGAS = np.linspace(0.05, 8.0, 301)


def _reference(sys, omegas):
    resp = control.frequency_response(sys, omegas)
    return np.moveaxis(np.asarray(resp.complex).reshape(sys.noutputs, sys.ninputs, -1), -1, 0)


def _rel(a, b):
    return np.max(np.abs(a - b)) / np.max(np.abs(b))


@pytest.mark.parametrize("method", ["auto", "direct"])
def test_coupled_plant_against_python_control(method):
    # 6 defective zero eigenvalues: auto must fall back to the direct solve
    sys = study_plant().sys
    assert _rel(frequency_response(sys, OMEGAS, method), _reference(sys, OMEGAS)) <= 1e-9


@pytest.mark.parametrize("seed", range(4))
def test_random_stable_system_modal_and_direct_agree(seed):
    rng = np.random.default_rng(seed)
    A = -np.diag(rng.uniform(0.01, 1, 20)) + rng.normal(size=(20, 20)) * 0.05
    sys = control.ss(A, rng.normal(size=(20, 3)), rng.normal(size=(2, 20)), rng.normal(size=(2, 3)))
    ref = _reference(sys, OMEGAS)
    for method in ("modal", "direct", "auto"):
        assert _rel(frequency_response(sys, OMEGAS, method), ref) <= 1e-9


def test_bad_input():
    sys = control.ss([[-1.0]], [[1.0]], [[1.0]], [[0.0]])
    with pytest.raises(ValueError, match="finite real"):
        frequency_response(sys, [np.nan])
    with pytest.raises(ValueError, match="method"):
        frequency_response(sys, [1.0], method="fast")
    with pytest.raises(ValueError, match="eigenvalue"):
        frequency_response(control.ss([[0.0, 1.0], [-4.0, 0.0]], [[0.0], [1.0]], [[1.0, 0.0]], [[0.0]]), [2.0])
