"""HE learned from the touch-event stream of Pugach et al. 2019 (section 3.1), and its body schema
measured against the simulator's true skin silhouettes (IoU).

HE learns from the touch events only: the skin is the go-signal. The ungated learner of the
comparison (section 3.1: learning "without tactile information, as in Abrossimoff et al. 2018")
sees the same stream without touch: a gain field of the motor code alone learns from every event
where the target was seen.
"""

from __future__ import annotations

import torch
from torch import Tensor
from tqdm import tqdm

from torchgf.experiments.jaco_setup import make_locator, make_model
from torchgf.experiments.metrics import iou
from torchgf.experiments.teaching_signal import check_teaching, contact_points
from torchgf.experiments.touch_stream import Stream, record_stream
from torchgf.models.body_schema import BodySchema
from torchgf.nn import GainField, GoSignalSGD

__all__ = ["UngatedLearner", "iou_metrics", "learn_body_schema", "learn_in_world", "samples_to_iou", "schema_iou",
           "true_skin_silhouettes"]


def true_skin_silhouettes(world, angles_deg) -> dict[float, Tensor]:
    world.hide_target()
    out = {}
    for a in angles_deg:
        world.set_arm_angle(float(a))
        out[float(a)] = world.skin_silhouette().clone()
    return out


def schema_iou(model: BodySchema, truths: dict[float, Tensor]) -> dict[float, float]:
    with torch.no_grad():
        angles = torch.tensor(list(truths), dtype=torch.float32, device=model.motor.centers.device)
        schema = model.denoise(model.body_schema(angles)) > 0.5
    return {a: iou(schema[k].cpu(), truth) for k, (a, truth) in enumerate(truths.items())}


class UngatedLearner:
    """HE without the touch gate: a gain field of the motor code alone (one constant second
    input), learning the seen target's field at every event, as the go-signal SGD of the gated
    one with go = 1 wherever the target was seen."""

    def __init__(self, model: BodySchema, lr: float) -> None:
        self.model = model  # only its motor code, fields, filters and denoising are used
        self.layer = GainField(model.motor.n_units, 1, model.height * model.width, bias=False, mode="sparse",
                               device=model.motor.centers.device)
        torch.nn.init.zeros_(self.layer.weight)
        self.rule = GoSignalSGD(lr=lr)

    def learn_(self, angle, target_field, seen) -> None:
        """One step toward ``target_field`` ``(B, H, W)`` (the model's :meth:`BodySchema.teaching_field`
        of where the target was seen) wherever ``seen`` ``(B,)``; ``angle`` ``(B,)`` degrees."""
        x = self.model.motor(angle)
        d = target_field.flatten(1)
        self.rule.step(self.layer, x, torch.ones(x.shape[0], 1, device=x.device), d, seen.to(x.dtype))

    def body_schema(self, angle_deg) -> Tensor:
        device = self.model.motor.centers.device
        x = self.model.motor(torch.as_tensor(angle_deg, dtype=torch.float32, device=device).reshape(-1))
        return self.layer(x, torch.ones(x.shape[0], 1, device=device)).view(-1, self.model.height, self.model.width)

    def iou(self, truths: dict[float, Tensor]) -> dict[float, float]:
        with torch.no_grad():
            schema = self.model.denoise(self.body_schema(list(truths))) > 0.5
        return {a: iou(schema[k].cpu(), t) for k, (a, t) in enumerate(truths.items())}


def _first_reaching(curve: list[tuple[int, float]], level: float) -> int | None:
    for events, value in curve:
        if value >= level:
            return events
    return None


def learn_body_schema(stream: Stream, cfg, world, truths: dict[float, Tensor], device, on_eval=None,
                      on_teach=None) -> dict:
    """HE learned from the stream with the touch gate, and the comparisons (ungated, factored).
    ``cfg`` holds the ``model`` config and the ``learning`` settings; ``on_eval(events, model)``,
    if given, is called at every measurement of the learning curve with the events learned so
    far and the gated BodySchema, and ``on_teach(rows, pixels)`` at every learning step with the
    stream's slice of that step and the ``(B, 2)`` pixels the teaching signal teaches there (a
    study's own measurements; neither may change the model or the pixels).

    Returns a dict with ``model`` (the gated BodySchema), ``curves`` {learner: [(events, min IoU)]},
    ``final_iou`` {learner: {angle: IoU}}, ``touch_events`` and ``false_touch_rate`` (the share of
    the no-contact events whose reading crossed the touch threshold).
    """
    settings = cfg.learning
    gated = make_model(cfg.model, world, settings, device)
    learners: dict[str, object] = {"touch_gated": gated}
    if settings.compare_factored and gated.arm_in_eye.mode != "factored":
        learners["touch_gated_factored"] = make_model(cfg.model, world, settings, device, mode="factored", lr=settings.factored_lr)
    if settings.compare_ungated:
        for lr in settings.ungated_lrs:
            learners[f"ungated_lr{lr:g}"] = UngatedLearner(gated, lr)

    def measure(learner) -> dict[float, float]:
        return learner.iou(truths) if isinstance(learner, UngatedLearner) else schema_iou(learner, truths)

    curves: dict[str, list[tuple[int, float]]] = {name: [(0, min(measure(l).values()))] for name, l in learners.items()}
    n = stream.angle_deg.shape[0]
    felt = stream.skin.amax(1) > gated.touch_threshold
    touched_seen = stream.seen & felt
    teaching = check_teaching(getattr(settings, "teaching", "target_centre"))
    taxel_phi = world.skin.taxel_phi.to(device) if teaching == "contact_point" else None
    for start in tqdm(range(0, n, settings.batch_size), desc="learning HE", leave=False, disable=None):
        sl = slice(start, min(n, start + settings.batch_size))
        angle, skin, px = stream.angle_deg[sl].to(device), stream.skin[sl].to(device), stream.target_px[sl].to(device)
        go = touched_seen[sl].to(device).float()
        # one teaching field for every learner: the comparisons are built from the gated model's
        # config (the same H x W and teaching_sigma_px), so each would compute this same field
        if teaching == "contact_point":  # estimated from the gated model's schema before this step
            px = contact_points(gated, angle, px, stream.target_area[sl].to(device), skin, taxel_phi)
        if on_teach is not None:
            on_teach(sl, px)
        target_field = gated.teaching_field(torch.nan_to_num(px))
        for name, learner in learners.items():
            if isinstance(learner, UngatedLearner):
                learner.learn_(angle, target_field, stream.seen[sl].to(device))
            else:
                learner.learn_(angle, skin, target_field, go)
        done = sl.stop
        if done % settings.eval_every < settings.batch_size or done == n:
            for name, learner in learners.items():
                curves[name].append((done, min(measure(learner).values())))
            if on_eval is not None:
                on_eval(done, gated)
    final = {name: measure(l) for name, l in learners.items()}
    free = stream.touched < 0
    false_rate = float(felt[free].float().mean()) if bool(free.any()) else None
    return {"model": gated, "learners": learners, "curves": curves, "final_iou": final,
            "touch_events": int(touched_seen.sum()), "false_touch_rate": false_rate}


def learn_in_world(world, cfg, seed: int, device, extra_angles_deg=()) -> tuple[dict, dict[float, Tensor]]:
    """The learning phase every body-schema experiment starts with: the true skin silhouettes at
    the evaluation angles (and ``extra_angles_deg``), the learning stream recorded in ``world``,
    and HE learned from it. ``cfg`` holds ``model`` and ``learning``.

    Returns (the :func:`learn_body_schema` dict, {angle: true skin silhouette}).
    """
    generator = torch.Generator().manual_seed(seed)
    angles = sorted({float(a) for a in cfg.learning.eval_angles_deg} | {float(a) for a in extra_angles_deg})
    truths = true_skin_silhouettes(world, angles)
    eval_truths = {float(a): truths[float(a)] for a in cfg.learning.eval_angles_deg}
    stream = record_stream(world, cfg.learning, generator, make_locator(getattr(cfg, "vision", None)))
    learned = learn_body_schema(stream, cfg, world, eval_truths, device)
    return learned, truths


def samples_to_iou(curves: dict[str, list[tuple[int, float]]], level: float, budget: int) -> dict:
    gated = _first_reaching(curves["touch_gated"], level)
    ungated = {k: _first_reaching(v, level) for k, v in curves.items() if k.startswith("ungated")}
    reached = [v for v in ungated.values() if v is not None]
    return {"touch_gated": gated, "ungated": min(reached) if reached else None,
            "ungated_by_lr": ungated, "sample_budget": budget}


def iou_metrics(learned: dict) -> dict:
    final = learned["final_iou"]
    out = {"iou_by_angle": {f"{a:g}": v for a, v in final["touch_gated"].items()}}
    if "touch_gated_factored" in final:
        out["iou_by_angle_factored"] = {f"{a:g}": v for a, v in final["touch_gated_factored"].items()}
    out["touch_events"] = learned["touch_events"]
    out["touch_threshold"] = learned["model"].touch_threshold
    out["false_touch_rate"] = learned.get("false_touch_rate")
    return out
