"""``experiment=exp3_target_moves``: Experiment 3 of Pugach et al. 2019 (3.3): the arm fixed at
30°, three targets move toward it along straight paths inside the peripersonal space, each
ending in contact with the skin; TH reads their proximity and orientation along the way
(Figs. 12-14; the arm-centred gain-field neurons of Graziano & Botvinick 2002).

Each path starts at a point around the shoulder (radius, sweep angle, in the arm's plane) and
ends with the target pressing the skin at a point of the sleeve (``end_s``: the fraction of its
length from the shoulder end) on the side the path comes from.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import torch
from tqdm import tqdm

from torchgf.experiments.checkpoint import Checkpoint
from torchgf.experiments import body_schema_store as store
from torchgf.experiments import body_schema_learning
from torchgf.experiments import jaco_setup
from torchgf.experiments import run_summary
from torchgf.experiments import target_reading
from torchgf.experiments.exp2_arm_moves import sweep_metrics
from torchgf.atomic_files import atomic_savefig


@dataclass
class TargetPath:
    name: str = "A"
    start_radius_m: float = 0.35
    start_angle_deg: float = 75.0
    end_s: float = 0.5  # where along the sleeve the path ends (0: shoulder end, 1: elbow end)


def _default_paths() -> list:
    return [TargetPath("A", 0.36, 105.0, 0.6), TargetPath("B", 0.30, -15.0, 0.45), TargetPath("C", 0.45, 8.0, 0.9)]


@dataclass
class Config(jaco_setup.SweepExperiment):
    name: str = "exp3_target_moves"
    arm_angle_deg: float = 30.0
    paths: list = field(default_factory=_default_paths)
    steps: int = 25


def path_points(world, path: TargetPath, arm_angle_deg: float, steps: int) -> torch.Tensor:
    """``(steps, 3)`` m: from the start to the target's centre pressing the skin by 1 mm."""
    start = target_reading.polar_position(world, path.start_radius_m, path.start_angle_deg, 0.0)
    world.set_arm_angle(arm_angle_deg)
    shoulder, normal = world.motion_plane
    pose = world.arm.skin_pose(world.joint_positions[None])[0]
    centre, along = pose[:3, 3], pose[:3, 2]
    if (centre + along - shoulder).norm() < (centre - along - shoulder).norm():
        along = -along  # along: from the shoulder end toward the elbow end
    point_on_axis = centre + (path.end_s - 0.5) * world.skin.length * along
    side = start - point_on_axis  # the sleeve's side that faces the start, in the arm's plane
    side = side - side.dot(along) * along - side.dot(normal) * normal
    side = side / side.norm().clamp_min(1e-9)
    end = point_on_axis + (world.skin.radius + world.target_radius - 1e-3) * side
    t = torch.linspace(0.0, 1.0, steps, dtype=torch.float64)[:, None]
    return start[None] * (1 - t) + end[None] * t


def check(cfg: Config, run_dir: Path | None = None) -> None:
    """Refuse a bad config before the run starts (:func:`body_schema_store.check_config`)."""
    from torchgf.experiments.config_checks import check_ints

    store.check_config(cfg, run_dir)
    check_ints(cfg, ("steps",), low=2)
    if not cfg.paths:
        raise ValueError("experiment.paths must hold at least one path")
    for t in cfg.paths:
        t if isinstance(t, TargetPath) else TargetPath(**t)


def run(cfg: Config, run_dir: Path, *, seed: int, device: torch.device, checkpoint: Checkpoint | None = None) -> dict:
    from torchgf.plotting import body_schema as plots

    store.refuse_resume(cfg.name, checkpoint)
    started = time.monotonic()
    if not cfg.paths or cfg.steps < 2:
        raise ValueError(f"experiment.paths must hold at least one path and steps >= 2, got {len(cfg.paths)} paths, {cfg.steps} steps")
    paths = [p if isinstance(p, TargetPath) else TargetPath(**p) for p in cfg.paths]
    with jaco_setup.make_world(cfg.world, seed) as world:
        learned, _ = store.learned_body_schema(world, cfg, seed, device, run_dir, body_schema=cfg.body_schema,
                                               cache_dir=cfg.cache_dir)
        model, locate = learned["model"], jaco_setup.make_locator(cfg.vision)
        readings, fields = [], []
        for path in tqdm(paths, desc="target paths", leave=False, disable=None):
            points = path_points(world, path, cfg.arm_angle_deg, cfg.steps)
            r, f = target_reading.read_targets(world, model, cfg.arm_angle_deg, points, world.target_colour, keep_fields=True, locate=locate)
            readings.append(r)
            fields.append(f)
        world.set_arm_angle(cfg.arm_angle_deg)
        world.hide_target()
        frame = world.render()
        skin = world.skin_silhouette().clone()
        starts = [r.true_px[0].tolist() for r in readings]

    names = [p.name for p in paths]
    steps = list(range(cfg.steps))
    fig = plots.scene(frame, starts, names, f"Fig. 12 - the arm fixed at {cfg.arm_angle_deg:g}°; three targets move to it")
    ax = fig.axes[0]
    for r in readings:
        ax.plot(r.true_px[:, 0].numpy(), r.true_px[:, 1].numpy(), "y:", lw=1)
    atomic_savefig(fig, run_dir / "fig12_target_paths.png", dpi=110)
    atomic_savefig(plots.proximity_orientation_panels(names, steps, readings, "step along the path",
                                                      "Fig. 13 - orientation and proximity of the approaching targets",
                                                      log_polar=True),
                   run_dir / "fig13_proximity_orientation.png", dpi=100)
    snap = sorted({int(round(k)) for k in torch.linspace(0, cfg.steps - 1, 8).tolist()})
    atomic_savefig(plots.field_snapshots(fields[0].cpu(), readings[0], snap, skin,
                                         f"Fig. 14 - TH's field along path {names[0]} (+: target; arrow: the orientation's direction; cyan: the skin)"),
                   run_dir / "fig14_field_snapshots.png", dpi=100)
    metrics = {
        "mode": model.arm_in_eye.mode,
        **body_schema_learning.iou_metrics(learned),
        **target_reading.reading_metrics(target_reading.concat_readings(readings)),
        "paths": {n: {**sweep_metrics(n, steps, r), "steps": steps} for n, r in zip(names, readings)},
        "contact_at_end": {n: bool(r.touched[-1]) for n, r in zip(names, readings)},
    }
    metrics["summary"] = run_summary.summarize(cfg.name, metrics, started, contact_at_end=metrics["contact_at_end"])
    return metrics
