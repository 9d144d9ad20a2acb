"""The Kinova JACO2 arm with its artificial skin (Pugach et al. 2019, section 2.1): kinematics.

Three things live here, pure functions first:

- :func:`dh_forward_kinematics`: the arm's classic Denavit-Hartenberg model (Kinova's table for the
  JACO2), an independent reference for the URDF's kinematics. Its last frame is the URDF's
  ``end_effector`` frame.
- :func:`taxel_grid` (from :mod:`torchgf.robots.sleeve`, the sleeve's one home): the skin's taxels,
  a ``rows x columns`` grid on the sleeve around the upper arm, in the ``skin`` link's frame.
- :func:`protocol_joint_positions`: the paper's one-joint protocol (2.1.2): one joint moves in the
  camera's plane over 0..100 degrees, the others stay in a fixed pose.

and :class:`JacoArm`, an ``nn.Module`` wrapping the pytorch-kinematics chain of our URDF
(``urdf/jaco2_skin.urdf``) with batched, differentiable forward kinematics of every link and of
every taxel. Units: metres, radians (``*_deg`` names are degrees).

The skin frame (link ``skin``, fixed to link_2): origin at the sleeve's centre on the arm's axis,
z along the arm from the shoulder toward the elbow, y along joint_2's axis, the side the camera
looks at (the *front*), x = y cross z, the side toward which the elbow folds in the protocol.
A point of the sleeve is given by ``s`` (m along z, in ``[-L/2, L/2]``) and ``phi`` (rad around
z, from +y toward +x): ``(r sin phi, r cos phi, s)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import torch
from torch import Tensor, nn

from torchgf._checks import check_finite, check_floating, check_tensor
from torchgf.robots.sleeve import SKIN_LENGTH, SKIN_RADIUS, TAXEL_COLUMNS, TAXEL_ROWS, taxel_grid, taxel_surface_coordinates

__all__ = [
    "JOINT_NAMES",
    "LINK_NAMES",
    "SKIN_LENGTH",
    "SKIN_RADIUS",
    "JacoArm",
    "OneJointProtocol",
    "dh_forward_kinematics",
    "protocol_joint_positions",
    "taxel_grid",
    "taxel_surface_coordinates",
]

JOINT_NAMES = ("joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6")
LINK_NAMES = ("base", "link_1", "link_2", "skin", "link_3", "link_4", "link_5", "hand", "end_effector")
SKIN_LINK = "skin"

# Kinova's classic DH table of the JACO2 6-DOF arm (metres, radians)
_D1, _D2, _D3, _D4, _D5, _D6, _E2 = 0.2755, 0.4100, 0.2073, 0.0741, 0.0741, 0.1600, 0.0098
_HALF_WRIST = math.radians(30.0)
_WRIST = math.sin(_HALF_WRIST) / math.sin(2 * _HALF_WRIST)
DH_D = (_D1, 0.0, -_E2, -(_D3 + _WRIST * _D4), -_WRIST * (_D4 + _D5), -(_WRIST * _D5 + _D6))
DH_A = (0.0, _D2, 0.0, 0.0, 0.0, 0.0)
DH_ALPHA = (math.pi / 2, math.pi, math.pi / 2, 2 * _HALF_WRIST, 2 * _HALF_WRIST, math.pi)
DH_SIGN = (-1.0, 1.0, 1.0, 1.0, 1.0, 1.0)
DH_OFFSET = (0.0, -math.pi / 2, math.pi / 2, 0.0, -math.pi, math.pi / 2)


def _check_joint_positions(q: Tensor, name: str = "q") -> None:
    check_tensor(q, name, ndim=2, last=6, dims="(B, 6)")
    check_floating(q, name)
    check_finite(q, name)


def dh_forward_kinematics(q: Tensor) -> Tensor:
    """The JACO2's classic Denavit-Hartenberg forward kinematics (Kinova's table).

    ``theta_i = sign_i q_i + offset_i``; frame i = frame i-1 @ Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i).
    Frame i's z is joint i+1's axis (up to sign), frame 6 is the URDF's ``end_effector`` frame.
    The DH frames' origins are not the URDF link origins (DH puts them at the common normals).

    Args:
        q: ``(B, 6)`` joint positions in the URDF's (Kinova's) convention, radians.

    Returns:
        ``(B, 7, 4, 4)``: frames 0 (the base, identity) to 6 (the end effector) in the base frame.
    """
    _check_joint_positions(q)
    batch = q.shape[0]
    d = torch.tensor(DH_D, dtype=q.dtype, device=q.device)
    a = torch.tensor(DH_A, dtype=q.dtype, device=q.device)
    alpha = torch.tensor(DH_ALPHA, dtype=q.dtype, device=q.device)
    theta = q * torch.tensor(DH_SIGN, dtype=q.dtype, device=q.device) + torch.tensor(DH_OFFSET, dtype=q.dtype, device=q.device)
    ct, st = torch.cos(theta), torch.sin(theta)
    ca, sa = torch.cos(alpha).expand_as(theta), torch.sin(alpha).expand_as(theta)
    zero, one = torch.zeros_like(theta), torch.ones_like(theta)
    local = torch.stack(
        [
            torch.stack([ct, -st * ca, st * sa, a * ct], -1),
            torch.stack([st, ct * ca, -ct * sa, a * st], -1),
            torch.stack([zero, sa, ca, d.expand_as(theta)], -1),
            torch.stack([zero, zero, zero, one], -1),
        ],
        -2,
    )  # (B, 6, 4, 4)
    frames = [torch.eye(4, dtype=q.dtype, device=q.device).expand(batch, 4, 4)]
    for i in range(6):
        frames.append(frames[-1] @ local[:, i])
    return torch.stack(frames, dim=1)


@dataclass(frozen=True)
class OneJointProtocol:
    """The paper's one-joint protocol: ``moving_joint`` moves over ``0 .. sweep_deg`` degrees
    (``angle_deg``), at joint position ``zero_deg + angle_deg``; the other joints stay at
    ``fixed_pose_deg`` (the moving joint's entry there is ignored).

    The default moves the shoulder (joint_2), whose axis is horizontal, so the upper arm with the
    skin turns in the vertical plane the camera looks at: 0 degrees is the upper arm horizontal
    (pointing away from the base along +x), 90 degrees upright, 100 degrees 10 degrees past upright.
    The elbow stays folded at 75 degrees (forearm toward the upper arm, so the arm spans less of the
    image and the skin is larger in it), joint_4 = -90 degrees keeps the wrist in the same plane.
    """

    moving_joint: str = "joint_2"
    zero_deg: float = 90.0
    sweep_deg: float = 100.0
    fixed_pose_deg: tuple[float, ...] = (0.0, 90.0, 75.0, -90.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if self.moving_joint not in JOINT_NAMES:
            raise ValueError(f"moving_joint must be one of {list(JOINT_NAMES)}, got {self.moving_joint!r}")
        if len(self.fixed_pose_deg) != 6:
            raise ValueError(f"fixed_pose_deg must hold 6 joint positions (degrees), got {len(self.fixed_pose_deg)}")
        if not self.sweep_deg > 0:
            raise ValueError(f"sweep_deg must be > 0 degrees, got {self.sweep_deg}")
        object.__setattr__(self, "fixed_pose_deg", tuple(float(v) for v in self.fixed_pose_deg))

    @property
    def joint_index(self) -> int:
        return JOINT_NAMES.index(self.moving_joint)


def protocol_joint_positions(
    angle_deg: float | Sequence[float] | Tensor,
    protocol: OneJointProtocol = OneJointProtocol(),
    *,
    dtype: torch.dtype = torch.float32,
    device=None,
) -> Tensor:
    """The joint vector of the one-joint protocol at ``angle_deg``.

    Args:
        angle_deg: a number or ``(B,)`` angles in ``[0, protocol.sweep_deg]`` degrees.
        protocol: which joint moves, where 0 degrees is, and the other joints' fixed pose.
        dtype, device: of the result when ``angle_deg`` is not a tensor (a tensor's are kept).

    Returns:
        ``(B, 6)`` joint positions, radians (``B = 1`` for a number).

    Raises:
        ValueError: an angle outside ``[0, sweep_deg]``, naming the value.
    """
    if isinstance(angle_deg, Tensor):
        check_floating(angle_deg, "angle_deg")
        angles = angle_deg.reshape(-1)
    else:
        angles = torch.as_tensor(angle_deg, dtype=dtype, device=device).reshape(-1)
        if not angles.is_floating_point():
            angles = angles.to(dtype)
    if angles.numel() == 0:
        raise ValueError("angle_deg is empty; give at least one angle in degrees")
    bad = ~((angles >= 0) & (angles <= protocol.sweep_deg))  # NaN is bad too
    if bool(bad.any()):
        value = float(angles[bad][0])
        raise ValueError(f"angle_deg must be in [0, {protocol.sweep_deg:g}] degrees, got {value:g}")
    q = torch.tensor(protocol.fixed_pose_deg, dtype=angles.dtype, device=angles.device).repeat(angles.numel(), 1)
    q[:, protocol.joint_index] = protocol.zero_deg + angles
    return torch.deg2rad(q)


def _default_urdf() -> Path:
    from torchgf.resources import urdf_path

    return urdf_path("jaco2_skin.urdf")


class JacoArm(nn.Module):
    """The JACO2 arm with the skin sleeve: batched, differentiable forward kinematics.

    Wraps the pytorch-kinematics chain of the URDF (validated by :func:`torchgf.robots.load_urdf`);
    ``.to(device)`` / ``.to(dtype)`` / ``.double()`` move the chain with the buffers.

    Args:
        urdf: a URDF path or text; default the shipped ``urdf/jaco2_skin.urdf``.
        taxel_rows, taxel_columns: the skin's taxel grid along and around the upper arm (default
            :data:`torchgf.robots.sleeve.TAXEL_ROWS` x :data:`~torchgf.robots.sleeve.TAXEL_COLUMNS`, 8 x 12).
        protocol: the one-joint protocol (:class:`OneJointProtocol`).
        dtype, device: of the chain and the buffers.

    Attributes:
        lower_limits, upper_limits: ``(6,)`` buffers, radians (``-inf``/``inf`` for continuous joints).
        taxel_local_positions, taxel_local_normals: ``(T, 3)`` buffers in the skin frame, m / unit.
        skin_radius, skin_length: the sleeve's, metres (read from the URDF's ``skin`` cylinder).

    Shape:
        ``forward_kinematics``: ``q (B, 6)`` rad -> ``{link name: (B, 4, 4)}`` base-frame poses.
        ``taxel_positions``, ``taxel_normals``: ``q (B, 6)`` -> ``(B, T, 3)``.
        ``forward`` is ``taxel_positions``.

    Examples:
        >>> arm = JacoArm()
        >>> q = arm.protocol_joint_positions([0.0, 50.0, 100.0])   # (3, 6) rad
        >>> arm.taxel_positions(q).shape
        torch.Size([3, 96, 3])
    """

    def __init__(
        self,
        urdf: str | Path | None = None,
        *,
        taxel_rows: int = TAXEL_ROWS,
        taxel_columns: int = TAXEL_COLUMNS,
        protocol: OneJointProtocol = OneJointProtocol(),
        dtype: torch.dtype = torch.float32,
        device=None,
    ) -> None:
        super().__init__()
        import pytorch_kinematics as pk

        from torchgf.robots.urdf import URDFError, load_urdf, read_urdf_text

        text, source = read_urdf_text(_default_urdf() if urdf is None else urdf)
        model = load_urdf(text if source == "<URDF text>" else source, required_links=LINK_NAMES, required_joints=JOINT_NAMES)
        self.urdf_source = source
        self.urdf_text = text
        skin = model.link_map[SKIN_LINK]
        cylinders = [c.geometry.cylinder for c in skin.collisions if c.geometry.cylinder is not None]
        if not cylinders:
            raise URDFError(f"{source}: the skin link {SKIN_LINK!r} needs a collision <cylinder> (the sleeve)")
        self.skin_radius, self.skin_length = float(cylinders[0].radius), float(cylinders[0].length)
        if not isinstance(protocol, OneJointProtocol):
            raise TypeError(f"protocol must be a OneJointProtocol, got {type(protocol).__name__}")
        self.protocol = protocol
        self.taxel_rows, self.taxel_columns = int(taxel_rows), int(taxel_columns)

        chain = pk.build_chain_from_urdf(text.encode("utf-8"))
        names = chain.get_joint_parameter_names()
        if tuple(names) != JOINT_NAMES:
            raise URDFError(f"{source}: the movable joints must be {list(JOINT_NAMES)} in this order, got {names}")
        self._chain = chain.to(dtype=dtype, device=device if device is not None else "cpu")
        self._frame_index = {name: chain.frame_to_idx[name] for name in LINK_NAMES}
        self.link_names = LINK_NAMES
        self.joint_names = JOINT_NAMES

        lower, upper = [], []
        for name in JOINT_NAMES:
            joint = model.joint_map[name]
            bounded = joint.type in ("revolute", "prismatic")
            lower.append(joint.limit.lower if bounded else -math.inf)
            upper.append(joint.limit.upper if bounded else math.inf)
        q_sweep = torch.deg2rad(torch.tensor([protocol.zero_deg, protocol.zero_deg + protocol.sweep_deg], dtype=torch.float64))
        i = protocol.joint_index
        if not (lower[i] <= float(q_sweep[0]) and float(q_sweep[1]) <= upper[i]):
            raise ValueError(
                f"the protocol's sweep of {protocol.moving_joint}, {protocol.zero_deg:g}..{protocol.zero_deg + protocol.sweep_deg:g} "
                f"degrees, leaves its limits {math.degrees(lower[i]):.1f}..{math.degrees(upper[i]):.1f} degrees"
            )
        factory = {"dtype": dtype, "device": device}
        self.register_buffer("lower_limits", torch.tensor(lower, **factory))
        self.register_buffer("upper_limits", torch.tensor(upper, **factory))
        positions, normals = taxel_grid(self.taxel_rows, self.taxel_columns, self.skin_radius, self.skin_length)
        self.register_buffer("taxel_local_positions", positions.to(**factory))
        self.register_buffer("taxel_local_normals", normals.to(**factory))

    # -- device and dtype -------------------------------------------------------------------
    def _apply(self, fn, recurse: bool = True):
        super()._apply(fn, recurse)
        probe = self.taxel_local_positions  # a floating buffer: follows .to(dtype), .double(), .cuda()
        self._chain = self._chain.to(dtype=probe.dtype, device=probe.device)
        return self

    @property
    def dtype(self) -> torch.dtype:
        return self.taxel_local_positions.dtype

    @property
    def device(self) -> torch.device:
        return self.taxel_local_positions.device

    @property
    def num_taxels(self) -> int:
        return self.taxel_rows * self.taxel_columns

    # -- kinematics -------------------------------------------------------------------------
    def _check_q(self, q: Tensor) -> None:
        _check_joint_positions(q)
        if q.dtype != self.dtype:
            raise TypeError(f"q has dtype {q.dtype} but the arm is {self.dtype}; convert q or call arm.to({q.dtype})")
        if q.device != self.device:
            raise ValueError(f"q is on {q.device} but the arm is on {self.device}; move one of them")

    def _frames(self, q: Tensor) -> Tensor:
        self._check_q(q)
        return self._chain.forward_kinematics_tensor(q)  # (num_frames, B, 4, 4)

    def forward_kinematics(self, q: Tensor) -> dict[str, Tensor]:
        """Every link's pose in the base frame: ``q (B, 6)`` rad -> ``{name: (B, 4, 4)}``,
        for the names in :attr:`link_names`."""
        frames = self._frames(q)
        return {name: frames[index] for name, index in self._frame_index.items()}

    def link_pose(self, q: Tensor, link: str) -> Tensor:
        """One link's pose: ``q (B, 6)`` -> ``(B, 4, 4)``."""
        if link not in self._frame_index:
            raise ValueError(f"link must be one of {list(self.link_names)}, got {link!r}")
        return self._frames(q)[self._frame_index[link]]

    def skin_pose(self, q: Tensor) -> Tensor:
        """The skin frame's pose in the base frame: ``q (B, 6)`` -> ``(B, 4, 4)``."""
        return self.link_pose(q, SKIN_LINK)

    def taxels(self, q: Tensor) -> tuple[Tensor, Tensor]:
        """Every taxel's position ``(B, T, 3)`` m and outward unit normal ``(B, T, 3)``, base frame."""
        pose = self.skin_pose(q)
        rotation, translation = pose[:, :3, :3], pose[:, :3, 3]
        positions = self.taxel_local_positions @ rotation.transpose(1, 2) + translation[:, None, :]
        normals = self.taxel_local_normals @ rotation.transpose(1, 2)
        return positions, normals

    def taxel_positions(self, q: Tensor) -> Tensor:
        """Every taxel's centre: ``q (B, 6)`` rad -> ``(B, T, 3)`` m, base frame."""
        return self.taxels(q)[0]

    def taxel_normals(self, q: Tensor) -> Tensor:
        """Every taxel's outward unit normal: ``q (B, 6)`` rad -> ``(B, T, 3)``, base frame."""
        return self.taxels(q)[1]

    def forward(self, q: Tensor) -> Tensor:
        return self.taxel_positions(q)

    # -- the one-joint protocol -------------------------------------------------------------
    def protocol_joint_positions(self, angle_deg: float | Sequence[float] | Tensor) -> Tensor:
        """The protocol's joint vector: ``angle_deg`` (number or ``(B,)``, in ``[0, sweep]``
        degrees) -> ``(B, 6)`` rad in the arm's dtype and device."""
        q = protocol_joint_positions(angle_deg, self.protocol, dtype=self.dtype, device=self.device)
        return q.to(dtype=self.dtype, device=self.device)

    def within_limits(self, q: Tensor) -> Tensor:
        """``q (B, 6)`` -> ``(B,)`` bool: every joint within its URDF limits."""
        self._check_q(q)
        return ((q >= self.lower_limits) & (q <= self.upper_limits)).all(dim=1)

    def extra_repr(self) -> str:
        return (
            f"urdf={self.urdf_source!r}, taxel_rows={self.taxel_rows}, taxel_columns={self.taxel_columns}, "
            f"skin_radius={self.skin_radius:.4f}, skin_length={self.skin_length}, protocol={self.protocol}"
        )
