"""The calibration of the fuselage frame: its inputs, its building blocks, the committed fit, determinism."""

import json
import shutil

import numpy as np
import pandas as pd
import pytest

from acsr_core import calibration, closedloop, coupled, numbering, pipeline, structure, updating
from acsr_core import data as io
from acsr_core.balancing import hankel_singular_values
from acsr_core.parameters import table1

# --- the objective reads the declared inputs and nothing else --------------------------------


def _paper_dir_with(tmp_path, values: pd.DataFrame, tables=calibration.CALIBRATION_TABLES):
    folder = tmp_path / "paper"
    folder.mkdir()
    for name in tables:
        shutil.copy(io.PAPER_DIR / f"{name}.csv", folder / f"{name}.csv")
    values.to_csv(folder / "values.csv", index=False)
    return folder


def _same(a, b) -> bool:
    """Two Targets hold the same values (arrays compared element by element)."""
    from dataclasses import fields

    for f in fields(a):
        u, v = getattr(a, f.name), getattr(b, f.name)
        if f.name == "table2":
            u, v = u.eigenvalues, v.eigenvalues
        if f.name == "table1":
            u, v = tuple(vars(u).values()), tuple(vars(v).values())
        if not np.array_equal(np.asarray(u), np.asarray(v)):
            return False
    return True


def _values():
    return pd.read_csv(io.PAPER_DIR / "values.csv", dtype={"nodes": str})


def test_declared_inputs_are_the_calibration_rows():
    rows = calibration.calibration_values()
    assert set(zip(rows["id"], rows["quantity"])) == set(calibration.CALIBRATION_INPUTS)
    assert set(rows["use"]) == {"calibration"}
    assert "table4_control_forces" not in calibration.CALIBRATION_TABLES


def test_objective_runs_on_the_declared_inputs_alone(tmp_path, monkeypatch):
    # a paper folder with Tables 1-3 and the calibration rows only: no prediction row, no Table 4, no claims
    values = _values()
    folder = _paper_dir_with(tmp_path, values[values["use"] == "calibration"])
    opened = []
    original = io.paper_table
    monkeypatch.setattr(io, "PAPER_DIR", folder)
    monkeypatch.setattr(io, "paper_table", lambda name, *args, **options: opened.append(name) or original(name, *args, **options))
    tg = calibration.targets()
    r = calibration.Objective(tg, "actuators")(calibration.start_vector())
    assert np.all(np.isfinite(r)) and r.size > 100
    assert set(opened) <= set(calibration.CALIBRATION_TABLES) | {"values"}  # values.csv holds only the calibration rows here
    monkeypatch.undo()
    assert _same(tg, calibration.targets())


def test_prediction_rows_do_not_reach_the_targets(tmp_path, monkeypatch):
    values = _values()
    changed = values.copy()
    prediction = changed["use"] == "prediction"
    changed.loc[prediction, "value"] = changed.loc[prediction, "value"] * 10 + 1
    changed.loc[prediction, "nodes"] = "1 2 3"
    monkeypatch.setattr(io, "PAPER_DIR", _paper_dir_with(tmp_path, changed))
    tg = calibration.targets()
    monkeypatch.undo()
    assert _same(tg, calibration.targets())


def test_a_changed_calibration_row_does_reach_the_targets(tmp_path, monkeypatch):
    # the check above could not fail if nothing reached the targets at all
    values = _values()
    values.loc[(values["id"] == "C09") & (values["quantity"] == "baseline_peak"), "value"] = 0.5
    monkeypatch.setattr(io, "PAPER_DIR", _paper_dir_with(tmp_path, values))
    assert calibration.targets().peak == 0.5


def test_an_undeclared_input_is_refused(tmp_path, monkeypatch):
    values = _values()
    values.loc[values["id"] == "C11", "use"] = "calibration"  # a closed-loop level smuggled into the objective
    monkeypatch.setattr(io, "PAPER_DIR", _paper_dir_with(tmp_path, values))
    with pytest.raises(ValueError, match="undeclared.*C11"):
        calibration.targets()
    with pytest.raises(ValueError, match="use == 'calibration'"):
        calibration.targets(values)


# --- building blocks ------------------------------------------------------------------------


def test_numbering_hypothesis_table():
    table = numbering.numbering_table().set_index("candidate")
    chosen = table.loc[numbering.CHOSEN.name]
    assert chosen["chosen"] and chosen["mounts_round_deck"] and chosen["neighbours_32_34"] and chosen["mirror_32_34_about_33"]
    assert chosen["efi_facts_consistent"] and chosen["set_II_max_symmetric"] == 4
    # the previous numbering puts 33 and 34 on mirror keels: Effective Independence would drop 34 before 33
    assert not table.loc["A", "efi_facts_consistent"] and table.loc["A", "set_II_max_symmetric"] == 3
    # with mirror ties, 32 and 34 second highest and four of set II in the top five exclude each other
    assert chosen["set_II_max_with_32_34_second"] == 3


def test_numbering_candidates_agree_with_the_frame():
    frame = structure.load_frame()
    xyz = {int(n): frame.coordinates[frame.index(n)] for n in frame.node_ids}
    c = numbering.CHOSEN
    for node in range(1, 65):
        mirror = c.mirror(node)
        assert xyz[mirror] == pytest.approx(xyz[node] * np.array([1.0, -1.0, 1.0]), abs=1e-9)
    for node in c.neighbours(33):
        assert any(set(e.nodes) == {33, node} for e in frame.elements)
    assert xyz[64][0] == max(p[0] for p in xyz.values())
    with pytest.raises(ValueError, match="not a cabin node"):
        c.position(60)


def test_frame_record_round_trip(tmp_path):
    x = calibration.start_vector()
    frame, masses = calibration.design_frame(x)
    path = tmp_path / "frame.json"
    path.write_text(json.dumps(calibration.frame_record(frame, {"modal_damping": [0.005] * 20}, "test")))
    again = structure.load_frame(path)
    K, M = structure.assemble(frame)
    K2, M2 = structure.assemble(again)
    assert np.allclose(K, K2, rtol=1e-8, atol=1e-9 * np.abs(K).max())
    assert np.allclose(M, M2, rtol=1e-8, atol=1e-9 * np.abs(M).max())
    assert again.modal_damping == (0.005,) * 20


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_masses_are_resolved_to_table1(seed):
    lo, hi = calibration.bounds()
    x = np.clip(calibration.start_vector() + np.random.default_rng(seed).normal(0, 0.3, lo.size), lo, hi)
    frame, masses = calibration.design_frame(x)
    t = table1()
    mp = structure.mass_properties(structure.assemble(frame)[1], frame.nondimensional_coordinates())
    for ours, paper in ((mp.mass, t.m_F), (mp.cg[0], t.x_F), (mp.cg[2], t.z_F), (mp.I_xx, t.I_xxF), (mp.I_yy, t.I_yyF)):
        assert ours == pytest.approx(paper, rel=1e-6)
    assert abs(mp.cg[1]) < 1e-12
    assert all(m.mass >= 0 for m in frame.lumped_masses)


def test_fast_modes_match_the_study_build():
    frame, _ = calibration.design_frame(calibration.start_vector())
    omega, Phi = calibration.free_modes(frame)
    fe = structure.build(frame)
    np.testing.assert_allclose(omega, fe.omega, rtol=1e-9)
    overlap = np.abs(np.einsum("ik,ij,jk->k", Phi, fe.M, fe.Phi))
    np.testing.assert_allclose(overlap, 1.0, atol=1e-6)


def test_levels_and_hankel_values_match_the_study_pipeline():
    model = updating.study_plant()
    t = table1()
    np.testing.assert_allclose(calibration.baseline_levels(model), closedloop.vibration_levels(model.sys, t.omega0, t.F_z), rtol=1e-9)
    pipe = pipeline.prepare(model.sys, numbering.SET_I, t.omega0)
    np.testing.assert_allclose(calibration.modal_hsv(model, numbering.SET_I, calibration.HSV_INPUTS["hub_and_actuators"]),
                               pipe.hsv, rtol=1e-6)
    flexible = pipe.flexible[:, 1:]  # the actuators only
    np.testing.assert_allclose(calibration.modal_hsv(model, numbering.SET_I), hankel_singular_values(flexible), rtol=1e-6)


def test_rank_nodes_ties_by_node_number():
    levels = np.array([9.0, 1.0, 3.0, 3.0 * (1 + 1e-12), 2.0, 3.0])
    assert calibration.rank_nodes(levels) == [2, 3, 5, 4, 1]


def test_correction_is_bounded_and_keeps_the_order():
    update = updating.study_update()
    assert np.abs(update.correction).max() <= updating.MAX_CORRECTION + 1e-12
    assert np.all(np.diff(update.fuselage.omega) >= 0)
    raw = coupled.from_fe(structure.build())
    np.testing.assert_array_equal(np.argsort(raw.omega, kind="stable"), np.argsort(update.fuselage.omega, kind="stable"))
    with pytest.raises(ValueError, match="max_correction"):
        updating.update_modal_frequencies(raw, max_correction=-0.1)


def test_per_mode_damping_reaches_the_coupled_model():
    fe = structure.build()
    fuselage = coupled.from_fe(fe)
    assert fe.frame.modal_damping is not None
    np.testing.assert_array_equal(fuselage.zeta, fe.frame.modal_damping[:20])
    model = coupled.coupled_plant(fuselage)
    fuselage_block = model.C - model.table.C_i * model.mount_arms.T @ model.mount_arms
    np.testing.assert_allclose(np.diag(fuselage_block)[6:], 2 * fuselage.zeta * fuselage.omega, rtol=1e-12)
    uniform = coupled.coupled_plant(fuselage.with_damping(None))
    block = uniform.C - uniform.table.C_i * uniform.mount_arms.T @ uniform.mount_arms
    np.testing.assert_allclose(np.diag(block)[6:], 2 * table1().beta_F * fuselage.omega, rtol=1e-12)
    with pytest.raises(ValueError, match="zeta"):
        coupled.coupled_plant(fuselage, zeta=-np.ones(20))


def test_implied_mount_damping_is_below_table1():
    model = updating.study_plant()
    implied = calibration.implied_mount_damping(model)
    assert list(implied["mode"]) == [2, 3]  # the gearbox rotation modes (pairing rule of acsr_core.updating)
    assert np.all(implied["C_i_pure_mount"] < table1().C_i)


# --- the committed frame meets the targets claimed met ------------------------------------------

#: Targets the committed frame is claimed to meet (the calibration's report lists the rest as missed, with the
#: evidence of why); model_fit must agree. Table 2's damping ratios are met except modes 2, 3 (Table 1's C_i
#: gives them at least about C_i omega / (2 K_i)), 1 and 20.
CLAIMED = (
    "Table 1 m_F", "Table 1 x_F", "Table 1 z_F", "Table 1 I_xxF", "Table 1 I_yyF", "Table 1 y_F",
    *(f"Table 2 frequency {k}" for k in (1, 3, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 20)),
    *(f"Table 2 frequency {k} (raw FE modes)" for k in (1, 3, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 17, 18, 20)),
    *(f"Table 2 damping ratio {k}" for k in (*range(4, 20), 21, 22, 23)),
    *(f"Table 3 sigma_{k} (actuators)" for k in range(3, 7)),
    "largest final frequency correction", "mount nodes", "Effective-Independence locations",
    "Effective Independence keeps 39", "Effective Independence drops 33", "Effective Independence drops 38",
    "Effective Independence drops 12",
    "node 44 low (quietest third)", "node 64 low (quietest third)", "set I node 39 high (highest third)",
)


@pytest.fixture(scope="module")
def fit():
    return calibration.model_fit().set_index("datum")


def test_fit_table_columns(fit):
    assert list(fit.reset_index().columns) == ["datum", "source", "paper", "ours", "tolerance", "met"]
    assert fit.index.is_unique


@pytest.mark.parametrize("datum", CLAIMED)
def test_committed_frame_meets_claimed_target(fit, datum):
    assert fit.loc[datum, "met"], fit.loc[datum].to_dict()


# --- determinism ------------------------------------------------------------------------------


def test_calibration_is_deterministic_on_a_tiny_budget():
    tg = calibration.targets()
    lo, hi = calibration.bounds()
    x0 = np.clip(calibration.start_vector() + np.random.default_rng(7).normal(0, 0.2, lo.size), lo, hi)
    a = calibration.calibrate(x0, "actuators", iterations=1, tg=tg)
    b = calibration.calibrate(x0, "actuators", iterations=1, tg=tg)
    np.testing.assert_array_equal(a.x, b.x)
    assert a.cost == b.cost and a.iterations == 1
    assert a.cost <= 0.5 * float(np.sum(calibration.Objective(tg, "actuators")(x0) ** 2))
    with pytest.raises(ValueError, match="iterations"):
        calibration.calibrate(x0, iterations=0, tg=tg)
    with pytest.raises(ValueError, match="hsv_inputs"):
        calibration.calibrate(x0, hsv_inputs="everything", tg=tg)


# --- the modal feasibility study and the pairing rule ---------------------------------------------


def test_gearbox_sum_rules_hold_on_the_study_plant():
    # the moments the feasibility study rests on are exact for any fuselage: check them on ours
    model = updating.study_plant()
    t = model.table
    omega, p, amp, _ = calibration.coupled_participation(model)
    P0, P2, P4 = calibration._gearbox_sum_rules(t)
    fus = model.fuselage
    S = float(np.sum(fus.phi_z[fus.rows(fus.mount_nodes)].mean(axis=0) ** 2))
    np.testing.assert_allclose([p.sum(), p @ omega**2, p @ omega**4], [P0, P2, P4(S)], rtol=1e-8)
    assert omega.size == 23 and np.all(np.diff(omega) <= 0)


def test_modal_feasibility_table():
    table = calibration.modal_feasibility()
    assert list(table.columns) == ["item", "paper", "requirement", "possible", "ours", "ours_ok", "note"]
    row = table.set_index("item")
    # Table 1 and Table 2 alone allow the paper's gearbox level, but only through the mode at 3.70/rev
    assert row.loc["gearbox c.g. level (g), largest reachable", "possible"] >= 0.051
    assert "14" in row.loc["modes that can carry the gearbox level", "possible"]
    assert row.loc["gearbox heave share of mode 1 (17.3/rev)", "possible"] < 0.2


def test_pairing_rule_takes_the_rotation_modes_only():
    assert list(np.flatnonzero(updating.paper_table2().gearbox) + 1) == [2, 3]


@pytest.mark.parametrize("k", [2, 3])
def test_vertices_are_the_basic_feasible_solutions(k):
    """``_vertices`` against its definition: each k-subset of columns solved alone, kept where non-negative."""
    import itertools

    rng = np.random.default_rng(k)
    weights = np.vstack([np.ones(9), rng.uniform(0.5, 4.0, 9), rng.uniform(0.5, 4.0, 9) ** 2][:k])
    moments = weights @ rng.dirichlet(np.ones(9))
    expected = []
    for idx in itertools.combinations(range(9), k):
        sol = np.linalg.solve(weights[:, idx], moments)
        if np.all(sol >= -1e-15):
            p = np.zeros(9)
            p[list(idx)] = np.maximum(sol, 0.0)
            expected.append(p)
    got = calibration._vertices(weights, moments)
    assert got.shape == (len(expected), 9) and len(expected) > 0
    np.testing.assert_array_equal(got, np.array(expected))
    np.testing.assert_allclose(got @ weights.T, np.broadcast_to(moments, (len(got), k)), rtol=1e-10)
    assert calibration._vertices(weights, -moments).shape == (0, 9)  # no non-negative solution
