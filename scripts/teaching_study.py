"""Experiments 1-3 under the two teaching signals (issue 23, item 1): a table from their runs.

    torchgf -m experiment=exp1_body_schema,exp2_arm_moves,exp3_target_moves seed=0,1,2 threads=1 \\
        experiment.learning.teaching=target_centre,contact_point hydra.sweep.dir=multirun/teaching
    python scripts/teaching_study.py multirun/teaching --out teaching.json

Reads every ``metrics.json`` under the folders given (each run's ``config.yaml`` names its
experiment, seed and teaching signal) and prints, per experiment, signal and seed: the minimum
IoU over the test angles, the proximity-distance Spearman, the median orientation error, and
for Exp. 3 path C's orientation error at its first three and last three oriented steps (the
steps before contact where TH gives an orientation), with whether the last three are no larger
than the first three (the issue's target).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import yaml

from torchgf.atomic_files import atomic_write_json


def _oriented(errors: list) -> list[float]:
    return [e for e in errors if e is not None]


def row(run: Path) -> dict | None:
    metrics_file, config_file = run / "metrics.json", run / "config.yaml"
    if not (metrics_file.is_file() and config_file.is_file()):
        return None
    m = json.loads(metrics_file.read_text())
    cfg = yaml.safe_load(config_file.read_text())
    exp = cfg["experiment"]
    out = {"experiment": exp["name"], "seed": cfg.get("seed"),
           "teaching": exp.get("learning", {}).get("teaching", "target_centre"),
           "iou_min": min(m["iou_by_angle"].values()), "spearman": m.get("proximity_distance_spearman"),
           "orientation_median_deg": m.get("orientation_error_deg_median")}
    path_c = m.get("paths", {}).get("C")
    if exp["name"] == "exp3_target_moves" and path_c is not None:
        errors = _oriented(path_c["orientation_error_deg"])
        first, last = errors[:3], errors[-3:]
        out.update(path_c_first3_deg=first, path_c_last3_deg=last,
                   path_c_last_not_larger=sum(last) / 3 <= sum(first) / 3)
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("folders", nargs="+", type=Path)
    parser.add_argument("--out", type=Path, default=None)
    args = parser.parse_args(argv)
    rows = [r for folder in args.folders for f in sorted(folder.rglob("metrics.json")) if (r := row(f.parent))]
    rows.sort(key=lambda r: (r["experiment"], r["teaching"], r["seed"]))
    for r in rows:
        line = (f"{r['experiment']:18s} {r['teaching']:13s} seed {r['seed']}: IoU min {r['iou_min']:.3f}, "
                f"Spearman {r['spearman']:.3f}, orientation median {r['orientation_median_deg']:.1f} deg")
        if "path_c_first3_deg" in r:
            line += (f"; path C first 3 {', '.join(f'{e:.1f}' for e in r['path_c_first3_deg'])} -> last 3 "
                     f"{', '.join(f'{e:.1f}' for e in r['path_c_last3_deg'])} "
                     f"({'no larger' if r['path_c_last_not_larger'] else 'larger'})")
        print(line)
    if args.out:
        atomic_write_json(args.out, rows)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
