"""The figures of the body-schema experiments (Pugach et al. 2019, Figs. 6-14), as functions of
their results."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402


def _outline(ax, mask, color="w", lw=0.8):
    ax.contour(np.asarray(mask, dtype=float), levels=[0.5], colors=color, linewidths=lw)


def body_schema_fields(angles, schema, frames):
    """Fig. 6: HE's output with every taxel active, over the camera frame, at each angle."""
    fig, axes = plt.subplots(1, len(angles), figsize=(4.2 * len(angles), 3.4), squeeze=False)
    for ax, a, field, frame in zip(axes[0], angles, schema, frames):
        ax.imshow(np.asarray(frame), alpha=0.35)
        f = field.clamp_min(0).numpy()
        im = ax.imshow(np.ma.masked_less(f, 0.02 * max(f.max(), 1e-9)), cmap="inferno", alpha=0.9)
        ax.set_title(f"{a:g}°")
        ax.set_xticks([])
        ax.set_yticks([])
        fig.colorbar(im, ax=ax, fraction=0.035)
    fig.suptitle("Fig. 6 - body schema: HE with every taxel active (density of the arm in the visual field)")
    fig.tight_layout()
    return fig


def denoised_body_schema(angles, denoised, truths, ious):
    """Fig. 7: the denoised body schema (white) against the true skin silhouette (cyan outline)."""
    fig, axes = plt.subplots(1, len(angles), figsize=(4.2 * len(angles), 3.4), squeeze=False)
    for ax, a, d, t in zip(axes[0], angles, denoised, truths):
        ax.imshow(d.numpy(), cmap="gray", vmin=0, vmax=1)
        _outline(ax, t, "c", 1.0)
        ax.set_title(f"{a:g}°: IoU {ious[a]:.2f} with the true skin")
        ax.set_xticks([])
        ax.set_yticks([])
    fig.suptitle("Fig. 7 - body schema denoised (larger, then smaller mean filter + threshold); cyan: true skin silhouette")
    fig.tight_layout()
    return fig


def receptive_field_map(angles, readings, fields, truths):
    """Fig. 8: at each target location, an arrow along TH's orientation with a length
    proportional to the proximity; the background is the arm's receptive field."""
    ncols = 2 if len(angles) > 2 else len(angles)
    nrows = math.ceil(len(angles) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(6.4 * ncols, 4.9 * nrows), squeeze=False)
    for ax, a, r, f, t in zip(axes.flat, angles, readings, fields, truths):
        ax.imshow(f.numpy(), cmap="Blues", vmin=0, vmax=1)
        _outline(ax, t, "k", 0.6)
        seen = torch.isfinite(r.proximity) & (r.proximity > 0.005)
        ok = seen & (r.orientation_px.norm(dim=1) >= 1.0)
        on_arm = seen & ~ok  # the mutual centre is the target itself: no orientation (as in the paper)
        ax.scatter(r.target_px[on_arm, 0], r.target_px[on_arm, 1], c=r.proximity[on_arm], cmap="autumn_r", vmin=0, vmax=1, s=10)
        direction = r.orientation_px[ok] / r.orientation_px[ok].norm(dim=1, keepdim=True).clamp_min(1e-9)
        length = 14.0 * r.proximity[ok]
        p = r.target_px[ok]
        q = ax.quiver(p[:, 0], p[:, 1], direction[:, 0] * length, direction[:, 1] * length, r.proximity[ok],
                      angles="xy", scale_units="xy", scale=1, cmap="autumn_r", width=0.006, clim=(0, 1))
        far = torch.isfinite(r.proximity) & ~seen
        ax.plot(r.target_px[far, 0], r.target_px[far, 1], ".", color="0.6", ms=2)
        ax.set_title(f"{a:g}°")
        ax.set_xlim(0, f.shape[1])
        ax.set_ylim(f.shape[0], 0)
        ax.set_xticks([])
        ax.set_yticks([])
    fig.colorbar(q, ax=axes.ravel().tolist(), fraction=0.025, label="proximity")
    fig.suptitle("Fig. 8 - receptive fields of TH: arrows point from each target to the arm, length ∝ proximity\n"
                 "(dots: targets over the arm, no orientation; grey: proximity 0)")
    return fig


def learning_curves(curves, level):
    """The body schema's IoU (worst of the evaluation angles) against the events of the stream."""
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for name, curve in curves.items():
        e, v = zip(*curve)
        style = "-" if name.startswith("touch") else "--"
        ax.plot(e, v, style, marker=".", label=name.replace("_", " "))
    ax.axhline(level, color="k", lw=0.6, ls=":")
    ax.set(xlabel="events of the learning stream (touches and not)", ylabel="IoU with the true skin (worst angle)",
           ylim=(0, 1), title="The body schema during learning: with and without the touch gate")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def scene(frame, points, labels, title):
    """A camera frame with labelled points (targets, path starts)."""
    fig, ax = plt.subplots(figsize=(5.5, 4.3))
    ax.imshow(np.asarray(frame))
    for (x, y), label in zip(points, labels):
        ax.plot(x, y, "o", mfc="none", mec="y", ms=9, mew=1.5)
        ax.annotate(label, (x, y), xytext=(5, -5), textcoords="offset points", color="y", fontsize=12, weight="bold")
    ax.set_title(title)
    ax.set_xticks([])
    ax.set_yticks([])
    fig.tight_layout()
    return fig


def arrows_over_sweep(frame, target_px, readings, angles, title, px_per_proximity=30.0):
    """Fig. 10: for one target, the orientation arrow at each arm angle, ``px_per_proximity`` px
    long at proximity 1 (no arrow where the target touches the skin or has no orientation)."""
    fig, ax = plt.subplots(figsize=(6, 4.6))
    frame = np.asarray(frame)
    ax.imshow(frame, alpha=0.6)
    cmap = plt.get_cmap("viridis")
    for k, a in enumerate(angles):
        p, o = readings.proximity[k], readings.orientation_px[k]
        if not torch.isfinite(p) or p <= 0 or not torch.isfinite(readings.orientation_rad[k]) or bool(readings.touched[k]):
            continue
        d = o / o.norm().clamp_min(1e-9) * float(p) * px_per_proximity
        ax.arrow(float(target_px[0]), float(target_px[1]), float(d[0]), float(d[1]), color=cmap(k / max(1, len(angles) - 1)),
                 width=0.5, head_width=2.5, length_includes_head=True)
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(min(angles), max(angles)))
    fig.colorbar(sm, ax=ax, label="arm angle (°)")
    ax.set_xlim(0, frame.shape[1])
    ax.set_ylim(frame.shape[0], 0)
    ax.set_title(title)
    ax.set_xticks([])
    ax.set_yticks([])
    fig.tight_layout()
    return fig


def proximity_orientation_panels(names, xs, readings, xlabel, title):
    """Figs. 11 and 13: per target (row): proximity, orientation (rad), and the polar view."""
    fig = plt.figure(figsize=(13, 3.0 * len(names)))
    for row, (name, r) in enumerate(zip(names, readings)):
        x = np.asarray(xs)
        ax = fig.add_subplot(len(names), 3, 3 * row + 1)
        ax.plot(x, r.proximity.numpy(), "o-", color="C0", label="proximity (TH)")
        ax2 = ax.twinx()
        ax2.plot(x, r.true_distance_m.numpy() * 100, "s--", color="C3", ms=3, label="true distance to skin")
        ax2.set_ylabel("true distance (cm)", color="C3", fontsize=8)
        ax.set(ylabel="proximity", ylim=(-0.02, 1.02))
        ax.set_title(f"{name}: proximity", fontsize=9)
        ax = fig.add_subplot(len(names), 3, 3 * row + 2)
        true_angle = torch.atan2(r.true_direction_px[:, 1], r.true_direction_px[:, 0]).numpy()
        ax.plot(x, r.orientation_rad.numpy(), "o-", label="TH orientation")
        ax.plot(x, true_angle, "k.", ms=4, label="direction to the nearest skin point")
        ax.set(ylabel="orientation (rad, image)", ylim=(-math.pi, math.pi))
        ax.set_title(f"{name}: orientation", fontsize=9)
        if row == 0:
            ax.legend(fontsize=7)
        ax = fig.add_subplot(len(names), 3, 3 * row + 3, projection="polar")
        ok = np.isfinite(r.orientation_rad.numpy())
        ax.scatter(-r.orientation_rad.numpy()[ok], r.proximity.numpy()[ok], c=x[ok], cmap="viridis", s=18)
        ax.set_title(f"{name}: polar (radius = proximity)", fontsize=9)
        for axis in fig.axes[-3:-1]:
            axis.set_xlabel(xlabel, fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def field_snapshots(fields, target_px, steps, title):
    """Fig. 14: TH's field at steps of a target's path, with the orientation arrow."""
    n = len(steps)
    fig, axes = plt.subplots(2, math.ceil(n / 2), figsize=(3.2 * math.ceil(n / 2), 5.4), squeeze=False)
    for ax, k in zip(axes.flat, steps):
        f = fields[k].numpy()
        ax.imshow(f, cmap="magma")
        ax.plot(*target_px[k].tolist(), "c+", ms=8)
        iy, ix = np.unravel_index(np.argmax(f), f.shape)
        tx, ty = target_px[k].tolist()
        if math.isfinite(tx) and math.hypot(ix - tx, iy - ty) >= 0.5:  # no direction at the target itself
            ax.annotate("", (ix, iy), xytext=(tx, ty), arrowprops=dict(arrowstyle="->", color="w"))
        ax.set_title(f"step {k}: max {f.max():.2f}", fontsize=9)
        ax.set_xticks([])
        ax.set_yticks([])
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    fig.suptitle(title)
    fig.tight_layout()
    return fig
