"""The figures of the gating experiment (Strösslin et al. 2002, Fig. 3), as functions of its results."""

from __future__ import annotations

import math

import numpy as np
import torch
from matplotlib.patches import Rectangle

from torchgf.plotting._canvas import get_cmap, subplots

VISION_COLOUR = "tab:blue"
TOUCH_COLOUR = "tab:red"
BORDER_COLOUR = "0.85"


def _stretches(mask: np.ndarray) -> list[tuple[int, int]]:
    """``[(start, stop), ...]`` of the runs of True in ``mask``."""
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(np.int8), [0]])))
    return list(zip(edges[0::2], edges[1::2]))


def gates_along_trajectory(gates: torch.Tensor, border: torch.Tensor, *, title: str = "", dt: float | None = None):
    """Fig. 3a/3b: the gate values ``g_VC`` and ``g_TC`` along a trajectory, border stretches shaded.

    Args:
        gates: ``(T, 2)`` the gates at each step.
        border: ``(T,)`` bool, whether the robot was near an obstacle (an IR sensor read something).
        title: the panel's title.
        dt: seconds per step (the x axis is in steps without it).
    """
    g = np.asarray(gates, dtype=float)
    b = np.asarray(border, dtype=bool)
    t = np.arange(len(g)) * (dt or 1.0)
    fig, ax = subplots(figsize=(9.5, 3.2))
    for start, stop in _stretches(b):
        ax.axvspan(t[start] - 0.5 * (dt or 1.0), t[stop - 1] + 0.5 * (dt or 1.0), color=BORDER_COLOUR, lw=0)
    ax.step(t, g[:, 0], where="mid", color=VISION_COLOUR, lw=1.3, label="$g^{VC}$ (vision)")
    ax.step(t, g[:, 1], where="mid", color=TOUCH_COLOUR, lw=1.3, label="$g^{TC}$ (touch)")
    top = max(float(g.max()) * 1.35, 1e-3)  # room for the legend
    ax.set_ylim(0, top)
    ax.set_xlim(t[0], t[-1] if len(t) > 1 else 1)
    ax.set_xlabel("time (s)" if dt else "step")
    ax.set_ylabel("gate value")
    handles, labels = ax.get_legend_handles_labels()
    handles.append(Rectangle((0, 0), 1, 1, color=BORDER_COLOUR))
    labels.append("border (obstacle within IR range)")
    ax.legend(handles, labels, loc="upper right", fontsize=8, ncol=3, framealpha=0.9)
    open_mask = ~b
    parts = []
    for name, m in (("open field", open_mask), ("border", b)):
        if m.any():
            parts.append(f"{name}: VC {g[m, 0].mean():.2f}, TC {g[m, 1].mean():.2f}")
    ax.set_title(f"Gate values in open-field and border positions {title}\n" + "; ".join(parts), fontsize=10)
    fig.tight_layout()
    return fig


def gate_learning(reward: torch.Tensor, gates: torch.Tensor, light: torch.Tensor, window: int = 200):
    """The reward of eq. (6) and the gates during learning (running means), light on/off marked."""
    q = np.asarray(reward, dtype=float)
    g = np.asarray(gates, dtype=float)
    on = np.asarray(light, dtype=bool)
    w = max(1, min(window, len(q)))
    kernel = np.ones(w) / w
    t = np.arange(len(q))
    fig, axes = subplots(2, 1, figsize=(9.5, 5.2), sharex=True)
    for ax in axes:
        for start, stop in _stretches(~on):
            ax.axvspan(start, stop, color="0.9", lw=0)
    axes[0].plot(t, q, color="0.7", lw=0.4)
    axes[0].plot(t[w - 1:], np.convolve(q, kernel, "valid"), color="k", lw=1.2, label=f"running mean ({w} steps)")
    axes[0].set_ylabel("reward q (eq. 6)")
    axes[0].legend(loc="lower right", fontsize=8)
    axes[0].set_title("Gate learning (grey background: light off)", fontsize=10)
    axes[1].plot(t[w - 1:], np.convolve(g[:, 0], kernel, "valid"), color=VISION_COLOUR, label="$g^{VC}$")
    axes[1].plot(t[w - 1:], np.convolve(g[:, 1], kernel, "valid"), color=TOUCH_COLOUR, label="$g^{TC}$")
    axes[1].set_ylabel("gate (running mean)")
    axes[1].set_xlabel("learning step")
    axes[1].legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    return fig


def localisation(errors: dict, trajectory: dict, centres: torch.Tensor, *, arena_size: float,
                 obstacle: tuple[float, float, float, float] | None = None, max_points: int = 400):
    """The localisation error of each weighting and illumination (bars), and the arena with the
    place-cell centres and a stretch of the evaluation trajectory with its decoded positions."""
    fig, (ax_bar, ax_map) = subplots(1, 2, figsize=(11, 4.6), gridspec_kw={"width_ratios": [1.2, 1]})
    names = [n for n in ("learned", "vision_only", "touch_only", "equal", "idiothetic", "centre_guess")
             if n in errors["light"]]
    x = np.arange(len(names))
    for k, (cond, colour) in enumerate((("light", "gold"), ("dark", "0.3"))):
        vals = [errors[cond][n] for n in names]
        bars = ax_bar.bar(x + (k - 0.5) * 0.38, vals, 0.38, color=colour, edgecolor="k", label=cond)
        for rect, v in zip(bars, vals):
            ax_bar.text(rect.get_x() + rect.get_width() / 2, v, f"{v:.2f}", ha="center", va="bottom", fontsize=7)
    ax_bar.set_xticks(x, [n.replace("_", " ") for n in names], fontsize=8)
    ax_bar.set_ylabel("mean localisation error (m)")
    ax_bar.set_title("Population-vector decoding of the allothetic place code", fontsize=10)
    ax_bar.legend(fontsize=8)

    h = arena_size / 2
    ax_map.add_patch(Rectangle((-h, -h), arena_size, arena_size, fill=False, lw=1.5))
    if obstacle is not None and obstacle[2] > 0 and obstacle[3] > 0:
        ox, oy, sx, sy = obstacle
        ax_map.add_patch(Rectangle((ox - sx / 2, oy - sy / 2), sx, sy, color="0.4"))
    c = np.unique(np.asarray(centres, dtype=float).round(5), axis=0)
    ax_map.scatter(c[:, 0], c[:, 1], s=8, color="tab:green", label="place-field centres")
    true = np.asarray(trajectory["true"][:max_points], dtype=float)
    dec = np.asarray(trajectory["learned"][:max_points], dtype=float)
    ax_map.plot(true[:, 0], true[:, 1], color="k", lw=0.8, label="true path (light)")
    ax_map.scatter(dec[:, 0], dec[:, 1], s=4, color="tab:orange", alpha=0.6, label="decoded, learned gates")
    ax_map.set_aspect("equal")
    ax_map.set_xlim(-h - 0.02, h + 0.02)
    ax_map.set_ylim(-h - 0.02, h + 0.02)
    ax_map.set_xlabel("x (m)")
    ax_map.set_ylabel("y (m)")
    ax_map.legend(fontsize=7, loc="upper right")
    ax_map.set_title("Arena, place cells and decoding", fontsize=10)
    fig.tight_layout()
    return fig


def fig3(light: dict, dark: dict, *, steps: int, dt: float | None = None, signal: str = ""):
    """Fig. 3 as the paper draws it: the gates along a trajectory in good light (a) and at reduced
    light (b), border positions shaded. ``light``/``dark``: evaluation results with ``gates (T, 2)``
    and ``border (T,)``; the first ``steps`` steps are drawn."""
    fig, axes = subplots(2, 1, figsize=(9.5, 5.6), sharex=True)
    for ax, res, name in ((axes[0], light, "(a) good illumination"), (axes[1], dark, "(b) reduced illumination")):
        g = np.asarray(res["gates"][:steps], dtype=float)
        b = np.asarray(res["border"][:steps], dtype=bool)
        t = np.arange(len(g)) * (dt or 1.0)
        for start, stop in _stretches(b):
            ax.axvspan(t[start] - 0.5 * (dt or 1.0), t[stop - 1] + 0.5 * (dt or 1.0), color=BORDER_COLOUR, lw=0)
        ax.step(t, g[:, 0], where="mid", color=VISION_COLOUR, lw=1.2, label="$g^{VC}$ (vision)")
        ax.step(t, g[:, 1], where="mid", color=TOUCH_COLOUR, lw=1.2, label="$g^{TC}$ (touch)")
        ax.set_ylim(0, max(float(g.max()) * 1.35, 1e-3))
        ax.set_ylabel("gate value")
        parts = [f"{k}: VC {g[m, 0].mean():.2f}, TC {g[m, 1].mean():.2f}" for k, m in (("open", ~b), ("border", b))
                 if m.any()]
        ax.set_title(f"{name}; " + "; ".join(parts), fontsize=9)
    handles, labels = axes[0].get_legend_handles_labels()
    handles.append(Rectangle((0, 0), 1, 1, color=BORDER_COLOUR))
    labels.append("border (obstacle within IR range)")
    axes[0].legend(handles, labels, loc="upper right", fontsize=8, ncol=3, framealpha=0.9)
    axes[1].set_xlabel("time (s)" if dt else "step")
    fig.suptitle(f"Gate values in open-field and border positions{' (' + signal + ')' if signal else ''}", fontsize=10)
    fig.tight_layout()
    return fig


def seeds_summary(summary: dict):
    """The learned gates and the localisation errors by condition x region, mean and standard
    deviation over seeds, one row per quality signal. ``summary[signal][cond][place]`` holds
    ``{"gates": {"vision": (mean, std), "touch": ...}, "errors": {decoder: (mean, std)}, "n": seeds}``."""
    signals = list(summary)
    fig, axes = subplots(len(signals), 2, figsize=(12, 3.6 * len(signals)), squeeze=False)
    cells = [(c, p) for c in ("light", "dark") for p in ("open", "border")]
    for row, signal in enumerate(signals):
        ax_g, ax_e = axes[row]
        x = np.arange(len(cells))
        for k, (modality, colour) in enumerate((("vision", VISION_COLOUR), ("touch", TOUCH_COLOUR))):
            m = [summary[signal][c][p]["gates"][modality][0] for c, p in cells]
            s = [summary[signal][c][p]["gates"][modality][1] for c, p in cells]
            # the std drawn up, and down no further than 0 (a gate is never negative)
            ax_g.bar(x + (k - 0.5) * 0.38, m, 0.38, yerr=[np.minimum(s, m), s], color=colour, capsize=3, label=modality)
        ax_g.set_xticks(x, [f"{c}\n{p}" for c, p in cells], fontsize=8)
        ax_g.set_ylabel("learned gate")
        n = summary[signal]["light"]["open"]["n"]
        ax_g.set_title(f"{signal}: gates, mean +- std over {n} seeds", fontsize=9)
        ax_g.legend(fontsize=8)
        decoders = list(summary[signal]["light"]["open"]["errors"])
        width = 0.8 / len(decoders)
        for k, name in enumerate(decoders):
            m = [summary[signal][c][p]["errors"][name][0] for c, p in cells]
            s = [summary[signal][c][p]["errors"][name][1] for c, p in cells]
            ax_e.bar(x + (k - (len(decoders) - 1) / 2) * width, m, width, yerr=s, capsize=2, label=name.replace("_", " "))
        ax_e.set_xticks(x, [f"{c}\n{p}" for c, p in cells], fontsize=8)
        ax_e.set_ylabel("localisation error (m)")
        ax_e.set_title(f"{signal}: localisation error by decoder", fontsize=9)
        ax_e.set_ylim(0, 1.3 * ax_e.get_ylim()[1])  # room for the legend above the bars
        ax_e.legend(fontsize=7, ncol=3, loc="upper left")
    fig.tight_layout()
    return fig


def cue_combination(points: list[dict], title: str = ""):
    """The normative test (Ernst & Banks 2002), one row per tactile coding: (left) the learned
    vision share ``g_V / (g_V + g_T)`` against the share that maximum-likelihood cue combination
    gives from the inverse mean squared errors of vision-only and touch-only decoding, with the
    identity line; (right) the learned code's RMS error against the ideal combination's bound
    ``1 / sqrt(1 / e_V + 1 / e_T)``, with the identity and 1.2x lines. ``points``: dicts with
    ``tactile``, ``light`` (fraction), ``region``, ``learned_share``, ``ml_share``,
    ``mse_learned_m2`` and ``bound_m2``, and optionally ``best_share`` (the fixed weighting of
    least error, drawn as a cross)."""
    codings = list(dict.fromkeys(p.get("tactile", "egocentric") for p in points)) or ["egocentric"]
    fig, axes = subplots(len(codings), 2, figsize=(9.6, 4.4 * len(codings)), squeeze=False)
    markers = {"open": "o", "border": "s"}
    lights = sorted({p["light"] for p in points})
    cmap = get_cmap("viridis")

    def colour(light):
        return cmap(lights.index(light) / max(len(lights) - 1, 1))

    for row, coding in zip(axes, codings):
        pts = [p for p in points if p.get("tactile", "egocentric") == coding]
        share, error = row
        rms = [(math.sqrt(p["bound_m2"]), math.sqrt(p["mse_learned_m2"])) for p in pts]
        for p, (bound, learned) in zip(pts, rms):
            kw = dict(marker=markers.get(p["region"], "o"), color=colour(p["light"]), s=46, edgecolor="k", lw=0.5)
            if math.isfinite(p["learned_share"]):
                share.scatter(p["ml_share"], p["learned_share"], **kw)
            if "best_share" in p:  # the fixed weighting of least error: what a perfect gate learner picks
                share.scatter(p["ml_share"], p["best_share"], marker="x", color=colour(p["light"]), s=40, lw=1.2)
            error.scatter(bound, learned, **kw)
        share.plot([0, 1], [0, 1], color="0.5", lw=0.8, ls="--", label="identity")
        share.set_xlim(-0.02, 1.02)
        share.set_ylim(-0.02, 1.02)
        share.set_xlabel("ideal vision share $\\sigma_T^2 / (\\sigma_V^2 + \\sigma_T^2)$")
        share.set_ylabel("learned vision share $g_V / (g_V + g_T)$")
        ml = np.array([p["ml_share"] for p in pts if math.isfinite(p["learned_share"])], dtype=float)
        learned = np.array([p["learned_share"] for p in pts if math.isfinite(p["learned_share"])], dtype=float)
        r = float(np.corrcoef(ml, learned)[0, 1]) if len(ml) > 2 and ml.std() > 0 and learned.std() > 0 else float("nan")
        pearson = f"r = {r:.2f}" if np.isfinite(r) else "r undefined: a constant share"
        share.set_title(f"{coding} touch: learned vs ideal share ({pearson})", fontsize=9)
        top = max([v for pair in rms for v in pair] + [0.05]) * 1.08
        error.plot([0, top], [0, top], color="0.5", lw=0.8, ls="--", label="bound")
        error.plot([0, top], [0, 1.2 * top], color="0.5", lw=0.8, ls=":", label="1.2 x bound")
        error.set_xlim(0, top)
        error.set_ylim(0, top)
        error.set_xlabel("ideal combination's RMS error (m)")
        error.set_ylabel("learned code's RMS error (m)")
        error.set_title(f"{coding} touch: learned error vs the bound", fontsize=9)
        for light in lights:
            share.scatter([], [], color=colour(light), label=f"light {light:.0%}")
        for region, marker in markers.items():
            share.scatter([], [], marker=marker, color="w", edgecolor="k", label=f"{region}: learned")
        if any("best_share" in p for p in pts):
            share.scatter([], [], marker="x", color="k", label="best fixed share")
        share.legend(fontsize=7, loc="upper left")
        error.legend(fontsize=7, loc="upper left")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig
