"""Robustness of a fixed controller: off-design rotor speed, stability margins, model scatter.

Three questions a reviewer asks of any controller designed at one point:

- *Rotor speed.* The controller rejects ``omega0`` exactly (Eq. 14); the
  rotor speed, and with it the blade-passage frequency, varies in flight.
  :func:`fuselage_peak` gives the worst fuselage level at each excitation
  frequency, with and without the controller (the paper's Fig. 8 claim of a
  "neighbourhood" of 4/rev, claim C14).
- *Margins.* :func:`input_disk_margin` is the multivariable disk margin at
  the plant input (Blight, Dailey and Gangsaas 1994; Seiler, Packard and
  Gahinet 2020): the largest simultaneous, independent gain and phase
  variation of the four actuator channels the loop tolerates.
- *Model scatter.* :func:`perturbed_plant` rebuilds the coupled plant with
  each fuselage elastic frequency and each modal damping ratio scaled, and
  :func:`monte_carlo_stability` closes the fixed controllers on seeded random
  samples of such plants.

Sign convention: the paper's loop is ``u = K y`` with positive feedback
(Eq. 10). With the plant ``y = P u``, the loop broken at the plant input is
``u -> P -> K -> u`` with gain ``K P``; in the negative-feedback convention
of margin analysis, ``u = -L u`` with ``L = -K P``, the sensitivity
``S = (I + L)^-1 = (I - K P)^-1``.

References
----------
J. D. Blight, R. L. Dailey and D. Gangsaas, "Practical control law design
for aircraft using multivariable techniques", International Journal of
Control 59(1), 93-137, 1994.

P. Seiler, A. Packard and P. Gahinet, "An introduction to disk margins",
IEEE Control Systems Magazine 40(5), 78-95, 2020.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import control as ct
import numpy as np

from .closedloop import closed_loop_matrix, max_real_part
from .coupled import ACTUATORS, CoupledModel, coupled_plant
from .frequency import frequency_response
from .signals import fuselage_outputs, indices, names, ss
from .units import harmonic_acceleration_in_g

__all__ = [
    "fuselage_peak",
    "band_around",
    "loop_at_input",
    "resonance_grid",
    "DiskMargin",
    "may_be_worst",
    "input_disk_margin",
    "perturbed_plant",
    "sample_perturbations",
    "MonteCarlo",
    "monte_carlo_stability",
    "wilson_interval",
]


def fuselage_peak(sys, omegas, F_z, disturbance="w", outputs=None):
    """Largest vibration level (g) over the fuselage nodes for a hub load ``F_z cos(omega t)``, at each ``omega``.

    The level of node ``i`` at ``omega`` is that of
    :func:`acsr_core.closedloop.vibration_levels`, ``|F_z G_iw(j omega)|
    omega^2`` in g; one frequency response over the whole grid.

    Parameters
    ----------
    sys : control.StateSpace
        Open-loop plant or closed loop, displacement outputs.
    omegas : array_like
        Excitation frequencies (nondimensional; the rotor's nominal speed sets the unit).
    F_z : float
        Hub-load amplitude, the same at every frequency.
    disturbance : str
        The hub-load input.
    outputs : sequence of str, optional
        The outputs over which the peak is taken (default :func:`acsr_core.signals.fuselage_outputs`).

    Returns
    -------
    peak : numpy.ndarray
        Peak level (g) at each frequency.
    node : numpy.ndarray
        Index into ``outputs`` of the node where it occurs.
    """
    omegas = np.atleast_1d(np.asarray(omegas, dtype=float))
    outputs = fuselage_outputs(sys) if outputs is None else names(outputs, "output")
    rows = indices(outputs, list(sys.output_labels), "outputs", "outputs")
    col = indices([disturbance], list(sys.input_labels), "disturbance", "inputs")[0]
    G = frequency_response(sys, omegas)[:, rows, col]
    levels = harmonic_acceleration_in_g(F_z * G, omegas[:, None])
    return levels.max(axis=1), levels.argmax(axis=1)


def band_around(omegas, better, centre, edge: str = "inside"):
    """The contiguous frequency band around ``centre`` where ``better`` holds (None if it fails at the centre).

    Parameters
    ----------
    omegas : array_like
        Ascending frequencies.
    better : array_like of bool
        Where the controlled response is below the uncontrolled one.
    centre : float
        The frequency the band must contain (``omega0``); its nearest grid
        point must satisfy ``better``.
    edge : str
        ``"inside"``: the first and last frequencies of the band;
        ``"outside"``: the first frequencies beyond it where ``better`` fails
        (the grid's ends where it never fails).

    Returns
    -------
    tuple of float or None
        ``(low, high)``.
    """
    if edge not in ("inside", "outside"):
        raise ValueError(f"edge must be 'inside' or 'outside', got {edge!r}")
    omegas, better = np.asarray(omegas, dtype=float), np.asarray(better, dtype=bool)
    i0 = int(np.argmin(np.abs(omegas - centre)))
    if not better[i0]:
        return None
    lo = hi = i0
    while lo > 0 and better[lo - 1]:
        lo -= 1
    while hi < omegas.size - 1 and better[hi + 1]:
        hi += 1
    if edge == "inside":
        return omegas[lo], omegas[hi]
    return omegas[max(lo - 1, 0)], omegas[min(hi + 1, omegas.size - 1)]


def loop_at_input(plant, K, sensors, actuators):
    """The negative-feedback loop gain at the plant input, ``L = -K P_yu``, for the paper's ``u = K y``.

    Parameters
    ----------
    plant : control.StateSpace
        A plant whose inputs include ``actuators`` and outputs include ``sensors``
        (the full plant, or its flexible part).
    K : control.StateSpace
        The controller, inputs in the order of ``sensors``, outputs in that of ``actuators``.
    sensors, actuators : sequence of str
        The signals of the loop.

    Returns
    -------
    control.StateSpace
        ``L``, square (one input and output per actuator); its state is the plant's then the controller's.
    """
    sensors, actuators = names(sensors, "sensor"), names(actuators, "actuator")
    iy = indices(sensors, list(plant.output_labels), "sensors", "outputs")
    iu = indices(actuators, list(plant.input_labels), "actuators", "inputs")
    if (K.ninputs, K.noutputs) != (len(sensors), len(actuators)):
        raise ValueError(f"K has {K.ninputs} inputs and {K.noutputs} outputs, expected {len(sensors)} and {len(actuators)}")
    A, B, C, D = (np.asarray(m, dtype=float) for m in (plant.A, plant.B, plant.C, plant.D))
    Bu, Cy, Dyu = B[:, iu], C[iy], D[np.ix_(iy, iu)]
    Ak, Bk, Ck, Dk = (np.asarray(m, dtype=float) for m in (K.A, K.B, K.C, K.D))
    # y = P u (state x), then v = K y (state x_K): L = -K P
    A_l = np.block([[A, np.zeros((A.shape[0], Ak.shape[0]))], [Bk @ Cy, Ak]])
    B_l = np.vstack([Bu, Bk @ Dyu])
    C_l = -np.hstack([Dk @ Cy, Ck])
    D_l = -Dk @ Dyu
    return ss(A_l, B_l, C_l, D_l, actuators, [f"{a}_loop" for a in actuators], "L_input")


def resonance_grid(systems, omega_max, n_uniform=400, omega_min=1e-3, n_per_pole=9, widths=4.0):
    """A frequency grid for lightly damped systems: uniform samples plus a cluster around every resonance.

    Around each eigenvalue ``lambda`` with ``0 < Im lambda <= omega_max`` it
    adds ``n_per_pole`` points over ``Im lambda +- widths |Re lambda|`` (the
    half-power band is ``+- |Re lambda|``), where a sampled peak would
    otherwise be missed.

    Parameters
    ----------
    systems : sequence of control.StateSpace
        Systems whose eigenvalues set the clusters.
    omega_max : float
        Upper end of the grid.
    n_uniform : int
        Uniform samples on ``[omega_min, omega_max]``.
    omega_min : float
        Lower end (positive: ``omega = 0`` is an eigenvalue of a plant with rigid-body modes).
    n_per_pole : int
        Samples per resonance cluster.
    widths : float
        Half-width of a cluster in units of ``|Re lambda|``.

    Returns
    -------
    numpy.ndarray
        Sorted unique frequencies inside ``[omega_min, omega_max]``.
    """
    if not 0 < omega_min < omega_max:
        raise ValueError(f"need 0 < omega_min < omega_max, got {omega_min!r}, {omega_max!r}")
    parts = [np.linspace(omega_min, omega_max, int(n_uniform))]
    offsets = np.linspace(-widths, widths, int(n_per_pole))
    for sys in systems:
        lam = np.linalg.eigvals(np.asarray(sys.A, dtype=float))
        lam = lam[(lam.imag > 0) & (lam.imag <= omega_max)]
        parts.append((lam.imag[:, None] + offsets[None, :] * np.abs(lam.real)[:, None]).ravel())
    grid = np.unique(np.concatenate(parts))
    return grid[(grid >= omega_min) & (grid <= omega_max)]


@dataclass(frozen=True)
class DiskMargin:
    """The worst-case balanced disk margin of a loop over a frequency grid.

    Attributes
    ----------
    alpha : float
        Disk margin (skew 0): the loop stays stable for every simultaneous
        complex gain in each channel inside the disk of "radius" ``alpha``.
    gain_margin_db : float
        The gain variation it guarantees, ``+- gain_margin_db`` dB in every channel at once.
    phase_margin_deg : float
        The phase variation it guarantees, ``+- phase_margin_deg`` degrees in every channel at once.
    omega : float
        Frequency of the worst case.
    alpha_omega : numpy.ndarray
        The frequency-dependent margin on the grid.
    omegas : numpy.ndarray
        The grid.
    """

    alpha: float
    gain_margin_db: float
    phase_margin_deg: float
    omega: float
    alpha_omega: np.ndarray = dataclasses.field(repr=False)
    omegas: np.ndarray = dataclasses.field(repr=False)


#: Relative slack of :func:`may_be_worst`: its bounds come from another evaluation of ``S - I/2`` than
#: ``control.disk_margins``'s (other rounding), and must not drop the worst frequency for that.
WORST_SLACK = 1e-6


def may_be_worst(L_jw) -> np.ndarray:
    """Where on a grid the structured singular value ``mu(S - I/2)`` of :func:`input_disk_margin` can be largest.

    For one complex scalar uncertainty per channel, ``rho(M) <= mu(M) <=
    sigma_max(M)`` (spectral radius, largest singular value). The largest
    ``mu`` of the grid is at least the largest ``rho``; a frequency whose
    ``sigma_max`` is below that cannot hold it. ``L_jw`` is the loop's
    response ``L(j omega)``, shape ``(n_omega, m, m)``; the mask is ``True``
    where ``sigma_max >= (1 - WORST_SLACK) max rho``.
    """
    eye = np.eye(L_jw.shape[-1])
    M = np.linalg.inv(eye + L_jw) - 0.5 * eye
    upper = np.linalg.norm(M, 2, axis=(1, 2))
    lower = np.max(np.abs(np.linalg.eigvals(M)), axis=1)
    return upper >= (1 - WORST_SLACK) * lower.max()


def input_disk_margin(plant, K, sensors, actuators, omegas, curve: bool = True) -> DiskMargin:
    """Multivariable disk margin at the plant input of the loop ``u = K y`` (:func:`control.disk_margins`).

    ``control.disk_margins`` evaluates the structured singular value (upper
    bound, SLICOT ``AB13MD``) of ``S - I/2`` with one complex scalar
    uncertainty per channel, at each frequency of ``omegas``; the margin is
    its reciprocal, minimised over the grid. A sampled minimum is an upper
    bound of the true margin: use :func:`resonance_grid`. The margin means
    something only if the nominal closed loop is stable; that is checked.
    With ``curve=False`` the bound is evaluated only where the worst can be
    (:func:`may_be_worst`, usually a few frequencies of hundreds): the same
    margin, gain, phase and frequency, bit for bit, for a fraction of the time.

    Parameters
    ----------
    plant : control.StateSpace
        The plant (flexible part or full; rigid-body modes uncontrollable from
        ``u`` do not change ``L`` but put eigenvalues at ``s = 0``: keep
        ``omegas`` positive).
    K : control.StateSpace
        The controller of ``u = K y``.
    sensors, actuators : sequence of str
        The loop's signals.
    omegas : array_like
        Positive frequencies.
    curve : bool
        If True (default) the margin at every frequency of ``omegas``, else only
        at those :func:`may_be_worst` keeps (``DiskMargin.omegas`` and
        ``alpha_omega`` then hold those).

    Returns
    -------
    DiskMargin

    Raises
    ------
    ValueError
        If the loop ``u = K y`` is not stable on ``plant`` (eigenvalues within
        ``1e-6 ||A||`` of zero, rigid-body modes, are not counted), or the
        grid is empty or not positive.
    """
    omegas = np.asarray(omegas, dtype=float)
    if omegas.ndim != 1 or omegas.size == 0 or np.any(omegas <= 0) or not np.all(np.isfinite(omegas)):
        raise ValueError("omegas must be a non-empty 1-D array of positive finite frequencies")
    L = loop_at_input(plant, K, sensors, actuators)
    A_cl = np.asarray(L.A) - np.asarray(L.B) @ np.linalg.solve(np.eye(L.ninputs) + np.asarray(L.D), np.asarray(L.C))
    lam = np.linalg.eigvals(A_cl)
    moving = lam[np.abs(lam) > 1e-6 * max(1.0, np.linalg.norm(A_cl, 1))]
    if moving.size and moving.real.max() >= 0:
        raise ValueError(f"the closed loop is unstable (an eigenvalue has real part {moving.real.max():.3g}): no margin")
    if not curve:
        omegas = omegas[may_be_worst(frequency_response(L, omegas))]
    alpha, gm, pm = ct.disk_margins(L, omegas, skew=0.0, returnall=True)
    i = int(np.argmin(alpha))
    return DiskMargin(float(alpha[i]), float(np.min(gm)), float(np.min(pm)), float(omegas[i]), alpha, omegas)


def perturbed_plant(model: CoupledModel, frequency_scale=None, damping_scale=None) -> CoupledModel:
    """The coupled plant of Eq. 1 with each fuselage elastic frequency and modal damping ratio scaled.

    Mode ``k`` gets the frequency ``omega_k * frequency_scale[k]`` (mode
    shapes kept, :meth:`acsr_core.coupled.ModalFuselage.with_frequencies`)
    and the damping ratio ``zeta_k * damping_scale[k]``, ``zeta_k`` the
    model's own (:meth:`acsr_core.coupled.ModalFuselage.damping`). Mounts,
    masses and mode shapes are unchanged.

    Parameters
    ----------
    model : acsr_core.coupled.CoupledModel
        The nominal coupled model (e.g. :func:`acsr_core.updating.study_plant`).
    frequency_scale, damping_scale : array_like, optional
        Positive factors, one per elastic mode (default all 1).

    Returns
    -------
    acsr_core.coupled.CoupledModel

    Raises
    ------
    ValueError
        If a factor array has the wrong length or a non-positive or non-finite entry.
    """
    n_modes = model.fuselage.omega.size
    fs = _factors(frequency_scale, n_modes, "frequency_scale")
    ds = _factors(damping_scale, n_modes, "damping_scale")
    zeta = model.fuselage.damping(model.table.beta_F) * ds
    return coupled_plant(model.fuselage.with_frequencies(model.fuselage.omega * fs), model.table, zeta=zeta)


def _factors(values, n, name):
    if values is None:
        return np.ones(n)
    values = np.asarray(values, dtype=float)
    if values.shape != (n,) or not np.all(np.isfinite(values)) or np.any(values <= 0):
        raise ValueError(f"{name} must hold {n} positive finite factors, one per elastic mode")
    return values


def sample_perturbations(n_samples, n_modes, seed, frequency_spread=0.02, damping_range=(0.5, 2.0)):
    """Seeded random factors: frequencies uniform in ``1 +- frequency_spread``, damping log-uniform in ``damping_range``.

    Parameters
    ----------
    n_samples, n_modes : int
        Samples and elastic modes.
    seed : int
        Seed of :func:`numpy.random.default_rng`; the same seed gives the same samples.
    frequency_spread : float
        Half-width of the uniform relative frequency scatter, ``0 <= spread < 1``.
    damping_range : tuple of float
        ``(low, high)``, ``0 < low <= high``, of the damping factor; ``log`` of the factor is uniform.

    Returns
    -------
    frequency_scale, damping_scale : numpy.ndarray
        ``(n_samples, n_modes)`` each.
    """
    if not (int(n_samples) >= 1 and int(n_modes) >= 1):
        raise ValueError("n_samples and n_modes must be positive integers")
    if not 0 <= frequency_spread < 1:
        raise ValueError(f"frequency_spread must be in [0, 1), got {frequency_spread!r}")
    low, high = (float(x) for x in damping_range)
    if not 0 < low <= high:
        raise ValueError(f"damping_range must be (low, high) with 0 < low <= high, got {damping_range!r}")
    rng = np.random.default_rng(seed)
    shape = (int(n_samples), int(n_modes))
    fs = 1.0 + rng.uniform(-frequency_spread, frequency_spread, shape)
    ds = np.exp(rng.uniform(np.log(low), np.log(high), shape))
    return fs, ds


@dataclass(frozen=True)
class MonteCarlo:
    """Fixed controllers closed on perturbed plants.

    Attributes
    ----------
    names : tuple of str
        One name per controller (e.g. the sensor set).
    max_real : numpy.ndarray
        ``(n_samples, n_controllers)``: largest closed-loop real part, rigid-body zeros excluded.
    frequency_scale, damping_scale : numpy.ndarray
        The samples, ``(n_samples, n_modes)``.
    """

    names: tuple
    max_real: np.ndarray
    frequency_scale: np.ndarray
    damping_scale: np.ndarray

    @property
    def stable(self) -> np.ndarray:
        """``max_real < 0``, per sample and controller."""
        return self.max_real < 0

    def fraction_stable(self) -> dict:
        """Fraction of stable samples per controller."""
        return {name: float(self.stable[:, i].mean()) for i, name in enumerate(self.names)}


def monte_carlo_stability(model: CoupledModel, controllers: dict, n_samples=200, seed=0, frequency_spread=0.02,
                          damping_range=(0.5, 2.0), actuators=None, n_rigid=6, progress=None) -> MonteCarlo:
    """Close fixed controllers on seeded random perturbations of the coupled plant (:func:`perturbed_plant`).

    Every controller meets the same samples (common random numbers), so the
    fractions compare the controllers and not the draws.

    Parameters
    ----------
    model : acsr_core.coupled.CoupledModel
        The nominal model.
    controllers : dict
        ``{name: (K, sensors)}``: a controller of ``u = K y`` and its sensor outputs.
    n_samples, seed, frequency_spread, damping_range
        As :func:`sample_perturbations`.
    actuators : sequence of str, optional
        Actuator inputs (default :data:`acsr_core.coupled.ACTUATORS`).
    n_rigid : int
        Rigid-body eigenvalues excluded from the stability test.
    progress : callable, optional
        Called as ``progress(done, total)`` after each sample.

    Returns
    -------
    MonteCarlo
    """
    actuators = list(actuators or ACTUATORS)
    if not controllers:
        raise ValueError("no controllers given")
    n_modes = model.fuselage.omega.size
    fs, ds = sample_perturbations(n_samples, n_modes, seed, frequency_spread, damping_range)
    names = tuple(controllers)
    worst = np.empty((fs.shape[0], len(names)))
    for i in range(fs.shape[0]):
        plant = perturbed_plant(model, fs[i], ds[i]).sys
        for j, name in enumerate(names):
            K, sensors = controllers[name]
            worst[i, j] = max_real_part(closed_loop_matrix(plant, K, list(sensors), actuators), n_rigid)
        if progress is not None:
            progress(i + 1, fs.shape[0])
    return MonteCarlo(names, worst, fs, ds)


def wilson_interval(successes, n, z=1.959963984540054):
    """Wilson score interval of a binomial proportion (default 95 %): ``(low, high)``.

    Unlike the normal approximation it stays inside ``[0, 1]`` and is
    meaningful for 0 or ``n`` successes, the usual outcome of a stability
    Monte Carlo.

    References
    ----------
    E. B. Wilson, "Probable inference, the law of succession, and statistical
    inference", Journal of the American Statistical Association 22(158),
    209-212, 1927.
    """
    n = int(n)
    if n < 1 or not 0 <= successes <= n:
        raise ValueError(f"need n >= 1 and 0 <= successes <= n, got {successes!r} of {n!r}")
    p = successes / n
    centre = (p + z**2 / (2 * n)) / (1 + z**2 / n)
    half = z * np.sqrt(p * (1 - p) / n + z**2 / (4 * n**2)) / (1 + z**2 / n)
    return float(max(0.0, centre - half)), float(min(1.0, centre + half))
