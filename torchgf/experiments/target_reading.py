"""TH's reading of targets against the simulator's ground truth (Pugach et al. 2019, Figs. 8-11):
targets placed around the arm (:func:`polar_position`), vision, skin and TH read at each
(:func:`read_targets`), and the metrics of the readings (:func:`reading_metrics`: proximity
against the true distance to the skin, orientation against the true direction)."""

from __future__ import annotations

import math
from typing import NamedTuple

import torch
from torch import Tensor

from torchgf.experiments.metrics import angle_between_deg, finite_or_none, spearman
from torchgf.models.body_schema import BodySchema
from torchgf.vision.color import locate_target

__all__ = ["TargetReading", "concat_readings", "in_plane_basis", "polar_position", "read_targets", "reading_metrics"]


class TargetReading(NamedTuple):
    """TH's reading of targets against the ground truth (one row per target): ``proximity``,
    ``orientation_rad`` (NaN: none), ``orientation_px`` ``(N, 2)``, ``mutual_centre`` ``(N, 2)``,
    ``target_px`` (vision) and ``true_px`` (projection) ``(N, 2)``, ``true_distance_m``,
    ``true_direction_px`` ``(N, 2)`` (to the nearest skin point), ``touched`` ``(N,)``."""

    proximity: Tensor
    orientation_rad: Tensor
    orientation_px: Tensor
    mutual_centre: Tensor
    target_px: Tensor
    true_px: Tensor
    true_distance_m: Tensor
    true_direction_px: Tensor
    touched: Tensor


def read_targets(world, model: BodySchema, angle_deg: float, positions: Tensor, colour: str, arm_field: Tensor | None = None,
                 keep_fields: bool = False, locate=locate_target):
    """Place the target at each of ``positions`` ``(N, 3)`` m with the arm at ``angle_deg``;
    read vision (``locate``, e.g. :func:`make_locator` of the experiment's ``vision``) and skin,
    compute TH; compare with the ground truth. Returns a TargetReading (and the TH fields
    ``(N, H, W)`` when ``keep_fields``)."""
    device = model.motor.centers.device
    world.set_arm_angle(angle_deg)
    if arm_field is None:
        with torch.no_grad():
            arm_field = model.peripersonal_field(torch.tensor([angle_deg], device=device))
    arm_field = arm_field.to(device)
    rows, fields = [], []
    for p in positions:
        world.place_target(p)
        obs = world.observe()
        where = locate(obs.rgb, colour)
        truth = world.distance_to_skin(p)
        true_px = world.target_pixel().float()
        found = where.found[:1].to(device)
        px = where.coords.float() if bool(where.found[0]) else torch.full((1, 2), float("nan"))
        with torch.no_grad():
            r = model.relate(arm_field, px.to(device), obs.skin[None].float().to(device), seen=found)
            r = type(r)(*(t.cpu() for t in r))
        touched = bool(obs.skin.max() > model.touch_threshold)
        # proximity needs the target seen, or felt: a touch confirms it (1) even when the arm hides it
        proximity = r.proximity[0] if bool(where.found[0]) or touched else torch.tensor(float("nan"))
        rows.append((proximity, r.orientation_rad[0], r.orientation[0],
                     r.mutual_centre[0], px[0], true_px, torch.tensor(float(truth.distance)),
                     truth.pixel.float() - true_px, torch.tensor(touched)))
        if keep_fields:
            fields.append(r.field[0])
    world.hide_target()
    reading = TargetReading(*(torch.stack(c) for c in zip(*rows)))
    return (reading, torch.stack(fields)) if keep_fields else reading


def concat_readings(readings: list[TargetReading]) -> TargetReading:
    return TargetReading(*(torch.cat(parts) for parts in zip(*readings)))


def reading_metrics(r: TargetReading, min_direction_px: float = 1.0) -> dict:
    """``proximity_distance_spearman`` over targets inside the peripersonal space (proximity
    >= 0.01, not touching), ``orientation_error_deg_median`` over targets with proximity >= 0.05,
    a defined orientation and a true direction at least ``min_direction_px`` long (1 px at the
    paper's camera: a shorter one has no direction the image can resolve; a finer camera passes
    its scale, so the same targets are skipped at any resolution)."""
    seen = torch.isfinite(r.proximity)
    inside = seen & (r.proximity >= 0.01) & ~r.touched
    rho = spearman(r.proximity[inside], r.true_distance_m[inside]) if int(inside.sum()) >= 3 else None
    oriented = seen & (r.proximity >= 0.05) & torch.isfinite(r.orientation_rad) & (r.true_direction_px.norm(dim=1) >= min_direction_px) & ~r.touched
    errors = angle_between_deg(r.orientation_px[oriented], r.true_direction_px[oriented])
    return {
        "proximity_distance_spearman": finite_or_none(rho),
        "n_targets_inside_peripersonal_space": int(inside.sum()),
        "orientation_error_deg_median": finite_or_none(float(errors.median())) if errors.numel() else None,
        "orientation_error_deg_p90": finite_or_none(float(errors.quantile(0.9))) if errors.numel() else None,
        "n_targets_oriented": int(oriented.sum()),
        "n_targets": int(r.proximity.numel()),
    }


def in_plane_basis(world) -> tuple[Tensor, Tensor, Tensor]:
    """The shoulder (3,), and unit vectors u (the upper arm at 0°) and v (at 90°) in the motion plane."""
    shoulder, _ = world.motion_plane
    centres = []
    for a in (0.0, 90.0):
        world.set_arm_angle(a)
        centres.append(world.taxel_positions().mean(0))
    u = (centres[0] - shoulder) / (centres[0] - shoulder).norm()
    v = (centres[1] - shoulder) / (centres[1] - shoulder).norm()
    return shoulder, u, v


def polar_position(world, radius_m: float, angle_deg: float, offset_m: float) -> Tensor:
    """A point ``radius_m`` from the shoulder at ``angle_deg`` of the protocol's sweep (0: the
    upper arm's direction at 0°), ``offset_m`` toward the camera from the motion plane."""
    shoulder, u, v = in_plane_basis(world)
    _, normal = world.motion_plane
    a = math.radians(angle_deg)
    return shoulder + radius_m * (math.cos(a) * u + math.sin(a) * v) + offset_m * normal


