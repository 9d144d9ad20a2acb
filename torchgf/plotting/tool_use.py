"""Figures of tool_use: the peripersonal field's reach along a held tool, learning curves
and the fields before, with and after the tool."""

from __future__ import annotations

from torchgf.plotting._canvas import subplots


def reach_curves(metrics_by_variant: dict, reach_fraction: float):
    """Left: the field's far edge along the tool (in tool lengths, median over the poses) against
    the tool touches; right: after the tool is put down, the bare arm's body schema against the
    pre-tool one (IoU) and the far edge, against the bare-hand touches."""
    fig, (ax1, ax2) = subplots(1, 2, figsize=(10, 3.8))
    for k, (variant, m) in enumerate(metrics_by_variant.items()):
        c = f"C{k}"
        t = [r["touches"] for r in m["tool_curve"]]
        ax1.plot(t, [r["pps_far_over_length"] for r in m["tool_curve"]], "-o", ms=3, color=c, label=f"{variant}: peripersonal field")
        ax1.plot(t, [r["schema_far_over_length"] for r in m["tool_curve"]], "--", color=c, label=f"{variant}: denoised body schema")
        b = [r["touches"] for r in m["bare_curve"]]
        ax2.plot(b, [r["iou_with_pre_tool"] for r in m["bare_curve"]], "-o", ms=3, color=c, label=f"{variant}: IoU with pre-tool schema")
        ax2.plot(b, [r["pps_far_over_length"] for r in m["bare_curve"]], ":", color=c, label=f"{variant}: far edge / L")
    ax1.axhline(reach_fraction, color="k", lw=0.8, ls=":", label=f"target {reach_fraction:g} L")
    ax1.axhline(1.0, color="0.5", lw=0.6)
    ax1.set_xlabel("tool touches")
    ax1.set_ylabel("far edge from the grip / tool length")
    ax1.set_title("holding the tool")
    ax1.legend(fontsize=7)
    ax2.axhline(0.9, color="k", lw=0.8, ls=":", label="IoU 0.9")
    ax2.set_xlabel("bare-hand touches after the tool is put down")
    ax2.set_title("after the tool")
    ax2.set_ylim(0, 1.05)
    ax2.legend(fontsize=7)
    fig.tight_layout()
    return fig


def tool_fields(results: dict, truths, level: float, pose: int = 0):
    """For one pose, a row per variant: the peripersonal field before the tool, while holding it
    (after the tool touches) and after it is put down (after the bare-hand touches), the field's
    ``level`` contour in white, the stick from grip to tip in cyan, the true skin outline in red."""
    columns = ("before", "holding", "after")
    fig, axes = subplots(len(results), 3, figsize=(10, 2.9 * len(results)), squeeze=False)
    for row, (variant, r) in enumerate(results.items()):
        grip, tip = r["grip_px"][pose].numpy(), r["tip_px"][pose].numpy()
        for col, name in enumerate(columns):
            ax = axes[row, col]
            f = r["fields"][name][pose].numpy()
            ax.imshow(f, cmap="magma", vmin=0, vmax=1)
            ax.contour(f, levels=[level], colors="w", linewidths=0.8)
            ax.contour(truths[pose].numpy().astype(float), levels=[0.5], colors="r", linewidths=0.6)
            ax.plot([grip[0], tip[0]], [grip[1], tip[1]], "-", color="c", lw=1.5)
            ax.plot([grip[0]], [grip[1]], "o", color="c", ms=3)
            ax.set_title(f"{variant}: {name}", fontsize=9)
            ax.set_xticks([])
            ax.set_yticks([])
    fig.suptitle(f"peripersonal field at a held-out pose; white: its {level:g} contour, red: true skin, cyan: the stick (grip dot)",
                 fontsize=9)
    fig.tight_layout()
    return fig


__all__ = ["reach_curves", "tool_fields"]
