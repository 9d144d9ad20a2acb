"""The figures of the body-schema experiments (Pugach et al. 2019, Figs. 6-14), as functions of
their results."""

from __future__ import annotations

import math

import numpy as np
import torch
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize

from torchgf.plotting._canvas import figure, get_cmap, subplots


def _outline(ax, mask, color="w", lw=0.8):
    ax.contour(np.asarray(mask, dtype=float), levels=[0.5], colors=color, linewidths=lw)


def body_schema_fields(angles, schema, frames):
    """Fig. 6: HE's output with every taxel active, over the camera frame, at each angle."""
    fig, axes = subplots(1, len(angles), figsize=(4.2 * len(angles), 3.4), squeeze=False)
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
    fig, axes = subplots(1, len(angles), figsize=(4.2 * len(angles), 3.4), squeeze=False)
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
    """Fig. 8: at each target location, an arrow along TH's orientation, its length the proximity
    times the target's true offset to the nearest skin point (so an arrow at proximity 1 reaches
    the skin, and a target just off the arm draws a short one); none for a target over the arm
    (the true skin silhouette at its pixel) or without an orientation. The background is the
    arm's receptive field (the Gaussian mask around the denoised body schema)."""
    ncols = 2 if len(angles) > 2 else len(angles)
    nrows = math.ceil(len(angles) / ncols)
    fig, axes = subplots(nrows, ncols, figsize=(6.4 * ncols, 4.9 * nrows), squeeze=False, layout="constrained")
    q = None
    for ax, a, r, f, t in zip(axes.flat, angles, readings, fields, truths):
        ax.imshow(f.numpy(), cmap="Blues", vmin=0, vmax=1)
        _outline(ax, t, "k", 0.6)
        h, w = t.shape
        pix = r.target_px.nan_to_num(-1).round().long()
        inside = (pix[:, 0] >= 0) & (pix[:, 0] < w) & (pix[:, 1] >= 0) & (pix[:, 1] < h)
        over_arm = torch.zeros_like(inside)
        over_arm[inside] = t[pix[inside, 1], pix[inside, 0]]
        seen = torch.isfinite(r.proximity)
        ok = seen & torch.isfinite(r.orientation_rad) & ~over_arm & ~r.touched
        ax.scatter(r.target_px[seen & over_arm, 0], r.target_px[seen & over_arm, 1], c="k", s=4, marker="x", lw=0.6)
        direction = r.orientation_px[ok] / r.orientation_px[ok].norm(dim=1, keepdim=True).clamp_min(1e-9)
        length = r.proximity[ok] * r.true_direction_px[ok].norm(dim=1)
        p = r.target_px[ok]
        q = ax.quiver(p[:, 0], p[:, 1], direction[:, 0] * length, direction[:, 1] * length, r.proximity[ok],
                      angles="xy", scale_units="xy", scale=1, cmap="autumn_r", width=0.005, clim=(0, 1))
        none = seen & ~ok & ~over_arm
        ax.plot(r.target_px[none, 0], r.target_px[none, 1], ".", color="0.6", ms=2)
        ax.set_title(f"{a:g}°", fontsize=10)
        ax.set_xlim(0, f.shape[1])
        ax.set_ylim(f.shape[0], 0)
        ax.set_xticks([])
        ax.set_yticks([])
    if q is not None:
        fig.colorbar(q, ax=axes.ravel().tolist(), fraction=0.025, label="proximity")
    fig.suptitle("Fig. 8 - receptive fields of TH: arrows from each target toward the arm, length = proximity x offset\n"
                 "(x: targets over the skin, no orientation; grey dots: proximity below the floor; blue: the arm's receptive field)",
                 fontsize=10)
    return fig


def learning_curves(curves, level):
    """The body schema's IoU (worst of the evaluation angles) against the events of the stream."""
    fig, ax = subplots(figsize=(6.5, 4))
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
    fig, ax = subplots(figsize=(5.5, 4.3))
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
    fig, ax = subplots(figsize=(6, 4.6))
    frame = np.asarray(frame)
    ax.imshow(frame, alpha=0.6)
    cmap = get_cmap("viridis")
    for k, a in enumerate(angles):
        p, o = readings.proximity[k], readings.orientation_px[k]
        if not torch.isfinite(p) or p <= 0 or not torch.isfinite(readings.orientation_rad[k]) or bool(readings.touched[k]):
            continue
        d = o / o.norm().clamp_min(1e-9) * float(p) * px_per_proximity
        ax.arrow(float(target_px[0]), float(target_px[1]), float(d[0]), float(d[1]), color=cmap(k / max(1, len(angles) - 1)),
                 width=0.5, head_width=2.5, length_includes_head=True)
    sm = ScalarMappable(cmap=cmap, norm=Normalize(min(angles), max(angles)))
    fig.colorbar(sm, ax=ax, label="arm angle (°)")
    ax.set_xlim(0, frame.shape[1])
    ax.set_ylim(frame.shape[0], 0)
    ax.set_title(title)
    ax.set_xticks([])
    ax.set_yticks([])
    fig.tight_layout()
    return fig


def _angle_up(v):
    """Image vectors ``(N, 2)`` (y down) -> angles in rad with y up (counter-clockwise, as a reader
    of the image sees them)."""
    return torch.atan2(-v[:, 1], v[:, 0]).numpy()


def _unwrap(angles):
    """Unwrap the finite angles of a sequence (NaN: no orientation, kept as gaps); TH's angles are
    then drawn on the branch of the true direction's, so that the two compare without 2 pi jumps."""
    out = np.array(angles, dtype=float)
    ok = np.isfinite(out)
    if ok.any():
        out[ok] = np.unwrap(out[ok])
    return out


def on_branch(angles, reference):
    """``angles`` (rad, NaN: none) moved by multiples of 2 pi onto the branch of ``reference``
    (the same length, e.g. the unwrapped true direction): each lands within pi of its reference
    (``[ref - pi, ref + pi)``), so a direction at +pi is drawn beside a truth at -pi, not 2 pi
    away; where the reference is NaN the angle is kept on ``(-pi, pi]``. numpy arrays."""
    angles, reference = np.asarray(angles, dtype=float), np.asarray(reference, dtype=float)
    moved = reference + (angles - reference + np.pi) % (2 * np.pi) - np.pi
    return np.where(np.isfinite(reference), moved, angles)


def proximity_orientation_panels(names, xs, readings, xlabel, title, log_polar=False):
    """Figs. 11 and 13, per target (row): the proximity (with the true distance), the orientation
    (rad, unwrapped, y up: counter-clockwise from the image's right), and the polar view centred on
    the target (the same angle; radius: the proximity on one scale for every row, or, with
    ``log_polar``, log10 of it from the orientation floor 0.01 to 1, the paper's Fig. 13)."""
    n = len(names)
    fig = figure(figsize=(13, 3.1 * n), layout="constrained")
    cmap = get_cmap("viridis")
    x = np.asarray(xs, dtype=float)
    polar_axes = []
    for row, (name, r) in enumerate(zip(names, readings)):
        prox = r.proximity.numpy()
        ax = fig.add_subplot(n, 3, 3 * row + 1)
        ax.plot(x, prox, "o-", color="C0", ms=4, label="proximity (TH)")
        ax.set(ylabel="proximity", ylim=(-0.02, 1.02), xlabel=xlabel)
        ax2 = ax.twinx()
        ax2.plot(x, r.true_distance_m.numpy() * 100, "s--", color="C3", ms=3, label="true distance to skin")
        ax2.set_ylabel("true distance (cm)", color="C3", fontsize=8)
        peak = np.nanmax(prox) if np.isfinite(prox).any() else float("nan")
        ax.set_title(f"{name}: proximity (max {peak:.2g})", fontsize=9)
        ax = fig.add_subplot(n, 3, 3 * row + 2)
        true_theta = _unwrap(_angle_up(r.true_direction_px))
        theta = np.where(np.isfinite(r.orientation_rad.numpy()), _angle_up(r.orientation_px), np.nan)
        theta = on_branch(theta, true_theta)
        ax.plot(x, theta, "o-", ms=4, label="TH orientation")
        ax.plot(x, true_theta, "k.", ms=4, label="direction to the nearest skin point")
        ax.set(ylabel="orientation (rad, y up)", xlabel=xlabel)
        ax.set_title(f"{name}: orientation (unwrapped; none below proximity 0.01)", fontsize=9)
        if row == 0:
            ax.legend(fontsize=7)
        ax = fig.add_subplot(n, 3, 3 * row + 3, projection="polar")
        ok = np.isfinite(theta) & np.isfinite(prox)
        if log_polar:
            radius = np.clip(np.log10(np.clip(prox, 1e-12, None)) + 2.0, 0.0, None)
            ax.set_rlim(0, 2.05)
            ax.set_rticks([0, 1, 2], labels=["0.01", "0.1", "1"])
        else:
            radius = prox
            ax.set_rlim(0, 1.05)
            ax.set_rticks([0.25, 0.5, 0.75, 1.0])
        ax.tick_params(labelsize=7)
        colours = cmap((x - x.min()) / max(np.ptp(x), 1e-9))
        ax.scatter(theta[ok], radius[ok], c=colours[ok], s=18)
        ax.set_title(f"{name}: polar, radius = {'log10 ' if log_polar else ''}proximity", fontsize=9)
        polar_axes.append(ax)
    # the polar points' colours: the arm angle (Fig. 11) or the step (Fig. 13), as the paper's captions say
    scale = ScalarMappable(norm=Normalize(float(x.min()), float(x.max())), cmap=cmap)
    fig.colorbar(scale, ax=polar_axes, shrink=0.5, label=f"colour: {xlabel}")
    fig.suptitle(title)
    return fig


def field_snapshots(fields, reading, steps, arm_mask, title, arrow_px=12.0):
    """Fig. 14: TH's field at steps of a target's path, all on one colour scale (0 to the largest
    value shown), the skin's silhouette outlined, the target (+) and TH's orientation where there
    is one: an arrow of ``arrow_px`` from the target toward the mutual centre (its direction
    only: the offset itself shrinks to a fraction of a pixel near the arm, the mutual centre
    lying 0.14 of the way from the target to the arm)."""
    n = len(steps)
    ncols = math.ceil(n / 2)
    fig, axes = subplots(2, ncols, figsize=(3.3 * ncols, 5.8), squeeze=False, layout="constrained")
    top = max(float(fields[k].max()) for k in steps) or 1.0
    im = None
    for ax, k in zip(axes.flat, steps):
        f = fields[k].numpy()
        im = ax.imshow(f, cmap="magma", vmin=0, vmax=top)
        _outline(ax, arm_mask, "c", 0.7)
        tx, ty = reading.target_px[k].tolist()
        ax.plot(tx, ty, "+", color="lime", ms=8)
        if math.isfinite(float(reading.orientation_rad[k])):
            offset = reading.mutual_centre[k] - reading.target_px[k]
            dx, dy = (arrow_px * offset / offset.norm().clamp_min(1e-12)).tolist()
            ax.annotate("", (tx + dx, ty + dy), xytext=(tx, ty), arrowprops=dict(arrowstyle="->", color="w", lw=1.2))
        ax.set_title(f"step {k}: max {f.max():.2g}", fontsize=8)
        ax.set_xticks([])
        ax.set_yticks([])
    for ax in list(axes.flat)[n:]:
        ax.axis("off")
    if im is not None:
        fig.colorbar(im, ax=axes.ravel().tolist(), fraction=0.03, label="TH activity (one scale)")
    fig.suptitle(title, fontsize=10)
    return fig
