"""Which torch thread count an experiment runs fastest with, on the machine as it is loaded now.

Exp. 1 (``exp1_body_schema``, its debug config with ``n_events`` events: 1500, 400 under
``--quick``) runs in a fresh process at ``threads=1`` and at ``threads=<all cores>``, the two in
turn for ``rounds`` rounds (3, 2 under ``--quick``), so that both see the same load. Each record
gives the wall time, the process's CPU time (user + system, every thread of it) and the load
average (1 min) before and after. The default an experiment module names (``THREADS``) is
chosen from these records taken on a loaded and on a quiet machine: the results page gives them.

Records: ``{"experiment", "n_events", "threads", "round", "wall_s", "cpu_s", "load_before", "load_after"}``.
"""

from __future__ import annotations

import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

columns = ["experiment", "n_events", "threads", "round", "wall_s", "cpu_s", "load_before", "load_after"]

EXPERIMENT = "exp1_body_schema"


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _run(threads: int, n_events: int, out: Path) -> tuple[float, float]:
    """(wall s, CPU s) of one run in a fresh process."""
    args = [sys.executable, "-m", "torchgf.cli", f"experiment={EXPERIMENT}", f"debug={EXPERIMENT}", "seed=0",
            f"threads={threads}", f"experiment.learning.n_events={n_events}", f"hydra.run.dir={out}",
            f"experiment.cache_dir={out.parent / 'cache'}"]
    cpu0, start = _children_cpu_s(), time.perf_counter()
    proc = subprocess.run(args, capture_output=True, text=True, cwd=out.parent)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise RuntimeError(f"{EXPERIMENT} threads={threads}: the run failed: {proc.stderr[-2000:]}")
    return wall, _children_cpu_s() - cpu0


def run(quick: bool = False) -> list[dict]:
    n_events, rounds = (400, 2) if quick else (1500, 3)
    counts = sorted({1, os.cpu_count() or 1})
    records = []
    with tempfile.TemporaryDirectory(prefix="torchgf-bench-threads-") as tmp:
        for r in range(rounds):
            for threads in counts if r % 2 == 0 else counts[::-1]:
                load_before = os.getloadavg()[0]
                wall, cpu = _run(threads, n_events, Path(tmp) / f"t{threads}-r{r}")
                records.append({"experiment": EXPERIMENT, "n_events": n_events, "threads": threads, "round": r,
                                "wall_s": wall, "cpu_s": cpu, "load_before": load_before,
                                "load_after": os.getloadavg()[0]})
                print(f"  threads={threads} round {r}: {wall:.1f} s wall, {cpu:.1f} s CPU, load {load_before:.1f}",
                      flush=True)
    return records


def summary(records: list[dict]) -> str:
    by = {}
    for r in records:
        by.setdefault(r["threads"], []).append(r)
    loads = [r["load_before"] for r in records]
    lines = [f"cores: {os.cpu_count()}; load {min(loads):.1f}-{max(loads):.1f}"]
    base = statistics.median(r["wall_s"] for r in by[min(by)])
    for threads, rs in sorted(by.items()):
        wall = statistics.median(r["wall_s"] for r in rs)
        cpu = statistics.median(r["cpu_s"] for r in rs)
        lines.append(f"threads={threads}: median {wall:.1f} s wall ({wall / base:.2f}x threads={min(by)}), {cpu:.1f} s CPU")
    return "\n".join(lines)
