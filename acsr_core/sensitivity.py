"""The paper's study rerun on another coupled model, and its claims judged by the ledger's own rules.

:func:`claim_inputs` takes any coupled model (the raw FE model, a perturbed
one) through the chapters' computations, the sensor sets by the paper's
rules, the order search, the closed-loop levels, the forces, open-loop ACSR
and the Fig. 8 notch, and writes the result files that the ledger reads
(DESIGN.md, "The results contract") into a folder of its own, never into
``results/``. :func:`judge` then applies :data:`acsr_core.ledger.RULES` to
that folder, so that two models are judged by one set of rules.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from acsr_core import closedloop, ledger, sensors
from acsr_core.frequency import frequency_response
from acsr_core.openloop import harmonic_control
from acsr_core.parameters import table1
from acsr_core.updating import mode_table, pair_modes, paper_table2

__all__ = ["CLAIMS", "StudyRun", "claim_inputs", "judge"]

#: The claims :func:`claim_inputs` writes the inputs of (C01, C02, C04 and C08 need chapters' files it does not write).
CLAIMS = ("C03", "C05", "C06", "C07", "C09", "C10", "C11", "C12", "C13", "C14", "C15", "C16", "C17", "C18",
          "C19", "C20", "C21", "C22", "C23", "C24")


@dataclass(frozen=True)
class StudyRun:
    """What :func:`claim_inputs` computed for one model.

    Attributes
    ----------
    folder : pathlib.Path
        Where the result files are.
    sets : dict
        ``{"I": nodes, "II": ..., "III": ...}`` by the paper's rules on this model.
    studies : dict
        The :class:`acsr_core.closedloop.SetStudy` of each set.
    summary : pandas.DataFrame
        The ``set_summary`` table (one row per set).
    """

    folder: Path
    sets: dict
    studies: dict
    summary: pd.DataFrame


def _write(frame: pd.DataFrame, folder: Path, name: str) -> None:
    frame.to_csv(folder / f"{name}.csv", index=False, float_format="%.10g", lineterminator="\n")


def claim_inputs(model, fe, folder, n_efi: int = 23, skip_III: int = 6) -> StudyRun:
    """Run the study on ``model`` and write the ledger's input files into ``folder``.

    Parameters
    ----------
    model : acsr_core.coupled.CoupledModel
        The coupled plant (e.g. ``study_plant(updated=False)``).
    fe : acsr_core.structure.FEModel
        The FE model whose mode shapes pick the Effective-Independence nodes.
    folder : str or pathlib.Path
        An existing folder for the files.
    n_efi, skip_III : int
        The Effective-Independence count and set III's skip (chapter 6's defaults).

    Returns
    -------
    StudyRun
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise ValueError(f"{folder} is not a folder")
    t1 = table1()
    omega0, F_z = t1.omega0, t1.F_z
    plant = model.sys
    frame = fe.frame
    levels = closedloop.fuselage_levels(plant, omega0, F_z)
    baseline = closedloop.vibration_levels(plant, omega0, F_z)
    _write(pd.DataFrame({"node": np.arange(baseline.size), "baseline_g": baseline}), folder, "baseline_levels")
    efi = sensors.effective_independence(fe.vertical(frame.node_ids), frame.node_ids, n_efi)
    sets = sensors.paper_sets(levels, efi.kept, skip=skip_III)

    # Table 2 pairing (C03)
    target = paper_table2()
    lam, freq, _, share = mode_table(model)
    j = pair_modes(freq, share, target)
    _write(pd.DataFrame({"no": np.arange(1, target.eigenvalues.size + 1), "real": lam[j].real, "imag": lam[j].imag,
                         "paper_real": target.eigenvalues.real, "paper_imag": target.eigenvalues.imag}), folder, "table2_eigenvalues")

    studies, summary, forces, open_rows = {}, [], [], []
    for k, nodes in sets.items():
        st = studies[k] = closedloop.study_set(plant, nodes, omega0, F_z)
        _write(pd.DataFrame({"order": [o.order for o in st.search], "max_real_closed_loop": [o.max_real for o in st.search],
                             "stable": [o.stable for o in st.search]}), folder, f"order_search_set_{k}")
        if k == "I":
            _write(pd.DataFrame({"no": np.arange(1, st.pipeline.hsv.size + 1), "hsv": st.pipeline.hsv}), folder, "table3_hsv_set_I")
        if st.result is None:
            continue
        b, c = st.baseline, st.controlled
        _write(pd.DataFrame({"node": np.arange(b.size), "baseline_g": b, "controlled_g": c}), folder, f"levels_set_{k}")
        peak_c = 1 + int(np.argmax(c[1:]))
        summary.append({
            "set": k, "order": st.min_stable_order, "baseline peak (g)": b[1:].max(), "closed-loop peak (g)": c[peak_c],
            "at node": peak_c, "RMS over nodes 1-64, closed / baseline": np.sqrt(np.mean(c[1:] ** 2) / np.mean(b[1:] ** 2)),
            "nodes that get worse": int(np.sum(c[1:] > b[1:])), "gearbox c.g. baseline (g)": b[0], "gearbox c.g. closed (g)": c[0],
            "tail node 64 baseline (g)": b[64], "tail node 64 closed (g)": c[64],
        })
        for i, a in enumerate(st.pipeline.actuators):
            forces.append({"set": k, "actuator_node": int(a[1:]), "magnitude": st.force_magnitude[i], "phase_deg": st.force_phase_deg[i]})
        ol = harmonic_control(plant, nodes, omega0, F_z)
        rms = lambda x: float(np.sqrt(np.mean(x[1:] ** 2)))
        open_rows.append({"set": k, "fuselage_rms_baseline": rms(b), "fuselage_rms_open": rms(ol.levels), "fuselage_rms_closed": rms(c),
                          "gearbox_baseline": b[0], "gearbox_open": ol.levels[0], "gearbox_closed": c[0],
                          "open_loop_sensor_residual": ol.residual})
        if k == "I":  # Fig. 8 at the set's most vibrating sensor (chapter 5's computation)
            sensor = max(nodes, key=lambda n: levels[n])
            omegas = np.linspace(0.2, 8.0, 1600)
            i_out = plant.output_labels.index(f"z{sensor}")
            open_loop = frequency_response(plant, omegas)[:, i_out, 0]
            closed = frequency_response(st.result.closed_loop, omegas)[:, i_out, 0]
            better = np.abs(closed) < np.abs(open_loop)
            left, right = omegas[~better & (omegas < omega0)], omegas[~better & (omegas > omega0)]
            lo, hi = (left.max() if left.size else omegas[0]), (right.min() if right.size else omegas[-1])
            G0 = closedloop.harmonic_response(plant, omega0)[i_out, 0]
            C0 = closedloop.harmonic_response(st.result.closed_loop, omega0)[i_out, 0]
            _write(pd.DataFrame({"sensor": [sensor], "order": [st.min_stable_order], "band_low": [lo], "band_high": [hi],
                                 "open_at_w0": [abs(G0)], "closed_at_w0": [abs(C0)]}), folder, "fig8_notch")
    summary = pd.DataFrame(summary)
    _write(summary, folder, "set_summary")
    _write(pd.DataFrame(forces, columns=["set", "actuator_node", "magnitude", "phase_deg"]), folder, "table4_control_forces")
    _write(pd.DataFrame(open_rows), folder, "open_loop")

    peak = max(levels, key=levels.get)
    neighbours = sorted({n for e in frame.elements for n in e.nodes if peak in e.nodes} - {peak})
    _write(pd.DataFrame({"peak_node": [peak], "in_efi": [peak in efi.kept], "neighbours": [" ".join(map(str, neighbours))],
                         "neighbours_in_efi": [sum(n in efi.kept for n in neighbours)]}), folder, "peak_node")
    return StudyRun(folder, sets, studies, summary)


def judge(folder, claims=CLAIMS) -> pd.DataFrame:
    """The ledger's verdict on each claim from the files in ``folder``: columns id, claim, paper_value, value, status, note.

    A claim whose input is missing (e.g. no order stabilises a set, so its
    levels were not written) gets the status "not reproduced" and the reason
    in its note.
    """
    from acsr_core.io import paper_table

    table = paper_table("claims").set_index("id")
    unknown = [c for c in claims if c not in ledger.RULES]
    if unknown:
        raise ValueError(f"no ledger rule for {', '.join(unknown)}")
    rows = []
    for c in claims:
        try:
            v = ledger.RULES[c](Path(folder))
            value, status, note = v.value, v.status, v.note
        except FileNotFoundError as missing:
            value, status, note = "n/a", ledger.NOT, f"input missing: {Path(str(missing).split(' is missing')[0]).name}"
        rows.append({"id": c, "claim": table.loc[c, "claim"], "paper_value": table.loc[c, "paper_value"],
                     "value": value, "status": status, "note": note})
    return pd.DataFrame(rows)
