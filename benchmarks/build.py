"""Wall time and peak memory of a command's whole process tree (the notebook run, the book build).

The command is started with :class:`psutil.Popen` and its process tree
(children, grandchildren: Sphinx, the Jupyter kernels) is polled every
``interval`` seconds for the resident set size (RSS) of each process. The
record keeps the largest RSS any single process reached (the goal: no
process above 1.5 GB), which process that was, and the largest sum over the
tree at one instant. CPU time is the user + system time of all waited-for
descendants (``resource.getrusage(RUSAGE_CHILDREN)``, before and after).
A process that lives less than one interval can be missed.

By default the build is measured on scratch copies so the shared tree is not
touched: the notebooks run with ``ACSR_RESULTS`` pointing to a temporary
folder, and the book is copied (symlinks resolved, as ``cp -rL``) and built
there with the exact command of ``make book``.
"""

from __future__ import annotations

import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import psutil

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent

#: The environment the Makefile exports to every target.
MAKE_ENV = {
    "JUPYTER_PREFER_ENV_PATH": "1",
    "JUPYTER_PLATFORM_DIRS": "1",
    "PYDEVD_DISABLE_FILE_VALIDATION": "1",
    "OPENBLAS_NUM_THREADS": "1",
    "OMP_NUM_THREADS": "1",
}


def _label(proc: psutil.Process) -> str:
    try:
        cmd = proc.cmdline()
    except (psutil.NoSuchProcess, psutil.AccessDenied):
        return "?"
    words = [Path(cmd[0]).name] + [c for c in cmd[1:3]] if cmd else [proc.name()]
    return " ".join(words)[:80]


def measure(cmd, cwd=ROOT, env=None, interval: float = 0.05, timeout: float = 1800.0) -> dict:
    """Run ``cmd`` and record wall time, peak RSS per process and over the tree, CPU time, exit code."""
    env = {**os.environ, **MAKE_ENV, "PATH": f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}", **(env or {})}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    root = psutil.Popen(cmd, cwd=cwd, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    peak, peak_label, peak_tree, seen = 0, "", 0, set()
    output = []
    os.set_blocking(root.stdout.fileno(), False)
    while True:
        chunk = root.stdout.read()
        if chunk:
            output.append(chunk)
        try:
            procs = [root] + root.children(recursive=True)
        except psutil.NoSuchProcess:
            procs = []
        tree = 0
        for proc in procs:
            try:
                rss = proc.memory_info().rss
            except (psutil.NoSuchProcess, psutil.AccessDenied):
                continue
            seen.add(proc.pid)
            tree += rss
            if rss > peak:
                peak, peak_label = rss, _label(proc)
        peak_tree = max(peak_tree, tree)
        if root.poll() is not None:
            break
        if time.perf_counter() - start > timeout:
            root.kill()
            break
        time.sleep(interval)
    root.wait()
    wall = time.perf_counter() - start
    rest = root.stdout.read()
    if rest:
        output.append(rest)
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return {
        "wall_s": wall,
        "cpu_s": cpu,
        "peak_process_rss_mb": peak / 2**20,
        "peak_process": peak_label,
        "peak_tree_rss_mb": peak_tree / 2**20,
        "processes": len(seen),
        "returncode": root.returncode,
        "output": b"".join(output).decode(errors="replace"),
    }


def notebooks_command():
    """What ``make notebooks`` runs."""
    return [str(BIN / "python"), str(ROOT / "tools" / "run_notebooks.py")]


def book_command(book_dir):
    """What ``make book`` runs (the strict build), on ``book_dir``."""
    return [str(BIN / "jupyter-book"), "build", str(book_dir), "--all", "-W", "-n", "--keep-going"]


def copy_book(into: Path) -> Path:
    """A copy of ``book/`` with its symlinks resolved (``cp -rL``) and no old build."""
    target = into / "book"
    shutil.copytree(ROOT / "book", target, symlinks=False, ignore=shutil.ignore_patterns("_build", ".jupyter_cache"))
    return target


def measure_build(in_place: bool = False, log=print) -> list[dict]:
    """Rows for ``make notebooks`` and ``make book`` (scratch copies unless ``in_place``)."""
    rows = []
    with tempfile.TemporaryDirectory(prefix="acsr_bench_") as scratch:
        scratch = Path(scratch)
        env = {} if in_place else {"ACSR_RESULTS": str(scratch / "results")}
        runs = [("make notebooks", ["make", "notebooks"] if in_place else notebooks_command(), ROOT)]
        if in_place:
            runs.append(("make book", ["make", "book"], ROOT))
        else:
            book = copy_book(scratch)
            runs.append(("make book", book_command(book), scratch))
        for label, cmd, cwd in runs:
            log(f"{label}: {' '.join(map(str, cmd))}")
            record = measure(cmd, cwd=cwd, env=env)
            if record["returncode"] != 0:
                log(record["output"][-4000:])
            if label == "make book" and not in_place and record["returncode"] == 0:
                check = measure([str(BIN / "python"), str(ROOT / "tools" / "check_offline.py"), str(book / "_build" / "html")], cwd=scratch)
                record["wall_s"] += check["wall_s"]
                record["cpu_s"] += check["cpu_s"]
                record["returncode"] = check["returncode"]
            record.pop("output")
            rows.append({"target": label, "where": "in place" if in_place else "scratch copy", **record})
    return rows
