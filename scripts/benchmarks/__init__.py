"""Benchmark modules for scripts/bench.py: each has ``run(quick) -> list[dict]`` and ``columns``."""
