"""Side-by-side benchmarks of ``acsr_core`` against python-control and slycot (``make bench``).

Run ``python -m benchmarks`` (``--help`` for the options). Every figure is
measured in one process, ours and the reference alternately, ``repeat``
times; the table reports the median of each and the median of the
per-repetition ratios ``reference / ours`` (above 1: ours is faster). Results:

- ``results/bench.csv``: name, ours_s, reference_s, ratio, max_rel_diff;
- ``results/bench_accuracy.csv``: the Hankel singular values of ours and of
  python-control against the values stored with the SLICOT benchmarks;
- ``results/bench_environment.csv``: machine, Python and library versions;
- with ``--build``: ``results/bench_build.csv``, wall time and peak memory of
  the notebook run and the book build;
- with ``--scale``: ``results/scale_study.csv``, the pipeline's stage times
  against model size (read by ``notebooks/13_scale``).

Modules: :mod:`benchmarks.timing` (the measurement), :mod:`benchmarks.cases`
(what is measured), :mod:`benchmarks.build` (process-tree wall time and
memory), :mod:`benchmarks.scale` (the scale study).
"""
