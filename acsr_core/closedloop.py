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

import numpy as np

from .frequency import harmonic_response
from .signals import fuselage_outputs, indices, inverse, names, ss
from .units import harmonic_acceleration_in_g

__all__ = ["close_loop", "closed_loop_matrix", "split_spectrum", "max_real_part", "vibration_levels", "fuselage_levels", "control_forces"]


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
    sensors, actuators, (A, B, C, D), (Ak, Bk, Ck, Dk), (iy, iu), E = _loop(plant, K, sensors, actuators)
    disturbance = names(disturbance, "disturbance")
    iw = indices(disturbance, plant.input_labels, "disturbances", "inputs")
    both = [n for n in disturbance if n in actuators]
    if both:
        raise ValueError(f"inputs {', '.join(both)} given as both disturbance and actuator")
    Bw, Bu, Dw, Du = B[:, iw], B[:, iu], D[:, iw], D[:, iu]
    Cy, Dyw, Dyu = C[iy], Dw[iy], Du[iy]
    # u = Gx x + Gk x_K + Gw w
    Gx, Gk, Gw = E @ Dk @ Cy, E @ Ck, E @ Dk @ Dyw
    Acl = _state_matrix(A, Bu, Cy, Dyu, Ak, Bk, Gx, Gk)
    Bcl = np.vstack([Bw + Bu @ Gw, Bk @ (Dyw + Dyu @ Gw)])
    Ccl = np.block([[C + Du @ Gx, Du @ Gk], [Gx, Gk]])
    Dcl = np.vstack([Dw + Du @ Gw, Gw])
    return ss(Acl, Bcl, Ccl, Dcl, disturbance, list(plant.output_labels) + actuators, "closed_loop")


def _loop(plant, K, sensors, actuators):
    """The checked sensor and actuator lists, the matrices of plant and controller, the positions of sensors and
    actuators, and ``E = (I - D_K D_yu)^-1``, which solves the loop equation for ``u``."""
    sensors, actuators = names(sensors, "sensor"), names(actuators, "actuator")
    iy = indices(sensors, plant.output_labels, "sensors", "outputs")
    iu = indices(actuators, plant.input_labels, "actuators", "inputs")
    clash = [n for n in actuators if n in plant.output_labels]
    if clash:
        raise ValueError(f"actuator names {', '.join(clash)} are also plant outputs: closed-loop outputs would clash")
    if (K.ninputs, K.noutputs) != (len(sensors), len(actuators)):
        raise ValueError(
            f"K has {K.ninputs} inputs and {K.noutputs} outputs, "
            f"expected {len(sensors)} sensors and {len(actuators)} actuators"
        )
    for labels, given, known in (
        (K.input_labels, sensors, plant.output_labels),
        (K.output_labels, actuators, plant.input_labels),
    ):
        if all(n in known for n in labels) and list(labels) != given:
            raise ValueError(f"K's signals are named {list(labels)}, in another order than {given}")

    A, B, C, D = (np.asarray(m, dtype=float) for m in (plant.A, plant.B, plant.C, plant.D))
    Ak, Bk, Ck, Dk = (np.asarray(m, dtype=float) for m in (K.A, K.B, K.C, K.D))
    E = inverse(np.eye(len(actuators)) - Dk @ D[iy][:, iu], "I - D_K D_yu is singular: the feedback loop is ill-posed")
    return sensors, actuators, (A, B, C, D), (Ak, Bk, Ck, Dk), (iy, iu), E


def _state_matrix(A, Bu, Cy, Dyu, Ak, Bk, Gx, Gk):
    """The closed-loop ``A`` of :func:`close_loop`, from the loop's solution ``u = Gx x + Gk x_K + Gw w``."""
    return np.block([[A + Bu @ Gx, Bu @ Gk], [Bk @ (Cy + Dyu @ Gx), Ak + Bk @ (Dyu @ Gk)]])


def closed_loop_matrix(plant, K, sensors, actuators):
    """The state matrix of :func:`close_loop` (plant states, then the controller's), without building the system.

    What a stability test needs (:func:`max_real_part`), for the price of
    ``A`` alone: the same arithmetic as :func:`close_loop`, so the same bits
    (the disturbance does not enter ``A``). Errors as :func:`close_loop`.
    """
    _, _, (A, B, C, D), (Ak, Bk, Ck, Dk), (iy, iu), E = _loop(plant, K, sensors, actuators)
    Bu, Cy, Dyu = B[:, iu], C[iy], D[iy][:, iu]
    return _state_matrix(A, Bu, Cy, Dyu, Ak, Bk, E @ Dk @ Cy, E @ Ck)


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


def _check_load(omega, F_z):
    if not (np.isfinite(omega) and omega > 0):
        raise ValueError(f"the frequency must be positive and finite, got {omega!r}")
    if not np.isfinite(F_z):
        raise ValueError(f"the hub-load amplitude F_z must be finite, got {F_z!r}")


def _column(sys, omega, disturbance):
    """The response of every output to a unit harmonic ``disturbance`` at ``omega``."""
    iw = indices(names(disturbance, "disturbance"), sys.input_labels, "disturbances", "inputs")
    return harmonic_response(sys, omega)[:, iw[0]]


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
        column = column[indices(names(outputs, "output"), sys.output_labels, "outputs", "outputs")]
    return harmonic_acceleration_in_g(F_z * column, omega)


def fuselage_levels(sys, omega, F_z, disturbance="w") -> dict:
    """Vibration level in g of every fuselage node, ``{node: level}``, from the outputs ``z1, z2, ...``.

    Node 0 (the gearbox c.g., output ``z0``) is left out: the sensor-set rules
    rank fuselage nodes only.
    """
    outputs = fuselage_outputs(sys)
    values = vibration_levels(sys, omega, F_z, disturbance, outputs=outputs)
    return {int(name[1:]): float(v) for name, v in zip(outputs, values)}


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
    forces = F_z * column[indices(names(actuators, "actuator"), closed_loop.output_labels, "actuators", "outputs")]
    return np.abs(forces), np.degrees(np.angle(forces))
