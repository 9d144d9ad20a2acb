"""The world, the body-schema model and vision of Pugach et al. 2019's three experiments, built
from their configs, and the settings of the learning protocol (touch events gate HE's learning,
section 3.1).

The world and the model are nodes generated from their constructors' signatures: every value that
runs is in the config (``torchgf --cfg job``); the seed and the sizes that come from the world are
given at run time.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, field
from typing import Any, Optional

from hydra_zen import builds, instantiate

from torchgf.models.body_schema import BodySchema
from torchgf.sim.jaco.world import JacoSkinWorld
from torchgf.vision.color import locate_target

__all__ = ["EVAL_ANGLES_DEG", "LearningSettings", "ModelConfig", "SweepExperiment", "VisionConfig", "WorldConfig",
           "make_locator", "make_model", "make_world", "touch_threshold"]

EVAL_ANGLES_DEG = [20.0, 50.0, 70.0, 100.0]

WorldConfig = builds(JacoSkinWorld, populate_full_signature=True, zen_exclude=("seed",))
ModelConfig = builds(BodySchema, populate_full_signature=True, zen_partial=True,
                     zen_exclude=("n_taxels", "height", "width", "touch_threshold", "device", "dtype"))
# vision (TE's target locator): part of the config, so that the learned HE's cache key follows its settings
VisionConfig = builds(locate_target, populate_full_signature=True, zen_partial=True, zen_exclude=("rgb", "colour"))


@dataclass
class LearningSettings:
    n_events: int = 6000  # events of the learning stream
    p_touch: float = 0.5  # the fraction of events in which the target touches the skin
    batch_size: int = 16  # events per SGD step (each event's update is its own, summed)
    touch_max_phi_deg: float = 50.0  # touch only taxels whose normal is within this of the camera's:
    # a ball touching there is seen inside the sleeve's silhouette (at 45 degrees, on its edge)
    touch_threshold: Optional[float] = None  # None: the skin's, from its noise (Skin.touch_threshold)
    false_touch_rate: float = 0.01  # the rate of no-contact readings read as a touch that sets it
    teaching: str = "target_centre"  # where HE is taught a touch was seen: the paper's target_centre, or
    # contact_point (torchgf.experiments.teaching_signal)
    eval_every: int = 200  # events between two measurements of the body schema's IoU
    eval_angles_deg: list = field(default_factory=lambda: list(EVAL_ANGLES_DEG))
    compare_ungated: bool = True  # also learn without the touch gate from the same stream
    ungated_lrs: list = field(default_factory=lambda: [0.01, 0.002, 0.0005])  # the ungated learner's best is kept
    compare_factored: bool = True  # also learn a factored-mode HE from the same stream
    factored_lr: float = 0.1


@dataclass
class SweepExperiment:
    """The settings shared by Experiments 2 and 3: the world, the model and a learning phase
    without the comparisons of Experiment 1, whose result is reused when it was learned before."""

    world: Any = field(default_factory=WorldConfig)
    model: Any = field(default_factory=ModelConfig)
    vision: Any = field(default_factory=VisionConfig)
    learning: LearningSettings = field(default_factory=lambda: LearningSettings(compare_ungated=False, compare_factored=False))
    body_schema: Optional[str] = None  # a saved body schema (body_schema.pt of an earlier run) to use instead of learning
    cache_dir: Optional[str] = "~/.cache/torchgf/body_schema"  # learned body schemas by config; null: always learn


def make_world(world_cfg, seed: int) -> JacoSkinWorld:
    return instantiate(world_cfg, seed=seed)


def make_locator(vision_cfg):
    """The target locator ``(rgb, colour) -> TargetLocation`` of a ``vision`` config (None: the defaults)."""
    if vision_cfg is None:
        return locate_target
    located = instantiate(vision_cfg)
    # Hydra's partial authorises every call again (a policy digest and a JSON dump, each call), a
    # cost as large as the locator's own on the default camera, paid at every frame. The package's
    # own locator returns a TargetLocation, nothing to authorise: it is called through a plain
    # partial of the same arguments. Any other target keeps Hydra's partial.
    if isinstance(located, functools.partial) and located.func is locate_target:
        return functools.partial(locate_target, *located.args, **located.keywords)
    return located


def touch_threshold(world, settings: LearningSettings) -> float:
    """The touch threshold the model runs with: the setting, or the skin's for its noise."""
    if settings.touch_threshold is not None:
        return float(settings.touch_threshold)
    threshold = world.skin.touch_threshold  # the taxel skin's is a function of the rate, the EIT sheet's a value
    return float(threshold(settings.false_touch_rate)) if callable(threshold) else float(threshold)


def make_model(model_cfg, world, settings: LearningSettings, device, **overrides) -> BodySchema:
    height, width = world.image_size
    return instantiate(model_cfg)(world.num_taxels, height, width, touch_threshold=touch_threshold(world, settings),
                                  device=device, **overrides)


