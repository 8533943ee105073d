"""The paper's study on one model: what every chapter and table needs, computed once.

A :class:`~acsr_core.study.context.Study` holds one coupled model (Eq. 1) and its FE frame and
computes, on first use and then from memory, what the results tables are
built from: the baseline 4/rev levels (Fig. 5), the Effective-Independence
locations (Fig. 4), the three sensor sets, the decoupling of Eq. 2, and per
sensor set the balanced pipeline (Eqs. 2-4) and the order search with its
closed loop (Section III.C). :func:`load` gives the study on the committed
model; another model (the raw FE model, a perturbed or recalibrated one) is
``Study(model, fe)``, and every table function of :mod:`acsr_core.study.tables`
then reruns the study on it.
"""

from __future__ import annotations

from functools import cached_property, lru_cache

import numpy as np

from .. import sensors, structure
from ..closedloop import fuselage_levels, vibration_levels
from ..coupled import CoupledModel, from_fe
from ..data import paper_table
from ..decoupling import Decoupled, decouple
from ..pipeline import Pipeline, SetStudy, prepare, rigid_offset, study_set
from ..updating import UpdateResult, study_plant, study_update, update_modal_frequencies
from . import io

__all__ = ["SETS", "SET_SOURCES", "Study", "load"]

#: The paper's three sensor sets (Section III.A).
SETS = ("I", "II", "III")

#: Where a study's sensor sets come from (:class:`Study`).
SET_SOURCES = ("paper", "rules")


class Study:
    """The study on one coupled model; every property is computed once.

    Parameters
    ----------
    model : acsr_core.coupled.CoupledModel
        The coupled plant (Eq. 1).
    fe : acsr_core.structure.FEModel
        The FE frame whose vertical mode-shape rows feed Effective Independence.
    name : str
        A label for tables that compare models.
    update : acsr_core.updating.UpdateResult, optional
        The modal updating of ``fe``'s modes, if already computed.
    n_efi : int
        Effective-Independence locations kept (the paper's Fig. 4: 23).
    skip_III : int
        Set III's rule parameter (:func:`acsr_core.sensors.set_III`).
    n_rigid : int
        Zero eigenvalues split off by the decoupling of Eq. 2 (3 rigid-body modes x 2 states).
    sets : str
        Which sensor sets the study uses: ``"paper"`` (default), the paper's own nodes by number
        (``data/paper/sensor_sets.csv``; the frame's numbering is a stated hypothesis,
        :mod:`acsr_core.numbering`), or ``"rules"``, the nodes the paper's rules pick on this model
        (:func:`acsr_core.sensors.paper_sets`). Both are always available as :attr:`paper_sets` and
        :attr:`rule_sets`.
    cache_key : str, optional
        A name that identifies the model among the committed inputs (:func:`load` gives one): the set
        studies are then shared on disk between processes (:func:`acsr_core.study.io.cached`). Without
        it every result is computed in this process.
    """

    def __init__(self, model: CoupledModel, fe: structure.FEModel, name: str = "study", update: UpdateResult | None = None,
                 n_efi: int = 23, skip_III: int = 6, n_rigid: int = 6, sets: str = "paper", cache_key: str | None = None):
        if sets not in SET_SOURCES:
            raise ValueError(f"sets must be one of {', '.join(map(repr, SET_SOURCES))}, got {sets!r}")
        self.model, self.fe, self.name, self.cache_key = model, fe, name, cache_key
        self.table = model.table
        self.omega0, self.F_z = self.table.omega0, self.table.F_z
        self.n_efi, self.skip_III, self.n_rigid, self.set_source = int(n_efi), int(skip_III), int(n_rigid), sets
        self._update = update
        self._pipelines: dict = {}
        self._memo: dict = {}

    @property
    def plant(self):
        """The 52-state plant (``control.StateSpace``, inputs ``w, u..``, outputs ``z0..z64``)."""
        return self.model.sys

    @cached_property
    def update(self) -> UpdateResult:
        """The modal updating of this study's FE modes to Table 2 (:func:`acsr_core.updating.update_modal_frequencies`)."""
        return self._update if self._update is not None else update_modal_frequencies(from_fe(self.fe), self.table)

    @cached_property
    def baseline(self) -> np.ndarray:
        """Baseline 4/rev level in g at every output ``z0..z64`` (Fig. 5)."""
        return vibration_levels(self.plant, self.omega0, self.F_z)

    @cached_property
    def levels(self) -> dict:
        """Baseline 4/rev level in g of every fuselage node, ``{node: g}``."""
        return fuselage_levels(self.plant, self.omega0, self.F_z)

    @cached_property
    def efi(self) -> sensors.EfIResult:
        """The ``n_efi`` Effective-Independence locations of the FE frame (Fig. 4)."""
        ids = self.fe.frame.node_ids
        return sensors.effective_independence(self.fe.vertical(ids), ids, self.n_efi)

    @cached_property
    def rule_sets(self) -> dict:
        """The three sensor sets the paper's rules pick on this model, ``{"I": nodes, ...}`` (ascending)."""
        return sensors.paper_sets(self.levels, self.efi.kept, skip=self.skip_III)

    @cached_property
    def paper_sets(self) -> dict:
        """The paper's own three sets by node number, ``{"I": (8, 17, 23, 34, 39), ...}`` (ascending)."""
        table = paper_table("sensor_sets").set_index("set")["nodes_in_paper_numbering"]
        nodes = {k: tuple(sorted(int(n) for n in str(table[k]).split())) for k in SETS}
        missing = sorted({n for v in nodes.values() for n in v} - set(int(i) for i in self.fe.frame.node_ids))
        if missing:
            raise ValueError(f"the paper's sensor nodes {missing} are not nodes of this frame")
        return nodes

    @property
    def sets(self) -> dict:
        """The sets the study uses: :attr:`paper_sets` or :attr:`rule_sets` (the ``sets`` option)."""
        return self.paper_sets if self.set_source == "paper" else self.rule_sets

    @cached_property
    def decoupled(self) -> Decoupled:
        """The split of Eq. 2 of the plant (independent of the sensors)."""
        return decouple(self.plant, n_rigid=self.n_rigid)

    def memo(self, key, compute):
        """``compute()`` the first time ``key`` is asked for, then its stored value (one study, one computation)."""
        if key not in self._memo:
            self._memo[key] = compute()
        return self._memo[key]

    def shared(self, name: str, compute):
        """:meth:`memo`, and with a cache key also stored on disk under it (:func:`acsr_core.study.io.cached`).

        Every process of a build that asks this study for ``name`` then gets
        what the first one computed. ``name`` must say everything the value
        depends on besides the study's key.
        """
        if self.cache_key is None:
            return self.memo(name, compute)
        return self.memo(name, lambda: io.cached(f"{name}_{self.cache_key}", compute))

    def stored(self, name: str) -> bool:
        """Whether :meth:`shared` holds ``name`` already: in this process, or on disk under the study's key."""
        return name in self._memo or (self.cache_key is not None and io.is_cached(f"{name}_{self.cache_key}"))

    def nodes(self, sensor_set) -> tuple:
        """Sensor nodes of a set name (``"I"``, ``"II"``, ``"III"``) or of a sequence of nodes."""
        if isinstance(sensor_set, str):
            if sensor_set not in self.sets:
                raise ValueError(f"unknown sensor set {sensor_set!r}; the sets are {', '.join(self.sets)}")
            return tuple(self.sets[sensor_set])
        return tuple(int(n) for n in sensor_set)

    def pipeline(self, sensor_set) -> Pipeline:
        """Decoupled and balanced flexible model for a sensor set (:func:`acsr_core.pipeline.prepare`)."""
        nodes = self.nodes(sensor_set)
        if nodes not in self._pipelines:
            self._pipelines[nodes] = prepare(self.plant, nodes, self.omega0, n_rigid=self.n_rigid, decoupled=self.decoupled)
        return self._pipelines[nodes]

    def set_study(self, sensor_set, p: float = 1.0, c: float = 1.0, rigid: bool = False, stop_at_stable: bool = False) -> SetStudy:
        """Order search and the closed loop at the smallest stable order (:func:`acsr_core.pipeline.study_set`).

        ``p``, ``c``: Eq. 15's pole and leading coefficient (the paper's 1 and 1). ``rigid``: Eq. 14 solved
        with the sensors' rigid-body response added (:func:`acsr_core.pipeline.rigid_offset`; not the paper's).
        ``stop_at_stable``: the search stops at the smallest stable order (the same design and levels; a study of its own).
        """
        nodes = self.nodes(sensor_set)

        def compute():
            pipe = self.pipeline(nodes)
            offset = {"offset": rigid_offset(pipe)} if rigid else {}
            return study_set(self.plant, nodes, self.omega0, self.F_z, pipeline=pipe, stop_at_stable=stop_at_stable, p=p, c=c, **offset)

        name = f"set_study_{'-'.join(map(str, nodes))}_p{float(p)!r}_c{float(c)!r}{'_rigid' if rigid else ''}"
        st = self.shared(name + ("_first" if stop_at_stable else ""), compute)
        self._pipelines.setdefault(nodes, st.pipeline)  # read from disk: its pipeline is this study's too
        return st


@lru_cache(maxsize=8)
def load(updated: bool = True, n_efi: int = 23, skip_III: int = 6, n_rigid: int = 6, sets: str = "paper") -> Study:
    """The study on the committed model: the FE frame's modes updated to Table 2 (default) or raw.

    The options are :class:`~acsr_core.study.context.Study`'s; one study per combination, kept for the process.
    """
    model, fe, update = io.cached(f"model_{'updated' if updated else 'raw'}",
                                  lambda: (study_plant(updated=updated), structure.build(), study_update() if updated else None))
    key = f"{'updated' if updated else 'raw'}_efi{n_efi}_skip{skip_III}_rigid{n_rigid}"
    return Study(model, fe, "updated" if updated else "raw FE", update, n_efi, skip_III, n_rigid, sets, cache_key=key)
