"""The world of Pugach et al. 2019 (2.1) in PyBullet: the JACO arm with its skin before a fixed camera.

:class:`JacoSkinWorld` holds the ground, the arm (``urdf/jaco2_skin.urdf``) moved by the one-joint
protocol (0..100 degrees), a coloured spherical target that protocols place and move, and three
sensors on simulated time: the camera (160 x 120 at 30 Hz), the skin (taxel activations at 40 Hz)
and proprioception (joint readings, optional noise), and the ground truth every metric is measured
against (:class:`~torchgf.sim.jaco.ground_truth.JacoGroundTruth`, held as :attr:`JacoSkinWorld.ground_truth`).

The world is kinematic: the arm's joints and the target are set, not simulated (nothing falls);
contacts come from PyBullet's collision detection between the target and the skin's link.
Frames and units: world = the arm's base frame (z up, the arm on the floor at z = 0), metres,
degrees for the protocol angle, radians for joint vectors, pixels (x = column, y = row) in images.
"""

from __future__ import annotations

import math
import tempfile
from types import SimpleNamespace
from typing import Sequence

import torch
from torch import Tensor

from torchgf._checks import check_bool, check_pair
from torchgf.robots.jaco import SKIN_LINK, JacoArm, OneJointProtocol
from torchgf.robots.sleeve import TAXEL_COLUMNS, TAXEL_ROWS, Sleeve
from torchgf.sim.bullet_world import BulletWorld
from torchgf.sim.camera import PinholeCamera
from torchgf.sim.jaco.ground_truth import JacoGroundTruth
from torchgf.sim.jaco.readings import Observation, SkinDistance, Touch
from torchgf.sim.jaco.renderer import render_rgb
from torchgf.sim.jaco.settings import check_display, check_world_settings, vector3
from torchgf.vision.color import colour_band

__all__ = ["JacoSkinWorld", "Observation", "SkinDistance", "Touch"]


_GROUND_RGBA = (0.55, 0.55, 0.53, 1.0)


class JacoSkinWorld(BulletWorld):
    """The JACO arm with its skin, a coloured target and a fixed camera, in PyBullet.

    Use it as a context manager or call :meth:`close`. Every setting is a keyword argument
    with its one default; they are checked (finite, in range) here, where they enter.

    Args:
        gui: open PyBullet's GUI instead of DIRECT (headless) mode (refused without a display).
        seed: seeds the skin's and the proprioception's noise.
        urdf: the arm's URDF (path or text); None: the shipped ``urdf/jaco2_skin.urdf``.
        skin: ``"taxels"`` (:class:`~torchgf.sim.jaco.skin.Skin`) or ``"eit"`` (the paper's EIT sheet,
            :class:`~torchgf.sim.jaco.eit_skin.EITSkin`, read as a tactile grid of the same rows x columns).
        taxel_rows, taxel_columns: the skin's taxel grid along and around the upper arm (the
            sleeve's, :data:`torchgf.robots.sleeve.TAXEL_ROWS` x ``TAXEL_COLUMNS``: 8 x 12).
        skin_spread_taxels: the pressure's spread over neighbouring taxels, in taxel pitches.
        skin_noise_std: the skin's sensor noise (std of additive Gaussian noise, activation units).
        skin_rate_hz: the skin's read-out rate (the paper: 40 Hz), in (0, 1e4].
        contact_tolerance: m; the target within this distance of the skin touches it.
        full_pressure_depth: m of penetration at which a contact's pressure reaches 1.
        joint_noise_deg: the proprioception's noise (std, degrees) on every joint reading.
        protocol: the one-joint protocol (which joint moves, its zero, the fixed pose of the
            others); a :class:`OneJointProtocol`, a dict of its fields, or None for its defaults.
        initial_angle_deg: the protocol angle at construction.
        target_colour: the target's colour, a name of :data:`torchgf.vision.color.NAMED_COLOURS`.
        target_radius: the spherical target's radius, m (0.015: a small ball, about 2 px in
            radius in the image, so that a touch is seen inside the sleeve's silhouette).
        image_width, image_height: the camera's resolution (the paper: 160 x 120).
        vertical_fov_deg: the camera's vertical field of view, degrees (the axis PyBullet's
            projection takes; the horizontal one follows from the aspect ratio).
        camera_distance: m from the arm's motion plane to the camera, along joint_2's axis.
        camera_look_at: (horizontal offset from the shoulder axis in the motion plane, height) m:
            where the optical axis meets the motion plane (image right = +horizontal).
        camera_rate_hz: the camera's frame rate (the paper: 30 frames/s), in (0, 1e4].

    Sensors: :meth:`observe` reads all of them now; :meth:`step` advances simulated time and
    samples the camera at ``camera_rate_hz`` and the skin at ``skin_rate_hz`` (holding each
    reading until its next tick). Ground truth: :meth:`arm_silhouette`, :meth:`skin_silhouette`,
    :meth:`target_silhouette` (segmentation mask), :meth:`target_pixel`, :meth:`taxel_pixels`,
    :meth:`distance_to_skin`, :attr:`camera` (its ``project`` and ``unproject_to_plane``).
    :attr:`config` holds the settings it was built with (read-only by convention).

    Examples:
        >>> with JacoSkinWorld() as world:
        ...     world.set_arm_angle(30.0)
        ...     touch = world.touch_taxel(55)
        ...     obs = world.observe()
        ...     int(obs.skin.argmax()) == 55
        True
    """

    def __init__(
        self, *, gui: bool = False, seed: int = 0, urdf: str | None = None, skin: str = "taxels", taxel_rows: int = TAXEL_ROWS, taxel_columns: int = TAXEL_COLUMNS,
        skin_spread_taxels: float = 0.5, skin_noise_std: float = 0.0, skin_rate_hz: float = 40.0,
        contact_tolerance: float = 1e-3, full_pressure_depth: float = 1e-3, joint_noise_deg: float = 0.0,
        protocol: OneJointProtocol | dict | None = None, initial_angle_deg: float = 50.0, target_colour: str = "red",
        target_radius: float = 0.015, image_width: int = 160, image_height: int = 120, vertical_fov_deg: float = 40.0,
        camera_distance: float = 1.25, camera_look_at: tuple[float, float] = (-0.04, 0.41), camera_rate_hz: float = 30.0,
    ) -> None:
        config = SimpleNamespace(**{k: v for k, v in locals().items() if k != "self"})
        if protocol is None:
            config.protocol = OneJointProtocol()
        elif isinstance(protocol, dict) or hasattr(protocol, "keys"):  # from a YAML / Hydra config
            config.protocol = OneJointProtocol(**dict(protocol))
        if not isinstance(config.protocol, OneJointProtocol):
            raise TypeError(f"protocol must be a OneJointProtocol or a dict of its fields, got {type(protocol).__name__}")
        config.gui, config.camera_look_at = check_bool(gui, "gui"), check_pair(camera_look_at, "camera_look_at")
        check_world_settings(config)
        check_display(config.gui)
        import pybullet
        from pybullet_utils import bullet_client

        self.config = config
        self.target_radius, self.target_colour = float(target_radius), str(target_colour)
        self._pb = pybullet
        self._client = None
        self._temporary_urdf = None

        self.arm = JacoArm(config.urdf, taxel_rows=config.taxel_rows, taxel_columns=config.taxel_columns, protocol=config.protocol, dtype=torch.float64)
        self.skin = make_skin(config, self.arm.skin_radius, self.arm.skin_length)
        self.target_band = colour_band(config.target_colour)
        self._joint_generator = torch.Generator().manual_seed(int(config.seed) + 1)

        mode = pybullet.GUI if config.gui else pybullet.DIRECT
        self._client = bullet_client.BulletClient(connection_mode=mode)
        pb = self._client
        if config.gui:
            pb.configureDebugVisualizer(pybullet.COV_ENABLE_GUI, 0)

        ground_shape = pb.createCollisionShape(pybullet.GEOM_PLANE)
        ground_visual = pb.createVisualShape(pybullet.GEOM_BOX, halfExtents=(4.0, 4.0, 0.001), rgbaColor=_GROUND_RGBA, specularColor=(0, 0, 0))
        self.ground_id = pb.createMultiBody(0, ground_shape, ground_visual, basePosition=(0.0, 0.0, 0.0))
        pb.resetBasePositionAndOrientation(self.ground_id, (0.0, 0.0, 0.0), (0, 0, 0, 1))

        urdf_file = self.arm.urdf_source
        if urdf_file == "<URDF text>":
            handle = tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False)
            handle.write(self.arm.urdf_text)
            handle.close()
            urdf_file = self._temporary_urdf = handle.name
        self.arm_id = pb.loadURDF(urdf_file, useFixedBase=True, flags=pybullet.URDF_USE_INERTIA_FROM_FILE | pybullet.URDF_USE_IMPLICIT_CYLINDER)
        self._joint_index: dict[str, int] = {}
        self._link_index: dict[str, int] = {}
        for index in range(pb.getNumJoints(self.arm_id)):
            info = pb.getJointInfo(self.arm_id, index)
            self._joint_index[info[1].decode()] = index
            self._link_index[info[12].decode()] = index
        self.skin_link = self._link_index[SKIN_LINK]
        self._arm_joints = [self._joint_index[name] for name in self.arm.joint_names]
        for link in range(-1, pb.getNumJoints(self.arm_id)):
            pb.changeVisualShape(self.arm_id, link, specularColor=(0, 0, 0))

        radius = config.target_radius
        target_shape = pb.createCollisionShape(pybullet.GEOM_SPHERE, radius=radius)
        target_visual = pb.createVisualShape(pybullet.GEOM_SPHERE, radius=radius, rgbaColor=(*self.target_band.rgb, 1.0), specularColor=(0, 0, 0))
        self.target_id = pb.createMultiBody(0, target_shape, target_visual, basePosition=(0.0, 0.0, -10.0))

        # the motion plane: through the upper arm's axis, normal along joint_2's axis toward the camera
        q0 = self.arm.protocol_joint_positions(0.0)
        skin_pose = self.arm.skin_pose(q0)[0]
        self.plane_normal = skin_pose[:3, 1].clone()  # the skin's +y: joint_2's axis, the front
        self.plane_point = self.arm.link_pose(q0, "link_2")[0, :3, 3].clone()  # the shoulder
        up = torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64)
        horizontal = torch.linalg.cross(-self.plane_normal, up)
        if float(horizontal.norm()) < 1e-6:
            raise ValueError("the protocol's moving joint axis is vertical: the camera cannot look along it with z up")
        self.plane_horizontal = horizontal / horizontal.norm()
        u, height = config.camera_look_at
        look_at = self.plane_point + u * self.plane_horizontal
        look_at[2] = height
        position = look_at + config.camera_distance * self.plane_normal
        self.camera = PinholeCamera(
            config.image_width, config.image_height, config.vertical_fov_deg, position.tolist(), look_at.tolist(), (0.0, 0.0, 1.0),
            dtype=torch.float64,
        )
        self._view = self.camera.view_matrix()
        self._projection = self.camera.projection_matrix()
        self._parking = (position + 2.0 * self.plane_normal).tolist()  # behind the camera: out of view, out of reach
        if config.gui:
            pb.resetDebugVisualizerCamera(config.camera_distance, 0.0, 0.0, look_at.tolist())

        self.time = 0.0
        self._frame_tick = 0
        self._skin_tick = 0
        self._held: dict[str, object] = {}
        self.ground_truth = JacoGroundTruth(
            pb, pybullet, self.camera, self.arm, self.skin, arm_id=self.arm_id, target_id=self.target_id,
            skin_link=self.skin_link, link_index=self._link_index, plane_point=self.plane_point, plane_normal=self.plane_normal,
        )
        self._world_parts = (self.ground_truth,)
        self._q = torch.zeros(6, dtype=torch.float64)
        self.arm_angle_deg = float("nan")
        self.target_position = torch.tensor(self._parking, dtype=torch.float64)
        self.hide_target()
        self.set_arm_angle(config.initial_angle_deg)

    def reseed(self, seed: int) -> None:
        """Restart the skin's and the proprioception's noise from ``seed`` (as at construction)."""
        self.skin.generator.manual_seed(int(seed))
        self._joint_generator.manual_seed(int(seed) + 1)

    @property
    def num_taxels(self) -> int:
        return self.skin.num_taxels

    @property
    def image_size(self) -> tuple[int, int]:
        """(height, width) of the camera's frames, pixels."""
        return self.camera.height, self.camera.width

    # -- the arm ------------------------------------------------------------------------------
    def set_arm_angle(self, angle_deg: float) -> None:
        """Move the arm to the one-joint protocol's ``angle_deg`` in ``[0, sweep]`` degrees
        (ValueError otherwise); the other joints take the protocol's fixed pose."""
        if isinstance(angle_deg, Tensor):
            if angle_deg.numel() != 1:
                raise ValueError(f"angle_deg must be one number (degrees), got shape {tuple(angle_deg.shape)}")
            angle_deg = float(angle_deg)
        q = self.arm.protocol_joint_positions(float(angle_deg))[0]
        pb = self.client
        for index, value in zip(self._arm_joints, q.tolist()):
            pb.resetJointState(self.arm_id, index, value)
        self._q = q
        self.arm_angle_deg = float(angle_deg)
        state = pb.getLinkState(self.arm_id, self.skin_link, computeForwardKinematics=True)
        self._skin_frame = (state[4], pb.getMatrixFromQuaternion(state[5]))  # PyBullet's, for the contacts
        self.ground_truth.arm_moved(q)

    # -- the target ---------------------------------------------------------------------------
    def place_target(self, xyz: Sequence[float] | Tensor) -> None:
        """Put the target's centre at ``xyz`` (3,) metres, world frame (no collision check)."""
        position = vector3(xyz, "xyz")
        self.client.resetBasePositionAndOrientation(self.target_id, position.tolist(), (0.0, 0.0, 0.0, 1.0))
        self.target_position = position
        self.target_visible = True
        self.ground_truth.target_moved(position)

    def hide_target(self) -> None:
        """Move the target out of the camera's view and out of reach of the arm."""
        self.client.resetBasePositionAndOrientation(self.target_id, self._parking, (0.0, 0.0, 0.0, 1.0))
        self.target_position = torch.tensor(self._parking, dtype=torch.float64)
        self.target_visible = False
        self.ground_truth.target_moved(self.target_position)

    def touch_taxel(self, index: int, depth: float = 2e-3) -> Touch:
        """Place the target so that it presses taxel ``index`` by ``depth`` metres, along the
        taxel's normal: the contact is the taxel's centre, and the taxel is on the camera's side
        of the sleeve (``visible_taxels``), so the camera sees the target there.

        Returns:
            :class:`Touch` ``(taxel, target_position, contact_point, contact_pixel, target_pixel)``.
        """
        if isinstance(index, bool) or int(index) != index:
            raise TypeError(f"index must be an integer taxel index, got {index!r}")
        index = int(index)
        if not 0 <= index < self.num_taxels:
            raise ValueError(f"index must be a taxel index in [0, {self.num_taxels - 1}], got {index}")
        visible = self.visible_taxels()
        if not bool(visible[index]):
            raise ValueError(
                f"taxel {index} is on the back of the sleeve, hidden from the camera; the visible taxels are "
                f"{torch.nonzero(visible).flatten().tolist()}"
            )
        if not 0 <= depth < self.target_radius:
            raise ValueError(f"depth must be in [0, target_radius={self.target_radius}) m, got {depth}")
        positions, normals = self.arm.taxels(self._q[None])
        contact, normal = positions[0, index], normals[0, index]
        centre = contact + (self.target_radius - depth) * normal
        self.place_target(centre)
        return Touch(index, centre, contact, self.camera.project(contact), self.camera.project(centre))

    # -- sensors ------------------------------------------------------------------------------
    def render(self) -> Tensor:
        """A camera frame now: ``(H, W, 3)`` uint8 (no segmentation mask computed); a view of the
        renderer's fresh RGBA buffer (strides ``(4 W, 4, 1)``; ``.contiguous()`` copies it)."""
        return render_rgb(self.client, self._pb, self.camera.width, self.camera.height, self._view, self._projection)

    def _contacts(self) -> list[tuple[float, float, float, float]]:
        """The target's contacts with the skin now, as ``(x, y, z, signed distance)`` in the skin
        frame (m), from PyBullet's collision detection (plain floats: this runs every skin tick)."""
        pb = self.client
        found = pb.getClosestPoints(self.target_id, self.arm_id, self.skin.tolerance, -1, self.skin_link)
        if not found:
            return []
        (ox, oy, oz), r = self._skin_frame  # the skin link's origin and rotation (row-major 3 x 3)
        contacts = []
        for contact in found:
            dx, dy, dz = contact[6][0] - ox, contact[6][1] - oy, contact[6][2] - oz
            contacts.append((
                r[0] * dx + r[3] * dy + r[6] * dz,  # R^T d
                r[1] * dx + r[4] * dy + r[7] * dz,
                r[2] * dx + r[5] * dy + r[8] * dz,
                contact[8],
            ))
        return contacts

    def skin_contacts(self) -> tuple[Tensor, Tensor]:
        """The target's contacts with the skin now: ``(points (N, 3) m in the skin frame,
        signed distances (N,) m)``; N = 0 without contact."""
        contacts = torch.tensor(self._contacts(), dtype=torch.float64).reshape(-1, 4)
        return contacts[:, :3], contacts[:, 3]

    def read_skin(self) -> Tensor:
        """A skin reading now: ``(T,)`` float32 activations in [0, 1] (with the sensor noise)."""
        skin = self.skin
        contacts = [(c[2], math.atan2(c[0], c[1]), skin.pressure(c[3])) for c in self._contacts()]
        return skin.read_contacts(contacts)

    def read_proprioception(self) -> tuple[float, Tensor]:
        """The joint readings now: ``(protocol angle, degrees; joint vector (6,) radians)``, with
        ``joint_noise_deg`` of Gaussian noise on every joint."""
        q = self._q.clone()
        if self.config.joint_noise_deg > 0:
            q = q + torch.randn(6, generator=self._joint_generator, dtype=torch.float64) * math.radians(self.config.joint_noise_deg)
        protocol = self.config.protocol
        angle = math.degrees(float(q[protocol.joint_index])) - protocol.zero_deg
        return angle, q

    def observe(self) -> Observation:
        """Read every sensor now (a fresh frame, skin reading and joint reading)."""
        rgb = self.render()
        skin = self.read_skin()
        angle, q = self.read_proprioception()
        return Observation(rgb, skin, angle, q, self.time, self.time, self.time)

    def step(self, dt: float) -> Observation:
        """Advance simulated time by ``dt`` seconds, sampling the camera and the skin at their rates.

        The camera's ticks are at ``k / camera_rate_hz``, the skin's at ``k / skin_rate_hz``
        (k = 0, 1, ...). A sensor whose tick falls in the step is read once (the world does not
        change within a step), and its reading is held until its next tick; proprioception is read
        at every step.

        Returns:
            :class:`Observation` with the held frame and skin reading, their times, and
            ``new_frame``/``new_skin`` telling whether they were taken during this step.
        """
        if isinstance(dt, bool) or not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
            raise ValueError(f"dt must be a positive, finite number of seconds, got {dt!r}")
        self.time += float(dt)
        eps = 1e-9
        frame_period, skin_period = 1.0 / self.config.camera_rate_hz, 1.0 / self.config.skin_rate_hz
        # the next tick after the step, by arithmetic (a loop over the ticks of a long step would
        # spin for dt * rate iterations): the smallest k with k * period > time + eps
        frame_tick = max(self._frame_tick, math.floor((self.time + eps) / frame_period) + 1)
        skin_tick = max(self._skin_tick, math.floor((self.time + eps) / skin_period) + 1)
        new_frame, new_skin = frame_tick > self._frame_tick, skin_tick > self._skin_tick
        self._frame_tick, self._skin_tick = frame_tick, skin_tick
        if new_frame:
            self._held["rgb"] = self.render()
            self._held["frame_time"] = (self._frame_tick - 1) * frame_period
        if new_skin:
            self._held["skin"] = self.read_skin()
            self._held["skin_time"] = (self._skin_tick - 1) * skin_period
        angle, q = self.read_proprioception()
        return Observation(
            self._held["rgb"], self._held["skin"], angle, q, self.time,
            self._held["frame_time"], self._held["skin_time"], new_frame, new_skin,
        )

    # -- ground truth (:attr:`ground_truth`, a :class:`JacoGroundTruth`) -------------------------
    @property
    def motion_plane(self) -> tuple[Tensor, Tensor]:
        """The plane the protocol moves the arm in: ``(point (3,), unit normal (3,))``."""
        return self.ground_truth.motion_plane

    @property
    def joint_positions(self) -> Tensor:
        """The arm's true joint vector ``(6,)``, radians (float64)."""
        return self.ground_truth.joint_positions

    def pixel_to_plane(self, pixels: Tensor, offset: float = 0.0) -> Tensor:
        """The world points seen at ``pixels`` ``(..., 2)`` px on the motion plane, or on the
        parallel plane ``offset`` metres toward the camera: ``(..., 3)`` m."""
        return self.ground_truth.pixel_to_plane(pixels, offset)

    def distance_to_skin(self, xyz: Sequence[float] | Tensor) -> SkinDistance:
        """The distance from points ``(..., 3)`` m to the skin sleeve's surface, and the nearest
        point of it (:meth:`JacoGroundTruth.distance_to_skin`)."""
        return self.ground_truth.distance_to_skin(xyz)

    def segmentation(self) -> tuple[Tensor, Tensor]:
        """The renderer's segmentation now: ``(body id (H, W), link index (H, W))`` int64."""
        return self.ground_truth.segmentation()

    def arm_silhouette(self) -> Tensor:
        """``(H, W)`` bool: the pixels where the camera sees the arm (skin included)."""
        return self.ground_truth.arm_silhouette()

    def skin_silhouette(self) -> Tensor:
        """``(H, W)`` bool: the pixels where the camera sees the skin sleeve."""
        return self.ground_truth.skin_silhouette()

    def target_silhouette(self) -> Tensor:
        """``(H, W)`` bool: the pixels where the camera sees the target (its visible part)."""
        return self.ground_truth.target_silhouette()

    def link_pose(self, link: str) -> Tensor:
        """A link's pose now as PyBullet has it (``(4, 4)`` float64, world frame)."""
        return self.ground_truth.link_pose(link)

    def taxel_positions(self) -> Tensor:
        """Every taxel's centre now, ``(T, 3)`` m (world frame)."""
        return self.ground_truth.taxel_positions()

    def taxel_normals(self) -> Tensor:
        """Every taxel's outward normal now, ``(T, 3)``."""
        return self.ground_truth.taxel_normals()

    def taxel_pixels(self) -> Tensor:
        """Where the camera sees every taxel's centre now, ``(T, 2)`` (x, y) px."""
        return self.ground_truth.taxel_pixels()

    def visible_taxels(self) -> Tensor:
        """``(T,)`` bool: the taxels on the camera's side of the sleeve (touchable in view)."""
        return self.ground_truth.visible_taxels()

    def target_pixel(self) -> Tensor:
        """Where the camera sees the target's centre, ``(2,)`` (x, y) px."""
        return self.ground_truth.target_pixel()

    def __repr__(self) -> str:
        state = "closed" if self._client is None else f"angle={self.arm_angle_deg:g} deg, t={self.time:.3f} s"
        return f"JacoSkinWorld({state}, taxels={self.skin.rows}x{self.skin.columns}, camera={self.camera.width}x{self.camera.height})"


def make_skin(s: SimpleNamespace, radius: float, length: float):
    """The world's skin for its settings ``s`` on a sleeve of ``radius`` and ``length`` m: the taxel
    skin, or the EIT sheet (its own noise model and threshold: ``skin_noise_std`` and
    ``skin_spread_taxels`` are the taxel skin's)."""
    sleeve = Sleeve(s.taxel_rows, s.taxel_columns, radius, length)
    common = dict(tolerance=s.contact_tolerance, full_depth=s.full_pressure_depth, rate_hz=s.skin_rate_hz, seed=s.seed)
    if s.skin == "eit":
        from torchgf.sim.jaco.eit_skin import EITSkin

        return EITSkin(sleeve, **common)
    from torchgf.sim.jaco.skin import Skin

    return Skin(sleeve, spread_taxels=s.skin_spread_taxels, noise_std=s.skin_noise_std, **common)
