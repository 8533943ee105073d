"""The study's generated files: ``results/`` (DESIGN.md, "The results contract"), written byte-reproducibly.

With :mod:`acsr_core.data` (which reads the committed inputs under ``data/``)
the only module with file I/O: tables as CSV with a fixed float format,
models as ``.npz`` and ``.mat`` with fixed time stamps, every file written
atomically (chapters may run in parallel), and the tables read back for the
ledger. Every function takes an optional ``folder``: the study can be rerun
on another model into a folder of its own without touching ``results/``.
"""

from __future__ import annotations

import copyreg
import hashlib
import io
import os
import pickle
import shutil
import zipfile
from functools import lru_cache
from pathlib import Path

import numpy as np

from ..data import DATA_DIR, PROJECT_ROOT

__all__ = ["results_dir", "write_table", "read_table", "export_model", "read_model", "written", "inputs_digest", "cache_dir", "cached", "is_cached"]

#: Every file this process wrote through this module, in the order first written (the chapter's manifest).
_WRITTEN: list[Path] = []


def results_dir(folder: str | Path | None = None) -> Path:
    """The results folder: ``folder`` if given, else ``$ACSR_RESULTS`` if set, else ``<root>/results``; created if missing."""
    path = _folder(folder)
    (path / "models").mkdir(parents=True, exist_ok=True)
    return path


def _folder(folder) -> Path:
    return Path(folder) if folder is not None else Path(os.environ.get("ACSR_RESULTS", PROJECT_ROOT / "results"))


def _atomic(path: Path, write) -> Path:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then move it into place.

    Chapters may run in parallel and two may write the same file: the reader
    then sees one complete version, never a mixture.
    """
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    write(tmp)
    os.replace(tmp, path)
    if path not in _WRITTEN:
        _WRITTEN.append(path)
    return path


def written(folder: str | Path | None = None) -> list[Path]:
    """The results files this process wrote under ``results/`` (or ``folder``), in the order first written.

    A notebook's kernel is one process, so this is what the chapter wrote; the
    study's cache and files written to other folders are left out.
    """
    root = _folder(folder).resolve()
    return [p for p in _WRITTEN if p.resolve().is_relative_to(root) and p.is_file()]


def write_table(frame, name: str, folder: str | Path | None = None) -> Path:
    """Write a DataFrame to ``results/<name>.csv`` (or ``folder``) with a fixed float format (10 significant digits)."""
    return _atomic(
        results_dir(folder) / f"{name}.csv",
        lambda tmp: frame.to_csv(tmp, index=False, float_format="%.10g", lineterminator="\n"),
    )


def read_table(name: str, folder: str | Path | None = None):
    """A results table as a DataFrame; FileNotFoundError naming the chapter's file if it was not written."""
    import pandas as pd

    path = _folder(folder) / f"{name}.csv"
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: run the chapter that writes it (make notebooks) before the ledger")
    return pd.read_csv(path)


def read_model(name: str, folder: str | Path | None = None) -> dict:
    """The arrays of an exported model (``results/models/<name>.npz``)."""
    path = _folder(folder) / "models" / f"{name}.npz"
    if not path.is_file():
        raise FileNotFoundError(f"{path} is missing: run the chapter that writes it (make notebooks) before the ledger")
    with np.load(path) as arrays:
        return {key: arrays[key] for key in arrays.files}


def export_model(sys, name: str, folder: str | Path | None = None, **extra) -> list[Path]:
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
    base = results_dir(folder) / "models" / name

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


# --- The study's shared artefacts, on disk ----------------------------------------------------------------------------

#: What the study's computations depend on: the package, the committed inputs and the environment.
_INPUTS = (PROJECT_ROOT / "acsr_core", DATA_DIR, PROJECT_ROOT / "environment.lock")

#: Settings that change the computed values' last bits (BLAS threads change the order of reductions), so part of the key.
_SETTINGS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")


@lru_cache(maxsize=1)
def inputs_digest() -> str:
    """SHA-256 of every file the study's results depend on (``acsr_core/``, ``data/`` and the lock; names and bytes)
    and of the BLAS thread settings (``OPENBLAS_NUM_THREADS``, ``OMP_NUM_THREADS``): the cache key. A process run without ``make``'s one BLAS
    thread then never stores values that a ``make`` build would read as its own."""
    digest = hashlib.sha256()
    for name in _SETTINGS:
        digest.update(f"{name}={os.environ.get(name, '')}\0".encode())
    for root in _INPUTS:
        paths = [root] if root.is_file() else sorted(p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts)
        for path in paths:
            digest.update(path.relative_to(PROJECT_ROOT).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()[:16]


def cache_dir() -> Path:
    """Where the shared artefacts live: ``$ACSR_CACHE`` if set, else ``<root>/.cache/study``."""
    return Path(os.environ.get("ACSR_CACHE", PROJECT_ROOT / ".cache" / "study"))


def _statespace(A, B, C, D, dt, inputs, outputs, states, name):
    import control  # here, not at the top: the build's first lines import this module for results_dir, and control takes seconds

    return control.StateSpace(A, B, C, D, dt, inputs=inputs, outputs=outputs, states=states, name=name)


def _reduce_statespace(sys):
    """A ``control.StateSpace`` as its matrices and signal names (its own pickling fails on a lambda)."""
    return _statespace, (np.asarray(sys.A), np.asarray(sys.B), np.asarray(sys.C), np.asarray(sys.D), sys.dt,
                         list(sys.input_labels), list(sys.output_labels), list(sys.state_labels), sys.name)


def _cached_path(name: str) -> Path:
    return cache_dir() / inputs_digest() / f"{name}.pkl"


def is_cached(name: str) -> bool:
    """Whether :func:`cached` holds ``name``, computed from the current inputs."""
    return _cached_path(name).is_file()


def cached(name: str, compute):
    """``compute()``, stored under the cache folder of the current :func:`inputs_digest` and read back from then on.

    Every process of a build (the chapters run in parallel) shares what one of
    them computed first. The key is the digest of every input file and of the BLAS
    thread settings, so an edit of the package, the data or the lock, or a run
    with other BLAS threads, starts a new folder (the old ones are
    removed) and nothing computed from other inputs is ever read. Files are
    written atomically; a stored value is the computed one, bit for bit.
    """
    path = _cached_path(name)
    folder = path.parent
    if path.is_file():
        with open(path, "rb") as handle:
            return pickle.load(handle)
    value = compute()
    import control

    folder.mkdir(parents=True, exist_ok=True)
    for stale in folder.parent.iterdir():
        if stale.is_dir() and stale.name != folder.name:
            shutil.rmtree(stale, ignore_errors=True)
    pickler = copyreg.dispatch_table.copy()
    pickler[control.StateSpace] = _reduce_statespace

    def write(tmp):
        with open(tmp, "wb") as handle:
            p = pickle.Pickler(handle, protocol=pickle.HIGHEST_PROTOCOL)
            p.dispatch_table = pickler
            p.dump(value)

    _atomic(path, write)
    return value
