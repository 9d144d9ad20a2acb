"""The figures of the three-joint body schema (``experiment=multi_joint``), as functions of
its results; Figs. 6 and 8 are :mod:`torchgf.plotting.body_schema`'s, titled by pose."""

from __future__ import annotations

import numpy as np

from torchgf.plotting._canvas import subplots

PART_COLOURS = {"upper_arm": "c", "forearm": "y", "hand": "m"}


def relabel(fig, labels, suptitle=None):
    """Title the panels of ``fig`` (in order) by ``labels`` (e.g. a pose's joint angles)."""
    panels = [ax for ax in fig.axes if ax.get_label() != "<colorbar>"]
    for ax, label in zip(panels, labels):
        ax.set_title(label, fontsize=10)
    if suptitle is not None:
        fig.suptitle(suptitle)
    return fig


def denoised_parts(labels, denoised, truths, ious):
    """Fig. 7 per part: one row per pose, one column per part; the denoised body schema of the
    part (white) against its true silhouette (coloured outline), with the IoU."""
    parts = list(denoised)
    fig, axes = subplots(len(labels), len(parts), figsize=(3.6 * len(parts), 2.9 * len(labels)), squeeze=False)
    for k, label in enumerate(labels):
        for j, part in enumerate(parts):
            ax = axes[k, j]
            ax.imshow(denoised[part][k].numpy(), cmap="gray", vmin=0, vmax=1)
            ax.contour(np.asarray(truths[part][k], dtype=float), levels=[0.5], colors=PART_COLOURS.get(part, "c"), linewidths=1.0)
            ax.set_title(f"{label} {part.replace('_', ' ')}: IoU {ious[part][k]:.2f}", fontsize=9)
            ax.set_xticks([])
            ax.set_yticks([])
    fig.suptitle("Fig. 7 (three joints) - each part's body schema denoised; outline: its true skin silhouette")
    fig.tight_layout()
    return fig


def part_learning_curves(curves, level):
    """Each part's IoU (worst of the held-out poses) against the events of the stream."""
    fig, ax = subplots(figsize=(6.5, 4))
    for part, curve in curves.items():
        e, v = zip(*curve)
        ax.plot(e, v, marker=".", color=PART_COLOURS.get(part), label=part.replace("_", " "))
    ax.axhline(level, color="k", lw=0.6, ls=":")
    ax.set(xlabel="touch events of the learning stream", ylabel="IoU with the true skin (worst held-out pose)", ylim=(0, 1),
           title="The three-joint body schema during learning")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig
