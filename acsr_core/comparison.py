"""What a flight-test engineer asks of a 4/rev controller, per method and sensor set (chapter 14).

For one :class:`acsr_core.controllers.Controller` on its
:class:`acsr_core.controllers.Problem`:

- 4/rev performance on the nominal full plant: the fuselage peak and RMS
  over nodes 1-64 as ratios to the uncontrolled ones, the gearbox c.g.
  level, the force and stroke of each mount (:func:`nominal`);
- the controller itself: its order and whether its own poles are stable
  (:func:`controller_poles`);
- robustness: the input disk margin (:func:`disk_margin`, the mu-based
  :func:`acsr_core.robustness.input_disk_margin` evaluated where it can be
  the worst), the tolerated actuator time delay (:func:`delay_margin`, exact
  from the eigenvalue loci), and survival over the seeded Monte Carlo of
  chapter 09 with the peak ratio among the survivors (:func:`monte_carlo`,
  every sample's closed-loop eigenvalues in one batched call);
- rotor speed: the worst node ratio over a band of speeds, with the
  controller fixed and with ``omega0`` retuned to the measured speed
  (:func:`speed_sweep`).

:func:`compare` runs a set of methods on a set of problems and returns one
row per controller (:func:`table` builds the DataFrame the study layer
writes to ``results/controller_comparison.csv``).

References
----------
P. Seiler, A. Packard and P. Gahinet, "An introduction to disk margins",
IEEE Control Systems Magazine 40(5), 78-95, 2020.

J. Chen, G. Gu and C. N. Nett, "A new method for computing delay margins
for stability of linear delay systems", Systems & Control Letters 26(2),
107-117, 1995 (crossings of the unit circle by the eigenvalues of ``L(j omega)``).
"""

from __future__ import annotations

import math
import multiprocessing
from dataclasses import dataclass, field

import control as ct
import numpy as np
import pandas as pd
import scipy.linalg as sla

from . import controllers as ctl
from .decoupling import decouple
from .frequency import frequency_response
from .robustness import (
    input_disk_margin,
    may_be_worst,
    perturbed_plant,
    resonance_grid,
    sample_perturbations,
    wilson_interval,
)
from .signals import fuselage_outputs
from .units import harmonic_acceleration_in_g, to_physical

__all__ = [
    "AXIS_TOLERANCE",
    "SLOW_METHODS",
    "Nominal",
    "nominal",
    "controller_poles",
    "disk_margin",
    "delay_margin",
    "Perturbations",
    "perturbations",
    "batched_max_real",
    "MonteCarloResult",
    "monte_carlo",
    "SpeedSweep",
    "speed_sweep",
    "speed_sweeps",
    "metrics",
    "Comparison",
    "compare",
    "table",
    "GOAL",
    "goal_checks",
]

#: Relative distance from the imaginary axis below which a controller pole counts as on it (an internal model).
AXIS_TOLERANCE = 1e-9


# --------------------------------------------------------------------------- nominal 4/rev performance

@dataclass(frozen=True)
class Nominal:
    """The controller on the nominal full plant at its own ``omega0``.

    Attributes
    ----------
    stable : bool
        Closed-loop stability (rigid-body zeros excluded).
    max_real : float
        Largest closed-loop real part.
    baseline_g, controlled_g : numpy.ndarray
        4/rev level (g) at the gearbox c.g. (index 0) and the fuselage nodes.
    force_N : numpy.ndarray
        Force amplitude of each actuator (N).
    stroke_mm : numpy.ndarray
        Stretch amplitude of each mount (mm).
    """

    stable: bool
    max_real: float
    baseline_g: np.ndarray
    controlled_g: np.ndarray
    force_N: np.ndarray
    stroke_mm: np.ndarray

    @property
    def peak_ratio(self) -> float:
        """Fuselage peak (nodes 1..) controlled over uncontrolled."""
        return float(self.controlled_g[1:].max() / self.baseline_g[1:].max())

    @property
    def rms_ratio(self) -> float:
        """Fuselage RMS (nodes 1..) controlled over uncontrolled."""
        return float(np.sqrt(np.mean(self.controlled_g[1:] ** 2) / np.mean(self.baseline_g[1:] ** 2)))


def _displacements(problem):
    """Plant outputs of the gearbox c.g. and the fuselage nodes (``z0`` first)."""
    return ["z0", *fuselage_outputs(problem.model.sys)]


def _harmonic_states(A, B, omega):
    return np.linalg.solve(1j * omega * np.eye(A.shape[0]) - A, B.astype(complex))


def nominal(controller, problem) -> Nominal:
    """4/rev levels, forces and mount strokes with the controller on the nominal full plant.

    The hub load is ``F_z cos(omega0 t)`` at the controller's own ``omega0``;
    forces in N and strokes in mm through :func:`acsr_core.units.to_physical`.
    """
    cl, worst = ctl.closed_loop(controller, problem)
    omega = controller.omega0
    outputs = list(cl.output_labels)
    rows = [outputs.index(n) for n in _displacements(problem)]
    forces = [outputs.index(a) for a in problem.actuators]
    A, B, C, D = (np.asarray(m, dtype=float) for m in (cl.A, cl.B, cl.C, cl.D))
    X = _harmonic_states(A, B, omega)
    response = problem.F_z * (C @ X + D)[:, 0]
    n = problem.model.sys.nstates
    stroke = problem.F_z * (np.hstack([problem.model.mount_arms, np.zeros_like(problem.model.mount_arms)]) @ X[:n, 0])
    plant = problem.model.sys
    base_rows = [list(plant.output_labels).index(name) for name in _displacements(problem)]
    Ap, Bp, Cp = (np.asarray(m, dtype=float) for m in (plant.A, plant.B, plant.C))
    iw = list(plant.input_labels).index(problem.disturbance)
    base = problem.F_z * (Cp[base_rows] @ _harmonic_states(Ap, Bp[:, [iw]], omega))[:, 0]
    return Nominal(
        bool(worst < 0), float(worst),
        harmonic_acceleration_in_g(base, omega), harmonic_acceleration_in_g(response[rows], omega),
        to_physical(np.abs(response[forces]), "force"), 1e3 * to_physical(np.abs(stroke), "length"),
    )


def controller_poles(K):
    """``(max real part, verdict)`` of a controller's own poles.

    The verdict is ``"stable"`` (every pole in the open left half-plane),
    ``"internal model"`` (stable but for poles on the imaginary axis within
    :data:`AXIS_TOLERANCE`, the harmonic oscillators of an exact internal
    model) or ``"unstable"``.
    """
    A = np.asarray(K.A, dtype=float)
    if A.shape[0] == 0:
        return -math.inf, "stable"
    lam = np.linalg.eigvals(A)
    on_axis = np.abs(lam.real) <= AXIS_TOLERANCE * np.maximum(1.0, np.abs(lam))
    worst = float(lam.real.max())
    if np.all(lam.real[~on_axis] < 0):
        return worst, "internal model" if on_axis.any() else "stable"
    return worst, "unstable"


# --------------------------------------------------------------------------- margins

def _loop_grid(K, plant, omega0, n_uniform=150, n_per_pole=5):
    """Positive frequencies for a loop: uniform, clustered at the resonances of ``K`` and ``plant``, dense on both sides of ``omega0``.

    Points on an imaginary-axis pole of ``K`` (an internal model) are removed.
    """
    grid = resonance_grid([K, plant], 20.0, n_uniform=n_uniform, n_per_pole=n_per_pole)
    side = omega0 * np.logspace(-6, -1, 60)
    grid = np.unique(np.concatenate([grid, omega0 - side, omega0 + side]))
    lam = np.linalg.eigvals(np.asarray(K.A, dtype=float)) if K.nstates else np.zeros(0)
    axis = lam[np.abs(lam.real) <= AXIS_TOLERANCE * np.maximum(1.0, np.abs(lam))].imag
    if axis.size:
        gap = np.min(np.abs(grid[:, None] - np.abs(axis)[None, :]), axis=1)
        grid = grid[gap > 1e-9 * np.maximum(1.0, grid)]
    return grid[grid > 0]


def _loop_response(controller, problem, grid):
    """``L(j omega) = -K(j omega) P(j omega)`` at the plant input on a grid, and the flexible plant ``P``.

    The product of the two frequency responses (not the response of the
    cascade): cheaper, and ``P`` is the same for every controller.
    """
    flexible = ctl.sensing_flexible(problem)
    P = frequency_response(flexible[list(problem.sensors), list(problem.actuators)], grid)
    return -frequency_response(controller.K, grid) @ P, flexible


def disk_margin(controller, problem):
    """The input disk margin (:func:`acsr_core.robustness.input_disk_margin`), mu evaluated where it can be the worst.

    On a frequency grid (uniform, plus a cluster across every resonance of the loop), SLICOT's mu bound is computed
    only where the worst ``mu(S - I/2)`` can be (:func:`acsr_core.robustness.may_be_worst`, with ``L(j omega)`` the
    product of the controller's and the plant's responses). Returns ``None`` if the nominal loop is unstable (no margin).
    """
    if not ctl.closed_loop(controller, problem)[1] < 0:
        return None
    grid = _loop_grid(controller.K, problem.pipeline.flexible, controller.omega0)
    L, flexible = _loop_response(controller, problem, grid)
    return input_disk_margin(flexible, controller.K, list(problem.sensors), list(problem.actuators), grid[may_be_worst(L)])


def delay_margin(controller, problem):
    """The largest equal time delay in every actuator channel the loop tolerates (nondimensional time).

    With the delay ``tau`` the loop gain at the plant input is ``L(s)
    e^{-s tau}``, ``L = -K P`` (:func:`acsr_core.robustness.loop_at_input`);
    a closed-loop pole crosses the imaginary axis at ``j omega`` iff an
    eigenvalue ``lambda`` of ``L(j omega)`` has ``|lambda| = 1`` and
    ``omega tau = arg(lambda) - pi (mod 2 pi)``. The margin is the smallest
    such ``tau`` over the unit-modulus crossings of the eigenvalue moduli on
    a dense grid (linear interpolation between grid points; Chen, Gu and Nett
    1995). ``inf`` if no eigenvalue crosses the unit circle; ``0`` if the
    undelayed loop is unstable.
    """
    if not ctl.closed_loop(controller, problem)[1] < 0:
        return 0.0
    grid = _loop_grid(controller.K, problem.pipeline.flexible, controller.omega0, n_uniform=600, n_per_pole=11)
    lam = np.linalg.eigvals(_loop_response(controller, problem, grid)[0])
    lam = np.take_along_axis(lam, np.argsort(np.abs(lam), axis=1), axis=1)
    modulus = np.abs(lam) - 1.0
    best = math.inf
    for k in range(lam.shape[1]):
        for i in np.flatnonzero(np.sign(modulus[:-1, k]) * np.sign(modulus[1:, k]) < 0):
            t = modulus[i, k] / (modulus[i, k] - modulus[i + 1, k])
            omega = grid[i] + t * (grid[i + 1] - grid[i])
            value = lam[i, k] + t * (lam[i + 1, k] - lam[i, k])
            best = min(best, float(np.mod(np.angle(value) - math.pi, 2 * math.pi) / omega))
    return best


# --------------------------------------------------------------------------- the seeded Monte Carlo

@dataclass(frozen=True)
class Perturbations:
    """The seeded perturbed plants of chapter 09, as stacked state matrices.

    Attributes
    ----------
    A : numpy.ndarray
        ``(n_samples, n, n)`` state matrices of :func:`acsr_core.robustness.perturbed_plant`
        (only ``A`` changes: the mass matrix, the input and output matrices do not).
    basis : numpy.ndarray
        ``(n, n - n_rigid)`` orthonormal basis ``Q1`` of the states orthogonal to
        the rigid-body left-invariant subspace ``W`` (``W A = A2 W``, ``W B_u = 0``,
        the rows of :attr:`acsr_core.decoupling.Decoupled.T_bar_inv` for the
        rigid block). The scatter leaves that subspace alone (the rigid-body
        modes need no stiffness or damping), so in the basis ``[Q1, W^T]``
        every closed loop is block triangular and its flexible eigenvalues are
        those of the ``Q1`` block: the rigid-body zeros are removed exactly,
        not by magnitude.
    frequency_scale, damping_scale : numpy.ndarray
        The samples (:func:`acsr_core.robustness.sample_perturbations`).
    seed : int
        Their seed.
    """

    A: np.ndarray = field(repr=False)
    basis: np.ndarray = field(repr=False)
    frequency_scale: np.ndarray = field(repr=False)
    damping_scale: np.ndarray = field(repr=False)
    seed: int


def perturbations(model, n_samples=200, seed=0, frequency_spread=0.02, damping_range=(0.5, 2.0),
                  n_rigid=6) -> Perturbations:
    """The plants of :func:`acsr_core.robustness.monte_carlo_stability` (same samples for the same arguments).

    Raises
    ------
    ValueError
        If a sample moves the rigid-body subspace (then the quotient of
        :class:`Perturbations` would not be exact).
    """
    fs, ds = sample_perturbations(n_samples, model.fuselage.omega.size, seed, frequency_spread, damping_range)
    A = np.stack([np.asarray(perturbed_plant(model, fs[i], ds[i]).sys.A, dtype=float) for i in range(fs.shape[0])])
    dec = decouple(model.sys, n_rigid=n_rigid)
    W = dec.T_bar_inv[-n_rigid:]
    WA, A2W = W @ A, dec.A2 @ W
    if np.max(np.abs(WA - A2W)) > 1e-8 * np.max(np.abs(W)) * np.max(np.abs(A)):
        raise ValueError("the perturbations move the rigid-body subspace: the flexible quotient is not exact")
    return Perturbations(A, sla.null_space(W), fs, ds, int(seed))


def batched_max_real(A, n_rigid=6):
    """Largest real part of the eigenvalues of each matrix of a stack, the ``n_rigid`` of smallest modulus excluded.

    The batched form of :func:`acsr_core.closedloop.max_real_part`: one
    :func:`numpy.linalg.eigvals` call on the ``(n_samples, n, n)`` stack.
    """
    lam = np.linalg.eigvals(A)
    order = np.argsort(np.abs(lam), axis=1, kind="stable")
    rest = np.take_along_axis(lam, order, axis=1)[:, n_rigid:]
    return rest.real.max(axis=1)


@dataclass(frozen=True)
class MonteCarloResult:
    """A fixed controller closed on every perturbed plant.

    Attributes
    ----------
    max_real : numpy.ndarray
        Largest closed-loop real part per sample (rigid-body eigenvalues removed).
    peak_ratio : numpy.ndarray
        Fuselage 4/rev peak with control over the same sample's peak without (``nan`` where unstable).
    """

    max_real: np.ndarray
    peak_ratio: np.ndarray

    @property
    def stable(self) -> np.ndarray:
        return self.max_real < 0

    @property
    def survival(self) -> float:
        return float(self.stable.mean())


def _sensor_matrices(problem, A):
    """``C_y``, ``D_yw``, ``D_yu`` of the sensors for a stack of state matrices (accelerometers depend on ``A``)."""
    plant = problem.model.sys
    B, C = np.asarray(plant.B, dtype=float), np.asarray(plant.C, dtype=float)
    iw = list(plant.input_labels).index(problem.disturbance)
    iu = [list(plant.input_labels).index(a) for a in problem.actuators]
    rows = [list(plant.output_labels).index("z" + s[1:]) for s in problem.sensors]
    Cy = C[rows]
    if problem.sensor_kind == "displacement":
        n_s = A.shape[0]
        return (np.broadcast_to(Cy, (n_s, *Cy.shape)), np.zeros((n_s, len(rows), 1)),
                np.zeros((n_s, len(rows), len(iu))))
    CA = Cy @ A  # (n_s, p, n)
    return CA @ A, CA @ B[:, [iw]], CA @ B[:, iu]


def monte_carlo(controller, problem, perts: Perturbations) -> MonteCarloResult:
    """Close the fixed controller on every perturbed plant, in one batched eigenvalue and one batched solve.

    The loop is that of :func:`acsr_core.closedloop.close_loop`, built for
    all samples at once; its eigenvalues are those of the flexible quotient
    (:class:`Perturbations`), the rigid-body zeros removed exactly. The 4/rev
    peak of each stable loop is divided by the uncontrolled peak of the same
    perturbed plant.
    """
    plant = problem.model.sys
    B, C = np.asarray(plant.B, dtype=float), np.asarray(plant.C, dtype=float)
    iw = list(plant.input_labels).index(problem.disturbance)
    iu = [list(plant.input_labels).index(a) for a in problem.actuators]
    Bw, Bu = B[:, [iw]], B[:, iu]
    Ak, Bk, Ck, Dk = (np.asarray(m, dtype=float) for m in (controller.K.A, controller.K.B, controller.K.C, controller.K.D))
    A = perts.A
    n_s, n = A.shape[:2]
    nk = Ak.shape[0]
    Cy, Dyw, Dyu = _sensor_matrices(problem, A)
    E = np.linalg.inv(np.eye(len(iu)) - Dk @ Dyu)  # (n_s, m, m)
    Gx, Gk, Gw = E @ Dk @ Cy, E @ Ck, E @ Dk @ Dyw
    Acl = np.empty((n_s, n + nk, n + nk))
    Acl[:, :n, :n] = A + Bu @ Gx
    Acl[:, :n, n:] = Bu @ Gk
    Acl[:, n:, :n] = Bk @ (Cy + Dyu @ Gx)
    Acl[:, n:, n:] = Ak + Bk @ (Dyu @ Gk)
    Bcl = np.concatenate([Bw + Bu @ Gw, Bk @ (Dyw + Dyu @ Gw)], axis=1)
    Q1 = perts.basis
    nf = Q1.shape[1]
    flexible = np.empty((n_s, nf + nk, nf + nk))
    flexible[:, :nf, :nf] = Q1.T @ Acl[:, :n, :n] @ Q1
    flexible[:, :nf, nf:] = Q1.T @ Acl[:, :n, n:]
    flexible[:, nf:, :nf] = Acl[:, n:, :n] @ Q1
    flexible[:, nf:, nf:] = Acl[:, n:, n:]
    worst = batched_max_real(flexible, 0)
    omega = controller.omega0
    fuselage = [list(plant.output_labels).index(name) for name in fuselage_outputs(plant)]
    Cz = C[fuselage]
    X = np.linalg.solve(1j * omega * np.eye(n + nk) - Acl, Bcl.astype(complex))
    X0 = np.linalg.solve(1j * omega * np.eye(n) - A, np.broadcast_to(Bw.astype(complex), (n_s, n, 1)))
    peak = np.abs(Cz @ X[:, :n, 0, None]).max(axis=(1, 2)) / np.abs(Cz @ X0).max(axis=(1, 2))
    return MonteCarloResult(worst, np.where(worst < 0, peak, np.nan))


# --------------------------------------------------------------------------- rotor speed

@dataclass(frozen=True)
class SpeedSweep:
    """Fuselage levels over a band of rotor speeds.

    Attributes
    ----------
    speed_ratio : numpy.ndarray
        Rotor speed over nominal; the hub load is at ``omega0 * speed_ratio``.
    peak_ratio : numpy.ndarray
        Fuselage peak with control over without, at each speed.
    worst_node_ratio : numpy.ndarray
        ``max_i level_i / baseline_i`` over the fuselage nodes at each speed (``inf`` where the loop is unstable).
    """

    speed_ratio: np.ndarray
    peak_ratio: np.ndarray
    worst_node_ratio: np.ndarray


def _fuselage_response(sys, omegas, disturbance):
    rows = [list(sys.output_labels).index(n) for n in fuselage_outputs(sys)]
    col = list(sys.input_labels).index(disturbance)
    return np.abs(frequency_response(sys, omegas)[:, rows, col])


def speed_sweep(controller, problem, speed_ratios, retune=False) -> SpeedSweep:
    """The worst fuselage node over rotor speeds, the controller fixed or retuned to each speed.

    ``retune=False``: the controller designed at ``omega0`` meets the hub load
    at ``omega0 nu`` (one frequency response of the closed loop).
    ``retune=True``: at each speed the method is redesigned at ``omega0 nu``
    with the controller's own settings (``omega0`` tracking) and judged at that frequency.

    Raises
    ------
    ValueError
        For ``retune=True`` with a method not in :data:`acsr_core.controllers.RETUNABLE`.
    """
    nu = np.asarray(speed_ratios, dtype=float)
    omegas = controller.omega0 * nu
    base = _fuselage_response(problem.model.sys, omegas, problem.disturbance)
    if not retune:
        cl, worst = ctl.closed_loop(controller, problem)
        if not worst < 0:
            inf = np.full(nu.size, np.inf)
            return SpeedSweep(nu, inf, inf)
        levels = _fuselage_response(cl, omegas, problem.disturbance)
    else:
        if controller.method not in ctl.RETUNABLE:
            raise ValueError(f"method {controller.method!r} is not retuned; retunable: {', '.join(ctl.RETUNABLE)}")
        levels = np.empty_like(base)
        for i, omega in enumerate(omegas):
            c = ctl.design(controller.method, problem, float(omega), **controller.settings)
            cl, worst = ctl.closed_loop(c, problem)
            levels[i] = _fuselage_response(cl, [omega], problem.disturbance)[0] if worst < 0 else np.inf
    return SpeedSweep(nu, levels.max(axis=1) / base.max(axis=1), (levels / base).max(axis=1))


# --------------------------------------------------------------------------- one row per controller

def speed_sweeps(controller, problem, speed_ratios, tracking_ratios=None) -> tuple:
    """The two sweeps of :func:`speed_sweep` that :func:`metrics` reports: ``(fixed, tracking)``.

    ``tracking`` (``omega0`` retuned at ``tracking_ratios``) is ``None`` without ``tracking_ratios``
    or for a method not in :data:`acsr_core.controllers.RETUNABLE`.
    """
    fixed = speed_sweep(controller, problem, speed_ratios)
    if tracking_ratios is None or controller.method not in ctl.RETUNABLE:
        return fixed, None
    return fixed, speed_sweep(controller, problem, tracking_ratios, retune=True)


def metrics(controller, problem, perts: Perturbations, speed_ratios, tracking_ratios=None, sweeps=None) -> dict:
    """Every metric of chapter 14 for one controller, as one table row (physical units where named).

    ``sweeps``: the :func:`speed_sweeps` of the same arguments, if already computed.
    """
    nom = nominal(controller, problem)
    worst_pole, verdict = controller_poles(controller.K)
    row = {
        "method": controller.method,
        "sensors": problem.sensor_kind,
        "nodes": " ".join(str(n) for n in problem.nodes),
        "controller_order": controller.K.nstates,
        "design_model_order": controller.design_order,
        "controller_max_real": worst_pole,
        "controller_poles": verdict,
        "stable_nominal": nom.stable,
        "peak_ratio": nom.peak_ratio,
        "peak_reduction": 1.0 - nom.peak_ratio,
        "rms_ratio": nom.rms_ratio,
        "gearbox_g": float(nom.controlled_g[0]),
        "gearbox_ratio": float(nom.controlled_g[0] / nom.baseline_g[0]),
        **{f"force_{a}_N": float(f) for a, f in zip(problem.actuators, nom.force_N)},
        **{f"stroke_{a[1:]}_mm": float(s) for a, s in zip(problem.actuators, nom.stroke_mm)},
    }
    dm = disk_margin(controller, problem) if nom.stable else None
    row.update({
        "disk_margin": dm.alpha if dm else 0.0,
        "disk_gain_db": dm.gain_margin_db if dm else 0.0,
        "disk_phase_deg": dm.phase_margin_deg if dm else 0.0,
    })
    tau = delay_margin(controller, problem)
    row["delay_ms"] = 1e3 * to_physical(tau, "time")
    mc = monte_carlo(controller, problem, perts)
    ok = int(mc.stable.sum())
    low, high = wilson_interval(ok, mc.stable.size)
    row.update({
        "mc_survival": mc.survival, "mc_ci95_low": low, "mc_ci95_high": high,
        "mc_peak_ratio_median": float(np.nanmedian(mc.peak_ratio)) if ok else math.nan,
        "mc_peak_ratio_max": float(np.nanmax(mc.peak_ratio)) if ok else math.nan,
    })
    fixed, track = sweeps or speed_sweeps(controller, problem, speed_ratios, tracking_ratios)
    row["speed_worst_node_fixed"] = float(fixed.worst_node_ratio.max())
    row["speed_worst_node_tracking"] = math.nan if track is None else float(track.worst_node_ratio.max())
    row["design_seconds"] = controller.seconds
    return row


@dataclass(frozen=True)
class Comparison:
    """The controllers and their metrics.

    Attributes
    ----------
    rows : list of dict
        One :func:`metrics` row per job, with its ``set`` label and a ``note``
        (the error of a design that failed, whose metrics are then missing).
    controllers : dict
        ``{(set, method, sensor_kind): Controller}`` of the designs that succeeded.
    problems : dict
        ``{(set, sensor_kind): Problem}``.
    perturbations : Perturbations
        The Monte Carlo plants.
    sweeps : dict
        ``{(set, method, sensor_kind): (fixed, tracking)}``: the :func:`speed_sweeps` behind each
        row's speed columns (``tracking`` is ``None`` for a method not retuned).
    """

    rows: list
    controllers: dict = field(repr=False)
    problems: dict = field(repr=False)
    perturbations: Perturbations = field(repr=False)
    sweeps: dict = field(repr=False)


#: The methods whose evaluation takes longest (order-54 and order-40 controllers, redesigned at every tracked speed):
#: :func:`compare` hands their jobs to the workers first, so that no long job is left running alone at the end.
SLOW_METHODS = ("lqg", "hinf")

#: State handed to the worker processes of :func:`compare` (set before they fork, cleared after).
_SHARED: dict = {}


def _paper_order(key):
    label, kind = key
    shared = _SHARED
    return ctl.problem(shared["model"], shared["sets"][label], shared["omega0"], shared["F_z"], sensor_kind=kind).paper_order


def _evaluate(job):
    """Design and evaluate one job: (controller as arrays (a StateSpace does not pickle), row, sweeps)."""
    label, method, kind = job
    shared = _SHARED
    pb = shared["problems"][label, kind]
    try:
        c = ctl.design(method, pb, **shared["options"].get(method, {}))
    except ValueError as error:
        return None, {"set": label, "method": method, "sensors": kind, "note": f"design failed: {error}"}, None
    sweeps = speed_sweeps(c, pb, shared["speed_ratios"], shared["tracking_ratios"])
    row = {"set": label, **metrics(c, pb, shared["perturbations"], shared["speed_ratios"], shared["tracking_ratios"], sweeps),
           "note": ""}
    K = c.K
    packed = {"matrices": tuple(np.asarray(m, dtype=float) for m in (K.A, K.B, K.C, K.D)),
              "fields": {f: getattr(c, f) for f in ("method", "omega0", "design_order", "settings", "seconds", "info")}}
    return packed, row, sweeps


def _unpack(packed, problem):
    A, B, C, D = packed["matrices"]
    fields = packed["fields"]
    K = ct.ss(A, B, C, D, inputs=list(problem.sensors), outputs=list(problem.actuators), name=f"K_{fields['method']}")
    return ctl.Controller(K=K, **fields)


def _map(function, items, processes):
    """``[function(item) for item in items]``, in ``processes`` forked workers when more than one."""
    if processes <= 1 or len(items) <= 1:
        return [function(item) for item in items]
    with multiprocessing.get_context("fork").Pool(min(processes, len(items))) as pool:
        return pool.map(function, items, chunksize=1)


def compare(model, sets, omega0, F_z, methods=tuple(ctl.METHODS), accelerometer_methods=(), accelerometer_sets=(),
            n_samples=200, seed=0, frequency_spread=0.02, damping_range=(0.5, 2.0),
            speed_ratios=np.linspace(0.9, 1.1, 201), tracking_ratios=np.linspace(0.9, 1.1, 9), options=None,
            processes=1) -> Comparison:
    """Design every method on every sensor set (and the accelerometer variants) and evaluate them.

    Parameters
    ----------
    model : acsr_core.coupled.CoupledModel
        The nominal coupled model.
    sets : dict
        ``{label: nodes}``.
    omega0, F_z : float
        Rejected frequency and hub-load amplitude.
    methods : sequence of str
        Methods (:data:`acsr_core.controllers.METHODS`).
    accelerometer_methods, accelerometer_sets : sequence
        Methods and set labels also designed with accelerometers.
    n_samples, seed, frequency_spread, damping_range
        The Monte Carlo (chapter 09's arguments give chapter 09's samples).
    speed_ratios : array_like
        Rotor speeds for the fixed-controller sweep.
    tracking_ratios : array_like or None
        Rotor speeds at which retunable methods are redesigned.
    options : dict, optional
        ``{method: {option: value}}`` passed to the designs.
    processes : int
        Worker processes (forked; the rows do not depend on it).

    Returns
    -------
    Comparison
    """
    options = options or {}
    unknown = [m for m in (*methods, *accelerometer_methods) if m not in ctl.METHODS]
    if unknown:
        raise ValueError(f"unknown methods {', '.join(map(repr, unknown))}; known: {', '.join(ctl.METHODS)}")
    missing = [label for label in accelerometer_sets if label not in sets]
    if missing:
        raise ValueError(f"accelerometer sets {missing} are not among the sets {list(sets)}")
    jobs = [(label, m, "displacement") for label in sets for m in methods]
    jobs += [(label, m, "acceleration") for label in accelerometer_sets for m in accelerometer_methods]
    keys = list(dict.fromkeys((label, kind) for label, _, kind in jobs))
    _SHARED.update(model=model, sets=dict(sets), omega0=omega0, F_z=F_z, options=options,
                   speed_ratios=np.asarray(speed_ratios), tracking_ratios=tracking_ratios)
    try:
        _SHARED["perturbations"] = perts = perturbations(model, n_samples, seed, frequency_spread, damping_range)
        orders = _map(_paper_order, keys, processes)
        _SHARED["problems"] = problems = {
            (label, kind): ctl.problem(model, sets[label], omega0, F_z, sensor_kind=kind, paper_order=order)
            for (label, kind), order in zip(keys, orders)}
        first = sorted(range(len(jobs)), key=lambda i: jobs[i][1] not in SLOW_METHODS)  # the longest jobs handed out first
        results = [None] * len(jobs)
        for i, result in zip(first, _map(_evaluate, [jobs[i] for i in first], processes)):
            results[i] = result
    finally:
        _SHARED.clear()
    controllers = {job: _unpack(packed, problems[job[0], job[2]]) for job, (packed, _, _) in zip(jobs, results)
                   if packed is not None}
    sweeps = {job: swept for job, (_, _, swept) in zip(jobs, results) if swept is not None}
    return Comparison([row for _, row, _ in results], controllers, problems, perts, sweeps)


def table(comparison: Comparison):
    """The rows of a :class:`Comparison` as a DataFrame (one row per set, method and sensor kind)."""
    return pd.DataFrame(comparison.rows)


#: The goal of issue 14: a design with at least this fuselage 4/rev peak reduction, input disk margin and
#: Monte-Carlo survival, no node above ``node_ratio`` times its baseline over the speed band with
#: ``omega0`` tracking, and a controller whose own poles are stable.
GOAL = {"peak_reduction": 0.8, "disk_margin": 0.3, "mc_survival": 0.95, "node_ratio": 1.5}


def goal_checks(frame, peak_reduction=GOAL["peak_reduction"], disk_margin=GOAL["disk_margin"],
                mc_survival=GOAL["mc_survival"], node_ratio=GOAL["node_ratio"], internal_model_counts_as_stable=True):
    """Each criterion of :data:`GOAL` per row of :func:`table`, and whether a row meets them all.

    A row without a tracking sweep (a method not retuned) fails the speed
    criterion: it is not shown. ``internal_model_counts_as_stable`` decides
    whether a controller whose only non-stable poles are the imaginary-axis
    oscillators of an exact internal model (HHC without leakage, the LQG,
    the Youla design) counts as stable; ``False`` asks for every pole in the
    open left half-plane.

    Returns
    -------
    pandas.DataFrame
        Boolean columns ``reduction, margin, survival, speed, controller, all``, indexed as ``frame``.
    """
    accepted = ("stable", "internal model") if internal_model_counts_as_stable else ("stable",)
    checks = pd.DataFrame({
        "reduction": frame["peak_reduction"].fillna(-math.inf) >= peak_reduction,
        "margin": frame["disk_margin"].fillna(0.0) >= disk_margin,
        "survival": frame["mc_survival"].fillna(0.0) >= mc_survival,
        "speed": frame["speed_worst_node_tracking"].fillna(math.inf) <= node_ratio,
        "controller": frame["controller_poles"].isin(accepted),
    }, index=frame.index)
    checks["all"] = checks.all(axis=1)
    return checks
