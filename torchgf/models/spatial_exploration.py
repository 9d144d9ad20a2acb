"""Phase 1 of the Strösslin et al. 2002 model: exploration, which grows the populations of
:class:`~torchgf.models.SpatialLearningModel`. The model holds an :class:`Exploration` over its
populations (``model.exploration``) and its exploration methods call it.

At each new location the robot takes snapshots: each creates a view cell, a tactile cell and an
allothetic place cell, and one idiothetic cell marks the location (:meth:`Exploration.create_place`).
At every step the allothetic synapses learn eq. (2) with the idiothetic code as postsynaptic rate,
and the superior colliculus creates cells on strong simultaneous input and learns
(:meth:`Exploration.explore_step`). :meth:`Exploration.explore_sequence` does the same over a whole
stream, checked once at its entry: between two new locations the sensory cells and the idiothetic
code do not change, so they are rated for all those steps at once.
"""

from __future__ import annotations

from typing import Callable, Optional

import torch
from torch import Tensor, nn

from torchgf._checks import check_finite, check_stream, check_tensor
from torchgf.functional import place_cells as F

__all__ = ["EXPLORE_ROWS", "Exploration"]

#: The most exploration steps :meth:`Exploration.explore_sequence` rates at once: the rates at
#: 64 steps' place-cell synapses (1584 cells x 8) are 3 MiB and stay in cache.
EXPLORE_ROWS = 64


class Exploration:
    """The exploration phase over the populations it grows and teaches, through their public
    methods. The model holds one (composition); it keeps only references to those Modules (it
    is not a Module, so the populations' state lives once, in the model that owns them).

    Args:
        view_cells, tactile_cells: the sensory cells (:class:`~torchgf.nn.ViewCells`,
            :class:`~torchgf.nn.TactileCells`).
        path_integration: the :class:`~torchgf.nn.IdiotheticPlaceCells`, whose code teaches the
            allothetic synapses.
        place_cells: the :class:`~torchgf.nn.AllotheticPlaceCells`.
        colliculus: the :class:`~torchgf.nn.SuperiorColliculus`.
    """

    def __init__(self, view_cells: nn.Module, tactile_cells: nn.Module, path_integration: nn.Module,
                 place_cells: nn.Module, colliculus: nn.Module) -> None:
        self.view_cells = view_cells
        self.tactile_cells = tactile_cells
        self.path_integration = path_integration
        self.place_cells = place_cells
        self.colliculus = colliculus

    def _teacher(self, position: Tensor) -> Tensor:
        """The idiothetic code at ``position`` ``(B, 2)`` (m) over the place cells' field centres."""
        return F.idiothetic_place_rate(position, self.place_cells.active_centres, self.path_integration.sigma)

    @torch.no_grad()
    def create_place(self, features: Tensor, proximity: Tensor, position: Tensor, tactile: Tensor | None = None) -> None:
        """A new location: one view cell, one tactile cell and one allothetic place cell per
        snapshot (``features (S, D)``, ``proximity (S, 8)``), one idiothetic cell at ``position`` (m).
        ``tactile`` ``(S, D_T)``: what the tactile cells read, when not the proximity itself
        (the allocentric boundary code, :class:`~torchgf.nn.BoundaryVectorCells`)."""
        tactile = proximity if tactile is None else tactile
        self.view_cells.create(features)
        self.tactile_cells.create(tactile)
        vc = self.view_cells(features)
        tc = self.tactile_cells(tactile)
        self.path_integration.create(position)
        self.place_cells.create(vc, tc, position)

    @torch.no_grad()
    def explore_step(self, features: Tensor, proximity: Tensor, brightness: float, position: Tensor,
                     tactile: Tensor | None = None) -> None:
        """Hebbian learning at one exploration step (batch of 1): the allothetic synapses learn
        eq. (2) with the idiothetic code at ``position`` ``(2,)`` (m) as postsynaptic rate, the SC
        creates cells and learns.

        Sensor data enters here: non-finite ``features``, ``proximity`` or ``position`` are
        refused before any weight moves (the populations below do not check the values again).
        ``tactile``: what the tactile cells read, as in :meth:`create_place`.
        """
        tactile = proximity if tactile is None else tactile
        for name, x in (("features", features), ("proximity", proximity), ("position", position), ("tactile", tactile)):
            check_tensor(x, name)
            check_finite(x, name)
        vc = self.view_cells(features)
        tc = self.tactile_cells(tactile)
        self.place_cells.learn_(vc, tc, self._teacher(position[None]))
        self.colliculus.explore(vc[0], tc[0], float(brightness), float(proximity.max()))

    @torch.no_grad()
    def explore_sequence(self, features: Tensor, proximity: Tensor, brightness: Tensor, position: Tensor,
                         new_location: Tensor, snapshot_features: Tensor, snapshot_proximity: Tensor, *,
                         tactile: Tensor | None = None, snapshot_tactile: Tensor | None = None,
                         on_steps: Optional[Callable[[int], object]] = None) -> None:
        """A whole exploration stream of T steps: at each step where ``new_location`` ``(T,)`` is
        true, :meth:`create_place` with the next S snapshots, then :meth:`explore_step`; the same
        cells and weights as that loop, bit for bit.

        Between two new locations the sensory cells and the idiothetic code do not change, so their
        rates are computed for the steps in between at once and the allothetic synapses learn from
        them row by row (:meth:`AllotheticPlaceCells.learn_sequence_
        <torchgf.nn.place_cells.AllotheticPlaceCells.learn_sequence_>`); the superior colliculus, which
        creates cells at any step, explores one step at a time. The stream is checked once, here.

        Args:
            features: ``(T, D)`` Gabor features; proximity: ``(T, 8)`` scaled IR values;
            brightness: ``(T,)`` mean image brightness (all from :meth:`sense`).
            position: ``(T, 2)`` the odometry position (m).
            new_location: ``(T,)`` bool, the steps at which the robot took snapshots.
            snapshot_features, snapshot_proximity: ``(L * S, D)`` and ``(L * S, 8)``, the S
                snapshots of each of the L new locations, in order.
            tactile, snapshot_tactile: ``(T, D_T)`` and ``(L * S, D_T)``, what the tactile cells
                read, when not the proximity itself (both or neither; :meth:`create_place`).
            on_steps: called with the number of steps each stretch explored (a progress bar's update).
        """
        d = self.view_cells.n_inputs
        check_tensor(features, "features", ndim=2, last=d, dims=f"(T, {d})")
        check_tensor(snapshot_features, "snapshot_features", ndim=2, last=d, dims=f"(L * S, {d})")
        if new_location.dtype != torch.bool:
            raise TypeError(f"new_location must be a bool tensor, got {new_location.dtype}")
        t_steps, n_snapshots = features.shape[0], snapshot_features.shape[0]
        check_stream(features=(features, (t_steps, d)), proximity=(proximity, (t_steps, 8)),
                     brightness=(brightness, (t_steps,)), position=(position, (t_steps, 2)),
                     new_location=(new_location, (t_steps,)), snapshot_features=(snapshot_features, (n_snapshots, d)),
                     snapshot_proximity=(snapshot_proximity, (n_snapshots, 8)))
        if (tactile is None) != (snapshot_tactile is None):
            raise ValueError("tactile and snapshot_tactile must be given together (or neither: the tactile cells "
                             "then read the proximity)")
        if tactile is None:
            tactile, snapshot_tactile = proximity, snapshot_proximity
        else:
            dt = self.tactile_cells.n_inputs
            check_stream(tactile=(tactile, (t_steps, dt)), snapshot_tactile=(snapshot_tactile, (n_snapshots, dt)))
        starts = new_location.nonzero().flatten().tolist()
        if starts and n_snapshots % len(starts):
            raise ValueError(f"{n_snapshots} snapshots do not split evenly over the {len(starts)} new locations")
        per_place = n_snapshots // len(starts) if starts else 0
        bright, strongest = brightness.tolist(), proximity.amax(-1).tolist()
        bounds = sorted({0, t_steps, *starts, *range(0, t_steps, EXPLORE_ROWS)})
        snap, new = 0, set(starts)
        for a, b in zip(bounds[:-1], bounds[1:]):
            if a in new:
                self.create_place(snapshot_features[snap:snap + per_place], snapshot_proximity[snap:snap + per_place],
                                  position[a], snapshot_tactile[snap:snap + per_place])
                snap += per_place
            vc = self.view_cells(features[a:b])
            tc = self.tactile_cells(tactile[a:b])
            self.place_cells.learn_sequence_(vc, tc, self._teacher(position[a:b]))
            for i in range(b - a):
                self.colliculus.explore(vc[i], tc[i], bright[a + i], strongest[a + i])
            if on_steps is not None:
                on_steps(b - a)
