"""Replay benchmark: the gating experiment live (PyBullet world, recording its stream) against the
same run replayed from the recording (the model and the sensor models only).

Both runs go through the Hydra config tree and :func:`torchgf.experiments.run_experiment` in this
process, one torch thread, the default experiment (``--quick``: its debug config). Records:
``{"case", "config", "wall_s", "cpu_s"}`` for ``live+record`` and ``replay``, and the ratio; the
summary checks the target (replay at least 5x faster than the live run) and that both runs wrote
the same ``metrics.json`` bytes. Live and replay run one after the other on a shared machine:
compare their ratio, not absolute times across runs.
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
                                ("replay", [f"experiment.replay={stream}"])):
            cfg = _compose([*extra, *overrides])
            w0, c0 = time.perf_counter(), time.process_time()
            run_experiment(cfg, run_dir=tmp / case)
            times[case] = (time.perf_counter() - w0, time.process_time() - c0)
        same = (tmp / "live+record" / "metrics.json").read_bytes() == (tmp / "replay" / "metrics.json").read_bytes()
        for case, (wall, cpu) in times.items():
            records.append({"case": case, "config": config, "wall_s": wall, "cpu_s": cpu,
                            "speedup": times["live+record"][0] / wall, "same_metrics": same})
    return records


def summary(records: list[dict]) -> str:
    replay = next(r for r in records if r["case"] == "replay")
    met = "met" if replay["speedup"] >= 5 else "NOT met"
    return (f"replay {replay['speedup']:.2f}x faster than the live run ({replay['config']} config; target >= 5x: {met}); "
            f"metrics.json bytes {'identical' if replay['same_metrics'] else 'DIFFERENT'}")
