"""``experiment=tool_use``: a held tool and the peripersonal space (beyond Pugach et al. 2019,
after their discussion of Iriki et al. 1996).

The three-joint body schema (:class:`~torchgf.models.MultiJointBodySchema`) is learned from
touches of every skin part at random poses (or loaded: ``experiment.body_schema=<file>``, or
reused from ``experiment.cache_dir``). Then the hand holds a stick of ``tool_length_m``; a target
touching the stick drives the hand's grip taxel while vision sees it on the stick. At held-out
poses the peripersonal field's reach along the stick (the distance from the grip to its far
edge, and its extent, in units of the stick's length in the image) is measured before the tool,
along the tool touches, and after the tool is put down, along further touches of the bare hand,
with the IoU of the bare arm's body schema against the pre-tool one. ``tool_maps`` lists the
variants (:mod:`torchgf.experiments.tool_reach`): ``shared`` (the tool teaches the body schema)
and ``separate`` (a tool map of its own).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Optional

import torch
from hydra_zen import instantiate

from torchgf.experiments import multi_joint
from torchgf.experiments import tool_reach as U
from torchgf.artifacts import ArtifactError, cache_file, load_artifact, load_cached, save_artifact, save_cached
from torchgf.atomic_files import atomic_savefig
from torchgf.models.multi_joint_body_schema import MultiJointBodySchema
from torchgf.models.tool_maps import default_of

log = logging.getLogger("torchgf")


@dataclass
class Config:
    name: str = "tool_use"
    world: Any = field(default_factory=multi_joint.WorldConfig)  # the multi_joint experiment's world and model: its body_schema.pt loads here
    model: Any = field(default_factory=multi_joint.ModelConfig)
    n_events: int = 30000  # touch events of the body schema's learning stream (every part, random poses): the multi_joint experiment's budget
    batch_size: int = 16  # events per SGD step
    false_touch_rate: float = 0.01  # sets the touch threshold from the skin's noise, as multi_joint
    units_by_image_speed: bool = True  # as the multi_joint experiment's (a loaded body schema must have been learned with the same)
    pixel_settings_width: int = multi_joint.WORLD_DEFAULT_WIDTH  # as the multi_joint experiment's (multi_joint.camera_scale)
    body_schema: Optional[str] = None  # a saved body schema (body_schema.pt of a multi_joint or tool_use run) instead of learning
    cache_dir: Optional[str] = "~/.cache/torchgf/multi_joint_body_schema"  # learned body schemas by config; null: always learn
    tool_length_m: float = 0.2  # L, the stick's length
    tool_maps: list = field(default_factory=lambda: list(U.TOOL_MAPS))  # the variants run, each from the same learned schema
    # the separate tool map's outputs: hand_frame (torchgf.models.HandFrameToolMap: where along the hand a touch is seen,
    # which generalises across poses), separable (the hand part's: the code's reach smears the stick) or pixels
    tool_outputs: str = default_of(U.ToolUse, "tool_outputs")
    tool_step: str = default_of(U.ToolUse, "tool_step")  # the pixel tool map's step: running_mean or fixed (the body schema's lr)
    # the hand-frame tool map's own code of the wrist, units over its range (null: the body schema's, 10 units on the allotted code);
    # the stick turns with the wrist, so a coarse code smears its far end (docs/results/tool_use.md)
    tool_wrist_units: Optional[int] = None
    n_tool_touches: int = 200  # tool touches while the stick is held
    n_bare_touches: int = 400  # bare-hand touches after it is put down
    eval_every: int = 20  # touches between two measurements
    n_eval_poses: int = 8  # held-out random poses where the fields are measured
    denoise_per_part: bool = True  # each skin part's schema denoised on its own scale (the hand's peak is a third of the arm's)
    level: float = 0.5  # the peripersonal field's edge (its half-maximum: its peak is 1 on the arm)
    reach_fraction: float = 0.9  # the target: the field reaches within 0.1 L of the tip


def _key(cfg, seed: int) -> str:
    """The cache key (:func:`torchgf.artifacts.cache_key`) of what the learned body schema depends on."""
    return multi_joint.learning_key(cfg, seed, procedure="tool_use")


def _apply(model, state: dict, source: str) -> None:
    try:
        model.load_state_dict(state["state_dict"])
    except (RuntimeError, KeyError, TypeError) as exc:
        first = str(exc).strip().splitlines()
        raise ArtifactError(f"{source} does not fit this model: {first[0] if first else type(exc).__name__}") from None


def body_schema(cfg, world, seed: int, device, run_dir: Path) -> tuple[MultiJointBodySchema, str]:
    """The learned body schema: from ``cfg.body_schema`` (refused in one line if it fails a check,
    used with a warning if it was learned for another config), from the cache (ignored with a
    warning if it fails a check), or learned here; saved into ``run_dir`` before the cache."""
    model = multi_joint.make_model(cfg, world, device)
    key = _key(cfg, seed)
    cached = cache_file(cfg.cache_dir, key) if cfg.cache_dir else None
    state = None
    if cfg.body_schema:
        source = Path(cfg.body_schema).expanduser()
        state, header = load_artifact(source, kind=multi_joint.KIND, name="experiment.body_schema", map_location=device)
        if header["key"] != key:
            log.warning("experiment.body_schema=%r was learned for another config than this run's (key %s, this "
                        "run's %s): using it as given", str(source), header["key"], key)
        _apply(model, state, f"experiment.body_schema={str(source)!r}")
    elif cached is not None:
        state = load_cached(cached, kind=multi_joint.KIND, key=key, map_location=device)
        source = cached
        if state is not None:
            try:
                _apply(model, state, f"the cached body schema {cached}")
            except ArtifactError as exc:
                log.warning("ignored a cached body schema: %s; rebuilding it", exc)
                state = None
                model = multi_joint.make_model(cfg, world, device)
    if state is not None:
        origin = f"loaded from {source}"
    else:
        generator = torch.Generator().manual_seed(seed)
        rows = U.touch_events(world, cfg.n_events, generator)
        U.learn_from(U.teacher(model), rows, cfg.batch_size, device)
        origin = f"learned from {cfg.n_events} touch events"
    payload = multi_joint.body_schema_payload(model, world, touch_events=None)
    save_artifact(Path(run_dir) / multi_joint.FILE_NAME, payload, kind=multi_joint.KIND, key=key)
    if state is None and cached is not None:
        save_cached(cached, payload, kind=multi_joint.KIND, key=key)
    log.info("body schema %s", origin)
    return model, origin


def _check_settings(cfg: Config) -> None:
    from torchgf.experiments.config_checks import check_ints, check_numbers

    unknown = [v for v in cfg.tool_maps if v not in U.TOOL_MAPS]
    if unknown or not cfg.tool_maps:
        raise ValueError(f"experiment.tool_maps must be a non-empty list of {U.TOOL_MAPS}, got {list(cfg.tool_maps)}")
    if cfg.tool_step not in U.PixelToolMap.STEPS:
        raise ValueError(f"experiment.tool_step must be one of {U.PixelToolMap.STEPS}, got {cfg.tool_step!r}")
    if cfg.tool_outputs not in U.TOOL_OUTPUTS:
        raise ValueError(f"experiment.tool_outputs must be one of {U.TOOL_OUTPUTS}, got {cfg.tool_outputs!r}")
    check_ints(cfg, ("n_events", "n_tool_touches", "n_bare_touches", "eval_every", "n_eval_poses", "batch_size"))
    if cfg.tool_wrist_units is not None:
        if cfg.tool_outputs != "hand_frame":
            raise ValueError(f"experiment.tool_wrist_units sets the hand-frame tool map's wrist code; "
                             f"experiment.tool_outputs={cfg.tool_outputs!r} has none (leave it null)")
        check_ints(cfg, ("tool_wrist_units",), low=3)
    check_numbers(cfg, ("false_touch_rate", "level", "reach_fraction"), low=0.0, high=1.0, low_open=True)
    check_numbers(cfg, ("tool_length_m",), low=0.0, high=2.0, low_open=True)


def check(cfg: Config, run_dir: Path | None = None) -> None:
    """Refuse a bad config before the run starts: the settings by name, the paths (``body_schema``
    a readable file outside the run folder, ``cache_dir`` writable), the world and the model built."""
    from torchgf.experiments.config_checks import check_cache_dir, check_input_file

    _check_settings(cfg)
    check_cache_dir(cfg.cache_dir, "experiment.cache_dir")
    check_input_file(cfg.body_schema, "experiment.body_schema", run_dir)
    multi_joint.check_world_and_model(cfg)


def run(cfg: Config, run_dir: Path, *, seed: int, device: torch.device) -> dict:
    from torchgf.plotting import tool_use as plots

    started = time.monotonic()
    _check_settings(cfg)
    world = instantiate(cfg.world, seed=seed)
    try:
        model, origin = body_schema(cfg, world, seed, device, run_dir)
        generator = torch.Generator().manual_seed(seed + 1)  # held-out poses: another stream than the learning's
        poses = torch.stack([world.random_pose(generator) for _ in range(cfg.n_eval_poses)])
        truths = []
        for pose in poses:
            world.set_pose(pose)
            truths.append(world.true_silhouette())
        with torch.no_grad():
            angles = poses.float().to(device)
            whole = model.body_schema(angles)
            denoised = (model.denoise_by_part(angles) if cfg.denoise_per_part else model.denoise(whole)).cpu()
            hand_share = (model.body_schema(angles, "hand").flatten(1).amax(1) / whole.flatten(1).amax(1)).cpu().tolist()
        schema_iou = U.schema_iou(denoised, torch.stack(truths).float())
        results = {v: U.run_variant(world, model, v, poses, length_m=cfg.tool_length_m, n_tool_touches=cfg.n_tool_touches,
                                    n_bare_touches=cfg.n_bare_touches, eval_every=cfg.eval_every, batch_size=cfg.batch_size,
                                    level=cfg.level, seed=seed + 2, per_part=cfg.denoise_per_part,
                                    tool_outputs=cfg.tool_outputs, tool_step=cfg.tool_step,
                                    tool_wrist_units=cfg.tool_wrist_units) for v in cfg.tool_maps}
        oracle = U.tool_field_oracle(world, model, poses, cfg.tool_length_m)
    finally:
        world.close()
    metrics_by_variant = {v: U.variant_metrics(r, cfg.reach_fraction) for v, r in results.items()}
    atomic_savefig(plots.reach_curves(metrics_by_variant, cfg.reach_fraction), run_dir / "tool_reach_curves.png", dpi=110)
    atomic_savefig(plots.tool_fields(results, torch.stack(truths), cfg.level), run_dir / "tool_fields.png", dpi=110)
    metrics = {
        "body_schema": origin,
        "weight_mb": model.weight_bytes() / 2**20,
        "schema_iou_median": U.median_over_poses(schema_iou), "schema_iou_min": min(schema_iou),
        "hand_peak_over_schema_peak_median": U.median_over_poses(hand_share),
        "tool_length_px_median": U.median_over_poses((results[cfg.tool_maps[0]]["tip_px"] - results[cfg.tool_maps[0]]["grip_px"]).norm(dim=1).tolist()),
        "variants": metrics_by_variant,
        # the ceiling of any tool map taught by these touches (U.tool_field_oracle), per held-out pose
        "oracle_tool_field_extent_over_length": oracle["tool_field_extent_over_length"],
        "oracle_tool_field_iou_with_stick": oracle["tool_field_iou_with_stick"],
        "denoised_stick_iou": oracle["denoised_stick_iou"],
        # how much of the stick is in view at each held-out pose: the most a field can reach (U.in_view_over_length)
        "tool_in_view_over_length": U.in_view_over_length(results[cfg.tool_maps[0]]["grip_px"], results[cfg.tool_maps[0]]["tip_px"],
                                                           model.height, model.width),
    }
    log.info("%s done in %.0f s", cfg.name, time.monotonic() - started)
    return metrics


def summary(metrics: dict) -> dict:
    out = {"schema_iou_median": metrics["schema_iou_median"],
           "ceiling.tool_field_extent_over_length": U.median_over_poses(metrics["oracle_tool_field_extent_over_length"]),
           "ceiling.tool_field_iou_with_stick": U.median_over_poses(metrics["oracle_tool_field_iou_with_stick"]),
           "tool_in_view_over_length_min": min(metrics["tool_in_view_over_length"])}
    for v, m in metrics["variants"].items():
        for k in ("tool_touches_to_reach", "tool_touches_to_reach_and_stay", "tool_field_extent_over_length_holding",
                  "tool_field_iou_with_stick_holding", "pps_far_over_length_before", "pps_far_over_length_holding",
                  "iou_with_pre_tool_at_removal", "iou_with_pre_tool_after_bare_touches", "stick_to_peak_ratio_holding"):
            out[f"{v}.{k}"] = m[k]
    return out
