"""The page cache (``tools/book_cache.py``) on a tiny book: a page runs again exactly when one of its inputs changed.

Its inputs: its code, the code key (``acsr_core/``, ``data/``, the lock, ...) and the results
files it declares. What it writes to the results folder comes back from the cache.
"""

import multiprocessing.forkserver
import os
import sys
from pathlib import Path

import nbformat
import pytest
from jupyter_cache import get_cache

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))
import book_cache  # noqa: E402

pytestmark = pytest.mark.slow

#: Page ``a`` writes a table (and fails where ``TINY_FAIL`` is set); page ``b`` lists the results it can see.
CODE = {
    "a": "import os\nassert 'TINY_FAIL' not in os.environ\n"
         "open(os.path.join(os.environ['ACSR_RESULTS'], 'from_a.csv'), 'w').write('x\\n1\\n')",
    "b": "import os\nprint(sorted(os.listdir(os.environ['ACSR_RESULTS'])))",
}


def _write(book: Path, name: str, code: str, prose: str = "") -> None:
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_markdown_cell(f"# Page {name}\n\n{prose}"), nbformat.v4.new_code_cell(code)])
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(nb, book / f"{name}.ipynb")


@pytest.fixture
def book(tmp_path, monkeypatch):
    book = tmp_path / "book"
    book.mkdir()
    (book / "_config.yml").write_text((ROOT / "book" / "_config.yml").read_text())
    (book / "_toc.yml").write_text("format: jb-book\nroot: intro\nchapters:\n  - file: a\n  - file: b\n")
    (book / "intro.md").write_text("# Tiny\n")
    for name, code in CODE.items():
        _write(book, name, code)
    monkeypatch.setattr(book_cache, "READS", {"b": ("input.csv",)})
    return book


def _run(book: Path, results: Path) -> dict:
    outcomes = book_cache.run(book_cache.pages(book), results, book.parent / "cache", jobs=2, log=lambda *a, **k: None, warm=())
    assert multiprocessing.forkserver._forkserver._forkserver_pid is None  # the workers' fork server stopped and reaped
    return {o.docname: o.status for o in outcomes}


def test_workers_started_before_the_run_are_the_ones_it_uses_and_stops(book, tmp_path):
    book_cache.start_workers(warm=())  # as make book does from nothing, before it reads the pages
    server = multiprocessing.forkserver._forkserver._forkserver_pid
    os.kill(server, 0)  # running before any page is asked for
    assert _run(book, tmp_path / "results") == {"a": "executed", "b": "executed"}
    with pytest.raises(ProcessLookupError):  # the run's workers came from it, and it was stopped and reaped with them
        os.kill(server, 0)


def _seen_by_b(book: Path, cache: Path) -> str:
    b = next(p for p in book_cache.pages(book) if p.docname == "b")
    store = get_cache(str(cache))
    return store.get_cache_bundle(store.match_cache_notebook(b.nb).pk).nb.cells[0].outputs[0]["text"].strip()  # code cells only


def test_a_page_runs_again_exactly_when_an_input_changed(book, tmp_path, monkeypatch):
    results, cache = tmp_path / "results", tmp_path / "cache"
    assert _run(book, results) == {"a": "executed", "b": "executed"}
    written = (results / "from_a.csv").read_bytes()

    fresh = tmp_path / "fresh"  # nothing changed: nothing runs, and what a wrote comes back
    assert _run(book, fresh) == {"a": "cached", "b": "cached"}
    assert (fresh / "from_a.csv").read_bytes() == written

    _write(book, "a", CODE["a"], prose="A sentence more.")  # prose: no output changes
    assert _run(book, results) == {"a": "cached", "b": "cached"}

    _write(book, "a", CODE["a"] + "\nprint('more')")  # a's code
    assert _run(book, results) == {"a": "executed", "b": "cached"}

    (results / "input.csv").write_text("x\n1\n")  # a results file b declares; b sees it, and nothing else
    (results / "undeclared.csv").write_text("x\n2\n")
    assert _run(book, results) == {"a": "cached", "b": "executed"}
    assert _seen_by_b(book, cache) == "['input.csv']"

    monkeypatch.setattr(book_cache, "code_key", lambda: "other code")  # acsr_core, data, the lock, ...
    assert _run(book, results) == {"a": "executed", "b": "executed"}

    # a's record no longer matches its inputs, and a fails on them: myst-nb must find no record to render
    monkeypatch.setattr(book_cache, "code_key", lambda: "yet other code")
    monkeypatch.setenv("TINY_FAIL", "1")
    outcomes = book_cache.run(book_cache.pages(book), results, cache, jobs=2, log=lambda *a, **k: None, warm=())
    failed = next(o for o in outcomes if o.docname == "a")
    assert failed.status == "failed" and "AssertionError" in failed.error
    with pytest.raises(KeyError):
        get_cache(str(cache)).match_cache_notebook(book_cache.pages(book)[0].nb)


def test_schedule_starts_the_long_pages_after_the_first_two_unless_a_last_run_tells():
    """From nothing: the book's order with :data:`book_cache.LONG` after its first two; else longest first by the last run."""
    names = ["p1", "p2", "p3", "p4", *book_cache.LONG, "p5"]
    pages = [book_cache.Page(name, Path(f"{name}.ipynb"), None) for name in names]
    assert [p.docname for p in book_cache.schedule(pages, lambda page: 0.0)] == ["p1", "p2", *book_cache.LONG, "p3", "p4", "p5"]
    seconds = {name: float(i) for i, name in enumerate(names)}
    assert [p.docname for p in book_cache.schedule(pages, lambda page: seconds[page.docname])] == names[::-1]


def test_the_long_pages_are_pages_of_the_book():
    """A renamed chapter would drop out of :data:`book_cache.LONG` silently: the build would only be slower."""
    assert set(book_cache.LONG) <= {page.docname for page in book_cache.pages(ROOT / "book")}
