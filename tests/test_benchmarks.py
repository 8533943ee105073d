"""The benchmark code runs, on tiny sizes (no timing is asserted: timings depend on the machine)."""

import gc
import math
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks import build, build_speed, cases, scale, timing  # noqa: E402
from benchmarks.__main__ import environment, main  # noqa: E402

sys.path.insert(0, str(ROOT / "tools"))
import book_cache  # noqa: E402


def test_side_by_side_counts_and_ratio():
    calls = {"a": 0, "b": 0}

    def a():
        calls["a"] += 1

    def b():
        calls["b"] += 1
        sum(range(2000))

    t = timing.side_by_side(a, b, repeat=3, min_sample_s=0.001)
    assert t.repeat == 3 and calls["a"] >= 5 and calls["b"] >= 5
    assert t.ours_s > 0 and t.reference_s > 0 and t.ratio > 0
    alone = timing.side_by_side(a, None, repeat=2, min_sample_s=0.0)
    assert math.isnan(alone.reference_s) and math.isnan(alone.ratio)
    assert gc.get_freeze_count() == 0  # the heap frozen for the samples is unfrozen after


def test_side_by_side_unfreezes_the_heap_when_a_call_fails():
    def fails():
        raise RuntimeError("boom")

    with pytest.raises(RuntimeError, match="boom"):
        timing.side_by_side(fails, None, repeat=1)
    assert gc.get_freeze_count() == 0


def test_slicot_models_are_dense_float64():
    sys_, hsv, w = cases.slicot_model("building")
    for m in (sys_.A, sys_.B, sys_.C):
        assert np.asarray(m).dtype == np.float64
    assert sys_.nstates == hsv.size == 48 and w.ndim == 1
    assert cases.band_rel_diff(hsv * (1 + 1e-9), hsv) == pytest.approx(1e-9)


def test_cases_rows_on_a_small_model():
    sys_, stored, w = cases.slicot_model("building")
    row, accuracy = cases.hsv_case("building", sys_, stored, repeat=1)
    assert set(row) == {"name", "ours_s", "reference_s", "ratio", "max_rel_diff"}
    assert row["max_rel_diff"] < 1e-8 and accuracy["ours_vs_stored"] < 1e-8
    row = cases.balred_case("building", sys_, 10, w[::8], repeat=1)
    assert row["max_rel_diff"] < 1e-6
    plant = cases.load().plant
    row = cases.frequency_case("plant", plant, np.linspace(0.1, 8.0, 50), repeat=1)
    assert "newton" in row["name"] and row["max_rel_diff"] <= 1e-9


def test_main_quick_writes_the_tables(tmp_path, monkeypatch):
    monkeypatch.setenv("ACSR_RESULTS", str(tmp_path))
    monkeypatch.setattr(cases, "SLICOT_MODELS", {"building": 10})
    monkeypatch.setattr(cases, "order_search_case", lambda repeat: cases._row("order search", timing.Timing(1.0, math.nan, math.nan, 1), math.nan))
    assert main(["--quick", "--repeat", "1"]) == 0
    import pandas as pd

    bench = pd.read_csv(tmp_path / "bench.csv")
    assert list(bench.columns) == ["name", "ours_s", "reference_s", "ratio", "max_rel_diff"]
    assert len(bench) >= 6
    machine = pd.read_csv(tmp_path / "bench_environment.csv").set_index("item").value
    assert machine["suite"] == "quick" and float(machine["seconds"]) > 0  # the performance page states the suite's time
    assert "numpy" in set(environment().item)
    assert book_cache.bench_is_current(tmp_path, book_cache.code_key())  # the book build keeps these tables
    assert not book_cache.bench_is_current(tmp_path, "other code")


def test_scale_study_small_sizes():
    sizes = scale.Sizes(modes=(4, 8), full_search_limit=30, search_samples=3, repeat=1)
    table = scale.run(sizes, log=lambda *_: None)
    assert list(table.modes) == [4, 8]
    assert set(scale.STAGES) <= set(table.columns)
    assert table.order_search_estimated.tolist() == [False, False]
    assert np.all(table.pipeline_s > 0) and np.all(table.peak_mb > 0)
    assert set(scale.slopes(table)) >= set(scale.STAGES)
    states, modes, how = scale.largest_within(table, budget_s=1e-6)
    assert how == "none" or states > 0


def test_scale_study_samples_orders_of_a_larger_model():
    sizes = scale.Sizes(modes=(12,), full_search_limit=10, search_samples=3, repeat=1)
    table = scale.run(sizes, log=lambda *_: None)
    assert table.order_search_estimated.tolist() == [True] and table.orders_evaluated.tolist() == [3]


def test_measure_a_process_tree():
    record = build.measure([sys.executable, "-c", "import numpy; x = numpy.ones(20_000_000); print('ok')"], interval=0.01)
    assert record["returncode"] == 0 and "ok" in record["output"]
    assert record["peak_process_rss_mb"] > 100 and record["wall_s"] > 0


def test_bench_build_ratios():
    rows = [("set-up", "base", 300.0), ("set-up", "ours", 60.0), ("book from nothing", "base", 400.0),
            ("book from nothing", "ours", 180.0), ("book, nothing changed", "ours", 12.0), ("tests", "base", 500.0),
            ("tests", "ours", 300.0)]
    import pandas as pd

    accept = build_speed.ratios(pd.DataFrame(rows, columns=["step", "side", "wall_s"])).set_index("measure")
    assert accept.ratio.round(3).tolist() == [0.2, round(12 / 180, 3), 0.45, 0.6, round(240 / 700, 3)]
    assert accept.met.tolist() == [True, False, True, False, None]  # 12 s is over 10 s; 0.6 is over 0.5; the last has no target


def test_bench_build_ratios_of_repeated_pairs_are_their_median():
    """Three pairs of each: the ratio is the median of the pairs' ratios, not the ratio of the medians."""
    import pandas as pd

    rows = [("set-up", "base", 1, 60.0), ("set-up", "ours", 1, 15.0), ("set-up", "ours", 2, 30.0), ("set-up", "base", 2, 60.0),
            ("set-up", "base", 3, 30.0), ("set-up", "ours", 3, 12.0),
            ("book from nothing", "base", 1, 100.0), ("book from nothing", "ours", 1, 48.0),
            ("book from nothing", "ours", 2, 90.0), ("book from nothing", "base", 2, 170.0),
            ("book from nothing", "base", 3, 90.0), ("book from nothing", "ours", 3, 47.0),
            ("book, nothing changed", "ours", 1, 1.0), ("tests", "base", 1, 300.0), ("tests", "ours", 1, 100.0)]
    accept = build_speed.ratios(pd.DataFrame(rows, columns=["step", "side", "pair", "wall_s"])).set_index("measure")
    setup, book = accept.iloc[0], accept.loc["full build from nothing: ours against the base's"]
    assert setup.pairs == "0.250, 0.500, 0.400" and setup.ratio == 0.4 and not setup.met  # the ratio of the medians: 0.25
    assert book.pairs == "0.480, 0.529, 0.522" and round(book.ratio, 3) == 0.522 and not book.met
    assert (book.ours_s, book.against_s) == (48.0, 100.0)
    nothing = accept.loc["make book, nothing changed, against our full build"]
    assert nothing.ratio == 1.0 / 48.0 and nothing.pairs == "" and nothing.met
    first = accept.loc["set-up and the first build after it: ours against the base's"]  # the median set-up and the first pair's build
    assert (first.ours_s, first.against_s) == (15.0 + 48.0, 60.0 + 100.0)
