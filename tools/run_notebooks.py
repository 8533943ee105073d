"""Execute the study's notebooks headless with nbclient (no Sphinx): ``make notebooks``.

Runs every ``notebooks/*.ipynb`` in name order (or those named on the command
line) on this environment's own kernel, each in its own folder, so they write
``results/`` exactly as the book build does; after a full run it judges the
paper's claims from them, as the book's ledger page does
(``results/claims.csv``). Stops at the first error and names the notebook and
the cell. The notebooks on disk are not modified.

    python tools/run_notebooks.py                 # all
    python tools/run_notebooks.py 03_hankel       # one (with or without .ipynb)
"""

from __future__ import annotations

import sys
import tempfile
import time
from datetime import datetime
from pathlib import Path

import nbformat
from nbclient import NotebookClient
from nbclient.exceptions import CellExecutionError
from traitlets.config import Config

NOTEBOOKS = Path(__file__).resolve().parent.parent / "notebooks"


def execute(path: Path, timeout: int = 600, nb: nbformat.NotebookNode | None = None, km=None) -> nbformat.NotebookNode:
    """Execute one notebook (``nb``, else the file ``path``) in ``path``'s folder; raise ``RuntimeError`` naming the failing cell.

    The kernel talks to its client over local sockets (IPC) in a folder of its own, not over TCP:
    no network port, and no "running over TCP without encryption" warning. ``km``: the manager of
    a kernel already running (:mod:`warm_kernel`); without it, a kernel is started and stopped.
    """
    nb = nbformat.read(path, as_version=4) if nb is None else nb
    with tempfile.TemporaryDirectory(prefix="acsr-kernel-") as sockets:
        config = Config({"KernelManager": {"transport": "ipc", "ip": f"{sockets}/kernel"}})
        client = NotebookClient(nb, km=km, timeout=timeout, kernel_name="python3", resources={"metadata": {"path": str(path.parent)}},
                                config=config)
        try:
            client.execute()
        except CellExecutionError as error:
            index = next(
                (i for i, cell in enumerate(nb.cells) if cell.get("cell_type") == "code" and _has_error(cell)),
                None,
            )
            where = f"cell {index}" if index is not None else "a cell"
            raise RuntimeError(f"{path.name}: {where} failed\n{error}") from None
    return nb


def cells_seconds(nb: nbformat.NotebookNode) -> float:
    """Seconds from the first code cell's start to the last one's end, from the timings nbclient records in each cell."""
    stamps = [cell.get("metadata", {}).get("execution", {}) for cell in nb.cells if cell.get("cell_type") == "code"]
    starts = [s["iopub.execute_input"] for s in stamps if "iopub.execute_input" in s]
    ends = [s["shell.execute_reply"] for s in stamps if "shell.execute_reply" in s]
    if not starts or not ends:
        raise ValueError("the notebook has no recorded cell timings (was it executed by nbclient?)")
    return (max(map(_instant, ends)) - min(map(_instant, starts))).total_seconds()


def _instant(stamp: str) -> datetime:
    return datetime.fromisoformat(stamp.replace("Z", "+00:00"))


def _has_error(cell) -> bool:
    return any(output.get("output_type") == "error" for output in cell.get("outputs", []))


def main(argv: list[str]) -> int:
    names = [name.removesuffix(".ipynb") for name in argv]
    paths = sorted(NOTEBOOKS.glob("*.ipynb"))
    if names:
        unknown = sorted(set(names) - {p.stem for p in paths})
        if unknown:
            print(f"no such notebook: {', '.join(unknown)}", file=sys.stderr)
            return 2
        paths = [p for p in paths if p.stem in names]
    for path in paths:
        start = time.perf_counter()
        print(f"running {path.name} ...", end=" ", flush=True)
        try:
            execute(path)
        except RuntimeError as error:
            print("FAILED")
            print(error, file=sys.stderr)
            return 1
        print(f"ok ({time.perf_counter() - start:.1f} s)", flush=True)
    if not names:
        from acsr_core.data import paper_table
        from acsr_core.study import io, ledger

        claims = ledger.ledger(paper_table("claims"), io.results_dir())
        print(f"ledger: {claims.status.value_counts().to_dict()} -> {io.write_table(claims, 'claims')}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
