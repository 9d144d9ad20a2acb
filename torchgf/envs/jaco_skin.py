"""``torchgf/JacoSkin-v0``: the JACO arm with its skin before a fixed camera, as a Gymnasium environment.

A thin layer over :class:`torchgf.sim.JacoSkinWorld` (Pugach et al. 2019, 2.1): the action sets
the velocity of the one-joint protocol's moving joint (and, with ``target_control=True``, of the
coloured target); each step advances the world by ``dt`` and reads its sensors at their own rates
(camera 30 Hz, skin 40 Hz, proprioception every step).

Spaces (T taxels, H x W camera pixels, both from the world's settings):

- action: ``Box(-1, 1, (1,))`` float32, the joint's velocity as a fraction of
  ``max_joint_speed_deg`` (deg/s); with ``target_control`` ``Box(-1, 1, (4,))``, then the target's
  velocity ``(vx, vy, vz)`` as fractions of ``max_target_speed`` (m/s, world frame). An action
  outside the space, of another shape or not finite is refused (ValueError), not clipped.
- observation: ``Dict(camera=(H, W, 3) uint8, skin=(T,) float32 in [0, 1],
  joint_angles=(6,) float32 rad, arm_angle_deg=(1,) float32)``: the frame and the skin reading
  are those the world holds between its sensors' ticks; ``arm_angle_deg`` is the protocol angle
  read by proprioception (what :class:`torchgf.models.BodySchema` takes).
- info: the ground truth: ``target_distance`` (m, the gap between the target's surface and the
  skin sleeve's, from PyBullet's collision detection; negative when pressing), ``touching``
  (the gap within the skin's contact tolerance), ``target_position`` (3,) m, ``target_pixel``
  (2,) px, ``arm_angle_deg`` (the true protocol angle), ``time`` (s, simulated), ``new_frame``,
  ``new_skin``; with ``silhouettes=True`` also ``arm_silhouette``, ``skin_silhouette`` and
  ``target_silhouette``, ``(H, W)`` bool from the renderer's segmentation mask (one extra render
  per step).

Reward (``reward="touch"``, the default): 1 at the step where the target touches the skin, which
ends the episode (``terminated``); the reset puts the target where the sleeve touches it at some
angle of the sweep, the arm elsewhere. ``reward=None`` makes a plain simulator (reward 0, never
terminated).
"""

from __future__ import annotations

import math

import gymnasium
import numpy as np
import torch
from gymnasium import spaces

from torchgf.envs.common import (ClosesWorld, HumanWindow, check_action, check_number_argument, check_reset_options,
                                 check_world_kwargs, one_torch_thread, render_modes_here, world_seed)

__all__ = ["JacoSkinEnv"]

_RESET_OPTIONS = {"arm_angle_deg", "target_position"}


class JacoSkinEnv(ClosesWorld, gymnasium.Env):
    """The JACO-with-skin world behind the Gymnasium API.

    Args:
        render_mode: None, ``"rgb_array"`` (:meth:`render` returns the camera's latest frame,
            ``(H, W, 3)`` uint8: the fixed camera is itself the third-person view of the arm) or
            ``"human"`` (that frame in a matplotlib window; refused with a RuntimeError where no
            display exists).
        world_kwargs: keyword arguments of :class:`torchgf.sim.JacoSkinWorld` (its settings pass
            through unchanged; ``seed`` is the environment's: pass it to :meth:`reset`).
        dt: the step, s; 1/30 s, the camera's frame period, gives one new frame per step.
        max_joint_speed_deg: the joint velocity of action 1, deg/s: 36 deg/s is JACO2's limit
            for joint 2 (0.6283 rad/s, Kinova's description of the arm).
        target_control: the action also moves the target.
        max_target_speed: the target's speed along each axis at action 1, m/s: 0.1 m/s is
            3.3 mm per 1/30 s frame, under half a pixel at the camera's 1.25 m (7.6 mm/px), so
            the target moves smoothly from frame to frame.
        target_box_m: with ``target_control``, the target's centre stays within this distance
            of the shoulder along each world axis, and above the floor (m): 0.5 m holds the
            upper arm's whole sweep (the sleeve is on the 0.41 m upper arm).
        reward: ``"touch"`` (see the module's docstring) or None.
        silhouettes: add the true silhouettes to ``info`` at every step.

    Attributes:
        world: the :class:`~torchgf.sim.JacoSkinWorld` (rebuilt at each seeded reset, so that
            the seed fixes every noise stream it has).
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 30}

    @one_torch_thread
    def __init__(self, render_mode: str | None = None, *, world_kwargs: dict | None = None, dt: float = 1.0 / 30.0,
                 max_joint_speed_deg: float = 36.0, target_control: bool = False, max_target_speed: float = 0.1,
                 target_box_m: float = 0.5, reward: str | None = "touch", silhouettes: bool = False) -> None:
        if render_mode is not None and render_mode not in type(self).metadata["render_modes"]:
            raise ValueError(f"render_mode must be one of {type(self).metadata['render_modes']} or None, got {render_mode!r}")
        world_kwargs = check_world_kwargs(world_kwargs, "JacoSkinWorld")
        # dt up to 10 s; speeds and the box well past any arm's (JACO2: 36 deg/s, a 0.9 m reach)
        self.dt = check_number_argument(dt, "dt", low=0.0, high=10.0, unit="s")
        self.max_joint_speed_deg = check_number_argument(max_joint_speed_deg, "max_joint_speed_deg", low=0.0,
                                                         high=3600.0, unit="deg/s")
        self.max_target_speed = check_number_argument(max_target_speed, "max_target_speed", low=0.0, high=100.0, unit="m/s")
        self.target_box_m = check_number_argument(target_box_m, "target_box_m", low=0.0, high=100.0, unit="m")
        if reward not in ("touch", None):
            raise ValueError(f"reward must be 'touch' or None, got {reward!r}")
        for name, value in (("target_control", target_control), ("silhouettes", silhouettes)):
            if not isinstance(value, (bool, np.bool_)):
                raise TypeError(f"{name} must be True or False, got {type(value).__name__} {value!r}")
        self.render_mode = render_mode
        self.target_control = bool(target_control)
        self.reward_kind = reward
        self.silhouettes = bool(silhouettes)
        self.world_kwargs = world_kwargs
        # "human" only where it can work, so that check_env and users see the modes that run here
        modes = render_modes_here(type(self).metadata["render_modes"])
        self.metadata = {**type(self).metadata, "render_modes": modes, "render_fps": 1.0 / self.dt}
        self._window = HumanWindow("torchgf/JacoSkin-v0", 1.0 / self.dt) if render_mode == "human" else None
        self.world = None
        self._seeded = False
        self._build_world(0)

        height, width = self.world.image_size
        protocol = self.world.arm.protocol
        self.sweep_deg = float(protocol.sweep_deg)
        self.observation_space = spaces.Dict({
            "camera": spaces.Box(0, 255, (height, width, 3), np.uint8),
            "skin": spaces.Box(0.0, 1.0, (self.world.num_taxels,), np.float32),
            # JACO's joints turn within +-2 pi (continuous joints; J2, J3 limited inside)
            "joint_angles": spaces.Box(-2 * math.pi, 2 * math.pi, (6,), np.float32),
            "arm_angle_deg": spaces.Box(-360.0 - protocol.zero_deg, 360.0 - protocol.zero_deg, (1,), np.float32),
        })
        self.action_space = spaces.Box(-1.0, 1.0, (4 if self.target_control else 1,), np.float32)
        self._frame: np.ndarray | None = None

    # -- the world ----------------------------------------------------------------------------
    def _build_world(self, seed: int) -> None:
        from torchgf.sim.jaco.world import JacoSkinWorld

        if self.world is not None:
            self.world.close()
            self.world = None
        self.world = JacoSkinWorld(**self.world_kwargs, seed=seed)
        self._pixel_of = None  # (target position (3,), its pixel (2,)) last projected
        shoulder, _ = self.world.motion_plane
        self._box_low = shoulder.numpy() - self.target_box_m
        self._box_high = shoulder.numpy() + self.target_box_m
        self._box_low[2] = max(self._box_low[2], 0.0)

    @one_torch_thread
    def target_gap(self) -> float:
        """The gap between the target's surface and the skin sleeve's now, m (negative when
        they interpenetrate), from PyBullet's closest points of the two collision shapes."""
        world = self.world
        found = world.client.getClosestPoints(world.target_id, world.arm_id, 100.0, -1, world.skin_link)
        return min(float(point[8]) for point in found) if found else math.inf

    def _place_initial(self, options: dict) -> None:
        world, rng = self.world, self.np_random
        target = options.get("target_position")
        if isinstance(target, str):
            if target != "hidden":
                raise ValueError(f"options['target_position'] must be (x, y, z) metres or 'hidden', got {target!r}")
            if self.target_control:
                raise ValueError("options['target_position']='hidden' leaves nothing to move with target_control=True")
            world.hide_target()
        elif target is not None:
            world.place_target(target)  # the world checks it: 3 finite numbers
        else:  # where the sleeve touches it at a random angle of the sweep, on a random visible taxel
            world.set_arm_angle(float(rng.uniform(0.0, self.sweep_deg)))
            visible = np.flatnonzero(world.visible_taxels().numpy())
            world.touch_taxel(int(rng.choice(visible)), depth=0.0)
        angle = options.get("arm_angle_deg")
        if angle is not None:
            world.set_arm_angle(float(angle))  # the world checks it: in [0, sweep]
            return
        for _ in range(100):  # the arm starts out of touch (when a random start would press the target)
            world.set_arm_angle(float(rng.uniform(0.0, self.sweep_deg)))
            if self.target_gap() > world.skin.tolerance:
                return

    # -- the Gymnasium API --------------------------------------------------------------------
    @one_torch_thread
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode: the arm at a random protocol angle (``options["arm_angle_deg"]``
        sets it, degrees), the target where the sleeve touches it at another random angle
        (``options["target_position"]``: ``(x, y, z)`` m, or ``"hidden"``). A seed rebuilds the
        world with a seed drawn from it (the same seed, the same episode, bit for bit)."""
        self._check_open("reset")
        super().reset(seed=seed)
        options = check_reset_options(options, _RESET_OPTIONS)
        if seed is not None or not self._seeded:
            self._build_world(world_seed(self.np_random))
            self._seeded = True
        self._place_initial(options)
        reading = self.world.observe()
        observation, info = self._observation(reading), self._info(reading)
        self._was_reset = True
        if self._window is not None:
            self._window.show(self._frame)
        return observation, info

    @one_torch_thread
    def step(self, action):
        self._check_open("step", needs_reset=True)
        a = check_action(action, self.action_space)
        world = self.world
        angle = world.arm_angle_deg + float(a[0]) * self.max_joint_speed_deg * self.dt
        world.set_arm_angle(min(max(angle, 0.0), self.sweep_deg))  # the joint stops at the sweep's ends
        if self.target_control:
            position = world.target_position.numpy() + a[1:] * self.max_target_speed * self.dt
            world.place_target(np.clip(position, self._box_low, self._box_high))
        reading = world.step(self.dt)
        observation, info = self._observation(reading), self._info(reading)
        terminated = self.reward_kind == "touch" and info["touching"]
        reward = 1.0 if terminated else 0.0
        if self._window is not None:
            self._window.show(self._frame)
        return observation, reward, terminated, False, info

    def _observation(self, reading) -> dict:
        # a copy (the renderer reuses its buffer), by torch: 30 % less CPU than numpy's strided copy
        self._frame = reading.rgb.clone(memory_format=torch.contiguous_format).numpy()
        # the joint readings saturate at the space's bounds (a large joint noise would leave them)
        joints, angle = self.observation_space["joint_angles"], self.observation_space["arm_angle_deg"]
        return {
            "camera": self._frame,  # render() hands out copies of it
            "skin": reading.skin.numpy().astype(np.float32, copy=True),
            "joint_angles": np.clip(reading.joint_positions.numpy().astype(np.float32), joints.low, joints.high),
            "arm_angle_deg": np.clip(np.array([reading.joint_angle_deg], dtype=np.float32), angle.low, angle.high),
        }

    def _info(self, reading) -> dict:
        world = self.world
        gap = self.target_gap()
        position = world.target_position.numpy().copy()
        if self._pixel_of is None or not np.array_equal(self._pixel_of[0], position):
            # the camera is fixed: the projection changes only when the target moves (saves ~1 ms a step)
            self._pixel_of = (position.copy(), world.target_pixel().numpy().copy())
        info = {
            "target_distance": gap,
            "touching": bool(gap <= world.skin.tolerance),
            "target_position": position,
            "target_pixel": self._pixel_of[1].copy(),
            "arm_angle_deg": float(world.arm_angle_deg),
            "time": float(reading.time),
            "new_frame": bool(reading.new_frame),
            "new_skin": bool(reading.new_skin),
        }
        if self.silhouettes:
            info["arm_silhouette"] = world.arm_silhouette().numpy().copy()
            info["skin_silhouette"] = world.skin_silhouette().numpy().copy()
            info["target_silhouette"] = world.target_silhouette().numpy().copy()
        return info

    @one_torch_thread
    def render(self):
        """``rgb_array``: the camera's latest frame ``(H, W, 3)`` uint8 (a copy); ``human``: None
        (the window shows each frame as it comes); None: None."""
        self._check_open("render")
        if self.render_mode == "rgb_array":
            if self._frame is None:
                raise RuntimeError("call reset() before render()")
            return self._frame.copy()
        return None
