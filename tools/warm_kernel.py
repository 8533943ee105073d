"""Pages executed on kernels forked from a warm process: the imports every page makes are paid once per worker.

A launched kernel spends about 5 s starting IPython and importing numpy, scipy, control, pandas,
matplotlib and ``acsr_core`` before a page's first line runs. The book's page workers
(:mod:`book_cache`) call :func:`warm` once, importing :data:`WARM` (they are forked from a fresh
interpreter that has already done so, :mod:`warm_server`, and find it imported).
For each page, :func:`execute` then forks two processes from the worker:

- a client, which forks the kernel and runs the page on it with nbclient, as on a launched kernel;
- the kernel: what ``python -m ipykernel_launcher -f <connection file>`` runs, in the page's
  folder, with the page's environment and the interpreter's own ``sys.path``.

The worker itself never starts a kernel, a client or an event loop, so every page starts from
the same state, the imports of :data:`WARM`, and no page sees what another one did.
"""

from __future__ import annotations

import ast
import importlib
import os
import signal
import subprocess
import sys
import tempfile
from pathlib import Path

from jupyter_client.manager import AsyncKernelManager

# jsonschema (under nbformat, nbclient, myst-nb and jupyter-cache) imports its optional checker of
# the "iri" format, rfc3987-syntax, which compiles an Earley grammar on import: 3-9 s in every
# process that reads a notebook. No schema validated here (the notebook format's) uses that format.
sys.modules.setdefault("rfc3987_syntax", None)

#: What the book's pages import: imported once per worker by :func:`warm`.
WARM = ("numpy", "scipy.linalg", "scipy.signal", "pandas", "matplotlib.pyplot", "control", "IPython.display",
        "acsr_core.study", "acsr_core.study.tables", "acsr_core.study.glue")

#: The kernel's and the client's own modules, imported by :func:`warm` whatever the pages import.
MACHINERY = ("ipykernel.kernelapp", "nbclient", "run_notebooks")

#: The backend a kernel's matplotlib starts with (ipykernel's default, where ``MPLBACKEND`` is not set).
INLINE = "module://matplotlib_inline.backend_inline"

_KERNEL_PATH: list[str] = []  # a launched interpreter's sys.path, found by warm()


def warm(modules=WARM, env: dict[str, str] | None = None) -> None:
    """Set ``env``, then import ``modules`` and :data:`MACHINERY` in this process, as a kernel would (call it before :func:`execute`).

    ``env`` holds what must be set before the imports (numpy reads its BLAS thread settings once,
    on import); a page's own ``env`` in :func:`execute` comes too late for that.
    """
    os.environ.update(env or {})
    # ipykernel sets this default before the kernel imports anything; matplotlib reads it once, on import
    if "matplotlib" in sys.modules and os.environ.get("MPLBACKEND") != INLINE:
        raise RuntimeError("warm_kernel.warm: matplotlib is already imported without the kernel's backend; call it in a fresh process")
    os.environ.setdefault("MPLBACKEND", INLINE)
    for name in (*MACHINERY, *modules):
        importlib.import_module(name)
    launched = subprocess.run([sys.executable, "-c", "import sys; print(sys.path[1:])"], capture_output=True, text=True, check=True)
    _KERNEL_PATH[:] = ast.literal_eval(launched.stdout)


def execute(path: Path, nb, timeout: int, env: dict[str, str]):
    """Execute ``nb`` (the page at ``path``) with ``env`` on a kernel forked from this process; the executed notebook.

    Raises ``RuntimeError`` with nbclient's account of the failing cell (as
    :func:`run_notebooks.execute` does), or when the page times out or its process dies.
    """
    import nbformat

    if not _KERNEL_PATH:
        raise RuntimeError("warm_kernel.execute: call warm() in this process first")
    with tempfile.TemporaryDirectory(prefix="acsr-page-") as folder:
        done, failed = Path(folder) / "executed.ipynb", Path(folder) / "error.txt"
        client = os.fork()
        if client == 0:  # nothing in this branch may return into the worker
            status = 1
            try:
                os.environ.update(env)
                nbformat.write(_client(path, nb, timeout, folder), done)
                status = 0
            except BaseException as error:  # whatever it was, reported to the worker
                failed.write_text(str(error) or repr(error))
            finally:
                os._exit(status)
        _, status = os.waitpid(client, 0)
        if status == 0:
            return nbformat.read(done, as_version=4)
        raise RuntimeError(failed.read_text() if failed.is_file() else f"{path.name}: the page's process died (wait status {status})")


def _client(path: Path, nb, timeout: int, folder: str):
    """In the client: fork the kernel, run the page on it with nbclient, kill the kernel."""
    import run_notebooks
    from jupyter_client.connect import write_connection_file

    connection, _ = write_connection_file(f"{folder}/kernel.json", transport="ipc", ip=f"{folder}/kernel")
    kernel = os.fork()
    if kernel == 0:
        try:
            _kernel(path.parent, connection)
        finally:
            os._exit(0)
    try:
        return run_notebooks.execute(path, timeout, nb=nb, km=ForkedKernel(connection, kernel))
    finally:
        os.kill(kernel, signal.SIGKILL)
        os.waitpid(kernel, 0)


def _kernel(cwd: Path, connection: str) -> None:
    """In the kernel: what ``python -m ipykernel_launcher`` does when jupyter_client launches it in ``cwd``."""
    from ipykernel.kernelapp import IPKernelApp

    os.chdir(cwd)
    os.dup2(os.open(os.devnull, os.O_RDONLY), 0)
    sys.path[:] = _KERNEL_PATH  # IPython puts the working folder ("") on it, as in a launched kernel
    # nbclient's history option, and the client's pid as jupyter_client passes it: the kernel exits if its client dies
    sys.argv = ["ipykernel_launcher", "-f", connection, "--HistoryManager.hist_file=:memory:", f"--IPKernelApp.parent_handle={os.getppid()}"]
    app = IPKernelApp.instance()
    app.initialize(sys.argv[1:])
    app.start()


class ForkedKernel(AsyncKernelManager):
    """The manager of a kernel already running as process ``pid`` on ``connection``: nbclient connects to it and starts none."""

    def __init__(self, connection: str, pid: int):
        super().__init__(kernel_name="python3", owns_kernel=False)
        self.load_connection_file(connection)
        self.pid = pid

    @property
    def has_kernel(self) -> bool:
        return True
