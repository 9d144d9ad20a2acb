"""Benchmarks: ``python scripts/bench.py NAME [--quick] --json PATH``.

NAME is one of the modules in ``scripts/benchmarks/`` (gain_field, multi_joint, perception, place_cells, ...) or
``all``. Each module has ``run(quick: bool) -> list[dict]`` and ``columns``; the records are
printed as a table and written atomically to ``--json``, each with the allocator it ran under
(``--retain-freed-memory`` keeps freed memory in the process, see :mod:`torchgf.allocator`).
"""

from __future__ import annotations

import argparse
import importlib
import json
import pkgutil
import sys
from pathlib import Path

import benchmarks  # scripts/benchmarks, on sys.path as this script's folder

from torchgf.atomic_files import atomic_write_json
from torchgf.allocator import retain_freed_memory


def available() -> list[str]:
    return sorted(m.name for m in pkgutil.iter_modules(benchmarks.__path__) if not m.name.startswith("_"))


def print_table(records: list[dict], columns: list[str]) -> None:
    rows = [[_fmt(r.get(c)) for c in columns] for r in records]
    widths = [max(len(c), *(len(row[i]) for row in rows)) if rows else len(c) for i, c in enumerate(columns)]
    print("  ".join(c.ljust(w) for c, w in zip(columns, widths)))
    print("  ".join("-" * w for w in widths))
    for row in rows:
        print("  ".join(v.ljust(w) for v, w in zip(row, widths)))


def _fmt(v) -> str:
    if isinstance(v, float):
        return f"{v:.3f}" if abs(v) < 1000 else f"{v:.0f}"
    return "" if v is None else str(v)


def main(argv: list[str] | None = None) -> int:
    names = available()
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("name", choices=names + ["all"])
    parser.add_argument("--quick", action="store_true", help="fewer repeats and sizes (under a minute each)")
    parser.add_argument("--json", type=Path, default=None, help="write the records here (atomically)")
    parser.add_argument("--retain-freed-memory", action="store_true",
                        help="keep freed memory in the process (torchgf.allocator) before timing")
    args = parser.parse_args(argv)
    allocator = "glibc default"
    if args.retain_freed_memory:
        allocator = "retain freed memory" if retain_freed_memory(True) else "default (not glibc: flag ignored)"
    print(f"allocator: {allocator}")
    selected = names if args.name == "all" else [args.name]
    out: dict[str, list[dict]] = {}
    for name in selected:
        module = importlib.import_module(f"benchmarks.{name}")
        print(f"== {name}{' (quick)' if args.quick else ''}", flush=True)
        records = [{**r, "allocator": allocator} for r in module.run(quick=args.quick)]
        if args.retain_freed_memory:
            # Freed memory is reused without showing as growth: the resident-memory peaks would
            # read as 0 for every method after the first. Run without the flag for memory.
            records = [{**r, "peak_mb": None} if "peak_mb" in r else r for r in records]
        print_table(records, module.columns)
        if hasattr(module, "summary"):
            print(module.summary(records))
        out[name] = records
    if args.json is not None:
        atomic_write_json(args.json, out[selected[0]] if len(selected) == 1 else out)
        print(f"records written to {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
