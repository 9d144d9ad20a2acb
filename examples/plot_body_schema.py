"""
A body schema learned from a few hundred touches
================================================

The learning protocol of Pugach et al. 2019, Experiment 1, at a small scale: the JACO arm is held
at random angles while a red ball touches a random taxel of its skin
(:class:`torchgf.sim.JacoSkinWorld`); vision finds the ball
(:func:`torchgf.vision.color.locate_target`), and the gain field HE of a
:class:`torchgf.models.BodySchema` learns the Gaussian field around it, gated by the touch.
Asking HE for every taxel at once then draws the whole arm in the view at any angle: the body
schema, learned without any visual mark on the arm. The ``exp1_body_schema`` experiment runs
6000 events, with and without the touch gate.
"""

import math

import matplotlib.pyplot as plt
import torch

from torchgf.experiments.metrics import iou
from torchgf.models import BodySchema
from torchgf.sim import JacoSkinWorld
from torchgf.vision.color import locate_target

world = JacoSkinWorld(seed=0)
height, width = world.image_size
model = BodySchema(world.num_taxels, height, width)
# the taxels a touch can reach that the camera sees (within 50 degrees of facing it)
facing = ((world.skin.taxel_phi.abs() <= math.radians(50)) & world.visible_taxels()).nonzero().flatten()

# %%
# The learning stream: each event, a random angle in 0..100 degrees and a touch on a random
# facing taxel; proprioception, skin and vision are read as the robot would.
generator = torch.Generator().manual_seed(0)
angles, skins, seen_at = [], [], []
for event in range(300):
    world.set_arm_angle(float(torch.rand((), generator=generator)) * 100.0)
    world.touch_taxel(int(facing[torch.randint(len(facing), (), generator=generator)]))
    reading = world.observe()
    target = locate_target(reading.rgb, world.target_colour)
    if bool(target.found[0]):
        angles.append(min(max(reading.joint_angle_deg, 0.0), 100.0))
        skins.append(reading.skin)
        seen_at.append(target.coords[0])
angles, skins, seen_at = torch.tensor(angles), torch.stack(skins).float(), torch.stack(seen_at).float()

# %%
# Go-signal learning: HE moves toward the teaching field only where the skin reports a touch.
for start in range(0, len(angles), 16):
    batch = slice(start, start + 16)
    model.learn_(angles[batch], skins[batch], model.teaching_field(seen_at[batch]))

# %%
# The learned body schema against the arm's true skin silhouette (ground truth of the simulator).
world.hide_target()
test_angles = [20.0, 50.0, 80.0]
schema = model.denoise(model.body_schema(test_angles))
fig, axes = plt.subplots(1, 3, figsize=(12, 3.4), layout="constrained")
for ax, angle, learned in zip(axes, test_angles, schema):
    world.set_arm_angle(angle)
    truth = world.skin_silhouette()
    ax.imshow(world.observe().rgb)
    ax.contour(learned > 0.5, levels=[0.5], colors="cyan")
    ax.contour(truth.float(), levels=[0.5], colors="magenta", linestyles="dashed")
    ax.set(title=f"{angle:g} deg: IoU {iou(learned > 0.5, truth):.2f}", xticks=[], yticks=[])
fig.suptitle(f"body schema after {len(angles)} touches (cyan) and the true skin (magenta, dashed)")
plt.show()
world.close()
