"""The multi-joint body schema's cost: weight memory and learning-step time against the number of
joints (``python scripts/bench.py multi_joint``).

An arm of 1, 2 or 3 joints, each part's place depending on the joints before it (the upper arm
on J2, the forearm on J2 and J3, the hand on all three), the taxels of each part as in
``TAXELS``, a 120 x 160 image. For each design:

- ``separable`` (:class:`torchgf.models.MultiJointBodySchema` as it runs: separable image
  outputs, ``units_by_depth`` (100, 50, 25)): the weights allocated, a learning step of ``BATCH``
  events (half of them touches, as the learning stream's ``p_touch``) and the body schema of one
  pose timed;
- ``separable_100``: the same with 100 units for every joint;
- ``dense_image`` and ``dense_image_100``: per-part gain fields with an H x W output (the
  paper's HE extended by the product codes), coarse or 100-unit codes.

Designs over ``ALLOCATE_MB`` are not allocated: their ``weight_mb`` is the analytic size and
their times are empty. ``events_per_s`` = ``BATCH`` / the learning step's median time.
"""

from __future__ import annotations

import torch

from torchgf.models import MultiJointBodySchema

from ._timing import median_ms

columns = ["design", "n_joints", "units", "n_taxels", "weight_mb", "learn_step_ms", "events_per_s", "body_schema_ms"]

H, W = 120, 160
TAXELS = {"upper_arm": 96, "forearm": 48, "hand": 8}  # MultiJointWorld's skin parts (8 x 12, 4 x 12, 2 x 4)
RANGES = ((20.0, 100.0), (30.0, 120.0), (-45.0, 45.0))  # MultiJointWorld.joint_ranges_deg
BATCH = 16
ALLOCATE_MB = 3000.0
DESIGNS = {"separable": ((100, 50, 25), H + W), "separable_100": ((100, 100, 100), H + W),
           "dense_image": ((100, 50, 25), H * W), "dense_image_100": ((100, 100, 100), H * W)}


def _parts(n_joints: int) -> dict:
    names = list(TAXELS)[:n_joints]
    return {name: (TAXELS[name], tuple(range(k + 1))) for k, name in enumerate(names)}


def _analytic_mb(parts: dict, units: tuple, out: int) -> float:
    return sum(t * units[len(j) - 1] ** len(j) * out for t, j in parts.values()) * 4 / 2**20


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
    learn_ms = median_ms(lambda: model.learn(*next(it)), repeats=repeats)
    one = batches[0][0][:1]
    schema_ms = median_ms(lambda: model.body_schema(one), repeats=repeats)
    return learn_ms, schema_ms


def run(quick: bool = False) -> list[dict]:
    repeats = 3 if quick else 15
    torch.manual_seed(0)
    records = []
    for design, (units, out) in DESIGNS.items():
        for n_joints in range(1, len(TAXELS) + 1):
            parts = _parts(n_joints)
            mb = _analytic_mb(parts, units, out)
            record = {"design": design, "n_joints": n_joints, "units": "x".join(str(u) for u in units[:n_joints]),
                      "n_taxels": sum(t for t, _ in parts.values()), "weight_mb": mb,
                      "learn_step_ms": None, "events_per_s": None, "body_schema_ms": None}
            if out == H + W and mb <= ALLOCATE_MB:
                model = MultiJointBodySchema(parts, H, W, joint_ranges_deg=RANGES[:n_joints], units_by_depth=units)
                record["weight_mb"] = model.weight_bytes() / 2**20
                learn_ms, schema_ms = _time(model, n_joints, repeats)
                record.update(learn_step_ms=learn_ms, events_per_s=BATCH / learn_ms * 1e3, body_schema_ms=schema_ms)
                del model
            records.append(record)
    return records


def summary(records: list[dict]) -> str:
    lines = []
    for design in DESIGNS:
        rows = sorted((r for r in records if r["design"] == design), key=lambda r: r["n_joints"])
        growth = " -> ".join(f"{r['weight_mb']:.0f} MB" for r in rows)
        speed = ", ".join(f"{r['events_per_s']:.0f} ev/s" for r in rows if r["events_per_s"] is not None)
        lines.append(f"{design}: weights by joints {growth}" + (f"; learning {speed}" if speed else ""))
    return "\n".join(lines)
