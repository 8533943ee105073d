"""Physical calibration of the fuselage frame against everything the paper publishes of its open-loop model.

The frame (``data/fuselage_frame.json``) is generated here from a parameter
vector: a space frame of six nine-node ring frames, the engine deck, tail
boom, stabiliser and fin, numbered by the hypothesis of
:mod:`acsr_core.numbering` (:data:`~acsr_core.numbering.CHOSEN`). What the
parameters move (:data:`PARAMETERS`): per member group a bending factor (on
``Iy, Iz, J``) and an area factor (on ``A``), the non-structural mass per length
of the roof, the gearbox deck, the floor and the boom, the nominal size of seven
groups of lumped masses (nose equipment, crew, cabin payload, sub-floor fuel,
roof equipment, deck fittings, aft equipment) and the roll arm of the mounts.
Whatever they are, the lumped masses are re-solved (bounded linear least
squares closest to their nominal values, :func:`resolve_masses`) so that the
bare fuselage has Table 1's mass, centre of mass and inertias ``I_xx, I_yy``
(Section III, Table 1): Table 1 holds by construction.

The objective (:func:`residuals`) reads only :data:`CALIBRATION_TABLES` and the
rows of ``data/paper/values.csv`` with ``use == "calibration"``
(:func:`calibration_values`, checked against :data:`CALIBRATION_INPUTS`): the
23 frequencies of Table 2 (raw FE modes, before the final correction), the
20th free-fuselage frequency 6.41, Table 3 (under :data:`HSV_INPUTS`), the
baseline 4/rev levels and rankings of Sections III.A and III.C, and the
Effective-Independence facts. The closed-loop results (orders, controlled
levels, Table 4, Figs. 7-10) are never read. :func:`model_fit` evaluates every
target on a model; :func:`calibrate` fits the parameters (sensitivity-based
least squares, :func:`scipy.optimize.least_squares`, finite-difference
Jacobian); ``tools/calibrate.py`` (``make calibrate``) runs it and writes the
frame.

References
----------
Mathews, Sule & Venkatesan (2002), Sections II-III, Tables 1-3.
Kammer, D. C. (1991), J. Guidance, Control, and Dynamics 14(2), 251-259.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import scipy.linalg

from . import numbering
from .coupled import CoupledModel, ModalFuselage, coupled_plant
from .decoupling import decouple
from .parameters import Table1, table1
from .structure import Element, Frame, LumpedMass, Section, add_lumped_masses, assemble, assembly_geometry, rigid_body_modes
from .units import PAPER, harmonic_acceleration_in_g
from .updating import Table2, fit_modal_damping, mode_table, pair_modes, paper_table2

__all__ = ["CALIBRATION_TABLES", "CALIBRATION_INPUTS", "HSV_INPUTS", "calibration_values", "Targets", "targets", "CABIN_LENGTH", "CABIN_WIDTH",
           "CABIN_HEIGHT", "FLOOR_HEIGHT", "BOOM_HEIGHT", "BOOM_X", "STABILISER_X", "STABILISER_HALF_SPAN", "FIN_TOP", "ENGINE_X", "ENGINE_Y",
           "NOMINAL_SECTIONS", "PANEL_GROUPS", "NOMINAL_NSM", "MASS_GROUPS", "ITEMS", "Parameter", "PARAMETERS", "PARAMETER_NAMES", "start_vector",
           "bounds", "frame_stations", "topology", "MassSolution", "resolve_masses", "design_frame", "free_modes", "fuselage_of",
           "baseline_levels", "modal_hsv", "Evaluation", "evaluate_model", "evaluate", "WEIGHTS", "STAGES", "LOSS_SCALE", "HIGH_PAIRS",
           "SMOOTHING", "residuals", "Objective", "CalibrationResult", "calibrate", "rank_nodes", "StudyModel", "study_model", "model_fit",
           "implied_mount_damping", "hsv_input_evidence", "finalise", "frame_record", "heave_receptance_evidence", "ensemble",
           "FEASIBILITY_MARGIN", "coupled_participation", "modal_feasibility"]

# --- the objective's inputs ------------------------------------------------------

#: The paper's tables the objective reads (``data/paper/<name>.csv``): Tables 1, 2 and 3.
CALIBRATION_TABLES = ("table1_data", "table2_eigenvalues", "table3_hsv")

#: The rows of ``data/paper/values.csv`` the calibration reads, as ``(id, quantity)``: every row with
#: ``use == "calibration"`` (the pre-registered split of issue 13), nothing else.
CALIBRATION_INPUTS = (
    ("C04", "frequency_elastic_mode_20"),
    ("C05", "hsv_first"),
    ("C05", "hsv_last"),
    ("C09", "baseline_peak"),
    ("C09", "baseline_peak_restated"),
    ("C10", "baseline_lowest"),
    ("C12", "baseline_tail"),
    ("C13", "baseline_gearbox"),
    ("C17", "baseline_tail"),
    ("C18", "baseline_gearbox"),
    ("C21", "baseline_peak_set_III"),
    ("C24", "efi_count"),
    ("C24", "efi_excludes_peak"),
    ("C24", "efi_includes_neighbours"),
    ("F01", "second_highest"),
    ("F02", "five_highest"),
    ("F03", "low_not_lowest"),
    ("F04", "set_I_high_in_efi"),
    ("F05", "efi_includes_of_set_II"),
    ("F06", "efi_excludes_of_set_II"),
    ("F07", "mount_nodes"),
    ("F08", "tail_node"),
)

#: Inputs of the system whose Hankel singular values are compared with Table 3 (set I, nodes 8 17 23 34 39).
#: The paper does not say; :func:`hsv_input_evidence` weighs the choices and ``tools/calibrate.py`` records it.
HSV_INPUTS = {
    "actuators": ("u39", "u48", "u46", "u37"),
    "hub_and_actuators": ("w", "u39", "u48", "u46", "u37"),
}


def calibration_values(path=None):
    """The rows of ``data/paper/values.csv`` with ``use == "calibration"``, exactly :data:`CALIBRATION_INPUTS`.

    Parameters
    ----------
    path : str or Path, optional
        Another copy of the values file (tests).

    Returns
    -------
    pandas.DataFrame
        The rows, in the file's order.

    Raises
    ------
    ValueError
        If the calibration rows of the file are not exactly the declared ones.
    """
    from .data import paper_table

    values = paper_table("values", path, dtype={"nodes": str})
    rows = values[values["use"] == "calibration"].reset_index(drop=True)
    found = set(zip(rows["id"], rows["quantity"]))
    declared = set(CALIBRATION_INPUTS)
    if found != declared:
        raise ValueError(f"the calibration rows of values.csv differ from CALIBRATION_INPUTS: "
                         f"undeclared {sorted(found - declared)}, missing {sorted(declared - found)}")
    return rows


def _nodes(text) -> tuple[int, ...]:
    return tuple(int(n) for n in str(text).split()) if isinstance(text, str) and text.strip() else ()


@dataclass(frozen=True, eq=False)
class Targets:
    """The calibration targets, built from :func:`calibration_values` and Tables 1-3 only.

    Attributes
    ----------
    table1 : Table1
    table2 : Table2
    hsv : ndarray
        Table 3 (set I), descending.
    mode_20 : float
        The 20th elastic frequency of the free fuselage.
    peak, peak_node : float, int
        Baseline peak (g) and its node.
    lowest, lowest_node : float, int
    tail, tail_node : float, int
    gearbox : float
        Gearbox c.g. (node 0) baseline level (g).
    second_highest, five_highest, low, set_I : tuple of int
    efi_count : int
    efi_includes, efi_excludes : tuple of int
    mounts : tuple of int
    """

    table1: Table1
    table2: Table2
    hsv: np.ndarray
    mode_20: float
    peak: float
    peak_node: int
    lowest: float
    lowest_node: int
    tail: float
    tail_node: int
    gearbox: float
    second_highest: tuple
    five_highest: tuple
    low: tuple
    set_I: tuple
    efi_count: int
    efi_includes: tuple
    efi_excludes: tuple
    mounts: tuple


def targets(values=None) -> Targets:
    """The calibration targets (:class:`Targets`) from the declared inputs only.

    Parameters
    ----------
    values : pandas.DataFrame, optional
        :func:`calibration_values` (default: read from ``data/paper``).
    """
    from .data import paper_table

    rows = calibration_values() if values is None else values
    if set(rows["use"]) != {"calibration"}:
        raise ValueError("the calibration targets take only rows with use == 'calibration'")
    row = {(i, q): r for i, q, r in zip(rows["id"], rows["quantity"], rows.itertuples())}

    def value(i, q):
        return float(row[(i, q)].value)

    def nodes(i, q):
        return _nodes(row[(i, q)].nodes)

    hsv = paper_table("table3_hsv")["hsv"].to_numpy(float)
    return Targets(
        table1=table1(), table2=paper_table2(), hsv=hsv,
        mode_20=value("C04", "frequency_elastic_mode_20"),
        peak=value("C09", "baseline_peak"), peak_node=nodes("C09", "baseline_peak")[0],
        lowest=value("C10", "baseline_lowest"), lowest_node=nodes("C10", "baseline_lowest")[0],
        tail=value("C12", "baseline_tail"), tail_node=nodes("C12", "baseline_tail")[0],
        gearbox=value("C13", "baseline_gearbox"),
        second_highest=nodes("F01", "second_highest"), five_highest=nodes("F02", "five_highest"),
        low=nodes("F03", "low_not_lowest"), set_I=nodes("F04", "set_I_high_in_efi"),
        efi_count=int(value("C24", "efi_count")),
        efi_includes=tuple(sorted(set(nodes("F04", "set_I_high_in_efi")) | set(nodes("F05", "efi_includes_of_set_II")))),
        efi_excludes=tuple(sorted(set(nodes("F06", "efi_excludes_of_set_II")) | set(nodes("C24", "efi_excludes_peak")))),
        mounts=nodes("F07", "mount_nodes"),
    )


# --- the frame ---------------------------------------------------------------

#: Cabin (m): length, width, height, floor height above the sub-floor keel (Section III: 4 x 2.5 x 1.5 m).
CABIN_LENGTH, CABIN_WIDTH, CABIN_HEIGHT, FLOOR_HEIGHT = 4.0, 2.5, 1.5, 0.3
#: Tail (m): boom axis height, boom stations, stabiliser station and half span, fin top (overall 8.25 x 3 x 2 m).
BOOM_HEIGHT, BOOM_X, STABILISER_X, STABILISER_HALF_SPAN, FIN_TOP = 1.0, (4.85, 5.70, 6.55, 7.40, 8.25), 7.40, 1.5, 2.0
#: Engine mounts (m): station, half spacing, height.
ENGINE_X, ENGINE_Y = 4.62, 0.45
_E, _G, _RHO = 71e9, 27e9, 2800.0  # aluminium alloy

#: Nominal sections (SI) per member group: A, Iy, Iz, J, nsm group. Ring members have the frame's
#: normal (x) as orientation, so Iy is their in-plane bending; longitudinals have z, so Iz is vertical bending.
NOMINAL_SECTIONS = {
    "roof_frame": (1.6e-4, 4.6e-7, 2.3e-7, 1.4e-7, "roof"),
    "deck_frame": (3.4e-4, 2.9e-5, 1.5e-5, 9.7e-6, "deck"),
    "deck_support": (7.0e-5, 2.0e-7, 1.0e-7, 6.5e-7, "roof"),
    "side_frame": (1.6e-4, 4.6e-7, 2.3e-7, 1.4e-7, None),
    "floor_beam": (2.1e-4, 1.06e-6, 4.3e-7, 2.1e-7, "floor"),
    "floor_beam_4": (2.1e-4, 1.06e-6, 4.3e-7, 2.1e-7, "floor"),
    "belly_frame": (1.6e-4, 4.6e-7, 2.3e-7, 1.4e-7, None),
    "roof_beam": (1.4e-4, 1.4e-7, 1.4e-7, 1.4e-7, "roof"),
    "deck_beam": (4.2e-4, 1.9e-5, 3.9e-5, 9.7e-6, "deck"),
    "upper_longeron": (1.8e-4, 1.4e-7, 1.4e-7, 1.4e-7, None),
    "lower_longeron": (1.8e-4, 1.4e-7, 1.4e-7, 1.4e-7, "floor"),
    "floor_long": (3.4e-4, 8.5e-7, 2.1e-6, 4.3e-7, "floor"),
    "keel": (3.4e-4, 8.5e-7, 2.1e-6, 4.3e-7, None),
    "skin_roof": (1.3e-4, 4.4e-10, 4.4e-10, 4.4e-10, None),
    "skin_side": (2.6e-4, 4.4e-10, 4.4e-10, 4.4e-10, None),
    "skin_door": (2.6e-4, 4.4e-10, 4.4e-10, 4.4e-10, None),
    "skin_floor": (1.3e-4, 4.4e-10, 4.4e-10, 4.4e-10, None),
    "skin_belly": (1.3e-4, 4.4e-10, 4.4e-10, 4.4e-10, None),
    "bulkhead": (2.2e-4, 4.4e-10, 4.4e-10, 4.4e-10, None),
    "cone": (5.6e-4, 9.3e-7, 9.3e-7, 1.9e-6, None),
    "engine_deck": (1.1e-3, 2.8e-6, 2.8e-6, 2.8e-6, None),
    "engine_strut": (6.9e-4, 2.8e-7, 2.8e-7, 5.6e-7, None),
    "boom": (7.9e-4, 2.0e-5, 2.0e-5, 4.0e-5, "boom"),
    "stabiliser": (7.0e-4, 2.6e-6, 4.35e-5, 7.0e-6, None),
    "fin": (7.0e-4, 2.6e-6, 4.35e-5, 7.0e-6, None),
}
#: Groups that are equivalent shear panels (crossed diagonals): only their area is a parameter.
PANEL_GROUPS = ("skin_roof", "skin_side", "skin_door", "skin_floor", "skin_belly", "bulkhead")
#: Nominal non-structural mass per length (kg/m) of the nsm groups.
NOMINAL_NSM = {"roof": 4.9, "deck": 1.75, "floor": 8.0, "boom": 20.0}

#: Lumped-mass groups: nominal total (kg) and the ring positions / frames carrying it (cabin nodes),
#: or explicit nodes. Engines, tail gearbox and end plates are single items.
MASS_GROUPS = {
    "nose": (20.0, "equipment in the nose", {"frames": (1,), "positions": (5, 6, 7, 9)}),
    "crew": (80.0, "crew and seats", {"frames": (2,), "positions": (5, 6, 7)}),
    "payload": (300.0, "cabin payload on the floor", {"frames": (3, 4, 5), "positions": (5, 6, 7)}),
    "fuel": (900.0, "sub-floor fuel", {"frames": (4, 5, 6), "positions": (9,)}),
    "roof": (40.0, "roof equipment and controls", {"frames": (2, 3, 4), "positions": (1, 2, 3)}),
    "deck": (40.0, "gearbox deck fittings", {"frames": (5, 6), "positions": (1, 2, 3)}),
    "aft": (150.0, "aft equipment", {"frames": (6,), "positions": (5, 6, 7)}),
}
#: Single lumped items: node(s), nominal mass (kg), bounds (kg), rotary inertias (kg m^2), label.
ITEMS = (
    ((55, 56), 150.0, (100.0, 250.0), (9.0, 21.2, 21.2), "engine"),
    ((64,), 40.0, (20.0, 80.0), (0.8, 0.8, 0.8), "tail gearbox"),
    ((62, 63), 8.0, (4.0, 16.0), (0.4, 0.16, 0.4), "end plate"),
)


@dataclass(frozen=True)
class Parameter:
    """One calibration parameter: ``value = nominal * exp(x)`` for a factor (``log``), else ``value = x``."""

    name: str
    lower: float
    upper: float
    start: float
    log: bool = True
    description: str = ""


def _parameters() -> tuple[Parameter, ...]:
    out = []
    for g in NOMINAL_SECTIONS:
        if g not in PANEL_GROUPS:
            out.append(Parameter(f"bend:{g}", math.log(0.02), math.log(50.0), 0.0, True, f"bending and torsion factor of {g}"))
        out.append(Parameter(f"area:{g}", math.log(0.1), math.log(10.0), 0.0, True, f"area factor of {g}"))
    for g in NOMINAL_NSM:
        out.append(Parameter(f"nsm:{g}", math.log(0.1), math.log(10.0), 0.0, True, f"non-structural mass factor, {g}"))
    for g in MASS_GROUPS:
        out.append(Parameter(f"mass:{g}", math.log(0.1), math.log(10.0), 0.0, True, f"nominal size of the {MASS_GROUPS[g][1]}"))
    out.append(Parameter("roll_arm", 0.50, 0.65, 0.5968, False, "half spacing of the mounts across the roof (m)"))
    return tuple(out)


#: The calibration parameters, in the order of the parameter vector.
PARAMETERS = _parameters()
PARAMETER_NAMES = tuple(p.name for p in PARAMETERS)


def start_vector() -> np.ndarray:
    """The nominal parameter vector (all factors 1, roll arm from the rigid-fuselage roll frequency of Table 2)."""
    return np.array([p.start for p in PARAMETERS])


def bounds() -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of the parameter vector."""
    return np.array([p.lower for p in PARAMETERS]), np.array([p.upper for p in PARAMETERS])


def _as_dict(x) -> dict:
    x = np.asarray(x, dtype=float)
    if x.shape != (len(PARAMETERS),) or not np.all(np.isfinite(x)):
        raise ValueError(f"a parameter vector has {len(PARAMETERS)} finite entries, got shape {x.shape}")
    lo, hi = bounds()
    if np.any(x < lo - 1e-12) or np.any(x > hi + 1e-12):
        bad = [PARAMETERS[k].name for k in np.flatnonzero((x < lo - 1e-12) | (x > hi + 1e-12))]
        raise ValueError(f"parameters outside their bounds: {', '.join(bad)}")
    return {p.name: (math.exp(v) if p.log else v) for p, v in zip(PARAMETERS, x)}


def frame_stations(table: Table1 | None = None) -> np.ndarray:
    """x of the six ring frames (m): the mount frames 5 and 6 straddle the gearbox c.g. and 6 closes the cabin."""
    t = table or table1()
    x_gb = t.x_GB * PAPER.R
    half = CABIN_LENGTH - x_gb  # pitch arm: the rear mounts sit on the aft cabin frame
    x5 = x_gb - half
    return np.array([0.0, x5 / 4, x5 / 2, 3 * x5 / 4, x5, CABIN_LENGTH])


def _ring_yz(roll_arm: float) -> dict:
    w, h, f = CABIN_WIDTH / 2, CABIN_HEIGHT, FLOOR_HEIGHT
    return {1: (roll_arm, h), 2: (0.0, h), 3: (-roll_arm, h), 4: (-w, h), 5: (-w, f), 6: (0.0, f), 7: (w, f), 8: (w, h), 9: (0.0, 0.0)}


def _node(frame_k: int, position: int) -> int:
    return numbering.PER_FRAME * (frame_k - 1) + position


def topology(roll_arm: float, table: Table1 | None = None):
    """Nodes and members of the frame (numbering :data:`acsr_core.numbering.CHOSEN`).

    Returns
    -------
    nodes : dict
        Node id to ``(x, y, z)`` (m).
    members : list of (int, int, str, tuple)
        ``(node_i, node_j, group, orientation)``.
    """
    xs = frame_stations(table)
    yz = _ring_yz(roll_arm)
    nodes = {_node(k, p): (float(xs[k - 1]), *yz[p]) for k in range(1, 7) for p in range(1, 10)}
    nodes[55], nodes[56] = (ENGINE_X, ENGINE_Y, CABIN_HEIGHT), (ENGINE_X, -ENGINE_Y, CABIN_HEIGHT)
    for n, x in zip(range(57, 62), BOOM_X):
        nodes[n] = (x, 0.0, BOOM_HEIGHT)
    nodes[62], nodes[63] = (STABILISER_X, STABILISER_HALF_SPAN, BOOM_HEIGHT), (STABILISER_X, -STABILISER_HALF_SPAN, BOOM_HEIGHT)
    nodes[64] = (BOOM_X[-1], 0.0, FIN_TOP)
    ring_v, long_v = (1.0, 0.0, 0.0), (0.0, 0.0, 1.0)
    members = []
    for k in range(1, 7):
        deck = k in (5, 6)
        for a, b, group in (
            (8, 1, "deck_support" if deck else "roof_frame"), (3, 4, "deck_support" if deck else "roof_frame"),
            (1, 2, "deck_frame" if deck else "roof_frame"), (2, 3, "deck_frame" if deck else "roof_frame"),
            (4, 5, "side_frame"), (7, 8, "side_frame"),
            (5, 6, "floor_beam_4" if k == 4 else "floor_beam"), (6, 7, "floor_beam_4" if k == 4 else "floor_beam"),
            (5, 9, "belly_frame"), (9, 7, "belly_frame"), (6, 9, "belly_frame"),
        ):
            members.append((_node(k, a), _node(k, b), group, ring_v))
        if k in (1, 6):  # nose and aft bulkheads: crossed diagonals in the ring
            for a, b in ((4, 6), (8, 6), (2, 5), (2, 7)):
                members.append((_node(k, a), _node(k, b), "bulkhead", ring_v))
    for k in range(1, 6):
        deck = k == 5
        for p, group in ((1, "deck_beam" if deck else "roof_beam"), (2, "deck_beam" if deck else "roof_beam"),
                         (3, "deck_beam" if deck else "roof_beam"), (4, "upper_longeron"), (8, "upper_longeron"),
                         (5, "lower_longeron"), (7, "lower_longeron"), (6, "floor_long"), (9, "keel")):
            members.append((_node(k, p), _node(k + 1, p), group, long_v))
        side = "skin_door" if k in (3, 4) else "skin_side"
        for (a, b), group in (((8, 1), "skin_roof"), ((1, 2), "skin_roof"), ((2, 3), "skin_roof"), ((3, 4), "skin_roof"),
                              ((4, 5), side), ((7, 8), side), ((5, 6), "skin_floor"), ((6, 7), "skin_floor"),
                              ((5, 9), "skin_belly"), ((9, 7), "skin_belly")):
            members.append((_node(k, a), _node(k + 1, b), group, long_v if group != side else (0.0, 1.0, 0.0)))
            members.append((_node(k, b), _node(k + 1, a), group, long_v if group != side else (0.0, 1.0, 0.0)))
    for p in (4, 8, 5, 7, 9):
        members.append((_node(6, p), 57, "cone", long_v))
    for a, b in ((55, 56), (_node(6, 8), 55), (_node(6, 4), 56), (_node(6, 8), 56), (_node(6, 4), 55)):
        members.append((a, b, "engine_deck", long_v))
    members += [(55, 57, "engine_strut", long_v), (56, 57, "engine_strut", long_v)]
    members += [(n, n + 1, "boom", long_v) for n in range(57, 61)]
    members += [(60, 62, "stabiliser", ring_v), (60, 63, "stabiliser", ring_v), (61, 64, "fin", ring_v)]
    return nodes, members


def _sections(p: dict) -> dict:
    out = {}
    for g, (A, Iy, Iz, J, nsm_group) in NOMINAL_SECTIONS.items():
        bend = 1.0 if g in PANEL_GROUPS else p[f"bend:{g}"]
        nsm = NOMINAL_NSM[nsm_group] * p[f"nsm:{nsm_group}"] if nsm_group else 0.0
        out[g] = Section(_E, _G, _RHO, A * p[f"area:{g}"], Iy * bend, Iz * bend, J * bend, nsm)
    return out


def _mass_slots():
    """Lumped-mass unknowns: ``(nodes, nominal, lower, upper, inertias, label)``, one per mirror orbit."""
    c = numbering.CHOSEN
    slots = []
    for name, (total, label, where) in MASS_GROUPS.items():
        ids = [_node(k, q) for k in where["frames"] for q in where["positions"]]
        orbits = sorted({tuple(sorted({n, c.mirror(n)})) for n in ids})
        for orbit in orbits:
            slots.append((orbit, total / len(ids), 0.0, np.inf, (0.0, 0.0, 0.0), label, name))
    for orbit, nominal, (lo, hi), inertia, label in ITEMS:
        slots.append((orbit, nominal, lo, hi, inertia, label, None))
    return slots


@dataclass(frozen=True)
class MassSolution:
    """Result of :func:`resolve_masses`: the lumped masses and how closely Table 1 is met."""

    lumped: tuple
    table1_error: dict
    nominal_deviation: float


def resolve_masses(frame: Frame, group_scale: dict, table: Table1 | None = None, geometry=None, M=None) -> MassSolution:
    """Lumped masses, closest to their nominal values, that give the bare fuselage Table 1's mass properties.

    Unknowns: one mass per mirror orbit of each lumped-mass group of
    :data:`MASS_GROUPS` (nominal share ``group_scale[g] * total / nodes``) and
    of each item of :data:`ITEMS` (within its bounds). Five linear equations:
    total mass ``m_F``; first moments about Table 1's centre of mass in x and z
    (y vanishes by symmetry); ``I_xx`` and ``I_yy`` about it (the frame's own
    members from its assembled mass matrix). Bounded linear least squares
    (:func:`scipy.optimize.lsq_linear`) minimises the relative deviations from
    nominal with the five equations weighted ``1e6`` times more.

    Parameters
    ----------
    frame : Frame
        The frame with its members (its lumped masses are ignored).
    group_scale : dict
        Factor on each group's nominal total (``mass:<group>`` parameters).
    table : Table1, optional
    geometry : AssemblyGeometry, optional
    M : ndarray, optional
        The frame's assembled mass matrix without lumped masses, if already at hand.

    Returns
    -------
    MassSolution
    """
    from scipy.optimize import lsq_linear

    t = table or table1()
    ref = PAPER
    bare = Frame(frame.node_ids, frame.coordinates, frame.elements, frame.sections, (), frame.mount_nodes, frame.tail_node)
    if M is None:
        _, M = assemble(bare, ref, geometry)
    X = bare.nondimensional_coordinates(ref)
    target = np.array([t.x_F, t.y_F, t.z_F])
    R = rigid_body_modes(X, target)
    m6 = R.T @ M @ R  # structure about the target c.g.
    slots = _mass_slots()
    n = len(slots)
    A = np.zeros((5, n))
    # m6[3:, :3] = m [c x], c the structure's c.g. offset from the target: m c_x = -m6[4, 2], m c_z = -m6[3, 1]
    b = np.array([t.m_F - m6[0, 0], -m6[4, 2], -m6[3, 1], t.I_xxF - m6[3, 3], t.I_yyF - m6[4, 4]])
    nominal = np.empty(n)
    lo, hi = np.empty(n), np.empty(n)
    rotary = np.zeros((n, 2))
    for j, (orbit, nom, low, high, inertia, label, group) in enumerate(slots):
        scale = group_scale.get(group, 1.0) if group else 1.0
        nominal[j], lo[j], hi[j] = nom * scale, low, high
        for node in orbit:
            r = X[frame.index(node)] - target
            A[0, j] += 1.0
            A[1, j] -= r[0]  # sum m r_x = -m_s c_x
            A[2, j] -= r[2]
            A[3, j] += r[1] ** 2 + r[2] ** 2
            A[4, j] += r[0] ** 2 + r[2] ** 2
        rotary[j] = np.array(inertia[:2]) * len(orbit) / (ref.m_b * ref.R**2)
    nominal_nd, lo_nd, hi_nd = nominal / ref.m_b, lo / ref.m_b, hi / ref.m_b
    # items carry rotary inertia proportional to their mass (scaled from nominal)
    A[3] += rotary[:, 0] / np.maximum(nominal_nd, 1e-12)
    A[4] += rotary[:, 1] / np.maximum(nominal_nd, 1e-12)
    weight = 1e6
    scale_eq = np.array([t.m_F, t.m_F * 0.1, t.m_F * 0.1, t.I_xxF, t.I_yyF])
    rows = np.vstack([weight * A / scale_eq[:, None], np.diag(1.0 / np.maximum(nominal_nd, 1e-3))])
    rhs = np.r_[weight * b / scale_eq, nominal_nd / np.maximum(nominal_nd, 1e-3)]
    fit = lsq_linear(rows, rhs, bounds=(lo_nd, hi_nd), method="bvls", tol=1e-12)
    m = fit.x
    lumped = []
    for j, (orbit, nom, low, high, inertia, label, group) in enumerate(slots):
        ratio = m[j] / max(nominal_nd[j], 1e-12) if group is None else 0.0
        for node in orbit:
            kg = float(m[j] * ref.m_b)
            lumped.append(LumpedMass(int(node), kg, *(float(i * ratio) for i in inertia), label))
    residual = A @ m - b
    errors = {"m_F": residual[0] / t.m_F, "x_F": residual[1] / t.m_F / t.x_F, "z_F": residual[2] / t.m_F / t.z_F,
              "I_xxF": residual[3] / t.I_xxF, "I_yyF": residual[4] / t.I_yyF}
    return MassSolution(tuple(lumped), errors, float(np.sqrt(np.mean(((m - nominal_nd) / np.maximum(nominal_nd, 1e-3)) ** 2))))


@lru_cache(maxsize=16)
def _skeleton(roll_arm: float):
    """Nodes, elements and the assembly geometry of the frame for one roll arm (cached)."""
    nodes, members = topology(roll_arm)
    ids = np.array(sorted(nodes), dtype=int)
    coords = np.array([nodes[i] for i in ids], dtype=float)
    elements = tuple(Element((int(a), int(b)), g, tuple(float(c) for c in v)) for a, b, g, v in members)
    sections = {g: Section(_E, _G, _RHO, *NOMINAL_SECTIONS[g][:4]) for g in NOMINAL_SECTIONS}
    frame = Frame(ids, coords, elements, sections, (), numbering.MOUNTS, numbering.TAIL)
    return ids, coords, elements, assembly_geometry(frame)


def design_frame(x=None, table: Table1 | None = None, matrices: bool = False):
    """The frame of a parameter vector (:data:`PARAMETERS`), its lumped masses re-solved to Table 1.

    Parameters
    ----------
    x : array_like, optional
        Parameter vector (default :func:`start_vector`).
    table : Table1, optional

    matrices : bool
        Also return the frame's nondimensional ``K`` and ``M`` (lumped masses included).

    Returns
    -------
    frame : Frame
    masses : MassSolution
    K, M : ndarray
        Only if ``matrices``.
    """
    p = _as_dict(start_vector() if x is None else x)
    ids, coords, elements, geometry = _skeleton(round(p["roll_arm"], 12))
    sections = _sections(p)
    bare = Frame(ids, coords, elements, sections, (), numbering.MOUNTS, numbering.TAIL)
    K, M = assemble(bare, PAPER, geometry)
    masses = resolve_masses(bare, {g: p[f"mass:{g}"] for g in MASS_GROUPS}, table, geometry, M)
    frame = Frame(ids, coords, elements, sections, masses.lumped, numbering.MOUNTS, numbering.TAIL)
    if not matrices:
        return frame, masses
    return frame, masses, K, add_lumped_masses(M.copy(), frame, masses.lumped)


def free_modes(frame: Frame, n_modes: int = 20, geometry=None, matrices=None) -> tuple[np.ndarray, np.ndarray]:
    """The ``n_modes`` lowest elastic modes of the free frame (fast path for the calibration loop).

    ``scipy.linalg.eigh`` of the full pencil for its ``6 + n_modes`` lowest
    eigenpairs; the six rigid-body ones (round-off, below 1e-2 of the first
    elastic frequency) are dropped. :func:`acsr_core.structure.build` (the
    study's path, projected on the elastic subspace) gives the same modes.

    ``matrices`` is ``(K, M)`` of the frame if already assembled.

    Returns
    -------
    omega : ndarray
        Frequencies (nondimensional), ascending.
    Phi : ndarray
        Mass-normalised mode shapes, ``n_dof x n_modes``.
    """
    K, M = assemble(frame, PAPER, geometry) if matrices is None else matrices
    lam, vec = scipy.linalg.eigh(K, M, subset_by_index=[0, 5 + n_modes])
    omega = np.sqrt(np.abs(lam))
    if omega[5] > 1e-2 * omega[6]:
        raise ValueError(f"the frame does not have exactly six rigid-body modes (seventh frequency {omega[6]:.3g}, sixth {omega[5]:.3g})")
    return omega[6:], vec[:, 6:]


def fuselage_of(frame: Frame, omega, Phi, zeta=None) -> ModalFuselage:
    """The :class:`~acsr_core.coupled.ModalFuselage` of free modes of ``frame`` (vertical rows of every node)."""
    rows = [6 * frame.index(n) + 2 for n in frame.node_ids]
    xy = frame.nondimensional_coordinates()[:, :2]
    return ModalFuselage(np.asarray(omega, float), Phi[rows], frame.node_ids, xy, frame.mount_nodes, zeta)


def baseline_levels(model: CoupledModel, omega0: float | None = None, F_z: float | None = None) -> np.ndarray:
    """Vibration levels (g) of the gearbox c.g. and nodes 1..64 for the hub load ``F_z cos(omega0 t)``.

    The steady state of Eq. 1 in second-order form, ``(K - omega0^2 M + j omega0 C) q = B_w F_z``,
    ``z = C_z q``, in g (:func:`acsr_core.units.harmonic_acceleration_in_g`); equal to
    :func:`acsr_core.closedloop.vibration_levels` of ``model.sys``.
    """
    t = model.table
    w = t.omega0 if omega0 is None else float(omega0)
    f = t.F_z if F_z is None else float(F_z)
    q = np.linalg.solve(model.K - w**2 * model.M + 1j * w * model.C, model.B_w * f)
    return harmonic_acceleration_in_g(model.C_z @ q, w)


def modal_hsv(model: CoupledModel, sensor_nodes, inputs=HSV_INPUTS["actuators"]) -> np.ndarray:
    """Hankel singular values of the flexible part (Eq. 2) from inputs to the sensors' displacements.

    The flexible part is split off by :func:`acsr_core.decoupling.decouple`
    (Eq. 2; not by an eigenvector basis of the whole of Eq. 1, whose six
    rigid-body zero eigenvalues form Jordan blocks: that basis is singular to
    round-off, condition 1e16 on the calibrated frame, and gave sigma_1 off by
    a factor of two). In the eigenvector basis of the flexible part, whose 46
    eigenvalues are distinct, ``A = diag(lambda_i)``, ``B = V^-1 B_1`` and
    ``C = C_1 V``; its Gramians are then
    ``P_ij = -(B B^H)_ij / (lambda_i + conj(lambda_j))`` and
    ``Q_ij = -(C^H C)_ij / (conj(lambda_i) + lambda_j)`` and the Hankel
    singular values are ``sqrt(eig(P Q))``: the values
    :func:`acsr_core.balancing.hankel_singular_values` gives for
    ``acsr_core.closedloop.prepare(...).flexible`` (a similarity transform of
    the same system), here in closed form for the calibration loop.

    Parameters
    ----------
    model : CoupledModel
    sensor_nodes : sequence of int
    inputs : sequence of str
        Input names (``w`` and/or the actuators).

    Returns
    -------
    ndarray
        Descending.
    """
    flexible = decouple(model.sys).flexible
    iu = [list(flexible.input_labels).index(u) for u in inputs]
    iy = [list(flexible.output_labels).index(f"z{int(n)}") for n in sensor_nodes]
    lam, V = np.linalg.eig(np.asarray(flexible.A, float))
    B = np.linalg.solve(V, np.asarray(flexible.B, float)[:, iu])
    C = np.asarray(flexible.C, float)[iy] @ V
    P = -(B @ B.conj().T) / (lam[:, None] + lam.conj()[None, :])
    Q = -(C.conj().T @ C) / (lam.conj()[:, None] + lam[None, :])
    values = np.sqrt(np.abs(np.linalg.eigvals(P @ Q)))
    return np.sort(values)[::-1]


@dataclass(frozen=True, eq=False)
class Evaluation:
    """A parameter vector carried through the study's open-loop model.

    Attributes
    ----------
    x : ndarray
        The parameters.
    frame : Frame
        Its frame (lumped masses re-solved).
    masses : MassSolution
    omega : ndarray
        The 21 lowest elastic frequencies of the free frame (raw FE; the study keeps 20).
    Phi : ndarray
        Their mass-normalised mode shapes.
    model : CoupledModel
        Eq. 1 with the raw FE modes and per-mode damping fitted to Table 2.
    frequency_error : ndarray
        Table 2 frequency errors of ``model`` (model / paper - 1), paper order,
        modes paired by :func:`acsr_core.updating.pair_modes`.
    damping_error : ndarray
    sorted_frequency_error : ndarray
        The same with both spectra sorted (continuous in the parameters, even where
        the pairing rule would swap two modes): the objective's frequency residuals.
    levels : ndarray
        Baseline 4/rev levels (g), node 0 (gearbox c.g.) to 64.
    hsv : dict
        Table 3's system (set I) under each of :data:`HSV_INPUTS`.
    efi_kept : tuple
        The Effective-Independence nodes (23 of 64, vertical rows of the 20 modes).
    efi_distribution : ndarray
        Effective-independence distribution of all 64 nodes (before any deletion).
    """

    x: np.ndarray
    frame: Frame
    masses: MassSolution
    omega: np.ndarray
    Phi: np.ndarray
    model: CoupledModel
    frequency_error: np.ndarray
    damping_error: np.ndarray
    sorted_frequency_error: np.ndarray
    levels: np.ndarray
    hsv: dict
    efi_kept: tuple
    efi_distribution: np.ndarray


def evaluate_model(model: CoupledModel, frame: Frame, Phi_z, tg: Targets | None = None, hsv_inputs=tuple(HSV_INPUTS),
                   deletion: bool = True) -> dict:
    """The open-loop quantities the targets are about, on one coupled model (raw or corrected).

    Returns a dict with ``frequency_error``, ``damping_error`` (Table 2 order),
    ``sorted_frequency_error``, ``levels`` (g, nodes 0..64), ``hsv`` (set I,
    for each key of :data:`HSV_INPUTS` in ``hsv_inputs``), ``efi_kept`` (Kammer's
    deletion down to 23 nodes; empty if ``deletion`` is false) and
    ``efi_distribution`` (of all 64 nodes; vertical rows ``Phi_z``).
    """
    from .sensors import effective_independence, effective_independence_distribution

    tg = tg or targets()
    _, freq, zeta, share = mode_table(model)
    j = pair_modes(freq, share, tg.table2)
    levels = baseline_levels(model)
    hsv = {k: modal_hsv(model, tg.set_I, HSV_INPUTS[k]) for k in hsv_inputs}
    ids = list(frame.node_ids)
    efi = effective_independence(Phi_z, ids, tg.efi_count) if deletion else None
    return {
        "frequency_error": freq[j] / tg.table2.frequency - 1.0,
        "sorted_frequency_error": np.sort(freq) / np.sort(tg.table2.frequency) - 1.0,
        "damping_error": zeta[j] / tg.table2.damping - 1.0,
        "levels": levels,
        "hsv": hsv,
        "efi_kept": efi.kept if efi is not None else (),
        "efi_distribution": effective_independence_distribution(Phi_z),
    }


def evaluate(x, tg: Targets | None = None, damping_iterations: int = 0, hsv_inputs=tuple(HSV_INPUTS),
             deletion: bool = True) -> Evaluation:
    """Build the frame of ``x``, its free modes and the coupled model (damping fitted), and evaluate the targets.

    ``hsv_inputs`` and ``deletion`` as in :func:`evaluate_model` (the objective asks for what it uses only).
    """
    tg = tg or targets()
    frame, masses, K, M = design_frame(x, tg.table1, matrices=True)
    omega, Phi = free_modes(frame, 21, matrices=(K, M))
    raw = fuselage_of(frame, omega[:20], Phi[:, :20])
    zeta = fit_modal_damping(raw, tg.table1, tg.table2, iterations=damping_iterations)
    model = coupled_plant(raw.with_damping(zeta), tg.table1)
    out = evaluate_model(model, frame, raw.phi_z, tg, hsv_inputs, deletion)
    return Evaluation(np.asarray(x, float), frame, masses, omega, Phi, model, out["frequency_error"], out["damping_error"],
                      out["sorted_frequency_error"], out["levels"], out["hsv"], out["efi_kept"], out["efi_distribution"])


# --- the objective -------------------------------------------------------------

#: Scale of each residual group: a residual of 1 is a miss of this size (log units unless stated). The scales
#: rank the targets as the brief does: Table 2's frequencies (0.4 %: the raw FE modes must meet them within 2 %)
#: and the 20th mode (0.5 %) first; Table 3 (50 % each, the group weighted as ten data) and its spread (50 %);
#: the baseline levels (30 %, node 57 70 %), rankings and Effective Independence (30 % beyond a 5 % margin);
#: Table 1 0.1 % (met by construction unless the masses hit their bounds). Levels and frequencies conflict in
#: this frame (``hsv_input_evidence`` and the report): with these scales the frequencies are kept and the
#: levels moved only as far as the frequencies allow.
#: ``gap``: the 21st free mode is kept 3 % above the 20th (a hinge), so that the 20-mode truncation of Eq. 1 does
#: not swap modes in and out between neighbouring parameter vectors (not a datum of the paper: a regularity condition).
#: A weight of ``inf`` switches a group off (the stages of :data:`STAGES`).
WEIGHTS = {
    "frequency": 0.004, "mode_20": 0.005, "gap": 0.01, "hsv": 0.5, "hsv_group": 10.0, "spread": 0.5,
    "peak": 0.3, "gearbox": 0.3, "tail": 0.3, "lowest": 0.7, "rank": 0.3, "margin": 0.05,
    "efi": 0.3, "table1": 0.001,
}

#: The stages of ``make calibrate``: weight overrides of :data:`WEIGHTS` (``inf``: left out) and the loss of
#: ``least_squares``. ``frequencies`` fits Table 2 and the 20th mode first (the levels are too nonlinear to start
#: from far away); ``open_loop`` adds every other target but Table 3 (the fit on which Table 3's input scaling is
#: judged); ``all`` is the final fit.
STAGES = {
    "frequencies": ({k: math.inf for k in ("peak", "gearbox", "tail", "lowest", "rank", "efi")}, "linear"),
    "open_loop": ({}, "linear"),
    "all": ({}, "linear"),
}
#: Residual size beyond which a ``soft_l1`` loss (:func:`calibrate`'s option) grows linearly.
LOSS_SCALE = 3.0

#: The pair of mirror nodes that, with 33 and 38, the symmetric model aims to put above 32 = 34: whichever of
#: these the model has higher (with mirror ties, "four of set II among the five highest" needs 33, 38, a pair
#: holding 12 or 16, and 32 winning its tie with 34 for fifth place; :func:`acsr_core.numbering.max_in_top`).
HIGH_PAIRS = ((10, 12), (14, 16))


#: Width (log units) of the smooth maximum, minimum and hinge of the ranking residuals: kinks would stall the
#: trust-region steps of the least squares, so ``max`` is a log-sum-exp and ``max(0, z)`` a softplus.
SMOOTHING = 0.02


def _hinge(value, tau: float = SMOOTHING) -> float:
    """Softplus ``tau ln(1 + exp(z / tau))``: ``max(0, z)`` with its kink rounded over ``tau``."""
    z = float(value) / tau
    return tau * (z + math.log1p(math.exp(-z)) if z > 0 else math.log1p(math.exp(z)))


def _smax(values, tau: float = SMOOTHING) -> float:
    """Smooth maximum of positive values in log space: ``exp(tau ln sum exp(ln v / tau))``."""
    lv = np.log(np.asarray(list(values), float)) / tau
    top = lv.max()
    return float(np.exp(tau * (top + np.log(np.sum(np.exp(lv - top))))))


def _smin(values, tau: float = SMOOTHING) -> float:
    """Smooth minimum of positive values in log space."""
    return 1.0 / _smax([1.0 / v for v in values], tau)


def residuals(ev: Evaluation, tg: Targets, hsv_inputs: str | None = "actuators", weights: dict | None = None):
    """Weighted residuals of every calibration target on an evaluation (:data:`WEIGHTS`).

    Parameters
    ----------
    ev : Evaluation
    tg : Targets
    hsv_inputs : str or None
        Key of :data:`HSV_INPUTS` for Table 3, or ``None`` to leave Table 3 out.
    weights : dict, optional
        Overrides of :data:`WEIGHTS`.

    Returns
    -------
    r : ndarray
    labels : list of str
    """
    w = {**WEIGHTS, **(weights or {})}
    r, labels = [], []

    def add(label, value):
        r.append(float(value))
        labels.append(label)

    for k, e in enumerate(ev.sorted_frequency_error[::-1]):
        add(f"Table 2 frequency {k + 1}", math.log1p(e) / w["frequency"])
    add("20th free-fuselage mode", math.log(ev.omega[19] / tg.mode_20) / w["mode_20"])
    add("21st free mode 3 % above the 20th", _hinge(math.log(1.03 * ev.omega[19] / ev.omega[20])) / w["gap"])
    if hsv_inputs is not None:
        ours = ev.hsv[hsv_inputs]
        g = math.sqrt(w["hsv_group"] / ours.size)
        for k, (a, b) in enumerate(zip(ours, tg.hsv)):
            add(f"Table 3 sigma_{k + 1}", g * math.log(a / b) / w["hsv"])
        add("Table 3 spread", math.log((ours[0] / ours[-1]) / (tg.hsv[0] / tg.hsv[-1])) / w["spread"])
    L = ev.levels
    node = {n: L[n] for n in range(1, L.size)}
    add("peak level at node 33", math.log(L[tg.peak_node] / tg.peak) / w["peak"])
    add("gearbox c.g. level", math.log(L[0] / tg.gearbox) / w["gearbox"])
    add("tail node 64 level", math.log(L[tg.tail_node] / tg.tail) / w["tail"])
    add("node 57 level", math.log(L[tg.lowest_node] / tg.lowest) / w["lowest"])
    m, s = w["margin"], w["rank"]
    others = _smax(v for n, v in node.items() if n != tg.peak_node)
    add("node 33 the peak", _hinge(math.log(others / L[tg.peak_node]) + m) / s)
    pairs = [_smin(node[n] for n in p) for p in HIGH_PAIRS]
    top4 = _smin([node[tg.peak_node], node[38], _smax(pairs)])
    corner = _smin(node[n] for n in tg.second_highest)
    named = (tg.peak_node, 38) + tuple(n for p in HIGH_PAIRS for n in p) + tg.second_highest
    rest = _smax([v for n, v in node.items() if n not in named] + [_smin(pairs)])  # the other pair stays below too
    add("33, 38 and a high pair above 32 = 34", _hinge(math.log(corner / top4) + m) / s)
    add("32 = 34 above the rest", _hinge(math.log(rest / corner) + m) / s)
    ascending = np.sort(L[1:])
    third = ascending[L.size // 3 - 1]  # the 21st quietest of 64
    for n in tg.low:
        add(f"node {n} in the quietest third", _hinge(math.log(node[n] / third) + m) / s)
    add("node 57 among the three quietest", _hinge(math.log(node[tg.lowest_node] / ascending[3]) + m) / s)
    top_third = ascending[::-1][L.size // 3 - 1]
    for n in tg.set_I:
        add(f"set I node {n} in the highest third", _hinge(math.log(top_third / node[n]) + m) / s)
    E = ev.efi_distribution
    ids = list(ev.frame.node_ids)
    cut = np.sort(E)[::-1][tg.efi_count - 1]
    for n in tg.efi_includes:
        add(f"EfI keeps {n}", _hinge(math.log(cut / E[ids.index(n)]) + m) / w["efi"])
    for n in tg.efi_excludes:
        add(f"EfI drops {n}", _hinge(math.log(E[ids.index(n)] / cut) + m) / w["efi"])
    for name, e in ev.masses.table1_error.items():
        add(f"Table 1 {name}", e / w["table1"])
    return np.array(r), labels


class Objective:
    """The residual vector of a parameter vector (:func:`residuals` of :func:`evaluate`); picklable for workers.

    A parameter vector whose frame cannot be built (a mechanism, a failed
    mass solve) gets residuals of 1e3: far from every target.
    """

    def __init__(self, tg: Targets, hsv_inputs: str | None, weights: dict | None = None):
        if hsv_inputs is not None and hsv_inputs not in HSV_INPUTS:
            raise ValueError(f"hsv_inputs must be one of {', '.join(HSV_INPUTS)} or None, got {hsv_inputs!r}")
        self.tg, self.hsv_inputs, self.weights = tg, hsv_inputs, weights
        self.size = self(start_vector()).size

    def __call__(self, x) -> np.ndarray:
        try:
            ev = evaluate(x, self.tg, hsv_inputs=() if self.hsv_inputs is None else (self.hsv_inputs,), deletion=False)
            return residuals(ev, self.tg, self.hsv_inputs, self.weights)[0]
        except (ValueError, np.linalg.LinAlgError):
            return np.full(getattr(self, "size", 1), 1e3)


@dataclass(frozen=True, eq=False)
class CalibrationResult:
    """Outcome of :func:`calibrate`: the parameters, the evaluation there, the cost and the solver's record."""

    x: np.ndarray
    evaluation: Evaluation
    cost: float
    iterations: int
    status: int
    hsv_inputs: str | None
    labels: list = field(default_factory=list)
    residuals: np.ndarray | None = None


def calibrate(x0=None, hsv_inputs: str | None = "actuators", iterations: int = 40, tg: Targets | None = None,
              weights: dict | None = None, diff_step: float = 1e-3, workers=None, loss: str = "linear") -> CalibrationResult:
    """Fit the frame's parameters to the targets: bounded nonlinear least squares on :func:`residuals`.

    ``scipy.optimize.least_squares`` (trust-region reflective, bounds of
    :data:`PARAMETERS`) with a forward-difference Jacobian (step
    ``diff_step`` in the parameters: the log factors and the roll arm in m),
    stopped after ``iterations`` iterations (a count, not a clock, so the
    result does not depend on the machine). Deterministic for a given start.

    Parameters
    ----------
    x0 : array_like, optional
        Start (default :func:`start_vector`).
    hsv_inputs : str or None
        Table 3's inputs (:data:`HSV_INPUTS`), or ``None`` to fit without Table 3.
    iterations : int
        Largest number of iterations.
    tg : Targets, optional
    weights : dict, optional
        Overrides of :data:`WEIGHTS`.
    diff_step : float
    workers : callable, optional
        Evaluates the Jacobian's columns (e.g. ``multiprocessing.Pool.map``).
    loss : str
        ``"linear"`` or ``"soft_l1"`` (with ``f_scale`` :data:`LOSS_SCALE`), see :data:`STAGES`.

    Returns
    -------
    CalibrationResult
        Its ``cost`` is half the sum of squared residuals (whatever the loss).
    """
    from scipy.optimize import least_squares

    if not (isinstance(iterations, (int, np.integer)) and iterations >= 1):
        raise ValueError(f"iterations must be a positive integer, got {iterations!r}")
    tg = tg or targets()
    fun = Objective(tg, hsv_inputs, weights)
    lo, hi = bounds()
    x0 = np.clip(start_vector() if x0 is None else np.asarray(x0, float), lo, hi)
    count = [0]

    def stop(intermediate_result):
        count[0] += 1
        if count[0] >= iterations:
            raise StopIteration

    options = {} if workers is None else {"workers": workers}
    if loss not in ("linear", "soft_l1"):
        raise ValueError(f"loss must be 'linear' or 'soft_l1', got {loss!r}")
    fit = least_squares(fun, x0, bounds=(lo, hi), method="trf", diff_step=diff_step, x_scale=1.0, loss=loss,
                        f_scale=LOSS_SCALE, xtol=1e-12, callback=stop, **options)
    ev = evaluate(fit.x, tg)
    r, labels = residuals(ev, tg, hsv_inputs, weights)
    return CalibrationResult(fit.x, ev, 0.5 * float(r @ r), count[0], int(fit.status), hsv_inputs, labels, r)


# --- the fit table -------------------------------------------------------------

#: Relative difference below which two baseline levels are a tie (mirror partners of a symmetric frame
#: differ by round-off only); ties rank by ascending node number, the rule of :func:`acsr_core.sensors.set_II`.
def rank_nodes(levels) -> list:
    """Fuselage nodes 1..64 by descending baseline level, ties by ascending number (:func:`acsr_core.sensors.rank_nodes`).

    Parameters
    ----------
    levels : array_like
        Levels of node 0 (gearbox, left out) to 64.
    """
    from .sensors import rank_nodes as ranked

    L = np.asarray(levels, float)
    return ranked({n: float(L[n]) for n in range(1, L.size)})


@dataclass(frozen=True, eq=False)
class StudyModel:
    """The model the study uses, as :func:`model_fit` judges it.

    Attributes
    ----------
    fe : acsr_core.structure.FEModel
        The frame's free modes (``structure.build()``).
    raw : CoupledModel
        Eq. 1 with the raw FE frequencies.
    model : CoupledModel
        Eq. 1 after the final frequency correction (``updating.study_plant()``).
    correction : ndarray
        Relative frequency correction of each elastic mode.
    hsv_inputs : str
        Table 3's inputs (:data:`HSV_INPUTS`).
    """

    fe: object
    raw: CoupledModel
    model: CoupledModel
    correction: np.ndarray
    hsv_inputs: str


def study_model(frame: Frame | None = None, hsv_inputs: str | None = None) -> StudyModel:
    """A frame as the study uses it: ``structure.build``, ``coupled.from_fe``, the final correction.

    Parameters
    ----------
    frame : Frame, optional
        Default the committed frame (then the study's cached
        :func:`acsr_core.updating.study_update` is used).
    hsv_inputs : str, optional
        Table 3's inputs; default the frame's recorded choice
        (``calibration.hsv_inputs``), else ``"actuators"``.
    """
    from . import structure
    from .coupled import from_fe
    from .updating import study_update, update_modal_frequencies

    fe = structure.build(frame)
    raw = coupled_plant(from_fe(fe), table1())
    update = study_update() if frame is None else update_modal_frequencies(from_fe(fe))
    choice = hsv_inputs or fe.frame.calibration.get("hsv_inputs", "actuators")
    if choice not in HSV_INPUTS:
        raise ValueError(f"hsv_inputs must be one of {', '.join(HSV_INPUTS)}, got {choice!r}")
    return StudyModel(fe, raw, update.model, update.correction, choice)


def model_fit(study: StudyModel | None = None):
    """Every calibration target on a model: the published value, ours, the tolerance, and whether it is met.

    Parameters
    ----------
    study : StudyModel, optional
        Default :func:`study_model` (the committed frame).

    Returns
    -------
    pandas.DataFrame
        Columns ``datum, source, paper, ours, tolerance, met``; numbers where
        the datum is a number, node lists as text where it is a fact.
    """
    import pandas as pd

    tg = targets()
    s = study or study_model()
    fe, model = s.fe, s.model
    phi_z = fe.vertical(fe.frame.node_ids)
    out = evaluate_model(model, fe.frame, phi_z, tg)
    raw = evaluate_model(s.raw, fe.frame, phi_z, tg)
    rows = []

    def add(datum, source, paper, ours, tolerance, met):
        rows.append({"datum": datum, "source": source, "paper": paper, "ours": ours, "tolerance": tolerance, "met": bool(met)})

    t1 = tg.table1
    mp = fe.mass_properties()
    for name, ours, paper in (("m_F", mp.mass, t1.m_F), ("x_F", mp.cg[0], t1.x_F), ("z_F", mp.cg[2], t1.z_F),
                              ("I_xxF", mp.I_xx, t1.I_xxF), ("I_yyF", mp.I_yy, t1.I_yyF)):
        add(f"Table 1 {name}", "Table 1", paper, ours, "1 %", abs(ours / paper - 1) <= 0.01)
    add("Table 1 y_F", "Table 1", t1.y_F, mp.cg[1], "1e-3 R", abs(mp.cg[1] - t1.y_F) <= 1e-3)
    f2 = tg.table2.frequency
    for k in range(f2.size):
        add(f"Table 2 frequency {k + 1} (raw FE modes)", "Table 2", f2[k], f2[k] * (1 + raw["frequency_error"][k]), "2 %",
            abs(raw["frequency_error"][k]) <= 0.02)
    for k in range(f2.size):
        add(f"Table 2 frequency {k + 1}", "Table 2", f2[k], f2[k] * (1 + out["frequency_error"][k]), "1 %",
            abs(out["frequency_error"][k]) <= 0.01)
    add("largest final frequency correction", "Sec. II (modal updating)", 0.02, float(np.abs(s.correction).max()), "<= 2 %",
        np.abs(s.correction).max() <= 0.02 + 1e-12)
    z2 = tg.table2.damping
    within = np.abs(out["damping_error"]) <= 0.15
    for k in range(z2.size):
        add(f"Table 2 damping ratio {k + 1}", "Table 2", z2[k], z2[k] * (1 + out["damping_error"][k]), "15 %", within[k])
    add("Table 2 damping ratios within 15 %", "Table 2", 23, int(within.sum()), ">= 21 of 23", within.sum() >= 21)
    w20 = model.fuselage.omega[19]
    add("20th elastic mode of the free fuselage", "Sec. III", tg.mode_20, w20, "2 %", abs(w20 / tg.mode_20 - 1) <= 0.02)
    hsv = out["hsv"][s.hsv_inputs]
    for k, (a, b) in enumerate(zip(tg.hsv, hsv)):
        add(f"Table 3 sigma_{k + 1} ({s.hsv_inputs})", "Table 3", a, b, "30 %", abs(b / a - 1) <= 0.30)
    spread_p, spread = tg.hsv[0] / tg.hsv[-1], hsv[0] / hsv[-1]
    add(f"Table 3 spread sigma_1/sigma_46 ({s.hsv_inputs})", "Table 3", spread_p, spread, "30 %", abs(spread / spread_p - 1) <= 0.30)
    L = out["levels"]
    ranked = rank_nodes(L)
    add("level at node 33, the paper's peak (g)", "Sec. III.C.1", tg.peak, L[tg.peak_node], "15 %", abs(L[tg.peak_node] / tg.peak - 1) <= 0.15)
    add("baseline peak node", "Sec. III.C.1", str(tg.peak_node), str(ranked[0]), "node 33 first", ranked[0] == tg.peak_node)
    add("gearbox c.g. level (g)", "Sec. III.C.1-2", tg.gearbox, L[0], "15 %", abs(L[0] / tg.gearbox - 1) <= 0.15)
    add("tail node 64 level (g)", "Sec. III.C.1-2", tg.tail, L[tg.tail_node], "25 %", abs(L[tg.tail_node] / tg.tail - 1) <= 0.25)
    add("node 57 level (g)", "Sec. III.C.1", tg.lowest, L[tg.lowest_node], "factor 2",
        0.5 <= L[tg.lowest_node] / tg.lowest <= 2.0)
    position = {n: k + 1 for k, n in enumerate(ranked)}
    add("node 57 among the three quietest", "Sec. III.C.1", "64 of 64", f"{position[tg.lowest_node]} of 64", "rank >= 62",
        position[tg.lowest_node] >= len(ranked) - 2)
    top5 = ranked[:5]
    hits = len(set(top5) & set(tg.five_highest))
    add("five highest nodes", "Sec. III.A (set II)", " ".join(map(str, tg.five_highest)), " ".join(map(str, sorted(top5))),
        ">= 4 in common", hits >= 4)
    add("32 and 34 second highest", "Sec. III.A", "ranks 2-3", f"ranks {position[tg.second_highest[0]]}, {position[tg.second_highest[1]]}",
        "ranks 2 and 3", {position[n] for n in tg.second_highest} == {2, 3})
    third = len(ranked) // 3
    for n in tg.low:
        add(f"node {n} low (quietest third)", "Sec. III.A (set III)", "quietest third", f"rank {position[n]} of 64",
            f"rank > {len(ranked) - third}", position[n] > len(ranked) - third)
    for n in tg.set_I:
        add(f"set I node {n} high (highest third)", "Sec. III.A (set I)", "high", f"rank {position[n]} of 64",
            f"rank <= {third}", position[n] <= third)
    kept = out["efi_kept"]
    add("Effective-Independence locations", "Sec. III.A", tg.efi_count, len(kept), "23", len(kept) == tg.efi_count)
    for n in tg.efi_includes:
        add(f"Effective Independence keeps {n}", "Sec. III.A, III.C.2", "kept", "kept" if n in kept else "deleted", "kept", n in kept)
    for n in tg.efi_excludes:
        add(f"Effective Independence drops {n}", "Sec. III.A, III.C.2", "deleted", "kept" if n in kept else "deleted", "deleted", n not in kept)
    add("mount nodes", "Sec. III", " ".join(map(str, tg.mounts)), " ".join(map(str, fe.frame.mount_nodes)), "same order",
        tuple(fe.frame.mount_nodes) == tg.mounts)
    return pd.DataFrame(rows)


def implied_mount_damping(model: CoupledModel, paper: Table2 | None = None):
    """The mount damping ``C_i`` that Table 2's damping ratio of each gearbox-dominated mode implies.

    A mode's damping ratio is, to first order, ``zeta = v^T C v / (2 omega)``;
    the mounts contribute ``C_i (v^T A^T A v) / (2 omega)`` (``A`` the mount
    stretch rows), so ``C_i = (zeta_paper - zeta_rest) 2 omega / (v^T A^T A v)``
    where ``zeta_rest`` is the part of the fuselage's modal damping. For a mode
    whose strain energy is all in the mounts, ``zeta >= C_i omega / (2 K_i)``.

    Returns
    -------
    pandas.DataFrame
        Columns ``mode`` (Table 2 number), ``frequency``, ``paper_zeta``,
        ``model_zeta``, ``mount_energy`` (fraction of the mode's strain energy
        in the mounts), ``C_i_table1``, ``C_i_implied``, ``C_i_pure_mount``
        (``2 K_i zeta / omega``).
    """
    import pandas as pd

    target = paper or paper_table2()
    t = model.table
    lam, vec = scipy.linalg.eigh(model.K, model.M)
    keep = lam > 1e-6 * lam.max()
    lam, vec = lam[keep], vec[:, keep]
    _, freq, zeta, share = mode_table(model)
    j = pair_modes(freq, share, target)
    rows = []
    arms = model.mount_arms
    C_fus = model.C - t.C_i * arms.T @ arms
    for k in np.flatnonzero(target.gearbox):
        i = int(np.argmin(np.abs(np.sqrt(lam) - freq[j[k]])))
        v, w = vec[:, i], np.sqrt(lam[i])
        mount = float(v @ arms.T @ arms @ v)
        rest = float(v @ C_fus @ v) / (2 * w)
        rows.append({
            "mode": int(k + 1), "frequency": float(w), "paper_zeta": float(target.damping[k]), "model_zeta": float(zeta[j[k]]),
            "mount_energy": t.K_i * mount / w**2, "C_i_table1": t.C_i,
            "C_i_implied": (target.damping[k] - rest) * 2 * w / mount,
            "C_i_pure_mount": 2 * t.K_i * target.damping[k] / w,
        })
    return pd.DataFrame(rows)


# --- evidence, the final frame, its file ------------------------------------------

def hsv_input_evidence(ev: Evaluation, tg: Targets | None = None):
    """How well Table 3 matches each choice of :data:`HSV_INPUTS` on a model fitted without Table 3.

    Columns ``inputs``, ``sigma_1``, ``sigma_46``, ``spread`` (ours),
    ``log_rms`` (root mean square of ``ln(sigma_i / sigma_i^paper)`` over the
    46 values), ``spread_log_error`` and ``score``: ``|ln(sigma_1 /
    sigma_1^paper)| + |ln(spread / spread^paper)|``, the two numbers the paper's
    text gives of Table 3 (its range 0.5 to 0.002, Section III.B) and the one
    scale-free summary of it. The scaling with the smaller ``score`` is the one
    the data favour; ``log_rms`` is reported beside it (it weighs the 40-odd
    small values, which the hub load hardly changes, as much as the first).
    """
    import pandas as pd

    tg = tg or targets()
    rows = []
    for key in HSV_INPUTS:
        h = ev.hsv[key] if key in ev.hsv else modal_hsv(ev.model, tg.set_I, HSV_INPUTS[key])
        spread_error = float(np.log((h[0] / h[-1]) / (tg.hsv[0] / tg.hsv[-1])))
        rows.append({"inputs": key, "sigma_1": h[0], "sigma_46": h[-1], "spread": h[0] / h[-1],
                     "log_rms": float(np.sqrt(np.mean(np.log(h / tg.hsv) ** 2))),
                     "spread_log_error": spread_error,
                     "score": abs(float(np.log(h[0] / tg.hsv[0]))) + abs(spread_error)})
    return pd.DataFrame(rows)


def finalise(x, tg: Targets | None = None):
    """The frame of ``x`` as the study will use it: per-mode damping fitted after the final correction.

    Builds the frame (:func:`design_frame`), its modes by the study's own path
    (:func:`acsr_core.structure.build`), the final frequency correction
    (:func:`acsr_core.updating.update_modal_frequencies`, at most 2 %, FE order
    kept) and then the modal damping ratios
    (:func:`acsr_core.updating.fit_modal_damping`) on the corrected modes.

    Returns
    -------
    frame : Frame
    zeta : ndarray
        The damping ratio of each of the 20 elastic modes.
    update : acsr_core.updating.UpdateResult
        The correction (on the modes with Table 1's ``beta_F``).
    """
    from . import structure
    from .coupled import from_fe
    from .updating import update_modal_frequencies

    tg = tg or targets()
    frame, _ = design_frame(x, tg.table1)
    fe = structure.build(frame)
    update = update_modal_frequencies(from_fe(fe), tg.table1, tg.table2)
    zeta = fit_modal_damping(update.fuselage, tg.table1, tg.table2)
    return frame, zeta, update


def _round(value: float) -> float:
    return float(f"{value:.10g}")


def frame_record(frame: Frame, calibration: dict, notes: str) -> dict:
    """The JSON object of ``data/fuselage_frame.json`` for ``frame`` (schema of DESIGN.md, SI units)."""
    return {
        "units": "SI",
        "notes": notes,
        "nodes": [{"id": int(n), "x": _round(x), "y": _round(y), "z": _round(z)} for n, (x, y, z) in zip(frame.node_ids, frame.coordinates)],
        "sections": {name: {"E": s.E, "G": s.G, "rho": s.rho, "A": _round(s.A), "Iy": _round(s.Iy), "Iz": _round(s.Iz),
                            "J": _round(s.J), "nsm": _round(s.nsm)} for name, s in frame.sections.items()},
        "elements": [{"nodes": list(e.nodes), "section": e.section, "orientation": list(e.orientation)} for e in frame.elements],
        "lumped_masses": [{"node": m.node, "mass": _round(m.mass), "Ixx": _round(m.Ixx), "Iyy": _round(m.Iyy), "Izz": _round(m.Izz),
                           "label": m.label} for m in frame.lumped_masses if m.mass > 0],
        "mount_nodes": list(frame.mount_nodes),
        "tail_node": int(frame.tail_node),
        "calibration": calibration,
    }


def heave_receptance_evidence(fuselage: ModalFuselage, tg: Targets | None = None) -> dict:
    """Why the gearbox heave at 17.3/rev and the gearbox level of 0.06 g pull the deck in opposite ways.

    Heave alone (pitch, roll and damping left out): the gearbox ``m_G`` on the
    four mount springs ``k = 4 K_i`` above a deck of receptance
    ``H(w) = sum_k s_k / (w_k^2 - w^2) - 1/(m_F w^2)``, with ``s_k`` the square
    of mode ``k``'s mean vertical amplitude at the four mounts. Its natural
    frequencies solve ``1/(m_G w^2) - H(w) = 1/k``; well above every ``w_k``
    that gives ``w^2 = k (1/m_G + 1/m_F + S)``, ``S = sum s_k w^2/(w^2 - w_k^2)``.
    The steady gearbox displacement per unit hub force at ``w0`` is
    ``G0 = 1 / (k/(1 + k H(w0)) - m_G w0^2)``.

    Returns
    -------
    dict
        ``S_needed`` (for Table 2's mode 1 as the heave), ``S`` (ours),
        ``H_needed`` (the range of ``H(w0)`` giving the paper's gearbox level
        within 15 %), ``H`` (ours), and ``single_mode_frequency``: the frequency a
        single deck mode must have to give both ``S_needed`` and the middle of
        ``H_needed`` (above the 20th mode means no single mode of the 20 can).
    """
    from scipy.optimize import brentq

    tg = tg or targets()
    t = tg.table1
    k, w0 = 4 * t.K_i, t.omega0
    wh = tg.table2.frequency[0]
    s = fuselage.phi_z[fuselage.rows(fuselage.mount_nodes)].mean(axis=0) ** 2
    w = fuselage.omega
    S = float(np.sum(s * wh**2 / (wh**2 - w**2)))
    H = float(np.sum(s / (w**2 - w0**2)) - 1 / (t.m_F * w0**2))
    S_needed = wh**2 / k - 1 / t.m_GB - 1 / t.m_F
    unit = harmonic_acceleration_in_g(t.F_z, w0)  # g per unit displacement amplitude per unit force
    G = [tg.gearbox * f / unit for f in (0.85, 1.15)]
    H_needed = sorted(((k / (t.m_GB * w0**2 + sign / g)) - 1) / k for g in G for sign in (1, -1) if t.m_GB * w0**2 + sign / g > 0)
    H_mid = 0.5 * (H_needed[0] + H_needed[-1])
    # one mode: s (wh^2/(wh^2 - wd^2)) = S_needed and s/(wd^2 - w0^2) - 1/(m_F w0^2) = H_mid
    def f(wd):
        return S_needed * (wh**2 - wd**2) / wh**2 / (wd**2 - w0**2) - 1 / (t.m_F * w0**2) - H_mid

    single = brentq(f, w0 * 1.0001, wh * 0.9999)
    return {"S_needed": float(S_needed), "S": S, "H_needed": (float(H_needed[0]), float(H_needed[-1])), "H": H,
            "single_mode_frequency": float(single), "mode_20": float(w[-1])}


def ensemble(path=None) -> list:
    """The frames of ``data/calibration_ensemble.json``: every seeded calibration of ``make calibrate``, best first.

    Each parameter vector is rebuilt as the study's frame (:func:`finalise`:
    lumped masses re-solved, per-mode damping fitted after the final
    correction), for judging a claim on the family of calibrations rather than
    on one of them.

    Returns
    -------
    list of (Frame, float)
        The frame (with its ``modal_damping``) and the calibration's cost.
    """
    from .data import DATA_DIR, read_json

    raw = read_json(path or DATA_DIR / "calibration_ensemble.json")
    if list(raw.get("names", [])) != list(PARAMETER_NAMES):
        raise ValueError("the ensemble file's parameter names differ from acsr_core.calibration.PARAMETER_NAMES")
    out = []
    for member in raw["members"]:
        frame, zeta, _ = finalise(np.asarray(member["x"], float))
        out.append((Frame(frame.node_ids, frame.coordinates, frame.elements, frame.sections, frame.lumped_masses,
                          frame.mount_nodes, frame.tail_node, frame.notes, tuple(float(z) for z in zeta)), float(member["cost"])))
    return out


# --- modal-space feasibility of the open-loop targets ------------------------------------------

#: Level (g) below which a baseline target counts as missed in :func:`modal_feasibility`: the lower end of its
#: tolerance (gearbox 0.06 g - 15 %, node 33 0.27 g - 15 %).
FEASIBILITY_MARGIN = 0.15


def _gearbox_sum_rules(t: Table1):
    """The exact moments of the gearbox-heave participation ``p_r = psi_G,r^2`` over the flexible coupled modes.

    With ``M`` diagonal (Eq. 1) and ``psi_r`` the ``M``-normalised eigenvectors,
    ``sum_r psi_r psi_r^T = M^-1`` and ``sum_r omega_r^2 psi_r psi_r^T = M^-1 K M^-1``. On the gearbox heave DOF,
    taking the three rigid modes of the assembly out (heave ``1/(m_GB + m_F)``; pitch and roll do not move the
    gearbox c.g., which is above the fuselage's in Table 1): ``P0 = 1/m_GB - 1/(m_GB + m_F)``,
    ``P2 = 4 K_i / m_GB^2``; the fourth moment ``P4 = (4 K_i / m_GB)^2 (1/m_GB + 1/m_F + S)`` brings in the one
    fuselage quantity the hub load sees, ``S = sum_k (mean of mode k over the four mounts)^2``.
    """
    P0 = 1.0 / t.m_GB - 1.0 / (t.m_GB + t.m_F)
    P2 = 4.0 * t.K_i / t.m_GB**2
    return P0, P2, lambda S: (4.0 * t.K_i / t.m_GB) ** 2 * (1.0 / t.m_GB + 1.0 / t.m_F + S)


def _vertices(weights, moments):
    """Vertices of ``{p >= 0 : weights @ p = moments}`` (``weights`` ``k x n``): every solution with ``k`` nonzeros.

    All ``k``-subsets of the columns at once, in :func:`itertools.combinations` order: one batched determinant
    and one batched solve (a loop over the subsets took 8 s of chapter 1a for ``k = 3``, ``n = 23`` at 61 ``S``).
    Returns a ``(vertices, n)`` array.
    """
    k, n = weights.shape
    idx = np.array(list(itertools.combinations(range(n), k)), dtype=int).reshape(-1, k)
    A = np.moveaxis(weights[:, idx], 0, 1)  # A[c] = weights[:, idx[c]]
    regular = np.abs(np.linalg.det(A)) >= 1e-14 * np.abs(A).max(axis=(1, 2)) ** k
    idx, A = idx[regular], A[regular]
    sol = np.linalg.solve(A, np.broadcast_to(np.asarray(moments, dtype=float), (len(A), k))[..., None])[..., 0]
    keep = np.all(sol >= -1e-15, axis=1)
    vertices = np.zeros((int(keep.sum()), n))
    np.put_along_axis(vertices, idx[keep], np.maximum(sol[keep], 0.0), axis=1)
    return vertices


def coupled_participation(model: CoupledModel):
    """Flexible coupled modes of ``model`` (undamped): frequency, gearbox-heave participation, node amplitudes.

    Returns
    -------
    omega : ndarray
        The 23 flexible frequencies, descending (Table 2 order).
    p : ndarray
        ``psi_G,r^2`` of each (gearbox heave, ``M``-normalised).
    amplitude : ndarray
        ``C_z psi_r``: vertical amplitude of node 0 (gearbox c.g.) .. 64 in each mode, ``(65, 23)``.
    stretch : ndarray
        Mount stretches ``mount_arms psi_r``, ``(4, 23)``.
    """
    lam, vec = scipy.linalg.eigh(model.K, model.M)
    keep = lam > 1e-6 * lam.max()
    lam, vec = lam[keep][::-1], vec[:, keep][:, ::-1]
    return np.sqrt(lam), vec[0] ** 2, model.C_z @ vec, model.mount_arms @ vec


def modal_feasibility(model: CoupledModel | None = None, tg: Targets | None = None, S_grid=None):
    """Which open-loop level targets any fuselage can meet with Table 2's 23 coupled frequencies held fixed.

    The hub load enters the gearbox heave only, so at ``w0`` (4/rev) the gearbox c.g. and node ``i`` respond as
    ``z_G = F sum_r p_r / D_r - F / (m_tot w0^2)`` and ``z_i = F sum_r a_r b_ir / D_r - F / (m_tot w0^2)``, with
    ``a_r = psi_G,r`` (``p_r = a_r^2``), ``b_ir`` the node's amplitude in coupled mode ``r`` and
    ``D_r = omega_r^2 - w0^2 + 2 j zeta_r omega_r w0`` (Table 2's frequencies and damping ratios). The ``p_r`` are
    not free: they are non-negative and obey the exact sum rules of ``_gearbox_sum_rules`` (Table 1 alone fixes
    ``P0`` and ``P2``; ``P4`` needs the fuselage's mount flexibility ``S``). The reachable responses form the image
    of that polytope, so the largest gearbox level is attained at one of its vertices (two or three modes
    carrying all of ``p``): enumerated here, exactly. For a node, Cauchy-Schwarz bounds
    ``|sum_r a_r b_ir / D_r|^2 <= (sum_r p_r / |D_r|^2) (sum_r b_ir^2)``, so a level ``L`` needs the node's
    modal flexibility ``f_i = sum_r b_ir^2`` (its inverse effective mass in the flexible coupled modes) to be at
    least ``(L / F - rigid)^2 / max_p sum_r p_r / |D_r|^2``: a property of the frame (mass at and stiffness
    around the node), not of Table 2. Also the bound on mode 1's gearbox share, which decides the pairing rule
    of :mod:`acsr_core.updating`: ``m_GB p_1 <= m_GB P2 / omega_1^2`` (heave) and ``(omega_pitch / omega_1)^2``,
    ``(omega_roll / omega_1)^2`` for pitch and roll on a rigid roof.

    Parameters
    ----------
    model : CoupledModel, optional
        A model to set beside the bounds (``ours``): default the committed frame's study plant.
    tg : Targets, optional
    S_grid : array_like, optional
        Values of the mount flexibility ``S`` over which the largest gearbox level is scanned.

    Returns
    -------
    pandas.DataFrame
        Columns ``item, paper, requirement, possible, ours, ours_ok, note``: ``possible`` is what the best fuselage
        with Table 2's frequencies can reach (or needs), ``ours`` the same quantity of ``model``.
    """
    import pandas as pd

    from .updating import study_plant

    tg = tg or targets()
    t = tg.table1
    model = model or study_plant()
    w0, F = t.omega0, t.F_z
    g_per = harmonic_acceleration_in_g(1.0, w0) * F  # g per unit of z / F
    om, ze = tg.table2.frequency, tg.table2.damping
    D = om**2 - w0**2 + 2j * ze * om * w0
    rigid = -1.0 / ((t.m_GB + t.m_F) * w0**2)
    P0, P2, P4 = _gearbox_sum_rules(t)
    W2 = np.vstack([np.ones_like(om), om**2])
    V2 = _vertices(W2, np.array([P0, P2]))
    zG = V2 @ (1.0 / D) + rigid
    level_max = float(np.abs(zG).max() * g_per)
    need_G = (1 - FEASIBILITY_MARGIN) * tg.gearbox
    reaching = [(v, abs(z) * g_per) for v, z in zip(V2, zG) if abs(z) * g_per >= need_G]
    pairs = [" + ".join(str(k + 1) for k in np.flatnonzero(v > 0)) + f" ({level:.3g} g)" for v, level in
             sorted(reaching, key=lambda a: -a[1])]
    carriers = sorted({int(k) + 1 for v, _ in reaching for k in np.flatnonzero(v > 0)})
    near = [k for k in carriers if abs(om[k - 1] - w0) < 1.0]  # the carriers near 4/rev (the others are partners)
    carrier_need = {k: float(t.m_GB * min(v[k - 1] for v, _ in reaching if v[k - 1] > 0)) for k in near}
    Q = float((V2 @ (1.0 / np.abs(D) ** 2)).max())

    # ours
    w_ours, p_ours, amp, _ = coupled_participation(model)
    fus = model.fuselage
    mean_mount = fus.phi_z[fus.rows(fus.mount_nodes)].mean(axis=0)
    S_ours = float(np.sum(mean_mount**2))
    D_ours = w_ours**2 - w0**2 + 2j * model.fuselage.damping(t.beta_F).mean() * w_ours * w0  # for Q only
    Q_ours = float(np.sum(p_ours / np.abs(D_ours) ** 2))
    levels = baseline_levels(model)
    f_ours = np.sum(amp**2, axis=1)

    # the gearbox level against the fourth moment
    S_grid = np.geomspace(0.05, 20.0, 60) if S_grid is None else np.asarray(S_grid, float)
    W3 = np.vstack([W2, om**4])

    def best(S):
        V3 = _vertices(W3, np.array([P0, P2, P4(S)]))
        return float(np.abs(V3 @ (1.0 / D) + rigid).max() * g_per) if len(V3) else 0.0  # none: S not reachable

    scan = np.array([best(S) for S in S_grid])
    ok_S = S_grid[scan >= need_G]
    best_ours_S = best(S_ours)

    rows = []

    def add(item, paper, requirement, possible, ours, ours_ok, note):
        rows.append({"item": item, "paper": paper, "requirement": requirement, "possible": possible, "ours": ours,
                     "ours_ok": bool(ours_ok), "note": note})

    add("gearbox c.g. level (g), largest reachable", tg.gearbox, f">= {need_G:.3g}", level_max, float(levels[0]),
        levels[0] >= need_G, "largest over the sum-rule polytope (P0, P2), Table 2 frequencies and damping held")
    add("modes that can carry the gearbox level", "", "vertex modes reaching it", "; ".join(pairs),
        " ".join(str(k + 1) for k in np.argsort(p_ours)[::-1][:3]), bool(set(near) & {int(np.argmax(p_ours)) + 1}),
        "Table 2 numbers (ours: coupled modes by decreasing frequency, the three with the largest gearbox-heave "
        "participation); the vertex modes that reach 0.051 g, with the level")
    for k, share in carrier_need.items():
        add(f"gearbox-heave kinetic share of mode {k} ({om[k - 1]:.4g}/rev)", "", "m_GB p_r of every vertex reaching 0.051 g",
            f">= {share:.3g}", float(t.m_GB * p_ours[k - 1]), t.m_GB * p_ours[k - 1] >= share,
            "the coupled mode just below 4/rev must be a gearbox-bounce mode (the gearbox on the flexible fuselage)")
    add("mount flexibility S for the gearbox level", "",
        "S range where the largest gearbox level >= target", f"{ok_S.min():.3g} .. {ok_S.max():.3g}" if ok_S.size else "none",
        S_ours, bool(ok_S.size and ok_S.min() <= S_ours <= ok_S.max()),
        f"S = sum_k (mean mount amplitude of mode k)^2; with our S the largest reachable gearbox level is {best_ours_S:.3g} g")
    for node, level in ((tg.peak_node, tg.peak), (tg.tail_node, tg.tail)):
        need = (max(level * (1 - FEASIBILITY_MARGIN) / g_per - abs(rigid), 0.0)) ** 2 / Q
        add(f"node {node} modal flexibility for {level:g} g", level, f">= {need:.3g} (inverse mass, 1/m_b)", need,
            float(f_ours[node]), f_ours[node] >= need,
            f"largest sum p_r/|D_r|^2 = {Q:.3g} (ours {Q_ours:.3g}); a node of lumped mass m has at most about 1/m")
    add("node 57 at 0.00017 g", tg.lowest, "elastic part cancels the rigid heave to 10 %", "yes", float(levels[tg.lowest_node]),
        0.5 <= levels[tg.lowest_node] / tg.lowest <= 2, f"rigid heave alone gives {abs(rigid) * g_per:.3g} g at every node")
    heave_bound = t.m_GB * P2 / om[0] ** 2
    xy = model.fuselage.xy[model.fuselage.rows(model.fuselage.mount_nodes)]
    ax2, ay2 = np.sum((xy[:, 0] - t.x_GB) ** 2), np.sum((xy[:, 1] - t.y_GB) ** 2)
    pitch_bound, roll_bound = t.K_i * ax2 / (t.I_GB * om[0] ** 2), t.K_i * ay2 / (t.I_GB * om[0] ** 2)
    add("gearbox heave share of mode 1 (17.3/rev)", "", "<= m_GB P2 / omega_1^2", heave_bound,
        float(t.m_GB * p_ours[0]), t.m_GB * p_ours[0] <= heave_bound + 1e-9,
        f"exact sum rule; pitch <= {pitch_bound:.3g}, roll <= {roll_bound:.3g} (rigid-roof frequencies over 17.3): "
        "mode 1 cannot be a gearbox-heave mode")
    add("five highest and 32 = 34 second highest together", "", "both rank facts", _symmetric_rank_facts(tg), "", False,
        "a mirror-symmetric frame with ties by ascending node number (rank_nodes) cannot meet both: the frame must be "
        "asymmetric for that")
    return pd.DataFrame(rows)


def _symmetric_rank_facts(tg: Targets) -> str:
    """Whether "32 and 34 at ranks 2-3" and "4 of set II among the five highest" can hold together in a mirror-symmetric frame.

    Mirror partners have equal levels, and :func:`rank_nodes` puts the lower number first, so a set II node whose
    partner has a lower number (12 of 10, 16 of 14) enters the five highest only behind it. Enumerated over every
    rank-1 node and every pair for ranks 4-5 drawn from set II and the mirror partners.
    """
    c = numbering.CHOSEN
    corners = tuple(tg.second_highest)
    pool = sorted(set(tg.five_highest) | {c.mirror(n) for n in tg.five_highest})
    for top in (n for n in pool if n not in corners):
        for a, b in itertools.combinations([n for n in pool if n not in corners and n != top], 2):
            five = {top, *corners, a, b}
            # ties: a node in the five whose mirror partner has a lower number needs that partner in the five too
            if any(c.mirror(n) < n and c.mirror(n) not in five for n in five):
                continue
            if len(five & set(tg.five_highest)) >= 4:
                return "possible"
    return "impossible (mirror symmetry)"
