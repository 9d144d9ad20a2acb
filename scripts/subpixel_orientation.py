"""Fig. 13's orientation error along Experiment 3's target paths with TH's winner read out to the
whole pixel or to a sub-pixel position (torchgf.nn.WinnerTakeAll(subpixel=...)), from saved body
schemas (``body_schema.pt`` of Exp. 1-3 runs, one per seed), on the default world and paths.

    python scripts/subpixel_orientation.py --out /tmp/subpixel.json SEED=PATH [SEED=PATH ...]

Prints, per seed, path and read-out, the orientation error (degrees) at the first three and the
last three oriented steps, and writes every step's error to ``--out`` (JSON).
"""

from __future__ import annotations

import argparse
import math

import torch

from torchgf.experiments import jaco_protocol as P
from torchgf.experiments.exp3_target_moves import Config, path_points
from torchgf.experiments.io import atomic_write_json
from torchgf.experiments.metrics import angle_between_deg
from torchgf.nn import WinnerTakeAll

READOUTS = ("none", "gaussian", "parabolic")


def path_errors(world, model, cfg: Config) -> dict[str, list[float | None]]:
    """{path name: the orientation error (deg, None: no orientation or a touch) per step}."""
    out = {}
    for path in cfg.paths:
        points = path_points(world, path, cfg.arm_angle_deg, cfg.steps)
        r = P.read_targets(world, model, cfg.arm_angle_deg, points, world.target_colour)
        error = angle_between_deg(r.orientation_px, r.true_direction_px)
        error = error.where(torch.isfinite(r.orientation_rad) & ~r.touched, torch.tensor(math.nan))
        out[path.name] = [None if not math.isfinite(v) else v for v in error.tolist()]
    return out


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
        with P.make_world(cfg.world, int(seed)) as world:
            model = P.make_model(cfg.model, world, cfg.learning, torch.device("cpu"))
            state = torch.load(path, map_location="cpu", weights_only=True)["state_dict"]
            missing, unexpected = model.load_state_dict(state, strict=False)
            if unexpected or set(missing) - {"motor._extra_state"}:  # files from before the motor code kept its settings
                raise ValueError(f"{path}: not a body schema of this model (missing {missing}, unexpected {unexpected})")
            for readout in READOUTS:
                model.winner = WinnerTakeAll("hard", subpixel=readout)  # BodySchema's one-line change
                errors = path_errors(world, model, cfg)
                results.setdefault(seed, {})[readout] = errors
                for name, e in errors.items():
                    oriented = [v for v in e if v is not None]
                    first, last = oriented[:3], oriented[-3:]
                    print(f"seed {seed} path {name} winner {readout:9s}: first three "
                          f"{', '.join(f'{v:.1f}' for v in first)}; last three {', '.join(f'{v:.1f}' for v in last)} deg "
                          f"(median over {len(oriented)} oriented steps {sorted(oriented)[len(oriented) // 2]:.1f})", flush=True)
    atomic_write_json(args.out, results)


if __name__ == "__main__":
    main()
