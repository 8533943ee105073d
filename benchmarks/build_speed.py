"""``make bench-build``: the set-up, the book and the tests of this commit, timed against main before this work, in one run.

    python -m benchmarks.build_speed [--base COMMIT] [--no-cold] [--repeat N]

Both sides are fresh checkouts in temporary git worktrees (``HEAD``, and ``--base``, by default
the commit where this branch left main), each with its own ``.venv``, ``book/_build`` and
``results/``, measured one after the other on this machine, base first in each pair:

- ``make env`` from nothing: the base's (pip) and ours (uv, with the machine's uv cache;
  and, unless ``--no-cold``, with an empty uv cache: a new machine);
- the book from nothing: the base's ``make book``, our ``make book-clean``;
- ours: ``make book`` with nothing changed, after a prose edit of one chapter, after a code
  edit of it (the edits are then undone);
- ``make test`` on each, after its book (ours takes the notebooks from the book's cache), and
  our ``make test-fast``.

The set-up and the book from nothing, the two measures of a few tens of seconds, are measured
in ``--repeat`` pairs (default 3), base first in the odd pairs and ours first in the even ones,
each from nothing (no environment; no build, page cache, study cache or results: the environment
stays, and our first build writes the bytecode of the modules it imports, which the next ones
find, as a reader's would). A shared machine's speed drifts, here by up to two times within
minutes, and slows both sides of a pair alike only while it holds: each pair gives a ratio, and
the acceptance ratio is their median, with every pair's ratio beside it.

Each row: wall and CPU time, the largest resident memory of one process, the load average
before and after (read the ratios with the load). Writes ``results/bench_build_speed.csv`` and
the acceptance ratios to ``results/bench_build_speed_ratios.csv``.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import nbformat
import pandas as pd

from acsr_core.study import io

from .build import measure

ROOT = Path(__file__).resolve().parent.parent
EDITED = "notebooks/03_hankel.ipynb"


def _git(*args, cwd=ROOT) -> str:
    return subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True, text=True).stdout.strip()


def _environment(tree: Path, **extra) -> dict:
    """The caller's environment without this checkout's venv on the PATH, results in the tree's own folder."""
    path = os.pathsep.join(p for p in os.environ.get("PATH", "").split(os.pathsep) if not p.endswith(f"{os.sep}.venv{os.sep}bin"))
    return {"PATH": path, "ACSR_RESULTS": str(tree / "results"), **extra}


def _edit(tree: Path, code: bool) -> None:
    """Append a sentence to the first prose cell of :data:`EDITED`, or a code cell."""
    path = tree / EDITED
    nb = nbformat.read(path, as_version=4)
    if code:
        nb.cells.append(nbformat.v4.new_code_cell("edited = True"))
    else:
        prose = next(c for c in nb.cells if c.cell_type == "markdown")
        prose.source += "\n\nOne sentence more."
    nbformat.write(nb, path)


def _from_nothing(tree: Path, *paths: str) -> None:
    """Remove what a previous measurement left in ``tree``: the environment, or the build, caches and results."""
    for name in paths:
        shutil.rmtree(tree / name, ignore_errors=True)


BUILT = ("book/_build", ".cache", ".jupyter_cache", "results")  # what a build leaves, on either side


def run(base: str, cold: bool = True, repeat: int = 3, log=print) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Every measurement (rows, each with its ``pair``) and the acceptance ratios."""
    if repeat < 1:
        raise ValueError(f"build_speed.run: repeat must be 1 or more, not {repeat}")
    rows = []
    with tempfile.TemporaryDirectory(prefix="acsr-bench-build-") as tmp:
        trees = {"base": Path(tmp) / "base", "ours": Path(tmp) / "ours"}
        _git("worktree", "add", "--detach", str(trees["base"]), base)
        _git("worktree", "add", "--detach", str(trees["ours"]), "HEAD")
        commits = {side: _git("rev-parse", "--short", "HEAD", cwd=tree) for side, tree in trees.items()}
        try:
            def step(label, side, command, pair=1, **extra):
                log(f"{label} ({side} {commits[side]}, pair {pair}): {' '.join(command)}", flush=True)
                load_before = os.getloadavg()[0]
                record = measure(command, cwd=trees[side], env=_environment(trees[side], **extra), timeout=7200)
                output = record.pop("output")
                if record["returncode"]:
                    log(output[-4000:])
                rows.append({"step": label, "side": side, "pair": pair, "commit": commits[side], "command": " ".join(command),
                             **record, "load_before": load_before, "load_after": os.getloadavg()[0]})
                log(f"  {record['wall_s']:.1f} s (load {load_before:.1f} -> {os.getloadavg()[0]:.1f})", flush=True)

            def pairs(label, commands, leave):
                """``repeat`` pairs of ``label``, alternating which side goes first; each from nothing."""
                for pair in range(1, repeat + 1):
                    for side in ("base", "ours") if pair % 2 else ("ours", "base"):
                        _from_nothing(trees[side], *leave)
                        step(label, side, commands[side], pair)

            pairs("set-up", {"base": ["make", "env"], "ours": ["make", "env"]}, (".venv",))
            if cold:
                _from_nothing(trees["ours"], ".venv")
                step("set-up, empty uv cache", "ours", ["make", "env"], UV_CACHE_DIR=str(Path(tmp) / "uv-cache"))
            pairs("book from nothing", {"base": ["make", "book"], "ours": ["make", "book-clean"]}, BUILT)
            step("book, nothing changed", "ours", ["make", "book"])
            _edit(trees["ours"], code=False)
            step("book, prose of one chapter edited", "ours", ["make", "book"])
            _edit(trees["ours"], code=True)
            step("book, code of one chapter edited", "ours", ["make", "book"])
            _git("checkout", "--", EDITED, cwd=trees["ours"])
            step("book, edit undone", "ours", ["make", "book"])
            step("tests", "base", ["make", "test"])
            step("tests", "ours", ["make", "test"])
            step("fast tests", "ours", ["make", "test-fast"])
        finally:
            for tree in trees.values():
                _git("worktree", "remove", "--force", str(tree))
    table = pd.DataFrame(rows)
    return table, ratios(table)


def ratios(table: pd.DataFrame) -> pd.DataFrame:
    """The issue's acceptance ratios from :func:`run`'s rows (wall times).

    Where both steps of a measure were timed in the same pairs, its ratio is the median of the
    pairs' ratios (each listed in ``pairs``) and its times the medians of each side's; otherwise
    (a step of ours against another one of ours) the median times' ratio.
    """
    walls = table.assign(pair=table.get("pair", 1))
    wall = {key: group.set_index("pair").wall_s for key, group in walls.groupby(["step", "side"])}

    def row(what, ours, against, limit, seconds=None):
        a, b = (wall.get(key, pd.Series(dtype=float)) for key in (ours, against))
        paired = (a / b).dropna() if ours[0] == against[0] else pd.Series(dtype=float)
        ratio = paired.median() if len(paired) else a.median() / b.median()
        met = ratio <= limit and (seconds is None or a.median() <= seconds)
        target = f"<= {limit:g}" + (f" and <= {seconds:g} s" if seconds else "")
        return {"measure": what, "ours_s": a.median(), "against_s": b.median(), "ratio": ratio,
                "pairs": ", ".join(f"{r:.3f}" for r in paired), "target": target, "met": bool(met)}

    out = [row("fresh set-up: uv against the base's pip", ("set-up", "ours"), ("set-up", "base"), 1 / 3)]
    if ("set-up, empty uv cache", "ours") in wall:
        out.append(row("fresh set-up, empty uv cache: uv against the base's pip", ("set-up, empty uv cache", "ours"), ("set-up", "base"), 1 / 3))
    out += [
        row("make book, nothing changed, against our full build", ("book, nothing changed", "ours"), ("book from nothing", "ours"), 0.10, 10),
        row("full build from nothing: ours against the base's", ("book from nothing", "ours"), ("book from nothing", "base"), 0.50),
        row("make test: ours against the base's", ("tests", "ours"), ("tests", "base"), 0.50),
    ]
    # Ours compiles no bytecode at the set-up, its first build does: the two together, for each side (no target).
    if all(len(wall.get((step, side), ())) for step in ("set-up", "book from nothing") for side in ("ours", "base")):
        a, b = (wall[("set-up", side)].median() + wall[("book from nothing", side)].loc[1] for side in ("ours", "base"))
        out.append({"measure": "set-up and the first build after it: ours against the base's", "ours_s": a, "against_s": b,
                    "ratio": a / b, "pairs": "", "target": "(information)", "met": None})
    return pd.DataFrame(out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks.build_speed", description=__doc__.splitlines()[0])
    parser.add_argument("--base", default=None, help="the commit to compare with (default: git merge-base HEAD main)")
    parser.add_argument("--no-cold", action="store_true", help="skip the set-up with an empty uv cache (it downloads the lock)")
    parser.add_argument("--repeat", type=int, default=3, help="pairs of the set-up and of the book from nothing (default 3)")
    args = parser.parse_args(argv)
    if _git("status", "--porcelain", "--untracked-files=no"):
        print("note: uncommitted changes are not measured (the worktrees check out HEAD)", file=sys.stderr)
    table, accept = run(args.base or _git("merge-base", "HEAD", "main"), cold=not args.no_cold, repeat=args.repeat)
    with pd.option_context("display.width", 220, "display.max_colwidth", 60):
        print(table[["step", "side", "pair", "commit", "wall_s", "cpu_s", "peak_process_rss_mb", "load_before", "load_after", "returncode"]]
              .to_string(index=False))
        print(accept.to_string(index=False))
    print(f"wrote {io.write_table(table, 'bench_build_speed')} and {io.write_table(accept, 'bench_build_speed_ratios')}")
    return 0 if (table.returncode == 0).all() else 1


if __name__ == "__main__":
    sys.exit(main())
