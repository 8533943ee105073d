"""Side-by-side timing: ours and a reference alternately in one process, medians and the median ratio."""

from __future__ import annotations

import gc
import math
import time
from dataclasses import dataclass

import numpy as np

#: A timed sample runs a callable often enough to last at least this long (s):
#: millisecond calls are timed over a loop, as ``timeit`` does.
MIN_SAMPLE_S = 0.05


@dataclass(frozen=True)
class Timing:
    """Median time per call (s) of ours and of the reference, the median of ``reference / ours``, the sample count."""

    ours_s: float
    reference_s: float
    ratio: float
    repeat: int


def _sample(fn, number):
    """Seconds per call over ``number`` calls, garbage collection off."""
    enabled = gc.isenabled()
    gc.collect()
    gc.disable()
    try:
        start = time.perf_counter()
        for _ in range(number):
            fn()
        return (time.perf_counter() - start) / number
    finally:
        if enabled:
            gc.enable()


def _number(fn, min_sample_s):
    """Calls per sample: one untimed warm-up call, then enough calls to last ``min_sample_s``."""
    fn()
    once = _sample(fn, 1)
    return max(1, math.ceil(min_sample_s / max(once, 1e-9)))


def side_by_side(ours, reference=None, repeat: int = 7, min_sample_s: float = MIN_SAMPLE_S) -> Timing:
    """Time two zero-argument callables alternately; who goes first alternates too.

    Each gets a warm-up call (imports, caches, first-touch allocation) and a
    loop count that makes one sample last ``min_sample_s``; then ``repeat``
    samples of each, interleaved. The ratio is the median over the samples of
    ``reference / ours`` (pairs taken in the same round), so a slow spell of
    the machine affects both sides of a pair. The objects alive at the start are
    frozen (:func:`gc.freeze`), so the collection before each sample costs
    microseconds, not the tenth of a second a full heap takes. With ``reference=None`` only
    ours is timed and the reference time and ratio are ``nan``.
    """
    gc.collect()
    gc.freeze()  # what exists now is never garbage: each sample's collection then walks only the new objects
    try:
        sides = [(ours, _number(ours, min_sample_s), [])]
        if reference is not None:
            sides.append((reference, _number(reference, min_sample_s), []))
        for i in range(repeat):
            for fn, number, into in sides if i % 2 == 0 else sides[::-1]:
                into.append(_sample(fn, number))
    finally:
        gc.unfreeze()
    t_ours = np.asarray(sides[0][2])
    if reference is None:
        return Timing(float(np.median(t_ours)), float("nan"), float("nan"), repeat)
    t_ref = np.asarray(sides[1][2])
    return Timing(float(np.median(t_ours)), float(np.median(t_ref)), float(np.median(t_ref / t_ours)), repeat)
