"""``make calibrate``: fit the fuselage frame to the paper's open-loop data and write ``data/fuselage_frame.json``.

Runs offline (the book shows the committed fit and never reruns it), in
stages, each a sensitivity-based least-squares fit
(:func:`acsr_core.calibration.calibrate`, weights and losses of
:data:`acsr_core.calibration.STAGES`):

1. ``frequencies``: Table 2 and the 20th free mode only, from ``--start`` and
   ``--starts - 1`` seeded perturbations of it; the best fit is kept. The
   default start, ``data/calibration_start.json``, is round one's fit (from the
   nominal frame and three perturbations, under the earlier pairing rule of
   :mod:`acsr_core.updating`); ``--start none --starts 4`` reruns round one's
   search from the nominal frame;
2. ``open_loop``: every target but Table 3, from the stage-1 fit;
3. Table 3's input scaling is chosen on that model by the evidence of
   :func:`acsr_core.calibration.hsv_input_evidence` (the scaling whose first
   Hankel singular value and spread are closer to Table 3's);
4. ``all``: every target, Table 3 under that scaling, from the stage-2 fit;
5. :func:`acsr_core.calibration.finalise`: the study's own FE path, the final
   (at most 2 %, order-keeping) frequency correction and the per-mode damping
   fit, then the JSON file with the calibration record. With ``--ensemble``,
   every stage-1 fit is carried through stages 2 and 4 as well and the
   parameter vectors are written to that file (best first).

Every stage stops after a fixed number of iterations, so the result depends
on the seed only, not on the machine's speed. The Jacobian's columns are
evaluated by ``--workers`` processes.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
import time
from pathlib import Path

import numpy as np

from acsr_core import calibration, numbering
from acsr_core.data import DATA_DIR
from acsr_core.parameters import table1
from acsr_core.units import PAPER


def _plain(frame) -> dict:
    """A DataFrame as ``{column: [python values]}`` for JSON."""
    return {c: [v.item() if hasattr(v, "item") else v for v in frame[c]] for c in frame.columns}


def seeded_starts(n: int, seed: int, spread: float = 0.5, x0=None) -> list[np.ndarray]:
    """``x0`` (default the nominal vector) and ``n - 1`` perturbations of it (normal, ``spread`` of an eighth of each range)."""
    lo, hi = calibration.bounds()
    rng = np.random.default_rng(seed)
    x0 = calibration.start_vector() if x0 is None else np.clip(np.asarray(x0, float), lo, hi)
    return [x0] + [np.clip(x0 + rng.normal(0.0, spread, x0.size) * (hi - lo) / 8, lo, hi) for _ in range(n - 1)]


def notes(x, hsv_inputs: str, result, evidence, implied) -> str:
    """The file's description of the frame and of its calibration (numbers from the calibration itself)."""
    p = calibration._as_dict(x)
    t = table1()
    stations = ", ".join(f"{v:.4g}" for v in calibration.frame_stations(t))
    factors = "; ".join(f"{k.split(':')[1]} {v:.3g}" for k, v in p.items() if k.startswith("bend:"))
    areas = "; ".join(f"{k.split(':')[1]} {v:.3g}" for k, v in p.items() if k.startswith("area:"))
    nsm = "; ".join(f"{g} {calibration.NOMINAL_NSM[g] * p[f'nsm:{g}']:.3g} kg/m" for g in calibration.NOMINAL_NSM)
    c = numbering.CHOSEN
    ring = ", ".join(f"{k} {label}" for k, (label, _) in enumerate(c.positions, 1))
    chosen = evidence.set_index("inputs").loc[hsv_inputs]
    return "\n".join([
        "Open 64-node space-frame idealisation of a semi-monocoque helicopter fuselage for the reproduction of Mathews, "
        "Sule & Venkatesan (2002); the paper's own model (its Ref. 25) is not public. SI units. Axes: x aft from the nose, "
        "y to starboard, z up; origin at the nose on the sub-floor keel line. Written by tools/calibrate.py (make calibrate); "
        "this file is the source of truth, acsr_core.calibration.topology rebuilds its nodes and members.",
        f"GEOMETRY. Cabin {calibration.CABIN_LENGTH} m long, {calibration.CABIN_WIDTH} m wide, {calibration.CABIN_HEIGHT} m high, "
        f"cabin floor {calibration.FLOOR_HEIGHT} m above the sub-floor keel; six ring frames at x = {stations} m: the mount "
        "frames 5 and 6 straddle the gearbox c.g. of Table 1 (x = 0.5632 R) and frame 6 closes the cabin, so the pitch arm "
        f"of the mounts is {calibration.CABIN_LENGTH - t.x_GB * PAPER.R:.4g} m; the roll arm is a calibration parameter "
        f"({p['roll_arm']:.4g} m). Tail boom on z = {calibration.BOOM_HEIGHT} m from x = {calibration.BOOM_X[0]} to "
        f"{calibration.BOOM_X[-1]} m, stabiliser of {2 * calibration.STABILISER_HALF_SPAN} m span at x = "
        f"{calibration.STABILISER_X} m with end plates at its tips, fin to z = {calibration.FIN_TOP} m at the tail end.",
        f"NUMBERING (a stated hypothesis, acsr_core.numbering, candidate {c.name}): frame k holds nodes 9(k-1)+1..9k at ring "
        f"positions {ring}. So 37-39 and 46-48 are the roof deck lines and centre line of the mount frames: mounts 39, 48, "
        "46, 37 in order round the deck; 33 is the floor centre of frame 4 with its mirror partners 32 and 34 (floor "
        "corners) either side; 38 the roof centre between the front mounts. 55/56 engine mounts (starboard/port), 57-61 "
        "tail boom, 62/63 stabiliser tips (starboard/port), 64 fin top at the tail end (tail gearbox).",
        "ELEMENTS. 12-DOF Euler-Bernoulli beams (acsr_core.structure). Ring members have the frame normal (x) as orientation "
        "vector, so Iy is their in-plane bending; longitudinals have z, so Iz is their vertical bending. Groups: roof_frame, "
        "deck_frame (roof between the deck lines on frames 5-6), deck_support (outboard roof on frames 5-6), side_frame, "
        "floor_beam, floor_beam_4 (frame 4), belly_frame (sub-floor V and floor post), roof_beam, deck_beam (roof "
        "longitudinals between the mount frames), upper/lower_longeron, floor_long (floor centre line), keel (sub-floor), "
        "crossed-diagonal shear panels skin_roof, skin_side, skin_door (side bays 3-4, the cabin doors), skin_floor, "
        "skin_belly, bulkhead (frames 1 and 6), cone (aft frame to boom root), engine_deck, engine_strut, boom, stabiliser, fin.",
        f"SECTIONS. Aluminium alloy (E = 71 GPa, G = 27 GPa, rho = 2800 kg/m^3); nominal light-alloy sections "
        f"(acsr_core.calibration.NOMINAL_SECTIONS) times calibrated factors. Bending and torsion factors: {factors}. "
        f"Area factors: {areas}. Non-structural mass: {nsm}.",
        "MASSES. Engines (55, 56), tail gearbox (64), end plates (62, 63) and seven groups of fuel, payload and equipment "
        "(acsr_core.calibration.MASS_GROUPS: nose, crew, cabin floor, sub-floor fuel, roof, deck fittings, aft) whose "
        "nominal sizes were calibrated; the masses themselves are re-solved (bounded linear least squares, closest to "
        "nominal) so that the bare fuselage has Table 1's m_F, centre of mass (x_F, 0, z_F) and I_xx, I_yy.",
        f"CALIBRATION. Sensitivity-based least squares (scipy.optimize.least_squares, finite-difference Jacobian) on the "
        f"raw FE modes against Table 2 (23 frequencies), the 20th free mode 6.41, Table 3 (set I; inputs: {hsv_inputs}, "
        f"chosen because on the fit without Table 3 its sigma_1 was {chosen['sigma_1']:.3g} (paper {calibration.targets().hsv[0]:.3g}) "
        f"and its spread {chosen['spread']:.3g} (paper {calibration.targets().hsv[0] / calibration.targets().hsv[-1]:.3g}); "
        f"score {chosen['score']:.3g} against {evidence['score'].max():.3g} for the other), the baseline 4/rev levels and rankings "
        "(Sections III.A and III.C) "
        "and the Effective-Independence facts; weights acsr_core.calibration.WEIGHTS. Modes are paired with Table 2 by "
        "acsr_core.updating's rule (gearbox-dominated: the pitch and roll modes nos. 2-3 only; mode 1, 17.3/rev, has at most "
        "17 % gearbox-heave energy by an exact sum rule). Then a final per-mode frequency "
        f"correction (acsr_core.updating, at most 2 %, FE order kept; largest {np.abs(result['correction']).max():.3g}) and "
        "per-mode damping ratios fitted to Table 2 (calibration.modal_damping). Mount damping: Table 1's C_i = "
        f"{t.C_i} is used; Table 2's gearbox rotation modes imply C_i = "
        + ", ".join(f"{v:.3g}" for v in implied["C_i_implied"]) + " (modes " + ", ".join(str(m) for m in implied["mode"])
        + "). The achieved fit of every target: acsr_core.calibration.model_fit.",
        "DOF. 64 nodes x 6 = 384 DOF (the paper's model has 356; its constraints or condensation are not published).",
    ])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=DATA_DIR / "fuselage_frame.json")
    parser.add_argument("--starts", type=int, default=1, help="stage-1 starting points (--start and seeded perturbations of it)")
    parser.add_argument("--seed", type=int, default=13)
    parser.add_argument("--iterations", type=str, default="15,20,12",
                        help="iterations of the frequencies, open_loop and all stages (comma-separated)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--ensemble", type=Path, default=None, help="carry every start through and write the ensemble here")
    parser.add_argument("--start", type=Path, default=DATA_DIR / "calibration_start.json",
                        help="JSON with the first start's parameters by name ('none': the nominal vector)")
    parser.add_argument("--spread", type=float, default=0.5, help="size of the seeded perturbations of the start")
    args = parser.parse_args(argv)
    iterations = [int(v) for v in args.iterations.split(",")]
    if args.starts < 1 or args.workers < 1 or len(iterations) != 3 or min(iterations) < 1:
        parser.error("--starts and --workers must be positive and --iterations three positive integers")
    t0 = time.time()
    tg = calibration.targets()
    x_start = None
    if str(args.start) != "none":
        named = json.loads(Path(args.start).read_text())["parameters"]
        x_start = np.array([named[n] if n in named else p.start for n, p in zip(calibration.PARAMETER_NAMES, calibration.PARAMETERS)])

    def log(text):
        print(f"[{time.time() - t0:6.0f} s] {text}", flush=True)

    def stage(name, x0, hsv_inputs, n, workers):
        weights, loss = calibration.STAGES[name]
        fit = calibration.calibrate(x0, hsv_inputs, n, tg, weights=weights, loss=loss, workers=workers)
        log(f"{name}: cost {fit.cost:.6g} after {fit.iterations} iterations")
        return fit

    with multiprocessing.get_context("fork").Pool(args.workers) as pool:
        workers = pool.map if args.workers > 1 else None
        stage1 = [stage("frequencies", x0, None, iterations[0], workers) for x0 in seeded_starts(args.starts, args.seed, args.spread, x_start)]
        order = sorted(range(len(stage1)), key=lambda k: stage1[k].cost)
        chains = order if args.ensemble is not None else order[:1]
        opened = {k: stage("open_loop", stage1[k].x, None, iterations[1], workers) for k in chains}
        evidence = calibration.hsv_input_evidence(opened[order[0]].evaluation, tg)
        choice = str(evidence.loc[evidence["score"].idxmin(), "inputs"])
        log(f"Table 3 inputs: {choice}\n{evidence.to_string(index=False)}")
        fits = {k: stage("all", opened[k].x, choice, iterations[2], workers) for k in chains}
    ranked = sorted(fits.values(), key=lambda f: f.cost)
    final, members = ranked[0], ranked[1:]
    stage1_costs = [float(f.cost) for f in stage1]
    frame, zeta, update = calibration.finalise(final.x, tg)
    implied = calibration.implied_mount_damping(update.model, tg.table2)
    record = {
        "method": "sensitivity-based least squares (scipy.optimize.least_squares, trf, forward-difference Jacobian)",
        "numbering": numbering.CHOSEN.name,
        "seed": args.seed, "starts": args.starts, "iterations": iterations, "spread": args.spread,
        "start": "nominal" if x_start is None else Path(args.start).name,
        "stages": {name: {"weights": {k: str(v) for k, v in w.items()}, "loss": loss} for name, (w, loss) in calibration.STAGES.items()},
        "loss_scale": calibration.LOSS_SCALE,
        "stage1_costs": stage1_costs,
        "cost": float(final.cost),
        "hsv_inputs": choice,
        "hsv_evidence": _plain(evidence),
        "weights": calibration.WEIGHTS,
        "parameters": {name: float(v) for name, v in zip(calibration.PARAMETER_NAMES, final.x)},
        "frequency_correction": [float(v) for v in update.correction],
        "modal_damping": [float(v) for v in zeta],
        "mount_damping": {"used": "Table 1", "C_i": table1().C_i, "implied_by_table2": _plain(implied)},
    }
    data = calibration.frame_record(frame, record, notes(final.x, choice, {"correction": update.correction}, evidence, implied))
    args.out.write_text(json.dumps(data, indent=1) + "\n")
    log(f"wrote {args.out}")
    if args.ensemble is not None:
        ensemble = {"note": "parameter vectors (acsr_core.calibration.PARAMETER_NAMES) of the calibrations from every "
                            "seeded start, best first; acsr_core.calibration.ensemble rebuilds their frames",
                    "names": list(calibration.PARAMETER_NAMES), "hsv_inputs": choice,
                    "members": [{"cost": float(m.cost), "x": [float(v) for v in m.x]} for m in [final, *members]]}
        args.ensemble.write_text(json.dumps(ensemble, indent=1) + "\n")
        log(f"wrote {args.ensemble} ({len(members) + 1} members)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
