"""Replay benchmark: the gating experiment live (PyBullet world, recording its stream) against the
same run replayed from the recording, with the sensor models and the Gabor bank run anew
(``replay``, ``sensed_cache=false``) and from the sensed stream the recording run cached beside
the recording (``replay (cached)``: the model only, what every replay of a sweep over model or
gate settings costs).

All runs go through the Hydra config tree and :func:`torchgf.experiments.run_experiment` in this
process, one torch thread, the default experiment (``--quick``: its debug config). The three cases
run in turn, ``repeats`` rounds of them (3; ``--quick``: 1), so that a slow spell of a shared machine
falls on every case alike. Records: ``{"case", "config", "repeats", "wall_s", "min_wall_s", "cpu_s",
"speedup", "same_metrics"}`` (wall and CPU time: medians over the rounds; speedup: the live run's
median wall time over the case's); the summary checks the target (the model-only replay at least
5x faster than the live run) and that every run wrote the live run's ``metrics.json`` bytes.
Compare ratios from one benchmark run, not absolute times across runs.
"""

from __future__ import annotations

from benchmarks._gating import compose_gating

columns = ["case", "config", "repeats", "wall_s", "min_wall_s", "cpu_s", "speedup", "same_metrics"]




def run(quick: bool = False) -> list[dict]:
    import statistics
    import tempfile
    import time
    from pathlib import Path

    from torchgf.experiments import run_experiment

    config = "debug" if quick else "default"
    extra = ["debug=gating_light_dark"] if quick else []
    repeats = 1 if quick else 3
    records = []
    with tempfile.TemporaryDirectory(prefix="torchgf-replay-") as tmp:
        tmp = Path(tmp)
        stream = tmp / "stream.tgfrec"
        cases = (("live+record", [f"experiment.record={stream}"]),
                 ("replay", [f"experiment.replay={stream}", "experiment.sensed_cache=false"]),
                 ("replay (cached)", [f"experiment.replay={stream}"]))
        times: dict[str, list[tuple[float, float]]] = {case: [] for case, _ in cases}
        for r in range(repeats):
            for case, overrides in cases:
                cfg = compose_gating([*extra, *overrides])
                w0, c0 = time.perf_counter(), time.process_time()
                run_experiment(cfg, run_dir=tmp / f"{case} {r}")
                times[case].append((time.perf_counter() - w0, time.process_time() - c0))
        live = (tmp / "live+record 0" / "metrics.json").read_bytes()
        live_wall = statistics.median(w for w, _ in times["live+record"])
        for case, _ in cases:
            wall = statistics.median(w for w, _ in times[case])
            records.append({"case": case, "config": config, "repeats": repeats, "wall_s": wall,
                            "min_wall_s": min(w for w, _ in times[case]),
                            "cpu_s": statistics.median(c for _, c in times[case]), "speedup": live_wall / wall,
                            "same_metrics": all((tmp / f"{case} {r}" / "metrics.json").read_bytes() == live
                                                for r in range(repeats))})
    return records


def summary(records: list[dict]) -> str:
    replay, cached = (next(r for r in records if r["case"] == c) for c in ("replay", "replay (cached)"))
    met = "met" if cached["speedup"] >= 5 else "NOT met"
    same = all(r["same_metrics"] for r in records)
    return (f"model-only replay {cached['speedup']:.2f}x faster than the live run ({cached['config']} config; "
            f"target >= 5x: {met}); replay with the sensor models {replay['speedup']:.2f}x; "
            f"metrics.json bytes {'identical' if same else 'DIFFERENT'}")
