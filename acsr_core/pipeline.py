"""The paper's design pipeline for one sensor set: decouple, balance, truncate, design, close the loop.

Section II in the order the paper applies it: the split of Eq. 2
(:mod:`acsr_core.decoupling`), the balanced realization of the flexible part
(Eq. 3, :mod:`acsr_core.balancing`), truncation to order ``r`` (Eq. 4), the
disturbance-rejection design on the truncated model (Eqs. 5-15,
:mod:`acsr_core.rejection`) and the closed loop with the full plant
(Section III.C, :mod:`acsr_core.closedloop`). The paper raises ``r`` "one
order at a time until closed-loop stability of the full-order system is
ensured": :func:`order_search` designs at every order, since stability need
not be monotone in ``r``.

The reduction is a parameter (DESIGN.md, pyMOR's reductor shape):
``reduce="balanced"`` is the paper's, ``reduce="modal"`` the modal truncation
the paper argues against (Section I, Ref. 18; :mod:`acsr_core.modal`).
"""

from __future__ import annotations

from dataclasses import dataclass

import control as ct
import numpy as np

from .balancing import balanced_realization
from .closedloop import close_loop, control_forces, max_real_part, vibration_levels
from .coupled import ACTUATORS
from .decoupling import Decoupled, decouple
from .frequency import evaluate
from .modal import ModalForm, modal_truncation
from .rejection import Design, design
from .signals import check_order, indices, names, sensor_outputs, ss

__all__ = [
    "REDUCTIONS",
    "Pipeline",
    "prepare",
    "reduced_model",
    "rigid_offset",
    "OrderResult",
    "design_on",
    "design_at_order",
    "order_search",
    "SetStudy",
    "study_set",
]

#: The reductions :func:`reduced_model` offers.
REDUCTIONS = ("balanced", "modal")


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


def prepare(plant, sensor_nodes, omega0, actuators=ACTUATORS, disturbance="w", n_rigid=6, decoupled: Decoupled | None = None):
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
    decoupled : acsr_core.decoupling.Decoupled, optional
        The split of Eq. 2 of ``plant`` if already computed (it does not
        depend on the sensors).

    Returns
    -------
    Pipeline
    """
    if not (np.isfinite(omega0) and omega0 > 0):
        raise ValueError(f"omega0 must be a positive finite frequency, got {omega0!r}")
    sensors = sensor_outputs(sensor_nodes)
    indices(sensors, plant.output_labels, "sensors", "outputs")
    actuators = names(actuators, "actuator")
    dec = decoupled if decoupled is not None else decouple(plant, n_rigid=n_rigid)
    flex = dec.flexible
    iu = indices([disturbance, *actuators], flex.input_labels, "inputs", "inputs")
    iy = indices(sensors, flex.output_labels, "sensors", "outputs")
    A, B, C, D = (np.asarray(m, dtype=float) for m in (flex.A, flex.B, flex.C, flex.D))
    flexible = ss(A, B[:, iu], C[iy], D[np.ix_(iy, iu)], [disturbance, *actuators], sensors, "flexible")
    balanced, _, _, hsv = balanced_realization(flexible)
    return Pipeline(plant, tuple(sensors), tuple(actuators), disturbance, float(omega0), dec, flexible, balanced, hsv)


def reduced_model(pipeline: Pipeline, r: int, reduce: str = "balanced", rule: str = "peak", form: ModalForm | None = None):
    """The reduced model of Eq. 4: order ``r`` of the pipeline's flexible model.

    ``reduce="balanced"``: the first ``r`` states of the balanced realization
    (the paper's). ``reduce="modal"``: the modal truncation of
    :func:`acsr_core.modal.modal_truncation` with ranking ``rule``; ``form`` is
    the modal form of ``pipeline.flexible`` if already computed.
    """
    if reduce not in REDUCTIONS:
        raise ValueError(f"reduce must be one of {', '.join(map(repr, REDUCTIONS))}, got {reduce!r}")
    if reduce == "modal":
        return modal_truncation(form if form is not None else pipeline.flexible, r, rule)[0]
    b = pipeline.balanced
    r = check_order(r, b.nstates)
    A, B, C, D = (np.asarray(m, dtype=float) for m in (b.A, b.B, b.C, b.D))
    return ss(A[:r, :r], B[:r], C[:, :r], D, b.input_labels, b.output_labels, f"reduced_r{r}")


def rigid_offset(pipeline: Pipeline):
    """The sensors' rigid-body response to the hub load at ``omega0`` (Eq. 2's part the design model drops), as ``(R_z, R_y)``.

    For :func:`acsr_core.rejection.design`'s ``offset``: with it, Eq. 14 is
    solved for the total motion the sensors measure (here ``z = y``).
    """
    rigid = pipeline.decoupled.rigid[list(pipeline.sensors), [pipeline.disturbance]]
    R = evaluate(rigid, 1j * pipeline.omega0)
    return R, R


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
        Full plant with ``u = K y`` (:func:`acsr_core.closedloop.close_loop`): input ``w``, outputs ``z0..z64`` and the forces.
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


def design_on(pipeline: Pipeline, reduced, **options) -> OrderResult:
    """The paper's design (Eqs. 5-15) on a given reduced model of the pipeline's flexible part, closed on the full plant.

    ``reduced`` has the inputs and outputs of ``pipeline.flexible`` (any
    reduction of it); ``options`` go to :func:`acsr_core.rejection.design`
    (``F``, ``H``, ``p``, ``c``). The result's ``order`` is ``reduced``'s.
    """
    d = design(reduced, pipeline.disturbance, list(pipeline.actuators), list(pipeline.sensors), list(pipeline.sensors), pipeline.omega0, **options)
    cl = close_loop(pipeline.plant, d.K, list(pipeline.sensors), list(pipeline.actuators), pipeline.disturbance)
    worst = max_real_part(cl, n_rigid=pipeline.decoupled.A2.shape[0])
    return OrderResult(int(reduced.nstates), d, cl, float(worst), bool(worst < 0))


def design_at_order(pipeline: Pipeline, r: int, reduce: str = "balanced", rule: str = "peak", form: ModalForm | None = None,
                    **options) -> OrderResult:
    """Design on the order-``r`` model (Eq. 4) and close the loop on the full plant (Section III.C).

    ``reduce``, ``rule`` and ``form`` choose the reduction (:func:`reduced_model`);
    ``options`` go to :func:`design_on` (``F``, ``H``, ``p``, ``c``).
    """
    return design_on(pipeline, reduced_model(pipeline, r, reduce, rule, form), **options)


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
        Every order ``1..n`` (up to the smallest stable one, with :func:`study_set`'s ``stop_at_stable``).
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


def study_set(plant, nodes, omega0, F_z, pipeline: Pipeline | None = None, stop_at_stable: bool = False, **options) -> SetStudy:
    """Order search for one sensor set and the closed loop at its smallest stable order (Section III.C).

    ``pipeline``: :func:`prepare` of these nodes if already computed;
    ``stop_at_stable``: search the orders upwards and stop at the first stable
    one (``search`` then ends there; everything else is as with the whole
    search, each order's design depending on that order alone);
    ``options`` go to :func:`design_at_order`.
    """
    pipeline = pipeline if pipeline is not None else prepare(plant, nodes, omega0)
    if stop_at_stable:
        search = []
        for r in range(1, pipeline.balanced.nstates + 1):
            search.append(design_at_order(pipeline, r, **options))
            if search[-1].stable:
                break
    else:
        search = order_search(pipeline, **options)
    stable = [o for o in search if o.stable]
    result = stable[0] if stable else None
    baseline = vibration_levels(plant, omega0, F_z)
    if result is None:
        return SetStudy(tuple(nodes), pipeline, search, None, None, baseline, None, None, None)
    controlled = vibration_levels(result.closed_loop, omega0, F_z, outputs=plant.output_labels)
    magnitude, phase = control_forces(result.closed_loop, omega0, F_z, pipeline.actuators)
    return SetStudy(tuple(nodes), pipeline, search, result.order, result, baseline, controlled, magnitude, phase)
