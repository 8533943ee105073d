"""``make chapter``: a chapter rerun headless with other parameters, into ``results/runs/<name>/`` (tools/run_chapter.py)."""

import re
import sys
from pathlib import Path

import nbformat
import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))
import run_chapter  # noqa: E402
import run_notebooks  # noqa: E402

NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_every_chapter_has_parameters_that_can_be_injected(path):
    nb = nbformat.read(path, as_version=4)
    params = run_chapter.parameters(nb)
    names = [p.name for p in params]
    assert names and len(names) == len(set(names)), names
    injected = run_chapter.inject(nb, {names[0]: None})
    cell = injected.cells[run_chapter.parameters_cell(nb) + 1]
    assert cell.metadata["tags"] == [run_chapter.INJECTED] and f"{names[0]} = None" in cell.source
    assert len(injected.cells) == len(nb.cells) + 1


def test_tuple_assignments_are_split():
    nb = nbformat.read(ROOT / "notebooks" / "05_controller.ipynb", as_version=4)
    params = {p.name: p for p in run_chapter.parameters(nb)}
    assert {"sensor_set", "order", "p", "c"} <= set(params)
    assert params["p"].default == "1.0" and params["sensor_set"].default == '"I"'


def test_values_are_literals_or_strings():
    assert run_chapter.parse_assignments(["sensor_set=II", "order=20", "x=None", "r=(0.9, 1.1)"]) == {
        "sensor_set": "II", "order": 20, "x": None, "r": (0.9, 1.1)}
    with pytest.raises(ValueError, match="name=value"):
        run_chapter.parse_assignments(["order"])


def test_a_bad_parameter_name_lists_the_valid_ones(capsys):
    assert run_chapter.main(["05_controller", "sensorset=II"]) == 2
    err = capsys.readouterr().err
    assert "no parameter 'sensorset'" in err
    for name in ("sensor_set", "order", "p", "c"):
        assert re.search(rf"\b{name} \(default", err), err
    assert run_chapter.main(["05_control"]) == 2
    assert "05_controller" in capsys.readouterr().err  # the valid chapters are listed


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Chapters 1 and 5 rerun with other parameters, into a results folder of the test's own."""
    results = tmp_path_factory.mktemp("results")
    model = run_chapter.run("01_model", {"n_shapes": 2}, results=results)
    controller = run_chapter.run("05_controller", {"sensor_set": "II", "order": 30}, results=results)
    return results, model, controller


@pytest.mark.slow
def test_runs_write_their_results_and_notebook_into_their_own_folder(runs):
    results, model, controller = runs
    assert model == results / "runs" / "01_model-n_shapes=2"
    assert controller.name == "05_controller-sensor_set=II-order=30"
    assert not list(results.glob("*.csv")), "a run wrote into the results folder itself"
    for name in ("fe_modes.csv", "baseline_levels.csv", "models/full_plant.npz", "models/modal_model.csv", "models/modal_model.mat"):
        assert (model / name).is_file(), name
    executed = nbformat.read(controller / "05_controller.ipynb", as_version=4)
    injected = [c for c in executed.cells if run_chapter.INJECTED in c.metadata.get("tags", [])]
    assert len(injected) == 1 and "order = 30" in injected[0].source
    assert any(c.get("outputs") for c in executed.cells if c.cell_type == "code"), "the saved notebook carries its outputs"
    assert 0 < run_notebooks.cells_seconds(executed) < 600  # the time make chapter reports
    with pytest.raises(ValueError, match="no recorded cell timings"):
        run_notebooks.cells_seconds(nbformat.read(run_notebooks.NOTEBOOKS / "05_controller.ipynb", as_version=4))
    with np.load(controller / "models" / "controller_set_II.npz") as k:
        assert int(k["order"]) == 30


@pytest.mark.slow
def test_modal_model_export(runs):
    _, model, _ = runs
    table = pd.read_csv(model / "models" / "modal_model.csv")
    with np.load(model / "models" / "modal_model.npz") as m:
        phi, frequency, nodes = m["Phi"], m["frequency"], m["node_ids"]
        assert m["A"].shape == (2 * frequency.size, 2 * frequency.size)
    assert phi.shape == (6 * nodes.size, frequency.size) == (384, 20)
    assert len(table) == phi.size and set(table.dof) == {"x", "y", "z", "rx", "ry", "rz"}
    row = table[(table["mode"] == 3) & (table.node == 33) & (table.dof == "z")].iloc[0]
    assert row["shape"] == pytest.approx(phi[6 * list(nodes).index(33) + 2, 2]) and row.frequency == pytest.approx(frequency[2])


@pytest.mark.slow
def test_the_python_control_recipe_of_the_book_closes_the_loop(runs, tmp_path, monkeypatch):
    """The code of book/use_elsewhere.md, run on the reruns' files, gives chapter 5's closed-loop levels."""
    from acsr_core.study import load
    from acsr_core.units import harmonic_acceleration_in_g

    _, model, controller = runs
    page = (ROOT / "book" / "use_elsewhere.md").read_text()
    recipe = re.search(r"```python\n(.*?)```", page, re.S).group(1).replace("controller_set_I", "controller_set_II")
    (tmp_path / "results" / "models").mkdir(parents=True)
    for source in (model / "models" / "full_plant.npz", model / "models" / "modal_model.npz", controller / "models" / "controller_set_II.npz"):
        (tmp_path / "results" / "models" / source.name).symlink_to(source)
    monkeypatch.chdir(tmp_path)
    scope: dict = {}
    exec(compile(recipe, "use_elsewhere.md", "exec"), scope)  # noqa: S102
    study = load()
    levels = pd.read_csv(controller / "levels_set_II.csv")
    np.testing.assert_allclose(harmonic_acceleration_in_g(scope["z"] * study.F_z, study.omega0), levels.controlled_g, rtol=1e-6)
