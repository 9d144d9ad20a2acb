"""The JACO2 with three joints moving in the camera's plane, and skin on three of its parts.

The moving joints are the shoulder (joint_2), the elbow (joint_3) and the wrist joint_5; joint_1
and joint_4 stay at 0 and joint_6 at ``hand_roll_deg``. Why joint_5: the j2n6s300 has a 60-degree
(non-spherical) wrist, so no wrist axis can be made parallel to joint_2's. With joint_4 = 0,
joint_5's axis comes nearest to it, 30 degrees off (the minimum over joint_4, measured in 15-degree
steps), and at joint_5 = 0 the hand is aligned with the forearm and lies in the plane; bending the
wrist turns the hand in the image by about 0.78 times the joint angle (35 degrees at 45) and takes
it out of the plane quadratically: over the wrist's range of +-45 degrees the hand's centre moves
at most 16 mm and the fingertips 26 mm away from the camera (:func:`wrist_out_of_plane_mm`).
joint_6 turns the (cylindrical) hand about its own axis only; it sets where the hand's skin faces.

Planar angles (degrees), ``angles_deg (B, 3) = (shoulder, elbow, wrist)``:
``joint_2 = 90 + shoulder`` (0: the upper arm horizontal, along +x; 90: upright, as in the
one-joint protocol), ``joint_3 = 180 - elbow`` (0: the forearm straight on, > 0: folded upward),
``joint_5 = wrist`` (0: the hand straight on the forearm).

The skin parts, each a sleeve of :mod:`torchgf.robots.sleeve` (its taxel grid, its nearest-point
geometry), in its own frame (z along the part from the body toward the hand, y toward the camera
at the reference pose):

- ``upper_arm``: the paper's sleeve, the URDF's ``skin`` link (link_2), 320 mm, r 39.8 mm;
- ``forearm``: a sleeve on link_3 (``forearm_skin``), 160 mm long, r 34 mm over the 30 mm tube;
- ``hand``: a short band on the hand (``hand_skin``), 60 mm long, r 43 mm over the 40 mm palm,
  next to the fingers, 2 rows of 12 around it (default), of which the 8 at +-15 and +-45 degrees face
  the camera and can be touched: with 4 columns only the two +-45-degree edges could, and even the
  exact sum of their four teaching fields, denoised, covers a third of the band (IoU 0.34 median
  at 20 poses, against 0.73 with 12 columns).

The extra two skin links are added to the shipped URDF's text by :func:`skin_parts_urdf` (the
shipped file, and so the one-joint world, stays as it is). Units: m, rad (``*_deg``: degrees).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import torch
from torch import Tensor, nn

from torchgf._checks import check_finite, check_floating, check_tensor
from torchgf.robots.jaco import JacoArm
from torchgf.robots.sleeve import SKIN_LENGTH, SKIN_RADIUS, taxel_grid

__all__ = [
    "PART_NAMES",
    "PLANAR_JOINTS",
    "PLANAR_JOINT_RANGES_DEG",
    "PlanarJacoArm",
    "SkinPart",
    "planar_joint_positions",
    "skin_parts_urdf",
    "wrist_out_of_plane_mm",
]

PLANAR_JOINTS = ("joint_2", "joint_3", "joint_5")
PART_NAMES = ("upper_arm", "forearm", "hand")
# (low, high) degrees of (shoulder, elbow, wrist): the whole arm stays above the shoulder's height
# (0.275 m, far off the floor), every part at least 0.18 m from every other non-adjacent part
# (measured over 4000 random poses), and inside the default camera's view.
PLANAR_JOINT_RANGES_DEG = ((20.0, 100.0), (30.0, 120.0), (-45.0, 45.0))


@dataclass(frozen=True)
class SkinPart:
    """One skin part: a sleeve of ``rows x columns`` taxels, ``radius`` and ``length`` m, on URDF
    link ``link`` (a fixed child of ``parent``, its frame at ``xyz``/``rpy`` in the parent's)."""

    name: str
    link: str
    parent: str
    rows: int
    columns: int
    radius: float
    length: float
    xyz: tuple[float, float, float] = (0.0, 0.0, 0.0)
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0)

    @property
    def num_taxels(self) -> int:
        return self.rows * self.columns


def default_parts(upper_arm: tuple[int, int] = (8, 12), forearm: tuple[int, int] = (4, 12),
                  hand: tuple[int, int] = (2, 12)) -> tuple[SkinPart, SkinPart, SkinPart]:
    """The three parts with ``(rows, columns)`` taxel grids. The forearm sleeve's frame: link_3's
    forearm tube runs along +y, rpy (-pi/2, 0, 0) makes its z the tube's and its y joint_3's -z,
    which is joint_2's axis (toward the camera). The hand band sits on the palm next to the
    fingers, z toward the fingertips (the hand frame's -z), y the hand frame's +y (toward the camera
    at joint_6 = 0)."""
    return (
        SkinPart("upper_arm", "skin", "link_2", *upper_arm, SKIN_RADIUS, SKIN_LENGTH, (0.0, -0.205, 0.0), (math.pi / 2, 0.0, 0.0)),
        SkinPart("forearm", "forearm_skin", "link_3", *forearm, 0.034, 0.16, (0.0, 0.105, -0.0057), (-math.pi / 2, 0.0, 0.0)),
        SkinPart("hand", "hand_skin", "hand", *hand, 0.043, 0.06, (0.0, 0.0, -0.09), (math.pi, 0.0, math.pi)),
    )


def skin_parts_urdf(text: str, parts: tuple[SkinPart, ...]) -> str:
    """The URDF ``text`` with a fixed ``<link>`` (a fabric cylinder, visual and collision) for each
    part whose link it lacks, inserted before ``</robot>``."""
    blocks = []
    for p in parts:
        if f'<link name="{p.link}"' in text:
            continue
        xyz, rpy = " ".join(f"{v:.6g}" for v in p.xyz), " ".join(f"{v:.15g}" for v in p.rpy)
        cylinder = f'<geometry><cylinder radius="{p.radius:.6g}" length="{p.length:.6g}"/></geometry>'
        blocks.append(
            f'  <joint name="{p.link}_joint" type="fixed">\n    <parent link="{p.parent}"/>\n    <child link="{p.link}"/>\n'
            f'    <origin xyz="{xyz}" rpy="{rpy}"/>\n  </joint>\n'
            f'  <link name="{p.link}">\n    <inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0.02"/>'
            f'<inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" iyz="0" izz="1e-5"/></inertial>\n'
            f'    <visual><origin xyz="0 0 0" rpy="0 0 0"/>{cylinder}<material name="fabric"/></visual>\n'
            f'    <collision><origin xyz="0 0 0" rpy="0 0 0"/>{cylinder}</collision>\n  </link>\n'
        )
    end = text.rindex("</robot>")
    return text[:end] + "".join(blocks) + text[end:]


def _pose(xyz, rpy) -> Tensor:
    """The 4 x 4 transform of a URDF origin (rpy: fixed-axis roll, pitch, yaw), float64."""
    (r, p, y), t = rpy, torch.eye(4, dtype=torch.float64)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    t[:3, :3] = torch.tensor([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                              [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                              [-sp, cp * sr, cp * cr]], dtype=torch.float64)
    t[:3, 3] = torch.tensor(xyz, dtype=torch.float64)
    return t


def planar_joint_positions(angles_deg: Tensor, hand_roll_deg: float = 0.0) -> Tensor:
    """``angles_deg (B, 3)`` (shoulder, elbow, wrist) degrees -> the joint vector ``(B, 6)`` rad."""
    check_tensor(angles_deg, "angles_deg", ndim=2, last=3, dims="(B, 3)")
    check_floating(angles_deg, "angles_deg")
    q = torch.zeros(angles_deg.shape[0], 6, dtype=angles_deg.dtype, device=angles_deg.device)
    q[:, 1] = 90.0 + angles_deg[:, 0]
    q[:, 2] = 180.0 - angles_deg[:, 1]
    q[:, 4] = angles_deg[:, 2]
    q[:, 5] = hand_roll_deg
    return torch.deg2rad(q)


class PlanarJacoArm(nn.Module):
    """The three-joint planar JACO2 with its three skin parts: batched forward kinematics of the
    parts' frames and of every taxel, through :class:`~torchgf.robots.jaco.JacoArm`
    (pytorch-kinematics) on the URDF extended by :func:`skin_parts_urdf`.

    Args:
        upper_arm_taxels, forearm_taxels, hand_taxels: each part's ``(rows, columns)`` grid.
        hand_roll_deg: joint_6 (the hand about its axis): 0 puts the hand band's +y on the
            camera's side at the reference pose (the band's columns at +-15 and +-45 degrees face it).
        dtype, device: of the chain and the buffers.

    Attributes:
        parts: ``{name: slice}`` of each part's taxels in the tactile vector (T = their sum).
        part_specs: the :class:`SkinPart` of each part; ``arm``: the wrapped JacoArm.
        taxel_local_positions, taxel_local_normals: ``(T, 3)`` buffers, each in its part's frame.

    Shape:
        ``part_poses``: ``angles_deg (B, 3)`` -> ``{name: (B, 4, 4)}``; ``taxels``: -> ``(B, T, 3)`` x 2.
    """

    def __init__(self, *, upper_arm_taxels: tuple[int, int] = (8, 12), forearm_taxels: tuple[int, int] = (4, 12),
                 hand_taxels: tuple[int, int] = (2, 12), hand_roll_deg: float = 0.0, dtype: torch.dtype = torch.float64,
                 device=None) -> None:
        super().__init__()
        from torchgf.resources import urdf_path

        for name, grid in (("upper_arm_taxels", upper_arm_taxels), ("forearm_taxels", forearm_taxels), ("hand_taxels", hand_taxels)):
            grid = tuple(grid)
            if len(grid) != 2 or any(isinstance(v, bool) or int(v) != v or v < 1 for v in grid):
                raise ValueError(f"{name} must be (rows, columns), two positive integers, got {grid!r}")
        if not math.isfinite(hand_roll_deg):
            raise ValueError(f"hand_roll_deg must be finite degrees, got {hand_roll_deg!r}")
        self.part_specs = {p.name: p for p in default_parts(tuple(int(v) for v in upper_arm_taxels),
                                                            tuple(int(v) for v in forearm_taxels),
                                                            tuple(int(v) for v in hand_taxels))}
        self.hand_roll_deg = float(hand_roll_deg)
        self.urdf_text = skin_parts_urdf(Path(urdf_path("jaco2_skin.urdf")).read_text(encoding="utf-8"), tuple(self.part_specs.values()))
        self.arm = JacoArm(self.urdf_text, dtype=dtype, device=device)
        self.parts: dict[str, slice] = {}
        positions, normals, start = [], [], 0
        for name, p in self.part_specs.items():
            self.parts[name] = slice(start, start + p.num_taxels)
            start += p.num_taxels
            pos, nor = taxel_grid(p.rows, p.columns, p.radius, p.length)
            positions.append(pos)
            normals.append(nor)
        factory = {"dtype": dtype, "device": device}
        self.register_buffer("taxel_local_positions", torch.cat(positions).to(**factory))
        self.register_buffer("taxel_local_normals", torch.cat(normals).to(**factory))
        # each added part's fixed transform in its parent link's frame (the upper arm's is the URDF's skin link)
        self.register_buffer("part_offsets", torch.stack([_pose(p.xyz, p.rpy) for p in self.part_specs.values()]).to(**factory))
        self.joint_names = PLANAR_JOINTS
        self.joint_ranges_deg = PLANAR_JOINT_RANGES_DEG

    @property
    def num_taxels(self) -> int:
        return self.taxel_local_positions.shape[0]

    def joint_positions(self, angles_deg: Tensor) -> Tensor:
        """``angles_deg (B, 3)`` -> ``(B, 6)`` rad in the arm's dtype and device."""
        check_finite(angles_deg, "angles_deg")
        return planar_joint_positions(angles_deg.to(self.taxel_local_positions), self.hand_roll_deg)

    def frames(self, angles_deg: Tensor) -> dict[str, Tensor]:
        """Every link's frame and every part's, from one forward-kinematics pass:
        ``angles_deg (B, 3)`` -> ``{link or part name: (B, 4, 4)}``, base frame."""
        links = self.arm.forward_kinematics(self.joint_positions(angles_deg))
        parts = {name: links[p.parent] @ self.part_offsets[k] for k, (name, p) in enumerate(self.part_specs.items())}
        return {**links, **parts}

    def part_poses(self, angles_deg: Tensor) -> dict[str, Tensor]:
        """Every part's frame in the base frame: ``angles_deg (B, 3)`` -> ``{name: (B, 4, 4)}``."""
        frames = self.frames(angles_deg)
        return {name: frames[name] for name in self.parts}

    def taxels_at(self, part_poses: dict[str, Tensor]) -> tuple[Tensor, Tensor]:
        """Every taxel's centre ``(B, T, 3)`` m and outward unit normal ``(B, T, 3)`` for the
        parts' frames ``{name: (B, 4, 4)}`` (e.g. from :meth:`frames`)."""
        positions, normals = [], []
        for name, sl in self.parts.items():
            rotation, translation = part_poses[name][:, :3, :3], part_poses[name][:, :3, 3]
            positions.append(self.taxel_local_positions[sl] @ rotation.transpose(1, 2) + translation[:, None, :])
            normals.append(self.taxel_local_normals[sl] @ rotation.transpose(1, 2))
        return torch.cat(positions, 1), torch.cat(normals, 1)

    def taxels(self, angles_deg: Tensor) -> tuple[Tensor, Tensor]:
        """Every taxel's centre ``(B, T, 3)`` m and outward unit normal ``(B, T, 3)``, base frame."""
        return self.taxels_at(self.part_poses(angles_deg))

    def forward(self, angles_deg: Tensor) -> Tensor:
        return self.taxels(angles_deg)[0]

    def extra_repr(self) -> str:
        grids = ", ".join(f"{n}={p.rows}x{p.columns}" for n, p in self.part_specs.items())
        return f"joints={list(PLANAR_JOINTS)}, {grids}, hand_roll_deg={self.hand_roll_deg:g}"


def wrist_out_of_plane_mm(arm: PlanarJacoArm, wrist_deg: Tensor, shoulder_deg: float = 60.0, elbow_deg: float = 60.0) -> tuple[Tensor, Tensor]:
    """How far bending the wrist takes the hand out of the arm's plane: ``wrist_deg (N,)`` ->
    ``(hand centre (N,), fingertips (N,))`` mm along joint_2's axis, relative to the wrist at 0."""
    wrist = wrist_deg.to(arm.taxel_local_positions).reshape(-1)
    angles = torch.stack([torch.full_like(wrist, shoulder_deg), torch.full_like(wrist, elbow_deg), wrist], 1)
    zero = torch.tensor([[shoulder_deg, elbow_deg, 0.0]]).to(wrist)
    links = arm.arm.forward_kinematics(arm.joint_positions(torch.cat([zero, angles])))
    axis = links["link_2"][0, :3, 2]  # joint_2's axis
    out = []
    for point in (arm.part_poses(torch.cat([zero, angles]))["hand"][:, :3, 3], links["end_effector"][:, :3, 3]):
        offset = (point - point[:1]) @ axis
        out.append(offset[1:].abs() * 1000.0)
    return out[0], out[1]
