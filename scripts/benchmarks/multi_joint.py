"""The multi-joint body schema's cost: weight memory and learning-step time against the number of
joints (``python scripts/bench.py multi_joint``).

An arm of 1, 2 or 3 joints, each part's place depending on the joints before it (the upper arm
on J2, the forearm on J2 and J3, the hand on all three), the taxels of each part as in
``TAXELS``, a 120 x 160 image. For each design:

- ``separable`` (:class:`torchgf.models.MultiJointBodySchema` as the multi_joint experiment runs it: separable image
  outputs, ``units_by_depth`` (100, 50, 25) allotted to the joints by the parts' image speeds,
  ``IMAGE_PX_PER_DEG``): the weights allocated, a learning step of ``BATCH`` events (half of them
  touches) and the body schema of one pose timed;
- ``separable_equal``: the same budget with equal units per joint (the design before the allotment);
- ``separable_100``: 100 units for every joint;
- ``dense_image`` and ``dense_image_100``: per-part gain fields with an H x W output (the
  paper's HE extended by the product codes), coarse or 100-unit codes.

Designs over ``ALLOCATE_MB`` are not allocated: their ``weight_mb`` is the analytic size and
their times are empty. ``events_per_s`` = ``BATCH`` / the learning step's median time.

The world's side of the multi_joint experiment's learning stream (one event: a random pose, a touch, the skin, vision),
``world_event``: events/s with vision as it runs (:meth:`MultiJointWorld.target_window`, a window
around the target) and with the full 160 x 120 frame rendered (the design before).
"""

from __future__ import annotations

import torch

from torchgf.models import MultiJointBodySchema

from ._timing import median_ms

columns = ["design", "n_joints", "units", "n_taxels", "weight_mb", "learn_step_ms", "events_per_s", "body_schema_ms"]

H, W = 120, 160
TAXELS = {"upper_arm": 96, "forearm": 48, "hand": 24}  # MultiJointWorld's skin parts (8 x 12, 4 x 12, 2 x 12)
RANGES = ((20.0, 100.0), (30.0, 120.0), (-45.0, 45.0))  # MultiJointWorld.joint_ranges_deg
# MultiJointWorld().image_px_per_deg() (median image speed of each part's taxels per joint)
IMAGE_PX_PER_DEG = {"upper_arm": (0.392,), "forearm": (0.912, 0.189), "hand": (1.272, 0.822, 0.229)}
BATCH = 16
ALLOCATE_MB = 3000.0
DESIGNS = {"separable": ((100, 50, 25), H + W), "separable_equal": ((100, 50, 25), H + W), "separable_100": ((100, 100, 100), H + W),
           "dense_image": ((100, 50, 25), H * W), "dense_image_100": ((100, 100, 100), H * W)}


def _parts(n_joints: int, allotted: bool = False) -> dict:
    names = list(TAXELS)[:n_joints]
    return {name: (TAXELS[name], tuple(range(k + 1)), IMAGE_PX_PER_DEG[name] if allotted else None) for k, name in enumerate(names)}


def _analytic_mb(parts: dict, units: tuple, out: int) -> float:
    return sum(spec[0] * units[len(spec[1]) - 1] ** len(spec[1]) * out for spec in parts.values()) * 4 / 2**20


def _time(model: MultiJointBodySchema, n_joints: int, repeats: int) -> tuple[float, float]:
    gen = torch.Generator().manual_seed(0)
    low = torch.tensor([r[0] for r in RANGES[:n_joints]])
    high = torch.tensor([r[1] for r in RANGES[:n_joints]])
    batches = []
    for _ in range(repeats + 1):
        angles = low + torch.rand(BATCH, n_joints, generator=gen) * (high - low)
        touch = torch.zeros(BATCH, model.n_taxels)
        touched = torch.arange(0, BATCH, 2)
        touch[touched, torch.randint(model.n_taxels, (touched.numel(),), generator=gen)] = 1.0
        target = model.teaching_field(torch.rand(BATCH, 2, generator=gen) * torch.tensor([W - 1.0, H - 1.0]))
        batches.append((angles, touch, target))
    it = iter(batches * 10)
    learn_ms = median_ms(lambda: model.learn_(*next(it)), repeats=repeats)
    one = batches[0][0][:1]
    schema_ms = median_ms(lambda: model.body_schema(one), repeats=repeats)
    return learn_ms, schema_ms


def run(quick: bool = False) -> list[dict]:
    repeats = 3 if quick else 15
    torch.manual_seed(0)
    records = []
    for design, (units, out) in DESIGNS.items():
        for n_joints in range(1, len(TAXELS) + 1):
            parts = _parts(n_joints, allotted=design == "separable")
            mb = _analytic_mb(parts, units, out)
            record = {"design": design, "n_joints": n_joints, "units": "x".join(str(u) for u in units[:n_joints]),
                      "n_taxels": sum(spec[0] for spec in parts.values()), "weight_mb": mb,
                      "learn_step_ms": None, "events_per_s": None, "body_schema_ms": None}
            if out == H + W and mb <= ALLOCATE_MB:
                model = MultiJointBodySchema(parts, H, W, joint_ranges_deg=RANGES[:n_joints], units_by_depth=units)
                record["units"] = " / ".join("x".join(str(u) for u in f.n_units) for f in model.fields.values())
                record["weight_mb"] = model.weight_bytes() / 2**20
                learn_ms, schema_ms = _time(model, n_joints, repeats)
                record.update(learn_step_ms=learn_ms, events_per_s=BATCH / learn_ms * 1e3, body_schema_ms=schema_ms)
                del model
            records.append(record)
    records += _world_event(repeats)
    return records


def _world_event(repeats: int) -> list[dict]:
    """the multi_joint experiment's world event per second, vision in a window (as it runs) and on the full frame."""
    from torchgf.experiments.multi_joint import record_event
    from torchgf.sim.jaco.multi_joint_world import MultiJointWorld
    from torchgf.vision.color import locate_target, locate_target_in_window

    with MultiJointWorld() as world:
        gen = torch.Generator().manual_seed(0)
        event_ms = median_ms(lambda: record_event(world, gen), repeats=20 * repeats)
        window_ms = median_ms(lambda: locate_target_in_window(*world.target_window(), world.target_colour), repeats=20 * repeats)
        full_ms = median_ms(lambda: locate_target(world.render(), world.target_colour), repeats=20 * repeats)
    return [{"design": "world_event", "n_joints": 3, "units": f"vision in a window ({window_ms:.1f} ms)", "events_per_s": 1e3 / event_ms},
            {"design": "world_event", "n_joints": 3, "units": f"full-frame vision ({full_ms:.1f} ms)",
             "events_per_s": 1e3 / (event_ms - window_ms + full_ms)}]


def summary(records: list[dict]) -> str:
    lines = []
    for r in records:
        if r["design"] == "world_event":
            lines.append(f"world event, {r['units']}: {r['events_per_s']:.0f} ev/s")
    for design in DESIGNS:
        rows = sorted((r for r in records if r["design"] == design), key=lambda r: r["n_joints"])
        growth = " -> ".join(f"{r['weight_mb']:.0f} MB" for r in rows)
        speed = ", ".join(f"{r['events_per_s']:.0f} ev/s" for r in rows if r["events_per_s"] is not None)
        lines.append(f"{design}: weights by joints {growth}" + (f"; learning {speed}" if speed else ""))
    return "\n".join(lines)
