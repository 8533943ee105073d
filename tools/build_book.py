"""``make book``: the strict Jupyter Book build, incremental: ``python tools/build_book.py build book --all -W -n --keep-going``.

Runs the ``jupyter-book build`` command line (every option means what it means there,
``--path-output`` included), with three differences:

1. Before Sphinx, every notebook page is brought up to date by :func:`book_cache.run`: a page
   none of whose inputs changed is not executed again (its cached outputs and results files
   are used); the others run ``$BOOK_JOBS`` at a time (default 2), one line each. Sphinx then
   renders every page from that cache (``nb_execution_mode: cache``) and executes nothing.
   A failed page fails the build before Sphinx starts.
2. Sphinx reads and writes in ``$BOOK_JOBS`` processes and prints only its warnings. Its chunks of
   documents are interleaved, not runs of adjacent names: the API reference's pages, which take
   most of the reading, are then read in parallel. It reads in one chunk per process, and writes
   in four per process, so that the writing follows the main process's resolving of each chunk;
   ``$BOOK_JOBS`` processes write (Sphinx's own choice is one less).
   Its processes are forked from this one, which imports ``acsr_core`` for them while the pages run.
3. If nothing the book is built from changed since the last successful build (the pages'
   inputs, every file of the book and of ``tools/``, the options, and the results files that
   build produced), the book is up to date and nothing runs.

An empty ``_build`` folder (``make book-clean``) makes it the full build from nothing.
"""

from __future__ import annotations

import argparse
import hashlib
import importlib
import json
import os
import pkgutil
import sys
import threading
import time
from pathlib import Path

import book_cache

STAMP = ".acsr-build.json"


def _sha(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def inputs_key(book: Path, results: Path, argv: list[str]) -> str:
    """Everything the build reads but the files it produces: options, code, book, tools and the pages' results inputs."""
    h = hashlib.sha256(json.dumps([argv, str(results), book_cache.code_key()]).encode())
    book_cache.digest([p for p in sorted(book.iterdir()) if p.name != "_build"], root=book, h=h)
    book_cache.digest([book_cache.ROOT / "tools"], h=h)
    for name in sorted({n for names in book_cache.READS.values() for n in names}):
        h.update(name.encode() + (_sha(results / name).encode() if (results / name).is_file() else b"absent"))
    return h.hexdigest()


def up_to_date(stamp: dict, key: str, results: Path, html: Path) -> bool:
    """Whether the last successful build had these inputs and the files it produced are still there, unchanged."""
    return (stamp.get("key") == key and (html / "index.html").is_file()
            and all((results / n).is_file() and _sha(results / n) == sha for n, sha in stamp.get("produced", {}).items()))


def sphinx(argv: list[str], cache: Path, jobs: int) -> int:
    """``jupyter-book build`` with Sphinx in ``jobs`` processes, quiet, rendering the pages from ``cache``."""
    import jupyter_book.sphinx
    import sphinx.builders
    from jupyter_book.cli.main import main
    from sphinx.builders import Builder
    from sphinx.util.parallel import make_chunks

    def interleaved(per_process):
        """Sphinx's ``make_chunks``, but ``per_process * nproc`` chunks, each taking every n-th document."""
        def chunks(docnames, nproc, maxbatch=10):
            n = max(1, min(len(docnames), per_process * nproc))
            return [list(docnames[i::n]) for i in range(n)]
        return chunks

    def chunked(method, chunks, extra=0):
        def run(self, docnames, nproc):
            sphinx.builders.make_chunks = chunks
            try:
                return method(self, docnames, nproc + extra)
            finally:
                sphinx.builders.make_chunks = make_chunks
        return run

    # Reading: one chunk per process, all at once. Writing: the main process resolves a chunk before a
    # process can write it, so smaller chunks let the writing start early and follow the resolving.
    # Sphinx writes in one process less than it was given, leaving one to the main process's resolving;
    # that takes half as long as the writing here, so ``jobs`` processes write.
    Builder._read_parallel = chunked(Builder._read_parallel, interleaved(1))
    Builder._write_parallel = chunked(Builder._write_parallel, interleaved(4), extra=1)

    original = jupyter_book.sphinx.build_sphinx

    def build_sphinx(*args, confoverrides=None, **kwargs):
        overrides = {**(confoverrides or {}), "nb_execution_mode": "cache", "nb_execution_cache_path": str(cache)}
        return original(*args, confoverrides=overrides, **{**kwargs, "jobs": jobs, "quiet": True})

    # jupyter_book.cli.main imports build_sphinx inside its build command, so this one is used
    jupyter_book.sphinx.build_sphinx = build_sphinx
    try:
        main(args=argv, prog_name="jupyter-book", standalone_mode=False)
    except SystemExit as done:
        return int(done.code or 0)
    return 0


def _import_for_sphinx() -> None:
    """Import what Sphinx will: every module of ``acsr_core`` (the API pages' autodoc) and Jupyter Book's command line.

    Run while the pages execute, in this process: Sphinx's reading processes are forked from it
    and find them imported, instead of importing them (4 s) in each process.
    """
    package = importlib.import_module("acsr_core")
    for module in pkgutil.walk_packages(package.__path__, "acsr_core."):
        importlib.import_module(module.name)
    importlib.import_module("jupyter_book.cli.main")


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("command")
    parser.add_argument("path_source")
    parser.add_argument("--path-output")
    known, _ = parser.parse_known_args(argv)
    if known.command != "build":
        from jupyter_book.cli.main import main as jupyter_book

        return jupyter_book(args=argv, prog_name="jupyter-book")
    from acsr_core.study.io import results_dir

    start, jobs = time.perf_counter(), int(os.environ.get("BOOK_JOBS", "2"))
    book, results = Path(known.path_source).resolve(), results_dir()
    build = Path(known.path_output or book).resolve() / "_build"
    cache = build / ".jupyter_cache"
    stamp_path, key = build / STAMP, inputs_key(book, results, argv)
    stamp = json.loads(stamp_path.read_text()) if stamp_path.is_file() else {}
    if up_to_date(stamp, key, results, build / "html"):
        print(f"book: up to date, nothing it is built from has changed ({build / 'html' / 'index.html'})")
        return 0
    if not cache.is_dir():  # from nothing, every page runs: their workers import meanwhile
        book_cache.start_workers()
    build.mkdir(parents=True, exist_ok=True)
    stamp_path.write_text(json.dumps({**stamp, "key": None}))  # not up to date until this build succeeds; what it produced stays known

    import yaml

    timeout = yaml.safe_load((book / "_config.yml").read_text()).get("execute", {}).get("timeout", 900)
    print(f"pages ({jobs} at a time; a page runs only if one of its inputs changed):", flush=True)
    pages = book_cache.pages(book)
    preload = threading.Thread(target=_import_for_sphinx, daemon=True)
    preload.start()
    outcomes = book_cache.run(pages, results, cache, jobs, timeout)
    preload.join()
    failed = [o.docname for o in outcomes if o.status == "failed"]
    ran = sum(o.status == "executed" for o in outcomes)
    print(f"pages: {ran} executed, {len(outcomes) - ran - len(failed)} cached, {len(failed)} failed "
          f"({time.perf_counter() - start:.0f} s)", flush=True)
    if failed:
        print(f"book: not built, these failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    produced = {name for o in outcomes if o.docname in {p.docname for p in pages} for name in o.files}
    if stamp.get("results") == str(results):  # what the last build produced and no page writes now is gone
        for name in sorted(set(stamp.get("produced", {})) - produced - {"claims.csv"}):
            (results / name).unlink(missing_ok=True)

    status = sphinx(argv, cache, jobs)
    if status == 0:
        produced = {n: _sha(results / n) for n in sorted(produced | {"claims.csv"}) if (results / n).is_file()}
        stamp_path.write_text(json.dumps({"key": inputs_key(book, results, argv), "results": str(results), "produced": produced}))
        print(f"book: built in {time.perf_counter() - start:.0f} s ({build / 'html' / 'index.html'})")
    return status


if __name__ == "__main__":
    status = main(sys.argv[1:])
    # Everything is written and closed. The interpreter's teardown (freeing Sphinx's environment, the
    # doctrees and every module, a second of one core after each build) is skipped.
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)
