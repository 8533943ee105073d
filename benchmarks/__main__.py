"""``python -m benchmarks``: run the benchmarks and write ``results/bench*.csv`` (see the package docstring).

    python -m benchmarks                 # the side-by-side table (about a minute)
    python -m benchmarks --quick         # fewer repetitions, the small models only (smoke run)
    python -m benchmarks --build         # also make notebooks / make book: wall time and peak memory
    python -m benchmarks --scale         # also the scale study at every size (several minutes)
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import time
from pathlib import Path

import pandas as pd

from acsr_core.study import io

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tools"))
from book_cache import code_key  # noqa: E402


def environment(suite: str = "full") -> pd.DataFrame:
    """Machine, Python and library versions, the thread settings the timings were taken with, the suite and the code measured.

    ``code`` is :func:`book_cache.code_key`: the book build keeps these tables while it matches.
    """
    import control
    import numpy
    import psutil
    import scipy
    import slycot

    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as info:
            cpu = next(line.split(":", 1)[1].strip() for line in info if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    blas = ""
    try:
        config = numpy.show_config(mode="dicts")
        lib = config["Build Dependencies"]["blas"]
        blas = f"{lib.get('name', '')} {lib.get('version', '')}".strip()
    except Exception:  # the config layout differs between numpy versions
        pass
    items = {
        "date": datetime.date.today().isoformat(),
        "cpu": cpu,
        "logical cores": str(os.cpu_count()),
        "memory (GB)": f"{psutil.virtual_memory().total / 2**30:.1f}",
        "load average (1 min) at start": f"{os.getloadavg()[0]:.2f}",
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "scipy": scipy.__version__,
        "python-control": control.__version__,
        "slycot": slycot.__version__,
        "BLAS": blas,
        "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS", "(unset)"),
        "suite": suite,
        "code": code_key(),
    }
    return pd.DataFrame({"item": list(items), "value": list(items.values())})


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=9, help="timed samples of each side (default 9)")
    parser.add_argument("--quick", action="store_true", help="3 samples of at least 20 ms, SLICOT building only, 200 frequencies")
    parser.add_argument("--build", action="store_true", help="also time make notebooks and make book (minutes)")
    parser.add_argument("--in-place", action="store_true", help="with --build: run make in the project, not on copies")
    parser.add_argument("--scale", action="store_true", help="also the scale study at 20, 50, 100, 200 and all modes")
    parser.add_argument("--no-table", action="store_true", help="skip the side-by-side table (with --build/--scale)")
    args = parser.parse_args(argv)
    if os.environ.get("OPENBLAS_NUM_THREADS") != "1":
        print("note: OPENBLAS_NUM_THREADS is not 1 (make bench sets it); timings are not comparable", file=sys.stderr)

    from . import cases

    start = time.perf_counter()
    machine = environment("quick" if args.quick else "full")  # the load at the start; written with the table it describes
    if not args.no_table:
        repeat = 3 if args.quick else args.repeat
        slicot = ("building",) if args.quick else tuple(cases.SLICOT_MODELS)
        quick = dict(n_frequencies=200, min_sample_s=0.02, frequency_repeat=3) if args.quick else {}
        rows, accuracy = cases.run_all(repeat=repeat, slicot=slicot, **quick)
        table = pd.DataFrame(rows, columns=["name", "ours_s", "reference_s", "ratio", "max_rel_diff"])
        path = io.write_table(table, "bench")
        io.write_table(pd.DataFrame(accuracy), "bench_accuracy")
        seconds = pd.DataFrame({"item": ["seconds"], "value": [f"{time.perf_counter() - start:.1f}"]})
        io.write_table(pd.concat([machine, seconds], ignore_index=True), "bench_environment")
        with pd.option_context("display.width", 200, "display.max_colwidth", 110):
            print(table.to_string(index=False))
        print(f"wrote {path}")
    if args.build:
        from .build import measure_build

        build = pd.DataFrame(measure_build(in_place=args.in_place))
        print(build.to_string(index=False))
        print(f"wrote {io.write_table(build, 'bench_build')}")
    if args.scale:
        from . import scale

        sizes = scale.Sizes(modes=(20, 50, 100, 200, scale.all_modes()), search_samples=10, repeat=3)
        table = scale.run(sizes)
        print(table.to_string(index=False))
        print(f"wrote {io.write_table(table, 'scale_study')}")
    print(f"benchmarks done in {time.perf_counter() - start:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
