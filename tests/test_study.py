"""The study layer: one Study per model, computed once; the tables it publishes; the paper's values as data."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from acsr_core import data, robustness
from acsr_core.study import SETS, Study, io, ledger, load, tables


@pytest.fixture(scope="module")
def study():
    return load()


def test_a_study_computes_each_thing_once(study):
    assert study.pipeline("I") is study.pipeline(study.nodes("I"))
    assert study.set_study("II") is study.set_study("II")
    assert study.set_study("II") is not study.set_study("II", p=2.0)
    first = study.set_study("II", stop_at_stable=True)  # a study of its own: the whole search keeps every order
    assert len(first.search) == first.min_stable_order < len(study.set_study("II").search) == 46
    assert study.memo("x", lambda: [1]) is study.memo("x", lambda: [2])
    assert set(study.sets) == set(SETS)


def test_a_new_study_on_the_same_model_gives_the_same_tables(study):
    """No hidden state: a Study built from scratch on the same model reproduces the cached one's tables exactly."""
    fresh = Study(study.model, study.fe, update=study.update)
    for name, options in (("baseline_levels", {}), ("table3_hsv", {"sensor_set": "III"}), ("order_search", {"sensor_set": "I"})):
        pd.testing.assert_frame_equal(tables.TABLES[name](fresh, **options), tables.TABLES[name](study, **options))


def test_publish_writes_where_it_is_told_and_returns_the_table(study, tmp_path):
    frame = tables.publish("table3_hsv", study, tmp_path, sensor_set="II")
    assert (tmp_path / "table3_hsv_set_II.csv").is_file()
    pd.testing.assert_frame_equal(io.read_table("table3_hsv_set_II", tmp_path), frame, rtol=1e-9)
    tables.publish_model("controller", study, tmp_path, sensor_set="I")
    arrays = io.read_model("controller_set_I", tmp_path)
    K = study.set_study("I").result.design.K
    assert np.array_equal(arrays["A"], np.asarray(K.A)) and int(arrays["order"]) == study.set_study("I").min_stable_order


def test_bad_names_and_options_are_refused(study, tmp_path):
    with pytest.raises(ValueError, match="unknown results table 'table9'; known: .*baseline_levels"):
        tables.publish("table9", study, tmp_path)
    with pytest.raises(ValueError, match="per sensor set"):
        tables.file_name("levels")
    with pytest.raises(ValueError, match="unknown sensor set 'IV'"):
        study.nodes("IV")
    with pytest.raises(ValueError, match="outside 1 .. 46"):
        tables.levels(study, "I", order=47)
    with pytest.raises(FileNotFoundError, match="run the chapter that writes it"):
        io.read_table("levels_set_I", tmp_path / "empty")


def test_the_ledger_names_a_missing_input_or_raises(tmp_path):
    verdict = ledger.judge(tmp_path, ["C09"]).iloc[0]
    assert verdict.status == ledger.NOT and verdict.note == "input missing: baseline_levels.csv"
    with pytest.raises(FileNotFoundError):
        ledger.judge(tmp_path, ["C09"], missing_ok=False)


def test_the_disk_cache_returns_the_computed_value_and_is_keyed_on_the_inputs(study, tmp_path, monkeypatch):
    monkeypatch.setenv("ACSR_CACHE", str(tmp_path))
    st = study.set_study("I")
    calls = []
    first = io.cached("probe", lambda: calls.append(1) or st)
    again = io.cached("probe", lambda: calls.append(1) or st)
    assert calls == [1]  # computed once, then read
    assert again.min_stable_order == st.min_stable_order
    K, K2 = st.result.design.K, again.result.design.K
    assert np.array_equal(K.A, K2.A) and K2.input_labels == K.input_labels and K2.state_labels == K.state_labels
    assert first is st
    digest = io.inputs_digest()
    assert (tmp_path / digest / "probe.pkl").is_file()
    # another digest (an edited input) starts a new folder and removes the old one
    monkeypatch.setattr(io, "inputs_digest", lambda: "0" * 16)
    io.cached("probe", lambda: calls.append(2) or 1)
    assert calls == [1, 2] and not (tmp_path / digest).exists()


def test_a_shared_value_is_computed_once_per_build_and_keyed_on_the_study(study, tmp_path, monkeypatch):
    """Study.shared: a second Study on the same key (another chapter's process) reads the first one's value; other keys do not."""
    monkeypatch.setenv("ACSR_CACHE", str(tmp_path))
    calls = []
    same = Study(study.model, study.fe, update=study.update, cache_key="probe_key")
    other = Study(study.model, study.fe, update=study.update, cache_key="other_key")
    unkeyed = Study(study.model, study.fe, update=study.update)
    assert same.shared("value", lambda: calls.append("same") or [1]) == [1]
    again = Study(study.model, study.fe, update=study.update, cache_key="probe_key")
    assert again.shared("value", lambda: calls.append("again") or [2]) == [1]  # read from disk, not computed
    assert other.shared("value", lambda: calls.append("other") or [3]) == [3]
    assert unkeyed.shared("value", lambda: calls.append("unkeyed") or [4]) == [4]
    assert calls == ["same", "other", "unkeyed"] and not list(tmp_path.glob("*/value.pkl"))
    assert sorted(p.name for p in tmp_path.glob("*/*.pkl")) == ["value_other_key.pkl", "value_probe_key.pkl"]


def test_the_default_disk_margin_is_shared_and_equals_the_computed_one(study):
    dm = tables.disk_margin(study, "II")
    assert tables.disk_margin(study, study.nodes("II")) is dm  # a set by name or by nodes: one value
    fresh = tables._disk_margin(study, "II", None, None)
    assert fresh.alpha == dm.alpha and np.array_equal(fresh.alpha_omega, dm.alpha_omega)


@pytest.mark.parametrize("sensor_set", ["I", "III"])
def test_the_margin_where_the_worst_can_be_is_the_whole_curve_s(study, sensor_set):
    curve, dm = tables.disk_margin(study, sensor_set, curve=True), tables.disk_margin(study, sensor_set)
    assert dm.omegas.size < curve.omegas.size / 10
    assert (dm.alpha, dm.gain_margin_db, dm.phase_margin_deg, dm.omega) == \
        (curve.alpha, curve.gain_margin_db, curve.phase_margin_deg, curve.omega)
    np.testing.assert_array_equal(dm.alpha_omega, curve.alpha_omega[np.isin(curve.omegas, dm.omegas)])


def test_a_monte_carlo_column_is_shared_by_controller_and_equals_the_joint_one(study, tmp_path, monkeypatch):
    """Each controller's column is stored under its digest: computed alone, with others or read back, the same bits."""
    monkeypatch.setenv("ACSR_CACHE", str(tmp_path))
    probe = Study(study.model, study.fe, update=study.update, cache_key="probe_key")
    controllers = {k: (study.set_study(k).result.design.K, study.pipeline(k).sensors) for k in SETS}
    draws = dict(n_samples=3, seed=2002, frequency_spread=0.02, damping_range=(0.5, 2.0))
    joint = robustness.monte_carlo_stability(study.model, controllers, **draws)
    closed, close = [], robustness.monte_carlo_stability
    monkeypatch.setattr(robustness, "monte_carlo_stability", lambda model, cs, *a: closed.append(tuple(cs)) or close(model, cs, *a))
    one = tables._monte_carlo(probe, {"first": controllers["II"]}, **draws)  # II alone, stored
    both = tables._monte_carlo(probe, {"a": controllers["I"], "b": controllers["II"]}, **draws)  # II read back
    assert closed == [("first",), ("a",)] and len(list(tmp_path.glob("*/monte_carlo_*.pkl"))) == 2
    np.testing.assert_array_equal(one.max_real[:, 0], joint.max_real[:, 1])
    np.testing.assert_array_equal(both.max_real, joint.max_real[:, :2])
    np.testing.assert_array_equal(both.frequency_scale, joint.frequency_scale)
    assert both.names == ("a", "b")


def test_chapters_9_and_11_close_the_same_paper_designs(study):
    """The first stable order of a search that stops there gives chapter 9's controller bit for bit: one Monte-Carlo column each."""
    for k in SETS:
        full, first = study.set_study(k).result.design.K, study.set_study(k, stop_at_stable=True).result.design.K
        sensors = study.pipeline(k).sensors
        assert tables._controller_digest(full, sensors) == tables._controller_digest(first, sensors)


def test_the_cache_key_covers_the_package_the_data_and_the_lock():
    assert {p.name for p in io._INPUTS} == {"acsr_core", "data", "environment.lock"}
    assert len(io.inputs_digest()) == 16


def test_the_cache_key_covers_the_blas_threads(monkeypatch):
    """Values computed with other BLAS threads differ in their last bits: they are stored under another key."""
    io.inputs_digest.cache_clear()
    try:
        monkeypatch.setenv("OPENBLAS_NUM_THREADS", "1")
        one = io.inputs_digest()
        io.inputs_digest.cache_clear()
        monkeypatch.delenv("OPENBLAS_NUM_THREADS")
        assert io.inputs_digest() != one
    finally:
        monkeypatch.undo()
        io.inputs_digest.cache_clear()


def test_paper_values_are_read_not_typed():
    assert data.paper_value("baseline_peak") == 0.27
    assert data.paper_nodes("baseline_peak") == (33,)
    assert data.paper_nodes("mount_nodes") == (39, 48, 46, 37)
    assert data.paper_value("baseline_tail", "C17") == 0.0032
    with pytest.raises(ValueError, match="2 paper values named 'baseline_tail'"):
        data.paper_value("baseline_tail")
    with pytest.raises(ValueError, match="only nodes"):
        data.paper_value("five_highest")
    with pytest.raises(ValueError, match="no paper values of use 'held out'"):
        data.paper_values("held out")
    uses = data.paper_values().use
    assert set(uses) == {"calibration", "prediction", "structure", "rule"}


@pytest.mark.parametrize("display", [True, False])
def test_glue_makes_myst_nbs_display_call(monkeypatch, display):
    """``acsr_core.study.glue.glue`` displays what ``myst_nb.glue`` does, for text, numbers and tables."""
    from myst_nb.ext import glue as reference

    from acsr_core.study import glue as ours

    calls = {"ours": [], "reference": []}
    monkeypatch.setattr(ours, "ipy_display", lambda *a, **k: calls["ours"].append((a, k)))
    monkeypatch.setattr(reference, "ipy_display", lambda *a, **k: calls["reference"].append((a, k)))
    assert ours.GLUE_PREFIX == reference.GLUE_PREFIX
    for value in ("0.27 g", 18, pd.DataFrame({"set": ["I"], "order": [26]})):
        ours.glue("value", value, display=display)
        reference.glue("value", value, display=display)
    assert calls["ours"] == calls["reference"] and len(calls["ours"]) == 3


def test_glue_imports_neither_myst_nb_nor_nbformat():
    """The point of the module: a kernel that glues does not pay for nbformat's schema checkers."""
    import subprocess
    import sys

    code = "import sys, acsr_core.study.glue; print(sorted(m for m in ('myst_nb', 'nbformat', 'jsonschema') if m in sys.modules))"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip() == "[]"


def test_io_imports_no_control_until_a_model_is_cached():
    """The build's first lines import :mod:`acsr_core.study.io` for ``results_dir``: that costs no seconds of ``import control``."""
    import subprocess
    import sys

    code = "import sys, acsr_core.study.io as io; io.results_dir(); print('control' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip() == "False"


def test_frame_views_draw_every_element_once_in_every_view():
    """The frame drawn as one segment collection per view: one segment per element, between its two nodes' coordinates."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from acsr_core.study import plots

    frame = load().fe.frame
    fig = plots.frame_views(frame, labels=False)
    from matplotlib.collections import LineCollection

    edges = [c for ax in fig.axes for c in ax.collections if isinstance(c, LineCollection)]
    assert len(edges) == len(plots.VIEWS)  # plan, side and front
    points = np.asarray(frame.coordinates)
    for collection, (h, v) in zip(edges, plots.VIEWS.values()):
        segments = np.asarray(collection.get_segments())
        assert segments.shape == (len(frame.elements), 2, 2)
        first = frame.elements[0].nodes
        assert np.array_equal(segments[0], points[[frame.index(n) for n in first]][:, [h, v]])
    plt.close(fig)
