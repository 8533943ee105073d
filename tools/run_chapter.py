"""Rerun one chapter headless with other parameters: ``make chapter NB=05_controller ARGS="sensor_set=II order=20"``.

The chapter's ``parameters`` cell is left as it is and a cell tagged
``injected-parameters`` is inserted after it with the new values (papermill's
convention), so the rest of the notebook sees them. The kernel writes its
results into ``results/runs/<name>/`` (``$ACSR_RESULTS`` is set for it), never
over the book's own ``results/``, and the executed notebook is saved there
too. A value is read as a Python literal (``20``, ``None``, ``(0.9, 1.1)``)
or else as a string (``II``). A name that is not one of the chapter's
parameters is an error that lists them.

    python tools/run_chapter.py 05_controller sensor_set=II order=20 [--name my_run]
"""

from __future__ import annotations

import argparse
import ast
import io
import os
import re
import sys
import time
import tokenize
from dataclasses import dataclass
from pathlib import Path

import nbformat

TOOLS = Path(__file__).resolve().parent
ROOT = TOOLS.parent
sys.path.insert(0, str(TOOLS))
import run_notebooks  # noqa: E402

INJECTED = "injected-parameters"


@dataclass(frozen=True)
class Parameter:
    """One name of a chapter's ``parameters`` cell: its default (as written) and the comment on its line."""

    name: str
    default: str
    comment: str


def parameters_cell(nb) -> int:
    """Index of the cell tagged ``parameters``."""
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code" and "parameters" in cell.metadata.get("tags", []):
            return i
    raise ValueError("the notebook has no cell tagged 'parameters'")


def parameters(nb) -> list[Parameter]:
    """The names the ``parameters`` cell assigns (``a, b = 1, 2`` gives two), in order, with defaults and comments."""
    source = nb.cells[parameters_cell(nb)].source
    comments = {t.start[0]: t.string.lstrip("# ").strip() for t in tokenize.generate_tokens(io.StringIO(source).readline)
                if t.type == tokenize.COMMENT}
    out = []
    for node in ast.parse(source).body:
        if not isinstance(node, ast.Assign):
            continue
        comment = comments.get(node.lineno, "")
        for target in node.targets:
            names = target.elts if isinstance(target, ast.Tuple) else [target]
            values = node.value.elts if isinstance(target, ast.Tuple) and isinstance(node.value, ast.Tuple) else None
            for k, name in enumerate(names):
                value = values[k] if values is not None else node.value
                out.append(Parameter(name.id, ast.get_source_segment(source, value), comment))
    return out


def parse_assignments(args: list[str]) -> dict:
    """``["sensor_set=II", "order=20"]`` as ``{"sensor_set": "II", "order": 20}``: a Python literal, else a string."""
    values = {}
    for arg in args:
        name, sep, text = arg.partition("=")
        if not sep or not name.isidentifier():
            raise ValueError(f"expected name=value, got {arg!r}")
        try:
            values[name] = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            values[name] = text
    return values


def inject(nb, values: dict, chapter: str = "the chapter"):
    """A copy of ``nb`` with ``values`` assigned in a new cell after the ``parameters`` cell; ValueError on an unknown name."""
    known = parameters(nb)
    unknown = [name for name in values if name not in {p.name for p in known}]
    if unknown:
        listing = ", ".join(f"{p.name} (default {p.default})" for p in known)
        raise ValueError(f"{chapter} has no parameter {', '.join(map(repr, unknown))}; its parameters are: {listing}")
    nb = nbformat.from_dict(nb)
    cell = nbformat.v4.new_code_cell("# Parameters injected by tools/run_chapter.py\n"
                                     + "\n".join(f"{name} = {value!r}" for name, value in values.items()))
    cell.metadata["tags"] = [INJECTED]
    nb.cells.insert(parameters_cell(nb) + 1, cell)
    return nb


def run_name(chapter: str, values: dict) -> str:
    """A folder name for the run: the chapter and its values (``05_controller-sensor_set=II-order=20``)."""
    parts = [chapter] + [f"{k}={v}" for k, v in values.items()]
    return re.sub(r"[^A-Za-z0-9_.=+-]+", "_", "-".join(parts))


def run(chapter: str, values: dict, name: str | None = None, results: Path | None = None) -> Path:
    """Execute ``chapter`` with ``values`` into ``<results>/runs/<name>/``; returns that folder."""
    from acsr_core.study.io import results_dir

    path = run_notebooks.NOTEBOOKS / f"{chapter.removesuffix('.ipynb')}.ipynb"
    if not path.is_file():
        known = ", ".join(p.stem for p in sorted(run_notebooks.NOTEBOOKS.glob("*.ipynb")))
        raise ValueError(f"no chapter {chapter!r}; the chapters are: {known}")
    nb = inject(nbformat.read(path, as_version=4), values, path.stem)
    folder = results_dir(results) / "runs" / (name or run_name(path.stem, values))
    folder.mkdir(parents=True, exist_ok=True)
    target = folder / path.name
    nbformat.write(nb, target)
    previous = os.environ.get("ACSR_RESULTS")
    os.environ["ACSR_RESULTS"] = str(folder)  # the kernel inherits it
    try:
        executed = run_notebooks.execute(target)
    finally:
        if previous is None:
            os.environ.pop("ACSR_RESULTS")
        else:
            os.environ["ACSR_RESULTS"] = previous
    nbformat.write(executed, target)
    return folder


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("chapter", help="notebook name, e.g. 05_controller")
    parser.add_argument("values", nargs="*", help="name=value, one per parameter to change")
    parser.add_argument("--name", help="the run's folder under results/runs/ (default: from the chapter and the values)")
    args = parser.parse_args(argv)
    try:
        values = parse_assignments(args.values)
        print(f"running {args.chapter} with {values or 'its defaults'} ...", flush=True)
        start = time.perf_counter()
        folder = run(args.chapter, values, args.name)
        wall = time.perf_counter() - start
    except (ValueError, RuntimeError) as error:
        print(error, file=sys.stderr)
        return 2 if isinstance(error, ValueError) else 1
    files = sorted(p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file())
    cells = run_notebooks.cells_seconds(nbformat.read(folder / f"{Path(args.chapter).stem}.ipynb", as_version=4))
    print(f"done in {wall:.1f} s, of which the cells {cells:.1f} s (the rest: the kernel's start): {folder}\n  " + "\n  ".join(files))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
