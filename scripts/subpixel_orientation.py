"""Fig. 13's orientation error along Experiment 3's target paths, read by two TH chains from
saved body schemas (``body_schema.pt`` of Exp. 1-3 runs, one per seed) on the default world and
paths, and what limits it near the arm.

    python scripts/subpixel_orientation.py --out /tmp/subpixel.json SEED=PATH [SEED=PATH ...]

The chains: ``whole_pixel`` (round 4's: vision's whole-pixel winner, the mask on the distance to
the nearest pixel of the binary schema, TH's winner refined by two 1-D fits) and ``default``
(the defaults: the centroid of the target's pixels, the mask on the distance to the schema's
sub-pixel outline, TH's winner refined by a 2-D fit). For each seed and path it prints the
orientation error (degrees) at the first three and the last three oriented steps, and, for the
default chain, the same error of two geometric directions from the located target: to the
nearest point of the learned schema's outline (what TH can at best read) and to the nearest
point of the true skin silhouette's outline (what a perfect body schema would give). Every
step's numbers go to ``--out`` (JSON).
"""

from __future__ import annotations

import argparse
import functools
import math

import torch

from torchgf.artifacts import load_artifact
from torchgf.experiments import body_schema_store as store
from torchgf.experiments import jaco_setup
from torchgf.experiments import target_reading
from torchgf.experiments.exp3_target_moves import Config, path_points
from torchgf.atomic_files import atomic_write_json
from torchgf.experiments.metrics import angle_between_deg
from torchgf.functional.fields import contour_segments, half_maximum_region
from torchgf.nn import GaussianMask2d, WinnerTakeAll
from torchgf.vision.color import locate_target

CHAINS = {  # name: (the locator's subpixel, the mask's boundary, TH's winner refinement)
    "whole_pixel": ("none", "pixels", "gaussian"),
    "default": (None, None, None),
}


def nearest_direction(segments: torch.Tensor, point: torch.Tensor) -> torch.Tensor:
    """``(2,)`` px: from ``point`` to the nearest point of the segments ``(S, 2, 2)``."""
    start, along = segments[:, 0], segments[:, 1] - segments[:, 0]
    t = (((point - start) * along).sum(-1) / (along * along).sum(-1).clamp_min(1e-12)).clamp(0, 1)
    foot = start + t[:, None] * along
    return foot[(foot - point).norm(dim=1).argmin()] - point


def path_errors(world, model, cfg: Config, locate, outlines=None) -> dict[str, dict[str, list[float | None]]]:
    """{path: {"th": error per step, and with ``outlines`` {name: segments} one list per outline}};
    None where TH gives no orientation or the target touches."""
    out = {}
    for path in cfg.paths:
        points = path_points(world, path, cfg.arm_angle_deg, cfg.steps)
        r = target_reading.read_targets(world, model, cfg.arm_angle_deg, points, world.target_colour, locate=locate)
        oriented = torch.isfinite(r.orientation_rad) & ~r.touched
        errors = {"th": angle_between_deg(r.orientation_px, r.true_direction_px)}
        for name, segments in (outlines or {}).items():
            directions = torch.stack([nearest_direction(segments, p.double()).float() for p in torch.nan_to_num(r.target_px)])
            errors[name] = angle_between_deg(directions, r.true_direction_px)
        out[path.name] = {k: [float(v) if ok else None for v, ok in zip(e.tolist(), oriented.tolist())] for k, e in errors.items()}
    return out


def _text(values: list[float]) -> str:
    return ", ".join(f"{v:.1f}" for v in values)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("models", nargs="+", help="SEED=PATH to a saved body_schema.pt learned with that seed")
    parser.add_argument("--out", required=True, help="JSON file for every step's error")
    args = parser.parse_args()
    torch.set_num_threads(1)
    cfg = Config()
    results = {}
    for item in args.models:
        seed, path = item.split("=", 1)
        with jaco_setup.make_world(cfg.world, int(seed)) as world:
            model = jaco_setup.make_model(cfg.model, world, cfg.learning, torch.device("cpu"))
            # the stored HE is a sparse artifact: checked and expanded into this model's dense layer
            state, _ = load_artifact(path, kind=store.KIND, name=item, map_location="cpu")
            store.apply_body_schema(state, model, repr(path))
            default_mask, default_winner = model.readout.mask, model.readout.winner
            world.set_arm_angle(cfg.arm_angle_deg)
            world.hide_target()
            silhouette = world.skin_silhouette().clone().double()[None]
            with torch.no_grad():
                schema = model.denoise(model.body_schema(torch.tensor([cfg.arm_angle_deg]))).double()
            blur = default_mask.contour_blur
            outlines = {"schema_outline": contour_segments(half_maximum_region(schema, blur), 0.5)[0],
                        "true_outline": contour_segments(half_maximum_region(silhouette, blur), 0.5)[0]}
            for chain, (subpixel, boundary, winner) in CHAINS.items():
                locate = jaco_setup.make_locator(cfg.vision) if subpixel is None else functools.partial(locate_target, subpixel=subpixel)
                model.readout.mask = default_mask if boundary is None else GaussianMask2d(default_mask.sigma, boundary=boundary)
                model.readout.winner = default_winner if winner is None else WinnerTakeAll("hard", subpixel=winner)
                errors = path_errors(world, model, cfg, locate, outlines if chain == "default" else None)
                results.setdefault(seed, {})[chain] = errors
                for name, per in errors.items():
                    for source, e in per.items():
                        oriented = [v for v in e if v is not None]
                        if not oriented:
                            continue
                        median = sorted(oriented)[len(oriented) // 2]
                        print(f"seed {seed} path {name} {chain:11s} {source:14s}: first three {_text(oriented[:3])}; "
                              f"last three {_text(oriented[-3:])} deg (median over {len(oriented)} oriented steps {median:.1f})",
                              flush=True)
            model.readout.mask, model.readout.winner = default_mask, default_winner
    atomic_write_json(args.out, results)


if __name__ == "__main__":
    main()
