"""Figures shared by the notebooks and the book: the frame in three views and in 3-D, vibration levels per node,
frequency responses, the coupled model's schematic and the reproduction at a glance.

Plotting only (matplotlib); every number drawn is computed elsewhere. Axis labels carry their units:
frequencies are nondimensional, per rev (:data:`PER_REV`), responses nondimensional displacement per
unit force (:data:`RESPONSE`), levels in g, coordinates in m.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import LineCollection

from .. import units

__all__ = ["CRITERIA_G", "PER_REV", "RESPONSE", "VIEWS", "STATUS_COLOURS", "frame_views", "mode_shape_views", "frame_3d", "levels",
           "bode", "coupled_schematic", "claims_overview"]

#: Vibration criteria of the paper's introduction (Crews 1987), in g.
CRITERIA_G = (0.1, 0.05, 0.02)

#: The unit of every frequency axis, the paper's nondimensional frequency (multiples of the rotor speed).
PER_REV = f"per rev (nondimensional, Omega = {units.PAPER.Omega:g} rad/s)"

#: The unit of a frequency response from the hub load or an actuator to a displacement.
RESPONSE = "nondimensional displacement per unit force"

#: The three orthographic views, name -> (horizontal axis, vertical axis) of the frame's coordinates (x aft, y starboard, z up).
VIEWS = {"plan": (0, 1), "side": (0, 2), "front": (1, 2)}
_AXIS = ("x (m, aft from the nose)", "y (m, to starboard)", "z (m, up)")
_VIEW_TITLES = {"plan": "plan view (from above)", "side": "side view (from starboard)",
                "front": "front view (from the nose;\ncabin nodes numbered in the other views)"}


def _view_axes(fig=None, rows: int = 1):
    """Plan, side and front axes per row, widths in proportion to the frame's extents (one length scale for all)."""
    fig = fig or plt.figure(figsize=(14, 3.4 * rows))
    grid = fig.add_gridspec(rows, 3, width_ratios=(8.25, 8.25, 3.0), wspace=0.12)
    return fig, [[fig.add_subplot(grid[r, c]) for c in range(3)] for r in range(rows)]


def _edges(frame, points, ax, view, **style):
    """Every element as a segment in one view, one artist for all (a line per element made the mode-shape figure take 15 s)."""
    h, v = VIEWS[view]
    ends = np.array([[frame.index(n) for n in element.nodes] for element in frame.elements])
    ax.add_collection(LineCollection(points[ends][:, :, [h, v]], **style))
    ax.autoscale_view()


def _runs(nodes) -> str:
    """``[1, 2, 3, 4, 9]`` as ``"1-4,9"``."""
    nodes, out, start = sorted(nodes), [], None
    for i, n in enumerate(nodes):
        start = n if start is None else start
        if i == len(nodes) - 1 or nodes[i + 1] != n + 1:
            out.append(f"{start}" if start == n else f"{start}-{n}" if n > start + 1 else f"{start},{n}")
            start = None
    return ",".join(out)


#: In each view, the most coinciding nodes whose numbers are written (the front view sees the six cabin frames as one ring).
_LABEL_LIMIT = {"plan": 64, "side": 64, "front": 2}


def _label_nodes(frame, points, ax, view, fontsize):
    """The node numbers; nodes that coincide in this view are written together (``1-4,9``)."""
    h, v = VIEWS[view]
    groups: dict = {}
    for node, p in zip(frame.node_ids, points):
        groups.setdefault((round(float(p[h]), 3), round(float(p[v]), 3)), []).append(int(node))
    middle = 0.5 * (points[:, v].min() + points[:, v].max())
    for (x, y), nodes in groups.items():
        if len(nodes) > _LABEL_LIMIT[view]:
            continue
        above = y >= middle
        ax.annotate(_runs(nodes), (x, y), xytext=(2, 3 if above else -3), textcoords="offset points", fontsize=fontsize,
                    color="0.15", ha="left", va="bottom" if above else "top")


def _markers(frame, points, ax, view, highlight, highlight_label, legend: bool):
    h, v = VIEWS[view]
    lumped = sorted({frame.index(m.node) for m in frame.lumped_masses})
    kinds = [(lumped, dict(color="C2", marker="s", s=22, label="lumped masses")),
             ([frame.index(n) for n in frame.mount_nodes], dict(color="C3", marker="o", s=40, label="gearbox mounts")),
             ([frame.index(frame.tail_node)], dict(color="C4", marker="*", s=110, label=f"tail end (node {frame.tail_node})"))]
    groups = highlight if isinstance(highlight, dict) else {highlight_label or "marked nodes": highlight} if len(highlight) else {}
    for (label, nodes), (colour, marker) in zip(groups.items(), (("C1", "^"), ("C0", "v"), ("C9", "D"))):
        kinds.append(([frame.index(n) for n in nodes], dict(color=colour, marker=marker, s=55, label=label)))
    for index, style in kinds:
        ax.scatter(points[index, h], points[index, v], zorder=3, edgecolors="k", linewidths=0.4, **{**style, **({} if legend else {"label": None})})


def frame_views(frame, highlight=(), highlight_label=None, labels=True, title=None, fontsize=6.5):
    """The frame in plan, side and front view, to scale (equal aspect, one length scale), every node numbered.

    Laid out as an engineering drawing: the plan above the side view, the front
    view beside it. Mounts, the tail end, the lumped masses and ``highlight``
    (nodes, e.g. sensors, named ``highlight_label``; or ``{label: nodes}`` for
    several groups) are marked. Everything is drawn from ``frame`` (coordinates
    in m); no node position is assumed. Returns the figure.
    """
    points = np.asarray(frame.coordinates)
    extent = points.max(axis=0) - points.min(axis=0) + 1.2
    fig = plt.figure(figsize=(14, 14 * (extent[1] + extent[2]) / (extent[0] + extent[1])))
    grid = fig.add_gridspec(2, 2, width_ratios=(extent[0], extent[1]), height_ratios=(extent[1], extent[2]), wspace=0.12, hspace=0.3)
    axes = {"plan": fig.add_subplot(grid[0, 0]), "side": fig.add_subplot(grid[1, 0]), "front": fig.add_subplot(grid[1, 1])}
    for view, ax in axes.items():
        _edges(frame, points, ax, view, color="0.6", lw=0.7)
        _markers(frame, points, ax, view, highlight, highlight_label, legend=view == "plan")
        if labels:
            _label_nodes(frame, points, ax, view, fontsize)
        _frame_axes(ax, points, view, margin=0.6)
    fig.legend(*axes["plan"].get_legend_handles_labels(), loc="center", bbox_to_anchor=grid[0, 1].get_position(fig).bounds,
               fontsize=9, frameon=False)
    if title:
        fig.suptitle(title, y=0.94)
    return fig


def _frame_axes(ax, points, view, margin=0.35, ticks=True):
    h, v = VIEWS[view]
    ax.set_xlim(points[:, h].min() - margin, points[:, h].max() + margin)
    ax.set_ylim(points[:, v].min() - margin, points[:, v].max() + margin)
    ax.set_aspect("equal")
    ax.set_title(_VIEW_TITLES[view], fontsize=9)
    if ticks:
        ax.set_xlabel(_AXIS[h], fontsize=8)
        ax.set_ylabel(_AXIS[v], fontsize=8)
        ax.tick_params(labelsize=7)
    else:
        ax.set_xticks([])
        ax.set_yticks([])


def mode_shape_views(frame, shapes, frequencies, drawn_max: float = 0.5, fig=None):
    """Mode shapes in plan, side and front view: one row per mode, the undeformed frame in grey.

    ``shapes`` is ``(n_nodes, 3, n_modes)``, nodal translations (any common unit):
    every mode is drawn scaled so that its largest nodal translation is ``drawn_max``
    m on the page (a mode shape has no physical amplitude). ``frequencies`` label the rows
    (per rev). Returns the figure.
    """
    shapes = np.asarray(shapes, dtype=float)
    n = shapes.shape[2]
    fig, rows = _view_axes(fig or plt.figure(figsize=(14, 2.3 * n)), n)
    points = np.asarray(frame.coordinates)
    for k, axes in enumerate(rows):
        d = shapes[:, :, k]
        moved = points + drawn_max / np.abs(d).max() * d
        for ax, view in zip(axes, VIEWS):
            _edges(frame, points, ax, view, color="0.8", lw=0.6)
            _edges(frame, moved, ax, view, color="C0", lw=1.0)
            _frame_axes(ax, points, view, margin=drawn_max + 0.1, ticks=k == n - 1)  # the same box for every mode
            if k:
                ax.set_title("")
        axes[0].set_ylabel(f"mode {k + 1}\n{frequencies[k]:.3f}/rev", fontsize=9, rotation=0, ha="right", va="center")
    fig.suptitle(f"Elastic mode shapes (blue) on the undeformed frame (grey), to scale; each mode is drawn so that its largest\n"
                 f"nodal translation is {drawn_max:g} m on the drawing; frequencies {PER_REV}", fontsize=10, y=0.995)
    return fig


def frame_3d(frame, ax=None, deformation=None, scale=1.0, labels=False, highlight=(), highlight_label=None, title=None):
    """Draw the space frame in 3-D (m, equal axes), optionally deformed.

    Parameters
    ----------
    frame : acsr_core.structure.Frame
        The frame.
    ax : matplotlib.axes.Axes, optional
        Where to draw; a new figure if omitted.
    deformation : ndarray, optional
        ``(n_nodes, 3)`` nodal displacements (same units as the coordinates)
        drawn on top of the undeformed frame, multiplied by ``scale``.
    labels : bool
        Write every node number.
    highlight : sequence of int
        Nodes to mark (e.g. sensors).
    """
    if ax is None:
        ax = plt.figure(figsize=(11, 6)).add_subplot(projection="3d")
    xyz = np.asarray(frame.coordinates)
    moved = xyz if deformation is None else xyz + scale * np.asarray(deformation)
    for element in frame.elements:
        i, j = (frame.index(n) for n in element.nodes)
        ax.plot(*xyz[[i, j]].T, color="0.75" if deformation is not None else "0.35", lw=0.8)
        if deformation is not None:
            ax.plot(*moved[[i, j]].T, color="C0", lw=1.2)
    mounts = [frame.index(n) for n in frame.mount_nodes]
    ax.scatter(*moved[mounts].T, color="C3", s=30, label="gearbox mounts", depthshade=False)
    lumped = sorted({frame.index(m.node) for m in frame.lumped_masses})
    ax.scatter(*moved[lumped].T, color="C2", marker="s", s=25, label="lumped masses", depthshade=False)
    if len(highlight):
        marked = [frame.index(n) for n in highlight]
        ax.scatter(*moved[marked].T, color="C1", marker="^", s=45, label=highlight_label, depthshade=False)
    if labels:
        for node, point in zip(frame.node_ids, moved):
            ax.text(*point, f" {node}", fontsize=6.5, color="0.1")
    low, high = np.minimum(xyz, moved).min(axis=0), np.maximum(xyz, moved).max(axis=0)
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1])
    ax.set_zlim(low[2], high[2])
    ax.set_box_aspect(high - low)  # equal axes: one metre is as long on each
    ax.set_xlabel("x (m, aft)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.view_init(elev=22, azim=-62)
    if title:
        ax.set_title(title)
    return ax


def levels(nodes, baseline, controlled=None, sensors=(), ax=None, title=None, criteria=CRITERIA_G):
    """Vibration level per node (g, log scale): baseline, optionally controlled, sensors marked.

    The format of the paper's Figs. 5, 7, 9 and 10; node 0 is the gearbox c.g.
    """
    if ax is None:
        ax = plt.figure(figsize=(10, 3.8)).add_subplot()
    nodes = np.asarray(nodes)
    width = 0.4 if controlled is not None else 0.8
    offset = width / 2 if controlled is not None else 0.0
    ax.bar(nodes - offset, baseline, width=width, color="0.6", label="baseline")
    if controlled is not None:
        ax.bar(nodes + offset, controlled, width=width, color="C0", label="closed loop")
    heights = np.fmax(baseline, controlled) if controlled is not None else np.asarray(baseline)
    top = np.nanmax(heights)
    for node in sensors:
        tip = heights[int(np.flatnonzero(nodes == node)[0])] * 1.15
        ax.annotate("", xy=(node, tip), xytext=(node, tip * 3.5), arrowprops=dict(arrowstyle="->", color="C3"))
    for level in criteria:
        ax.axhline(level, color="C1", lw=0.7, ls="--")
        ax.text(nodes.max() + 1.0, level, f"{level:g} g", va="bottom", ha="right", fontsize=7, color="C1")
    ax.set_yscale("log")
    ax.set_xlim(nodes.min() - 1, nodes.max() + 3)
    ax.set_ylim(None, max(top * 6, max(criteria) * 1.5))
    ax.set_xlabel("node (0 = gearbox c.g.)")
    ax.set_ylabel("4/rev vertical acceleration (g)")
    ax.legend(loc="lower left", fontsize=8, ncol=2)
    if title:
        ax.set_title(title)
    return ax


def bode(omega, responses, labels, styles=None, axes=None, title=None, mark=None, unit=RESPONSE):
    """Magnitude (log, in ``unit``) and phase (deg) of one or more complex responses over ``omega`` (per rev)."""
    if axes is None:
        fig, axes = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
    styles = styles or ["-"] * len(responses)
    for response, label, style in zip(responses, labels, styles):
        axes[0].semilogy(omega, np.abs(response), style, label=label)
        axes[1].plot(omega, np.degrees(np.angle(response)), style)
    if mark is not None:
        for ax in axes:
            ax.axvline(mark, color="0.6", lw=0.7, ls=":")
    axes[0].set_ylabel(f"magnitude\n({unit})", fontsize=8)
    axes[1].set_ylabel("phase (deg)")
    axes[1].set_xlabel(f"frequency, {PER_REV}")
    axes[0].legend(fontsize=8)
    if title:
        axes[0].set_title(title)
    return axes


def coupled_schematic(ax=None):
    """The coupled gearbox-fuselage model of the paper's Fig. 2, drawn by code.

    A rigid gearbox (heave, pitch, roll) on four vertical mounts, each a
    spring ``K_i``, a damper ``C_i`` and an actuator force ``u_i`` acting
    equal and opposite on gearbox and roof; the hub load ``w`` on top; the
    flexible fuselage below (rigid heave, pitch, roll and 20 elastic modes).
    """
    from matplotlib.patches import FancyArrowPatch, Polygon, Rectangle

    if ax is None:
        ax = plt.figure(figsize=(8, 4.2)).add_subplot()
    # fuselage: cabin box and tail boom
    ax.add_patch(Polygon([[0, 0], [4, 0], [4, 1.5], [0, 1.5]], closed=True, fc="0.92", ec="0.3"))
    ax.add_patch(Polygon([[4, 0.8], [8.25, 1.0], [8.25, 1.2], [4, 1.3]], closed=True, fc="0.92", ec="0.3"))
    ax.text(1.2, 0.6, "flexible fuselage\nrigid heave, pitch, roll\n+ 20 elastic modes", fontsize=8)
    # gearbox
    ax.add_patch(Rectangle((2.6, 2.35), 1.55, 0.7, fc="C0", alpha=0.35, ec="C0"))
    ax.text(3.375, 2.7, "rigid gearbox\nheave, pitch, roll", ha="center", va="center", fontsize=8)
    for x in (2.76, 4.0):
        # spring (zig-zag), damper and actuator between roof (z = 1.5) and gearbox (z = 2.35)
        zs = np.linspace(1.5, 2.35, 9)
        ax.plot(x - 0.12 + 0.06 * (-1) ** np.arange(9) * (np.arange(9) % 8 != 0), zs, color="0.2", lw=1)
        ax.plot([x + 0.06] * 2, [1.5, 1.85], color="0.2", lw=1)
        ax.add_patch(Rectangle((x + 0.01, 1.85), 0.1, 0.2, fc="white", ec="0.2"))
        ax.plot([x + 0.06] * 2, [2.0, 2.35], color="0.2", lw=1)
        ax.add_patch(FancyArrowPatch((x + 0.22, 1.6), (x + 0.22, 2.25), arrowstyle="<->", color="C3", mutation_scale=8))
    ax.text(4.35, 1.95, r"$K_i$, $C_i$, $u_i$" + "\n(4 mounts: nodes\n39, 48, 46, 37)", fontsize=8, color="C3")
    ax.add_patch(FancyArrowPatch((3.375, 3.9), (3.375, 3.1), arrowstyle="<|-|>", color="k", mutation_scale=10))
    ax.text(3.5, 3.45, r"hub load $w = F_z \cos(4\,\Omega t)$", fontsize=8)
    ax.set_xlim(-0.3, 8.6)
    ax.set_ylim(-0.3, 4.1)
    ax.set_aspect("equal")
    ax.axis("off")
    return ax


#: Marker colours of the ledger's statuses (stronger versions of the ledger table's).
STATUS_COLOURS = {"reproduced": "#2e7d32", "reproduced qualitatively": "#f9a825", "not reproduced": "#c62828",
                  "calibration input": "#1565c0", "inconsistent in the paper": "#757575"}


def claims_overview(numbers, tolerances=(0.10, 0.25), fig=None):
    """Every claim at a glance: ours over the paper's number (log scale) where the claim is a number, its status as the colour.

    ``numbers`` is :func:`acsr_core.study.tables.claim_numbers`; predictions above,
    calibration inputs below; a claim that is a statement sits in the right-hand
    column. The bands are the ledger's ``tolerances`` (reproduced, qualitatively).
    """
    groups = [("predictions", numbers[~numbers.calibration]), ("calibration inputs (fitted, not predicted)", numbers[numbers.calibration])]
    fig = fig or plt.figure(figsize=(10, 0.3 * len(numbers) + 2.2))
    grid = fig.add_gridspec(2, 2, height_ratios=[max(len(g), 1) for _, g in groups], width_ratios=(6, 1), hspace=0.25, wspace=0.05)
    finite = numbers.ratio[np.isfinite(numbers.ratio) & (numbers.ratio > 0)]
    span = max(2.0, float(np.exp(np.abs(np.log(finite)).max())) * 1.3) if len(finite) else 2.0
    for row, (name, group) in enumerate(groups):
        ax, side = fig.add_subplot(grid[row, 0]), fig.add_subplot(grid[row, 1])
        y = np.arange(len(group))
        for t, alpha in zip(sorted(tolerances, reverse=True), (0.10, 0.18)):
            ax.axvspan(1 - t, 1 + t, color="#2e7d32", alpha=alpha, lw=0)
        ax.axvline(1, color="0.3", lw=0.8)
        colours = [STATUS_COLOURS[s] for s in group.status]
        number = np.isfinite(group.ratio.to_numpy(dtype=float))
        ax.scatter(group.ratio[number], y[number], c=np.array(colours)[number], s=45, zorder=3, edgecolors="k", linewidths=0.4)
        for c, yy in zip(group[number].itertuples(), y[number]):
            ax.annotate(f"{c.ours:.3g} vs {c.paper:.3g}", (c.ratio, yy), xytext=(6, 0), textcoords="offset points", fontsize=6.5,
                        va="center", color="0.25")
        side.scatter(np.zeros(int((~number).sum())), y[~number], c=np.array(colours)[~number], marker="D", s=40, edgecolors="k",
                     linewidths=0.4)
        labels = [f"{c.id}: {c.claim[:58] + ('...' if len(c.claim) > 58 else '')}" for c in group.itertuples()]
        for a in (ax, side):
            a.set_ylim(len(group) - 0.5, -0.5)
            a.set_yticks(y, labels if a is ax else [])
            a.tick_params(axis="y", labelsize=7)
        ax.set_xscale("log")
        ax.set_xlim(1 / span, span)
        steps = [2.0 ** k for k in range(-6, 7) if 1 / span <= 2.0 ** k <= span]
        ax.set_xticks(steps, [f"{t:g}" if t >= 1 else f"1/{1 / t:g}" for t in steps])
        ax.xaxis.set_minor_formatter(plt.NullFormatter())
        ax.set_title(name, fontsize=9, loc="left")
        side.set_xticks([0], ["statement"] if row else [""])
        side.set_xlim(-1, 1)
        if row:
            ax.set_xlabel("ours / paper (log scale; bands: within 10 % and 25 %; labels: ours vs the paper's)")
    handles = [plt.Line2D([], [], ls="", marker="o", color=c, markeredgecolor="k", label=s) for s, c in STATUS_COLOURS.items()]
    fig.legend(handles=handles, loc="upper center", ncol=3, fontsize=8, frameon=False, bbox_to_anchor=(0.5, 1.0))
    return fig
