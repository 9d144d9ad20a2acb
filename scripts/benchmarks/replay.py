"""Replay benchmark: the gating experiment live (PyBullet world, recording its stream) against the
same run replayed from the recording, with the sensor models and the Gabor bank run anew
(``replay``, ``sensed_cache=false``) and from the sensed stream the recording run cached beside
the recording (``replay (cached)``: the model only, what every replay of a sweep over model or
gate settings costs).

All runs go through the Hydra config tree and :func:`torchgf.experiments.run_experiment` in this
process, one torch thread, the default experiment (``--quick``: its debug config). Records:
``{"case", "config", "wall_s", "cpu_s", "speedup", "same_metrics"}`` (speedup: live wall time over
the case's); the summary checks the target (the model-only replay at least 5x faster than the live
run) and that every run wrote the live run's ``metrics.json`` bytes. The runs follow one another on
a shared machine: compare their ratios, not absolute times across benchmark runs.
"""

from __future__ import annotations

columns = ["case", "config", "wall_s", "cpu_s", "speedup", "same_metrics"]


def _compose(overrides):
    from hydra import compose, initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from torchgf.experiments import register_configs
    from torchgf.resources import config_dir

    register_configs()
    GlobalHydra.instance().clear()
    with initialize_config_dir(config_dir=str(config_dir()), version_base="1.3"):
        return compose(config_name="config", overrides=["experiment=gating_light_dark", "threads=1",
                                                        "experiment.progress=false", *overrides])


def run(quick: bool = False) -> list[dict]:
    import tempfile
    import time
    from pathlib import Path

    from torchgf.experiments import run_experiment

    config = "debug" if quick else "default"
    extra = ["debug=gating_light_dark"] if quick else []
    records = []
    with tempfile.TemporaryDirectory(prefix="torchgf-replay-") as tmp:
        tmp = Path(tmp)
        stream = tmp / "stream.tgfrec"
        times = {}
        for case, overrides in (("live+record", [f"experiment.record={stream}"]),
                                ("replay", [f"experiment.replay={stream}", "experiment.sensed_cache=false"]),
                                ("replay (cached)", [f"experiment.replay={stream}"])):
            cfg = _compose([*extra, *overrides])
            w0, c0 = time.perf_counter(), time.process_time()
            run_experiment(cfg, run_dir=tmp / case)
            times[case] = (time.perf_counter() - w0, time.process_time() - c0)
        live = (tmp / "live+record" / "metrics.json").read_bytes()
        for case, (wall, cpu) in times.items():
            records.append({"case": case, "config": config, "wall_s": wall, "cpu_s": cpu,
                            "speedup": times["live+record"][0] / wall,
                            "same_metrics": (tmp / case / "metrics.json").read_bytes() == live})
    return records


def summary(records: list[dict]) -> str:
    replay, cached = (next(r for r in records if r["case"] == c) for c in ("replay", "replay (cached)"))
    met = "met" if cached["speedup"] >= 5 else "NOT met"
    same = all(r["same_metrics"] for r in records)
    return (f"model-only replay {cached['speedup']:.2f}x faster than the live run ({cached['config']} config; "
            f"target >= 5x: {met}); replay with the sensor models {replay['speedup']:.2f}x; "
            f"metrics.json bytes {'identical' if same else 'DIFFERENT'}")
