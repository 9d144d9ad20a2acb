"""The maps a held tool can be learned in (beyond Pugach et al. 2019, after their discussion of
Iriki et al. 1996): a tool touch drives the hand's grip taxel while vision sees the target
anywhere along the stick, and a tool map, beside the body schema, learns where such touches are
seen. :mod:`torchgf.experiments.tool_reach` measures how far each map's field reaches along the
tool; the ``tool_use`` experiment runs them.
"""

from __future__ import annotations

import copy
import inspect
import math

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from torchgf._checks import check_finite, check_int, check_step_finite, check_tensor
from torchgf.models.multi_joint_body_schema import MultiJointBodySchema, product_code
from torchgf.nn.learning import go_signal_delta
from torchgf.nn.population_code import PopulationCode

__all__ = ["HandFrameToolMap", "PixelToolMap", "TOOL_OUTPUTS", "default_of", "tool_map_for"]

#: The ``separate`` tool map's outputs: the body schema's separable ones, the image's pixels, or a
#: field in the hand's frame (:class:`HandFrameToolMap`).
TOOL_OUTPUTS = ("separable", "pixels", "hand_frame")


class PixelToolMap(nn.Module):
    """A tool map with one output per pixel: the hand part's product code of the hand's joints
    (the body schema's, copied) times the hand's touch, to an ``H x W`` field, learned by the
    go-signal delta rule on the whole field (no separable marginals), in place, one touch at a time.

    A tool touch drives the hand's grip taxel and no other, so the map has one input channel:
    the strongest of the hand's taxels. Its weight is ``(n_code, H * W)``, zero at the start.

    ``step``: ``"running_mean"`` (the default) steps a touch by ``1 / (1 + n)``, ``n`` the earlier
    touches its code overlaps (``visits``, each touch's code values summed per unit): a tool touch
    is seen anywhere along the stick, so the field to learn at a pose is the mean of those
    sightings, which this step gives exactly at a pose touched again and again, where a fixed
    step tracks the last few touches (``"fixed"``: the body schema's ``lr``, the separable map's).

    Args:
        model: the learned body schema (its hand part's codes, its teaching field and readout).
        hand: the part that holds the tool.
        step: ``"running_mean"`` or ``"fixed"``.
    """

    STEPS = ("running_mean", "fixed")

    def __init__(self, model: MultiJointBodySchema, hand: str = "hand", step: str = "running_mean") -> None:
        super().__init__()
        if step not in self.STEPS:
            raise ValueError(f"step must be one of {self.STEPS}, got {step!r}")
        part = model.fields[hand]
        self.codes = copy.deepcopy(part.codes)
        self.joints, self.keep, self.n_code = part.joints, part.keep, part.n_code
        self.height, self.width, self.n_joints = model.height, model.width, model.n_joints
        self.lr, self.touch_threshold, self.step = model.lr, model.touch_threshold, step
        self.teaching_field_of = copy.deepcopy(model.teaching_field_of)
        self.readout = copy.deepcopy(model.readout)
        dtype, device = part.weight.dtype, part.weight.device
        self.weight = nn.Parameter(torch.zeros(self.n_code, self.height * self.width, dtype=dtype, device=device),
                                   requires_grad=False)
        self.register_buffer("visits", torch.zeros(self.n_code, dtype=dtype, device=device))

    def code(self, angles: Tensor) -> tuple[Tensor, Tensor]:
        return product_code([c(angles[:, j]) for c, j in zip(self.codes, self.joints)], self.keep)

    def teaching_field(self, target_px: Tensor) -> Tensor:
        return self.teaching_field_of(target_px.to(self.weight.dtype))

    def _read(self, index: Tensor, value: Tensor) -> Tensor:
        return F.embedding_bag(index, self.weight, mode="sum", per_sample_weights=value)

    @torch.no_grad()
    def body_schema(self, angles_deg: Tensor) -> Tensor:
        """The tool's field ``(B, H, W)`` at the joint angles ``(B, J)``, its grip taxel active."""
        check_tensor(angles_deg, "angles_deg", ndim=2, last=self.n_joints, dims=f"(B, J={self.n_joints})")
        return self._read(*self.code(angles_deg.to(self.weight.dtype))).view(-1, self.height, self.width)

    def denoise(self, field: Tensor) -> Tensor:
        return self.readout.denoise(field)

    @torch.no_grad()
    def learn_(self, angles_deg: Tensor, touch: Tensor, target_field: Tensor) -> Tensor:
        """Go-signal delta-rule steps toward ``target_field`` ``(B, H, W)`` for the hand's touch
        ``(B, T_hand)`` (go: a taxel above the touch threshold), one sample after the other;
        returns the go-weighted error before each sample's step, summed. A step that would leave a
        non-finite weight is refused before any weight moves."""
        check_tensor(angles_deg, "angles_deg", ndim=2, last=self.n_joints, dims=f"(B, J={self.n_joints})")
        check_finite(touch, "touch")
        check_finite(target_field, "target_field")
        drive = touch.to(self.weight.dtype).amax(1)
        drive = torch.where(drive > self.touch_threshold, drive, torch.zeros_like(drive))
        index, value = self.code(angles_deg.to(self.weight.dtype))
        d = target_field.reshape(target_field.shape[0], -1).to(self.weight.dtype)
        go = (drive > 0).nonzero().flatten().tolist()
        rows = index[drive > 0].unique()
        before, visits = self.weight.index_select(0, rows), self.visits.clone()
        total = torch.zeros((), dtype=d.dtype, device=d.device)
        try:
            for b in go:
                x = value[b] * drive[b]
                z = self._read(index[b][None], x[None])
                loss, delta = go_signal_delta(z, d[b][None], torch.ones(1, dtype=d.dtype, device=d.device), self.lr)
                # a step of lr moves the field by lr |x|^2 (d - z): 1 / ((1 + n) |x|^2) makes it the running mean
                n = float((value[b] * self.visits[index[b]]).sum())
                lr = self.lr if self.step == "fixed" else 1.0 / ((1.0 + n) * float(drive[b]) ** 2)
                self.weight.index_add_(0, index[b], x[:, None] * delta, alpha=-lr)
                self.visits.index_add_(0, index[b], value[b])
                total = total + loss
            check_step_finite(self.weight.index_select(0, rows), "PixelToolMap.learn_ (the go-signal delta rule)", self.lr)
        except FloatingPointError:
            self.weight.index_copy_(0, rows, before)
            self.visits.copy_(visits)
            raise
        return total

    def extra_repr(self) -> str:
        return f"n_code={self.n_code}, field={self.height}x{self.width}, step={self.step!r}"


def _centre_of_mass(field: Tensor) -> Tensor:
    """``(B, 2)`` (x, y) px: the centres of mass of fields ``(B, H, W)`` (their negative parts left out)."""
    f = field.clamp_min(0)
    b, h, w = f.shape
    ys = torch.arange(h, dtype=f.dtype, device=f.device)
    xs = torch.arange(w, dtype=f.dtype, device=f.device)
    mass = f.sum((1, 2)).clamp_min(torch.finfo(f.dtype).tiny)
    return torch.stack([(f.sum(1) * xs).sum(1) / mass, (f.sum(2) * ys).sum(1) / mass], 1)


class HandFrameToolMap(nn.Module):
    """A tool map in the hand's frame: where along and across the hand a tool touch is seen, read
    out at any pose through the learned body schema.

    The stick is rigid with the hand, so where a touch on it is seen relative to the hand does not
    depend on the shoulder and the elbow, only on how the hand is turned. The frame at a pose is
    read from the body schema the map is given (never from the simulator): its origin is the hand
    part's centre of mass, its axis the direction from the part before the hand (the forearm) to
    the hand, centre of mass to centre of mass. The hand's turn against that axis is the last
    joint's, so the map is a field on a grid in that frame, one per unit of the hand part's code
    of its last joint (the body schema's, copied), learned with :class:`PixelToolMap`'s
    running-mean step (a touch lands anywhere on the stick: the field is the mean of where touches
    were seen). The grid is the image's diagonal in each direction at one unit per pixel: a touch
    can be anywhere in the image relative to the hand.

    Args:
        model: the learned body schema (read, not copied: the frame follows it).
        hand: the part that holds the tool; the part over all of its joints but the last is the
            frame's other end.
        wrist_units: the map's own code of the last joint, that many units over the body schema's
            range with the same tuning width in unit spacings; None (default): a copy of the body
            schema's code. The field read at an angle is the mean of the fields of the angles
            within the code's tuning width, and the stick turns with that joint, so a coarse code
            smears the stick's far end over the angles it shares.
    """

    def __init__(self, model: MultiJointBodySchema, hand: str = "hand", wrist_units: int | None = None) -> None:
        super().__init__()
        joints = model.fields[hand].joints
        before = [name for name, part in model.fields.items() if part.joints == joints[:-1]]
        if len(joints) < 2 or not before:
            raise ValueError(f"a hand-frame tool map needs a part over the joints {joints[:-1]} before {hand!r}; "
                             f"the model's parts are {[(n, p.joints) for n, p in model.fields.items()]}")
        self.hand, self.forearm = hand, before[0]
        schema_code = model.fields[hand].codes[-1]
        if wrist_units is None:
            self.wrist_code = copy.deepcopy(schema_code)
        else:
            if check_int(wrist_units, "wrist_units") < 3:
                raise ValueError(f"wrist_units must be an int >= 3 (a population code's least), got {wrist_units!r}")
            spacing = (schema_code.high - schema_code.low) / (wrist_units - 1)
            self.wrist_code = PopulationCode(wrist_units, schema_code.low, schema_code.high,
                                             sigma=schema_code.sigma / schema_code.spacing * spacing,
                                             out_of_range=schema_code.out_of_range, truncate=schema_code.truncate,
                                             device=schema_code.centers.device, dtype=schema_code.centers.dtype)
        self.wrist = joints[-1]
        self.height, self.width, self.n_joints = model.height, model.width, model.n_joints
        self.touch_threshold = model.touch_threshold
        self.teaching_sigma = float(model.teaching_field_of.sigma)
        self.readout = copy.deepcopy(model.readout)
        self.reach = int(math.ceil(math.hypot(self.height, self.width)))
        side = 2 * self.reach + 1
        dtype, device = model.fields[hand].weight.dtype, model.fields[hand].weight.device
        self.weight = nn.Parameter(torch.zeros(self.wrist_code.n_units, side * side, dtype=dtype, device=device),
                                   requires_grad=False)
        self.register_buffer("visits", torch.zeros(self.wrist_code.n_units, dtype=dtype, device=device))
        self.model_ref = [model]  # not a submodule: the body schema's weights are not this map's state

    @property
    def body(self) -> MultiJointBodySchema:
        return self.model_ref[0]

    def frames(self, angles: Tensor) -> tuple[Tensor, Tensor]:
        """The hand's frame at each pose ``(B, J)``: origin ``(B, 2)`` px and unit axis ``(B, 2)``."""
        with torch.no_grad():
            hand = _centre_of_mass(self.body.body_schema(angles, self.hand))
            forearm = _centre_of_mass(self.body.body_schema(angles, self.forearm))
        axis = hand - forearm
        return hand, axis / axis.norm(dim=1, keepdim=True).clamp_min(torch.finfo(axis.dtype).tiny)

    def _code(self, angles: Tensor) -> Tensor:
        x = self.wrist_code(angles[:, self.wrist].to(self.weight.dtype))
        return x / x.norm(dim=1, keepdim=True).clamp_min(torch.finfo(x.dtype).tiny)

    def _local(self, px: Tensor, origin: Tensor, axis: Tensor) -> Tensor:
        """Image points ``(B, ..., 2)`` in the frame: (along, across) px."""
        d = px - origin.view(origin.shape[0], *([1] * (px.ndim - 2)), 2)
        u = axis.view(axis.shape[0], *([1] * (px.ndim - 2)), 2)
        return torch.stack([d[..., 0] * u[..., 0] + d[..., 1] * u[..., 1], -d[..., 0] * u[..., 1] + d[..., 1] * u[..., 0]], -1)

    @torch.no_grad()
    def learn_(self, angles_deg: Tensor, touch: Tensor, target_px: Tensor) -> Tensor:
        """Running-mean steps toward the teaching field, on the frame's grid, of the touches seen
        at ``target_px`` ``(B, 2)`` felt as ``touch`` ``(B, T_hand)`` (go: a taxel above the touch
        threshold), one sample after the other; returns the summed error before each step."""
        check_tensor(angles_deg, "angles_deg", ndim=2, last=self.n_joints, dims=f"(B, J={self.n_joints})")
        check_finite(touch, "touch")
        check_finite(target_px, "target_px")
        angles = angles_deg.to(self.weight.dtype)
        go = (touch.to(self.weight.dtype).amax(1) > self.touch_threshold).nonzero().flatten()
        if not go.numel():
            return torch.zeros((), dtype=self.weight.dtype, device=self.weight.device)
        origin, axis = self.frames(angles[go])
        local = self._local(target_px.to(self.weight.dtype)[go][:, None, :], origin, axis)[:, 0]  # (G, 2)
        steps = torch.arange(-self.reach, self.reach + 1, dtype=self.weight.dtype, device=self.weight.device)
        x = self._code(angles[go])
        total = torch.zeros((), dtype=self.weight.dtype, device=self.weight.device)
        before, visits = self.weight.clone(), self.visits.clone()
        try:
            for k in range(go.numel()):
                # the teaching field on the grid, a Gaussian of the body schema's teaching width
                along = torch.exp(-0.5 * ((steps - local[k, 0]) / self.teaching_sigma) ** 2)
                across = torch.exp(-0.5 * ((steps - local[k, 1]) / self.teaching_sigma) ** 2)
                d = (across[:, None] * along[None, :]).reshape(-1)
                z = x[k] @ self.weight
                delta = z - d
                lr = 1.0 / (1.0 + float(x[k] @ self.visits))
                self.weight.sub_(lr * x[k][:, None] * delta[None])
                self.visits.add_(x[k])
                total = total + 0.5 * (delta * delta).sum()
            check_step_finite(self.weight, "HandFrameToolMap.learn_ (the running-mean step)", 1.0)
        except FloatingPointError:
            self.weight.copy_(before)
            self.visits.copy_(visits)
            raise
        return total

    @torch.no_grad()
    def body_schema(self, angles_deg: Tensor) -> Tensor:
        """The tool's field ``(B, H, W)`` in the image at the joint angles ``(B, J)``."""
        check_tensor(angles_deg, "angles_deg", ndim=2, last=self.n_joints, dims=f"(B, J={self.n_joints})")
        angles = angles_deg.to(self.weight.dtype)
        side = 2 * self.reach + 1
        grids = (self._code(angles) @ self.weight).view(-1, 1, side, side)  # rows: across, columns: along
        origin, axis = self.frames(angles)
        ys, xs = torch.meshgrid(torch.arange(self.height, dtype=angles.dtype, device=angles.device),
                                torch.arange(self.width, dtype=angles.dtype, device=angles.device), indexing="ij")
        pixels = torch.stack([xs, ys], -1)[None].expand(angles.shape[0], -1, -1, -1)
        local = self._local(pixels, origin, axis) / self.reach  # grid_sample's [-1, 1]: (along, across) = (x, y)
        return F.grid_sample(grids, local, mode="bilinear", padding_mode="zeros", align_corners=True)[:, 0]

    def denoise(self, field: Tensor) -> Tensor:
        return self.readout.denoise(field)

    def extra_repr(self) -> str:
        return f"hand={self.hand!r}, forearm={self.forearm!r}, wrist_units={self.wrist_code.n_units}, reach={self.reach} px"


def default_of(function, name: str):
    """The default of ``function``'s argument ``name``: each tool-map default is written once."""
    return inspect.signature(function).parameters[name].default


def tool_map_for(model: MultiJointBodySchema, hand: str = "hand", outputs: str = "hand_frame",
                 step: str = default_of(PixelToolMap, "step"), wrist_units: int | None = None):
    """A new, empty tool map over ``model``'s hand part, with the model's codes and readout:
    ``hand_frame`` (:class:`HandFrameToolMap`, the default: it generalises across poses; its own
    code of the wrist with ``wrist_units``, None: the body schema's), ``separable`` outputs (the
    hand part's shape: the hand's taxels, row and column codes, the body schema's fixed step) or
    ``pixels`` (:class:`PixelToolMap` with its ``step``)."""
    if outputs not in TOOL_OUTPUTS:
        raise ValueError(f"tool_outputs must be one of {TOOL_OUTPUTS}, got {outputs!r}")
    if wrist_units is not None and outputs != "hand_frame":
        raise ValueError(f"wrist_units is the hand-frame tool map's own wrist code; tool_outputs={outputs!r} has none")
    if outputs == "hand_frame":
        return HandFrameToolMap(model, hand, wrist_units)
    return model.part_copy([hand]) if outputs == "separable" else PixelToolMap(model, hand, step)
