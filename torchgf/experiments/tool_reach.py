"""Tool use and the peripersonal space (Iriki et al. 1996; Pugach et al. 2019's discussion): the
measurement of a field's reach along a held tool, and the two ways a body schema can learn the
tool, as config choices.

- ``shared``: the tool's touches, felt at the hand's grip taxel and seen on the stick, teach the
  body schema itself (the paper's first proposal: "'tool' neurons may modify rapidly the third
  circuit").
- ``separate``: a tool map over the hand's joints learns the tool's touches alone (the paper's
  "other maps ... each one specialized to a particular tool"); with the tool held the arm's field
  is the union of the body schema and the tool map, each denoised on its own scale, and without
  it the body schema alone. Its outputs (``tool_outputs``) are the body schema's separable ones
  (``separable``: a copy of the hand part) or the image's pixels (``pixels``,
  :class:`~torchgf.models.tool_maps.PixelToolMap`): a touch lands anywhere along the stick, so the field a tool map learns
  at a pose is the mean of the teaching fields along the stick, a line across the image that
  separable outputs (row code times column code) can only hold as its bounding box.

The world's interface used here (``torchgf.sim.MultiJointWorld``): ``parts``, ``set_pose``,
``random_pose``, ``touch_event``, ``attach_tool``, ``detach_tool``, ``tool_touch_event``,
``tool_axis_px``, and ``target_colour`` for vision in the events' camera windows.
"""

from __future__ import annotations

import copy
import math

import torch
import torch.nn.functional as F
from torch import Tensor

from torchgf.experiments.metrics import iou
from torchgf.models.multi_joint_body_schema import MultiJointBodySchema
from torchgf.models.tool_maps import TOOL_OUTPUTS, HandFrameToolMap, PixelToolMap, default_of, tool_map_for
from torchgf.vision.color import locate_target_in_window

TOOL_MAPS = ("shared", "separate")


def extent_along_axis(field: Tensor, grip_px: Tensor, tip_px: Tensor, level: float = 0.5,
                      step_px: float = 0.25) -> tuple[Tensor, Tensor]:
    """How far a field reaches along a tool's axis, from the grip.

    The field is sampled (bilinearly, 0 outside the image) along the line through ``grip_px``
    and ``tip_px``; starting at the grip, the first crossing below ``level`` on each side is
    found and placed by linear interpolation between the samples.

    Args:
        field: ``(B, H, W)``.
        grip_px, tip_px: ``(B, 2)`` px as (x, y), the tool's two ends.
        level: the field's edge (0.5: the half-maximum of the peripersonal field, whose peak is 1).
        step_px: the sampling step along the axis, px.
    Returns:
        ``far`` ``(B,)`` px, the distance from the grip to the field's far edge toward the tip,
        and ``extent`` ``(B,)`` px, the field's length along the axis (the far side plus the
        near side, behind the grip); NaN where the field is below ``level`` at the grip.
    """
    b, h, w = field.shape
    axis = tip_px.to(field.dtype) - grip_px.to(field.dtype)
    unit = axis / axis.norm(dim=1, keepdim=True).clamp_min(torch.finfo(field.dtype).tiny)
    reach = float(h * h + w * w) ** 0.5 + 1.0
    s = torch.arange(0.0, reach + step_px, step_px, dtype=field.dtype, device=field.device)
    sides = []
    for sign in (1.0, -1.0):
        points = grip_px.to(field.dtype)[:, None, :] + sign * s[None, :, None] * unit[:, None, :]  # (B, N, 2)
        grid = torch.stack([points[..., 0] / (w - 1) * 2 - 1, points[..., 1] / (h - 1) * 2 - 1], -1)[:, None]
        v = F.grid_sample(field[:, None], grid, mode="bilinear", padding_mode="zeros", align_corners=True)[:, 0, 0]
        below = v < level
        first = below.to(torch.int8).argmax(1).clamp_min(1)  # the first sample under the level (never the grip's)
        v0 = v.gather(1, (first - 1)[:, None])[:, 0]
        v1 = v.gather(1, first[:, None])[:, 0]
        frac = ((v0 - level) / (v0 - v1).clamp_min(torch.finfo(field.dtype).tiny)).clamp(0, 1)
        sides.append((first - 1).to(field.dtype) * step_px + frac * step_px)
        if sign > 0:
            at_grip = v[:, 0] >= level
    far, near = sides
    zero = torch.zeros_like(far)
    return torch.where(at_grip, far, zero), torch.where(at_grip, far + near, zero)


def stick_to_peak_ratio(field: Tensor, grip_px: Tensor, tip_px: Tensor, start: float = 0.25) -> Tensor:
    """The field's mean along the stick (from ``start`` of its length to the tip), over the
    field's maximum, ``(B,)``: the denoising keeps the stick only where this exceeds its
    threshold (a fraction of the maximum)."""
    b, h, w = field.shape
    t = torch.linspace(start, 1.0, 32, dtype=field.dtype, device=field.device)
    points = grip_px.to(field.dtype)[:, None, :] + t[None, :, None] * (tip_px - grip_px).to(field.dtype)[:, None, :]
    grid = torch.stack([points[..., 0] / (w - 1) * 2 - 1, points[..., 1] / (h - 1) * 2 - 1], -1)[:, None]
    v = F.grid_sample(field[:, None], grid, mode="bilinear", padding_mode="zeros", align_corners=True)[:, 0, 0]
    return v.mean(1) / field.flatten(1).amax(1).clamp_min(torch.finfo(field.dtype).tiny)


class ToolUse:
    """The arm's field with and without a tool, for one variant (``shared`` or ``separate``).

    Args:
        model: the learned body schema (``shared`` writes into it: pass a copy to keep one).
        variant: one of :data:`TOOL_MAPS`.
        hand: the skin part that holds the tool.
        per_part: denoise each skin part on its own scale
            (:meth:`MultiJointBodySchema.denoise_by_part`) instead of the whole body schema at once.
        tool_outputs: the ``separate`` tool map's outputs, one of :data:`TOOL_OUTPUTS`.
        tool_step: the pixel tool map's step (:class:`PixelToolMap`).
        tool_wrist_units: the hand-frame tool map's own code of the wrist (None: the body schema's).
    """

    def __init__(self, model: MultiJointBodySchema, variant: str, hand: str = "hand", per_part: bool = False,
                 tool_outputs: str = default_of(tool_map_for, "outputs"), tool_step: str = default_of(tool_map_for, "step"),
                 tool_wrist_units: int | None = None) -> None:
        if variant not in TOOL_MAPS:
            raise ValueError(f"tool_map must be one of {TOOL_MAPS}, got {variant!r}")
        if hand not in model.fields:
            raise ValueError(f"hand={hand!r} is not a part of the model ({list(model.fields)})")
        self.model, self.variant, self.hand, self.per_part = model, variant, hand, bool(per_part)
        self.tool = tool_map_for(model, hand, tool_outputs, tool_step, tool_wrist_units) if variant == "separate" else None

    def learn_tool_touch(self, angles: Tensor, touch: Tensor, target_px: Tensor) -> Tensor:
        """A batch of tool touches ``(B, J)``, ``(B, T)``, ``(B, 2)``: felt at the grip, seen on the stick."""
        if self.tool is None:
            return self.model.learn_(angles, touch, self.model.teaching_field(target_px))
        hand = touch[:, self.model.slices[self.hand]]
        if isinstance(self.tool, HandFrameToolMap):  # it teaches on its own grid, from where the touch was seen
            return self.tool.learn_(angles, hand, target_px)
        return self.tool.learn_(angles, hand, self.tool.teaching_field(target_px))

    def learn_bare_touch(self, angles: Tensor, touch: Tensor, target_px: Tensor) -> Tensor:
        """A batch of touches of the bare arm: they teach the body schema in either variant."""
        return teacher(self.model)(angles, touch, target_px)

    @torch.no_grad()
    def tool_field(self, angles: Tensor) -> Tensor:
        """The raw field ``(B, H, W)`` that is denoised to show the tool: the body schema's
        (``shared``) or the tool map's own (``separate``)."""
        return (self.model if self.tool is None else self.tool).body_schema(angles)

    @torch.no_grad()
    def denoised(self, angles: Tensor, holding: bool) -> Tensor:
        """The denoised body schema ``(B, H, W)``; with the tool held, united with the tool map's."""
        arm = self.model.denoise_by_part(angles) if self.per_part else self.model.denoise(self.model.body_schema(angles))
        if holding and self.tool is not None:
            arm = torch.maximum(arm, self.tool.denoise(self.tool.body_schema(angles)))
        return arm

    @torch.no_grad()
    def peripersonal_field(self, angles: Tensor, holding: bool) -> Tensor:
        """The Gaussian mask over :meth:`denoised`: the peripersonal space ``(B, H, W)``."""
        return self.model.readout.peripersonal(self.denoised(angles, holding))


def schema_iou(a: Tensor, b: Tensor) -> list[float]:
    """IoU of two binary ``(B, H, W)`` fields, per sample."""
    return [iou(x.cpu() > 0.5, y.cpu() > 0.5) for x, y in zip(a, b)]


# -- the study, in any world with the interface above ------------------------------------------
def _stack(rows: list, device) -> tuple[Tensor, Tensor, Tensor, Tensor]:
    angles = torch.stack([r[0] for r in rows]).float().to(device)
    touch = torch.stack([r[1] for r in rows]).float().to(device)
    seen = torch.tensor([bool(r[3]) for r in rows], device=device)
    px = torch.stack([r[2] for r in rows]).float().to(device)
    return angles, touch, torch.nan_to_num(px), seen


def see_touch(world):
    """Vision of a world's touch events: ``event -> (target_px (2,), seen)``, the target of the
    world's colour found in the event's camera window."""
    return lambda event: locate_target_in_window(event.window, event.window_origin, world.target_colour)


def touch_events(world, n: int, generator: torch.Generator, parts=None, tool: bool = False, see=None) -> list:
    """``n`` events at random poses: touches of random ``parts`` (None: all), or of the tool; each
    row ``(pose (J,), touch (T,), target_px (2,), seen)``, vision by ``see(event) -> (target_px,
    seen)`` (None: :func:`see_touch` of the world)."""
    see = see_touch(world) if see is None else see
    names = list(world.parts) if parts is None else list(parts)
    rows = []
    for _ in range(n):
        pose = world.random_pose(generator)
        world.set_pose(pose)
        if tool:
            event = world.tool_touch_event(generator)
        else:
            part = names[int(torch.randint(len(names), (), generator=generator))]
            event = world.touch_event(part, generator)
        rows.append((pose, event.touch, *see(event)))
    world.hide_target()
    return rows


def teacher(model: MultiJointBodySchema):
    """``learn(angles, touch, target_px)`` for ``model``: HE learns the teaching field of where the target was seen."""
    return lambda angles, touch, px: model.learn_(angles, touch, model.teaching_field(px))


def learn_from(learn, rows: list, batch_size: int, device) -> None:
    """Feed ``rows`` to ``learn(angles, touch, target_px)`` in batches; unseen targets do not teach."""
    for start in range(0, len(rows), batch_size):
        angles, touch, px, seen = _stack(rows[start:start + batch_size], device)
        touch = touch * seen[:, None].to(touch.dtype)  # the teaching field needs the target seen
        learn(angles, touch, px)


def tool_axes(world, poses: Tensor, length_m: float, silhouettes: bool = False):
    """The stick's grip and tip in the image at each pose ``(P, J)``: ``(P, 2)`` px each; with
    ``silhouettes``, also the stick's image silhouette ``(P, H, W)`` bool."""
    world.attach_tool(length_m)
    grips, tips, masks = [], [], []
    for pose in poses:
        world.set_pose(pose)
        grip, tip = world.tool_axis_px()
        grips.append(grip.float())
        tips.append(tip.float())
        if silhouettes:
            masks.append(world.tool_silhouette().clone())
    world.detach_tool()
    if silhouettes:
        return torch.stack(grips), torch.stack(tips), torch.stack(masks)
    return torch.stack(grips), torch.stack(tips)


def extent_on_axis(mask: Tensor, grip_px: Tensor, tip_px: Tensor) -> Tensor:
    """The length ``(B,)`` px of a binary field ``(B, H, W)`` along a tool's axis: the spread
    (largest minus smallest) of its pixels' projections on the line through ``grip_px`` and
    ``tip_px`` ``(B, 2)``; NaN for an empty field. A bounding box of the stick spreads over its
    whole diagonal extent, a field along the stick over the stick's length."""
    b, h, w = mask.shape
    ys, xs = torch.meshgrid(torch.arange(h, dtype=torch.float64), torch.arange(w, dtype=torch.float64), indexing="ij")
    axis = (tip_px - grip_px).double()
    unit = axis / axis.norm(dim=1, keepdim=True).clamp_min(1e-12)
    proj = (xs[None] - grip_px[:, 0, None, None].double()) * unit[:, 0, None, None] + \
           (ys[None] - grip_px[:, 1, None, None].double()) * unit[:, 1, None, None]
    on = mask.bool()
    high = torch.where(on, proj, torch.full_like(proj, -float("inf"))).flatten(1).amax(1)
    low = torch.where(on, proj, torch.full_like(proj, float("inf"))).flatten(1).amin(1)
    return torch.where(on.flatten(1).any(1), high - low, torch.full_like(high, float("nan")))


def tool_field_shape(study: "ToolUse", angles: Tensor, grip: Tensor, tip: Tensor, stick: Tensor) -> dict:
    """The denoised field of the separate tool map alone at each pose: its extent along the
    tool's axis over the stick's image length, and its IoU with the stick's silhouette ``(P, H, W)``
    (None for the shared variant, which has no field of the tool's own)."""
    if study.tool is None:
        return {"tool_field_extent_over_length": None, "tool_field_iou_with_stick": None}
    field = study.tool.denoise(study.tool.body_schema(angles)).float().cpu() > 0.5
    extent = extent_on_axis(field, grip, tip) / (tip - grip).norm(dim=1).double()
    return {"tool_field_extent_over_length": extent.tolist(), "tool_field_iou_with_stick": schema_iou(field, stick.float())}


def in_view_over_length(grip_px: Tensor, tip_px: Tensor, height: int, width: int) -> list[float]:
    """The share of each segment grip-tip ``(P, 2)`` px (x, y) that lies in the image, the pixels'
    squares ``[-0.5, width - 0.5] x [-0.5, height - 0.5]`` (Liang-Barsky clipping): the farthest a
    field in the image can reach along a stick whose tip is out of view, over the stick's length."""
    out = []
    for a, b in zip(grip_px.double().tolist(), tip_px.double().tolist()):
        low, high = 0.0, 1.0
        for p0, d, lo, hi in ((a[0], b[0] - a[0], -0.5, width - 0.5), (a[1], b[1] - a[1], -0.5, height - 0.5)):
            if d == 0.0:
                if not lo <= p0 <= hi:
                    low, high = 1.0, 0.0
                continue
            t0, t1 = sorted(((lo - p0) / d, (hi - p0) / d))
            low, high = max(low, t0), min(high, t1)
        out.append(max(0.0, high - low))
    return out


def tool_field_oracle(world, model: MultiJointBodySchema, poses: Tensor, length_m: float,
                      spacing_px: float = 0.25) -> dict:
    """The ceiling of a tool map learned from tool touches, the tool's counterpart of
    :func:`~torchgf.experiments.multi_joint.oracle_ious`: at each pose ``(P, J)``, the mean of the
    teaching fields of a target touching the stick at evenly spaced points from grip to tip, where
    vision would see it (the target's centre, placed as :meth:`tool_touch_event` places it), denoised
    by the body schema's readout. That mean is where a running-mean tool map converges at a pose
    it is touched at, with an exact frame and an exact code, so what its shape lacks against the
    stick's silhouette is the teaching field's and the denoising's, not the map's.
    The points are ``spacing_px`` apart in the image (0.25 px: the extent's sampling step, far
    finer than the teaching field's width, so that their sum is a continuous line).

    Returns ``{"tool_field_extent_over_length": [P], "tool_field_iou_with_stick": [P]}``, measured
    as :func:`tool_field_shape` measures a learned map, and ``"denoised_stick_iou"`` ``[P]``: the
    denoising alone, applied to the stick's silhouette, against it (the readout's own ceiling)."""
    grips, tips, sticks, fields = [], [], [], []
    world.attach_tool(length_m)
    try:
        for pose in poses:
            world.set_pose(pose)
            grip, tip = world.tool_axis_px()
            n = max(2, int(math.ceil(float((tip - grip).norm()) / spacing_px)) + 1)
            seen = [world.camera.project(world.tool_contact(along)[1])
                    for along in torch.linspace(0.0, 1.0, n, dtype=torch.float64).tolist()]
            px = torch.stack(seen).float().to(next(model.parameters()).device)
            with torch.no_grad():
                fields.append(model.teaching_field(px).mean(0))
            grips.append(grip.float())
            tips.append(tip.float())
            sticks.append(world.tool_silhouette().clone())
    finally:
        world.detach_tool()
    grip, tip, stick = torch.stack(grips), torch.stack(tips), torch.stack(sticks)
    with torch.no_grad():
        denoised = model.readout.denoise(torch.stack(fields)).float().cpu() > 0.5
        alone = model.readout.denoise(stick.to(fields[0])).float().cpu()
    extent = extent_on_axis(denoised, grip, tip) / (tip - grip).norm(dim=1).double()
    return {"tool_field_extent_over_length": extent.tolist(), "tool_field_iou_with_stick": schema_iou(denoised, stick.float()),
            "denoised_stick_iou": schema_iou(alone, stick.float())}


def reach(study: ToolUse, angles: Tensor, holding: bool, grip: Tensor, tip: Tensor, level: float) -> dict:
    """The field's reach along the tool axis at each pose: ``far`` and ``extent`` in units of the
    tool's length in the image, on the peripersonal field and on the denoised body schema."""
    length = (tip - grip).norm(dim=1)
    denoised = study.denoised(angles, holding)
    pps = study.model.readout.peripersonal(denoised)
    out = {}
    for name, field in (("pps", pps), ("schema", denoised)):
        far, extent = extent_along_axis(field.float().cpu(), grip, tip, level)
        out[f"{name}_far_over_length"] = (far / length).tolist()
        out[f"{name}_extent_over_length"] = (extent / length).tolist()
    return out


def median_over_poses(values: list) -> float | None:
    """The median of the finite values (None when there are none)."""
    t = torch.tensor([v for v in values if v == v], dtype=torch.float64)
    return float(t.median()) if t.numel() else None


def run_variant(world, model: MultiJointBodySchema, variant: str, poses: Tensor, *, length_m: float, n_tool_touches: int,
                n_bare_touches: int, eval_every: int, batch_size: int, level: float, seed: int, hand: str = "hand",
                per_part: bool = False, see=None, tool_outputs: str = default_of(ToolUse, "tool_outputs"),
                tool_step: str = default_of(ToolUse, "tool_step"), tool_wrist_units: int | None = None) -> dict:
    """One variant of the study: the arm's field before the tool, along ``n_tool_touches``
    tool touches, and after the tool is put down along ``n_bare_touches`` bare-hand touches.
    ``model`` is copied (the learned body schema stays as it was); ``see`` is the vision of the
    touch events (:func:`touch_events`).

    Returns ``{"tool_curve": [{touches, pps_far_over_length, ...}], "bare_curve": [{touches,
    iou_with_pre_tool, ...}], "fields": {"before", "holding", "after"} (P, H, W) peripersonal fields,
    "grip_px", "tip_px" (P, 2), "stick_to_peak_ratio" (P values, at the end of the tool touches)}``.
    """
    generator = torch.Generator().manual_seed(seed)
    device = next(model.parameters()).device
    study = ToolUse(copy.deepcopy(model), variant, hand, per_part, tool_outputs, tool_step, tool_wrist_units)
    angles = poses.float().to(device)
    grip, tip, stick = tool_axes(world, poses, length_m, silhouettes=True)
    pre = study.denoised(angles, holding=False)
    fields = {"before": study.model.readout.peripersonal(pre).cpu()}
    tool_curve = [{"touches": 0, **reach(study, angles, False, grip, tip, level)}]
    world.attach_tool(length_m)
    done = 0
    while done < n_tool_touches:
        n = min(eval_every, n_tool_touches - done)
        learn_from(study.learn_tool_touch, touch_events(world, n, generator, tool=True, see=see), batch_size, device)
        done += n
        tool_curve.append({"touches": done, **reach(study, angles, True, grip, tip, level),
                           **tool_field_shape(study, angles, grip, tip, stick)})
    fields["holding"] = study.peripersonal_field(angles, holding=True).cpu()
    ratio = stick_to_peak_ratio(study.tool_field(angles).float().cpu(), grip, tip).tolist()
    world.detach_tool()
    bare_curve, done = [], 0
    while True:
        after = study.denoised(angles, holding=False)
        bare_curve.append({"touches": done, "iou_with_pre_tool": schema_iou(after, pre),
                           **reach(study, angles, False, grip, tip, level)})
        if done >= n_bare_touches:
            break
        n = min(eval_every, n_bare_touches - done)
        learn_from(study.learn_bare_touch, touch_events(world, n, generator, parts=[hand], see=see), batch_size, device)
        done += n
    fields["after"] = study.model.readout.peripersonal(study.denoised(angles, holding=False)).cpu()
    return {"tool_curve": tool_curve, "bare_curve": bare_curve, "fields": fields, "grip_px": grip, "tip_px": tip,
            "stick_to_peak_ratio": ratio}


def variant_metrics(result: dict, reach_fraction: float) -> dict:
    """The medians over the poses of one variant's curves, and the tool touches after which the
    peripersonal field first reaches ``reach_fraction`` of the tool's length."""
    def median(values):
        return None if values is None else median_over_poses(values)

    tool = [{"touches": r["touches"], "pps_far_over_length": median_over_poses(r["pps_far_over_length"]),
             "pps_far_over_length_min": min(r["pps_far_over_length"]),
             "pps_extent_over_length": median_over_poses(r["pps_extent_over_length"]),
             "schema_far_over_length": median_over_poses(r["schema_far_over_length"]),
             "tool_field_extent_over_length": median(r.get("tool_field_extent_over_length")),
             "tool_field_iou_with_stick": median(r.get("tool_field_iou_with_stick"))} for r in result["tool_curve"]]
    bare = [{"touches": r["touches"], "iou_with_pre_tool": median_over_poses(r["iou_with_pre_tool"]),
             "iou_with_pre_tool_min": min(r["iou_with_pre_tool"]),
             "pps_far_over_length": median_over_poses(r["pps_far_over_length"])} for r in result["bare_curve"]]
    reached = next((r["touches"] for r in tool if (r["pps_far_over_length"] or 0.0) >= reach_fraction), None)
    # reached and kept: the first checkpoint from which every later one is at the reach fraction
    kept = None
    for r in reversed(tool):
        if (r["pps_far_over_length"] or 0.0) < reach_fraction:
            break
        kept = r["touches"]
    return {"tool_curve": tool, "bare_curve": bare, "tool_touches_to_reach": reached,
            "tool_touches_to_reach_and_stay": kept,
            "tool_field_extent_over_length_holding": tool[-1]["tool_field_extent_over_length"],
            "tool_field_iou_with_stick_holding": tool[-1]["tool_field_iou_with_stick"],
            "pps_far_over_length_before": tool[0]["pps_far_over_length"],
            "pps_far_over_length_holding": tool[-1]["pps_far_over_length"],
            "iou_with_pre_tool_at_removal": bare[0]["iou_with_pre_tool"],
            "iou_with_pre_tool_at_removal_min": bare[0]["iou_with_pre_tool_min"],
            "iou_with_pre_tool_after_bare_touches": bare[-1]["iou_with_pre_tool"],
            "pps_far_over_length_after_bare_touches": bare[-1]["pps_far_over_length"],
            "stick_to_peak_ratio_holding": median_over_poses(result["stick_to_peak_ratio"])}
