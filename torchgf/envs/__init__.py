"""The two worlds as Gymnasium environments (needs ``pip install "torchgf[envs]"``).

Importing this package registers two ids with Gymnasium:

- ``torchgf/JacoSkin-v0``: :class:`JacoSkinEnv`, the JACO arm with its skin before the fixed
  camera (:class:`torchgf.sim.JacoSkinWorld`); the action moves the protocol's joint (and,
  optionally, the target); the observation is the camera frame, the tactile vector and the joints.
- ``torchgf/KheperaArena-v0``: :class:`KheperaArenaEnv`, the Khepera in its arena
  (:class:`torchgf.sim.KheperaWorld`); the action is the two wheel speeds; the observation is the
  grey frame, the eight IR readings and the odometry.
- ``torchgf/KheperaArenaIR-v0``: the same with ``observation="ir"`` (no frame rendered); its
  ``gymnasium.make_vec`` is :class:`KheperaArenaVectorEnv` (N robots, one PyBullet client).

Examples:
    >>> import gymnasium
    >>> import torchgf.envs  # registers the ids
    >>> env = gymnasium.make("torchgf/KheperaArena-v0")
    >>> observation, info = env.reset(seed=0)
    >>> sorted(observation)
    ['camera', 'ir', 'odometry']
    >>> env.close()

``gymnasium.make("torchgf.envs:torchgf/JacoSkin-v0")`` imports this package itself. ``import
torchgf`` never imports gymnasium.
"""

try:
    import gymnasium
except ImportError as error:  # pragma: no cover - exercised by tests/test_envs.py in a subprocess
    raise ImportError(
        'torchgf.envs needs gymnasium (>= 1.0), which is not installed: pip install "torchgf[envs]"'
    ) from error

from torchgf.envs.jaco_skin import JacoSkinEnv
from torchgf.envs.khepera_arena import KheperaArenaEnv
from torchgf.envs.khepera_vector import KheperaArenaVectorEnv

__all__ = ["JacoSkinEnv", "KheperaArenaEnv", "KheperaArenaVectorEnv", "ENV_IDS"]

#: id -> (entry point, TimeLimit steps, kwargs, vector entry point). JacoSkin: 300 steps of 1/30 s
#: = 10 s, time to sweep the 100 degree range at the joint's 36 deg/s almost four times;
#: KheperaArena: 1000 steps of 0.2 s = 200 s, the length of one of Strösslin et al.'s exploration
#: runs is of this order. KheperaArenaIR: the arena without the camera; its ``make_vec`` steps
#: every robot in one PyBullet client (``vectorization_mode="sync"``/``"async"`` still build
#: single environments).
ENV_IDS = {
    "torchgf/JacoSkin-v0": ("torchgf.envs.jaco_skin:JacoSkinEnv", 300, {}, None),
    "torchgf/KheperaArena-v0": ("torchgf.envs.khepera_arena:KheperaArenaEnv", 1000, {}, None),
    "torchgf/KheperaArenaIR-v0": ("torchgf.envs.khepera_arena:KheperaArenaEnv", 1000, {"observation": "ir"},
                                  "torchgf.envs.khepera_vector:KheperaArenaVectorEnv"),
}

for _id, (_entry_point, _steps, _kwargs, _vector_entry_point) in ENV_IDS.items():
    if _id not in gymnasium.registry:  # a second import (e.g. importlib.reload) re-registers nothing
        gymnasium.register(_id, entry_point=_entry_point, max_episode_steps=_steps, kwargs=_kwargs,
                           vector_entry_point=_vector_entry_point)
