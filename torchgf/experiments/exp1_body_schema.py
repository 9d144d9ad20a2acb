"""``experiment=exp1_body_schema``: Experiment 1 of Pugach et al. 2019 (3.1), the representation
of space around the body.

HE learns from touch events; then, for the arm at 20, 50, 70 and 100°:

- Fig. 6: the body schema, HE's output with every taxel active;
- Fig. 7: the body schema denoised by the larger then the smaller mean filter with thresholds,
  against the true skin silhouette (the renderer's segmentation mask);
- Fig. 8: the receptive-field vector map: for target locations over the whole view, TH's
  orientation (arrow direction) and proximity (arrow length).

Beyond the paper, measured against the simulator's ground truth: the body schema's IoU at each
angle, the Spearman correlation of proximity with the true target-to-skin distance, the
orientation's angular error against the direction to the nearest skin point, and the events
needed to reach IoU 0.7 with and without the touch gate.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import torch
from tqdm import tqdm

from torchgf.experiments.checkpoint import Checkpoint
from torchgf.experiments import body_schema_store as store
from torchgf.experiments import body_schema_learning
from torchgf.experiments import jaco_setup
from torchgf.experiments import run_summary
from torchgf.experiments import target_reading
from torchgf.experiments import touch_stream
from torchgf.atomic_files import atomic_savefig
from torchgf.experiments.metrics import iou


#: The torch CPU threads the runner gives this experiment when the run sets none (``threads=null``):
#: its tensors are small (one frame, a batch of 16 events), and one thread is fastest, most of all
#: on a shared machine, where a second thread waits for a busy core (docs/results/benchmarks.md).
THREADS = 1


@dataclass
class Config:
    name: str = "exp1_body_schema"
    world: Any = field(default_factory=jaco_setup.WorldConfig)
    model: Any = field(default_factory=jaco_setup.ModelConfig)
    vision: Any = field(default_factory=jaco_setup.VisionConfig)
    learning: jaco_setup.LearningSettings = field(default_factory=jaco_setup.LearningSettings)
    cache_dir: Optional[str] = "~/.cache/torchgf/body_schema"  # where the learned body schema is also kept for Exps. 2, 3
    angles_deg: list = field(default_factory=lambda: list(jaco_setup.EVAL_ANGLES_DEG))  # Figs. 6-8
    map_step_px: int = 8  # the vector map's target grid
    iou_level: float = 0.7


def check(cfg: Config, run_dir: Path | None = None) -> None:
    """Refuse a bad config before the run starts (:func:`body_schema_store.check_config`)."""
    from torchgf.experiments.config_checks import check_ints, check_numbers

    store.check_config(cfg, run_dir, learning_only=True)
    check_ints(cfg, ("map_step_px",))
    check_numbers(cfg, ("iou_level",), low=0.0, high=1.0, low_open=True)
    if not cfg.angles_deg:
        raise ValueError("experiment.angles_deg must name at least one arm angle")


def run(cfg: Config, run_dir: Path, *, seed: int, device: torch.device, checkpoint: Checkpoint | None = None) -> dict:
    from torchgf.plotting import body_schema as plots

    store.refuse_resume(cfg.name, checkpoint)
    started = time.monotonic()
    with jaco_setup.make_world(cfg.world, seed) as world:
        height, width = world.image_size
        learned, truths = store.learned_body_schema(world, cfg, seed, device, run_dir, cfg.angles_deg,
                                                    cache_dir=cfg.cache_dir, always_learn=True)
        model, locate = learned["model"], jaco_setup.make_locator(cfg.vision)

        angles = torch.tensor(cfg.angles_deg, dtype=torch.float32, device=device)
        with torch.no_grad():
            schema = model.body_schema(angles)
            denoised = model.denoise(schema).cpu()
            fields = model.peripersonal_field(angles)
            schema = schema.cpu()
        frames = []
        for a in cfg.angles_deg:
            world.set_arm_angle(float(a))
            world.hide_target()
            frames.append(world.render())

        # the vector map: targets on a grid over the view, in front of the arm's plane
        xs = torch.arange(cfg.map_step_px / 2, width, cfg.map_step_px, dtype=torch.float64)
        ys = torch.arange(cfg.map_step_px / 2, height, cfg.map_step_px, dtype=torch.float64)
        grid = torch.stack(torch.meshgrid(xs, ys, indexing="xy"), -1).reshape(-1, 2)
        positions = world.pixel_to_plane(grid, offset=touch_stream.front_offset(world))
        readings = []
        for k, a in enumerate(tqdm(cfg.angles_deg, desc="receptive-field map", leave=False, disable=None)):
            readings.append(target_reading.read_targets(world, model, float(a), positions, world.target_colour, fields[k:k + 1], locate=locate))

    iou_final = {a: iou(denoised[k] > 0.5, truths[float(a)]) for k, a in enumerate(cfg.angles_deg)}
    atomic_savefig(plots.body_schema_fields(cfg.angles_deg, schema, frames), run_dir / "fig6_body_schema.png", dpi=110)
    atomic_savefig(plots.denoised_body_schema(cfg.angles_deg, denoised, [truths[float(a)] for a in cfg.angles_deg], iou_final),
                   run_dir / "fig7_denoised_body_schema.png", dpi=110)
    atomic_savefig(plots.receptive_field_map(cfg.angles_deg, readings, fields.cpu(), [truths[float(a)] for a in cfg.angles_deg]),
                   run_dir / "fig8_receptive_fields.png", dpi=110)
    atomic_savefig(plots.learning_curves(learned["curves"], cfg.iou_level), run_dir / "learning_curves.png", dpi=110)

    all_readings = target_reading.concat_readings(readings)
    metrics = {
        "mode": model.arm_in_eye.mode,
        **body_schema_learning.iou_metrics(learned),
        "iou_by_angle": {f"{a:g}": v for a, v in iou_final.items()},
        **target_reading.reading_metrics(all_readings),
        "samples_to_iou_0.7": body_schema_learning.samples_to_iou(learned["curves"], cfg.iou_level, cfg.learning.n_events),
        "iou_curves": {k: [[e, v] for e, v in c] for k, c in learned["curves"].items()},
        "reading_by_angle": {f"{a:g}": target_reading.reading_metrics(r) for a, r in zip(cfg.angles_deg, readings)},
    }
    metrics["summary"] = run_summary.summarize(cfg.name, metrics, started)
    return metrics
