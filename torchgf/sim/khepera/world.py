"""The Khepera in its arena, in PyBullet (DIRECT mode, TinyRenderer): Strösslin et al. 2002, section 4.

The scene (:mod:`torchgf.sim.khepera.scenes`) is the paper's boarded arena on a table in an office
(``scene="office"``, the default) or a textured arena (``"textured"``), with one rectangular object.
The robot (our URDF, :class:`torchgf.robots.Khepera`) moves kinematically by its differential
drive; its wheels slip (``wheel_slip_std``) and its encoders count 600 pulses per turn, so odometry
drifts as on the real robot; a move into an obstacle is refused (``collided``). Its eight IR
sensors are ray casts (``ir_rays`` per 30 degree cone, the nearest hit counts) through the response
curve and noise; its camera renders an irradiance image that an
:class:`~torchgf.sim.image_sensor.ImageSensor` reads (shot and read noise, full well, fixed gain,
8 bits); with the light off it receives ``dark_illumination`` of the photons. The light switches
at each step with probability ``light_switch_probability`` (``P_L``).

Camera noise, IR noise, wheel slip, light switching, the start pose and the exploration each draw
from their own random stream (:func:`stream_seeds`), so changing one changes nothing else.
``record=True`` keeps the noise-free stream for :meth:`KheperaWorld.save_recording`
(:mod:`torchgf.sim.recording`); ``replay=path`` plays one back instead of simulating (no
PyBullet), applying this world's sensor models: it follows the recorded trajectory whatever wheel
speeds it is given, and refuses a recording of other world settings (the sensors' excepted) or a
run that diverges from it. :class:`~torchgf.sim.khepera.exploration.RandomExploration` is re-exported.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import torch
from torch import Tensor

from torchgf.atomic_files import same_file as _same_file
from torchgf.robots.khepera import Khepera
from torchgf.sim.image_sensor import ImageSensor
from torchgf.sim.khepera.scenes import SCENES, build_scene
from torchgf._checks import MAX_CAMERA_SIDE, ArgumentTypeError, WorldStateError, check_bool, check_int, check_number, check_pair
from torchgf.sim.khepera.exploration import RandomExploration
from torchgf.sim.khepera.observation import KheperaObservation
from torchgf.sim.khepera.random_streams import STREAMS, stream_seeds
from torchgf.sim.recording import (IRRADIANCE_SCALE, OBSERVE, RESET, STEP, Recording, RecordingError,
                                   read_recording, recording_from_events, write_recording)

__all__ = ["WORLD_VERSION", "KheperaObservation", "KheperaWorld", "RandomExploration", "stream_seeds"]

#: Bumped whenever the simulated stream changes (scene, physics, rendering): a recording of another
#: version is refused.
WORLD_VERSION = 3  # 3: the camera on the turret's front face, inside the body (2 saw through a touched board)
#: Settings that act at the sensors (applied at replay): they may differ from a recording's.
SENSOR_SETTINGS = ("camera_sensor", "dark_illumination", "ir_noise_scale")
#: The camera settings' earlier names, as recordings made before they were renamed hold them.
RENAMED_SETTINGS = {"camera_width": "image_width", "camera_height": "image_height", "camera_fov": "horizontal_fov_deg"}
#: The most rays per IR sensor: one batch casts all 8 sensors' rays, and PyBullet's
#: ``rayTestBatch`` takes at most 16 384 rays.
MAX_IR_RAYS = 2048
#: The most wall segments and landmarks: each is a PyBullet body (memory and build time grow with them).
MAX_SCENE_BODIES = 1000
#: The largest heading offset of an extra observation (rad): a turn on the spot of at most one
#: revolution either way.
MAX_HEADING_OFFSET = 2 * math.pi


class KheperaWorld:
    r"""The Khepera in its 80 x 80 cm arena with one rectangular object (PyBullet DIRECT).

    Args:
        scene: ``"office"`` (the paper's arena on a table in an office) or ``"textured"``.
        arena_size: the inner side of the square arena (m); the origin is its centre on the floor.
        wall_height: the boards' height (m, 0.10: taller than the IR sensors, lower than the camera's
            view of the office from mid-arena). wall_thickness: their thickness (m).
        wall_segments: grey segments per wall (``textured`` only).
        object_center, object_size: the rectangular object's centre ``(x, y)`` and side lengths
            ``(sx, sy)`` (m); ``object_size=(0, 0)`` leaves it out. object_height: its height (m).
        landmarks: pieces of furniture in the office (or grey blocks around the textured arena).
        image_width, image_height: the image size (px). horizontal_fov_deg: the camera's horizontal
            field of view, degrees (the axis the Khepera camera's lens is given by).
        dt: the time step (s).
        light_switch_probability: ``P_L``, the probability that the light switches at a step.
        dark_illumination: the fraction of the photons the sensor receives with the light off.
        camera_sensor: the :class:`~torchgf.sim.image_sensor.ImageSensor` (default: the era's CCD,
            fixed gain).
        wheel_slip_std: relative wheel slip, standard deviation per wheel and step (0.005, the value
            the gating experiment runs: the place fields laid by odometry stay within a few cm of
            where they belong, as its metric ``place_centre_error_m`` shows).
        ir_noise_scale: the IR noise relative to KiKS's (+-25 % .. +-10 %); 0 noise-free.
        ir_rays: rays cast per IR sensor across its cone.
        render: whether to render camera images (False: ``image`` is None).
        scene_seed: the seed of the scene's grey levels and furniture (the same world every run).
        seed: the seed of the random streams (:func:`stream_seeds`).
        robot: the :class:`~torchgf.robots.Khepera` (default one from the shipped URDF).
        record: keep the noise-free stream for :meth:`save_recording`.
        replay: a recording to play back instead of simulating.

    Examples:
        >>> with KheperaWorld(seed=0) as world:
        ...     obs = world.reset()
        ...     obs = world.step(torch.tensor([0.05, 0.05]))
    """

    def __init__(self, *, scene: str = "office", arena_size: float = 0.8, wall_height: float = 0.1,
                 wall_thickness: float = 0.02, wall_segments: int = 10,
                 object_center: tuple[float, float] = (0.17, -0.12), object_size: tuple[float, float] = (0.16, 0.10),
                 object_height: float = 0.08, landmarks: int = 12, image_width: int = 64, image_height: int = 48,
                 horizontal_fov_deg: float = 60.0, dt: float = 0.2, light_switch_probability: float = 0.0,
                 dark_illumination: float = 0.2, camera_sensor: ImageSensor | None = None,
                 wheel_slip_std: float = 0.005, ir_noise_scale: float = 1.0, ir_rays: int = 3, render: bool = True,
                 scene_seed: int = 0, seed: int = 0, robot: Khepera | None = None, record: bool = False,
                 replay: str | None = None) -> None:
        if not isinstance(scene, str) or scene not in SCENES:
            raise ValueError(f"scene must be one of {SCENES}, got {scene!r}")
        if robot is not None and not isinstance(robot, Khepera):
            raise ArgumentTypeError(f"robot must be a Khepera or None, got {type(robot).__name__}")
        if replay is not None and (not isinstance(replay, (str, Path)) or not str(replay).strip()):
            raise ArgumentTypeError(f"replay must be a path to a recording or None, got {replay!r}")
        record = check_bool(record, "record")
        self.robot = robot if robot is not None else Khepera()
        r = self.robot.body_radius
        self.arena_size = check_number(arena_size, "arena_size", low=4 * r, high=10.0, low_open=True)
        self.half = self.arena_size / 2
        self.wall_height = check_number(wall_height, "wall_height", low=self.robot.sensor_height, high=5.0, low_open=True)
        self.wall_thickness = check_number(wall_thickness, "wall_thickness", low=0.0, high=1.0, low_open=True)
        self.object_height = check_number(object_height, "object_height", low=0.0, high=5.0, low_open=True)
        object_center, object_size = check_pair(object_center, "object_center"), check_pair(object_size, "object_size")
        self.object_center = tuple(check_number(v, "object_center", low=-self.half, high=self.half) for v in object_center)
        self.object_size = tuple(check_number(v, "object_size", low=0.0, high=self.arena_size) for v in object_size)
        self.has_object = self.object_size[0] > 0 and self.object_size[1] > 0
        (ox, oy), (sx, sy) = self.object_center, self.object_size
        if self.has_object and (abs(ox) + sx / 2 >= self.half or abs(oy) + sy / 2 >= self.half):
            raise ValueError(f"the object (centre {object_center}, size {object_size}) must lie inside the "
                             f"arena (half side {self.half} m)")
        bodies = "each is a PyBullet body"
        wall_segments = check_int(wall_segments, "wall_segments", low=1, high=MAX_SCENE_BODIES, why=f"({bodies})")
        landmarks = check_int(landmarks, "landmarks", low=0, high=MAX_SCENE_BODIES, why=f"({bodies})")
        self.ir_rays = check_int(ir_rays, "ir_rays", low=1, high=MAX_IR_RAYS, why="(8 sensors' rays in one PyBullet batch of at most 16 384)")
        side = "PyBullet returns 4 numbers per pixel: the image's memory stays bounded"
        self.image_width = check_int(image_width, "image_width", low=8, high=MAX_CAMERA_SIDE, why=f"({side})")
        self.image_height = check_int(image_height, "image_height", low=8, high=MAX_CAMERA_SIDE, why=f"({side})")
        self.horizontal_fov_deg = check_number(horizontal_fov_deg, "horizontal_fov_deg", low=0.0, high=179.0, low_open=True)
        self.dt = check_number(dt, "dt", low=0.0, high=10.0, low_open=True)
        self.light_switch_probability = check_number(light_switch_probability, "light_switch_probability", low=0.0, high=1.0)
        self.dark_illumination = check_number(dark_illumination, "dark_illumination", low=0.0, high=1.0)
        self.wheel_slip_std = check_number(wheel_slip_std, "wheel_slip_std", low=0.0, high=1.0)
        self.ir_noise_scale = check_number(ir_noise_scale, "ir_noise_scale", low=0.0, high=4.0)
        self.camera_sensor = camera_sensor if camera_sensor is not None else ImageSensor()
        if not isinstance(self.camera_sensor, ImageSensor):
            raise ArgumentTypeError(f"camera_sensor must be an ImageSensor or None, got {type(camera_sensor).__name__}")
        self.render = check_bool(render, "render")
        self.seed = check_int(seed, "seed", low=0)
        self.settings = {"scene": scene, "arena_size": self.arena_size, "wall_height": self.wall_height,
                         "wall_thickness": self.wall_thickness, "wall_segments": wall_segments,
                         "object_center": list(self.object_center), "object_size": list(self.object_size),
                         "object_height": self.object_height, "landmarks": landmarks,
                         "image_width": self.image_width, "image_height": self.image_height,
                         "horizontal_fov_deg": self.horizontal_fov_deg, "dt": self.dt,
                         "light_switch_probability": self.light_switch_probability,
                         "wheel_slip_std": self.wheel_slip_std, "ir_rays": self.ir_rays, "render": self.render,
                         "scene_seed": check_int(scene_seed, "scene_seed", low=0), "seed": self.seed,
                         "urdf": self.robot.urdf_path.name}
        seeds = stream_seeds(seed)
        self.exploration_seed = seeds["exploration"]
        self._camera_gen = torch.Generator().manual_seed(seeds["camera"])
        self._ir_gen = torch.Generator().manual_seed(seeds["ir"])
        self._slip_gen = torch.Generator().manual_seed(seeds["wheel_slip"])
        self._light_rng = np.random.default_rng(seeds["light"])
        self._start_rng = np.random.default_rng(seeds["start"])
        half_cone = self.robot.ir_opening / 2
        self._ray_offsets = np.linspace(-half_cone, half_cone, self.ir_rays) if self.ir_rays > 1 else np.zeros(1)
        self._sensor_xy = self.robot.sensor_positions.detach().cpu().double().numpy()
        self._sensor_dir = self.robot.sensor_directions.detach().cpu().double().numpy()
        self._camera_xyz = self.robot.camera_position.detach().cpu().double().tolist()
        self._rays = (np.repeat(self._sensor_xy[:, 0], self.ir_rays), np.repeat(self._sensor_xy[:, 1], self.ir_rays),
                      np.repeat(self._sensor_dir, self.ir_rays), np.tile(self._ray_offsets, 8))

        self.light_on = True
        # the state in numpy float64: a step's few numbers cost less as numpy and Python floats
        # than as torch tensors (about 5 us per small torch call)
        self._pose = np.zeros(3)
        self._odometry = np.zeros(3)
        self._wheel_rotation = np.zeros(2)  # total wheel rotations (rad) counted
        self._pulses = np.zeros(2)
        self.step_count = 0
        self.n_collisions = 0
        self.last_irradiance: Tensor | None = None
        self._events: list | None = [] if record else None
        self._closed = True  # the PyBullet client's (a replay has none)
        self._open = True  # the world's: False after close()
        self._was_reset = False
        self._replay: Recording | None = None
        self._replay_path = None if replay is None else Path(replay)
        self._cursor = 0
        if replay is not None:
            self._replay = read_recording(replay, world_version=WORLD_VERSION)
            for old, new in RENAMED_SETTINGS.items():  # a recording made before the camera settings were renamed
                if old in self._replay.settings:
                    self._replay.settings[new] = self._replay.settings.pop(old)
            differ = sorted(k for k in set(self.settings) | set(self._replay.settings)
                            if self.settings.get(k) != self._replay.settings.get(k))
            if differ:
                details = ", ".join(f"{k}={self._replay.settings.get(k)!r} (here {self.settings.get(k)!r})" for k in differ)
                raise RecordingError(f"{replay} was recorded with other world settings: {details}")
            return
        import pybullet as p

        self._p = p
        self.client = p.connect(p.DIRECT)
        self._closed = False
        build_scene(p, self.client, scene, scene_seed=scene_seed, half=self.half, wall_height=self.wall_height,
                    wall_thickness=self.wall_thickness, wall_segments=wall_segments, object_center=self.object_center,
                    object_size=self.object_size, object_height=self.object_height, landmarks=landmarks)
        self._robot_id = p.loadURDF(str(self.robot.urdf_path), basePosition=[0, 0, 0], physicsClientId=self.client)
        for link in range(-1, p.getNumJoints(self._robot_id, physicsClientId=self.client)):
            # the robot never stops its own rays (they start on its skin)
            p.setCollisionFilterGroupMask(self._robot_id, link, 0, 0, physicsClientId=self.client)
        vfov = 2 * math.degrees(math.atan(math.tan(math.radians(self.horizontal_fov_deg) / 2)
                                          * self.image_height / self.image_width))
        self._projection = p.computeProjectionMatrixFOV(fov=vfov, aspect=self.image_width / self.image_height,
                                                        nearVal=0.005, farVal=8.0)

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
            x, y = self._start_rng.uniform(-lim, lim, 2)
            if self.obstacle_distance((x, y)) >= clearance:
                return np.array([x, y, self._start_rng.uniform(-math.pi, math.pi)])
        raise RuntimeError("found no free pose in the arena: is the object as large as the arena?")

    # -- the noise-free stream ---------------------------------------------------------------------
    def ir_distances(self, pose) -> np.ndarray:
        """Ray-cast distances (m, ``inf`` for no hit within range) from each IR sensor: ``(8,)``."""
        x, y, th = (float(v) for v in pose)
        c, s = math.cos(th), math.sin(th)
        sensor_x, sensor_y, sensor_dir, offset = self._rays  # per ray, sensor by sensor
        sx = x + c * sensor_x - s * sensor_y
        sy = y + s * sensor_x + c * sensor_y
        angles = th + sensor_dir + offset
        rng = self.robot.ir_range
        starts = np.stack([sx, sy, np.full(sx.size, self.robot.sensor_height)], 1)
        ends = np.stack([sx + rng * np.cos(angles), sy + rng * np.sin(angles), starts[:, 2]], 1)
        hits = self._p.rayTestBatch(starts.tolist(), ends.tolist(), physicsClientId=self.client)
        frac = np.array([h[2] if h[0] >= 0 else np.inf for h in hits]).reshape(8, self.ir_rays)
        return frac.min(axis=1) * rng

    def render_grey(self, pose) -> np.ndarray:
        """The noise-free irradiance image ``(H, W)`` in ``[0, 1]`` (fractions of the sensor's full
        well under full light) at ``pose``, as stored in a recording (uint16 steps of 1/65 280)."""
        p = self._p
        x, y, th = (float(v) for v in pose)
        c, s = math.cos(th), math.sin(th)
        cx, cy, cz = self._camera_xyz
        eye = [x + c * cx - s * cy, y + s * cx + c * cy, cz]
        view = p.computeViewMatrix(eye, [eye[0] + c, eye[1] + s, cz], [0, 0, 1])
        _, _, rgba, _, _ = p.getCameraImage(self.image_width, self.image_height, view, self._projection,
                                            shadow=0, lightDirection=[0.4, 0.6, 1.0], lightAmbientCoeff=0.6,
                                            lightDiffuseCoeff=0.4, lightSpecularCoeff=0.0,
                                            renderer=p.ER_TINY_RENDERER, flags=p.ER_NO_SEGMENTATION_MASK,
                                            physicsClientId=self.client)
        rgb = np.asarray(rgba, dtype=np.float32).reshape(self.image_height, self.image_width, 4)[..., :3]
        grey = (rgb @ np.array([0.299, 0.587, 0.114], dtype=np.float32)) / 255.0
        return np.round(grey * IRRADIANCE_SCALE).astype(np.uint16)

    def _sense(self, kind: int, heading_offset: float, collided: bool) -> KheperaObservation:
        """Take (or replay) the noise-free sample of this event, then apply the sensor models."""
        if self._replay is not None:
            a, i = self._replay.arrays, self._replay.check_event(self._cursor, kind, heading_offset)
            self._cursor += 1
            pose = a["pose"][i].copy()
            odo = a["odometry"][i].copy()
            if kind != OBSERVE:
                self._pose, self._odometry = pose.copy(), odo.copy()
                self.light_on = bool(a["light_on"][i])
            collided = bool(a["collided"][i])
            irradiance_u16 = a["irradiance"][i] if self.render else None
            distances = torch.from_numpy(a["ir_distance"][i].astype(np.float32))
        else:
            pose, odo = self._pose.copy(), self._odometry.copy()
            pose[2] += heading_offset
            odo[2] += heading_offset
            pose_list = pose.tolist()
            irradiance_u16 = self.render_grey(pose_list) if self.render else None
            distances = torch.from_numpy(self.ir_distances(pose_list).astype(np.float32))
            if self._events is not None:
                self._events.append((kind, heading_offset, collided, irradiance_u16, distances.numpy(),
                                     odo, pose, self.light_on))
        image = None
        if irradiance_u16 is not None:
            self.last_irradiance = torch.from_numpy(irradiance_u16.astype(np.float32)) / IRRADIANCE_SCALE
            illumination = 1.0 if self.light_on else self.dark_illumination
            image = self.camera_sensor(self.last_irradiance, illumination, self._camera_gen)
        ir = self.robot.ir_response(distances)
        if self.ir_noise_scale > 0:
            ir = self.robot.ir_noise(ir, self._ir_gen, scale=self.ir_noise_scale)
        return KheperaObservation(image=image, brightness=float(image.mean()) if image is not None else 0.0,
                                  ir=ir, odometry=torch.from_numpy(odo.astype(np.float32)),
                                  pose=torch.from_numpy(pose.astype(np.float32)), light_on=self.light_on,
                                  obstacle_distance=self.obstacle_distance(pose[:2].tolist()), collided=collided)

    def _require(self, method: str, reset: bool = True) -> None:
        """A :class:`~torchgf._checks.WorldStateError` naming ``method`` after :meth:`close`
        (or, with ``reset``, before the first :meth:`reset`)."""
        if not self._open:
            raise WorldStateError(f"KheperaWorld.{method}() after close(): build a new world")
        if reset and not self._was_reset:
            raise WorldStateError(f"KheperaWorld.{method}() before reset(): call reset() first")

    def observe(self, heading_offset: float = 0.0) -> KheperaObservation:
        """What the robot senses now; ``heading_offset`` (rad, finite, within one revolution
        either way) turns it on the spot first (for snapshots in several directions; the odometry
        turns along)."""
        self._require("observe", reset=False)  # before reset: at the built pose (the envs read the image size so)
        if isinstance(heading_offset, torch.Tensor) and heading_offset.numel() == 1:
            heading_offset = heading_offset.item()
        offset = check_number(heading_offset, "heading_offset", low=-MAX_HEADING_OFFSET, high=MAX_HEADING_OFFSET)
        return self._sense(OBSERVE, offset, False)

    # -- acting ------------------------------------------------------------------------------------
    def set_light(self, on: bool) -> None:
        self.light_on = bool(on)

    def reset(self, pose=None) -> KheperaObservation:
        """Put the robot at ``pose`` ``(x, y, theta)`` (default: a random free pose) and calibrate the
        odometry there (a replay starts where the recording did)."""
        self._require("reset", reset=False)
        if pose is not None and self._replay is None:
            try:
                pose = np.array(pose.detach().cpu() if isinstance(pose, torch.Tensor) else pose, dtype=np.float64).reshape(-1)
            except (TypeError, ValueError):
                raise ArgumentTypeError(f"pose must be a finite (x, y, theta) in m, m, rad, got {pose!r}") from None
            if pose.shape != (3,) or not np.isfinite(pose).all():
                raise ValueError(f"pose must be a finite (x, y, theta), got {pose.tolist()}")
            if self.obstacle_distance(pose[:2].tolist()) < 0:
                raise ValueError(f"pose {pose[:2].tolist()} puts the robot inside a wall or the object")
        self._was_reset = True
        self._wheel_rotation = np.zeros(2)
        self._pulses = np.zeros(2)
        self.step_count = 0
        if self._replay is not None:
            return self._sense(RESET, 0.0, False)
        if pose is None:
            pose = self.random_free_pose()
        self._pose = pose.copy()
        self._odometry = pose.copy()
        self._place_robot()
        return self._sense(RESET, 0.0, False)

    def _place_robot(self) -> None:
        x, y, th = self._pose.tolist()
        self._p.resetBasePositionAndOrientation(self._robot_id, [x, y, 0.0], self._p.getQuaternionFromEuler([0, 0, th]),
                                                physicsClientId=self.client)

    def step(self, wheel_speeds) -> KheperaObservation:
        """Drive the wheels at ``wheel_speeds`` ``(2,)`` (left, right; m/s) for ``dt``, then observe.

        The light first switches with probability ``light_switch_probability``.
        """
        self._require("step")
        if isinstance(wheel_speeds, torch.Tensor):
            wheel_speeds = wheel_speeds.detach().cpu()
        try:
            if wheel_speeds is None or isinstance(wheel_speeds, (str, bytes)) or \
                    (wheel_speeds.is_complex() if isinstance(wheel_speeds, torch.Tensor) else np.iscomplexobj(wheel_speeds)):
                raise TypeError("complex speeds")  # numpy would drop the imaginary part
            speeds = np.asarray(wheel_speeds, dtype=np.float64).reshape(-1)
        except (TypeError, ValueError):
            raise ArgumentTypeError(f"wheel_speeds must be two real speeds (left, right) in m/s, got {wheel_speeds!r}") from None
        if speeds.shape != (2,) or not math.isfinite(float(speeds.sum())):
            raise ValueError(f"wheel_speeds must be two finite speeds (left, right) in m/s, got {wheel_speeds}")
        self.step_count += 1
        if self._replay is not None:
            light = self.light_on
            obs = self._sense(STEP, 0.0, False)
            if self.light_switch_probability == 0 and obs.light_on != light:
                raise RecordingError(f"the run diverged from the recording at event {self._cursor - 1}: the light "
                                     f"is {'on' if light else 'off'} here, {'on' if obs.light_on else 'off'} there")
            self.n_collisions += int(obs.collided)
            return obs
        if self.light_switch_probability > 0 and self._light_rng.random() < self.light_switch_probability:
            self.light_on = not self.light_on
        commanded = np.clip(speeds, -self.robot.max_speed, self.robot.max_speed) * self.dt
        slip = torch.randn(2, generator=self._slip_gen, dtype=torch.float64).numpy()
        ground = commanded * (1.0 + self.wheel_slip_std * slip)
        new_pose = self.robot.move(tuple(self._pose.tolist()), tuple(ground.tolist()))
        collided = self.obstacle_distance(new_pose[:2]) < 0
        if collided:  # blocked: the motors stall, nothing moves, the encoders count nothing
            self.n_collisions += 1
        else:
            self._pose = np.array(new_pose)
            self._wheel_rotation += commanded / self.robot.wheel_radius
            pulses = self.robot.encoder_pulses(self._wheel_rotation)
            increments = pulses - self._pulses
            self._pulses = pulses
            self._odometry = np.array(self.robot.move(tuple(self._odometry.tolist()),
                                                      tuple((increments * self.robot.metres_per_pulse).tolist())))
            self._place_robot()
        return self._sense(STEP, 0.0, collided)

    @property
    def pose(self) -> np.ndarray:
        return self._pose.copy()

    @property
    def odometry(self) -> np.ndarray:
        return self._odometry.copy()

    # -- recording ---------------------------------------------------------------------------------
    def save_recording(self, path: str | Path) -> Path:
        """Write the noise-free stream recorded since construction (``record=True``) to ``path``."""
        if self._events is None:
            raise RuntimeError("this world does not record: build it with record=True")
        if self._replay_path is not None and _same_file(path, self._replay_path):
            raise ValueError(f"cannot write the recording to {str(path)!r}: it is the recording this world replays "
                             "(it would be replaced by the replay's own stream)")
        return write_recording(path, recording_from_events(self._events, self.settings, WORLD_VERSION,
                                                           (self.image_height, self.image_width) if self.render else (0, 0)))

    # -- lifetime ----------------------------------------------------------------------------------
    def close(self) -> None:
        """Disconnect from PyBullet (idempotent); the world refuses every later call by name."""
        self._open = False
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

