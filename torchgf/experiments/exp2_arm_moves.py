"""``experiment=exp2_arm_moves``: Experiment 2 of Pugach et al. 2019 (3.2): targets fixed, the arm
moves over 0..100° every 10°, and TH reads the proximity and orientation of each target relative
to the arm (Figs. 9-11; the target-centred gain-field neurons of Bremner & Andersen 2014).

The four targets are placed as the paper describes them: A stays in the peripersonal space over
the whole sweep, in front of the skin without touching it (its activity peaks where the arm
passes in front of it); B is far from the arm (weak activity); C lies on the arm's path, so the
arm touches it on its way (about 70°) and goes beyond; D is outside the peripersonal space at
first and enters it late in the sweep. Positions are given around the shoulder in the arm's
plane (radius, angle of the sweep, offset toward the camera).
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
from torchgf.atomic_files import atomic_savefig
from torchgf.experiments.metrics import angle_between_deg, finite_or_none, spearman


@dataclass
class PolarTarget:
    name: str = "A"
    radius_m: float = 0.2  # from the shoulder
    angle_deg: float = 35.0  # of the sweep (0: the upper arm's direction at 0°)
    offset_m: float = 0.0  # toward the camera from the arm's plane


def _default_targets() -> list:
    return [
        PolarTarget("A", 0.20, 35.0, 0.07),
        PolarTarget("B", 0.62, 125.0, 0.07),
        PolarTarget("C", 0.24, 70.0, 0.0),
        PolarTarget("D", 0.40, 118.0, 0.07),
    ]


@dataclass
class Config(jaco_setup.SweepExperiment):
    name: str = "exp2_arm_moves"
    targets: list = field(default_factory=_default_targets)
    sweep_step_deg: float = 10.0


def sweep_metrics(name: str, angles, r: target_reading.TargetReading) -> dict:
    out = {
        "angles_deg": list(angles),
        "proximity": [finite_or_none(v) for v in r.proximity.tolist()],
        "orientation_rad": [finite_or_none(v) for v in r.orientation_rad.tolist()],
        "true_distance_m": r.true_distance_m.tolist(),
        "true_direction_rad": torch.atan2(r.true_direction_px[:, 1], r.true_direction_px[:, 0]).tolist(),
        "touched": [bool(v) for v in r.touched.tolist()],
        # TH's orientation against the direction to the nearest skin point, degrees (null: none)
        "orientation_error_deg": [finite_or_none(v) for v in angle_between_deg(r.orientation_px, r.true_direction_px).where(
            torch.isfinite(r.orientation_rad) & ~r.touched, torch.tensor(float("nan"))).tolist()],
    }
    ok = torch.isfinite(r.proximity)
    out["proximity_distance_spearman"] = finite_or_none(spearman(r.proximity[ok], r.true_distance_m[ok])) if int(ok.sum()) >= 3 else None
    return out


def check(cfg: Config, run_dir: Path | None = None) -> None:
    """Refuse a bad config before the run starts (:func:`body_schema_store.check_config`)."""
    from torchgf.experiments.config_checks import check_numbers

    store.check_config(cfg, run_dir)
    check_numbers(cfg, ("sweep_step_deg",), low=0.0, high=100.0, low_open=True)
    if not cfg.targets:
        raise ValueError("experiment.targets must name at least one target")
    for t in cfg.targets:
        t if isinstance(t, PolarTarget) else PolarTarget(**t)


def run(cfg: Config, run_dir: Path, *, seed: int, device: torch.device, checkpoint: Checkpoint | None = None) -> dict:
    from torchgf.plotting import body_schema as plots

    store.refuse_resume(cfg.name, checkpoint)
    started = time.monotonic()
    if not cfg.targets:
        raise ValueError("experiment.targets must name at least one target")
    targets = [t if isinstance(t, PolarTarget) else PolarTarget(**t) for t in cfg.targets]
    angles = [float(a) for a in torch.arange(0.0, 100.0 + 1e-6, cfg.sweep_step_deg).tolist()]
    with jaco_setup.make_world(cfg.world, seed) as world:
        learned, _ = store.learned_body_schema(world, cfg, seed, device, run_dir, body_schema=cfg.body_schema,
                                               cache_dir=cfg.cache_dir)
        model, locate = learned["model"], jaco_setup.make_locator(cfg.vision)
        positions = torch.stack([target_reading.polar_position(world, t.radius_m, t.angle_deg, t.offset_m) for t in targets])
        per_angle = []
        for a in tqdm(angles, desc="arm sweep", leave=False, disable=None):
            per_angle.append(target_reading.read_targets(world, model, a, positions, world.target_colour, locate=locate))
        world.set_arm_angle(50.0)
        world.hide_target()
        frame = world.render()
        target_px = world.camera.project(positions).float()
        arm_frames = {}
        for a in (0.0, 50.0, 100.0):
            world.set_arm_angle(a)
            arm_frames[a] = world.skin_silhouette().clone()

    # readings per target (rows: angles)
    per_target = [target_reading.TargetReading(*(torch.stack([getattr(r, f)[k] for r in per_angle]) for f in target_reading.TargetReading._fields))
                  for k in range(len(targets))]
    names = [t.name for t in targets]
    atomic_savefig(plots.scene(frame, target_px.tolist(), names, "Fig. 9 - targets A-D fixed; the arm moves over 0..100°"),
                   run_dir / "fig9_targets.png", dpi=110)
    c = names.index("C") if "C" in names else 0
    atomic_savefig(plots.arrows_over_sweep(frame, target_px[c], per_target[c], angles,
                                           f"Fig. 10 - target {names[c]}: orientation (30 px = proximity 1)"),
                   run_dir / "fig10_target_C_arrows.png", dpi=110)
    atomic_savefig(plots.proximity_orientation_panels(names, angles, per_target, "arm angle (°)",
                                                      "Fig. 11 - proximity and orientation of each target as the arm moves"),
                   run_dir / "fig11_proximity_orientation.png", dpi=100)
    metrics = {
        "mode": model.arm_in_eye.mode,
        **body_schema_learning.iou_metrics(learned),
        **target_reading.reading_metrics(target_reading.concat_readings(per_target)),
        "targets": {n: sweep_metrics(n, angles, r) for n, r in zip(names, per_target)},
    }
    peaks = {n: max((p for p in m["proximity"] if p is not None), default=None) for n, m in metrics["targets"].items()}
    metrics["summary"] = run_summary.summarize(cfg.name, metrics, started, peak_proximity=peaks)
    return metrics
