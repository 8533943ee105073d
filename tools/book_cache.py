"""The book's page cache: a page is executed only when one of its inputs changed.

``tools/build_book.py`` (``make book``) and the notebook tests (``make test``) pass every page
of the book through :func:`run` before Sphinx reads it. A page's inputs, all in its key:

- its code cells and kernel: jupyter-cache's hash of the notebook, the one myst-nb looks up
  when it renders the page (a prose edit changes no output and runs nothing);
- the code and data it can import or read, :data:`CODE` (``acsr_core/``, ``data/``, the lock,
  ...), and the Python version: :func:`code_key`, stored with the page's record;
- the results files it declares that it reads, :data:`READS`, by content.

A page runs with ``ACSR_RESULTS`` set to a folder of its own that holds only its declared
results files, so it cannot read anything its key does not cover. What it writes there is
stored with its record (jupyter-cache artifacts) and copied into the results folder; a hit
copies the same files back, so ``results/`` is the same after a cached build as after a clean
one. A record whose key no longer matches is removed before the page runs again, so myst-nb
never finds outputs that the current inputs would not give.
"""

from __future__ import annotations

import filecmp
import hashlib
import os
import platform
import shutil
import sys
import tempfile
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from multiprocessing import get_context
from pathlib import Path

import warm_kernel  # first: it keeps jsonschema's slowest import out of every process that reads a notebook

ROOT = Path(__file__).resolve().parent.parent

#: What every page may import or read besides its own code: the package, its data, the
#: benchmarks (chapter 13 imports ``benchmarks.scale``; the performance page shows their
#: output), the SLICOT models they read, the environment (the lock) and this machinery.
CODE = ("acsr_core", "data", "benchmarks", "tests/data", "environment.lock", "pyproject.toml",
        "tools/book_cache.py", "tools/run_notebooks.py", "tools/warm_kernel.py", "tools/warm_server.py")

#: The quick benchmark's tables (``python -m benchmarks --quick``), which the build writes when
#: they are missing or were measured on other code.
BENCH = ("bench.csv", "bench_accuracy.csv", "bench_environment.csv")

#: The results files a page reads (by docname). Each is part of the page's key, and only
#: these are in the folder the page runs with.
READS = {
    "notebooks/13_scale": ("scale_study.csv",),
    "performance": (*BENCH, "bench_build.csv", "bench_build_speed.csv", "bench_build_speed_ratios.csv"),
}


def _files(path: Path):
    if path.is_file():
        yield path
    elif path.is_dir():
        yield from sorted(p for p in path.rglob("*") if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc")


def digest(paths, root: Path = ROOT, h=None) -> str:
    """SHA-256 over the names (relative to ``root``) and bytes of every file under ``paths``."""
    h = h or hashlib.sha256()
    for path in paths:
        for f in _files(Path(path)):
            h.update(f.relative_to(root).as_posix().encode() + b"\0" + hashlib.sha256(f.read_bytes()).digest())
    return h.hexdigest()


def code_key() -> str:
    """The hash of :data:`CODE`, the Python version and the processor: what every page's outputs depend on besides its own code."""
    machine = f"{sys.version} {platform.machine()} {os.environ.get('OPENBLAS_CORETYPE', '')}"  # BLAS kernels differ by processor
    return digest((ROOT / name for name in CODE), h=hashlib.sha256(machine.encode()))


def page_key(docname: str, code: str, results: Path) -> str:
    """``code`` and the content of each results file ``docname`` reads (:data:`READS`; absent counts too)."""
    h = hashlib.sha256(code.encode())
    for name in READS.get(docname, ()):
        f = results / name
        h.update(name.encode() + b"\0" + (hashlib.sha256(f.read_bytes()).digest() if f.is_file() else b"absent"))
    return h.hexdigest()


@dataclass
class Page:
    """A page of the book that is a notebook: its docname, source file and notebook as myst-nb reads it."""

    docname: str
    path: Path
    nb: object


@dataclass
class Outcome:
    """What became of one page (or of the quick benchmark): ``cached``, ``executed`` or ``failed``."""

    docname: str
    status: str
    seconds: float
    files: tuple = ()
    error: str = ""


def pages(book: Path, docnames=None) -> list[Page]:
    """The book's pages that are notebooks (``.ipynb`` and MyST-NB ``.md``), in the order of its ``_toc.yml`` (or of ``docnames``).

    Read as myst-nb reads them under the book's ``_config.yml`` (MyST extensions; every
    kernel name aliased to ``python3``), so that their hash is the one myst-nb looks up.
    """
    import yaml
    from myst_nb.core.config import NbParserConfig
    from myst_nb.core.read import create_nb_reader
    from myst_parser.config.main import MdParserConfig
    from sphinx_external_toc.parsing import parse_toc_yaml

    config = yaml.safe_load((book / "_config.yml").read_text())
    md_config = MdParserConfig(enable_extensions=set(config.get("parse", {}).get("myst_enable_extensions", ())))
    found = []
    for docname in parse_toc_yaml(book / "_toc.yml") if docnames is None else docnames:
        path = next((p for p in (book / f"{docname}.ipynb", book / f"{docname}.md") if p.is_file()), None)
        text = path.read_text(encoding="utf-8") if path else ""
        reader = path and create_nb_reader(str(path), md_config, NbParserConfig(), text)
        if reader:
            nb = reader.read(text)
            if "kernelspec" in nb.metadata:
                nb.metadata.kernelspec.name = "python3"  # _config.yml: nb_kernel_rgx_aliases {".*": python3}
            found.append(Page(docname, path, nb))
    return found


def _match(cache, nb):
    try:
        return cache.match_cache_notebook(nb)
    except KeyError:
        return None


def _copy(source: Path, target: Path) -> None:
    """Copy a file into place atomically (a reader sees the old or the new file, never a part), unless it is already there."""
    if target.is_file() and filecmp.cmp(source, target, shallow=False):
        return
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
    shutil.copyfile(source, tmp)
    os.replace(tmp, target)


#: Set in every worker before it imports anything: one BLAS thread, as ``make`` sets it (the results are bit-for-bit repeatable).
THREADS = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}


def _execute(path: str, nb_json: str, results: str, timeout: int, environ: dict):
    """In a worker process: execute a page with ``environ`` and ``ACSR_RESULTS=results``; (executed notebook or None, seconds, error)."""
    import nbformat

    start = time.perf_counter()
    try:
        nb = warm_kernel.execute(Path(path), nbformat.reads(nb_json, as_version=4), timeout, {**environ, "ACSR_RESULTS": results})
    except Exception as error:  # a failing cell, a kernel that died, a time-out: reported, never cached
        return None, time.perf_counter() - start, str(error)
    return nbformat.writes(nb), time.perf_counter() - start, ""


def _quick_benchmark(results: str, environ: dict):
    """In a worker process: ``python -m benchmarks --quick`` into ``results``; (None, seconds, error).

    It runs in a process forked from the worker, which has imported what it needs (3 s less than
    a new interpreter); the worker itself stays as it was.
    """
    start = time.perf_counter()
    with tempfile.TemporaryFile() as output:
        child = os.fork()
        if child == 0:  # nothing in this branch may return into the worker
            status = 1
            try:
                os.dup2(output.fileno(), 1)
                os.dup2(output.fileno(), 2)
                os.chdir(ROOT)
                sys.path.insert(0, str(ROOT))
                os.environ.update({**environ, "ACSR_RESULTS": results})
                from benchmarks.__main__ import main

                status = main(["--quick"])
            except BaseException:
                traceback.print_exc()
            finally:
                sys.stdout.flush()
                sys.stderr.flush()
                os._exit(status)
        _, status = os.waitpid(child, 0)
        output.seek(0)
        text = output.read().decode(errors="replace")
    return None, time.perf_counter() - start, (text[-3000:] or f"wait status {status}") if status else ""


def bench_is_current(results: Path, code: str) -> bool:
    """Whether the benchmark tables in ``results`` exist and were measured on this code (their ``code`` item)."""
    environment = results / "bench_environment.csv"
    return all((results / name).is_file() for name in BENCH) and f"code,{code}" in environment.read_text().splitlines()


def _stored(page: Page, executed):
    """The page's own notebook with the executed outputs: what jupyter-cache hashes is exactly what myst-nb will look up."""
    import copy

    stored = copy.deepcopy(page.nb)
    stored.metadata["language_info"] = executed.metadata.get("language_info", {})
    ran = iter(c for c in executed.cells if c.cell_type == "code")
    for cell in stored.cells:
        if cell.cell_type == "code":
            done = next(ran)
            cell.outputs, cell.execution_count = done.outputs, done.execution_count
    return stored


#: The longest pages: in a build from nothing they start right after the book's first two (:func:`schedule`).
#: They need no other page's work but the model those build (what chapter 11 shares with chapters 9
#: and 12, its sets' disk margins, it then computes first).
LONG = ("notebooks/14_controller_comparison", "notebooks/15_reduction_for_control", "notebooks/11_best_sensors")


def schedule(pages_: list[Page], expected) -> list[Page]:
    """The order in which ``pages_`` are started: longest first by ``expected(page)``, the seconds of its last run.

    In a build from nothing no page has a last run. Then the book's order, except that the
    :data:`LONG` pages come right after its first two: in the book's order the build ended with
    one of them running alone, one core idle. A worker takes one only when one of the first two
    has finished, so the model is built once.
    """
    seconds = {page.docname: expected(page) for page in pages_}  # once per page
    if any(seconds.values()):
        return sorted(pages_, key=lambda page: seconds[page.docname], reverse=True)
    late = [page for page in pages_ if page.docname not in LONG]
    return late[:2] + [page for page in pages_ if page.docname in LONG] + late[2:]


def run(pages_: list[Page], results: Path, cache_path: Path, jobs: int = 2, timeout: int = 900, log=print,
        warm=warm_kernel.WARM) -> list[Outcome]:
    """Bring every page's record in the cache at ``cache_path`` up to date and its results files into ``results``.

    A page whose record matches its key (:func:`page_key`) has its files copied back; every
    other page is executed, ``jobs`` at a time, in the order of :func:`schedule`, and cached if
    it succeeded. The pages run on kernels forked from ``jobs`` worker processes that have
    imported ``warm`` (:mod:`warm_kernel`), themselves forked from a fresh process (multiprocessing's
    fork server) that imported it once. If a page reads the quick benchmark's tables and they
    are not current (:func:`bench_is_current`), the benchmark runs first. One line per page is logged.
    """
    import nbformat
    from jupyter_cache import get_cache
    from jupyter_cache.base import CacheBundleIn
    from jupyter_cache.cache.main import NbArtifacts

    results.mkdir(parents=True, exist_ok=True)
    cache, code = get_cache(str(cache_path)), code_key()
    outcomes, running = [], {}
    after_bench = [p for p in pages_ if set(READS.get(p.docname, ())) & set(BENCH)]
    first = [p for p in pages_ if p not in after_bench]
    records = {page.docname: _match(cache, page.nb) for page in pages_}  # one lookup a page: to schedule it and to start it

    def report(outcome: Outcome) -> None:
        outcomes.append(outcome)
        what = {"cached": f"cached   ({outcome.seconds:5.1f} s when run)", "executed": f"executed  {outcome.seconds:5.1f} s"}
        log(f"  {outcome.docname:<32} {what.get(outcome.status, 'FAILED')}", flush=True)
        if outcome.error:
            log(outcome.error, file=sys.stderr)

    def start(pool, page: Page, scratch: Path) -> None:
        key, record = page_key(page.docname, code, results), records[page.docname]
        if record is not None and record.data.get("inputs") == key:
            bundle = cache.get_cache_bundle(record.pk)
            for rel in bundle.artifacts.relative_paths:
                _copy(bundle.artifacts.in_folder / rel, results / rel)
            report(Outcome(page.docname, "cached", record.data.get("execution_seconds", 0.0),
                           tuple(p.as_posix() for p in bundle.artifacts.relative_paths)))
            return
        if record is not None:
            cache.remove_cache(record.pk)  # stale: gone before anything can render it
        folder = Path(tempfile.mkdtemp(dir=scratch))
        for name in READS.get(page.docname, ()):
            if (results / name).is_file():
                shutil.copyfile(results / name, folder / name)
        running[pool.submit(_execute, str(page.path), nbformat.writes(page.nb), str(folder), timeout, environ)] = (page, key, folder)

    def finish(page: Page, key: str, folder: Path, nb_json, seconds: float, error: str) -> None:
        if error:
            return report(Outcome(page.docname, "failed", seconds, error=error))
        inputs = set(READS.get(page.docname, ()))
        written = [p for p in sorted(folder.rglob("*")) if p.is_file()
                   and not (p.name in inputs and filecmp.cmp(p, results / p.name, shallow=False))]
        bundle = CacheBundleIn(_stored(page, nbformat.reads(nb_json, as_version=4)), str(page.path),
                               data={"inputs": key, "execution_seconds": seconds}, artifacts=NbArtifacts(written, in_folder=folder))
        cache.cache_notebook_bundle(bundle, check_validity=False, overwrite=True)
        for p in written:
            _copy(p, results / p.relative_to(folder))
        report(Outcome(page.docname, "executed", seconds, tuple(p.relative_to(folder).as_posix() for p in written)))

    def expected(page: Page) -> float:
        record = records[page.docname]
        return record.data.get("execution_seconds", 0.0) if record is not None else 0.0

    # The workers are forked from one fresh process, the fork server (_fork_server: started by start_workers
    # or at the first page executed), which stops at the end. It keeps the environment it started with: each
    # page gets this process's, as it is now (with THREADS).
    context, environ = _fork_server(warm), {**os.environ, **THREADS}
    try:
        with tempfile.TemporaryDirectory(prefix="acsr-pages-") as scratch, \
                ProcessPoolExecutor(max_workers=jobs, mp_context=context, initializer=warm_kernel.warm,
                                    initargs=(warm, THREADS)) as pool:
            if after_bench and not bench_is_current(results, code):
                running[pool.submit(_quick_benchmark, str(results), environ)] = None
            else:
                first, after_bench = first + after_bench, []
            for page in schedule(first, expected):
                start(pool, page, Path(scratch))
            while running:
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                for future in done:
                    task = running.pop(future)
                    if task is None:
                        _, seconds, error = future.result()
                        report(Outcome("quick benchmark", "failed" if error else "executed", seconds, BENCH, error))
                        for page in after_bench:
                            start(pool, page, Path(scratch))
                    else:
                        finish(*task, *future.result())
    finally:
        _stop_fork_server()
    return outcomes


def _fork_server(warm):
    """The multiprocessing context of :func:`run`'s workers: forked from a fork server that imports ``warm`` once.

    It does (:mod:`warm_server`) if ``warm`` is :data:`warm_kernel.WARM` and this is the project's
    folder; else each worker imports it. The server starts when the first worker is asked for.
    """
    context = get_context("forkserver")
    context.set_forkserver_preload(["tools.warm_server"] if tuple(warm) == warm_kernel.WARM else [])
    return context


def start_workers(warm=warm_kernel.WARM) -> None:
    """Start :func:`run`'s fork server now, not at the first page executed: its imports take seconds, and
    a caller that knows pages will run (``make book`` from nothing) does its own work meanwhile."""
    from multiprocessing import forkserver

    _fork_server(warm)
    forkserver.ensure_running()


def _stop_fork_server() -> None:
    """Stop multiprocessing's fork server once the workers are done, and reap it (a later run starts a new one).

    Left running, it would hold its imports' memory through Sphinx, outlive this process, and
    take the CPU time of every page out of this process's account of its children (``make bench-build``).
    It exits when the last holder of its "alive" pipe closes it; the workers have. The attributes
    are Python 3.11's; where they are missing this does nothing.
    """
    from multiprocessing import forkserver

    server = getattr(forkserver, "_forkserver", None)
    pid, alive = getattr(server, "_forkserver_pid", None), getattr(server, "_forkserver_alive_fd", None)
    if pid is None or alive is None:
        return
    os.close(alive)
    os.waitpid(pid, 0)
    server._forkserver_pid = server._forkserver_alive_fd = server._forkserver_address = None
