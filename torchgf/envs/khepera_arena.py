"""``torchgf/KheperaArena-v0``: the Khepera in its arena, as a Gymnasium environment.

A thin layer over :class:`torchgf.sim.KheperaWorld` (Strösslin et al. 2002, section 4): the action
is the two wheel speeds; each step drives them for the world's ``dt`` (0.2 s by default) and
reads the sensors.

Spaces (H x W the world's camera, 48 x 64 by default):

- action: ``Box(-1, 1, (2,))`` float32, the (left, right) wheel speeds as fractions of
  ``max_wheel_speed`` (m/s). An action outside the space, of another shape or not finite is
  refused (ValueError), not clipped.
- observation (``observation="camera"``, the default): ``Dict(camera=(H, W) uint8, ir=(8,)
  float32 in [0, 1023], odometry=(3,) float32)``: the grey frame after the illumination and the
  camera's noise (the world's 8-bit levels), the eight IR readings, and the dead-reckoned pose
  ``(x, y, theta)`` (m, m, rad in [-pi, pi]; x and y clipped to +-10 m, the space's bounds).
  ``observation="ir"``: ``Dict(ir, odometry)`` only: the world renders no frame (the frame is
  most of a step's cost: 3.1 ms of 3.4 ms CPU here), ``info["brightness"]`` is 0.
- info: the ground truth: ``pose`` (3,) the true pose, ``light_on``, ``brightness`` (the frame's
  mean in [0, 1]), ``obstacle_distance`` (m, from the body's edge), ``collided`` (the last move
  was refused by a wall or the object), ``time`` (s, simulated since the reset).

No task reward: the reward is always 0 and an episode never terminates (a plain simulator; the
registered id truncates after 1000 steps). ``torchgf/KheperaArenaIR-v0`` is the ``"ir"``
observation; its ``gymnasium.make_vec`` is :class:`~torchgf.envs.khepera_vector.KheperaArenaVectorEnv`
(every robot in one PyBullet client).

A call after ``close()``, or a step before the first ``reset()``, is refused (RuntimeError).
"""

from __future__ import annotations

import math

import gymnasium
import numpy as np
import torch
from gymnasium import spaces

from torchgf.envs.common import (MAX_RENDER_SIDE, ClosesWorld, HumanWindow, check_action, check_int_argument,
                                 check_number_argument, check_reset_options, check_world_kwargs, one_torch_thread,
                                 render_modes_here, world_seed)

__all__ = ["KheperaArenaEnv"]

_RESET_OPTIONS = {"pose", "light_on"}
OBSERVATIONS = ("camera", "ir")
#: odometry's x and y bounds, m: 12 arena diagonals, beyond any dead-reckoning drift
ODOMETRY_LIMIT_M = 10.0


def observation_space(observation: str, camera_shape: tuple[int, int] | None, max_reading: float) -> spaces.Dict:
    """The observation space of ``observation`` (``"camera"``: with the ``camera_shape`` ``(H, W)``
    uint8 frame; ``"ir"``: the IR readings and the odometry only)."""
    entries = {} if observation == "ir" else {"camera": spaces.Box(0, 255, camera_shape, np.uint8)}
    entries["ir"] = spaces.Box(0.0, float(max_reading), (8,), np.float32)
    entries["odometry"] = spaces.Box(np.array([-ODOMETRY_LIMIT_M, -ODOMETRY_LIMIT_M, -math.pi], np.float32),
                                     np.array([ODOMETRY_LIMIT_M, ODOMETRY_LIMIT_M, math.pi], np.float32), (3,), np.float32)
    return spaces.Dict(entries)


def odometry_observation(odometry) -> np.ndarray:
    """The odometry ``(..., 3)`` as float32 inside the space (x, y clipped to +-10 m)."""
    out = np.asarray(odometry, dtype=np.float32).copy()
    np.clip(out[..., :2], -ODOMETRY_LIMIT_M, ODOMETRY_LIMIT_M, out=out[..., :2])
    return out


class KheperaArenaEnv(ClosesWorld, gymnasium.Env):
    """The Khepera arena behind the Gymnasium API.

    Args:
        render_mode: None, ``"rgb_array"`` (:meth:`render` returns a top view of the arena with
            the robot, ``(render_size, render_size, 3)`` uint8) or ``"human"`` (that view in a
            matplotlib window; refused with a RuntimeError where no display exists).
        observation: ``"camera"`` (the frame, the IR readings and the odometry) or ``"ir"`` (the
            IR readings and the odometry; no frame is rendered).
        world_kwargs: keyword arguments of :class:`torchgf.sim.KheperaWorld` (its settings pass
            through unchanged; ``seed`` is the environment's: pass it to :meth:`reset`;
            ``render`` is set by ``observation``).
        max_wheel_speed: the wheel speed of action 1, m/s: 0.1 m/s is the top of the speeds
            Khepera experiments drive at (20..100 mm/s; the robot itself reaches 1 m/s).
        render_size: the top view's side, px (16 .. 4096).

    Attributes:
        world: the :class:`~torchgf.sim.KheperaWorld` (rebuilt at each seeded reset, so that the
            seed fixes every noise stream it has).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 5}

    @one_torch_thread
    def __init__(self, render_mode: str | None = None, *, observation: str = "camera", world_kwargs: dict | None = None,
                 max_wheel_speed: float = 0.1, render_size: int = 240) -> None:
        if render_mode is not None and render_mode not in type(self).metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {type(self).metadata['render_modes']} or None, got {render_mode!r}")
        self.observation = check_observation(observation)
        self.world_kwargs = world_kwargs_for(world_kwargs, self.observation)
        self.max_wheel_speed = check_number_argument(max_wheel_speed, "max_wheel_speed", low=0.0, high=math.inf, unit="m/s")
        self.render_size = check_int_argument(render_size, "render_size", low=16, high=MAX_RENDER_SIDE)
        self.render_mode = render_mode
        self.world = None
        self._seeded = False
        self._window = HumanWindow("torchgf/KheperaArena-v0", type(self).metadata["render_fps"]) if render_mode == "human" else None
        self._build_world(0)
        modes = render_modes_here(type(self).metadata["render_modes"])  # "human" only where it can work
        self.metadata = {**type(self).metadata, "render_modes": modes, "render_fps": 1.0 / self.world.dt}

        if self.max_wheel_speed > self.world.robot.max_speed:
            raise ValueError(f"max_wheel_speed must not exceed the robot's {self.world.robot.max_speed} m/s, "
                             f"got {max_wheel_speed}")
        # the camera's size, whatever sets it
        camera_shape = (self.world.image_height, self.world.image_width) if self.observation == "camera" else None
        self.observation_space = observation_space(self.observation, camera_shape, self.world.robot.max_reading)
        self.action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)

    def _build_world(self, seed: int) -> None:
        from torchgf.sim.khepera.world import KheperaWorld

        if self.world is not None:
            self.world.close()
            self.world = None
        self.world = KheperaWorld(**self.world_kwargs, seed=seed)

    # -- the Gymnasium API --------------------------------------------------------------------
    @one_torch_thread
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode: the robot at a random free pose (``options["pose"]``: ``(x, y,
        theta)`` m, m, rad), odometry calibrated there, the light on (``options["light_on"]``:
        False starts in the dark). A seed rebuilds the world with a seed drawn from it (the
        same seed, the same episode, bit for bit)."""
        self._check_open("reset")
        super().reset(seed=seed)
        options = check_reset_options(options, _RESET_OPTIONS)
        light_on = reset_light_on(options)
        if seed is not None or not self._seeded:
            self._build_world(world_seed(self.np_random))
            self._seeded = True
        self.world.set_light(bool(light_on))
        pose = options.get("pose")
        if pose is not None:  # the heading wrapped to [-pi, pi], as the odometry reports it
            pose = np.array(pose, dtype=np.float64).reshape(-1)
            if pose.shape == (3,):
                pose[2] = math.atan2(math.sin(pose[2]), math.cos(pose[2]))
        reading = self.world.reset(pose)  # the world checks the pose: finite, free
        self._was_reset = True
        if self._window is not None:
            self._window.show(self._top_view())
        return self._observation(reading), self._info(reading)

    @one_torch_thread
    def step(self, action):
        self._check_open("step", needs_reset=True)
        a = check_action(action, self.action_space)
        reading = self.world.step(torch.from_numpy(a * self.max_wheel_speed))
        if self._window is not None:
            self._window.show(self._top_view())
        return self._observation(reading), 0.0, False, False, self._info(reading)

    def _observation(self, reading) -> dict:
        observation = {} if self.observation == "ir" else {"camera": np.rint(reading.image.numpy() * 255.0).astype(np.uint8)}
        observation["ir"] = reading.ir.numpy().astype(np.float32, copy=True)
        observation["odometry"] = odometry_observation(reading.odometry.numpy())
        return observation

    def _info(self, reading) -> dict:
        return {
            "pose": reading.pose.numpy().astype(np.float64),
            "light_on": bool(reading.light_on),
            "brightness": float(reading.brightness),
            "obstacle_distance": float(reading.obstacle_distance),
            "collided": bool(reading.collided),
            "time": self.world.step_count * self.world.dt,
        }

    def _top_view(self) -> np.ndarray:
        import pybullet

        world, size = self.world, self.render_size
        fov = 50.0
        height = (world.arena_size / 2 + 0.1) / math.tan(math.radians(fov / 2))  # the arena and 10 cm around it
        view = pybullet.computeViewMatrix([0.0, 0.0, height], [0.0, 0.0, 0.0], [0.0, 1.0, 0.0])
        projection = pybullet.computeProjectionMatrixFOV(fov=fov, aspect=1.0, nearVal=0.05, farVal=height + 1.0)
        _, _, rgba, _, _ = pybullet.getCameraImage(
            size, size, view, projection, shadow=0, lightDirection=[0.4, 0.6, 1.0], renderer=pybullet.ER_TINY_RENDERER,
            flags=pybullet.ER_NO_SEGMENTATION_MASK, physicsClientId=world.client)
        return np.asarray(rgba, dtype=np.uint8).reshape(size, size, 4)[..., :3].copy()

    @one_torch_thread
    def render(self):
        """``rgb_array``: a top view of the arena and the robot, ``(render_size, render_size, 3)``
        uint8; ``human``: None (the window shows each step); None: None."""
        self._check_open("render")
        if self.render_mode == "rgb_array":
            return self._top_view()
        return None


def check_observation(observation) -> str:
    if not isinstance(observation, str):
        raise TypeError(f"observation must be one of {OBSERVATIONS}, got {type(observation).__name__} {observation!r}")
    if observation not in OBSERVATIONS:
        raise ValueError(f"observation must be one of {OBSERVATIONS}, got {observation!r}")
    return observation


def reset_light_on(options: dict) -> bool:
    """``options["light_on"]`` (True when absent), refused unless a bool."""
    light_on = options.get("light_on", True)
    if not isinstance(light_on, (bool, np.bool_)):
        raise ValueError(f"options['light_on'] must be True or False, got {light_on!r}")
    return bool(light_on)


def world_kwargs_for(world_kwargs, observation: str) -> dict:
    """``world_kwargs`` (a dict or None) checked, with ``render`` set by ``observation``."""
    world_kwargs = check_world_kwargs(world_kwargs, "KheperaWorld")
    render = observation == "camera"
    if "render" in world_kwargs and world_kwargs["render"] is not render:
        raise ValueError(f"world_kwargs['render'] is set by observation={observation!r} (render={render}), "
                         f"got {world_kwargs['render']!r}")
    world_kwargs["render"] = render
    return world_kwargs
