"""The results tables: one function per file of the results contract (DESIGN.md), computed from a :class:`~acsr_core.study.context.Study`.

Every table the book shows or the ledger judges is computed here and nowhere
else: a chapter calls :func:`publish` (compute, write under ``results/``, and
return the table), the ledger's rerun on another model calls the same
functions into a folder of its own (:func:`acsr_core.study.ledger.rerun`).
Each function takes the study and the options its chapter exposes in its
``parameters`` cell, with the chapter's defaults.
"""

from __future__ import annotations

import hashlib

import numpy as np
import pandas as pd

from .. import balancing, calibration, comparison, fidelity, modal, numbering, robustness, search, sensors, simulation, units
from .. import reduction_for_control as rfc
from ..closedloop import vibration_levels
from ..coupled import ACTUATORS, coupled_plant, from_fe
from ..data import paper_table
from ..frequency import frequency_response, harmonic_response
from ..openloop import harmonic_control
from ..pipeline import design_at_order, reduced_model, rigid_offset
from ..updating import mode_table, pair_modes, paper_table2
from . import io
from .context import SETS, Study

__all__ = [
    "TABLES", "MODELS", "LEDGER_INPUTS", "CONCLUSIONS", "PAPER_SET_COLUMNS",
    "publish", "publish_model", "file_name",
    "table1_data", "table1_mass_properties", "fe_modes", "baseline_levels", "model_fit", "modal_feasibility", "numbering_hypothesis",
    "table2_eigenvalues",
    "table3_hsv",
    "Fig6", "fig6_responses", "reduction_band_error",
    "order_search", "levels", "fig8_sensor", "fig8_notch",
    "efi_locations", "frame_neighbours", "peak_node", "sensor_sets", "set_summary_row", "set_summary", "table4_control_forces",
    "set_III_alternatives", "controller_poles", "eq14_consistency",
    "open_loop",
    "modal_form", "modal_truncation", "smallest_stable", "stable_from", "modal_truncation_orders",
    "speed_grid", "robustness_speed", "robustness_speed_summary", "disk_margin", "monte_carlo", "monte_carlo_table",
    "robustness_monte_carlo", "robustness_margins",
    "SwitchOn", "switch_on", "time_domain",
    "steady_context", "sensor_rows", "exchange_search", "best_sensors",
    "controller_comparison_result", "controller_comparison", "controller_comparison_timing", "export_comparison_controllers",
    "reduction_for_control", "reduction_for_control_summary",
    "model_sensitivity_results", "model_sensitivity_claims", "model_sensitivity_conclusions",
]

PAPER_SET_COLUMNS = {"I": "set_I_optimal", "II": "set_II_high_vibration", "III": "set_III_low_vibration"}


# --- Chapter 1: the model -------------------------------------------------------------------------------------------

def table1_data(study: Study, ref: units.Reference = units.PAPER) -> pd.DataFrame:
    """Table 1 as published, each row with its physical value and SI unit (through the row's own unit note)."""
    return units.table_in_physical_units(paper_table("table1_data"), ref)


def table1_mass_properties(study: Study) -> pd.DataFrame:
    """The bare fuselage's mass, c.g. and inertias (from the assembled mass matrix) against Table 1."""
    t1, mp = study.table, study.fe.mass_properties()
    rows = [("m_F", t1.m_F, mp.mass), ("x_F", t1.x_F, mp.cg[0]), ("z_F", t1.z_F, mp.cg[2]), ("I_xxF", t1.I_xxF, mp.I_xx),
            ("I_yyF", t1.I_yyF, mp.I_yy)]
    table = pd.DataFrame(rows, columns=["quantity", "paper", "model"])
    table["rel_error"] = table["model"] / table["paper"] - 1
    return table


def fe_modes(study: Study) -> pd.DataFrame:
    """The elastic fuselage modes: FE frequency and the frequency after modal updating (nondimensional)."""
    fuselage = from_fe(study.fe)
    return pd.DataFrame({"mode": np.arange(1, fuselage.omega.size + 1), "freq_fe": fuselage.omega,
                         "freq_updated": study.update.fuselage.omega})


def baseline_levels(study: Study) -> pd.DataFrame:
    """Baseline 4/rev level in g at node 0 (gearbox c.g.) and every fuselage node (Fig. 5)."""
    return pd.DataFrame({"node": np.arange(study.baseline.size), "baseline_g": study.baseline})


def model_fit(study: Study) -> pd.DataFrame:
    """Every calibration target on the study's model (:func:`acsr_core.calibration.model_fit`): datum, source, paper, ours, tolerance, met."""
    raw = coupled_plant(from_fe(study.fe), study.table)
    choice = study.fe.frame.calibration.get("hsv_inputs", "actuators")
    return calibration.model_fit(calibration.StudyModel(study.fe, raw, study.update.model, study.update.correction, choice))


def modal_feasibility(study: Study) -> pd.DataFrame:
    """What the baseline level targets need of any fuselage with Table 2's frequencies, and ours (:func:`acsr_core.calibration.modal_feasibility`)."""
    return calibration.modal_feasibility(study.model)


def numbering_hypothesis(study: Study) -> pd.DataFrame:
    """The candidate node numberings and which of the paper's node facts each can satisfy (:func:`acsr_core.numbering.numbering_table`)."""
    return numbering.numbering_table()


# --- Chapter 2: decoupling ------------------------------------------------------------------------------------------

def table2_eigenvalues(study: Study) -> pd.DataFrame:
    """Eigenvalues of the flexible block ``A1`` (Eq. 2), each paired with a Table 2 mode (:func:`acsr_core.updating.pair_modes`).

    Each ``A1`` eigenvalue takes its gearbox energy share from the coupled
    model's mode at the same eigenvalue.
    """
    target = paper_table2()
    lam_A1 = np.linalg.eigvals(study.decoupled.A1)
    upper = lam_A1[lam_A1.imag > 0]
    lam_modes, _, _, share = mode_table(study.model)
    nearest = np.array([np.argmin(np.abs(lam_modes - z)) for z in upper])
    ours = upper[pair_modes(np.abs(upper), share[nearest], target)]
    return pd.DataFrame({"no": np.arange(1, ours.size + 1), "real": ours.real, "imag": ours.imag,
                         "paper_real": target.eigenvalues.real, "paper_imag": target.eigenvalues.imag})


# --- Chapter 3: Hankel singular values ------------------------------------------------------------------------------

def table3_hsv(study: Study, sensor_set: str = "I") -> pd.DataFrame:
    """Hankel singular values of the 46-state flexible part from ``(w, u)`` to the set's sensors (Table 3 for set I)."""
    hsv = study.pipeline(sensor_set).hsv
    frame = pd.DataFrame({"no": np.arange(1, hsv.size + 1), "hsv": hsv})
    if sensor_set == "I":
        frame["paper_hsv"] = paper_table("table3_hsv")["hsv"].to_numpy()
    return frame


# --- Chapter 4: reduction (Fig. 6, claim C08) -----------------------------------------------------------------------

class Fig6:
    """Full and reduced responses of one set's sensors from ``(w, u)`` on a mode-resolving grid (Fig. 6).

    Attributes: ``omega``; ``inputs``, ``outputs`` (signal names); ``G_flex``,
    ``G_rigid``, ``G_full = G_flex + G_rigid`` and ``G_red[r]`` (order ``r``
    plus the same rigid part), each ``(F, outputs, inputs)``; ``reduced[r]``
    (the balanced truncation and its info); ``level``, the full response's
    local level (:func:`acsr_core.fidelity.local_level`); ``modes_up``, the
    upper-half-plane eigenvalues of ``A1``.
    """

    def __init__(self, study: Study, sensor_set, orders, f_max: float, n_freq: int, local_width: float):
        pipeline = study.pipeline(sensor_set)
        dec, flex = pipeline.decoupled, pipeline.flexible
        self.inputs, self.outputs = list(flex.input_labels), list(flex.output_labels)
        lam1 = np.linalg.eigvals(dec.A1)
        self.modes_up = lam1[lam1.imag > 0]
        self.omega = fidelity.mode_grid(dec.A1, f_max, n_freq)
        rigid = dec.rigid[[dec.rigid.output_labels.index(o) for o in self.outputs], [dec.rigid.input_labels.index(i) for i in self.inputs]]
        self.G_rigid = frequency_response(rigid, self.omega)
        self.G_flex = frequency_response(flex, self.omega)
        self.G_full = self.G_flex + self.G_rigid
        self.reduced = {r: balancing.balanced_truncation(flex, r) for r in orders}
        self.G_red = {r: frequency_response(model, self.omega) + self.G_rigid for r, (model, _) in self.reduced.items()}
        self.level = fidelity.local_level(self.G_full, self.omega, local_width)
        self.rigid = rigid

    def relative_error(self, r):
        """``|G_r - G| / level`` at every frequency, output and input."""
        return np.abs(self.G_red[r] - self.G_full) / self.level


def fig6_responses(study: Study, sensor_set="I", orders=(18, 10), f_max: float = 7.0, n_freq: int = 2500,
                   local_width: float = 0.02) -> Fig6:
    """:class:`Fig6` for a set and orders (computed once per study and arguments)."""
    key = ("fig6", study.nodes(sensor_set), tuple(orders), f_max, n_freq, local_width)
    return study.memo(key, lambda: Fig6(study, sensor_set, orders, f_max, n_freq, local_width))


def reduction_band_error(study: Study, sensor_set="I", orders=(18, 10), actuator: str = "u39", f_max: float = 7.0,
                         f_band: float = 5.0, match_tol: float = 0.10, local_width: float = 0.02, n_freq: int = 2500) -> pd.DataFrame:
    """Claim C08: at the first of ``orders``, the largest relative error below ``f_band`` at every sensor of the set.

    Columns: ``order, node, max_rel_error_to_5`` (from the hub load),
    ``max_rel_error_to_5_actuators`` (from the actuators) and
    ``matches_up_to_w`` (:func:`acsr_core.fidelity.matches_up_to` from the hub load).
    """
    f6 = fig6_responses(study, sensor_set, orders, f_max, n_freq, local_width)
    r0, iw = orders[0], f6.inputs.index("w")
    u_index = [f6.inputs.index(a) for a in study.pipeline(sensor_set).actuators]
    e = f6.relative_error(r0)
    in_band = e[f6.omega <= f_band]
    return pd.DataFrame({
        "order": r0,
        "node": [int(o[1:]) for o in f6.outputs],
        "max_rel_error_to_5": in_band[:, :, iw].max(axis=0),
        "max_rel_error_to_5_actuators": in_band[:, :, u_index].max(axis=(0, 2)),
        "matches_up_to_w": [fidelity.matches_up_to(e[:, i, iw], f6.omega, match_tol, f_max) for i in range(len(f6.outputs))],
    })


# --- Chapters 5 and 6: the controller and the sensor sets -----------------------------------------------------------

def order_search(study: Study, sensor_set="I", p: float = 1.0, c: float = 1.0) -> pd.DataFrame:
    """Every reduced order: the largest closed-loop real part on the full model and whether it is stable (Section III.B).

    ``p``, ``c``: Eq. 15's pole and leading coefficient (here and below: the paper's 1 and 1 by default).
    """
    search_ = study.set_study(sensor_set, p, c).search
    return pd.DataFrame({"order": [o.order for o in search_], "max_real_closed_loop": [o.max_real for o in search_],
                         "stable": [o.stable for o in search_]})


def levels(study: Study, sensor_set="I", order=None, p: float = 1.0, c: float = 1.0) -> pd.DataFrame:
    """Baseline and closed-loop 4/rev levels (g) at nodes 0..64 (Figs. 7, 9, 10); ``order`` defaults to the smallest stable one."""
    result = _result(study, sensor_set, order, p, c)
    controlled = vibration_levels(result.closed_loop, study.omega0, study.F_z, outputs=study.plant.output_labels)
    return pd.DataFrame({"node": np.arange(study.baseline.size), "baseline_g": study.baseline, "controlled_g": controlled})


def fig8_sensor(study: Study, sensor_set="I") -> int:
    """The node of Fig. 8 (the paper's node 23): the set's sensor with the highest baseline level."""
    return max(study.nodes(sensor_set), key=lambda n: study.levels[n])


def fig8_notch(study: Study, sensor_set="I", order=None, p: float = 1.0, c: float = 1.0, omegas=None) -> pd.DataFrame:
    """Claim C14: the band around 4/rev where the closed loop is below the uncontrolled response at Fig. 8's node.

    ``band_low``, ``band_high``: the first frequencies on either side of
    ``omega0`` where the closed loop is not lower (:func:`acsr_core.robustness.band_around`,
    ``edge="outside"``); ``order`` defaults to the smallest stable one.
    """
    plant, omega0 = study.plant, study.omega0
    result = _result(study, sensor_set, order, p, c)
    sensor = fig8_sensor(study, sensor_set)
    omegas = np.linspace(0.2, 8.0, 1600) if omegas is None else np.asarray(omegas, dtype=float)
    i_out = plant.output_labels.index(f"z{sensor}")
    open_loop = frequency_response(plant, omegas)[:, i_out, 0]
    closed = frequency_response(result.closed_loop, omegas)[:, i_out, 0]
    band = robustness.band_around(omegas, np.abs(closed) < np.abs(open_loop), omega0, edge="outside") or (np.nan, np.nan)
    return pd.DataFrame({"sensor": [sensor], "order": [result.order], "band_low": [band[0]], "band_high": [band[1]],
                         "open_at_w0": [abs(harmonic_response(plant, omega0)[i_out, 0])],
                         "closed_at_w0": [abs(harmonic_response(result.closed_loop, omega0)[i_out, 0])]})


def _result(study: Study, sensor_set, order, p: float = 1.0, c: float = 1.0):
    """The design at ``order`` (default: the smallest stable one) of the set's order search."""
    st = study.set_study(sensor_set, p, c)
    if order is None:
        if st.result is None:
            raise ValueError(f"no reduced order stabilises the full model with set {sensor_set}: no closed loop to evaluate")
        return st.result
    if not 1 <= order <= len(st.search):
        raise ValueError(f"order {order!r} is outside 1 .. {len(st.search)}")
    return st.search[order - 1]


def controller_poles(study: Study) -> pd.DataFrame:
    """The paper's "stable controller": each set's controller at its smallest stable order, its states and its own poles."""
    rows = []
    for k in _stabilised(study):
        st = study.set_study(k)
        poles = np.linalg.eigvals(np.asarray(st.result.design.K.A, dtype=float))
        rows.append({"set": k, "order": st.min_stable_order, "controller_states": poles.size,
                     "right_half_plane_poles": int(np.sum(poles.real > 0)), "max_real_pole": float(poles.real.max())})
    return pd.DataFrame(rows)


def eq14_consistency(study: Study) -> pd.DataFrame:
    """Why Eq. 14 is inconsistent: its least-squares residual at full order, with the design model's responses and with the rigid-body response added.

    Per set: the residual of Eq. 14 at ``r = 46`` as the paper poses it
    (flexible part only) and with the sensors' rigid-body response at
    ``omega0`` added (:func:`acsr_core.pipeline.rigid_offset`); then for each
    variant the smallest stable order, the vibration left at the sensors on
    the full plant at that order (``|y(j omega0)|`` closed over open loop)
    and the closed-loop fuselage peak.
    """
    rows = []
    for k in SETS:
        pipe = study.pipeline(k)
        n = pipe.balanced.nstates
        row = {"set": k}
        for label, rigid in (("paper", False), ("rigid", True)):
            # the paper's variant is the set's own study; the other needs its search only up to its smallest stable order
            st = study.set_study(k, rigid=rigid, stop_at_stable=rigid)
            full = st.search[n - 1] if len(st.search) == n else design_at_order(pipe, n, p=1.0, c=1.0, offset=rigid_offset(pipe))
            row[f"residual_r{n}_{label}"] = full.design.residual
            row[f"min_stable_order_{label}"] = st.min_stable_order
            if st.result is None:
                row[f"sensor_rejection_{label}"] = row[f"closed_loop_peak_g_{label}"] = np.nan
                continue
            iy = [study.plant.output_labels.index(y) for y in pipe.sensors]
            open_y = harmonic_response(study.plant, study.omega0)[iy, 0]
            closed_y = harmonic_response(st.result.closed_loop, study.omega0)[iy, 0]
            row[f"sensor_rejection_{label}"] = float(np.linalg.norm(closed_y) / np.linalg.norm(open_y))
            row[f"closed_loop_peak_g_{label}"] = float(st.controlled[1:].max())
        rows.append(row)
    return pd.DataFrame(rows)


def _ranks(levels_: dict) -> dict:
    """Vibration rank of each node (1 = highest), ties by node number (:func:`acsr_core.sensors.rank_nodes`)."""
    return {node: rank + 1 for rank, node in enumerate(sensors.rank_nodes(levels_))}


def efi_locations(study: Study) -> pd.DataFrame:
    """The Effective-Independence locations with their baseline level and vibration rank (1 = highest)."""
    kept, ranks = study.efi.kept, _ranks(study.levels)
    return pd.DataFrame({"node": list(kept), "baseline_g": [study.levels[n] for n in kept], "rank": [ranks[n] for n in kept]})


def frame_neighbours(frame, node: int) -> list[int]:
    """The nodes joined to ``node`` by an element, ascending."""
    return sorted({n for e in frame.elements for n in e.nodes if node in e.nodes} - {node})


def peak_node(study: Study) -> pd.DataFrame:
    """Claim C24: the baseline peak node, whether it is an Effective-Independence location, and its frame neighbours."""
    peak = max(study.levels, key=study.levels.get)
    neighbours = frame_neighbours(study.fe.frame, peak)
    kept = study.efi.kept
    return pd.DataFrame({"peak_node": [peak], "in_efi": [peak in kept], "neighbours": [" ".join(map(str, neighbours))],
                         "neighbours_in_efi": [sum(n in kept for n in neighbours)]})


def sensor_sets(study: Study) -> pd.DataFrame:
    """The three sets: the paper's rule, the nodes the study uses, the nodes the rule picks on our model, and the orders.

    ``nodes`` are the study's sets (the paper's own nodes by default,
    :attr:`~acsr_core.study.context.Study.sets`), ``rule_nodes`` those the
    paper's rule picks on our model, ``same`` whether the two coincide,
    ``shared`` how many nodes they share; ``min_stable_order`` and
    ``min_stable_order_rule_nodes`` are the smallest stabilising orders of each.
    """
    rules = paper_table("sensor_sets").set_index("set")
    return pd.DataFrame({
        "set": list(SETS), "rule": [rules.loc[k, "rule_in_paper"] for k in SETS],
        "nodes": [" ".join(map(str, study.nodes(k))) for k in SETS],
        "rule_nodes": [" ".join(map(str, study.rule_sets[k])) for k in SETS],
        "same": [tuple(study.nodes(k)) == tuple(study.rule_sets[k]) for k in SETS],
        "shared": [len(set(study.nodes(k)) & set(study.rule_sets[k])) for k in SETS],
        "min_stable_order": [study.set_study(k).min_stable_order for k in SETS],
        "min_stable_order_rule_nodes": [study.set_study(study.rule_sets[k], stop_at_stable=True).min_stable_order for k in SETS],
    })


def set_summary_row(k: str, st) -> dict:
    """One row of :func:`set_summary` from a :class:`acsr_core.pipeline.SetStudy` with a stabilising order."""
    c, b = st.controlled, st.baseline
    peak_c = 1 + int(np.argmax(c[1:]))
    return {
        "set": k, "order": st.min_stable_order, "baseline peak (g)": b[1:].max(), "closed-loop peak (g)": c[peak_c],
        "at node": peak_c, "RMS over nodes 1-64, closed / baseline": np.sqrt(np.mean(c[1:] ** 2) / np.mean(b[1:] ** 2)),
        "nodes that get worse": int(np.sum(c[1:] > b[1:])), "gearbox c.g. baseline (g)": b[0], "gearbox c.g. closed (g)": c[0],
        "tail node 64 baseline (g)": b[64], "tail node 64 closed (g)": c[64],
    }


def set_summary(study: Study) -> pd.DataFrame:
    """Per set with a stabilising order: order, peaks, RMS ratio, nodes that get worse, gearbox and tail levels."""
    return pd.DataFrame([set_summary_row(k, study.set_study(k)) for k in SETS if study.set_study(k).result is not None])


def table4_control_forces(study: Study, paper: bool = False) -> pd.DataFrame:
    """Table 4: magnitude (nondimensional) and phase (deg, relative to the hub load) of each mount force per set.

    With ``paper=True`` also the force x 1e3, in N, and the paper's values
    (its heading "(1.0E + 03)" read as "printed value = force x 1e3").
    """
    paper4 = paper_table("table4_control_forces")
    rows = []
    for k in SETS:
        st = study.set_study(k)
        if st.result is None:
            continue
        pm = paper4[paper4.quantity == "magnitude"].set_index("actuator_node")[PAPER_SET_COLUMNS[k]]
        pp = paper4[paper4.quantity == "phase_deg"].set_index("actuator_node")[PAPER_SET_COLUMNS[k]]
        for i, name in enumerate(st.pipeline.actuators):
            node = int(name[1:])
            row = {"set": k, "actuator_node": node, "magnitude": st.force_magnitude[i], "phase_deg": st.force_phase_deg[i]}
            if paper:
                row.update(magnitude_x1e3=st.force_magnitude[i] * 1e3, newton=units.to_physical(st.force_magnitude[i], "force"),
                           paper_x1e3=pm[node], paper_phase_deg=pp[node])
            rows.append(row)
    return pd.DataFrame(rows, columns=None if paper else ["set", "actuator_node", "magnitude", "phase_deg"])


def set_III_alternatives(study: Study, skips=(0, 3, 10, 15, 20, 30)) -> pd.DataFrame:
    """Set III's rule with other values of ``skip``: nodes, order, closed-loop peak, nodes that get worse."""
    rows = []
    for skip in sorted({study.skip_III, *skips}):
        nodes = sensors.set_III(study.levels, skip=skip)
        st = study.set_study(nodes, stop_at_stable=True)
        rows.append({
            "skip": skip, "nodes": ", ".join(map(str, nodes)),
            "mean baseline at sensors (g)": float(np.mean([study.levels[n] for n in nodes])),
            "smallest stable order": st.min_stable_order,
            "closed-loop peak (g)": float(st.controlled[1:].max()) if st.controlled is not None else np.nan,
            "nodes that get worse": int(np.sum(st.controlled[1:] > st.baseline[1:])) if st.controlled is not None else np.nan,
        })
    return pd.DataFrame(rows)


# --- Chapter 7: open-loop ACSR --------------------------------------------------------------------------------------

def _rms(x) -> float:
    """RMS over the fuselage nodes 1..64 of a level vector over nodes 0..64."""
    return float(np.sqrt(np.mean(x[1:] ** 2)))


def open_loop(study: Study, weights=None) -> pd.DataFrame:
    """Claim C23: fuselage RMS and gearbox level, baseline against open-loop ACSR and the closed loop, per set."""
    rows = []
    for k in SETS:
        st = study.set_study(k)
        if st.result is None:
            continue
        ol = harmonic_control(study.plant, study.nodes(k), study.omega0, study.F_z, weights=weights)
        b, c, o = st.baseline, st.controlled, ol.levels
        rows.append({"set": k, "fuselage_rms_baseline": _rms(b), "fuselage_rms_open": _rms(o), "fuselage_rms_closed": _rms(c),
                     "gearbox_baseline": b[0], "gearbox_open": o[0], "gearbox_closed": c[0],
                     "open_loop_sensor_residual": ol.residual})
    return pd.DataFrame(rows)


# --- Chapter 8: modal against balanced truncation -------------------------------------------------------------------

def modal_form(study: Study, sensor_set) -> modal.ModalForm:
    """The real modal form of a set's flexible model (:func:`acsr_core.modal.modal_form`), computed once."""
    pipe = study.pipeline(sensor_set)
    return study.memo(("modal_form", pipe.sensors), lambda: modal.modal_form(pipe.flexible))


def modal_truncation(study: Study, rule: str = "peak", band: float = 5.0, orders=range(2, 47, 2), n_grid: int = 401) -> pd.DataFrame:
    """Per set and even order: H-infinity and band errors of balanced and modal truncation, and closed-loop stability of each."""
    rows = []
    for k in SETS:
        st, pipe, form = study.set_study(k), study.pipeline(k), modal_form(study, k)
        top = 1.25 * float(np.abs(np.linalg.eigvals(pipe.flexible.A)).max())
        for r in orders:
            balanced = reduced_model(pipe, r)
            modal_r = reduced_model(pipe, r, "modal", rule, form)
            ob, om = st.search[r - 1], design_at_order(pipe, r, "modal", rule, form)
            rows.append({
                "set": k, "order": r, "hsv_next": pipe.hsv[r] if r < pipe.hsv.size else 0.0,
                "hinf_balanced": modal.band_error(pipe.flexible, balanced, top, n_grid=n_grid)[0],
                "hinf_modal": modal.band_error(pipe.flexible, modal_r, top, n_grid=n_grid)[0],
                "band_balanced": modal.band_error(pipe.flexible, balanced, band, n_grid=n_grid)[0],
                "band_modal": modal.band_error(pipe.flexible, modal_r, band, n_grid=n_grid)[0],
                "max_real_balanced": ob.max_real, "stable_balanced": ob.stable,
                "max_real_modal": om.max_real, "stable_modal": om.stable,
            })
    return pd.DataFrame(rows)


def smallest_stable(orders, stable):
    """The smallest order marked stable (None if none)."""
    picked = [o for o, s in zip(orders, stable) if s]
    return min(picked) if picked else None


def stable_from(orders, stable):
    """The smallest order from which every larger order tried is stable (None if the largest is not)."""
    out = None
    for o, s in sorted(zip(orders, stable), reverse=True):
        if not s:
            break
        out = o
    return out


def modal_truncation_orders(study: Study, errors: pd.DataFrame | None = None, **options) -> pd.DataFrame:
    """Per set: the smallest stable order and the order from which all are stable, balanced against modal truncation.

    ``errors``: :func:`modal_truncation` if already computed (else it is, with ``options``).
    """
    errors = modal_truncation(study, **options) if errors is None else errors
    rows = []
    for k in SETS:
        g = errors[errors.set == k]
        rows.append({"set": k, "balanced_min": study.set_study(k).min_stable_order,
                     "balanced_min_even": smallest_stable(g.order, g.stable_balanced),
                     "balanced_stable_from": stable_from(g.order, g.stable_balanced),
                     "modal_min": smallest_stable(g.order, g.stable_modal), "modal_stable_from": stable_from(g.order, g.stable_modal)})
    return pd.DataFrame(rows)


# --- Chapter 9: robustness ------------------------------------------------------------------------------------------

def speed_grid(omega0: float, speed_range=(0.9, 1.1), n_speed: int = 241) -> np.ndarray:
    """Excitation frequencies over the rotor-speed range, ``omega0`` included."""
    omegas = omega0 * np.linspace(*speed_range, n_speed)
    if not np.any(np.isclose(omegas, omega0)):
        omegas = np.sort(np.r_[omegas, omega0])
    return omegas


def _stabilised(study: Study) -> list[str]:
    """The sets with a stabilising order."""
    return [k for k in SETS if study.set_study(k).result is not None]


def robustness_speed(study: Study, speed_range=(0.9, 1.1), n_speed: int = 241) -> pd.DataFrame:
    """The worst fuselage node (g) over the rotor-speed range, without control and with each set's controller (sets that have one)."""
    omegas = speed_grid(study.omega0, speed_range, n_speed)
    base_peak, _ = robustness.fuselage_peak(study.plant, omegas, study.F_z)
    ctrl = {f"controlled_peak_g_set_{k}": robustness.fuselage_peak(study.set_study(k).result.closed_loop, omegas, study.F_z)[0]
            for k in _stabilised(study)}
    return pd.DataFrame({"omega": omegas, "speed_ratio": omegas / study.omega0, "baseline_peak_g": base_peak, **ctrl})


def robustness_speed_summary(study: Study, sweep: pd.DataFrame | None = None, **options) -> pd.DataFrame:
    """Per set: the band around 4/rev where control helps, the fraction of the sweep it helps, and the worst ratio.

    ``sweep``: :func:`robustness_speed` if already computed (else it is, with ``options``).
    """
    sweep = robustness_speed(study, **options) if sweep is None else sweep
    omegas, base_peak = sweep.omega.to_numpy(), sweep.baseline_peak_g.to_numpy()
    rows = []
    for k in _stabilised(study):
        v = sweep[f"controlled_peak_g_set_{k}"].to_numpy()
        band = robustness.band_around(omegas, v < base_peak, study.omega0)
        rows.append({
            "set": k, "order": study.set_study(k).min_stable_order,
            "band_low": band[0] if band else np.nan, "band_high": band[1] if band else np.nan,
            "fraction_of_sweep_better": float(np.mean(v < base_peak)),
            "worst_ratio_controlled_over_baseline": float(np.max(v / base_peak)),
            "at_omega": float(omegas[np.argmax(v / base_peak)]),
            "baseline_peak_max_g": float(base_peak.max()), "controlled_peak_max_g": float(v.max()),
        })
    return pd.DataFrame(rows)


def disk_margin(study: Study, sensor_set="I", result=None, on=None, stop_at_stable: bool = False,
                curve: bool = False) -> robustness.DiskMargin:
    """The input disk margin of a set's controller (default: at its smallest stable order) on its flexible part, or on ``on``.

    The default loop's margin is computed once per study and build (:meth:`~acsr_core.study.context.Study.shared`):
    chapters 9, 11 and 12 all ask for it. ``stop_at_stable``: that loop taken from the search that stops there
    (:meth:`~acsr_core.study.context.Study.set_study`; the same loop, so the same margin). ``curve``: the margin at
    every frequency of the grid, for a plot; else only where the worst can be (the same margin,
    :func:`acsr_core.robustness.input_disk_margin`).
    """
    if result is None and on is None and not curve:
        nodes = study.nodes(sensor_set)
        return study.shared(f"disk_margin_{'-'.join(map(str, nodes))}",
                            lambda: _disk_margin(study, nodes, study.set_study(nodes, stop_at_stable=stop_at_stable).result, None))
    return _disk_margin(study, sensor_set, result, on, curve)


def _disk_margin(study: Study, sensor_set, result, on, curve: bool = False) -> robustness.DiskMargin:
    pipe = study.pipeline(sensor_set)
    result = study.set_study(sensor_set).result if result is None else result
    flex = pipe.decoupled.flexible
    grid = robustness.resonance_grid([result.closed_loop, flex], 20.0, n_uniform=150, n_per_pole=5)
    return robustness.input_disk_margin(flex if on is None else on, result.design.K, pipe.sensors, pipe.actuators, grid,
                                        curve=curve)


def _controller_digest(K, sensors) -> str:
    """A digest of a controller's matrices (shapes and bits) and of its sensors."""
    h = hashlib.sha256(" ".join(sensors).encode())
    for M in (K.A, K.B, K.C, K.D):
        M = np.ascontiguousarray(M, dtype=float)
        h.update(repr(M.shape).encode() + M.tobytes())
    return h.hexdigest()[:16]


def _monte_carlo(study: Study, controllers: dict, n_samples: int, seed: int, frequency_spread: float,
                 damping_range) -> robustness.MonteCarlo:
    """:func:`acsr_core.robustness.monte_carlo_stability` of ``controllers`` (``{name: (K, sensors)}``), each column shared.

    A controller's column depends on that controller alone (every controller meets the same seeded
    plants), so it is stored (``Study.shared``) under a digest of the controller's matrices and
    sensors: chapters 9 and 11 both close the paper's three designs (found by searches of their own,
    the same bits), and the second reads what the first computed. The missing columns are computed together.
    """
    draws = f"{n_samples}_{seed}_{frequency_spread!r}_{damping_range[0]!r}-{damping_range[1]!r}"
    names = {k: f"monte_carlo_{_controller_digest(K, sensors)}_{draws}" for k, (K, sensors) in controllers.items()}
    missing = {k: c for k, c in controllers.items() if not study.stored(names[k])}
    fresh = {}
    if missing:
        mc = robustness.monte_carlo_stability(study.model, missing, n_samples, seed, frequency_spread, damping_range)
        fresh = dict(zip(mc.names, mc.max_real.T))
    columns = [study.shared(names[k], lambda k=k: fresh[k]) for k in controllers]
    fs, ds = robustness.sample_perturbations(n_samples, study.model.fuselage.omega.size, seed, frequency_spread, damping_range)
    return robustness.MonteCarlo(tuple(controllers), np.column_stack(columns), fs, ds)


def monte_carlo(study: Study, n_samples: int = 200, seed: int = 2002, frequency_spread: float = 0.02,
                damping_range=(0.5, 2.0)) -> robustness.MonteCarlo:
    """Every set's controller closed on the same seeded perturbed plants (:func:`acsr_core.robustness.monte_carlo_stability`).

    Each set's column is stored under a digest of its controller and read back by every chapter that
    closes the same design on the same plants (chapters 9, 11 and 12).
    """
    controllers = {k: (study.set_study(k).result.design.K, study.pipeline(k).sensors) for k in SETS}
    return _monte_carlo(study, controllers, n_samples, seed, frequency_spread, damping_range)


def monte_carlo_table(study: Study, n_samples: int = 200, seed: int = 2002, frequency_spread: float = 0.02,
                      damping_range=(0.5, 2.0)) -> pd.DataFrame:
    """Per set: the stable fraction of :func:`monte_carlo` with its 95 % Wilson interval."""
    mc = monte_carlo(study, n_samples, seed, frequency_spread, damping_range)
    rows = []
    for j, k in enumerate(mc.names):
        n_ok = int(mc.stable[:, j].sum())
        lo, hi = robustness.wilson_interval(n_ok, n_samples)
        rows.append({"set": k, "order": study.set_study(k).min_stable_order, "stable": n_ok, "samples": n_samples,
                     "fraction_stable": n_ok / n_samples, "ci95_low": lo, "ci95_high": hi,
                     "median_max_real": float(np.median(mc.max_real[:, j]))})
    return pd.DataFrame(rows)


def robustness_monte_carlo(study: Study, n_samples: int = 200, seed: int = 2002, frequency_spread: float = 0.02,
                           damping_range=(0.5, 2.0), spreads=(1e-4, 3e-4, 1e-3, 3e-3, 1e-2), n_threshold: int = 20) -> pd.DataFrame:
    """Fraction of stable loops per set: the seeded Monte Carlo (with Wilson intervals) and frequency scatter alone."""
    mc_table = monte_carlo_table(study, n_samples, seed, frequency_spread, damping_range)
    controllers = {k: (study.set_study(k).result.design.K, study.pipeline(k).sensors) for k in SETS}
    threshold = []
    for spread in spreads:
        t = robustness.monte_carlo_stability(study.model, controllers, n_threshold, seed + 1, spread, (1.0, 1.0))
        for k, frac in t.fraction_stable().items():
            threshold.append({"frequency_spread": spread, "set": k, "fraction_stable": frac, "samples": n_threshold})
    threshold = pd.DataFrame(threshold)
    return pd.concat([mc_table.assign(frequency_spread=frequency_spread, damping_low=damping_range[0], damping_high=damping_range[1]),
                      threshold.assign(damping_low=1.0, damping_high=1.0)], ignore_index=True)


def robustness_margins(study: Study, n_samples: int = 200, seed: int = 2002, frequency_spread: float = 0.02,
                       damping_range=(0.5, 2.0)) -> pd.DataFrame:
    """Per set: the input disk margin (gain and phase) and the Monte-Carlo fraction of stable loops."""
    mc = monte_carlo_table(study, n_samples, seed, frequency_spread, damping_range)
    rows = []
    for k in SETS:
        st, dm = study.set_study(k), disk_margin(study, k)
        rows.append({"set": k, "order": st.min_stable_order, "disk_margin": dm.alpha, "gain_margin_db": dm.gain_margin_db,
                     "phase_margin_deg": dm.phase_margin_deg, "at_omega": dm.omega, "closed_loop_max_real": st.result.max_real,
                     "open_loop_max_real": float(np.linalg.eigvals(study.pipeline(k).flexible.A).real.max())})
    return pd.DataFrame(rows).merge(mc[["set", "fraction_stable", "ci95_low", "ci95_high"]], on="set")


# --- Chapter 10: the time domain ------------------------------------------------------------------------------------

class SwitchOn:
    """One set's closed loop switched on in the time domain: the run and its 4/rev envelopes (chapter 10)."""

    def __init__(self, study: Study, sensor_set, t_on_revs: float, t_end_revs: float, steps_per_period: int):
        st = self.set_study = study.set_study(sensor_set)
        rev = 2 * np.pi
        self.dt = 2 * np.pi / (study.omega0 * steps_per_period)
        self.peak = 1 + int(np.argmax(st.baseline[1:]))
        self.sensor = max((n for n in st.nodes if n != self.peak), key=lambda n: study.levels[n])
        names = ["z0", f"z{self.peak}", f"z{self.sensor}"]
        self.run = simulation.switched_simulation(study.plant, st.result.design.K, st.pipeline.sensors, st.pipeline.actuators,
                                                  study.omega0, study.F_z, t_on_revs * rev, t_end_revs * rev, self.dt, names)
        self.envelope = simulation.harmonic_envelope(self.run.t, self.run.acceleration, study.omega0) * units.acceleration_in_g(1.0)


def switch_on(study: Study, sensor_set="I", t_on_revs: float = 50, t_end_revs: float = 400, steps_per_period: int = 32) -> SwitchOn:
    """:class:`SwitchOn` for a set (computed once per study and arguments)."""
    key = ("switch_on", study.nodes(sensor_set), t_on_revs, t_end_revs, steps_per_period)
    return study.memo(key, lambda: SwitchOn(study, sensor_set, t_on_revs, t_end_revs, steps_per_period))


def time_domain(study: Study, t_on_revs: float = 50, t_end_revs: float = 400, steps_per_period: int = 32, fraction: float = 0.9,
                settled_within: float = 0.8) -> pd.DataFrame:
    """Per set, at the gearbox, the peak node and a sensor: steady levels and the time to 90 % of the steady reduction."""
    rev, rows = 2 * np.pi, []
    for k in SETS:
        s = switch_on(study, k, t_on_revs, t_end_revs, steps_per_period)
        st, res, env = s.set_study, s.run, s.envelope
        idx = [study.plant.output_labels.index(n) for n in res.outputs]
        for j, (where, node) in enumerate((("gearbox c.g.", 0), ("peak node", s.peak), ("sensor", s.sensor))):
            before, after = st.baseline[idx[j]], st.controlled[idx[j]]
            settle = simulation.settling_time(res.t, env[:, j], res.t_on, after, before, fraction)
            if settle > settled_within * (res.t[-1] - res.t_on):
                settle = np.inf  # inside the band only at the very end of the run: not shown to stay there
            rows.append({"set": k, "order": st.min_stable_order, "where": where, "node": node,
                         "steady_baseline_g": before, "steady_controlled_g": after,
                         "end_envelope_over_steady": env[-1, j] / after,
                         "time_to_90pct_revs": settle / rev, "time_to_90pct_s": units.to_physical(settle, "time")})
        rows[-1]["static_force_over_4rev_force"] = float(np.abs(res.forces[-steps_per_period:].mean(axis=0)).max() / st.force_magnitude.max())
    return pd.DataFrame(rows)


# --- Chapter 11: the best five sensors ------------------------------------------------------------------------------

def steady_context(study: Study) -> search.SteadyContext:
    """The exchange search's full-order steady-state context (:func:`acsr_core.search.steady_context`), computed once."""
    return study.memo("steady_context", lambda: search.steady_context(study.plant, study.decoupled.flexible, study.omega0,
                                                                      study.F_z, ACTUATORS))


def sensor_rows(study: Study, nodes) -> list[int]:
    """Rows of ``nodes`` among the plant's outputs."""
    return [study.plant.output_labels.index(f"z{n}") for n in nodes]


def exchange_search(study: Study, n_sensors: int = 5, budget: int = 150_000, n_random: int = 100, seed: int = 11,
                    measure: str = "peak", progress=None) -> search.SearchResult:
    """The exchange search for the best ``n_sensors`` started from the paper's three sets and ``n_random`` random sets."""
    key = ("exchange_search", n_sensors, budget, n_random, seed, measure)
    starts = [[f"z{n}" for n in study.nodes(k)] for k in SETS]
    return study.memo(key, lambda: search.exchange_search(steady_context(study), n_sensors, budget, n_random, seed, starts=starts,
                                                          measure=measure, progress=progress))


def best_sensors(study: Study, result: search.SearchResult | None = None, n_finalists: int = 8, **options) -> pd.DataFrame:
    """The search's best sets and the paper's three, each through the paper's design and order search (up to its smallest stable order).

    ``result``: :func:`exchange_search` if already run (else it is, with ``options``).
    """
    result = exchange_search(study, **options) if result is None else result
    ctx, baseline = steady_context(study), study.baseline

    def row(label, nodes, st):
        full = search.steady_levels(ctx, sensor_rows(study, nodes))
        at_min = st.controlled
        return {
            "set": label, "nodes": " ".join(map(str, nodes)), "efi_nodes_in_set": sum(n in study.efi.kept for n in nodes),
            "full_order_peak_g": float(full[1:].max()), "full_order_rms_g": float(np.sqrt(np.mean(full[1:] ** 2))),
            "min_stable_order": st.min_stable_order,
            "peak_at_min_order_g": float(at_min[1:].max()) if at_min is not None else np.nan,
            "rms_at_min_order_g": float(np.sqrt(np.mean(at_min[1:] ** 2))) if at_min is not None else np.nan,
            "gearbox_at_min_order_g": float(at_min[0]) if at_min is not None else np.nan,
        }

    finalists = [tuple(int(n[1:]) for n in names) for _, names in result.local_optima[:n_finalists]]
    table = pd.DataFrame([row(f"search #{i + 1}", nodes, study.set_study(nodes, stop_at_stable=True)) for i, nodes in enumerate(finalists)]
                         + [row(f"paper rule {k}", study.nodes(k), study.set_study(k, stop_at_stable=True)) for k in SETS])
    table.insert(2, "baseline_peak_g", float(baseline[1:].max()))
    return table


# --- Chapter 14: which controller to fly ----------------------------------------------------------------------------

def controller_comparison_result(study: Study, seed: int = 2002, n_samples: int = 200, frequency_spread: float = 0.02,
                                 damping_range=(0.5, 2.0), speed_range=(0.9, 1.1), n_speed: int = 201, n_track: int = 9,
                                 accelerometer_methods=("paper", "hhc"), accelerometer_sets=("I",), processes: int = 1):
    """Every controller of :mod:`acsr_core.controllers` on every set, on chapter 9's perturbed plants (computed once)."""
    key = ("controller_comparison", seed, n_samples, frequency_spread, tuple(damping_range), tuple(speed_range), n_speed, n_track,
           tuple(accelerometer_methods), tuple(accelerometer_sets))
    return study.memo(key, lambda: comparison.compare(
        study.model, study.sets, study.omega0, study.F_z, seed=seed, n_samples=n_samples, frequency_spread=frequency_spread,
        damping_range=damping_range, speed_ratios=np.linspace(*speed_range, n_speed), tracking_ratios=np.linspace(*speed_range, n_track),
        accelerometer_methods=accelerometer_methods, accelerometer_sets=accelerometer_sets, processes=processes))


def controller_comparison(study: Study, **options) -> pd.DataFrame:
    """The metrics of every method and set (:func:`acsr_core.comparison.table`), the wall-clock design times left out."""
    return comparison.table(controller_comparison_result(study, **options)).drop(columns="design_seconds")


def controller_comparison_timing(study: Study, **options) -> pd.DataFrame:
    """The design time of every method and set, in seconds (a measurement: it differs from build to build)."""
    return comparison.table(controller_comparison_result(study, **options))[["set", "method", "sensors", "design_seconds"]]


def export_comparison_controllers(study: Study, folder=None, **options) -> list:
    """Every controller of the comparison as ``results/models/controller_<method>[_<sensors>]_set_<k>.npz`` and ``.mat``."""
    result, paths = controller_comparison_result(study, **options), []
    for (label, method, kind), c in result.controllers.items():
        name = f"controller_{method}_set_{label}" if kind == "displacement" else f"controller_{method}_{kind}_set_{label}"
        paths += io.export_model(c.K, name, folder, order=c.K.nstates, sensors=np.array(result.problems[label, kind].sensors))
    return paths


# --- Chapter 15: reduction for control ---------------------------------------------------------------------------

def reduction_for_control(study: Study, band=(3.5, 4.5), bandwidth: float = 1.0, workers: int = 1) -> pd.DataFrame:
    """Every reduction at every order for every sensor set (:func:`acsr_core.reduction_for_control.study`), computed once."""
    key = ("reduction_for_control", tuple(band), float(bandwidth))
    return study.memo(key, lambda: rfc.study(study.plant, study.sets, study.omega0, study.F_z, band=band, bandwidth=bandwidth,
                                             n_rigid=study.n_rigid, workers=workers))


def reduction_for_control_summary(study: Study, **options) -> pd.DataFrame:
    """Per set and method: the smallest stable order, the order from which all are stable, and the controller orders."""
    return rfc.summarize(reduction_for_control(study, **options))


# --- Chapter 12: model sensitivity --------------------------------------------------------------------------------

def model_sensitivity_results(studies: dict) -> pd.DataFrame:
    """Per model (``{name: Study}``) and set: nodes, order, peaks, RMS ratio, nodes that get worse, gearbox levels."""
    rows = []
    for name, study in studies.items():
        for k in SETS:
            st = study.set_study(k)
            s = set_summary_row(k, st) if st.result is not None else {}
            rows.append({
                "model": name, "set": k, "nodes": " ".join(map(str, study.nodes(k))), "min_stable_order": st.min_stable_order,
                "baseline_peak_g": float(st.baseline[1:].max()),
                "closed_loop_peak_g": float(s["closed-loop peak (g)"]) if s else np.nan,
                "rms_ratio": float(s["RMS over nodes 1-64, closed / baseline"]) if s else np.nan,
                "nodes_worse": int(s["nodes that get worse"]) if s else np.nan,
                "gearbox_baseline_g": float(st.baseline[0]),
                "gearbox_closed_g": float(s["gearbox c.g. closed (g)"]) if s else np.nan,
            })
    return pd.DataFrame(rows)


def model_sensitivity_claims(studies: dict, work) -> pd.DataFrame:
    """Every claim judged by the ledger's rules on each model (``{name: Study}``), the study rerun into the folder ``work/<name>``."""
    from pathlib import Path

    from .ledger import rerun

    verdicts = {name: rerun(study, io.results_dir(Path(work) / name.replace(" ", "_"))) for name, study in studies.items()}
    first = next(iter(verdicts.values()))
    claims = first[["id", "claim", "paper_value"]].copy()
    for name, v in verdicts.items():
        claims[f"{name}: value"] = v.value.to_numpy()
        claims[f"{name}: status"] = v.status.to_numpy()
    names = list(studies)
    claims["survives"] = (claims[[f"{n}: status" for n in names]].nunique(axis=1) == 1).to_numpy()
    return claims


#: The study's conclusions that chapter 12 checks on each model, each a test of its :func:`model_sensitivity_results` rows.
CONCLUSIONS = {
    "a reduced order well below 46 stabilises set I":
        lambda s: s.loc["I", "min_stable_order"] is not None and s.loc["I", "min_stable_order"] < 46,
    "set III needs the largest order":
        lambda s: s.loc["III", "min_stable_order"] > max(s.loc["I", "min_stable_order"], s.loc["II", "min_stable_order"]),
    "sets I and II lower the fuselage RMS": lambda s: s.loc["I", "rms_ratio"] < 1 and s.loc["II", "rms_ratio"] < 1,
    "set III does worst (largest RMS ratio)":
        lambda s: s.loc["III", "rms_ratio"] > max(s.loc["I", "rms_ratio"], s.loc["II", "rms_ratio"]),
    "the closed loop lowers the gearbox (sets I and II)":
        lambda s: all(s.loc[k, "gearbox_closed_g"] < s.loc[k, "gearbox_baseline_g"] for k in ("I", "II")),
}


def model_sensitivity_conclusions(results: pd.DataFrame) -> pd.DataFrame:
    """Whether each of :data:`CONCLUSIONS` holds on each model of a :func:`model_sensitivity_results` table."""
    models = list(dict.fromkeys(results.model))
    return pd.DataFrame({"conclusion": list(CONCLUSIONS),
                         **{name: ["holds" if bool(test(results[results.model == name].set_index("set"))) else "fails"
                                   for test in CONCLUSIONS.values()] for name in models}})


# --- The registry ---------------------------------------------------------------------------------------------------

#: Table name -> the function that computes it. Per-set tables take ``sensor_set`` and are written as ``<name>_set_<k>``.
TABLES = {
    "table1_data": table1_data,
    "table1_mass_properties": table1_mass_properties,
    "fe_modes": fe_modes,
    "baseline_levels": baseline_levels,
    "model_fit": model_fit,
    "numbering_hypothesis": numbering_hypothesis,
    "modal_feasibility": modal_feasibility,
    "table2_eigenvalues": table2_eigenvalues,
    "table3_hsv": table3_hsv,
    "reduction_band_error": reduction_band_error,
    "order_search": order_search,
    "levels": levels,
    "fig8_notch": fig8_notch,
    "efi_locations": efi_locations,
    "peak_node": peak_node,
    "sensor_sets": sensor_sets,
    "set_summary": set_summary,
    "table4_control_forces": table4_control_forces,
    "set_III_alternatives": set_III_alternatives,
    "controller_poles": controller_poles,
    "eq14_consistency": eq14_consistency,
    "open_loop": open_loop,
    "modal_truncation": modal_truncation,
    "modal_truncation_orders": modal_truncation_orders,
    "robustness_speed": robustness_speed,
    "robustness_speed_summary": robustness_speed_summary,
    "robustness_monte_carlo": robustness_monte_carlo,
    "robustness_margins": robustness_margins,
    "time_domain": time_domain,
    "best_sensors": best_sensors,
    "controller_comparison": controller_comparison,
    "controller_comparison_timing": controller_comparison_timing,
    "reduction_for_control": reduction_for_control,
    "reduction_for_control_summary": reduction_for_control_summary,
    "model_sensitivity_results": model_sensitivity_results,
    "model_sensitivity_claims": model_sensitivity_claims,
    "model_sensitivity_conclusions": model_sensitivity_conclusions,
}

_PER_SET = {"table3_hsv", "order_search", "levels"}


def file_name(name: str, sensor_set=None) -> str:
    """The results file of a table: ``<name>`` or, for a per-set table, ``<name>_set_<k>``."""
    if name not in TABLES and name not in MODELS:
        raise ValueError(f"unknown results table {name!r}; known: {', '.join(sorted(TABLES) + sorted(MODELS))}")
    if name in _PER_SET or name == "controller":
        if sensor_set not in SETS:
            raise ValueError(f"table {name!r} is per sensor set: give sensor_set as one of {', '.join(SETS)}")
        return f"{name}_set_{sensor_set}"
    return name


def publish(name: str, study, folder=None, **options) -> pd.DataFrame:
    """Compute table ``name`` on ``study`` (:data:`TABLES`), write it under ``results/`` (or ``folder``) and return it.

    ``study`` is what the table function takes first: a :class:`~acsr_core.study.context.Study`, or
    for the model-sensitivity tables ``{name: Study}`` or a results table.
    """
    if name not in TABLES:
        raise ValueError(f"unknown results table {name!r}; known: {', '.join(sorted(TABLES))}")
    frame = TABLES[name](study, **options)
    io.write_table(frame, file_name(name, options.get("sensor_set")), folder)
    return frame


def _full_plant(study: Study):
    return study.plant, {}


def _controller(study: Study, sensor_set="I", order=None, p: float = 1.0, c: float = 1.0):
    result = _result(study, sensor_set, order, p, c)
    return result.design.K, {"order": result.order, "sensors": np.array(study.nodes(sensor_set))}


#: Exported model name -> the function giving the system and its extra arrays.
MODELS = {"full_plant": _full_plant, "controller": _controller}


def publish_model(name: str, study: Study, folder=None, **options):
    """Export the plant (``"full_plant"``) or a set's controller (``"controller"``, options as :func:`levels`) as ``.npz`` and ``.mat``."""
    if name not in MODELS:
        raise ValueError(f"unknown model {name!r}; known: {', '.join(MODELS)}")
    sys, extra = MODELS[name](study, **options)
    io.export_model(sys, file_name(name, options.get("sensor_set")), folder, **extra)
    return sys


#: What the ledger reads (:mod:`acsr_core.study.ledger`): ``(kind, name, options)``, kind "table" or "model".
LEDGER_INPUTS = (
    ("model", "full_plant", {}),
    ("table", "fe_modes", {}),
    ("table", "baseline_levels", {}),
    ("table", "table2_eigenvalues", {}),
    ("table", "table3_hsv", {"sensor_set": "I"}),
    ("table", "reduction_band_error", {}),
    *(("table", "order_search", {"sensor_set": k}) for k in SETS),
    *(("table", "levels", {"sensor_set": k}) for k in SETS),
    ("table", "fig8_notch", {}),
    ("table", "peak_node", {}),
    ("table", "set_summary", {}),
    ("table", "table4_control_forces", {}),
    ("table", "open_loop", {}),
    ("table", "robustness_speed_summary", {}),
    ("table", "robustness_margins", {}),
)


# --- Chapter 1: the modal model, for other tools -------------------------------------------------------------------

def modal_model(study: Study) -> pd.DataFrame:
    """The fuselage's elastic modes as the coupled model uses them: one row per mode, node and DOF (``models/modal_model.csv``).

    Columns ``mode, frequency`` (updated, per rev), ``frequency_fe`` (the FE
    frame's), ``damping`` (modal damping ratio ``beta_F``), ``node``, ``dof``
    (``x y z rx ry rz``) and ``shape``: the mass-normalised mode shape
    (:attr:`acsr_core.structure.FEModel.Phi`, nondimensional: translations in units of R).
    """
    arrays = _modal_arrays(study)
    n_dof, n_modes = arrays["Phi"].shape
    return pd.DataFrame({
        "mode": np.repeat(np.arange(1, n_modes + 1), n_dof), "frequency": np.repeat(arrays["frequency"], n_dof),
        "frequency_fe": np.repeat(arrays["frequency_fe"], n_dof), "damping": np.repeat(arrays["damping"], n_dof),
        "node": np.tile(arrays["node"], n_modes), "dof": np.tile(arrays["dof"], n_modes), "shape": arrays["Phi"].T.ravel(),
    })


def _modal_arrays(study: Study) -> dict:
    fe, omega = study.fe, study.update.fuselage.omega
    n = omega.size
    components = ("x", "y", "z", "rx", "ry", "rz")
    return {"frequency": omega, "frequency_fe": fe.omega[:n], "damping": np.full(n, study.table.beta_F), "Phi": fe.Phi[:, :n],
            "node": np.repeat(fe.frame.node_ids, len(components)), "dof": np.tile(components, len(fe.frame.node_ids)),
            "node_ids": fe.frame.node_ids, "coordinates_m": fe.frame.coordinates}


def _modal_state_space(study: Study):
    """The modal model in first-order form: states ``[eta; eta']``, a force at every DOF in, the displacement of every DOF out."""
    import control

    a = _modal_arrays(study)
    n, phi = a["frequency"].size, a["Phi"]
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.diag(a["frequency"] ** 2), -np.diag(2 * a["damping"] * a["frequency"])]])
    B = np.vstack([np.zeros_like(phi.T), phi.T])
    C = np.hstack([phi, np.zeros_like(phi)])
    names = [f"{node}{dof}" for node, dof in zip(a["node"], a["dof"])]
    sys = control.StateSpace(A, B, C, np.zeros((C.shape[0], B.shape[1])), inputs=[f"f{s}" for s in names],
                             outputs=[f"q{s}" for s in names], name="modal_model")
    return sys, {key: a[key] for key in ("frequency", "frequency_fe", "damping", "Phi", "node", "dof", "node_ids", "coordinates_m")}


def publish_modal_model(study: Study, folder=None) -> pd.DataFrame:
    """Write the modal model: ``models/modal_model.csv`` (:func:`modal_model`) and, as :func:`publish_model` does, ``.npz``/``.mat``.

    The ``.npz``/``.mat`` hold ``frequency, frequency_fe, damping, Phi`` (DOF x
    mode), ``node``, ``dof``, the frame's ``node_ids`` and ``coordinates_m``, and
    the modal state-space ``A, B, C, D`` (a force at every DOF in, the
    displacement of every DOF out, both nondimensional).
    """
    publish_model("modal_model", study, folder)
    frame = modal_model(study)
    io.write_table(frame, "models/modal_model", folder)
    return frame


MODELS["modal_model"] = _modal_state_space


# --- Chapter 11: the sets ranked with their robustness --------------------------------------------------------------

def best_sensors_robustness(study: Study, table: pd.DataFrame | None = None, n_samples: int = 200, seed: int = 2002,
                            frequency_spread: float = 0.02, damping_range=(0.5, 2.0), **options) -> pd.DataFrame:
    """:func:`best_sensors` with each set's robustness and two rankings: nominal, and one that counts the loops that fail.

    Per set, at its smallest stable order: the input disk margin (:func:`disk_margin`)
    and the fraction of chapter 9's seeded perturbed plants the loop keeps stable. ``expected_peak_g``
    weighs the nominal worst node by that fraction and the uncontrolled worst node by the rest
    (a loop that goes unstable is switched off). ``rank_nominal`` ranks by the nominal
    worst node at the smallest stable order, ``rank_robust`` by ``expected_peak_g``.
    ``table``: :func:`best_sensors` if already computed (else it is, with ``options``).
    """
    table = best_sensors(study, **options) if table is None else table
    nodes = {row.set: tuple(int(n) for n in row.nodes.split()) for row in table.itertuples()}
    results = {k: study.set_study(n, stop_at_stable=True).result for k, n in nodes.items()}
    stable = {k: n for k, n in nodes.items() if results[k] is not None}
    controllers = {k: (results[k].design.K, study.pipeline(n).sensors) for k, n in stable.items()}
    mc = _monte_carlo(study, controllers, n_samples, seed, frequency_spread, damping_range)
    survival = mc.fraction_stable()
    out = table.copy()
    out["disk_margin"] = [disk_margin(study, nodes[k], stop_at_stable=True).alpha if k in stable else np.nan for k in out.set]
    out["fraction_stable"] = [survival.get(k, np.nan) for k in out.set]
    out["expected_peak_g"] = out.fraction_stable * out.peak_at_min_order_g + (1 - out.fraction_stable) * out.baseline_peak_g
    out["rank_nominal"] = out.peak_at_min_order_g.rank(method="min").astype("Int64")
    out["rank_robust"] = out.expected_peak_g.rank(method="min").astype("Int64")
    return out


TABLES["best_sensors_robustness"] = best_sensors_robustness


# --- The book: what holds, and the files a chapter wrote ------------------------------------------------------------

_NUMBER = r"(?<![\w.])[-+]?\d+(?:\.\d+)?(?:e[-+]?\d+)?"


def _judged(text: str, anywhere: bool) -> float:
    """The number a ledger value states: after ``->`` for a level that rises or falls, else the first one."""
    import re

    text = str(text).split("->")[-1]
    match = re.search(_NUMBER, text) if anywhere else re.match(_NUMBER, text.strip())
    return float(match.group()) if match else np.nan


def claim_numbers(claims: pd.DataFrame) -> pd.DataFrame:
    """Each claim of ``results/claims.csv`` with the paper's number and ours, where the claim is a number.

    A claim is a number when the paper's value begins with one; ours is the first
    number of our value (for both, the one after ``->`` for a level that rises or falls).
    Columns ``id, claim, status, paper, ours, ratio`` (NaN for statements) and ``calibration``.
    """
    paper = [_judged(v, anywhere=False) for v in claims.paper_value]
    ours = [_judged(v, anywhere=True) if np.isfinite(p) else np.nan for v, p in zip(claims.reproduced_value, paper)]
    out = claims[["id", "claim", "status"]].copy()
    out["paper"], out["ours"] = paper, ours
    out["ratio"] = out.ours / out.paper
    out["calibration"] = out.status == "calibration input"
    return out


def _ids(frame) -> str:
    return ", ".join(frame.id) or "none"


def _are(frame) -> str:
    return "is" if len(frame) == 1 else "are"


def summary_sentences(claims: pd.DataFrame, folder=None) -> list[str]:
    """The book's first page in three sentences: what is calibrated, what is predicted and fails, what was found beyond the paper.

    Every number is read: the statuses from ``claims`` (``results/claims.csv``), the
    findings from the results files of chapters 7 (``open_loop``), 9
    (``robustness_margins``) and 12 (``model_sensitivity_conclusions``).
    """
    status = claims.set_index("id").status
    calibrated, inconsistent = claims[status.values == "calibration input"], claims[status.values == "inconsistent in the paper"]
    predictions = claims[~claims.id.isin(calibrated.id) & ~claims.id.isin(inconsistent.id)]
    by = {s: predictions[predictions.status == s] for s in ("reproduced", "reproduced qualitatively", "not reproduced")}
    open_loop_, margins = io.read_table("open_loop", folder), io.read_table("robustness_margins", folder)
    conclusions = io.read_table("model_sensitivity_conclusions", folder)
    models = [c for c in conclusions.columns if c != "conclusion"]
    changed = int((conclusions[models].nunique(axis=1) > 1).sum())
    return [
        f"Of the paper's {len(claims)} checkable claims, {len(calibrated)} are calibration inputs, data the model was fitted to "
        f"({_ids(calibrated)}), and are reported apart; {len(inconsistent)} ({_ids(inconsistent)}) {_are(inconsistent)} contradicted by the "
        f"paper's own numbers; the other {len(predictions)} are predictions.",
        f"Of these predictions {len(by['reproduced'])} {_are(by['reproduced'])} reproduced within 10 % ({_ids(by['reproduced'])}), "
        f"{len(by['reproduced qualitatively'])} qualitatively ({_ids(by['reproduced qualitatively'])}), and "
        f"{len(by['not reproduced'])} {_are(by['not reproduced'])} not ({_ids(by['not reproduced'])}).",
        f"Beyond the paper: a fuselage isolated completely from the gearbox leaves the gearbox at the isolation limit, "
        f"{open_loop_.gearbox_open.min():.3g} g against a baseline of {open_loop_.gearbox_baseline.iloc[0]:.3g} g (chapter 7); "
        f"the controllers are fragile, with input disk margins of {margins.disk_margin.min():.2g} to "
        f"{margins.disk_margin.max():.2g} and at most {100 * margins.fraction_stable.max():.0f} % of loops stable under "
        f"the model scatter of chapter 9; and {changed} of the {len(conclusions)} conclusions of the paper that chapter 12 "
        f"tests change when the raw FE model replaces the updated one.",
    ]


class FileList:
    """The results files a chapter wrote, shown as download links (HTML) or as paths (text)."""

    def __init__(self, files, root, base: str):
        from pathlib import Path

        self.files, self.root, self.base = [Path(p) for p in files], Path(root).resolve(), base

    def _relative(self, path) -> str:
        return path.resolve().relative_to(self.root).as_posix()

    def __repr__(self) -> str:
        return "\n".join(self._relative(p) for p in self.files) or "This chapter wrote no results file."

    def _repr_html_(self) -> str:
        import html

        if not self.files:
            return "<p>This chapter wrote no results file.</p>"
        items = "".join(f'<li><a class="acsr-download reference download" href="{self.base}{html.escape(self._relative(p))}" '
                        f'download><code>results/{html.escape(self._relative(p))}</code></a> '
                        f'({max(1, round(p.stat().st_size / 1024))} kB)</li>' for p in self.files)
        return f'<ul class="acsr-files">{items}</ul>'


def files_written(folder=None, base: str = "../results/") -> FileList:
    """The files this process (a chapter's kernel) wrote under ``results/`` (:func:`acsr_core.study.io.written`), as links.

    ``base``: where the book serves ``results/`` relative to a chapter's page (the
    build copies the folder into its HTML output).
    """
    return FileList(io.written(folder), io.results_dir(folder), base)


__all__ += ["modal_model", "publish_modal_model", "best_sensors_robustness", "claim_numbers", "summary_sentences", "FileList",
            "files_written"]
