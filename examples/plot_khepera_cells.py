"""
View cells and place cells of a Khepera
=======================================

The exploration phase of Strösslin et al. 2002, short: a Khepera wanders its 80 x 80 cm arena
(:class:`torchgf.sim.KheperaWorld`, driven by :class:`torchgf.sim.RandomExploration`). Where path
integration finds a new location, the robot turns on the spot and takes snapshots; each snapshot
gets a view cell (its Gabor features) and a tactile cell (its IR readings), and an allothetic
place cell that learns, by Hebbian learning, to fire where the idiothetic (odometry) code fires.
At the end, the place code is read from the camera alone and from touch alone at a few test
poses: vision places the robot near where it is, while touch, away from the walls where the IR
sensors read nothing, puts it at the same place wherever it is. The ``gating_light_dark`` experiment runs the whole model, with the gating network that
learns to weigh the two.
"""

import math

import matplotlib.pyplot as plt
import torch

from torchgf.models import SpatialLearningModel
from torchgf.sim import KheperaWorld, RandomExploration

world = KheperaWorld(seed=0)
policy = RandomExploration(world.robot, seed=0)
obs = world.reset(pose=(0.0, 0.0, 0.0))
model = SpatialLearningModel(*obs.image.shape)  # the camera's (height, width)
views_per_place = 8

# %%
# Explore: new locations get snapshots in 8 directions; every step teaches the place cells.
trajectory = []
for step in range(400):
    obs = world.step(policy(obs.ir))
    position = obs.odometry[:2]
    trajectory.append(obs.pose)
    if model.path_integration.is_new(position):
        snaps = [world.observe(heading_offset=2 * math.pi * k / views_per_place) for k in range(views_per_place)]
        features, proximity, _ = model.sense(torch.stack([s.image for s in snaps]), torch.stack([s.ir for s in snaps]))
        model.create_place(features, proximity, position)
    features, proximity, brightness = model.sense(obs.image[None], obs.ir[None])
    model.explore_step(features, proximity, float(brightness[0]), position)
trajectory = torch.stack(trajectory)
centres = model.place_cells.active_centres
print(f"{len(centres)} place cells at {len(centres) // views_per_place} locations")

# %%
# Read the place code at three poses the robot passed through, once with the visual term only
# (gates g_V = 1, g_T = 0) and once with the tactile term only.
test_poses = [tuple(trajectory[k].tolist()) for k in (90, 210, 330)]
fig, axes = plt.subplots(1, 3, figsize=(13, 4.2), layout="constrained")
axes[0].plot(trajectory[:, 0], trajectory[:, 1], lw=0.6, color="0.6")
axes[0].scatter(centres[:, 0], centres[:, 1], s=12, color="tab:blue", label="place-cell centres")
axes[0].set(title=f"exploration, {len(trajectory)} steps", xlabel="x (m)", ylabel="y (m)", aspect="equal")
axes[0].legend(loc="lower left", fontsize=8)
for ax, (name, gates) in zip(axes[1:], (("vision only", (1.0, 0.0)), ("touch only", (0.0, 1.0)))):
    for x, y, theta in test_poses:
        seen = world.reset(pose=(x, y, theta))
        out = model.step(*model.sense(seen.image[None], seen.ir[None]))
        rates = model.place_code(out, torch.tensor(gates))
        guess = model.decode(rates)[0]
        ax.plot([x, guess[0]], [y, guess[1]], "k-", lw=0.8)
        ax.plot(x, y, "go")
        ax.plot(*guess, "rx", markersize=9, markeredgewidth=2)
        print(f"{name}: at ({x:+.2f}, {y:+.2f}) m the place code reads ({guess[0]:+.2f}, {guess[1]:+.2f}) m")
    ax.scatter(centres[:, 0], centres[:, 1], s=6, color="tab:blue", alpha=0.3)
    ax.set(title=f"place code, {name}", xlabel="x (m)", aspect="equal", xlim=(-0.4, 0.4), ylim=(-0.4, 0.4))
fig.suptitle("true positions (green o) and where the place code puts them (red x)")
plt.show()
world.close()
