"""A body schema over several joints (beyond Pugach et al. 2019, who move one): HE maps the joint
angles' population codes and the touch to the visual field, and the paper's readout (denoising,
mask, TE, TH: :class:`~torchgf.models.peripersonal_readout.PeripersonalReadout`) reads it.

**The composition.** A link's place in the image depends only on the joints before it (the upper
arm on J2, the forearm on J2 and J3, the hand on all three), so each skin part has its own gain
field over the Kronecker product of its prefix joints' codes. The dense product of three
100-unit codes, a hand patch and a 120 x 160 image would need 1e6 x T x 19200 weights (77 GB per
taxel in float32), so two choices keep it small:

- **separable image outputs**: each taxel's field is the outer product of a row code ``(H,)``
  and a column code ``(W,)`` (H + W = 280 outputs instead of H x W = 19200: 69x fewer weights);
  the teaching field of a touch, a Gaussian bump, is separable exactly, and the body schema is
  the sum of the taxels' outer products, so the arm keeps its shape;
- **coarser codes for deeper parts** (``units_by_depth``): a part over k joints codes each with
  ``units_by_depth[k-1]`` units, since its code has that many units to the power k per taxel,
  each of which the learning stream must visit.

Each part's weight is a table of rows ``(T_part * n_code, H + W)``; a touch reads and writes only
the rows of its taxels at the few code units that are not zero (each joint's code is truncated
at ``motor_truncate`` sigmas), with the go-signal delta rule of :class:`torchgf.nn.GoSignalSGD`.

Shapes: angles ``(B, J)`` degrees; touch ``(B, T)`` (the parts' taxels in the order of
``parts``); fields ``(B, H, W)``; pixel coordinates ``(B, 2)`` as (x, y) = (column, row).
"""

from __future__ import annotations

import copy
import math
from typing import Sequence

import torch
import torch.nn.functional as F
from torch import Tensor, nn

from torchgf._checks import (MAX_CODE_UNITS, MAX_IMAGE_SIDE, check_finite, check_number, check_size,
                             check_step_finite, check_tensor)
from torchgf.models.peripersonal_readout import PeripersonalReadout, PeripersonalReading, ReadoutSettings
from torchgf.nn import GaussianField2d, PopulationCode
from torchgf.nn.learning import go_signal_delta

__all__ = ["MultiJointBodySchema", "allot_units", "product_code", "separable_marginals"]


def product_code(codes: Sequence[Tensor], keep: int) -> tuple[Tensor, Tensor]:
    """The Kronecker product of the joints' codes, each normalised to unit length and cut to its
    ``keep`` largest units: ``codes[m]`` ``(B, n)`` -> ``(index (B, keep**M), value (B, keep**M))``,
    index ``((i_0 n + i_1) n + i_2) ...`` into the ``n**M`` product units (unit length in total:
    one learning rate suits any number of joints, whose raw product's squared norm grows as 3.5**M
    for 2-unit-wide codes)."""
    b = codes[0].shape[0]
    index = torch.zeros(b, 1, dtype=torch.long, device=codes[0].device)
    value = torch.ones(b, 1, dtype=codes[0].dtype, device=codes[0].device)
    for code in codes:
        n = code.shape[1]
        code = code / code.norm(dim=1, keepdim=True).clamp_min(torch.finfo(code.dtype).tiny)
        v, i = code.topk(min(keep, n), dim=1)
        index = (index[:, :, None] * n + i[:, None, :]).reshape(b, -1)
        value = (value[:, :, None] * v[:, None, :]).reshape(b, -1)
    return index, value


def separable_marginals(field: Tensor) -> Tensor:
    """The separable outputs ``(B, H + W)`` whose outer product is ``field`` ``(B, H, W)`` when it
    is separable (e.g. a Gaussian bump): the row sums and column sums, each over the square root
    of the field's total (its rank-1 approximation by marginals otherwise)."""
    total = field.sum((1, 2)).clamp_min(torch.finfo(field.dtype).tiny).sqrt()[:, None]
    return torch.cat([field.sum(2), field.sum(1)], 1) / total


def allot_units(n: int, ranges_deg: Sequence[Sequence[float]], px_per_deg: Sequence[float] | None = None) -> tuple[int, ...]:
    """Units per joint of a part over k joints: ``n`` each (``px_per_deg`` None), or the same
    budget ``n**k`` allotted in proportion to how far each joint moves the part in the image over
    its range (``(high - low) * px_per_deg``), so that one unit spacing of any joint moves the part
    by the same number of pixels; each at least 3 (a code's peak decoding reads three units)."""
    if px_per_deg is None:
        return (int(n),) * len(ranges_deg)
    extent = [(float(r[1]) - float(r[0])) * float(v) for r, v in zip(ranges_deg, px_per_deg)]
    mean = math.prod(extent) ** (1.0 / len(extent))
    return tuple(max(3, round(n * e / mean)) for e in extent)


class _PartField(nn.Module):
    """One skin part's gain field: codes of its joints (``n_units[m]`` units for its m-th joint),
    and rows ``(T * prod(n_units), H + W)``."""

    def __init__(self, n_taxels: int, joints: tuple[int, ...], ranges: Sequence[Sequence[float]], n_units: tuple[int, ...],
                 sigma_units: float, truncate: float, out: int, device, dtype) -> None:
        super().__init__()
        self.n_taxels, self.joints, self.n_units = n_taxels, joints, tuple(n_units)
        self.codes = nn.ModuleList()
        for j, n in zip(joints, self.n_units):
            low, high = (float(v) for v in ranges[j])
            spacing = (high - low) / (n - 1)
            self.codes.append(PopulationCode(n, low=low, high=high, sigma=sigma_units * spacing, out_of_range="error",
                                             truncate=truncate, device=device, dtype=dtype))
        self.keep = 2 * math.floor(truncate * sigma_units) + 1  # the units within the truncation (product_code caps it at n)
        self.n_code = math.prod(self.n_units)
        # learned by the delta rule in place, not by autograd: reading the schema builds no graph
        self.weight = nn.Parameter(torch.zeros(n_taxels * self.n_code, out, device=device, dtype=dtype), requires_grad=False)

    def code(self, angles: Tensor) -> tuple[Tensor, Tensor]:
        codes = []
        for c, j in zip(self.codes, self.joints):
            try:
                codes.append(c(angles[:, j]))
            except ValueError as exc:  # the code's range check, named for the caller's argument
                raise ValueError(f"angles_deg[:, {j}] (joint {j}): {exc}") from None
        return product_code(codes, self.keep)

    def bags(self, index: Tensor, value: Tensor, touch: Tensor) -> tuple[Tensor, Tensor, Tensor, Tensor]:
        """The rows each sample reads: (rows (P*K,), weights (P*K,), offsets (B,), sample of each pair (P,))."""
        sample, taxel = touch.nonzero(as_tuple=True)  # sorted by sample
        rows = (taxel[:, None] * self.n_code + index[sample]).reshape(-1)
        weights = (touch[sample, taxel][:, None] * value[sample]).reshape(-1)
        counts = torch.bincount(sample, minlength=touch.shape[0]) * index.shape[1]
        offsets = torch.zeros_like(counts)
        offsets[1:] = counts.cumsum(0)[:-1]
        return rows, weights, offsets, sample

    def forward(self, index: Tensor, value: Tensor, touch: Tensor) -> Tensor:
        """Separable outputs ``(B, H + W)`` for the touch ``(B, T_part)`` at the codes."""
        rows, weights, offsets, _ = self.bags(index, value, touch)
        return F.embedding_bag(rows, self.weight, offsets, mode="sum", per_sample_weights=weights)

    def per_taxel(self, index: Tensor, value: Tensor) -> Tensor:
        """Every taxel's separable outputs ``(B, T_part, H + W)``."""
        b, k = index.shape
        rows = (torch.arange(self.n_taxels, device=index.device)[None, :, None] * self.n_code + index[:, None, :]).reshape(-1)
        weights = value[:, None, :].expand(b, self.n_taxels, k).reshape(-1)
        offsets = torch.arange(0, b * self.n_taxels * k, k, device=index.device)
        return F.embedding_bag(rows, self.weight, offsets, mode="sum", per_sample_weights=weights).view(b, self.n_taxels, -1)

    def extra_repr(self) -> str:
        return f"n_taxels={self.n_taxels}, joints={self.joints}, n_units={self.n_units}, rows={tuple(self.weight.shape)}"


class MultiJointBodySchema(nn.Module):
    """HE over several joints, with BodySchema's readout (denoising, mask, TE, TH).

    Args:
        parts: ``{name: (n_taxels, joint_indices[, image_px_per_deg])}``, the skin parts in the
            touch vector's order, the joints each part's place depends on (e.g. ``{"upper_arm":
            (T_u, (0,)), "forearm": (T_f, (0, 1)), "hand": (T_h, (0, 1, 2))}``) and, optionally,
            how many pixels one degree of each of those joints moves the part in the image
            (e.g. :meth:`MultiJointWorld.image_px_per_deg`), which sets the part's units per
            joint (:func:`allot_units`).
        height, width: the visual field, H x W (the camera's pixels, 120 x 160).
        joint_ranges_deg: ``((low, high), ...)`` the coded range of each joint, degrees (the
            world's; an angle outside it is refused by name).
        units_by_depth: a part over k joints has ``units_by_depth[k-1] ** k`` product units: 100
            for one joint (the paper's code), 50**2 and 25**3 deeper (each visited by the
            learning stream; the three-joint HE stays under the 2 GB budget). Without
            ``image_px_per_deg`` each joint gets ``units_by_depth[k-1]`` units; with it the same
            budget is allotted so that a unit spacing of any joint moves the part equally far in
            the image (measured on the world's hand: with 25 units per joint a shoulder spacing
            moved it 4.2 px and a wrist spacing 0.9 px; allotted, 47 x 34 x 10 units, each 2.2 px).
        motor_sigma_units: each joint code's tuning width in unit spacings (2, as BodySchema's:
            neighbouring poses share units, so HE generalises between the poses it is taught at).
        motor_truncate: each code is exactly zero beyond this many sigmas (3: 13 units per joint).
        lr: the go-signal SGD learning rate on the unit-length product code: 0.35 is the step
            of BodySchema's (lr 0.1 on a one-joint code of squared norm 3.5).
        teaching_sigma_px: the width of the touched target's Gaussian field HE learns (D), px.
        touch_threshold: a taxel activation above this is a touch (the go-signal); activations at
            or below it read as 0. Set it from the skin's noise; 0.05 is the noise-free skin's.
        readout: the :class:`~torchgf.models.peripersonal_readout.ReadoutSettings`, BodySchema's.

    Attributes:
        fields: ``{part: _PartField}``, each with ``codes`` (one PopulationCode per joint) and
            ``weight`` ``(T_part * prod(n_units), H + W)``, starting at zero (``n_units``: the
            part's units per joint).
        readout: the :class:`PeripersonalReadout`.
    """

    def __init__(self, parts: dict, height: int = 120, width: int = 160, *, joint_ranges_deg: Sequence[Sequence[float]],
                 units_by_depth: Sequence[int] = (100, 50, 25), motor_sigma_units: float = 2.0, motor_truncate: float = 3.0,
                 lr: float = 0.35, teaching_sigma_px: float = 2.0, touch_threshold: float = 0.05,
                 readout: ReadoutSettings = ReadoutSettings(), device=None, dtype=None) -> None:
        super().__init__()
        if not isinstance(parts, dict) or not parts:
            raise ValueError(f"parts must be a non-empty dict {{name: (n_taxels, joint_indices)}}, got {parts!r}")
        ranges = [tuple(r) for r in joint_ranges_deg]
        if any(len(r) != 2 or not r[1] > r[0] for r in ranges):
            raise ValueError(f"joint_ranges_deg must be ((low, high), ...) with high > low, got {joint_ranges_deg!r}")
        units = [check_size(u, f"units_by_depth[{i}]", MAX_CODE_UNITS, low=0) for i, u in enumerate(units_by_depth)]
        if any(u < 3 for u in units):
            raise ValueError(f"units_by_depth must be ints >= 3 (a code's peak decoding reads three units), got {units_by_depth!r}")
        check_number(touch_threshold, "touch_threshold", low=0.0, high=1.0, high_open=True)
        check_number(lr, "lr", low=0.0, low_open=True)
        check_size(height, "height", MAX_IMAGE_SIDE, unit="px")
        check_size(width, "width", MAX_IMAGE_SIDE, unit="px")
        self.height, self.width, self.n_joints = int(height), int(width), len(ranges)
        self.fields = nn.ModuleDict()
        self.slices: dict[str, slice] = {}
        start = 0
        for name, spec in parts.items():
            try:
                n_taxels, joints = int(spec[0]), tuple(int(j) for j in spec[1])
                px_per_deg = None if len(spec) < 3 or spec[2] is None else tuple(float(v) for v in spec[2])
            except (TypeError, ValueError, IndexError):
                raise ValueError(f"parts[{name!r}] must be (n_taxels, joint_indices[, image_px_per_deg]), got {spec!r}") from None
            if n_taxels < 1 or not joints or len(set(joints)) != len(joints) or not all(0 <= j < len(ranges) for j in joints):
                raise ValueError(f"parts[{name!r}] must have n_taxels >= 1 and distinct joint indices in [0, {len(ranges)}), got {spec!r}")
            if len(joints) > len(units):
                raise ValueError(f"parts[{name!r}] depends on {len(joints)} joints but units_by_depth={units_by_depth!r} has {len(units)}")
            if px_per_deg is not None and (len(px_per_deg) != len(joints) or not all(math.isfinite(v) and v > 0 for v in px_per_deg)):
                raise ValueError(f"parts[{name!r}]'s image_px_per_deg must be {len(joints)} finite numbers > 0 (one per joint), got {spec[2]!r}")
            n_units = allot_units(units[len(joints) - 1], [ranges[j] for j in joints], px_per_deg)
            self.fields[name] = _PartField(n_taxels, joints, ranges, n_units, motor_sigma_units, motor_truncate,
                                           self.height + self.width, device, dtype)
            self.slices[name] = slice(start, start + n_taxels)
            start += n_taxels
        self.n_taxels = start
        self.lr = float(lr)
        self.touch_threshold = float(touch_threshold)
        self.teaching_field_of = GaussianField2d(height, width, teaching_sigma_px)
        self.readout = PeripersonalReadout(height, width, readout)

    # -- inputs ---------------------------------------------------------------------------------
    @property
    def _weight(self) -> Tensor:
        return next(iter(self.fields.values())).weight

    def _on_device(self, t: Tensor, name: str) -> None:
        if t.device != self._weight.device:
            raise ValueError(f"{name} is on {t.device} but the model is on {self._weight.device}; move one of them")

    def _angles(self, angles_deg: Tensor) -> Tensor:
        check_tensor(angles_deg, "angles_deg", ndim=2, last=self.n_joints, dims=f"(B, J={self.n_joints})")
        self._on_device(angles_deg, "angles_deg")
        if angles_deg.dtype == torch.bool or angles_deg.is_complex():
            raise TypeError(f"angles_deg must be real degrees, got dtype {angles_deg.dtype}")
        return angles_deg.to(self._weight.dtype)

    def _touch(self, touch: Tensor, batch: int) -> Tensor:
        check_tensor(touch, "touch", ndim=2, last=self.n_taxels, dims=f"(B={batch}, T={self.n_taxels})")
        self._on_device(touch, "touch")
        if touch.shape[0] != batch:
            raise ValueError(f"touch must have shape (B={batch}, T={self.n_taxels}), got shape {tuple(touch.shape)}")
        touch = touch.to(self._weight.dtype)
        return torch.where(touch > self.touch_threshold, touch, torch.zeros_like(touch))

    def _parts(self, parts) -> list[str]:
        names = list(self.fields) if parts is None else [parts] if isinstance(parts, str) else list(parts)
        unknown = [p for p in names if p not in self.fields]
        if unknown:
            raise ValueError(f"parts must be among {list(self.fields)}, got {unknown}")
        return names

    # -- HE -------------------------------------------------------------------------------------
    def separable_output(self, angles_deg: Tensor, touch: Tensor) -> Tensor:
        """HE's separable outputs ``(B, H + W)`` (row code, then column code) for a touch ``(B, T)``."""
        angles = self._angles(angles_deg)
        touch = self._touch(touch, angles.shape[0])
        return self._output(angles, touch)

    def _output(self, angles: Tensor, touch: Tensor) -> Tensor:
        z = torch.zeros(angles.shape[0], self.height + self.width, dtype=angles.dtype, device=angles.device)
        for name, part in self.fields.items():
            z = z + part(*part.code(angles), touch[:, self.slices[name]])
        return z

    def arm_field(self, angles_deg: Tensor, touch: Tensor) -> Tensor:
        """HE's visual prediction ``(B, H, W)`` for a touch ``(B, T)``: the outer product of the
        separable outputs (a touch is one place: its taxels lie together)."""
        z = self.separable_output(angles_deg, touch)
        return z[:, : self.height, None] * z[:, None, self.height:]

    def teaching_field(self, target_px: Tensor) -> Tensor:
        """The desired output D ``(B, H, W)`` for a touched target seen at ``target_px`` ``(B, 2)``."""
        return self.teaching_field_of(target_px.to(self._weight.dtype))

    @torch.no_grad()
    def learn_(self, angles_deg: Tensor, touch: Tensor, target_field: Tensor, go: Tensor | None = None) -> Tensor:
        """One go-signal SGD step of HE, in place, toward ``target_field`` ``(B, H, W)`` (e.g.
        :meth:`teaching_field` of where vision found the touching target), on its separable
        marginals (:func:`separable_marginals`).

        ``go`` ``(B,)`` >= 0 defaults to 1 where any taxel exceeds ``touch_threshold``, else 0
        (no touch, no learning). Returns the go-weighted error ``sum_b g_b |Z_b - D_b|^2 / 2`` of
        the separable outputs before the step (the quantity the rule descends). A batch applies
        the sum of its samples' steps, so samples whose codes overlap add up: ``lr`` times the
        number of samples at one code must stay below 2 (the codes are unit length), which
        fine codes and random poses keep (measured: two random poses of the default hand code,
        25 units per joint over the world's ranges, overlap by 1.7 % on average). A step that
        would leave a non-finite weight is refused before any weight moves."""
        angles = self._angles(angles_deg)
        check_finite(touch, "touch")  # sensor data about to write weights: checked once, here
        touch = self._touch(touch, angles.shape[0])
        check_tensor(target_field, "target_field", ndim=3, dims=f"(B, H={self.height}, W={self.width})")
        if tuple(target_field.shape) != (angles.shape[0], self.height, self.width):
            raise ValueError(f"target_field must have shape (B={angles.shape[0]}, H={self.height}, W={self.width}), "
                             f"got shape {tuple(target_field.shape)}")
        self._on_device(target_field, "target_field")
        check_finite(target_field, "target_field")
        if go is None:
            go = (touch.amax(1) > self.touch_threshold).to(touch.dtype)
        else:
            check_tensor(go, "go", ndim=1, dims=f"(B={angles.shape[0]},)")
            self._on_device(go, "go")
            if go.shape[0] != angles.shape[0]:
                raise ValueError(f"go must have shape (B={angles.shape[0]},), got shape {tuple(go.shape)}")
            go = go.to(touch.dtype)
            check_finite(go, "go")
            if bool((go < 0).any()):
                raise ValueError(f"go must be >= 0 (a go-signal scales the learning rate), got min {go.min().item():g}")
        touch = touch * (go > 0).to(touch.dtype)[:, None]  # a zero go-signal reads and writes no row
        d = separable_marginals(target_field.to(touch.dtype))
        codes = {name: part.code(angles) for name, part in self.fields.items()}
        z = torch.zeros_like(d)
        for name, part in self.fields.items():
            z = z + part(*codes[name], touch[:, self.slices[name]])
        loss, delta = go_signal_delta(z, d, go, self.lr)  # the go-signal delta rule's dE/dZ, as GoSignalSGD's
        writes = []  # every part's rows computed, written, then checked finite; all put back on a refusal
        for name, part in self.fields.items():
            rows, weights, _, sample = part.bags(*codes[name], touch[:, self.slices[name]])
            if rows.numel():
                k = codes[name][0].shape[1]
                touched = rows.unique()
                writes.append((part.weight, touched, part.weight.index_select(0, touched)))
                part.weight.index_add_(0, rows, weights[:, None] * delta[sample].repeat_interleave(k, 0), alpha=-self.lr)
        try:
            for weight, touched, _ in writes:
                check_step_finite(weight.index_select(0, touched), "MultiJointBodySchema.learn_ (the go-signal delta rule)",
                                  self.lr)
        except FloatingPointError:
            for weight, touched, before in writes:
                weight.index_copy_(0, touched, before)
            raise
        return loss

    def learn(self, angles_deg: Tensor, touch: Tensor, target_field: Tensor, go: Tensor | None = None) -> Tensor:
        """Deprecated alias of :meth:`learn_`."""
        import warnings

        warnings.warn("MultiJointBodySchema.learn is deprecated and will be removed in the next release; use "
                      "MultiJointBodySchema.learn_", DeprecationWarning, stacklevel=2)
        return self.learn_(angles_deg, touch, target_field, go)

    def body_schema(self, angles_deg: Tensor, parts=None) -> Tensor:
        """The whole arm (or the named ``parts``) in the visual field: the sum over every taxel
        of its field, the outer product of its separable outputs, ``(B, H, W)``."""
        angles = self._angles(angles_deg)
        field = torch.zeros(angles.shape[0], self.height, self.width, dtype=angles.dtype, device=angles.device)
        for name in self._parts(parts):
            part = self.fields[name]
            z = part.per_taxel(*part.code(angles))  # (B, T_part, H + W)
            field = field + torch.einsum("bth,btw->bhw", z[..., : self.height], z[..., self.height:])
        return field

    def denoise(self, field: Tensor) -> Tensor:
        """Fig. 7's denoising, a binary ``(B, H, W)`` (:meth:`PeripersonalReadout.denoise`)."""
        return self.readout.denoise(field)

    def denoise_by_part(self, angles_deg: Tensor, parts=None) -> Tensor:
        """The union of each part's body schema denoised on its own scale, binary ``(B, H, W)``:
        the denoising's threshold is a fraction of the field's maximum, and a part learned from
        fewer touches over a finer product code (the hand) peaks lower than the arm's many
        overlapping taxels, so that denoising the whole field can erase it."""
        fields = [self.denoise(self.body_schema(angles_deg, name)) for name in self._parts(parts)]
        return torch.stack(fields).amax(0)

    def peripersonal_field(self, angles_deg: Tensor, parts=None) -> Tensor:
        """The Gaussian 2-D mask over the denoised body schema: peak 1 on the arm ``(B, H, W)``."""
        return self.readout.peripersonal(self.denoise(self.body_schema(angles_deg, parts)))

    # -- TE, TH ---------------------------------------------------------------------------------
    def target_field(self, target_px: Tensor) -> Tensor:
        """TE: the Gaussian field ``(B, H, W)`` of the target found at ``target_px`` ``(B, 2)``."""
        return self.readout.target_field(target_px.to(self._weight.dtype))

    def relate(self, arm_field: Tensor, target_px: Tensor, touch: Tensor | None = None,
               seen: Tensor | None = None) -> PeripersonalReading:
        """TH, as :meth:`BodySchema.relate`: the target relative to the arm's receptive field
        ``(B, H, W)``; ``touch`` ``(B, T)`` makes the proximity 1 where the skin feels it."""
        check_tensor(arm_field, "arm_field", ndim=3, dims=f"(B, H={self.height}, W={self.width})")
        check_tensor(target_px, "target_px", ndim=2, last=2, dims=f"(B={arm_field.shape[0]}, 2)")
        self._on_device(arm_field, "arm_field")
        self._on_device(target_px, "target_px")
        touched = None if touch is None else self._touch(touch, arm_field.shape[0]).amax(1) > self.touch_threshold
        return self.readout.relate(arm_field, target_px, touched, seen)

    def forward(self, angles_deg: Tensor, target_px: Tensor, touch: Tensor | None = None) -> PeripersonalReading:
        """HE (whole arm, masked) x TE -> TH, for the joint angles and a target seen at ``target_px``."""
        return self.relate(self.peripersonal_field(angles_deg), target_px, touch)

    def part_copy(self, parts, *, keep_weights: bool = False) -> "MultiJointBodySchema":
        """A copy holding only the named ``parts`` (in this model's order; their taxels make its
        touch vector), with the same codes and readout, its weights zero (a new map of the same
        shape, e.g. a tool map over the hand's joints) unless ``keep_weights``."""
        names = [name for name in self.fields if name in self._parts(parts)]
        new = copy.deepcopy(self)
        for name in list(new.fields):
            if name not in names:
                del new.fields[name]
        new.slices, start = {}, 0
        for name in names:
            n = new.fields[name].n_taxels
            new.slices[name] = slice(start, start + n)
            start += n
            if not keep_weights:
                new.fields[name].weight.zero_()
        new.n_taxels = start
        return new

    def weight_bytes(self) -> int:
        """HE's weight memory, bytes."""
        return sum(p.numel() * p.element_size() for p in self.parameters())

    def extra_repr(self) -> str:
        return f"n_taxels={self.n_taxels}, field={self.height}x{self.width}, lr={self.lr}"
