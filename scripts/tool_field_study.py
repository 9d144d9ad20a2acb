"""What shapes the field a tool map learns (issue 23, item 3): separable outputs or the hand's code.

    python scripts/tool_field_study.py --seed 0 --touches 200 2000 --out tool_field.json

On ``experiment=tool_use``'s learned body schema (from its cache, else learned: the default
30 000 events), the stick held, a separate tool map learns ``N`` tool touches at random poses for
each output (``separable``: the body schema's hand part, its fixed step; ``pixels``:
:class:`~torchgf.models.PixelToolMap`, running-mean and fixed steps). Its own
denoised field is then measured at two sets of poses: 8 of the poses it was touched at, and 8
held-out poses. At each: the field's extent along the tool's axis over the stick's image length
(:func:`~torchgf.experiments.tool_reach.extent_on_axis`) and its IoU with the stick's silhouette.
A field shaped like the tool at the touched poses but not at held-out ones is set by how the
code generalises between poses, not by the outputs.

Also measured, at 30 random poses: how well directions the robot can read from its learned body
schema (the hand part's field's axes; the direction from the forearm's centre of mass to the
hand's) give the stick's direction in the image, the frame a tool code in the hand's frame would use.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
import tempfile

import torch
from hydra_zen import instantiate

from torchgf.atomic_files import atomic_write_json
from torchgf.experiments import tool_reach as U
from torchgf.experiments import tool_use
from torchgf.models.tool_maps import HandFrameToolMap, _centre_of_mass

MAPS = {"separable": ("separable", "fixed"), "pixels_running_mean": ("pixels", "running_mean"),
        "pixels_fixed": ("pixels", "fixed"), "hand_frame": ("hand_frame", "running_mean")}


def _moments(field: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The centre of mass ``(2,)`` (x, y) px of a field ``(H, W)`` and its axes ``(2, 2)`` (columns:
    minor, major) from its second moment."""
    f = field.double().clamp_min(0)
    ys, xs = torch.meshgrid(torch.arange(f.shape[0], dtype=torch.float64), torch.arange(f.shape[1], dtype=torch.float64),
                            indexing="ij")
    m = f.sum()
    c = torch.stack([(f * xs).sum() / m, (f * ys).sum() / m])
    dx, dy = xs - c[0], ys - c[1]
    second = torch.stack([torch.stack([(f * dx * dx).sum(), (f * dx * dy).sum()]),
                          torch.stack([(f * dx * dy).sum(), (f * dy * dy).sum()])]) / m
    return c, torch.linalg.eigh(second).eigenvectors


def _angle_deg(a: torch.Tensor, b: torch.Tensor, signed: bool = True) -> float:
    cos = float((a @ b) / (a.norm() * b.norm()))
    cos = cos if signed else abs(cos)
    return float(torch.tensor(max(-1.0, min(1.0, cos))).acos().rad2deg())


def reference_axes(model, world, poses, length_m) -> dict:
    """How well directions the robot can read from its learned body schema give the stick's
    direction in the image, at ``poses``: the hand part's field's major and minor axes (unsigned),
    and the direction from the forearm part's centre of mass to the hand's; median and p90 of the
    angle to the true stick direction, degrees."""
    with torch.no_grad():
        hand = model.body_schema(poses.float(), "hand")
        forearm = model.body_schema(poses.float(), "forearm")
    grip, tip = U.tool_axes(world, poses, length_m)
    out = {"hand_major_axis": [], "hand_minor_axis": [], "forearm_to_hand": []}
    for k in range(poses.shape[0]):
        stick = (tip[k] - grip[k]).double()
        c_hand, axes = _moments(hand[k])
        c_forearm, _ = _moments(forearm[k])
        out["hand_major_axis"].append(_angle_deg(axes[:, 1], stick, signed=False))
        out["hand_minor_axis"].append(_angle_deg(axes[:, 0], stick, signed=False))
        out["forearm_to_hand"].append(_angle_deg(c_hand - c_forearm, stick))
    return {k: {"median_deg": float(torch.tensor(v).median()), "p90_deg": float(torch.tensor(v).quantile(0.9))}
            for k, v in out.items()}


def measure(study, world, poses, length_m) -> dict:
    grip, tip, stick = U.tool_axes(world, poses, length_m, silhouettes=True)
    shape = U.tool_field_shape(study, poses.float(), grip, tip, stick)
    return {k: U.median_over_poses(v) for k, v in shape.items()}


class TrueFrameToolMap(HandFrameToolMap):
    """The study's ablation of :class:`~torchgf.models.HandFrameToolMap`: its frame taken from the
    simulator's true skin silhouettes (the hand's and the forearm's centres of mass) instead of the
    learned body schema. No model may use it: the robot does not see its own silhouettes."""

    def __init__(self, model, world, hand: str = "hand", wrist_units: int | None = None) -> None:
        super().__init__(model, hand, wrist_units)
        self.world_ref = [world]

    def frames(self, angles):
        world, centres = self.world_ref[0], []
        for pose in angles.double().cpu():
            world.set_pose(pose)
            centres.append(torch.stack([world.true_silhouette(self.hand), world.true_silhouette(self.forearm)]))
        masks = torch.stack(centres).to(self.weight.dtype).to(self.weight.device)
        hand, forearm = _centre_of_mass(masks[:, 0]), _centre_of_mass(masks[:, 1])
        axis = hand - forearm
        return hand, axis / axis.norm(dim=1, keepdim=True).clamp_min(torch.finfo(axis.dtype).tiny)


def frame_study(cfg, world, model, seed: int, wrist_units=(None,)) -> dict:
    """The experiment's separate hand-frame tool map (its 200 tool touches, its 8 held-out poses)
    against the same map with the true frame, each with every code of the wrist in
    ``wrist_units`` (None: the body schema's): per pose, the peripersonal field's far edge along
    the stick over L (the experiment's reach), the tool field's extent and IoU, and how far the
    learned frame is from the true one (the axis's angle, the origin's distance in px)."""
    generator = torch.Generator().manual_seed(seed + 1)  # the experiment's held-out poses
    poses = torch.stack([world.random_pose(generator) for _ in range(cfg.n_eval_poses)])
    angles = poses.float()
    grip, tip, stick = U.tool_axes(world, poses, cfg.tool_length_m, silhouettes=True)
    world.attach_tool(cfg.tool_length_m)
    rows = U.touch_events(world, cfg.n_tool_touches, torch.Generator().manual_seed(seed + 2), tool=True)
    world.detach_tool()
    out = {}
    for units in wrist_units:
        for frame in ("schema_frame", "true_frame"):
            study = U.ToolUse(model, "separate", per_part=cfg.denoise_per_part)
            study.tool = TrueFrameToolMap(model, world, wrist_units=units) if frame == "true_frame" else \
                HandFrameToolMap(model, wrist_units=units)
            U.learn_from(study.learn_tool_touch, rows, cfg.batch_size, torch.device("cpu"))
            world.attach_tool(cfg.tool_length_m)  # the held tool, as the experiment measures it
            row = {**U.reach(study, angles, True, grip, tip, cfg.level), **U.tool_field_shape(study, angles, grip, tip, stick)}
            world.detach_tool()
            name = frame if units is None else f"{frame}, {units} wrist units"
            out[name] = {k: row[k] for k in ("pps_far_over_length", "tool_field_extent_over_length", "tool_field_iou_with_stick")}
            if frame == "schema_frame":
                learned = study.tool.frames(angles)
    true_origin, true_axis = TrueFrameToolMap(model, world).frames(angles)
    out["frame_axis_error_deg"] = [_angle_deg(a.double(), b.double()) for a, b in zip(learned[1], true_axis)]
    out["frame_origin_error_px"] = (learned[0] - true_origin).norm(dim=1).tolist()
    out["poses_deg"] = poses.tolist()
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--touches", type=int, nargs="+", default=[200])
    parser.add_argument("--maps", nargs="+", default=list(MAPS), choices=list(MAPS))
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--frames", action="store_true",
                        help="instead: the experiment's hand-frame tool map with the learned frame and with the true one, per held-out pose")
    parser.add_argument("--wrist-units", type=int, nargs="+", default=None,
                        help="with --frames: also these codes of the wrist (units over its range), beside the body schema's")
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    cfg = tool_use.Config()
    world = instantiate(cfg.world, seed=args.seed)
    results = {"seed": args.seed, "maps": {}}
    try:
        with tempfile.TemporaryDirectory() as tmp:
            model, origin = tool_use.body_schema(cfg, world, args.seed, torch.device("cpu"), Path(tmp))
        results["body_schema"] = origin
        if args.frames:
            results["frames"] = frame_study(cfg, world, model, args.seed, (None, *(args.wrist_units or ())))
            for k, v in results["frames"].items():
                if k != "poses_deg":
                    print(f"{k:22s}", json.dumps(v if "error" in k else {m: [round(x, 3) for x in xs] for m, xs in v.items()}), flush=True)
            if args.out:
                atomic_write_json(args.out, results)
            return 0
        many = torch.stack([world.random_pose(torch.Generator().manual_seed(args.seed + 1000 + k)) for k in range(30)])
        results["reference_axes"] = reference_axes(model, world, many, cfg.tool_length_m)
        print("the stick's image direction against directions read from the body schema (30 poses):",
              json.dumps(results["reference_axes"]), flush=True)
        held_out = torch.stack([world.random_pose(torch.Generator().manual_seed(args.seed + 1)) for _ in range(1)] +
                               [world.random_pose(torch.Generator().manual_seed(args.seed + 100 + k)) for k in range(7)])
        for name in args.maps:
            outputs, step = MAPS[name]
            for n in args.touches:
                started = time.monotonic()
                study = U.ToolUse(model, "separate", tool_outputs=outputs, tool_step=step)
                world.attach_tool(cfg.tool_length_m)
                rows = U.touch_events(world, n, torch.Generator().manual_seed(args.seed + 2), tool=True)
                world.detach_tool()
                U.learn_from(study.learn_tool_touch, rows, cfg.batch_size, torch.device("cpu"))
                touched = torch.stack([r[0] for r in rows[-8:]])  # the last 8 touched poses
                row = {"touched_poses": measure(study, world, touched, cfg.tool_length_m),
                       "held_out_poses": measure(study, world, held_out, cfg.tool_length_m),
                       "seconds": time.monotonic() - started}
                results["maps"].setdefault(name, {})[str(n)] = row
                print(f"{name:20s} {n:5d} touches: touched poses extent {row['touched_poses']['tool_field_extent_over_length']}, "
                      f"IoU {row['touched_poses']['tool_field_iou_with_stick']}; held-out extent "
                      f"{row['held_out_poses']['tool_field_extent_over_length']}, IoU {row['held_out_poses']['tool_field_iou_with_stick']} "
                      f"({row['seconds']:.0f} s)", flush=True)
    finally:
        world.close()
    if args.out:
        atomic_write_json(args.out, results)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
