"""The spatial-learning model of Strösslin et al. 2002 (Fig. 1) as one Module.

View and tactile cells (eq. 1), the superior colliculus (eqs. 3, 4), allothetic and idiothetic
place cells (eqs. 3, 5), the gating network and its reward (eqs. 2, 6). The model is usable
without the simulator: :meth:`SpatialLearningModel.sense` takes camera images and IR readings,
:meth:`SpatialLearningModel.step` their features. All learned state is in buffers, so
``state_dict`` round-trips the grown populations.
"""

from __future__ import annotations

import inspect
from typing import NamedTuple, Optional, Sequence

import torch
from torch import Tensor, nn

import warnings

from torchgf._checks import MAX_CAPACITY, MAX_IMAGE_SIDE, check_finite, check_number, check_size, check_stream, check_tensor
from torchgf.functional.gating import _gating_reward, _path_integration_agreement, calibrated_reward_constants
from torchgf.functional.place_cells import _allothetic_place_rate, _own_scale, _place_code_readout
from torchgf.models.spatial_exploration import Exploration
from torchgf.nn.gating import GatingNetwork, PlaceCodeReward, gating_inputs, path_integration_agreement
from torchgf.nn.hebbian import FusedWeightedMean
from torchgf.functional import place_cells as F
from torchgf.nn.boundary_cells import AllocentricTactileCells, BoundaryVectorCells
from torchgf.nn.place_cells import AllotheticPlaceCells, IdiotheticPlaceCells
from torchgf.nn.sensory_cells import TactileCells, ViewCells, scale_proximity
from torchgf.nn.superior_colliculus import SuperiorColliculus, multimodal_rate
from torchgf.vision.gabor import GaborFilterBank

__all__ = ["QUALITY_SIGNALS", "SpatialLearningModel", "StepOutput", "TACTILE_CODINGS"]

#: The place-code quality signals the gate learner can be rewarded with (``quality=``).
QUALITY_SIGNALS = ("place_code", "path_integration")
#: What the tactile cells read (``tactile=``): the eight scaled IR values (the paper's) or their
#: allocentric boundary code (:class:`~torchgf.nn.BoundaryVectorCells`, beyond the paper).
TACTILE_CODINGS = ("egocentric", "allocentric")


def _default(module: type, name: str):
    """The default of ``module``'s constructor argument ``name``: each default is written once."""
    return inspect.signature(module).parameters[name].default


#: How eq. (5) combines the modalities (:class:`SpatialLearningModel`'s ``combination``).
COMBINATIONS = ("sum", "normalised")


class StepOutput(NamedTuple):
    """One model step: the gating inputs ``(B, 5)``, the gates ``(B, 2)`` and the place cells'
    visual and tactile terms of eq. (5), each ``(B, N)``."""

    inputs: Tensor
    gates: Tensor
    visual_term: Tensor
    tactile_term: Tensor


def _deprecated(old: str, new: str) -> None:
    warnings.warn(f"SpatialLearningModel.{old} is deprecated and will be removed in the next release; use "
                  f"SpatialLearningModel.{new}", DeprecationWarning, stacklevel=3)


class SpatialLearningModel(nn.Module):
    r"""View and tactile cells, the superior colliculus, allothetic and idiothetic place cells,
    the gating network and its reward (Fig. 1 of Strösslin et al. 2002). The exploration that
    grows the populations (:meth:`create_place`, :meth:`explore_step`, :meth:`explore_sequence`) is
    an :class:`~torchgf.models.spatial_exploration.Exploration` the model holds (:attr:`exploration`).

    Learning follows torchgf's verb family (:mod:`torchgf.nn`): :meth:`learn_` is one in-place
    gate-learning step from sensory data, :meth:`learn_from_` the same step from a :meth:`step`
    output, :meth:`learn_sequence_` one step per row of a stream.

    Choices the paper leaves open, one sentence each with its measured reason:

    - One allothetic place cell per snapshot (``views_per_place`` direction-specific cells per
      location sharing its centre): a 60 degree camera's view cells are tuned to a heading, and a
      place cell averaging (eq. 3) over all 24 headings would see at most one at a time, its visual
      term peaking near 1/24 against a tactile term of 1.
    - ``code_threshold``: spread and population vector use the activity above half the peak; with
      1600 place cells the low-level activity of the rest would dominate both.
    - ``gate_baseline="unperturbed"``: eq. (6) varies far more from place to place than with the
      exploratory noise, and a running mean removes none of that.
    - ``gate_post``, ``gate_gain``, ``gate_initial_weight``: see
      :class:`~torchgf.nn.gating.GatingNetwork`.
    - ``quality="path_integration"`` (beyond the paper): eq. (6) rewards a compact code at the
      right activity, not an accurate one; agreement with the path-integration code rates accuracy.
    - ``combination="normalised"`` (beyond the paper): at the dark border the allocentric touch
      term's half-peak set is a median of 3 cells and the failed vision term's 204, at 2.6 times
      touch's peak, so in eq. (5)'s sum any vision share takes the read-out's set from touch
      (``scripts/gating_study.py read-out``); read on its own scale first, each modality is one
      estimate and the gates weigh the two.

    Args:
        image_height, image_width: the camera image size (px).
        gabor_wavelengths, gabor_orientations, gabor_stride, gabor_pool: the Gabor bank
            (:class:`~torchgf.vision.gabor.GaborFilterBank`; px, count, px, grid points).
        view_sigma: eq. (1) for view cells, in Gabor-magnitude units of the camera's image.
        tactile_sigma: eq. (1) for tactile cells, in scaled-proximity units (``tactile="egocentric"``).
        tactile: what the tactile cells read: ``"egocentric"`` (the paper's: the eight scaled IR
            values) or ``"allocentric"`` (beyond the paper: the rates of
            :class:`~torchgf.nn.BoundaryVectorCells`, the contacts turned allocentric by a gain
            field with the odometry heading; :meth:`step` and :meth:`explore_sequence` then need
            the heading). The rest of the model is the same.
        allocentric_tactile_sigma: eq. (1) for tactile cells with ``tactile="allocentric"``, in
            boundary-vector-cell rate units (:class:`~torchgf.nn.AllocentricTactileCells`).
        sc_visual_threshold, sc_tactile_threshold, sc_novelty_threshold, sc_k, sc_fan_in, sc_multimodal_fan_in, sc_lr:
            the superior colliculus
            (:class:`~torchgf.nn.superior_colliculus.SuperiorColliculus`).
        place_sigma: the idiothetic field width (m).
        place_creation_threshold: a location is new when no idiothetic cell fires above this.
        place_fan_in: view (and tactile) cells per allothetic place cell.
        place_min_rate: only sensory cells firing above this at creation connect.
        place_lr: eq. (2) for the allothetic synapses during exploration.
        code_threshold: spread (eq. 6) and population vector use the activity above this
            fraction of the peak.
        combination: how eq. (5) combines the two modalities: ``"sum"`` (the paper's: the gated
            sum of the terms, read out above ``code_threshold`` of its peak) or ``"normalised"``
            (each term first read on its own scale: the part above ``code_threshold`` of its own
            peak, divided by its sum, so that each modality's term is a unit mass over the cells
            and the read-out's population vector, taken over the whole gated sum, is the
            gate-weighted mean of the two modalities' own population vectors; eq. 6's activity
            then rates the gates' sum).
        gate_initial_weight, gate_gain, gate_lr, gate_exploration_std, gate_post, gate_baseline_rate, max_gate:
            the gating network
            (:class:`~torchgf.nn.gating.GatingNetwork`).
        gate_decay, gate_min_weight, gate_max_weight: the gating network's ``decay``,
            ``min_weight`` and ``max_weight``.
        gate_baseline: ``"unperturbed"`` (the reward of the noise-free gates at the same step is
            subtracted) or ``"running"`` (the network's running mean).
        quality: the gate learner's quality signal: ``"place_code"`` (eq. 6, the paper's) or
            ``"path_integration"`` (:func:`~torchgf.functional.gating.path_integration_agreement`
            with the idiothetic code; :meth:`learn_` then needs the odometry position).
        sigma_opt, sigma_size, d_size, act_opt, sigma_act, d_act: the constants of eq. (6);
            ``None``: calibrated against the idiothetic code by :meth:`calibrate_reward`.
        capacity: cells preallocated per growing population.
    """

    def __init__(self, image_height: int, image_width: int, *,
                 gabor_wavelengths: Sequence[float] = _default(GaborFilterBank, "wavelengths"),
                 gabor_orientations: int = _default(GaborFilterBank, "n_orientations"),
                 gabor_stride: int = _default(GaborFilterBank, "stride"),
                 gabor_pool: int = _default(GaborFilterBank, "pool"),
                 view_sigma: float = _default(ViewCells, "sigma"),
                 tactile_sigma: float = _default(TactileCells, "sigma"),
                 tactile: str = "egocentric",
                 allocentric_tactile_sigma: float = _default(AllocentricTactileCells, "sigma"),
                 sc_visual_threshold: float = _default(SuperiorColliculus, "visual_threshold"),
                 sc_tactile_threshold: float = _default(SuperiorColliculus, "tactile_threshold"),
                 sc_novelty_threshold: float = _default(SuperiorColliculus, "novelty_threshold"),
                 sc_k: float = _default(SuperiorColliculus, "k"),
                 sc_fan_in: int = _default(SuperiorColliculus, "unimodal_fan_in"),
                 sc_multimodal_fan_in: int = _default(SuperiorColliculus, "multimodal_fan_in"),
                 sc_lr: float = _default(SuperiorColliculus, "lr"),
                 place_sigma: float = _default(IdiotheticPlaceCells, "sigma"),
                 place_creation_threshold: float = _default(IdiotheticPlaceCells, "creation_threshold"),
                 place_fan_in: int = _default(AllotheticPlaceCells, "visual_fan_in"),
                 place_min_rate: float = _default(AllotheticPlaceCells, "min_rate"),
                 place_lr: float = _default(AllotheticPlaceCells, "lr"),
                 code_threshold: float = 0.5,
                 combination: str = "sum",
                 gate_initial_weight: float = _default(GatingNetwork, "initial_weight"),
                 gate_gain: float = _default(GatingNetwork, "gain"),
                 gate_lr: float = _default(GatingNetwork, "lr"),
                 gate_exploration_std: float = _default(GatingNetwork, "exploration_std"),
                 gate_post: str = _default(GatingNetwork, "post"),
                 gate_baseline: str = "unperturbed",
                 gate_baseline_rate: float = _default(GatingNetwork, "baseline_rate"),
                 max_gate: float = _default(GatingNetwork, "max_gate"),
                 gate_decay: str = _default(GatingNetwork, "decay"),
                 gate_min_weight: float = _default(GatingNetwork, "min_weight"),
                 gate_max_weight: float = _default(GatingNetwork, "max_weight"),
                 quality: str = "place_code",
                 sigma_opt: Optional[float] = None, sigma_size: Optional[float] = None,
                 d_size: Optional[float] = None, act_opt: Optional[float] = None,
                 sigma_act: Optional[float] = None, d_act: float = _default(PlaceCodeReward, "d_act"),
                 capacity: int = 256, device=None) -> None:
        super().__init__()
        check_size(image_height, "image_height", MAX_IMAGE_SIDE, unit="px")
        check_size(image_width, "image_width", MAX_IMAGE_SIDE, unit="px")
        check_size(capacity, "capacity", MAX_CAPACITY)
        check_number(place_sigma, "place_sigma", low=0.0, low_open=True)
        check_number(code_threshold, "code_threshold", low=0.0, high=1.0, high_open=True)
        if gate_baseline not in ("unperturbed", "running"):
            raise ValueError(f"gate_baseline must be 'unperturbed' or 'running', got {gate_baseline!r}")
        if quality not in QUALITY_SIGNALS:
            raise ValueError(f"quality must be one of {QUALITY_SIGNALS}, got {quality!r}")
        self.quality = quality
        if tactile not in TACTILE_CODINGS:
            raise ValueError(f"tactile must be one of {TACTILE_CODINGS}, got {tactile!r}")
        self.tactile = tactile
        self.code_threshold = float(code_threshold)
        if combination not in COMBINATIONS:
            raise ValueError(f"combination must be one of {COMBINATIONS}, got {combination!r}")
        self.combination = combination
        # the allothetic code's read-out threshold: the terms of "normalised" are read already
        self.readout_threshold = self.code_threshold if combination == "sum" else 0.0
        self.unperturbed_baseline = gate_baseline == "unperturbed"
        self.place_sigma = float(place_sigma)
        self.reward_overrides = {"sigma_opt": sigma_opt, "sigma_size": sigma_size, "d_size": d_size,
                                 "act_opt": act_opt, "sigma_act": sigma_act, "d_act": d_act}
        self.gabor = GaborFilterBank(tuple(float(w) for w in gabor_wavelengths), gabor_orientations, gabor_stride,
                                     gabor_pool, device=device)
        n_features = self.gabor.n_features(image_height, image_width)
        self.view_cells = ViewCells(n_features, view_sigma, capacity=capacity, device=device)
        if tactile == "allocentric":
            self.boundary_cells = BoundaryVectorCells(device=device)
            self.tactile_cells = AllocentricTactileCells(self.boundary_cells.n_cells, allocentric_tactile_sigma,
                                                         capacity=capacity, device=device)
        else:
            self.boundary_cells = None
            self.tactile_cells = TactileCells(tactile_sigma, capacity=capacity, device=device)
        self.colliculus = SuperiorColliculus(sc_visual_threshold, sc_tactile_threshold, sc_novelty_threshold, sc_k,
                                             sc_fan_in, sc_multimodal_fan_in, sc_lr, device=device)
        self.place_cells = AllotheticPlaceCells(place_fan_in, place_fan_in, place_min_rate, place_lr,
                                                capacity=capacity, device=device)
        self.path_integration = IdiotheticPlaceCells(place_sigma, place_creation_threshold, device=device)
        self.gating = GatingNetwork(initial_weight=gate_initial_weight, gain=gate_gain, lr=gate_lr,
                                    exploration_std=gate_exploration_std, max_gate=max_gate, post=gate_post,
                                    baseline_rate=gate_baseline_rate, decay=gate_decay, min_weight=gate_min_weight,
                                    max_weight=gate_max_weight, device=device)
        self.reward = PlaceCodeReward()
        sc = self.colliculus
        # eq. (3) of the UV, UT and place-cell synapses in one gather, then of the MM cells' inputs
        self.sensory_readout = FusedWeightedMean(
            [sc.unimodal_visual.synapses, sc.unimodal_tactile.synapses, self.place_cells.visual,
             self.place_cells.tactile], [0, 1, 0, 1])
        self.unimodal_readout = FusedWeightedMean([sc.multimodal.visual, sc.multimodal.tactile], [0, 1])
        self.exploration = Exploration(self.view_cells, self.tactile_cells, self.path_integration, self.place_cells,
                                       self.colliculus)

    def reset_state(self) -> None:
        """Forget every cell and reset the gating network (the reward constants stay)."""
        for module in (self.view_cells, self.tactile_cells, self.colliculus, self.place_cells,
                       self.path_integration, self.gating):
            module.reset_state()

    # -- exploration (phase 1): the populations grow ------------------------------------------
    def create_place(self, features: Tensor, proximity: Tensor, position: Tensor, heading: Tensor | None = None) -> None:
        """:meth:`Exploration.create_place <torchgf.models.spatial_exploration.Exploration.create_place>`
        (``heading`` ``(S,)``, rad: each snapshot's, for ``tactile="allocentric"``)."""
        self.exploration.create_place(features, proximity, position, self._allocentric_input(proximity, heading))

    def explore_step(self, features: Tensor, proximity: Tensor, brightness: float, position: Tensor,
                     heading: Tensor | None = None) -> None:
        """:meth:`Exploration.explore_step <torchgf.models.spatial_exploration.Exploration.explore_step>`
        (``proximity`` ``(1, 8)`` and ``heading`` ``(1,)``, rad, for ``tactile="allocentric"``)."""
        self.exploration.explore_step(features, proximity, brightness, position,
                                      self._allocentric_input(proximity, heading))

    def explore_sequence(self, features: Tensor, proximity: Tensor, brightness: Tensor, position: Tensor,
                         new_location: Tensor, snapshot_features: Tensor, snapshot_proximity: Tensor, *,
                         heading: Tensor | None = None, snapshot_heading: Tensor | None = None,
                         on_steps=None) -> None:
        """:meth:`Exploration.explore_sequence <torchgf.models.spatial_exploration.Exploration.explore_sequence>`;
        ``heading`` ``(T,)`` and ``snapshot_heading`` ``(L * S,)`` (rad, the odometry's) for
        ``tactile="allocentric"``."""
        self.exploration.explore_sequence(features, proximity, brightness, position, new_location, snapshot_features,
                                          snapshot_proximity, tactile=self._allocentric_input(proximity, heading),
                                          snapshot_tactile=self._allocentric_input(snapshot_proximity, snapshot_heading),
                                          on_steps=on_steps)

    # -- the tactile cells' input ----------------------------------------------------------------
    def tactile_input(self, proximity: Tensor, heading: Tensor | None = None) -> Tensor:
        """What the tactile cells read: the scaled proximity ``(B, 8)`` itself
        (``tactile="egocentric"``; ``heading`` unused) or the rates ``(B, 80)`` of the
        boundary-vector cells at the heading ``(B,)`` (rad, the odometry's; ``"allocentric"``).

        The heading enters the model here: a missing or non-finite one is refused.
        """
        allocentric = self._allocentric_input(proximity, heading)
        return proximity if allocentric is None else allocentric

    def _allocentric_input(self, proximity: Tensor, heading: Tensor | None) -> Tensor | None:
        if self.boundary_cells is None:
            return None
        if heading is None:
            raise ValueError("tactile='allocentric' needs the heading (B,) (rad, the odometry's) of each sample")
        check_tensor(heading, "heading", ndim=1, dims=f"({proximity.shape[0] if proximity.ndim else 'B'},)")
        check_finite(heading, "heading")
        return self.boundary_cells(proximity, heading.to(proximity.device))

    # -- sensing ---------------------------------------------------------------------------------
    def sense(self, images: Tensor, ir: Tensor) -> tuple[Tensor, Tensor, Tensor]:
        """Images ``(B, H, W)`` (brightness in ``[0, 1]``) and IR readings ``(B, 8)`` -> Gabor
        features ``(B, D)``, scaled proximity ``(B, 8)`` and mean brightness ``(B,)``.

        Sensor data enters the model here: non-finite images or readings are refused.
        """
        check_tensor(images, "images", ndim=3, dims="(B, H, W)")
        check_tensor(ir, "ir", ndim=2, last=8, dims=f"({images.shape[0]}, 8)")
        check_finite(images, "images")
        dev = self.gabor.kernels.device
        images = images.to(dev)
        brightness = images.flatten(1).mean(-1)
        return self.gabor.features(images), scale_proximity(ir.to(dev)), brightness

    # -- localisation ----------------------------------------------------------------------------
    def _check_sensory(self, features: Tensor, proximity: Tensor, brightness: Tensor) -> None:
        """Shapes only (the values were checked where they entered, in :meth:`sense`)."""
        b = features.shape[0] if features.ndim == 2 else -1
        check_tensor(features, "features", ndim=2, last=self.view_cells.n_inputs, dims=f"(B, {self.view_cells.n_inputs})")
        check_tensor(proximity, "proximity", ndim=2, last=8, dims=f"({b}, 8)")
        check_tensor(brightness, "brightness", ndim=1, dims=f"({b},)")
        if proximity.shape[0] != b or brightness.shape[0] != b:
            raise ValueError(f"features, proximity and brightness must share the batch size, got "
                             f"{tuple(features.shape)}, {tuple(proximity.shape)} and {tuple(brightness.shape)}")

    def step(self, features: Tensor, proximity: Tensor, brightness: Tensor, heading: Tensor | None = None) -> StepOutput:
        """Sensory cells -> SC -> gating inputs and gates; the place cells' visual and tactile terms.

        Args:
            features: ``(B, D)`` Gabor features; proximity: ``(B, 8)`` scaled IR values;
            brightness: ``(B,)`` mean image brightness (all from :meth:`sense`).
            heading: ``(B,)`` the odometry heading (rad); needed for ``tactile="allocentric"``
                (:meth:`tactile_input`).
        """
        self._check_sensory(features, proximity, brightness)
        vc = self.view_cells(features)
        tc = self.tactile_cells(self.tactile_input(proximity, heading))
        uv, ut, visual, tactile = self.sensory_readout([vc, tc])
        mm = multimodal_rate(*self.unimodal_readout([uv, ut]), self.colliculus.multimodal.k)
        inputs = gating_inputs(uv, ut, mm, brightness, proximity)
        if self.combination == "normalised":
            visual, tactile = _own_scale(visual, self.code_threshold), _own_scale(tactile, self.code_threshold)
        return StepOutput(inputs, self.gating(inputs), visual, tactile)

    def place_code(self, out: StepOutput, gates: Tensor) -> Tensor:
        """Eq. (5) with the given gates ``(B, 2)`` or ``(2,)``: ``(B, N)``."""
        return F.allothetic_place_rate(out.visual_term, out.tactile_term, gates)

    def decode(self, rates: Tensor) -> Tensor:
        """The population vector ``(B, 2)`` (m) of place-cell ``rates`` ``(B, N)``."""
        return self.place_cells.decode(rates, self.readout_threshold)

    def code_reward(self, rates: Tensor) -> Tensor:
        """Eq. (6) for place-cell ``rates`` ``(B, N)``: ``(B,)``."""
        _, spread, activity = self.place_cells.readout(rates, self.readout_threshold)
        return self.reward(spread, activity)

    def code_quality(self, rates: Tensor, position: Tensor | None = None) -> Tensor:
        """The quality signal ``quality`` of place-cell ``rates`` ``(B, N)``: ``(B,)``.

        ``"place_code"``: eq. (6). ``"path_integration"``:
        :func:`~torchgf.functional.gating.path_integration_agreement` of the code's population
        vector with that of the idiothetic code at the odometry ``position`` ``(B, 2)`` (m), in
        idiothetic field widths.
        """
        if self.quality == "place_code":
            return self.code_reward(rates)
        if position is None:
            raise ValueError("quality='path_integration' needs the odometry position (B, 2) of each sample")
        check_tensor(position, "position", ndim=2, last=2, dims=f"({rates.shape[0]}, 2)")
        allothetic = self.place_cells.readout(rates, self.readout_threshold)[0]
        return path_integration_agreement(allothetic, self._idiothetic_position(position, rates.dtype),
                                          self.path_integration.sigma)

    def _idiothetic_position(self, position: Tensor, dtype: torch.dtype) -> Tensor:
        centres = self.path_integration.active_centres
        idiothetic = F.population_vector(self.path_integration(position.to(centres.device)), centres,
                                         threshold=self.code_threshold)
        return idiothetic.to(dtype)

    def _quality(self, code: Tensor, position: Tensor | None) -> Tensor:
        """:meth:`code_quality` without its shape checks, for the rows of a checked sequence."""
        position_code, spread, activity = _place_code_readout(code, self.place_cells.moments, self.readout_threshold)
        if self.quality == "place_code":
            return _gating_reward(spread, activity, **self.reward.constants)
        return _path_integration_agreement(position_code, self._idiothetic_position(position, code.dtype),
                                           self.path_integration.sigma)

    # -- gate learning (phase 2): torchgf's learning verbs -----------------------------------
    @torch.no_grad()
    def learn_(self, features: Tensor, proximity: Tensor, brightness: Tensor, generator: torch.Generator | None = None,
               position: Tensor | None = None, heading: Tensor | None = None) -> tuple[Tensor, Tensor, Tensor]:
        """One gate-learning step, in place: gates + exploration -> place code -> quality ->
        Hebbian update of the gating network.

        Args:
            features, proximity, brightness: as in :meth:`step`.
            generator: the exploration noise's generator.
            position: ``(B, 2)`` the odometry position (m); needed for ``quality="path_integration"``.
            heading: ``(B,)`` the odometry heading (rad); needed for ``tactile="allocentric"``.
        Returns:
            the noise-free gates ``(B, 2)``, the emitted gates and the quality signals ``(B,)``.
        """
        return self.learn_from_(self.step(features, proximity, brightness, heading), generator, position)

    @torch.no_grad()
    def learn_from_(self, out: StepOutput, generator: torch.Generator | None = None,
                    position: Tensor | None = None) -> tuple[Tensor, Tensor, Tensor]:
        """The gate-learning half of :meth:`learn_` for a :meth:`step` output ``out``.

        While the gates learn nothing else does, so ``out`` may come from one batched :meth:`step`
        over a whole stream, sliced per time step: its gates are recomputed here from its inputs with
        the current weights (the gates must learn one step at a time; :meth:`learn_sequence_` does that).
        """
        gates = self.gating(out.inputs)
        emitted = self.gating.explore(gates, generator)
        if self.unperturbed_baseline:  # rate both codes in one read-out: exploration's rows, then the noise-free ones
            b = emitted.shape[0]
            code = F.allothetic_place_rate(out.visual_term.repeat(2, 1), out.tactile_term.repeat(2, 1),
                                           torch.cat([emitted, gates]))
            both = self.code_quality(code, None if position is None else position.repeat(2, 1))
            reward, baseline = both[:b], both[b:]
        else:
            code = F.allothetic_place_rate(out.visual_term, out.tactile_term, emitted)
            reward, baseline = self.code_quality(code, position), None
        self.gating.learn_(out.inputs, emitted, reward, gates, baseline)
        return gates, emitted, reward

    @torch.no_grad()
    def learn_sequence_(self, out: StepOutput, generator: torch.Generator | None = None,
                        position: Tensor | None = None) -> tuple[Tensor, Tensor, Tensor]:
        """:meth:`learn_from_` for each row of ``out`` in turn, ``(T, ...)``, one update per row
        (``position``: ``(T, 2)``, m); returns the stacked gates ``(T, 2)``, emitted gates and
        quality signals ``(T,)``.

        The same updates as calling :meth:`learn_from_` row by row, bit for bit
        (:meth:`GatingNetwork.learn_sequence_ <torchgf.nn.gating.GatingNetwork.learn_sequence_>`).
        The sequence is checked once here (shapes, devices, finite values), so the rows run
        unchecked; a sequence that would leave a non-finite weight is refused as a whole. The rows
        that the unperturbed baseline rates twice are laid out once for the whole sequence.
        """
        inputs, visual, tactile = out.inputs, out.visual_term, out.tactile_term
        t_steps, n = inputs.shape[0] if inputs.ndim else -1, self.place_cells.n_cells
        if self.quality == "path_integration" and position is None:
            raise ValueError("quality='path_integration' needs the odometry position (T, 2) of each sample")
        check_stream(**{"out.inputs": (inputs, (t_steps, self.gating.n_inputs)), "out.visual_term": (visual, (t_steps, n)),
                        "out.tactile_term": (tactile, (t_steps, n)), "position": (position, (t_steps, 2))})
        dtype = self.gating.weight.dtype
        for name, term in (("out.visual_term", visual), ("out.tactile_term", tactile)):
            if term.dtype != dtype or term.device != inputs.device:
                raise ValueError(f"{name} must be {dtype} on {inputs.device}, got {term.dtype} on {term.device}")
        self.gating(inputs[:1])  # the device and dtype of the inputs, checked by the network
        if t_steps == 0:
            return tuple(out.gates[:0] for _ in range(2)) + (out.gates.new_zeros(0),)
        k = 2 if self.unperturbed_baseline else 1
        if self.unperturbed_baseline:  # row t of the sequence at rows 2t and 2t + 1
            visual, tactile = visual.repeat_interleave(2, 0), tactile.repeat_interleave(2, 0)
            position = None if position is None else position.repeat_interleave(2, 0)

        def rate(t: int, emitted: Tensor, gates: Tensor) -> tuple[Tensor, Tensor | None]:
            rows = slice(k * t, k * t + k)
            pos = None if position is None else position[rows]
            if self.unperturbed_baseline:
                both = self._quality(_allothetic_place_rate(visual[rows], tactile[rows], torch.cat([emitted, gates])),
                                     pos)
                return both[:1], both[1:]
            return self._quality(_allothetic_place_rate(visual[rows], tactile[rows], emitted), pos), None

        return self.gating.learn_sequence_(inputs.to(dtype), rate, generator)

    # -- deprecated names (one release) ----------------------------------------------------------
    def learning_step(self, features: Tensor, proximity: Tensor, brightness: Tensor,
                      generator: torch.Generator | None = None, position: Tensor | None = None
                      ) -> tuple[Tensor, Tensor, Tensor]:
        """Deprecated alias of :meth:`learn_`."""
        _deprecated("learning_step", "learn_")
        return self.learn_(features, proximity, brightness, generator, position)

    def learn_from(self, out: StepOutput, generator: torch.Generator | None = None,
                   position: Tensor | None = None) -> tuple[Tensor, Tensor, Tensor]:
        """Deprecated alias of :meth:`learn_from_`."""
        _deprecated("learn_from", "learn_from_")
        return self.learn_from_(out, generator, position)

    def learn_sequence(self, out: StepOutput, generator: torch.Generator | None = None,
                       position: Tensor | None = None) -> tuple[Tensor, Tensor, Tensor]:
        """Deprecated alias of :meth:`learn_sequence_`."""
        _deprecated("learn_sequence", "learn_sequence_")
        return self.learn_sequence_(out, generator, position)

    # -- calibration of eq. (6) ------------------------------------------------------------------
    @torch.no_grad()
    def calibrate_reward(self, positions: Tensor) -> dict:
        """Set the constants of eq. (6) from the idiothetic code at ``positions`` ``(T, 2)`` (m)
        and return them (:func:`~torchgf.functional.gating.calibrated_reward_constants`); the
        constants given to the constructor win."""
        centres = self.path_integration.active_centres
        given = {k: v for k, v in self.reward_overrides.items() if v is not None}
        constants = calibrated_reward_constants(self.path_integration(positions.to(centres.device)), centres,
                                                self.place_cells.active_centres, threshold=self.code_threshold,
                                                **given)
        self.reward = PlaceCodeReward(**{k: v for k, v in constants.items() if k != "uniform_spread"})
        return constants
