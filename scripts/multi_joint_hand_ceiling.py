"""What caps the hand's IoU in the multi_joint experiment (``python scripts/multi_joint_hand_ceiling.py [--seed 0]
[--image-width 320 --image-height 240]``).

At the multi_joint experiment's held-out poses (the same draws as ``experiment=multi_joint seed=S``), for each skin
part: the IoU with its true silhouette of (a) the silhouette itself passed through the body
schema's denoising (what the denoising alone keeps), (b) the oracle (the denoised sum of the
teaching fields of a target touching each touchable taxel, exactly: the multi_joint experiment's ``oracle_iou``); and,
per pose, how many of the part's taxels face the camera and how far (px) the centroid of the
touches that vision sees lies from the silhouette's. Prints one line per pose, worst oracle first.
"""

from __future__ import annotations

import argparse

import torch

from torchgf.experiments import multi_joint
from torchgf.experiments.metrics import iou
from torchgf.sim.jaco.multi_joint_world import MultiJointWorld


def centroid(mask: torch.Tensor) -> torch.Tensor:
    rows, columns = torch.nonzero(mask, as_tuple=True)
    return torch.stack([columns.double().mean(), rows.double().mean()])


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--part", default="hand", choices=["upper_arm", "forearm", "hand"])
    parser.add_argument("--image-width", type=int, default=multi_joint.WORLD_DEFAULT_WIDTH,
                        help="the camera's width, px (the pixel settings follow it: multi_joint.camera_scale)")
    parser.add_argument("--image-height", type=int, default=None, help="its height, px (default: the default camera's aspect)")
    args = parser.parse_args(argv)
    cfg = multi_joint.Config()
    height = args.image_height if args.image_height is not None else args.image_width * 3 // 4
    with MultiJointWorld(seed=args.seed, image_width=args.image_width, image_height=height) as world:
        # the weights are not read (only the teaching field and the denoising): none allocated
        model = multi_joint.make_model(cfg, world, torch.device("meta"))
        held_out = torch.Generator().manual_seed(args.seed + 1_000_003)  # as multi_joint.run
        poses = torch.stack([world.random_pose(held_out) for _ in range(cfg.n_eval_poses)])
        world.hide_target()
        lift = world.target_radius - world.config["touch_depth"]
        rows = []
        for k, pose in enumerate(poses):
            world.set_pose(pose)
            truth = world.true_silhouette(args.part)
            positions, normals = world.taxels()
            index = world.touchable_taxels(args.part)
            px = world.camera.project(positions[index] + lift * normals[index]).float()
            with torch.no_grad():
                oracle = model.denoise(model.teaching_field(px).sum(0, keepdim=True))[0] > 0.5
                kept = model.denoise(truth[None].to(torch.float32))[0] > 0.5
            offset = float((px.double().mean(0) - centroid(truth)).norm())
            rows.append((iou(oracle, truth), k, pose.tolist(), int(truth.sum()), iou(kept, truth), index.numel(), offset))
    for o, k, pose, area, kept, n, offset in sorted(rows):
        print(f"pose {k:2d} ({', '.join(f'{v:.0f}' for v in pose)} deg): silhouette {area} px; denoised silhouette IoU {kept:.2f}; "
              f"oracle IoU {o:.2f}; {n} taxels face the camera, their touches' centroid {offset:.2f} px off the silhouette's")


if __name__ == "__main__":
    main()
