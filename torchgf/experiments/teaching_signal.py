"""Where HE is taught that a touch was seen: the teaching signal of the body-schema learning
(``experiment.learning.teaching``).

- ``target_centre`` (the paper's, the default): the centre of the touching target as vision
  finds it. The ball's centre stands one ball radius off the skin, so the learned schema stands
  beyond the skin on the sides the balls touch from (the Exp. 3 results page measures it).
- ``contact_point`` (beyond the paper): the point where the ball meets the skin, estimated only
  from what the robot has. The ball touches the sleeve along the touched point's surface normal,
  so in the image the contact lies ``r sin(phi)`` from the ball's seen centre toward the arm, where
  ``r`` is the blob's apparent radius (what it sees), ``phi`` the felt point's angle from the
  sleeve's camera-facing front (which taxels or EIT cells fired: a fact of the robot's own skin),
  and "toward the arm" across the arm: the sleeve's normals are perpendicular to its axis, so the
  direction is the minor axis of the robot's current body schema near the ball (the schema's
  second moment in the window of the ball's teaching field, its 3 sigma square), signed toward
  the schema's centre of mass under that teaching field. Before the schema holds anything there
  (the first touches), or without a felt touch, the contact point is the centre.

The true silhouette is never used.
"""

from __future__ import annotations

import math

import torch
from torch import Tensor

from torchgf._checks import check_tensor
from torchgf.models.body_schema import BodySchema

__all__ = ["TEACHING_SIGNALS", "check_teaching", "contact_points", "felt_angle", "teaching_points"]

#: The teaching signals ``experiment.learning.teaching`` accepts; the first is the paper's.
TEACHING_SIGNALS = ("target_centre", "contact_point")


def check_teaching(teaching: str) -> str:
    if teaching not in TEACHING_SIGNALS:
        raise ValueError(f"experiment.learning.teaching must be one of {TEACHING_SIGNALS}, got {teaching!r}")
    return teaching


def felt_angle(touch: Tensor, taxel_phi: Tensor, threshold: float) -> Tensor:
    """The felt point's angle around the sleeve ``(B,)`` rad: the circular mean of the angles
    ``taxel_phi`` ``(T,)`` of the taxels (or EIT cells) above ``threshold``, weighted by their
    activations; NaN where nothing is felt."""
    check_tensor(touch, "touch", ndim=2, dims=f"(B, T={taxel_phi.numel()})")
    if touch.shape[1] != taxel_phi.numel():
        raise ValueError(f"touch must have shape (B, T={taxel_phi.numel()}), got shape {tuple(touch.shape)}")
    phi = taxel_phi.to(touch.dtype)
    a = torch.where(touch > threshold, touch, torch.zeros_like(touch))
    s, c = (a * phi.sin()).sum(1), (a * phi.cos()).sum(1)
    felt = a.sum(1) > 0
    return torch.where(felt, torch.atan2(s, c), torch.full_like(s, float("nan")))


def contact_points(model: BodySchema, angle_deg: Tensor, target_px: Tensor, target_area: Tensor, touch: Tensor,
                   taxel_phi: Tensor) -> Tensor:
    """``(B, 2)`` px: where the ball seen at ``target_px`` ``(B, 2)`` with a blob of
    ``target_area`` ``(B,)`` px meets the skin, for the touch ``(B, T)`` felt at the motor angle
    ``angle_deg`` ``(B,)`` (the module docstring gives the estimate). Rows without a felt touch,
    or where ``model``'s body schema is empty near the ball, keep ``target_px``; NaN rows (not
    seen) stay NaN."""
    check_tensor(target_px, "target_px", ndim=2, last=2, dims="(B, 2)")
    check_tensor(target_area, "target_area", ndim=1, dims=f"(B={target_px.shape[0]},)")
    if target_area.shape[0] != target_px.shape[0]:
        raise ValueError(f"target_area must have shape (B={target_px.shape[0]},), got {tuple(target_area.shape)}")
    dtype = model.motor.centers.dtype
    centre = target_px.to(dtype)
    radius = (target_area.to(dtype).clamp_min(0) / math.pi).sqrt()
    phi = felt_angle(touch.to(dtype), taxel_phi.to(touch.device), model.touch_threshold)
    along_normal = torch.nan_to_num(radius * phi.sin().abs(), nan=0.0)  # r sin(phi), 0 where nothing is felt

    # the direction toward the arm: the body schema's centre of mass under the ball's teaching field
    sigma = model.teaching_field_of.sigma
    reach = int(math.ceil(3 * sigma))
    steps = torch.arange(-reach, reach + 1, device=centre.device)
    dy, dx = torch.meshgrid(steps, steps, indexing="ij")
    offsets = torch.stack([dx.flatten(), dy.flatten()], 1)  # (P, 2) as (x, y)
    seen = torch.isfinite(centre).all(1)
    base = torch.nan_to_num(centre).round().long()
    pix = base[:, None, :] + offsets[None]  # (B, P, 2)
    inside = (pix[..., 0] >= 0) & (pix[..., 0] < model.width) & (pix[..., 1] >= 0) & (pix[..., 1] < model.height)
    flat = (pix[..., 1].clamp(0, model.height - 1) * model.width + pix[..., 0].clamp(0, model.width - 1))
    with torch.no_grad():
        schema = model.body_schema_at(angle_deg, flat).clamp_min(0)
    d = pix.to(dtype) - torch.nan_to_num(centre)[:, None, :]
    schema = schema * inside
    w = schema * torch.exp(-0.5 * (d * d).sum(-1) / sigma ** 2)
    mass = w.sum(1)
    towards = (w[..., None] * d).sum(1) / mass.clamp_min(1e-30)[:, None]
    # the schema's minor axis in the window: across the arm
    total = schema.sum(1).clamp_min(1e-30)
    mean = (schema[..., None] * d).sum(1) / total[:, None]
    spread = d - mean[:, None, :]
    second = torch.einsum("bp,bpi,bpj->bij", schema, spread, spread) / total[:, None, None]
    across = torch.linalg.eigh(second).eigenvectors[..., 0]  # the eigenvector of the smaller eigenvalue
    side = (across * towards).sum(1)
    ok = seen & (mass > 0) & (side != 0)
    unit = torch.where(ok[:, None], across * side.sign()[:, None], torch.zeros_like(across))
    return torch.where(seen[:, None], centre + along_normal[:, None] * unit, centre)


def teaching_points(teaching: str, model: BodySchema, angle_deg: Tensor, target_px: Tensor, target_area: Tensor,
                    touch: Tensor, taxel_phi: Tensor) -> Tensor:
    """The points ``(B, 2)`` px HE is taught at for the ``teaching`` signal (:data:`TEACHING_SIGNALS`)."""
    if check_teaching(teaching) == "target_centre":
        return target_px
    return contact_points(model, angle_deg, target_px, target_area, touch, taxel_phi)
