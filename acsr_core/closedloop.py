"""The reduced-order controller on the full-order plant (Section III.C).

The controller ``K`` is designed on a truncated flexible model; the paper's
test of a design is the closed loop ``u = K y`` (positive feedback, Eq. 10)
with the *full* model: all flexible modes and the rigid-body modes. The
sensors measure total motion, so ``y`` contains the rigid-body displacement
the design never saw. The actuator forces act inside the gearbox mounts, in
equal and opposite pairs: they cannot move the rigid-body modes
(uncontrollable), so those modes stay closed-loop eigenvalues at zero
whatever ``K`` is (in modal coordinates the closed-loop state matrix is block
triangular), but the rigid motion the hub load causes does reach ``K`` and
drives ``u``. Stability is therefore judged on all eigenvalues but the
``n_rigid`` closest to zero (6 here: 3 rigid modes, each a defective 2 x 2
block, computed at about 1e-8 rather than 0).

References
----------
B. A. Francis, *A Course in H-infinity Control Theory*, Lecture Notes in
Control and Information Sciences 88, Springer, 1987, Ch. 4 (internal stability).
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from acsr_core.balancing import balanced_realization
from acsr_core.decoupling import Decoupled, decouple
from acsr_core.factorization import _indices, _inverse, _names, _ss, evaluate
from acsr_core.rejection import Design, design
from acsr_core.units import harmonic_acceleration_in_g

__all__ = [
    "close_loop",
    "split_spectrum",
    "max_real_part",
    "is_stable",
    "harmonic_response",
    "vibration_levels",
    "control_forces",
    "fuselage_outputs",
    "fuselage_levels",
    "ACTUATORS",
    "sensor_outputs",
    "Pipeline",
    "prepare",
    "reduced_model",
    "OrderResult",
    "design_at_order",
    "order_search",
    "SetStudy",
    "study_set",
]

#: The four actuator inputs of the coupled plant, in the order of Table 4.
ACTUATORS = ("u39", "u48", "u46", "u37")


def close_loop(plant, K, sensors, actuators, disturbance="w"):
    """The closed loop of a plant with ``u = K y`` (positive feedback, Eq. 10).

    With the plant ``x' = A x + B_w w + B_u u``, all outputs
    ``z = C x + D_w w + D_u u``, the sensors ``y = C_y x + D_yw w + D_yu u`` and
    ``K = (A_K, B_K, C_K, D_K)``, the loop equation
    ``(I - D_K D_yu) u = D_K C_y x + C_K x_K + D_K D_yw w`` is solved for ``u``
    and the closed loop has the state ``(x, x_K)``.

    Parameters
    ----------
    plant : control.StateSpace
        The full-order plant with named inputs and outputs.
    K : control.StateSpace
        The controller, inputs in the order of ``sensors``, outputs in the
        order of ``actuators``. If its inputs (outputs) carry names of plant
        outputs (inputs) they must be exactly ``sensors`` (``actuators``).
    sensors : sequence of str
        Plant outputs fed to ``K``.
    actuators : sequence of str
        Plant inputs driven by ``K``.
    disturbance : str or sequence of str
        Plant inputs kept as closed-loop inputs; other plant inputs are zero.

    Returns
    -------
    control.StateSpace
        Inputs: the disturbance. Outputs: every plant output, in the plant's
        order, followed by the actuator forces named as ``actuators``. States:
        the plant's, then the controller's.

    Raises
    ------
    ValueError
        If sensors are not plant outputs, actuators or the disturbance not
        plant inputs, a list is empty or repeated, the disturbance is also an
        actuator, ``K`` does not fit, or ``I - D_K D_yu`` is singular (an
        ill-posed algebraic loop).
    """
    sensors, actuators = _names(sensors, "sensor"), _names(actuators, "actuator")
    disturbance = _names(disturbance, "disturbance")
    iy = _indices(sensors, plant.output_labels, "sensors", "outputs")
    iu = _indices(actuators, plant.input_labels, "actuators", "inputs")
    iw = _indices(disturbance, plant.input_labels, "disturbances", "inputs")
    both = [n for n in disturbance if n in actuators]
    if both:
        raise ValueError(f"inputs {', '.join(both)} given as both disturbance and actuator")
    clash = [n for n in actuators if n in plant.output_labels]
    if clash:
        raise ValueError(f"actuator names {', '.join(clash)} are also plant outputs: closed-loop outputs would clash")
    if (K.ninputs, K.noutputs) != (len(sensors), len(actuators)):
        raise ValueError(
            f"K has {K.ninputs} inputs and {K.noutputs} outputs, "
            f"expected {len(sensors)} sensors and {len(actuators)} actuators"
        )
    for labels, given, names in (
        (K.input_labels, sensors, plant.output_labels),
        (K.output_labels, actuators, plant.input_labels),
    ):
        if all(n in names for n in labels) and list(labels) != given:
            raise ValueError(f"K's signals are named {list(labels)}, in another order than {given}")

    A, B, C, D = (np.asarray(m, dtype=float) for m in (plant.A, plant.B, plant.C, plant.D))
    Ak, Bk, Ck, Dk = (np.asarray(m, dtype=float) for m in (K.A, K.B, K.C, K.D))
    Bw, Bu, Dw, Du = B[:, iw], B[:, iu], D[:, iw], D[:, iu]
    Cy, Dyw, Dyu = C[iy], Dw[iy], Du[iy]
    E = _inverse(np.eye(len(actuators)) - Dk @ Dyu, "I - D_K D_yu is singular: the feedback loop is ill-posed")
    # u = Gx x + Gk x_K + Gw w
    Gx, Gk, Gw = E @ Dk @ Cy, E @ Ck, E @ Dk @ Dyw
    y_x, y_k, y_w = Cy + Dyu @ Gx, Dyu @ Gk, Dyw + Dyu @ Gw
    Acl = np.block([[A + Bu @ Gx, Bu @ Gk], [Bk @ y_x, Ak + Bk @ y_k]])
    Bcl = np.vstack([Bw + Bu @ Gw, Bk @ y_w])
    Ccl = np.block([[C + Du @ Gx, Du @ Gk], [Gx, Gk]])
    Dcl = np.vstack([Dw + Du @ Gw, Gw])
    return _ss(Acl, Bcl, Ccl, Dcl, disturbance, list(plant.output_labels) + actuators, "closed_loop")


def split_spectrum(sys, n_rigid=6):
    """Eigenvalues of a state matrix split into the ``n_rigid`` closest to zero and the rest.

    Parameters
    ----------
    sys : control.StateSpace or array_like
        The system (its ``A``) or a square matrix.
    n_rigid : int
        How many eigenvalues are the rigid-body zeros (6 for the fuselage:
        3 modes, 2 eigenvalues each).

    Returns
    -------
    rigid, rest : numpy.ndarray
        The ``n_rigid`` eigenvalues of smallest modulus, and the others.
    """
    A = np.asarray(getattr(sys, "A", sys), dtype=float)
    if not 0 <= n_rigid <= A.shape[0]:
        raise ValueError(f"n_rigid must be between 0 and {A.shape[0]}, got {n_rigid}")
    eigenvalues = np.linalg.eigvals(A)
    order = np.argsort(np.abs(eigenvalues), kind="stable")
    return eigenvalues[order[:n_rigid]], eigenvalues[order[n_rigid:]]


def max_real_part(sys, n_rigid=6):
    """Largest real part of the eigenvalues but the ``n_rigid`` rigid-body zeros.

    The order search tabulates it: negative means the closed loop is stable
    apart from the rigid-body modes, which feedback of internal forces cannot move.

    Parameters
    ----------
    sys : control.StateSpace or array_like
        The closed loop (or its state matrix).
    n_rigid : int
        Number of eigenvalues excluded (those closest to zero).

    Returns
    -------
    float
        ``max Re(lambda)`` over the remaining eigenvalues (``-inf`` if none remain).
    """
    rest = split_spectrum(sys, n_rigid)[1]
    return float(rest.real.max()) if rest.size else -np.inf


def is_stable(sys, n_rigid=6):
    """Whether every eigenvalue but the ``n_rigid`` rigid-body zeros has negative real part.

    Parameters
    ----------
    sys : control.StateSpace or array_like
        The closed loop (or its state matrix).
    n_rigid : int
        Number of eigenvalues excluded (those closest to zero).

    Returns
    -------
    bool
        ``max_real_part(sys, n_rigid) < 0``.
    """
    return bool(max_real_part(sys, n_rigid) < 0)


def _check_load(omega, F_z):
    if not (np.isfinite(omega) and omega > 0):
        raise ValueError(f"the frequency must be positive and finite, got {omega!r}")
    if not np.isfinite(F_z):
        raise ValueError(f"the hub-load amplitude F_z must be finite, got {F_z!r}")


def _column(sys, omega, disturbance):
    """The response of every output to a unit harmonic ``disturbance`` at ``omega``."""
    iw = _indices(_names(disturbance, "disturbance"), sys.input_labels, "disturbances", "inputs")
    return harmonic_response(sys, omega)[:, iw[0]]


def harmonic_response(sys, omega):
    """Complex steady-state amplitudes at one frequency: ``C (j omega I - A)^-1 B + D``.

    One linear solve ``(j omega I - A) X = B``, no frequency sweep.

    Parameters
    ----------
    sys : control.StateSpace
        The system (open or closed loop).
    omega : float
        Frequency, nondimensional.

    Returns
    -------
    numpy.ndarray
        Complex ``(noutputs, ninputs)`` array: output ``i`` is
        ``Re(G_ij e^{j omega t})`` for the input ``j`` equal to ``cos(omega t)``.
    """
    return evaluate(sys, 1j * float(omega))


def vibration_levels(sys, omega, F_z, disturbance="w", outputs=None):
    """Vibratory acceleration in g at the displacement outputs for a hub load ``F_z cos(omega t)``.

    Level ``|z| omega^2`` of the complex displacement ``z = F_z G_zw(j omega)``,
    in g through :func:`acsr_core.units.harmonic_acceleration_in_g`.

    Parameters
    ----------
    sys : control.StateSpace
        Open-loop plant or closed loop (:func:`close_loop`), displacement outputs.
    omega : float
        Frequency, nondimensional (4/rev is 4).
    F_z : float
        Hub-load amplitude, nondimensional (Table 1).
    disturbance : str
        The input carrying the hub load.
    outputs : sequence of str, optional
        Outputs to report, in this order (default: all).

    Returns
    -------
    numpy.ndarray
        Acceleration amplitudes in g, one per output.
    """
    _check_load(omega, F_z)
    column = _column(sys, omega, disturbance)
    if outputs is not None:
        column = column[_indices(_names(outputs, "output"), sys.output_labels, "outputs", "outputs")]
    return harmonic_acceleration_in_g(F_z * column, omega)


def fuselage_outputs(sys) -> list[str]:
    """The fuselage node outputs ``z1, z2, ...`` of a plant or closed loop (``z0``, the gearbox, left out)."""
    return [n for n in sys.output_labels if n.startswith("z") and n[1:].isdigit() and n != "z0"]


def fuselage_levels(sys, omega, F_z, disturbance="w") -> dict:
    """Vibration level in g of every fuselage node, ``{node: level}``, from the outputs ``z1, z2, ...``.

    Node 0 (the gearbox c.g., output ``z0``) is left out: the sensor-set rules
    rank fuselage nodes only.
    """
    names = fuselage_outputs(sys)
    values = vibration_levels(sys, omega, F_z, disturbance, outputs=names)
    return {int(name[1:]): float(v) for name, v in zip(names, values)}


def control_forces(closed_loop, omega, F_z, actuators, disturbance="w"):
    """Magnitude and phase of the actuator forces at one frequency (Table 4).

    Parameters
    ----------
    closed_loop : control.StateSpace
        The closed loop of :func:`close_loop` (it has the forces as outputs).
    omega : float
        Frequency, nondimensional.
    F_z : float
        Hub-load amplitude, nondimensional.
    actuators : sequence of str
        The force outputs to report.
    disturbance : str
        The input carrying the hub load.

    Returns
    -------
    magnitude : numpy.ndarray
        Force amplitudes, nondimensional (force unit ``m_b Omega^2 R``).
    phase_deg : numpy.ndarray
        Phase in degrees relative to the hub load: force ``i`` is
        ``magnitude_i cos(omega t + phase_i)`` for the load ``F_z cos(omega t)``.
    """
    _check_load(omega, F_z)
    column = _column(closed_loop, omega, disturbance)
    forces = F_z * column[_indices(_names(actuators, "actuator"), closed_loop.output_labels, "actuators", "outputs")]
    return np.abs(forces), np.degrees(np.angle(forces))


def sensor_outputs(nodes) -> list[str]:
    """Plant output names of sensor nodes (node ``n`` is output ``"z<n>"``); distinct, non-empty."""
    nodes = [int(n) for n in nodes]
    if not nodes:
        raise ValueError("a sensor set needs at least one node")
    repeated = sorted({n for n in nodes if nodes.count(n) > 1})
    if repeated:
        raise ValueError(f"sensor nodes repeated: {repeated}")
    return [f"z{n}" for n in nodes]


@dataclass(frozen=True)
class Pipeline:
    """Everything of Section II that does not depend on the reduced order, for one sensor set.

    Attributes
    ----------
    plant : control.StateSpace
        The full-order plant (Eq. 1).
    sensors : tuple of str
        Sensor outputs (``y = z``, Eq. 4 with ``C1 = C2``).
    actuators : tuple of str
        Control inputs.
    disturbance : str
        The hub-load input.
    omega0 : float
        Rejected frequency.
    decoupled : acsr_core.decoupling.Decoupled
        The split of Eq. 2.
    flexible : control.StateSpace
        The 46-state flexible part from ``(w, u)`` to the sensors: the system the paper balances.
    balanced : control.StateSpace
        Its balanced realization (Eq. 3).
    hsv : numpy.ndarray
        Its Hankel singular values (Table 3 for set I).
    """

    plant: ct.StateSpace
    sensors: tuple
    actuators: tuple
    disturbance: str
    omega0: float
    decoupled: Decoupled
    flexible: ct.StateSpace
    balanced: ct.StateSpace
    hsv: np.ndarray


def prepare(plant, sensor_nodes, omega0, actuators=ACTUATORS, disturbance="w", n_rigid=6):
    """Decouple the plant (Eq. 2) and balance its flexible part for one sensor set (Eq. 3).

    Parameters
    ----------
    plant : control.StateSpace
        Full-order plant with inputs ``w, u..`` and outputs ``z0..z64``.
    sensor_nodes : sequence of int
        Sensor nodes.
    omega0 : float
        Rejected frequency (4/rev: 4).
    actuators : sequence of str
        Control inputs (default the four mounts, Table 4 order).
    disturbance : str
        Hub-load input.
    n_rigid : int
        Number of zero eigenvalues (rigid-body states) split off.

    Returns
    -------
    Pipeline
    """
    if not (np.isfinite(omega0) and omega0 > 0):
        raise ValueError(f"omega0 must be a positive finite frequency, got {omega0!r}")
    sensors = sensor_outputs(sensor_nodes)
    _indices(sensors, plant.output_labels, "sensors", "outputs")
    actuators = _names(actuators, "actuator")
    dec = decouple(plant, n_rigid=n_rigid)
    flex = dec.flexible
    iu = _indices([disturbance, *actuators], flex.input_labels, "inputs", "inputs")
    iy = _indices(sensors, flex.output_labels, "sensors", "outputs")
    A, B, C, D = (np.asarray(m, dtype=float) for m in (flex.A, flex.B, flex.C, flex.D))
    flexible = _ss(A, B[:, iu], C[iy], D[np.ix_(iy, iu)], [disturbance, *actuators], sensors, "flexible")
    balanced, _, _, hsv = balanced_realization(flexible)
    return Pipeline(plant, tuple(sensors), tuple(actuators), disturbance, float(omega0), dec, flexible, balanced, hsv)


def reduced_model(pipeline: Pipeline, r: int):
    """The reduced model of Eq. 4: the first ``r`` states of the balanced realization."""
    n = pipeline.balanced.nstates
    if not (isinstance(r, (int, np.integer)) and 1 <= r <= n):
        raise ValueError(f"reduced order r must be an integer in 1..{n}, got {r!r}")
    b = pipeline.balanced
    A, B, C, D = (np.asarray(m, dtype=float) for m in (b.A, b.B, b.C, b.D))
    return _ss(A[:r, :r], B[:r], C[:, :r], D, b.input_labels, b.output_labels, f"reduced_r{r}")


@dataclass(frozen=True)
class OrderResult:
    """The controller designed on order ``r`` and its closed loop with the full plant.

    Attributes
    ----------
    order : int
        Reduced order ``r``.
    design : acsr_core.rejection.Design
        The design on the reduced model (Eqs. 5-15).
    closed_loop : control.StateSpace
        Full plant with ``u = K y`` (:func:`close_loop`): input ``w``, outputs ``z0..z64`` and the forces.
    max_real : float
        Largest real part of the closed-loop eigenvalues but the rigid-body zeros.
    stable : bool
        ``max_real < 0``.
    """

    order: int
    design: Design
    closed_loop: ct.StateSpace
    max_real: float
    stable: bool


def design_at_order(pipeline: Pipeline, r: int, **options) -> OrderResult:
    """Design on the order-``r`` model (Eq. 4) and close the loop on the full plant (Section III.C).

    ``options`` go to :func:`acsr_core.rejection.design` (``F``, ``H``, ``p``, ``c``).
    """
    reduced = reduced_model(pipeline, r)
    d = design(reduced, pipeline.disturbance, list(pipeline.actuators), list(pipeline.sensors), list(pipeline.sensors), pipeline.omega0, **options)
    cl = close_loop(pipeline.plant, d.K, list(pipeline.sensors), list(pipeline.actuators), pipeline.disturbance)
    worst = max_real_part(cl, n_rigid=pipeline.decoupled.A2.shape[0])
    return OrderResult(int(r), d, cl, float(worst), bool(worst < 0))


def order_search(pipeline: Pipeline, orders=None, **options) -> list[OrderResult]:
    """Design and evaluate every order (default ``1..n``): the paper's search for the smallest stable order.

    Stability need not be monotone in ``r``, so every order is evaluated; the
    smallest stable one is ``min(o.order for o in results if o.stable)``.
    """
    orders = range(1, pipeline.balanced.nstates + 1) if orders is None else orders
    return [design_at_order(pipeline, r, **options) for r in orders]


@dataclass(frozen=True)
class SetStudy:
    """One sensor set carried through Section III.C: order search, then the design at the smallest stable order.

    Attributes
    ----------
    nodes : tuple of int
        The sensor nodes.
    pipeline : Pipeline
        Decoupled and balanced flexible model for these sensors.
    search : list of OrderResult
        Every order ``1..n``.
    min_stable_order : int or None
        The smallest order whose controller stabilises the full model (``None``: none does).
    result : OrderResult or None
        The design at that order.
    baseline, controlled : numpy.ndarray
        4/rev levels (g) at every plant output without and with control (``controlled`` is
        ``None`` when no order stabilises).
    force_magnitude, force_phase_deg : numpy.ndarray or None
        Actuator forces at 4/rev (nondimensional, degrees relative to the hub load).
    """

    nodes: tuple
    pipeline: Pipeline
    search: list
    min_stable_order: int | None
    result: OrderResult | None
    baseline: np.ndarray
    controlled: np.ndarray | None
    force_magnitude: np.ndarray | None
    force_phase_deg: np.ndarray | None


def study_set(plant, nodes, omega0, F_z, **options) -> SetStudy:
    """Order search for one sensor set and the closed loop at its smallest stable order (Section III.C)."""
    pipeline = prepare(plant, nodes, omega0)
    search = order_search(pipeline, **options)
    stable = [o for o in search if o.stable]
    result = stable[0] if stable else None
    baseline = vibration_levels(plant, omega0, F_z)
    if result is None:
        return SetStudy(tuple(nodes), pipeline, search, None, None, baseline, None, None, None)
    controlled = vibration_levels(result.closed_loop, omega0, F_z, outputs=plant.output_labels)
    magnitude, phase = control_forces(result.closed_loop, omega0, F_z, pipeline.actuators)
    return SetStudy(tuple(nodes), pipeline, search, result.order, result, baseline, controlled, magnitude, phase)
