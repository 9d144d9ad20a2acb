"""What a seed batch of the body-schema learner (Exp. 1's HE) could share, and its memory per seed.

A seed batch saves what every step pays whatever its size: the dispatch of its tensor operations
and the Python around them (the gating experiment's rows are made of that, see ``seed_batch``).
It cannot save what each seed's step does to its own weight rows. So this measures both parts of
Exp. 1's learning step, on Exp. 1's own learning stream (the default world, ``record_stream``
with the default learning settings but ``N_EVENTS`` events, seed 0), batch by batch as
``learn_body_schema`` takes it:

- ``image=160x120``: the gated learner (:meth:`BodySchema.learn_`, the default sparse HE) and
  the ungated one (``UngatedLearner`` at the first of ``LearningSettings.ungated_lrs``) at the
  default image;
- ``image=8x1``: the same learners, the same motor codes, touches and go-signals, at an image of
  one row of 8 pixels: the weight rows are 8 floats, so what is left of the step is its fixed,
  per-call cost, the most a batch of seeds could share.

``fixed_share`` = the 8x1 step's time over the 160x120 step's: the upper bound on what a seed
batch saves of that learner's step. ``weights_mb`` is the learner's weights per seed (the
dense HE of the default Exp. 1 in float32), what S seeds in one process hold S times.

Records: ``{"learner", "image", "batches", "ms_per_batch", "fixed_share", "weights_mb",
"load_before", "load_after"}``. One torch thread; medians over ``repeats`` passes over the stream.
"""

from __future__ import annotations

import os
import statistics
import time

import torch

columns = ["learner", "image", "batches", "ms_per_batch", "fixed_share", "weights_mb", "load_before", "load_after"]

#: The events of the stream the steps are timed on (``--quick``: a quarter). The default Exp. 1
#: learns 6 000; each batch's step costs about the same at any point of the stream (the rows a
#: touch writes are the same size), so a shorter stream measures the same per-batch time.
N_EVENTS = 1600
TINY = (1, 8)  # (height, width): a row of 8 pixels


def _stream(n_events: int):
    from torchgf.experiments.jaco_setup import LearningSettings, WorldConfig, make_locator, make_world, touch_threshold
    from torchgf.experiments.touch_stream import record_stream

    settings = LearningSettings(n_events=n_events)
    world = make_world(WorldConfig, 0)
    try:
        stream = record_stream(world, settings, torch.Generator().manual_seed(0), make_locator(None))
        return stream, settings, world.num_taxels, world.image_size, touch_threshold(world, settings)
    finally:
        world.close()


def _pass(learner, batches, fields, ungated: bool) -> float:
    start = time.perf_counter()
    for (angle, skin, go, seen), field in zip(batches, fields):
        if ungated:
            learner.learn_(angle, field, seen)
        else:
            learner.learn_(angle, skin, field, go)
    return time.perf_counter() - start


def run(quick: bool = False) -> list[dict]:
    threads = torch.get_num_threads()
    torch.set_num_threads(1)  # as Exp. 1 runs (its THREADS)
    try:
        return _run(quick)
    finally:
        torch.set_num_threads(threads)


def _run(quick: bool) -> list[dict]:
    from torchgf.experiments.body_schema_learning import UngatedLearner
    from torchgf.models import BodySchema

    repeats = 1 if quick else 3
    load_before = os.getloadavg()[0]
    stream, settings, n_taxels, (height, width), threshold = _stream(N_EVENTS // 4 if quick else N_EVENTS)
    felt = stream.skin.amax(1) > threshold
    go = (stream.seen & felt).float()
    batches, pixels = [], []
    for start in range(0, stream.angle_deg.shape[0], settings.batch_size):
        sl = slice(start, start + settings.batch_size)
        batches.append((stream.angle_deg[sl], stream.skin[sl], go[sl], stream.seen[sl]))
        pixels.append(torch.nan_to_num(stream.target_px[sl]))
    scale = torch.tensor([TINY[1] / width, TINY[0] / height])  # (x, y): the same place in the tiny image
    full, tiny = f"{width}x{height}", f"{TINY[1]}x{TINY[0]}"
    times, weights = {}, {}
    for image, (h, w) in ((full, (height, width)), (tiny, TINY)):
        for name in ("gated", "ungated"):
            model = BodySchema(n_taxels, h, w, touch_threshold=threshold)
            learner = UngatedLearner(model, settings.ungated_lrs[0]) if name == "ungated" else model
            with torch.no_grad():
                fields = [model.teaching_field(px if image == full else px * scale) for px in pixels]
            layer = learner.layer if name == "ungated" else model.arm_in_eye
            weights[name, image] = sum(p.numel() * p.element_size() for p in layer.parameters()) / 1e6
            runs = [_pass(learner, batches, fields, name == "ungated") for _ in range(repeats)]
            times[name, image] = statistics.median(runs) / len(batches)
            del model, learner, layer, fields
    load_after = os.getloadavg()[0]
    return [{"learner": name, "image": image, "batches": len(batches), "ms_per_batch": 1e3 * times[name, image],
             "fixed_share": times[name, tiny] / times[name, full] if image == full else None,
             "weights_mb": weights[name, image], "load_before": load_before, "load_after": load_after}
            for name in ("gated", "ungated") for image in (full, tiny)]


def summary(records: list[dict]) -> str:
    lines = []
    for r in records:
        if r["fixed_share"] is not None:  # the world's own image
            lines.append(f"{r['learner']}: {r['ms_per_batch']:.2f} ms a batch at {r['image']}, of which at most "
                         f"{100 * r['fixed_share']:.1f} % is the fixed per-call cost a seed batch could share; "
                         f"{r['weights_mb']:.1f} MB of weights per seed (load {r['load_before']:.1f} -> {r['load_after']:.1f})")
    return "\n".join(lines)
