"""What ``make bench`` measures: each case returns rows of ``results/bench.csv``.

A row is ``{name, ours_s, reference_s, ratio, max_rel_diff}``:

- Hankel singular values (``acsr_core.balancing.hankel_singular_values``
  against ``control.hsvd``) and balanced truncation
  (``acsr_core.balancing.balanced_truncation`` against
  ``control.balred(method="truncate")``, slycot ``AB09AD``) on the 46-state
  flexible model of sensor set I and on the SLICOT benchmarks. For the
  values, ``max_rel_diff`` is ours against the values stored with the
  benchmark (``hsv``), over the values at or above ``1e-8 sigma_1`` (below,
  no double-precision method resolves them relatively; the same band as
  ``tests/test_balancing.py``); the flexible model has no stored values, so
  there it is ours against python-control. For truncation, it is the largest
  difference between the frequency responses of the two reduced models,
  relative to the largest response, on the benchmark's stored grid ``w``.
- The frequency response of the full plant (52 states, 65 outputs, 5
  inputs, 2000 frequencies): ``acsr_core.frequency.frequency_response``
  against ``control.frequency_response``; the route ``auto`` took is in the
  name. Also the previous route (the batched LU solve, ``method="direct"``),
  and the closed loop of set I at its smallest stable order.
- The order search ``r = 1 .. 46`` for set I (``pipeline.prepare`` and
  ``pipeline.order_search``): no reference, the goal is 1 s.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import control
import numpy as np
import scipy.io
import scipy.sparse

from acsr_core import balancing, pipeline
from acsr_core.frequency import frequency_response, response_and_route
from acsr_core.study import load

from .timing import MIN_SAMPLE_S, side_by_side

SLICOT_DIR = Path(__file__).resolve().parent.parent / "tests" / "data" / "slicot"

#: The SLICOT benchmarks with stored Hankel singular values, and truncation orders
#: at a clear gap of the values (those of ``tests/test_balancing.py``).
SLICOT_MODELS = {"building": 10, "CDplayer": 20, "iss": 30, "beam": 20}

#: Values at or above this fraction of sigma_1 enter ``max_rel_diff``.
HSV_BAND = 1e-8

#: Order of the truncation benchmark on the 46-state flexible model (the paper's 18 for set I).
FLEXIBLE_ORDER = 18


def dense(x) -> np.ndarray:
    """A dense float64 array from a MATLAB matrix (sparse or integer-typed: uint8 arithmetic would wrap)."""
    return np.asarray(x.toarray() if scipy.sparse.issparse(x) else x, dtype=np.float64)


@lru_cache(maxsize=None)
def slicot_model(name: str, directory: str | None = None):
    """A SLICOT benchmark as ``(StateSpace, stored hsv, stored frequency grid w)``, every matrix dense float64."""
    data = scipy.io.loadmat(Path(directory or SLICOT_DIR) / f"{name}.mat")
    A, B, C = dense(data["A"]), dense(data["B"]), dense(data["C"])
    sys = control.ss(A, B, C, np.zeros((C.shape[0], B.shape[1])))
    return sys, dense(data["hsv"]).ravel(), dense(data["w"]).ravel()


@lru_cache(maxsize=1)
def set_I_pipeline():
    """``pipeline.prepare`` for sensor set I, as notebook 05 gets it."""
    study = load()
    nodes = study.nodes("I")
    return study.plant, nodes, pipeline.prepare(study.plant, nodes, study.omega0)


def band_rel_diff(values, reference, band: float = HSV_BAND) -> float:
    """Largest ``|v - ref| / ref`` over the reference values at or above ``band * ref[0]``."""
    values, reference = np.asarray(values, float), np.asarray(reference, float)
    keep = reference >= band * reference[0]
    return float(np.max(np.abs(values[keep] - reference[keep]) / reference[keep]))


def response_rel_diff(sys_a, sys_b, omegas) -> float:
    """``max |G_a - G_b| / max |G_b|`` on a grid (both evaluated by :func:`frequency_response`)."""
    a, b = frequency_response(sys_a, omegas), frequency_response(sys_b, omegas)
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


def _row(name, timing, max_rel_diff):
    return {
        "name": name,
        "ours_s": timing.ours_s,
        "reference_s": timing.reference_s,
        "ratio": timing.ratio,
        "max_rel_diff": float(max_rel_diff),
    }


def hsv_case(name, sys, stored=None, repeat=7, min_sample_s=MIN_SAMPLE_S):
    """Hankel singular values: a bench row and an accuracy row (ours and python-control against ``stored``)."""
    ours = balancing.hankel_singular_values(sys)
    ref = np.sort(np.real(np.asarray(control.hsvd(sys))))[::-1]  # complex for CDplayer (sqrt of eigenvalues of P Q < 0)
    timing = side_by_side(lambda: balancing.hankel_singular_values(sys), lambda: control.hsvd(sys), repeat, min_sample_s)
    against = stored if stored is not None else ref
    accuracy = {
        "name": name,
        "states": sys.nstates,
        "ours_vs_stored": band_rel_diff(ours, stored) if stored is not None else float("nan"),
        "reference_vs_stored": band_rel_diff(ref, stored) if stored is not None else float("nan"),
        "ours_vs_reference": band_rel_diff(ours, ref),
    }
    return _row(f"Hankel singular values: {name} ({sys.nstates} states)", timing, band_rel_diff(ours, against)), accuracy


def balred_case(name, sys, r, omegas, repeat=7, min_sample_s=MIN_SAMPLE_S):
    """Balanced truncation to order ``r``: ours against ``control.balred(method="truncate")``."""
    ours = balancing.balanced_truncation(sys, r)[0]
    ref = control.balred(sys, r, method="truncate")
    timing = side_by_side(
        lambda: balancing.balanced_truncation(sys, r), lambda: control.balred(sys, r, method="truncate"), repeat, min_sample_s
    )
    return _row(f"balanced truncation to r = {r}: {name} ({sys.nstates} states)", timing, response_rel_diff(ours, ref, omegas))


def _control_response(sys, omegas):
    resp = control.frequency_response(sys, omegas)
    return np.moveaxis(np.asarray(resp.complex).reshape(sys.noutputs, sys.ninputs, -1), -1, 0)


def frequency_case(label, sys, omegas, method="auto", repeat=9, min_sample_s=MIN_SAMPLE_S):
    """Frequency response at every output and input: ours (``method``) against ``control.frequency_response``."""
    ours, route = response_and_route(sys, omegas, method)
    ref = _control_response(sys, omegas)
    diff = float(np.max(np.abs(ours - ref)) / np.max(np.abs(ref)))
    timing = side_by_side(lambda: frequency_response(sys, omegas, method), lambda: control.frequency_response(sys, omegas), repeat,
                          min_sample_s)
    name = (
        f"frequency response: {label} ({sys.nstates} states, {sys.noutputs} x {sys.ninputs}, "
        f"{omegas.size} frequencies) [{method}: {route}]"
    )
    return _row(name, timing, diff)


def order_search_case(repeat=5):
    """``prepare`` and ``order_search`` over every order for set I (no reference)."""
    plant, nodes, pipe = set_I_pipeline()
    omega0 = load().omega0

    def run():
        pipeline.order_search(pipeline.prepare(plant, nodes, omega0))

    timing = side_by_side(run, None, repeat)
    n = pipe.balanced.nstates
    return _row(f"order search r = 1..{n}, set I (prepare + order_search; goal 1 s)", timing, float("nan"))


def run_all(repeat=7, slicot=tuple(SLICOT_MODELS), n_frequencies=2000, min_sample_s=MIN_SAMPLE_S, frequency_repeat=None, log=print):
    """Every case; returns ``(bench rows, accuracy rows)``.

    A sample lasts at least ``min_sample_s``; the frequency responses, whose
    ratio is the noisiest, take ``frequency_repeat`` samples (default ``max(repeat, 9)``).
    """
    frequency_repeat = max(repeat, 9) if frequency_repeat is None else frequency_repeat
    rows, accuracy = [], []
    plant, nodes, pipe = set_I_pipeline()
    flexible = pipe.flexible
    log(f"Hankel singular values and truncation: flexible model of set I ({flexible.nstates} states)")
    row, acc = hsv_case("flexible model, set I", flexible, None, repeat, min_sample_s)
    rows.append(row)
    accuracy.append(acc)
    rows.append(balred_case("flexible model, set I", flexible, FLEXIBLE_ORDER, np.linspace(0.05, 20.0, 400), repeat, min_sample_s))
    for name in slicot:
        sys, stored, w = slicot_model(name)
        log(f"Hankel singular values and truncation: SLICOT {name} ({sys.nstates} states)")
        row, acc = hsv_case(f"SLICOT {name}", sys, stored, repeat, min_sample_s)
        rows.append(row)
        accuracy.append(acc)
        rows.append(balred_case(f"SLICOT {name}", sys, SLICOT_MODELS[name], w, repeat, min_sample_s))
    omegas = np.linspace(0.05, 20.0, n_frequencies)
    log("frequency responses")
    rows.append(frequency_case("full plant", plant, omegas, "auto", frequency_repeat, min_sample_s))
    rows.append(frequency_case("full plant, previous route", plant, omegas, "direct", repeat, min_sample_s))
    search = pipeline.order_search(pipe)
    stable = [o for o in search if o.stable]
    if stable:
        loop = stable[0].closed_loop
        rows.append(frequency_case(f"closed loop, set I, r = {stable[0].order}", loop, omegas, "auto", frequency_repeat, min_sample_s))
    log("order search")
    rows.append(order_search_case(max(3, repeat // 2 + 2) if repeat > 3 else 1))  # about 1 s a sample: one in the quick run
    return rows, accuracy
