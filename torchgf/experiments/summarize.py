"""``torchgf-summarize MULTIRUN_DIR``: every run's ``metrics.json`` of a Hydra sweep into a CSV and
a figure of the mean and spread across seeds for each configuration.

A run's configuration is its command-line overrides (``.hydra/overrides.yaml``) without
``seed``; its scalar metrics are the numbers of ``metrics.json``, nested keys joined by dots
(lists, such as learning curves, are left out). Writes, atomically, into MULTIRUN_DIR:

- ``runs.csv``: one row per run (configuration, seed, every scalar metric);
- ``summary.csv``: one row per configuration and metric: n, mean, std, min, max;
- ``summary.png``: for each metric, the mean across seeds per configuration with the standard
  deviation as an error bar and every seed as a dot.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import statistics
import sys
import warnings
from pathlib import Path

from torchgf.atomic_files import atomic_savefig, atomic_write_text


def flatten(metrics: dict, prefix: str = "") -> dict[str, float]:
    """Nested dicts of numbers -> {"a.b.c": value}; lists, strings and None are left out."""
    out: dict[str, float] = {}
    for key, value in metrics.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, name + "."))
        elif isinstance(value, bool):
            out[name] = float(value)
        elif isinstance(value, (int, float)) and key != "seed":
            out[name] = float(value)
    return out


def _overrides(run_dir: Path) -> list[str]:
    path = run_dir / ".hydra" / "overrides.yaml"
    if not path.is_file():
        return []
    import yaml

    return [str(o) for o in (yaml.safe_load(path.read_text()) or [])]


def _refuse_constant(name: str) -> float:
    raise ValueError(f"it holds {name}, and metrics are finite numbers or null")


def read_metrics(path: Path) -> dict:
    """A run's metrics.json as a dict; a file that is not valid JSON, not an object, or holds
    NaN/Infinity raises ValueError with the reason."""
    try:
        metrics = json.loads(path.read_text(), parse_constant=_refuse_constant)
    except json.JSONDecodeError as exc:
        raise ValueError(f"not valid JSON ({exc})") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"unreadable ({exc})") from None
    if not isinstance(metrics, dict):
        raise ValueError(f"it holds a JSON {type(metrics).__name__}, not an object")
    return metrics


def collect(multirun_dir: Path) -> list[dict]:
    """One record per run that finished (has a metrics.json): config, seed, metrics.

    A metrics.json that cannot be read as a run's metrics is skipped with a warning naming it
    (one truncated file of a killed job does not stop the summary of the others).
    """
    records = []
    for metrics_path in sorted(multirun_dir.rglob("metrics.json")):
        run_dir = metrics_path.parent
        try:
            metrics = read_metrics(metrics_path)
        except ValueError as exc:
            warnings.warn(f"skipped {metrics_path}: {exc}", stacklevel=2)
            continue
        overrides = [o for o in _overrides(run_dir) if not o.lstrip("+~").startswith("seed=")]
        config = " ".join(sorted(overrides)) or metrics.get("experiment", "default")
        records.append({"run": str(run_dir.relative_to(multirun_dir)), "config": config,
                        "seed": metrics.get("seed"), "metrics": flatten(metrics)})
    return records


def summarize(records: list[dict]) -> list[dict]:
    groups: dict[tuple[str, str], list[float]] = {}
    for r in records:
        for name, value in r["metrics"].items():
            if math.isfinite(value):
                groups.setdefault((r["config"], name), []).append(value)
    rows = []
    for (config, name), values in sorted(groups.items()):
        rows.append({"config": config, "metric": name, "n": len(values), "mean": statistics.fmean(values),
                     "std": statistics.stdev(values) if len(values) > 1 else 0.0,
                     "min": min(values), "max": max(values)})
    return rows


def _csv(rows: list[dict], columns: list[str]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=columns, extrasaction="ignore")
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def _short_labels(configs: list[str]) -> dict[str, str]:
    """Each configuration named by the overrides that tell it from the others."""
    common = set.intersection(*(set(c.split()) for c in configs)) if configs else set()
    return {c: " ".join(o for o in c.split() if o not in common) or c for c in configs}


def plot_summary(rows: list[dict], records: list[dict], max_metrics: int = 12):
    """Per metric: the mean across seeds for each configuration (bar), the standard deviation
    (error bar) and each seed's value (dot). Metrics equal in every run are left out."""
    from torchgf.plotting._canvas import subplots

    metrics = sorted({r["metric"] for r in rows})
    values = {m: [rec["metrics"][m] for rec in records if m in rec["metrics"]] for m in metrics}
    varying = [m for m in metrics if len(set(values[m])) > 1][:max_metrics] or metrics[:max_metrics]
    configs = sorted({r["config"] for r in rows})
    labels = _short_labels(configs)
    ncols = min(3, max(1, len(varying)))
    nrows = max(1, math.ceil(len(varying) / ncols))
    fig, axes = subplots(nrows, ncols, figsize=(5.2 * ncols, 0.5 + (1.0 + 0.35 * len(configs)) * nrows), squeeze=False)
    for ax, metric in zip(axes.flat, varying):
        sel = {r["config"]: r for r in rows if r["metric"] == metric}
        ys = list(range(len(configs)))
        means = [sel[c]["mean"] if c in sel else float("nan") for c in configs]
        stds = [sel[c]["std"] if c in sel else 0.0 for c in configs]
        ax.barh(ys, means, xerr=stds, color="C0", alpha=0.6, capsize=3)
        for y, c in zip(ys, configs):
            seeds = [rec["metrics"][metric] for rec in records if rec["config"] == c and metric in rec["metrics"]]
            ax.plot(seeds, [y] * len(seeds), "k.", ms=4)
        ax.set_yticks(ys, [labels[c] if len(labels[c]) < 45 else labels[c][:42] + "..." for c in configs], fontsize=7)
        ax.set_title(metric, fontsize=9)
        ax.tick_params(axis="x", labelsize=7)
    for ax in list(axes.flat)[len(varying):]:
        ax.axis("off")
    fig.suptitle("mean ± std across seeds")
    fig.tight_layout()
    return fig


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="torchgf-summarize", description=__doc__.split("\n\n")[0])
    parser.add_argument("multirun_dir", type=Path)
    args = parser.parse_args(argv)
    root = args.multirun_dir
    if not root.is_dir():
        parser.error(f"{root} is not a folder")
    with warnings.catch_warnings(record=True) as skipped:
        warnings.simplefilter("always")
        records = collect(root)
    for warning in skipped:
        print(f"torchgf-summarize: warning: {warning.message}", file=sys.stderr)
    if not records:
        parser.error(f"no metrics.json below {root}: is it a Hydra multirun folder whose runs finished?")
    names = sorted({k for r in records for k in r["metrics"]})
    run_rows = [{"run": r["run"], "config": r["config"], "seed": r["seed"], **r["metrics"]} for r in records]
    atomic_write_text(root / "runs.csv", _csv(run_rows, ["run", "config", "seed", *names]))
    rows = summarize(records)
    atomic_write_text(root / "summary.csv", _csv(rows, ["config", "metric", "n", "mean", "std", "min", "max"]))
    atomic_savefig(plot_summary(rows, records), root / "summary.png", dpi=100)
    n_configs = len({r["config"] for r in records})
    print(f"{len(records)} runs, {n_configs} configurations -> {root / 'runs.csv'}, {root / 'summary.csv'}, {root / 'summary.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
