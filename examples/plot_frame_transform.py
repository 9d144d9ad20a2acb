"""
A gain-field frame transform
============================

The classic job of gain-field neurons (Pouget & Sejnowski 1997, the basis of Pugach et al. 2019):
bind where a target is on the retina, r, with where the eye points in the head, e, to get where
the target is in the head, h = r + e. Each quantity is population-coded
(:class:`torchgf.nn.PopulationCode`); a :class:`torchgf.nn.GainField` maps the two codes to the
code of h, and plain ``torch.optim.SGD`` trains it. The full-size run is the
``frame_transform`` experiment.
"""

import matplotlib.pyplot as plt
import torch

from torchgf.nn import GainField, PopulationCode

torch.manual_seed(0)
retina = PopulationCode(21, low=-20.0, high=20.0)  # r in degrees, a unit every 2 degrees
eye = PopulationCode(21, low=-20.0, high=20.0)  # e
head = PopulationCode(41, low=-40.0, high=40.0)  # h = r + e
layer = GainField(21, 21, 41)
torch.nn.init.zeros_(layer.weight)  # start silent, so the learned structure is all there is to see
optimizer = torch.optim.SGD(layer.parameters(), lr=2.0)

# %%
# Train on random (r, e) pairs: the target is the population code of r + e.
losses = []
for step in range(400):
    r, e = torch.rand(64) * 40 - 20, torch.rand(64) * 40 - 20
    loss = torch.nn.functional.mse_loss(layer(retina(r), eye(e)), head(r + e))
    optimizer.zero_grad()
    loss.backward()
    optimizer.step()
    losses.append(loss.item())

# %%
# Decode the learned mapping on a grid and compare it with r + e.
grid = torch.linspace(-20, 20, 41)
r, e = torch.meshgrid(grid, grid, indexing="ij")
with torch.no_grad():
    decoded = head.decode(layer(retina(r.flatten()), eye(e.flatten()))).view(41, 41)
error = (decoded - (r + e)).abs()
print(f"decoding error: median {error.median():.2f} deg, max {error.max():.2f} deg")

fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), layout="constrained")
image = axes[0].imshow(decoded, origin="lower", extent=(-20, 20, -20, 20), cmap="coolwarm")
axes[0].set(title="decoded target-in-head h (deg)", xlabel="eye-in-head e (deg)", ylabel="target-in-eye r (deg)")
fig.colorbar(image, ax=axes[0])
# the weights of the output unit coding h = 0: the band r + e = 0
weights = layer.weight.detach()[20]
image = axes[1].imshow(weights, origin="lower", extent=(-20, 20, -20, 20), cmap="RdBu_r")
axes[1].set(title="weights of the unit h = 0", xlabel="eye unit (deg)", ylabel="retina unit (deg)")
fig.colorbar(image, ax=axes[1])
axes[2].semilogy(losses)
axes[2].set(title="training loss", xlabel="SGD step", ylabel="mean squared error")
plt.show()
