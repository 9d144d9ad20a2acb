"""``gymnasium.make_vec("torchgf/KheperaArenaIR-v0", N)``: N Khepera robots in one arena, one
PyBullet client, stepped together.

A native :class:`gymnasium.vector.VectorEnv` of N :class:`~torchgf.envs.KheperaArenaEnv` with
``observation="ir"``: each robot is the one a single environment simulates (its own random
streams, drawn from its own seed as a single environment draws them), and the N robots share one
scene. The robots do not see one another (a robot's body never stops an IR ray, in a single
environment either), so they are N independent episodes; what is shared is the work: the 8 x
``ir_rays`` rays of every robot go to PyBullet in one ``rayTestBatch``, and the kinematics, the
IR response and its noise run as (N, ...) numpy arrays. Only the draws from each robot's random
streams stay per robot (a few microseconds each).

Why IR only: a camera frame costs about 3 ms of TinyRenderer time whichever client renders it,
and in a shared scene each robot would see the others, which a single environment never shows.

Spaces: ``single_observation_space`` is the single environment's ``Dict(ir=(8,), odometry=(3,))``,
``observation_space`` its batch (``ir`` ``(N, 8)``, ``odometry`` ``(N, 3)``); the action is
``(N, 2)`` wheel speeds in [-1, 1] (fractions of ``max_wheel_speed``), refused (not clipped)
outside the space. Rewards are 0, nothing terminates; with ``max_episode_steps`` a robot is
truncated after that many steps and reset at its next step (``AutoresetMode.NEXT_STEP``, as
Gymnasium's ``SyncVectorEnv`` of the registered id does). ``info`` holds the single environment's
keys as (N, ...) arrays, each with its ``_key`` mask.

Seeding follows ``SyncVectorEnv``: ``reset(seed=s)`` seeds robot i with ``s + i``; a list gives
each robot its seed; robot i then runs the episode a single environment runs after
``reset(seed=seeds[i])`` with the same actions, bit for bit (tests/test_envs.py checks it).
"""

from __future__ import annotations

import math

import numpy as np
import torch
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space
from gymnasium import spaces

from torchgf.envs.common import (check_action, check_int_argument, check_number_argument, check_reset_options,
                                 one_torch_thread, world_seed)
from torchgf.envs.khepera_arena import (check_observation, observation_space, odometry_observation, reset_light_on,
                                        world_kwargs_for)

__all__ = ["KheperaArenaVectorEnv", "MAX_NUM_ENVS"]

#: The most robots one vector environment steps: 4096 robots of 24 rays are 98 304 rays a step
#: (about 0.3 s), a batch well past any use we know.
MAX_NUM_ENVS = 4096
#: PyBullet refuses a rayTestBatch of more rays than this (MAX_RAY_INTERSECTION_BATCH_SIZE)
_RAY_BATCH = 16384
_RESET_OPTIONS = {"pose", "light_on"}
#: m added around a shape's bounding box (which already holds Bullet's collision margin)
_BOX_SLACK = 1e-3


class KheperaArenaVectorEnv(VectorEnv):
    """N Khepera robots with IR and odometry in one arena (one PyBullet client).

    Args:
        num_envs: N, the number of robots (1 .. 4096).
        observation: ``"ir"`` (the only observation this vector environment has; see the module).
        world_kwargs: keyword arguments of :class:`torchgf.sim.KheperaWorld` (as for the single
            environment; ``seed`` is refused, ``render`` is False).
        max_wheel_speed: the wheel speed of action 1, m/s.
        max_episode_steps: truncate each robot's episode after this many steps (None: never).
        render_mode: None (this environment renders nothing).

    Attributes:
        world: the :class:`~torchgf.sim.KheperaWorld` that holds the scene (its geometry and
            client; the robots' states are this environment's).
    """

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    @one_torch_thread
    def __init__(self, num_envs: int, *, observation: str = "ir", world_kwargs: dict | None = None,
                 max_wheel_speed: float = 0.1, max_episode_steps: int | None = None, render_mode: str | None = None) -> None:
        from torchgf.sim.khepera.random_streams import stream_seeds
        from torchgf.sim.khepera.world import KheperaWorld

        self.num_envs = check_int_argument(num_envs, "num_envs", low=1, high=MAX_NUM_ENVS)
        if check_observation(observation) != "ir":
            raise ValueError(f"observation must be 'ir' for the vector environment (the camera frames would not "
                             f"batch, and each robot would see the others), got {observation!r}")
        if render_mode is not None:
            raise ValueError(f"render_mode must be None (this vector environment renders nothing), got {render_mode!r}")
        if max_episode_steps is not None:
            max_episode_steps = check_int_argument(max_episode_steps, "max_episode_steps", low=1, high=2**62)
        self.observation = observation
        self.render_mode = None
        self.world_kwargs = world_kwargs_for(world_kwargs, observation)
        self.max_wheel_speed = check_number_argument(max_wheel_speed, "max_wheel_speed", low=0.0, high=math.inf, unit="m/s")
        self.max_episode_steps = max_episode_steps
        self._stream_seeds = stream_seeds
        self.closed = False
        self.world = KheperaWorld(**self.world_kwargs, seed=0)
        robot = self.world.robot
        if self.max_wheel_speed > robot.max_speed:
            self.world.close()
            raise ValueError(f"max_wheel_speed must not exceed the robot's {robot.max_speed} m/s, got {max_wheel_speed}")
        self.metadata = {**type(self).metadata, "render_fps": 1.0 / self.world.dt}
        self.single_observation_space = observation_space("ir", None, robot.max_reading)
        self.single_action_space = spaces.Box(-1.0, 1.0, (2,), np.float32)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

        # the IR rays in the robot's frame, sensor by sensor (as KheperaWorld casts them)
        rays = self.world.ir_rays
        half_cone = robot.ir_opening / 2
        offsets = np.linspace(-half_cone, half_cone, rays) if rays > 1 else np.zeros(1)
        sensor_xy = robot.sensor_positions.detach().cpu().double().numpy()
        sensor_dir = robot.sensor_directions.detach().cpu().double().numpy()
        self._ray_x = np.repeat(sensor_xy[:, 0], rays)
        self._ray_y = np.repeat(sensor_xy[:, 1], rays)
        self._ray_angle = np.repeat(sensor_dir, rays)
        self._ray_offset = np.tile(offsets, 8)
        # the farthest a ray reaches from the robot's centre, m
        self._reach = float(np.hypot(sensor_xy[:, 0], sensor_xy[:, 1]).max()) + robot.ir_range + _BOX_SLACK
        # the shapes a ray can reach from inside the arena
        self._box_low, self._box_high = _boxes_at_height(self.world.client, robot.sensor_height,
                                                         self.world.half + self._reach)

        n = self.num_envs
        self._rngs: list[np.random.Generator | None] = [None] * n  # each robot's env-level generator
        self._ir_gens: list[torch.Generator] = [torch.Generator() for _ in range(n)]
        self._slip_gens: list[torch.Generator] = [torch.Generator() for _ in range(n)]
        self._light_rngs: list[np.random.Generator | None] = [None] * n
        self._start_rngs: list[np.random.Generator | None] = [None] * n
        self._pose = np.zeros((n, 3))
        self._odometry = np.zeros((n, 3))
        self._obstacle = np.zeros(n)  # the distance from each body's edge to the nearest obstacle, m
        self._wheel_rotation = np.zeros((n, 2))
        self._pulses = np.zeros((n, 2))
        self._light_on = np.ones(n, dtype=bool)
        self._steps = np.zeros(n, dtype=np.int64)
        self._collided = np.zeros(n, dtype=bool)
        self._needs_reset = np.zeros(n, dtype=bool)  # truncated at the last step: reset at this one
        self._was_reset = False

    # -- the robots' random streams ---------------------------------------------------------------
    def _seed_robot(self, i: int, seed: int | None) -> None:
        """What ``KheperaArenaEnv.reset(seed=seed)`` does to its world's streams, for robot i."""
        if seed is not None or self._rngs[i] is None:
            self._rngs[i] = seeding.np_random(seed)[0]
            seeds = self._stream_seeds(world_seed(self._rngs[i]))
            self._ir_gens[i].manual_seed(seeds["ir"])
            self._slip_gens[i].manual_seed(seeds["wheel_slip"])
            self._light_rngs[i] = np.random.default_rng(seeds["light"])
            self._start_rngs[i] = np.random.default_rng(seeds["start"])
            self._light_on[i] = True

    def _random_free_pose(self, i: int, clearance: float = 0.02) -> np.ndarray:
        """:meth:`KheperaWorld.random_free_pose` from robot i's start stream (the same draws)."""
        world, rng = self.world, self._start_rngs[i]
        lim = world.half - world.robot.body_radius - clearance
        for _ in range(10000):
            x, y = rng.uniform(-lim, lim, 2)
            if world.obstacle_distance((x, y)) >= clearance:
                return np.array([x, y, rng.uniform(-math.pi, math.pi)])
        raise RuntimeError("found no free pose in the arena: is the object as large as the arena?")

    def _reset_robot(self, i: int, light_on: bool, pose) -> None:
        self._light_on[i] = light_on
        if pose is None:
            pose = self._random_free_pose(i)
        else:
            pose = np.array(pose, dtype=np.float64).reshape(-1)
            if pose.shape == (3,):
                pose[2] = math.atan2(math.sin(pose[2]), math.cos(pose[2]))
            if pose.shape != (3,) or not np.isfinite(pose).all():
                raise ValueError(f"options['pose'] must hold finite (x, y, theta) poses, got {pose.tolist()}")
            if self.world.obstacle_distance(pose[:2].tolist()) < 0:
                raise ValueError(f"options['pose'] {pose[:2].tolist()} puts robot {i} inside a wall or the object")
        self._pose[i] = pose
        self._obstacle[i] = self.world.obstacle_distance(pose[:2].tolist())
        self._odometry[i] = pose
        self._wheel_rotation[i] = 0.0
        self._pulses[i] = 0.0
        self._steps[i] = 0
        self._collided[i] = False
        self._needs_reset[i] = False

    # -- the Gymnasium API ------------------------------------------------------------------------
    @one_torch_thread
    def reset(self, *, seed: int | list | None = None, options: dict | None = None):
        """Start every robot's episode (see the module for ``seed``). ``options``: ``light_on``
        (True or False, every robot) and ``pose`` (``(N, 3)`` poses, or one ``(3,)`` for all)."""
        self._check_open("reset")
        n = self.num_envs
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, (int, np.integer)) and not isinstance(seed, (bool, np.bool_)):
            seeds = [int(seed) + i for i in range(n)]
        elif isinstance(seed, (list, tuple)) and len(seed) == n:
            seeds = list(seed)
        else:
            raise TypeError(f"seed must be None, an int or a list of {n} seeds (int or None), got {seed!r}")
        options = check_reset_options(options, _RESET_OPTIONS)
        light_on = reset_light_on(options)
        poses = options.get("pose")
        if poses is not None:
            poses = np.asarray(poses, dtype=np.float64)
            poses = np.broadcast_to(poses, (n, 3)) if poses.shape == (3,) else poses
            if poses.shape != (n, 3):
                raise ValueError(f"options['pose'] must have shape ({n}, 3) or (3,), got {poses.shape}")
        for i, s in enumerate(seeds):
            if s is not None and (isinstance(s, bool) or not isinstance(s, (int, np.integer)) or s < 0):
                raise TypeError(f"seed[{i}] must be a non-negative int or None, got {s!r}")
            self._seed_robot(i, None if s is None else int(s))
            self._reset_robot(i, bool(light_on), None if poses is None else poses[i])
        self._was_reset = True
        return self._observe(), self._infos()

    @one_torch_thread
    def step(self, actions):
        self._check_open("step")
        if not self._was_reset:
            raise RuntimeError(f"{type(self).__name__}.step() before reset(): call reset() first")
        a = check_action(actions, self.action_space)
        world, robot = self.world, self.world.robot
        n = self.num_envs
        resetting = self._needs_reset.copy()
        for i in np.flatnonzero(resetting):  # NEXT_STEP autoreset: this step's action is ignored
            self._reset_robot(i, True, None)
        moving = ~resetting
        speeds = a * self.max_wheel_speed
        self._steps[moving] += 1
        if world.light_switch_probability > 0:
            for i in np.flatnonzero(moving):
                if self._light_rngs[i].random() < world.light_switch_probability:
                    self._light_on[i] = not self._light_on[i]
        commanded = np.clip(speeds, -robot.max_speed, robot.max_speed) * world.dt
        slip = np.zeros((n, 2))
        index = np.flatnonzero(moving)
        if len(index):
            slip[index] = torch.stack([torch.randn(2, generator=self._slip_gens[i], dtype=torch.float64)
                                       for i in index.tolist()]).numpy()
        ground = commanded * (1.0 + world.wheel_slip_std * slip)
        new_pose = _move(self._pose, ground, robot.wheel_base)
        distance = np.array([world.obstacle_distance(p[:2]) for p in new_pose.tolist()])
        collided = distance < 0
        self._collided = collided & moving
        free = moving & ~collided
        self._pose[free] = new_pose[free]
        self._obstacle[free] = distance[free]
        self._wheel_rotation[free] += commanded[free] / robot.wheel_radius
        pulses = robot.encoder_pulses(self._wheel_rotation[free])
        increments = pulses - self._pulses[free]
        self._pulses[free] = pulses
        self._odometry[free] = _move(self._odometry[free], increments * robot.metres_per_pulse, robot.wheel_base)
        observations = self._observe()
        infos = self._infos()
        rewards = np.zeros(n)
        terminations = np.zeros(n, dtype=bool)
        truncations = np.zeros(n, dtype=bool)
        if self.max_episode_steps is not None:
            truncations = moving & (self._steps >= self.max_episode_steps)
            self._needs_reset = truncations.copy()
        return observations, rewards, terminations, truncations, infos

    def _observe(self) -> dict:
        """The observations of every robot (each draws its IR noise once a step, a robot reset at
        this step at its reset, as a single environment does)."""
        world, robot = self.world, self.world.robot
        distances = torch.from_numpy(self._ir_distances(self._pose).astype(np.float32))
        ir = robot.ir_response(distances)
        if world.ir_noise_scale > 0:
            u = torch.stack([torch.rand(8, generator=g, dtype=ir.dtype) for g in self._ir_gens])
            ir = robot.ir_noise(ir, scale=world.ir_noise_scale, uniform=u)
        return {"ir": ir.numpy().astype(np.float32, copy=True), "odometry": odometry_observation(self._odometry)}

    def _ir_distances(self, poses: np.ndarray) -> np.ndarray:
        """:meth:`KheperaWorld.ir_distances` of every pose ``(N, 3)`` in one batch: ``(N, 8)`` m."""
        import pybullet

        world, robot = self.world, self.world.robot
        x, y, th = (poses[:, k:k + 1] for k in range(3))
        c = np.array([[math.cos(v)] for v in th[:, 0].tolist()])
        s = np.array([[math.sin(v)] for v in th[:, 0].tolist()])
        sx = x + c * self._ray_x - s * self._ray_y
        sy = y + s * self._ray_x + c * self._ray_y
        angles = th + self._ray_angle + self._ray_offset
        rng = robot.ir_range
        z = np.full(sx.shape, robot.sensor_height)
        starts = np.stack([sx, sy, z], -1).reshape(-1, 3)
        ends = np.stack([sx + rng * np.cos(angles), sy + rng * np.sin(angles), z], -1).reshape(-1, 3)
        # a robot whose rays' reach (a square of half side _reach around it) overlaps no shape's
        # bounding box at the sensors' height casts no ray that can hit: only the others go to
        # PyBullet (most robots away from the walls)
        centre = poses[:, None, :2]
        near = ((centre - self._reach <= self._box_high) & (centre + self._reach >= self._box_low)).all(-1).any(-1)
        rays = (np.flatnonzero(near)[:, None] * sx.shape[1] + np.arange(sx.shape[1])).reshape(-1)
        fractions = np.full(len(starts), np.inf)
        for k in range(0, len(rays), _RAY_BATCH):
            chunk = rays[k:k + _RAY_BATCH]
            hits = pybullet.rayTestBatch(starts[chunk].tolist(), ends[chunk].tolist(), physicsClientId=world.client)
            fractions[chunk] = [h[2] if h[0] >= 0 else np.inf for h in hits]
        return fractions.reshape(self.num_envs, 8, -1).min(axis=2) * rng

    def _infos(self) -> dict:
        n, dt = self.num_envs, self.world.dt
        infos = {"pose": self._pose.astype(np.float32).astype(np.float64), "light_on": self._light_on.copy(),
                 "brightness": np.zeros(n), "obstacle_distance": self._obstacle.copy(), "collided": self._collided.copy(),
                 "time": self._steps * dt}
        for key in list(infos):
            infos[f"_{key}"] = np.ones(n, dtype=bool)
        return infos

    def _check_open(self, method: str) -> None:
        if self.closed:
            raise RuntimeError(f"{type(self).__name__}.{method}() after close(): the PyBullet client is released; "
                               "build a new environment")

    @one_torch_thread
    def close_extras(self, **kwargs) -> None:
        if self.world is not None:
            self.world.close()
            self.world = None

    def __repr__(self) -> str:
        return f"KheperaArenaVectorEnv(num_envs={self.num_envs})"


def _boxes_at_height(client: int, z: float, half: float) -> tuple[np.ndarray, np.ndarray]:
    """The (x, y) bounding boxes ``(K, 2)`` low and high of every shape of the scene whose box
    reaches the height ``z`` (m) and the square ``[-half, half]^2``: the only shapes a horizontal
    ray at ``z`` inside that square can hit (the scene is static; the world's own robot body is
    among them, harmlessly: it stops no ray)."""
    import pybullet

    low, high = [], []
    for b in range(pybullet.getNumBodies(physicsClientId=client)):
        body = pybullet.getBodyUniqueId(b, physicsClientId=client)
        for link in range(-1, pybullet.getNumJoints(body, physicsClientId=client)):
            lo, hi = pybullet.getAABB(body, link, physicsClientId=client)
            if lo[2] - _BOX_SLACK <= z <= hi[2] + _BOX_SLACK and max(lo[0], lo[1]) <= half and min(hi[0], hi[1]) >= -half:
                low.append(lo[:2])
                high.append(hi[:2])
    return np.array(low, dtype=np.float64).reshape(-1, 2), np.array(high, dtype=np.float64).reshape(-1, 2)


def _move(poses: np.ndarray, distances: np.ndarray, wheel_base: float) -> np.ndarray:
    """:meth:`Khepera.move` of every pose ``(N, 3)`` by its wheel travels ``(N, 2)`` (m): the same
    operations in the same order, the sines and cosines from torch as there (torch's float64
    kernels give the same bits for one pose and for a batch; tests/test_envs.py checks it against
    single environments), the heading wrapped by ``math.atan2`` as there."""
    out = np.empty_like(poses)
    if len(poses) == 0:
        return out
    theta = poses[:, 2]
    left, right = distances[:, 0], distances[:, 1]
    ds = (left + right) / 2
    dtheta = (right - left) / wheel_base
    half = dtheta / 2
    sin_half, sin_mid, sin_new = torch.sin(torch.from_numpy(np.stack([half, theta + half, theta + dtheta]))).numpy()
    cos_mid, cos_new = torch.cos(torch.from_numpy(np.stack([theta + half, theta + dtheta]))).numpy()
    small = np.abs(half) < 1e-6
    ratio = np.divide(sin_half, half, out=np.ones_like(half), where=~small)
    chord = ds * np.where(small, 1 - half * half / 6, ratio)
    out[:, 0] = poses[:, 0] + chord * cos_mid
    out[:, 1] = poses[:, 1] + chord * sin_mid
    out[:, 2] = [math.atan2(a, b) for a, b in zip(sin_new.tolist(), cos_new.tolist())]
    return out
