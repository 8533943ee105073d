"""The notebooks: committed clean, parameterised, and each runs headless without error.

The runs come from the book's page cache (``tools/book_cache.py``) when a notebook's inputs
match its record there, as after ``make book``; the others run, and are cached for the book.
"""

import json
import os
import shutil
import sys
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

import nbformat
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))
import book_cache  # noqa: E402
import run_notebooks  # noqa: E402
import warm_kernel  # noqa: E402

NOTEBOOKS = sorted((ROOT / "notebooks").glob("*.ipynb"))
BOOK = ROOT / "book"
CACHE = BOOK / "_build" / ".jupyter_cache"  # make book's
JOBS = int(os.environ.get("BOOK_JOBS", "2"))


def test_there_are_notebooks():
    assert NOTEBOOKS, "no notebooks found under notebooks/"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_committed_without_outputs(path):
    nb = json.loads(path.read_text())
    dirty = [i for i, c in enumerate(nb["cells"]) if c["cell_type"] == "code" and (c.get("outputs") or c.get("execution_count"))]
    assert not dirty, f"{path.name}: cells {dirty} carry outputs or execution counts; clear them before committing"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_first_code_cell_holds_the_parameters(path):
    nb = nbformat.read(path, as_version=4)
    first = next(c for c in nb.cells if c.cell_type == "code")
    assert "parameters" in first.metadata.get("tags", []), f"{path.name}: first code cell is not tagged 'parameters'"


@pytest.fixture(scope="session")
def results(tmp_path_factory):
    return tmp_path_factory.mktemp("results")


@pytest.fixture(scope="session")
def executed(results):
    """Every notebook run (or taken from the cache) into ``results``, given the results files the book's build gives it."""
    from acsr_core.study import io

    pages = book_cache.pages(BOOK, [f"notebooks/{path.stem}" for path in NOTEBOOKS])
    for name in {n for page in pages for n in book_cache.READS.get(page.docname, ())}:
        if (io.results_dir() / name).is_file():  # the same inputs as make book: the same key, one record
            shutil.copyfile(io.results_dir() / name, results / name)
    return {outcome.docname: outcome for outcome in book_cache.run(pages, results, CACHE, JOBS)}


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs(path, executed):
    outcome = executed[f"notebooks/{path.stem}"]
    assert outcome.status in ("executed", "cached"), outcome.error  # the error names the cell


@pytest.mark.slow
def test_only_an_edited_notebook_runs_again(executed, results, tmp_path):
    """In a copy of the book with one notebook's code edited, that notebook runs again and every other one is cached."""
    book = tmp_path / "book"
    shutil.copytree(BOOK, book, ignore=shutil.ignore_patterns("_build"))  # notebooks/ copied, not linked
    edited = book / "notebooks" / "98_numerical_health.ipynb"
    nb = nbformat.read(edited, as_version=4)
    nb.cells.append(nbformat.v4.new_code_cell("edited = True"))
    nbformat.write(nb, edited)
    shutil.copytree(CACHE, tmp_path / "cache")  # the book's own cache stays as it is
    pages = book_cache.pages(book, [f"notebooks/{path.stem}" for path in NOTEBOOKS])
    outcomes = book_cache.run(pages, results, tmp_path / "cache", JOBS)
    assert {o.docname: o.status for o in outcomes if o.status != "cached"} == {"notebooks/98_numerical_health": "executed"}


@pytest.mark.slow
def test_kernel_is_the_environments_own(tmp_path):
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("import sys; print(sys.prefix)")])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    path = tmp_path / "prefix.ipynb"
    nbformat.write(nb, path)
    out = run_notebooks.execute(path).cells[0].outputs[0]["text"].strip()
    assert Path(out).resolve() == Path(sys.prefix).resolve()


def _notebook(path: Path, *sources: str) -> nbformat.NotebookNode:
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(source) for source in sources])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(nb, path)
    return nbformat.read(path, as_version=4)


def _outputs(nb) -> list:
    return [json.loads(json.dumps(cell.outputs, sort_keys=True)) for cell in nb.cells]


@pytest.mark.slow
def test_a_forked_kernel_runs_a_page_as_a_launched_one(tmp_path, monkeypatch):
    """warm_kernel: a launched kernel's outputs (text, a figure, a table), folder, sys.path and environment; no page sees another's state."""
    path = tmp_path / "page.ipynb"
    cells = ("import os, sys\nprint(os.getcwd(), os.environ.get('ACSR_PROBE'), [p for p in sys.path if 'tools' in p])",
             "import matplotlib.pyplot as plt\nimport numpy as np\nplt.plot(np.arange(5) ** 2)\nplt.show()",
             "import pandas as pd\npd.DataFrame({'a': [1.5, 2.0]}).style.format(precision=1).hide().to_html(table_uuid='t')",
             "print(hasattr(np, 'left_by_a_page'))\nnp.left_by_a_page = True")
    monkeypatch.setenv("ACSR_PROBE", "set")
    launched = run_notebooks.execute(path, nb=_notebook(path, *cells))
    monkeypatch.delenv("ACSR_PROBE")
    broken = _notebook(tmp_path / "broken.ipynb", "x = 1", "1 / 0")
    # as in book_cache.run: a fresh worker, warmed once, runs one page after another
    with ProcessPoolExecutor(1, mp_context=get_context("spawn"), initializer=warm_kernel.warm,
                             initargs=(("numpy", "matplotlib.pyplot", "pandas"),)) as worker:
        forked = [worker.submit(warm_kernel.execute, path, _notebook(path, *cells), 60, {"ACSR_PROBE": "set"}).result() for _ in range(2)]
        with pytest.raises(RuntimeError, match=r"broken.ipynb: cell 1 failed(.|\n)*ZeroDivisionError"):
            worker.submit(warm_kernel.execute, tmp_path / "broken.ipynb", broken, 60, {}).result()
    assert _outputs(forked[0]) == _outputs(launched) == _outputs(forked[1])  # the second page does not see the first's numpy
    assert launched.cells[0].outputs[0]["text"] == f"{tmp_path} set []\n" and "image/png" in launched.cells[1].outputs[0]["data"]
    assert launched.cells[3].outputs[0]["text"] == "False\n"


def test_warming_a_process_that_has_imported_matplotlib_is_refused(monkeypatch):
    """Its figures would not reach the page: matplotlib chose its backend before the kernel's was set."""
    pytest.importorskip("matplotlib")
    monkeypatch.delenv("MPLBACKEND", raising=False)
    with pytest.raises(RuntimeError, match="matplotlib is already imported"):
        warm_kernel.warm(())


def test_a_failing_cell_is_named(tmp_path):
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("x = 1"), nbformat.v4.new_code_cell("1 / 0")])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    path = tmp_path / "broken.ipynb"
    nbformat.write(nb, path)
    with pytest.raises(RuntimeError, match=r"broken.ipynb: cell 1 failed(.|\n)*ZeroDivisionError"):
        run_notebooks.execute(path)


#: Claims the ledger marks reproduced (or qualitatively) on the study's model: a regression fails here.
REPRODUCED = {"C06"}
QUALITATIVE = {"C15", "C18"}
#: The calibration inputs and the claim the paper's own numbers contradict keep their status whatever the model.
CALIBRATION = {"C01", "C02", "C03", "C04", "C05", "C09", "C10", "C24"}
INCONSISTENT = {"C23"}


@pytest.mark.slow
def test_claims_hold(results, executed):
    """After every notebook ran (above, same results folder): judge the claims again from the results."""
    from acsr_core.data import paper_table
    from acsr_core.study import ledger

    claims = ledger.ledger(paper_table("claims"), results).set_index("id")
    for claim in sorted(REPRODUCED):
        assert claims.loc[claim, "status"] == ledger.REPRODUCED, (claim, claims.loc[claim, "reproduced_value"])
    for claim in sorted(QUALITATIVE):
        assert claims.loc[claim, "status"] in (ledger.REPRODUCED, ledger.QUALITATIVE), (claim, claims.loc[claim, "reproduced_value"])
    assert {c for c in claims.index if claims.loc[c, "status"] == ledger.CALIBRATION} == CALIBRATION
    assert {c for c in claims.index if claims.loc[c, "status"] == ledger.INCONSISTENT} == INCONSISTENT
