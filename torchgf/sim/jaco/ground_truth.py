"""The ground truth of :class:`torchgf.sim.jaco.world.JacoSkinWorld`, which every metric is
measured against: the motion plane, the distance from a point to the skin sleeve, where the arm's
links, taxels and the target are, and silhouettes from the renderer's segmentation mask.

:class:`JacoGroundTruth` is an object the world holds: it is given the scene's fixed parts (the
PyBullet client, the body ids, the camera, the arm, the skin, the motion plane) at construction,
and told by the world when the arm or the target moves."""

from __future__ import annotations

from typing import Sequence

import torch
from torch import Tensor

from torchgf.robots.jaco import JacoArm
from torchgf.robots.sleeve import sleeve_nearest_points
from torchgf.sim.bullet_world import WorldPart
from torchgf.sim.camera import PinholeCamera
from torchgf.sim.jaco.readings import SkinDistance
from torchgf.sim.jaco.renderer import render_segmentation

__all__ = ["JacoGroundTruth"]


class JacoGroundTruth(WorldPart):
    """What the simulator knows of the one-joint JACO scene, in the world frame.

    Args:
        client, pybullet: the world's PyBullet client and the ``pybullet`` module (its constants).
        camera: the world's :class:`~torchgf.sim.camera.PinholeCamera`.
        arm: the world's :class:`~torchgf.robots.jaco.JacoArm`; skin: its skin (``radius``,
            ``length``, ``visible_from_front()``).
        arm_id, target_id: PyBullet body ids; skin_link: the skin's link index; link_index:
            ``{link name: index}``.
        plane_point, plane_normal: ``(3,)`` m and unit, the motion plane.

    The state it tracks: :attr:`joint_positions` (``(6,)`` rad, set by :meth:`arm_moved`),
    :attr:`target_position` (``(3,)`` m, :meth:`target_moved`); the segmentation mask is cached
    until either changes.
    """

    def __init__(self, client, pybullet, camera: PinholeCamera, arm: JacoArm, skin, *, arm_id: int, target_id: int,
                 skin_link: int, link_index: dict[str, int], plane_point: Tensor, plane_normal: Tensor) -> None:
        super().__init__(client)
        self._pb, self.camera, self.arm, self.skin = pybullet, camera, arm, skin
        self.arm_id, self.target_id, self.skin_link, self._link_index = arm_id, target_id, skin_link, dict(link_index)
        self.plane_point, self.plane_normal = plane_point, plane_normal
        self._view, self._projection = camera.view_matrix(), camera.projection_matrix()
        self._q = torch.zeros(6, dtype=torch.float64)
        self.target_position = torch.zeros(3, dtype=torch.float64)
        self._version = 0
        self._segmentation_cache: tuple[int, Tensor] | None = None

    def arm_moved(self, q: Tensor) -> None:
        """The arm now stands at joint vector ``q (6,)`` rad."""
        self._q = q
        self._version += 1

    def target_moved(self, position: Tensor) -> None:
        """The target's centre is now at ``position (3,)`` m."""
        self.target_position = position
        self._version += 1

    # -- the motion plane ---------------------------------------------------------------------
    @property
    def motion_plane(self) -> tuple[Tensor, Tensor]:
        """The plane the protocol moves the arm in: ``(point (3,), unit normal (3,))`` (through the
        upper arm's axis; the normal is joint_2's axis, pointing to the camera)."""
        return self.plane_point.clone(), self.plane_normal.clone()

    def pixel_to_plane(self, pixels: Tensor, offset: float = 0.0) -> Tensor:
        """The world points seen at ``pixels`` ``(..., 2)`` px on the motion plane, or on the
        parallel plane ``offset`` metres toward the camera: ``(..., 3)`` m."""
        if not isinstance(pixels, Tensor):
            pixels = torch.as_tensor(pixels, dtype=torch.float64)
        point = self.plane_point + float(offset) * self.plane_normal
        return self.camera.unproject_to_plane(pixels.to(torch.float64), point, self.plane_normal)

    # -- geometry -----------------------------------------------------------------------------
    def distance_to_skin(self, xyz: Sequence[float] | Tensor) -> SkinDistance:
        """The distance from points to the skin sleeve's surface (its lateral cylinder of radius
        ``skin_radius``, ``s`` in ``[-L/2, L/2]``), and the nearest point of it.

        Args:
            xyz: ``(..., 3)`` m, world frame.
        Returns:
            :class:`~torchgf.sim.jaco.readings.SkinDistance` (distance, point, normal, pixel, s, phi).
        """
        points = torch.as_tensor(xyz, dtype=torch.float64)
        if points.shape[-1:] != (3,):
            raise ValueError(f"xyz must have shape (..., 3) in metres, got {tuple(points.shape)}")
        if not bool(torch.isfinite(points).all()):
            raise ValueError("xyz must be finite")
        pose = self.arm.skin_pose(self._q[None])[0]
        rotation, translation = pose[:3, :3], pose[:3, 3]
        distance, nearest_local, normal_local, s, phi = sleeve_nearest_points((points - translation) @ rotation, self.skin.radius, self.skin.length)
        point = nearest_local @ rotation.T + translation
        normal = normal_local @ rotation.T
        return SkinDistance(distance, point, normal, self.camera.project(point), s, phi)

    # -- the renderer's segmentation mask -----------------------------------------------------
    def segmentation(self) -> tuple[Tensor, Tensor]:
        """The renderer's segmentation now: ``(body id (H, W), link index (H, W))`` int64; body
        -1 is the background, link -1 a body's base."""
        if self._segmentation_cache is None or self._segmentation_cache[0] != self._version:
            mask = render_segmentation(self.client, self._pb, self.camera.width, self.camera.height, self._view, self._projection)
            self._segmentation_cache = (self._version, mask)
        mask = self._segmentation_cache[1]
        body = torch.where(mask >= 0, mask & ((1 << 24) - 1), mask)
        link = torch.where(mask >= 0, (mask >> 24) - 1, torch.full_like(mask, -1))
        return body, link

    def arm_silhouette(self) -> Tensor:
        """``(H, W)`` bool: the pixels where the camera sees the arm (skin included)."""
        body, _ = self.segmentation()
        return body == self.arm_id

    def skin_silhouette(self) -> Tensor:
        """``(H, W)`` bool: the pixels where the camera sees the skin sleeve."""
        body, link = self.segmentation()
        return (body == self.arm_id) & (link == self.skin_link)

    def target_silhouette(self) -> Tensor:
        """``(H, W)`` bool: the pixels where the camera sees the target (its visible part)."""
        body, _ = self.segmentation()
        return body == self.target_id

    # -- the arm and the target: where they are ------------------------------------------------
    @property
    def joint_positions(self) -> Tensor:
        """The arm's true joint vector ``(6,)``, radians (float64)."""
        return self._q.clone()

    def link_pose(self, link: str) -> Tensor:
        """A link's pose now as PyBullet has it (``(4, 4)`` float64, world frame)."""
        if link not in self._link_index:
            raise ValueError(f"link must be one of {sorted(self._link_index)}, got {link!r}")
        state = self.client.getLinkState(self.arm_id, self._link_index[link], computeForwardKinematics=True)
        pose = torch.eye(4, dtype=torch.float64)
        pose[:3, :3] = torch.tensor(self.client.getMatrixFromQuaternion(state[5]), dtype=torch.float64).reshape(3, 3)
        pose[:3, 3] = torch.tensor(state[4], dtype=torch.float64)
        return pose

    def taxel_positions(self) -> Tensor:
        """Every taxel's centre now, ``(T, 3)`` m (world frame)."""
        return self.arm.taxel_positions(self._q[None])[0]

    def taxel_normals(self) -> Tensor:
        """Every taxel's outward normal now, ``(T, 3)``."""
        return self.arm.taxel_normals(self._q[None])[0]

    def taxel_pixels(self) -> Tensor:
        """Where the camera sees every taxel's centre now, ``(T, 2)`` (x, y) px."""
        return self.camera.project(self.taxel_positions())

    def visible_taxels(self) -> Tensor:
        """``(T,)`` bool: the taxels on the camera's side of the sleeve (touchable in view)."""
        return self.skin.visible_from_front()

    def target_pixel(self) -> Tensor:
        """Where the camera sees the target's centre, ``(2,)`` (x, y) px."""
        return self.camera.project(self.target_position)
