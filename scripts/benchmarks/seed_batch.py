"""Seeds as a batch: the gating experiment's model phases (exploration over the sensed stream, the
calibration of eq. 6, gate learning, the two evaluations) for S = 8 seeds as one
:class:`~torchgf.models.seed_batch.SeedBatch`, against one seed's model phases and against the 8
seeds one after the other.

Each seed's stream is collected once from a live world (recorded, its sensed stream cached) and
read back from the cache: the world is not timed, only the model (``TORCHGF_BENCH_STREAMS=DIR``
keeps the recordings in ``DIR/<config>/`` for a rerun). One torch thread, the default
experiment (``--quick``: its debug config). The cases run in turn, ``repeats`` rounds (2;
``--quick``: 1), so that a slow spell of the shared machine falls on every case alike. Each case's
model time is split by where it goes: the exploration's sequence method (``explore_s``), the
model's batched step over the gate-learning and evaluation streams (``step_s``: the sensory cells'
eq. 1 and the eq. 3 read-outs, one call per 64 rows and seed in every case), the gate-learning
loop (``gate_loop_s``) and the rest (``other_s``: calibration, read-outs, decoding). Records:
``{"case", "config", "seeds", "repeats", "model_s", "explore_s", "step_s", "gate_loop_s", "other_s",
"ratio_to_one_seed", "same_metrics", "load_before", "load_after"}`` (medians over the rounds;
``same_metrics``: every seed's summarised metrics and gating weights equal to its sequential run's).
Compare ratios from one benchmark run, not absolute times across runs.
"""

from __future__ import annotations

import os

from benchmarks._gating import compose_gating

columns = ["case", "config", "seeds", "repeats", "model_s", "explore_s", "step_s", "gate_loop_s", "other_s",
           "ratio_to_one_seed", "same_metrics", "load_before", "load_after"]

#: The batch size of the issue's target (S = 8 seeds batched within 2x one seed's model time).
SEEDS = 8




class _Clock:
    """Seconds spent in the wrapped functions, by phase (the wrappers call the real functions);
    :meth:`restore` puts the real functions back."""

    def __init__(self):
        self.spent = {}
        self._saved = []

    def restore(self):
        for owner, name, real in reversed(self._saved):
            setattr(owner, name, real)
        self._saved.clear()

    def wrap(self, owner, name, phase):
        import time

        real = getattr(owner, name)

        def timed(*args, **kwargs):
            t = time.perf_counter()
            try:
                return real(*args, **kwargs)
            finally:
                self.spent[phase] = self.spent.get(phase, 0.0) + time.perf_counter() - t

        self._saved.append((owner, name, real))
        setattr(owner, name, timed)


def _streams(tmp, extra, n_seeds):
    from omegaconf import OmegaConf

    from torchgf.experiments import gating_light_dark as g

    cfgs, streams = [], []
    for seed in range(n_seeds):
        path = tmp / f"seed{seed}.tgfrec"
        if not path.is_file():  # collected from the live world, recorded and cached (not timed)
            cfg = OmegaConf.to_object(compose_gating([*extra, f"seed={seed}", f"experiment.record={path}"]).experiment)
            g.sensed_stream(cfg, g.make_model(cfg), seed)
        cfg = OmegaConf.to_object(compose_gating([*extra, f"seed={seed}", f"experiment.replay={path}"]).experiment)
        cfgs.append(cfg)
        streams.append(g.sensed_stream(cfg, g.make_model(cfg), seed))
    return cfgs, streams


def _result(cfg, model, phases):
    from torchgf.experiments import gating_light_dark as g

    return g.summarize(cfg, phases["evals"]), model.gating.weight.tolist(), phases["reward_constants"]


def run(quick: bool = False) -> list[dict]:
    import statistics
    import tempfile
    import time
    from pathlib import Path

    import torch

    from torchgf.experiments import gating_light_dark as g
    from torchgf.models.seed_batch import SeedBatch
    from torchgf.models.spatial_learning import SpatialLearningModel

    torch.set_num_threads(1)
    config = "debug" if quick else "default"
    extra = ["debug=gating_light_dark"] if quick else []
    repeats = 1 if quick else 2
    n = SEEDS
    keep = os.environ.get("TORCHGF_BENCH_STREAMS")  # a folder that keeps the recordings for a rerun
    if keep:
        folder = Path(keep) / config
        folder.mkdir(parents=True, exist_ok=True)
        cfgs, streams = _streams(folder, extra, n)
    else:
        with tempfile.TemporaryDirectory(prefix="torchgf-seed-batch-") as tmp:
            cfgs, streams = _streams(Path(tmp), extra, n)

    def one(seeds):
        out = []
        for s in seeds:
            m = g.make_model(cfgs[s])
            out.append(_result(cfgs[s], m, g.model_phases(cfgs[s], m, streams[s], torch.Generator().manual_seed(s))))
        return out

    def batched(seeds):
        models = [g.make_model(cfgs[s]) for s in seeds]
        phases = g.model_phases_batched(cfgs[0], models, [streams[s] for s in seeds],
                                        [torch.Generator().manual_seed(s) for s in seeds])
        return [_result(cfgs[s], m, p) for s, m, p in zip(seeds, models, phases)]

    cases = (("one seed", lambda: one([0]), 1), (f"{n} seeds sequential", lambda: one(range(n)), n),
             (f"{n} seeds batched", lambda: batched(list(range(n))), n))
    times = {c: [] for c, _, _ in cases}
    results = {}
    loads = {c: [] for c, _, _ in cases}
    for _ in range(repeats):
        for case, fn, _ in cases:
            clock = _Clock()
            for owner, name, phase in ((SpatialLearningModel, "explore_sequence", "explore"),
                                       (SeedBatch, "explore_sequence", "explore"), (g, "_batched_step", "step"),
                                       (SpatialLearningModel, "learn_sequence_", "gate_loop"),
                                       (SeedBatch, "learn_sequence_", "gate_loop")):
                clock.wrap(owner, name, phase)
            try:
                load_before = os.getloadavg()[0]
                t = time.perf_counter()
                results[case] = fn()
                total = time.perf_counter() - t
                loads[case].append((load_before, os.getloadavg()[0]))
            finally:
                clock.restore()
            times[case].append({"model": total, **clock.spent})
    sequential = results[f"{n} seeds sequential"]
    single = statistics.median(t["model"] for t in times["one seed"])
    records = []
    for case, _, k in cases:
        med = {p: statistics.median(t.get(p, 0.0) for t in times[case]) for p in ("model", "explore", "step", "gate_loop")}
        records.append({"case": case, "config": config, "seeds": k, "repeats": repeats, "model_s": med["model"],
                        "explore_s": med["explore"], "step_s": med["step"], "gate_loop_s": med["gate_loop"],
                        "other_s": med["model"] - med["explore"] - med["step"] - med["gate_loop"],
                        "ratio_to_one_seed": med["model"] / single,
                        "same_metrics": results[case] == sequential[:k],
                        "load_before": statistics.median(a for a, _ in loads[case]),
                        "load_after": statistics.median(b for _, b in loads[case])})
    return records


def summary(records: list[dict]) -> str:
    batched = next(r for r in records if r["case"].endswith("batched"))
    seq = next(r for r in records if r["case"].endswith("sequential"))
    met = "met" if batched["ratio_to_one_seed"] <= 2 else "NOT met"
    same = all(r["same_metrics"] for r in records)
    return (f"{batched['seeds']} seeds batched: {batched['ratio_to_one_seed']:.2f}x one seed's model time "
            f"({batched['config']} config; target <= 2x: {met}); sequential {seq['ratio_to_one_seed']:.2f}x; "
            f"per-seed metrics {'identical' if same else 'DIFFERENT'} to the sequential runs")
