"""The key metrics of a body-schema run, logged in a few lines at its end (and returned for
``metrics.json``'s ``summary``)."""

from __future__ import annotations

import logging
import time

__all__ = ["summarize"]

log = logging.getLogger("torchgf")


def summarize(name: str, metrics: dict, started: float, **extra) -> dict:
    """The key metrics of a run, logged in a few lines at its end (and returned for metrics.json).
    The run time is logged only: metrics.json stays byte-identical between reruns."""
    iou_by_angle = metrics.get("iou_by_angle", {})
    summary = {
        "iou_min": min(iou_by_angle.values()) if iou_by_angle else None,
        "proximity_distance_spearman": metrics.get("proximity_distance_spearman"),
        "orientation_error_deg_median": metrics.get("orientation_error_deg_median"),
        "touch_threshold": metrics.get("touch_threshold"),
        "false_touch_rate": metrics.get("false_touch_rate"),
        **extra,
    }
    text = ", ".join(f"{k} {v:.3g}" if isinstance(v, float) else f"{k} {v}" for k, v in summary.items())
    log.info("%s done in %.0f s: %s", name, time.monotonic() - started, text)
    return summary
