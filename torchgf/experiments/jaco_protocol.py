"""What the three body-schema experiments of Pugach et al. 2019 share: the world, the model, the
learning protocol (touch events gate HE's learning, section 3.1), and the reading of TH against
the simulator's ground truth.

The learning stream: at each event the arm is held at a random angle in 0..100°, and the target
either touches a random skin taxel on the camera's side (with probability ``p_touch``) or is put
anywhere else in the view, in front of the arm's plane, touching nothing. Each event yields one
(proprioception, skin, vision) reading: the joint reading, the taxel activations, and where
vision (HSV band, winner-take-all) finds the target. HE learns from the touch events only: the
skin is the go-signal. The ungated learner of the comparison (section 3.1: learning "without
tactile information, as in Abrossimoff et al. 2018") sees the same stream without touch: a gain
field of the motor code alone learns from every event where the target was seen.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field
from typing import Any, NamedTuple, Optional

import torch
from hydra_zen import builds, instantiate
from torch import Tensor
from tqdm import tqdm

from torchgf.experiments.metrics import angle_between_deg, finite_or_none, iou, spearman
from torchgf.models.body_schema import BodySchema
from torchgf.nn import GainField, GoSignalSGD
from torchgf.sim.jaco_world import JacoSkinWorld
from torchgf.vision.color import locate_target

log = logging.getLogger("torchgf")

EVAL_ANGLES_DEG = [20.0, 50.0, 70.0, 100.0]

# The world and the model, generated from their constructors' signatures: every value that runs is
# in the config (``torchgf --cfg job``); the seed and the sizes that come from the world are given at run time.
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
    return locate_target if vision_cfg is None else instantiate(vision_cfg)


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


def touchable_taxels(world, max_phi_deg: float) -> Tensor:
    """The taxels facing the camera within ``max_phi_deg`` (phi = 0 is the sleeve's front)."""
    phi = world.skin.taxel_phi
    ok = (phi.abs() <= math.radians(max_phi_deg)) & world.visible_taxels()
    if not bool(ok.any()):
        raise ValueError(f"no taxel faces the camera within touch_max_phi_deg={max_phi_deg}")
    return ok.nonzero().flatten()


def front_offset(world) -> float:
    """How far in front of the arm's plane a free target must be to touch nothing: m."""
    return world.skin.radius + world.target_radius + 0.01


class Stream(NamedTuple):
    """The learning stream, one row per event: ``angle_deg`` (proprioception), ``skin`` ``(N, T)``,
    ``target_px`` ``(N, 2)`` (vision; NaN where not seen), ``seen`` ``(N,)``, ``touched`` ``(N,)``
    (the taxel touched, -1 for none)."""

    angle_deg: Tensor
    skin: Tensor
    target_px: Tensor
    seen: Tensor
    touched: Tensor


def record_stream(world, settings: LearningSettings, generator: torch.Generator, locate=locate_target) -> Stream:
    n = settings.n_events
    if not 0 <= settings.p_touch <= 1:
        raise ValueError(f"p_touch must lie in [0, 1], got {settings.p_touch}")
    touchable = touchable_taxels(world, settings.touch_max_phi_deg)
    height, width = world.image_size
    offset = front_offset(world)
    angles, skins, coords, seen, touched = [], [], [], [], []
    for _ in tqdm(range(n), desc="learning stream: touch events", leave=False, disable=None):
        angle = float(torch.rand((), generator=generator, dtype=torch.float64)) * 100.0
        world.set_arm_angle(angle)
        if float(torch.rand((), generator=generator)) < settings.p_touch:
            taxel = int(touchable[torch.randint(touchable.numel(), (), generator=generator)])
            world.touch_taxel(taxel)
        else:
            taxel = -1
            pixel = torch.rand(2, generator=generator, dtype=torch.float64) * torch.tensor([width - 1.0, height - 1.0], dtype=torch.float64)
            world.place_target(world.pixel_to_plane(pixel, offset=offset))
        obs = world.observe()
        where = locate(obs.rgb, world.target_colour)
        angles.append(min(max(obs.joint_angle_deg, 0.0), 100.0))
        skins.append(obs.skin)
        coords.append(where.coords[0].to(torch.float32))
        seen.append(bool(where.found[0]))
        touched.append(taxel)
    world.hide_target()
    return Stream(torch.tensor(angles, dtype=torch.float32), torch.stack(skins).float(), torch.stack(coords),
                  torch.tensor(seen), torch.tensor(touched))


def true_skin_silhouettes(world, angles_deg) -> dict[float, Tensor]:
    world.hide_target()
    out = {}
    for a in angles_deg:
        world.set_arm_angle(float(a))
        out[float(a)] = world.skin_silhouette().clone()
    return out


def schema_iou(model: BodySchema, truths: dict[float, Tensor]) -> dict[float, float]:
    with torch.no_grad():
        angles = torch.tensor(list(truths), dtype=torch.float32, device=model.motor.centers.device)
        schema = model.denoise(model.body_schema(angles)) > 0.5
    return {a: iou(schema[k].cpu(), truth) for k, (a, truth) in enumerate(truths.items())}


class UngatedLearner:
    """HE without the touch gate: a gain field of the motor code alone (one constant second
    input), learning the seen target's field at every event, as the go-signal SGD of the gated
    one with go = 1 wherever the target was seen."""

    def __init__(self, model: BodySchema, lr: float) -> None:
        self.model = model  # only its motor code, fields, filters and denoising are used
        self.layer = GainField(model.motor.n_units, 1, model.height * model.width, bias=False, mode="sparse",
                               device=model.motor.centers.device)
        torch.nn.init.zeros_(self.layer.weight)
        self.rule = GoSignalSGD(lr=lr)

    def learn_(self, angle, target_px, seen) -> None:
        x = self.model.motor(angle)
        d = self.model.teaching_field(torch.nan_to_num(target_px)).flatten(1)
        self.rule.step(self.layer, x, torch.ones(x.shape[0], 1, device=x.device), d, seen.to(x.dtype))

    def body_schema(self, angle_deg) -> Tensor:
        device = self.model.motor.centers.device
        x = self.model.motor(torch.as_tensor(angle_deg, dtype=torch.float32, device=device).reshape(-1))
        return self.layer(x, torch.ones(x.shape[0], 1, device=device)).view(-1, self.model.height, self.model.width)

    def iou(self, truths: dict[float, Tensor]) -> dict[float, float]:
        with torch.no_grad():
            schema = self.model.denoise(self.body_schema(list(truths))) > 0.5
        return {a: iou(schema[k].cpu(), t) for k, (a, t) in enumerate(truths.items())}


def _first_reaching(curve: list[tuple[int, float]], level: float) -> int | None:
    for events, value in curve:
        if value >= level:
            return events
    return None


def learn_body_schema(stream: Stream, cfg, world, truths: dict[float, Tensor], device) -> dict:
    """HE learned from the stream with the touch gate, and the comparisons (ungated, factored).
    ``cfg`` holds the ``model`` config and the ``learning`` settings.

    Returns a dict with ``model`` (the gated BodySchema), ``curves`` {learner: [(events, min IoU)]},
    ``final_iou`` {learner: {angle: IoU}}, ``touch_events`` and ``false_touch_rate`` (the share of
    the no-contact events whose reading crossed the touch threshold).
    """
    settings = cfg.learning
    gated = make_model(cfg.model, world, settings, device)
    learners: dict[str, object] = {"touch_gated": gated}
    if settings.compare_factored and gated.arm_in_eye.mode != "factored":
        learners["touch_gated_factored"] = make_model(cfg.model, world, settings, device, mode="factored", lr=settings.factored_lr)
    if settings.compare_ungated:
        for lr in settings.ungated_lrs:
            learners[f"ungated_lr{lr:g}"] = UngatedLearner(gated, lr)

    def measure(learner) -> dict[float, float]:
        return learner.iou(truths) if isinstance(learner, UngatedLearner) else schema_iou(learner, truths)

    curves: dict[str, list[tuple[int, float]]] = {name: [(0, min(measure(l).values()))] for name, l in learners.items()}
    n = stream.angle_deg.shape[0]
    felt = stream.skin.amax(1) > gated.touch_threshold
    touched_seen = stream.seen & felt
    for start in tqdm(range(0, n, settings.batch_size), desc="learning HE", leave=False, disable=None):
        sl = slice(start, min(n, start + settings.batch_size))
        angle, skin, px = stream.angle_deg[sl].to(device), stream.skin[sl].to(device), stream.target_px[sl].to(device)
        go = touched_seen[sl].to(device).float()
        for name, learner in learners.items():
            if isinstance(learner, UngatedLearner):
                learner.learn_(angle, px, stream.seen[sl].to(device))
            else:
                learner.learn_(angle, skin, learner.teaching_field(torch.nan_to_num(px)), go)
        done = sl.stop
        if done % settings.eval_every < settings.batch_size or done == n:
            for name, learner in learners.items():
                curves[name].append((done, min(measure(learner).values())))
    final = {name: measure(l) for name, l in learners.items()}
    free = stream.touched < 0
    false_rate = float(felt[free].float().mean()) if bool(free.any()) else None
    return {"model": gated, "learners": learners, "curves": curves, "final_iou": final,
            "touch_events": int(touched_seen.sum()), "false_touch_rate": false_rate}


def learn_in_world(world, cfg, seed: int, device, extra_angles_deg=()) -> tuple[dict, dict[float, Tensor]]:
    """The learning phase every body-schema experiment starts with: the true skin silhouettes at
    the evaluation angles (and ``extra_angles_deg``), the learning stream recorded in ``world``,
    and HE learned from it. ``cfg`` holds ``model`` and ``learning``.

    Returns (the :func:`learn_body_schema` dict, {angle: true skin silhouette}).
    """
    generator = torch.Generator().manual_seed(seed)
    angles = sorted({float(a) for a in cfg.learning.eval_angles_deg} | {float(a) for a in extra_angles_deg})
    truths = true_skin_silhouettes(world, angles)
    eval_truths = {float(a): truths[float(a)] for a in cfg.learning.eval_angles_deg}
    stream = record_stream(world, cfg.learning, generator, make_locator(getattr(cfg, "vision", None)))
    learned = learn_body_schema(stream, cfg, world, eval_truths, device)
    return learned, truths


def samples_to_iou(curves: dict[str, list[tuple[int, float]]], level: float, budget: int) -> dict:
    gated = _first_reaching(curves["touch_gated"], level)
    ungated = {k: _first_reaching(v, level) for k, v in curves.items() if k.startswith("ungated")}
    reached = [v for v in ungated.values() if v is not None]
    return {"touch_gated": gated, "ungated": min(reached) if reached else None,
            "ungated_by_lr": ungated, "sample_budget": budget}


class TargetReading(NamedTuple):
    """TH's reading of targets against the ground truth (one row per target): ``proximity``,
    ``orientation_rad`` (NaN: none), ``orientation_px`` ``(N, 2)``, ``mutual_centre`` ``(N, 2)``,
    ``target_px`` (vision) and ``true_px`` (projection) ``(N, 2)``, ``true_distance_m``,
    ``true_direction_px`` ``(N, 2)`` (to the nearest skin point), ``touched`` ``(N,)``."""

    proximity: Tensor
    orientation_rad: Tensor
    orientation_px: Tensor
    mutual_centre: Tensor
    target_px: Tensor
    true_px: Tensor
    true_distance_m: Tensor
    true_direction_px: Tensor
    touched: Tensor


def read_targets(world, model: BodySchema, angle_deg: float, positions: Tensor, colour: str, arm_field: Tensor | None = None,
                 keep_fields: bool = False, locate=locate_target):
    """Place the target at each of ``positions`` ``(N, 3)`` m with the arm at ``angle_deg``;
    read vision (``locate``, e.g. :func:`make_locator` of the experiment's ``vision``) and skin,
    compute TH; compare with the ground truth. Returns a TargetReading (and the TH fields
    ``(N, H, W)`` when ``keep_fields``)."""
    device = model.motor.centers.device
    world.set_arm_angle(angle_deg)
    if arm_field is None:
        with torch.no_grad():
            arm_field = model.peripersonal_field(torch.tensor([angle_deg], device=device))
    arm_field = arm_field.to(device)
    rows, fields = [], []
    for p in positions:
        world.place_target(p)
        obs = world.observe()
        where = locate(obs.rgb, colour)
        truth = world.distance_to_skin(p)
        true_px = world.target_pixel().float()
        found = where.found[:1].to(device)
        px = where.coords.float() if bool(where.found[0]) else torch.full((1, 2), float("nan"))
        with torch.no_grad():
            r = model.relate(arm_field, px.to(device), obs.skin[None].float().to(device), seen=found)
            r = type(r)(*(t.cpu() for t in r))
        touched = bool(obs.skin.max() > model.touch_threshold)
        # proximity needs the target seen, or felt: a touch confirms it (1) even when the arm hides it
        proximity = r.proximity[0] if bool(where.found[0]) or touched else torch.tensor(float("nan"))
        rows.append((proximity, r.orientation_rad[0], r.orientation[0],
                     r.mutual_centre[0], px[0], true_px, torch.tensor(float(truth.distance)),
                     truth.pixel.float() - true_px, torch.tensor(touched)))
        if keep_fields:
            fields.append(r.field[0])
    world.hide_target()
    reading = TargetReading(*(torch.stack(c) for c in zip(*rows)))
    return (reading, torch.stack(fields)) if keep_fields else reading


def concat_readings(readings: list[TargetReading]) -> TargetReading:
    return TargetReading(*(torch.cat(parts) for parts in zip(*readings)))


def reading_metrics(r: TargetReading) -> dict:
    """``proximity_distance_spearman`` over targets inside the peripersonal space (proximity
    >= 0.01, not touching), ``orientation_error_deg_median`` over targets with proximity >= 0.05
    and a defined orientation."""
    seen = torch.isfinite(r.proximity)
    inside = seen & (r.proximity >= 0.01) & ~r.touched
    rho = spearman(r.proximity[inside], r.true_distance_m[inside]) if int(inside.sum()) >= 3 else None
    oriented = seen & (r.proximity >= 0.05) & torch.isfinite(r.orientation_rad) & (r.true_direction_px.norm(dim=1) >= 1.0) & ~r.touched
    errors = angle_between_deg(r.orientation_px[oriented], r.true_direction_px[oriented])
    return {
        "proximity_distance_spearman": finite_or_none(rho),
        "n_targets_inside_peripersonal_space": int(inside.sum()),
        "orientation_error_deg_median": finite_or_none(float(errors.median())) if errors.numel() else None,
        "orientation_error_deg_p90": finite_or_none(float(errors.quantile(0.9))) if errors.numel() else None,
        "n_targets_oriented": int(oriented.sum()),
        "n_targets": int(r.proximity.numel()),
    }


def in_plane_basis(world) -> tuple[Tensor, Tensor, Tensor]:
    """The shoulder (3,), and unit vectors u (the upper arm at 0°) and v (at 90°) in the motion plane."""
    shoulder, _ = world.motion_plane
    centres = []
    for a in (0.0, 90.0):
        world.set_arm_angle(a)
        centres.append(world.taxel_positions().mean(0))
    u = (centres[0] - shoulder) / (centres[0] - shoulder).norm()
    v = (centres[1] - shoulder) / (centres[1] - shoulder).norm()
    return shoulder, u, v


def polar_position(world, radius_m: float, angle_deg: float, offset_m: float) -> Tensor:
    """A point ``radius_m`` from the shoulder at ``angle_deg`` of the protocol's sweep (0: the
    upper arm's direction at 0°), ``offset_m`` toward the camera from the motion plane."""
    shoulder, u, v = in_plane_basis(world)
    _, normal = world.motion_plane
    a = math.radians(angle_deg)
    return shoulder + radius_m * (math.cos(a) * u + math.sin(a) * v) + offset_m * normal


def iou_metrics(learned: dict) -> dict:
    final = learned["final_iou"]
    out = {"iou_by_angle": {f"{a:g}": v for a, v in final["touch_gated"].items()}}
    if "touch_gated_factored" in final:
        out["iou_by_angle_factored"] = {f"{a:g}": v for a, v in final["touch_gated_factored"].items()}
    out["touch_events"] = learned["touch_events"]
    out["touch_threshold"] = learned["model"].touch_threshold
    out["false_touch_rate"] = learned.get("false_touch_rate")
    return out


def summarize(name: str, metrics: dict, started: float, **extra) -> dict:
    """The key metrics of a run, logged in a few lines at its end (and returned for metrics.json).
    The run time is logged only: metrics.json stays byte-identical between reruns."""
    import time

    iou_by_angle = metrics.get("iou_by_angle", {})
    summary = {
        "iou_min": min(iou_by_angle.values()) if iou_by_angle else None,
        "proximity_distance_spearman": metrics.get("proximity_distance_spearman"),
        "orientation_error_deg_median": metrics.get("orientation_error_deg_median"),
        "touch_threshold": metrics.get("touch_threshold"),
        "false_touch_rate": metrics.get("false_touch_rate"),
        **extra,
    }
    text = ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in summary.items())
    log.info("%s done in %.0f s: %s", name, time.monotonic() - started, text)
    return summary
