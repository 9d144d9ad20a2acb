"""The Khepera in its arena, in PyBullet (DIRECT mode, TinyRenderer): Strösslin et al. 2002, section 4.

An 80 x 80 cm arena with walls 10 cm high, one rectangular object inside, grey-scale walls made of
segments of different grey and a few taller "office" blocks outside, so that views differ from
place to place. The robot is our URDF (``urdf/khepera.urdf``), moved kinematically by its
differential drive (:class:`torchgf.robots.Khepera`); its eight infrared sensors are ray casts
(three rays across each sensor's 30 degree cone, the nearest hit counts) through the response
curve and noise of the Khepera; its camera renders a small grey image.

Illumination is on or off. Off, the image brightness is reduced by 80 % (``dark_brightness``)
before the camera's sensor noise (``camera_noise_std``) and 8-bit quantisation; the light switches
at each step with probability ``light_switch_probability`` (``P_L``).

The wheels slip on the floor (``wheel_slip_std``, relative), and the encoders count the wheels'
rotations (600 pulses per turn), so odometry drifts from the true pose as on the real robot.
The robot cannot enter a wall or the object: a move that would is refused (``collided``).

:class:`RandomExploration` is the random exploration that avoids walls.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

from torchgf.robots.khepera import Khepera

__all__ = ["KheperaObservation", "KheperaWorld", "RandomExploration"]


@dataclass
class KheperaObservation:
    """What the robot senses at one step (and the ground truth beside it).

    Attributes:
        image: ``(H, W)`` grey image in ``[0, 1]`` (after illumination and noise), or None when
            the world does not render.
        brightness: the mean pixel brightness of ``image`` (``rV`` of the gating network; 0
            without rendering).
        ir: ``(8,)`` infrared readings, 0 .. 1023.
        odometry: ``(3,)`` the dead-reckoned pose ``(x, y, theta)`` (m, rad).
        pose: ``(3,)`` the true pose.
        light_on: whether the illumination is on.
        obstacle_distance: the true distance from the body's edge to the nearest wall or object (m).
        collided: whether the last move was refused because it would have entered an obstacle.
    """

    image: Tensor | None
    brightness: float
    ir: Tensor
    odometry: Tensor
    pose: Tensor
    light_on: bool
    obstacle_distance: float
    collided: bool = False


class KheperaWorld:
    r"""The Khepera in its 80 x 80 cm arena with one rectangular object (PyBullet DIRECT).

    Args:
        arena_size: the inner side of the square arena (m); the origin is its centre.
        wall_height, wall_thickness: the walls (m); the walls are taller than the IR sensors.
        wall_segments: each wall is made of this many segments of different grey.
        object_center, object_size: the rectangular object's centre ``(x, y)`` and its side lengths
            ``(sx, sy)`` (m); ``object_size=(0, 0)`` leaves it out.
        object_height: its height (m).
        landmarks: the number of taller grey blocks outside the arena (the office around it).
        camera_width, camera_height: the image size (px).
        camera_fov: the horizontal field of view (degrees).
        dt: the time step (s).
        light_switch_probability: ``P_L``, the probability that the light switches at a step.
        dark_brightness: the image brightness factor with the light off (0.2: reduced by 80 %).
        camera_noise_std: the camera's Gaussian sensor noise (brightness units).
        wheel_slip_std: relative wheel slip per step (the odometry error).
        ir_noise: whether the IR readings are noisy.
        ir_rays: rays cast per IR sensor across its cone.
        render: whether to render camera images (False: ``image`` is None).
        scene_seed: the seed of the scene's grey levels and blocks (fixed: the same world every run).
        seed: the seed of the noise (sensors, slip, light switching).
        robot: the :class:`~torchgf.robots.Khepera` (default one from the shipped URDF).

    Examples:
        >>> with KheperaWorld(seed=0) as world:
        ...     obs = world.reset()
        ...     obs = world.step(torch.tensor([0.05, 0.05]))
    """

    def __init__(self, *, arena_size: float = 0.8, wall_height: float = 0.1, wall_thickness: float = 0.02,
                 wall_segments: int = 10, object_center: tuple[float, float] = (0.17, -0.12),
                 object_size: tuple[float, float] = (0.16, 0.10), object_height: float = 0.08, landmarks: int = 12,
                 camera_width: int = 64, camera_height: int = 48, camera_fov: float = 60.0, dt: float = 0.2,
                 light_switch_probability: float = 0.0, dark_brightness: float = 0.2,
                 camera_noise_std: float = 0.02, wheel_slip_std: float = 0.01, ir_noise: bool = True,
                 ir_rays: int = 3, render: bool = True, scene_seed: int = 0, seed: int = 0,
                 robot: Khepera | None = None) -> None:
        import pybullet as p

        self._p = p
        self.robot = robot if robot is not None else Khepera()
        r = self.robot.body_radius
        if not arena_size > 4 * r:
            raise ValueError(f"arena_size must exceed four body radii ({4 * r} m), got {arena_size}")
        if not wall_height > self.robot.sensor_height:
            raise ValueError(f"wall_height must exceed the IR sensors' height {self.robot.sensor_height} m, "
                             f"got {wall_height}")
        if wall_segments < 1 or landmarks < 0 or ir_rays < 1:
            raise ValueError(f"wall_segments and ir_rays must be >= 1 and landmarks >= 0, got {wall_segments}, "
                             f"{ir_rays}, {landmarks}")
        if camera_width < 8 or camera_height < 8:
            raise ValueError(f"the camera must have at least 8 x 8 px, got {camera_width} x {camera_height}")
        if not 0 < camera_fov < 180:
            raise ValueError(f"camera_fov must lie in (0, 180) degrees, got {camera_fov}")
        if not 0 <= light_switch_probability <= 1:
            raise ValueError(f"light_switch_probability must lie in [0, 1], got {light_switch_probability}")
        if not 0 <= dark_brightness <= 1:
            raise ValueError(f"dark_brightness must lie in [0, 1], got {dark_brightness}")
        if not dt > 0 or camera_noise_std < 0 or wheel_slip_std < 0:
            raise ValueError(f"dt must be > 0 and the noise levels >= 0, got dt={dt}, "
                             f"camera_noise_std={camera_noise_std}, wheel_slip_std={wheel_slip_std}")
        self.arena_size = float(arena_size)
        self.half = self.arena_size / 2
        self.wall_height = float(wall_height)
        self.wall_thickness = float(wall_thickness)
        self.object_center = (float(object_center[0]), float(object_center[1]))
        self.object_size = (float(object_size[0]), float(object_size[1]))
        self.has_object = self.object_size[0] > 0 and self.object_size[1] > 0
        if self.has_object:
            ox, oy = self.object_center
            sx, sy = self.object_size
            if abs(ox) + sx / 2 >= self.half or abs(oy) + sy / 2 >= self.half:
                raise ValueError(f"the object (centre {object_center}, size {object_size}) must lie inside the "
                                 f"arena (half side {self.half} m)")
        self.camera_width = int(camera_width)
        self.camera_height = int(camera_height)
        self.camera_fov = float(camera_fov)
        self.dt = float(dt)
        self.light_switch_probability = float(light_switch_probability)
        self.dark_brightness = float(dark_brightness)
        self.camera_noise_std = float(camera_noise_std)
        self.wheel_slip_std = float(wheel_slip_std)
        self.ir_noise = bool(ir_noise)
        self.ir_rays = int(ir_rays)
        self.render = bool(render)
        self._rng = np.random.default_rng(seed)
        self._torch_gen = torch.Generator().manual_seed(int(seed))
        self._sensor_xy = self.robot.sensor_positions.detach().cpu().double().numpy()
        self._sensor_dir = self.robot.sensor_directions.detach().cpu().double().numpy()
        self._camera_xyz = self.robot.camera_position.detach().cpu().double().numpy()
        half_cone = self.robot.ir_opening / 2
        self._ray_offsets = np.linspace(-half_cone, half_cone, self.ir_rays) if self.ir_rays > 1 else np.zeros(1)

        self.client = p.connect(p.DIRECT)
        self._closed = False
        self._build_scene(wall_segments, landmarks, object_height, scene_seed)
        self._robot_id = p.loadURDF(str(self.robot.urdf_path), basePosition=[0, 0, 0], physicsClientId=self.client)
        for link in range(-1, p.getNumJoints(self._robot_id, physicsClientId=self.client)):
            # the robot never stops its own rays (they start on its skin)
            p.setCollisionFilterGroupMask(self._robot_id, link, 0, 0, physicsClientId=self.client)
        vfov = 2 * math.degrees(math.atan(math.tan(math.radians(self.camera_fov) / 2)
                                          * self.camera_height / self.camera_width))
        self._projection = p.computeProjectionMatrixFOV(fov=vfov, aspect=self.camera_width / self.camera_height,
                                                        nearVal=0.005, farVal=4.0)
        self.light_on = True
        self._pose = np.zeros(3)
        self._odometry = np.zeros(3)
        self._wheel_rotation = np.zeros(2)  # total wheel rotations (rad) counted by the encoders
        self._pulses = np.zeros(2)
        self.step_count = 0
        self.n_collisions = 0

    # -- the scene ---------------------------------------------------------------------------------
    def _box(self, half_extents, position, grey: float) -> int:
        p = self._p
        col = p.createCollisionShape(p.GEOM_BOX, halfExtents=list(half_extents), physicsClientId=self.client)
        vis = p.createVisualShape(p.GEOM_BOX, halfExtents=list(half_extents), rgbaColor=[grey, grey, grey, 1],
                                  physicsClientId=self.client)
        return p.createMultiBody(0, col, vis, basePosition=list(position), physicsClientId=self.client)

    def _build_scene(self, wall_segments: int, landmarks: int, object_height: float, scene_seed: int) -> None:
        rng = np.random.default_rng(scene_seed)
        h, t, s = self.wall_height / 2, self.wall_thickness / 2, self.half
        self._box((s + 0.5, s + 0.5, 0.005), (0, 0, -0.005), 0.55)  # the floor
        seg = 2 * (s + 2 * t) / wall_segments
        for axis in (0, 1):
            for sign in (1, -1):
                greys = rng.uniform(0.15, 0.95, wall_segments)
                for k in range(wall_segments):
                    a = -(s + 2 * t) + (k + 0.5) * seg
                    if axis == 0:
                        pos, half = (sign * (s + t), a, h), (t, seg / 2, h)
                    else:
                        pos, half = (a, sign * (s + t), h), (seg / 2, t, h)
                    self._box(half, pos, float(greys[k]))
        if self.has_object:
            (ox, oy), (sx, sy) = self.object_center, self.object_size
            self._box((sx / 2, sy / 2, object_height / 2), (ox, oy, object_height / 2), 0.3)
        for k in range(landmarks):
            angle = 2 * math.pi * (k + rng.uniform(0.2, 0.8)) / max(landmarks, 1)
            dist = s + rng.uniform(0.25, 0.7)
            width, height = rng.uniform(0.08, 0.25), rng.uniform(0.25, 0.7)
            self._box((width, width, height / 2), (dist * math.cos(angle), dist * math.sin(angle), height / 2),
                      float(rng.uniform(0.05, 0.9)))

    # -- geometry ----------------------------------------------------------------------------------
    def obstacle_distance(self, xy) -> float:
        """The distance (m) from the body's edge, with its centre at ``xy``, to the nearest wall or
        the object (negative where the body would overlap one)."""
        x, y = float(xy[0]), float(xy[1])
        d = min(self.half - abs(x), self.half - abs(y))
        if self.has_object:
            (ox, oy), (sx, sy) = self.object_center, self.object_size
            dx = max(abs(x - ox) - sx / 2, 0.0)
            dy = max(abs(y - oy) - sy / 2, 0.0)
            inside = abs(x - ox) < sx / 2 and abs(y - oy) < sy / 2
            d = min(d, -1.0 if inside else math.hypot(dx, dy))
        return d - self.robot.body_radius

    def random_free_pose(self, clearance: float = 0.02) -> np.ndarray:
        """A pose with the body at least ``clearance`` (m) from every obstacle, random heading."""
        lim = self.half - self.robot.body_radius - clearance
        for _ in range(10000):
            x, y = self._rng.uniform(-lim, lim, 2)
            if self.obstacle_distance((x, y)) >= clearance:
                return np.array([x, y, self._rng.uniform(-math.pi, math.pi)])
        raise RuntimeError("found no free pose in the arena: is the object as large as the arena?")

    # -- sensing -----------------------------------------------------------------------------------
    def ir_distances(self, pose) -> np.ndarray:
        """Ray-cast distances (m, ``inf`` for no hit within range) from each IR sensor: ``(8,)``."""
        x, y, th = (float(v) for v in pose)
        c, s = math.cos(th), math.sin(th)
        sx = x + c * self._sensor_xy[:, 0] - s * self._sensor_xy[:, 1]
        sy = y + s * self._sensor_xy[:, 0] + c * self._sensor_xy[:, 1]
        angles = th + self._sensor_dir[:, None] + self._ray_offsets[None, :]  # (8, R)
        rng = self.robot.ir_range
        z = self.robot.sensor_height
        starts = np.stack([np.repeat(sx, self.ir_rays), np.repeat(sy, self.ir_rays), np.full(angles.size, z)], 1)
        ends = starts.copy()
        ends[:, 0] += rng * np.cos(angles).ravel()
        ends[:, 1] += rng * np.sin(angles).ravel()
        hits = self._p.rayTestBatch(starts.tolist(), ends.tolist(), physicsClientId=self.client)
        frac = np.array([h[2] if h[0] >= 0 else np.inf for h in hits]).reshape(8, self.ir_rays)
        return frac.min(axis=1) * rng

    def ir_readings(self, pose) -> Tensor:
        """The IR readings (0 .. 1023) at ``pose``: response curve, then noise. ``(8,)`` float32."""
        d = torch.as_tensor(self.ir_distances(pose), dtype=torch.float32)
        readings = self.robot.ir_response(d)
        if self.ir_noise:
            readings = self.robot.ir_noise(readings, self._torch_gen)
        return readings

    def render_grey(self, pose) -> np.ndarray:
        """The noise-free, fully lit grey image ``(H, W)`` in ``[0, 1]`` from the camera at ``pose``."""
        p = self._p
        x, y, th = (float(v) for v in pose)
        c, s = math.cos(th), math.sin(th)
        cx, cy, cz = self._camera_xyz
        eye = [x + c * cx - s * cy, y + s * cx + c * cy, cz]
        target = [eye[0] + c, eye[1] + s, cz]
        view = p.computeViewMatrix(eye, target, [0, 0, 1])
        _, _, rgba, _, _ = p.getCameraImage(self.camera_width, self.camera_height, view, self._projection,
                                            shadow=0, lightDirection=[0.4, 0.6, 1.0], lightAmbientCoeff=0.6,
                                            lightDiffuseCoeff=0.4, lightSpecularCoeff=0.0,
                                            renderer=p.ER_TINY_RENDERER, flags=p.ER_NO_SEGMENTATION_MASK,
                                            physicsClientId=self.client)
        rgb = np.asarray(rgba, dtype=np.float32).reshape(self.camera_height, self.camera_width, 4)[..., :3]
        return (rgb @ np.array([0.299, 0.587, 0.114], dtype=np.float32)) / 255.0

    def camera_image(self, pose, light_on: bool | None = None) -> Tensor:
        """The camera image at ``pose`` under the illumination (current one by default): brightness
        factor, Gaussian sensor noise, 8-bit quantisation. ``(H, W)`` float32 in ``[0, 1]``."""
        light_on = self.light_on if light_on is None else light_on
        grey = self.render_grey(pose) * (1.0 if light_on else self.dark_brightness)
        if self.camera_noise_std > 0:
            grey = grey + self._rng.normal(0.0, self.camera_noise_std, grey.shape).astype(np.float32)
        grey = np.round(np.clip(grey, 0.0, 1.0) * 255.0) / 255.0
        return torch.from_numpy(grey.astype(np.float32))

    def observe(self, heading_offset: float = 0.0) -> KheperaObservation:
        """What the robot senses now; ``heading_offset`` (rad) turns it on the spot first (for
        snapshots in several directions; the odometry turns along)."""
        pose = self._pose.copy()
        odo = self._odometry.copy()
        pose[2] += heading_offset
        odo[2] += heading_offset
        image = self.camera_image(pose) if self.render else None
        return KheperaObservation(
            image=image,
            brightness=float(image.mean()) if image is not None else 0.0,
            ir=self.ir_readings(pose),
            odometry=torch.tensor(odo, dtype=torch.float32),
            pose=torch.tensor(pose, dtype=torch.float32),
            light_on=self.light_on,
            obstacle_distance=self.obstacle_distance(pose[:2]),
        )

    # -- acting ------------------------------------------------------------------------------------
    def set_light(self, on: bool) -> None:
        self.light_on = bool(on)

    def reset(self, pose=None) -> KheperaObservation:
        """Put the robot at ``pose`` ``(x, y, theta)`` (default: a random free pose) and calibrate the
        odometry there."""
        if pose is None:
            pose = self.random_free_pose()
        pose = np.asarray(pose, dtype=np.float64).reshape(-1)
        if pose.shape != (3,) or not np.isfinite(pose).all():
            raise ValueError(f"pose must be a finite (x, y, theta), got {pose}")
        if self.obstacle_distance(pose[:2]) < 0:
            raise ValueError(f"pose {pose[:2]} puts the robot inside a wall or the object")
        self._pose = pose.copy()
        self._odometry = pose.copy()
        self._wheel_rotation[:] = 0.0
        self._pulses[:] = 0.0
        self.step_count = 0
        self._place_robot()
        return self.observe()

    def _place_robot(self) -> None:
        x, y, th = self._pose
        self._p.resetBasePositionAndOrientation(self._robot_id, [x, y, 0.0],
                                                self._p.getQuaternionFromEuler([0, 0, th]),
                                                physicsClientId=self.client)

    def step(self, wheel_speeds) -> KheperaObservation:
        """Drive the wheels at ``wheel_speeds`` ``(2,)`` (left, right; m/s) for ``dt``, then observe.

        The light first switches with probability ``light_switch_probability``.
        """
        speeds = torch.as_tensor(wheel_speeds, dtype=torch.float64).reshape(-1)
        if speeds.shape != (2,) or not bool(torch.isfinite(speeds).all()):
            raise ValueError(f"wheel_speeds must be two finite speeds (left, right) in m/s, got {wheel_speeds}")
        if self.light_switch_probability > 0 and self._rng.random() < self.light_switch_probability:
            self.light_on = not self.light_on
        commanded = speeds.clamp(-self.robot.max_speed, self.robot.max_speed).numpy() * self.dt
        ground = commanded * (1.0 + self.wheel_slip_std * self._rng.standard_normal(2))
        new_pose = self.robot.integrate(torch.tensor(self._pose[None]), torch.tensor(ground[None]))[0].numpy()
        collided = self.obstacle_distance(new_pose[:2]) < 0
        if collided:  # blocked: the motors stall, nothing moves, the encoders count nothing
            self.n_collisions += 1
        else:
            self._pose = new_pose
            self._wheel_rotation += commanded / self.robot.wheel_radius
            pulses = self.robot.encoder_pulses(torch.tensor(self._wheel_rotation)).numpy()
            increments = pulses - self._pulses
            self._pulses = pulses
            self._odometry = self.robot.odometry(torch.tensor(self._odometry[None]),
                                                 torch.tensor(increments[None]))[0].numpy()
            self._place_robot()
        self.step_count += 1
        obs = self.observe()
        obs.collided = collided
        return obs

    @property
    def pose(self) -> np.ndarray:
        return self._pose.copy()

    @property
    def odometry(self) -> np.ndarray:
        return self._odometry.copy()

    # -- lifetime ----------------------------------------------------------------------------------
    def close(self) -> None:
        if not self._closed:
            self._p.disconnect(physicsClientId=self.client)
            self._closed = True

    def __enter__(self) -> "KheperaWorld":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def __del__(self) -> None:  # pragma: no cover - best effort
        try:
            self.close()
        except Exception:
            pass


class RandomExploration:
    r"""Random exploration that avoids walls.

    A persistent random walk (the turn rate follows an Ornstein-Uhlenbeck process) at ``speed``;
    when a front IR sensor reads more than ``avoid_reading`` the robot turns on the spot away
    from the side that reads more, until the front is clear.

    Args:
        robot: the :class:`~torchgf.robots.Khepera` (for its wheel base).
        speed: the forward speed (m/s).
        turn_rate_std: the stationary spread of the random turn rate (rad/s).
        turn_persistence: the turn rate's correlation from one step to the next, in ``[0, 1)``.
        avoid_reading: the front IR reading above which the robot turns away.
        avoid_turn_rate: the turn rate (rad/s) while avoiding.
        seed: the seed of the random walk.

    Shape:
        - ``__call__``: IR readings ``(8,)`` -> wheel speeds ``(2,)`` (m/s).
    """

    def __init__(self, robot: Khepera, *, speed: float = 0.08, turn_rate_std: float = 1.0,
                 turn_persistence: float = 0.9, avoid_reading: float = 120.0, avoid_turn_rate: float = 2.0,
                 seed: int = 0) -> None:
        if not speed > 0 or turn_rate_std < 0 or not 0 <= turn_persistence < 1 or not avoid_turn_rate > 0:
            raise ValueError(f"need speed > 0, turn_rate_std >= 0, turn_persistence in [0, 1) and "
                             f"avoid_turn_rate > 0; got {speed}, {turn_rate_std}, {turn_persistence}, "
                             f"{avoid_turn_rate}")
        self.robot = robot
        self.speed = float(speed)
        self.turn_rate_std = float(turn_rate_std)
        self.turn_persistence = float(turn_persistence)
        self.avoid_reading = float(avoid_reading)
        self.avoid_turn_rate = float(avoid_turn_rate)
        self._rng = np.random.default_rng(seed)
        self._turn = 0.0
        self._avoiding = 0.0  # the avoidance turn's sign while avoiding, else 0

    def __call__(self, ir: Tensor) -> Tensor:
        ir = torch.as_tensor(ir).reshape(-1)
        if ir.shape != (8,):
            raise ValueError(f"ir must hold the 8 IR readings, got shape {tuple(ir.shape)}")
        front = ir[:6].double().numpy()
        b = self.robot.wheel_base
        if front.max() > self.avoid_reading:
            if self._avoiding == 0.0:
                left, right = front[:3].sum(), front[3:].sum()
                self._avoiding = -1.0 if left > right else 1.0
                if left == right:
                    self._avoiding = 1.0 if self._rng.random() < 0.5 else -1.0
            w = self._avoiding * self.avoid_turn_rate
            return torch.tensor([-w * b / 2, w * b / 2], dtype=torch.float32)
        if self._avoiding != 0.0:  # just cleared: carry on turning the same way a little
            self._turn = self._avoiding * self.turn_rate_std
            self._avoiding = 0.0
        a = self.turn_persistence
        self._turn = a * self._turn + math.sqrt(1 - a * a) * self.turn_rate_std * self._rng.standard_normal()
        v, w = self.speed, self._turn
        return torch.tensor([v - w * b / 2, v + w * b / 2], dtype=torch.float32)
