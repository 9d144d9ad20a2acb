"""The Khepera world's independent random streams (camera noise, IR noise, wheel slip, light
switching, the start pose, the exploration) and their seeds, derived from one seed: changing one
stream's draws changes no other."""

from __future__ import annotations

import numpy as np

__all__ = ["STREAMS", "stream_seeds"]

STREAMS = ("camera", "ir", "wheel_slip", "light", "start", "exploration")


def stream_seeds(seed: int) -> dict[str, int]:
    """The seeds of the world's independent random streams (:data:`STREAMS`), derived from ``seed``."""
    if isinstance(seed, bool) or int(seed) != seed or seed < 0:
        raise ValueError(f"seed must be a non-negative integer, got {seed!r}")
    children = np.random.SeedSequence(int(seed)).spawn(len(STREAMS))
    return {name: int(c.generate_state(1, np.uint64)[0] >> np.uint64(1)) for name, c in zip(STREAMS, children)}
