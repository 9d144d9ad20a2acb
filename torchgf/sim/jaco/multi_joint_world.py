"""The three-joint JACO world: the arm of :mod:`torchgf.robots.jaco_planar` moving its shoulder,
elbow and wrist in the camera's plane, with skin on the upper arm, the forearm and the hand, a
coloured spherical target, a fixed camera that sees the whole arm at every allowed pose, and a
stick the hand can hold (the paper's proposal for tool use, section 4).

Kinematic, like :class:`~torchgf.sim.jaco.world.JacoSkinWorld`: joints and the target are set,
contacts come from PyBullet's collision detection between the target and each skin link (or the
stick). The world returns what its sensors read (the skin, and the camera's pixels around the
target); finding the target in them is the experiments' and models' (vision). Frames and units: world = the arm's base frame (z up), metres, degrees for the planar
angles ``(shoulder, elbow, wrist)``, pixels (x = column, y = row) in images.
"""

from __future__ import annotations

import math
import tempfile

import torch
from torch import Tensor

from torchgf._checks import MAX_TAXELS, check_bool, check_int, check_pair
from torchgf.robots.jaco_planar import PART_NAMES, PlanarJacoArm
from torchgf.robots.sleeve import Sleeve, sleeve_nearest_points
from torchgf.sim.bullet_world import BulletWorld
from torchgf.sim.camera import PinholeCamera
from torchgf.sim.jaco.held_tool import HeldTool
from torchgf.sim.jaco.readings import TouchEvent
from torchgf.sim.jaco.renderer import render_rgb, render_segmentation, window_projection
from torchgf.sim.jaco.settings import check_display, check_multi_joint_settings, vector
from torchgf.sim.jaco.skin import Skin
from torchgf.vision.color import colour_band

__all__ = ["MultiJointWorld", "TouchEvent"]

_GROUND_RGBA = (0.55, 0.55, 0.53, 1.0)


class MultiJointWorld(BulletWorld):
    """The JACO with three planar joints and three skin parts, a target, a camera and a stick.

    Use it as a context manager or call :meth:`close`. Every setting is a keyword argument with
    its one default, checked here, where it enters.

    Args:
        gui: PyBullet's GUI instead of DIRECT mode (refused without a display).
        seed: seeds the skins' noise (part k: ``seed + k``).
        upper_arm_taxels, forearm_taxels, hand_taxels: each part's ``(rows, columns)`` taxel grid
            (the upper arm's is the one-joint world's 8 x 12; the forearm's has the same 40 mm
            rows and 12 columns; the hand band 2 x 12, 8 of them facing the camera: see
            :mod:`torchgf.robots.jaco_planar` for why 12 columns).
        hand_roll_deg: joint_6, fixed (0: the hand band's +-15 and +-45-degree columns face the camera).
        skin_spread_taxels, skin_noise_std, contact_tolerance, full_pressure_depth: every part's
            :class:`~torchgf.sim.jaco.skin.Skin` (spread in taxel pitches, noise std, contact model m).
        touch_max_angle_deg: a touch goes only to taxels whose normal is within this of the
            direction to the camera (50: a ball touching there is seen inside the part's silhouette).
        touch_depth: m by which a touching target presses the skin (or the stick).
        target_colour, target_radius: the target's colour name and radius (m).
        image_width, image_height: the camera's resolution (the paper's 160 x 120).
        vertical_fov_deg: its vertical field of view, degrees (the axis PyBullet's projection takes).
        camera_distance: m from the arm's plane to the camera, along joint_2's axis (1.4: the
            whole arm at every allowed pose is inside the view with a margin, see the tests).
        camera_look_at: (horizontal offset from the shoulder, height) m, where the optical axis
            meets the plane: the middle of the reachable region.
        tool_radius, tool_colour: the stick's radius (m) and colour (a name unlike the target's).

    Attributes:
        joint_names: the three joints; joint_ranges_deg: ``((low, high),) * 3``; parts: ``{name: slice}``.
        n_taxels, height, width, camera, arm: the sizes, :class:`PinholeCamera`, :class:`PlanarJacoArm`.
        skins, angles_deg: ``{name: Skin}``; ``(3,)`` the current pose.
        tool: the :class:`~torchgf.sim.jaco.held_tool.HeldTool`, its stick in the hand after :meth:`attach_tool`.
    """

    def __init__(
        self, *, gui: bool = False, seed: int = 0, upper_arm_taxels: tuple[int, int] = (8, 12),
        forearm_taxels: tuple[int, int] = (4, 12), hand_taxels: tuple[int, int] = (2, 12), hand_roll_deg: float = 0.0,
        skin_spread_taxels: float = 0.5, skin_noise_std: float = 0.0, contact_tolerance: float = 1e-3,
        full_pressure_depth: float = 1e-3, touch_max_angle_deg: float = 50.0, touch_depth: float = 2e-3,
        target_colour: str = "red", target_radius: float = 0.015, image_width: int = 160, image_height: int = 120,
        vertical_fov_deg: float = 40.0, camera_distance: float = 1.4, camera_look_at: tuple[float, float] = (0.105, 0.675),
        tool_radius: float = 0.01, tool_colour: str = "blue",
    ) -> None:
        settings = {k: v for k, v in locals().items() if k != "self"}
        settings["camera_look_at"] = check_pair(camera_look_at, "camera_look_at")
        for name in ("upper_arm_taxels", "forearm_taxels", "hand_taxels"):
            settings[name] = tuple(check_int(v, f"{name}[{i}]", low=1, high=MAX_TAXELS) for i, v in enumerate(check_pair(settings[name], name)))
        upper_arm_taxels, forearm_taxels, hand_taxels = (settings[n] for n in ("upper_arm_taxels", "forearm_taxels", "hand_taxels"))
        check_int(seed, "seed", low=0)
        check_multi_joint_settings(settings)
        check_display(check_bool(gui, "gui"))
        import pybullet
        from pybullet_utils import bullet_client

        self.config = settings
        self._client = None
        self._temporary_urdf = None
        self.arm = PlanarJacoArm(upper_arm_taxels=tuple(upper_arm_taxels), forearm_taxels=tuple(forearm_taxels),
                                 hand_taxels=tuple(hand_taxels), hand_roll_deg=hand_roll_deg)
        self.joint_names = self.arm.joint_names
        self.joint_ranges_deg = self.arm.joint_ranges_deg
        self.parts = dict(self.arm.parts)
        self.n_taxels = self.arm.num_taxels
        self.skins = {name: Skin(Sleeve(p.rows, p.columns, p.radius, p.length), spread_taxels=skin_spread_taxels, noise_std=skin_noise_std,
                                 tolerance=contact_tolerance, full_depth=full_pressure_depth, seed=int(seed) + k)
                      for k, (name, p) in enumerate(self.arm.part_specs.items())}
        self.target_radius, self.target_colour = float(target_radius), str(target_colour)
        self._pb = pybullet
        self._client = pb = bullet_client.BulletClient(connection_mode=pybullet.GUI if gui else pybullet.DIRECT)
        ground = pb.createVisualShape(pybullet.GEOM_BOX, halfExtents=(4.0, 4.0, 0.001), rgbaColor=_GROUND_RGBA, specularColor=(0, 0, 0))
        self.ground_id = pb.createMultiBody(0, pb.createCollisionShape(pybullet.GEOM_PLANE), ground)
        handle = tempfile.NamedTemporaryFile("w", suffix=".urdf", delete=False)
        handle.write(self.arm.urdf_text)
        handle.close()
        self._temporary_urdf = handle.name
        self.arm_id = pb.loadURDF(handle.name, useFixedBase=True, flags=pybullet.URDF_USE_IMPLICIT_CYLINDER)
        joints, links = {}, {}
        for index in range(pb.getNumJoints(self.arm_id)):
            info = pb.getJointInfo(self.arm_id, index)
            joints[info[1].decode()], links[info[12].decode()] = index, index
        self._arm_joints = [joints[name] for name in self.arm.arm.joint_names]
        self.part_links = {name: links[p.link] for name, p in self.arm.part_specs.items()}
        for link in range(-1, pb.getNumJoints(self.arm_id)):
            pb.changeVisualShape(self.arm_id, link, specularColor=(0, 0, 0))
        band = colour_band(target_colour)
        self.target_id = pb.createMultiBody(0, pb.createCollisionShape(pybullet.GEOM_SPHERE, radius=target_radius),
                                            pb.createVisualShape(pybullet.GEOM_SPHERE, radius=target_radius, rgbaColor=(*band.rgb, 1.0),
                                                                 specularColor=(0, 0, 0)))
        self.tool = HeldTool(pb, radius=tool_radius, colour=tool_colour)
        self._world_parts = (self.tool,)

        # the plane of motion: through the shoulder, normal along joint_2's axis toward the camera
        reference = self.arm.part_poses(torch.tensor([[60.0, 60.0, 0.0]], dtype=torch.float64))["upper_arm"][0]
        self.plane_normal = reference[:3, 1].clone()
        self.plane_point = self.arm.arm.link_pose(self.arm.joint_positions(torch.tensor([[60.0, 60.0, 0.0]], dtype=torch.float64)), "link_2")[0, :3, 3]
        up = torch.tensor([0.0, 0.0, 1.0], dtype=torch.float64)
        horizontal = torch.linalg.cross(-self.plane_normal, up)
        self.plane_horizontal = horizontal / horizontal.norm()
        look_at = self.plane_point + camera_look_at[0] * self.plane_horizontal
        look_at[2] = camera_look_at[1]
        position = look_at + camera_distance * self.plane_normal
        self.camera = PinholeCamera(image_width, image_height, vertical_fov_deg, position.tolist(), look_at.tolist(), (0.0, 0.0, 1.0),
                                    dtype=torch.float64)
        self.height, self.width = int(image_height), int(image_width)
        self._view, self._projection = self.camera.view_matrix(), self.camera.projection_matrix()
        self._parking = (position + 2.0 * self.plane_normal).tolist()  # behind the camera: out of view and reach
        self._version, self._segmentation_cache = 0, None
        self.hide_target()
        self.set_pose(torch.tensor([60.0, 60.0, 0.0], dtype=torch.float64))

    @property
    def image_size(self) -> tuple[int, int]:
        return self.height, self.width

    def reseed(self, seed: int) -> None:
        """Restart the skins' noise from ``seed`` (as at construction)."""
        for k, skin in enumerate(self.skins.values()):
            skin.generator.manual_seed(int(seed) + k)

    # -- the arm ------------------------------------------------------------------------------
    def set_pose(self, angles_deg: Tensor) -> None:
        """Move the arm to ``angles_deg (3,)`` (shoulder, elbow, wrist) degrees, each within
        :attr:`joint_ranges_deg` (ValueError naming the joint otherwise)."""
        angles = vector(angles_deg, "angles_deg", 3)
        for k, (low, high) in enumerate(self.joint_ranges_deg):
            if not low <= float(angles[k]) <= high:
                raise ValueError(f"angles_deg[{k}] ({self.joint_names[k]}) must lie in [{low:g}, {high:g}] degrees, got {float(angles[k]):g}")
        q = self.arm.joint_positions(angles[None])
        for index, value in zip(self._arm_joints, q[0].tolist()):
            self.client.resetJointState(self.arm_id, index, value)
        self.angles_deg = angles
        frames = self.arm.frames(angles[None])
        self._poses = {name: frames[name][0] for name in self.parts}
        self._grip = frames["end_effector"][0]
        self._taxels = tuple(t[0] for t in self.arm.taxels_at({name: frames[name] for name in self.parts}))
        if self.tool.body_id is not None:
            self.tool.place(self._grip)
        self._version += 1

    def random_pose(self, generator: torch.Generator) -> Tensor:
        """A pose drawn uniformly within :attr:`joint_ranges_deg`: ``(3,)`` float64 degrees."""
        low = torch.tensor([r[0] for r in self.joint_ranges_deg], dtype=torch.float64)
        high = torch.tensor([r[1] for r in self.joint_ranges_deg], dtype=torch.float64)
        return low + torch.rand(3, generator=generator, dtype=torch.float64) * (high - low)

    def image_px_per_deg(self, n_poses: int = 200, seed: int = 0) -> dict[str, Tensor]:
        """How far each joint moves each part in the image: ``{part: (3,)}`` px per degree, the
        median over ``n_poses`` random poses (their own generator, ``seed``: the run's draws are
        untouched) and the part's taxels of the image speed of a taxel under that joint alone
        (central differences of +-0.5 degrees; 0 for a joint before which the part lies)."""
        generator = torch.Generator().manual_seed(int(seed))
        poses = torch.stack([self.random_pose(generator) for _ in range(int(n_poses))])
        speeds = []
        for j in range(3):
            step = torch.zeros(3, dtype=torch.float64)
            step[j] = 0.5
            ahead, behind = (self.camera.project(self.arm.taxels(poses + s)[0]) for s in (step, -step))
            speeds.append((ahead - behind).norm(dim=-1))  # (N, T) px per degree
        return {name: torch.stack([s[:, sl].median() for s in speeds]) for name, sl in self.parts.items()}

    def taxels(self) -> tuple[Tensor, Tensor]:
        """Every taxel's centre ``(T, 3)`` m and outward normal ``(T, 3)`` now (world frame)."""
        return self._taxels[0].clone(), self._taxels[1].clone()

    def part_pose(self, part: str) -> Tensor:
        """A skin part's frame now, ``(4, 4)`` float64 (world frame)."""
        return self._poses[self._part(part)].clone()

    def _part(self, part: str) -> str:
        if part not in self.parts:
            raise ValueError(f"part must be one of {list(self.parts)}, got {part!r}")
        return part

    def _parts(self, parts) -> list[str]:
        if parts is None:
            return list(self.parts)
        if isinstance(parts, str):
            parts = [parts]
        return [self._part(p) for p in parts]

    # -- the target ---------------------------------------------------------------------------
    def place_target(self, xyz) -> None:
        """Put the target's centre at ``xyz`` (3,) m, world frame (no collision check)."""
        position = vector(xyz, "xyz", 3)
        self.client.resetBasePositionAndOrientation(self.target_id, position.tolist(), (0.0, 0.0, 0.0, 1.0))
        self.target_position = position
        self._version += 1

    def hide_target(self) -> None:
        """Move the target out of the camera's view and out of reach."""
        self.place_target(self._parking)

    def target_pixel(self) -> Tensor:
        """The projection of the target's centre, ``(2,)`` (x, y) px."""
        return self.camera.project(self.target_position)

    def touchable_taxels(self, part: str) -> Tensor:
        """The indices (into the tactile vector) of ``part``'s taxels whose normal is within
        ``touch_max_angle_deg`` of the direction to the camera now (the one facing it most when
        none is within)."""
        sl = self.parts[self._part(part)]
        positions, normals = self._taxels[0][sl], self._taxels[1][sl]
        to_camera = torch.tensor(self.camera.position, dtype=positions.dtype) - positions
        cosine = (normals * to_camera).sum(1) / to_camera.norm(dim=1)
        index = torch.nonzero(cosine >= math.cos(math.radians(self.config["touch_max_angle_deg"]))).flatten()
        return index + sl.start if index.numel() else cosine.argmax().reshape(1) + sl.start

    def touch_event(self, part: str, generator: torch.Generator) -> TouchEvent:
        """Place the target pressing a random camera-facing taxel of ``part`` (by ``touch_depth``,
        along its normal) and read the skin and vision."""
        candidates = self.touchable_taxels(part)
        taxel = int(candidates[torch.randint(candidates.numel(), (), generator=generator)])
        contact, normal = self._taxels[0][taxel], self._taxels[1][taxel]
        self.place_target(contact + (self.target_radius - self.config["touch_depth"]) * normal)
        return self.sensed_event(self.read_skin(), part, taxel, contact)

    def sensed_event(self, touch: Tensor, part: str, taxel: int, contact: Tensor) -> TouchEvent:
        """The :class:`TouchEvent` of a touch just placed: ``touch (T,)`` as read, the camera's
        window around the target now (:meth:`target_window`)."""
        window, origin = self.target_window()
        return TouchEvent(touch, window, origin, part, taxel, self.target_position.clone(), contact, self.target_pixel().float())

    def target_window(self) -> tuple[Tensor | None, tuple[int, int]]:
        """The camera's pixels around the target now: ``(rgb (S, S, 3) uint8, (x0, y0))``, the
        window of the frame whose top-left pixel is column ``x0``, row ``y0``; ``(None, (0, 0))``
        when the target is behind the camera or wholly outside the view. The window spans twice
        the target's image radius plus 2 px on each side: nothing else in the scene has the
        target's colour (tested), so vision finds in it what it finds in the full frame, and the
        renderer's cost grows with the pixels it draws (a touch's 13 x 13 window cost a third of
        the full frame's, measured)."""
        depth = float(self.camera.depth(self.target_position))
        if not depth > 0:
            return None, (0, 0)
        centre = self.target_pixel()
        half = math.ceil(2.0 * self.camera.focal_px * self.target_radius / depth) + 2
        size = min(2 * half + 1, self.width, self.height)
        x0 = min(max(int(math.floor(centre[0])) - half, 0), self.width - size)
        y0 = min(max(int(math.floor(centre[1])) - half, 0), self.height - size)
        if not (-half <= float(centre[0]) < self.width + half and -half <= float(centre[1]) < self.height + half):
            return None, (0, 0)  # the whole target outside the view
        projection = window_projection(self._projection, self.width, self.height, x0, y0, size)
        return render_rgb(self.client, self._pb, size, size, self._view, projection), (x0, y0)

    # -- sensors ------------------------------------------------------------------------------
    def render(self) -> Tensor:
        """A camera frame now: ``(H, W, 3)`` uint8."""
        return render_rgb(self.client, self._pb, self.width, self.height, self._view, self._projection)

    def read_skin(self) -> Tensor:
        """Every part's taxels now, from the target's contacts with its skin link: ``(T,)`` float32."""
        readings = []
        for name, skin in self.skins.items():
            found = self.client.getClosestPoints(self.target_id, self.arm_id, skin.tolerance, -1, self.part_links[name])
            pose = self._poses[name]
            contacts = []
            for c in found:
                local = (torch.tensor(c[6], dtype=torch.float64) - pose[:3, 3]) @ pose[:3, :3]
                contacts.append((float(local[2]), math.atan2(float(local[0]), float(local[1])), skin.pressure(c[8])))
            readings.append(skin.read_contacts(contacts).float())
        return torch.cat(readings)

    # -- ground truth -------------------------------------------------------------------------
    @property
    def grip_pose(self) -> Tensor:
        """The grip frame now (the URDF's end-effector frame between the fingertips, z along the
        hand's axis away from the palm): ``(4, 4)`` float64, world frame."""
        return self._grip.clone()

    def segmentation(self) -> Tensor:
        """The renderer's segmentation mask now, ``(H, W)`` int64 (PyBullet's object and link
        encoding; -1 the background); cached until the scene changes."""
        return self._segmentation()

    def scene_changed(self) -> None:
        """Mark the scene changed (a body moved): the next silhouette renders afresh."""
        self._version += 1

    def _segmentation(self) -> Tensor:
        if self._segmentation_cache is not None and self._segmentation_cache[0] == self._version:
            return self._segmentation_cache[1]
        mask = render_segmentation(self.client, self._pb, self.width, self.height, self._view, self._projection)
        self._segmentation_cache = (self._version, mask)
        return mask

    def arm_silhouette(self) -> Tensor:
        """``(H, W)`` bool: where the camera sees the arm (every link, skin included)."""
        mask = self._segmentation()
        return (mask >= 0) & ((mask & ((1 << 24) - 1)) == self.arm_id)

    def true_silhouette(self, parts=None) -> Tensor:
        """``(H, W)`` bool: where the camera sees the skin of ``parts`` (a name, names, None: all)."""
        mask = self._segmentation()
        body, link = mask & ((1 << 24) - 1), (mask >> 24) - 1
        out = torch.zeros(self.height, self.width, dtype=torch.bool)
        for name in self._parts(parts):
            out |= (mask >= 0) & (body == self.arm_id) & (link == self.part_links[name])
        return out

    def nearest_skin_point(self, xyz: Tensor, parts=None) -> tuple[Tensor, Tensor]:
        """The nearest point of the skin of ``parts`` to points ``xyz (N, 3)`` m: ``(distance (N,) m,
        negative inside a sleeve; point (N, 3) m)``, world frame."""
        points = torch.as_tensor(xyz, dtype=torch.float64).reshape(-1, 3)
        best_d, best_p = None, None
        for name in self._parts(parts):
            pose, skin = self._poses[name], self.skins[name]
            d, local, _, _, _ = sleeve_nearest_points((points - pose[:3, 3]) @ pose[:3, :3], skin.radius, skin.length)
            p = local @ pose[:3, :3].T + pose[:3, 3]
            if best_d is None:
                best_d, best_p = d, p
            else:
                closer = d < best_d
                best_d, best_p = torch.where(closer, d, best_d), torch.where(closer[:, None], p, best_p)
        return best_d, best_p

    def target_distance_to_skin(self, parts=None) -> float:
        """m from the target's centre to the nearest skin of ``parts`` (None: all)."""
        return float(self.nearest_skin_point(self.target_position[None], parts)[0][0])

    # -- the held tool (:attr:`tool`) -----------------------------------------------------------
    @property
    def tool_id(self) -> int | None:
        """The stick's PyBullet body id, None without one."""
        return self.tool.body_id

    @property
    def tool_length(self) -> float | None:
        """The stick's length, m (None without one)."""
        return self.tool.length

    @property
    def tool_radius(self) -> float:
        return self.tool.radius

    @property
    def tool_colour(self) -> str:
        return self.tool.colour

    def attach_tool(self, length_m: float = 0.2) -> None:
        """The hand holds a stick of ``length_m`` m: it starts at the grip (the end-effector frame
        between the fingertips) and runs along the hand's axis; it is drawn in the camera image."""
        self.tool.attach(length_m, self._grip)
        self.scene_changed()

    def detach_tool(self) -> None:
        """Remove the stick (nothing happens without one)."""
        if self.tool.detach():
            self.scene_changed()

    def tool_axis(self) -> tuple[Tensor, Tensor]:
        """The stick's grip and tip ``(3,)`` m each, world frame (RuntimeError without a tool)."""
        return self.tool.axis(self._grip)

    def tool_axis_px(self) -> tuple[Tensor, Tensor]:
        """Where the camera sees the stick's grip and tip: ``(grip_px (2,), tip_px (2,))``."""
        grip, tip = self.tool_axis()
        return self.camera.project(grip), self.camera.project(tip)

    def tool_silhouette(self) -> Tensor:
        """``(H, W)`` bool: where the camera sees the stick (all False without one)."""
        return self.tool.silhouette(self.segmentation())

    @property
    def grip_taxel(self) -> int:
        """The hand band's taxel at the grip (its row nearest the fingers, its column nearest the
        front), the tactile position the stick is connected to: an index into the tactile vector."""
        sl, skin = self.parts["hand"], self.skins["hand"]
        rows = torch.arange(skin.num_taxels) // skin.columns
        score = (rows == skin.rows - 1).double() * 10 - skin.taxel_phi.double().abs()
        return sl.start + int(score.argmax())

    def tool_contact(self, along: float) -> tuple[Tensor, Tensor]:
        """A touch of the stick at fraction ``along`` from grip to tip, on the camera's side:
        ``(contact (3,) m, target (3,) m)``, the point of the stick's surface touched and where the
        target's centre is then (pressed in by the touch depth, as on the skin)."""
        contact, front = self.tool.contact(self._grip, along, torch.tensor(self.camera.position, dtype=torch.float64))
        return contact, contact + (self.target_radius - self.config["touch_depth"]) * front

    def tool_touch_event(self, generator: torch.Generator) -> TouchEvent:
        """The target touches the stick at a random point along it, on the camera's side: the
        touch drives the grip taxel (with the contact's pressure), the camera sees the target where it is."""
        along = float(torch.rand((), generator=generator, dtype=torch.float64))
        contact, target = self.tool_contact(along)
        self.place_target(target)
        found = self.client.getClosestPoints(self.target_id, self.tool_id, self.config["contact_tolerance"])
        hand = self.skins["hand"]
        pressure = max([hand.pressure(c[8]) for c in found], default=0.0)
        k = self.grip_taxel - self.parts["hand"].start
        readings = []
        for name, skin in self.skins.items():  # in the order of the tactile vector
            contacts = [(float(skin.taxel_s[k]), float(skin.taxel_phi[k]), pressure)] if name == "hand" else []
            readings.append(skin.read_contacts(contacts).float())
        return self.sensed_event(torch.cat(readings), "tool", self.grip_taxel, contact)

    def __repr__(self) -> str:
        state = "closed" if self._client is None else f"pose={self.angles_deg.tolist()} deg"
        return f"MultiJointWorld({state}, taxels={self.n_taxels} {list(PART_NAMES)}, camera={self.width}x{self.height})"
