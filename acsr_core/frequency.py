"""Fast frequency responses of state-space models over many frequencies.

``G(j omega) = C (j omega I - A)^-1 B + D`` on a grid. Where ``A`` has a
well-conditioned eigenvector basis, ``A = V diag(lambda) V^-1``, the response is
a sum of modal terms,

    G(j omega) = (C V) diag(1 / (j omega - lambda)) (V^-1 B) + D,

which costs ``O(n p m)`` per frequency after one eigen-decomposition (modal
evaluation). A defective ``A`` (the rigid-body Jordan blocks of the coupled
plant, or a nearly defective one) has an ill-conditioned ``V``: there the
response is computed directly, by one batched LU solve of
``(j omega I - A) X = B`` over all frequencies, which is always accurate. The
rule is stated by ``MAX_CONDITION``.
"""

from __future__ import annotations

import numpy as np

#: Largest condition number of the eigenvector basis for the modal evaluation.
MAX_CONDITION = 1e6


def _matrices(sys):
    A, B, C, D = (np.asarray(m, dtype=float) for m in (sys.A, sys.B, sys.C, sys.D))
    if not all(np.all(np.isfinite(m)) for m in (A, B, C, D)):
        raise ValueError("the system has non-finite entries")
    return A, B, C, D


def frequency_response(sys, omegas, method: str = "auto") -> np.ndarray:
    """Complex frequency response of ``sys`` at ``s = j omega`` for each ``omega``.

    Parameters
    ----------
    sys : control.StateSpace
        Continuous-time system (any stability).
    omegas : array_like
        Real frequencies (nondimensional).
    method : str
        ``"modal"``, ``"direct"`` or ``"auto"`` (modal when the eigenvector
        basis has condition number below ``MAX_CONDITION``, else direct).

    Returns
    -------
    numpy.ndarray
        Shape ``(len(omegas), noutputs, ninputs)``.

    Raises
    ------
    ValueError
        If ``omegas`` is not a finite real 1-D array, the method is unknown, or
        a frequency lies on an eigenvalue of ``A`` (the response is infinite there).
    """
    omegas = np.atleast_1d(np.asarray(omegas, dtype=float))
    if omegas.ndim != 1 or not np.all(np.isfinite(omegas)):
        raise ValueError("omegas must be a 1-D array of finite real frequencies")
    if method not in ("auto", "modal", "direct"):
        raise ValueError(f"method must be 'auto', 'modal' or 'direct', got {method!r}")
    A, B, C, D = _matrices(sys)
    s = 1j * omegas
    if A.shape[0] == 0:
        return np.broadcast_to(D.astype(complex), (omegas.size, *D.shape)).copy()
    lam, V = np.linalg.eig(A)
    gap = np.min(np.abs(s[:, None] - lam[None, :]))
    if gap <= 1e-12 * max(1.0, np.abs(lam).max()):
        raise ValueError("a frequency lies on an eigenvalue of A: the response is infinite there")
    if method == "modal" or (method == "auto" and np.linalg.cond(V) < MAX_CONDITION):
        left, right = C @ V, np.linalg.solve(V, B)
        return np.einsum("pn,fn,nm->fpm", left, 1.0 / (s[:, None] - lam[None, :]), right, optimize=True) + D
    systems = s[:, None, None] * np.eye(A.shape[0]) - A[None, :, :]
    X = np.linalg.solve(systems, np.broadcast_to(B.astype(complex), (omegas.size, *B.shape)))
    return C @ X + D
