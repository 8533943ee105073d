"""Build the book twice in temporary folders and check that the two builds are identical.

Compares, byte for byte, every file under ``results/`` (tables, exported
models) and every figure of the rendered book (``_build/html/_images``; their
names are content hashes, so the two sets must match exactly). Exits non-zero
and lists the differences if anything differs.

    python tools/check_determinism.py
"""

from __future__ import annotations

import filecmp
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
JUPYTER_BOOK = Path(sys.executable).parent / "jupyter-book"


def build(into: Path) -> Path:
    """One clean build of the book into ``into`` (results in ``into/results``); returns ``into``."""
    env = {**os.environ, "ACSR_RESULTS": str(into / "results"), "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    cmd = [str(JUPYTER_BOOK), "build", str(ROOT / "book"), "--all", "--path-output", str(into)]
    done = subprocess.run(cmd, env=env, capture_output=True, text=True)
    if done.returncode:
        sys.stderr.write(done.stdout[-3000:] + done.stderr[-3000:])
        raise SystemExit(f"book build into {into} failed")
    return into


def files(folder: Path) -> dict[str, Path]:
    return {p.relative_to(folder).as_posix(): p for p in sorted(folder.rglob("*")) if p.is_file()}


def differences(first: Path, second: Path) -> list[str]:
    """Files present in one folder only, or with different bytes."""
    a, b = files(first), files(second)
    out = [f"only in the first build: {k}" for k in sorted(a.keys() - b.keys())]
    out += [f"only in the second build: {k}" for k in sorted(b.keys() - a.keys())]
    out += [f"differs: {k}" for k in sorted(a.keys() & b.keys()) if not filecmp.cmp(a[k], b[k], shallow=False)]
    return out


def main() -> int:
    with tempfile.TemporaryDirectory(prefix="acsr-determinism-") as tmp:
        one, two = build(Path(tmp) / "one"), build(Path(tmp) / "two")
        problems = []
        for sub in ("results", "_build/html/_images"):
            if not (one / sub).is_dir():
                problems.append(f"no {sub} in the build")
                continue
            problems += [f"{sub}: {d}" for d in differences(one / sub, two / sub)]
        n_results = len(files(one / "results"))
        n_images = len(files(one / "_build/html/_images")) if (one / "_build/html/_images").is_dir() else 0
    for problem in problems:
        print(problem, file=sys.stderr)
    print(f"two builds: {n_results} result files and {n_images} figures compared, {len(problems)} differences")
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
