"""Ground truth of :class:`torchgf.sim.jaco_world.JacoSkinWorld`, which every metric is measured
against: the motion plane, the distance from a point to the skin sleeve, and silhouettes from the
renderer's segmentation mask. A mixin: it uses the world's arm, skin, camera and PyBullet client."""

from __future__ import annotations

from typing import Sequence

import torch
from torch import Tensor

from torchgf.sim.jaco_readings import SkinDistance
from torchgf.robots.sleeve import sleeve_nearest_points

LIGHT = {  # fixed, explicit lighting (the renderer's options are sticky: always pass them all)
    "lightDirection": (-0.4, -1.0, 1.2),
    "lightColor": (1.0, 1.0, 1.0),
    "lightDistance": 3.0,
    "lightAmbientCoeff": 0.6,
    "lightDiffuseCoeff": 0.45,
    "lightSpecularCoeff": 0.0,
    "shadow": 0,
}


class JacoGroundTruth:
    """The world's ground-truth methods (see :class:`~torchgf.sim.jaco_world.JacoSkinWorld`)."""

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

    # -- ground truth: geometry ---------------------------------------------------------------
    def distance_to_skin(self, xyz: Sequence[float] | Tensor) -> SkinDistance:
        """The distance from points to the skin sleeve's surface (its lateral cylinder of radius
        ``skin_radius``, ``s`` in ``[-L/2, L/2]``), and the nearest point of it.

        Args:
            xyz: ``(..., 3)`` m, world frame.
        Returns:
            :class:`SkinDistance` (distance, point, normal, pixel, s, phi).
        """
        points = torch.as_tensor(xyz, dtype=torch.float64)
        if points.shape[-1:] != (3,):
            raise ValueError(f"xyz must have shape (..., 3) in metres, got {tuple(points.shape)}")
        if not bool(torch.isfinite(points).all()):
            raise ValueError("xyz must be finite")
        pose = self._skin_pose()
        rotation, translation = pose[:3, :3], pose[:3, 3]
        distance, nearest_local, normal_local, s, phi = sleeve_nearest_points((points - translation) @ rotation, self.skin.radius, self.skin.length)
        point = nearest_local @ rotation.T + translation
        normal = normal_local @ rotation.T
        return SkinDistance(distance, point, normal, self.camera.project(point), s, phi)

    # -- ground truth: the renderer's segmentation mask -----------------------------------------
    def _segmentation(self) -> Tensor:
        if self._segmentation_cache is not None and self._segmentation_cache[0] == self._version:
            return self._segmentation_cache[1]
        pybullet = self._pb
        _, _, _, _, mask = self.client.getCameraImage(
            self.camera.width, self.camera.height, self._view, self._projection,
            renderer=pybullet.ER_TINY_RENDERER, flags=pybullet.ER_SEGMENTATION_MASK_OBJECT_AND_LINKINDEX, **LIGHT,
        )
        segmentation = torch.as_tensor(mask, dtype=torch.int64).reshape(self.camera.height, self.camera.width)
        self._segmentation_cache = (self._version, segmentation)
        return segmentation

    def segmentation(self) -> tuple[Tensor, Tensor]:
        """The renderer's segmentation now: ``(body id (H, W), link index (H, W))`` int64; body
        -1 is the background, link -1 a body's base."""
        mask = self._segmentation()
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

    def _skin_pose(self) -> Tensor:
        return self.arm.skin_pose(self._q[None])[0]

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

