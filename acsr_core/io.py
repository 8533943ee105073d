"""Where the study's inputs live and how its results are written.

The only module with file I/O: it finds the committed inputs (``data/``, the
paper's tables under ``data/paper/``) and writes the generated ``results/``
(DESIGN.md, "The results contract") in a byte-reproducible form.
"""

from __future__ import annotations

import io
import os
import zipfile
from pathlib import Path

import numpy as np

#: The project's top folder (this package lives in ``<root>/acsr_core``).
PROJECT_ROOT = Path(__file__).resolve().parent.parent
DATA_DIR = PROJECT_ROOT / "data"
PAPER_DIR = DATA_DIR / "paper"


def results_dir() -> Path:
    """The results folder: ``$ACSR_RESULTS`` if set, else ``<root>/results``; created if missing."""
    path = Path(os.environ.get("ACSR_RESULTS", PROJECT_ROOT / "results"))
    (path / "models").mkdir(parents=True, exist_ok=True)
    return path


def paper_table(name: str):
    """One of the paper's tables (``data/paper/<name>.csv``) as a DataFrame."""
    import pandas as pd

    path = PAPER_DIR / f"{name}.csv"
    if not path.is_file():
        known = sorted(p.stem for p in PAPER_DIR.glob("*.csv"))
        raise ValueError(f"no paper table {name!r}; known: {', '.join(known)}")
    return pd.read_csv(path)


def write_table(frame, name: str) -> Path:
    """Write a DataFrame to ``results/<name>.csv`` with a fixed float format (10 significant digits)."""
    path = results_dir() / f"{name}.csv"
    frame.to_csv(path, index=False, float_format="%.10g", lineterminator="\n")
    return path


def export_model(sys, name: str, **extra) -> list[Path]:
    """Write a ``control.StateSpace`` as ``results/models/<name>.npz`` and ``.mat``.

    Stores A, B, C, D, input_names, output_names and any ``extra`` arrays
    (e.g. ``order``, ``sensors``), so another tool can rebuild the system.
    """
    from scipy.io import savemat

    arrays = {
        "A": np.asarray(sys.A, dtype=float),
        "B": np.asarray(sys.B, dtype=float),
        "C": np.asarray(sys.C, dtype=float),
        "D": np.asarray(sys.D, dtype=float),
        "input_names": np.array(sys.input_labels),
        "output_names": np.array(sys.output_labels),
        **{key: np.asarray(value) for key, value in extra.items()},
    }
    base = results_dir() / "models" / name
    _write_npz(base.with_suffix(".npz"), arrays)
    savemat(base.with_suffix(".mat"), arrays, do_compression=False, oned_as="column")
    with open(base.with_suffix(".mat"), "r+b") as mat:  # the header holds a time stamp: fix it
        mat.write(_MAT_HEADER)
    return [base.with_suffix(".npz"), base.with_suffix(".mat")]


_MAT_HEADER = b"MATLAB 5.0 MAT-file, written by acsr_core.io".ljust(116)


def _write_npz(path: Path, arrays: dict) -> None:
    """``numpy.savez`` with fixed member time stamps, so two runs give identical bytes."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as archive:
        for key, value in arrays.items():
            buffer = io.BytesIO()
            np.lib.format.write_array(buffer, value, allow_pickle=False)
            archive.writestr(zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0)), buffer.getvalue())
