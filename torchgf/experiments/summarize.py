"""``torchgf-summarize MULTIRUN_DIR``: every run's ``metrics.json`` of a Hydra sweep into a CSV and
a figure of the mean and spread across seeds for each configuration.

A run's configuration is its command-line overrides (``.hydra/overrides.yaml``) without
``seed``; its scalar metrics are the numbers of ``metrics.json``, nested keys joined by dots
(lists, such as learning curves, are left out). Writes, atomically, into MULTIRUN_DIR:

- ``runs.csv``: one row per run (configuration, seed, every scalar metric);
- ``summary.csv``: one row per configuration and metric: n, mean, std, min, max;
- ``summary.png``: for each metric, the mean across seeds per configuration with the standard
  deviation as an error bar and every seed as a dot.

What it reads cannot stop it: only regular files (a FIFO or a link to a device is never opened
for reading), at most :data:`MAX_FILE_BYTES` each, JSON nested at most :data:`MAX_DEPTH` deep,
numbers that are finite floats, folder names that are UTF-8, and a well-formed
``overrides.yaml`` (a list of strings); every file or folder that fails is skipped with one
warning naming it. Hydra's own ``.hydra/`` folders are not searched for metrics. In the CSV
files a text cell that a spreadsheet would read as a formula (starting with ``=``, ``+``, ``-``,
``@``, a tab or a carriage return) is written with a leading ``'``; a metric whose name is one of
the CSV's own columns (``run``, ``config``, ``seed``), or starts with ``metrics.``, gets the
column ``metrics.<name>``.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import math
import os
import stat
import statistics
import sys
import warnings
from pathlib import Path

from torchgf.atomic_files import atomic_savefig, atomic_write_text


#: The largest metrics.json or overrides.yaml read (bytes): a run's are a few KiB.
MAX_FILE_BYTES = 16 * 2**20
#: The deepest nesting of a metrics.json read (a run's is a few levels).
MAX_DEPTH = 64
#: The CSV's own columns of ``runs.csv``.
OWN_COLUMNS = ("run", "config", "seed")


def flatten(metrics: dict, prefix: str = "", depth: int = 0) -> dict[str, float]:
    """Nested dicts of numbers -> {"a.b.c": value}; lists, strings and None are left out. A number
    that is not a finite float, or nesting deeper than :data:`MAX_DEPTH`, raises ValueError."""
    if depth > MAX_DEPTH:
        raise ValueError(f"it is nested deeper than {MAX_DEPTH} levels")
    out: dict[str, float] = {}
    for key, value in metrics.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            out.update(flatten(value, name + ".", depth + 1))
        elif isinstance(value, bool):
            out[name] = float(value)
        elif isinstance(value, (int, float)) and key != "seed":
            try:
                number = float(value)
            except OverflowError:
                number = math.inf
            if not math.isfinite(number):
                raise ValueError(f"{name} is {str(value)[:40]}{'...' if len(str(value)) > 40 else ''}: not a finite float")
            out[name] = number
    return out


def read_small_file(path: Path) -> str:
    """The UTF-8 text of ``path`` if it is a regular file of at most :data:`MAX_FILE_BYTES`;
    ValueError naming the reason otherwise (a FIFO or a device is opened without blocking and
    never read)."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_NOCTTY", 0))
    except OSError as exc:
        raise ValueError(f"unreadable ({exc.strerror or exc})") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise ValueError("not a regular file")
        if info.st_size > MAX_FILE_BYTES:
            raise ValueError(f"larger than {MAX_FILE_BYTES // 2**20} MiB ({info.st_size} bytes)")
        with os.fdopen(fd, "rb", closefd=False) as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise ValueError(f"unreadable ({exc.strerror or exc})") from None
    finally:
        os.close(fd)
    if len(data) > MAX_FILE_BYTES:
        raise ValueError(f"larger than {MAX_FILE_BYTES // 2**20} MiB")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ValueError(f"unreadable: not UTF-8 text ({exc})") from None


def _overrides(run_dir: Path) -> list[str]:
    """The run's overrides (``.hydra/overrides.yaml``); ValueError when the file is bad."""
    path = run_dir / ".hydra" / "overrides.yaml"
    if not os.path.lexists(path):
        return []
    import yaml

    text = read_small_file(path)
    try:
        overrides = yaml.safe_load(text)
    except (yaml.YAMLError, RecursionError) as exc:
        raise ValueError(f"malformed .hydra/overrides.yaml ({type(exc).__name__})") from None
    if overrides is None:
        return []
    if not isinstance(overrides, list) or not all(isinstance(o, (str, int, float, bool)) for o in overrides):
        raise ValueError("its .hydra/overrides.yaml is not a list of overrides")
    return [str(o) for o in overrides]


def _refuse_constant(name: str) -> float:
    raise ValueError(f"it holds {name}, and metrics are finite numbers or null")


def read_metrics(path: Path) -> dict:
    """A run's metrics.json as a dict; a file that is not valid JSON, not an object, or holds
    NaN/Infinity raises ValueError with the reason."""
    text = read_small_file(path)
    try:
        metrics = json.loads(text, parse_constant=_refuse_constant)
    except json.JSONDecodeError as exc:
        raise ValueError(f"not valid JSON ({exc})") from None
    except RecursionError:
        raise ValueError(f"it is nested deeper than {MAX_DEPTH} levels") from None
    except ValueError as exc:  # an integer of more digits than Python converts, a NaN/Infinity constant
        raise ValueError(str(exc).splitlines()[0][:200]) from None
    if not isinstance(metrics, dict):
        raise ValueError(f"it holds a JSON {type(metrics).__name__}, not an object")
    return metrics


def _shown(path: Path) -> str:
    """``path`` printable whatever bytes its name holds."""
    return os.fsencode(path).decode("utf-8", errors="backslashreplace")


def _metrics_files(root: Path):
    """Every ``metrics.json`` below ``root``, in sorted order, not following links to folders and
    not searching ``.hydra/``; a folder whose name is not UTF-8 is skipped with a warning."""
    found = []
    for folder, dirs, files in os.walk(root, followlinks=False, onerror=lambda e: warnings.warn(
            f"skipped {_shown(Path(e.filename or root))}: unreadable folder ({e.strerror})", stacklevel=4)):
        keep = []
        for d in dirs:
            if d == ".hydra":
                continue
            try:
                d.encode("utf-8")
            except UnicodeEncodeError:
                warnings.warn(f"skipped {_shown(Path(folder) / d)}: its name is not UTF-8", stacklevel=4)
                continue
            keep.append(d)
        dirs[:] = sorted(keep)
        if "metrics.json" in files:
            found.append(Path(folder) / "metrics.json")
    return sorted(found)


def collect(multirun_dir: Path) -> list[dict]:
    """One record per run that finished (has a metrics.json): config, seed, metrics.

    A metrics.json that cannot be read as a run's metrics is skipped with a warning naming it
    (one truncated file of a killed job does not stop the summary of the others).
    """
    records = []
    for metrics_path in _metrics_files(multirun_dir):
        run_dir = metrics_path.parent
        try:
            metrics = read_metrics(metrics_path)
            flat = flatten(metrics)
            overrides = [o for o in _overrides(run_dir) if not o.lstrip("+~").startswith("seed=")]
        except (ValueError, RecursionError) as exc:
            warnings.warn(f"skipped {_shown(metrics_path)}: {exc}", stacklevel=2)
            continue
        seed = metrics.get("seed")
        config = " ".join(sorted(overrides)) or str(metrics.get("experiment", "default"))
        records.append({"run": str(run_dir.relative_to(multirun_dir)), "config": config,
                        "seed": seed if isinstance(seed, (int, str)) and not isinstance(seed, bool) else None,
                        "metrics": flat})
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


def safe_cell(value):
    """A text cell a spreadsheet would run as a formula, made plain text with a leading ``'``."""
    if isinstance(value, str) and value[:1] in ("=", "+", "-", "@", "\t", "\r"):
        return "'" + value
    return value


def metric_column(name: str) -> str:
    """The column of metric ``name`` in runs.csv: kept apart from the CSV's own columns."""
    return f"metrics.{name}" if name in OWN_COLUMNS or name.startswith("metrics.") else name


def _csv(rows: list[dict], columns: list[str]) -> str:
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow([safe_cell(c) for c in columns])
    for row in rows:
        writer.writerow([safe_cell(row.get(c, "")) for c in columns])
    return buf.getvalue()


def _text(label: str) -> str:
    """A label drawn as it reads (a ``$`` would start matplotlib's mathtext)."""
    return label.replace("$", r"\$")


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
        ax.set_yticks(ys, [_text(labels[c] if len(labels[c]) < 45 else labels[c][:42] + "...") for c in configs], fontsize=7)
        ax.set_title(_text(metric), fontsize=9)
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
    run_rows = [{"run": r["run"], "config": r["config"], "seed": r["seed"],
                 **{metric_column(k): v for k, v in r["metrics"].items()}} for r in records]
    atomic_write_text(root / "runs.csv", _csv(run_rows, [*OWN_COLUMNS, *(metric_column(n) for n in names)]))
    rows = summarize(records)
    atomic_write_text(root / "summary.csv", _csv(rows, ["config", "metric", "n", "mean", "std", "min", "max"]))
    atomic_savefig(plot_summary(rows, records), root / "summary.png", dpi=100)
    n_configs = len({r["config"] for r in records})
    print(f"{len(records)} runs, {n_configs} configurations -> {root / 'runs.csv'}, {root / 'summary.csv'}, {root / 'summary.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
