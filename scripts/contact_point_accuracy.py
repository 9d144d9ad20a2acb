"""Where the teaching signal lands during learning, by arm angle (issue 23, item 1).

Exp. 1's default config (``experiment.learning.teaching``: ``contact_point`` by default here, or
``target_centre``), the touch-gated learner alone (the comparison learners do not change it):
at every touch event that teaches HE, the distance in px from the pixel the signal teaches (the
contact-point estimate, read from the schema learned so far) to the touched taxel's true pixel,
beside that of the ball's seen centre; medians and p90 by arm-angle bin and by half of the
stream, and the final IoU at the test angles (the run's own, the same as Exp. 1's).

    python scripts/contact_point_accuracy.py --seeds 0 1 2 [--teaching contact_point] [--out DIR]

Writes ``DIR/contact_point_accuracy.json`` and prints a Markdown table.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

import torch
from omegaconf import OmegaConf

from torchgf.atomic_files import atomic_write_json
from torchgf.experiments import body_schema_learning, jaco_setup, touch_stream
from torchgf.experiments.teaching_signal import TEACHING_SIGNALS

#: Arm-angle bins (degrees): 20° apart, and finer toward the end of the coded range (100°).
BINS = ((0, 20), (20, 40), (40, 60), (60, 80), (80, 90), (90, 95), (95, 100))


def _config(teaching: str):
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from torchgf.experiments import register_configs
    from torchgf.resources import config_dir

    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        cfg = compose(config_name="config", overrides=[
            "experiment=exp1_body_schema", f"experiment.learning.teaching={teaching}",
            "experiment.learning.compare_ungated=false", "experiment.learning.compare_factored=false"])
    return OmegaConf.to_object(cfg.experiment)


def _summary(errors: list[float]) -> dict:
    ranked = sorted(errors)
    return {"n": len(ranked), "median": statistics.median(ranked), "p90": ranked[int(0.9 * (len(ranked) - 1))]}


def bin_errors(rows: list[dict]) -> list[dict]:
    """``rows`` (``angle``, ``taught_err``, ``centre_err``, in stream order) -> per angle bin and half
    of the stream, the summaries of both errors."""
    half = len(rows) // 2
    out = []
    for lo, hi in BINS:
        for name, part in (("first half", rows[:half]), ("second half", rows[half:])):
            r = [x for x in part if lo <= x["angle"] < hi or (hi == BINS[-1][1] and x["angle"] == hi)]
            if r:
                out.append({"bin": [lo, hi], "half": name, "taught": _summary([x["taught_err"] for x in r]),
                            "centre": _summary([x["centre_err"] for x in r])})
    return out


def measure(seed: int, teaching: str) -> dict:
    cfg = _config(teaching)
    device = torch.device("cpu")
    taught = torch.full((cfg.learning.n_events, 2), float("nan"))

    def on_teach(rows: slice, pixels: torch.Tensor) -> None:
        taught[rows] = pixels.detach().cpu().float()

    with jaco_setup.make_world(cfg.world, seed) as world:
        truths = body_schema_learning.true_skin_silhouettes(world, cfg.learning.eval_angles_deg)
        stream = touch_stream.record_stream(world, cfg.learning, torch.Generator().manual_seed(seed),
                                            jaco_setup.make_locator(cfg.vision))
        learned = body_schema_learning.learn_body_schema(stream, cfg, world, truths, device, on_teach=on_teach)
        teaches = stream.seen & (stream.skin.amax(1) > learned["model"].touch_threshold) & (stream.touched >= 0)
        rows = []
        for i in torch.nonzero(teaches).flatten().tolist():
            world.set_arm_angle(float(stream.angle_deg[i]))
            truth = world.taxel_pixels()[int(stream.touched[i])].float()
            rows.append({"angle": float(stream.angle_deg[i]), "taught_err": float((taught[i] - truth).norm()),
                         "centre_err": float((stream.target_px[i].float() - truth).norm())})
    return {"seed": seed, "teaching": teaching, "iou_by_angle": {f"{a:g}": v for a, v in learned["final_iou"]["touch_gated"].items()},
            "touch_events": len(rows), "bins": bin_errors(rows)}


def table(results: list[dict]) -> str:
    lines = ["| seed | IoU at 100° | angle bin | half | taught: median / p90 (px) | centre: median / p90 (px) |",
             "|---|---|---|---|---|---|"]
    for r in results:
        for b in r["bins"]:
            lines.append(f"| {r['seed']} | {r['iou_by_angle'].get('100', float('nan')):.3f} | {b['bin'][0]}-{b['bin'][1]}° | {b['half']} | "
                         f"{b['taught']['median']:.2f} / {b['taught']['p90']:.2f} | {b['centre']['median']:.2f} / {b['centre']['p90']:.2f} |")
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--teaching", choices=TEACHING_SIGNALS, default="contact_point")
    parser.add_argument("--out", type=Path, default=Path("."))
    args = parser.parse_args(argv)
    torch.set_num_threads(1)
    results = []
    for seed in args.seeds:
        results.append(measure(seed, args.teaching))
        atomic_write_json(args.out / "contact_point_accuracy.json", results)
        print(f"seed {seed}: IoU {results[-1]['iou_by_angle']}", flush=True)
    print(table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
