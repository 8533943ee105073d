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


def _atomic(path: Path, write) -> Path:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then move it into place.

    Chapters may run in parallel and two may write the same file: the reader
    then sees one complete version, never a mixture.
    """
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    write(tmp)
    os.replace(tmp, path)
    return path


def write_table(frame, name: str) -> Path:
    """Write a DataFrame to ``results/<name>.csv`` with a fixed float format (10 significant digits)."""
    return _atomic(
        results_dir() / f"{name}.csv",
        lambda tmp: frame.to_csv(tmp, index=False, float_format="%.10g", lineterminator="\n"),
    )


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

    def write_mat(tmp):
        savemat(tmp, arrays, appendmat=False, do_compression=False, oned_as="column")
        with open(tmp, "r+b") as mat:  # the header holds a time stamp: fix it
            mat.write(_MAT_HEADER)

    return [_atomic(base.with_suffix(".npz"), lambda tmp: _write_npz(tmp, arrays)), _atomic(base.with_suffix(".mat"), write_mat)]


_MAT_HEADER = b"MATLAB 5.0 MAT-file, written by acsr_core.io".ljust(116)


def _write_npz(path: Path, arrays: dict) -> None:
    """``numpy.savez`` with fixed member time stamps, so two runs give identical bytes."""
    with zipfile.ZipFile(path, "w", zipfile.ZIP_STORED) as archive:
        for key, value in arrays.items():
            buffer = io.BytesIO()
            np.lib.format.write_array(buffer, value, allow_pickle=False)
            archive.writestr(zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0)), buffer.getvalue())
