"""Phase 1 of the Strösslin et al. 2002 model: exploration, which grows the populations of
:class:`~torchgf.models.SpatialLearningModel` (which inherits :class:`Exploration`).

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
from torch import Tensor

from torchgf.functional import place_cells as F
from torchgf._checks import check_finite, check_stream, check_tensor

__all__ = ["EXPLORE_ROWS", "Exploration"]

#: The most exploration steps :meth:`Exploration.explore_sequence` rates at once: the rates at
#: 64 steps' place-cell synapses (1584 cells x 8) are 3 MiB and stay in cache.
EXPLORE_ROWS = 64


class Exploration:
    """The exploration methods :class:`~torchgf.models.SpatialLearningModel` inherits: they grow
    and teach its populations through their public methods (the class holds no state of its own)."""

    @torch.no_grad()
    def create_place(self, features: Tensor, proximity: Tensor, position: Tensor) -> None:
        """A new location: one view cell, one tactile cell and one allothetic place cell per
        snapshot (``features (S, D)``, ``proximity (S, 8)``), one idiothetic cell at ``position`` (m)."""
        self.view_cells.create(features)
        self.tactile_cells.create(proximity)
        vc = self.view_cells(features)
        tc = self.tactile_cells(proximity)
        self.path_integration.create(position)
        self.place_cells.create(vc, tc, position)

    @torch.no_grad()
    def explore_step(self, features: Tensor, proximity: Tensor, brightness: float, position: Tensor, *,
                     check: bool = True) -> None:
        """Hebbian learning at one exploration step (batch of 1): the allothetic synapses learn
        eq. (2) with the idiothetic code at ``position`` ``(2,)`` (m) as postsynaptic rate, the SC
        creates cells and learns.

        Non-finite ``features``, ``proximity`` or ``position`` are refused before any weight moves,
        once here (the populations below do not check again); ``check=False`` skips that for a
        caller that checked the whole stream at once.
        """
        if check:
            for name, x in (("features", features), ("proximity", proximity), ("position", position)):
                check_finite(x, name)
        vc = self.view_cells(features)
        tc = self.tactile_cells(proximity)
        post = F.idiothetic_place_rate(position[None], self.place_cells.active_centres, self.place_sigma)
        self.place_cells.learn_(vc, tc, post, check=False)
        self.colliculus.explore(vc[0], tc[0], float(brightness), float(proximity.max()), check=False)

    @torch.no_grad()
    def explore_sequence(self, features: Tensor, proximity: Tensor, brightness: Tensor, position: Tensor,
                         new_location: Tensor, snapshot_features: Tensor, snapshot_proximity: Tensor, *,
                         on_steps: Optional[Callable[[int], object]] = None) -> None:
        """A whole exploration stream of T steps: at each step where ``new_location`` ``(T,)`` is
        true, :meth:`create_place` with the next S snapshots, then :meth:`explore_step`; the same
        cells and weights as that loop, bit for bit.

        Between two new locations the sensory cells and the idiothetic code do not change, so their
        rates are computed for the steps in between at once and the allothetic synapses learn from
        them row by row (:meth:`AllotheticPlaceCells.learn_rows_
        <torchgf.nn.place_cells.AllotheticPlaceCells.learn_rows_>`); the superior colliculus, which
        creates cells at any step, explores one step at a time. The stream is checked once, here.

        Args:
            features: ``(T, D)`` Gabor features; proximity: ``(T, 8)`` scaled IR values;
            brightness: ``(T,)`` mean image brightness (all from :meth:`sense`).
            position: ``(T, 2)`` the odometry position (m).
            new_location: ``(T,)`` bool, the steps at which the robot took snapshots.
            snapshot_features, snapshot_proximity: ``(L * S, D)`` and ``(L * S, 8)``, the S
                snapshots of each of the L new locations, in order.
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
                                  position[a])
                snap += per_place
            vc = self.view_cells(features[a:b])
            tc = self.tactile_cells(proximity[a:b])
            post = F.idiothetic_place_rate(position[a:b], self.place_cells.active_centres, self.place_sigma)
            self.place_cells.learn_rows_(vc, tc, post)
            for i in range(b - a):
                self.colliculus.explore(vc[i], tc[i], bright[a + i], strongest[a + i], check=False)
            if on_steps is not None:
                on_steps(b - a)
