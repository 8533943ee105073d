"""The strict book build, on a tiny throw-away book that uses the real configuration.

A cell error must fail the build, a clean book must build, and the built HTML
must load nothing from outside (scripts, stylesheets, fonts, MathJax). ``make book``'s
build (``tools/build_book.py``) runs the pages itself, one line each, and Sphinx
renders them from its cache.
"""

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest
from jupyter_cache import get_cache

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))
import check_offline  # noqa: E402

JUPYTER_BOOK = Path(sys.executable).parent / "jupyter-book"

pytestmark = pytest.mark.slow


def _tiny_book(path: Path, second_cell: str) -> Path:
    for name in ("_config.yml", "references.bib"):
        shutil.copy(ROOT / "book" / name, path / name)
    shutil.copytree(ROOT / "book" / "_ext", path / "_ext")
    (path / "_toc.yml").write_text("format: jb-book\nroot: intro\nchapters:\n  - file: chapter\n")
    (path / "intro.md").write_text("# Tiny\n\nAn equation, $T_{zw} = T_1 - T_2 \\bar Q T_3$, typeset offline.\n")
    nb = nbformat.v4.new_notebook(
        cells=[
            nbformat.v4.new_markdown_cell("# Chapter\n\n$$\\sigma_1 \\ge \\sigma_2$$"),
            nbformat.v4.new_code_cell("x = 2"),
            nbformat.v4.new_code_cell(second_cell),
        ]
    )
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(nb, path / "chapter.ipynb")
    return path


def _build(book: Path) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(JUPYTER_BOOK), "build", str(book), "--all", "-W", "-n", "--keep-going"],
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_clean_book_builds_and_reads_offline(tmp_path):
    book = _tiny_book(tmp_path, "print(x * 21)")
    result = _build(book)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    html = book / "_build" / "html"
    assert check_offline.external_loads(html) == []
    assert check_offline.mathjax_is_bundled(html)


def test_make_books_build_runs_each_page_once_and_renders_it_from_the_cache(tmp_path):
    book = _tiny_book(tmp_path, "print(x * 21)")
    cmd = [sys.executable, str(ROOT / "tools" / "build_book.py"), "build", str(book), "--all", "-W", "-n", "--keep-going"]
    env = {**os.environ, "ACSR_RESULTS": str(tmp_path / "results")}
    first = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stdout[-3000:] + first.stderr[-3000:]
    assert re.search(r"^  chapter +executed +[0-9.]+ s$", first.stdout, re.MULTILINE), first.stdout
    assert "without encryption" not in first.stdout + first.stderr  # kernels over IPC
    assert ">42<" in (book / "_build" / "html" / "chapter.html").read_text().replace("\n", "")
    records = get_cache(str(book / "_build" / ".jupyter_cache")).list_cache_records()
    assert records and all("inputs" in r.data for r in records)  # stored by book_cache: myst-nb executed nothing itself
    second = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=300)
    assert second.returncode == 0 and "up to date" in second.stdout, second.stdout


def test_cell_error_fails_the_build(tmp_path):
    book = _tiny_book(tmp_path, "1 / 0")
    result = _build(book)
    assert result.returncode != 0
    assert "ZeroDivisionError" in result.stdout + result.stderr


def test_offline_check_catches_an_external_script(tmp_path):
    (tmp_path / "page.html").write_text(
        '<html><head><script src="https://cdn.example.org/x.js"></script>'
        '<link rel="stylesheet" href="//fonts.example.org/f.css"></head>'
        '<body><a href="https://example.org">a link is fine</a></body></html>'
    )
    (tmp_path / "s.css").write_text("@font-face { src: url('https://fonts.example.org/a.woff2'); }")
    problems = check_offline.external_loads(tmp_path)
    assert len(problems) == 3, problems


def test_every_module_is_on_exactly_one_api_page():
    """The API reference's pages (book/_ext/acsr_book.API_PAGES) document each acsr_core module once, the unlisted ones on the last page."""
    import pkgutil

    import acsr_core

    sys.path.insert(0, str(ROOT / "book" / "_ext"))
    import acsr_book

    pages = [name for page in acsr_book.API_PAGES for name in acsr_book.api_modules(page)]
    found = {m.name for m in pkgutil.walk_packages(acsr_core.__path__, "acsr_core.") if not m.name.split(".")[-1].startswith("_")}
    assert sorted(pages) == sorted(found) and len(pages) == len(set(pages))
    with pytest.raises(Exception, match="unknown page 'nowhere'"):
        acsr_book.api_modules("nowhere")


def test_the_summary_made_in_a_forked_process_is_the_one_made_in_place(monkeypatch):
    """The first page's summary is made in a process forked when Sphinx has read the book; the page gets its text, or its error."""
    from types import SimpleNamespace

    from docutils import nodes

    sys.path.insert(0, str(ROOT / "book" / "_ext"))
    import acsr_book

    monkeypatch.setattr(acsr_book, "_claims", lambda: "claims")
    monkeypatch.setattr(acsr_book, "_summary_html", lambda claims, uri: f"<p>{claims} pid {os.getpid()} ledger {uri}</p>")
    app = SimpleNamespace(builder=SimpleNamespace(format="html", get_relative_uri=lambda doc, target: f"{target}.html"))
    env = SimpleNamespace(metadata={"intro": {"acsr-summary": True}, "other": {}})

    def rendered(docname):
        doctree = nodes.document(None, None)
        doctree += acsr_book.summary_block()
        acsr_book._render_summary(app, doctree, docname)
        return doctree.astext()

    acsr_book._start_summaries(app, env)
    assert list(acsr_book._SUMMARIES) == ["intro"]
    forked = rendered("intro")
    assert forked.startswith("<p>claims pid ") and f"pid {os.getpid()} " not in forked and forked.endswith("ledger ledger.html</p>")
    assert rendered("intro") == f"<p>claims pid {os.getpid()} ledger ledger.html</p>"  # not started: made in place

    def fails(claims, uri):
        raise FileNotFoundError("results/levels_set_I.csv")

    monkeypatch.setattr(acsr_book, "_summary_html", fails)
    acsr_book._start_summaries(app, env)
    with pytest.raises(Exception, match="summary of intro failed: FileNotFoundError: results/levels_set_I.csv"):
        rendered("intro")
    acsr_book._start_summaries(app, env)
    acsr_book._stop_summaries(app, None)  # a page not written is not waited for
    assert not acsr_book._SUMMARIES
