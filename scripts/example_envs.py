"""The Gymnasium environments with a random policy, and the body-schema model on their observations.

``python scripts/example_envs.py [--steps N] [--seed S]`` (needs ``pip install "torchgf[envs]"``).

1. ``torchgf/JacoSkin-v0``: a random sweeping policy (the joint moves one way at a random speed
   between 0.5 and 1 of its maximum and turns at the sweep's ends) touches the target the reset
   placed; each touch ends the episode. At every touch, :class:`torchgf.models.BodySchema` learns
   (go-signal SGD, :meth:`~torchgf.models.BodySchema.learn_`) to predict where the camera sees the
   touching target from the arm's angle and the tactile vector, the target found in the frame by
   its colour (:func:`torchgf.vision.color.locate_target`). At the end: how far HE's prediction
   for the last touch peaks from where the target was seen (px), and TH's proximity of the
   target in the last frame, beside the true gap from the info.
2. ``torchgf/KheperaArena-v0``: uniformly random wheel speeds (``action_space.sample()``); the
   odometry's drift from the true pose and how often an IR sensor sees a wall.
"""

from __future__ import annotations

import argparse

import gymnasium
import numpy as np
import torch

import torchgf.envs  # noqa: F401  (registers the environments)
from torchgf.models import BodySchema
from torchgf.vision.color import locate_target


def jaco(steps: int, seed: int) -> dict:
    env = gymnasium.make("torchgf/JacoSkin-v0")
    height, width = env.observation_space["camera"].shape[:2]
    sweep = env.unwrapped.sweep_deg  # the protocol's range, degrees: the motor code's (0..100)
    model = BodySchema(n_taxels=env.observation_space["skin"].shape[0], height=height, width=width,
                       motor_high_deg=sweep)
    rng = np.random.default_rng(seed)
    observation, info = env.reset(seed=seed)
    direction, touches, learned, last_touch = 1.0, 0, 0, None
    for _ in range(steps):
        angle = float(observation["arm_angle_deg"][0])
        if angle <= 0.0 or angle >= sweep:  # a random sweep turns at the ends
            direction = 1.0 if angle <= 0.0 else -1.0
        action = np.array([direction * rng.uniform(0.5, 1.0)], dtype=np.float32)
        observation, reward, terminated, truncated, info = env.step(action)
        if terminated:  # a touch: learn where the camera sees the target, from angle and touch
            touches += 1
            where = locate_target(observation["camera"])
            if bool(where.found[0]):
                angle_deg = torch.tensor(observation["arm_angle_deg"], dtype=torch.float32).clamp(0.0, sweep)
                skin = torch.from_numpy(observation["skin"])[None]
                model.learn_(angle_deg, skin, model.teaching_field(where.coords))
                learned += 1
                last_touch = (angle_deg, skin, where.coords)
        if terminated or truncated:
            observation, info = env.reset()
            direction = float(rng.choice([-1.0, 1.0]))
    results = {"touches": touches, "learned": learned}
    with torch.no_grad():
        if last_touch is not None:  # HE's prediction for the last touch: where does it peak?
            angle_deg, skin, target_px = last_touch
            field = model.arm_field(angle_deg, skin)[0]
            peak = torch.tensor([field.argmax() % width, field.argmax() // width], dtype=torch.float32)
            results["he_peak_to_target_px"] = float((peak - target_px[0]).norm())
        final = locate_target(observation["camera"])  # TH for the new episode's first frame
        if bool(final.found[0]):
            reading = model(float(np.clip(observation["arm_angle_deg"][0], 0.0, sweep)), final.coords)
            results["proximity"] = float(reading.proximity[0])
            results["true_gap_m"] = float(info["target_distance"])
    env.close()
    return results


def khepera(steps: int, seed: int) -> dict:
    env = gymnasium.make("torchgf/KheperaArena-v0")
    env.action_space.seed(seed)
    observation, info = env.reset(seed=seed)
    drift, near_wall, collisions = [], 0, 0
    for _ in range(steps):
        observation, reward, terminated, truncated, info = env.step(env.action_space.sample())
        drift.append(float(np.hypot(*(observation["odometry"][:2] - info["pose"][:2]))))
        near_wall += bool(observation["ir"].max() > 0)
        collisions += info["collided"]
        if terminated or truncated:
            observation, info = env.reset()
    env.close()
    return {"steps": steps, "final_odometry_drift_m": drift[-1] if drift else float("nan"),
            "ir_sees_wall": near_wall / max(steps, 1), "collisions": collisions}


def main(argv: list[str] | None = None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--steps", type=int, default=1500, help="steps of each environment")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    torch.set_num_threads(1)  # small tensors: threads cost more than they give
    results = {"JacoSkin": jaco(args.steps, args.seed), "KheperaArena": khepera(args.steps, args.seed)}
    for name, values in results.items():
        print(name + ": " + ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in values.items()))
    return results


if __name__ == "__main__":
    main()
