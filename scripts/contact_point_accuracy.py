"""Where the teaching signal lands during learning, by arm angle (issue 23, item 1).

Exp. 1's default config (``experiment.learning.teaching``: ``contact_point`` by default here, or
``target_centre``), the touch-gated learner alone (the comparison learners do not change it):
at every touch event that teaches HE, the distance in px from the pixel the signal teaches (the
contact-point estimate, read from the schema learned so far) to the touched taxel's true pixel,
beside that of the ball's seen centre; medians and p90 by arm-angle bin and by half of the
stream, and the final IoU at the test angles (the run's own, the same as Exp. 1's). Per taxel at
each test angle: where its own learned field lies against its true pixel, how much teaching the
angle's motor code received from its touches, and from which side (:func:`per_taxel_fields`).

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
from torchgf.experiments.metrics import iou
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
        where = per_taxel_fields(world, learned["model"], stream, teaches, cfg.learning.eval_angles_deg, truths)
    return {"seed": seed, "teaching": teaching, "iou_by_angle": {f"{a:g}": v for a, v in learned["final_iou"]["touch_gated"].items()},
            "touch_events": len(rows), "bins": bin_errors(rows), "per_taxel": where}


@torch.no_grad()
def per_taxel_fields(world, model, stream, teaches: torch.Tensor, angles_deg, truths: dict) -> dict:
    """Where each taxel's learned field lies at each test angle, and what taught it there.

    For each taxel in view: the centroid of its own field (HE with that taxel alone active, its
    positive part) against the taxel's true pixel, px; its exposure at the angle (the teaching
    touches' motor codes projected on the angle's code, sum_i touch_i x(angle_i).x(a) / x(a).x(a):
    the number of touches exactly at ``a`` that would teach as much); and the exposure-weighted
    mean angle of those touches minus ``a`` (the code's unit at the end of the coded range is
    taught from one side only); its field's peak. And the body schema's IoU with the true skin
    silhouette (``truths`` by angle) as learned (the sum of the taxels' fields, Exp. 1's) and with
    every taxel's field scaled to the same peak: what the denoising's threshold, a fraction of the
    summed field's peak, makes of uneven amplitudes. Returns per angle the per-taxel lists and
    their summaries (the IoU as learned is Exp. 1's, to float rounding: the fields summed here are
    the body schema's terms)."""
    touch = torch.where(stream.skin > model.touch_threshold, stream.skin, torch.zeros_like(stream.skin))[teaches].double()
    x = model.motor(stream.angle_deg[teaches].to(model.motor.centers.dtype)).double()
    out = {}
    for a in angles_deg:
        xa = model.motor(torch.tensor([float(a)], dtype=model.motor.centers.dtype)).double()[0]
        w = (x @ xa) / (xa @ xa)  # (N,): each teaching touch's share at the angle
        exposure = touch.T @ w  # (T,)
        mean_angle = (touch.T @ (w * stream.angle_deg[teaches].double())) / exposure.clamp_min(1e-12)
        world.set_arm_angle(float(a))
        truth, visible = world.taxel_pixels().double(), world.visible_taxels()
        eye = torch.eye(model.n_taxels, dtype=model.motor.centers.dtype)
        raw = model.arm_field(torch.full((model.n_taxels,), float(a)), eye).double()
        fields = raw.clamp_min(0)
        mass = fields.flatten(1).sum(1)
        ys, xs = torch.meshgrid(torch.arange(fields.shape[1], dtype=torch.float64),
                                torch.arange(fields.shape[2], dtype=torch.float64), indexing="ij")
        centroid = torch.stack([(fields * xs).flatten(1).sum(1), (fields * ys).flatten(1).sum(1)], 1) / mass.clamp_min(1e-300)[:, None]
        error = (centroid - truth).norm(dim=1)
        peak = fields.flatten(1).amax(1)
        equal = raw / peak.clamp_min(1e-300)[:, None, None]
        schema_iou = {name: iou((model.denoise(f.sum(0, keepdim=True).to(model.motor.centers.dtype)) > 0.5)[0].cpu(),
                                truths[float(a)])
                      for name, f in (("as_learned", raw), ("equal_peaks", equal))}
        taxels = [t for t in range(model.n_taxels) if bool(visible[t]) and float(mass[t]) > 0]
        rows = [{"taxel": t, "error_px": float(error[t]), "exposure": float(exposure[t]), "peak": float(peak[t]),
                 "mean_angle_offset_deg": float(mean_angle[t] - a)} for t in taxels]
        peaks = sorted(r["peak"] for r in rows)
        errs = sorted(r["error_px"] for r in rows)
        out[f"{a:g}"] = {"taxels": rows, "n_in_view_learned": len(rows), "n_in_view": int(visible.sum()),
                         "error_px_median": statistics.median(errs) if errs else None,
                         "error_px_max": errs[-1] if errs else None,
                         "exposure_median": statistics.median(r["exposure"] for r in rows) if rows else None,
                         "n_exposure_below_1": sum(r["exposure"] < 1.0 for r in rows),
                         "mean_angle_offset_median_deg": statistics.median(r["mean_angle_offset_deg"] for r in rows) if rows else None,
                         "peak_p10_over_p90": peaks[int(0.1 * (len(peaks) - 1))] / peaks[int(0.9 * (len(peaks) - 1))] if peaks else None,
                         "schema_iou": schema_iou}
    return out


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
        for a, v in results[-1]["per_taxel"].items():
            print(f"  {a:>4}°: {v['n_in_view_learned']}/{v['n_in_view']} taxels in view learned; field centroid to taxel "
                  f"{v['error_px_median']:.2f} px median ({v['error_px_max']:.2f} max); exposure median {v['exposure_median']:.1f}, "
                  f"{v['n_exposure_below_1']} below 1; taught from {v['mean_angle_offset_median_deg']:+.2f}° (median); "
                  f"field peaks p10/p90 {v['peak_p10_over_p90']:.2f}; IoU as learned {v['schema_iou']['as_learned']:.3f}, "
                  f"equal peaks {v['schema_iou']['equal_peaks']:.3f}", flush=True)
    print(table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
