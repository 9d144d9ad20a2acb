"""``experiment=multi_joint``: a body schema over three joints (beyond Pugach et al. 2019),
learned from touch, measured against the simulator's ground truth.

The arm moves its shoulder, elbow and wrist in the camera's plane
(:class:`~torchgf.sim.jaco.multi_joint_world.MultiJointWorld`), with skin on the upper arm, the forearm
and the hand. The learning stream: at each event the arm takes a random pose and the target
touches a random camera-facing taxel of a part drawn uniformly; HE
(:class:`~torchgf.models.MultiJointBodySchema`, each part over the joints before it) learns from
the touches seen by vision (the skin is the go-signal). Then, at ``n_eval_poses`` held-out random
poses:

- the body schema of every part, denoised, against the part's true silhouette (IoU), during
  learning (the learning curve, events to IoU ``iou_level``) and at the end;
- Figs. 6-8 for the first ``n_figure_poses`` of them: the body schema over the camera frame, the
  denoised schema against the true silhouettes, and TH's receptive-field map (orientation and
  proximity) for targets on a grid over the view, with Spearman(proximity, true distance to the
  nearest skin) and the orientation's error against the direction to the nearest skin point.
"""

from __future__ import annotations

import inspect
import logging
import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import torch
from hydra_zen import builds, instantiate
from tqdm import tqdm

from torchgf.experiments import run_summary
from torchgf.experiments import target_reading
from torchgf.artifacts import cache_key, save_artifact
from torchgf.atomic_files import atomic_savefig
from torchgf.experiments.metrics import iou
from torchgf.models.multi_joint_body_schema import MultiJointBodySchema
from torchgf.sim.jaco.multi_joint_world import MultiJointWorld
from torchgf.vision.color import locate_target, locate_target_in_window

log = logging.getLogger("torchgf")

# which joints each part's place in the image depends on: the joints before it
PART_JOINTS = {"upper_arm": (0,), "forearm": (0, 1), "hand": (0, 1, 2)}

#: The learned body schema's artifact (:mod:`torchgf.artifacts`), which ``tool_use`` loads.
KIND = "multi_joint_body_schema"
FILE_NAME = "body_schema.pt"


def _world_default(name: str):
    return inspect.signature(MultiJointWorld).parameters[name].default


#: The world's default camera width, px (160), in which the experiment's pixel settings are stated.
WORLD_DEFAULT_WIDTH = _world_default("image_width")

WorldConfig = builds(MultiJointWorld, populate_full_signature=True, zen_exclude=("seed",))
ModelConfig = builds(MultiJointBodySchema, populate_full_signature=True, zen_partial=True,
                     zen_exclude=("parts", "height", "width", "joint_ranges_deg", "touch_threshold", "device", "dtype"))


@dataclass
class Config:
    name: str = "multi_joint"
    world: Any = field(default_factory=WorldConfig)
    model: Any = field(default_factory=ModelConfig)
    n_events: int = 30000  # touch events of the learning stream
    batch_size: int = 16  # events per learning step
    false_touch_rate: float = 0.01  # sets the touch threshold from the skin's noise (Skin.touch_threshold)
    eval_every: int = 1000  # events between two measurements of the IoU at the held-out poses
    n_eval_poses: int = 20  # held-out random poses (not in the stream's draws)
    n_figure_poses: int = 4  # of them, shown in Figs. 6-8 and read by targets on a grid
    map_step_px: int = 8  # the target grid of Fig. 8
    iou_level: float = 0.7
    # each part's product code allotted to its joints by how far each moves it in the image
    # (MultiJointWorld.image_px_per_deg; see allot_units); false: units_by_depth units for every joint
    units_by_image_speed: bool = True
    # the camera width, px, in which the pixel settings (the model's teaching_sigma_px and readout *_px widths
    # and filters, and map_step_px) are stated: a camera k times as wide over the same field of view (the world's
    # image_width and image_height both k times their defaults) has them k times as wide (camera_scale);
    # set it to the world's image_width to state them in that camera's own pixels
    pixel_settings_width: int = WORLD_DEFAULT_WIDTH


def camera_scale(cfg: Config, world: MultiJointWorld) -> float:
    """How many of the world camera's pixels make one pixel of ``cfg.pixel_settings_width``'s
    camera over the same field of view: ``world.width / pixel_settings_width`` (1 at the default
    160 x 120). The camera must keep the default's aspect (its 4:3 frames the arm at every pose and
    makes one scale for both axes); another is refused by name."""
    width, height = WORLD_DEFAULT_WIDTH, _world_default("image_height")
    if world.width * height != world.height * width:
        raise ValueError(f"experiment.world.image_height must be image_width * {height}/{width} (the default camera's aspect, "
                         f"the same field of view), got image_width={world.width}, image_height={world.height}")
    reference = cfg.pixel_settings_width
    if isinstance(reference, bool) or not isinstance(reference, int) or reference < 1:
        raise ValueError(f"experiment.pixel_settings_width must be a positive integer (px), got {reference!r}")
    return world.width / reference


def make_model(cfg: Config, world: MultiJointWorld, device) -> MultiJointBodySchema:
    """The body schema for ``world``: each part's code allotted by image speed (or not), the
    touch threshold from the skins' noise, and the pixel settings scaled to the world's camera
    (:func:`camera_scale`): the teaching field and TE, the mask and the denoising's filters are
    the same angles of the view at any resolution, so that the teaching bump still spans the
    touched skin, the filters still bridge the taxel rows' gaps, and the mask reaches as far."""
    speed = world.image_px_per_deg() if cfg.units_by_image_speed else None
    parts = {name: (sl.stop - sl.start, PART_JOINTS[name], None if speed is None else speed[name][list(PART_JOINTS[name])].tolist())
             for name, sl in world.parts.items()}
    threshold = max(skin.touch_threshold(cfg.false_touch_rate) for skin in world.skins.values())
    build = instantiate(cfg.model)
    scale = camera_scale(cfg, world)
    pixels = {} if scale == 1 else {"teaching_sigma_px": build.keywords["teaching_sigma_px"] * scale,
                                    "readout": build.keywords["readout"].for_camera_scale(scale)}
    return build(parts, world.height, world.width, joint_ranges_deg=world.joint_ranges_deg,
                 touch_threshold=threshold, device=device, **pixels)


def learning_key(cfg, seed: int, procedure: str = "multi_joint") -> str:
    """The cache key of a learned three-joint body schema: the world, the model, the learning
    stream's settings, the seed, torchgf's version, and the ``procedure`` that learned it."""
    from omegaconf import OmegaConf

    from torchgf import __version__

    def plain(node):
        return OmegaConf.to_container(node if OmegaConf.is_config(node) else OmegaConf.structured(node), resolve=True)

    record = {"world": plain(cfg.world), "model": plain(cfg.model), "n_events": cfg.n_events,
              "batch_size": cfg.batch_size, "false_touch_rate": cfg.false_touch_rate,
              "units_by_image_speed": cfg.units_by_image_speed, "seed": int(seed), "torchgf": __version__,
              "procedure": procedure}
    if cfg.pixel_settings_width != WORLD_DEFAULT_WIDTH:  # absent at its default: the keys of schemas learned before it existed hold
        record["pixel_settings_width"] = cfg.pixel_settings_width
    return cache_key(KIND, record)


def body_schema_payload(model: MultiJointBodySchema, world: MultiJointWorld, touch_events: int | None) -> dict:
    """What is saved of a learned three-joint body schema: its state_dict, the parts' taxel
    ranges, the image size and the touch events it learned from."""
    return {"state_dict": model.state_dict(), "parts": {n: [sl.start, sl.stop] for n, sl in world.parts.items()},
            "height": model.height, "width": model.width, "touch_events": touch_events}


def _check(cfg: Config) -> None:
    for name in ("n_events", "batch_size", "eval_every", "n_eval_poses", "n_figure_poses", "map_step_px"):
        v = getattr(cfg, name)
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"experiment.{name} must be a positive integer, got {v!r}")
    if cfg.n_figure_poses > cfg.n_eval_poses:
        raise ValueError(f"experiment.n_figure_poses must be <= n_eval_poses={cfg.n_eval_poses}, got {cfg.n_figure_poses}")
    if not 0 < cfg.iou_level <= 1:
        raise ValueError(f"experiment.iou_level must lie in (0, 1], got {cfg.iou_level}")


def check_world_and_model(cfg, make_model_for=None) -> None:
    """Build the world of ``cfg.world`` (and close it) and the model for it on the ``meta`` device:
    a bad world or model setting is refused by the node's name before the run starts."""
    from torchgf.experiments.config_checks import built

    world = built("experiment.world", instantiate, cfg.world, seed=0)
    try:
        built("experiment.model", make_model_for or make_model, cfg, world, torch.device("meta"))
    finally:
        world.close()


def check(cfg: Config, run_dir: Path | None = None) -> None:
    """Refuse a bad config before the run starts: the settings by name, the world and the model built."""
    from torchgf.experiments.config_checks import check_numbers

    _check(cfg)
    check_numbers(cfg, ("false_touch_rate",), low=0.0, high=1.0, low_open=True)
    check_world_and_model(cfg)


def part_ious(model: MultiJointBodySchema, poses: torch.Tensor, truths: dict[str, torch.Tensor]) -> dict[str, list[float]]:
    """IoU of each part's denoised body schema with its true silhouette at each pose."""
    out = {}
    with torch.no_grad():
        for part, truth in truths.items():
            schema = (model.denoise(model.body_schema(poses, parts=[part])) > 0.5).cpu()
            out[part] = [iou(schema[k], truth[k]) for k in range(poses.shape[0])]
    return out


def oracle_ious(world: MultiJointWorld, model, poses: torch.Tensor, truths: dict[str, torch.Tensor], device) -> dict[str, list[float]]:
    """The ceiling of learning from touches: at each pose, each part's denoised sum of the
    teaching fields of a target touching every one of its touchable taxels (where vision would see
    it), against the part's true silhouette: what HE's body schema is if it learned every touch
    exactly, so that what is left below 1 is the touch sampling's and the denoising's, not HE's."""
    out = {part: [] for part in truths}
    lift = world.target_radius - world.config["touch_depth"]
    for k, pose in enumerate(poses):
        world.set_pose(pose)
        positions, normals = world.taxels()
        for part in truths:
            index = world.touchable_taxels(part)
            px = world.camera.project(positions[index] + lift * normals[index]).float().to(device)
            with torch.no_grad():
                field = model.teaching_field(px).sum(0, keepdim=True)
                denoised = (model.denoise(field) > 0.5)[0].cpu()
            out[part].append(iou(denoised, truths[part][k]))
    return out


def record_event(world: MultiJointWorld, generator: torch.Generator):
    """One event of the stream: a random pose, a touch on a part drawn uniformly (the world's
    :class:`~torchgf.sim.jaco.readings.TouchEvent`: the skin and the camera's window around the target)."""
    pose = world.random_pose(generator)
    world.set_pose(pose)
    part = list(world.parts)[int(torch.randint(len(world.parts), (), generator=generator))]
    return pose, world.touch_event(part, generator)


def learn(cfg: Config, world: MultiJointWorld, model, generator, eval_poses, truths, device, on_eval=None) -> dict:
    """The learning stream, HE's steps and the learning curve ``{part: [(events, min IoU)]}``;
    ``on_eval(events, model)``, if given, is called at every measurement of the curve (a study's
    own measurements: it may move the arm, and must leave the model and the target hidden)."""
    curves = {part: [(0, min(values))] for part, values in part_ious(model, eval_poses, truths).items()}
    angles, touches, pixels, go = [], [], [], []
    touch_events = 0
    for done in tqdm(range(1, cfg.n_events + 1), desc="multi_joint learning stream", leave=False, disable=None):
        pose, event = record_event(world, generator)
        px, seen = locate_target_in_window(event.window, event.window_origin, world.target_colour)
        felt = bool(event.touch.max() > model.touch_threshold)
        angles.append(pose.float())
        touches.append(event.touch)
        pixels.append(torch.nan_to_num(px))
        go.append(float(seen and felt))
        touch_events += int(seen and felt)
        if len(angles) == cfg.batch_size or done == cfg.n_events:
            px = torch.stack(pixels).to(device)
            model.learn_(torch.stack(angles).to(device), torch.stack(touches).to(device), model.teaching_field(px),
                        torch.tensor(go, device=device))
            angles, touches, pixels, go = [], [], [], []
        if done % cfg.eval_every == 0 or done == cfg.n_events:
            for part, values in part_ious(model, eval_poses, truths).items():
                curves[part].append((done, min(values)))
            if on_eval is not None:
                on_eval(done, model)
    world.hide_target()
    return {"curves": curves, "touch_events": touch_events}


def read_targets(world: MultiJointWorld, model, pose: torch.Tensor, positions: torch.Tensor, arm_field: torch.Tensor):
    """Targets at ``positions (N, 3)`` m with the arm at ``pose``: vision, skin and TH against the
    ground truth (the distance and direction to the nearest skin of any part)."""
    device = arm_field.device
    world.set_pose(pose)
    px, seen, touch = [], [], []
    for p in positions:
        world.place_target(p)
        where = locate_target(world.render(), world.target_colour)
        seen.append(bool(where.found[0]))
        px.append(where.coords[0].float() if seen[-1] else torch.full((2,), float("nan")))
        touch.append(world.read_skin())
    world.hide_target()
    px, seen, touch = torch.stack(px), torch.tensor(seen), torch.stack(touch)
    with torch.no_grad():
        r = model.relate(arm_field.expand(len(positions), -1, -1), px.to(device), touch.to(device), seen=seen.to(device))
        r = type(r)(*(t.cpu() for t in r))
    touched = touch.amax(1) > model.touch_threshold
    distance, nearest = world.nearest_skin_point(positions)
    true_px = world.camera.project(positions).float()
    proximity = torch.where(seen | touched, r.proximity, torch.full_like(r.proximity, math.nan))
    return target_reading.TargetReading(proximity, r.orientation_rad, r.orientation, r.mutual_centre, px, true_px, distance.float(),
                           world.camera.project(nearest).float() - true_px, touched)


def run(cfg: Config, run_dir: Path, *, seed: int, device: torch.device) -> dict:
    from torchgf.plotting import body_schema as plots
    from torchgf.plotting import multi_joint as mj_plots

    _check(cfg)
    started = time.monotonic()
    generator = torch.Generator().manual_seed(int(seed))
    with instantiate(cfg.world, seed=seed) as world:
        model = make_model(cfg, world, device)
        scale = camera_scale(cfg, world)
        if scale != 1:
            log.info("pixel settings x %g for the %d x %d camera (experiment.pixel_settings_width=%d): teaching_sigma_px %g, "
                     "map_step_px %g, readout %s", scale, world.width, world.height, cfg.pixel_settings_width,
                     model.teaching_field_of.sigma, cfg.map_step_px * scale, model.readout.settings)
        held_out = torch.Generator().manual_seed(int(seed) + 1_000_003)  # poses apart from the stream's draws
        eval_poses = torch.stack([world.random_pose(held_out) for _ in range(cfg.n_eval_poses)])
        truths = {part: [] for part in world.parts}
        frames = []
        world.hide_target()
        for k, pose in enumerate(eval_poses):
            world.set_pose(pose)
            for part in world.parts:
                truths[part].append(world.true_silhouette(part))
            if k < cfg.n_figure_poses:
                frames.append(world.render().clone())
        truths = {part: torch.stack(masks) for part, masks in truths.items()}
        poses = eval_poses.float().to(device)
        oracle = oracle_ious(world, model, eval_poses, truths, device)

        learned = learn(cfg, world, model, generator, poses, truths, device)
        save_artifact(Path(run_dir) / FILE_NAME, body_schema_payload(model, world, learned["touch_events"]), kind=KIND,
                      key=learning_key(cfg, seed))
        final = part_ious(model, poses, truths)

        shown = poses[:cfg.n_figure_poses]
        with torch.no_grad():
            schema = model.body_schema(shown).cpu()
            denoised = {part: model.denoise(model.body_schema(shown, parts=[part])).cpu() for part in world.parts}
            fields = model.peripersonal_field(shown)
        step = cfg.map_step_px * scale  # the same grid of targets at any resolution
        xs = torch.arange(step / 2, world.width, step, dtype=torch.float64)
        ys = torch.arange(step / 2, world.height, step, dtype=torch.float64)
        grid = torch.stack(torch.meshgrid(xs, ys, indexing="xy"), -1).reshape(-1, 2)
        offset = max(s.radius for s in world.skins.values()) + world.target_radius + 0.01  # in front of every part
        positions = world.camera.unproject_to_plane(grid, world.plane_point + offset * world.plane_normal, world.plane_normal)
        readings = [read_targets(world, model, eval_poses[k], positions, fields[k:k + 1])
                    for k in tqdm(range(cfg.n_figure_poses), desc="receptive-field map", leave=False, disable=None)]

    labels = [", ".join(f"{v:.0f}" for v in pose.tolist()) + "°" for pose in eval_poses[:cfg.n_figure_poses]]
    whole = {k: [truths[p][k] for p in truths] for k in range(cfg.n_figure_poses)}
    union = [torch.stack(whole[k]).any(0) for k in range(cfg.n_figure_poses)]
    atomic_savefig(mj_plots.relabel(plots.body_schema_fields(list(range(len(labels))), schema, frames), labels,
                                    "Fig. 6 (three joints) - body schema: HE with every taxel of every part active"),
                   run_dir / "fig6_body_schema.png", dpi=110)
    atomic_savefig(mj_plots.denoised_parts(labels, denoised, {p: t[:cfg.n_figure_poses] for p, t in truths.items()},
                                           {p: v[:cfg.n_figure_poses] for p, v in final.items()}),
                   run_dir / "fig7_denoised_body_schema.png", dpi=110)
    atomic_savefig(mj_plots.relabel(plots.receptive_field_map(list(range(len(labels))), readings, fields.cpu(), union), labels),
                   run_dir / "fig8_receptive_fields.png", dpi=110)
    atomic_savefig(mj_plots.part_learning_curves(learned["curves"], cfg.iou_level), run_dir / "learning_curves.png", dpi=110)

    all_readings = target_reading.concat_readings(readings)
    events_to = {part: next((e for e, v in curve if v >= cfg.iou_level), None) for part, curve in learned["curves"].items()}
    metrics = {
        "iou_min_by_part": {p: min(v) for p, v in final.items()},
        "iou_median_by_part": {p: float(torch.tensor(v).median()) for p, v in final.items()},
        "iou_by_part_and_pose": final,
        "oracle_iou_median_by_part": {p: float(torch.tensor(v).median()) for p, v in oracle.items()},
        "oracle_iou_min_by_part": {p: min(v) for p, v in oracle.items()},
        "oracle_iou_by_part_and_pose": oracle,
        f"events_to_iou_{cfg.iou_level:g}": events_to,
        "touch_events": learned["touch_events"],
        "touch_threshold": model.touch_threshold,
        **target_reading.reading_metrics(all_readings, min_direction_px=scale),  # 1 px of the reference camera
        "reading_by_pose": {label: target_reading.reading_metrics(r, min_direction_px=scale)
                            for label, r in zip(labels, readings)},
        "iou_curves": {p: [[e, v] for e, v in c] for p, c in learned["curves"].items()},
        "eval_poses_deg": eval_poses.tolist(),
        "weight_bytes": model.weight_bytes(),
        "sample_budget": cfg.n_events,
    }
    metrics["summary"] = run_summary.summarize(cfg.name, metrics, started, iou_min_by_part=metrics["iou_min_by_part"])
    return metrics
