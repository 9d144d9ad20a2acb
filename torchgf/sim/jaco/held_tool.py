"""The stick that the hand of :class:`~torchgf.sim.jaco.multi_joint_world.MultiJointWorld` can hold
(the paper's proposal for tool use, section 4, after Iriki et al. 1996): a cylinder from the grip
along the hand's axis, drawn in the camera image; a target touching it drives the hand's skin at
the grip. :class:`HeldTool` is an object the world holds: its own PyBullet body, length and
radius; the world passes it the grip's pose wherever the hand is."""

from __future__ import annotations

import math

import torch
from torch import Tensor

from torchgf.sim.bullet_world import WorldPart
from torchgf.vision.color import colour_band

__all__ = ["HeldTool"]


def _quaternion(rotation: Tensor) -> tuple[float, float, float, float]:
    """A rotation matrix ``(3, 3)`` -> its unit quaternion ``(x, y, z, w)`` (PyBullet's order),
    from the largest of the four diagonal combinations (numerically stable)."""
    r = rotation.tolist()
    trace = r[0][0] + r[1][1] + r[2][2]
    if trace > 0:
        s = 2.0 * math.sqrt(1.0 + trace)
        return ((r[2][1] - r[1][2]) / s, (r[0][2] - r[2][0]) / s, (r[1][0] - r[0][1]) / s, 0.25 * s)
    i = max(range(3), key=lambda k: r[k][k])
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * math.sqrt(max(1e-12, 1.0 + r[i][i] - r[j][j] - r[k][k]))
    q = [0.0, 0.0, 0.0]
    q[i], q[j], q[k] = 0.25 * s, (r[j][i] + r[i][j]) / s, (r[k][i] + r[i][k]) / s
    return (q[0], q[1], q[2], (r[k][j] - r[j][k]) / s)


class HeldTool(WorldPart):
    """A stick held at the grip: a PyBullet cylinder of :attr:`radius` m and :attr:`colour`,
    :attr:`length` m long once :meth:`attach` has put it in the hand (None before).

    Args:
        client: the world's PyBullet client.
        radius: the stick's radius, m.
        colour: its colour, a name of :data:`torchgf.vision.color.NAMED_COLOURS`.

    The grip pose every method takes is ``(4, 4)`` float64, world frame: the stick starts at its
    origin and runs along its z.
    """

    def __init__(self, client, *, radius: float, colour: str) -> None:
        super().__init__(client)
        self.radius, self.colour = float(radius), str(colour)
        self.body_id: int | None = None
        self.length: float | None = None

    def world_closed(self) -> None:
        """The world disconnected its client (the stick went with it)."""
        super().world_closed()
        self.body_id, self.length = None, None

    def attach(self, length_m: float, grip_pose: Tensor) -> None:
        """Put a stick of ``length_m`` m in (0, 1] into the hand at ``grip_pose`` (replacing any)."""
        if isinstance(length_m, bool) or not isinstance(length_m, (int, float)) or not 0 < length_m <= 1.0:
            raise ValueError(f"length_m must be a number in (0, 1] m, got {length_m!r}")
        self.detach()
        import pybullet

        pb, band = self.client, colour_band(self.colour)
        length, radius = float(length_m), self.radius
        self.body_id = pb.createMultiBody(0, pb.createCollisionShape(pybullet.GEOM_CYLINDER, height=length, radius=radius),
                                          pb.createVisualShape(pybullet.GEOM_CYLINDER, length=length, radius=radius,
                                                               rgbaColor=(*band.rgb, 1.0), specularColor=(0, 0, 0)))
        self.length = length
        self.place(grip_pose)

    def detach(self) -> bool:
        """Remove the stick; whether there was one."""
        if self.body_id is None:
            return False
        self.client.removeBody(self.body_id)
        self.body_id, self.length = None, None
        return True

    def place(self, grip_pose: Tensor) -> None:
        """The stick's body at ``grip_pose``: its cylinder's z along the grip's z."""
        grip, axis = grip_pose[:3, 3], grip_pose[:3, 2]
        centre = grip + 0.5 * self.length * axis
        self.client.resetBasePositionAndOrientation(self.body_id, centre.tolist(), _quaternion(grip_pose[:3, :3]))

    def axis(self, grip_pose: Tensor) -> tuple[Tensor, Tensor]:
        """The stick's grip and tip ``(3,)`` m each, world frame (RuntimeError without a stick)."""
        if self.body_id is None:
            raise RuntimeError("no tool is attached; call attach_tool() first")
        grip, axis = grip_pose[:3, 3], grip_pose[:3, 2]
        return grip.clone(), grip + self.length * axis

    def silhouette(self, mask: Tensor) -> Tensor:
        """``(H, W)`` bool: where the segmentation ``mask`` ``(H, W)`` shows the stick (all False without one)."""
        if self.body_id is None:
            return torch.zeros(mask.shape, dtype=torch.bool)
        return (mask >= 0) & ((mask & ((1 << 24) - 1)) == self.body_id)

    def contact(self, grip_pose: Tensor, along: float, camera_position: Tensor) -> tuple[Tensor, Tensor]:
        """The point of the stick's surface at fraction ``along`` from grip to tip, on the side
        facing ``camera_position`` ``(3,)`` m: ``(point (3,) m, unit outward direction (3,))``."""
        grip, tip = self.axis(grip_pose)
        point = grip + along * (tip - grip)
        axis = (tip - grip) / (tip - grip).norm()
        to_camera = camera_position.to(point.dtype) - point
        front = to_camera - (to_camera @ axis) * axis
        front = front / front.norm()
        return point + self.radius * front, front
