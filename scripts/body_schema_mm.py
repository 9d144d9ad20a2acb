"""The body schema in millimetres (issue 23, item 4).

For every skin point that teaches HE (a touchable taxel, EIT cell, or the tool's grip taxel), at
held-out arm poses: the sub-pixel peak of its learned field (HE with that one point active) is
back-projected through the camera model (:meth:`torchgf.sim.camera.PinholeCamera.field_peaks_on_plane`)
onto the plane through the point's true position parallel to the arm's motion plane, and the
error is the distance in mm from the point's true position. The curves: median and p90 of that
error against the touch events learned, for one joint with taxels, one joint with the EIT sheet,
three joints (per part) and the tool (its error is the distance to the stick's axis: a tool
touch lands anywhere along the stick and drives the one grip taxel, so the tool point's true
position is the segment, not a point). On the same axes: one pixel's footprint at the arm's
depth, and the self-touch calibration anchor (Stepanova, Pajdla & Hoffmann, RA-L 2019: about
2 mm with 50 poses, about 1 mm with 100; their x is calibration poses, not touch events).

Also measured, the teaching signal's own error: where vision saw the touching ball (the paper's
``target_centre`` signal) back-projected the same way, against the touched point.

    python scripts/body_schema_mm.py                       # every curve, the default event counts
    python scripts/body_schema_mm.py --kinds taxels --events 1200   # quick

Writes ``body_schema_mm.json`` and ``body_schema_mm.png`` into ``--out``; prints the numbers.
"""

from __future__ import annotations

import argparse
import copy
import json
import math
import time
from pathlib import Path

import torch
from hydra_zen import instantiate
from omegaconf import OmegaConf

from torchgf.experiments import body_schema_learning, exp1_body_schema, jaco_setup, multi_joint, touch_stream
from torchgf.experiments import tool_reach, tool_use

KINDS = ("taxels", "eit", "multi_joint", "tool")
# the 1-joint angles where the error is read: every 10 degrees between the stream's draws' limits
# (0 and 100 are left out: the motor code is cut there, a border, not the schema, would be measured)
ANGLES_DEG = [5.0 + 10.0 * k for k in range(10)]
ANCHOR = ((50, 2.0), (100, 1.0))  # Stepanova, Pajdla & Hoffmann RA-L 2019: (calibration poses, mm)


def summary(errors_m: torch.Tensor) -> dict:
    """Median, p90 and max of errors (m) in mm, and their count."""
    mm = errors_m.double().flatten() * 1000.0
    return {"median_mm": float(mm.median()), "p90_mm": float(torch.quantile(mm, 0.9)), "max_mm": float(mm.max()),
            "n": int(mm.numel())}


def point_errors(camera, fields: torch.Tensor, true_points: torch.Tensor, plane_normal: torch.Tensor,
                 taught_points: torch.Tensor | None = None) -> dict:
    """The back-projected sub-pixel peak of each field ``(N, H, W)`` against its true point ``(N, 3)`` m;
    with ``taught_points`` ``(N, 3)`` (where the teaching signal puts that point, on the same
    plane), also against those: the learning's own error, without the signal's bias."""
    peaks = camera.field_peaks_on_plane(fields.double(), true_points, plane_normal)
    error = (peaks.points - true_points).norm(dim=1)
    px = (peaks.pixels - camera.project(true_points)).norm(dim=1)
    out = {**summary(error), "median_px": float(px.median())}
    if taught_points is not None:
        out["to_taught_median_mm"] = float((peaks.points - taught_points).norm(dim=1).median()) * 1000.0
    return out


PARTIAL: dict = {"path": None}  # where each curve point is also written as it comes (a long run killed keeps its curve)


def save_partial(kind: str, curve: list) -> None:
    if PARTIAL["path"] is not None:
        Path(PARTIAL["path"]).with_name(f"partial_{kind}.json").write_text(json.dumps(curve))


def one_hot(index: torch.Tensor, n: int, device) -> torch.Tensor:
    """``(N, n)`` tactile vectors with the one point ``index[k]`` active (1.0, above every touch threshold)."""
    touch = torch.zeros(index.numel(), n, device=device)
    touch[torch.arange(index.numel()), index.to(device)] = 1.0
    return touch


# -- one joint ---------------------------------------------------------------------------------
def one_joint(skin: str, seed: int, n_events: int | None, device) -> dict:
    cfg = OmegaConf.structured(exp1_body_schema.Config)
    cfg.world.skin = skin
    cfg.learning.compare_ungated = cfg.learning.compare_factored = False  # HE alone: the comparisons teach nothing here
    if n_events is not None:
        cfg.learning.n_events = n_events
    world = jaco_setup.make_world(cfg.world, seed)
    try:
        points = touch_stream.touchable_taxels(world, cfg.learning.touch_max_phi_deg)
        true, taught = [], []
        for a in ANGLES_DEG:
            world.set_arm_angle(a)
            true.append(world.taxel_positions()[points])
            for k in points.tolist():  # the ball's centre when it touches that point (target_centre teaches its image)
                centre = world.touch_taxel(k).target_position
                taught.append(world.camera.unproject_to_plane(world.camera.project(centre)[None], true[-1][len(taught) % points.numel()],
                                                              world.plane_normal)[0])
        world.hide_target()
        true, taught = torch.cat(true), torch.stack(taught)  # (A * P, 3), angle-major
        angles = torch.tensor(ANGLES_DEG, device=device).repeat_interleave(points.numel())
        normal = world.plane_normal
        camera = world.camera
        truths = body_schema_learning.true_skin_silhouettes(world, cfg.learning.eval_angles_deg)
        started = time.monotonic()
        stream = touch_stream.record_stream(world, cfg.learning, torch.Generator().manual_seed(seed),
                                            jaco_setup.make_locator(cfg.vision))
        stream_s = time.monotonic() - started
        curve = []
        threshold = jaco_setup.touch_threshold(world, cfg.learning)
        touches_so_far = ((stream.skin.amax(1) > threshold) & stream.seen).cumsum(0)  # the events that teach HE

        def on_eval(done: int, model) -> None:
            with torch.no_grad():
                fields = model.arm_field(angles, one_hot(points.repeat(len(ANGLES_DEG)), model.n_taxels, device))
            curve.append({"events": int(touches_so_far[done - 1]), "stream_events": done,
                          **point_errors(camera, fields.cpu(), true, normal, taught)})
            save_partial(skin, curve)

        started = time.monotonic()
        learned = body_schema_learning.learn_body_schema(stream, cfg, world, truths, device, on_eval=on_eval)
        learn_s = time.monotonic() - started
        teaching = teaching_signal_error(world, stream, learned["model"].touch_threshold)
        depth = camera.depth(true)
        bias = (taught - true).norm(dim=1)  # the ball centre's image against the point, on its plane
        return {"skin": skin, "n_events": int(cfg.learning.n_events), "touch_events": learned["touch_events"],
                "n_points": int(points.numel()), "angles_deg": ANGLES_DEG, "curve": curve,
                "teaching_signal": teaching, "ball_centre_offset": summary(bias), "min_iou": min(learned["final_iou"]["touch_gated"].values()),
                "footprint_mm_at_points": float(camera.pixel_footprint(depth).median()) * 1000.0,
                "footprint_mm_at_motion_plane": float(camera.pixel_footprint(float(camera.depth(world.plane_point)))) * 1000.0,
                "seconds": {"stream": stream_s, "learning_and_measuring": learn_s}}
    finally:
        world.close()


def teaching_signal_error(world, stream, threshold: float) -> dict:
    """Where vision saw the touching ball, back-projected to the touched taxel's plane, against
    the taxel: the error of the paper's teaching signal itself (its floor for the schema)."""
    errors = []
    felt = (stream.skin.amax(1) > threshold) & stream.seen & (stream.touched >= 0)
    for k in felt.nonzero().flatten().tolist():
        world.set_arm_angle(float(stream.angle_deg[k]))
        point = world.taxel_positions()[int(stream.touched[k])]
        seen = world.camera.unproject_to_plane(stream.target_px[k:k + 1].double(), point, world.plane_normal)[0]
        errors.append(float((seen - point).norm()))
    return summary(torch.tensor(errors))


# -- three joints and the tool -------------------------------------------------------------------
def three_joints(seed: int, n_events: int | None, n_tool_touches: int | None, with_tool: bool, device) -> dict:
    cfg = OmegaConf.structured(multi_joint.Config)
    if n_events is not None:
        cfg.n_events = n_events
    tool_cfg = OmegaConf.structured(tool_use.Config)
    with instantiate(cfg.world, seed=seed) as world:
        model = multi_joint.make_model(cfg, world, device)
        held_out = torch.Generator().manual_seed(int(seed) + 1_000_003)  # multi_joint's held-out poses
        eval_poses = torch.stack([world.random_pose(held_out) for _ in range(cfg.n_eval_poses)])
        world.hide_target()
        truths = {part: [] for part in world.parts}
        rows = {part: ([], [], []) for part in world.parts}  # (pose index, taxel, true point)
        for k, pose in enumerate(eval_poses):
            world.set_pose(pose)
            for part in world.parts:
                truths[part].append(world.true_silhouette(part))
                index = world.touchable_taxels(part)
                rows[part][0].append(torch.full((index.numel(),), k))
                rows[part][1].append(index)
                rows[part][2].append(world.taxels()[0][index])
        truths = {part: torch.stack(masks) for part, masks in truths.items()}
        rows = {part: tuple(torch.cat(r) for r in value) for part, value in rows.items()}
        normal, camera = world.plane_normal, world.camera
        poses = eval_poses.float().to(device)
        curve = []

        def measure(done: int, m) -> None:
            entry = {"events": done}
            with torch.no_grad():
                for part, (pose_index, taxel, true) in rows.items():
                    fields = m.arm_field(poses[pose_index.to(device)], one_hot(taxel, m.n_taxels, device))
                    entry[part] = point_errors(camera, fields.cpu(), true, normal)
            curve.append(entry)
            save_partial("multi_joint", curve)

        started = time.monotonic()
        learned = multi_joint.learn(cfg, world, model, torch.Generator().manual_seed(int(seed)), poses, truths, device,
                                    on_eval=measure)
        out = {"n_events": int(cfg.n_events), "touch_events": learned["touch_events"], "curve": curve,
               "n_points": {p: int(r[1].numel()) for p, r in rows.items()}, "n_eval_poses": int(cfg.n_eval_poses),
               "min_iou": {p: c[-1][1] for p, c in learned["curves"].items()},
               "footprint_mm_at_points": float(camera.pixel_footprint(torch.cat([r[2] for r in rows.values()]) @ camera.extrinsic[2, :3]
                                                                      + camera.extrinsic[2, 3]).median()) * 1000.0,
               "seconds": {"learning_and_measuring": time.monotonic() - started}}
        if with_tool:
            out["tool"] = tool(world, model, eval_poses, tool_cfg, n_tool_touches, seed, device)
    return out


def _distance_to_segment(p: torch.Tensor, a: torch.Tensor, b: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """Distance from points ``p (N, 3)`` to segments ``a``-``b`` ``(N, 3)``, and the fraction along them."""
    ab = b - a
    t = ((p - a) * ab).sum(1) / (ab * ab).sum(1)
    nearest = a + t.clamp(0, 1)[:, None] * ab
    return (p - nearest).norm(dim=1), t


def tool(world, model, eval_poses, tool_cfg, n_touches: int | None, seed: int, device) -> dict:
    """The separate tool map (tool_use's ``separate`` variant) learned from tool touches; its grip
    taxel's field peak against the stick's axis, at the held-out poses."""
    n_touches = int(tool_cfg.n_tool_touches if n_touches is None else n_touches)
    study = tool_reach.ToolUse(copy.deepcopy(model), "separate", tool_outputs="separable")  # its per-taxel fields
    hand = model.slices["hand"]
    grip = torch.tensor([world.grip_taxel - hand.start])
    world.attach_tool(float(tool_cfg.tool_length_m))
    axes = []
    for pose in eval_poses:
        world.set_pose(pose)
        axes.append(world.tool_axis())
    grips, tips = torch.stack([a[0] for a in axes]), torch.stack([a[1] for a in axes])
    poses = eval_poses.float().to(device)
    generator = torch.Generator().manual_seed(int(seed) + 7)  # the tool touches' own draws
    curve, done = [], 0
    started = time.monotonic()
    while done < n_touches:
        n = min(int(tool_cfg.eval_every), n_touches - done)
        rows = tool_reach.touch_events(world, n, generator, tool=True)
        tool_reach.learn_from(study.learn_tool_touch, rows, int(tool_cfg.batch_size), device)
        done += n
        with torch.no_grad():
            fields = study.tool.arm_field(poses, one_hot(grip.repeat(poses.shape[0]), study.tool.n_taxels, device))
        peaks = world.camera.field_peaks_on_plane(fields.double().cpu(), grips, world.plane_normal)
        distance, along = _distance_to_segment(peaks.points, grips, tips)
        curve.append({"events": done, **summary(distance), "median_along_fraction": float(along.median())})
    world.detach_tool()
    return {"n_touches": n_touches, "length_m": float(tool_cfg.tool_length_m), "curve": curve,
            "seconds": time.monotonic() - started}


# -- the figure -------------------------------------------------------------------------------
def figure(results: dict, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8.0, 5.2))
    series = []
    for skin, label, colour in (("taxels", "1 joint, taxels", "C0"), ("eit", "1 joint, EIT sheet", "C1")):
        if skin in results:
            series.append((label, colour, results[skin]["curve"]))
    mj = results.get("multi_joint")
    if mj is not None:
        for part, colour in zip(("upper_arm", "forearm", "hand"), ("C2", "C4", "C5")):
            series.append((f"3 joints, {part.replace('_', ' ')}", colour, [{"events": e["events"], **e[part]} for e in mj["curve"]]))
        if "tool" in mj:
            series.append(("tool (to the stick's axis; x = tool touches)", "C3", mj["tool"]["curve"]))
    for label, colour, curve in series:
        events = [e["events"] for e in curve]
        ax.plot(events, [e["median_mm"] for e in curve], "-", color=colour, label=f"{label}: median")
        ax.plot(events, [e["p90_mm"] for e in curve], ":", color=colour, label=f"{label}: p90")
    footprints = {k: results[k]["footprint_mm_at_points"] for k in ("taxels", "eit", "multi_joint") if k in results}
    if footprints:
        fp = next(iter(footprints.values()))
        ax.axhline(fp, color="k", lw=1.0, ls="--")
        ax.annotate(f"one pixel at the arm's depth (1 joint): {fp:.1f} mm", (0.01, fp), xycoords=("axes fraction", "data"),
                    xytext=(0, -10), textcoords="offset points", fontsize=8)
    if "taxels" in results:  # the floor of the paper's signal: where the ball's centre is seen, not the skin
        floor = results["taxels"]["teaching_signal"]["median_mm"]
        ax.axhline(floor, color="0.5", lw=1.0, ls="-.")
        ax.annotate(f"the teaching signal itself (ball centre seen vs taxel), 1 joint: median {floor:.1f} mm",
                    (0.01, floor), xycoords=("axes fraction", "data"), xytext=(0, 3), textcoords="offset points",
                    fontsize=8, color="0.35")
    ax.plot([a[0] for a in ANCHOR], [a[1] for a in ANCHOR], "kD", ms=6,
            label="self-touch calibration (Stepanova et al. 2019), x = poses")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("touch events learned (the events that teach HE; tool: tool touches)")
    ax.set_ylabel("error of the back-projected field peak, mm (log)")
    ax.set_title("The body schema in millimetres: the sub-pixel peak of each skin point's learned field,\n"
                 "back-projected to the point's plane, against its true position", fontsize=10)
    ax.grid(True, which="both", alpha=0.25)
    ax.legend(fontsize=6.5, ncol=2, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def table(results: dict) -> str:
    """The curves as markdown rows: kind, events, median (p90) mm, median px."""
    lines = ["| skin points | events | median mm (p90) | median px | median mm to the taught point |", "|---|---|---|---|---|"]
    rows = []
    for skin in ("taxels", "eit"):
        if skin in results:
            rows += [(f"1 joint, {skin}", e) for e in results[skin]["curve"]]
    mj = results.get("multi_joint")
    if mj is not None:
        for part in ("upper_arm", "forearm", "hand"):
            rows += [(f"3 joints, {part}", {"events": e["events"], **e[part]}) for e in mj["curve"]]
        if "tool" in mj:
            rows += [("tool (to the stick's axis)", e) for e in mj["tool"]["curve"]]
    for name, e in rows:
        taught = e.get("to_taught_median_mm")
        lines.append(f"| {name} | {e['events']} | {e['median_mm']:.1f} ({e['p90_mm']:.1f}) | {e.get('median_px', float('nan')):.2f} | "
                     f"{'' if taught is None else f'{taught:.1f}'} |")
    return "\n".join(lines)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--kinds", nargs="+", choices=KINDS, default=list(KINDS))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--events", type=int, default=None, help="1-joint learning events (default: LearningSettings')")
    parser.add_argument("--multi-joint-events", type=int, default=None, help="3-joint events (default: multi_joint's)")
    parser.add_argument("--tool-touches", type=int, default=None, help="tool touches (default: tool_use's)")
    parser.add_argument("--out", type=Path, default=Path("outputs/body_schema_mm"))
    parser.add_argument("--replot", type=Path, nargs="+", default=None,
                        help="body_schema_mm.json files of earlier runs: merge them, redraw the figure into --out, print the table")
    args = parser.parse_args()
    if args.replot:
        merged: dict = {}
        for path in args.replot:
            merged.update(json.loads(path.read_text()))
        args.out.mkdir(parents=True, exist_ok=True)
        figure(merged, args.out / "body_schema_mm.png")
        print(table(merged))
        return
    args.out.mkdir(parents=True, exist_ok=True)
    device = torch.device("cpu")
    PARTIAL["path"] = args.out / "body_schema_mm.json"
    results: dict = {"seed": args.seed}
    for skin in ("taxels", "eit"):
        if skin in args.kinds:
            started = time.monotonic()
            results[skin] = one_joint(skin, args.seed, args.events, device)
            results[skin]["seconds"]["total"] = time.monotonic() - started
            print(skin, json.dumps({k: v for k, v in results[skin].items() if k != "curve"}), results[skin]["curve"][-1])
    if "multi_joint" in args.kinds or "tool" in args.kinds:
        started = time.monotonic()
        results["multi_joint"] = three_joints(args.seed, args.multi_joint_events, args.tool_touches, "tool" in args.kinds, device)
        results["multi_joint"]["seconds"]["total"] = time.monotonic() - started
        print("multi_joint", results["multi_joint"]["curve"][-1], results["multi_joint"].get("tool", {}).get("curve", [None])[-1])
    (args.out / "body_schema_mm.json").write_text(json.dumps(results, indent=1))
    figure(results, args.out / "body_schema_mm.png")
    print("wrote", args.out / "body_schema_mm.json", args.out / "body_schema_mm.png")


if __name__ == "__main__":
    main()
