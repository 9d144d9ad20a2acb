"""The stick that the hand of :class:`~torchgf.sim.multi_joint_world.MultiJointWorld` can hold
(the paper's proposal for tool use, section 4, after Iriki et al. 1996): a cylinder from the grip
along the hand's axis, drawn in the camera image; a target touching it drives the hand's skin at
the grip. A mixin: it uses the world's client, camera, skins, grip pose and segmentation."""

from __future__ import annotations

import math

import torch
from torch import Tensor

from torchgf.sim.multi_joint_readings import TouchEvent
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


class HeldTool:
    """The world's tool methods (see :class:`~torchgf.sim.multi_joint_world.MultiJointWorld`);
    ``tool_id`` is None without a stick."""

    tool_id = None
    tool_length = None

    def attach_tool(self, length_m: float = 0.2) -> None:
        """The hand holds a stick of ``length_m`` m: it starts at the grip (the end-effector frame
        between the fingertips) and runs along the hand's axis; it is drawn in the camera image."""
        if isinstance(length_m, bool) or not isinstance(length_m, (int, float)) or not 0 < length_m <= 1.0:
            raise ValueError(f"length_m must be a number in (0, 1] m, got {length_m!r}")
        self.detach_tool()
        import pybullet

        pb, band = self.client, colour_band(self.tool_colour)
        length, radius = float(length_m), self.tool_radius
        self.tool_id = pb.createMultiBody(0, pb.createCollisionShape(pybullet.GEOM_CYLINDER, height=length, radius=radius),
                                          pb.createVisualShape(pybullet.GEOM_CYLINDER, length=length, radius=radius,
                                                               rgbaColor=(*band.rgb, 1.0), specularColor=(0, 0, 0)))
        self.tool_length = float(length_m)
        self.place_tool()
        self.scene_changed()

    def detach_tool(self) -> None:
        """Remove the stick (nothing happens without one)."""
        if self.tool_id is not None:
            self.client.removeBody(self.tool_id)
            self.tool_id, self.tool_length = None, None
            self.scene_changed()

    def place_tool(self) -> None:
        """The stick's body at the grip frame now: its cylinder's z along the grip's z."""
        grip, axis = self.grip_pose[:3, 3], self.grip_pose[:3, 2]
        centre = grip + 0.5 * self.tool_length * axis
        self.client.resetBasePositionAndOrientation(self.tool_id, centre.tolist(), _quaternion(self.grip_pose[:3, :3]))

    def tool_axis(self) -> tuple[Tensor, Tensor]:
        """The stick's grip and tip ``(3,)`` m each, world frame (RuntimeError without a tool)."""
        if self.tool_id is None:
            raise RuntimeError("no tool is attached; call attach_tool() first")
        grip, axis = self.grip_pose[:3, 3], self.grip_pose[:3, 2]
        return grip.clone(), grip + self.tool_length * axis

    def tool_axis_px(self) -> tuple[Tensor, Tensor]:
        """Where the camera sees the stick's grip and tip: ``(grip_px (2,), tip_px (2,))``."""
        grip, tip = self.tool_axis()
        return self.camera.project(grip), self.camera.project(tip)

    def tool_silhouette(self) -> Tensor:
        """``(H, W)`` bool: where the camera sees the stick (all False without one)."""
        mask = self.segmentation()
        if self.tool_id is None:
            return torch.zeros(self.height, self.width, dtype=torch.bool)
        return (mask >= 0) & ((mask & ((1 << 24) - 1)) == self.tool_id)

    @property
    def grip_taxel(self) -> int:
        """The hand band's taxel at the grip (its row nearest the fingers, its column nearest the
        front), the tactile position the stick is connected to: an index into the tactile vector."""
        sl, skin = self.parts["hand"], self.skins["hand"]
        rows = torch.arange(skin.num_taxels) // skin.columns
        score = (rows == skin.rows - 1).double() * 10 - skin.taxel_phi.double().abs()
        return sl.start + int(score.argmax())

    def tool_touch_event(self, generator: torch.Generator) -> TouchEvent:
        """The target touches the stick at a random point along it, on the camera's side: the
        touch drives the grip taxel (with the contact's pressure), vision sees the target where it is."""
        grip, tip = self.tool_axis()
        along = float(torch.rand((), generator=generator, dtype=torch.float64))
        point = grip + along * (tip - grip)
        axis = (tip - grip) / (tip - grip).norm()
        to_camera = torch.tensor(self.camera.position, dtype=point.dtype) - point
        front = to_camera - (to_camera @ axis) * axis
        front = front / front.norm()
        contact = point + self.tool_radius * front
        self.place_target(contact + (self.target_radius - self.config["touch_depth"]) * front)
        found = self.client.getClosestPoints(self.target_id, self.tool_id, self.config["contact_tolerance"])
        hand = self.skins["hand"]
        pressure = max([hand.pressure(c[8]) for c in found], default=0.0)
        k = self.grip_taxel - self.parts["hand"].start
        readings = []
        for name, skin in self.skins.items():  # in the order of the tactile vector
            contacts = [(float(skin.taxel_s[k]), float(skin.taxel_phi[k]), pressure)] if name == "hand" else []
            readings.append(skin.read_contacts(contacts).float())
        return self.sensed_event(torch.cat(readings), "tool", self.grip_taxel, contact)
