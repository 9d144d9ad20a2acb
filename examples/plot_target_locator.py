"""
Finding a coloured target: HSV band and winner-take-all
=======================================================

How the body-schema experiments see the target (TE of Pugach et al. 2019):
:func:`torchgf.vision.color.locate_target` converts the frame to HSV (kornia), keeps the pixels in
the colour's band as a binary field, smooths it with a Gaussian, takes the winner of a hard
winner-take-all and refines it to the centroid of the colour's pixels around the winner. Here on
a synthetic 120 x 160 frame with a red disc, a red distractor speck, a yellow disc and noise.
"""

import matplotlib.pyplot as plt
import torch

from torchgf.vision.color import locate_target

torch.manual_seed(0)
height, width = 120, 160
ys, xs = torch.meshgrid(torch.arange(height).float(), torch.arange(width).float(), indexing="ij")
frame = 0.45 + 0.05 * torch.randn(3, height, width)  # a grey, noisy background
centre = torch.tensor([97.3, 41.6])  # (x, y) px: the red target's true centre, off the pixel grid
for (cx, cy), radius, rgb in (((97.3, 41.6), 4.0, (0.9, 0.1, 0.1)),  # the target
                              ((30.0, 90.0), 1.0, (0.9, 0.1, 0.1)),  # a red speck
                              ((60.0, 30.0), 6.0, (0.9, 0.9, 0.1))):  # a yellow ball
    disc = (xs - cx) ** 2 + (ys - cy) ** 2 <= radius ** 2
    for channel, value in enumerate(rgb):
        frame[channel][disc] = value
frame = frame.clamp(0, 1)[None]  # (B=1, 3, H, W) in [0, 1]

# %%
# Locate the red target. ``field`` is the binary colour field (the pixels in red's HSV band); the
# winner is taken on it smoothed by a Gaussian of ``smoothing_sigma`` px, so the one-pixel speck
# cannot win, and the centroid of the red pixels around the winner gives a sub-pixel position.
found = locate_target(frame, "red", smoothing_sigma=2.0)
estimate = found.coords[0]
print(f"found: {bool(found.found[0])}, at ({estimate[0]:.2f}, {estimate[1]:.2f}) px, "
      f"true centre ({centre[0]:.2f}, {centre[1]:.2f}), error {torch.dist(estimate, centre):.2f} px")

fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), layout="constrained")
axes[0].imshow(frame[0].permute(1, 2, 0))
axes[0].plot(*estimate, "c+", markersize=14, markeredgewidth=2, label="located")
axes[0].set(title="camera frame")
axes[0].legend(loc="lower right")
axes[1].imshow(found.field[0], cmap="gray")
axes[1].set(title="binary red field (HSV band)")
axes[2].imshow(found.field[0], cmap="gray")
axes[2].plot(*centre, "gx", markersize=12, markeredgewidth=2, label="true centre")
axes[2].plot(*estimate, "c+", markersize=12, markeredgewidth=2, label="located")
axes[2].set(title="the target, zoomed (px)", xlim=(89.5, 105.5), ylim=(49.5, 33.5))
axes[2].legend(loc="lower right", fontsize=8)
plt.show()
